"""Vertical CoM height profile of a footstep plan: knots joined by quintic smoothsteps.

The profile is an offset dz(t) [m] from the robot's nominal CoM height z0, so the planned CoM
height is z(t) = z0 + dz(t), with t [s] the plan time. It is given by knots (t_k, dz_k) with
strictly increasing t_k. Between knots k and k+1 (T = t_{k+1} - t_k, D = dz_{k+1} - dz_k,
u = (t - t_k) / T in [0, 1]) it follows the minimum-jerk quintic

    dz(t)      = dz_k + D s(u),          s(u)  = 10 u^3 - 15 u^4 + 6 u^5,
    dz_dot(t)  = D / T   s'(u),          s'(u) = 30 u^2 (1 - u)^2,
    dz_ddot(t) = D / T^2 s''(u),         s''(u) = 60 u (1 - u) (1 - 2 u),

with zero velocity and acceleration at both knots, so z(t) is C2. Before the first knot the
profile holds dz_0, after the last one the last dz; no knots is the constant 0.

The CP reference (section II-B, eqs 7-10) uses the mean height of each of its segments; the
extended CP law (section III, eq. 13) sees the actual z, z_ddot. Pure: math only.

On terrain the offset is taken above the support height h(t) [m] that follows the plan's
footholds (:func:`cp_walking.core.plan.footsteps.support_height_knots`, itself a profile of
this kind): the CoM height in the world is z0 + h(t) + dz(t) (:class:`PlannedHeight`), its
height above the footholds z0 + dz(t). On the flat floor h = 0 and both are z0 + dz(t).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable
from dataclasses import dataclass, field

from cp_walking.core.errors import InputError

#: max |s''(u)| over [0, 1], reached at u = (3 -+ sqrt(3)) / 6: 10 sqrt(3) / 3 ~ 5.774
PEAK_S_DDOT = 10.0 * math.sqrt(3.0) / 3.0


@dataclass(frozen=True)
class ComHeightKnot:
    """One knot of the height profile: plan time ``t`` [s], offset ``dz`` [m] from z0."""

    t: float
    dz: float


def segment_peak_accel(dz0: float, dz1: float, duration: float) -> float:
    """Peak |dz_ddot| [m/s^2] of the quintic from dz0 to dz1 [m] in ``duration`` [s] > 0:
    10 sqrt(3) / 3 |dz1 - dz0| / T^2."""
    if not duration > 0.0:
        raise InputError(f"duration must be > 0, got {duration!r}")
    return PEAK_S_DDOT * abs(dz1 - dz0) / (duration * duration)


def _smooth_integral(u: float) -> float:
    """S(u) = int_0^u s(v) dv = 5/2 u^4 - 3 u^5 + u^6 (S(1) = 1/2)."""
    u2 = u * u
    return u2 * u2 * (2.5 - 3.0 * u + u2)


@dataclass(frozen=True)
class ComHeightProfile:
    """dz(t) [m] of the module docstring, from ``knots`` (strictly increasing, finite t)."""

    knots: tuple[ComHeightKnot, ...] = ()
    _t: list[float] = field(init=False, repr=False, compare=False)
    _dz: list[float] = field(init=False, repr=False, compare=False)
    #: int_{t_0}^{t_k} dz dt [m s] at every knot
    _cum: list[float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        knots = tuple(self.knots)
        ts = [float(k.t) for k in knots]
        dzs = [float(k.dz) for k in knots]
        if not all(math.isfinite(v) for v in ts + dzs):
            raise InputError(f"knot t and dz must be finite, got {knots!r}")
        cum = [0.0]
        for k in range(1, len(ts)):
            T = ts[k] - ts[k - 1]
            if not T > 0.0:
                raise InputError(f"knot times must increase strictly: t[{k}] = {ts[k]!r} "
                                 f"after {ts[k - 1]!r}")
            cum.append(cum[-1] + 0.5 * T * (dzs[k - 1] + dzs[k]))  # S(1) = 1/2
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "_t", ts)
        object.__setattr__(self, "_dz", dzs)
        object.__setattr__(self, "_cum", cum)

    @staticmethod
    def from_pairs(pairs: Iterable[tuple[float, float]]) -> ComHeightProfile:
        """Profile from (t [s], dz [m]) pairs."""
        return ComHeightProfile(tuple(ComHeightKnot(float(t), float(dz)) for t, dz in pairs))

    def __bool__(self) -> bool:
        """True if the profile has knots (it may still be constant)."""
        return bool(self._t)

    def sample(self, t: float) -> tuple[float, float, float]:
        """(dz [m], dz_dot [m/s], dz_ddot [m/s^2]) at plan time ``t`` [s] (1 kHz path)."""
        ts = self._t
        k = bisect.bisect_right(ts, t)
        if k == 0:  # hold before the first knot (or no knots: 0)
            return (self._dz[0] if ts else 0.0), 0.0, 0.0
        if k == len(ts):  # hold after the last knot
            return self._dz[-1], 0.0, 0.0
        t0, T = ts[k - 1], ts[k] - ts[k - 1]
        d0, D = self._dz[k - 1], self._dz[k] - self._dz[k - 1]
        u = (t - t0) / T
        v = 1.0 - u
        u2 = u * u
        return (d0 + D * u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
                D / T * 30.0 * u2 * v * v,
                D / (T * T) * 60.0 * u * v * (1.0 - 2.0 * u))

    def dz(self, t: float) -> float:
        """Offset dz(t) [m] from the nominal CoM height."""
        return self.sample(t)[0]

    def integral(self, t: float) -> float:
        """int_{t_0}^{t} dz(s) ds [m s], t_0 the first knot (negative for t < t_0); exact:
        a hold contributes dz (t - t_k), a quintic dz_k (t - t_k) + D T S((t - t_k) / T)."""
        ts = self._t
        if not ts:
            return 0.0
        k = bisect.bisect_right(ts, t)
        if k == 0:
            return self._dz[0] * (t - ts[0])
        if k == len(ts):
            return self._cum[-1] + self._dz[-1] * (t - ts[-1])
        t0, T = ts[k - 1], ts[k] - ts[k - 1]
        D = self._dz[k] - self._dz[k - 1]
        return self._cum[k - 1] + self._dz[k - 1] * (t - t0) + D * T * _smooth_integral(
            (t - t0) / T)

    def mean(self, t0: float, t1: float) -> float:
        """Mean of dz over [t0, t1] [m] (t1 >= t0 [s]); dz(t0) if the interval is empty."""
        if not t1 >= t0:
            raise InputError(f"mean over [{t0!r}, {t1!r}]: need t1 >= t0")
        if t1 == t0:
            return self.dz(t0)
        return (self.integral(t1) - self.integral(t0)) / (t1 - t0)

    def segment_peak_accel(self, k: int) -> float:
        """Peak |dz_ddot| [m/s^2] between knots k and k+1 (see :func:`segment_peak_accel`)."""
        if not 0 <= k < len(self._t) - 1:
            raise IndexError(f"segment {k} out of range (profile has {len(self._t)} knots)")
        return segment_peak_accel(self._dz[k], self._dz[k + 1], self._t[k + 1] - self._t[k])

    def peak_accel(self) -> float:
        """Peak |dz_ddot| [m/s^2] over the whole profile (0 for fewer than two knots)."""
        return max((self.segment_peak_accel(k) for k in range(len(self._t) - 1)), default=0.0)


@dataclass(frozen=True)
class PlannedHeight:
    """The planned CoM height in the world, z0 + h(t) + dz(t): ``support`` h(t) [m], the
    height of the footholds the CoM follows, and ``offset`` dz(t) [m] above it (the plan's
    ``com_height`` knots)."""

    support: ComHeightProfile
    offset: ComHeightProfile

    def sample(self, t: float) -> tuple[float, float, float]:
        """(h + dz [m], its rate [m/s], its acceleration [m/s^2]) at plan time ``t`` [s];
        exactly ``offset.sample(t)`` when the support is flat (no knots)."""
        if not self.support:
            return self.offset.sample(t)
        h, hd, hdd = self.support.sample(t)
        dz, dzd, dzdd = self.offset.sample(t)
        return h + dz, hd + dzd, hdd + dzdd

    def world_offset(self, t: float) -> float:
        """h(t) + dz(t) [m]: the CoM height in the world minus z0."""
        return self.sample(t)[0]
