"""`cp-walking suite`: the plan suite loads, the command is deterministic across --jobs, bad plan
files exit 2 before anything runs, and the table has the required columns."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml

from cp_walking.app import cli, suite
from cp_walking.core.errors import EstimationError
from cp_walking.core.plan.footsteps import load_plan, plan_to_dict, straight_plan

pytestmark = pytest.mark.slow  # ROS processes, a graph or full walks: not in the fast tier

SUITE = sorted(suite.suite_dir().glob("*.yaml"))
HEADER = ("plan law fell steps mean|e_x| mm step|e_x| mm mean|e_y| mm max|e_x| mm true|e_x| mm "
          "p_d in SP tilt deg on edge CoP in SP").split()


def _one_step_plan(path: Path, side: str, t_step: float = 0.6) -> Path:
    """A 1-step plan (the shortest walk that still steps), t_init 0.4 s, t_final 0.5 s."""
    plan = straight_plan(1, 0.1, t_step, first_side=side, t_init=0.4, t_final=0.5)
    d = plan_to_dict(plan)
    d["plan"]["double_support"] = 0.1
    path.write_text(yaml.safe_dump(d))
    return path


@pytest.mark.parametrize("path", SUITE, ids=[p.stem for p in SUITE])
def test_suite_plan_loads_and_says_what_it_tests(path: Path) -> None:
    plan = load_plan(path)
    assert plan.steps
    assert re.fullmatch(r"\d\d_[a-z0-9_]+", path.stem), path.name
    assert re.fullmatch(r"# \S.*", path.read_text().splitlines()[0]), "one-line comment header"
    ds = 0.0 if "no_double_support" in path.stem else 0.1
    assert plan.double_support == ds


def test_suite_has_the_cases_and_the_quick_plans() -> None:
    names = [p.stem for p in SUITE]
    assert len(names) >= 14 and len(set(n[:2] for n in names)) == len(names)  # unique prefixes
    assert set(suite.QUICK_PLANS) <= set(names)
    paper = load_plan(suite.suite_dir() / "01_paper.yaml")
    assert paper == load_plan(suite.params.CONFIG_DIR / "paper_plan.yaml")
    no_ds = load_plan(suite.suite_dir() / "02_paper_no_double_support.yaml")
    assert no_ds.steps == paper.steps and no_ds.double_support == 0.0


def test_jobs_do_not_change_the_rows(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    a = _one_step_plan(tmp_path / "a_right.yaml", "right", 0.6)
    # b, given first, is the shorter walk: the pool starts (and likely ends) a first
    b = _one_step_plan(tmp_path / "b_left.yaml", "left", 0.5)
    docs, outs = [], []
    for jobs in (1, 2):
        out = tmp_path / f"rows{jobs}.json"
        code = cli.main(["suite", "--plans", str(b), str(a), "--jobs", str(jobs),
                         "--json", str(out)])
        captured = capsys.readouterr()
        assert code == 0, captured.out + captured.err
        assert len(re.findall(r"^\[suite\] \d/4 ", captured.err, re.M)) == 4  # progress lines
        docs.append(json.loads(out.read_text()))
        outs.append(captured.out)
    assert docs[0] == docs[1]
    assert outs[0] == outs[1]
    rows = docs[0]["rows"]
    # the given order of the files, then lip before extended
    assert [(r["plan"], r["law"]) for r in rows] == [
        ("b_left", "lip"), ("b_left", "extended"), ("a_right", "lip"), ("a_right", "extended")]
    assert all(r["walked"] and r["error"] is None and r["steps_completed"] == 1 for r in rows)
    assert rows[0]["cp_error_mean_abs_x_mm"] != rows[1]["cp_error_mean_abs_x_mm"]  # two laws
    lines = outs[0].splitlines()
    assert lines[0].split() == HEADER
    assert lines[1].split()[:4] == ["b_left", "lip", "no", "1/1"]
    assert len(lines) == 6 and lines[-1] == "4 of 4 runs walked (no fall, all steps)"


def test_bad_plan_file_exits_2_naming_file_and_error(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture) -> None:
    good = _one_step_plan(tmp_path / "good.yaml", "right")
    d = yaml.safe_load(good.read_text())
    d["plan"]["steps"][0]["x"] = 1.5
    (tmp_path / "bad_reach.yaml").write_text(yaml.safe_dump(d))
    out = tmp_path / "rows.json"
    code = cli.main(["suite", "--plans", str(tmp_path), "--json", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "bad_reach.yaml" in err and "step 0 field 'x': beyond reach" in err, err
    assert "good.yaml" not in err and "[suite]" not in err  # nothing ran
    assert not out.exists()


@pytest.mark.parametrize("argv, expected", [
    (["--plans", "nope_dir"], "nope_dir"),
    (["--params", "nope.yaml"], "nope.yaml"),
])
def test_missing_paths_exit_2(argv: list[str], expected: str, tmp_path: Path,
                              capsys: pytest.CaptureFixture,
                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert cli.main(["suite", "--quick", *argv]) == 2
    assert expected in capsys.readouterr().err


def test_bad_jobs_is_an_argument_error(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["suite", "--jobs", "0"])
    assert exc.value.code == 2
    assert "--jobs" in capsys.readouterr().err


def test_a_walk_that_raises_is_a_fell_row(tmp_path: Path, capsys: pytest.CaptureFixture,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    def collapse(*_args: object, **_kwargs: object) -> None:
        raise EstimationError("no foot in contact")

    monkeypatch.setattr("cp_walking.app.runner.run_walk", collapse)
    plan = _one_step_plan(tmp_path / "p.yaml", "right")
    out = tmp_path / "rows.json"
    code = cli.main(["suite", "--plans", str(plan), "--controller", "lip", "--jobs", "1",
                     "--json", str(out), "--markdown"])
    text = capsys.readouterr().out
    assert code == 1
    (row,) = json.loads(out.read_text())["rows"]
    assert row["fell"] and not row["walked"] and row["steps_completed"] is None
    assert row["error"] == "EstimationError: no foot in contact"
    assert "| p | lip | yes | -/1 | - | - | - | - | - |" in text
    assert text.splitlines()[-1] == "0 of 1 runs walked (no fall, all steps); 1 fell, 1 raised"


def test_markdown_table_columns() -> None:
    row = {"plan": "x", "law": "extended", "fell": False, "walked": False, "error": None,
           "steps_completed": 3, "steps_planned": 4, "cp_error_mean_abs_x_mm": 1.234,
           "cp_error_mean_abs_y_mm": 2.0, "cp_error_max_abs_x_mm": 10.06,
           "cp_error_stepping_mean_abs_x_mm": 2.345, "cp_error_mean_abs_x_mm_true": float("nan"),
           "zmp_desired_in_support_fraction": 0.5, "sole_tilt_max_deg": 0.0432,
           "sole_edge_fraction": 0.04, "zmp_in_support_fraction": 0.9876}
    lines = suite.format_table([row], markdown=True).splitlines()
    assert lines[0] == ("| plan | law | fell | steps | mean abs e_x [mm] | stepping mean abs e_x "
                        "[mm] | mean abs e_y [mm] | max abs e_x [mm] | true-CP mean abs e_x [mm] "
                        "| p_d in SP (fraction) | max sole tilt [deg] | sole on edge (fraction) "
                        "| CoP in SP (fraction) |")
    assert lines[1].count("---") == 13
    assert lines[2] == ("| x | extended | no | 3/4 | 1.23 | 2.35 | 2.00 | 10.1 | - | 0.500 | "
                        "0.04 | 0.040 | 0.988 |")
    assert lines[-1] == "0 of 1 runs walked (no fall, all steps); 1 stopped short"
