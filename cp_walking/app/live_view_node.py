"""``live_view`` node: a Foxglove WebSocket server showing the walk live
(``ros2 run cp_walking live_view``; ``cp-walking launch --view`` starts it).

It subscribes to the joint states, the ground truth, the estimator's state, the CP command,
the plan and the fall report, and publishes to Foxglove at ``rate`` Hz (default 30) the
channels of :data:`CHANNELS`: the robot's MJCF geoms posed by forward kinematics, the body
frames, the footsteps, the CP, ZMP and CoM points, the support polygon, the CP-error time
series as JSON, and with a ``world`` file its terrain (:mod:`cp_walking.app.live_view`
builds them; ``cp-walking launch --view --world W.yaml`` gives the view the bridge's world).

It stays off the walk's hot path: a 1 kHz topic is subscribed only while a Foxglove client
subscribes to a channel that needs it, best effort, volatile and keep-last (depth 1; the state
8, to pair it with the CP command of the same tick), which the graph's reliable
transient-local publishers match and never wait for; messages are taken serialized
(``raw=True``) only when a frame is due (the loop never wakes per message), and only the
newest is decoded. A message that cannot be used (malformed, NaN/inf,
wrong joints) is skipped and logged (throttled per topic and fault); the view keeps its last
good picture. The base pose: the estimator's state carries no base pose, so the robot is
posed from ``/sim/ground_truth`` and the view says so (label above the robot, entity
metadata ``base_source``, channel metadata).
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from typing import Any

import foxglove
import numpy as np
from cp_walking_msgs.msg import CpCommand, CpState, Fall
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from foxglove.websocket import Capability, WebSocketServer
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cp_walking.app.live_view import (
    CP_ERROR_SCHEMA,
    RobotPoser,
    body_transforms,
    contact_of,
    cp_error_record,
    footstep_entities,
    load_model,
    point_entities,
    robot_entity,
    sole_half_extents,
    support_polygon_entity,
    support_polygon_points,
    terrain_entity,
)
from cp_walking.core.errors import CpWalkingError, ParameterError
from cp_walking.core.params import ParamSpec
from cp_walking.core.plan.footsteps import FootstepPlan
from cp_walking.core.sensors import TICK_NS
from cp_walking.core.state import CP_COMMAND_FIELDS, STATE_FIELDS
from cp_walking.core.state import GT as _G
from cp_walking.core.terrain.world import TerrainBox
from cp_walking.ros import cdr
from cp_walking.ros.loop import KeyedThrottle, LeanLoop, LoopNode
from cp_walking.ros.messages import (
    CP_COMMAND,
    CP_COMMAND_CODEC,
    FALL,
    GROUND_TRUTH,
    GROUND_TRUTH_LAYOUT,
    JOINT_STATES,
    STATE,
    STATE_CODEC,
    tick_of_seconds,
)
from cp_walking.ros.node_params import PLAN_LIMIT_PARAMS, ROBOT_PARAM, node_robot
from cp_walking.ros.parameters import declare_parameters
from cp_walking.ros.plan_input import CONTROLLER as CP_CONTROLLER
from cp_walking.ros.plan_input import PlanInput
from cp_walking.ros.process import run_node
from cp_walking.ros.qos import LATCHED_QOS, REVISIONS_QOS

NODE_NAME = "live_view"
DEFAULT_PORT = 8765
LIVE_VIEW_PARAMS = (
    ParamSpec("port", "int", "TCP port of the Foxglove WebSocket server (0 = any free port, "
              "logged)", 0, 65535, default=DEFAULT_PORT),
    ParamSpec("host", "str", "address the server binds to (0.0.0.0 = every interface)",
              default="127.0.0.1"),
    ParamSpec("rate", "float", "frames per second sent to Foxglove [Hz]; the 1 kHz topics are "
              "sampled at this rate", 1.0, 200.0, default=30.0),
    ParamSpec("footsteps_period", "float", "the plan's footprints (and the terrain) are "
              "re-sent at least this often, for clients that connect later [s]", 0.1, 60.0,
              default=1.0),
    ParamSpec("world", "str", "world file whose terrain the view draws on /terrain (the sim "
              "bridge's `world`); empty = the flat floor, no /terrain channel", default=""),
)
#: Foxglove channel topics (the WebSocket's, not ROS topics) -> what they carry
CHANNELS = {
    "/robot": "foxglove.SceneUpdate: the MJCF geoms (boxes, capsules as a cylinder and two "
              "spheres), posed from /joint_states and the base pose, labelled with its source",
    "/transforms": "foxglove.FrameTransforms: world -> every MJCF body",
    "/footsteps": "foxglove.SceneUpdate: the plan's footprints, numbered; the step being "
                  "walked highlighted",
    "/capture_point": "foxglove.SceneUpdate: CP (estimated), xi_d, xi_target, ZMP (measured, "
                      "desired, projected), CoM with its ground projection",
    "/support_polygon": "foxglove.SceneUpdate: hull of the soles in contact (estimator)",
    "/cp_error": "JSON cp_walking.CpError: t, cp_error_x/y/norm, cp, xi_d, xi_target, zmp, "
                 "zmp_desired, zmp_projected, com, gait_phase, gait_step, contact",
    "/terrain": "foxglove.SceneUpdate: the world file's terrain boxes (only with the `world` "
                "parameter)",
}
#: the estimator publishes no base pose: the robot is posed from the simulator's
BASE_SOURCE = GROUND_TRUTH
#: 1 kHz topics: best effort, volatile, newest only. The publishers (GRAPH_QOS,
#: SENSOR_PUB_QOS: reliable, transient local) match it and never wait for this reader.
VIEW_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
#: the state keeps a few ticks, so that the CP command's tick finds its state row
STATE_VIEW_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=8,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
_S = {n: i for i, n in enumerate(STATE_FIELDS)}
_C = {n: i for i, n in enumerate(CP_COMMAND_FIELDS)}
#: view-side failure classes: bad input is logged and skipped, anything else is a bug
BAD_INPUT = (CpWalkingError, ValueError, IndexError)


class LiveViewNode(LoopNode):
    """Samples the graph's topics at :attr:`rate` Hz and publishes Foxglove scene messages.

    Its loop (:meth:`run`) sleeps until the next frame, takes what arrived (serialized), and
    sends a frame; it never wakes per message.
    """

    def __init__(self, **kwargs: Any) -> None:
        """``kwargs`` go to rclpy's Node (a context, parameter overrides: tests)."""
        super().__init__(NODE_NAME, **kwargs)
        self.params: dict[str, Any] = declare_parameters(
            self, (*LIVE_VIEW_PARAMS, ROBOT_PARAM, *PLAN_LIMIT_PARAMS))
        self.robot = node_robot(NODE_NAME, self.params)
        self.rate = float(self.params["rate"])
        self.poser = RobotPoser(load_model(self.robot.model_path))
        self.half_l, self.half_w = sole_half_extents(self.poser.model, self.robot)
        self.terrain = terrain_boxes(self.params["world"])
        self._terrain_due = 0.0
        self._drops = KeyedThrottle(self, period=2.0)
        self._raw: dict[str, bytes | None] = {"joints": None, "gt": None, "cp": None}
        self._states: list[bytes] = []  # serialized state messages since the last frame
        self._rows: dict[int, np.ndarray] = {}  # tick -> state row (the last few)
        self.plan: FootstepPlan | None = None
        self.plan_revision = 0  # the revision of ``plan`` (step adjustments: > 0)
        self.fall: str = ""
        self._last = {"robot": -1, "error": -1, "points": -1}  # newest tick sent per kind
        self._footsteps_due = 0.0
        self._footsteps_step = -2
        self.frames = 0  # frames in which something was sent
        self.server: WebSocketServer | None = None
        try:
            self.server = foxglove.start_server(
                name="cp_walking live_view", host=self.params["host"],
                port=self.params["port"], capabilities=[Capability.Time])
        except RuntimeError as exc:  # the port is taken, the host is not ours
            raise ParameterError(f"node '{NODE_NAME}': cannot serve on "
                                 f"{self.params['host']}:{self.params['port']}: {exc}") from None
        meta = {"base_source": BASE_SOURCE, "frame": "world", "time": "sim time"}
        self.ch_robot = SceneUpdateChannel("/robot", metadata=meta)
        self.ch_tf = FrameTransformsChannel("/transforms", metadata=meta)
        self.ch_steps = SceneUpdateChannel("/footsteps")
        self.ch_points = SceneUpdateChannel("/capture_point")
        self.ch_polygon = SceneUpdateChannel("/support_polygon")
        self.ch_terrain = SceneUpdateChannel("/terrain") if self.terrain is not None else None
        self.ch_error = foxglove.Channel(
            "/cp_error", message_encoding="json",
            schema=foxglove.Schema(name="cp_walking.CpError", encoding="jsonschema",
                                   data=foxglove_json(CP_ERROR_SCHEMA)))
        #: the 1 kHz inputs: (type, topic, QoS, callback); each is subscribed only while a
        #: Foxglove client subscribes to a channel that needs it (:meth:`_subscribe`)
        self._inputs: dict[str, tuple[Any, str, QoSProfile, Callable[[bytes], None]]] = {
            "joints": (JointState, JOINT_STATES, VIEW_QOS, self._keep("joints")),
            "gt": (Float64MultiArray, GROUND_TRUTH, VIEW_QOS, self._keep("gt")),
            "cp": (CpCommand, CP_COMMAND, VIEW_QOS, self._keep("cp")),
            "state": (CpState, STATE, STATE_VIEW_QOS, self._states.append)}
        self._subs: dict[str, Subscription] = {}
        self.plan_input = PlanInput(self, REVISIONS_QOS, self.params, self._on_plan)
        self.guarded_subscription(Fall, FALL, self._on_fall, LATCHED_QOS, [CP_CONTROLLER],
                                  "fall report")
        self.lean = LeanLoop(self, timeout_sec=0.1)
        self.lean.rebuild()
        self.get_logger().info(
            f"Foxglove WebSocket server on ws://{self.params['host']}:{self.server.port} "
            f"({self.rate:g} Hz; base pose from {BASE_SOURCE})")

    # --- input ----------------------------------------------------------------------------

    def _keep(self, key: str) -> Callable[[bytes], None]:
        def cb(raw: bytes) -> None:
            self._raw[key] = raw
        return cb

    def _on_plan(self, revision: int, plan: FootstepPlan) -> None:
        # the newest revision is shown (the planner re-publishes revision 0 every second)
        if revision >= self.plan_revision and plan != self.plan:
            self.plan, self.plan_revision = plan, revision
            self._footsteps_due = 0.0

    def _on_fall(self, raw: bytes, _origin: object) -> None:
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(raw, Fall)
        self.fall = (f"fallen at tick {msg.tick} ({msg.criterion} {msg.value:.4g}, limit "
                     f"{msg.threshold:g})")

    def _drop(self, topic: str, text: str) -> None:
        """Log a skipped input, throttled per topic and kind of fault (digits removed)."""
        line = text if text.startswith(topic) else f"{topic}: {text}"
        self._drops.error(topic + re.sub(r"[-+\d.]+", "", text)[:60], f"{line}; skipped")

    def _needed(self) -> set[str]:
        """The 1 kHz inputs the channels with a subscribed client need."""
        need: set[str] = set()
        if self.ch_robot.has_sinks() or self.ch_tf.has_sinks():
            need |= {"joints", "gt"}
        if self.ch_error.has_sinks() or self.ch_points.has_sinks() \
                or self.ch_polygon.has_sinks():
            need |= {"state", "cp"}
        if self.ch_steps.has_sinks():
            need.add("cp")  # the step being walked
        return need

    def _subscribe(self, need: set[str]) -> None:
        """Subscribe to the inputs in ``need``, unsubscribe from the others: nobody watching,
        the view costs the graph nothing but its latched plan and fall subscriptions."""
        if need == set(self._subs):
            return
        for key in need - set(self._subs):
            mtype, topic, qos, cb = self._inputs[key]
            self._subs[key] = self.create_subscription(mtype, topic, cb, qos, raw=True)
        for key in set(self._subs) - need:
            self.destroy_subscription(self._subs.pop(key))
            if key in self._raw:
                self._raw[key] = None
        self.lean.rebuild()
        self.get_logger().info("subscribed to " + (", ".join(
            sorted(self._inputs[k][1] for k in self._subs)) or "no 1 kHz topic"))

    def _take(self) -> None:
        """Take every message that arrived since the last frame (a bounded number)."""
        for _ in range(16):
            if not self.lean.spin_once(0):
                break

    # --- output ---------------------------------------------------------------------------

    def frame(self) -> None:
        """Send one frame: whatever new input a subscribed channel needs."""
        self._subscribe(self._needed())
        self._take()
        newest = -1
        if self.ch_robot.has_sinks() or self.ch_tf.has_sinks():
            newest = max(newest, self._robot())
        states, self._states[:] = list(self._states), []
        need_state = (self.ch_error.has_sinks() or self.ch_points.has_sinks()
                      or self.ch_polygon.has_sinks())
        if need_state:
            for raw in states:
                try:
                    row = STATE_CODEC.unpack_raw(raw, STATE)
                except BAD_INPUT as exc:
                    self._drop(STATE, str(exc))
                    continue
                self._rows[tick_of_seconds(float(row[0]))] = row
            for k in sorted(self._rows)[:-16]:
                del self._rows[k]
            newest = max(newest, self._state_channels())
        if self.plan is not None and self.ch_steps.has_sinks():
            self._footsteps(newest)
        self._terrain(newest)
        if newest >= 0 and self.server is not None:
            self.server.broadcast_time(newest * TICK_NS)
            self.frames += 1

    def _robot(self) -> int:
        """The posed robot and the body frames; the tick sent, or -1."""
        js, gt = self._raw["joints"], self._raw["gt"]
        if js is None or gt is None:
            return -1
        try:
            g = GROUND_TRUTH_LAYOUT.unpack_raw(gt, GROUND_TRUTH)
        except BAD_INPUT as exc:
            self._drop(GROUND_TRUTH, str(exc))
            return -1
        tick = tick_of_seconds(float(g[_G["t"]]))
        if tick == self._last["robot"]:
            return -1
        try:
            span = cdr.joint_names_span(js)
            names = cdr.decode_joint_names(js, span)
            q = cdr.decode_joint_state(js, span[1])[0]
            self.poser.pose(names, q, g[[_G["base_x"], _G["base_y"], _G["base_z"]]],
                            g[[_G["base_qw"], _G["base_qx"], _G["base_qy"], _G["base_qz"]]])
        except BAD_INPUT as exc:
            self._drop(JOINT_STATES, str(exc))
            return -1
        self._last["robot"] = tick
        ns = tick * TICK_NS
        note = self.fall or ("fallen (ground truth)" if g[_G["fallen"]] > 0.5 else "")
        base = g[[_G["base_x"], _G["base_y"], _G["base_z"]]]
        self.ch_robot.log(robot_entity(ns, self.poser.primitives(), BASE_SOURCE,
                                       (base[0], base[1], base[2] + 0.75), note), log_time=ns)
        self.ch_tf.log(body_transforms(ns, self.poser.body_frames()), log_time=ns)
        return tick

    def _command(self) -> np.ndarray | None:
        raw = self._raw["cp"]
        if raw is None:
            return None
        try:
            return CP_COMMAND_CODEC.unpack_raw(raw, CP_COMMAND)
        except BAD_INPUT as exc:
            self._drop(CP_COMMAND, str(exc))
            self._raw["cp"] = None
            return None

    def _state_channels(self) -> int:
        """CP error, points and support polygon from the newest state (and the CP command of
        its tick when there is one); the newest tick sent, or -1."""
        if not self._rows:
            return -1
        tick = max(self._rows)
        cmd = self._command()
        cmd_tick = -1 if cmd is None else tick_of_seconds(float(cmd[_C["t"]]))
        sent = -1
        if cmd is not None and cmd_tick in self._rows and cmd_tick != self._last["error"]:
            try:
                row = cp_error_record(self._rows[cmd_tick], cmd)
            except BAD_INPUT as exc:
                self._drop(CP_COMMAND, str(exc))
            else:
                self._last["error"] = cmd_tick
                self.ch_error.log(row, log_time=cmd_tick * TICK_NS)
                sent = cmd_tick
        if tick == self._last["points"]:
            return sent
        self._last["points"] = tick
        s, ns = self._rows[tick], tick * TICK_NS
        feet = s[_S["left_foot_0"]:_S["left_foot_3"] + 1], \
            s[_S["right_foot_0"]:_S["right_foot_3"] + 1]
        try:
            verts = support_polygon_points(contact_of(float(s[_S["contact"]])), *feet,
                                           self.half_l, self.half_w)
        except BAD_INPUT as exc:
            self._drop(STATE, str(exc))
            return sent
        ground = float(verts[:, 2].min()) if len(verts) else float(min(feet[0][2], feet[1][2]))
        points = {"cp": (s[_S["cp_0"]], s[_S["cp_1"]]), "zmp": (s[_S["zmp_0"]], s[_S["zmp_1"]])}
        if cmd is not None and abs(cmd_tick - tick) <= 1:
            for name in ("xi_d", "xi_target", "zmp_desired", "zmp_projected"):
                points[name] = (cmd[_C[f"{name}_0"]], cmd[_C[f"{name}_1"]])
        self.ch_points.log(point_entities(ns, {k: (float(x), float(y))
                                               for k, (x, y) in points.items()}, ground,
                                          s[_S["com_0"]:_S["com_2"] + 1]), log_time=ns)
        self.ch_polygon.log(support_polygon_entity(ns, verts), log_time=ns)
        return max(sent, tick)

    def _footsteps(self, newest: int) -> None:
        """The footprints: when the step being walked changes, and every footsteps_period."""
        assert self.plan is not None
        cmd = self._command()
        step = -1 if cmd is None else int(cmd[_C["gait_step"]])
        now = time.monotonic()
        if step == self._footsteps_step and now < self._footsteps_due:
            return
        self._footsteps_step, self._footsteps_due = step, now + self.params["footsteps_period"]
        ns = max(newest, 0) * TICK_NS
        self.ch_steps.log(footstep_entities(ns, self.plan, self.half_l, self.half_w, step),
                          log_time=ns)

    def _terrain(self, newest: int) -> None:
        """The terrain boxes, every footsteps_period while a client subscribes (they never
        change)."""
        if self.ch_terrain is None or self.terrain is None or not self.ch_terrain.has_sinks():
            return
        now = time.monotonic()
        if now < self._terrain_due:
            return
        self._terrain_due = now + self.params["footsteps_period"]
        ns = max(newest, 0) * TICK_NS
        self.ch_terrain.log(terrain_entity(ns, self.terrain), log_time=ns)

    # --- loop -----------------------------------------------------------------------------

    def run(self) -> None:
        """One frame every 1 / rate s until a stop is requested (a late frame is not made
        up: the next one is a period later)."""
        period = 1.0 / self.rate
        due = time.monotonic()
        while not self.stop_requested and self.context.ok():
            wait = due - time.monotonic()
            if wait > 0 and self._stop.wait(wait):
                break
            due = max(due + period, time.monotonic())
            self.frame()

    def destroy_node(self) -> None:
        """Stop the Foxglove server (its clients see the connection close), then the node."""
        if self.server is not None:
            self.server.stop()
            self.server = None
        self.get_logger().info(f"live view stopped after {self.frames} frames")
        super().destroy_node()


def terrain_boxes(world: str) -> list[TerrainBox] | None:
    """The boxes of the ``world`` parameter's file (None: empty, the flat floor);
    ParameterError naming the parameter and the file's fault."""
    if not world:
        return None
    from cp_walking.core.terrain.world import WorldError, load_world

    try:
        return load_world(world).boxes()
    except (WorldError, OSError) as exc:
        raise ParameterError(f"node '{NODE_NAME}': parameter 'world' = {world!r}: "
                             f"{exc}") from None


def foxglove_json(schema: dict[str, Any]) -> bytes:
    """A JSON schema as the bytes a Foxglove ``Schema`` carries."""
    import json

    return json.dumps(schema).encode()


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking live_view [--ros-args -p port:=8765 -p rate:=30.0]``."""
    run_node(LiveViewNode, args)


if __name__ == "__main__":
    main()
