"""3D footholds through cp_walking_msgs/FootstepPlan (issue 21): the codec round trip, the
plan head, and bags recorded with the layout before them (read with z = roll = pitch = 0)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from cp_walking_msgs.msg import FootstepPlan as FootstepPlanMsg
from mcap.writer import Writer as McapWriter
from rclpy.serialization import deserialize_message, serialize_message

from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.core.terrain import generate
from cp_walking.ros import messages as M
from cp_walking.ros.bags.reader import PLAN_TYPE, deserialize, iter_raw, open_bag
from cp_walking.ros.bags.writer import BagWriter, write_metadata
from cp_walking.ros.cdr import decode_plan_head

#: the interface before the 3D footholds (commit 92b1fee): FootPose x, y, yaw; Footstep
#: side, x, y, yaw, duration
OLD_MSGS = {
    "FootPose": "float64 x\nfloat64 y\nfloat64 yaw\n",
    "Footstep": "uint8 LEFT=0\nuint8 RIGHT=1\nuint8 side\nfloat64 x\nfloat64 y\nfloat64 yaw\n"
                "float64 duration\n",
    "ComHeightKnot": "float64 t\nfloat64 dz\n",
    "FootstepPlan": "std_msgs/Header header\nuint32 revision\nFootPose initial_left\n"
                    "FootPose initial_right\nfloat64 t_init\nfloat64 t_final\n"
                    "float64 double_support\nFootstep[] steps\nComHeightKnot[] com_height\n",
}


def test_3d_plan_round_trips_through_the_message():
    _, plan = generate.slope(math.radians(10), 1.0)
    plan = dataclasses.replace(plan, initial_left=dataclasses.replace(plan.initial_left,
                                                                      roll=0.01))
    msg = M.plan_to_msg(plan, 7_000_000, revision=3)
    raw = bytes(serialize_message(msg))
    back = deserialize_message(raw, FootstepPlanMsg)
    assert M.plan_from_msg(back) == plan
    assert [s.pitch for s in back.steps] == [s.pitch for s in plan.steps]
    assert back.initial_left.roll == 0.01
    assert decode_plan_head(raw) == (3, len(plan.steps))
    # the field copy keeps every bit
    assert M.plan_from_msg(M.plan_msg_from_fields(back)) == plan


def _old_plan_bytes_and_schema(plan) -> tuple[bytes, str]:
    """The plan serialized in the old layout, and the old ros2msg schema text."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for name, text in OLD_MSGS.items():
        types.update(get_types_from_msg(text, f"cp_walking_msgs/msg/{name}"))
    ts.register(types)
    T = ts.types
    Pose, Step, Knot = (T[f"cp_walking_msgs/msg/{n}"] for n in ("FootPose", "Footstep",
                                                                 "ComHeightKnot"))
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]

    def pose(p):
        return Pose(x=p.x, y=p.y, yaw=p.yaw)

    msg = T[PLAN_TYPE](
        header=Header(stamp=Time(sec=0, nanosec=5_000_000), frame_id="world"), revision=0,
        initial_left=pose(plan.initial_left), initial_right=pose(plan.initial_right),
        t_init=plan.t_init, t_final=plan.t_final, double_support=plan.double_support,
        steps=[Step(side=0 if s.side == "left" else 1, x=s.x, y=s.y, yaw=s.yaw,
                    duration=s.duration) for s in plan.steps],
        com_height=[Knot(t=k.t, dz=k.dz) for k in plan.com_height])
    return bytes(ts.serialize_cdr(msg, PLAN_TYPE)), ts.generate_msgdef(PLAN_TYPE,
                                                                          ros_version=2)[0]


def test_a_bag_of_the_old_layout_reads_with_flat_footholds(tmp_path: Path):
    plan = load_plan(CONFIG_DIR / "paper_plan.yaml")
    data, schema = _old_plan_bytes_and_schema(plan)
    assert "float64 z" not in schema
    folder = tmp_path / "old"
    folder.mkdir()
    with open(folder / "old_0.mcap", "wb") as f:
        w = McapWriter(f)
        w.start(profile="ros2")
        sid = w.register_schema(PLAN_TYPE, "ros2msg", schema.encode())
        cid = w.register_channel("/cp_walking/footstep_plan", "cdr", sid)
        w.add_message(cid, 1, data, 1)
        w.finish()
    write_metadata(folder, ["old_0.mcap"], [])
    info = open_bag(folder)
    assert info.upgraded == {"/cp_walking/footstep_plan"}
    assert any("older cp_walking_msgs/msg/FootstepPlan" in w and "z = roll = pitch = 0" in w
               for w in info.warnings)
    raw = next(iter_raw(info, ["/cp_walking/footstep_plan"]))
    assert decode_plan_head(raw.data) == (0, len(plan.steps))
    back = M.plan_from_msg(deserialize(raw))
    assert back == plan and all(s.z == 0.0 for s in back.steps)
    # the report's plan comes from the message when the bag has no run information
    from cp_walking.app.evaluation.bag_report import _plan

    assert _plan(info) == plan


def test_a_bag_of_the_current_layout_is_not_converted(tmp_path: Path):
    _, plan = generate.stairs(0.1, 0.3, 3)
    folder = tmp_path / "new"
    w = BagWriter(folder)
    c = w.add_topic("/cp_walking/footstep_plan", PLAN_TYPE)
    raw = bytes(serialize_message(M.plan_to_msg(plan)))
    w.write(c, 0, raw)
    w.close()
    info = open_bag(folder)
    assert not info.upgraded and not info.warnings
    got = next(iter_raw(info, ["/cp_walking/footstep_plan"]))
    assert got.data == raw
    assert M.plan_from_msg(deserialize(got)) == plan


def test_an_undecodable_old_plan_is_a_bag_error(tmp_path: Path):
    from cp_walking.ros.bags.reader import BagError, upgrade_plan

    _, schema = _old_plan_bytes_and_schema(load_plan(CONFIG_DIR / "paper_plan.yaml"))
    with pytest.raises(BagError, match="older layout cannot be decoded"):
        upgrade_plan(schema, b"\x00\x01\x00\x00\x01")
