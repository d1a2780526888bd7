"""``state_estimator`` node: the four sensor topics of one tick -> ``/cp_walking/state``.

Thin wrapper of :class:`cp_walking.core.estimation.state_estimation.StateEstimator` (CoM, CP (2),
ZMP, F_z and
the moment terms of (13)). A tick is processed once all four messages with its stamp arrived;
a message that cannot be used (NaN/inf, wrong size, foreign or far-future stamp, a second one
for the same tick) is logged by topic and dropped alone, so the tick still completes with the
real message (:class:`RawSensorFrameAssembler`). A sensor topic that stops while the others go
on (``STALE_TICKS`` of their messages without a complete tick) is logged by name. A fall is the
CP controller's to detect (it carries the IMU tilt in the state): the estimator goes on
publishing the state.
"""

from __future__ import annotations

import re

import numpy as np
from cp_walking_msgs.msg import CpState
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import Imu, JointState

from cp_walking.core.control_rate import control_period, is_control_tick
from cp_walking.core.errors import CpWalkingError
from cp_walking.core.estimation.state_estimation import STATE_ESTIMATOR_PARAMS
from cp_walking.core.pipeline import make_estimator
from cp_walking.core.plan.footsteps import FootstepPlan
from cp_walking.ros.loop import KeyedThrottle
from cp_walking.ros.messages import (
    IMU,
    JOINT_STATES,
    STATE,
    STATE_CODEC,
    WRENCH,
    RawSensorFrameAssembler,
)
from cp_walking.ros.node_params import SENSOR_RELIABILITY_PARAM
from cp_walking.ros.nodes.graph_node import GraphNode
from cp_walking.ros.process import run_node
from cp_walking.ros.qos import GRAPH_QOS, SENSOR_BEST_EFFORT_QOS, SENSOR_QOS

STALE_TICKS = 50  # ticks the other sensors run ahead without a complete tick: the silent named
_TOPICS = {"joint_states": JOINT_STATES, "imu": IMU, "left": WRENCH["left"],
           "right": WRENCH["right"]}


class StateEstimatorNode(GraphNode):
    """Synchronises the sensor messages by stamp and runs the estimator once per tick.

    Hot path: the sensor topics are taken serialized (``raw=True``) and decoded with numpy
    (:class:`RawSensorFrameAssembler`); the state is published as bytes.
    """

    #: every queued sensor message is filed (conflating to the newest per topic would let a
    #: foreign message that arrived last discard the tick's real one); the estimator then runs
    #: only the newest complete tick of each wake-up (:meth:`after_dispatch`)
    conflatable = False

    def __init__(self) -> None:
        super().__init__("state_estimator", (*STATE_ESTIMATOR_PARAMS, SENSOR_RELIABILITY_PARAM))
        self._frames = RawSensorFrameAssembler(self.robot.joints)
        self._period = control_period(self.params["control_rate"])
        self._pending: int | None = None  # newest complete tick not yet run
        self._drops = KeyedThrottle(self)
        self._enc = STATE_CODEC.encoder()
        self._state = np.empty(len(STATE_CODEC.names))

    def on_plan(self, plan: FootstepPlan) -> None:
        self.estimator = make_estimator(self.robot_model, plan, self.params)
        self.pub = self.create_publisher(CpState, STATE, GRAPH_QOS)
        qos = SENSOR_QOS if self.params["sensor_reliability"] == "reliable" \
            else SENSOR_BEST_EFFORT_QOS
        for kind, mtype, topic in (("joint_states", JointState, JOINT_STATES), ("imu", Imu, IMU),
                                   ("left", WrenchStamped, WRENCH["left"]),
                                   ("right", WrenchStamped, WRENCH["right"])):
            self.create_subscription(mtype, topic, self._receiver(kind), qos, raw=True)

    def _receiver(self, kind: str):  # noqa: ANN202
        put, topic = self._frames.put, self.resolve_topic_name(_TOPICS[kind])  # as logged

        def cb(raw: bytes) -> None:
            try:
                tick = put(kind, raw)
            except CpWalkingError as exc:
                text = str(exc)  # throttled per topic and kind of fault (digits removed)
                self._drops.error(topic + re.sub(r"[-\d.]+", "", text)[:60], f"{topic}: {text}")
                return
            if tick is not None:
                self._pending = tick
            elif (lag := self._frames.lagging(STALE_TICKS)):
                names = ", ".join(f"{self.resolve_topic_name(_TOPICS[k])} (last tick {t})"
                                  for k, t in lag.items())
                self.get_logger().error(
                    f"stale sensor: no complete tick since tick {self._frames.last_tick}, "
                    f"the other sensors are {STALE_TICKS} or more ticks ahead: {names}",
                    throttle_duration_sec=1.0)
        return cb

    def after_dispatch(self) -> None:
        """Run the newest tick completed by the messages just dispatched (in real time, a
        backlog of several ticks is skipped to its newest, as a conflating loop would)."""
        if self._pending is not None:
            tick, self._pending = self._pending, None
            self._tick(tick)

    def _tick(self, tick: int) -> None:
        if not is_control_tick(tick, self._period):  # control_rate below the physics rate
            return
        try:
            state = self.estimator.update(self._frames.frame())  # checks the frame first
            self.pub.publish(STATE_CODEC.pack_raw(state.to_array(self._state), self._enc))
        except CpWalkingError as exc:
            self.get_logger().error(f"tick {tick}: sensor frame rejected, no state published: "
                                    f"{exc}", throttle_duration_sec=1.0)


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking state_estimator --ros-args --params-file config/cp_walking.yaml``."""
    run_node(StateEstimatorNode, args)


if __name__ == "__main__":
    main()
