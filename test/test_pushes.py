"""Pushes (issue 14, item 1): external forces on a body of the simulated robot.

The impulse of a push equals the robot's momentum change; gait phases resolve to the right
tick; the force acts exactly on the steps of its ticks; bad pushes are refused by name.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from cp_walking.app.cli import main as cli_main
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.core.plan.gait import GaitSchedule
from sim_bridge.disturbance import (
    Push,
    PushError,
    PushSchedule,
    TickPush,
    load_push_file,
    parse_push,
    resolve_push,
)
from sim_bridge.physics import BipedSim

PAPER = CONFIG_DIR / "paper_plan.yaml"
DT = 1e-3


def _floating_sim() -> BipedSim:
    """The biped 1 m above the floor with gravity off: no external force but the push."""
    sim = BipedSim()
    sim.model.opt.gravity[:] = 0.0
    sim.reset(np.zeros(12))
    sim.data.qpos[2] += 1.0
    mujoco.mj_forward(sim.model, sim.data)
    return sim


@pytest.mark.parametrize("force,n", [((30.0, -20.0, 10.0), 100), ((0.0, 250.0, 0.0), 7)])
def test_the_impulse_equals_the_momentum_change(force: tuple, n: int) -> None:
    sim = _floating_sim()
    sched = PushSchedule([TickPush(force, "pelvis", 20, n)])
    q = np.zeros(12)
    p = []
    for k in range(20 + n + 30):
        p.append(sim.total_momentum())
        sched.apply(sim, k)
        sim.step(q)
    p.append(sim.total_momentum())
    p = np.array(p)
    impulse = np.array(force) * n * DT
    change = p[-1] - p[0]
    assert np.all(np.abs(change - impulse) <= 0.02 * np.linalg.norm(impulse)), (change, impulse)
    # only the steps of ticks [20, 20 + n) change the momentum (the state of tick 20 + 1 on)
    assert np.allclose(p[:21], p[0], atol=1e-5)
    assert np.allclose(p[20 + n:], p[-1], atol=1e-5)
    assert not np.allclose(p[21], p[20], atol=1e-3)


def test_a_push_on_another_body_and_an_unknown_body() -> None:
    sim = _floating_sim()
    sched = PushSchedule([TickPush((0.0, 0.0, 50.0), "left_shank", 0, 10)])
    sched.check_bodies(sim)
    q = np.zeros(12)
    p0 = sim.total_momentum()
    for k in range(10):
        sched.apply(sim, k)
        sim.step(q)
    assert sim.total_momentum()[2] - p0[2] == pytest.approx(0.5, rel=0.02)
    with pytest.raises(ValueError, match="'torso_x'"):
        PushSchedule([TickPush((1.0, 0, 0), "torso_x", 0, 1)]).check_bodies(sim)


def test_mid_single_support_of_step_2_resolves_to_its_tick() -> None:
    plan = load_plan(PAPER)
    sched = GaitSchedule(plan, 0.05)
    # step 2 starts at t_init + 2 * 0.8 = 2.4 s plan time; walk_start 0.5 s
    mid = resolve_push(Push((10.0, 0, 0), 0.1, at_step=2, at_phase="mid_single_support"),
                       DT, sched, 0.5)
    assert (mid.start, mid.n_ticks) == (3300, 100)
    start = resolve_push(parse_push("10,0,0@step2.single_support_start:0.05"), DT, sched, 0.5)
    assert start.start == 2950  # 2.4 + transfer / 2 (0.1 s plan double support) + 0.5
    end = resolve_push(parse_push("10,0,0@step2.single_support_end:0.05"), DT, sched, 0.5)
    assert end.start == 3650
    assert resolve_push(parse_push("1,2,3@step0.step_start:0.02"), DT, sched, 0.5).start == 1300
    with pytest.raises(PushError, match="'step' = 4: the plan has 4 steps"):
        resolve_push(parse_push("1,0,0@step4.mid_single_support:0.1"), DT, sched, 0.5)


def test_spec_strings_and_files(tmp_path) -> None:
    p = parse_push("30,0,-5.5@1.25:0.1:left_thigh")
    assert p == Push((30.0, 0.0, -5.5), 0.1, at_time=1.25, body="left_thigh")
    tp = resolve_push(p, DT)
    assert (tp.start, tp.n_ticks) == (1250, 100)
    assert resolve_push(parse_push(tp.spec(DT)), DT) == tp  # the bridge gets it back exactly
    f = tmp_path / "s.yaml"
    f.write_text("pushes:\n  - {force: [0, 40, 0], duration: 0.1, at_phase: {step: 2, phase: "
                 "mid_single_support}}\n  - {force: [5, 0, 0], duration: 0.2, at_time: 1.0}\n")
    a, b = load_push_file(f)
    assert (a.at_step, a.at_phase, a.body) == (2, "mid_single_support", "pelvis")
    assert b.at_time == 1.0 and b.force == (5.0, 0.0, 0.0)


@pytest.mark.parametrize("spec,field", [
    ("30,0@1:0.1", "'force'"), ("30,0,x@1:0.1", "'force'"), ("30,0,0@1:-0.1", "'duration'"),
    ("30,0,0@-1:0.1", "'at_time'"), ("30,0,0@1", "WHEN:DURATION"), ("30,0,0", "no '@'"),
    ("30,0,0@stepX.mid_single_support:0.1", "'step'"), ("30,0,0@step1.middle:0.1", "'phase'"),
    ("nan,0,0@1:0.1", "'force'"), ("30,0,0@1:inf", "'duration'")])
def test_bad_push_specs_name_the_field(spec: str, field: str) -> None:
    with pytest.raises(PushError, match=field.replace("(", r"\(")):
        parse_push(spec)


@pytest.mark.parametrize("text,field", [
    ("pushes:\n  - {force: [0, 40], duration: 0.1, at_time: 1}\n", "pushes\\[0\\]: field 'force'"),
    ("pushes:\n  - {force: [0, 40, 0], at_time: 1}\n", "field 'duration' is missing"),
    ("pushes:\n  - {force: [0, 40, 0], duration: 0.1, at_phase: {step: 2}}\n", "'at_phase'"),
    ("pushes:\n  - {force: [0, 4, 0], duration: 0.1, at_time: 1, when: 2}\n", "'when'"),
    ("nopushes: 1\n", "list 'pushes'")])
def test_bad_push_files_name_the_field(tmp_path, text: str, field: str) -> None:
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(PushError, match=field):
        load_push_file(f)


@pytest.mark.parametrize("argv,msg", [
    (["--push", "30,0@1:0.1"], "field 'force'"),
    (["--push", "30,0,0@1:0"], "field 'duration'"),
    (["--push", "30,0,0@1:0.1:nobody"], "unknown body 'nobody'"),
    (["--push", "30,0,0@step9.mid_single_support:0.1"], "field 'step' = 9"),
    (["--push-file", "/nonexistent/s.yaml"], "push file /nonexistent/s.yaml"),
    # beyond the sim bridge's bounds, in process as in the graph
    (["--push", "1e7,0,0@1:0.1"], "above max_push_force 2000 N (sim_bridge parameters)"),
    (["--push", "10,0,0@1:10"], "above max_push_duration 5 s (sim_bridge parameters)")])
def test_the_cli_refuses_bad_pushes_with_exit_2(argv: list[str], msg: str, capsys) -> None:
    for cmd in ("simulate", "launch"):
        assert cli_main([cmd, *argv]) == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err, (cmd, err)


# --- walks: in process and in the graph --------------------------------------------------------
def _diverges_at(a: np.ndarray, b: np.ndarray) -> int:
    """First row in which two logs' columns differ (len if none)."""
    n = min(len(a), len(b))
    rows = np.flatnonzero(np.any((a[:n] != b[:n]).reshape(n, -1), axis=1))
    return int(rows[0]) if rows.size else n


@pytest.fixture(scope="module")
def unpushed():
    from cp_walking.app.runner import run_walk

    return run_walk(load_plan(PAPER), "extended")


PUSH = "0,40,0@1.2:0.1"


@pytest.mark.slow
def test_a_push_changes_the_walk_from_its_tick_on(unpushed) -> None:
    """The force acts on the step of tick 1200: the state of tick 1201 changes, which MuJoCo's
    readings (computed in a step's forward pass) show from the row of tick 1202 on."""
    from cp_walking.app.runner import run_walk

    res = run_walk(load_plan(PAPER), "extended", pushes=[parse_push(PUSH)])
    assert res.pushes == (TickPush((0.0, 40.0, 0.0), "pelvis", 1200, 100),)
    for col in ("com_true", "com", "cp"):
        assert _diverges_at(unpushed.log.column(col), res.log.column(col)) == 1202, col


@pytest.mark.slow
def test_lockstep_with_a_push_is_bit_identical_to_run_walk() -> None:
    from cp_walking.app.launch.graph import run_launch
    from cp_walking.app.runner import run_walk

    pushes = [parse_push(PUSH), parse_push("-20,0,0@step1.mid_single_support:0.05:torso")]
    ref = run_walk(load_plan(PAPER), "extended", pushes=pushes)
    res = run_launch(PAPER, "extended", "lockstep", 2.5, progress=False, isolated=True,
                     compose="all", pushes=pushes)
    assert res.log is not None, res.message
    assert res.metrics["sim_bridge"]["timeouts"] == 0
    n = res.log.n
    assert n == 2500
    for col in ("com", "com_true", "cp", "zmp_desired", "com_cmd"):
        assert np.array_equal(ref.log.column(col)[:n], res.log.column(col)), col


@pytest.mark.slow
def test_lockstep_through_a_fall_is_bit_identical_to_run_walk() -> None:
    """A push the robot does not survive: the controller detects the fall in both at the same
    tick, the safe posture follows, and the rows are identical up to the end of the run
    (the detection plus the hold); the launch exits 1."""
    from cp_walking.app.launch.graph import run_launch
    from cp_walking.app.runner import run_walk

    # 20 N s inward (toward the stance foot's side): beyond what step adjustment recovers
    pushes = [parse_push("0,-200,0@step1.mid_single_support:0.1")]
    ref = run_walk(load_plan(PAPER), "extended", pushes=pushes)
    res = run_launch(PAPER, "extended", "lockstep", progress=False, isolated=True,
                     compose="all", pushes=pushes)
    assert res.log is not None, res.message
    assert res.code == 1
    assert res.metrics["sim_bridge"]["timeouts"] == 0  # the bridge never starved
    assert ref.metrics["fall_detection"] is not None
    for key in ("fell", "fall_detected_by", "fall_detection", "fall_ground_truth_t",
                "duration_s", "steps_completed"):
        assert res.metrics[key] == ref.metrics[key], key
    assert res.log.n == ref.log.n
    for col in ref.log.data:
        assert np.array_equal(ref.log.column(col), res.log.column(col), equal_nan=True), col


@pytest.mark.slow
def test_a_push_on_the_topic_changes_the_lockstep_walk_from_the_tick_it_arrives(
        unpushed) -> None:
    """A WrenchStamped on /sim/push during a lockstep launch acts from the tick the bridge
    was waiting to step: the walk equals the unpushed run_walk up to that tick's readings and
    differs from the second row after it; a NaN force and an unknown body are rejected."""
    import threading
    import time

    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from cp_walking.app.launch.graph import run_launch
    from cp_walking.ros.domain import free_domain

    domain = free_domain()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("push_test", context=ctx)
    pub = node.create_publisher(WrenchStamped, "/sim/push", 10)
    applied: list[tuple[int, str, float]] = []
    node.create_subscription(WrenchStamped, "/sim/push_applied", lambda m: applied.append(
        (m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000,
         m.header.frame_id, m.wrench.force.y)), 1000)
    sim_ns = [0]
    node.create_subscription(Clock, "/clock", lambda m: sim_ns.__setitem__(
        0, m.clock.sec * 1_000_000_000 + m.clock.nanosec), 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stop = threading.Event()

    def pusher() -> None:
        while not stop.is_set() and pub.get_subscription_count() < 1:
            ex.spin_once(0.05)
        # push once the walk is under way, by sim time (the bridge's /clock), not wall time:
        # a wall-clock delay put the push at the end of a fast run (43 of its 50 ticks)
        while not stop.is_set() and sim_ns[0] < 1_500_000_000:
            ex.spin_once(0.01)
        for frame, fy in (("pelvis", float("nan")), ("no_such_body", 40.0),
                          ("pelvis:0.05", 40.0)):
            m = WrenchStamped()
            m.header.frame_id = frame
            m.wrench.force.y = fy
            pub.publish(m)
        while not stop.is_set():
            ex.spin_once(0.05)

    th = threading.Thread(target=pusher, daemon=True)
    th.start()
    try:
        # (the bridge takes live pushes only from the nodes named: origin checks)
        res = run_launch(PAPER, "extended", "lockstep", 4.0, progress=False, domain_id=domain,
                         compose="all", push_sources=["push_test"])
    finally:
        time.sleep(0.5)
        stop.set()
        th.join(5)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert res.log is not None, res.message
    stats = res.metrics["sim_bridge"]
    assert stats.get("pushes_rejected") == 2, stats
    assert stats.get("pushes_live") == 1, stats
    assert applied, "no sim/push_applied message"
    ticks = [k for k, _, _ in applied]
    k0 = ticks[0]
    assert ticks == list(range(k0, k0 + 50)), "50 consecutive ticks (0.05 s)"
    assert {(b, f) for _, b, f in applied} == {("pelvis", 40.0)}
    assert k0 < res.log.n - 3, "the push came after the run"
    for col in ("com_true", "cp"):
        assert _diverges_at(unpushed.log.column(col), res.log.column(col)) == k0 + 2, col


@pytest.mark.slow
def test_a_bag_shows_each_push_and_the_report_plot_draws_it(tmp_path) -> None:
    """``cp-walking launch --push --record``: sim/push_applied in the bag gives the pushes
    back by tick; ``cp-walking report --plot`` draws them (the plot differs from one without)."""
    from cp_walking.app.evaluation.bag_report import load_pushes, report
    from cp_walking.app.evaluation.cp_tracking_plot import plot_cp_tracking
    from cp_walking.ros.bags.reader import open_bag

    bag = tmp_path / "bag"
    argv = ["launch", "--duration", "1.6", "--isolated-domain", "--compose", "all",
            "--record", str(bag), "--push", PUSH, "--push", "5,0,0@1.5:0.02:torso"]
    assert cli_main(argv) == 0
    info = open_bag(bag)
    assert load_pushes(info) == [TickPush((0.0, 40.0, 0.0), "pelvis", 1200, 100),
                                 TickPush((5.0, 0.0, 0.0), "torso", 1500, 20)]
    assert info.counts["/sim/push_applied"] == 120
    _, log, run, _ = report(bag)
    plain, pushed = tmp_path / "plain.png", tmp_path / "pushed.png"
    plot_cp_tracking({run.controller: log}, plain)
    plot_cp_tracking({run.controller: log}, pushed, pushes=load_pushes(info))
    assert plain.read_bytes() != pushed.read_bytes()
    assert cli_main(["report", str(bag), "--plot", str(tmp_path / "r.png")]) == 0


@pytest.mark.slow
@pytest.mark.parametrize("value,msg", [
    ("['1,0,0@step1.mid_single_support:0.1']", "the bridge takes sim times only"),
    ("['1,0,0@1:0.1:nobody']", "unknown body 'nobody'"),
    ("['1,0@1:0.1']", "field 'force'")])
def test_the_bridge_refuses_a_bad_pushes_parameter(value: str, msg: str) -> None:
    import os
    import subprocess
    import sys

    env = {**os.environ, "ROS_DOMAIN_ID": "219", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    r = subprocess.run([sys.executable, "-m", "sim_bridge.node", "--ros-args", "-p",
                        f"pushes:={value}"], capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 2, r.stderr[-500:]
    out = r.stdout + r.stderr
    assert "parameter 'pushes'" in out and msg in out and "Traceback" not in out, out[-500:]
