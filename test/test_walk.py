"""The in-process 1 kHz walk in MuJoCo (issue 3): both CP laws walk the paper plan.

Error bound: the paper reports 7.3 mm (LIP law) and 3.2 mm (extended law) mean absolute x CP
error on this walk. We require both laws to stay below 7.3 mm, the paper's LIP figure: the
measured values are about 3.4 mm (see README), so the bound leaves a 2x margin for numerical
noise across machines while still failing on any real regression (a fall gives > 50 mm).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cp_walking.footsteps import load_plan
from cp_walking.params import CONFIG_DIR
from cp_walking.walking_loop import run_walk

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


@pytest.mark.parametrize("controller", ["lip", "extended"])
def test_walk_ends_at_rest_between_the_final_feet(walks: dict, controller: str) -> None:
    log = walks[controller].log
    cp, xi_d = log.column("cp")[-1], log.column("xi_d")[-1]
    np.testing.assert_allclose(xi_d, (0.7, 0.0), atol=1e-9)  # midpoint of the final feet
    assert np.linalg.norm(cp - xi_d) < 2e-3


def test_estimated_com_matches_ground_truth(walks: dict) -> None:
    """The estimator uses encoders, IMU and F/T only; MuJoCo's truth is for evaluation."""
    log = walks["extended"].log
    err = np.linalg.norm(log.column("com") - log.column("com_true"), axis=1)
    standing = log.column("t") < 0.5
    assert err[standing].max() < 0.5e-3  # standing: < 0.5 mm
    assert err.max() < 3e-3  # whole walk: < 3 mm (leg odometry, re-anchored at each step)


def test_walk_is_deterministic() -> None:
    """Same plan and parameters: a bit-identical trajectory (a short 2-step walk)."""
    short = dataclasses.replace(PAPER_PLAN, steps=PAPER_PLAN.steps[:2], t_final=0.3)
    a = run_walk(short, "extended")
    b = run_walk(short, "extended")
    assert a.log.n == b.log.n
    for name in ("com", "cp", "zmp", "zmp_desired", "com_cmd"):
        assert np.array_equal(a.log.column(name), b.log.column(name)), name
