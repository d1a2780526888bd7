"""State estimation from what a real robot offers (section VI, Fig. 6).

Inputs per tick: joint encoders, the pelvis IMU orientation and the two foot wrenches. Outputs
the CoM, its velocity, the CP (2), the measured ZMP, the contact state, z-double-dot and the
multi-body moment terms of (13). MuJoCo's ground truth is never used here.

Kinematic anchoring: the base orientation comes from the IMU; the base position follows from the
kinematic chain anchored at the stance ("anchor") foot, assumed flat on the ground at its known
pose. The anchor moves to the other foot when the F/T sensors show single support on it; that
foot's pose is then taken from the current kinematics (flattened to the ground), so the estimate
is continuous (leg odometry).

On terrain (a plan with 3D footholds, ``footholds``) the anchor sole is put at the height of
the plan's foothold of that side nearest to it (x, y), and that height is the ground plane of
the ZMP, of the moment terms and of omega(t) = sqrt(g / (z - ground)); the tilt correction
then turns the anchor sole's normal towards the foothold's (roll, pitch). Without footholds
(the flat floor) every one of these is the z = 0 code, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cp_walking.core.control_rate import CONTROL_RATE_PARAM
from cp_walking.core.errors import EstimationError
from cp_walking.core.estimation.contact import ContactDetector
from cp_walking.core.estimation.sensor_calibration import FtRezero, TiltCorrection
from cp_walking.core.estimation.wrench_estimation import (
    DEFAULT_MIN_FZ_N,
    momentum_rate,
    wrench_about,
    zmp_estimate,
)
from cp_walking.core.filters import cutoff_time_constant, lowpass_gain
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.params import ParamsConfig, param, param_specs, shared_param
from cp_walking.core.plan.footsteps import FootPose, nearest_foothold
from cp_walking.core.sensors import SensorFrame, elapsed_periods
from cp_walking.core.state import ContactState, EstimatedState

_SIDES = ("left", "right")
_B = (0.0, 0.0, 0.0)  # the base origin B, about which the estimator sums the foot wrenches
#: [m] omega(t) = sqrt(g / z) takes at least this height: a robot whose estimated CoM is lower
#: lies on the floor (the fall detector's com_drop fired long before, 0.1 m below the plan), and
#: its state stays finite, so the stages go on with the safe posture
MIN_COM_HEIGHT = 0.1


def base_tilt(q_imu: tuple[float, float, float, float],
              q_base_in_imu: tuple[float, float, float, float]) -> float:
    """Tilt [rad] of the base z axis from the vertical, base attitude q_imu * q_base_in_imu
    (unit quaternions (w, x, y, z), Hamilton product): atan2(|(R_02, R_12)|, R_22)."""
    aw, ax, ay, az = q_imu
    bw, bx, by, bz = q_base_in_imu
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    return math.atan2(2.0 * math.hypot(x * z + w * y, y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


@dataclass(frozen=True)
class EstimatorConfig(ParamsConfig):
    """Validated settings of :class:`StateEstimator` (see :data:`STATE_ESTIMATOR_PARAMS`)."""

    contact_on_threshold: float = param("F_z above which a foot is in contact [N]",
                                        minimum=0.0, maximum=2000.0)
    contact_off_threshold: float = param("F_z below which a foot leaves contact [N]",
                                         minimum=0.0, maximum=2000.0)
    com_velocity_cutoff: float = param("low-pass cutoff of the CoM velocity [Hz]", minimum=0.1,
                                       maximum=500.0)
    multibody_cutoff: float = param("low-pass cutoff of the z-double-dot and "
                                    "angular-momentum-rate estimates [Hz]", minimum=0.1,
                                    maximum=500.0)
    compensate_sole_weight: bool = param("add the sole weight below each F/T sensor")
    tilt_correction_time: float = param(
        "time constant of the IMU roll/pitch correction from the flat stance foot [s] (0 = IMU "
        "attitude as measured)", minimum=0.0, maximum=100.0)
    ft_rezero: bool = param("re-zero each foot F/T sensor while its foot is in the air")
    dt: float = param("estimator period (sim step) [s]", minimum=1e-5, maximum=0.1)
    #: the node's (and the runner's) gating; declared with the sim bridge's, see core.control_rate
    control_rate: float = shared_param(CONTROL_RATE_PARAM)


STATE_ESTIMATOR_PARAMS = param_specs(EstimatorConfig)


def _lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    """:func:`~cp_walking.core.filters.lowpass_gain` for a cutoff [Hz], step ``dt`` [s]."""
    return lowpass_gain(dt, cutoff_time_constant(cutoff_hz))


def _yaw(rot: np.ndarray) -> float:
    return math.atan2(float(rot[1, 0]), float(rot[0, 0]))


class StateEstimator:
    """Leg-odometry + F/T state estimator, one :meth:`update` per tick."""

    def __init__(self, robot: RobotModel, config: EstimatorConfig,
                 left_foot: tuple[float, float, float],
                 right_foot: tuple[float, float, float],
                 footholds: Mapping[str, Sequence[FootPose]] | None = None) -> None:
        """Anchored at ``left_foot`` (x [m], y [m], yaw [rad]); ``footholds``: per side the
        plan's footholds (the initial foot first) when they are not all flat at z = 0
        (:func:`cp_walking.core.plan.footsteps.footholds_by_side`), None on the flat floor."""
        self.robot = robot
        self._footholds = footholds
        #: the anchor foothold's unit normal (world), None for a level one
        self._anchor_normal: tuple[float, float, float] | None = None
        self.config = config
        self.g = g = robot.gravity
        self.data = robot.model.createData()
        self.contact = ContactDetector(config.contact_on_threshold, config.contact_off_threshold)
        self.contact.reset(ContactState.DOUBLE)
        self.anchor = "left"
        # anchor sole pose (x, y, z, yaw), z = 0 on the flat floor: the kinematic chain
        # starts here
        self.anchor_pose = (float(left_foot[0]), float(left_foot[1]), 0.0, float(left_foot[2]))
        if footholds is not None:
            x, y, _, yaw = self.anchor_pose
            z, self._anchor_normal = self._ground_at("left", x, y)
            self.anchor_pose = (x, y, z, yaw)
        self._q = pin.neutral(robot.model)
        self._com_prev: list[float] | None = None
        self._t_prev = -math.inf  # time of the previous frame [s]
        self._vel = [0.0, 0.0, 0.0]
        self._alpha = _lowpass_alpha(config.com_velocity_cutoff, config.dt)
        self._alpha_mb = _lowpass_alpha(config.multibody_cutoff, config.dt)
        self._z_ddot = 0.0
        self._moments = [0.0, 0.0]
        # IMU mounting: the base orientation is q_base = q_imu * q_imu_in_base^-1
        frame = robot.model.frames[robot.imu_frame]
        inv = pin.Quaternion(frame.placement.rotation).inverse()
        self._q_base_in_imu = (inv.w, inv.x, inv.y, inv.z)
        self._sole_ids = dict(robot.sole_frame)
        self._sensor_ids = dict(robot.sensor_frame)
        geom = robot.foot
        self._sole_weight = g * (geom.sole_mass if config.compensate_sole_weight else 0.0)
        self._sole_com = tuple(float(v) for v in geom.sole_com_in_sensor)
        self.tilt = TiltCorrection(config.tilt_correction_time, config.dt)
        self.ft_offsets = {s: FtRezero(config.dt) for s in _SIDES} if config.ft_rezero else None

    def _kinematics(self, frame: SensorFrame,
                    imu_quat: list[float]) -> tuple[list[float], dict, dict, list[float]]:
        """Forward kinematics with the base at the origin B, oriented by the IMU's ``imu_quat``
        (w, x, y, z, the frame's); the world
        position of B (``offset``) puts the anchor sole at its known ground pose. Returns the
        CoM about B, the sole and sensor placements (about B) and ``offset``."""
        # q_base = normalized(q_imu) * q_imu_in_base^-1 (Hamilton product, plain floats)
        aw, ax, ay, az = imu_quat
        n = math.sqrt(aw * aw + ax * ax + ay * ay + az * az)
        aw, ax, ay, az = self.tilt.apply(aw / n, ax / n, ay / n, az / n)
        bw, bx, by, bz = self._q_base_in_imu
        q = self._q
        q[3:7] = (aw * bx + ax * bw + ay * bz - az * by,  # (x, y, z, w); q[0:3] stays 0
                  aw * by - ax * bz + ay * bw + az * bx,
                  aw * bz + ax * by - ay * bx + az * bw,
                  aw * bw - ax * bx - ay * by - az * bz)
        q[7:] = frame.q
        model, data = self.robot.model, self.data
        # centerOfMass runs the forward kinematics (data.oMi) itself; only the four frames
        # used here are placed
        com0 = pin.centerOfMass(model, data, q, False).tolist()
        soles = {s: pin.updateFramePlacement(model, data, self._sole_ids[s]) for s in _SIDES}
        sensors = {s: pin.updateFramePlacement(model, data, self._sensor_ids[s])
                   for s in _SIDES}
        # base position so that the anchor sole sits at its known ground pose
        ax, ay, az, _ = self.anchor_pose
        sx, sy, sz = soles[self.anchor].translation.tolist()
        return com0, soles, sensors, [ax - sx, ay - sy, az - sz]

    def _unloaded(self, sensor: pin.SE3) -> list[float]:
        """Reading (f, t) of a sensor whose foot is in the air: the sole's weight in the sensor
        frame, w = R^T (0, 0, -m_s g), at the sole CoM c_s: t = c_s x w."""
        (_, _, r02), (_, _, r12), (_, _, r22) = sensor.rotation.tolist()
        m = -self._sole_weight
        wx, wy, wz = r02 * m, r12 * m, r22 * m
        cx, cy, cz = self._sole_com
        return [wx, wy, wz, cy * wz - cz * wy, cz * wx - cx * wz, cx * wy - cy * wx]

    def _ground_reaction(self, wrench: list[float],
                         sensor: pin.SE3) -> tuple[list[float], list[float]]:
        """Ground reaction (3,) N, (3,) N m through one foot, in world axes about B (floats).

        The sensor wrench moved by the sensor pose ``sensor`` = (R, s) in the B frame
        (f = R f_s, t_B = R t_s + s x f), plus the sole weight m_s g at the sole CoM
        c = R c_s + s, which the sensor does not see (f_z += m_s g, t_B += c x (0, 0, m_s g)):
        the code of :func:`cp_walking.core.estimation.wrench_estimation.ground_reaction_wrench`,
        about B."""
        return wrench_about(wrench[:3], wrench[3:], sensor.rotation.tolist(),
                             sensor.translation.tolist(), _B, self._sole_com, self._sole_weight)

    def update(self, frame: SensorFrame) -> EstimatedState:
        """Estimate the state at ``frame.t`` from one tick of sensor data.

        Frames need not come every tick: the CoM velocity and the filters advance by the sim
        time since the previous frame (whole ticks of ``dt``). A frame not later than the
        previous one raises :class:`EstimationError` and changes nothing. The 3-vector algebra
        is plain float math (1 kHz path); the state's arrays are built once at the end."""
        frame.check()
        t = float(frame.t)
        n = 1 if self._com_prev is None else elapsed_periods(t, self._t_prev, self.config.dt)
        if n < 1:
            raise EstimationError(f"sensor frame at t = {t} s is not after the previous one "
                                  f"(t = {self._t_prev} s): repeated or out of order")
        imu_quat = np.asarray(frame.imu_quat, dtype=float).tolist()  # (w, x, y, z), read once
        com0, soles, sensors, offset = self._kinematics(frame, imu_quat)
        ox, oy, oz = offset
        com = [com0[0] + ox, com0[1] + oy, com0[2] + oz]
        feet = {}
        for side in _SIDES:
            if side == self.anchor:  # the anchor foot is where it was put down
                feet[side] = list(self.anchor_pose)
                continue
            sole = soles[side]
            px, py, pz = sole.translation.tolist()
            feet[side] = [px + ox, py + oy, pz + oz, _yaw(sole.rotation)]
        # foot wrenches in world axes about B, which sits at ``offset`` in the world
        raw_l = frame.left_force.tolist() + frame.left_torque.tolist()
        raw_r = frame.right_force.tolist() + frame.right_torque.tolist()
        rezero = self.ft_offsets
        if rezero is None:
            wl, wr = raw_l, raw_r
        else:
            ol, orr = rezero["left"].offset, rezero["right"].offset
            wl = [v - o for v, o in zip(raw_l, ol, strict=True)]
            wr = [v - o for v, o in zip(raw_r, orr, strict=True)]
        fl, tl = self._ground_reaction(wl, sensors["left"])
        fr, tr = self._ground_reaction(wr, sensors["right"])
        contact = self.contact.update(fl[2], fr[2])
        if rezero is not None:  # the unloaded reading is only needed by a foot in the air
            on = contact.left
            rezero["left"].update(raw_l, None if on else self._unloaded(sensors["left"]), on, n)
            on = contact.right
            rezero["right"].update(raw_r, None if on else self._unloaded(sensors["right"]),
                                   on, n)
        if (contact.left if self.anchor == "left" else contact.right):
            self.tilt.update(soles[self.anchor].rotation.tolist(), n, self._anchor_normal)
        ground = self.anchor_pose[2]  # the ground plane: the anchor foothold's height
        zmp = zmp_estimate(fl, tl, fr, tr, offset, ground, DEFAULT_MIN_FZ_N)
        # CoM velocity: finite difference + first-order low-pass
        dt = self.config.dt
        a, a_mb = (self._alpha, self._alpha_mb) if n == 1 else (
            _lowpass_alpha(self.config.com_velocity_cutoff, n * dt),
            _lowpass_alpha(self.config.multibody_cutoff, n * dt))
        vel = self._vel
        if self._com_prev is not None:
            h = 1.0 / (n * dt)
            for k in range(3):
                vel[k] += a * ((com[k] - self._com_prev[k]) * h - vel[k])
        self._com_prev = com
        self._t_prev = t
        omega_t = math.sqrt(self.g / max(com[2] - ground, MIN_COM_HEIGHT))
        cp = (com[0] + vel[0] / omega_t, com[1] + vel[1] / omega_t)
        force = zmp.force
        if zmp.valid:  # paper, section III: z_ddot = F_z/m - g, L_dot from F and the ZMP
            z_ddot_raw = float(force[2]) / self.robot.mass - self.g
            # multibody moment terms of (13): [-L_dot_y, +L_dot_x] (lip.multibody_moment_terms)
            ldx, ldy, _ = momentum_rate(force.tolist(), com, zmp.zmp.tolist(), ground)
            self._z_ddot += a_mb * (z_ddot_raw - self._z_ddot)
            m = self._moments
            m[0] += a_mb * (-ldy - m[0])
            m[1] += a_mb * (ldx - m[1])
            z_ddot, moments = self._z_ddot, m
        else:
            z_ddot, moments = -self.g, [0.0, 0.0]
        # the vector fields as views of one new array (one allocation per tick)
        v = np.array([*com, *vel, *cp, *moments, *feet["left"], *feet["right"]])
        state = EstimatedState(
            t=frame.t, com=v[0:3], com_vel=v[3:6], cp=v[6:8],
            omega=omega_t, zmp=zmp.zmp, zmp_valid=zmp.valid, force=force, z_ddot=z_ddot,
            moment_terms=v[8:10], contact=contact, left_foot=v[10:14], right_foot=v[14:18],
            anchor_left=self.anchor == "left", tilt=self._tilt(imu_quat))
        self._maybe_switch_anchor(contact, feet)
        return state

    def _tilt(self, imu_quat: list[float]) -> float:
        """Pelvis tilt [rad] of the IMU attitude ``imu_quat`` (w, x, y, z), without the
        stance-foot correction (which assumes that foot flat: it would hide a robot tipping
        over a sole edge)."""
        w, x, y, z = imu_quat
        n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        return base_tilt((w * n, x * n, y * n, z * n), self._q_base_in_imu)

    def _maybe_switch_anchor(self, contact: ContactState, feet: dict[str, list[float]]) -> None:
        """Move the anchor to the other foot once it alone carries the robot."""
        other = "right" if self.anchor == "left" else "left"
        alone = ContactState.RIGHT if other == "right" else ContactState.LEFT
        if contact is not alone:
            return
        # The new anchor keeps its estimated x, y, yaw and is put on the ground (its
        # foothold's height; 0 on the flat floor): the whole estimate shifts by the
        # difference, so shift the velocity history too.
        x, y, dz, yaw = feet[other]
        z, normal = (0.0, None) if self._footholds is None else self._ground_at(other, x, y)
        if self._com_prev is not None:
            self._com_prev[2] -= dz - z
        self.anchor = other
        self.anchor_pose = (x, y, z, yaw)
        self._anchor_normal = normal

    def _ground_at(self, side: str, x: float, y: float) -> tuple[float, tuple[float, float,
                                                                            float] | None]:
        """(z [m], unit normal or None if level) of the plan's foothold of ``side`` nearest
        to (x, y) [m]: its plane's height at (x, y)."""
        assert self._footholds is not None
        best = nearest_foothold(self._footholds[side], x, y)
        return best.height_at(x, y), best.normal
