"""The safe posture after a detected fall: a crouch in joint space, bounded joint speed.

Once the fall detector (:mod:`cp_walking.core.control.fall_detection`) has fired the gait state
is FALLEN and the whole-body stage stops balancing: no ZMP control, no swing, no IK. It commands
the joints from their last command to a fixed crouch along a straight line in joint space,
timed by the minimum-jerk blend b(u) = 10 u^3 - 15 u^4 + 6 u^5 of the swing foot
(:mod:`cp_walking.core.control.swing`) over T = 1.875 max|q_crouch - q_0| / ``fall_joint_speed``
(1.875 = max b'(u)), then holds the crouch.

Why this posture, for a position-controlled biped whose controller says it is falling
(measured with ``python test/perf/falls.py posture``; resource/docs/design.md, "Falls"):

* **open loop in joint space**: after a fall the estimate is no longer trustworthy (leg
  odometry assumes the stance foot flat on the ground; a tipping foot is not), so nothing of it
  is used; joint-space interpolation has no IK that could fail or hit a singularity, and every
  command lies between two postures within the joint limits;
* **a robot still on its feet stays up**: the crouch is the standing posture of the initial
  stance with the CoM ``fall_crouch_dz`` lower (both soles flat side by side under the pelvis,
  the pelvis level, knees bent), so a swinging foot comes down beside the stance foot and the
  robot squats on both feet. After a false alarm forced at 8 instants of the paper walk
  (standing and single support) it stood 3 s later every time at 2 to 6 rad/s (and 0.1 or
  0.3 m deep at 4 rad/s); holding the last joint command instead left it frozen on one foot
  and it fell twice, and 8 rad/s toppled it 4 times;
* **about as good as holding in a real fall**: a tip-over after a 150 N push reaches the floor
  about 0.6 s after the detection; the CoM then comes down at 2.81-2.99 m/s holding the last
  command, 2.86-3.05 m/s crouching at 2 rad/s, 3.11-3.25 m/s at 4 rad/s (six falls): the
  crouch cannot lower the body faster than it tips, so its speed is the lowest tested that is
  also quick to stand safely (the paper stance reaches the crouch in about 1 s);
* **depth**: -0.2 m keeps every joint 0.2 rad or more inside its limits and the pelvis (0.59 m)
  well above the ground truth's ``fall_height`` (0.45 m), which the -0.3 m crouch (0.46 m)
  nearly touches;
* **smooth**: the stiff servos (kp 1e5 N m/rad) track a C2 command from the last one, so the
  reaction adds no step in position or velocity to what the fall already does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cp_walking.core.control.swing import min_jerk_blend
from cp_walking.core.model.dls_ik import standing_configuration
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.params import ParamsConfig, param, param_specs

#: max of the minimum-jerk blend's derivative b'(u) = 30 u^2 (1 - u)^2, at u = 1/2
PEAK_BLEND_RATE = 1.875


@dataclass(frozen=True)
class SafePostureConfig(ParamsConfig):
    """Settings of :class:`SafePosture` (see :data:`SAFE_POSTURE_PARAMS`)."""

    fall_crouch_dz: float = param("CoM height of the crouch commanded after a detected fall, "
                                  "relative to the nominal CoM height [m]", minimum=-0.3,
                                  maximum=0.0)
    fall_joint_speed: float = param("peak joint speed of the move into the crouch [rad/s]",
                                    minimum=0.1, maximum=20.0)


SAFE_POSTURE_PARAMS = param_specs(SafePostureConfig)


class SafePosture:
    """The crouch trajectory of the module docstring; :meth:`joints` per control tick.

    ``feet_y`` [m] is half the lateral distance of the soles in the crouch (the plan's initial
    stance). The trajectory starts at the first call, from the joints given then.
    """

    def __init__(self, robot: RobotModel, config: SafePostureConfig, feet_y: float) -> None:
        self.config = config
        #: CoM height of the crouch [m]
        self.com_height = robot.nominal_com_height + config.fall_crouch_dz
        #: the crouch's 12 joint angles [rad] (MuJoCo order)
        self.crouch = standing_configuration(robot, self.com_height, feet_y)
        self._t0: float | None = None
        self._from = self.crouch
        self._duration = 0.0

    @property
    def started(self) -> bool:
        """:meth:`joints` has been called (the fall reaction runs)."""
        return self._t0 is not None

    @property
    def duration(self) -> float:
        """[s] of the move into the crouch (0 before it started)."""
        return self._duration

    def joints(self, t: float, current: ArrayLike) -> NDArray[np.float64]:
        """The 12 joint commands [rad] at sim time ``t`` [s]; the first call starts the move
        from ``current`` (the last joint command), later calls ignore it."""
        if self._t0 is None:
            self._t0 = float(t)
            self._from = np.array(current, dtype=float)
            span = float(np.max(np.abs(self.crouch - self._from)))
            self._duration = PEAK_BLEND_RATE * span / self.config.fall_joint_speed
        u = 1.0 if self._duration <= 0.0 else min(max((t - self._t0) / self._duration, 0.0),
                                                   1.0)
        b, _ = min_jerk_blend(u)
        out: NDArray[np.float64] = (1.0 - b) * self._from + b * self.crouch  # exact at the ends
        return out
