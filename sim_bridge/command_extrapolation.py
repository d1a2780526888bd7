"""Joint position setpoint for a tick whose command has not arrived (real-time mode).

A position-controlled joint interface that runs at 1 kHz while its commands arrive late or not
at all either holds the last setpoint (ros2_control's forward command controller) or
extrapolates it. Holding turns every missed tick into a step of the setpoint by two ticks'
worth of motion, and the stiff servos turn those steps into ZMP spikes: the in-process walk
falls with 5 % of its ticks held at random (``test/perf/walk_control_rate.py``). Extrapolating
the last two commands linearly, over a bounded horizon, keeps the setpoint smooth.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def extrapolated_command(q_last: NDArray[np.float64], tick_last: int,
                         q_prev: NDArray[np.float64] | None, tick_prev: int, tick: int,
                         max_ticks: int) -> NDArray[np.float64]:
    """Setpoint [rad] for ``tick`` from the last command ``q_last`` (for ``tick_last``) and the
    one before, ``q_prev`` (for ``tick_prev`` < ``tick_last``).

    Linear extrapolation ``q_last + (q_last - q_prev) (tick - tick_last) / (tick_last -
    tick_prev)``, for at most ``max_ticks`` ticks past ``tick_last``; then the setpoint stays
    where the extrapolation stopped (a dead controller freezes the robot within ``max_ticks``
    ms of motion). ``q_last`` itself when ``tick <= tick_last``, without a previous command, or
    with ``max_ticks = 0`` (plain hold).
    """
    ahead = min(tick - tick_last, max_ticks)
    if ahead <= 0 or q_prev is None or tick_prev >= tick_last:
        return q_last
    return q_last + (q_last - q_prev) * (ahead / (tick_last - tick_prev))


class CommandHistory:
    """The last two valid joint commands with their ticks, and the setpoint of any tick.

    ``q0`` [rad] is the setpoint before any command (tick -1); ``max_ticks`` is the
    extrapolation horizon of :func:`extrapolated_command` (0 = hold).
    """

    def __init__(self, q0: NDArray[np.float64], max_ticks: int) -> None:
        self.last, self.last_tick = q0, -1
        self.prev: NDArray[np.float64] | None = None
        self.prev_tick = -1
        self.max_ticks = max_ticks

    def push(self, q: NDArray[np.float64], tick: int) -> None:
        """A valid command for ``tick``; one for the same tick replaces the last one."""
        if tick > self.last_tick:
            self.prev, self.prev_tick = self.last, self.last_tick
        self.last, self.last_tick = q, tick

    def setpoint(self, tick: int) -> NDArray[np.float64]:
        """The setpoint of ``tick``: the last command, extrapolated if it is older."""
        return extrapolated_command(self.last, self.last_tick, self.prev, self.prev_tick, tick,
                                    self.max_ticks)
