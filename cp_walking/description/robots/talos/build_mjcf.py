"""Make TALOS's MJCF on the user's machine, from the URDF of the installed example-robot-data.

TALOS (PAL Robotics) is described by ``talos_reduced_box.urdf`` of the PyPI package
example-robot-data (a run dependency of cp_walking). That URDF's own header licenses it under
Creative Commons BY-NC-ND 3.0, so this repository ships neither the URDF nor anything made from
it: ``robot.yaml`` next to this file names it as its ``model_builder``, and
:func:`cp_walking.description.robot.load_robot` calls :func:`build_model` with the cache
directory (``~/.cache/cp_walking/robots/talos/``, ``$XDG_CACHE_HOME`` respected), which
returns ``<cache>/<key>/talos.xml``, written once (README.md here: licence, cache, choices and
their numbers). By hand::

    python -m cp_walking.description.robots.talos.build_mjcf           # build (or find) it
    python -m cp_walking.description.robots.talos.build_mjcf --check   # the check report

The conversion is a small URDF reader (revolute and fixed joints, inertials) and an ElementTree
writer, not MuJoCo's URDF importer: every frame and number of the output is chosen here (the
conventions: :func:`header`, which opens talos.xml); the names are TALOS's, except those of
the sole bodies, sites and sensors, which the URDF has not (:func:`foot_names`). Numbers are
written with 12 significant digits, so that the file does not depend on the last bits of the
platform's floating point: the same URDF and builder give the same file (the cache key is the
hash of both, :func:`cache_key`). MuJoCo finds the nominal posture (:func:`nominal_posture`);
pinocchio's own URDF model serves the checks (:func:`check_report`).

This module imports only external packages (numpy, MuJoCo, pinocchio and the standard library):
robot.py loads it by its file path.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.metadata
import math
import os
import site
import sys
import sysconfig
import tempfile
import textwrap
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

#: the PyPI distribution that provides the URDF
DISTRIBUTION = "example-robot-data"
#: the URDF below the installation prefix's ``share/`` (the wheel's ``cmeel.prefix/share/``,
#: a ROS or conda prefix's ``share/``)
URDF_IN_SHARE = "example-robot-data/robots/talos_data/robots/talos_reduced_box.urdf"
#: sha256 of the URDF this builder was written and checked against: example-robot-data 5.0.0
#: and 6.0.0 ship it (112 752 bytes); 4.1.0 differs in two gripper inertias (ixy)
URDF_SHA256 = "9dd77380ea419ccf66811a2ea8aa4b70349a43aec8133b35acee3ee841cbff46"
#: the file :func:`build_model` writes in its cache directory
MODEL_FILE = "talos.xml"

SIDES = ("left", "right")
#: what leg_{side}_1_joint .. leg_{side}_6_joint are (robot.yaml's joint order)
LEG_ROLES = ("hip yaw", "hip roll", "hip pitch", "knee", "ankle pitch", "ankle roll")
#: the floating base (the URDF's root link; its body frame moved to the hip midpoint: header)
BASE = "base_link"
#: the upper body that carries the model error's CoM offset (sim_bridge.model_variant): the
#: heaviest upper-body link, 17.6 kg
TORSO = "torso_2_link"
#: the IMU site (base_link's axes) and its sensors
IMU = {"site": "imu_site", "quat": "imu_quat", "gyro": "imu_gyro", "accelerometer": "imu_acc"}
#: encoder sensor names (position, velocity) of a joint
ENCODERS = ("{joint}_pos", "{joint}_vel")


def leg_joints(side: str | None = None) -> list[str]:
    """The leg joints (the URDF's names), hip yaw to ankle roll, the left leg first."""
    return [f"leg_{s}_{k}_joint" for s in (SIDES if side is None else (side,))
            for k in range(1, 7)]


def foot_names(side: str) -> dict[str, str]:
    """The names of one foot (robot.yaml's ``feet`` fields): the sole body (origin: the F/T
    sensor), its box, the F/T site and sensors, and the sole site, which is the URDF's (and the
    SRDF's end effector) ``{side}_sole_link`` frame."""
    return {"sole_body": f"leg_{side}_sole", "sole_geom": f"leg_{side}_sole_geom",
            "ft_site": f"leg_{side}_ft_site", "sole_site": f"{side}_sole_link",
            "force": f"leg_{side}_ft_force", "torque": f"leg_{side}_ft_torque"}


#: [rad] the locked joints: arms, head and grippers at the SRDF's "half_sitting" (arms a little
#: away from the body, elbows bent 0.53 rad), the torso upright (half_sitting: torso_2 0.0068)
LOCKED: dict[str, float] = {
    "torso_1_joint": 0.0, "torso_2_joint": 0.0, "head_1_joint": 0.0, "head_2_joint": 0.0,
    "arm_left_1_joint": 0.25847, "arm_left_2_joint": 0.173046, "arm_left_3_joint": -0.0002,
    "arm_left_4_joint": -0.525366, "arm_left_5_joint": 0.0, "arm_left_6_joint": 0.0,
    "arm_left_7_joint": 0.1,
    "arm_right_1_joint": -0.25847, "arm_right_2_joint": -0.173046, "arm_right_3_joint": 0.0002,
    "arm_right_4_joint": -0.525366, "arm_right_5_joint": 0.0, "arm_right_6_joint": 0.0,
    "arm_right_7_joint": 0.1,
    "gripper_left_joint": 0.0, "gripper_right_joint": 0.0,
}

#: [rad] knee flexion of the nominal posture (the biped's: 0.748 rad at its 0.85 m)
NOMINAL_KNEE = 0.75
#: [Nm/rad] position servo stiffness of every leg joint: the largest static torque standing on
#: one leg at the nominal height (94 Nm, knee) then costs 0.94 mrad (README.md: gains)
KP = 100000.0
#: [s] velocity lag kv / kp, as the biped's
VELOCITY_LAG = 0.01
#: [kg m^2] joint armature: the SRDF's rotor inertia 1e-5 kg m^2 times its gear ratio 100^2
ARMATURE = 0.1
#: [Nm s/rad] joint damping, as the biped's
DAMPING = 2.0
#: the servo torque limit relative to the URDF's effort limit
EFFORT_SCALE = 1.0

#: [m] half sizes of the sole box: the URDF's foot box (0.21 x 0.13 x 0.02 m), with its bottom
#: at the URDF's sole frame, 0.107 m below the ankle (the URDF's box reaches 3 mm lower)
SOLE_HALF = (0.105, 0.065, 0.01)
#: [m] F/T sensor origin above the sole bottom: at the ankle centre, the origin of
#: leg_*_6_link, where TALOS reports its ankle F/T wrench
SENSOR_HEIGHT = 0.107

#: collision shapes besides the soles, in the URDF link frames, from the axis-aligned bounding
#: boxes of the URDF's collision meshes (not shipped): boxes (centre, half sizes) ...
BOXES: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "base_link": ((-0.0435, 0.0, -0.0865), (0.1545, 0.222, 0.0985)),
    "torso_2_link": ((-0.061, 0.0, 0.168), (0.153, 0.227, 0.229)),
    "head_2_link": ((0.006, 0.0, 0.184), (0.111, 0.094, 0.101)),
}
#: ... and capsules (from, to, radius) of the left side; the right side mirrors y
CAPSULES: dict[str, tuple[tuple[float, float, float], tuple[float, float, float], float]] = {
    "leg_{side}_3_link": ((0.0, 0.0, -0.06), (0.0, 0.0, -0.32), 0.07),  # thigh
    "leg_{side}_4_link": ((0.0, 0.0, -0.03), (0.0, 0.0, -0.25), 0.06),  # shank
    "arm_{side}_3_link": ((0.0, 0.0, -0.05), (0.02, 0.0, -0.273), 0.06),  # upper arm
    "arm_{side}_4_link": ((0.0, 0.0, 0.0), (-0.02, 0.0, -0.26), 0.055),  # forearm
}


# --- the URDF ----------------------------------------------------------------------------------
@dataclass
class Link:
    """One URDF link: mass [kg], CoM [m] and inertia about the CoM [kg m^2], in the link frame."""

    name: str
    mass: float
    com: NDArray[np.float64]
    inertia: NDArray[np.float64]
    #: the joints of which this link is the parent, in document order
    children: list[Joint] = field(default_factory=list)


@dataclass
class Joint:
    """One URDF joint: the child frame (xyz [m], rotation) in the parent's, axis, limits."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: NDArray[np.float64]
    rot: NDArray[np.float64]
    axis: NDArray[np.float64]
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0


def _floats(text: str | None, default: str = "0 0 0") -> NDArray[np.float64]:
    return np.array([float(v) for v in (text or default).split()])


def _attr(el: ET.Element, path: str, attr: str) -> str | None:
    """Attribute ``attr`` of the first ``path`` below ``el`` (None if either is missing)."""
    sub = el.find(path)
    return None if sub is None else sub.get(attr)


def axis_angle(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """Rotation by ``angle`` [rad] about ``axis`` (Rodrigues)."""
    x, y, z = axis / np.linalg.norm(axis)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def rpy_matrix(rpy: NDArray[np.float64]) -> NDArray[np.float64]:
    """URDF roll-pitch-yaw [rad]: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    ex, ey, ez = np.eye(3)
    return axis_angle(ez, y) @ axis_angle(ey, p) @ axis_angle(ex, r)


def read_urdf(path: Path) -> tuple[dict[str, Link], dict[str, Joint], str]:
    """Links, joints (by name, document order) and the root link of the URDF."""
    root = ET.parse(path).getroot()
    links: dict[str, Link] = {}
    for el in root.findall("link"):
        name = el.get("name", "")
        mass, com, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
        inertial = el.find("inertial")
        if inertial is not None:
            mass = float(_attr(inertial, "mass", "value") or "0")
            i = inertial.find("inertia")
            ixx, iyy, izz, ixy, ixz, iyz = (
                0.0 if i is None else float(i.get(k, "0"))
                for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
            tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            rot = rpy_matrix(_floats(_attr(inertial, "origin", "rpy")))
            com = _floats(_attr(inertial, "origin", "xyz"))
            inertia = rot @ tensor @ rot.T
        links[name] = Link(name, mass, com, inertia)
    joints: dict[str, Joint] = {}
    for el in root.findall("joint"):
        j = Joint(name=el.get("name", ""), kind=el.get("type", ""),
                  parent=_attr(el, "parent", "link") or "", child=_attr(el, "child", "link") or "",
                  xyz=_floats(_attr(el, "origin", "xyz")),
                  rot=rpy_matrix(_floats(_attr(el, "origin", "rpy"))),
                  axis=_floats(_attr(el, "axis", "xyz"), "1 0 0"))
        limit = el.find("limit")
        if limit is not None:
            j.lower, j.upper = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
            j.effort = float(limit.get("effort", "0"))
        joints[j.name] = j
        links[j.parent].children.append(j)
    roots = sorted(set(links) - {j.child for j in joints.values()})
    if len(roots) != 1:
        raise ValueError(f"{path}: expected one root link, got {roots}")
    return links, joints, roots[0]


def subtree_mass(links: dict[str, Link], name: str) -> float:
    """Mass [kg] of a link and everything below it."""
    link = links[name]
    return link.mass + sum(subtree_mass(links, j.child) for j in link.children)


def base_shift(joints: dict[str, Joint]) -> NDArray[np.float64]:
    """The origin of our base_link body in the URDF's base_link frame [m]: the midpoint of the
    hip centres (the only moved body frame)."""
    return 0.5 * (joints["leg_left_1_joint"].xyz + joints["leg_right_1_joint"].xyz)


# --- numbers and rotations -------------------------------------------------------------------
def _num(x: float) -> str:
    """12 significant digits; magnitudes below 1e-13 (rounding residue) as 0."""
    s = f"{0.0 if abs(x) < 1e-13 else x:.12g}"
    return "0" if s == "-0" else s


def _vec(v: NDArray[np.float64] | tuple[float, ...] | list[float]) -> str:
    return " ".join(_num(float(x)) for x in v)


def matrix_quat(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    t = float(np.trace(r))
    q = np.empty(4)
    if t > 0.0:
        s = 2.0 * math.sqrt(1.0 + t)
        q[:] = (0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s,
                (r[1, 0] - r[0, 1]) / s)
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q /= np.linalg.norm(q)
    return -q if q[0] < 0.0 else q


def _is_identity(r: NDArray[np.float64]) -> bool:
    return bool(np.max(np.abs(r - np.eye(3))) < 1e-13)


def principal_axes(inertia: NDArray[np.float64]) -> tuple[NDArray[np.float64],
                                                           NDArray[np.float64] | None]:
    """(principal moments, quaternion of the principal axes; None if already diagonal).

    Each eigenvector is signed so that its largest component is positive, and the frame made
    right-handed: the same quaternion on every platform (the URDF has no repeated moments)."""
    if np.max(np.abs(inertia - np.diag(np.diag(inertia)))) == 0.0:
        return np.diag(inertia).copy(), None
    w, v = np.linalg.eigh(inertia)
    for k in range(3):
        if v[int(np.argmax(np.abs(v[:, k]))), k] < 0.0:
            v[:, k] *= -1.0
    if np.linalg.det(v) < 0.0:
        v[:, 2] *= -1.0
    return w, matrix_quat(v)


# --- the MJCF ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Nominal:
    """The nominal standing posture: the 12 leg angles [rad], the pelvis position [m] that puts
    both soles flat at z = 0 centred on x = 0, and the CoM height [m] there."""

    joints: tuple[float, ...]
    pelvis: tuple[float, float, float]
    com_height: float


def _inertial(link: Link, shift: NDArray[np.float64]) -> ET.Element:
    """``<inertial>`` of ``link`` in a body frame moved by ``shift`` from the link frame."""
    diag, quat = principal_axes(link.inertia)
    el = ET.Element("inertial", pos=_vec(link.com - shift))
    if quat is not None:
        el.set("quat", _vec(quat))
    el.set("mass", _num(link.mass))
    el.set("diaginertia", _vec(diag))
    return el


def _collision(body: ET.Element, link: str, shift: NDArray[np.float64]) -> None:
    """The collision geoms of ``link`` (:data:`BOXES`, :data:`CAPSULES`) into ``body``."""
    side = "right" if "_right_" in link else "left"
    mirror = np.array([1.0, -1.0 if side == "right" else 1.0, 1.0])
    name = f"{link}_geom"
    if link in BOXES:
        centre, half = BOXES[link]
        body.append(ET.Element("geom", name=name, type="box", size=_vec(half),
                               pos=_vec(np.array(centre) - shift)))
    generic = link.replace(f"_{side}_", "_{side}_")
    if generic in CAPSULES:
        a, b, r = CAPSULES[generic]
        ends = [*(np.array(a) * mirror - shift), *(np.array(b) * mirror - shift)]
        body.append(ET.Element("geom", name=name, type="capsule", fromto=_vec(ends),
                               size=_num(r)))


def _sole(side: str, link: Link, fix: Joint) -> ET.Element:
    """``leg_{side}_sole``, welded into leg_{side}_6_link: its origin is the F/T sensor site
    ``leg_{side}_ft_site``, :data:`SENSOR_HEIGHT` above the sole bottom; the URDF's
    {side}_sole_link inertial (0.01 kg) at the sole frame; the sole box; the site
    ``{side}_sole_link`` at the URDF's sole frame (the centre of the box's bottom face)."""
    if not _is_identity(fix.rot) or abs(fix.xyz[0]) + abs(fix.xyz[1]) > 0.0:
        raise ValueError(f"{fix.name}: the sole frame must lie straight below the ankle")
    n = foot_names(side)
    el = ET.Element("body", name=n["sole_body"],
                    pos=_vec((0.0, 0.0, float(fix.xyz[2]) + SENSOR_HEIGHT)))
    bottom = np.array([0.0, 0.0, -SENSOR_HEIGHT])
    el.append(_inertial(Link(link.name, link.mass, link.com + bottom, link.inertia),
                        np.zeros(3)))
    el.append(ET.Element("site", name=n["ft_site"], pos="0 0 0", size="0.01"))
    el.append(ET.Element("geom", {"name": n["sole_geom"], "class": "sole",
                                  "pos": _vec(bottom + np.array([0.0, 0.0, SOLE_HALF[2]]))}))
    el.append(ET.Element("site", name=n["sole_site"], pos=_vec(bottom), size="0.01"))
    return el


def _imu_in_base(joints: dict[str, Joint]) -> NDArray[np.float64]:
    """The URDF's imu_link origin in base_link [m], the torso at its locked posture."""
    chain = []
    link = "imu_link"
    while link != "base_link":
        j = next(j for j in joints.values() if j.child == link)
        chain.append(j)
        link = j.parent
    pos, rot = np.zeros(3), np.eye(3)
    for j in reversed(chain):
        pos = pos + rot @ j.xyz
        rot = rot @ j.rot @ axis_angle(j.axis, LOCKED.get(j.name, 0.0))
    return pos


class _Writer:
    """The body tree of the MJCF from the URDF's link tree."""

    def __init__(self, links: dict[str, Link], joints: dict[str, Joint], root: str,
                 nominal: Nominal) -> None:
        self.links, self.joints, self.root, self.nominal = links, joints, root, nominal
        self.legs = set(leg_joints())
        for name, j in joints.items():
            if j.kind not in ("revolute", "fixed"):
                raise ValueError(f"joint {name}: type {j.kind} not supported")
            if j.kind == "revolute" and name not in self.legs and name not in LOCKED:
                raise ValueError(f"joint {name}: neither a leg joint nor locked")
            if name in self.legs and not _is_identity(j.rot):
                raise ValueError(f"{name}: rotated joint frame")
        #: [m] the base body frame's offset from the URDF's base_link (the only moved frame)
        self.shift = base_shift(joints)

    def body(self, joint: Joint | None, link: Link, parent_shift: NDArray[np.float64]
             ) -> ET.Element:
        """The body of ``link``, entered through ``joint`` (None: the free-floating root)."""
        own = self.shift if link.name == self.root else np.zeros(3)
        el = ET.Element("body", name=link.name)
        if joint is None:
            el.set("pos", _vec(self.nominal.pelvis))
            el.append(ET.Element("freejoint", name="root"))
        else:
            rot = joint.rot
            if joint.name in LOCKED:
                rot = rot @ axis_angle(joint.axis, LOCKED[joint.name])
            el.set("pos", _vec(joint.xyz - parent_shift))
            if not _is_identity(rot):
                el.set("quat", _vec(matrix_quat(rot)))
        el.append(_inertial(link, own))
        if joint is not None and joint.name in self.legs:
            el.append(ET.Element("joint", name=joint.name, axis=_vec(joint.axis),
                                 range=_vec((joint.lower, joint.upper))))
        _collision(el, link.name, own)
        if link.name == self.root:
            el.append(ET.Element("site", name=IMU["site"],
                                 pos=_vec(_imu_in_base(self.joints) - own), size="0.01"))
        for child in link.children:
            if child.child.endswith("_sole_link"):
                continue  # becomes leg_{side}_sole, below
            if subtree_mass(self.links, child.child) == 0.0:
                continue  # massless frames (camera optical frames): nothing to simulate
            el.append(self.body(child, self.links[child.child], own))
        if link.name.startswith("leg_") and link.name.endswith("_6_link"):
            side = link.name.split("_")[1]
            el.append(_sole(side, self.links[f"{side}_sole_link"],
                            self.joints[f"leg_{side}_sole_fix_joint"]))
        return el


def build_mjcf(urdf_path: Path, nominal: Nominal | None = None) -> str:
    """The MJCF text of TALOS. ``nominal`` None: found by :func:`nominal_posture` on a draft."""
    links, joints, root = read_urdf(urdf_path)
    if root != BASE:
        raise ValueError(f"{urdf_path}: unexpected root link {root}")
    sha256 = hashlib.sha256(urdf_path.read_bytes()).hexdigest()
    if nominal is None:
        draft = build_mjcf(urdf_path, Nominal((0.0,) * 12, (0.0, 0.0, 1.0), 0.0))
        nominal = nominal_posture(draft)
    writer = _Writer(links, joints, root, nominal)

    mj = ET.Element("mujoco", model="talos")
    ET.SubElement(mj, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(mj, "option", timestep="0.001", integrator="implicitfast",
                  gravity="0 0 -9.81")
    custom = ET.SubElement(mj, "custom")
    ET.SubElement(custom, "numeric", name="nominal_com_height", data=_num(nominal.com_height))
    default = ET.SubElement(mj, "default")
    ET.SubElement(default, "joint", type="hinge", armature=_num(ARMATURE), damping=_num(DAMPING))
    ET.SubElement(default, "position", kp=_num(KP), kv=_num(KP * VELOCITY_LAG))
    ET.SubElement(default, "geom", contype="0", conaffinity="1", condim="3",
                  friction="1.0 0.005 0.0001", solref="0.002 2", solimp="0.9 0.99 0.001",
                  rgba="0.7 0.7 0.75 1")
    sole = ET.SubElement(default, "default", {"class": "sole"})
    ET.SubElement(sole, "geom", type="box", size=_vec(SOLE_HALF), rgba="0.2 0.2 0.2 1")
    world = ET.SubElement(mj, "worldbody")
    ET.SubElement(world, "light", pos="0 0 3", dir="0 0 -1", directional="true")
    ET.SubElement(world, "geom", name="floor", type="plane", size="0 0 0.05", contype="1",
                  conaffinity="1", rgba="0.8 0.85 0.8 1")
    world.append(writer.body(None, links[root], np.zeros(3)))

    order = leg_joints()
    actuator = ET.SubElement(mj, "actuator")
    for n in order:
        j = joints[n]
        e = EFFORT_SCALE * j.effort
        ET.SubElement(actuator, "position", name=n, joint=n, ctrlrange=_vec((j.lower, j.upper)),
                      forcerange=_vec((-e, e)))
    sensor = ET.SubElement(mj, "sensor")
    for n in order:
        ET.SubElement(sensor, "jointpos", name=ENCODERS[0].format(joint=n), joint=n)
    for n in order:
        ET.SubElement(sensor, "jointvel", name=ENCODERS[1].format(joint=n), joint=n)
    ET.SubElement(sensor, "framequat", name=IMU["quat"], objtype="site", objname=IMU["site"])
    ET.SubElement(sensor, "gyro", name=IMU["gyro"], site=IMU["site"])
    ET.SubElement(sensor, "accelerometer", name=IMU["accelerometer"], site=IMU["site"])
    for s in SIDES:
        f = foot_names(s)
        ET.SubElement(sensor, "force", name=f["force"], site=f["ft_site"])
        ET.SubElement(sensor, "torque", name=f["torque"], site=f["ft_site"])
    keyframe = ET.SubElement(mj, "keyframe")
    ET.SubElement(keyframe, "key", name="nominal",
                  qpos=_vec((*nominal.pelvis, 1.0, 0.0, 0.0, 0.0, *nominal.joints)),
                  ctrl=_vec(nominal.joints))
    ET.indent(mj, "  ")
    return header(links, joints, nominal, sha256) + ET.tostring(mj, encoding="unicode") + "\n"


def nominal_posture(xml: str) -> Nominal:
    """Both legs (0, 0, -(k + a), k, a, 0) with k = :data:`NOMINAL_KNEE`: the soles flat under
    the hips, the pelvis level; the ankle pitch a (secant method) puts the CoM above the sole
    centres. Angles and heights rounded to 1e-6 (rad, m)."""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, foot_names(s)["sole_site"])
             for s in SIDES]
    k = NOMINAL_KNEE

    def legs(a: float) -> list[float]:
        return [0.0, 0.0, -(k + a), k, a, 0.0] * 2

    def pose(a: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(CoM, pelvis) relative to the midpoint of the soles, pelvis level."""
        d.qpos[:] = 0.0
        d.qpos[3] = 1.0
        d.qpos[7:19] = legs(a)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        soles = 0.5 * (d.site_xpos[sites[0]] + d.site_xpos[sites[1]])
        return d.subtree_com[1] - soles, -soles

    a0, a1 = -0.3, -0.4
    f0, f1 = float(pose(a0)[0][0]), float(pose(a1)[0][0])
    for _ in range(50):
        if abs(f1) < 1e-13 or f1 == f0:
            break
        a0, a1, f0 = a1, a1 - f1 * (a1 - a0) / (f1 - f0), f1
        f1 = float(pose(a1)[0][0])
    a = round(a1, 6)
    com, pelvis = pose(a)
    x, y, z = (round(float(v), 6) + 0.0 for v in pelvis)
    return Nominal(tuple(round(v, 6) + 0.0 for v in legs(a)), (x, y, z),
                   round(float(com[2]), 6))


def header(links: dict[str, Link], joints: dict[str, Joint], nominal: Nominal,
           sha256: str) -> str:
    """The comment that opens talos.xml: source, conventions, choices, with their numbers."""
    left = joints["leg_left_1_joint"]
    knee, shank = joints["leg_left_4_joint"], joints["leg_left_5_joint"]
    sole = joints["leg_left_sole_fix_joint"]
    rows = [f"    {n:<16} {role:<11} [{_num(joints[n].lower)}, {_num(joints[n].upper)}] rad, "
            f"|tau| <= {_num(EFFORT_SCALE * joints[n].effort)} Nm"
            for n, role in zip(leg_joints("left"), LEG_ROLES, strict=True)]
    k = nominal.joints[3]
    f = foot_names("left")
    paragraphs = [
        "TALOS (PAL Robotics). GENERATED on this machine by "
        "cp_walking/description/robots/talos/build_mjcf.py from talos_reduced_box.urdf "
        f"(sha256 {sha256}) of the installed Python package example-robot-data. The URDF's "
        "header: Copyright (c) 2016, PAL Robotics, S.L., licensed under the Creative Commons "
        "Attribution-NonCommercial-NoDerivs 3.0 Unported License. This file is derived from "
        "it: do not redistribute it. Do not edit it either: change the builder (a new builder "
        "or URDF makes a new file in a new cache directory). "
        f"Total mass {_num(subtree_mass(links, BASE))} kg, the URDF's. Single source for "
        "MuJoCo and for pinocchio (pinocchio.buildModelFromMJCF), in the conventions of "
        "cp_walking's biped.xml, with TALOS's names:",
        "Frames: world z up, x forward, y left. Body base_link = the URDF's base_link, its frame "
        "moved (not rotated) to the midpoint between the hip joint centres: the URDF's "
        f"base_link origin is at ({_vec(-base_shift(joints))}) in this body's frame. Every "
        "body keeps its URDF link name; torso_2_link is the upper body.",
        "Joints: only the 12 leg joints move, the URDF's, its axes and signs (hip flexion "
        "negative, knee flexion positive, ankle pitch positive = toes down):",
        "\n".join(rows),
        "(leg_right_*: the same, the hip yaw range mirrored). The three hip axes intersect at "
        f"the hip centre (0, +-{_num(left.xyz[1])}, 0), the knee {_num(-knee.xyz[2])} m below, "
        f"the ankle {_num(-shank.xyz[2])} m below the knee; the two ankle axes intersect at "
        f"the ankle centre, the sole {_num(-sole.xyz[2])} m below it.",
        "Locked (welded bodies, inertias kept): the torso upright; arms, head and grippers at "
        "the SRDF's half_sitting (arms a little away from the body).",
        "Inertias: explicit inertial elements (the URDF's, on principal axes) so MuJoCo and "
        "pinocchio use identical values; massless frames dropped. Geoms only serve collision "
        "and display.",
        f"Feet: the light sole body {f['sole_body']} (the URDF's left_sole_link mass, 0.01 "
        f"kg) is welded into leg_left_6_link {_num(SENSOR_HEIGHT)} m above the sole bottom, at "
        "the ankle centre; its origin is the 6-axis F/T sensor (site "
        f"{f['ft_site']}, sensors {f['force']} and {f['torque']}: TALOS reports its ankle F/T "
        f"wrench in leg_*_6_link). It holds the sole box {f['sole_geom']} "
        f"({_num(2 * SOLE_HALF[0])} x {_num(2 * SOLE_HALF[1])} x {_num(2 * SOLE_HALF[2])} m, "
        f"the URDF's foot box, its bottom at the URDF's sole frame) and the site "
        f"{f['sole_site']}, the centre of the sole's bottom face: the URDF's (and the SRDF's "
        "end effector) frame of that name. The right foot: the same with right.",
        f"IMU: site {IMU['site']} in base_link, at the URDF's imu_link position, with "
        f"base_link's axes; sensors {IMU['quat']}, {IMU['gyro']}, {IMU['accelerometer']}. "
        f"Encoders: {ENCODERS[0]}, {ENCODERS[1]}.",
        f"Actuators: position servos kp={_num(KP)} Nm/rad, kv={_num(KP * VELOCITY_LAG)} Nm s/rad "
        f"(velocity lag kv/kp = {_num(VELOCITY_LAG * 1000)} ms), |tau| <= the URDF's effort "
        "limit, ctrlrange = joint range; joint armature "
        f"{_num(ARMATURE)} kg m^2 (the SRDF's rotor inertia x gear ratio^2), damping "
        f"{_num(DAMPING)} Nm s/rad.",
        "Nominal posture (keyframe nominal): soles flat under the hips, base_link level, knees "
        f"{_num(k)} rad ({math.degrees(k):.1f} deg), the CoM above the sole centres at "
        f"nominal_com_height = {_num(nominal.com_height)} m.",
        'Contact: solref="0.002 2", solimp="0.9 0.99 0.001", as in biped.xml. Collision: floor '
        "contype=1 conaffinity=1; "
        "robot geoms contype=0 conaffinity=1 (boxes and capsules bounding the URDF's collision "
        "meshes), so only the floor touches the robot.",
    ]
    lines: list[str] = []
    for p in paragraphs:
        lines += p.splitlines() if p.startswith("    ") else textwrap.wrap(p, 94)
    return "<!--\n" + "\n".join(f"  {line}" for line in lines) + "\n-->\n"


# --- the checks --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Check:
    """One line of the check report."""

    name: str
    ok: bool
    detail: str

    def __str__(self) -> str:
        return f"{'ok  ' if self.ok else 'FAIL'}  {self.name:<19} {self.detail}"


def urdf_origin(urdf_path: Path) -> NDArray[np.float64]:
    """The URDF's base_link origin in our base_link body frame [m]."""
    return -base_shift(read_urdf(urdf_path)[1])


def urdf_reference(urdf_path: Path) -> pin.Model:
    """pinocchio's own model of the URDF (free flyer on base_link) with the joints of
    :data:`LOCKED` locked at their values: the robot talos.xml must reproduce."""
    full = pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
    q = pin.neutral(full)
    lock = []
    for name, value in LOCKED.items():
        jid = full.getJointId(name)
        lock.append(jid)
        q[full.joints[jid].idx_q] = value
    return pin.buildReducedModel(full, lock, q)


def urdf_configuration(ref: pin.Model, q: NDArray[np.float64],
                       offset: NDArray[np.float64]) -> NDArray[np.float64]:
    """The configuration of :func:`urdf_reference` for the MJCF model's pinocchio ``q``:
    the URDF's base_link = our base_link * (I, ``offset``), the leg joints by name."""
    base = pin.XYZQUATToSE3(q[0:7]) * pin.SE3(np.eye(3), offset)
    out = pin.neutral(ref)
    out[0:7] = pin.SE3ToXYZQUAT(base)
    for k, name in enumerate(leg_joints()):
        out[ref.joints[ref.getJointId(name)].idx_q] = q[7 + k]
    return out


def random_configurations(model: pin.Model, n: int, seed: int = 0) -> list[NDArray[np.float64]]:
    """``n`` pinocchio configurations: random base pose, leg joints uniform in their ranges."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = np.empty(model.nq)
        q[0:3] = rng.uniform(-1.0, 1.0, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
        out.append(q)
    return out


def _sym(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """The symmetric matrix of pinocchio's upper-triangular crba result."""
    return np.triu(m) + np.triu(m, 1).T


def _id(m: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = int(mujoco.mj_name2id(m, kind, name))
    if i < 0:
        raise ValueError(f"'{name}' not in the model")
    return i


def leg_layout(model: pin.Model) -> dict[str, str] | None:
    """The left leg's dimensions if it has the classic layout of the closed-form IK
    (cp_walking.core.model.analytic_leg_ik.LegGeometry), None if it has not: RZ RX RY RY RY RX
    joints with unrotated placements hanging from the root, hip roll/pitch and ankle roll on
    the previous axis, knee, ankle and sole straight below, the sole frame on the ankle roll."""
    ids = [model.getJointId(n) for n in leg_joints("left")]
    placements = [model.jointPlacements[j] for j in ids]
    sole = model.frames[model.getFrameId(foot_names("left")["sole_site"])]
    below = [placements[3].translation, placements[4].translation, sole.placement.translation]
    ok = (all(model.joints[j].shortname() == f"JointModel{a}"
              for j, a in zip(ids, ("RZ", "RX", "RY", "RY", "RY", "RX"), strict=True))
          and all(np.allclose(p.rotation, np.eye(3), atol=1e-12) for p in placements)
          and model.parents[ids[0]] == 1 and sole.parentJoint == ids[-1]
          and np.allclose(sole.placement.rotation, np.eye(3), atol=1e-12)
          and all(np.linalg.norm(placements[i].translation) < 1e-12 for i in (1, 2, 5))
          and all(abs(t[0]) < 1e-12 and abs(t[1]) < 1e-12 and t[2] < 0.0 for t in below))
    if not ok:
        return None
    return {"hip": f"({_vec(placements[0].translation)})",
            "thigh": f"{-below[0][2]:.4g} m", "shank": f"{-below[1][2]:.4g} m",
            "ankle-sole": f"{-below[2][2]:.4g} m"}


def foot_geometry(m: mujoco.MjModel) -> tuple[float, float, float, float]:
    """(length, width, sensor height, sole mass) of the left sole body of the compiled model
    [m, kg]: MuJoCo's own reading, a check independent of the XML parser the package uses
    (cp_walking.core.model.robot_model.read_foot_geometry, which test_talos_model checks)."""
    n = foot_names("left")
    body = _id(m, mujoco.mjtObj.mjOBJ_BODY, n["sole_body"])
    g = _id(m, mujoco.mjtObj.mjOBJ_GEOM, n["sole_geom"])
    site = _id(m, mujoco.mjtObj.mjOBJ_SITE, n["ft_site"])
    if int(m.geom_bodyid[g]) != body or int(m.site_bodyid[site]) != body:
        raise ValueError(f"{n['sole_geom']} and {n['ft_site']} must be on {n['sole_body']}")
    half = m.geom_size[g]
    bottom = float(m.geom_pos[g][2] - half[2])
    return (round(2 * float(half[0]), 12), round(2 * float(half[1]), 12),
            round(float(m.site_pos[site][2]) - bottom, 12), float(m.body_mass[body]))


def stand(m: mujoco.MjModel, seconds: float) -> dict[str, float]:
    """Hold the keyframe "nominal" under the servos for ``seconds``: the largest base
    displacement [m], F/T sum plus the soles' weight / weight, joint error [rad] and knee
    torque [Nm] at the end, the largest |tau| / limit, 1.0 if a non-sole geom touched the floor."""
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, _id(m, mujoco.mjtObj.mjOBJ_KEY, "nominal"))
    mujoco.mj_forward(m, d)
    base0 = d.qpos[0:3].copy()
    soles = {_id(m, mujoco.mjtObj.mjOBJ_GEOM, foot_names(s)["sole_geom"]) for s in SIDES}
    drift = tau = other = 0.0
    for _ in range(int(round(seconds / m.opt.timestep))):
        mujoco.mj_step(m, d)
        drift = max(drift, float(np.linalg.norm(d.qpos[0:3] - base0)))
        tau = max(tau, float(np.max(np.abs(d.actuator_force) / m.actuator_forcerange[:, 1])))
        if any((a == 0 and b not in soles) or (b == 0 and a not in soles)
               for a, b in d.contact.geom.tolist()):
            other = 1.0
    g = float(np.linalg.norm(m.opt.gravity))
    fz = 0.0
    for s in SIDES:
        f = foot_names(s)
        adr = int(m.sensor_adr[_id(m, mujoco.mjtObj.mjOBJ_SENSOR, f["force"])])
        fz += -float(d.sensordata[adr + 2])  # the sensor gives the ankle's force on the sole
        fz += float(m.body_mass[_id(m, mujoco.mjtObj.mjOBJ_BODY, f["sole_body"])]) * g
    return {"drift": drift, "fz_ratio": fz / (float(m.body_subtreemass[1]) * g),
            "error": float(np.max(np.abs(d.qpos[7:] - d.ctrl))), "tau_ratio": tau,
            "knee_tau": float(np.max(np.abs(d.actuator_force[[3, 9]]))), "other_contact": other}


def check_report(path: Path, urdf_path: Path, seconds: float = 3.0) -> list[Check]:
    """The checks of the talos.xml at ``path``, made from the URDF at ``urdf_path``: the URDF
    is the one this builder was checked against, MuJoCo and pinocchio load the MJCF, agree with
    each other and with pinocchio's model of the URDF, its soles and legs, its nominal posture,
    standing ``seconds`` on it, and that the builder reproduces it."""
    source = _check_source(urdf_path)
    m = mujoco.MjModel.from_xml_path(str(path))
    model = pin.buildModelFromMJCF(str(path))
    qs = random_configurations(model, 20)
    return [source, _check_mujoco_loads(m), _check_pinocchio_loads(m, model, urdf_path),
            _check_pinocchio_mujoco(m, model, qs), _check_urdf(model, urdf_path, qs),
            _check_soles(m), _check_leg_layout(model), _check_nominal_posture(m, model),
            _check_stands(m, seconds), _check_deterministic(path, urdf_path)]


def _check_source(urdf_path: Path) -> Check:
    """The URDF is the one this builder was checked against (its sha256)."""
    sha256 = hashlib.sha256(urdf_path.read_bytes()).hexdigest()
    return Check("source", sha256 == URDF_SHA256,
                 f"{urdf_path}, sha256 {sha256[:16]}...: "
                 + ("the known URDF" if sha256 == URDF_SHA256
                    else f"NOT the known URDF ({URDF_SHA256[:16]}...)"))


def _check_mujoco_loads(m: mujoco.MjModel) -> Check:
    """MuJoCo's model: the 12 leg joints and their servos in robot.yaml's order, the floor."""
    names = leg_joints()
    mj_names = [m.joint(j).name for j in range(1, m.njnt)]
    return Check("MuJoCo loads", m.nq == 19 and m.nu == 12 and mj_names == names
                 and [m.actuator(i).name for i in range(m.nu)] == names
                 and m.geom(0).name == "floor",
                 f"nq {m.nq}, nu {m.nu}, {m.nbody - 1} bodies, {m.ngeom} geoms, "
                 f"{m.nsensor} sensors; the 12 leg joints (and their servos) in "
                 f"robot.yaml's order: {mj_names == names}")


def _check_pinocchio_loads(m: mujoco.MjModel, model: pin.Model, urdf_path: Path) -> Check:
    """Pinocchio's model of the MJCF: the leg joints, the mass of MuJoCo's and the URDF's."""
    urdf_mass = sum(link.mass for link in read_urdf(urdf_path)[0].values())
    mass = pin.computeTotalMass(model)
    mj_mass = float(m.body_subtreemass[1])
    return Check("pinocchio loads", model.nq == 19
                 and tuple(model.names[2:]) == tuple(leg_joints())
                 and abs(mass - mj_mass) < 1e-9 and abs(mass - urdf_mass) < 1e-9,
                 f"nq {model.nq}, mass {mass:.6f} kg = MuJoCo's {mj_mass:.6f} "
                 f"= the URDF's {urdf_mass:.6f}")


def _check_pinocchio_mujoco(m: mujoco.MjModel, model: pin.Model,
                            qs: list[NDArray[np.float64]]) -> Check:
    """Pinocchio and MuJoCo agree in the configurations ``qs``: CoM, sole / F/T / IMU sites,
    the leg joints' inertia matrix."""
    d = mujoco.MjData(m)
    data = model.createData()
    sites = [foot_names(s)[f] for s in SIDES for f in ("sole_site", "ft_site")] + [IMU["site"]]
    com_err = frame_err = inertia_err = 0.0
    for q in qs:
        d.qpos[0:3], d.qpos[3:7], d.qpos[7:] = q[0:3], q[[6, 3, 4, 5]], q[7:]
        mujoco.mj_forward(m, d)
        com = pin.centerOfMass(model, data, q)
        com_err = max(com_err, float(np.max(np.abs(com - d.subtree_com[1]))))
        pin.framesForwardKinematics(model, data, q)
        for f in sites:
            i = _id(m, mujoco.mjtObj.mjOBJ_SITE, f)
            placement = data.oMf[model.getFrameId(f)]
            frame_err = max(frame_err, float(np.max(np.abs(placement.translation
                                                           - d.site_xpos[i]))),
                            float(np.max(np.abs(placement.rotation
                                                - d.site_xmat[i].reshape(3, 3)))))
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        pin.crba(model, data, q)
        inertia_err = max(inertia_err, float(np.max(np.abs(full[6:, 6:]
                                                           - _sym(data.M)[6:, 6:]))))
    return Check("pinocchio = MuJoCo", max(com_err, frame_err, inertia_err) < 1e-9,
                 f"{len(qs)} random configurations: CoM {com_err:.0e} m, sole/F/T/IMU "
                 f"sites {frame_err:.0e}, leg joint inertia matrix {inertia_err:.0e}")


def _check_urdf(model: pin.Model, urdf_path: Path, qs: list[NDArray[np.float64]]) -> Check:
    """The MJCF (without armature) agrees with pinocchio's model of the URDF, the same joints
    locked, in the configurations ``qs``: CoM, soles, leg joint and centroidal inertia."""
    ref = urdf_reference(urdf_path)
    ref_data = ref.createData()
    offset = urdf_origin(urdf_path)
    bare = model.copy()
    bare.armature[:] = 0.0  # the URDF has none
    bare_data = bare.createData()
    legs = [ref.joints[ref.getJointId(n)].idx_v for n in leg_joints()]
    u_com = u_sole = u_inertia = u_centroidal = 0.0
    for q in qs:
        qu = urdf_configuration(ref, q, offset)
        u_com = max(u_com, float(np.max(np.abs(pin.centerOfMass(ref, ref_data, qu)
                                               - pin.centerOfMass(bare, bare_data, q)))))
        pin.framesForwardKinematics(ref, ref_data, qu)
        pin.framesForwardKinematics(bare, bare_data, q)
        for s in SIDES:
            a = ref_data.oMf[ref.getFrameId(f"{s}_sole_link")]
            b = bare_data.oMf[bare.getFrameId(foot_names(s)["sole_site"])]
            u_sole = max(u_sole, float(np.max(np.abs(a.translation - b.translation))),
                         float(np.max(np.abs(a.rotation - b.rotation))))
        pin.crba(ref, ref_data, qu)
        pin.crba(bare, bare_data, q)
        u_inertia = max(u_inertia, float(np.max(np.abs(
            _sym(ref_data.M)[np.ix_(legs, legs)] - _sym(bare_data.M)[6:, 6:]))))
        pin.ccrba(ref, ref_data, qu, np.zeros(ref.nv))
        pin.ccrba(bare, bare_data, q, np.zeros(bare.nv))
        u_centroidal = max(u_centroidal, float(np.max(np.abs(ref_data.Ig.inertia
                                                             - bare_data.Ig.inertia))))
    return Check("MJCF = URDF", max(u_com, u_sole, u_inertia, u_centroidal) < 1e-9,
                 f"pinocchio's URDF model, the same joints locked, same configurations: "
                 f"CoM {u_com:.0e} m, soles {u_sole:.0e}, leg joint inertia matrix "
                 f"{u_inertia:.0e}, centroidal inertia {u_centroidal:.0e}")


def _check_soles(m: mujoco.MjModel) -> Check:
    """The sole boxes, the F/T sensor's height above the sole bottom, the mass below it."""
    foot = foot_geometry(m)
    return Check("soles", foot == (2 * SOLE_HALF[0], 2 * SOLE_HALF[1], SENSOR_HEIGHT, 0.01),
                 f"{foot[0]:g} x {foot[1]:g} m box, F/T sensor {foot[2]:g} m above the "
                 f"sole bottom, {foot[3]:g} kg below it")


def _check_leg_layout(model: pin.Model) -> Check:
    """The legs' layout is the classic one (the closed-form IK applies)."""
    layout = leg_layout(model)
    return Check("leg layout", layout is not None,
                 "classic (closed-form IK applies): "
                 + ", ".join(f"{k} {v}" for k, v in layout.items()) if layout
                 else "not the classic layout: the damped least-squares IK serves")


def _check_nominal_posture(m: mujoco.MjModel, model: pin.Model) -> Check:
    """The nominal keyframe: the CoM at ``nominal_com_height`` (MuJoCo's and pinocchio's),
    above the soles' middle, the soles flat on the floor."""
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, _id(m, mujoco.mjtObj.mjOBJ_KEY, "nominal"))
    mujoco.mj_forward(m, d)
    h = float(m.numeric("nominal_com_height").data[0])
    com = d.subtree_com[1]
    left_sole = d.site_xpos[_id(m, mujoco.mjtObj.mjOBJ_SITE, foot_names("left")["sole_site"])]
    sole_z = max(abs(float(d.site_xpos[_id(m, mujoco.mjtObj.mjOBJ_SITE,
                                           foot_names(s)["sole_site"])][2])) for s in SIDES)
    q_pin = np.concatenate([d.qpos[0:3], d.qpos[[4, 5, 6, 3]], d.qpos[7:]])
    pin_h = float(pin.centerOfMass(model, model.createData(), q_pin)[2])
    return Check("nominal posture", abs(com[2] - h) < 2e-6 and abs(pin_h - h) < 2e-6
                 and abs(com[0]) < 1e-5 and sole_z < 1e-6,
                 f"knees {d.qpos[10]:.4f} rad, soles flat at y = +-{left_sole[1]:g}, "
                 f"base z {d.qpos[2]:.4f} m, CoM ({com[0]:.4f}, {com[1]:.4f}, "
                 f"{com[2]:.6f}) m: nominal_com_height {h:g} m")


def _check_stands(m: mujoco.MjModel, seconds: float) -> Check:
    """Standing ``seconds`` in the nominal posture: no drift, the weight on the soles alone."""
    st = stand(m, seconds)
    touch = "a non-sole geom touched" if st["other_contact"] else "only the soles touch"
    return Check(f"stands {seconds:g} s", st["drift"] < 1e-3 and abs(st["fz_ratio"] - 1) < 0.01
                 and not st["other_contact"],
                 f"base moves {st['drift'] * 1e3:.3f} mm, F/T + soles = "
                 f"{st['fz_ratio']:.5f} x weight, joint error {st['error'] * 1e3:.3f} mrad, "
                 f"knee {st['knee_tau']:.1f} Nm, max |tau|/limit {st['tau_ratio']:.2f}, "
                 f"{touch}")


def _check_deterministic(path: Path, urdf_path: Path) -> Check:
    """Re-running the builder reproduces the file."""
    same = build_mjcf(urdf_path) == path.read_text(encoding="utf-8")
    return Check("deterministic", same, f"re-running the builder reproduces {path.name}"
                 if same else f"the builder's output differs from {path}: delete it")


# --- the URDF of the installed package, the cache ----------------------------------------------
def _prefixes() -> list[Path]:
    """Installation prefixes that may hold ``share/example-robot-data``: the wheel's
    ``cmeel.prefix`` in every site-packages directory, then $AMENT_PREFIX_PATH,
    $CMAKE_PREFIX_PATH and $CONDA_PREFIX (a ROS or conda install), then sys.prefix."""
    sites = [*sys.path, sysconfig.get_path("purelib"), sysconfig.get_path("platlib"),
             *site.getsitepackages(), site.getusersitepackages()]
    out = [Path(p) / "cmeel.prefix" for p in sites if p]
    for var in ("AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "CONDA_PREFIX"):
        out += [Path(p) for p in os.environ.get(var, "").split(os.pathsep) if p]
    return [*out, Path(sys.prefix)]


def find_urdf() -> Path:
    """``talos_reduced_box.urdf`` of the installed example-robot-data: the file the
    distribution's RECORD lists (importlib.metadata), else ``<prefix>/share/`` +
    :data:`URDF_IN_SHARE` in the prefixes of :func:`_prefixes`; FileNotFoundError naming the
    package to install if there is none."""
    try:
        dist: importlib.metadata.Distribution | None = importlib.metadata.distribution(
            DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        dist = None
    if dist is not None:
        for f in dist.files or ():
            if f.as_posix().endswith("share/" + URDF_IN_SHARE):
                path = Path(str(dist.locate_file(f)))
                if path.is_file():
                    return path.resolve()
    searched = []
    for prefix in _prefixes():
        path = prefix / "share" / URDF_IN_SHARE
        if path.is_file():
            return path.resolve()
        searched.append(str(prefix))
    state = (f"{DISTRIBUTION} {dist.version} is installed but has no {URDF_IN_SHARE}"
             if dist is not None else f"the Python package {DISTRIBUTION} is not installed")
    raise FileNotFoundError(
        f"TALOS is built from talos_reduced_box.urdf of the Python package {DISTRIBUTION}: "
        f"{state} (searched its RECORD and share/{URDF_IN_SHARE} below "
        f"{', '.join(dict.fromkeys(searched))}); install it: "
        f"pip install '{DISTRIBUTION}>=5,<7'")


def cache_key(urdf: bytes, builder: bytes | None = None) -> str:
    """The cache directory of a model: the first 16 hex digits of the sha256 of the URDF and
    of the builder's version, which is its source (None: this file's): any change of either
    makes a new model in a new directory."""
    digest = hashlib.sha256(urdf)
    digest.update(b"\0")
    digest.update(Path(__file__).read_bytes() if builder is None else builder)
    return digest.hexdigest()[:16]


def build_model(cache_dir: Path) -> Path:
    """TALOS's MJCF in ``cache_dir``: ``<cache_dir>/<key>/talos.xml`` (:func:`cache_key`),
    made from :func:`find_urdf` unless it is there already; written atomically (a temporary
    file renamed), so concurrent builds and interrupted ones leave a whole file or none. A URDF
    other than the known one (:data:`URDF_SHA256`) is built with a warning."""
    urdf = find_urdf()
    data = urdf.read_bytes()
    sha256 = hashlib.sha256(data).hexdigest()
    if sha256 != URDF_SHA256:
        warnings.warn(f"{urdf}: sha256 {sha256}, not the URDF this builder was checked against "
                      f"({URDF_SHA256}, {DISTRIBUTION} 5.0.0 and 6.0.0); building TALOS from it "
                      "anyway: check it with python -m "
                      "cp_walking.description.robots.talos.build_mjcf --check", stacklevel=2)
    out = Path(cache_dir) / cache_key(data) / MODEL_FILE
    if out.is_file():
        return out
    text = build_mjcf(urdf)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{MODEL_FILE}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


def main(argv: list[str] | None = None) -> int:
    """Build (or find) talos.xml in the cache and print its path, or (--check) print the
    check report; exit status 1 if a check fails."""
    from cp_walking.description.robot import CACHE_DIR  # the cache of load_robot("talos")

    parser = argparse.ArgumentParser(
        description=f"Build TALOS's MJCF from the URDF of the installed {DISTRIBUTION}.")
    parser.add_argument("--cache", type=Path, default=CACHE_DIR / "talos",
                        help="cache directory (default: %(default)s)")
    parser.add_argument("--check", action="store_true", help="print the checks of the model")
    args = parser.parse_args(argv)
    path = build_model(args.cache)
    print(f"{path} (from {find_urdf()})")
    if args.check:
        report = check_report(path, find_urdf())
        print("\n".join(str(c) for c in report))
        return 0 if all(c.ok for c in report) else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
