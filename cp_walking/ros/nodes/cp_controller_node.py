"""``cp_controller`` node: ``/cp_walking/state`` -> ``/cp_walking/cp_command``.

Thin wrapper of :class:`cp_walking.core.control.cp_controller.CpControllerStage`: the gait
state machine, reference CP (9), target CP (10), CP law (5) or (17)-(18), Euclidean projection
onto the support polygon (section IV), and the fall detection from the sensors
(:mod:`cp_walking.core.control.fall_detection`): once it fires the gait state is FALLEN (the
CP commands go on, with that phase, so the whole-body stage commands its safe posture), the
node logs one error naming the criterion and the values, and says so once on
``/cp_walking/fall`` (latched, a ``cp_walking_msgs/Fall``: :func:`~cp_walking.ros.messages.
fall_to_msg`). A step adjustment's plan
revision goes out on ``footstep_plan`` (``revision`` > 0) at the tick it is decided; the CP
commands from the next tick on name it.
"""

from __future__ import annotations

import numpy as np
from cp_walking_msgs.msg import CpCommand, CpState, Fall
from cp_walking_msgs.msg import FootstepPlan as FootstepPlanMsg

from cp_walking.core.control.cp_controller import CP_CONTROLLER_PARAMS
from cp_walking.core.errors import CpWalkingError
from cp_walking.core.pipeline import make_cp_controller
from cp_walking.core.plan.footsteps import FootstepPlan
from cp_walking.core.state import EstimatedState
from cp_walking.ros.messages import (
    CP_COMMAND,
    CP_COMMAND_CODEC,
    FALL,
    FOOTSTEP_PLAN,
    STATE,
    STATE_CODEC,
    fall_to_msg,
    plan_to_msg,
    tick_of_seconds,
)
from cp_walking.ros.nodes.graph_node import GraphNode
from cp_walking.ros.process import run_node
from cp_walking.ros.qos import GRAPH_QOS, LATCHED_PUB_QOS, REVISIONS_QOS


class CpControllerNode(GraphNode):
    """One CP command per received state (taken and published serialized: hot path)."""

    def __init__(self) -> None:
        super().__init__("cp_controller", CP_CONTROLLER_PARAMS)
        self._enc = CP_COMMAND_CODEC.encoder()
        self._out = np.empty(len(CP_COMMAND_CODEC.names))
        self._fall_reported = False

    def on_plan(self, plan: FootstepPlan) -> None:
        self.stage = make_cp_controller(self.robot_model, plan, self.params)
        self.pub = self.create_publisher(CpCommand, CP_COMMAND, GRAPH_QOS)
        self.plan_pub = self.create_publisher(FootstepPlanMsg, FOOTSTEP_PLAN, REVISIONS_QOS)
        self._published_revision = 0
        self.create_subscription(CpState, STATE, self._on_state, GRAPH_QOS,
                                 raw=True)
        self.fall_pub = self.create_publisher(Fall, FALL, LATCHED_PUB_QOS)

    def _on_state(self, raw: bytes) -> None:
        try:
            state = EstimatedState.from_array(STATE_CODEC.unpack_raw(raw, STATE))
            if self.live_pending:  # a live parameter set: from this tick on
                self.apply_live(tick_of_seconds(state.t))
            cmd = self.stage.update(state)
            self.pub.publish(CP_COMMAND_CODEC.pack_raw(cmd.to_array(self._out), self._enc))
            if self.stage.revision != self._published_revision:
                self._publish_revisions()
        except CpWalkingError as exc:
            self.get_logger().error(f"state rejected, no CP command published: {exc}",
                                    throttle_duration_sec=1.0)
            return
        if self.stage.fall is not None and not self._fall_reported:
            self._fall_reported = True
            msg = fall_to_msg(self.stage.fall)
            self.fall_pub.publish(msg)
            self.get_logger().error(f"FALL detected from the sensors, tick={msg.tick}: "
                                    f"{msg.description}; gait state "
                                    "FALLEN: no more steps, the whole-body stage moves to "
                                    "its safe posture")


    def _publish_revisions(self) -> None:
        """Publish the plan revisions decided since the last one published (one per tick)."""
        for rev in self.stage.revisions[self._published_revision + 1:]:
            adj = rev.adjustment
            self.plan_pub.publish(plan_to_msg(rev.plan, round(rev.t * 1e9), rev.number))
            if adj is not None:
                self.get_logger().info(
                    f"t = {rev.t:.3f} s: step {adj.step} moved by ({adj.offset[0]:+.3f}, "
                    f"{adj.offset[1]:+.3f}) m{' (reach limit)' if adj.clamped else ''}: "
                    f"plan revision {rev.number}")
        self._published_revision = self.stage.revision


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking cp_controller --ros-args --params-file config/cp_walking.yaml``."""
    run_node(CpControllerNode, args)


if __name__ == "__main__":
    main()
