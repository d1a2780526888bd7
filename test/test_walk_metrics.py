"""The metrics that say how a walk went beyond the mean CP error: the stepping-phase error,
the soles' ground truth (tilt, on an edge) and a bag recorded before those readings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cp_walking.app.evaluation.bag_report import unpack_row
from cp_walking.app.evaluation.metrics import LOG_COLUMNS, WalkLog, walk_metrics
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.pipeline import initial_configuration
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.core.state import GROUND_TRUTH_FIELDS, GT
from cp_walking.ros import messages as m
from cp_walking.ros.cdr import encode_f64_array
from sim_bridge.physics import BipedSim


def _log(errors_mm: list[float], stepping: tuple[float, float]) -> WalkLog:
    """A log of one tick per error (x) [mm], at t = 0, 1, 2, ... s, all in the plan window."""
    log = WalkLog(len(errors_mm), stepping)
    for k, e in enumerate(errors_mm):
        row = {name: np.zeros(width) for name, width in LOG_COLUMNS.items()}
        row.update(t=float(k), in_window=1.0, ik_ok=1.0, cp=(1e-3 * e, 0.0),
                   sole_tilt=math.radians(0.5 * k), sole_edge=float(k == 1))
        log.append(**row)
    return log


def test_the_stepping_error_averages_the_stepping_phase_only() -> None:
    met = walk_metrics(_log([3.0, 1.0, 2.0, 3.0], (1.0, 2.0)), "extended", 1)
    assert met["cp_error_mean_abs_x_mm"] == pytest.approx(2.25)
    assert met["cp_error_stepping_mean_abs_x_mm"] == pytest.approx(1.5)  # ticks at 1 s, 2 s
    assert met["cp_error_stepping_mean_abs_y_mm"] == 0.0
    assert met["sole_tilt_max_deg"] == pytest.approx(1.5)
    assert met["sole_edge_fraction"] == pytest.approx(0.25)


def test_no_stepping_phase_and_no_sole_readings_are_nan_not_zero() -> None:
    log = _log([1.0, 1.0], (5.0, 6.0))
    log.data["sole_tilt"][:] = np.nan
    log.data["sole_edge"][:] = np.nan
    met = walk_metrics(log, "lip", 0)
    assert math.isnan(met["cp_error_stepping_mean_abs_x_mm"])
    assert math.isnan(met["sole_tilt_max_deg"]) and math.isnan(met["sole_edge_fraction"])


@pytest.fixture(scope="module")
def standing() -> tuple[BipedSim, np.ndarray]:
    q0 = initial_configuration(RobotModel.load(), load_plan(CONFIG_DIR / "paper_plan.yaml"))
    return BipedSim(), q0[7:]


def test_a_robot_standing_flat_has_no_tilt_and_no_edge(standing) -> None:  # noqa: ANN001
    sim, q = standing
    sim.reset(q)
    for _ in range(300):
        sim.step(q)
    tilt, edge = sim.sole_contact_truth()
    assert tilt < 1e-5 and edge == 0.0


@pytest.mark.parametrize("pitch", [0.05, 0.1])
def test_a_sole_tipped_onto_its_edge_is_seen(standing, pitch: float) -> None:  # noqa: ANN001
    """The left ankle pitched by ``pitch`` [rad]: the robot stands on that sole's heel edge."""
    sim, q0 = standing
    q = q0.copy()
    q[sim.robot.joints.index("left_ankle_pitch")] += pitch
    sim.reset(q)
    for _ in range(20):
        sim.step(q)
    tilt, edge = sim.sole_contact_truth()
    assert tilt == pytest.approx(pitch, abs=2e-3) and edge == 1.0


def test_a_ground_truth_recorded_before_the_sole_readings_reads_them_as_nan() -> None:
    old = np.arange(len(m.GROUND_TRUTH_LAYOUT_V1.names), dtype=float)
    raw = encode_f64_array(m.GROUND_TRUTH_LAYOUT_V1.label, old)
    row = unpack_row("gt", m.GROUND_TRUTH_LAYOUT, raw, "/sim/ground_truth")
    assert row.shape == (len(GROUND_TRUTH_FIELDS),)
    assert np.array_equal(row[:GT["sole_tilt"]], old)
    assert np.isnan(row[GT["sole_tilt"]]) and np.isnan(row[GT["sole_edge"]])
    with pytest.raises(ValueError, match="labels do not match"):
        unpack_row("com", m.COM_COMMAND_LAYOUT, raw, "/cp_walking/com_command")
