"""Bags of a real lockstep graph run: nothing lost, readers agree, report == live metrics,
rerun reproduces the outputs, recorder survives SIGINT/SIGTERM and SIGKILL (chunks kept)."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from cp_walking.app.cli import main as cli_main
from cp_walking.app.evaluation.bag_report import report
from cp_walking.app.evaluation.metrics import METRIC_KEYS
from cp_walking.app.launch.graph import run_launch
from cp_walking.app.launch.processes import ProcessGroup, node_command, ros_env
from cp_walking.app.rerun import rerun
from cp_walking.core.params import CONFIG_DIR
from cp_walking.ros.bags.reader import deserialize, iter_raw, open_bag, recover
from cp_walking.ros.bags.topics import GRAPH_TOPICS

pytestmark = pytest.mark.slow  # ROS processes, a graph or full walks: not in the fast tier

DURATION = 1.0  # [s] of sim: 0.5 s standing + the first 0.5 s of the walk


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    bag = tmp_path_factory.mktemp("bags") / "walk"
    res = run_launch(CONFIG_DIR / "paper_plan.yaml", duration=DURATION, record=str(bag),
                     progress=False, isolated=True)
    assert res.code == 0, res.message
    return bag, res.metrics


def test_recorded_count_equals_published_count(recorded: tuple[Path, dict]) -> None:
    bag, metrics = recorded
    rec = metrics["recording"]
    assert rec["recorder_exit_code"] == 0 and rec["error"] is None
    n = int(round(DURATION * 1000))
    for topic, c in rec["topics"].items():
        assert c["published"] == c["recorded"], topic
        # /clock runs at the bridge's clock_rate (may be below 1 kHz), the plan is latched
        low = topic.endswith("footstep_plan") or topic == "/clock"
        if topic.endswith(("sim/push_applied", "live_parameters", "cp_walking/fall")):
            # none here: no push, no live parameter set, no fall
            assert c["published"] == 0, topic
            continue
        assert c["published"] >= (1 if low else n), topic
    assert rec["lost_total"] == 0
    info = open_bag(bag)
    assert info.closed
    assert {t: info.counts.get(t, 0) for t in GRAPH_TOPICS} == {
        t: c["recorded"] for t, c in rec["topics"].items()}


def test_independent_readers_decode_the_same(recorded: tuple[Path, dict]) -> None:
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader

    bag, _ = recorded
    info = open_bag(bag)
    ours: dict[str, list] = {}
    for raw in iter_raw(info):
        ours.setdefault(raw.topic, []).append(deserialize(raw))
    js_rb, st_rb, n_rb = [], [], 0
    with AnyReader([bag]) as r:
        for conn, _, data in r.messages():
            msg = r.deserialize(data, conn.msgtype)
            n_rb += 1
            if conn.topic == "/joint_states":
                js_rb.append((msg.header.stamp.sec, msg.header.stamp.nanosec,
                              list(msg.name), np.asarray(msg.position)))
            elif conn.topic == "/cp_walking/state":  # a typed message: fields by name
                st_rb.append((msg.header.stamp.nanosec, msg.cp.x, msg.cp.y, msg.contact,
                              msg.left_foot.yaw, msg.zmp_valid))
    js_mc, imu_mc, n_mc = [], [], 0
    for m in read_ros2_messages(str(info.files[0])):
        n_mc += 1
        if m.channel.topic == "/joint_states":
            js_mc.append(np.asarray(m.ros_msg.velocity))
        elif m.channel.topic == "/imu_sensor_broadcaster/imu":
            o = m.ros_msg.orientation
            imu_mc.append((o.w, o.x, o.y, o.z))
    total = sum(len(v) for v in ours.values())
    assert n_rb == n_mc == total
    js = ours["/joint_states"]
    assert [(m.header.stamp.sec, m.header.stamp.nanosec, list(m.name)) for m in js] == \
        [x[:3] for x in js_rb]
    assert all(np.array_equal(np.asarray(m.position), x[3]) for m, x in zip(js, js_rb,
                                                                            strict=True))
    assert all(np.array_equal(np.asarray(m.velocity), v) for m, v in zip(js, js_mc,
                                                                         strict=True))
    imu = ours["/imu_sensor_broadcaster/imu"]
    assert [(m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z)
            for m in imu] == imu_mc
    st = ours["/cp_walking/state"]
    assert st and [(m.header.stamp.nanosec, m.cp.x, m.cp.y, m.contact, m.left_foot.yaw,
                    m.zmp_valid) for m in st] == st_rb


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


def test_report_metrics_equal_the_live_run(recorded: tuple[Path, dict], tmp_path: Path) -> None:
    bag, live = recorded
    metrics, log, run, _ = report(bag)
    assert run.n == int(round(DURATION * 1000))
    diff = [k for k in METRIC_KEYS if not _same(metrics[k], live[k])]
    assert not diff, {k: (metrics[k], live[k]) for k in diff}
    # nobody retuned it, no node stalled (live sets: test_faults' live-gain test)
    assert metrics["live_parameter_sets"] == [] and metrics["stalled_nodes"] == {}
    out, plot = tmp_path / "m.json", tmp_path / "r.png"
    assert cli_main(["report", str(bag), "--metrics", str(out), "--plot", str(plot)]) == 0
    for p in (plot, tmp_path / "r_zmp.png", tmp_path / "r_top.png"):
        assert p.stat().st_size > 10_000


def test_rerun_unchanged_nodes_reproduces_recorded_outputs(recorded: tuple[Path, dict]) -> None:
    bag, _ = recorded
    nodes = ["state_estimator", "cp_controller", "zmp_admittance_controller"]
    res = rerun(open_bag(bag), nodes, domain_id=1 + (os.getpid() + 29) % 100)
    n = int(round(DURATION * 1000))
    assert set(res.topics) == {"/cp_walking/state", "/cp_walking/cp_command",
                               "/joint_position_controller/commands",
                               "/cp_walking/com_command"}
    for d in res.topics.values():
        assert d.compared >= n and d.missing == 0, d
        assert d.max_dev == 0.0, d


def test_rerun_detects_a_changed_controller(recorded: tuple[Path, dict], tmp_path: Path,
                                            capsys: pytest.CaptureFixture) -> None:
    bag, _ = recorded
    params = yaml.safe_load((CONFIG_DIR / "cp_walking.yaml").read_text())
    params["/**/cp_controller"]["ros__parameters"]["t_ech"] = 0.12
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump(params))
    code = cli_main(["replay", str(bag), "--rerun", "controller", "--params", str(changed),
                     "--tolerance", "1e-9"])
    out = capsys.readouterr().out
    assert code == 1, out
    line = next(s for s in out.splitlines() if s.startswith("/cp_walking/cp_command"))
    assert float(line.split()[2]) > 1e-6


def _recorder(group: ProcessGroup, name: str, out: Path, **params: str) -> None:
    group.start(name, node_command([sys.executable, "-m", "cp_walking.ros.bags.recorder_node"],
                                   None, {"output": str(out), **params}))


def test_recorder_closes_on_sigint_sigterm_and_survives_sigkill(recorded: tuple[Path, dict],
                                                                tmp_path: Path) -> None:
    bag, _ = recorded
    src = open_bag(bag)
    env = ros_env(1 + (os.getpid() + 71) % 100)
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    with ProcessGroup(env=env) as group:
        _recorder(group, "a", a, discovery_period="0.1")
        _recorder(group, "b", b, discovery_period="0.1", flush_period="0.05")
        _recorder(group, "c", c, discovery_period="0.1")
        time.sleep(1.0)
        replay = subprocess.Popen([sys.executable, "-m", "cp_walking.app.cli", "replay", str(bag),
                                   "--rate", "3", "--wait-subscribers", "30",
                                   "--min-subscribers", "3"], env=env)
        b_file = b / "b_0.mcap"
        t_end = time.monotonic() + 60
        while (not b_file.exists() or b_file.stat().st_size < 200_000) \
                and time.monotonic() < t_end:
            time.sleep(0.01)
        os.killpg(group.procs["b"].pid, signal.SIGKILL)
        assert replay.wait(timeout=60) == 0
        time.sleep(0.3)
        os.killpg(group.procs["a"].pid, signal.SIGINT)
        os.killpg(group.procs["c"].pid, signal.SIGTERM)
        assert group.procs["a"].wait(timeout=20) == 0
        assert group.procs["c"].wait(timeout=20) == 0
        assert group.procs["b"].wait(timeout=5) == -signal.SIGKILL
    for out in (a, c):  # closed properly: footer, summary, final metadata; nothing lost
        info = open_bag(out)
        assert info.closed and info.counts == src.counts
        assert f"message_count: {sum(src.counts.values())}" in \
            (out / "metadata.yaml").read_text()
    killed = open_bag(b)
    assert not killed.closed
    n_b = sum(killed.counts.values())
    assert 0 < n_b < sum(src.counts.values())
    stamps = [deserialize(r).clock.nanosec for r in iter_raw(killed, ["/clock"])]
    assert stamps == [deserialize(r).clock.nanosec for r in iter_raw(src, ["/clock"])][
        :len(stamps)]  # the surviving messages are a prefix of what was published
    info = recover(b)
    assert info.closed and sum(info.counts.values()) == n_b
    assert cli_main(["bag-recover", str(b)]) == 0  # idempotent


def test_recorder_resubscribes_volatile_for_a_volatile_publisher(tmp_path: Path) -> None:
    """Graph topics are pre-subscribed TRANSIENT_LOCAL (late matches keep history); a volatile
    publisher (a ros2_control broadcaster, say) would never match that, so the recorder must
    switch that topic to volatile and record it."""
    import rclpy
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    env = ros_env(1 + (os.getpid() + 37) % 100)
    out = tmp_path / "vol"
    with ProcessGroup(env=env) as group:
        _recorder(group, "rec", out, topics="['/joint_states']", discovery_period="0.1")
        old = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        ctx = rclpy.Context()
        try:
            rclpy.init(context=ctx)
            node = rclpy.create_node("volatile_pub", context=ctx)
            pub = node.create_publisher(JointState, "/joint_states", QoSProfile(depth=10))
            t_end = time.monotonic() + 20
            while pub.get_subscription_count() < 1 and time.monotonic() < t_end:
                time.sleep(0.05)
            assert pub.get_subscription_count() == 1, "recorder never matched a volatile pub"
            for _ in range(50):
                pub.publish(JointState(name=["j"], position=[1.0]))
                time.sleep(0.002)
            assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=5))
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)
            for k, v in old.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        os.killpg(group.procs["rec"].pid, signal.SIGINT)
        assert group.procs["rec"].wait(timeout=20) == 0
    assert open_bag(out).counts == {"/joint_states": 50}


def test_recording_a_composed_graph_loses_nothing(tmp_path: Path) -> None:
    """--compose all: the recorder runs in the container and taps its publishers; the
    planner's topic (another process) comes over DDS, transient local, not conflated by the
    shared loop. Every sample is in the bag, and the bag decodes as the per-node one does."""
    res = run_launch(CONFIG_DIR / "paper_plan.yaml", duration=1.0, record=str(tmp_path / "b"),
                     progress=False, isolated=True, compose="all")
    assert res.code == 0, res.message
    rec = res.metrics["recording"]
    assert rec["recorder_host"] == "container" and rec["recorder_exit_code"] == 0
    assert rec["lost_total"] == 0, {t: c for t, c in rec["topics"].items() if c["lost"]}
    assert rec["topics"]["/joint_states"]["recorded"] == 1000
    assert rec["topics"]["/cp_walking/footstep_plan"]["recorded"] >= 1
    assert open_bag(tmp_path / "b").closed
    metrics, _, run, _ = report(tmp_path / "b")  # the bag tells the same walk as the live run
    assert run.n == 1000
    diff = [k for k in METRIC_KEYS if not _same(metrics[k], res.metrics[k])]
    assert not diff, {k: (metrics[k], res.metrics[k]) for k in diff}


def test_report_renders_the_bag_to_a_video(recorded: tuple[Path, dict], tmp_path: Path,
                                           capsys: pytest.CaptureFixture) -> None:
    """``report BAG --video``: qpos from /joint_states and /sim/ground_truth, one frame per
    1/30 s of the recorded ticks; a bag without /joint_states is refused (exit 2, no
    traceback) and writes nothing."""
    import imageio_ffmpeg

    from cp_walking.ros.bags.writer import BagWriter

    bag, _ = recorded
    out = tmp_path / "bag.mp4"
    assert cli_main(["report", str(bag), "--video", str(out), "--video-size", "320x240"]) == 0
    gen = imageio_ffmpeg.read_frames(str(out))
    meta = next(gen)
    frames = [np.frombuffer(f, np.uint8) for f in gen]
    assert tuple(meta["size"]) == (320, 240)
    assert len(frames) == 30  # 1000 ticks at 30 fps: t = 0, 1/30, ..., 29/30 s
    assert all(f.std() > 20 for f in frames)
    assert "Traceback" not in capsys.readouterr().err
    # the same bag without its joint states
    info = open_bag(bag)
    w = BagWriter(tmp_path / "no_js")
    ids = {t: w.add_topic(t, ty) for t, ty in info.topics.items() if t != "/joint_states"}
    for raw in iter_raw(info, list(ids)):
        w.write(ids[raw.topic], raw.log_time_ns, raw.data)
    w.close()
    bad = tmp_path / "bad.mp4"
    assert cli_main(["report", str(tmp_path / "no_js"), "--video", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "/joint_states is not in the bag" in err and "Traceback" not in err
    assert not bad.exists()


TAP_PROBE = """
import sys, time
import rclpy
rclpy.init(args=sys.argv)
from cp_walking_msgs.msg import FootstepPlan
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.ros.bags.recorder_node import RecorderNode
from cp_walking.ros.messages import FOOTSTEP_PLAN, plan_to_msg
from cp_walking.ros.loop import LoopNode
from cp_walking.ros.qos import LATCHED_PUB_QOS, REVISIONS_QOS
rec = RecorderNode()
controller = LoopNode("cp_controller")  # contained: its publishers are tapped
rec.tap_publishers(controller)
# as the cp_controller does when the plan arrives: its revisions' publisher, before the
# recorder took the planner's plan
controller.create_publisher(FootstepPlan, FOOTSTEP_PLAN, REVISIONS_QOS)
planner = LoopNode("footstep_planner")  # outside the container in a launch: not tapped
planner.create_publisher(FootstepPlan, FOOTSTEP_PLAN, LATCHED_PUB_QOS).publish(
    plan_to_msg(load_plan(CONFIG_DIR / "paper_plan.yaml")))
end = time.monotonic() + 10.0
while time.monotonic() < end and rec.received.get("/cp_walking/footstep_plan", 0) < 1:
    rec.lean.spin_once(50_000_000)
print("RECEIVED", rec.received.get("/cp_walking/footstep_plan", 0), sorted(rec.tapped))
for n in (rec, controller, planner):
    n.destroy_node()
rclpy.shutdown()
"""


def test_a_contained_recorder_keeps_the_planners_plan_when_the_controller_publishes_too(
        tmp_path: Path) -> None:
    """The plan topic has two producers: the footstep planner (its own process) and the
    cp_controller's revisions (in the container). Tapping the controller's publisher must not
    drop the recorder's subscription, or the planner's plan is lost whenever the controller
    took it first (1 of 3 full-suite runs under load)."""
    from test_node_process import run_probe

    res = run_probe(TAP_PROBE, "-p", f"output:={tmp_path / 'bag'}", "-p",
                    "topics:=['/cp_walking/footstep_plan']")
    assert res.returncode == 0, res.stderr[-3000:]
    assert "RECEIVED 1 []" in res.stdout, res.stdout + res.stderr[-2000:]
