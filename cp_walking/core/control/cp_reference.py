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
* omega per segment: without a CoM height profile every segment uses the nominal omega (the
  paper's LIP at the nominal CoM height z0). With the plan's ``com_height`` profile dz(t)
  (:mod:`cp_walking.core.plan.com_height`), segment i uses
  omega_i = omega sqrt(z0 / zbar_i), zbar_i = z0 + mean of dz over [t_start,i, t_end,i],
  i.e. sqrt(g / zbar_i) for omega = sqrt(g / z0). The recursion above, the corrected ZMP p_i'
  and the initial virtual ZMP are built with the omega_i of the unit they belong to, so the
  continuity at the switches is exact as before. This is the paper's constant-omega LIP
  recursion applied segment by segment: an approximation where z varies within a segment
  (the true dynamics have omega(t)^2 = (g + z_ddot) / z, handled by the extended law, sec. III).

Within segment i, with tau = t - t_start,i:
xi_d(t) = p_i' + e^{omega_i tau}(xi_ini,i - p_i') (9), i.e. a convex combination of xi_ini,i
and xi_eos,i.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cp_walking.core.errors import InputError, PlanError
from cp_walking.core.plan.com_height import ComHeightProfile
from cp_walking.core.plan.footsteps import FootPose, FootstepPlan, feet_before_steps, other_side
from cp_walking.core.validation import require_finite_scalar, require_positive


def _frozen(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _xy(p: FootPose) -> NDArray[np.float64]:
    return np.array([p.x, p.y], dtype=float)


@dataclass(frozen=True)
class CpSegment:
    """One footprint unit of the CP reference; arrays (2,) [m], times [s].

    The reference ZMP is ``zmp`` for ``t_transfer`` s (eq. 9), then moves linearly to
    ``zmp_next`` during the remaining ``duration - t_transfer`` s (the double-support transfer;
    absent in the paper's pure single-support plan, where ``t_transfer == duration``).
    stance: "double" (initial shift and final rest), "left" or "right"; step_index: 0-based
    index into ``plan.steps`` of the step executed in this segment, None for double support.
    nominal_zmp: the footprint centre q_i (q_0: equal to ``zmp``, it is virtual).
    omega: the LIP frequency omega_i [1/s] of this segment (module docstring).
    """

    t_start: float
    duration: float
    zmp: NDArray[np.float64]
    xi_ini: NDArray[np.float64]
    xi_eos: NDArray[np.float64]
    stance: str
    step_index: int | None
    nominal_zmp: NDArray[np.float64]
    zmp_next: NDArray[np.float64]
    t_transfer: float
    omega: float

    @property
    def t_end(self) -> float:
        """End time of the segment [s]."""
        return self.t_start + self.duration

    @property
    def zmp_correction(self) -> float:
        """|p_i' - q_i| [m]: horizon-shift correction of the reference ZMP."""
        return float(np.linalg.norm(self.zmp - self.nominal_zmp))


def _forward(xi0: NDArray[np.float64], p: NDArray[np.float64], p_next: NDArray[np.float64],
             omega: float, t_const: float, t_ds: float, tau: float) -> NDArray[np.float64]:
    """CP at local time ``tau`` of a unit: ZMP ``p`` for ``t_const``, then linear to ``p_next``.

    Constant part, eq. (7)/(9): xi = p + e^{omega tau} (xi0 - p). Linear part (ZMP
    p(s) = p + v s, v = (p_next - p) / t_ds):
    xi = p(s) + v/omega + e^{omega s} (xi_c - p - v/omega),
    the solution of xi_dot = omega (xi - p(s)) from xi_c at s = 0. Computed by
    :func:`_forward_xy` (one implementation for the build and the 1 kHz query).
    """
    x0, y0 = xi0.tolist()
    px, py = p.tolist()
    nx, ny = p_next.tolist()
    return np.array(_forward_xy(x0, y0, px, py, nx, ny, t_const, t_ds, omega, tau))


#: one segment for :func:`_forward_xy`: x0, y0, px, py, nx, ny, t_const, t_ds, omega
_Unit = tuple[float, float, float, float, float, float, float, float, float]


def _forward_xy(x0: float, y0: float, px: float, py: float, nx: float, ny: float,
                t_const: float, t_ds: float, omega: float, tau: float) -> tuple[float, float]:
    """:func:`_forward` on floats [m, s, 1/s], both axes."""
    if tau <= t_const or t_ds <= 0.0:
        e = math.exp(omega * tau)
        return px + e * (x0 - px), py + e * (y0 - py)
    e = math.exp(omega * t_const)
    cx, cy = px + e * (x0 - px), py + e * (y0 - py)
    s = tau - t_const
    tw = t_ds * omega
    vx, vy = (nx - px) / tw, (ny - py) / tw
    so = s * omega
    es = math.exp(omega * s)
    return px + so * vx + vx + es * (cx - px - vx), py + so * vy + vy + es * (cy - py - vy)


def _backward(xi_end: NDArray[np.float64], q: NDArray[np.float64], q_next: NDArray[np.float64],
              omega: float, t_const: float, t_ds: float) -> NDArray[np.float64]:
    """Initial CP of a unit that ends at ``xi_end`` (inverse of :func:`_forward`)."""
    xi = xi_end
    if t_ds > 0.0:
        v_w = (q_next - q) / (t_ds * omega)
        xi = q + v_w + math.exp(-omega * t_ds) * (xi - q_next - v_w)
    return q + (xi - q) * math.exp(-omega * t_const)


def _unit(sg: CpSegment) -> _Unit:
    """The float copy of a segment that :meth:`CpReference.xi_d` walks at 1 kHz."""
    (xi_x, xi_y), (p_x, p_y), (n_x, n_y) = (sg.xi_ini.tolist(), sg.zmp.tolist(),
                                            sg.zmp_next.tolist())
    return (float(xi_x), float(xi_y), float(p_x), float(p_y), float(n_x), float(n_y),
            float(sg.t_transfer), float(sg.duration - sg.t_transfer), float(sg.omega))


class CpReference:
    """Precomputed piecewise CP reference; query with :meth:`xi_d`, :meth:`xi_target`.

    ``omega`` [1/s]: the nominal LIP frequency the reference was built for; ``omegas``: the
    omega_i of each segment (all equal to ``omega`` without a CoM height profile)."""

    def __init__(self, segments: tuple[CpSegment, ...], omega: float) -> None:
        self.segments = segments
        self.omega = omega
        self.omegas = tuple(s.omega for s in segments)
        self._starts = [s.t_start for s in segments]
        self.end_time = segments[-1].t_end
        self.rest_point = segments[-1].xi_eos
        # float copies of each segment for the 1 kHz path of xi_d (_forward_xy argument order)
        self._units: list[_Unit] = [_unit(sg) for sg in segments]
        self._rest = tuple(self.rest_point.tolist())

    def segment_index(self, t: float) -> int:
        """Index of the segment active at plan time ``t`` [s] (O(log n)); clamped to the ends.

        A switch time belongs to the segment that starts there."""
        if not math.isfinite(t):
            require_finite_scalar("t", t)
        i = bisect.bisect_right(self._starts, t) - 1
        return 0 if i < 0 else i

    def xi_in_segment(self, i: int, tau: float) -> NDArray[np.float64]:
        """(9) of segment ``i`` at local time ``tau`` [s] (not clamped), with its omega_i."""
        seg = self.segments[i]
        return _forward(seg.xi_ini, seg.zmp, seg.zmp_next, seg.omega, seg.t_transfer,
                        seg.duration - seg.t_transfer, tau)

    def xi_d(self, t: float) -> NDArray[np.float64]:
        """Reference CP xi_d(t) [m] (eq. 9); xi_ini,0 before t = 0, rest point after the end."""
        return np.array(self.xi_d_xy(t))

    def xi_d_xy(self, t: float) -> tuple[float, float]:
        """:meth:`xi_d` as a float pair (x, y) [m] (the 1 kHz path of the CP controller)."""
        i = self.segment_index(t)
        if i == len(self._starts) - 1:
            return self._rest
        tau = t - self._starts[i]
        return _forward_xy(*self._units[i], tau if tau > 0.0 else 0.0)

    def xi_target(self, t: float, t_ech: float) -> NDArray[np.float64]:
        """Target CP xi_target(t) = xi_d(t + T_ech) [m] (eq. 10); may lie in the next segment."""
        return self.xi_d(t + t_ech)

    def zmp_ref(self, t: float) -> NDArray[np.float64]:
        """Reference ZMP [m] at ``t``: p_i', or its linear transfer to the next footprint."""
        seg = self.segments[self.segment_index(t)]
        tau = t - seg.t_start
        if tau <= seg.t_transfer or seg.duration <= seg.t_transfer:
            return seg.zmp.copy()
        frac = min((tau - seg.t_transfer) / (seg.duration - seg.t_transfer), 1.0)
        return seg.zmp + frac * (seg.zmp_next - seg.zmp)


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


def _eos(q: list[NDArray[np.float64]], T: list[float], omegas: list[float], i: int,
         preview: int | None, t_ds: float) -> NDArray[np.float64]:
    """xi_eos of footprint i (0-based in q) by backward recursion from xi_ini,i+preview = q.

    Unit j holds q[j] for T[j] - t_ds, then transfers linearly to q[j+1] during t_ds, with the
    LIP frequency omegas[j] [1/s].
    """
    rest = len(q) - 1
    if i >= rest:
        return q[rest]
    last = rest if preview is None else min(i + preview, rest)
    xi = q[last]
    for j in range(last - 1, i, -1):
        xi = _backward(xi, q[j], q[j + 1], omegas[j], T[j] - t_ds, t_ds)
    return xi


def _segment_omegas(profile: ComHeightProfile, omega: float, z_nominal: float | None,
                    spans: list[tuple[float, float]]) -> list[float]:
    """omega_i = omega sqrt(z0 / zbar_i) [1/s] for each time span [t_a, t_b] [s], zbar_i =
    z0 + mean dz over the span [m] (module docstring); ``omega`` itself without a profile."""
    if not profile or z_nominal is None:
        return [omega] * len(spans)
    out = []
    for t_a, t_b in spans:
        zbar = z_nominal + profile.mean(t_a, t_b)
        if not zbar > 0.0:
            raise PlanError(f"mean CoM height {zbar!r} m over [{t_a:g}, {t_b:g}] s must be > 0")
        out.append(omega * math.sqrt(z_nominal / zbar))
    return out


def build_reference(plan: FootstepPlan, omega: float, preview: int | None = 3, *,
                    z_nominal: float | None = None) -> CpReference:
    """Precompute all CP segments of ``plan`` for the LIP frequency ``omega`` [1/s].

    ``preview``: number of footprints after the current one used in the backward recursion
    (paper: 3), or None for the whole remaining plan. ``z_nominal`` [m]: the CoM height that
    ``omega`` belongs to, required when the plan has a ``com_height`` profile (each segment
    then gets its own omega_i); unused without a profile. See the module docstring.
    """
    w = require_positive("omega", omega)
    profile = plan.com_height_profile()
    if z_nominal is not None:
        z_nominal = require_positive("z_nominal", z_nominal)
    elif profile:
        raise InputError("the plan has a com_height profile: build_reference needs z_nominal "
                         "(the nominal CoM height [m] of omega) to scale omega per segment")
    if preview is not None and int(preview) < 1:
        raise InputError(f"preview must be >= 1 or None, got {preview!r}")
    t_init = require_positive("t_init", plan.t_init)
    d = float(plan.double_support)
    q, T, stance = zmp_sequence(plan)
    for k, dur in enumerate(T[:-1]):
        require_positive(f"step {k} duration", dur)
        if dur <= d:
            raise PlanError(f"step {k} duration {dur} s must exceed double_support {d} s")
    require_positive("t_final", T[-1])
    if not 0.0 <= d < 2.0 * min(t_init, T[-1]):
        raise PlanError(f"double_support {d} s must be in [0, 2 min(t_init, t_final))")
    n = len(q) - 1  # number of steps; q[n] is the rest point
    half = 0.5 * d
    t0c, t0 = t_init - half, t_init + half
    starts = [t0]  # unit i (footprint q[i]) spans [starts[i], starts[i] + durs[i]]
    for dur in T[:-1]:
        starts.append(starts[-1] + dur)
    durs = [*T[:-1], T[n] - half]  # the rest segment starts d/2 late, ends with the plan
    spans = [(0.0, t0), *((a, a + dur) for a, dur in zip(starts, durs, strict=True))]
    w_init, *w_unit = _segment_omegas(profile, w, z_nominal, spans)
    eos = [_eos(q, T, w_unit, i, preview, d) for i in range(n + 1)]
    # Initial unit: virtual ZMP q_0 for t_init - d/2, then transfer to q_1 during d, ending at
    # xi_ini,1 (the recursion's start of footprint 1). Solve the affine map for q_0.
    xi_ini1 = _backward(eos[0], q[0], q[1], w_unit[0], T[0] - d, d)
    init = plan.initial_left, plan.initial_right
    xi0 = 0.5 * (_xy(init[0]) + _xy(init[1]))
    zero = np.zeros(2)
    alpha = _forward(zero, np.ones(2), zero, w_init, t0c, d, t0)  # effect of q_0 (per axis)
    beta = _forward(xi0, zero, q[0], w_init, t0c, d, t0)
    p0 = (xi_ini1 - beta) / alpha
    segs = [CpSegment(0.0, t0, _frozen(p0), _frozen(xi0), _frozen(xi_ini1), "double", None,
                      _frozen(p0), _frozen(q[0]), t0c, w_init)]
    t, xi_ini = t0, xi_ini1
    for i in range(n + 1):
        wi = w_unit[i]
        if i == n:  # rest: the CP stays at the midpoint of the final feet
            dur = T[n] - half
            segs.append(CpSegment(t, dur, _frozen(q[n]), _frozen(q[n]), _frozen(q[n]),
                                  stance[n], None, _frozen(q[n]), _frozen(q[n]), dur, wi))
            break
        # Continuity: start at the previous xi_eos and shift this unit's ZMP by delta so that
        # it ends exactly at xi_eos,i (the horizon-shift correction p_i' - q_i).
        nominal_end = _forward(xi_ini, q[i], q[i + 1], wi, T[i] - d, d, T[i])
        delta = (eos[i] - nominal_end) / (1.0 - math.exp(wi * T[i]))
        segs.append(CpSegment(t, T[i], _frozen(q[i] + delta), _frozen(xi_ini), _frozen(eos[i]),
                              stance[i], i, _frozen(q[i]), _frozen(q[i + 1] + delta), T[i] - d,
                              wi))
        t += T[i]
        xi_ini = eos[i]
    return CpReference(tuple(segs), w)
