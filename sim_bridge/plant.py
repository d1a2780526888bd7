"""A compliant plant: ankles and servos of the simulated robot softer than the controller's model.

Real position-controlled humanoids are not rigid. HRP-2 carries a rubber bush between each ankle
and its sole (Kaneko et al., "Humanoid robot HRP-2", ICRA 2004), and that flexibility tilts the
whole robot about its feet, unseen by the joint encoders: it is what the flexibility
estimator and stabilizer of Benallegue and Lamiraux ("Estimation and stabilization of humanoid
flexibility deformation using only inertial measurement units and contact information", Int. J.
Humanoid Robotics 12(3), 2015) and Mifsud, Benallegue and Lamiraux ("Stabilization of a
compliant humanoid robot using only inertial measurement units with a viscoelastic reaction mass
pendulum model", IROS 2016) model as one viscoelastic joint per foot contact. A joint servo
also tracks its reference with a finite bandwidth.

The parameters are this module's (pure: no MuJoCo); :mod:`sim_bridge.plant_model` builds both
into the *simulated* model only, at load time with ``mujoco.MjSpec`` (as
:mod:`sim_bridge.terrain` builds the terrain); the MJCF file is not changed, and the controller
(its pinocchio model is read from that file) never sees them:

* ``ankle_stiffness`` k [N m/rad] and ``ankle_damping`` c [N m s/rad]: two passive hinge joints
  (:data:`PITCH_SUFFIX`, :data:`ROLL_SUFFIX`: axes y then x of the sole frame, through its
  origin, the F/T sensor's site) in each sole body, in series between the ankle roll joint (the
  actuator's output) and the sole, with MuJoCo's joint ``stiffness`` k, ``damping`` c and spring
  rest angle 0. Their deflection is not measured: the encoders report the 12 actuated joints
  only, as a real robot's would, while the F/T sensor below the spring reads the wrench that
  passes through it. Standing still, each spring deflects by tau / k under the ankle torque tau
  of the weight's offset (``test/test_plant.py``). Each spring joint has the MJCF's joint
  armature, 0.2 kg m^2 (:data:`sim_bridge.plant_model.SPRING_ARMATURE`: without it the light
  sole's soft contact let the robot creep on its soles).
* ``servo_bandwidth`` f [Hz]: every position actuator's reference passes a first-order lag of
  time constant 1 / (2 pi f) (MuJoCo ``dyntype`` filterexact, ``actearly``: the force of a step
  uses the filtered reference of that step). 0 = the reference acts at once, as before.

All zero (the defaults) is the rigid plant: nothing is built and the model is loaded as before,
bit for bit (:func:`sim_bridge.physics.simulated_robot`).

The preset :data:`PLANT_PRESETS` ``"compliant"`` is HRP-2's ankle flexibility scaled to this
biped (:data:`HRP2_ANKLE_STIFFNESS`; see there), ``"compliant_stiffer"`` the older constants of
the same source (:data:`HRP2_OLD_ANKLE_STIFFNESS`), both with ideal servos: no published servo
bandwidth of a position-controlled humanoid was found to cite, so the lag is a parameter only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cp_walking.core.errors import ParameterError
from cp_walking.core.params import ParamsConfig, param, param_specs

#: suffixes of the two spring joints added to each sole body (``left_sole_compliance_pitch``)
PITCH_SUFFIX = "_compliance_pitch"
ROLL_SUFFIX = "_compliance_roll"

#: HRP-2's ankle flexibility per foot contact [N m/rad], [N m s/rad], for its mass [kg], as its
#: flexibility estimator's authors (Benallegue, Mifsud, Lamiraux; the papers of the module
#: docstring) code it: jrl-umi3218/state-observation, include/state-observation/tools/hrp2.hpp
#: (commit 663103a), ``hrp2::angKe = 400``, ``hrp2::angKv = 10``, ``hrp2::m = 56.8``. An older
#: version of the file (stack-of-tasks/state-observation, commit 06b7873) has 600 and 60 for
#: 56.87 kg, with 510 and 20 commented out: take the preset as HRP-2's order of magnitude (its
#: stiffness within about 1.5x), not as an identification of one robot
HRP2_ANKLE_STIFFNESS = 400.0
HRP2_ANKLE_DAMPING = 10.0
HRP2_MASS = 56.8
#: the older file's constants (stack-of-tasks/state-observation 06b7873): [N m/rad], [N m s/rad],
#: [kg]
HRP2_OLD_ANKLE_STIFFNESS = 600.0
HRP2_OLD_ANKLE_DAMPING = 60.0
HRP2_OLD_MASS = 56.87
#: [kg] this package's biped (cp_walking/description/robots/biped/biped.xml: the sum of its
#: bodies' masses)
BIPED_MASS = 50.0


def mass_scaled(value: float, mass: float, reference_mass: float = HRP2_MASS) -> float:
    """An ankle stiffness or damping of the reference robot scaled to a robot of ``mass`` [kg]:
    times mass / reference_mass. It keeps the spring's tilt per unit ZMP offset (tau = m g dx,
    deflection = tau / k) and, for equal CoM heights h, the ratio k / (m g h) of spring to
    gravity stiffness (this biped's h is 0.85 m; were HRP-2's 0.80 m, the ratio would be 6 %
    lower here)."""
    return value * mass / reference_mass


@dataclass(frozen=True)
class Plant(ParamsConfig):
    """How compliant the simulated robot is (see the module); all zero (the parameters'
    defaults) = rigid. :meth:`from_params`: from the validated ``sim_bridge`` parameters."""

    ankle_stiffness: float = param(
        "compliant plant: rotational stiffness of a passive spring in series between each "
        "ankle roll joint and its sole, in pitch and roll, unmeasured by the encoders "
        "(sim_bridge/plant.py; 0 = rigid, no spring) [N m/rad]", default=0.0, minimum=0.0,
        maximum=1.0e5)
    ankle_damping: float = param("compliant plant: damping of that ankle spring [N m s/rad] "
                                 "(needs ankle_stiffness > 0)", default=0.0, minimum=0.0,
                                 maximum=1.0e5)
    servo_bandwidth: float = param(
        "compliant plant: bandwidth of a first-order lag on every joint servo's position "
        "reference, time constant 1 / (2 pi f) (0 = none: the reference acts at once) [Hz]",
        default=0.0, minimum=0.0, maximum=1000.0)

    def __post_init__(self) -> None:
        for name in ("ankle_stiffness", "ankle_damping", "servo_bandwidth"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0.0:
                raise ParameterError(f"node 'sim_bridge': parameter '{name}' = {v!r} must be "
                                     "finite and >= 0")
        if self.ankle_damping > 0.0 and self.ankle_stiffness == 0.0:
            raise ParameterError(f"node 'sim_bridge': parameter 'ankle_damping' = "
                                 f"{self.ankle_damping} needs 'ankle_stiffness' > 0 (a damper "
                                 "alone in series would let the foot fold freely)")

    @property
    def is_rigid(self) -> bool:
        """No spring and no servo lag: the simulator loads the MJCF itself."""
        return self.ankle_stiffness == 0.0 and self.servo_bandwidth == 0.0

    @property
    def servo_time_constant(self) -> float:
        """Time constant 1 / (2 pi f) of the servo lag [s] (0 without one)."""
        f = self.servo_bandwidth
        return 0.0 if f == 0.0 else 1.0 / (2.0 * math.pi * f)


#: the sim bridge's parameters of the plant (:class:`Plant`'s fields)
PLANT_PARAMS = param_specs(Plant)


#: the plants a campaign or ``cp-walking simulate --plant`` selects by name: each a dict of
#: ``sim_bridge`` parameter values (a params override ``{"sim_bridge": PLANT_PRESETS[name]}``)
PLANT_PRESETS: dict[str, dict[str, float]] = {
    "rigid": {"ankle_stiffness": 0.0, "ankle_damping": 0.0, "servo_bandwidth": 0.0},
    # HRP-2's ankle flexibility scaled from 56.8 to 50.0 kg: 352.1 N m/rad, 8.80 N m s/rad
    "compliant": {
        "ankle_stiffness": round(mass_scaled(HRP2_ANKLE_STIFFNESS, BIPED_MASS), 1),
        "ankle_damping": round(mass_scaled(HRP2_ANKLE_DAMPING, BIPED_MASS), 2),
        "servo_bandwidth": 0.0,
    },
    # the older constants, scaled from 56.87 to 50.0 kg: 527.5 N m/rad, 52.75 N m s/rad (above
    # m g h, with 6x the damping: the extended law walks the paper plan there, the LIP law not)
    "compliant_stiffer": {
        "ankle_stiffness": round(mass_scaled(HRP2_OLD_ANKLE_STIFFNESS, BIPED_MASS,
                                             HRP2_OLD_MASS), 1),
        "ankle_damping": round(mass_scaled(HRP2_OLD_ANKLE_DAMPING, BIPED_MASS, HRP2_OLD_MASS),
                               2),
        "servo_bandwidth": 0.0,
    },
}


def spring_joint_names(sole_body: str) -> tuple[str, str]:
    """Names of the (pitch, roll) spring joints of the sole body ``sole_body``."""
    return sole_body + PITCH_SUFFIX, sole_body + ROLL_SUFFIX


def is_spring_joint(name: str) -> bool:
    """Whether ``name`` is one of the ankle spring joints
    (:func:`sim_bridge.plant_model.add_plant`)."""
    return name.endswith(PITCH_SUFFIX) or name.endswith(ROLL_SUFFIX)
