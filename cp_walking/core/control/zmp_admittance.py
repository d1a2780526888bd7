"""Position-based ZMP control (admittance) for a stiff position-controlled robot (paper sec. V).

The paper relates the desired ZMP to a desired CoM force via (13),
``F_x,d = (x - p_x,d) F_z / z + L̇_y / z``, controls the force with (21)
``ẍ_d = k_f (F_x,d - F_x)`` and, inserting the measured ZMP, obtains (22)
``ẍ_d = k_f F_z / z (p_x - p_x,d)``; ``x_d``, ``ẋ_d`` follow by integration. Here, per axis::

    ẍ_d = ff * F_d/m + k_f F_z / z (p - p_d),   F_d/m = F_z/(m z) (x - p_d) + M/(m z)

``ff = 0`` is exactly (22); ``ff = 1`` adds the model feedforward ``F_x,d / m`` (same ``F_x,d``
as the paper). ``M`` (2,) Nm is the multibody moment term, already sign-mapped per axis by the
caller (x axis: paper's ``L̇_y``; y axis: its lateral counterpart).

On the simulated robot (``config/cp_walking.yaml``) the pure (22), ``ff = 0``, is the default
and walks with k_f = 0.2-1.0 1/kg (k_f m = 10-50; ``cp-walking suite``,
resource/docs/results.md): the realised ZMP then follows p_d within a few mm, since its steady
error (below) is 1/(1 + k_f m).

An idealised model explains the steady error and why a *pure tick delay* would bound the gain
(stiff robot ``x = x_d``, LIP ZMP ``p = x - z/g ẍ``, ``F_z = m g``, ZMP measured one tick late
``p̃_k = p_(k-1)``). With ``ff = 0`` and ``K = k_f m g / z``::

    a_k = K (p_(k-1) - p_d) = K (x_(k-1) - p_d) - k_f m a_(k-1)

Its tick-to-tick mode ``a_k ≈ -k_f m a_(k-1)`` is stable iff ``k_f m < 1``, and its
quasi-static solution ``a = K e / (1 + k_f m)``, ``e = x - p_d``, gives the steady ZMP error
``p - p_d = e / (1 + k_f m)``. The real loop is not a pure delay (servo lag and contact
compliance filter the measured ZMP), so the bound ``k_f m < 1`` does not hold there: the
model's tests (``test/test_zmp_admittance.py``) check the model, not the robot. With ``ff = 1``
and ``p = p_d`` the command is ``ẍ_d = F_z/(m z) (x - p_d) + M/(m z)``, i.e. eq. (13) itself.

Without a ground force to control (``in_contact`` False or ``F_z < min_fz``, a bounce or a
flight phase) the commanded CoM coasts: ``ẍ_d = 0``, ``ẋ_d`` kept.

Integration is semi-implicit Euler: ``v_d += a_d dt; x_d += v_d dt`` (units m, m/s, m/s^2).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cp_walking.core.errors import InputError
from cp_walking.core.validation import require_finite, require_finite_scalar, require_positive

DEFAULT_MIN_FZ_N = 5.0


def _vec2(name: str, value: ArrayLike) -> tuple[float, float]:
    arr = require_finite(name, value)
    if arr.shape != (2,):
        raise InputError(f"{name} must have shape (2,), got {arr.shape}")
    return float(arr[0]), float(arr[1])


class ZmpAdmittance:
    """Stateful CoM-command integrator of the position-based ZMP controller, eqs. (21)-(22).

    ``k_f`` 1/kg force gain (see the module docstring), ``dt`` s tick,
    ``feedforward_gain`` (``ff``, 0 = paper's (22), 1 = with model feedforward), ``mass`` kg,
    ``accel_limit`` m/s^2 optional per-axis bound on ``|ẍ_d|`` (flag :attr:`saturated`),
    ``min_fz`` N: below it (or ``in_contact=False``) the commanded CoM coasts (flag
    :attr:`coasting`): ``a_d = 0``, ``v_d`` kept, ``x_d`` integrated.
    """

    def __init__(
        self,
        k_f: float,
        dt: float,
        feedforward_gain: float = 1.0,
        *,
        mass: float,
        accel_limit: float | None = None,
        min_fz: float = DEFAULT_MIN_FZ_N,
    ) -> None:
        self._k_f = require_positive("k_f", k_f)
        self._dt = require_positive("dt", dt)
        self._ff = require_finite_scalar("feedforward_gain", feedforward_gain)
        self._mass = require_positive("mass", mass)
        self._a_lim = None if accel_limit is None else require_positive("accel_limit", accel_limit)
        self._min_fz = require_positive("min_fz", min_fz)
        self._x = [0.0, 0.0]
        self._v = [0.0, 0.0]
        self._a = [0.0, 0.0]
        self.saturated = False
        self.coasting = False

    @property
    def k_f(self) -> float:
        """Force gain ``k_f`` (1/kg)."""
        return self._k_f

    def set_k_f(self, k_f: float) -> None:
        """Use the force gain ``k_f`` [1/kg] from the next :meth:`step` on (state kept)."""
        self._k_f = require_positive("k_f", k_f)

    @property
    def state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Commanded CoM ``(x_d (2,) m, v_d (2,) m/s)``."""
        return np.array(self._x), np.array(self._v)

    @property
    def position(self) -> tuple[float, float]:
        """Commanded CoM position x_d (x, y) [m] as floats (the 1 kHz path)."""
        return self._x[0], self._x[1]

    @property
    def velocity(self) -> tuple[float, float]:
        """Commanded CoM velocity v_d (x, y) [m/s] as floats (the 1 kHz path)."""
        return self._v[0], self._v[1]

    def reset(self, x: ArrayLike, v: ArrayLike = (0.0, 0.0)) -> None:
        """Set the commanded CoM position ``x`` (2,) m and velocity ``v`` (2,) m/s."""
        self._x = list(_vec2("x", x))
        self._v = list(_vec2("v", v))
        self._a = [0.0, 0.0]
        self.saturated = False
        self.coasting = False

    def update(
        self,
        zmp: ArrayLike,
        zmp_desired: ArrayLike,
        com: ArrayLike,
        com_height: float,
        fz_total: float,
        moment: ArrayLike | None = None,
        in_contact: bool = True,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """One tick: measured ZMP ``p`` (2,) m, desired (projected) ZMP ``p_d`` (2,) m, measured
        CoM ``x`` (2,) m, CoM height above ground ``z`` m (> 0), total vertical force ``F_z`` N,
        multibody moment ``M`` (2,) Nm (default 0); ``dt`` s the time since the previous update
        (default: the tick). Returns ``(x_d, v_d, a_d)``, each (2,). Checks its inputs, then
        runs :meth:`step`.
        """
        px, py = _vec2("zmp", zmp)
        pdx, pdy = _vec2("zmp_desired", zmp_desired)
        cx, cy = _vec2("com", com)
        z = require_positive("com_height", com_height)
        fz = require_finite_scalar("fz_total", fz_total)
        mx, my = (0.0, 0.0) if moment is None else _vec2("moment", moment)
        step = self._dt if dt is None else require_positive("dt", dt)
        self.step(px, py, pdx, pdy, cx, cy, z, fz, mx, my, in_contact, step)
        return np.array(self._x), np.array(self._v), np.array(self._a)

    def step(self, px: float, py: float, pdx: float, pdy: float, cx: float, cy: float,
             z: float, fz: float, mx: float, my: float, in_contact: bool,
             dt: float) -> bool:
        """(21)-(22) on floats, unchecked (the 1 kHz path; :meth:`update` checks): measured ZMP
        (px, py), desired ZMP (pdx, pdy), measured CoM (cx, cy) [m], CoM height z > 0 [m],
        F_z [N], moment terms (mx, my) [Nm], the time step dt > 0 [s]. Updates the state;
        True when coasting."""
        if not in_contact or fz < self._min_fz:
            # no ground force to control: coast (a_d = 0, v_d kept). Stopping the commanded
            # CoM instead (v_d = 0) turned a one-tick bounce of both feet in a 30 cm stride
            # into a fall: the stiff servos braked the 0.5 m/s CoM within a few ticks.
            self.coasting = True
            self.saturated = False
            self._a = [0.0, 0.0]
            vx, vy = self._v
            self._x = [self._x[0] + vx * dt, self._x[1] + vy * dt]
            return True
        self.coasting = False

        fb = self._k_f * fz / z  # (22) gain, 1/s^2
        ffz = self._ff * fz / (self._mass * z)  # F_z / (m z) scaled by ff, 1/s^2
        ffm = self._ff / (self._mass * z)  # 1/(kg m)
        ax = ffz * (cx - pdx) + ffm * mx + fb * (px - pdx)
        ay = ffz * (cy - pdy) + ffm * my + fb * (py - pdy)

        sat = False
        lim = self._a_lim
        if lim is not None:
            if abs(ax) > lim:
                ax, sat = math.copysign(lim, ax), True
            if abs(ay) > lim:
                ay, sat = math.copysign(lim, ay), True
        self.saturated = sat

        vx = self._v[0] + ax * dt
        vy = self._v[1] + ay * dt
        self._v = [vx, vy]
        self._x = [self._x[0] + vx * dt, self._x[1] + vy * dt]
        self._a = [ax, ay]
        return False
