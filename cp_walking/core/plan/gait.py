"""Gait timing of a footstep plan (:class:`GaitSchedule`) and the gait state machine that
executes it (:class:`GaitStateMachine`).

The paper plans single-support phases only (section II-B): step ``i`` swings one foot for the
step's duration while the other foot is stance, and the next step starts at the touch-down instant.
Before the first step a double-support phase of ``t_init`` shifts the CP onto the first stance
foot; after the last step the robot rests in double support (``t_final``, then forever).
Times are relative to the start of the plan (s).

The state machine (as the FSM states of lipm_walking_controller) turns the schedule into the
phases STANDING -> DOUBLE_SUPPORT -> SINGLE_SUPPORT -> DOUBLE_SUPPORT -> ... -> STANDING, plus
FALLEN. The phases follow the plan's clock; within a step the lift-off and the touch-down are
confirmed by contact (the F/T sensors): the swing foot lifts once the stance foot carries load
(else it waits: a late lift-off) and lands when its own sensor reports contact in the second
half of the swing. It owns this bookkeeping; the CP controller (support polygon) and the
whole-body stage (swing foot) both read its :class:`~cp_walking.core.state.GaitState`.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

from cp_walking.core.errors import ParameterError
from cp_walking.core.plan.footsteps import FootPose, FootstepPlan
from cp_walking.core.state import ContactState, GaitPhase, GaitState, SwingStatus


@dataclass(frozen=True)
class StepTiming:
    """Timing and footprints of one planned step (poses in the plan/world frame; times [s])."""

    index: int
    swing_side: str
    t_start: float
    duration: float
    swing_from: FootPose
    swing_to: FootPose
    stance: FootPose


class GaitSchedule:
    """Precomputed step timings of a plan; :meth:`step_at` is O(log n) per call.

    ``transfer`` [s] is the executed double support centred on each step switch: both feet
    support (the swing foot lands ``transfer / 2`` before the switch and the next one lifts
    ``transfer / 2`` after it). It is the plan's ``double_support`` (the ZMP reference's
    transfer, section II-B's reference has none) or ``min_double_support`` if that is longer:
    with the paper's instantaneous ZMP jump the feet must still overlap for the measured ZMP to
    move across (the support polygon is the detected one, section VI).
    """

    def __init__(self, plan: FootstepPlan, min_double_support: float = 0.0) -> None:
        self.plan = plan
        self.transfer = max(float(plan.double_support), float(min_double_support))
        shortest = min([s.duration for s in plan.steps] + [2.0 * plan.t_init,
                                                           2.0 * plan.t_final])
        if not 0.0 <= self.transfer < shortest:
            raise ParameterError(f"parameter 'min_double_support' = {min_double_support} s "
                                 f"does not fit this plan: the executed double support "
                                 f"{self.transfer} s must be in [0, {shortest:g}) s (below "
                                 "every step duration and twice t_init and t_final)")
        feet = {"left": plan.initial_left, "right": plan.initial_right}
        timings: list[StepTiming] = []
        t = plan.t_init
        for i, step in enumerate(plan.steps):
            other = "right" if step.side == "left" else "left"
            target = step.pose
            timings.append(StepTiming(i, step.side, t, step.duration, feet[step.side], target,
                                      feet[other]))
            feet[step.side] = target
            t += step.duration
        self.steps: tuple[StepTiming, ...] = tuple(timings)
        self._starts = [s.t_start for s in timings]
        self.walk_end = t
        self.end_time = t + plan.t_final
        self.final_left = feet["left"]
        self.final_right = feet["right"]

    def step_at(self, t: float) -> StepTiming | None:
        """The step in progress at plan time ``t`` [s]: the last one that started at or before
        ``t``; None before the first step and from the end of the last one on (O(log n))."""
        if t < self.plan.t_init or not self.steps or t >= self.walk_end:
            return None
        return self.steps[bisect.bisect_right(self._starts, t) - 1]

    def steps_completed(self, t: float) -> int:
        """Number of steps whose touch-down time lies at or before plan time ``t``."""
        return sum(1 for s in self.steps if s.t_start + s.duration <= t + 1e-12)


_STANDING = GaitState(GaitPhase.STANDING, -1, ContactState.DOUBLE, SwingStatus.NONE, 0.0)
_FALLEN = GaitState(GaitPhase.FALLEN, -1, ContactState.DOUBLE, SwingStatus.NONE, 0.0)


class GaitStateMachine:
    """STANDING / DOUBLE_SUPPORT / SINGLE_SUPPORT / FALLEN, one :meth:`update` per tick.

    Transitions, for step i (start t_s, duration T, executed double support d =
    ``schedule.transfer``, plan time t):

    * STANDING -> DOUBLE_SUPPORT at t = t_s of the first step; DOUBLE_SUPPORT -> STANDING at
      the end of the last step (time);
    * DOUBLE_SUPPORT -> SINGLE_SUPPORT at t = t_s + d/2, SINGLE_SUPPORT -> DOUBLE_SUPPORT after
      t_s + T - d/2 (time): both feet support only in the window centred on each switch;
    * lift-off (ON_GROUND -> SWINGING): from t_s + d/2 on, at the first tick the stance foot is
      in contact; a tick without that contact marks the step late (:attr:`late_steps`);
    * touch-down (SWINGING -> LANDED): when the swing foot is in contact and its swing phase
      s = (t - t_lift) / (t_land - t_lift), t_land = t_s + T - d/2, is past 1/2;
    * any -> FALLEN by :meth:`fall` (the CP controller's fall detector fired); terminal.

    ``walk_start`` [s] is the sim time of plan time 0.
    """

    def __init__(self, schedule: GaitSchedule, walk_start: float) -> None:
        self.schedule = schedule
        self.walk_start = walk_start
        self._lift: dict[int, float] = {}  # step -> plan time of its lift-off [s]
        self._landed: dict[int, float] = {}  # step -> swing phase s at its touch-down
        self._late: set[int] = set()
        self._fallen = False

    @property
    def late_steps(self) -> int:
        """Steps whose lift-off had to wait for the stance foot's contact confirmation."""
        return len(self._late)

    @property
    def fallen(self) -> bool:
        """:meth:`fall` was called."""
        return self._fallen

    def fall(self) -> None:
        """Enter FALLEN for good: every later :meth:`update` returns it."""
        self._fallen = True

    def update(self, t: float, contact: ContactState) -> GaitState:
        """The gait state at sim time ``t`` [s] with the feet in ``contact`` (the estimator's)."""
        if self._fallen:
            return _FALLEN
        tp = t - self.walk_start
        sched = self.schedule
        step = sched.step_at(tp)
        if step is None:
            return _STANDING
        i, half = step.index, 0.5 * sched.transfer
        t_land = step.t_start + step.duration - half
        single = step.t_start + half <= tp <= t_land
        left_swings = step.swing_side == "left"
        support = (ContactState.RIGHT if left_swings else ContactState.LEFT) if single \
            else ContactState.DOUBLE
        if i in self._landed:
            return GaitState(_phase(single), i, support, SwingStatus.LANDED, self._landed[i])
        if i not in self._lift:
            if tp < step.t_start + half:  # the double-support transfer is still running
                return GaitState(_phase(single), i, support, SwingStatus.ON_GROUND, 0.0)
            if not (contact.right if left_swings else contact.left):  # stance not loaded
                self._late.add(i)
                return GaitState(_phase(single), i, support, SwingStatus.ON_GROUND, 0.0)
            self._lift[i] = tp
        t_lift = self._lift[i]
        s = min(max((tp - t_lift) / max(t_land - t_lift, 1e-9), 0.0), 1.0)
        if s > 0.5 and (contact.left if left_swings else contact.right):
            self._landed[i] = s
            return GaitState(_phase(single), i, support, SwingStatus.LANDED, s)
        return GaitState(_phase(single), i, support, SwingStatus.SWINGING, s)


def _phase(single: bool) -> GaitPhase:
    return GaitPhase.SINGLE_SUPPORT if single else GaitPhase.DOUBLE_SUPPORT
