"""The end-of-run rule both ``run_walk`` and the launcher's observer end a run by: the last
tick given the ground truth's fall, the controller's fall report and the fall hold."""

from __future__ import annotations

import pytest

from cp_walking.app.evaluation.end_of_run import fall_hold_ticks, run_last_tick
from cp_walking.app.evaluation.metrics import FALL_HOLD_S
from cp_walking.core.control.fall_detection import FallCriterion, FallEvent

N, HOLD = 5000, 300


def test_without_a_fall_the_run_ends_at_its_last_tick() -> None:
    assert run_last_tick(N, None, None, HOLD) == N - 1
    assert run_last_tick(1, None, None, HOLD) == 0
    assert run_last_tick(0, None, None, HOLD) == -1  # no tick at all


def test_the_ground_truth_fall_tick_is_the_last() -> None:
    assert run_last_tick(N, 1234, None, HOLD) == 1234
    assert run_last_tick(N, 0, None, HOLD) == 0
    assert run_last_tick(N, N + 10, None, HOLD) == N - 1  # beyond the run: the run's end


def test_a_controller_fall_report_ends_the_run_after_the_hold() -> None:
    assert run_last_tick(N, None, 1000, HOLD) == 1000 + HOLD
    assert run_last_tick(N, None, 1000, 0) == 1000  # no hold: the report's tick
    assert run_last_tick(N, None, N - 100, HOLD) == N - 1  # the hold cut by the run's end


@pytest.mark.parametrize(("ground_truth", "controller", "last"), [
    (1100, 1000, 1100),  # the ground truth trips within the hold: its tick
    (1300, 1000, 1300),  # exactly at the hold's end: the same tick either way
    (1301, 1000, 1300),  # after the hold: the run ended before
    (900, 1000, 900),  # the ground truth first
])
def test_with_both_falls_the_earliest_end_wins(ground_truth: int, controller: int,
                                                last: int) -> None:
    assert run_last_tick(N, ground_truth, controller, HOLD) == last


def test_the_hold_in_ticks() -> None:
    assert fall_hold_ticks(0.001) == round(FALL_HOLD_S * 1000) == 300
    assert fall_hold_ticks(0.004, 0.3) == 75
    assert fall_hold_ticks(0.001, 3.0) == 3000
    assert fall_hold_ticks(0.001, 0.0) == 0


def test_the_launchers_observer_ends_the_run_by_the_rule() -> None:
    """The observer's end (ticks of the run: the last tick + 1) from the tick of the
    controller's fall report and the ground truth's fall."""
    observer = pytest.importorskip("cp_walking.app.launch.observer")
    obs = object.__new__(observer.Observer)  # the rule only: no ROS context needed
    obs.n, obs.fall_hold, obs.fallen_at, obs.controller_fall = N, HOLD, None, None
    assert obs.end == N
    values = dict.fromkeys(FallCriterion, 0.0)
    obs.controller_fall = (1000, FallEvent(1.0, FallCriterion.CAPTURE_POINT, values, values))
    assert obs.end == run_last_tick(N, None, 1000, HOLD) + 1 == 1301
    obs.fallen_at = 1100
    assert obs.end == 1101
    obs.controller_fall = None
    assert obs.end == 1101
    obs.fallen_at = None
    assert obs.end == N
