"""Walks on terrain in-process (issue 21): the stages with the plan's footholds (estimator
anchor, feet on their footholds, terrain swing, CoM following the support height) walk 5 cm
stairs up and down, 10 and 15 cm stairs up (the swing sole's free pitch, the CoM rising over
the single support), the 3 and 10 deg slopes up and down (the soles at the footholds' pitch;
across the kinks of the 10 deg one, test_slope_kink.py) and +-2 cm random blocks with both
laws, and TALOS walks 10 cm stairs down with the extended law; the biped's 10-15 cm stairs
down are not walked yet (resource/docs/terrain.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from parallel_walks import two_at_a_time

from cp_walking.app.runner import run_walk
from cp_walking.core.terrain import generate
from cp_walking.core.terrain.world import dump_world

pytestmark = pytest.mark.slow  # full walks

CASES = {
    "stairs_up_5cm": lambda: generate.stairs(0.05, 0.30, 4),
    "stairs_down_5cm": lambda: generate.stairs(0.05, 0.30, 4, down=True),
    "stairs_up_10cm": lambda: generate.stairs(0.10, 0.30, 4),
    "stairs_up_15cm": lambda: generate.stairs(0.15, 0.30, 4),
    "blocks_2cm": lambda: generate.blocks(0.02, 1),
    "slope_up_3deg": lambda: generate.slope(math.radians(3.0), 2.0),
    "slope_down_3deg": lambda: generate.slope(math.radians(3.0), 2.0, down=True),
    "slope_up_10deg": lambda: generate.slope(math.radians(10.0), 2.0),
    "slope_down_10deg": lambda: generate.slope(math.radians(10.0), 2.0, down=True),
}


LAWS = ("lip", "extended")


def _walk(case: str, law: str, folder: str) -> dict:
    """One terrain walk (in a pool worker): its metrics, the true CoM height at the end above
    the last footholds [m] and whether the CP stayed finite."""
    world, plan = CASES[case]()
    w = Path(folder) / f"{case}_{law}.yaml"
    w.write_text(dump_world(world))
    res = run_walk(plan, law, overrides={"sim_bridge": {"world": str(w)}})
    end = res.log.column("com_true")[res.log.n - 1]
    return {"metrics": res.metrics, "steps": len(plan.steps),
            "end_above": float(end[2] - 0.5 * (plan.steps[-1].z + plan.steps[-2].z)),
            "cp_finite": bool(np.isfinite(res.log.column("cp")).all())}


@pytest.fixture(scope="module")
def walks(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], dict]:
    """Every (case, law) walk, two at a time (:func:`parallel_walks.two_at_a_time`)."""
    folder = str(tmp_path_factory.mktemp("terrain_walks"))
    done = two_at_a_time(_walk, [(c, law, folder) for c in sorted(CASES) for law in LAWS])
    return {(c, law): r for (c, law, _), r in done.items()}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("law", LAWS)
def test_walks_the_terrain(case: str, law: str, walks: dict[tuple[str, str], dict]) -> None:
    r = walks[(case, law)]
    m = r["metrics"]
    assert not m["fell"], m["fall_detection"]
    assert m["steps_completed"] == m["steps_planned"] == r["steps"]
    assert m["cp_error_stepping_mean_abs_x_mm"] < 20.0
    # the robot ends on the last footholds: its true CoM that high above them
    assert r["end_above"] == pytest.approx(0.85 - 0.05, abs=0.03)
    assert r["cp_finite"]


def test_talos_walks_10cm_stairs_down(tmp_path: Path) -> None:
    from cp_walking.core.model.robot_model import RobotModel

    robot = RobotModel.load("talos")
    world, plan = generate.stairs(0.10, 0.30, 4, down=True, limits=robot.reach_limits())
    w = tmp_path / "world.yaml"
    w.write_text(dump_world(world))
    m = run_walk(plan, "extended", robot="talos",
                 overrides={"sim_bridge": {"world": str(w)}}).metrics
    assert not m["fell"], m["fall_detection"]
    assert m["steps_completed"] == m["steps_planned"] == len(plan.steps)
    assert m["cp_error_stepping_mean_abs_x_mm"] < 20.0
