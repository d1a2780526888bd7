"""``zmp_admittance_controller`` node: state + CP command -> joint position commands.

Thin wrapper of :class:`cp_walking.core.control.whole_body_controller.WholeBodyStage`: the
position-based ZMP controller (21)-(22), the swing trajectory the gait state in the CP command
asks for, and the whole-body IK. (The node keeps the design card's name, after its main job,
the ZMP admittance; it is the whole-body stage.) Publishes
``/joint_position_controller/commands`` (reliable, in the order of the ``joints`` parameter,
``layout.dim[0].label = "tick=<k>"``) and ``/cp_walking/com_command`` (CoM target, IK status).
A non-finite joint vector is never published. A CP command that names a plan revision (a
step adjustment) not received yet waits for it on ``footstep_plan``; the stage switches to it
at that command's tick, as the CP controller did.
"""

from __future__ import annotations

import numpy as np
from cp_walking_msgs.msg import CpCommand as CpCommandMsg
from cp_walking_msgs.msg import CpState
from std_msgs.msg import Float64MultiArray

from cp_walking.core.control.whole_body_controller import WHOLE_BODY_PARAMS
from cp_walking.core.errors import CpWalkingError
from cp_walking.core.pipeline import make_whole_body
from cp_walking.core.plan.footsteps import FootstepPlan
from cp_walking.core.state import CpCommand, EstimatedState
from cp_walking.ros.cdr import encode_f64_array
from cp_walking.ros.messages import (
    COM_COMMAND,
    COM_COMMAND_LAYOUT,
    CP_COMMAND,
    CP_COMMAND_CODEC,
    JOINT_COMMANDS,
    STATE,
    STATE_CODEC,
    joint_order,
    tick_of_seconds,
)
from cp_walking.ros.node_params import JOINTS_PARAM, check_joints
from cp_walking.ros.nodes.graph_node import GraphNode
from cp_walking.ros.process import run_node
from cp_walking.ros.qos import GRAPH_QOS


class ZmpAdmittanceNode(GraphNode):
    """Runs the whole-body stage once both the state and the CP command of a tick arrived.

    Hot path: inputs are taken serialized, outputs published as bytes (the joint command first).
    """

    def __init__(self) -> None:
        super().__init__("zmp_admittance_controller", (*WHOLE_BODY_PARAMS, JOINTS_PARAM))
        check_joints("zmp_admittance_controller", self.params["joints"], self.robot)
        # command[i] = joint joints[i]; q is in the robot YAML's joint order
        self._out = joint_order(self.robot.joints, self.params["joints"])
        self._state: EstimatedState | None = None
        self._cmd: CpCommand | None = None
        self._last_tick = -1
        #: until the bridge's (volatile) command subscription is matched, the newest command
        #: waits here and is sent once it is (a volatile reader misses what came before)
        self._pending: bytes | None = None
        self._matched = False
        #: plan revisions received and not used yet, by number
        self._revisions: dict[int, FootstepPlan] = {}
        self._com_enc = COM_COMMAND_LAYOUT.encoder()
        self._com = np.empty(len(COM_COMMAND_LAYOUT.names))

    def on_plan(self, plan: FootstepPlan) -> None:
        self.stage, _ = make_whole_body(self.robot_model, plan, self.params)
        self.pub = self.create_publisher(Float64MultiArray, JOINT_COMMANDS, GRAPH_QOS)
        self.com_pub = self.create_publisher(Float64MultiArray, COM_COMMAND, GRAPH_QOS)
        self.create_subscription(CpState, STATE, self._on_state, GRAPH_QOS, raw=True)
        self.create_subscription(CpCommandMsg, CP_COMMAND, self._on_cmd, GRAPH_QOS,
                                 raw=True)

    def _on_state(self, raw: bytes) -> None:
        try:
            self._state = EstimatedState.from_array(STATE_CODEC.unpack_raw(raw, STATE))
        except CpWalkingError as exc:
            self.get_logger().error(f"state rejected: {exc}", throttle_duration_sec=1.0)
            return
        self._try_tick()

    def _on_cmd(self, raw: bytes) -> None:
        try:
            self._cmd = CpCommand.from_array(CP_COMMAND_CODEC.unpack_raw(raw, CP_COMMAND))
        except CpWalkingError as exc:
            self.get_logger().error(f"CP command rejected: {exc}", throttle_duration_sec=1.0)
            return
        self._try_tick()

    def on_plan_revision(self, revision: int, plan: FootstepPlan) -> None:
        if revision > self.stage.plan_revision:
            self._revisions[revision] = plan
            self._try_tick()

    def _try_tick(self) -> None:
        s, c = self._state, self._cmd
        if s is None or c is None or s.t != c.t:
            return
        tick = tick_of_seconds(s.t)
        if tick <= self._last_tick:
            return
        plan = None
        if c.plan_revision != self.stage.plan_revision:
            plan = self._revisions.get(c.plan_revision)
            if plan is None:  # its plan revision is on its way: this tick waits for it
                return
            self._revisions = {r: p for r, p in self._revisions.items() if r > c.plan_revision}
        self._last_tick = tick
        if self.live_pending:  # a live parameter set: from this tick on
            self.apply_live(tick)
        try:
            wb = self.stage.update(s, c, plan)
        except CpWalkingError as exc:
            self.get_logger().error(f"tick {tick}: whole-body update failed, no command: {exc}",
                                    throttle_duration_sec=1.0)
            return
        q = np.asarray(wb.joints, dtype=float)
        if q.shape != (len(self._out),) or not np.all(np.isfinite(q)):
            self.get_logger().error(f"tick {tick}: non-finite joint command withheld: "
                                    f"{q.tolist()}", throttle_duration_sec=1.0)
            return
        self._send(encode_f64_array(f"tick={tick}", q[self._out]))
        com, out = wb.com_target, self._com
        out[0], out[1:4], out[4] = s.t, com[:3], float(wb.ik_ok)
        self.com_pub.publish(COM_COMMAND_LAYOUT.pack_raw(out, self._com_enc))


    def _send(self, raw: bytes) -> None:
        if not self._matched:
            if self.pub.get_subscription_count() == 0:
                self._pending = raw
                return
            self._matched, self._pending = True, None
        self.pub.publish(raw)

    def on_idle(self) -> None:
        if self._pending is not None:
            self._send(self._pending)


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking zmp_admittance_controller --ros-args --params-file ...``."""
    run_node(ZmpAdmittanceNode, args)


if __name__ == "__main__":
    main()
