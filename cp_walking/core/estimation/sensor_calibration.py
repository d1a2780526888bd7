"""Online calibration of the IMU tilt and the foot F/T offsets, as a real robot needs it.

Two errors of real sensors would otherwise bias the state estimate for the whole walk:

* **IMU tilt** (a constant roll/pitch error of the AHRS, plus its drift): leg odometry rotates
  the whole kinematic chain by it, so the estimated CoM is off by about z * tilt (3 mm at
  0.2 deg). :class:`TiltCorrection` removes it with the flat-ground constraint the estimator
  already makes: a foot in contact is flat, so any roll/pitch of the anchor sole in the estimate
  is an error of the base orientation. The correction integrates that error with a time constant
  (a complementary filter: the IMU gives the fast motion, the stance foot the low-frequency
  attitude). Heading is not observable this way and is left to the IMU.
* **F/T offsets** (zero drift of the strain gauges): a few newtons of F_x offset enter the
  angular-momentum rate L_dot_y = F_x z - F_z (x - p_x) of section III and shift the extended
  law's desired ZMP (17) by offset * z / (m g). :class:`FtRezero` re-zeroes each sensor while its
  foot is in the air, where the only load is the sole below the sensor (the standard practice on
  humanoids with foot F/T sensors): the offset is the mean reading of one airborne phase minus the
  sole's weight, applied from the next touch-down on.
"""

from __future__ import annotations

import math

#: [s] readings right after lift-off are skipped (the sole still accelerates away from the
#: ground and the contact detector's hysteresis lags)
REZERO_SETTLE_S = 0.03
#: [s] an airborne phase shorter than this (after the settling time) leaves the offset unchanged
REZERO_MIN_S = 0.1


class TiltCorrection:
    """Roll/pitch correction of the IMU orientation from the flat stance foot.

    The corrected base orientation is exp(c) * q_imu with c = (c_x, c_y, 0) a rotation vector in
    world axes [rad]. :meth:`update` takes the anchor sole's rotation in the corrected estimate:
    its normal n should be the world z axis, and the rotation that makes it so is e = n x e_z =
    (n_y, -n_x, 0); c moves towards it as a first-order filter, c += (dt / time_constant) e.
    ``time_constant`` 0 disables the correction.
    """

    __slots__ = ("_gain", "cx", "cy")

    def __init__(self, time_constant: float, dt: float) -> None:
        self._gain = 0.0 if time_constant <= 0.0 else min(dt / time_constant, 1.0)
        self.cx = 0.0
        self.cy = 0.0

    def apply(self, w: float, x: float, y: float,
              z: float) -> tuple[float, float, float, float]:
        """exp(c) * q for the unit quaternion q = (w, x, y, z) (first order in c, renormalised)."""
        hx, hy = 0.5 * self.cx, 0.5 * self.cy
        if hx == 0.0 and hy == 0.0:
            return w, x, y, z
        # (1, hx, hy, 0) * (w, x, y, z)
        qw = w - hx * x - hy * y
        qx = hx * w + x + hy * z
        qy = hy * w + y - hx * z
        qz = hx * y - hy * x + z
        n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        return qw * n, qx * n, qy * n, qz * n

    def update(self, sole_rot: list[list[float]], elapsed: int = 1,
               normal: tuple[float, float, float] | None = None) -> None:
        """One filter step from the anchor sole's world rotation (rows), ``elapsed`` ticks after
        the previous one; call it only while that foot is in contact. ``normal``: the unit
        normal [world] of an inclined foothold the sole stands on (None: level, e_z); the
        error is then e = n x normal (its x, y)."""
        if self._gain == 0.0:
            return
        g = min(self._gain * elapsed, 1.0)
        if normal is None:
            self.cx += g * sole_rot[1][2]
            self.cy -= g * sole_rot[0][2]
            return
        nx, ny, nz = sole_rot[0][2], sole_rot[1][2], sole_rot[2][2]
        fx, fy, fz = normal
        self.cx += g * (ny * fz - nz * fy)
        self.cy += g * (nz * fx - nx * fz)


class FtRezero:
    """Offset of one foot F/T sensor, re-estimated in every airborne phase of that foot.

    :meth:`update` takes the raw reading (sensor frame) and the reading an unloaded sensor would
    give (the sole's weight in the sensor frame), with the foot's contact flag. While the foot is
    out of contact, after :data:`REZERO_SETTLE_S`, the differences are averaged; at the next
    touch-down the average of a phase of at least :data:`REZERO_MIN_S` becomes the offset.
    ``offset`` is (f_x, f_y, f_z, t_x, t_y, t_z) [N, N m], zero until the first airborne phase.
    """

    __slots__ = ("offset", "_sum", "_n", "_airborne", "_settle", "_min")

    def __init__(self, dt: float) -> None:
        self.offset = [0.0] * 6
        self._sum = [0.0] * 6
        self._n = 0
        self._airborne = 0  # ticks since lift-off
        self._settle = int(round(REZERO_SETTLE_S / dt))
        self._min = int(round(REZERO_MIN_S / dt))

    def update(self, reading: list[float], unloaded: list[float] | None, in_contact: bool,
               elapsed: int = 1) -> None:
        """Account one tick (``elapsed`` ticks after the previous one); ``unloaded`` may be
        None while the foot is in contact (it is only read in the air)."""
        if in_contact:
            if self._airborne and self._n >= self._min:
                self.offset = [s / self._n for s in self._sum]
            self._airborne, self._n = 0, 0
            self._sum = [0.0] * 6
            return
        self._airborne += elapsed
        if self._airborne > self._settle:
            s = self._sum
            assert unloaded is not None, "an airborne foot needs its unloaded reading"
            for k in range(6):
                s[k] += reading[k] - unloaded[k]
            self._n += 1
