"""The live view: the pure scene conversions (fast), the node's handling of bad input (fast),
and a lockstep launch with ``--view`` watched by a plain WebSocket client (slow)."""

from __future__ import annotations

import asyncio
import json
import math
import random
import socket
import struct
import threading
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from cp_walking.app import live_view as lv
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.core.state import CP_COMMAND_FIELDS, STATE_FIELDS, ContactState
from cp_walking.description import JOINT_NAMES

PAPER = CONFIG_DIR / "paper_plan.yaml"
#: what a Foxglove client offers: the protocol's historic name and the SDK server's (0.30
#: accepts only ``foxglove.sdk.v1``; the Foxglove app offers both)
SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
SCENE = "foxglove.SceneUpdate"
EXPECTED_CHANNELS = {"/robot": (SCENE, "protobuf"),
                     "/transforms": ("foxglove.FrameTransforms", "protobuf"),
                     "/footsteps": (SCENE, "protobuf"), "/capture_point": (SCENE, "protobuf"),
                     "/support_polygon": (SCENE, "protobuf"),
                     "/cp_error": ("cp_walking.CpError", "json")}


# --- a minimal protobuf wire decoder (no protobuf package needed) ---------------------------

def pb_fields(buf: bytes) -> dict[int, list[Any]]:
    """Field number -> values of one protobuf message: varints as int, 64-bit as float
    (double), length-delimited as bytes, 32-bit as float."""
    out: dict[int, list[Any]] = {}
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        num, wire = key >> 3, key & 7
        if wire == 0:
            val, i = _varint(buf, i)
        elif wire == 1:
            val, i = struct.unpack_from("<d", buf, i)[0], i + 8
        elif wire == 2:
            n, i = _varint(buf, i)
            val, i = buf[i:i + n], i + n
        elif wire == 5:
            val, i = struct.unpack_from("<f", buf, i)[0], i + 4
        else:
            raise ValueError(f"wire type {wire}")
        out.setdefault(num, []).append(val)
    return out


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = val = 0
    while True:
        b = buf[i]
        i += 1
        val |= (b & 0x7F) << shift
        if not b & 0x80:
            return val, i
        shift += 7


def transforms_of(payload: bytes) -> dict[str, tuple[float, float, float]]:
    """child frame -> translation of a serialized foxglove.FrameTransforms (FrameTransform:
    1 timestamp, 2 parent, 3 child, 4 translation (Vector3 1 x, 2 y, 3 z), 5 rotation)."""
    out = {}
    for tf in pb_fields(payload).get(1, []):
        f = pb_fields(tf)
        v = pb_fields(f[4][0]) if 4 in f else {}
        out[f[3][0].decode()] = tuple(v.get(k, [0.0])[0] for k in (1, 2, 3))
    return out


# --- pure conversions ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def poser() -> lv.RobotPoser:
    return lv.RobotPoser()


def test_robot_geoms_are_the_mjcf_bodies_geoms_without_the_floor(poser: lv.RobotPoser) -> None:
    names = {g.name: g.kind for g in poser.geoms}
    assert "floor" not in names
    assert names["pelvis_geom"] == names["torso_geom"] == "box"
    assert names["left_thigh_geom"] == names["right_shank_geom"] == "capsule"
    assert names["left_sole_geom"] == "box"
    assert len(names) == 10


def test_box_and_capsule_become_foxglove_primitives() -> None:
    rot = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # 90 deg about y
    box = lv.GeomSpec(0, "b", "box", (0.1, 0.2, 0.3), (1, 0, 0, 1))
    (cube,) = lv.geom_primitives(box, np.array([1.0, 2.0, 3.0]), rot)
    assert cube.shape == "cube" and cube.size == pytest.approx((0.2, 0.4, 0.6))
    assert cube.position == (1.0, 2.0, 3.0)
    w, x, y, z = cube.quat
    assert (abs(w), abs(y)) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))
    cap = lv.GeomSpec(1, "c", "capsule", (0.05, 0.15, 0.0), (0, 1, 0, 1))
    cyl, end_a, end_b = lv.geom_primitives(cap, np.zeros(3), rot)
    assert cyl.shape == "cylinder" and cyl.size == pytest.approx((0.1, 0.1, 0.3))
    # the capsule's axis (geom z) points along world x after the rotation: ends at x = +-h
    assert {end_a.shape, end_b.shape} == {"sphere"}
    assert sorted([end_a.position[0], end_b.position[0]]) == pytest.approx([-0.15, 0.15])
    assert end_a.size == pytest.approx((0.1, 0.1, 0.1))
    (ball,) = lv.geom_primitives(lv.GeomSpec(2, "s", "sphere", (0.04, 0, 0), (1, 1, 1, 1)),
                                 np.zeros(3), np.eye(3))
    assert ball.size == pytest.approx((0.08, 0.08, 0.08))
    (c2,) = lv.geom_primitives(lv.GeomSpec(3, "y", "cylinder", (0.02, 0.1, 0), (1, 1, 1, 1)),
                               np.zeros(3), np.eye(3))
    assert c2.shape == "cylinder" and c2.size == pytest.approx((0.04, 0.04, 0.2))


def test_poser_follows_the_base_and_the_joints(poser: lv.RobotPoser) -> None:
    q = np.zeros(len(JOINT_NAMES))
    up = np.array([1.0, 0.0, 0.0, 0.0])
    poser.pose(JOINT_NAMES, q, np.array([0.0, 0.0, 0.9]), up)
    a = np.array([p.position for p in poser.primitives()])
    sole = poser.data.geom_xpos[mujoco.mj_name2id(poser.model, mujoco.mjtObj.mjOBJ_GEOM,
                                                  "left_sole_geom")]
    assert sole == pytest.approx((0.0, 0.1, 0.9 - 0.86 - 0.03))  # hip -> sole box, MJCF
    poser.pose(JOINT_NAMES, q, np.array([0.3, 0.0, 0.9]), 2.0 * up)
    b = np.array([p.position for p in poser.primitives()])
    assert np.allclose(b - a, (0.3, 0.0, 0.0))  # a non-unit quaternion is normalised
    before = {g.name: poser.data.geom_xpos[g.index].copy() for g in poser.geoms}
    q[list(JOINT_NAMES).index("left_knee")] = 1.0
    poser.pose(list(reversed(JOINT_NAMES)), q[::-1], np.array([0.3, 0.0, 0.9]), up)  # by name
    moved = {g.name for g in poser.geoms
             if not np.allclose(before[g.name], poser.data.geom_xpos[g.index])}
    assert moved == {"left_shank_geom", "left_ankle_geom", "left_sole_geom"}
    frames = {n: p for n, p, _ in poser.body_frames()}
    assert frames["pelvis"] == pytest.approx((0.3, 0.0, 0.9))


def test_poser_rejects_bad_joint_input(poser: lv.RobotPoser) -> None:
    base, quat = np.array([0.0, 0.0, 0.9]), np.array([1.0, 0.0, 0.0, 0.0])
    q = np.zeros(len(JOINT_NAMES))
    with pytest.raises(lv.InputError, match="not a joint"):
        poser.pose(["left_elbow", *JOINT_NAMES[1:]], q, base, quat)
    with pytest.raises(lv.InputError, match="non-finite"):
        poser.pose(JOINT_NAMES, np.full(len(JOINT_NAMES), np.nan), base, quat)
    with pytest.raises(lv.InputError, match="joint values"):
        poser.pose(JOINT_NAMES, q[:5], base, quat)
    with pytest.raises(lv.InputError, match="zero"):
        poser.pose(JOINT_NAMES, q, base, np.zeros(4))


def test_support_polygon_is_the_hull_of_the_soles_in_contact() -> None:
    left, right = (0.0, 0.1, 0.001, 0.0), (0.2, -0.1, 0.0, 0.0)
    both = lv.support_polygon_points(ContactState.DOUBLE, left, right, 0.1, 0.05)
    assert both.shape == (6, 3)  # two offset rectangles: a hexagon
    assert both[:, 0].min() == pytest.approx(-0.1) and both[:, 0].max() == pytest.approx(0.3)
    assert both[:, 1].min() == pytest.approx(-0.15) and both[:, 1].max() == pytest.approx(0.15)
    assert np.all(both[:, 2] == 0.0)  # on the lower sole
    one = lv.support_polygon_points(ContactState.LEFT, left, (np.nan,) * 4, 0.1, 0.05)
    assert one.shape == (4, 3) and np.allclose(sorted(one[:, 1]), [0.05, 0.05, 0.15, 0.15])
    assert lv.support_polygon_points(ContactState.NONE, left, right, 0.1, 0.05).shape == (0, 3)
    with pytest.raises(lv.InputError, match="finite"):
        lv.support_polygon_points(ContactState.RIGHT, left, (0.0, np.inf, 0.0, 0.0), 0.1, 0.05)
    assert lv.contact_of(3.0) is ContactState.DOUBLE
    for bad in (7.0, 1.5, np.nan):
        with pytest.raises(lv.InputError, match="contact code"):
            lv.contact_of(bad)


def _rows(t: float = 1.234) -> tuple[np.ndarray, np.ndarray]:
    s, c = np.zeros(len(STATE_FIELDS)), np.zeros(len(CP_COMMAND_FIELDS))
    si = {n: i for i, n in enumerate(STATE_FIELDS)}
    ci = {n: i for i, n in enumerate(CP_COMMAND_FIELDS)}
    s[si["t"]], c[ci["t"]] = t, t
    s[si["cp_0"]], s[si["cp_1"]] = 0.105, -0.02
    c[ci["xi_d_0"]], c[ci["xi_d_1"]] = 0.1, -0.023
    s[si["com_2"]], s[si["contact"]] = 0.85, 3.0
    c[ci["zmp_projected_0"]], c[ci["gait_step"]] = 0.07, 2.0
    return s, c


def test_cp_error_record_is_cp_minus_xi_d_of_the_same_tick() -> None:
    s, c = _rows()
    row = lv.cp_error_record(s, c)
    assert tuple(row) == lv.CP_ERROR_FIELDS
    assert row["t"] == 1.234
    assert row["cp_error_x"] == pytest.approx(0.005) and row["cp_error_y"] == pytest.approx(0.003)
    assert row["cp_error_norm"] == pytest.approx(math.hypot(0.005, 0.003))
    assert (row["xi_d_x"], row["zmp_projected_x"], row["com_z"]) == (0.1, 0.07, 0.85)
    assert (row["gait_step"], row["contact"]) == (2.0, 3.0)
    json.dumps(row)  # plain floats
    assert set(lv.CP_ERROR_SCHEMA["properties"]) == set(lv.CP_ERROR_FIELDS)
    _, other = _rows(1.235)
    with pytest.raises(lv.InputError, match="different ticks"):
        lv.cp_error_record(s, other)
    with pytest.raises(lv.InputError, match="values"):
        lv.cp_error_record(s[:-1], c)


def test_messages_encode() -> None:
    ns = 1_234_000_000
    assert lv.stamp(ns).sec == 1 and lv.stamp(ns).nsec == 234_000_000
    plan = load_plan(PAPER)
    for msg in (lv.footstep_entities(ns, plan, 0.1, 0.05, current_step=1),
                lv.point_entities(ns, {"cp": (0.1, 0.0), "zmp": (0.0, 0.0)}, 0.0,
                                  (0.0, 0.0, 0.85)),
                lv.support_polygon_entity(ns, np.empty((0, 3))),
                lv.support_polygon_entity(ns, np.zeros((4, 3))),
                lv.robot_entity(ns, [lv.Primitive("cube", (0, 0, 1), (1, 0, 0, 0),
                                                  (1, 1, 1), (1, 1, 1, 1))], "gt", (0, 0, 2))):
        assert len(msg.encode()) > 20
    tf = lv.body_transforms(ns, [("pelvis", np.array([0.5, -0.25, 0.9]),
                                  np.array([1.0, 0.0, 0.0, 0.0]))])
    assert transforms_of(tf.encode()) == {"pelvis": (0.5, -0.25, 0.9)}


# --- the node: bad input is skipped, never fatal ------------------------------------------

class _Sink:
    """Stands in for a Foxglove channel with a subscribed client: keeps what is logged."""

    def __init__(self) -> None:
        self.logged: list[tuple[Any, int | None]] = []

    def has_sinks(self) -> bool:
        return True

    def log(self, msg: Any, log_time: int | None = None) -> None:
        self.logged.append((msg, log_time))


def test_the_robot_label_names_the_controllers_fall_from_its_fields() -> None:
    """The latched cp_walking_msgs/Fall: the label says the tick, the criterion, its value and
    threshold (no text parsed)."""
    from rclpy.serialization import serialize_message

    from cp_walking.app.live_view_node import LiveViewNode
    from cp_walking.core.control.fall_detection import FallCriterion, FallEvent
    from cp_walking.ros.messages import fall_to_msg

    values = dict.fromkeys(FallCriterion, 0.0) | {FallCriterion.TILT: 0.61234}
    thresholds = dict.fromkeys(FallCriterion, 0.1) | {FallCriterion.TILT: 0.52}
    node = object.__new__(LiveViewNode)  # the callback only: no ROS context needed
    node._on_fall(bytes(serialize_message(fall_to_msg(
        FallEvent(2.5, FallCriterion.TILT, values, thresholds)))), None)
    assert node.fall == "fallen at tick 2500 (tilt 0.6123, limit 0.52)"


def test_node_skips_bad_input_and_stops() -> None:
    import rclpy
    from rclpy.parameter import Parameter

    from cp_walking.app.live_view_node import LiveViewNode
    from cp_walking.core.sensors import SensorFrame
    from cp_walking.ros import messages as M
    from cp_walking.ros.cdr import encode_f64_array
    from cp_walking.ros.messages import (
        CP_COMMAND_CODEC,
        GROUND_TRUTH_LAYOUT,
        STATE_CODEC,
        RawSensorMessages,
    )

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=random.randint(150, 230))
    node = LiveViewNode(context=ctx, parameter_overrides=[Parameter("port", value=0)])
    try:
        n = len(JOINT_NAMES)
        frame = SensorFrame(0.0, np.zeros(n), np.zeros(n), np.array((1.0, 0, 0, 0)),
                            *(np.zeros(3) for _ in range(6)))
        js = RawSensorMessages(JOINT_NAMES).fill(7, frame, np.zeros(n))[0]
        gt = np.zeros(len(GROUND_TRUTH_LAYOUT.names))
        gt[0], gt[9], gt[10] = 0.007, 0.9, 1.0  # t, base_z, base_qw
        good_gt = encode_f64_array(GROUND_TRUTH_LAYOUT.label, gt)
        nan_gt = gt.copy()
        nan_gt[7] = np.nan
        for joints, truth in ((b"\x00\x01garbage", good_gt), (js, b"short"),
                              (js, encode_f64_array(GROUND_TRUTH_LAYOUT.label, nan_gt)),
                              (js, encode_f64_array("t,x", gt[:2]))):
            node._raw.update(joints=joints, gt=truth)
            assert node._robot() == -1
        node._raw.update(joints=js, gt=good_gt)
        assert node._robot() == 7  # good input after bad: shown
        s, c = _rows(0.007)
        node._states += [b"junk", STATE_CODEC.encoder().encode(s)]
        node._raw["cp"] = CP_COMMAND_CODEC.encoder().encode(c)
        node._rows.clear()
        sent = {name: _Sink() for name in ("ch_error", "ch_points", "ch_polygon")}
        for name, sink in sent.items():
            setattr(node, name, sink)  # a subscribed client, seen from the node
        node.frame()  # decodes the states: the junk one is skipped
        assert list(node._rows) == [7]
        ((row, ns),) = sent["ch_error"].logged
        assert ns == 7_000_000 and row["cp_error_x"] == pytest.approx(0.005)
        assert len(sent["ch_points"].logged) == len(sent["ch_polygon"].logged) == 1
        s[0] = 0.008  # a bad contact code: the state is dropped, no new polygon
        bad = bytearray(STATE_CODEC.encoder().encode(s))
        bad[-2] = 9  # CpState.contact (the second of the three trailing bytes)
        node._states.append(bytes(bad))
        node.frame()
        assert len(sent["ch_polygon"].logged) == 1
        from rclpy.serialization import serialize_message

        from cp_walking.ros.origin import Origin

        planner = Origin("/footstep_planner", bytes(16), True)
        bad_plan = M.plan_to_msg(load_plan(PAPER))
        bad_plan.t_final = float("nan")
        node.plan_input._on_raw(serialize_message(bad_plan), planner)  # logged, ignored
        assert node.plan is None
        good = serialize_message(M.plan_to_msg(load_plan(PAPER)))
        node.plan_input._on_raw(good, Origin("/cp_controller", bytes(16), True))
        assert node.plan is None  # revision 0 is the planner's only
        node.plan_input._on_raw(good, planner)
        assert node.plan is not None and len(node.plan.steps) == 4
        node._footsteps(7)
        th = threading.Thread(target=node.run)
        th.start()
        time.sleep(0.2)
        node.request_stop()
        th.join(timeout=5.0)
        assert not th.is_alive()
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


# --- a launch with --view, watched over the WebSocket (slow) ------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _watch(port: int, seconds: float) -> dict[str, Any]:
    """Connect (retrying while the server starts), read serverInfo and advertise, subscribe
    to every channel, collect messageData frames for ``seconds`` s or until the server
    closes."""
    import websockets

    ws = None
    end = time.monotonic() + 120.0
    while ws is None:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS,
                                          compression=None, max_size=None, open_timeout=5)
        except (TimeoutError, OSError, websockets.InvalidHandshake):
            if time.monotonic() > end:
                raise
            await asyncio.sleep(0.2)
    out: dict[str, Any] = {"subprotocol": ws.subprotocol, "channels": {}, "frames": {}}
    try:
        info = json.loads(await ws.recv())
        out["server_info"] = info
        while len(out["channels"]) < len(EXPECTED_CHANNELS):
            msg = json.loads(await asyncio.wait_for(ws.recv(), 30.0))
            if msg["op"] == "advertise":
                for ch in msg["channels"]:
                    out["channels"][ch["id"]] = ch
        subs = {i: ch["topic"] for i, ch in enumerate(out["channels"].values())}
        ids = list(out["channels"])
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": ids[i]} for i in subs]}))
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            try:
                raw = await asyncio.wait_for(ws.recv(), 1.0)
            except TimeoutError:
                continue
            if isinstance(raw, bytes) and raw[0] == 0x01:  # messageData
                _, sub, ts = struct.unpack_from("<BIQ", raw)
                out["frames"].setdefault(subs[sub], []).append((ts, raw[13:]))
    except websockets.ConnectionClosed:
        pass  # the launcher stopped the view at the end of the walk
    finally:
        await ws.close()
    return out


@pytest.mark.slow
def test_launch_with_view_streams_the_walk() -> None:
    from cp_walking.app.launch.graph import VIEW_PROCESS, run_launch

    port = _free_port()
    result: dict[str, Any] = {}

    def launch() -> None:
        result["res"] = run_launch(PAPER, "extended", "lockstep", 2.5, isolated=True,
                                   progress=False, view=True, view_port=port)

    th = threading.Thread(target=launch)
    th.start()
    try:
        got = asyncio.run(_watch(port, 300.0))
    finally:
        th.join(timeout=300.0)
    res = result["res"]
    assert res.code == 0, res.message
    exits = {e.name: e.returncode for e in res.exits}
    assert exits[VIEW_PROCESS] == 0  # stopped cleanly on SIGINT
    assert got["subprotocol"] in SUBPROTOCOLS
    assert got["server_info"]["op"] == "serverInfo"
    assert "time" in got["server_info"]["capabilities"]
    chans = {c["topic"]: (c["schemaName"], c["encoding"]) for c in got["channels"].values()}
    assert chans == EXPECTED_CHANNELS
    frames = got["frames"]
    assert set(frames) == set(EXPECTED_CHANNELS), set(frames)
    for topic, msgs in frames.items():
        stamps = [ts for ts, _ in msgs]
        assert stamps == sorted(stamps), topic
        if topic != "/footsteps":
            assert len(msgs) >= 10 and stamps[-1] > stamps[0], (topic, len(msgs))
    rows = [json.loads(p) for _, p in frames["/cp_error"]]
    assert [r["t"] for r in rows] == sorted(r["t"] for r in rows)
    assert rows[-1]["t"] > 1.5 and all(set(r) == set(lv.CP_ERROR_FIELDS) for r in rows)
    assert max(abs(r["cp_error_x"]) for r in rows) < 0.05  # the walk, not noise
    pelvis = [transforms_of(p)["pelvis"] for _, p in frames["/transforms"]]
    assert pelvis[-1][0] - pelvis[0][0] > 0.05  # the robot walked forward
    assert all(0.6 < p[2] < 1.0 for p in pelvis)
    assert len(res.metrics["cpu_percent"]) == 6  # the view is one more process


def test_launch_refuses_a_busy_or_bad_view_port() -> None:
    from cp_walking.app.launch.graph import run_launch

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        res = run_launch(PAPER, view=True, view_port=port, progress=False)
    assert res.code == 2 and f"--view-port {port} is not free" in res.message
    assert not res.exits  # nothing started
    res = run_launch(PAPER, view=True, view_port=70000, progress=False)
    assert res.code == 2 and "0..65535" in res.message


# --- the terrain ------------------------------------------------------------------------------

def _vec(buf: bytes, n: int) -> tuple[float, ...]:
    f = pb_fields(buf)
    return tuple(f.get(k, [0.0])[0] for k in range(1, n + 1))


def cubes_of(payload: bytes) -> tuple[str, list[tuple[tuple[float, ...], ...]]]:
    """(entity id, [(position, quaternion x y z w, size)]) of the first entity of a serialized
    foxglove.SceneUpdate (2 entities; SceneEntity 3 id, 8 cubes; CubePrimitive 1 pose
    (1 position, 2 orientation), 2 size)."""
    ent = pb_fields(pb_fields(payload)[2][0])
    cubes = []
    for c in ent.get(8, []):
        cf = pb_fields(c)
        pose = pb_fields(cf[1][0])
        cubes.append((_vec(pose[1][0], 3), _vec(pose[2][0], 4), _vec(cf[2][0], 3)))
    return ent[3][0].decode(), cubes


def test_terrain_entity_is_the_worlds_boxes() -> None:
    from cp_walking.core.terrain import generate

    world, _plan = generate.slope(math.radians(10.0), 2.0)
    boxes = world.boxes()
    name, cubes = cubes_of(lv.terrain_entity(5_000_000, boxes).encode())
    assert name == "terrain" and len(cubes) == len(boxes) >= 2
    for (pos, (qx, qy, qz, qw), size), b in zip(cubes, boxes, strict=True):
        np.testing.assert_allclose(size, [2 * h for h in b.half], rtol=1e-15)
        np.testing.assert_allclose(pos, b.center, rtol=1e-15)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, np.array((qw, qx, qy, qz)))
        np.testing.assert_allclose(R.reshape(3, 3), b.rotation(), atol=1e-12)
    assert any(b.pitch != 0.0 for b in boxes)  # the ramp is drawn inclined


def test_node_sends_the_terrain_of_its_world(tmp_path: Path) -> None:
    import rclpy
    from rclpy.parameter import Parameter

    from cp_walking.app.live_view_node import LiveViewNode
    from cp_walking.core.errors import ParameterError
    from cp_walking.core.terrain import generate
    from cp_walking.core.terrain.world import dump_world

    world, _plan = generate.stairs(0.1, 0.3, 3)
    w = tmp_path / "world.yaml"
    w.write_text(dump_world(world))
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: {terrain: [{type: stairs}]}\n")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=random.randint(150, 230))
    try:
        with pytest.raises(ParameterError, match=f"parameter 'world' = '{bad}'.*rise"):
            LiveViewNode(context=ctx, parameter_overrides=[
                Parameter("port", value=0), Parameter("world", value=str(bad))])
        flat = LiveViewNode(context=ctx, parameter_overrides=[Parameter("port", value=0)])
        assert flat.ch_terrain is None  # no world: no /terrain channel
        flat.destroy_node()
        node = LiveViewNode(context=ctx, parameter_overrides=[
            Parameter("port", value=0), Parameter("world", value=str(w))])
        try:
            sink = _Sink()
            node.ch_terrain = sink  # type: ignore[assignment]
            node.frame()
            node.frame()  # within footsteps_period: not sent again
            ((msg, _ns),) = sink.logged
            assert len(cubes_of(msg.encode())[1]) == len(world.boxes()) == 3
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
