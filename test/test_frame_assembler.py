"""The estimator's frame assembler: messages keyed by tick, each checked on its own, so a
foreign or broken message never costs the real tick (issue 11)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from cp_walking.core.model.robot_model import JOINT_NAMES
from cp_walking.ros import cdr
from cp_walking.ros import messages as M
from sim_bridge.physics import BipedSim
from sim_bridge.sensor_frame import read_sensor_frame

KINDS = M.RawSensorFrameAssembler.KINDS


@pytest.fixture(scope="module")
def ticks() -> dict[int, dict[str, bytes]]:
    """The four serialized messages of ticks 0..199 of a standing robot."""
    sim = BipedSim()
    sim.reset(np.array([0.0, 0.0, -0.4, 0.75, -0.35, 0.0] * 2))
    msgs = M.SensorMessages(JOINT_NAMES)
    out = {}
    for t in range(200):
        msgs.fill(t, read_sensor_frame(sim, t * 1e-3), sim.joint_efforts())
        out[t] = dict(zip(KINDS, (serialize_message(m) for m in (
            msgs.joint_states, msgs.imu, msgs.wrench["left"], msgs.wrench["right"])),
            strict=True))
    return out


def _wrench(tick: int, fz: float) -> bytes:
    from geometry_msgs.msg import WrenchStamped

    from cp_walking.ros.stamps import ns_to_time

    w = WrenchStamped()
    w.header.stamp = ns_to_time(tick * 1_000_000)
    w.wrench.force.z = fz
    return serialize_message(w)


def _feed(asm: M.RawSensorFrameAssembler, msgs: dict[str, bytes]) -> int | None:
    done = None
    for kind in KINDS:
        r = asm.put(kind, msgs[kind])
        done = r if r is not None else done
    return done


def test_a_tick_completes_with_its_four_messages(ticks: dict) -> None:
    asm = M.RawSensorFrameAssembler(JOINT_NAMES)
    for t in range(3):
        assert _feed(asm, ticks[t]) == t
        assert asm.frame().t == pytest.approx(t * 1e-3)
    assert asm.put("imu", ticks[1]["imu"]) is None  # late: ignored


def test_a_bad_message_is_dropped_alone_and_the_real_one_completes(ticks: dict) -> None:
    asm = M.RawSensorFrameAssembler(JOINT_NAMES)
    with pytest.raises(ValueError, match="left: non-finite value"):
        asm.put("left", _wrench(0, math.nan))
    with pytest.raises(ValueError, match="not a whole tick"):
        asm.put("right", _wrench(0, 200.0)[:4] + _wrench(0, 200.0)[4:8]
                + (1234).to_bytes(4, "little") + _wrench(0, 200.0)[12:])
    assert _feed(asm, ticks[0]) == 0
    assert asm.frame().left_force[2] == cdr.decode_wrench(ticks[0]["left"])[1][2]


def test_a_second_message_is_dropped_and_a_repeat_ignored(ticks: dict) -> None:
    asm = M.RawSensorFrameAssembler(JOINT_NAMES)
    asm.put("left", ticks[0]["left"])
    assert asm.put("left", ticks[0]["left"]) is None  # the same bytes again: a re-send
    with pytest.raises(ValueError, match="a second message for tick 0 dropped"):
        asm.put("left", _wrench(0, 123.0))
    assert _feed(asm, ticks[0]) == 0  # the real left (filed first) completes the tick
    assert asm.frame().left_force[2] == cdr.decode_wrench(ticks[0]["left"])[1][2]


def test_a_future_stamp_is_tentative_and_replaced_by_the_real_one(ticks: dict) -> None:
    asm = M.RawSensorFrameAssembler(JOINT_NAMES)
    _feed(asm, ticks[0])
    asm.put("right", _wrench(150, 999.0))  # 150 ticks ahead of every other sensor
    with pytest.raises(ValueError, match="more than 1000 ticks ahead"):
        asm.put("right", _wrench(5000, 999.0))
    for t in range(1, 151):
        assert _feed(asm, ticks[t]) == t  # every tick completes, tick 150 with the real one
    assert asm.frame().right_force[2] != 999.0


def test_one_future_topic_does_not_make_the_others_stale(ticks: dict) -> None:
    asm = M.RawSensorFrameAssembler(JOINT_NAMES)
    _feed(asm, ticks[0])
    asm.put("right", _wrench(900, 1.0))
    assert asm.lagging(50) == {}
    for t in range(1, 80):  # the IMU stops
        for kind in ("joint_states", "left", "right"):
            asm.put(kind, ticks[t][kind])
    assert asm.lagging(50) == {"imu": 0}


def test_a_stalled_sensor_then_resumed_keeps_the_current_tick(ticks: dict) -> None:
    """Old partial ticks (the IMU was missing) fill the buffer; the tick being assembled when
    the IMU resumes is never the one dropped, whatever the other topics' delivery order."""
    asm = M.RawSensorFrameAssembler(JOINT_NAMES)
    _feed(asm, ticks[0])
    for t in range(1, 55):
        for kind in ("joint_states", "left", "right"):
            if kind == "joint_states" or t < 54:
                asm.put(kind, ticks[t][kind])
    for t in range(55, 63):
        asm.put("joint_states", ticks[t]["joint_states"])
    assert asm.put("joint_states", ticks[70]["joint_states"]) is None
    assert asm.put("imu", ticks[70]["imu"]) is None
    assert asm.put("left", ticks[70]["left"]) is None
    assert asm.put("right", ticks[70]["right"]) == 70


def test_after_a_stall_longer_than_the_horizon_the_sensors_resynchronise() -> None:
    """The node stalled (SIGSTOP) while the bridge went on: every sensor arrives more than
    MAX_AHEAD_TICKS past the last complete tick. One topic that far ahead is dropped as from
    the future; the whole set is the present, and ticks complete again within two ticks."""
    sim = BipedSim()
    sim.reset(np.array([0.0, 0.0, -0.4, 0.75, -0.35, 0.0] * 2))
    msgs = M.SensorMessages(JOINT_NAMES)

    def at(t: int) -> dict[str, bytes]:
        msgs.fill(t, read_sensor_frame(sim, t * 1e-3), sim.joint_efforts())
        return dict(zip(KINDS, (serialize_message(m) for m in (
            msgs.joint_states, msgs.imu, msgs.wrench["left"], msgs.wrench["right"])),
            strict=True))

    asm = M.RawSensorFrameAssembler(JOINT_NAMES)
    assert _feed(asm, at(5)) == 5
    far = 5 + M.RawSensorFrameAssembler.MAX_AHEAD_TICKS + 500
    with pytest.raises(M.MessageError, match="from the future"):
        asm.put("left", at(far)["left"])  # one topic alone: dropped
    done = [tick for t in range(far, far + 3) for tick in [_feed_lenient(asm, at(t))]
            if tick is not None]
    assert done and done[0] <= far + 1 and asm.last_tick == far + 2
    assert asm.frame().t == pytest.approx((far + 2) * 1e-3)


def _feed_lenient(asm: M.RawSensorFrameAssembler, msgs: dict[str, bytes]) -> int | None:
    """:func:`_feed`, the messages dropped while resynchronising skipped."""
    done = None
    for kind in KINDS:
        try:
            r = asm.put(kind, msgs[kind])
        except M.MessageError:
            continue
        done = r if r is not None else done
    return done
