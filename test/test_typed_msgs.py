"""The typed interfaces of cp_walking_msgs: core record <-> message round trips, the byte-level
codec of the 1 kHz topics against rclpy's own serializer, the rejection of NaN and unknown codes
naming the field, the footstep plan message, the fall report, and bags of the new types read by
third-party readers (mcap_ros2, rosbags) with the schemas and hashes rosidl generates."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from cp_walking_msgs.msg import CpCommand as CpCommandMsg
from cp_walking_msgs.msg import CpState, Footstep
from cp_walking_msgs.msg import FootstepPlan as FootstepPlanMsg
from rclpy.serialization import deserialize_message, serialize_message

from cp_walking.core.control.fall_detection import FallCriterion, FallEvent
from cp_walking.core.errors import PlanError
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.com_height import ComHeightKnot
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.core.sensors import TICK_NS, stamp_to_seconds
from cp_walking.core.state import (
    CP_COMMAND_FIELDS,
    STATE_FIELDS,
    ContactState,
    CpCommand,
    EstimatedState,
    GaitPhase,
    GaitState,
    SwingStatus,
)
from cp_walking.ros import messages as M
from cp_walking.ros.bags.topics import GRAPH_TYPES, custom_msg_dir, msg_class, schema_of
from cp_walking.ros.errors import MessageError

RNG = np.random.default_rng(13)


def _state(tick: int = 1234) -> EstimatedState:
    r = RNG.normal
    return EstimatedState(
        t=stamp_to_seconds(tick * TICK_NS), com=r(size=3), com_vel=r(size=3), cp=r(size=2),
        omega=3.4, zmp=r(size=2), zmp_valid=True, force=r(size=3), z_ddot=-0.3,
        moment_terms=r(size=2), contact=ContactState.RIGHT, left_foot=r(size=4),
        right_foot=r(size=4), anchor_left=False, tilt=0.02)


def _cmd(tick: int = 777) -> CpCommand:
    r = RNG.normal
    return CpCommand(t=stamp_to_seconds(tick * TICK_NS), xi_d=r(size=2), xi_target=r(size=2),
                     zmp_desired=r(size=2), zmp_projected=r(size=2), projected=True, segment=5,
                     gait=GaitState(GaitPhase.SINGLE_SUPPORT, -1, ContactState.LEFT,
                                    SwingStatus.SWINGING, 0.375))


def _same(a: object, b: object) -> None:
    for name in a.__dataclass_fields__:  # type: ignore[attr-defined]
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            assert x.tobytes() == np.asarray(y, dtype=float).tobytes(), name  # bit for bit
        else:
            assert x == y, name


def test_state_round_trip_through_the_message_is_bit_exact() -> None:
    s = _state(1234)
    msg = M.state_to_msg(s)
    assert isinstance(msg, CpState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 234_000_000)
    assert msg.header.frame_id == M.WORLD_FRAME
    assert (msg.com.x, msg.com.y, msg.com.z) == tuple(s.com)
    assert (msg.cp.x, msg.cp.y, msg.cp.z) == (s.cp[0], s.cp[1], 0.0)
    assert (msg.moment_terms.x, msg.moment_terms.y) == tuple(s.moment_terms)
    assert (msg.left_foot.x, msg.left_foot.yaw) == (s.left_foot[0], s.left_foot[3])
    assert msg.contact == CpState.CONTACT_RIGHT and msg.zmp_valid and not msg.anchor_left
    _same(M.state_from_msg(msg), s)


def test_cp_command_round_trip_through_the_message_is_bit_exact() -> None:
    c = _cmd(777)
    msg = M.cp_command_to_msg(c)
    assert isinstance(msg, CpCommandMsg)
    assert msg.header.stamp.nanosec == 777 * TICK_NS
    assert (msg.xi_d.x, msg.xi_d.y, msg.zmp_projected.y) == (c.xi_d[0], c.xi_d[1],
                                                            c.zmp_projected[1])
    assert msg.gait_phase == CpCommandMsg.PHASE_SINGLE_SUPPORT
    assert msg.support == CpCommandMsg.SUPPORT_LEFT and msg.swing == CpCommandMsg.SWING_SWINGING
    assert (msg.gait_step, msg.segment, msg.projected, msg.swing_phase) == (-1, 5, True, 0.375)
    _same(M.cp_command_from_msg(msg), c)


def test_message_constants_are_the_core_codes() -> None:
    from cp_walking.core.state import CONTACT_CODES, PHASE_CODES, SWING_CODES

    for member, code in CONTACT_CODES.items():
        assert getattr(CpState, f"CONTACT_{member.name}") == code
        assert getattr(CpCommandMsg, f"SUPPORT_{member.name}") == code
    for member, code in PHASE_CODES.items():
        assert getattr(CpCommandMsg, f"PHASE_{member.name}") == code
    for member, code in SWING_CODES.items():
        assert getattr(CpCommandMsg, f"SWING_{member.name}") == code


@pytest.mark.parametrize("codec,record", [(M.STATE_CODEC, _state), (M.CP_COMMAND_CODEC, _cmd)])
def test_raw_codec_equals_rclpy_serialize_message(codec: M.RecordCodec, record: object) -> None:
    """The hot path's bytes are rclpy's bytes of the same message, and it decodes rclpy's bytes
    (of a message filled field by field, a foreign frame id) to the same row."""
    from cp_walking.ros.cdr import header_end

    row = record().to_array()  # type: ignore[operator]
    raw = codec.encoder().encode(row)
    msg = deserialize_message(raw, codec.msg_class)
    ref = bytes(serialize_message(msg))
    # byte for byte, but for the alignment padding after the header, which Fast CDR leaves
    # uninitialised (ours is zero)
    gap, off = header_end(raw)[1], codec.f64_offset(raw)
    assert len(ref) == len(raw) and ref[:gap] + ref[off:] == raw[:gap] + raw[off:]
    assert raw[gap:off] == bytes(off - gap)
    assert deserialize_message(ref, codec.msg_class) == msg
    other = copy.deepcopy(msg)
    other.header.frame_id = "odom_frame_of_another_length"
    assert codec.unpack_raw(serialize_message(other)).tobytes() == row.tobytes()
    assert codec.names == (STATE_FIELDS if codec is M.STATE_CODEC else CP_COMMAND_FIELDS)


def test_every_tick_stamp_gives_back_its_time_exactly() -> None:
    enc = M.STATE_CODEC.encoder()
    row = _state().to_array()
    for tick in (0, 1, 999, 1000, 1001, 123_456, 86_400_000 + 7):
        row[0] = stamp_to_seconds(tick * TICK_NS)
        raw = enc.encode(row)
        msg = deserialize_message(raw, CpState)
        assert M.time_to_ns(msg.header.stamp) == tick * TICK_NS
        assert M.STATE_CODEC.unpack_raw(raw)[0] == row[0]


def test_non_finite_values_are_rejected_naming_the_field() -> None:
    msg = M.state_to_msg(_state())
    msg.zmp.y = math.nan
    with pytest.raises(MessageError, match=r"state: non-finite field\(s\) CpState.zmp_1=nan"):
        M.STATE_CODEC.from_msg(msg, "state")
    row = _cmd().to_array()
    row[CP_COMMAND_FIELDS.index("swing_phase")] = math.inf
    with pytest.raises(MessageError, match=r"CpCommand.swing_phase=inf"):
        M.CP_COMMAND_CODEC.encoder().encode(row)
    row = _state().to_array()
    row[0] = -0.001
    with pytest.raises(MessageError, match="CpState.t = -0.001 is negative"):
        M.STATE_CODEC.encoder().encode(row)


def test_bad_enum_codes_are_rejected_naming_the_field() -> None:
    msg = M.state_to_msg(_state())
    msg.contact = 4
    with pytest.raises(MessageError, match=r"CpState.contact = 4 is not one of the codes"):
        M.state_from_msg(msg)
    cmd = M.cp_command_to_msg(_cmd())
    for field in ("gait_phase", "support", "swing"):
        bad = copy.deepcopy(cmd)
        setattr(bad, field, 200)
        with pytest.raises(MessageError, match=rf"CpCommand.{field} = 200 is not one"):
            M.cp_command_from_msg(bad)
    row = _state().to_array()
    row[STATE_FIELDS.index("contact")] = 2.5
    with pytest.raises(MessageError, match=r"pack: CpState.contact = 2.5"):
        M.STATE_CODEC.encoder().encode(row)
    raw = bytearray(M.STATE_CODEC.encoder().encode(_state().to_array()))
    raw[-3] = 2  # zmp_valid: a bool byte that is neither 0 nor 1
    with pytest.raises(MessageError, match=r"CpState.zmp_valid = 2"):
        M.STATE_CODEC.unpack_raw(bytes(raw))


def test_malformed_bytes_and_wrong_shapes_are_rejected() -> None:
    raw = M.CP_COMMAND_CODEC.encoder().encode(_cmd().to_array())
    with pytest.raises(MessageError, match="cp: malformed CpCommand"):
        M.CP_COMMAND_CODEC.unpack_raw(raw[:-5], "cp")
    with pytest.raises(MessageError, match="malformed CpState"):
        M.STATE_CODEC.unpack_raw(b"\x00\x01\x00\x00\x05")
    with pytest.raises(MessageError, match="expected 30 values"):
        M.STATE_CODEC.encoder().encode(np.zeros(3))


def _plans() -> list[Path]:
    return sorted(CONFIG_DIR.glob("*plan*.yaml")) + sorted((CONFIG_DIR / "suite").glob("*.yaml"))


def test_every_configured_plan_round_trips_through_the_plan_message() -> None:
    import dataclasses

    n = 0
    for path in _plans():
        try:
            plan = load_plan(path)
        except PlanError:
            continue  # a suite file that is not a plan file
        msg = M.plan_to_msg(plan, 5 * TICK_NS)
        assert isinstance(msg, FootstepPlanMsg) and msg.header.stamp.nanosec == 5 * TICK_NS
        assert [s.side for s in msg.steps] == [Footstep.LEFT if s.side == "left"
                                               else Footstep.RIGHT for s in plan.steps]
        back = deserialize_message(serialize_message(msg), FootstepPlanMsg)
        assert M.plan_from_msg(back) == plan, path
        n += 1
    assert n >= 3
    knots = dataclasses.replace(load_plan(CONFIG_DIR / "paper_plan.yaml"),
                                com_height=(ComHeightKnot(0.8, 0.0), ComHeightKnot(1.6, -0.04)))
    assert M.plan_from_msg(M.plan_to_msg(knots)) == knots


def test_a_bad_plan_message_is_rejected_naming_the_step_and_field() -> None:
    def fresh() -> FootstepPlanMsg:
        return M.plan_to_msg(load_plan(CONFIG_DIR / "paper_plan.yaml"))

    bad = fresh()
    bad.steps[2].x = math.nan
    with pytest.raises(PlanError, match="step 2 field 'x'"):
        M.plan_from_msg(bad)
    bad = fresh()
    bad.steps[1].side = 9
    with pytest.raises(PlanError, match="step 1 field 'side'"):
        M.plan_from_msg(bad)
    bad = fresh()
    bad.t_init = -1.0
    with pytest.raises(PlanError, match="t_init"):
        M.plan_from_msg(bad)


def test_graph_types_have_schemas_with_rosidl_hashes_and_classes() -> None:
    d = custom_msg_dir()
    assert d is not None
    for msgtype in set(GRAPH_TYPES.values()):
        text, rihs = schema_of(msgtype)
        assert text and rihs.startswith("RIHS01_")
        msg_class(msgtype)
        if msgtype.startswith("cp_walking_msgs/"):
            desc = json.loads((d / f"{msgtype.rsplit('/', 1)[1]}.json").read_text())
            assert desc["type_hashes"][0]["hash_string"] == rihs, msgtype
    text, _ = schema_of("cp_walking_msgs/msg/CpState")
    assert "MSG: cp_walking_msgs/SolePose" in text and "MSG: std_msgs/Header" in text


def test_a_bag_of_the_new_types_is_read_by_mcap_ros2_and_rosbags(tmp_path: Path) -> None:
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader

    from cp_walking.app.evaluation.bag_report import load_run  # noqa: F401  (importable)
    from cp_walking.ros.bags.reader import deserialize, iter_raw, open_bag
    from cp_walking.ros.bags.writer import BagWriter

    folder = tmp_path / "bag"
    w = BagWriter(folder)
    c_s = w.add_topic("/cp_walking/state", "cp_walking_msgs/msg/CpState")
    c_c = w.add_topic("/cp_walking/cp_command", "cp_walking_msgs/msg/CpCommand")
    c_p = w.add_topic("/cp_walking/footstep_plan", "cp_walking_msgs/msg/FootstepPlan")
    plan = load_plan(CONFIG_DIR / "paper_plan.yaml")
    w.write(c_p, 0, bytes(serialize_message(M.plan_to_msg(plan))))
    states, cmds = [_state(k) for k in range(5)], [_cmd(k) for k in range(5)]
    se, ce = M.STATE_CODEC.encoder(), M.CP_COMMAND_CODEC.encoder()
    for k in range(5):
        w.write(c_s, k * TICK_NS, se.encode(states[k].to_array()))
        w.write(c_c, k * TICK_NS, ce.encode(cmds[k].to_array()))
    w.close()

    mc = list(read_ros2_messages(str(next(folder.glob("*.mcap")))))
    assert len(mc) == 11
    got = [m.ros_msg for m in mc if m.channel.topic == "/cp_walking/state"]
    assert [g.cp.x for g in got] == [s.cp[0] for s in states]
    assert [g.contact for g in got] == [CpState.CONTACT_RIGHT] * 5
    pl = next(m.ros_msg for m in mc if m.channel.topic == "/cp_walking/footstep_plan")
    assert [s.x for s in pl.steps] == [s.x for s in plan.steps]

    with AnyReader([folder]) as r:
        by_topic: dict[str, list] = {}
        for conn, _, data in r.messages():
            by_topic.setdefault(conn.topic, []).append(r.deserialize(data, conn.msgtype))
    assert [m.xi_d.y for m in by_topic["/cp_walking/cp_command"]] == [c.xi_d[1] for c in cmds]
    assert [m.header.stamp.nanosec for m in by_topic["/cp_walking/state"]] == \
        [k * TICK_NS for k in range(5)]

    info = open_bag(folder)
    rows = [M.STATE_CODEC.unpack_raw(raw.data) for raw in iter_raw(info, ["/cp_walking/state"])]
    assert [r.tobytes() for r in rows] == [s.to_array().tobytes() for s in states]
    plan_raw = next(iter_raw(info, ["/cp_walking/footstep_plan"]))
    assert M.plan_from_msg(deserialize(plan_raw)) == plan


# --- the fall report: cp_walking_msgs/Fall ------------------------------------------------------


def _fall(tick: int = 3343) -> FallEvent:
    """A fall record as the detector makes it (every criterion, in its order)."""
    values = {FallCriterion.CAPTURE_POINT: 0.30012345678, FallCriterion.TILT: 0.2101,
              FallCriterion.COM_DROP: 0.0415, FallCriterion.NO_CONTACT: 0.0}
    thresholds = {FallCriterion.CAPTURE_POINT: 0.3, FallCriterion.TILT: 0.52,
                  FallCriterion.COM_DROP: 0.1, FallCriterion.NO_CONTACT: 0.1}
    return FallEvent(stamp_to_seconds(tick * TICK_NS), FallCriterion.CAPTURE_POINT, values,
                     thresholds)


def test_the_fall_message_carries_the_stage_fall_record() -> None:
    """The message of a fall: stamp and tick of its time, the firing criterion with its value
    and threshold, every criterion's value and threshold in the detector's order, the text;
    through rclpy's serializer and back the record is the same, bit for bit."""
    from cp_walking_msgs.msg import Fall

    fall = _fall()
    msg = M.fall_to_msg(fall)
    assert msg.tick == 3343 and M.time_to_ns(msg.header.stamp) == 3343 * TICK_NS
    assert msg.header.frame_id == M.WORLD_FRAME
    assert msg.criterion == Fall.CAPTURE_POINT == "capture_point"
    assert (msg.value, msg.threshold) == (fall.value, fall.threshold) == (0.30012345678, 0.3)
    assert list(msg.criteria) == [str(c) for c in FallCriterion] == [
        Fall.CAPTURE_POINT, Fall.TILT, Fall.COM_DROP, Fall.NO_CONTACT]
    assert list(msg.values) == [fall.values[c] for c in FallCriterion]
    assert list(msg.thresholds) == [fall.thresholds[c] for c in FallCriterion]
    assert msg.description == fall.describe()
    back = deserialize_message(serialize_message(msg), Fall)
    assert M.fall_from_msg(back) == (3343, fall)
    assert M.fall_from_msg(back)[1].t == fall.t  # the state's time, exactly


def test_the_fall_metrics_of_the_message_equal_those_of_the_record() -> None:
    """The launcher and ``report`` (from the message) write the metrics ``run_walk`` writes
    (from the stage's record)."""
    from cp_walking.app.evaluation.metrics import fall_metrics

    fall = _fall(1200)
    got = fall_metrics(M.fall_from_msg(M.fall_to_msg(fall)), None)
    assert got == fall_metrics((1200, fall), None)
    assert got["fall_detection"] == {"tick": 1200, "t": fall.t, "criterion": "capture_point",
                                     "message": fall.describe()}


def test_a_bad_fall_message_is_rejected_naming_the_field() -> None:
    good = M.fall_to_msg(_fall())
    for change, what in (
            (lambda m: setattr(m, "tick", 3344), "header.stamp"),
            (lambda m: setattr(m, "criterion", "sideways"), "unknown criterion 'sideways'"),
            (lambda m: setattr(m, "criteria", ["tilt"] * 4), "not each of"),
            (lambda m: setattr(m, "values", [0.1]), "1 values"),
            (lambda m: setattr(m, "value", 0.5), "value 0.5")):
        bad = copy.deepcopy(good)
        change(bad)
        with pytest.raises(MessageError, match=what):
            M.fall_from_msg(bad)


def test_a_bag_fall_is_read_typed_and_an_old_one_is_refused_clearly(tmp_path: Path) -> None:
    """``report`` reads the recorded Fall (rosbags decodes it with the bag's schema too); a
    fall topic of another type (the std_msgs/String of the bags before it) is a BagError
    naming the topic and its type, not a crash."""
    from rosbags.highlevel import AnyReader
    from std_msgs.msg import String

    from cp_walking.app.evaluation.bag_report import controller_fall
    from cp_walking.ros.bags.reader import BagError, open_bag
    from cp_walking.ros.bags.writer import BagWriter

    fall = _fall()
    w = BagWriter(tmp_path / "new")
    c = w.add_topic("/cp_walking/fall", GRAPH_TYPES[M.FALL])
    w.write(c, 3343 * TICK_NS, bytes(serialize_message(M.fall_to_msg(fall))))
    w.close()
    assert controller_fall(open_bag(tmp_path / "new")) == (3343, fall)
    with AnyReader([tmp_path / "new"]) as r:
        (conn, _, data), = r.messages()
        got = r.deserialize(data, conn.msgtype)
    assert (got.tick, got.criterion, list(got.values)) == (
        3343, "capture_point", [fall.values[c] for c in FallCriterion])

    w = BagWriter(tmp_path / "old")
    c = w.add_topic("/cp_walking/fall", "std_msgs/msg/String")
    w.write(c, 0, bytes(serialize_message(String(data=f"tick=3343: {fall.describe()}"))))
    w.close()
    with pytest.raises(BagError, match="/cp_walking/fall has type std_msgs/msg/String, not "
                                       "cp_walking_msgs/msg/Fall"):
        controller_fall(open_bag(tmp_path / "old"))
