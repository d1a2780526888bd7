"""`cp-walking push-test`: the bisection against fake survival functions (resolution, bracket,
cap, the non-monotone case), the push directions from the plan, run_walk's parameter
overrides, the table, the recovery plot, bad arguments (exit 2) and the JSON of a tiny real
run."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from cp_walking.app import cli
from cp_walking.app.evaluation.metrics import WalkLog
from cp_walking.app.evaluation.recovery_plot import ARROW_M_PER_NS, plot_recovery, push_impulse
from cp_walking.app.push_test import (
    Combination,
    PelvisRecorder,
    PushSetup,
    PushTestError,
    bisect_impulse,
    combinations,
    direction_vectors,
    format_table,
)
from cp_walking.app.runner import build_stages
from cp_walking.core.errors import ParameterError
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import FootPose, Footstep, FootstepPlan, load_plan
from sim_bridge.disturbance import TickPush

PAPER = load_plan(CONFIG_DIR / "paper_plan.yaml")


def _threshold(t: float) -> Callable[[float], bool]:
    """A survival function that is monotone with the largest survived impulse ``t``."""
    return lambda impulse: impulse <= t


# ---------------------------------------------------------------- the bisection


def test_bisection_brackets_by_doubling_then_halves_to_the_resolution() -> None:
    b = bisect_impulse(_threshold(17.3), resolution=0.5, start=5.0, cap=80.0)
    assert b.max_survived == 17.0 and not b.above_cap
    # 5, 10 survived, 20 fell; then halving [10, 20] on the 0.5 N s grid
    assert b.tried == ((5.0, True), (10.0, True), (20.0, False), (15.0, True), (17.5, False),
                       (16.0, True), (16.5, True), (17.0, True))
    assert b.runs == 8


@pytest.mark.parametrize("threshold, resolution, want", [
    (17.3, 0.5, 17.0), (20.0, 0.5, 20.0), (0.7, 0.5, 0.5), (17.3, 2.0, 16.0),
    (33.33, 0.5, 33.0), (79.9, 0.5, 79.5)])
def test_bisection_ends_at_one_resolution_step_below_a_fall(threshold: float,
                                                           resolution: float,
                                                           want: float) -> None:
    b = bisect_impulse(_threshold(threshold), resolution, start=4.0, cap=80.0)
    assert b.max_survived == want and not b.above_cap
    tried = dict(b.tried)
    assert len(tried) == len(b.tried), "no impulse is walked twice"
    assert tried[want] is True
    assert tried[want + resolution] is False  # the fall that bounds it, one step above
    assert all(ok == (i <= threshold) for i, ok in b.tried)
    assert all(math.isclose(i / resolution, round(i / resolution)) for i in tried)  # the grid


def test_bisection_when_the_first_bracket_falls_and_when_nothing_is_survived() -> None:
    b = bisect_impulse(_threshold(3.2), 0.5, start=5.0, cap=80.0)
    assert b.max_survived == 3.0 and b.tried[0] == (5.0, False)
    none = bisect_impulse(_threshold(0.2), 0.5, start=5.0, cap=80.0)
    assert none.max_survived == 0.0 and not none.above_cap
    assert (0.5, False) in none.tried


def test_bisection_reports_the_cap_honestly_when_it_is_survived() -> None:
    b = bisect_impulse(_threshold(1e9), 0.5, start=5.0, cap=80.0)
    assert b.above_cap and b.max_survived == 80.0
    assert [i for i, _ok in b.tried] == [5.0, 10.0, 20.0, 40.0, 80.0]
    capped = bisect_impulse(_threshold(1e9), 0.5, start=5.0, cap=30.0)  # doubling stops there
    assert [i for i, _ok in capped.tried] == [5.0, 10.0, 20.0, 30.0] and capped.above_cap


def test_bisection_assumes_monotone_survival() -> None:
    """Survived at 6-12 N s but not at 4-5 N s: bisection finds the first boundary (3.5 N s)
    and never walks the pushes above it, so it misses 12 N s. The tried list shows exactly
    what was walked."""
    def survives(impulse: float) -> bool:
        return impulse <= 3.5 or 6.0 <= impulse <= 12.0

    b = bisect_impulse(survives, 0.5, start=5.0, cap=80.0)
    assert b.max_survived == 3.5
    assert max(i for i, _ok in b.tried) == 5.0


@pytest.mark.parametrize("kwargs, msg", [
    ({"resolution": 0.0}, "resolution"), ({"resolution": float("nan")}, "resolution"),
    ({"start": 5.2}, "start"), ({"cap": 0.0}, "cap"), ({"start": 10.0, "cap": 5.0}, "exceed")])
def test_bisection_refuses_a_bad_grid(kwargs: dict, msg: str) -> None:
    args = {"resolution": 0.5, "start": 5.0, "cap": 80.0, **kwargs}
    with pytest.raises(PushTestError, match=msg):
        bisect_impulse(_threshold(10.0), **args)


# ---------------------------------------------------------------- the pushes


def test_directions_come_from_the_stance_foot_of_the_pushed_step() -> None:
    # paper plan: step 1 swings the left foot, the stance is right, so inward is -y
    assert PAPER.steps[1].side == "left"
    assert direction_vectors(PAPER, 1) == {"forward": (1.0, 0.0), "backward": (-1.0, 0.0),
                                           "inward": (0.0, -1.0), "outward": (0.0, 1.0)}
    # step 0 swings the right foot: the stance is left, inward +y
    d0 = direction_vectors(PAPER, 0)
    assert d0["inward"] == (0.0, 1.0) and d0["outward"] == (0.0, -1.0)
    # a robot facing +y (yaw 90 deg): forward +y, and its right (the stance) side is +x
    yaw = math.pi / 2
    facing_y = FootstepPlan(FootPose(-0.1, 0.0, yaw), FootPose(0.1, 0.0, yaw),
                            (Footstep("right", 0.1, 0.2, yaw, 0.8),
                             Footstep("left", -0.1, 0.4, yaw, 0.8)), 0.8, 1.5)
    d = direction_vectors(facing_y, 1)
    assert d["forward"] == pytest.approx((0.0, 1.0), abs=1e-15)
    assert d["inward"] == pytest.approx((1.0, 0.0), abs=1e-15)
    with pytest.raises(PushTestError, match="4 steps"):
        direction_vectors(PAPER, 4)


def test_a_push_of_an_impulse_is_its_force_for_the_duration() -> None:
    setup = PushSetup()
    p = setup.push(4.5, direction_vectors(PAPER)["inward"])
    assert p.force == (0.0, -45.0, 0.0) and p.duration == 0.1
    assert (p.at_step, p.at_phase, p.body) == (1, "mid_single_support", "pelvis")
    assert setup.when == "step1.mid_single_support"
    tick = TickPush(p.force, p.body, 2500, 100)
    assert push_impulse(tick) == pytest.approx(4.5)
    assert [c.direction for c in combinations(["lip"], [False, True], ["forward", "inward"])] \
        == ["forward", "inward", "forward", "inward"]
    assert Combination("lip", True, "forward").overrides() == {
        "cp_controller": {"step_adjustment": True}}


def test_run_walk_overrides_are_validated_and_merged_with_the_law() -> None:
    off = {"cp_controller": {"step_adjustment": False}}
    cp = build_stages(PAPER, controller="lip", overrides=off).cp.config
    assert cp.step_adjustment is False and cp.controller == "lip"
    assert build_stages(PAPER).cp.config.step_adjustment is True  # the file's value
    for bad, msg in (({"cp_controller": {"step_adjustment": "yes"}}, "step_adjustment"),
                     ({"cp_controller": {"no_such_parameter": 1}}, "no_such_parameter"),
                     ({"footstep_planner": {"plan_file": "x"}}, "footstep_planner")):
        with pytest.raises(ParameterError, match=msg):
            build_stages(PAPER, overrides=bad)


# ---------------------------------------------------------------- output


def _row(law: str, adj: bool, direction: str, v: float, above: bool = False) -> dict:
    return {"law": law, "step_adjustment": adj, "direction": direction,
            "max_impulse_Ns": v, "above_cap": above,
            "force_direction": list(direction_vectors(PAPER)[direction])}


def test_the_table_has_a_row_per_law_and_adjustment_and_a_column_per_direction() -> None:
    rows = [_row("extended", False, "outward", 8.0), _row("extended", False, "forward", 19.5),
            _row("extended", True, "forward", 80.0, above=True)]
    lines = format_table(rows).splitlines()
    assert lines[0].split() == ["law", "step", "adjustment", "forward", "+x", "[N", "s]",
                                "outward", "+y", "[N", "s]"]
    assert lines[1].split() == ["extended", "off", "19.5", "8.0"]
    assert lines[2].split() == ["extended", "on", ">80.0", "-"]
    md = format_table(rows, markdown=True).splitlines()
    assert md[0] == "| law | step adjustment | forward +x [N s] | outward +y [N s] |"
    assert md[3] == "| extended | on | >80.0 | - |"


def test_the_recovery_plot_draws_the_push_at_the_pelvis_and_the_adapted_steps(
        tmp_path: Path) -> None:
    log = WalkLog(100)
    log.n = 100
    log.data["t"][:, 0] = np.arange(100) * 1e-3
    push = TickPush((0.0, -45.0, 0.0), "pelvis", 20, 100)
    out = tmp_path / "recovery.png"
    fig = plot_recovery(log, PAPER, push, (0.3, -0.02), out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    top = fig.axes[0]
    assert len(top.patches) == 2 + len(PAPER.steps)  # the initial feet and every step
    (arrow,) = [a for a in top.texts if getattr(a, "arrow_patch", None) is not None]
    assert arrow.xy == pytest.approx((0.3, -0.02))  # head at the pelvis
    assert arrow.xyann == pytest.approx((0.3, -0.02 + ARROW_M_PER_NS * 4.5))  # from +y: -y push
    moved = FootstepPlan(PAPER.initial_left, PAPER.initial_right,
                         (PAPER.steps[0], Footstep("left", 0.45, 0.05, 0.0, 0.8),
                          *PAPER.steps[2:]), PAPER.t_init, PAPER.t_final, PAPER.double_support)
    fig = plot_recovery(log, PAPER, push, (0.3, -0.02), out, adapted=moved)
    assert len(fig.axes[0].patches) == 2 * (2 + len(PAPER.steps))
    assert "adapted footsteps" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def test_the_pelvis_recorder_gives_the_pelvis_at_the_push() -> None:
    class Sim:
        def __init__(self) -> None:
            self.x = 0.0

        def base_pose(self) -> tuple:
            return np.array([self.x, 2 * self.x, 0.8]), np.array([1.0, 0, 0, 0])

    rec, sim = PelvisRecorder(), Sim()
    for tick in (0, 2, 4, 6):  # a decimated control rate logs every second tick
        sim.x = tick / 10
        rec(tick, sim)
    assert rec.at(4) == (0.4, 0.8) and rec.at(3) == (0.4, 0.8) and rec.at(99) == (0.6, 1.2)


# ---------------------------------------------------------------- command line


@pytest.mark.parametrize("argv, msg", [
    (["--resolution", "0"], "resolution"),
    (["--start", "5.2"], "start"),
    (["--cap", "3", "--start", "5"], "exceed"),
    (["--duration", "0"], "duration"),
    (["--impulse", "3"], "--impulse is for --plot-recovery"),
    (["--plot-recovery", "x.png"], "needs --impulse"),
    (["--plot-recovery", "x.png", "--impulse", "3"], "one --direction"),
    (["--plot-recovery", "x.png", "--impulse", "-1", "--direction", "forward"], "impulse"),
    (["--plot-recovery", "x.png", "--impulse", "3", "--direction", "forward",
      "--controller", "both"], "one law"),
    (["--plot-recovery", "/no/such/dir/x.png", "--impulse", "3", "--direction", "forward"],
     "no such folder"),
    (["--json", "/no/such/dir/out.json"], "no such folder"),
    (["--plan", "/no/such/plan.yaml"], "bad plan"),
    (["--params", "/no/such/params.yaml"], "bad params"),
])
def test_bad_arguments_exit_2_before_anything_runs(argv: list[str], msg: str,
                                                   capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["push-test", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cp-walking push-test: ") and msg in err, err


@pytest.mark.parametrize("argv", [["--jobs", "0"], ["--direction", "up"],
                                  ["--controller", "zmp"], ["--resolution", "half"]])
def test_argparse_errors_exit_2(argv: list[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["push-test", *argv])
    assert exc.value.code == 2


@pytest.mark.slow
def test_a_tiny_real_search_writes_every_combination(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture) -> None:
    """Two searches in a pool of 2 on a 3 N s grid up to 6 N s: forward survives the cap,
    inward survives 3 and falls at 6 N s (its figure is 4.5 at 0.5 N s; README)."""
    out = tmp_path / "push.json"
    code = cli.main(["push-test", "--controller", "extended", "--step-adjustment", "off",
                     "--direction", "forward", "--direction", "inward", "--resolution", "3",
                     "--start", "3", "--cap", "6", "--jobs", "2", "--json", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    results = json.loads(out.read_text())["results"]
    assert list(json.loads(out.read_text())) == ["results"]
    assert [(r["law"], r["step_adjustment"], r["direction"]) for r in results] == [
        ("extended", False, "forward"), ("extended", False, "inward")]
    fwd, inward = results
    assert (fwd["max_impulse_Ns"], fwd["above_cap"], fwd["tried"]) == (
        6.0, True, [[3.0, True], [6.0, True]])
    assert (inward["max_impulse_Ns"], inward["above_cap"], inward["tried"]) == (
        3.0, False, [[3.0, True], [6.0, False]])
    assert inward["force_direction"] == [0.0, -1.0] and inward["runs"] == 2
    assert inward["errors"] == [] and inward["push_at"] == "step1.mid_single_support"
    lines = captured.out.splitlines()
    assert lines[1].split() == ["extended", "off", ">6.0", "3.0"]
    assert "wall time" in captured.out


@pytest.mark.slow
def test_the_recovery_plot_of_a_survived_and_a_fatal_push(tmp_path: Path) -> None:
    out = tmp_path / "recovery.png"
    base = ["push-test", "--plot-recovery", str(out), "--direction", "inward"]
    assert cli.main([*base, "--impulse", "3"]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert cli.main([*base, "--impulse", "10"]) == 1  # the plotted walk fell
