"""``state_estimator`` node: the four sensor topics of one tick -> ``/cp_walking/state``.

Thin wrapper of :class:`cp_walking.state_estimation.StateEstimator` (CoM, CP (2), ZMP, F_z and
the moment terms of (13)). A tick is processed once all four messages with its stamp arrived;
a frame holding NaN/inf or of the wrong size is logged and dropped (no state for that tick).
A sensor topic that stops while the others go on (no complete tick for ``STALE_TICKS`` ticks)
is logged by name.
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
    RawSensorFrameAssembler,
)
from cp_walking.nodes.ros_common import GRAPH_QOS, SENSOR_QOS, run_node
from cp_walking.nodes.stages import make_estimator
from cp_walking.robot_model import JOINT_NAMES, RobotModel
from cp_walking.sensors import TICK_NS
from cp_walking.state_estimation import STATE_ESTIMATOR_PARAMS, EstimationError
from cp_walking.validation import NonFiniteInputError

STALE_TICKS = 50  # ticks without a complete sensor tick before the lagging topics are named
_TOPICS = {"joint_states": JOINT_STATES, "imu": IMU, "left": WRENCH["left"],
           "right": WRENCH["right"]}


class StateEstimatorNode(GraphNode):
    """Synchronises the sensor messages by stamp and runs the estimator once per tick.

    Hot path: the sensor topics are taken serialized (``raw=True``) and decoded with numpy
    (:class:`RawSensorFrameAssembler`); the state is published as bytes.
    """

    def __init__(self) -> None:
        super().__init__("state_estimator", STATE_ESTIMATOR_PARAMS)
        self._frames = RawSensorFrameAssembler(JOINT_NAMES)
        self._last_tick = -1
        self._enc = STATE_LAYOUT.encoder()
        self._state = np.empty(len(STATE_LAYOUT.names))

    def on_plan(self, plan: FootstepPlan) -> None:
        self.estimator = make_estimator(RobotModel.load(), plan, self.params)
        self.pub = self.create_publisher(Float64MultiArray, STATE, GRAPH_QOS)
        for kind, mtype, topic in (("joint_states", JointState, JOINT_STATES), ("imu", Imu, IMU),
                                   ("left", WrenchStamped, WRENCH["left"]),
                                   ("right", WrenchStamped, WRENCH["right"])):
            self.create_subscription(mtype, topic, self._receiver(kind), SENSOR_QOS, raw=True)

    def _receiver(self, kind: str):  # noqa: ANN202
        put = self._frames.put

        def cb(raw: bytes) -> None:
            try:
                tick = put(kind, raw)
            except ValueError as exc:
                self.get_logger().error(f"{kind}: {exc}", throttle_duration_sec=1.0)
                return
            if tick is not None and tick > self._last_tick:
                self._tick(tick)
            elif tick is None and self._frames.newest_ns - self._last_tick * TICK_NS \
                    > STALE_TICKS * TICK_NS:
                self._report_stale()
        return cb

    def _report_stale(self) -> None:
        lag = self._frames.lagging(STALE_TICKS)
        if lag:
            newest = self._frames.newest_ns // TICK_NS
            names = ", ".join(f"{_TOPICS[k]} (last tick {t})" for k, t in lag.items())
            self.get_logger().error(f"stale sensor: no complete tick since tick "
                                    f"{self._last_tick}, the others are at tick {newest}: "
                                    f"{names}", throttle_duration_sec=1.0)

    def _tick(self, tick: int) -> None:
        self._last_tick = tick
        try:
            state = self.estimator.update(self._frames.frame())  # checks the frame first
            self.pub.publish(STATE_LAYOUT.pack_raw(state.to_array(self._state), self._enc))
        except (NonFiniteInputError, EstimationError, ValueError) as exc:
            self.get_logger().error(f"tick {tick}: sensor frame rejected, no state published: "
                                    f"{exc}", throttle_duration_sec=1.0)


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking state_estimator --ros-args --params-file config/cp_walking.yaml``."""
    run_node(StateEstimatorNode, args)


if __name__ == "__main__":
    main()
