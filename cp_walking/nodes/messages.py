"""Topic names and message <-> core dataclass conversions of the cp_walking node graph.

Every value travels as float64, so a :class:`~cp_walking.sensors.SensorFrame` rebuilt from the
four sensor messages equals the one the in-process loop reads, bit for bit. Sim time travels
only in header stamps (tick ``k`` is ``k * TICK_NS`` ns) and in the ``t`` field of the
labelled arrays; nodes convert stamps with :func:`cp_walking.sensors.stamp_to_seconds`.

The joint command (``std_msgs/Float64MultiArray``, no header) carries the tick it answers in
``layout.dim[0].label`` as ``"tick=<k>"``; ros2_control ignores the layout.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from cp_walking.footsteps import FootstepPlan, dump_plan, plan_from_dict
from cp_walking.nodes.ros_common import LabelledLayout, ns_to_time, time_to_ns
from cp_walking.sensors import TICK_NS, SensorFrame, stamp_to_seconds
from cp_walking.state import CP_COMMAND_FIELDS, STATE_FIELDS

# --- topics -----------------------------------------------------------------------------------
CLOCK = "/clock"
JOINT_STATES = "/joint_states"
IMU = "/imu_sensor_broadcaster/imu"
WRENCH = {"left": "/left_foot_ft/wrench", "right": "/right_foot_ft/wrench"}
JOINT_COMMANDS = "/joint_position_controller/commands"
FOOTSTEP_PLAN = "/cp_walking/footstep_plan"
STATE = "/cp_walking/state"
CP_COMMAND = "/cp_walking/cp_command"
COM_COMMAND = "/cp_walking/com_command"
GROUND_TRUTH = "/sim/ground_truth"

IMU_FRAME = "imu_link"
FT_FRAME = {"left": "left_foot_ft_site", "right": "right_foot_ft_site"}  # MJCF sensor sites

# --- labelled arrays --------------------------------------------------------------------------
STATE_LAYOUT = LabelledLayout(STATE_FIELDS)
CP_COMMAND_LAYOUT = LabelledLayout(CP_COMMAND_FIELDS)
#: admittance output besides the joints: CoM target [m] of (21)-(22) and the IK status (1/0)
COM_COMMAND_LAYOUT = LabelledLayout(("t", "com_x", "com_y", "com_z", "ik_ok"))
#: MuJoCo ground truth (evaluation only): CoM [m], CoM velocity [m/s], pelvis position [m] and
#: quaternion (w, x, y, z), fallen flag (pelvis below fall_height or a non-foot floor contact)
GROUND_TRUTH_LAYOUT = LabelledLayout((
    "t", "com_x", "com_y", "com_z", "com_vel_x", "com_vel_y", "com_vel_z",
    "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz", "fallen"))


def tick_of_seconds(t: float) -> int:
    """Tick index of a sim time ``t`` [s] that came from :func:`stamp_to_seconds`."""
    return int(round(t / (TICK_NS * 1e-9)))


# --- footstep plan: std_msgs/String holding the plan YAML (latched) ---------------------------

def plan_to_msg(plan: FootstepPlan) -> String:
    """The plan as YAML text (format of ``cp_walking.footsteps``)."""
    return String(data=dump_plan(plan))


def plan_from_msg(msg: String) -> FootstepPlan:
    """Parse and validate; raises PlanError / yaml.YAMLError on a malformed plan."""
    import yaml

    return plan_from_dict(yaml.safe_load(msg.data))


# --- sensors ------------------------------------------------------------------------------------

class SensorMessages:
    """Preallocated sensor messages of one tick (the sim bridge fills and publishes them)."""

    def __init__(self, joint_names: Sequence[str]) -> None:
        self.joint_states = JointState(name=list(joint_names))
        self.imu = Imu()
        self.imu.header.frame_id = IMU_FRAME
        # covariances stay all zero: "unknown" in sensor_msgs/Imu
        self.wrench = {s: WrenchStamped() for s in ("left", "right")}
        for s, m in self.wrench.items():
            m.header.frame_id = FT_FRAME[s]

    def fill(self, tick: int, frame: SensorFrame, effort: np.ndarray) -> None:
        """Copy ``frame`` (and joint efforts [N m]) into the messages, stamped tick ``tick``."""
        stamp = ns_to_time(tick * TICK_NS)
        js = self.joint_states
        js.header.stamp = stamp
        js.position = frame.q.tolist()
        js.velocity = frame.dq.tolist()
        js.effort = effort.tolist()
        imu = self.imu
        imu.header.stamp = stamp
        w, x, y, z = (float(v) for v in frame.imu_quat)
        o = imu.orientation
        o.w, o.x, o.y, o.z = w, x, y, z
        g, a = imu.angular_velocity, imu.linear_acceleration
        g.x, g.y, g.z = (float(v) for v in frame.imu_gyro)
        a.x, a.y, a.z = (float(v) for v in frame.imu_acc)
        for side, force, torque in (("left", frame.left_force, frame.left_torque),
                                    ("right", frame.right_force, frame.right_torque)):
            m = self.wrench[side]
            m.header.stamp = stamp
            f, t = m.wrench.force, m.wrench.torque
            f.x, f.y, f.z = (float(v) for v in force)
            t.x, t.y, t.z = (float(v) for v in torque)


def stamp_tick(msg: JointState | Imu | WrenchStamped) -> int:
    """Tick of a sensor message's header stamp (floor of ns / TICK_NS)."""
    return time_to_ns(msg.header.stamp) // TICK_NS


def _v3(v: object) -> np.ndarray:
    return np.array((v.x, v.y, v.z))  # type: ignore[attr-defined]


def frame_from_msgs(js: JointState, imu: Imu, left: WrenchStamped, right: WrenchStamped,
                    order: np.ndarray) -> SensorFrame:
    """SensorFrame of one tick; ``order`` maps JointState entries to ``JOINT_NAMES`` order.

    Time [s] = ``stamp_to_seconds`` of the joint state stamp. Raises ValueError on a length
    mismatch; NaN/inf are left for :meth:`SensorFrame.check`.
    """
    q = np.asarray(js.position, dtype=float)
    dq = np.asarray(js.velocity, dtype=float)
    n = len(order)
    if q.shape != (n,) or dq.shape != (n,):
        raise ValueError(f"/joint_states has {q.size} positions and {dq.size} velocities, "
                         f"expected {n} each")
    o = imu.orientation
    return SensorFrame(
        t=stamp_to_seconds(time_to_ns(js.header.stamp)), q=q[order], dq=dq[order],
        imu_quat=np.array((o.w, o.x, o.y, o.z)), imu_gyro=_v3(imu.angular_velocity),
        imu_acc=_v3(imu.linear_acceleration),
        left_force=_v3(left.wrench.force), left_torque=_v3(left.wrench.torque),
        right_force=_v3(right.wrench.force), right_torque=_v3(right.wrench.torque))


def joint_order(names: Sequence[str], expected: Sequence[str]) -> np.ndarray:
    """Index array ``idx`` with ``names[idx[i]] == expected[i]``.

    ValueError if ``names`` is not a permutation of ``expected``.
    """
    names = list(names)
    if sorted(names) != sorted(expected) or len(set(names)) != len(names):
        raise ValueError(f"joint names {names} are not a permutation of {list(expected)}")
    return np.array([names.index(n) for n in expected])


# --- joint command ------------------------------------------------------------

def command_msg(msg: Float64MultiArray, tick: int, q: np.ndarray) -> Float64MultiArray:
    """Fill the joint position command [rad] answering tick ``tick`` (label ``tick=<k>``)."""
    msg.layout.dim = [MultiArrayDimension(label=f"tick={tick}", size=len(q), stride=len(q))]
    msg.data = q
    return msg


def command_tick(msg: Float64MultiArray) -> int | None:
    """The tick a command answers, or None when the label carries none (a foreign publisher)."""
    dims = msg.layout.dim
    if not dims or not dims[0].label.startswith("tick="):
        return None
    try:
        return int(dims[0].label[5:])
    except ValueError:
        return None
