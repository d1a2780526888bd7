"""How stiff the simulated sole-floor contact is, in physical units (N/m, N m/rad).

MuJoCo's contact is set by ``solref`` (time constant, damping ratio) and ``solimp``, which are
not stiffnesses. :func:`sole_contact_stiffness` measures what a robot's sole contact amounts
to: a free box of the sole's size carrying the robot's mass on the floor, with the sole geom's
contact parameters and the model's time step and integrator, settles; its penetration gives
the vertical stiffness, and the roll angle under a torque about the sole's long axis the roll
stiffness. Compare a rubber sole pad: E A / t vertically and E I / t in roll
(:func:`rubber_pad_stiffness`).

Why it matters (resource/docs/results.md, "the sole contact"): with a roll stiffness far
above the ankle servo's
(kp = 1e5 N m/rad), the servo's own deflection under the ankle torque tips the sole onto one
edge, and the measured centre of pressure rattles from edge to edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cp_walking.core.model.robot_model import robot_description
from cp_walking.description.robot import RobotDescription

#: [s] simulated time to settle the box before each reading
SETTLE_S = 4.0


@dataclass(frozen=True)
class ContactStiffness:
    """A sole contact's static behaviour under a load: ``penetration`` [m] under the weight,
    vertical stiffness ``k_z`` [N/m] (weight / penetration), roll stiffness ``k_roll``
    [N m/rad] (torque / roll angle, about the sole's long axis)."""

    penetration: float
    k_z: float
    k_roll: float


def _box_xml(model: mujoco.MjModel, geom: int, mass: float) -> str:
    half = model.geom_size[geom]
    solref = " ".join(repr(float(v)) for v in model.geom_solref[geom])
    solimp = " ".join(repr(float(v)) for v in model.geom_solimp[geom][:3])
    integrator = {int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST): "implicitfast",
                  int(mujoco.mjtIntegrator.mjINT_IMPLICIT): "implicit",
                  int(mujoco.mjtIntegrator.mjINT_RK4): "RK4"}.get(
        int(model.opt.integrator), "Euler")
    size = " ".join(repr(float(v)) for v in half)
    contact = f'solref="{solref}" solimp="{solimp}"'
    return (f'<mujoco><option timestep="{model.opt.timestep!r}" integrator="{integrator}"/>'
            f'<worldbody><geom type="plane" size="0 0 0.05" {contact}/>'
            f'<body pos="0 0 {float(half[2])!r}"><freejoint/>'
            f'<inertial pos="0 0 0" mass="{mass!r}" diaginertia="1 1 1"/>'
            f'<geom type="box" size="{size}" {contact}/></body></worldbody></mujoco>')


def _settle(xml: str, torque: float) -> tuple[float, float]:
    """(height of the box's centre [m], roll [rad]) after :data:`SETTLE_S` with ``torque``
    [N m] about x."""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    for _ in range(int(round(SETTLE_S / m.opt.timestep))):
        d.xfrc_applied[1, 3] = torque
        mujoco.mj_step(m, d)
    w, x = float(d.qpos[3]), float(d.qpos[4])
    return float(d.qpos[2]), 2.0 * math.atan2(x, w)


def sole_contact_stiffness(robot: RobotDescription | str | None = None,
                           torque: float = 10.0) -> ContactStiffness:
    """The contact of ``robot``'s left sole (None: the package's biped) loaded with the robot's
    whole mass, and with ``torque`` [N m] about its long axis for the roll stiffness."""
    desc = robot_description(robot)
    model = mujoco.MjModel.from_xml_path(str(desc.model_path))
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, desc.feet["left"].sole_geom)
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, desc.base_body)
    mass = float(model.body_subtreemass[base])
    xml = _box_xml(model, geom, mass)
    half_height = float(model.geom_size[geom][2])
    z, _ = _settle(xml, 0.0)
    _, roll = _settle(xml, torque)
    pen = half_height - z
    weight = mass * float(np.linalg.norm(model.opt.gravity))
    return ContactStiffness(pen, weight / pen if pen > 0 else math.inf,
                            torque / roll if roll > 0 else math.inf)


def rubber_pad_stiffness(length: float, width: float, thickness: float,
                         young: float) -> tuple[float, float]:
    """(k_z [N/m], k_roll [N m/rad]) of a rubber pad ``length`` x ``width`` x ``thickness``
    [m] of Young's modulus ``young`` [Pa] on a rigid floor, as a thin elastic layer:
    k_z = E L W / t and k_roll = E (L W^3 / 12) / t (roll about the long axis)."""
    return young * length * width / thickness, young * length * width ** 3 / 12.0 / thickness
