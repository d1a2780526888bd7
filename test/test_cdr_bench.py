"""The hot-path CDR codec against rclpy's own (de)serialization, and the bench JSON keys."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from cp_walking.core.model.robot_model import JOINT_NAMES
from cp_walking.core.sensors import TICK_NS, SensorFrame, stamp_to_seconds
from cp_walking.ros import cdr
from cp_walking.ros.errors import LabelError
from cp_walking.ros.layouts import LabelledLayout
from cp_walking.ros.messages import RawSensorFrameAssembler, RawSensorMessages

RNG = np.random.default_rng(1)


def test_decoders_read_rclpy_bytes_exactly() -> None:
    w = WrenchStamped()
    w.header.frame_id, w.header.stamp.sec, w.header.stamp.nanosec = "left_foot_ft_site", 3, 5
    w.wrench.force.x, w.wrench.torque.z = 1e-300, np.pi
    ns, v = cdr.decode_wrench(serialize_message(w))
    assert ns == 3_000_000_005 and v[0] == 1e-300 and v[5] == np.pi
    imu = Imu()
    imu.header.frame_id = "imu_link"
    imu.orientation.w, imu.angular_velocity.y, imu.linear_acceleration.z = 0.3, 0.7, 9.81
    _, v = cdr.decode_imu(serialize_message(imu))
    assert (v[3], v[14], v[27]) == (0.3, 0.7, 9.81)
    for n, with_effort in ((12, True), (12, False), (3, True)):
        js = JointState(name=[f"j{i}" * (i % 3 + 1) for i in range(n)],
                        position=RNG.normal(size=n).tolist(),
                        velocity=RNG.normal(size=n).tolist(),
                        effort=RNG.normal(size=n).tolist() if with_effort else [])
        b = serialize_message(js)
        span = cdr.joint_names_span(b)
        assert cdr.decode_joint_names(b, span) == list(js.name)
        p, v, e = cdr.decode_joint_state(b, span[1])
        assert np.array_equal(p, js.position) and np.array_equal(v, js.velocity)
        assert np.array_equal(e, np.array(js.effort))


@pytest.mark.parametrize(("label", "n"), [("t,a,bc", 3), ("tick=12345", 12), ("x", 0)])
def test_f64_array_roundtrip_through_rclpy(label: str, n: int) -> None:
    d = RNG.normal(size=n)
    m = deserialize_message(cdr.encode_f64_array(label, d), Float64MultiArray)
    assert [x.label for x in m.layout.dim] == [label] and np.array_equal(m.data, d)
    ref = Float64MultiArray(data=d.tolist())
    ref.layout.dim = [MultiArrayDimension(label=label, size=n, stride=n)]
    labels, data = cdr.decode_f64_array(serialize_message(ref))
    assert labels == [label] and np.array_equal(data, d)


def test_raw_sensor_messages_roundtrip_to_the_same_frame() -> None:
    n = len(JOINT_NAMES)
    f = SensorFrame(stamp_to_seconds(123 * TICK_NS), RNG.normal(size=n), RNG.normal(size=n),
                    np.array((0.9, 0.1, 0.2, 0.3)), *(RNG.normal(size=3) for _ in range(6)))
    js, imu, lw, rw = RawSensorMessages(JOINT_NAMES).fill(123, f, RNG.normal(size=n))
    assert list(deserialize_message(js, JointState).name) == list(JOINT_NAMES)
    asm = RawSensorFrameAssembler(list(reversed(JOINT_NAMES)))
    assert asm.put("joint_states", js) is None
    assert [asm.put(k, b) for k, b in (("imu", imu), ("left", lw), ("right", rw))][-1] == 123
    g = asm.frame()
    assert g.t == f.t and np.array_equal(g.q, f.q[::-1]) and np.array_equal(g.dq, f.dq[::-1])
    for name in SensorFrame.FIELDS[2:]:
        assert np.array_equal(getattr(g, name), getattr(f, name)), name


def test_unpack_raw_rejects_wrong_labels_and_nan() -> None:
    lay = LabelledLayout(("t", "a"))
    assert np.array_equal(lay.unpack_raw(lay.pack_raw(np.array((1.0, 2.0)), lay.encoder())),
                          (1.0, 2.0))
    with pytest.raises(LabelError, match="labels"):
        lay.unpack_raw(cdr.encode_f64_array("t,b", np.zeros(2)))
    with pytest.raises(LabelError, match="non-finite"):
        lay.unpack_raw(cdr.encode_f64_array("t,a", np.array((0.0, np.nan))))
    with pytest.raises(LabelError, match="malformed"):
        lay.unpack_raw(b"\x00\x01\x00\x00\x05")


@pytest.mark.slow  # runs the benchmark (tiny)
def test_bench_json_has_the_issue_keys() -> None:
    from cp_walking.app.bench import run_bench

    r = run_bench(skip_graph=True, tiny=True, say=lambda _s: None)
    for key in ("core_tick_us_median", "core_tick_us_p99", "inprocess_rtf",
                "graph_lockstep_rtf", "realtime_rate_hz", "realtime_latency_us_median",
                "realtime_latency_us_p99", "record_overhead_fraction", "quality"):
        assert key in r, key
    assert r["core_tick_us_median"] > 0 and r["inprocess_rtf"] > 0
    assert {(q["plan"], q["controller"]) for q in r["quality"]} == {
        ("paper_plan.yaml", "lip"), ("paper_plan.yaml", "extended")}
    assert [s["steps"] for s in r["scaling"]] == [10, 100, 1000]


def test_graph_bench_gives_every_recorded_run_its_own_bag(monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    """Bookkeeping of the graph section (the launches themselves are replaced by a recorder of
    their arguments): every configuration runs ``repeats`` times and no two recorded runs
    share a bag folder (a reused folder makes the launch refuse to record)."""
    from cp_walking.app import bench

    calls = []

    def fake_run(mode, duration, record=None, compose="none", metrics=True, robot=None):  # noqa: ANN001, ANN202, E501
        calls.append((mode, compose, metrics, record))
        return {"code": 0, "message": "", "compose": compose, "observed": "",
                "stats": {"real_time_factor": 1.0}, "cpu_percent": {}, "fell": False}

    monkeypatch.setattr(bench, "graph_run", fake_run)
    g = bench.graph_bench(0.1, 2, say=lambda _s: None)
    assert set(g) == {bench.config_key(*c) for c in bench.GRAPH_CONFIGS}
    assert len(calls) == 2 * len(bench.GRAPH_CONFIGS)
    bags = [c[3] for c in calls if c[3] is not None]
    assert len(bags) == 2 * sum(1 for c in bench.GRAPH_CONFIGS if c[3])
    assert len(set(bags)) == len(bags)
