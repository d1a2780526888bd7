"""Topic names of the cp_walking graph and ROS name resolution (no rclpy: the launcher's process
supervision imports it).

Names are node-relative: a node (or a whole graph, ``cp-walking launch --namespace NS``) started
with ``__ns:=/NS`` uses them under /NS. The ros2_control-style names stay what ros2_control
uses, relative to the namespace as there. /clock is global, as ROS defines it; a second
simulated robot in one domain remaps it (``-r /clock:=/NS/clock``, as the launcher does).
"""

from __future__ import annotations

from collections.abc import Iterable

from cp_walking.ros.errors import MessageError

CLOCK = "/clock"
JOINT_STATES = "joint_states"
IMU = "imu_sensor_broadcaster/imu"
WRENCH = {"left": "left_foot_ft/wrench", "right": "right_foot_ft/wrench"}
JOINT_COMMANDS = "joint_position_controller/commands"
FOOTSTEP_PLAN = "cp_walking/footstep_plan"
STATE = "cp_walking/state"
CP_COMMAND = "cp_walking/cp_command"
COM_COMMAND = "cp_walking/com_command"
GROUND_TRUTH = "sim/ground_truth"
#: live pushes into the simulation (geometry_msgs/WrenchStamped: force [N, world]; header.frame_id
#: "" / "BODY" / "BODY:DURATION_S" / ":DURATION_S"), taken by the sim bridge
PUSH = "sim/push"
#: the external force acting on a body during tick k's step (WrenchStamped stamped k, frame_id
#: = the body; published by the sim bridge on the ticks a push acts: ground truth)
PUSH_APPLIED = "sim/push_applied"
#: the CP controller's fall detection (cp_walking_msgs/Fall: stamp and tick of the detection,
#: the criterion, every criterion's value and threshold, the text; latched, once)
FALL = "cp_walking/fall"
#: the live parameter sets as the nodes apply them (rcl_interfaces/ParameterEvent: stamp = the
#: tick from which the values act, node = the node's fully qualified name, changed_parameters =
#: the values; one per applied set, by cp_controller and zmp_admittance_controller; recorded,
#: so that ``replay --rerun`` applies them at the same ticks)
LIVE_PARAMETERS = "cp_walking/live_parameters"
#: the node of a graph that publishes each of its topics (the origin checks take a control
#: input only from it); the plan's revision 0 is the footstep planner's, revisions > 0 the
#: cp_controller's (:data:`PLAN_REVISION_PUBLISHER`); sim/push has none of its own
PUBLISHER = {CLOCK: "sim_bridge", JOINT_STATES: "sim_bridge", IMU: "sim_bridge",
             WRENCH["left"]: "sim_bridge", WRENCH["right"]: "sim_bridge",
             GROUND_TRUTH: "sim_bridge", PUSH_APPLIED: "sim_bridge",
             JOINT_COMMANDS: "zmp_admittance_controller",
             COM_COMMAND: "zmp_admittance_controller", STATE: "state_estimator",
             CP_COMMAND: "cp_controller", FALL: "cp_controller",
             FOOTSTEP_PLAN: "footstep_planner"}
PLAN_REVISION_PUBLISHER = "cp_controller"
#: every topic of the graph, node-relative (CLOCK absolute)
ALL_TOPICS = (CLOCK, JOINT_STATES, IMU, *WRENCH.values(), JOINT_COMMANDS, FOOTSTEP_PLAN, STATE,
              CP_COMMAND, COM_COMMAND, GROUND_TRUTH, FALL, PUSH, PUSH_APPLIED, LIVE_PARAMETERS)


def normalize_namespace(namespace: str) -> str:
    """``"/"`` or ``"/a/b"`` from ``""``, ``"a/b"``, ``"/a/b/"``; MessageError on a name ROS
    rejects (tokens of letters, digits and underscores, not starting with a digit)."""
    tokens = [t for t in namespace.strip().split("/") if t]
    for t in tokens:
        if not (t[0].isalpha() or t[0] == "_") or not all(c.isalnum() or c == "_" for c in t):
            raise MessageError(f"invalid namespace {namespace!r}: token {t!r} (use letters, "
                               "digits and underscores, not starting with a digit)")
    return "/" + "/".join(tokens)


def resolve(topic: str, namespace: str = "/") -> str:
    """The fully qualified name of ``topic`` for a node in ``namespace``, as ROS resolves it
    (an absolute name stays as it is): ``resolve(STATE, "/r1") == "/r1/cp_walking/state"``."""
    if topic.startswith("/"):
        return topic
    ns = normalize_namespace(namespace)
    return f"{ns.rstrip('/')}/{topic}"


def namespace_of(topics: Iterable[str]) -> str:
    """The namespace of a recorded graph: the one under which its ``cp_walking/state`` or
    ``sim/ground_truth`` topic lies (``"/"`` if neither is there); MessageError if several
    graphs are recorded."""
    found = {t[: -len(leaf)].rstrip("/") or "/" for t in topics for leaf in (STATE, GROUND_TRUTH)
             if t.endswith("/" + leaf)}
    if len(found) > 1:
        raise MessageError(f"topics of several graphs ({sorted(found)}): pick one namespace")
    return found.pop() if found else "/"
