"""Footstep plan: data types, YAML/dict (de)serialisation and kinematic validation.

A plan is an initial stance (both feet), an initial double-support phase ``t_init`` that
shifts the CP from between the feet onto the first stance foot, a sequence of single-support
steps, and a rest phase ``t_final`` after the last step (CP at rest between the final feet).
It is the footprint list from which the CP reference of section II-B is built. An optional
vertical CoM height profile ``com_height`` (:mod:`cp_walking.core.plan.com_height`) offsets the
CoM from
its nominal height; the CP reference then uses each segment's mean height.

YAML format (all lengths in m, angles in rad, times in s; unknown or missing fields are
errors; ``steps`` may be empty)::

    plan:
      initial: {left: {x: 0.0, y: 0.1, yaw: 0.0}, right: {x: 0.0, y: -0.1, yaw: 0.0}}
      t_init: 0.8
      t_final: 1.5
      steps:
        - {side: right, x: 0.2, y: -0.1, yaw: 0.0, duration: 0.8}
      com_height:               # optional; omitted = constant nominal height
        - {t: 0.8, dz: 0.0}
        - {t: 1.6, dz: -0.04}

Each step moves the swing foot ``side`` to the world pose (x, y, yaw) during a single-support
phase of ``duration`` s; the other foot is the stance foot. Step indices in error messages are
0-based positions in ``steps``.

3D footholds (stairs, slopes, rough ground): each step and each initial foot may also give
``z`` [m] (sole centre height), ``roll`` and ``pitch`` [rad] (sole rotation
Rz(yaw) Ry(pitch) Rx(roll); a sole on a slope rising at angle a along its forward axis has
pitch = -a), each 0 when omitted, the flat floor: a plan without them is the plan it was
before. By default the CoM keeps its height above the stance foothold
(:func:`support_height_knots`; ``com_height`` then offsets it from there).

``com_height`` (optional, default empty) is a list of knots {t, dz} (exactly these keys): plan
time t [s] and CoM offset dz [m] from the robot's nominal CoM height; between knots dz follows
a quintic smoothstep (zero velocity and acceleration at the knots), before the first knot it
holds the first dz, after the last the last dz. Knot indices in error messages are 0-based
positions in ``com_height``.

Validation rules (:class:`ReachLimits`, checked in the stance foot frame, i.e. the target
position relative to the stance foot, rotated by minus the stance yaw):

* all numbers finite; ``duration``, ``t_init``, ``t_final`` > 0;
* ``side`` is "left" or "right" and alternates (the first step may use either side);
* forward/backward reach ``|dx| <= max_dx``;
* crossing: the swing foot must lie on its own side of the stance foot (left foot at dy > 0);
* overlap: the lateral clearance between the two 0.20 m x 0.10 m sole rectangles, measured along
  the stance lateral axis (the swing sole's extent includes its relative yaw), must be >= 0;
* lateral distance ``min_lateral <= |dy| <= max_lateral``;
* heading change per step ``|yaw - stance yaw| <= max_dyaw`` (wrapped to [-pi, pi)).

* step height ``|z - stance z| <= max_step_height`` and the reach in 3D
  ``|(dx, z - stance z)| <= max_dx``; foothold inclination acos(cos(roll) cos(pitch))
  ``<= max_incline``;

The same rules apply to the initial feet (the right foot being the reference).

Height profile rules: t and dz finite, t >= 0 and strictly increasing,
``min_com_dz <= dz <= max_com_dz``, and between consecutive knots the peak vertical acceleration
10 sqrt(3)/3 |dz_{k+1} - dz_k| / (t_{k+1} - t_k)^2 <= ``max_com_accel``; the same bound holds
for every segment of the support height the CoM follows (the error names the step whose
foothold causes it), and for the sum of the two profiles' peaks.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from cp_walking.core.errors import PlanError
from cp_walking.core.plan.com_height import (
    ComHeightKnot,
    ComHeightProfile,
    PlannedHeight,
    segment_peak_accel,
)

SIDES = ("left", "right")
_POSE_FIELDS = ("x", "y", "yaw")
_STEP_FIELDS = ("side", "x", "y", "yaw", "duration")
#: optional fields of a foothold (initial foot or step), 0 when omitted: the flat floor
_POSE_3D_FIELDS = ("z", "roll", "pitch")
_STEP_NUMBERS = ("x", "y", "yaw", "z", "roll", "pitch")
#: [m, rad] rounding allowance of the 3D limits: footholds computed as i * rise or from a
#: slope's tan land within 1e-15 of the limit they were made for
LIMIT_TOLERANCE = 1e-9
_PLAN_FIELDS = ("initial", "t_init", "t_final", "steps")
_KNOT_FIELDS = ("t", "dz")
_OPTIONAL_PLAN_FIELDS = ("double_support", "com_height")



@dataclass(frozen=True)
class _Knot:
    """Error location: knot ``index`` of ``com_height``."""

    index: int


Where = int | str | None | _Knot  # step index, plan-level name, or height knot


def _err(where: Where, field_name: str, msg: str) -> PlanError:
    """Build a PlanError with the message format "step 3 field 'duration': ..." (or
    "com_height knot 2 field 't': ...")."""
    if isinstance(where, int):
        return PlanError(f"step {where} field '{field_name}': {msg}", where, field_name)
    if isinstance(where, _Knot):
        return PlanError(f"com_height knot {where.index} field '{field_name}': {msg}", None,
                         field_name, where.index)
    prefix = f"{where} " if where else ""
    return PlanError(f"{prefix}field '{field_name}': {msg}", None, field_name)


@dataclass(frozen=True)
class FootPose:
    """Foothold: sole centre (x, y, z) [m] and orientation yaw, pitch, roll [rad] in the world
    frame (sole rotation R = Rz(yaw) Ry(pitch) Rx(roll)); z, roll and pitch default to 0, the
    flat floor."""

    x: float
    y: float
    yaw: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0

    @property
    def inclination(self) -> float:
        """Angle between the sole normal and the vertical [rad]: acos(cos(roll) cos(pitch))."""
        return sole_inclination(self.roll, self.pitch)

    @property
    def normal(self) -> tuple[float, float, float] | None:
        """The sole's unit normal Rz(yaw) Ry(pitch) Rx(roll) e_z in the world, None if it is
        level (roll = pitch = 0)."""
        if self.roll == 0.0 and self.pitch == 0.0:
            return None
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        return cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr

    def height_at(self, x: float, y: float) -> float:
        """Height [m] of the foothold's plane at (x, y) [m]: z for a level foothold, else z
        plus the plane's rise from the sole centre to (x, y) (a foot that landed off the
        centre of an inclined foothold stands that much higher or lower)."""
        n = self.normal
        if n is None:
            return self.z
        return self.z - (n[0] * (x - self.x) + n[1] * (y - self.y)) / n[2]


@dataclass(frozen=True)
class Footstep:
    """Swing foot ``side`` moves to the foothold (x, y, z) [m], yaw, roll, pitch [rad] during
    ``duration`` [s] (z, roll, pitch default to 0: the flat floor; see :class:`FootPose`)."""

    side: str
    x: float
    y: float
    yaw: float
    duration: float
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0

    @property
    def pose(self) -> FootPose:
        """Target foothold of the swing foot."""
        return FootPose(self.x, self.y, self.yaw, self.z, self.roll, self.pitch)


@dataclass(frozen=True)
class FootstepPlan:
    """Initial feet, steps, initial double support ``t_init`` [s], final rest ``t_final`` [s].

    ``double_support`` [s]: length of the double-support transfer centred on every step
    switch (0 = the paper's pure single-support plan, an instantaneous ZMP jump).
    ``com_height``: knots of the vertical CoM offset profile (empty = nominal height
    throughout); see :meth:`com_height_profile`.
    """

    initial_left: FootPose
    initial_right: FootPose
    steps: tuple[Footstep, ...]
    t_init: float
    t_final: float
    double_support: float = 0.0
    com_height: tuple[ComHeightKnot, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "steps", tuple(self.steps))
        object.__setattr__(self, "com_height", tuple(self.com_height))

    def com_height_profile(self) -> ComHeightProfile:
        """The CoM offset dz(t) [m] of ``com_height`` (:mod:`cp_walking.core.plan.com_height`)
        above the support height: z0 + dz(t) is the CoM height above the footholds (the
        height of the LIP and of omega)."""
        return ComHeightProfile(self.com_height)

    def support_height_profile(self) -> ComHeightProfile:
        """The support height h(t) [m] the CoM follows by default (:func:`support_height_knots`;
        no knots, h = 0, on the flat floor)."""
        return ComHeightProfile(support_height_knots(self))

    def planned_height(self) -> PlannedHeight:
        """The planned CoM height in the world, z0 + h(t) + dz(t) (:class:`PlannedHeight`)."""
        return PlannedHeight(self.support_height_profile(), self.com_height_profile())

    @property
    def initial_height(self) -> float:
        """Mean z of the initial feet [m]: the ground the robot starts on (0 on the floor)."""
        return 0.5 * (self.initial_left.z + self.initial_right.z)

    @property
    def duration(self) -> float:
        """Total plan time t_init + sum of step durations + t_final [s]."""
        return self.t_init + sum(s.duration for s in self.steps) + self.t_final


@dataclass(frozen=True)
class ReachLimits:
    """Kinematic limits of one step, in the stance foot frame (see module docstring).

    max_dx: forward/backward reach [m]; min_lateral / max_lateral: lateral distance of the sole
    centres [m]; max_dyaw: yaw of the swing target relative to the stance foot [rad];
    sole_length / sole_width: sole rectangle for the overlap test [m].

    min_com_dz / max_com_dz [m]: range of the ``com_height`` offsets from the nominal CoM
    height 0.85 m (thigh and shank 0.40 m each), measured with :class:`leg_ik.ClosedFormIK`.
    Standing on the initial feet the knees are 43 deg bent at 0.85 m and straight (the IK's
    singularity) at 0.895 m. On a kinematic replay of a walk (CoM from the CP reference, swing
    feet of :mod:`swing` lifted 0.05 m) the landing leg, ~0.16 m ahead of the CoM at
    touch-down, is the most stretched: in the paper's 0.20 m steps its knee is at 31 deg at
    dz = 0, 14 deg at +0.02 m and straight from +0.027 m on. Downwards an ankle pitch joint
    reaches its limit from dz = -0.17 m (0.20 m steps) or -0.13 m (0.30 m steps of
    plan_long_30cm), knees at 90-100 deg. [-0.10, +0.02] m keeps the knees bent and 3 cm clear
    of the ankle limit in the longest configured steps. There is little room upwards: the
    0.30 m steps stretch a leg briefly even at dz = 0.
    max_com_accel [m/s^2]: bound on the peak |z_ddot| of every quintic between knots. The
    vertical ground force is m (g + z_ddot): 3 m/s^2 keeps it within 0.7-1.3 m g, i.e. far from
    0 (the feet stay loaded and the ZMP defined), and omega = sqrt((g + z_ddot) / z) of the
    extended law (13) within -17 % / +14 % of its static value.

    max_step_height [m]: largest |z| of a foothold relative to the stance foothold. Measured
    with :class:`leg_ik.ClosedFormIK` on the biped (resource/docs/terrain.md): in double support at
    touch-down of a 0.30 m step, CoM 5 cm below nominal above the mean support height, the
    landing foot is reachable up to +0.21 / -0.18 m with the CoM halfway between the feet and
    up to +0.19 / -0.14 m with it anywhere from 0.3 to 0.7 of the way (beyond, a knee is
    straight); at the nominal height only +-0.03 m. 0.15 m is the stairs the issue asks for,
    within the halfway range both ways.
    max_incline [rad]: largest angle between a foothold's sole normal and the vertical. An
    inclined sole turns the ankle joints by up to that angle; in flat 0.30 m steps the ankle
    joints keep >= 0.475 rad to their limits (same scan), and 0.30 rad leaves 0.17 rad of it.
    The reach in 3D: the distance |(dx, dz)| in the stance foot's sagittal plane (dz the
    foothold height difference) must stay within ``max_dx`` (flat: |dx|, as before).
    """

    max_dx: float = 0.45
    min_lateral: float = 0.12
    max_lateral: float = 0.40
    max_dyaw: float = 0.6
    sole_length: float = 0.20
    sole_width: float = 0.10
    min_com_dz: float = -0.10
    max_com_dz: float = 0.02
    max_com_accel: float = 3.0
    max_step_height: float = 0.15
    max_incline: float = 0.30


DEFAULT_LIMITS = ReachLimits()


def other_side(side: str) -> str:
    """The opposite side name."""
    return "right" if side == "left" else "left"


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi) [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def sole_inclination(roll: float, pitch: float) -> float:
    """Angle [rad] between the normal of a sole rotated by Ry(pitch) Rx(roll) and the
    vertical: acos(cos(roll) cos(pitch)) (yaw does not tilt it)."""
    return math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))


def relative_pose(stance: FootPose, target: FootPose) -> tuple[float, float, float]:
    """(dx, dy, dyaw) of ``target`` in the frame of ``stance`` [m, m, rad]."""
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    ex, ey = target.x - stance.x, target.y - stance.y
    return c * ex + s * ey, -s * ex + c * ey, wrap_angle(target.yaw - stance.yaw)


#: the support height changes over this fraction of the duration of the step whose stance
#: foothold it moves to (:func:`support_height_knots`)
SUPPORT_SPAN = 0.9
#: start of a rise / a descent of the support height, in durations of that step from its
#: switch: a rise starts at the switch (the CoM climbs over the single support on the upper
#: foothold, the trailing leg is not stretched at its lift-off), a descent 0.6 of a step
#: before it (the CoM is low when the front foot reaches down to the lower foothold)
RISE_START, FALL_START = 0.0, -0.6


def height_transition(t_switch: float, duration: float, rising: bool) -> tuple[float, float]:
    """(start, end) [s] of the support height's change at the step switch ``t_switch`` [s]
    into a step of ``duration`` [s] whose stance foothold is higher (``rising``) or lower
    than the previous one: it starts RISE_START or FALL_START durations after the switch and
    lasts SUPPORT_SPAN durations (so its peak acceleration is 10 sqrt(3) / 3 |dh| /
    (SUPPORT_SPAN duration)^2)."""
    t0 = t_switch + (RISE_START if rising else FALL_START) * duration
    return t0, t0 + SUPPORT_SPAN * duration


def support_height_knots(plan: FootstepPlan) -> tuple[ComHeightKnot, ...]:
    """Knots (t [s], h [m]) of the support height that the CoM follows by default: the mean
    initial foothold height at t = 0; at each step switch whose new stance foothold differs
    in height from the height so far, a quintic (:mod:`~cp_walking.core.plan.com_height`)
    to the stance foothold's z over :func:`height_transition` (up: from the switch over the
    single support on the upper foothold; down: mostly before the switch), started no earlier
    than the previous knot; after the last step, from the last switch to half way through
    ``t_final``, the mean of the final footholds. Empty (h = 0 throughout) when every
    foothold has z = 0."""
    feet = {"left": plan.initial_left, "right": plan.initial_right}
    if all(s.z == 0.0 for s in plan.steps) and feet["left"].z == 0.0 == feet["right"].z:
        return ()
    knots = [ComHeightKnot(0.0, 0.5 * (feet["left"].z + feet["right"].z))]

    def move(t0: float, t1: float, z: float) -> None:
        h = knots[-1].dz
        if z == h:
            return
        if t0 > knots[-1].t:
            knots.append(ComHeightKnot(t0, h))
        knots.append(ComHeightKnot(max(t1, knots[-1].t + 1e-3), z))

    t = plan.t_init
    for step in plan.steps:
        z = feet[other_side(step.side)].z
        move(*height_transition(t, step.duration, z > knots[-1].dz), z)
        feet[step.side] = step.pose
        t += step.duration
    if plan.steps:
        move(t, t + 0.5 * plan.t_final, 0.5 * (feet["left"].z + feet["right"].z))
    return tuple(knots)


def footholds_by_side(plan: FootstepPlan) -> dict[str, tuple[FootPose, ...]] | None:
    """Per side the plan's footholds, the initial foot first; None if every foothold is level
    at z = 0 (the flat floor: the stages then run their z = 0 code)."""
    out: dict[str, list[FootPose]] = {"left": [plan.initial_left], "right": [plan.initial_right]}
    for step in plan.steps:
        out[step.side].append(step.pose)
    if all(p.z == 0.0 and p.roll == 0.0 and p.pitch == 0.0
           for p in out["left"] + out["right"]):
        return None
    return {side: tuple(v) for side, v in out.items()}


def nearest_foothold(poses: Sequence[FootPose], x: float, y: float) -> FootPose:
    """The foothold of ``poses`` nearest to (x, y) [m] in the horizontal (the one a foot on
    the ground there stands on; a step adjustment moves footholds in x, y only)."""
    return min(poses, key=lambda p: (p.x - x) ** 2 + (p.y - y) ** 2)


def feet_before_steps(plan: FootstepPlan) -> list[dict[str, FootPose]]:
    """Feet poses {"left": .., "right": ..} before each step, plus the final feet (len n+1)."""
    feet = {"left": plan.initial_left, "right": plan.initial_right}
    out = [dict(feet)]
    for step in plan.steps:
        feet[step.side] = step.pose
        out.append(dict(feet))
    return out


# ---------------------------------------------------------------- validation


def _check_number(where: Where, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _err(where, name, f"must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise _err(where, name, f"must be finite, got {v!r}")
    return v


def _check_positive(where: Where, name: str, value: Any) -> float:
    v = _check_number(where, name, value)
    if v <= 0.0:
        raise _err(where, name, f"must be > 0, got {v!r}")
    return v


def _check_placement(where: int | str, side: str, stance: FootPose, target: FootPose,
                     lim: ReachLimits, names: tuple[str, str, str, str]) -> None:
    """Reach (3D), crossing, overlap, yaw and step-height rules for foot ``side`` at
    ``target`` next to ``stance``; ``names``: the fields x, y, yaw, z to name in errors."""
    fx, fy, fyaw, fz = names
    dx, dy, dyaw = relative_pose(stance, target)
    lateral = dy if side == "left" else -dy  # > 0 on the correct side
    if abs(dyaw) > lim.max_dyaw:
        raise _err(where, fyaw, f"yaw change {dyaw:.3f} rad relative to the stance foot "
                   f"exceeds {lim.max_dyaw} rad")
    if abs(dx) > lim.max_dx:
        raise _err(where, fx, f"beyond reach: |dx| = {abs(dx):.3f} m in the stance frame "
                   f"exceeds {lim.max_dx} m")
    dz = target.z - stance.z
    if dz != 0.0:
        if abs(dz) > lim.max_step_height + LIMIT_TOLERANCE:
            raise _err(where, fz, f"step height {dz:+.3f} m relative to the stance foothold "
                       f"exceeds the robot's limit of {lim.max_step_height} m")
        reach = math.hypot(dx, dz)
        if reach > lim.max_dx + LIMIT_TOLERANCE:
            raise _err(where, fz, f"beyond reach in 3D: |(dx, dz)| = {reach:.3f} m in the "
                       f"stance frame exceeds {lim.max_dx} m")
    if lateral <= 0.0:
        raise _err(where, fy, f"feet crossing: {side} foot is {lateral:.3f} m on the wrong "
                   "side of the stance foot")
    half_swing = 0.5 * (lim.sole_length * abs(math.sin(dyaw))
                        + lim.sole_width * abs(math.cos(dyaw)))
    clearance = lateral - 0.5 * lim.sole_width - half_swing
    if clearance < 0.0:
        raise _err(where, fy, f"soles overlap: lateral clearance {clearance:.3f} m < 0")
    if lateral < lim.min_lateral:
        raise _err(where, fy, f"lateral distance {lateral:.3f} m below {lim.min_lateral} m")
    if lateral > lim.max_lateral:
        raise _err(where, fy, f"beyond reach: lateral distance {lateral:.3f} m exceeds "
                   f"{lim.max_lateral} m")


def _check_incline(where: int | str, prefix: str, pose: FootPose, lim: ReachLimits) -> None:
    """The foothold's sole normal within ``max_incline`` of the vertical (field pitch, or roll
    if the roll alone is too steep)."""
    tilt = pose.inclination
    if tilt > lim.max_incline + LIMIT_TOLERANCE:
        name = "roll" if abs(pose.roll) > lim.max_incline else "pitch"
        raise _err(where, prefix + name, f"foothold inclined {tilt:.3f} rad (roll "
                   f"{pose.roll:.3f}, pitch {pose.pitch:.3f}) exceeds the robot's limit of "
                   f"{lim.max_incline} rad")


def _check_com_height(knots: tuple[ComHeightKnot, ...], lim: ReachLimits) -> None:
    """Height profile rules of the module docstring, knot by knot."""
    prev: tuple[float, float] | None = None
    for i, knot in enumerate(knots):
        where = _Knot(i)
        t = _check_number(where, "t", knot.t)
        dz = _check_number(where, "dz", knot.dz)
        if t < 0.0:
            raise _err(where, "t", f"must be >= 0, got {t!r}")
        if prev is not None and t <= prev[0]:
            raise _err(where, "t", f"knot times must increase strictly, got {t!r} after "
                       f"{prev[0]!r}")
        if not lim.min_com_dz <= dz <= lim.max_com_dz:
            raise _err(where, "dz", f"beyond reach: {dz!r} m outside [{lim.min_com_dz}, "
                       f"{lim.max_com_dz}] m")
        if prev is not None:
            acc = segment_peak_accel(prev[1], dz, t - prev[0])
            if acc > lim.max_com_accel:
                raise _err(where, "dz", f"peak vertical acceleration {acc:.3f} m/s^2 from knot "
                           f"{i - 1} exceeds {lim.max_com_accel} m/s^2 (lengthen the "
                           "interval or reduce the height change)")
        prev = (t, dz)


def validate_plan(plan: FootstepPlan, limits: ReachLimits = DEFAULT_LIMITS) -> FootstepPlan:
    """Check every rule of the module docstring; return ``plan`` or raise :class:`PlanError`."""
    for side, pose in (("left", plan.initial_left), ("right", plan.initial_right)):
        for name in _POSE_FIELDS + _POSE_3D_FIELDS:
            _check_number("initial", f"{side}.{name}", getattr(pose, name))
        _check_incline("initial", f"{side}.", pose, limits)
    _check_positive("plan", "t_init", plan.t_init)
    _check_positive("plan", "t_final", plan.t_final)
    _check_placement("initial", "left", plan.initial_right, plan.initial_left, limits,
                     ("left.x", "left.y", "left.yaw", "left.z"))
    feet = {"left": plan.initial_left, "right": plan.initial_right}
    prev_side: str | None = None
    for i, step in enumerate(plan.steps):
        if step.side not in SIDES:
            raise _err(i, "side", f"must be 'left' or 'right', got {step.side!r}")
        if step.side == prev_side:
            raise _err(i, "side", f"sides must alternate, got {step.side!r} twice in a row")
        for name in _STEP_NUMBERS:
            _check_number(i, name, getattr(step, name))
        _check_positive(i, "duration", step.duration)
        _check_incline(i, "", step.pose, limits)
        _check_placement(i, step.side, feet[other_side(step.side)], step.pose, limits,
                         ("x", "y", "yaw", "z"))
        feet[step.side] = step.pose
        prev_side = step.side
    ds = _check_number("plan", "double_support", plan.double_support)
    shortest = min([s.duration for s in plan.steps] + [2.0 * plan.t_init, 2.0 * plan.t_final])
    if ds < 0.0 or ds >= shortest:
        raise _err("plan", "double_support", f"must be in [0, {shortest:g}) s (below every "
                   f"step duration and twice t_init and t_final), got {ds!r}")
    _check_com_height(plan.com_height, limits)
    _check_support_height(plan, limits)
    return plan


def _check_support_height(plan: FootstepPlan, lim: ReachLimits) -> None:
    """The CoM following the footholds stays within ``max_com_accel``, together with the
    ``com_height`` knots (the sum of both peaks; nothing to check on the flat floor)."""
    knots = support_height_knots(plan)
    support = ComHeightProfile(knots)
    switches = list(itertools.accumulate((s.duration for s in plan.steps), initial=plan.t_init))
    for k in range(len(knots) - 1):
        acc = support.segment_peak_accel(k)
        if acc > lim.max_com_accel:
            # segment k ends during step i (or after the last one): it leads to the stance
            # of step i, which step i - 1 placed
            i = bisect.bisect_right(switches, knots[k + 1].t) - 1
            step = min(max(i - 1, 0), len(plan.steps) - 1)
            raise _err(step, "z", f"the CoM following the footholds from t = "
                       f"{knots[k].t:g} s to {knots[k + 1].t:g} s (height {knots[k].dz:+.3f} "
                       f"-> {knots[k + 1].dz:+.3f} m) needs a peak vertical acceleration of "
                       f"{acc:.3f} m/s^2, above {lim.max_com_accel} m/s^2 (lengthen the steps "
                       "or lower the step height)")
    total = support.peak_accel() + ComHeightProfile(plan.com_height).peak_accel()
    if knots and total > lim.max_com_accel:
        raise _err("plan", "com_height", f"the knots' and the footholds' peak vertical "
                   f"accelerations add up to {total:.3f} m/s^2, above {lim.max_com_accel} "
                   "m/s^2")


# ---------------------------------------------------------------- dict / YAML


def _check_keys(where: Where, d: Any, required: tuple[str, ...], what: str,
                optional: tuple[str, ...] = ()) -> None:
    if not isinstance(d, Mapping):
        raise _err(where, what, f"must be a mapping, got {type(d).__name__}")
    allowed = required + optional
    for key in d:
        if key not in allowed:
            raise _err(where, str(key), f"unknown field (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in d:
            raise _err(where, key, "missing field")


def _pose_from_dict(side: str, d: Any) -> FootPose:
    _check_keys("initial", d, _POSE_FIELDS, side, _POSE_3D_FIELDS)
    return FootPose(*(_check_number("initial", f"{side}.{k}", d.get(k, 0.0))
                      for k in _POSE_FIELDS + _POSE_3D_FIELDS))


def _step_from_dict(i: int, d: Any) -> Footstep:
    _check_keys(i, d, _STEP_FIELDS, "step", _POSE_3D_FIELDS)
    side = d["side"]
    if side not in SIDES:
        raise _err(i, "side", f"must be 'left' or 'right', got {side!r}")
    x, y, yaw = (_check_number(i, k, d[k]) for k in ("x", "y", "yaw"))
    z, roll, pitch = (_check_number(i, k, d.get(k, 0.0)) for k in _POSE_3D_FIELDS)
    return Footstep(side, x, y, yaw, _check_number(i, "duration", d["duration"]), z, roll,
                    pitch)


def _knots_from_list(raw: Any) -> tuple[ComHeightKnot, ...]:
    """Parse the ``com_height`` list (None = empty); limits are checked by validate_plan."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise _err("plan", "com_height", f"must be a list, got {type(raw).__name__}")
    knots = []
    for i, k in enumerate(raw):
        _check_keys(_Knot(i), k, _KNOT_FIELDS, "knot")
        knots.append(ComHeightKnot(_check_number(_Knot(i), "t", k["t"]),
                                   _check_number(_Knot(i), "dz", k["dz"])))
    return tuple(knots)


def plan_from_dict(d: Any, limits: ReachLimits = DEFAULT_LIMITS) -> FootstepPlan:
    """Parse ``{"plan": {...}}`` (format of the module docstring) and validate it."""
    _check_keys(None, d, ("plan",), "plan")
    p = d["plan"]
    optional = {k: p[k] for k in _OPTIONAL_PLAN_FIELDS if isinstance(p, Mapping) and k in p}
    if isinstance(p, Mapping):
        p = {k: v for k, v in p.items() if k not in _OPTIONAL_PLAN_FIELDS}
    _check_keys("plan", p, _PLAN_FIELDS, "plan")
    _check_keys("initial", p["initial"], ("left", "right"), "initial")
    steps_raw = p["steps"] if p["steps"] is not None else []
    if not isinstance(steps_raw, list):
        raise _err("plan", "steps", f"must be a list, got {type(steps_raw).__name__}")
    plan = FootstepPlan(
        initial_left=_pose_from_dict("left", p["initial"]["left"]),
        initial_right=_pose_from_dict("right", p["initial"]["right"]),
        steps=tuple(_step_from_dict(i, s) for i, s in enumerate(steps_raw)),
        t_init=_check_number("plan", "t_init", p["t_init"]),
        t_final=_check_number("plan", "t_final", p["t_final"]),
        double_support=_check_number("plan", "double_support",
                                     optional.get("double_support", 0.0)),
        com_height=_knots_from_list(optional.get("com_height")),
    )
    return validate_plan(plan, limits)


def _pose_3d(p: FootPose | Footstep) -> dict[str, float]:
    """{z, roll, pitch} of a foothold, or {} on the flat floor (all three 0)."""
    vals = {k: float(getattr(p, k)) for k in _POSE_3D_FIELDS}
    return vals if any(vals.values()) else {}


def _pose_to_dict(p: FootPose) -> dict[str, float]:
    return {"x": float(p.x), "y": float(p.y), "yaw": float(p.yaw), **_pose_3d(p)}


def plan_to_dict(plan: FootstepPlan) -> dict[str, Any]:
    """Inverse of :func:`plan_from_dict` (plain Python floats/strings, YAML/JSON ready);
    ``com_height`` only if the plan has knots, a foothold's z, roll, pitch only if one of them
    is not 0 (a flat plan's dict is the same as before 3D footholds)."""
    d = {"plan": {
        "initial": {"left": _pose_to_dict(plan.initial_left),
                    "right": _pose_to_dict(plan.initial_right)},
        "t_init": float(plan.t_init),
        "t_final": float(plan.t_final),
        "double_support": float(plan.double_support),
        "steps": [{"side": s.side, "x": float(s.x), "y": float(s.y), "yaw": float(s.yaw),
                   "duration": float(s.duration), **_pose_3d(s)} for s in plan.steps],
    }}
    if plan.com_height:
        d["plan"]["com_height"] = [{"t": float(k.t), "dz": float(k.dz)}
                                   for k in plan.com_height]
    return d


def plan_from_yaml(text: str, limits: ReachLimits = DEFAULT_LIMITS) -> FootstepPlan:
    """Parse and validate a plan given as YAML text; malformed YAML raises PlanError too."""
    try:
        d = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise PlanError(f"not valid YAML: {exc}") from None
    return plan_from_dict(d, limits)


def load_plan(path: str | Path, limits: ReachLimits = DEFAULT_LIMITS) -> FootstepPlan:
    """Read and validate a plan YAML file (OSError if it cannot be read)."""
    return plan_from_yaml(Path(path).read_text(encoding="utf-8"), limits)


def dump_plan(plan: FootstepPlan) -> str:
    """The plan as YAML text (format of the module docstring)."""
    return yaml.safe_dump(plan_to_dict(plan), sort_keys=False, default_flow_style=None)


def save_plan(plan: FootstepPlan, path: str | Path) -> None:
    """Write the plan as YAML."""
    Path(path).write_text(dump_plan(plan), encoding="utf-8")


# ---------------------------------------------------------------- generators


def turning_plan(n_steps: int, step_length: float, yaw_per_step: float, *,
                 t_step: float = 0.8, step_width: float = 0.2, first_side: str = "right",
                 t_init: float = 0.8, t_final: float = 1.5,
                 limits: ReachLimits = DEFAULT_LIMITS) -> FootstepPlan:
    """Walk along a circular-arc path: n steps, each advancing ``step_length`` [m] along the
    path and turning the heading by ``yaw_per_step`` [rad] (> 0 turns left).

    Footprint k (k = 1..n) sits at path point c_k offset by +-step_width/2 [m] along the path
    normal, with yaw theta_k = k * yaw_per_step; c_k = c_{k-1} + step_length (cos, sin)(theta_k).
    The initial feet stand at +-step_width/2 about the origin, yaw 0. Validated.
    """
    if first_side not in SIDES:
        raise _err(0, "side", f"must be 'left' or 'right', got {first_side!r}")
    half = 0.5 * step_width
    cx = cy = 0.0
    side = first_side
    steps = []
    for k in range(1, int(n_steps) + 1):
        th = k * yaw_per_step
        cx += step_length * math.cos(th)
        cy += step_length * math.sin(th)
        sgn = 1.0 if side == "left" else -1.0
        steps.append(Footstep(side, cx - sgn * half * math.sin(th), cy + sgn * half * math.cos(th),
                              th, t_step))
        side = other_side(side)
    plan = FootstepPlan(FootPose(0.0, half, 0.0), FootPose(0.0, -half, 0.0), tuple(steps),
                        t_init, t_final)
    return validate_plan(plan, limits)


def straight_plan(n_steps: int, step_length: float, t_step: float, *, step_width: float = 0.2,
                  first_side: str = "right", t_init: float = 0.8, t_final: float = 1.5,
                  closing_step: bool = False,
                  limits: ReachLimits = DEFAULT_LIMITS) -> FootstepPlan:
    """Straight walk along +x: footprint k (k = 1..n) at x = k * step_length [m], sides
    alternating from ``first_side``; with ``closing_step`` one more step places the trailing
    foot beside the leading one. Initial feet at x = 0, y = +-step_width/2. Validated."""
    plan = turning_plan(n_steps, step_length, 0.0, t_step=t_step, step_width=step_width,
                        first_side=first_side, t_init=t_init, t_final=t_final, limits=limits)
    if closing_step and plan.steps:
        last = plan.steps[-1]
        side = other_side(last.side)
        y = step_width / 2 if side == "left" else -step_width / 2
        plan = FootstepPlan(plan.initial_left, plan.initial_right,
                            plan.steps + (Footstep(side, last.x, y, 0.0, t_step),),
                            t_init, t_final)
    return validate_plan(plan, limits)
