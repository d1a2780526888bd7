"""Hot-path CDR codec of the graph's messages: bytes <-> numpy, no rclpy message objects.

rclpy turns every taken message into Python objects (``Imu.__init__``, property setters,
``array.array`` copies: 12-19 us per sensor message here) and back on publish. The 1 kHz nodes
instead take and publish the serialized bytes (``raw=True`` subscriptions, ``publish(bytes)``)
and read/write the float64 payload in place with numpy. Values are copied bit for bit, so the
lockstep graph stays bit-identical to ``run_walk``.

Format: XCDR1 little endian as written by rmw_fastrtps (4-byte encapsulation header
``00 01 00 00``; alignment of each primitive to its size, relative to the end of that header).
Templates for publishing are made once by ``rclpy.serialization.serialize_message``, so the
layout is the middleware's own; only stamps and float64 values are patched per tick.
Sizes: JointState/Imu/WrenchStamped/Float64MultiArray of ``std_msgs``/``sensor_msgs``/
``geometry_msgs``. Units are those of the messages (SI).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from cp_walking.core.sensors import NS_PER_S
from cp_walking.ros.errors import CdrError

_HDR = 4  # encapsulation header bytes
_ENC_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


def _align(off: int, n: int) -> int:
    """Absolute offset ``off`` rounded up to a multiple of ``n`` relative to the CDR body."""
    rel = off - _HDR
    return _HDR + ((rel + n - 1) & ~(n - 1))


def _u32(b: bytes, off: int) -> int:
    if off + 4 > len(b):
        raise CdrError(f"truncated: a length at byte {off} of {len(b)}")
    return _U32.unpack_from(b, off)[0]


def _skip_string(b: bytes, off: int) -> int:
    off = _align(off, 4)
    end = off + 4 + _u32(b, off)
    if end > len(b):
        raise CdrError(f"a string of {end - off - 4} bytes runs past the end ({len(b)} bytes)")
    return end


def _f64_seq(b: bytes, off: int) -> tuple[NDArray[np.float64], int]:
    """(values, offset after) of a ``sequence<float64>`` starting at ``off``."""
    off = _align(off, 4)
    n = _u32(b, off)
    off += 4
    if n:
        off = _align(off, 8)
    if off + 8 * n > len(b):
        raise CdrError(f"float64 sequence of {n} runs past the end ({len(b)} bytes)")
    return np.frombuffer(b, "<f8", n, off), off + 8 * n


def header_end(b: bytes) -> tuple[int, int]:
    """(stamp [ns], offset after ``std_msgs/Header``) of a stamped message."""
    if len(b) < _HDR + 12 or b[1] != 1:
        raise CdrError(f"not a little-endian CDR message ({len(b)} bytes)")
    sec, nsec = _STAMP.unpack_from(b, _HDR)
    return sec * NS_PER_S + nsec, _skip_string(b, _HDR + 8)


# --- decoding -------------------------------------------------------------------------------

def decode_plan_head(b: bytes) -> tuple[int, int]:
    """(``revision``, number of ``steps``) of a serialized ``cp_walking_msgs/FootstepPlan``,
    read without parsing the rest: header, ``uint32 revision``, two ``FootPose`` (6 float64
    each: x, y, yaw, z, roll, pitch), ``t_init``, ``t_final``, ``double_support`` (float64),
    then the steps' count. The current layout only (a bag's older plans are converted when
    read: :func:`cp_walking.ros.bags.reader.iter_raw`)."""
    _, off = header_end(b)
    off = _align(off, 4)
    revision = _u32(b, off)
    off = _align(off + 4, 8) + 15 * 8  # initial_left, initial_right, t_init, t_final, ds
    return revision, _u32(b, _align(off, 4))


def decode_wrench(b: bytes) -> tuple[int, NDArray[np.float64]]:
    """``WrenchStamped`` -> (stamp [ns], (6,) force [N] then torque [N m], read-only)."""
    ns, off = header_end(b)
    off = _align(off, 8)
    if off + 48 > len(b):
        raise CdrError("WrenchStamped truncated")
    return ns, np.frombuffer(b, "<f8", 6, off)


def decode_imu(b: bytes) -> tuple[int, NDArray[np.float64]]:
    """``Imu`` -> (stamp [ns], (37,) orientation x y z w, its covariance (9), angular velocity
    [rad/s] (3), covariance (9), linear acceleration [m/s^2] (3), covariance (9))."""
    ns, off = header_end(b)
    off = _align(off, 8)
    if off + 37 * 8 > len(b):
        raise CdrError("Imu truncated")
    return ns, np.frombuffer(b, "<f8", 37, off)


def joint_names_span(b: bytes) -> tuple[int, int]:
    """(start, end) offsets of the ``name`` sequence of a serialized ``JointState``."""
    _, start = header_end(b)
    off = _align(start, 4)
    n = _u32(b, off)
    off += 4
    for _ in range(n):
        off = _skip_string(b, off)
    return start, off


def _string(b: bytes, off: int) -> tuple[str, int]:
    """A CDR string at ``off`` (length with the NUL, bytes): (text, offset after it)."""
    end = _skip_string(b, off)
    off = _align(off, 4)
    try:
        return b[off + 4:end - 1].decode(), end
    except UnicodeDecodeError as exc:
        raise CdrError(f"a string is not UTF-8: {exc}") from None


def decode_joint_names(b: bytes, span: tuple[int, int]) -> list[str]:
    """The joint names inside ``span`` (from :func:`joint_names_span`)."""
    off = _align(span[0], 4)
    n = _u32(b, off)
    off += 4
    names = []
    for _ in range(n):
        name, off = _string(b, off)
        names.append(name)
    return names


def decode_joint_state(b: bytes, names_end: int) -> tuple[NDArray[np.float64], ...]:
    """(position [rad], velocity [rad/s], effort [N m]) after the names ending at ``names_end``."""
    pos, off = _f64_seq(b, names_end)
    vel, off = _f64_seq(b, off)
    eff, _ = _f64_seq(b, off)
    return pos, vel, eff


def decode_f64_array(b: bytes) -> tuple[list[str], NDArray[np.float64]]:
    """``Float64MultiArray`` -> (labels of its dims, data (read-only))."""
    if len(b) < _HDR + 4 or b[1] != 1:
        raise CdrError(f"not a little-endian CDR message ({len(b)} bytes)")
    off = _HDR
    ndim = _u32(b, off)
    off += 4
    labels = []
    for _ in range(ndim):
        label, off = _string(b, off)
        labels.append(label)
        off = _align(off, 4) + 8  # size, stride
    off = _align(off, 4) + 4  # data_offset
    data, _ = _f64_seq(b, off)
    return labels, data


# --- encoding -------------------------------------------------------------------------------

def encode_f64_array(label: str, data: NDArray[np.float64]) -> bytes:
    """One-dim ``Float64MultiArray`` (``dim[0] = (label, n, n)``, data_offset 0) as CDR."""
    lab = label.encode() + b"\x00"
    n = len(data)
    parts = [_ENC_LE, _U32.pack(1), _U32.pack(len(lab)), lab]
    off = _HDR + 8 + len(lab)
    pad = _align(off, 4) - off
    parts.append(b"\x00" * pad)
    off += pad
    parts.append(struct.pack("<IIII", n, n, 0, n))
    off += 16
    if n:
        parts.append(b"\x00" * (_align(off, 8) - off))
    parts.append(np.ascontiguousarray(data, dtype="<f8").tobytes())
    return b"".join(parts)


class LabelledArrayEncoder:
    """Fixed-label ``Float64MultiArray`` of ``n`` values: a constant prefix + the doubles."""

    def __init__(self, label: str, n: int) -> None:
        self.n = n
        self._prefix = encode_f64_array(label, np.zeros(n))[:-8 * n] if n else \
            encode_f64_array(label, np.zeros(0))

    def encode(self, values: NDArray[np.float64]) -> bytes:
        """Serialized message holding ``values`` (shape (n,), float64)."""
        return self._prefix + values.astype("<f8", copy=False).tobytes()


class StampedTemplate:
    """A serialized stamped message whose stamp and float64 fields are patched in place.

    ``template`` is ``serialize_message(msg)`` of a message holding the constant parts (frame
    id, joint names, sequence lengths). :attr:`values` is a writable float64 view of the bytes
    from ``value_offset`` on (``n_values`` doubles); :meth:`encode` returns the bytes.
    """

    def __init__(self, template: bytes, value_offset: int, n_values: int) -> None:
        self._buf = bytearray(template)
        self.values = np.frombuffer(self._buf, "<f8", n_values, value_offset)

    def set_stamp(self, ns: int) -> None:
        """Header stamp of ``ns`` integer nanoseconds (>= 0)."""
        _STAMP.pack_into(self._buf, _HDR, ns // NS_PER_S, ns % NS_PER_S)

    def encode(self) -> bytes:
        return bytes(self._buf)


def wrench_template(template: bytes) -> StampedTemplate:
    """Template of a serialized ``WrenchStamped``: values = force (3) then torque (3)."""
    _, off = header_end(template)
    return StampedTemplate(template, _align(off, 8), 6)


def imu_template(template: bytes) -> StampedTemplate:
    """Template of a serialized ``Imu``: values laid out as :func:`decode_imu`."""
    _, off = header_end(template)
    return StampedTemplate(template, _align(off, 8), 37)


def joint_state_templates(template: bytes, n: int) -> tuple[StampedTemplate, Sequence[slice]]:
    """Template of a ``JointState`` with ``n`` positions, velocities and efforts.

    Returns the template (values = the three sequences' doubles, with the gaps of the length
    words) and the slices of position, velocity and effort within :attr:`values`.
    """
    _, names_end = joint_names_span(template)
    pos, off = _f64_seq(template, names_end)
    vel, off = _f64_seq(template, off)
    eff, _ = _f64_seq(template, off)
    base = pos.ctypes.data - np.frombuffer(template, np.uint8).ctypes.data
    if not (len(pos) == len(vel) == len(eff) == n):
        raise CdrError(f"JointState template must hold {n} values per sequence")

    def rel(a: NDArray[np.float64]) -> int:
        return (a.ctypes.data - pos.ctypes.data) // 8

    tmpl = StampedTemplate(template, base, rel(eff) + n)
    return tmpl, (slice(0, n), slice(rel(vel), rel(vel) + n), slice(rel(eff), rel(eff) + n))
