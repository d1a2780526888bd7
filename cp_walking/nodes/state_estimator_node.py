"""``state_estimator`` node: the four sensor topics of one tick -> ``/cp_walking/state``.

Thin wrapper of :class:`cp_walking.state_estimation.StateEstimator` (CoM, CP (2), ZMP, F_z and
the moment terms of (13)). A tick is processed once all four messages with its stamp arrived;
a frame holding NaN/inf or of the wrong size is logged and dropped (no state for that tick).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from cp_walking.footsteps import FootstepPlan
from cp_walking.nodes.graph_node import GraphNode
from cp_walking.nodes.messages import (
    IMU,
    JOINT_STATES,
    STATE,
    STATE_LAYOUT,
    WRENCH,
    frame_from_msgs,
    joint_order,
    stamp_tick,
)
from cp_walking.nodes.ros_common import GRAPH_QOS, SENSOR_QOS, run_node
from cp_walking.nodes.stages import make_estimator
from cp_walking.robot_model import JOINT_NAMES, RobotModel
from cp_walking.state_estimation import STATE_ESTIMATOR_PARAMS, EstimationError
from cp_walking.validation import NonFiniteInputError

_KINDS = ("joint_states", "imu", "left", "right")


class StateEstimatorNode(GraphNode):
    """Synchronises the sensor messages by stamp and runs the estimator once per tick."""

    def __init__(self) -> None:
        super().__init__("state_estimator", STATE_ESTIMATOR_PARAMS)
        self._latest: dict[str, object] = {}
        self._last_tick = -1
        self._order: tuple[tuple[str, ...], np.ndarray] | None = None
        self._msg = Float64MultiArray()

    def on_plan(self, plan: FootstepPlan) -> None:
        self.estimator = make_estimator(RobotModel.load(), plan, self.params)
        self.pub = self.create_publisher(Float64MultiArray, STATE, GRAPH_QOS)
        for kind, mtype, topic in (("joint_states", JointState, JOINT_STATES), ("imu", Imu, IMU),
                                   ("left", WrenchStamped, WRENCH["left"]),
                                   ("right", WrenchStamped, WRENCH["right"])):
            self.create_subscription(mtype, topic, self._receiver(kind), SENSOR_QOS)

    def _receiver(self, kind: str):  # noqa: ANN202
        def cb(msg: object) -> None:
            self._latest[kind] = msg
            self._try_tick()
        return cb

    def _try_tick(self) -> None:
        if len(self._latest) < 4:
            return
        ticks = {stamp_tick(self._latest[k]) for k in _KINDS}  # type: ignore[arg-type]
        if len(ticks) != 1:
            return
        tick = ticks.pop()
        if tick <= self._last_tick:
            return
        self._last_tick = tick
        js, imu, left, right = (self._latest[k] for k in _KINDS)
        log = self.get_logger()
        try:
            names = tuple(js.name)  # type: ignore[attr-defined]
            if self._order is None or self._order[0] != names:
                self._order = (names, joint_order(names, JOINT_NAMES))
            frame = frame_from_msgs(js, imu, left, right, self._order[1])  # type: ignore[arg-type]
            frame.check()
            state = self.estimator.update(frame)
            self.pub.publish(STATE_LAYOUT.pack(state.to_array(), self._msg))
        except (NonFiniteInputError, EstimationError, ValueError) as exc:
            log.error(f"tick {tick}: sensor frame rejected, no state published: {exc}",
                      throttle_duration_sec=1.0)


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking state_estimator --ros-args --params-file config/cp_walking.yaml``."""
    run_node(StateEstimatorNode, args)


if __name__ == "__main__":
    main()
