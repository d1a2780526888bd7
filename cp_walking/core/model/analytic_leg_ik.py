"""Closed-form whole-body IK: analytic 6-DoF legs, pelvis placed so that the CoM is on target.

The biped's legs have the classic humanoid layout (hip yaw-roll-pitch axes intersecting at the
hip centre, a pitch knee, ankle pitch-roll axes intersecting at the ankle centre), so for a
level pelvis and flat soles the joint angles of each leg follow in closed form from the vector
hip -> ankle expressed in the sole frame (law of cosines for the knee, two angles for the ankle,
and hip yaw = sole yaw - pelvis yaw, hip roll = -ankle roll, hip pitch = -(knee + ankle pitch)
because the three pitch axes are parallel).

The only coupled unknown left is the pelvis position p (3,): the whole-body CoM (pinocchio,
every body of the model) must sit at the commanded CoM. It is found by quasi-Newton iterations
p += G (c_d - c(p)) with G the inverse of dc/dp at a nominal stance (finite differences at
construction), warm-started from the previous tick's CoM-pelvis offset, usually one or two
CoM evaluations per tick. Same interface and result as :class:`kinematics.WholeBodyIK`, which
stays the general (any model) damped-least-squares solver. Units: m, rad.

An inclined sole (a foothold on a slope: roll and pitch, sole rotation Rz(yaw) Ry(pitch)
Rx(roll)) is solved by :func:`inclined_leg_angles`, the same knee and ankle angles from the
vector hip -> ankle in the sole frame, and the hip's yaw, roll and pitch from the rotation
left between the level pelvis and the thigh (Kajita et al., Introduction to Humanoid
Robotics, 2014, sec. 2.5). A level sole keeps the :func:`leg_angles` code, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import sub

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cp_walking.core.errors import InputError, RobotModelError
from cp_walking.core.model.dls_ik import (
    LEVEL,
    LEVEL_SOLE,
    UNREACHABLE,
    IKResult,
    pose_residual,
    rot_z,
    sole_rotation,
)
from cp_walking.core.model.robot_model import N_JOINTS, SIDES, RobotModel
from cp_walking.core.validation import require_finite, require_positive

_LEG_AXES = ("RZ", "RX", "RY", "RY", "RY", "RX")
_EPS = 1e-12  # m: placement offsets below this count as zero


@dataclass(frozen=True)
class LegGeometry:
    """Dimensions of one leg [m], read from the model by :meth:`from_model`.

    hip: hip centre in the pelvis (root) frame; thigh: hip centre -> knee axis; shank: knee axis
    -> ankle centre; ankle_to_sole: ankle centre -> sole-bottom centre (along the sole's z)."""

    hip: tuple[float, float, float]
    thigh: float
    shank: float
    ankle_to_sole: float

    @staticmethod
    def from_model(robot: RobotModel, side: str) -> LegGeometry:
        """Read and check one leg's layout; ``ValueError`` names what does not fit the closed
        form (axis order, offsets, or the sole frame)."""
        m = robot.model
        leg = robot.description.leg(side)  # hip yaw .. ankle roll (the robot YAML's names)
        ids = [m.getJointId(n) for n in leg]
        offsets = []
        for name, axis, jid in zip(leg, _LEG_AXES, ids, strict=True):
            shortname = m.joints[jid].shortname()
            if shortname != f"JointModel{axis}":
                raise RobotModelError(f"closed-form IK: {name} is {shortname}, needs "
                                 f"JointModel{axis}")
            placement = m.jointPlacements[jid]
            if not np.allclose(placement.rotation, np.eye(3), atol=_EPS):
                raise RobotModelError(f"closed-form IK: {name} placement is rotated")
            offsets.append(placement.translation.copy())
        if m.parents[ids[0]] != 1:
            raise RobotModelError(f"closed-form IK: {leg[0]} must hang from the root joint")
        sole = m.frames[robot.sole_frame[side]]
        if sole.parentJoint != ids[-1] or not np.allclose(sole.placement.rotation, np.eye(3),
                                                          atol=_EPS):
            raise RobotModelError(f"closed-form IK: the {side} sole frame must sit unrotated on "
                             f"{leg[5]}")
        for name, off in ((leg[i], offsets[i]) for i in (1, 2, 5)):
            if np.linalg.norm(off) > _EPS:
                raise RobotModelError(f"closed-form IK: {name} is offset from the previous axis")
        for name, off in ((leg[3], offsets[3]), (leg[4], offsets[4]),
                          (f"{side} sole frame", sole.placement.translation)):
            if abs(off[0]) > _EPS or abs(off[1]) > _EPS or not off[2] < 0.0:
                raise RobotModelError(f"closed-form IK: {name} must lie straight below the "
                                 f"previous axis, got {off.tolist()}")
        return LegGeometry(hip=tuple(offsets[0].tolist()), thigh=float(-offsets[3][2]),
                           shank=float(-offsets[4][2]),
                           ankle_to_sole=float(-sole.placement.translation[2]))


def _knee_and_ankle(a: float, b: float, rx: float, ry: float, rz: float
                    ) -> tuple[float, float, float, bool]:
    """(knee, ankle pitch, ankle roll [rad], straight) of a leg of thigh ``a`` and shank ``b``
    [m] whose hip lies at (rx, ry, rz) [m] from the ankle centre in the sole frame; straight:
    the hip is beyond the stretched leg (the knee is then 0)."""
    cos_knee = (rx * rx + ry * ry + rz * rz - a * a - b * b) / (2.0 * a * b)
    knee = math.acos(min(max(cos_knee, -1.0), 1.0))
    ankle_pitch = (math.atan2(-a * math.sin(knee), a * math.cos(knee) + b)
                   - math.atan2(rx, math.hypot(ry, rz)))
    return knee, ankle_pitch, math.atan2(ry, rz), cos_knee > 1.0


def leg_angles(geo: LegGeometry, hip: tuple[float, float, float], pelvis_yaw: float,
               sole: tuple[float, float, float], sole_yaw: float) -> tuple[list[float], bool]:
    """Six joint angles [rad] (yaw, roll, pitch, knee, ankle pitch, ankle roll) that put a flat
    sole centre at ``sole`` (world, m) with heading ``sole_yaw``, the hip centre at ``hip``
    (world) and the pelvis level with heading ``pelvis_yaw``.

    Returns ``(angles, straight)``: ``straight`` is True when the hip is farther from the ankle
    than the stretched leg (the knee is then 0 and the sole misses its target). No joint limits
    here: see :class:`ClosedFormIK`."""
    a, b = geo.thigh, geo.shank
    c, s = math.cos(sole_yaw), math.sin(sole_yaw)
    dx, dy = hip[0] - sole[0], hip[1] - sole[1]
    rx, ry = c * dx + s * dy, c * dy - s * dx  # hip - ankle in the sole frame
    rz = hip[2] - sole[2] - geo.ankle_to_sole
    knee, ankle_pitch, ankle_roll, straight = _knee_and_ankle(a, b, rx, ry, rz)
    dyaw = sole_yaw - pelvis_yaw
    hip_yaw = math.atan2(math.sin(dyaw), math.cos(dyaw))
    return [hip_yaw, -ankle_roll, -(knee + ankle_pitch), knee, ankle_pitch, ankle_roll], straight


def inclined_leg_angles(geo: LegGeometry, hip: tuple[float, float, float], pelvis_yaw: float,
                        sole: tuple[float, float, float], sole_yaw: float, roll: float,
                        pitch: float) -> tuple[list[float], bool]:
    """:func:`leg_angles` for a sole turned by ``roll`` and ``pitch`` [rad] (rotation
    Rz(sole_yaw) Ry(pitch) Rx(roll)), its centre at ``sole`` (world, m), the hip centre at
    ``hip`` (world, m), the pelvis level with heading ``pelvis_yaw`` [rad].

    The ankle centre sits ``ankle_to_sole`` along the sole's normal; the knee and the two
    ankle angles follow from hip - ankle in the sole frame as for a level sole; the hip's
    yaw, roll and pitch are those of M = Rz(pelvis_yaw)^T R_sole Rx(-ankle roll)
    Ry(-(knee + ankle pitch)) = Rz(hip yaw) Rx(hip roll) Ry(hip pitch). Returns
    ``(angles, straight)`` as :func:`leg_angles`."""
    a, b = geo.thigh, geo.shank
    r = sole_rotation(sole_yaw, roll, pitch)
    d = geo.ankle_to_sole
    ax, ay, az = (sole[0] + r[0][2] * d, sole[1] + r[1][2] * d, sole[2] + r[2][2] * d)
    vx, vy, vz = hip[0] - ax, hip[1] - ay, hip[2] - az
    rx = r[0][0] * vx + r[1][0] * vy + r[2][0] * vz  # hip - ankle in the sole frame: R^T v
    ry = r[0][1] * vx + r[1][1] * vy + r[2][1] * vz
    rz = r[0][2] * vx + r[1][2] * vy + r[2][2] * vz
    knee, ankle_pitch, ankle_roll, straight = _knee_and_ankle(a, b, rx, ry, rz)
    # M = Rz(-pelvis_yaw) R Rx(-ankle_roll) Ry(-(knee + ankle_pitch))
    cz, sz = math.cos(pelvis_yaw), math.sin(pelvis_yaw)
    p = (tuple(cz * r[0][j] + sz * r[1][j] for j in range(3)),
         tuple(-sz * r[0][j] + cz * r[1][j] for j in range(3)), r[2])
    c6, s6 = math.cos(-ankle_roll), math.sin(-ankle_roll)
    q = tuple((row[0], row[1] * c6 + row[2] * s6, -row[1] * s6 + row[2] * c6) for row in p)
    th = -(knee + ankle_pitch)
    c5, s5 = math.cos(th), math.sin(th)
    m = tuple((row[0] * c5 - row[2] * s5, row[1], row[0] * s5 + row[2] * c5) for row in q)
    hip_roll = math.asin(min(max(m[2][1], -1.0), 1.0))
    hip_yaw = math.atan2(-m[0][1], m[1][1])
    hip_pitch = math.atan2(-m[2][0], m[2][2])
    return [hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll], straight


class ClosedFormIK:
    """Whole-body IK for flat soles and a level pelvis: closed-form legs + CoM quasi-Newton.

    ``tol_pos`` (m) bounds every CoM error component; the soles and the pelvis orientation are
    met exactly by construction (their residual is evaluated by forward kinematics only when a
    leg is stretched or clamped at a joint limit; otherwise it is zero to rounding, tested).
    ``max_iterations`` bounds the pelvis corrections per solve.
    """

    def __init__(self, robot: RobotModel, max_iterations: int = 10,
                 tol_pos: float = 1e-4) -> None:
        if max_iterations < 1:
            raise InputError(f"max_iterations must be >= 1, got {max_iterations}")
        self.robot = robot
        self.max_iterations = int(max_iterations)
        self.tol_pos = require_positive("tol_pos", tol_pos)
        self._data = robot.model.createData()
        #: left and right leg (SIDES order)
        self.legs = tuple(LegGeometry.from_model(robot, s) for s in SIDES)
        self._limits = tuple(zip(robot.q_lower.tolist(), robot.q_upper.tolist(), strict=True))
        self._lower, self._upper = robot.q_lower.tolist(), robot.q_upper.tolist()
        self._q = np.zeros(7 + N_JOINTS)
        self._warm_q: NDArray[np.float64] | None = None  # q of the previous solve ...
        self._warm_offset = (0.0, 0.0, 0.0)  # ... and its CoM - pelvis offset (world),
        self._prev_offset = (0.0, 0.0, 0.0)  # and the offset of the solve before
        self._gain = self._nominal_gain()

    def _nominal_gain(self) -> list[list[float]]:
        """G = (dc/dp)^-1 at a nominal stance (soles under the hips, knees bent)."""
        left, right = self.legs
        z = left.ankle_to_sole + 0.9 * (left.thigh + left.shank)
        feet = ((left.hip[0], left.hip[1], 0.0), (right.hip[0], right.hip[1], 0.0))
        h = 1e-4
        jac = np.empty((3, 3))
        for k in range(3):
            plus, minus = [0.0, 0.0, z], [0.0, 0.0, z]
            plus[k] += h
            minus[k] -= h
            jac[:, k] = (self._com_at(plus, 0.0, feet, (0.0, 0.0))[0]
                         - self._com_at(minus, 0.0, feet, (0.0, 0.0))[0]) / (2.0 * h)
        return np.linalg.inv(jac).tolist()

    def _com_at(self, pelvis: list[float], pelvis_yaw: float,
                soles: tuple[tuple[float, float, float], ...], yaws: tuple[float, float],
                tilts: tuple[tuple[float, float], ...] = LEVEL
                ) -> tuple[NDArray[np.float64], list[str]]:
        """Fill ``self._q`` for the pelvis at ``pelvis``; return the CoM and the names of the
        joints clamped at a limit ('<side> knee straight' for a stretched leg). ``tilts``:
        (roll, pitch) [rad] of each sole (left, right); a level one takes :func:`leg_angles`."""
        c, s = math.cos(pelvis_yaw), math.sin(pelvis_yaw)
        px, py, pz = pelvis
        clamped: list[str] = []
        joints: list[float] = []
        for geo, sole, yaw, tilt, side in zip(self.legs, soles, yaws, tilts, SIDES,
                                              strict=True):
            hx, hy, hz = geo.hip
            hip = (px + c * hx - s * hy, py + s * hx + c * hy, pz + hz)
            if tilt == LEVEL_SOLE:
                angles, straight = leg_angles(geo, hip, pelvis_yaw, sole, yaw)
            else:
                angles, straight = inclined_leg_angles(geo, hip, pelvis_yaw, sole, yaw, *tilt)
            if straight:
                clamped.append(f"{side} knee straight")
            joints += angles
        # all within limits (two C-level reductions; a NaN fails both tests), else clamp
        if not (min(map(sub, joints, self._lower)) >= 0.0
                and max(map(sub, joints, self._upper)) <= 0.0):
            for i, (lo, hi) in enumerate(self._limits):
                v = joints[i]
                if v < lo or v > hi:
                    joints[i] = min(max(v, lo), hi)
                    clamped.append(self.robot.joint_names[i])
        q = self._q
        q[:] = (*pelvis, 0.0, 0.0, math.sin(0.5 * pelvis_yaw), math.cos(0.5 * pelvis_yaw),
                *joints)
        return pin.centerOfMass(self.robot.model, self._data, q, False), clamped

    def _offset_of(self, q_warm: NDArray[np.float64]) -> tuple[float, float, float]:
        """Predicted CoM - pelvis offset (world) for a solve warm-started at ``q_warm``.

        For the q this solver returned last (the 1 kHz loop) it is the offset of the last two
        solves extrapolated linearly (the offset moves smoothly with the swing leg); for any
        other ``q_warm`` it is the offset of ``q_warm`` itself. Only a seed: the result does
        not depend on it, only the number of iterations."""
        if q_warm is self._warm_q:
            (x1, y1, z1), (x0, y0, z0) = self._warm_offset, self._prev_offset
            return 2.0 * x1 - x0, 2.0 * y1 - y0, 2.0 * z1 - z0
        q = require_finite("q_warm", q_warm)
        if q.shape != (7 + N_JOINTS,):
            raise InputError(f"q_warm must be ({7 + N_JOINTS},), got {q.shape}")
        com = pin.centerOfMass(self.robot.model, self._data, q, False)
        off = tuple((com - q[0:3]).tolist())
        self._warm_offset = off  # no history yet: extrapolates to a constant offset
        return off

    def solve(
        self,
        com: NDArray[np.float64],
        left_pos: NDArray[np.float64],
        left_yaw: float,
        right_pos: NDArray[np.float64],
        right_yaw: float,
        pelvis_yaw: float,
        q_warm: NDArray[np.float64],
        tilts: tuple[tuple[float, float], tuple[float, float]] = LEVEL,
    ) -> IKResult:
        """Joint angles with the CoM at ``com`` and both soles at the given poses.

        Arguments as :meth:`kinematics.WholeBodyIK.solve`; ``q_warm`` (19,) only seeds the
        CoM - pelvis offset; ``tilts``: (roll, pitch) [rad] of the left and the right sole
        (rotation Rz(yaw) Ry(pitch) Rx(roll); default both level)."""
        target = tuple(np.asarray(com, dtype=float).tolist())
        soles = (tuple(np.asarray(left_pos, dtype=float).tolist()),
                 tuple(np.asarray(right_pos, dtype=float).tolist()))
        yaws = (float(left_yaw), float(right_yaw))
        pelvis_yaw = float(pelvis_yaw)
        if tilts is not LEVEL:
            tilts = tuple((float(r), float(p)) for r, p in tilts)  # type: ignore[assignment]
            if len(tilts) != 2 or not math.isfinite(sum(sum(t) for t in tilts)):
                require_finite("tilts", np.asarray(tilts, dtype=float))
                raise InputError("tilts must be ((roll, pitch), (roll, pitch))")
        if len(target) != 3 or len(soles[0]) != 3 or len(soles[1]) != 3:
            raise InputError("com/left_pos/right_pos must be (3,)")
        if not math.isfinite(sum(target) + sum(soles[0]) + sum(soles[1]) + sum(yaws)
                             + pelvis_yaw):
            for name, v in (("com", target), ("left_pos", soles[0]), ("right_pos", soles[1]),
                            ("yaws", (*yaws, pelvis_yaw))):
                require_finite(name, v)
        off = self._offset_of(q_warm)
        pelvis = [target[0] - off[0], target[1] - off[1], target[2] - off[2]]
        g = self._gain
        tol = self.tol_pos
        it = 0
        while True:
            c, clamped = self._com_at(pelvis, pelvis_yaw, soles, yaws, tilts)
            ex, ey, ez = target[0] - c[0], target[1] - c[1], target[2] - c[2]
            converged = abs(ex) < tol and abs(ey) < tol and abs(ez) < tol  # NaN fails
            if converged or it == self.max_iterations:
                break
            for k in range(3):
                pelvis[k] += g[k][0] * ex + g[k][1] * ey + g[k][2] * ez
            it += 1
        q = self._q.copy()
        self._warm_q = q
        self._prev_offset = self._warm_offset
        self._warm_offset = (c[0] - pelvis[0], c[1] - pelvis[1], c[2] - pelvis[2])
        residual = np.zeros(18)
        residual[0:3] = ex, ey, ez
        reason = ""
        if clamped:
            residual[:] = pose_residual(self.robot, self._data, q, np.array(target),
                                        _targets(soles, yaws, pelvis_yaw, tilts))
            straight = [n.split()[0] for n in clamped if n.endswith("knee straight")]
            if straight:
                reason = (f"{UNREACHABLE}: leg fully extended (knee straight): "
                          f"{', '.join(straight)}")
            else:
                reason = f"{UNREACHABLE}: joint limit reached: {', '.join(clamped)}"
        elif not converged:
            reason = f"not converged in {self.max_iterations} iterations"
        ok = converged and not clamped
        return IKResult(joints=q[7:].copy(), q=q, converged=ok, iterations=it,
                        residual=residual, reachable=not clamped, reason=reason)


def _targets(soles: tuple[tuple[float, float, float], ...], yaws: tuple[float, float],
             pelvis_yaw: float, tilts: tuple[tuple[float, float], ...] = ((0.0, 0.0),) * 2
             ) -> tuple[pin.SE3, pin.SE3, pin.SE3]:
    """Left sole, right sole and pelvis target placements (pelvis translation unused)."""
    def sole(k: int) -> pin.SE3:
        if tilts[k] == LEVEL_SOLE:
            return pin.SE3(rot_z(yaws[k]), np.array(soles[k]))
        return pin.SE3(np.array(sole_rotation(yaws[k], *tilts[k])), np.array(soles[k]))

    return sole(0), sole(1), pin.SE3(rot_z(pelvis_yaw), np.zeros(3))

