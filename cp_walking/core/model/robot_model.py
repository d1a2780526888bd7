"""Pinocchio model of the biped, built from the same MJCF file that MuJoCo simulates.

Pure: numpy + pinocchio only (no MuJoCo, no ROS). Units: m, kg, rad.

Configuration conventions:
- MuJoCo ``qpos`` = (base pos (3), base quat w x y z (4), 12 joints).
- pinocchio ``q`` = (base pos (3), base quat x y z w (4), 12 joints), same joint order.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cp_walking.core.constants import GRAVITY
from cp_walking.core.errors import RobotModelError
from cp_walking.core.plan.footsteps import ReachLimits
from cp_walking.core.validation import require_finite
from cp_walking.description import JOINT_NAMES, MODEL_PATH, SIDES
from cp_walking.description.robot import (
    FootNames,
    RobotDescription,
    RobotDescriptionError,
    load_robot,
)

N_JOINTS = len(JOINT_NAMES)


DEFAULT_MODEL_PATH: Path = MODEL_PATH


@dataclass(frozen=True)
class FootGeometry:
    """Sole geometry read from the MJCF (identical for both feet).

    length, width: sole box extent along foot x / y (m).
    sensor_height: F/T sensor origin above the sole bottom face (m).
    sole_mass: mass below the F/T sensor, which the sensor does not measure (kg).
    sole_com_in_sensor: CoM of that mass in the sensor frame (m), shape (3,).
    """

    length: float
    width: float
    sensor_height: float
    sole_mass: float
    sole_com_in_sensor: tuple[float, float, float]


def _vec(elem: ET.Element, attr: str, default: str) -> NDArray[np.float64]:
    return np.array([float(v) for v in elem.get(attr, default).split()])


def read_foot_geometry(path: str | Path = DEFAULT_MODEL_PATH, side: str = "left",
                       names: FootNames | None = None) -> FootGeometry:
    """Parse the sole body of the MJCF (``names``: the robot YAML's for this foot; default the
    package's biped): sole box, sensor site, sole inertial."""
    n = names or load_robot().feet[side]
    root = ET.parse(path).getroot()
    body = root.find(f".//body[@name='{n.sole_body}']")
    if body is None:
        raise RobotModelError(f"no body '{n.sole_body}' in {path}")
    geom = body.find(f"geom[@name='{n.sole_geom}']")
    site = body.find(f"site[@name='{n.ft_site}']")
    inertial = body.find("inertial")
    if geom is None or site is None or inertial is None:
        raise RobotModelError(f"'{n.sole_body}' needs the sole geom '{n.sole_geom}', the F/T "
                              f"site '{n.ft_site}' and an inertial")
    size = geom.get("size")
    if size is None:  # size from the geom's default class
        cls = geom.get("class", "main")
        dgeom = root.find(f".//default[@class='{cls}']/geom")
        if dgeom is None:
            raise RobotModelError("sole geom size not found")
        size = dgeom.get("size", "")
    half = np.array([float(v) for v in size.split()])
    site_pos = _vec(site, "pos", "0 0 0")
    bottom_z = _vec(geom, "pos", "0 0 0")[2] - half[2]
    com = _vec(inertial, "pos", "0 0 0") - site_pos
    return FootGeometry(
        length=float(2.0 * half[0]),
        width=float(2.0 * half[1]),
        sensor_height=float(site_pos[2] - bottom_z),
        sole_mass=float(inertial.get("mass", "0")),
        sole_com_in_sensor=(float(com[0]), float(com[1]), float(com[2])),
    )


def read_world_constants(path: str | Path = DEFAULT_MODEL_PATH) -> tuple[float, float]:
    """(g [m/s^2], nominal CoM height [m]) of the MJCF: the magnitude of ``<option gravity>``
    (MuJoCo's default :data:`~cp_walking.core.constants.GRAVITY` when absent) and
    ``<custom><numeric name="nominal_com_height">``."""
    root = ET.parse(path).getroot()
    option = root.find("option")
    gravity = option.get("gravity") if option is not None else None
    g = float(np.linalg.norm([float(v) for v in gravity.split()])) if gravity else GRAVITY
    numeric = root.find(".//custom/numeric[@name='nominal_com_height']")
    if numeric is None:
        raise RobotModelError(f"{path}: no <custom><numeric name='nominal_com_height'> (the "
                              "CoM height of the standing posture)")
    return g, float(numeric.get("data", "nan"))


def robot_description(robot: RobotDescription | str | Path | None) -> RobotDescription:
    """``robot`` as a description (a name or YAML path is loaded; None: the package's
    biped); RobotModelError naming the file and field of a bad YAML."""
    if isinstance(robot, RobotDescription):
        return robot
    try:
        return load_robot(robot)
    except RobotDescriptionError as exc:
        raise RobotModelError(str(exc)) from None


def mujoco_to_pin_q(qpos: NDArray[np.float64]) -> NDArray[np.float64]:
    """MuJoCo qpos (pos, quat wxyz, joints) -> pinocchio q (pos, quat xyzw, joints)."""
    q = require_finite("qpos", qpos).copy()
    q[3:7] = qpos[[4, 5, 6, 3]]
    return q


def pin_to_mujoco_q(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """pinocchio q (pos, quat xyzw, joints) -> MuJoCo qpos (pos, quat wxyz, joints)."""
    qpos = require_finite("q", q).copy()
    qpos[3:7] = q[[6, 3, 4, 5]]
    return qpos


def pin_q(
    base_pos: NDArray[np.float64], base_quat_wxyz: NDArray[np.float64], joints: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Assemble a pinocchio q from base position (m), base quaternion (w x y z), joints (rad)."""
    q = np.empty(7 + N_JOINTS)
    q[0:3] = require_finite("base_pos", base_pos)
    wxyz = require_finite("base_quat", base_quat_wxyz)
    q[3:6] = wxyz[1:4]
    q[6] = wxyz[0]
    q[3:7] /= np.linalg.norm(q[3:7])
    q[7:] = require_finite("joints", joints)
    return q


@dataclass(frozen=True)
class RobotModel:
    """pinocchio model + data of the robot, the ids of the frames the controller needs, and the
    physical constants every stage takes from here: mass, g and the nominal CoM height;
    ``description``: the robot's YAML (:mod:`cp_walking.description.robot`)."""

    model: pin.Model
    data: pin.Data
    mass: float
    joint_names: tuple[str, ...]
    sole_frame: dict[str, int]
    sensor_frame: dict[str, int]
    imu_frame: int
    foot: FootGeometry
    q_lower: NDArray[np.float64]
    q_upper: NDArray[np.float64]
    #: [m/s^2] gravity of the model's world: the one g of the controller
    gravity: float
    #: [m] CoM height of the standing posture and of walking without a height profile
    nominal_com_height: float
    description: RobotDescription
    #: the floating base's frame (the pelvis: the IK keeps it level)
    base_frame: int

    def reach_limits(self) -> ReachLimits:
        """The footstep :class:`~cp_walking.core.plan.footsteps.ReachLimits` of this robot: its
        YAML's ``reach`` (the fields it gives; the rest the defaults) and the model's sole."""
        try:
            return ReachLimits(**{**self.description.reach, "sole_length": self.foot.length,
                                  "sole_width": self.foot.width})
        except TypeError as exc:
            raise RobotModelError(f"{self.description.path} 'robot' 'reach': {exc} (fields: "
                                  f"{[f.name for f in fields(ReachLimits)]})") from None

    @staticmethod
    def load(robot: RobotDescription | str | Path | None = None, *,
             model_path: str | Path | None = None) -> RobotModel:
        """Build the free-flyer model of ``robot`` (a description, a robot name or YAML path;
        None: the package's biped) from its MJCF, or from the MJCF at ``model_path`` with
        the robot's names, and check the joint order."""
        desc = robot_description(robot)
        path = Path(model_path) if model_path is not None else desc.model_path
        model = pin.buildModelFromMJCF(str(path))
        names = tuple(model.names[2:])
        if model.nq != 7 + N_JOINTS or names != desc.joints:
            raise RobotModelError(f"unexpected joint layout in {path}: nq={model.nq}, {names}, "
                                  f"the robot YAML {desc.path} lists {list(desc.joints)}")
        idx = [model.joints[model.getJointId(n)].idx_q for n in desc.joints]
        if idx != list(range(7, 7 + N_JOINTS)):
            raise RobotModelError("pinocchio joint order differs from the MuJoCo qpos order")

        def fid(name: str) -> int:
            if not model.existFrame(name):
                raise RobotModelError(f"frame '{name}' missing in {path}")
            return model.getFrameId(name)

        g, com_height = read_world_constants(path)
        return RobotModel(
            model=model,
            data=model.createData(),
            mass=float(pin.computeTotalMass(model)),
            joint_names=names,
            sole_frame={s: fid(desc.feet[s].sole_site) for s in SIDES},
            sensor_frame={s: fid(desc.feet[s].ft_site) for s in SIDES},
            imu_frame=fid(desc.imu_site),
            foot=read_foot_geometry(path, "left", desc.feet["left"]),
            q_lower=np.array(model.lowerPositionLimit[7:]),
            q_upper=np.array(model.upperPositionLimit[7:]),
            gravity=g,
            nominal_com_height=com_height,
            description=desc,
            base_frame=fid(desc.base_body),
        )
