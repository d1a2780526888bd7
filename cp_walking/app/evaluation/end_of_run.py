"""The end of a walk: the one rule ``run_walk`` (in process), ``cp-walking launch`` (the
graph's observer) and ``cp-walking report`` (a bag) end a run by.

A run of ``n_ticks`` ticks ends early at a fall: at the tick the ground truth first says
fallen (that tick is the run's last), or :data:`~cp_walking.app.evaluation.metrics.FALL_HOLD_S`
after the tick the controller detected one (the safe posture runs meanwhile), whichever
comes first.
"""

from __future__ import annotations

from cp_walking.app.evaluation.metrics import FALL_HOLD_S


def fall_hold_ticks(tick: float, hold_s: float = FALL_HOLD_S) -> int:
    """Ticks (of ``tick`` [s]) a run goes on after the controller detected a fall."""
    return int(round(hold_s / tick))


def run_last_tick(n_ticks: int, ground_truth_fall: int | None, controller_fall: int | None,
                  hold: int) -> int:
    """The last tick of a run of ``n_ticks`` ticks: ``n_ticks - 1``, or the ground truth's
    fall tick, or ``hold`` ticks after the controller's fall report tick, the earliest of
    these (None: no such fall). -1 for a run of no ticks."""
    last = n_ticks - 1
    if ground_truth_fall is not None:
        last = min(last, ground_truth_fall)
    if controller_fall is not None:
        last = min(last, controller_fall + hold)
    return last
