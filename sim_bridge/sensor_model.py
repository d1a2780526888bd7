"""Sensors like a real robot's: what the simulator's ideal readings become on the way out.

Applied by the sim bridge and by the in-process loop alike (the same seeded draws in the same
order, one :meth:`SensorModel.measure` per tick), so the lockstep graph stays bit-identical to
the in-process loop. ``ideal_sensors: true`` returns the readings unchanged (closed-form tests).

Error models (defaults in ``config/cp_walking.yaml``, each a typical datasheet figure):

* **Encoders**: absolute joint encoders of ``encoder_bits`` bits per turn: the angle is
  quantised to 2 pi / 2^bits rad; the velocity is the difference of two quantised angles over
  the elapsed time (what a joint drive reports).
* **IMU** (an AHRS such as the Xsens MTi-300): the orientation error is a rotation vector e
  [rad] in world axes, q_meas = exp(e) * q_true. e starts at a seeded roll/pitch offset of
  standard deviation ``imu_tilt_accuracy`` (static roll/pitch accuracy; heading starts at 0,
  as a robot resets it at start-up) and integrates the gyro errors: a seeded constant bias of
  standard deviation ``imu_bias_stability`` [rad/s] per axis (in-run bias stability: a drift)
  plus white rate noise of density ``imu_noise_density`` [rad/s/sqrt(Hz)] (angle random walk).
  The reported rates carry the same bias and white noise; the specific force white noise of
  density ``imu_accel_noise_density`` [m/s^2/sqrt(Hz)].
* **Foot F/T sensors** (such as an ATI Mini85): white noise of standard deviation
  ``ft_force_noise`` [N] / ``ft_torque_noise`` [N m] per axis and sample, plus a seeded constant
  offset per axis of standard deviation ``ft_force_offset`` / ``ft_torque_offset`` (the zero
  drift left after taring).

Timing (one for all sensors): the frame stamped tick k holds what every sensor measured at the
state of tick k - 1, i.e. a transport delay of one tick (1 ms) for encoders, IMU and F/T alike.
MuJoCo evaluates its sensors at the start of ``mj_step`` (before integrating), so after the
step that leads to tick k, ``sensordata`` describes tick k - 1; the encoders are MJCF
``jointpos``/``jointvel`` sensors, so they are read at the same state. At tick 0 the robot
stands still and tick 0's own state is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cp_walking.core.params import ParamsConfig, param, param_specs
from cp_walking.core.sensors import SensorFrame


@dataclass(frozen=True)
class SensorModelConfig(ParamsConfig):
    """Validated sensor error settings (see :data:`SENSOR_PARAMS`)."""

    ideal_sensors: bool = param("true: publish the simulator's exact readings (no "
                                "quantisation, noise, offsets or drift)", default=False)
    sensor_seed: int = param("seed of the sensor noise and offsets (the same seed gives the "
                             "same readings)", default=1, minimum=0, maximum=2**31 - 1)
    encoder_bits: int = param("joint encoder resolution: 2 pi / 2^bits rad per count",
                              default=19, minimum=8, maximum=32)
    imu_tilt_accuracy: float = param("standard deviation of the IMU's constant roll and pitch "
                                     "error [rad]", default=0.0035, minimum=0.0, maximum=0.1)
    imu_noise_density: float = param(
        "gyro white noise density [rad/s/sqrt(Hz)], integrated into the orientation (angle "
        "random walk)", default=1.75e-4, minimum=0.0, maximum=0.1)
    imu_bias_stability: float = param(
        "standard deviation of the constant gyro bias per axis [rad/s], integrated into the "
        "orientation (drift)", default=4.8e-5, minimum=0.0, maximum=0.1)
    imu_accel_noise_density: float = param("accelerometer white noise density "
                                           "[m/s^2/sqrt(Hz)]", default=5.9e-4, minimum=0.0,
                                           maximum=1.0)
    ft_force_noise: float = param("F/T force white noise per axis and sample [N]",
                                  default=0.3, minimum=0.0, maximum=50.0)
    ft_torque_noise: float = param("F/T torque white noise per axis and sample [N m]",
                                   default=0.015, minimum=0.0, maximum=5.0)
    ft_force_offset: float = param("standard deviation of the constant F/T force offset per "
                                   "axis [N]", default=2.0, minimum=0.0, maximum=100.0)
    ft_torque_offset: float = param("standard deviation of the constant F/T torque offset per "
                                    "axis [N m]", default=0.1, minimum=0.0, maximum=10.0)


SENSOR_PARAMS = param_specs(SensorModelConfig)


def _quat_of_rotvec(e: list[float]) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of the rotation vector ``e`` [rad]."""
    ex, ey, ez = e
    angle = math.sqrt(ex * ex + ey * ey + ez * ez)
    if angle < 1e-12:
        return 1.0, 0.5 * ex, 0.5 * ey, 0.5 * ez
    s = math.sin(0.5 * angle) / angle
    return math.cos(0.5 * angle), s * ex, s * ey, s * ez


def _quat_mul(a: tuple[float, float, float, float],
              b: list[float]) -> tuple[float, float, float, float]:
    """Hamilton product a * b of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


class SensorModel:
    """Turns the simulator's ideal sensor frame of each tick into a realistic one.

    Deterministic: the offsets are drawn at construction and the noise of each tick in one
    draw, in a fixed order, from a generator seeded with ``sensor_seed``. Call
    :meth:`measure` once per tick, in tick order.
    """

    def __init__(self, config: SensorModelConfig) -> None:
        self.config = c = config
        self._rng = np.random.default_rng(c.sensor_seed)
        offsets = self._rng.standard_normal(17)  # tilt (2), gyro bias (3), F/T left, right
        self._tilt = [c.imu_tilt_accuracy * float(v) for v in offsets[0:2]]
        self._bias = np.array([c.imu_bias_stability * float(v) for v in offsets[2:5]])
        # the F/T offsets and noise scales in the order (left f, left t, right f, right t)
        fo, to = c.ft_force_offset, c.ft_torque_offset
        self._ft_offset = np.concatenate((fo * offsets[5:8], to * offsets[8:11],
                                          fo * offsets[11:14], to * offsets[14:17]))
        fn, tn = c.ft_force_noise, c.ft_torque_noise
        self._ft_noise = np.array([fn] * 3 + [tn] * 3 + [fn] * 3 + [tn] * 3)
        self._e = [self._tilt[0], self._tilt[1], 0.0]  # orientation error [rad], world axes
        self._res = 2.0 * math.pi / 2.0 ** c.encoder_bits
        self._q_prev: np.ndarray | None = None
        self._t_prev = 0.0

    def measure(self, frame: SensorFrame) -> SensorFrame:
        """The frame as the robot's sensors would report it (unchanged with ideal sensors).

        A few array operations per tick (the 1 kHz path): the four F/T vectors are offset and
        noised as one 12-vector, and the returned frame's force and torque fields are views
        of it."""
        c = self.config
        if c.ideal_sensors:
            return frame
        t = float(frame.t)
        dt = t - self._t_prev if self._q_prev is not None else 0.0
        # encoders: quantised angle, velocity from two quantised angles
        res = self._res
        q = np.round(np.asarray(frame.q, dtype=float) / res) * res
        dq = np.zeros_like(q) if self._q_prev is None or dt <= 0.0 else (q - self._q_prev) / dt
        self._q_prev, self._t_prev = q, t
        # white noise of this tick: gyro (3), accelerometer (3), left F/T (6), right F/T (6)
        n = self._rng.standard_normal(18)
        rate_sd = c.imu_noise_density * math.sqrt(1.0 / dt) if dt > 0.0 else 0.0
        gyro_err = self._bias + rate_sd * n[0:3]
        ex, ey, ez = gyro_err.tolist()
        e = self._e
        e[0] += ex * dt
        e[1] += ey * dt
        e[2] += ez * dt
        quat = np.array(_quat_mul(_quat_of_rotvec(e), np.asarray(frame.imu_quat).tolist()))
        gyro = np.asarray(frame.imu_gyro, dtype=float) + gyro_err
        acc_sd = c.imu_accel_noise_density * math.sqrt(1.0 / dt) if dt > 0.0 else 0.0
        acc = np.asarray(frame.imu_acc, dtype=float) + acc_sd * n[3:6]
        ft = np.concatenate((frame.left_force, frame.left_torque, frame.right_force,
                             frame.right_torque), dtype=float)
        ft += self._ft_offset
        ft += self._ft_noise * n[6:18]
        return SensorFrame(t=frame.t, q=q, dq=dq, imu_quat=quat, imu_gyro=gyro, imu_acc=acc,
                           left_force=ft[0:3], left_torque=ft[3:6], right_force=ft[6:9],
                           right_torque=ft[9:12])
