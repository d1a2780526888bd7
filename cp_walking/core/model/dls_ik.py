"""Whole-body inverse kinematics and forward kinematics of the biped (pinocchio).

The CP controller (paper Sec. on the overall control structure) commands a desired CoM
position; the IK maps it, together with both sole poses and the pelvis yaw, to the 12 joint
angles of the position-controlled robot every 1 ms tick.

Task (18 rows for 18 DoF, a square problem): CoM position (3), left sole pose (6), right
sole pose (6), pelvis orientation (3). Damped least squares Newton iterations, warm-started
from the previous tick's solution. Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import eigenpy
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cp_walking.core.errors import InputError, UnreachableError
from cp_walking.core.model.robot_model import N_JOINTS, SIDES, RobotModel, pin_q
from cp_walking.core.validation import require_finite, require_positive

_LOCAL = pin.ReferenceFrame.LOCAL
NV = 6 + N_JOINTS
_SQRT3 = math.sqrt(3.0)


@dataclass(slots=True)  # not frozen: a frozen __init__ costs ~1 us more, once per tick
class IKResult:
    """Outcome of one IK solve.

    joints: 12 joint angles (rad), MuJoCo order. q: full pinocchio configuration (19,).
    residual: task error (18,) after the last iteration: CoM (world, m), left sole, right sole
    (log6 of the local pose error: linear m, angular rad), pelvis orientation (rad).
    reachable=False means the targets cannot be met (``reason`` says why: a straight knee or
    a joint limit); the returned angles are then a bounded best effort within joint limits.
    converged=False with reachable=True means more iterations are needed (next tick).
    """

    joints: NDArray[np.float64]
    q: NDArray[np.float64]
    converged: bool
    iterations: int
    residual: NDArray[np.float64]
    reachable: bool
    reason: str

    @property
    def com_error(self) -> float:
        """CoM position error norm (m)."""
        return float(np.linalg.norm(self.residual[0:3]))

    @property
    def foot_pos_error(self) -> float:
        """Largest sole position error norm (m)."""
        r = self.residual
        return float(max(np.linalg.norm(r[3:6]), np.linalg.norm(r[9:12])))

    @property
    def foot_rot_error(self) -> float:
        """Largest sole orientation error norm (rad)."""
        r = self.residual
        return float(max(np.linalg.norm(r[6:9]), np.linalg.norm(r[12:15])))

    @property
    def pelvis_rot_error(self) -> float:
        """Pelvis orientation error norm (rad)."""
        return float(np.linalg.norm(self.residual[15:18]))


def rot_z(yaw: float) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) about world z by ``yaw`` (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))


def sole_rotation(yaw: float, roll: float, pitch: float) -> tuple[tuple[float, ...], ...]:
    """Rotation matrix Rz(yaw) Ry(pitch) Rx(roll) [rad] of a sole (rows, world <- sole): the
    foothold convention of :class:`~cp_walking.core.plan.footsteps.FootPose`."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


#: a level sole: (roll, pitch) [rad]
LEVEL_SOLE = (0.0, 0.0)
#: both soles level: (roll, pitch) [rad] of the left and the right sole (the IKs' default)
LEVEL: tuple[tuple[float, float], tuple[float, float]] = (LEVEL_SOLE, LEVEL_SOLE)


def _fill_task_errors(model: pin.Model, data: pin.Data, frames: tuple[int, int, int],
                      targets: tuple[pin.SE3, pin.SE3, pin.SE3], com: NDArray[np.float64],
                      com_des: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """Task errors (18,) into ``out``: CoM (world), left and right sole (log6 of the local pose
    error), pelvis orientation (log3); ``frames`` / ``targets``: left sole, right sole, pelvis.
    ``data`` must hold the forward kinematics of the configuration."""
    np.subtract(com_des, com, out=out[0:3])
    out[3:9] = pin.log6(pin.updateFramePlacement(model, data, frames[0]).actInv(targets[0])).np
    out[9:15] = pin.log6(pin.updateFramePlacement(model, data, frames[1]).actInv(targets[1])).np
    # the angular part of log6 is log3 of the relative rotation (translation ignored)
    out[15:18] = pin.log6(pin.updateFramePlacement(model, data, frames[2])
                          .actInv(targets[2])).angular


def pose_residual(robot: RobotModel, data: pin.Data, q: NDArray[np.float64],
                  com_des: NDArray[np.float64],
                  targets: tuple[pin.SE3, pin.SE3, pin.SE3]) -> NDArray[np.float64]:
    """The 18 task errors of :class:`IKResult` ``residual`` at ``q`` (runs the FK in
    ``data``); ``targets``: left sole, right sole, pelvis placements (pelvis translation
    unused)."""
    out = np.zeros(NV)
    com = pin.centerOfMass(robot.model, data, q, False)
    _fill_task_errors(robot.model, data, (robot.sole_frame["left"], robot.sole_frame["right"],
                                          robot.base_frame), targets, com,
                      com_des, out)
    return out


class WholeBodyIK:
    """Damped least squares whole-body IK with preallocated buffers (1 kHz hot path).

    Newton step: J dv = e with J = [J_com; J_left; J_right; J_pelvis_rot] (18 x 18; sole and
    pelvis Jacobians in the LOCAL frame to match the log6/log3 pose errors), solved as
    dv = J^T (J J^T + lambda I)^-1 e with lambda = damping + 0.1 |e|^2 (Levenberg-Marquardt).
    tol_pos (m) and tol_rot (rad) bound the error norm of every task; max_step bounds the
    norm of each step dv so that unreachable targets do not produce wild joint angles; joints
    are clamped to their MJCF limits after every step.
    """

    def __init__(
        self,
        robot: RobotModel,
        max_iterations: int = 10,
        tol_pos: float = 1e-4,
        tol_rot: float = 1e-4,
        max_step: float = 0.3,
        damping: float = 1e-8,
    ) -> None:
        if max_iterations < 1:
            raise InputError(f"max_iterations must be >= 1, got {max_iterations}")
        self.robot = robot
        self.max_iterations = int(max_iterations)
        self.max_step = require_positive("max_step", max_step)
        self.damping = require_positive("damping", damping)
        tp = require_positive("tol_pos", tol_pos) / _SQRT3  # per component -> bound on norm
        tr = require_positive("tol_rot", tol_rot) / _SQRT3
        m = robot.model
        self._data = m.createData()  # own workspace: FK helpers may share robot.data
        self._pelvis = robot.base_frame
        self._sole_l = robot.sole_frame["left"]
        self._sole_r = robot.sole_frame["right"]
        self._frames = (self._sole_l, self._sole_r, self._pelvis)
        self._J = np.zeros((NV, NV))
        self._JJt = np.zeros((NV, NV))
        self._JJt_diag = np.einsum("ii->i", self._JJt)  # writable view of the diagonal
        self._e = np.zeros(NV)
        self._tol = np.array([tp] * 3 + ([tp] * 3 + [tr] * 3) * 2 + [tr] * 3)
        self._llt = eigenpy.LLT(NV)
        self._M_l = pin.SE3.Identity()
        self._M_r = pin.SE3.Identity()
        self._M_p = pin.SE3.Identity()
        self._yaws = (math.nan,) * 3  # yaws of the three target rotations (NaN: not set yet)
        self._tilts = LEVEL  # the soles' (roll, pitch) of the previous solve
        self._abs_e = np.zeros(NV)
        self._lo = m.lowerPositionLimit.copy()
        self._hi = m.upperPositionLimit.copy()
        self._lo[:7] = -np.inf
        self._hi[:7] = np.inf
        self._knee_q = [m.joints[m.getJointId(robot.description.leg(s)[3])].idx_q
                        for s in SIDES]

    def _errors(self, com: NDArray[np.float64], com_des: NDArray[np.float64]) -> None:
        """Fill ``self._e`` (18,) with the task errors; data must hold the FK at q."""
        _fill_task_errors(self.robot.model, self._data, self._frames,
                          (self._M_l, self._M_r, self._M_p), com, com_des, self._e)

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
        """Solve for q with the CoM at ``com`` and both soles at the given poses.

        com, left_pos, right_pos: world positions (m) of the CoM and of the sole-bottom centres.
        left_yaw, right_yaw, pelvis_yaw: yaw angles (rad); pelvis level.
        q_warm: previous full pinocchio q (19,) used as the starting point.
        tilts: (roll, pitch) [rad] of the left and the right sole (rotation Rz(yaw) Ry(pitch)
        Rx(roll)); default both level.
        """
        com_des = np.array(com, dtype=float)
        lp = np.array(left_pos, dtype=float)
        rp = np.array(right_pos, dtype=float)
        q = np.array(q_warm, dtype=float)  # own copy: it is integrated in place
        yaws = (float(left_yaw), float(right_yaw), float(pelvis_yaw))
        if com_des.shape != (3,) or lp.shape != (3,) or rp.shape != (3,) or q.shape != (19,):
            raise InputError("com/left_pos/right_pos must be (3,), q_warm (19,)")
        acc = (float(com_des.dot(com_des)) + float(lp.dot(lp)) + float(rp.dot(rp))
               + float(q.dot(q)) + yaws[0] * yaws[0] + yaws[1] * yaws[1] + yaws[2] * yaws[2])
        if not math.isfinite(acc):  # cheap check; name the quantity on failure
            for name, v in (
                ("com", com_des),
                ("left_pos", lp),
                ("right_pos", rp),
                ("yaws", yaws),
                ("q_warm", q),
            ):
                require_finite(name, v)
        if tilts is not LEVEL or self._tilts is not LEVEL:  # an inclined sole (terrain)
            tilts = tuple((float(r), float(p)) for r, p in tilts)  # type: ignore[assignment]
            require_finite("tilts", np.asarray(tilts, dtype=float))
            for k, target in enumerate((self._M_l, self._M_r)):
                target.rotation = np.array(sole_rotation(yaws[k], *tilts[k]))
            self._M_p.rotation = rot_z(yaws[2])
            self._yaws = (math.nan,) * 3  # level targets are set again from their yaw
            self._tilts = tilts if tilts != LEVEL else LEVEL
        else:
            for k, target in enumerate((self._M_l, self._M_r, self._M_p)):
                if yaws[k] != self._yaws[k]:  # targets keep their yaw for many ticks
                    target.rotation = rot_z(yaws[k])
            self._yaws = yaws
        self._M_l.translation = lp
        self._M_r.translation = rp
        m, d = self.robot.model, self._data
        J, e, tol, JJt = self._J, self._e, self._tol, self._JJt
        self._errors(pin.centerOfMass(m, d, q, False), com_des)  # FK + CoM, then errors
        it = 0
        converged = self._within(e, tol)
        while it < self.max_iterations and not converged:
            pin.computeJointJacobians(m, d)  # reuses the placements of centerOfMass
            J[0:3] = pin.jacobianCenterOfMass(m, d, False)
            J[3:9] = pin.getFrameJacobian(m, d, self._sole_l, _LOCAL)
            J[9:15] = pin.getFrameJacobian(m, d, self._sole_r, _LOCAL)
            J[15:18] = pin.getFrameJacobian(m, d, self._pelvis, _LOCAL)[3:6]
            np.dot(J, J.T, out=JJt)
            self._JJt_diag += self.damping + 0.1 * float(e @ e)
            self._llt.compute(JJt)
            dv = J.T @ self._llt.solve(e)
            step = math.sqrt(float(dv @ dv))
            if step > self.max_step:
                dv *= self.max_step / step
            q = pin.integrate(m, q, dv)
            np.minimum(np.maximum(q, self._lo, out=q), self._hi, out=q)  # = np.clip
            it += 1
            self._errors(pin.centerOfMass(m, d, q, False), com_des)
            converged = self._within(e, tol)
        reason = "" if converged else self._diagnose(q)
        return IKResult(
            joints=q[7:].copy(),
            q=q,
            converged=converged,
            iterations=it,
            residual=e.copy(),
            reachable=converged or not reason.startswith(UNREACHABLE),
            reason=reason,
        )

    def _within(self, e: NDArray[np.float64], tol: NDArray[np.float64]) -> bool:
        """All |e_i| < tol_i (NaN fails), i.e. ``(np.abs(e) < tol).all()`` at less cost."""
        a = np.absolute(e, out=self._abs_e)
        return np.count_nonzero(a < tol) == NV

    def _diagnose(self, q: NDArray[np.float64]) -> str:
        """Why the solve did not converge: a straight leg, a joint limit, or too few steps."""
        straight = [s for s, i in zip(SIDES, self._knee_q, strict=True) if q[i] < _KNEE_STRAIGHT]
        if straight:
            return f"{UNREACHABLE}: leg fully extended (knee straight): {', '.join(straight)}"
        lim = np.flatnonzero((q[7:] <= self._lo[7:] + 1e-6) | (q[7:] >= self._hi[7:] - 1e-6))
        if lim.size:
            names = ", ".join(self.robot.joint_names[i] for i in lim)
            return f"{UNREACHABLE}: joint limit reached: {names}"
        return f"not converged in {self.max_iterations} iterations"


#: prefix of an IKResult reason when the target is out of reach (not just unconverged)
UNREACHABLE = "unreachable"
_KNEE_STRAIGHT = 0.05  # rad: a knee this straight and not converged means the leg is too short


@dataclass(frozen=True)
class FkResult:
    """World-frame CoM (m) and poses (position (3,), rotation (3, 3)) of soles and F/T sites."""

    com: NDArray[np.float64]
    sole: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]
    sensor: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]


def forward_kinematics(
    robot: RobotModel,
    base_pos: NDArray[np.float64],
    base_quat_wxyz: NDArray[np.float64],
    joints: NDArray[np.float64],
) -> FkResult:
    """CoM and sole / sensor-site poses in world for a given base pose and joint angles."""
    q = pin_q(base_pos, base_quat_wxyz, joints)
    m, d = robot.model, robot.data
    pin.forwardKinematics(m, d, q)
    pin.centerOfMass(m, d, pin.KinematicLevel.POSITION, False)

    def pose(fid: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        M = pin.updateFramePlacement(m, d, fid)
        return M.translation.copy(), M.rotation.copy()

    return FkResult(
        com=d.com[0].copy(),
        sole={s: pose(robot.sole_frame[s]) for s in SIDES},
        sensor={s: pose(robot.sensor_frame[s]) for s in SIDES},
    )


def standing_configuration(
    robot: RobotModel, com_height: float | None = None, feet_y: float = 0.10
) -> NDArray[np.float64]:
    """12 joint angles (rad) of the nominal stance: soles flat at (0, +-feet_y, 0), CoM above
    their midpoint at ``com_height`` (m; default the robot's nominal CoM height), pelvis level,
    knees bent."""
    com_height = robot.nominal_com_height if com_height is None else com_height
    require_positive("com_height", com_height)
    require_positive("feet_y", feet_y)
    guess = np.zeros(N_JOINTS)
    for k in (0, 6):  # hip_pitch, knee, ankle_pitch: bent-knee guess
        guess[k + 2 : k + 5] = (-0.4, 0.8, -0.4)
    q0 = pin_q(np.array([0.0, 0.0, com_height - 0.05]), np.array([1.0, 0, 0, 0]), guess)
    ik = WholeBodyIK(robot, max_iterations=100)
    res = ik.solve(
        np.array([0.0, 0.0, com_height]),
        np.array([0.0, feet_y, 0.0]),
        0.0,
        np.array([0.0, -feet_y, 0.0]),
        0.0,
        0.0,
        q0,
    )
    if not res.converged:
        raise UnreachableError(f"no standing configuration at com_height={com_height}: "
                               f"{res.reason}")
    return res.joints
