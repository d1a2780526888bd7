"""State estimation from what a real robot offers (section VI, Fig. 6).

Inputs per tick: joint encoders, the pelvis IMU orientation and the two foot wrenches. Outputs
the CoM, its velocity, the CP (2), the measured ZMP, the contact state, z-double-dot and the
multi-body moment terms of (13). MuJoCo's ground truth is never used here.

Kinematic anchoring: the base orientation comes from the IMU; the base position follows from the
kinematic chain anchored at the stance ("anchor") foot, assumed flat on the ground at its known
pose. The anchor moves to the other foot when the F/T sensors show single support on it; that
foot's pose is then taken from the current kinematics (flattened to the ground), so the estimate
is continuous (leg odometry).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cp_walking.contact import ContactDetector, ContactState
from cp_walking.params import ParamsConfig, ParamSpec
from cp_walking.robot_model import RobotModel
from cp_walking.sensors import SensorFrame, elapsed_periods
from cp_walking.state import EstimatedState
from cp_walking.wrench_estimation import DEFAULT_MIN_FZ_N, _ldot_unchecked, _zmp_unchecked

G = 9.81
_SIDES = ("left", "right")
MIN_COM_HEIGHT = 0.1  # [m] below this the LIP omega(t) = sqrt(g/z) is meaningless


class EstimationError(RuntimeError):
    """The sensor data cannot describe a standing robot (e.g. CoM below the ground)."""

STATE_ESTIMATOR_PARAMS = (
    ParamSpec("contact_on_threshold", "float", "F_z above which a foot is in contact [N]",
              minimum=0.0, maximum=2000.0),
    ParamSpec("contact_off_threshold", "float", "F_z below which a foot leaves contact [N]",
              minimum=0.0, maximum=2000.0),
    ParamSpec("com_velocity_cutoff", "float", "low-pass cutoff of the CoM velocity [Hz]",
              minimum=0.1, maximum=500.0),
    ParamSpec("multibody_cutoff", "float", "low-pass cutoff of the z-double-dot and "
              "angular-momentum-rate estimates [Hz]", minimum=0.1, maximum=500.0),
    ParamSpec("compensate_sole_weight", "bool", "add the sole weight below each F/T sensor"),
    ParamSpec("dt", "float", "estimator period (sim step) [s]", minimum=1e-5, maximum=0.1),
)


@dataclass(frozen=True)
class EstimatorConfig(ParamsConfig):
    """Validated settings of :class:`StateEstimator` (see :data:`STATE_ESTIMATOR_PARAMS`)."""

    contact_on_threshold: float
    contact_off_threshold: float
    com_velocity_cutoff: float
    multibody_cutoff: float
    compensate_sole_weight: bool
    dt: float


def _lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    """Gain of a first-order low-pass y += alpha (u - y) with the given cutoff [Hz], updated
    every ``dt`` [s]."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt / (dt + tau)


def _yaw(rot: np.ndarray) -> float:
    return math.atan2(float(rot[1, 0]), float(rot[0, 0]))


class StateEstimator:
    """Leg-odometry + F/T state estimator, one :meth:`update` per tick."""

    def __init__(self, robot: RobotModel, config: EstimatorConfig,
                 left_foot: tuple[float, float, float],
                 right_foot: tuple[float, float, float], g: float = G) -> None:
        self.robot = robot
        self.config = config
        self.g = g
        self.data = robot.model.createData()
        self.contact = ContactDetector(config.contact_on_threshold, config.contact_off_threshold)
        self.contact.reset(ContactState.DOUBLE)
        self.anchor = "left"
        # anchor sole pose (x, y, z = 0, yaw): the kinematic chain starts here
        self.anchor_pose = np.array((left_foot[0], left_foot[1], 0.0, left_foot[2]))
        self._q = pin.neutral(robot.model)
        self._com_prev: np.ndarray | None = None
        self._t_prev = -math.inf  # time of the previous frame [s]
        self._vel = np.zeros(3)
        self._alpha = _lowpass_alpha(config.com_velocity_cutoff, config.dt)
        self._alpha_mb = _lowpass_alpha(config.multibody_cutoff, config.dt)
        self._z_ddot = 0.0
        self._moments = np.zeros(2)
        # IMU mounting: the base orientation is q_base = q_imu * q_imu_in_base^-1
        frame = robot.model.frames[robot.imu_frame]
        self._q_base_in_imu = pin.Quaternion(frame.placement.rotation).inverse()
        self._sole_ids = dict(robot.sole_frame)
        self._sensor_ids = dict(robot.sensor_frame)
        geom = robot.foot
        self._sole_weight = g * (geom.sole_mass if config.compensate_sole_weight else 0.0)
        self._sole_com = np.array(geom.sole_com_in_sensor)

    def _kinematics(self, frame: SensorFrame) -> tuple[np.ndarray, dict, dict, np.ndarray]:
        """Forward kinematics with the base at the origin B, oriented by the IMU; the world
        position of B (``offset``) puts the anchor sole at its known ground pose."""
        qw, qx, qy, qz = np.asarray(frame.imu_quat, dtype=float).tolist()
        quat = pin.Quaternion(qw, qx, qy, qz).normalized() * self._q_base_in_imu
        q = self._q
        q[3:7] = quat.coeffs()  # (x, y, z, w); q[0:3] stays 0: base at the origin
        q[7:] = frame.q
        model, data = self.robot.model, self.data
        # centerOfMass runs the forward kinematics (data.oMi) itself; only the four frames
        # used here are placed
        com0 = pin.centerOfMass(model, data, q, False).copy()
        soles = {s: pin.updateFramePlacement(model, data, self._sole_ids[s]) for s in _SIDES}
        sensors = {s: pin.updateFramePlacement(model, data, self._sensor_ids[s])
                   for s in _SIDES}
        # base position so that the anchor sole sits at its known ground pose
        offset = self.anchor_pose[:3] - soles[self.anchor].translation
        return com0, soles, sensors, offset

    def _ground_reaction(self, force: np.ndarray, torque: np.ndarray,
                         sensor: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
        """Ground reaction (3,) N, (3,) N m through one foot, in world axes about B.

        The sensor wrench moved by the sensor pose ``sensor`` = (R, s) in the B frame
        (f = R f_s, t_B = R t_s + s x f), plus the sole weight m_s g at the sole CoM c, which
        the sensor does not see (f_z += m_s g, t_B += c x (0, 0, m_s g)); the same model as
        :func:`cp_walking.wrench_estimation.ground_reaction_wrench`."""
        wrench = sensor.act(pin.Force(force, torque))
        f, t = wrench.linear, wrench.angular
        w = self._sole_weight
        if w != 0.0:
            cx, cy, _ = sensor.act(self._sole_com).tolist()
            f[2] += w
            t[0] += cy * w
            t[1] -= cx * w
        return f, t

    def update(self, frame: SensorFrame) -> EstimatedState:
        """Estimate the state at ``frame.t`` from one tick of sensor data.

        Frames need not come every tick: the CoM velocity and the filters advance by the sim
        time since the previous frame (whole ticks of ``dt``). A frame not later than the
        previous one raises :class:`EstimationError` and changes nothing."""
        frame.check()
        t = float(frame.t)
        n = 1 if self._com_prev is None else elapsed_periods(t, self._t_prev, self.config.dt)
        if n < 1:
            raise EstimationError(f"sensor frame at t = {t} s is not after the previous one "
                                  f"(t = {self._t_prev} s): repeated or out of order")
        com0, soles, sensors, offset = self._kinematics(frame)
        com = com0 + offset
        feet = {}
        for side in _SIDES:
            if side == self.anchor:  # the anchor foot is where it was put down
                feet[side] = self.anchor_pose.copy()
                continue
            sole = soles[side]
            p = (sole.translation + offset).tolist()
            feet[side] = np.array((p[0], p[1], p[2], _yaw(sole.rotation)))
        # foot wrenches in world axes about B, which sits at ``offset`` in the world
        fl, tl = self._ground_reaction(frame.left_force, frame.left_torque, sensors["left"])
        fr, tr = self._ground_reaction(frame.right_force, frame.right_torque, sensors["right"])
        contact = self.contact.update(float(fl[2]), float(fr[2]))
        zmp = _zmp_unchecked(fl, tl, fr, tr, offset, 0.0, DEFAULT_MIN_FZ_N)
        # CoM velocity: finite difference + first-order low-pass
        dt = self.config.dt
        a, a_mb = (self._alpha, self._alpha_mb) if n == 1 else (
            _lowpass_alpha(self.config.com_velocity_cutoff, n * dt),
            _lowpass_alpha(self.config.multibody_cutoff, n * dt))
        if self._com_prev is not None:
            raw = (com - self._com_prev) / (n * dt)
            self._vel += a * (raw - self._vel)
        self._com_prev = com
        self._t_prev = t
        z = float(com[2])
        if z < MIN_COM_HEIGHT:
            raise EstimationError(f"estimated CoM height {z:.3f} m < {MIN_COM_HEIGHT} m: "
                                  "the robot has fallen or the kinematics is inconsistent")
        omega_t = math.sqrt(self.g / z)
        cp = com[:2] + self._vel[:2] / omega_t
        force = zmp.force
        if zmp.valid:  # paper, section III: z_ddot = F_z/m - g, L_dot from F and the ZMP
            z_ddot_raw = float(force[2]) / self.robot.mass - self.g
            # multibody moment terms of (13): [-L_dot_y, +L_dot_x] (lip.multibody_moment_terms)
            ldx, ldy, _ = _ldot_unchecked(force, com, zmp.zmp, 0.0)
            moments_raw = np.array((-ldy, ldx))
            self._z_ddot += a_mb * (z_ddot_raw - self._z_ddot)
            self._moments += a_mb * (moments_raw - self._moments)
            z_ddot, moments = self._z_ddot, self._moments.copy()
        else:
            z_ddot, moments = -self.g, np.zeros(2)
        state = EstimatedState(
            t=frame.t, com=com, com_vel=self._vel.copy(), cp=cp, omega=omega_t,
            zmp=zmp.zmp, zmp_valid=zmp.valid, force=force, z_ddot=z_ddot,
            moment_terms=moments, contact=contact,
            left_foot=feet["left"], right_foot=feet["right"],
            anchor_left=self.anchor == "left")
        self._maybe_switch_anchor(contact, feet, soles, offset)
        return state

    def _maybe_switch_anchor(self, contact: ContactState, feet: dict, soles: dict,
                             offset: np.ndarray) -> None:
        """Move the anchor to the other foot once it alone carries the robot."""
        other = "right" if self.anchor == "left" else "left"
        alone = ContactState.RIGHT if other == "right" else ContactState.LEFT
        if contact is not alone:
            return
        # The new anchor keeps its estimated x, y, yaw and is put flat on the ground: the
        # whole estimate shifts by its estimated height, so shift the velocity history too.
        dz = float(feet[other][2])
        if self._com_prev is not None:
            self._com_prev[2] -= dz
        self.anchor = other
        self.anchor_pose = feet[other].copy()
        self.anchor_pose[2] = 0.0
