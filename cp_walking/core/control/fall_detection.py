"""Fall detection from the sensors: the controller's own verdict, no ground truth.

:class:`FallDetector` looks at each estimated state (:class:`~cp_walking.core.state.
EstimatedState`: encoders, the pelvis IMU and the foot F/T sensors, nothing of the simulator)
and reports the first tick at which one of four criteria holds:

* ``capture_point``: the CP (2) is more than ``fall_cp_distance`` [m] outside the convex hull of
  both soles at their estimated poses (whether in contact or not, so the swing foot counts where
  it is). Beyond the hull the ZMP cannot follow and the CP runs away from it at
  xi_dot = omega (xi - p) (the derivative of (4)): at 0.3 m and omega = 3.4 1/s that is 1 m/s,
  as fast as the paper plan's swing foot moves at its peak, so no step of the plan catches it;
* ``tilt``: the pelvis tilt from the vertical, from the IMU's own attitude (the state's
  ``tilt``: before the estimator's correction from the stance foot, which assumes that foot
  flat and so hides a robot tipping over a sole edge), exceeds ``fall_tilt`` [rad];
* ``com_drop``: the estimated CoM is more than ``fall_com_drop`` [m] below the planned CoM
  height z0 + dz(t) (the whole-body stage commands that height: the legs no longer hold it),
  both measured above the ground plane, the anchor foothold's height (0 on the flat floor);
  dz(t) is the plan in force, which a recovery step may have lowered (step adjustment,
  ``step_adjustment_com_drop`` < ``fall_com_drop``: the caller's
  :meth:`~cp_walking.core.control.cp_controller.CpControllerStage.planned_com_height`);
* ``no_contact``: no foot has been in contact (F/T, with the estimator's hysteresis) for more
  than ``fall_no_contact_time`` [s]: the robot is in the air or lies on other bodies.

The defaults, measured with ``python test/perf/falls.py detection`` over 178 walks (the plan
suite with both laws, the paper plan pushed 0.1 s with 40-200 N in four directions in steps 1
and 2; resource/docs/design.md, "Falls"), and why:

* ``fall_cp_distance`` 0.3 m: the largest on a walk that did not fall was 0.239 m (the suite's
  30 cm stride, extended law, itself falling when its window ends), 0.213 m on a survived push;
  at 0.3 m the CP runs away at omega d = 1 m/s, as fast as the swing foot at its peak (0.4 m
  in 0.75 s, minimum jerk: 1.875 * 0.4 / 0.75 = 1 m/s);
* ``fall_tilt`` 0.52 rad (30 deg): walks reached 0.348 rad (that stride; 0.111 rad with the
  LIP law), survived pushes 0.177 rad, every other walk the IMU's 0.2 deg error; a body
  tipped 30 deg over a sole edge has its CoM 0.85 m sin 30 deg = 0.42 m beyond it, about the
  longest step (ReachLimits 0.45 m);
* ``fall_com_drop`` 0.1 m: 3x the largest drop of a walk (0.034 m, touch-downs of the 30 cm
  strides);
* ``fall_no_contact_time`` 0.1 s: 3x the longest contact loss of a walk (0.034 s, the same
  touch-downs); a body in free fall drops 5 cm in 0.1 s.

None fired on a walk that did not fall but one, which falls without the detector (the safe
posture caught it); all 79 falls were detected 0.32 s or more (median 0.50 s) before the
ground truth tripped. Pure: plain float math, one support-polygon hull only when both soles
are far from the CP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from cp_walking.core.control.support_polygon import support_region
from cp_walking.core.params import ParamsConfig, param, param_specs
from cp_walking.core.state import ContactState, EstimatedState


@dataclass(frozen=True)
class FallDetectorConfig(ParamsConfig):
    """Thresholds of :class:`FallDetector` (see :data:`FALL_DETECTION_PARAMS`)."""

    fall_cp_distance: float = param("fall when the capture point is farther than this outside "
                                    "the hull of both soles (estimated poses) [m]",
                                    minimum=0.01, maximum=5.0)
    fall_tilt: float = param("fall when the pelvis tilt from the vertical measured by the IMU "
                             "(before the stance-foot correction) exceeds this [rad]",
                             minimum=0.01, maximum=1.57)
    fall_com_drop: float = param("fall when the estimated CoM is this far below the planned "
                                 "CoM height [m]", minimum=0.01, maximum=1.0)
    fall_no_contact_time: float = param("fall when no foot has been in contact (F/T) for "
                                        "longer than this [s]", minimum=0.001, maximum=10.0)


FALL_DETECTION_PARAMS = param_specs(FallDetectorConfig)


class FallCriterion(StrEnum):
    """Which test of :class:`FallDetector` found the fall."""

    CAPTURE_POINT = "capture_point"
    TILT = "tilt"
    COM_DROP = "com_drop"
    NO_CONTACT = "no_contact"


#: (what the value is, its unit) per criterion, for the messages
_WHAT = {FallCriterion.CAPTURE_POINT: ("capture point outside both soles", "m"),
         FallCriterion.TILT: ("pelvis tilt (IMU)", "rad"),
         FallCriterion.COM_DROP: ("CoM below the planned height", "m"),
         FallCriterion.NO_CONTACT: ("no foot in contact for", "s")}


@dataclass(frozen=True)
class FallEvent:
    """A detected fall: sim time ``t`` [s], the first ``criterion`` that held (in the order of
    :class:`FallCriterion`), and every criterion's ``values`` and ``thresholds`` at that tick
    (units of :data:`FALL_DETECTION_PARAMS`)."""

    t: float
    criterion: FallCriterion
    values: dict[FallCriterion, float]
    thresholds: dict[FallCriterion, float]

    @property
    def value(self) -> float:
        """The firing criterion's value (its unit: :data:`FALL_DETECTION_PARAMS`)."""
        return self.values[self.criterion]

    @property
    def threshold(self) -> float:
        """The firing criterion's threshold."""
        return self.thresholds[self.criterion]

    def describe(self) -> str:
        """One line: ``CRITERION: what VALUE UNIT (limit THRESHOLD) at t = T s [the other
        criteria, the same way]``; the message of the log, the ``description`` of the
        ``/cp_walking/fall`` message (``cp_walking_msgs/Fall``, which carries the values
        themselves too) and the metrics' ``fall_detection``."""
        def part(c: FallCriterion) -> str:
            what, unit = _WHAT[c]
            deg = f" = {math.degrees(self.values[c]):.1f} deg" if unit == "rad" else ""
            return f"{what} {self.values[c]:.4f} {unit}{deg} (limit {self.thresholds[c]:g})"
        others = "; ".join(part(c) for c in FallCriterion if c is not self.criterion)
        return f"{self.criterion}: {part(self.criterion)} at t = {self.t:.3f} s [{others}]"


def _sole_distance(px: float, py: float, pose: list[float], half_l: float,
                   half_w: float) -> float:
    """Distance [m] from (px, py) to the flat sole rectangle at pose (x, y, z, yaw) (0 inside)."""
    x, y, _, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = px - x, py - y
    lx, ly = c * dx + s * dy, -s * dx + c * dy  # in the sole frame
    ox, oy = max(abs(lx) - half_l, 0.0), max(abs(ly) - half_w, 0.0)
    return math.hypot(ox, oy)


class FallDetector:
    """The four tests of the module docstring, one :meth:`update` per control tick.

    ``sole_length`` x ``sole_width`` [m] is the sole rectangle (the robot model's). The only
    memory is the time of the last tick with a foot in contact.
    """

    def __init__(self, config: FallDetectorConfig, sole_length: float,
                 sole_width: float) -> None:
        self.config = config
        self._half = (0.5 * sole_length, 0.5 * sole_width)
        self._t_contact: float | None = None  # [s] last tick with a foot in contact
        self.thresholds = {FallCriterion.CAPTURE_POINT: config.fall_cp_distance,
                           FallCriterion.TILT: config.fall_tilt,
                           FallCriterion.COM_DROP: config.fall_com_drop,
                           FallCriterion.NO_CONTACT: config.fall_no_contact_time}

    def cp_outside(self, state: EstimatedState) -> float:
        """Distance [m] of the CP outside the hull of both soles at their estimated poses
        (0 inside); the Euclidean projection of section IV onto that hull."""
        (lx, ly, _, lyaw), (rx, ry, _, ryaw) = state.left_foot.tolist(), \
            state.right_foot.tolist()
        region = support_region((lx, ly, lyaw), (rx, ry, ryaw), *self._half)
        return region.project(*state.cp.tolist()).distance

    def update(self, state: EstimatedState, z_planned: float) -> FallEvent | None:
        """The fall at ``state.t`` [s] if a criterion holds, else None; ``z_planned`` [m] is
        the planned CoM height above the footholds at that time (z0 + dz), compared with the
        estimated CoM's height above the anchor foot (its z: 0 on the flat floor)."""
        t = float(state.t)
        if state.contact is not ContactState.NONE or self._t_contact is None:
            self._t_contact = t
        c = self.config
        tilt = float(state.tilt)
        ground = float((state.left_foot if state.anchor_left else state.right_foot)[2])
        drop = z_planned - (float(state.com[2]) - ground)
        airborne = t - self._t_contact
        px, py = state.cp.tolist()
        hl, hw = self._half
        near = min(_sole_distance(px, py, state.left_foot.tolist(), hl, hw),
                   _sole_distance(px, py, state.right_foot.tolist(), hl, hw))
        # the hull is never farther than the nearer sole: within the threshold of a sole and
        # nothing else firing (every tick of a walk) needs no hull
        if near <= c.fall_cp_distance and tilt <= c.fall_tilt and drop <= c.fall_com_drop \
                and airborne <= c.fall_no_contact_time:
            return None
        values = {FallCriterion.CAPTURE_POINT: self.cp_outside(state),
                  FallCriterion.TILT: tilt, FallCriterion.COM_DROP: drop,
                  FallCriterion.NO_CONTACT: airborne}
        fired = [k for k in FallCriterion if values[k] > self.thresholds[k]]
        if not fired:
            return None
        return FallEvent(t, fired[0], values, dict(self.thresholds))
