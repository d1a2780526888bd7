"""Fault injection on the launched graph: hostile messages, falls, two launches at once,
Ctrl-C while recording, bad parameters. Each run is checked against an independent observer of
the ground truth (test/fault_injector.py) and, in lockstep, against the in-process walk.

The launches run as `cp-walking launch` subprocesses in a domain of their own (a free one, as
the caller's ROS_DOMAIN_ID with localhost discovery: the launch honours the caller's domain).
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager
from pathlib import Path

import pytest

from cp_walking.app.evaluation.metrics import BY_CONTROLLER, BY_GROUND_TRUTH, FALL_HOLD_S
from cp_walking.app.runner import run_walk
from cp_walking.core.control.fall_detection import FallCriterion
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE
from cp_walking.core.plan.footsteps import Footstep, load_plan, save_plan
from cp_walking.core.sensors import TICK_NS, stamp_to_seconds
from cp_walking.ros.domain import free_domain
from cp_walking.ros.stall import STALL_LAG_TICKS

pytestmark = pytest.mark.slow  # ROS processes, a graph or full walks: not in the fast tier

HERE = Path(__file__).resolve().parent
INJECTOR = HERE / "fault_injector.py"
PAPER = load_plan(CONFIG_DIR / "paper_plan.yaml")
SHORT = dataclasses.replace(PAPER, steps=PAPER.steps[:2], t_final=0.5)  # 3.4 s of sim time
#: strides the robot cannot walk (44 cm in 0.3 s): it falls
FALLING = dataclasses.replace(PAPER, t_final=0.5, steps=tuple(
    Footstep(s.side, 0.44 * (i + 1), s.y, 0.0, 0.3) for i, s in enumerate(PAPER.steps[:3])))


def _cli() -> list[str]:
    cli = Path(sys.executable).parent / "cp-walking"
    return [str(cli)] if cli.exists() else [sys.executable, "-m", "cp_walking.app.cli"]


def _local_env(domain: int | None = None) -> dict[str, str]:
    """The caller's environment in ``domain`` (default: a free one), discovery on this host."""
    return dict(os.environ, ROS_DOMAIN_ID=str(free_domain() if domain is None else domain),
                ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


@contextmanager
def _running(argv: Sequence[str], log: Path, env: dict[str, str] | None = None
             ) -> Iterator[subprocess.Popen]:
    """A launch process in its own session, its stderr to ``log``; SIGKILLed with its
    process group when the block ends while it still runs."""
    proc = subprocess.Popen(list(argv), env=env, stdout=subprocess.DEVNULL,
                            stderr=log.open("w"), start_new_session=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _wait_for(path: Path, text: str, proc: subprocess.Popen, timeout: float = 90.0) -> None:
    end = time.monotonic() + timeout
    while text not in path.read_text():
        assert proc.poll() is None, path.read_text()
        assert time.monotonic() < end, path.read_text()
        time.sleep(0.05)


#: the injector's second node, which the hostile runs name as a command and push source
TRUSTED = "trusted_client"
#: what the injector forges from its foreign node (not the graph's, not named anywhere)
FORGED = "labelled,unlabelled,forged_plan,big_plan,push"


def _trusting_params(tmp: Path) -> Path:
    """The package's params with the bridge taking commands and pushes from :data:`TRUSTED`
    too (so that its malformed and out-of-bounds input reaches the content checks)."""
    import yaml

    params = yaml.safe_load(DEFAULT_PARAMS_FILE.read_text())
    # a lockstep tick waits up to 10 s of wall time for its command, not 0.5 s: a hostile
    # message that cost a command still times the tick out, a test process starved of CPU
    # for half a second (the machine shared with other work) does not
    params["/**/sim_bridge"]["ros__parameters"].update(
        accept_commands_from=[TRUSTED], accept_pushes_from=[TRUSTED], command_timeout=10.0)
    out = tmp / "trusting.yaml"
    out.write_text(yaml.safe_dump(params))
    return out


def _launch(tmp: Path, plan, mode: str = "lockstep", faults: str = "",  # noqa: ANN001
            extra: tuple[str, ...] = (), trusted: bool = False
            ) -> tuple[int, dict, dict, str, int]:
    """One `cp-walking launch` (composed) in a free domain given as the caller's, with the
    injector (``faults``) joining once the processes started (with its :data:`TRUSTED` node
    and a params file naming it, ``trusted``). Returns the exit code, the metrics, the
    injector's report, the launch's log and the domain."""
    if trusted:
        extra = (*extra, "--params", str(_trusting_params(tmp)))
    plan_file = tmp / "plan.yaml"
    save_plan(plan, plan_file)
    domain = free_domain()
    env = _local_env(domain)
    log, metrics, report = tmp / "launch.log", tmp / "metrics.json", tmp / "report.json"
    inj = None
    try:
        with _running([*_cli(), "launch", "--plan", str(plan_file), "--mode", mode, "--compose",
                       "all", "--metrics", str(metrics), *extra], log, env) as proc:
            _wait_for(log, "started container", proc)
            inj = subprocess.Popen([sys.executable, str(INJECTOR), "--domain", str(domain),
                                    "--faults", faults, "--report", str(report),
                                    *(["--trusted", TRUSTED] if trusted else [])], env=env,
                                   stderr=subprocess.DEVNULL)
            rc = proc.wait(240)
    finally:
        if inj is not None:
            inj.send_signal(signal.SIGINT)
            inj.wait(20)
    return (rc, json.loads(metrics.read_text()), json.loads(report.read_text()),
            log.read_text(), domain)


@pytest.fixture(scope="module")
def clean_short() -> dict:
    return run_walk(SHORT, "extended").metrics


#: the metrics a hostile lockstep run must share with the clean in-process walk, to the bit
EXACT = ("cp_error_mean_abs_x_mm", "cp_error_mean_abs_y_mm", "cp_error_max_abs_x_mm",
         "cp_error_max_abs_y_mm", "zmp_in_support_fraction", "steps_completed", "fell")


def _assert_foreign_named(log: str, bridge: dict) -> None:
    """The forged input of /fault_injector was dropped by origin at every reader, each named
    once with its node and GID, and counted per publisher by the bridge."""
    for topic in ("/joint_position_controller/commands", "/cp_walking/footstep_plan",
                  "/sim/push"):
        assert f"foreign publisher on {topic}: node '/fault_injector' (gid " in log, topic
    # once per reader of the plan (estimator, CP controller, whole-body, bridge), not per message
    assert log.count("foreign publisher on /cp_walking/footstep_plan: node '/fault_injector'") \
        == 4, log.count("foreign publisher on /cp_walking/footstep_plan")
    dropped = bridge["foreign"]
    cmds = dropped["/joint_position_controller/commands"]
    assert any(k.startswith("/fault_injector (") and n > 0 for k, n in cmds.items()), cmds
    assert any(k.startswith("/fault_injector (") for k in dropped["/sim/push"]), dropped


def _assert_sets_refused(rep: dict) -> None:
    """Each parameter set of the injector's ``params`` was answered, refused with a reason."""
    from fault_injector import REFUSED_SETS

    sets = rep["param_sets"]
    assert [tuple(r[:3]) for r in sets] == list(REFUSED_SETS), sets
    for target, name, _value, ok, reason in sets:
        assert ok is False and reason, (target, name, reason)
        why = {"use_sim_time": "use_sim_time cannot change on a running node",
               "t_ech": "out of range", "k_f": "out of range"}.get(name, "read-only")
        assert why in reason, (target, name, reason)


def test_hostile_messages_leave_a_lockstep_walk_bit_identical(tmp_path: Path,
                                                                clean_short: dict) -> None:
    """Every 20th tick, wrong-length and NaN commands from a volatile publisher the bridge
    takes commands from (a named source), a best-effort publisher, NaN and future-stamped
    wrenches, a short JointState, and a finite unlabelled command from the named source:
    each is dropped and named. From a foreign node: every real command answered again +0.05
    rad, labelled and unlabelled; forged plan revisions (1, 4294967295, 0) and ten 10,000-step
    plans; 1e7 N and 50 N pushes; from the named source, pushes beyond the bounds. The walk
    is the in-process walk to the bit, no tick is lost or waited for, the foreign node is
    named."""
    rc, m, rep, log, domain = _launch(
        tmp_path, SHORT, "lockstep",
        f"commands,wrench,future,joint_states,qos,trusted_unlabelled,big_push,params,{FORGED}",
        trusted=True)
    assert rc == 0, log[-3000:]
    assert m["ros_domain_id"] == domain  # the caller's domain
    assert m["fell"] is False and rep["gt_fallen"] is False
    assert m["steps_completed"] == m["steps_planned"] == 2
    assert all(n > 0 for n in rep["injected"].values()), rep
    assert m["missing_ticks"] == {"state": 0, "cp": 0, "com": 0, "gt": 0}
    bridge = m["sim_bridge"]
    assert bridge["timeouts"] == 0 and bridge["rejected"] > 0, bridge
    # (the injector goes on after the bridge's statistics are written: at most its counts)
    assert 0 < bridge["unlabelled"] <= rep["injected"]["trusted_unlabelled"], bridge
    assert 2 <= bridge.get("pushes_rejected", 0) <= rep["injected"]["big_push"], bridge
    assert "pushes_live" not in bridge, bridge
    for key in EXACT:
        assert m[key] == clean_short[key], key
    assert rep["foreign_nonfinite_commands"] == 0  # the controllers never sent one
    assert "/left_foot_ft/wrench: left: non-finite value(s)" in log
    assert "message from the future dropped" in log  # the 100000-tick one
    assert "/joint_states: joint_states: " in log  # dropped, named
    assert "QoS incompatible on /joint_position_controller/commands" in log
    _assert_foreign_named(log, bridge)
    _assert_sets_refused(rep)
    # logged once per publisher (the run statistics line counts them: "): <reason>")
    assert log.count("rejected: an unlabelled command (no 'tick=k' label) answers no "
                     "lockstep tick") == 1
    assert log.count("rejected: push beyond its bound (force)") == 1
    assert log.count("rejected: push beyond its bound (duration)") == 1


def test_hostile_messages_in_real_time_report_the_truth(tmp_path: Path) -> None:
    """The hostile messages and the forged input of the lockstep test (without the best-effort
    publisher and the unlabelled command of the named source, which real time applies as it
    comes): the reports are the truth, and the forged input is dropped and named."""
    rc, m, rep, log, _ = _launch(tmp_path, SHORT, "realtime",
                                 f"commands,wrench,future,joint_states,big_push,params,"
                                 f"{FORGED}", trusted=True)
    # a fall is the ground truth's or the controller's (the run then ends before the truth's)
    assert m["fell"] == (rep["gt_fallen"] or m["fall_detection"] is not None), log[-3000:]
    assert rc == (1 if m["fell"] else 0), log[-3000:]
    if not m["fell"]:
        assert m["steps_completed"] == 2
    assert m["sim_bridge"]["rejected"] > 0
    assert set(m["missing_ticks"]) == {"state", "cp", "com", "gt"}  # counted, not an abort
    _assert_foreign_named(log, m["sim_bridge"])
    _assert_sets_refused(rep)
    assert "pushes_live" not in m["sim_bridge"]


def test_a_live_gain_set_during_a_lockstep_walk_changes_it_from_a_logged_tick(
        tmp_path: Path, clean_short: dict) -> None:
    """``t_ech`` set on the running cp_controller: successful, logged with the tick it takes
    effect at, and the walk is no longer the clean one (it walks on). The bag records the set
    stamped with that tick, and a rerun of the cp_controller on the bag applies it there: the
    recorded CP commands again, to the bit."""
    from fault_injector import LIVE_SET, PLAN_TICK

    from cp_walking.app.evaluation.bag_report import report
    from cp_walking.app.rerun import rerun
    from cp_walking.ros.bags.live_sets import LiveSet, live_sets
    from cp_walking.ros.bags.reader import open_bag

    bag = tmp_path / "bag"
    rc, m, rep, log, _ = _launch(tmp_path, SHORT, "lockstep", "live_param",
                                 extra=("--record", str(bag)))
    assert rc == 0, log[-3000:]
    assert rep["param_sets"] == [[*LIVE_SET, True, ""]], rep
    target, name, value = LIVE_SET
    applied = re.search(rf"\[{target}\]: tick (\d+): live parameter\(s\) applied: {name} = "
                        rf"{value!r} \(was ", log)
    assert applied is not None, log[-3000:]
    tick = int(applied.group(1))
    assert PLAN_TICK <= tick < m["duration_s"] * 1e3  # set at tick 200 on
    assert m["steps_completed"] == 2 and m["sim_bridge"]["timeouts"] == 0
    assert m["cp_error_mean_abs_x_mm"] != clean_short["cp_error_mean_abs_x_mm"]
    info = open_bag(bag)
    assert live_sets(info) == [LiveSet(tick, f"/{target}", {name: value})]
    assert report(bag)[0]["live_parameter_sets"] == [
        {"tick": tick, "node": f"/{target}", "values": {name: value}}]
    res = rerun(info, ["cp_controller"], domain_id=free_domain())
    for d in res.topics.values():
        assert d.compared > tick and d.missing == 0 and d.max_dev == 0.0, d


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_fall_detected_by_the_controller_exits_1_before_the_ground_truth(
        tmp_path: Path, mode: str) -> None:
    """The controller sees the fall from its sensors, says so (one error line, the latched
    fall message), keeps commanding (its safe posture: no lockstep timeout) and the run ends
    FALL_HOLD_S later with exit 1, though the ground truth has not tripped yet. In lockstep
    the metrics are run_walk's, and ``report`` on the bag says the same fall."""
    bag = tmp_path / "bag"
    rc, m, rep, log, _ = _launch(tmp_path, FALLING, mode,
                                 extra=("--record", str(bag)) if mode == "lockstep" else ())
    assert rc == 1 and m["fell"] is True, log[-2000:]
    assert m["fall_detected_by"][0] == BY_CONTROLLER, m
    d = m["fall_detection"]
    assert d["criterion"] in {str(c) for c in FallCriterion}
    assert f"FALL detected from the sensors, tick={d['tick']}: {d['criterion']}: " in log
    assert f"the controller detected a fall at tick {d['tick']}: {d['message']}" in log
    assert m["duration_s"] == stamp_to_seconds((d["tick"] + round(FALL_HOLD_S * 1e3))
                                               * TICK_NS)
    if mode == "lockstep":
        walk = run_walk(FALLING, "extended")
        ref = walk.metrics
        for key in ("fell", "fall_detected_by", "fall_detection", "fall_ground_truth_t",
                    "duration_s", "steps_completed", "cp_error_mean_abs_x_mm"):
            assert m[key] == ref[key], key
        assert m["fall_detected_by"] == [BY_CONTROLLER]  # the ground truth had not tripped
        assert m["sim_bridge"]["timeouts"] == 0  # commands kept coming after the detection
        from cp_walking.app.evaluation.bag_report import controller_fall, report
        from cp_walking.ros.bags.reader import open_bag

        # the recorded cp_walking_msgs/Fall carries the stage's fall record, bit for bit
        assert controller_fall(open_bag(bag)) == (d["tick"], walk.fall)
        r = report(bag)[0]
        for key in ("fell", "fall_detected_by", "fall_detection", "fall_ground_truth_t",
                    "steps_completed"):
            assert r[key] == m[key], (key, r[key], m[key])


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_fall_the_controller_misses_ends_at_the_ground_truth(tmp_path: Path,
                                                               mode: str) -> None:
    """The fall detector's thresholds at their maxima: the ground truth ends the run at the
    tick it trips, and the bridge steps nothing after it.

    What the design guarantees is the end of the run, not the detector's silence: a robot
    tumbling over may still trip a criterion at its maximum (a CP metres off while the
    estimator's velocity spikes at an impact) just before a body touches the floor. In
    lockstep the run is deterministic and the detector stays silent until the ground truth; in
    real time the control runs decimated on extrapolated commands, so the trajectory differs
    from run to run, and a detection, when there is one, must fall within the hold after
    which it would have ended the run itself (then the ground truth came first)."""
    params = tmp_path / "params.yaml"
    text = DEFAULT_PARAMS_FILE.read_text()
    for name, high in (("fall_cp_distance", "5.0"), ("fall_tilt", "1.57"),
                       ("fall_com_drop", "1.0"), ("fall_no_contact_time", "10.0")):
        text = re.sub(rf"^(\s+{name}:) \S+", rf"\g<1> {high}", text, count=1, flags=re.M)
    params.write_text(text)
    rc, m, rep, log, _ = _launch(tmp_path, FALLING, mode, extra=("--params", str(params)))
    assert rep["gt_fallen"] is True, log[-2000:]
    assert rc == 1 and m["fell"] is True, log[-2000:]
    assert BY_GROUND_TRUTH in m["fall_detected_by"], m
    detection = m["fall_detection"]
    if mode == "lockstep":
        assert detection is None or detection["t"] >= m["fall_ground_truth_t"] - 1e-9, m
    elif detection is not None:
        assert m["fall_ground_truth_t"] <= detection["t"] + FALL_HOLD_S + 1e-9, m
    fell_at = m["sim_bridge"]["fell_at_tick"]
    assert m["sim_bridge"]["ticks"] == fell_at  # nothing stepped after the fall
    assert m["duration_s"] <= fell_at * 1e-3 + 1e-9  # up to the first fall detected
    assert "the robot fell at tick" in log


def test_two_launches_at_once_each_in_its_own_domain(tmp_path: Path) -> None:
    procs = []
    for k in range(2):
        out = tmp_path / f"m{k}.json"
        procs.append((subprocess.Popen([*_cli(), "launch", "--duration", "1.2", "--compose",
                                        "all", "--isolated-domain", "--metrics", str(out)],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                       text=True), out))
    results = [(p.wait(240), p.stderr.read(), out) for p, out in procs]
    for rc, err, _ in results:
        assert rc == 0, err[-2000:]
    domains = {json.loads(out.read_text())["ros_domain_id"] for _, _, out in results}
    assert len(domains) == 2


def test_ctrl_c_while_recording_keeps_the_bag_and_the_metrics(tmp_path: Path) -> None:
    from cp_walking.ros.bags.reader import open_bag

    bag, metrics, log = tmp_path / "bag", tmp_path / "m.json", tmp_path / "launch.log"
    with _running([*_cli(), "launch", "--compose", "all", "--isolated-domain", "--record",
                   str(bag), "--metrics", str(metrics)], log) as proc:
        _wait_for(log, "step 0 of 4", proc)
        os.killpg(proc.pid, signal.SIGINT)
        rc = proc.wait(60)
    assert rc == 130, log.read_text()[-2000:]
    m = json.loads(metrics.read_text())
    assert m["exit_reason"] == "interrupted" and m["fell"] is False
    assert m["ticks_observed"] > 0
    info = open_bag(bag)
    assert info.closed and sum(info.counts.values()) > 0


@pytest.mark.parametrize(("change", "phrase"), [
    ({"cp_controller": {"t_ech": -0.1}},
     "node 'cp_controller': parameter 't_ech' = -0.1 is out of range [0.001, 2.0]"),
    ({"cp_controller": {"controller": "mpc"}},
     "parameter 'controller' = 'mpc' must be one of ['lip', 'extended']"),
    ({"cp_controller": {"walk_start_time": "soon"}},
     "parameter 'walk_start_time' must be a double"),
    ({"sim_bridge": {"encoder_bits": 4}}, "parameter 'encoder_bits' = 4 is out of range"),
])
def test_bad_parameters_exit_2_before_any_process_starts(tmp_path: Path, change: dict,
                                                          phrase: str) -> None:
    import yaml

    params = yaml.safe_load(DEFAULT_PARAMS_FILE.read_text())
    for node, values in change.items():
        params[f"/**/{node}"]["ros__parameters"].update(values)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(params))
    for cmd in (["launch", "--isolated-domain"], ["simulate"]):
        out = subprocess.run([*_cli(), *cmd, "--params", str(bad), "--controller", "lip"],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 2, out.stderr[-2000:]
        assert phrase in out.stderr, out.stderr[-2000:]
        assert "started" not in out.stderr and "Traceback" not in out.stderr


def test_two_launches_under_one_namespace_both_exit_3_naming_the_other(tmp_path: Path) -> None:
    """Two `launch --namespace r1` in one domain, the second 0.5 s after the first (before the
    first one's publishers exist, so the start-up check passes): each sees the other's nodes
    under its namespace while it runs, stops with exit 3 naming them, and reports no walk of
    the other's."""
    plan_file = tmp_path / "plan.yaml"
    save_plan(SHORT, plan_file)
    env = _local_env()
    procs, logs = [], []
    with ExitStack() as running:
        for name in ("a", "b"):
            logs.append(tmp_path / f"{name}.log")
            procs.append(running.enter_context(_running(
                [*_cli(), "launch", "--plan", str(plan_file), "--mode", "lockstep",
                 "--compose", "all", "--namespace", "r1", "--metrics",
                 str(tmp_path / f"{name}.json")], logs[-1], env)))
            time.sleep(0.5)
        codes = [p.wait(240) for p in procs]
    texts = [log.read_text() for log in logs]
    assert codes == [3, 3], [t[-2000:] for t in texts]
    for name, text in zip(("a", "b"), texts, strict=True):
        assert "another graph runs under namespace /r1 in ROS_DOMAIN_ID=" in text, text[-2000:]
        # (the launchers, or the graphs' nodes: whichever discovery showed first)
        assert re.search(r"another graph runs under namespace /r1 in ROS_DOMAIN_ID=\d+: "
                         r"2 nodes named /r1/\w+", text), text[-2000:]
        m = json.loads((tmp_path / f"{name}.json").read_text())
        assert m["exit_reason"].startswith("another graph runs under namespace /r1"), m
        assert m["fall_detected_by"] == [] and "the controller detected a fall" not in text


def test_a_failed_recording_ends_with_its_reason_and_its_report_says_so(tmp_path: Path) -> None:
    """`launch --record` whose bag cannot grow past 4 MB (RLIMIT_FSIZE on the launch and its
    processes, as a full disk: the writes fail with EFBIG): exit 3, and the metrics'
    exit_reason names the failed recording instead of saying the robot walked; `report` on
    the partial bag says so first, in its metrics, and with exit 3 (unless
    --allow-incomplete)."""
    plan_file = tmp_path / "plan.yaml"
    save_plan(SHORT, plan_file)
    metrics, log = tmp_path / "metrics.json", tmp_path / "launch.log"
    cmd = " ".join([*_cli(), "launch", "--plan", str(plan_file), "--mode", "lockstep",
                    "--compose", "all", "--record", str(tmp_path / "bag"), "--metrics",
                    str(metrics)])
    with _running(["bash", "-c", f"ulimit -f 4096; exec {cmd}"], log, _local_env()) as proc:
        rc = proc.wait(240)
    text = log.read_text()
    m = json.loads(metrics.read_text())
    assert rc == 3, text[-3000:]
    assert m["exit_reason"].startswith("recording failed"), (m["exit_reason"], text[-2000:])
    assert m["recording"]["error"], m["recording"]
    # the report on what was recorded says in its first line that the run is not all there
    out = tmp_path / "report.json"
    rep = subprocess.run([*_cli(), "report", str(tmp_path / "bag"), "--metrics", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert rep.returncode == 3, rep.stdout + rep.stderr
    assert rep.stdout.startswith("INCOMPLETE bag: the recording stops at tick "), rep.stdout
    r = json.loads(out.read_text())
    assert r["complete"] is False and r["ticks_expected"] == 3900, r
    assert r["ticks_missing"] > 0 and r["messages_missing"]["gt"] > 0, r
    allowed = subprocess.run([*_cli(), "report", str(tmp_path / "bag"), "--allow-incomplete"],
                             capture_output=True, text=True, timeout=120)
    assert allowed.returncode == 0, allowed.stdout + allowed.stderr  # (it walked so far)


def test_a_stopped_node_is_named_by_the_launcher_in_real_time(tmp_path: Path) -> None:
    """SIGSTOP of the estimator's process for 3 s during a real-time walk (one process per
    node): the launcher and the sim bridge name it as stalled (throttled), the metrics list
    it, and so does ``report`` on the bag (rows on the 250 Hz control ticks); the exit code
    is the ground truth's as ever."""
    plan_file = tmp_path / "plan.yaml"
    save_plan(SHORT, plan_file)
    log, metrics, bag = tmp_path / "launch.log", tmp_path / "metrics.json", tmp_path / "bag"
    with _running([*_cli(), "launch", "--plan", str(plan_file), "--mode", "realtime",
                   "--compose", "none", "--metrics", str(metrics), "--record", str(bag)], log,
                  _local_env()) as proc:
        _wait_for(log, "graph connected; walking", proc)
        pid = int(re.search(r"started state_estimator \(pid (\d+)\)", log.read_text())[1])
        time.sleep(1.5)  # into the walk (it starts at 0.5 s): the bag has a part of it
        os.kill(pid, signal.SIGSTOP)
        time.sleep(3.0)  # the fault's length, not an assertion
        os.kill(pid, signal.SIGCONT)
        rc = proc.wait(240)
    text = log.read_text()
    m = json.loads(metrics.read_text())
    assert "node 'state_estimator' has answered nothing since tick " in text, text[-3000:]
    lines = [ln for ln in text.splitlines() if "has answered nothing" in ln]
    assert all("'state_estimator'" in ln for ln in lines), lines  # the first silent one only
    launcher = [ln for ln in lines if ln.startswith("[launch] ")]
    assert len(launcher) <= 4 + 1, lines  # once a second at most over the 3 s
    assert m["stalled_nodes"]["state_estimator"]["lag_ticks"] > 500, m["stalled_nodes"]
    # fell: 1; walked the plan: 0; standing with steps not walked: 3, the node named
    walked = m["steps_completed"] == m["steps_planned"]
    assert rc == (1 if m["fell"] else 0 if walked else 3), text[-3000:]
    if rc == 3:
        assert m["exit_reason"].startswith("node 'state_estimator' stalled after tick "), m
    bridge = [ln for ln in lines if "[sim_bridge]: " in ln]
    assert bridge and len(bridge) <= 3 + 1, lines  # once a second of sim time at most
    assert set(m["sim_bridge"]["stalled_nodes"]) == {"state_estimator"}, m["sim_bridge"]
    out = tmp_path / "report.json"
    rep = subprocess.run([*_cli(), "report", str(bag), "--metrics", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert rep.returncode == rc, rep.stdout + rep.stderr  # the launcher's exit code
    assert "STALLED: node 'state_estimator' answered nothing after tick" in rep.stdout
    r = json.loads(out.read_text())
    assert set(r["stalled_nodes"]) == {"state_estimator"}, r["stalled_nodes"]
    # more than the stall lag: the 3 s stop lagged it by over 2000 sim ticks in 19 of 20 runs,
    # by 860 in one (2026-12-22: the bridge ran slow during the stop, cause not found)
    assert r["stalled_nodes"]["state_estimator"]["lag_ticks"] > STALL_LAG_TICKS, r
    assert r["complete"] is True and r["fell"] == m["fell"], r
    # the steps the controllers ran, as the launcher says (not those of the plan's clock)
    assert r["steps_completed"] == m["steps_completed"], (r, m)
