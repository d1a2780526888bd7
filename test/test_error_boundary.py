"""One error boundary per entry point (issue 23): ``cli.main`` turns a :class:`CpWalkingError`
(bad input) or an :class:`OSError` (a user file) into one line ``cp-walking COMMAND: ...`` and
exit 2; any other exception is a bug and propagates, from a pool's worker too: never exit 2,
a fell row or a ``raised`` record. The walks are stand-ins (no MuJoCo); the pools are real (spawned
processes running a stand-in worker function)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
import yaml

from cp_walking.app import cli, push_test, suite
from cp_walking.app.campaign import backends
from cp_walking.core.errors import EstimationError
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import FootstepPlan

PAPER = CONFIG_DIR / "paper_plan.yaml"
WALK = "cp_walking.app.runner.run_walk"  # the walk every command imports when it runs


def _boom(*_args: object, **_kwargs: object) -> Any:  # noqa: ANN401 - stands in for anything
    """A bug: what no walk reports on purpose (module level: a spawned worker can run it)."""
    raise RuntimeError("boom")


def _refused(*_args: object, **_kwargs: object) -> Any:  # noqa: ANN401 - stands in for run_walk
    """A walk a stage refuses to go on with: a deliberate error, the walk's result."""
    raise EstimationError("no foot in contact")


def _walked(plan: FootstepPlan, *_args: object, **_kwargs: object) -> SimpleNamespace:
    """A run_walk stand-in: every step walked, no fall."""
    n = len(plan.steps)
    return SimpleNamespace(metrics={"fell": False, "steps_completed": n, "steps_planned": n},
                           late_liftoffs=0)


def _die(*_args: object) -> None:
    """A worker process that dies (killed, out of memory)."""
    os._exit(1)


def _run(argv: list[str], capsys: pytest.CaptureFixture) -> tuple[int, str, list[str]]:
    """``cp-walking ARGV`` in this process: exit code, stdout, stderr lines."""
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err.splitlines()


def _bad_plan(path: Path) -> Path:
    """The paper plan with step 1 beyond reach."""
    d = yaml.safe_load(PAPER.read_text())
    d["plan"]["steps"][1]["x"] = 1.5
    path.write_text(yaml.safe_dump(d))
    return path


# ---------------------------------------------------------------- bad input: exit 2, one line


def test_a_cp_walking_error_of_each_command_is_one_line_and_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    missing = tmp_path / "nope.yaml"
    bad = _bad_plan(tmp_path / "bad.yaml")
    cases = [
        (["simulate", "--plan", str(missing)],
         f"cp-walking simulate: bad plan {missing} for the robot biped: [Errno 2]"),
        (["simulate", "--robot", "nao"], "cp-walking simulate: bad robot nao: "),
        (["suite", "--plans", str(bad)], f"cp-walking suite: bad plan {bad}: step 1 field 'x'"),
        (["push-test", "--duration", "0"], "cp-walking push-test: --duration = 0.0 must be"),
        (["campaign", "--seeds", "0"], "cp-walking campaign: --seeds 0: need at least one"),
    ]
    for argv, culprit in cases:
        code, out, err = _run(argv, capsys)
        assert code == 2 and out == "", (argv, out)
        assert len(err) == 1 and err[0].startswith(culprit), (argv, err)


def test_two_bad_suite_plans_are_named_on_one_line(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    a, b = _bad_plan(tmp_path / "a.yaml"), _bad_plan(tmp_path / "b.yaml")
    code, _out, err = _run(["suite", "--plans", str(a), str(b)], capsys)
    assert code == 2 and len(err) == 1
    assert f"bad plan {a}: " in err[0] and f"; bad plan {b}: " in err[0], err


def test_an_unwritable_output_file_is_one_line_naming_it(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(WALK, _walked)
    out = tmp_path / "missing" / "rows.json"
    code, _out, err = _run(["suite", "--plans", str(PAPER), "--controller", "lip",
                            "--jobs", "1", "--json", str(out)], capsys)
    assert code == 2
    assert err[-1].startswith("cp-walking suite: [Errno 2] ") and str(out) in err[-1], err
    assert err[-2].startswith("[suite] 1/1 paper_plan lip: walked")  # it walked, then failed


def test_a_bad_bag_is_one_line_naming_it_and_exit_2(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture) -> None:
    missing = tmp_path / "no_bag"
    for command, culprit in (("report", f"bag {missing} does not exist"),
                             ("replay", f"bag {missing} does not exist"),
                             ("bag-recover", f"bag {missing} does not exist")):
        code, out, err = _run([command, str(missing)], capsys)
        assert code == 2 and out == "", (command, out)
        assert len(err) == 1 and err[0].startswith(f"cp-walking {command}: {culprit}"), err
    code, out, err = _run(["report", str(missing), "--video", str(tmp_path / "v.mp4"),
                           "--video-size", "3x"], capsys)
    assert code == 2 and out == "" and err == [
        "cp-walking report: --video-size '3x': expected WIDTHxHEIGHT, e.g. 640x480"], err


def test_a_bad_terrain_argument_is_one_line_naming_the_kind_and_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out_dir = tmp_path / "t"
    stairs = ["terrain", "stairs", "--rise", "0.1", "--run", "0.3", "--count", "3"]
    cases = [
        (["terrain", "stairs", "--rise", "0.2", "--run", "0.3", "--count", "3"],
         "cp-walking terrain stairs: step 0 field 'z': step height +0.200 m"),
        ([*stairs, "--robot", "nao"], "cp-walking terrain stairs: unknown robot 'nao'"),
    ]
    for argv, culprit in cases:
        code, out, err = _run([*argv, "--out", str(out_dir)], capsys)
        assert code == 2 and out == "", (argv, out)
        assert len(err) == 1 and err[0].startswith(culprit), (argv, err)
        assert not out_dir.exists()
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, out, err = _run([*stairs, "--out", str(blocker / "t")], capsys)
    assert code == 2 and out == "" and len(err) == 1, err
    assert err[0].startswith("cp-walking terrain stairs: [Errno") and str(blocker) in err[0]


@pytest.mark.parametrize("argv, argument", [
    (["blocks", "--height", "0.02", "--seed", "-3"], "--seed: '-3' is not a finite number >= 0"),
    (["blocks", "--height", "-0.02", "--seed", "1"], "--height: '-0.02' is not a finite number"),
    (["blocks", "--height", "0.02", "--seed", "1", "--size", "0"], "--size: '0' is not"),
    (["blocks", "--height", "0.02", "--seed", "1", "--length", "0"], "--length: '0' is not"),
    (["slope", "--angle", "3", "--length", "1", "--step-length", "0"], "--step-length: '0'"),
    (["slope", "--angle", "nan", "--length", "1"], "--angle: 'nan' is not a finite number"),
    (["stairs", "--rise", "0.1", "--run", "0.3", "--count", "0"], "--count: '0' is not"),
    (["stairs", "--rise", "inf", "--run", "0.3", "--count", "2"], "--rise: 'inf' is not"),
])
def test_a_terrain_argument_out_of_its_range_exits_2_naming_it(
        argv: list[str], argument: str, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Refused by argparse before anything runs (a zero step length or block size once ended
    in a ZeroDivisionError, a negative seed in numpy's ValueError)."""
    with pytest.raises(SystemExit) as exc:
        cli.main(["terrain", *argv, "--out", str(tmp_path / "t")])
    err = capsys.readouterr().err.splitlines()
    assert exc.value.code == 2 and f"error: argument {argument}" in err[-1], err
    assert err[-1].startswith(f"cp-walking terrain {argv[0]}: error:"), err
    assert not (tmp_path / "t").exists()


# ---------------------------------------------------------------- a bug propagates


@pytest.mark.parametrize("argv", [
    ["simulate", "--controller", "lip"],
    ["suite", "--plans", str(PAPER), "--controller", "lip", "--jobs", "1"],
    ["push-test", "--controller", "lip", "--step-adjustment", "off", "--direction",
     "forward", "--jobs", "1"],
    ["campaign", "--plans", str(PAPER), "--controller", "lip", "--seeds", "1", "--jobs", "1"],
], ids=lambda argv: argv[0])
def test_a_bug_in_a_walk_is_an_error_of_the_command_not_exit_2(
        argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture,
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(WALK, _boom)
    out = tmp_path / "out.json"
    json_flag = ["--metrics" if argv[0] == "simulate" else "--json", str(out)]
    with pytest.raises(RuntimeError, match="boom"):
        cli.main([*argv, *json_flag])
    err = capsys.readouterr().err
    assert "fell" not in err and "raised" not in err and "cp-walking" not in err, err
    assert not out.exists()  # no result was written


def test_a_bug_of_a_command_itself_propagates(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cli, "pushes_from_args", _boom)
    with pytest.raises(RuntimeError, match="boom"):
        cli.main(["simulate"])


@pytest.mark.parametrize(("argv", "target"), [
    (["report", "BAG"], "cp_walking.app.evaluation.bag_report.report"),
    (["replay", "BAG"], "cp_walking.ros.bags.reader.open_bag"),
    (["bag-recover", "BAG"], "cp_walking.ros.bags.reader.recover"),
    (["terrain", "stairs", "--rise", "0.1", "--run", "0.3", "--count", "3", "--out", "OUT"],
     "cp_walking.core.terrain.generate.stairs"),
    (["terrain", "blocks", "--height", "0.02", "--seed", "3", "--out", "OUT"],
     "cp_walking.core.terrain.clearance.check_plan_on_world"),
    (["bench", "--quick", "--no-graph"], "cp_walking.app.bench.run_bench"),
], ids=["report", "replay", "bag-recover", "terrain-stairs", "terrain-blocks", "bench"])
def test_a_bug_in_a_bag_terrain_or_bench_command_propagates(
        argv: list[str], target: str, tmp_path: Path, capsys: pytest.CaptureFixture,
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(target, _boom)
    argv = [str(tmp_path / a) if a in ("BAG", "OUT") else a for a in argv]
    with pytest.raises(RuntimeError, match="boom"):
        cli.main(argv)
    assert "cp-walking" not in capsys.readouterr().err
    assert not (tmp_path / "OUT").exists()


# ---------------------------------------------------------------- a refused walk is a result


def test_a_walk_refused_by_a_stage_is_a_fell_row_and_a_raised_record(
        tmp_path: Path, capsys: pytest.CaptureFixture,
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(WALK, _refused)
    rows, records = tmp_path / "rows.json", tmp_path / "campaign.json"
    code, _out, _err = _run(["suite", "--plans", str(PAPER), "--controller", "lip",
                             "--jobs", "1", "--json", str(rows)], capsys)
    (row,) = json.loads(rows.read_text())["rows"]
    assert code == 1 and row["fell"] and row["error"] == "EstimationError: no foot in contact"
    code, _out, _err = _run(["campaign", "--plans", str(PAPER), "--controller", "lip",
                             "--seeds", "1", "--jobs", "1", "--json", str(records)], capsys)
    (run,) = json.loads(records.read_text())["runs"]
    assert code == 1 and run["cause"] == "raised" and "no foot in contact" in run["error"]
    plan = suite.load_plans([PAPER])[0].plan
    combo = push_test.Combination("lip", False, "forward")
    push = push_test.PushSetup().push(5.0, (1.0, 0.0))
    assert push_test.walk_survives(plan, combo, push) == (
        False, "EstimationError: no foot in contact")


# ---------------------------------------------------------------- a bug in a pool's worker


def test_a_bug_in_a_suite_or_push_test_worker_propagates(monkeypatch: pytest.MonkeyPatch) -> None:
    """The pools of suite and push-test (spawned processes) run :func:`_boom` instead of the
    walk: the command gets the worker's exception, not a row."""
    plans = suite.load_plans([PAPER, PAPER])
    monkeypatch.setattr(suite, "walk_row", _boom)
    with pytest.raises(RuntimeError, match="boom"):
        suite.run_suite(plans, ("lip", "extended"), suite.params.DEFAULT_PARAMS_FILE, jobs=2)
    monkeypatch.setattr(push_test, "search", _boom)
    combos = push_test.combinations(["lip"], [False], ["forward", "backward"])
    with pytest.raises(RuntimeError, match="boom"):
        push_test.run_push_test(plans[0].plan, combos, push_test.PushSetup(), jobs=2)


def test_a_campaign_worker_that_dies_is_not_executed_but_a_bug_propagates(
        monkeypatch: pytest.MonkeyPatch) -> None:
    specs = [SimpleNamespace(plan=SimpleNamespace(duration=1.0), n=n) for n in range(2)]
    done: list[tuple[Any, ...]] = []

    def on_done(*report: Any) -> None:  # noqa: ANN401 - (spec, record, wall, failure)
        done.append(report)

    monkeypatch.setattr(backends, "execute_run", _die)
    backends.LocalBackend(2).run(specs, on_done)  # type: ignore[arg-type]
    assert len(done) == 2 and all(rec is None and failure.startswith("BrokenProcessPool")
                                  for _spec, rec, _wall, failure in done), done
    monkeypatch.setattr(backends, "execute_run", _boom)
    for jobs in (1, 2):
        with pytest.raises(RuntimeError, match="boom"):
            backends.LocalBackend(jobs).run(specs, on_done)  # type: ignore[arg-type]
    assert len(done) == 2  # a bug is no run's report
