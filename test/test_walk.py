"""The in-process 1 kHz walk in MuJoCo: both CP laws walk the paper plan, with the paper's
controller (pure (22)) and realistic sensors, and the comparison changes only the CP law.

Error bounds: the paper reports 7.3 mm (LIP law) and 3.2 mm (extended law) mean absolute x CP
error on this walk. Both laws must stay below 7.3 mm (a fall gives > 50 mm), and the extended
law must meet the project's targets: <= 2.0 mm and LIP / extended >= 2.3 (measured 1.46 mm and
2.68, resource/docs/results.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cp_walking.app.runner import build_stages, run_walk
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE
from cp_walking.core.plan.footsteps import load_plan

pytestmark = pytest.mark.slow  # ROS processes, a graph or full walks: not in the fast tier

PAPER_PLAN = load_plan(CONFIG_DIR / "paper_plan.yaml")
PAPER_LIP_ERROR_MM = 7.3


@pytest.fixture(scope="module")
def walks() -> dict:
    return {c: run_walk(PAPER_PLAN, c) for c in ("lip", "extended")}


@pytest.mark.parametrize("controller", ["lip", "extended"])
def test_paper_plan_walks_without_falling(walks: dict, controller: str) -> None:
    m = walks[controller].metrics
    assert not m["fell"]
    assert m["steps_completed"] == m["steps_planned"] == 4
    assert m["cp_error_mean_abs_x_mm"] < PAPER_LIP_ERROR_MM
    assert m["cp_error_mean_abs_y_mm"] < PAPER_LIP_ERROR_MM
    assert m["cp_error_mean_abs_x_mm_true"] < PAPER_LIP_ERROR_MM
    assert m["zmp_in_support_fraction"] > 0.99
    assert m["ik_unreachable_ticks"] == 0


def test_extended_law_meets_the_targets(walks: dict) -> None:
    lip = walks["lip"].metrics["cp_error_mean_abs_x_mm"]
    ext = walks["extended"].metrics["cp_error_mean_abs_x_mm"]
    assert ext <= 2.0
    assert lip / ext >= 2.3


def test_comparison_changes_only_the_cp_law(walks: dict) -> None:
    """`--controller lip|extended` overrides the CP law (5) vs (17)-(18) and nothing else: the
    estimator, the ZMP controller (its model included) and the sensors are the same."""
    lip, ext = (build_stages(PAPER_PLAN, DEFAULT_PARAMS_FILE, c) for c in ("lip", "extended"))
    assert lip.estimator.config == ext.estimator.config
    assert lip.whole_body.config == ext.whole_body.config
    a, b = dataclasses.asdict(lip.cp.config), dataclasses.asdict(ext.cp.config)
    assert {k for k in a if a[k] != b[k]} == {"controller"}
    assert (a["controller"], b["controller"]) == ("lip", "extended")
    m_lip, m_ext = walks["lip"].metrics, walks["extended"].metrics
    assert (m_lip["controller"], m_ext["controller"]) == ("lip", "extended")
    assert m_lip["zmp_model"] == m_ext["zmp_model"] == "measured"
    assert m_lip["cp_error_definition"] == m_ext["cp_error_definition"]


@pytest.mark.parametrize("controller", ["lip", "extended"])
def test_walk_ends_at_rest_between_the_final_feet(walks: dict, controller: str) -> None:
    log = walks[controller].log
    cp, xi_d = log.column("cp")[-1], log.column("xi_d")[-1]
    np.testing.assert_allclose(xi_d, (0.7, 0.0), atol=1e-9)  # midpoint of the final feet
    assert np.linalg.norm(cp - xi_d) < 2e-3


def test_estimated_com_matches_ground_truth(walks: dict) -> None:
    """The estimator uses encoders, IMU and F/T only; MuJoCo's truth is for evaluation. The
    IMU's roll/pitch offset (0.2 deg: about 3 mm of CoM at 0.85 m) is removed while standing
    by the flat-foot tilt correction (time constant 0.3 s)."""
    log = walks["extended"].log
    err = np.linalg.norm(log.column("com") - log.column("com_true"), axis=1)
    t = log.column("t")
    assert 1e-3 < err[t < 0.1].max() < 0.85 * 0.0035 + 0.5e-3  # the IMU tilt, uncorrected
    assert err[(t > 1.0) & (t < 1.3)].max() < 0.3e-3  # still standing, tilt corrected
    assert err[t > 1.0].max() < 3e-3  # whole walk: < 3 mm (leg odometry, re-anchored)


def test_walk_is_deterministic() -> None:
    """Same plan and parameters: a bit-identical trajectory (a short 2-step walk)."""
    short = dataclasses.replace(PAPER_PLAN, steps=PAPER_PLAN.steps[:2], t_final=0.3)
    a = run_walk(short, "extended")
    b = run_walk(short, "extended")
    assert a.log.n == b.log.n
    for name in ("com", "cp", "zmp", "zmp_desired", "com_cmd"):
        assert np.array_equal(a.log.column(name), b.log.column(name)), name


@pytest.mark.parametrize("name", ["15_com_bobbing_4cm", "16_com_lowering_5cm"])
def test_com_height_profile_is_walked(name: str) -> None:
    """The vertical CoM motion of the plan reaches the robot: the true CoM height follows
    z0 + dz(t) within 3 mm (measured 2.3 / 0.8 mm), and the extended law walks both plans."""
    plan = load_plan(CONFIG_DIR / "suite" / f"{name}.yaml")
    res = run_walk(plan, "extended")
    assert not res.metrics["fell"]
    assert res.metrics["steps_completed"] == len(plan.steps)
    st = build_stages(plan, DEFAULT_PARAMS_FILE)
    profile, z0 = plan.com_height_profile(), st.robot.nominal_com_height
    t = res.log.column("t")
    z_plan = np.array([z0 + profile.dz(tt - st.cp.config.walk_start_time) for tt in t])
    z_true = res.log.column("com_true")[:, 2]
    assert np.abs(z_true - z_plan).max() < 3e-3
    assert z_true.max() - z_true.min() > 0.035  # it did move (4 and 5 cm planned)
