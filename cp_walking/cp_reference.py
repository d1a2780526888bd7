"""CP reference trajectory from a footstep plan (section II-B, eqs 7, 9, 10).

Design (the project's documented choice):

* ZMP sequence q_0..q_{n+1} with durations T_0..T_{n+1}: q_0 is a virtual ZMP for the initial
  double support (T_0 = t_init); q_i (i = 1..n, T_i = step duration) is the centre of the
  stance foot of step i; q_{n+1} is the midpoint of the final feet, a rest point
  (xi_ini,n+1 = q_{n+1}) lasting t_final and then forever.
* End-of-step CP xi_eos,i (i >= 1) from the backward recursion
  xi_ini,j = q_j + (xi_eos,j - q_j) e^{-omega T_j}, xi_eos,j-1 = xi_ini,j over the current and
  the next ``preview`` footprints, starting from xi_ini,i+preview = q_{i+preview} (paper: 3);
  indices beyond n+1 are padded with the rest point, so the truncation is exact near the end.
  ``preview=None`` uses the whole remaining plan.
* Continuity: segment i starts at xi_ini,i = xi_eos,i-1 of the previous segment, and its
  reference ZMP is the corrected point
  p_i' = (xi_eos,i - e^{omega T_i} xi_ini,i) / (1 - e^{omega T_i}),
  so that (9) ends exactly at xi_eos,i. |p_i' - q_i| (horizon shift) is stored per segment.
* Segment 0: xi_ini,0 = midpoint of the initial feet (robot at rest), xi_eos,0 = the planned
  xi_ini,1 of the recursion, q_0 = p_0' from the same formula.
* omega is constant (LIP, nominal CoM height).

Within segment i, with tau = t - t_start,i: xi_d(t) = p_i' + e^{omega tau}(xi_ini,i - p_i') (9),
i.e. a convex combination of xi_ini,i and xi_eos,i.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cp_walking.footsteps import FootPose, FootstepPlan, feet_before_steps, other_side
from cp_walking.validation import require_finite_scalar, require_positive


def _frozen(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _xy(p: FootPose) -> NDArray[np.float64]:
    return np.array([p.x, p.y], dtype=float)


@dataclass(frozen=True)
class CpSegment:
    """One constant-ZMP piece of the CP reference (eq. 9); arrays (2,) [m], times [s].

    stance: "double" (initial shift and final rest), "left" or "right"; step_index: 0-based
    index into ``plan.steps`` of the step executed in this segment, None for double support.
    nominal_zmp: the footprint centre q_i (q_0: equal to ``zmp``, it is virtual).
    """

    t_start: float
    duration: float
    zmp: NDArray[np.float64]
    xi_ini: NDArray[np.float64]
    xi_eos: NDArray[np.float64]
    stance: str
    step_index: int | None
    nominal_zmp: NDArray[np.float64]

    @property
    def t_end(self) -> float:
        """End time of the segment [s]."""
        return self.t_start + self.duration

    @property
    def zmp_correction(self) -> float:
        """|p_i' - q_i| [m]: horizon-shift correction of the reference ZMP."""
        return float(np.linalg.norm(self.zmp - self.nominal_zmp))


class CpReference:
    """Precomputed piecewise CP reference; query with :meth:`xi_d`, :meth:`xi_target`."""

    def __init__(self, segments: tuple[CpSegment, ...], omega: float) -> None:
        self.segments = segments
        self.omega = omega
        self._starts = [s.t_start for s in segments]
        self._zmp = [s.zmp for s in segments]
        self._delta = [s.xi_ini - s.zmp for s in segments]
        self.end_time = segments[-1].t_end
        self.rest_point = segments[-1].xi_eos

    def segment_index(self, t: float) -> int:
        """Index of the segment active at plan time ``t`` [s] (O(log n)); clamped to the ends.

        A switch time belongs to the segment that starts there."""
        if not math.isfinite(t):
            require_finite_scalar("t", t)
        i = bisect.bisect_right(self._starts, t) - 1
        return 0 if i < 0 else i

    def xi_in_segment(self, i: int, tau: float) -> NDArray[np.float64]:
        """(9) of segment ``i`` at local time ``tau`` [s] (not clamped)."""
        return self._zmp[i] + math.exp(self.omega * tau) * self._delta[i]

    def xi_d(self, t: float) -> NDArray[np.float64]:
        """Reference CP xi_d(t) [m] (eq. 9); xi_ini,0 before t = 0, rest point after the end."""
        i = self.segment_index(t)
        if i == len(self._starts) - 1:
            return self.rest_point.copy()
        tau = t - self._starts[i]
        return self.xi_in_segment(i, tau if tau > 0.0 else 0.0)

    def xi_target(self, t: float, t_ech: float) -> NDArray[np.float64]:
        """Target CP xi_target(t) = xi_d(t + T_ech) [m] (eq. 10); may lie in the next segment."""
        return self.xi_d(t + t_ech)

    def zmp_ref(self, t: float) -> NDArray[np.float64]:
        """Reference ZMP p_i' [m] of the segment active at ``t``."""
        return self._zmp[self.segment_index(t)].copy()


def zmp_sequence(plan: FootstepPlan) -> tuple[list[NDArray[np.float64]], list[float], list[str]]:
    """Footprints q_1..q_{n+1}, durations T_1..T_{n+1} [s], stance labels (index 0 = q_1)."""
    feet = feet_before_steps(plan)
    qs, ts, stance = [], [], []
    for i, step in enumerate(plan.steps):
        st = other_side(step.side)
        qs.append(_xy(feet[i][st]))
        ts.append(step.duration)
        stance.append(st)
    final = feet[-1]
    qs.append(0.5 * (_xy(final["left"]) + _xy(final["right"])))
    ts.append(plan.t_final)
    stance.append("double")
    return qs, ts, stance


def _eos(q: list[NDArray[np.float64]], T: list[float], omega: float, i: int,
         preview: int | None) -> NDArray[np.float64]:
    """xi_eos of footprint i (0-based in q) by backward recursion from xi_ini,i+preview = q."""
    rest = len(q) - 1
    if i >= rest:
        return q[rest]
    last = rest if preview is None else min(i + preview, rest)
    xi = q[last]
    for j in range(last - 1, i, -1):
        xi = q[j] + (xi - q[j]) * math.exp(-omega * T[j])
    return xi


def _corrected_zmp(xi_ini: NDArray[np.float64], xi_eos: NDArray[np.float64], omega: float,
                   T: float) -> NDArray[np.float64]:
    """ZMP p' with xi_eos = p' + e^{omega T}(xi_ini - p') (inverse of (4))."""
    e = math.exp(omega * T)
    return (xi_eos - e * xi_ini) / (1.0 - e)


def build_reference(plan: FootstepPlan, omega: float, preview: int | None = 3) -> CpReference:
    """Precompute all CP segments of ``plan`` for the LIP frequency ``omega`` [1/s].

    ``preview``: number of footprints after the current one used in the backward recursion
    (paper: 3), or None for the whole remaining plan. See the module docstring.
    """
    w = require_positive("omega", omega)
    if preview is not None and int(preview) < 1:
        raise ValueError(f"preview must be >= 1 or None, got {preview!r}")
    t_init = require_positive("t_init", plan.t_init)
    q, T, stance = zmp_sequence(plan)
    for k, d in enumerate(T[:-1]):
        require_positive(f"step {k} duration", d)
    require_positive("t_final", T[-1])
    n = len(q) - 1  # number of steps; q[n] is the rest point

    eos = [_eos(q, T, w, i, preview) for i in range(n + 1)]
    xi_ini1 = q[0] + (eos[0] - q[0]) * math.exp(-w * T[0])
    init = plan.initial_left, plan.initial_right
    xi0 = 0.5 * (_xy(init[0]) + _xy(init[1]))
    p0 = _corrected_zmp(xi0, xi_ini1, w, t_init)
    segs = [CpSegment(0.0, t_init, _frozen(p0), _frozen(xi0), _frozen(xi_ini1), "double", None,
                      _frozen(p0))]
    t, xi_ini = t_init, xi_ini1
    for i in range(n + 1):
        if i == n:
            zmp = q[n]
        else:
            zmp = _corrected_zmp(xi_ini, eos[i], w, T[i])
        segs.append(CpSegment(t, T[i], _frozen(zmp), _frozen(xi_ini), _frozen(eos[i]),
                              stance[i], i if i < n else None, _frozen(q[i])))
        t += T[i]
        xi_ini = eos[i]
    return CpReference(tuple(segs), w)
