"""Topic names and message <-> core dataclass conversions of the cp_walking node graph.

Every value travels as float64, so a :class:`~cp_walking.core.sensors.SensorFrame` rebuilt from the
four sensor messages equals the one the in-process loop reads, bit for bit. Sim time travels
in header stamps (tick ``k`` is ``k * TICK_NS`` ns; the ``t`` of a state or CP command row is
``stamp_to_seconds`` of its stamp) and in the ``t`` field of the labelled arrays; nodes convert
stamps with :func:`cp_walking.core.sensors.stamp_to_seconds`.

The state and the CP command travel as the typed ``cp_walking_msgs/msg/CpState`` and
``cp_walking_msgs/msg/CpCommand`` (:data:`STATE_CODEC`, :data:`CP_COMMAND_CODEC`: the row of
``STATE_FIELDS`` / ``CP_COMMAND_FIELDS`` <-> the serialized message, byte level, the 1 kHz
path; :func:`state_to_msg` and kin build message objects from the same codec). The footstep
plan is a ``cp_walking_msgs/msg/FootstepPlan`` (:func:`plan_to_msg`, :func:`plan_from_msg`), the
controller's fall detection a ``cp_walking_msgs/msg/Fall`` (:func:`fall_to_msg`,
:func:`fall_from_msg`).

The joint command (``std_msgs/Float64MultiArray``, no header) carries the tick it answers in
``layout.dim[0].label`` as ``"tick=<k>"``; ros2_control ignores the layout.
"""

from __future__ import annotations

import math
import operator
import struct
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterEvent
from rclpy.parameter import Parameter, parameter_value_to_python
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from cp_walking.core.control.fall_detection import FallCriterion, FallEvent
from cp_walking.core.plan.footsteps import FootstepPlan, plan_from_dict
from cp_walking.core.sensors import NS_PER_S, TICK_NS, SensorFrame, stamp_to_seconds
from cp_walking.core.state import (
    CONTACT_CODES,
    CP_COMMAND_FIELDS,
    GROUND_TRUTH_FIELDS,
    GT,
    PHASE_CODES,
    STATE_FIELDS,
    SWING_CODES,
    CpCommand,
    EstimatedState,
)
from cp_walking.ros import cdr
from cp_walking.ros.errors import CdrError, MessageError
from cp_walking.ros.layouts import LabelledLayout

# the graph's one topic table (node-relative names), re-exported
from cp_walking.ros.names import ALL_TOPICS as ALL_TOPICS
from cp_walking.ros.names import CLOCK as CLOCK
from cp_walking.ros.names import COM_COMMAND as COM_COMMAND
from cp_walking.ros.names import CP_COMMAND as CP_COMMAND
from cp_walking.ros.names import FALL as FALL
from cp_walking.ros.names import FOOTSTEP_PLAN as FOOTSTEP_PLAN
from cp_walking.ros.names import GROUND_TRUTH as GROUND_TRUTH
from cp_walking.ros.names import IMU as IMU
from cp_walking.ros.names import JOINT_COMMANDS as JOINT_COMMANDS
from cp_walking.ros.names import JOINT_STATES as JOINT_STATES
from cp_walking.ros.names import LIVE_PARAMETERS as LIVE_PARAMETERS
from cp_walking.ros.names import PUSH as PUSH
from cp_walking.ros.names import PUSH_APPLIED as PUSH_APPLIED
from cp_walking.ros.names import STATE as STATE
from cp_walking.ros.names import WRENCH as WRENCH
from cp_walking.ros.names import namespace_of as namespace_of
from cp_walking.ros.names import normalize_namespace as normalize_namespace
from cp_walking.ros.names import resolve as resolve
from cp_walking.ros.stamps import ns_to_time, time_to_ns

IMU_FRAME = "imu_link"
FT_FRAME = {"left": "left_foot_ft_site", "right": "right_foot_ft_site"}  # MJCF sensor sites

# --- labelled arrays --------------------------------------------------------------------------
#: admittance output besides the joints: CoM target [m] of (21)-(22) and the IK status (1/0)
COM_COMMAND_LAYOUT = LabelledLayout(("t", "com_x", "com_y", "com_z", "ik_ok"))
#: MuJoCo ground truth (evaluation only), :data:`~cp_walking.core.state.GROUND_TRUTH_FIELDS`
GROUND_TRUTH_LAYOUT = LabelledLayout(GROUND_TRUTH_FIELDS)
#: the ground truth of bags recorded before the sole readings (read with those as NaN)
GROUND_TRUTH_LAYOUT_V1 = LabelledLayout(GROUND_TRUTH_FIELDS[:GT["sole_tilt"]])


def tick_of_seconds(t: float) -> int:
    """Tick index of a sim time ``t`` [s] that came from :func:`stamp_to_seconds`."""
    return int(round(t / (TICK_NS * 1e-9)))


# --- footstep plan: cp_walking_msgs/FootstepPlan (latched) ------------------------------------

WORLD_FRAME = "world"
_SIDE_CODES = {"left": 0, "right": 1}  # Footstep.LEFT / Footstep.RIGHT
_3D = ("z", "roll", "pitch")  # the foothold fields added with the 3D footholds (issue 21)


def plan_to_msg(plan: FootstepPlan, stamp_ns: int = 0, revision: int = 0) -> Any:
    """The plan as a ``cp_walking_msgs/FootstepPlan`` stamped ``stamp_ns`` [ns], its
    ``revision`` 0 (the planner's) or n > 0 (the n-th step adjustment)."""
    from cp_walking_msgs.msg import ComHeightKnot, Footstep
    from cp_walking_msgs.msg import FootstepPlan as PlanMsg

    msg = PlanMsg()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.revision = int(revision)
    for dst, src in ((msg.initial_left, plan.initial_left),
                     (msg.initial_right, plan.initial_right)):
        dst.x, dst.y, dst.yaw = float(src.x), float(src.y), float(src.yaw)
        dst.z, dst.roll, dst.pitch = float(src.z), float(src.roll), float(src.pitch)
    msg.t_init, msg.t_final = float(plan.t_init), float(plan.t_final)
    msg.double_support = float(plan.double_support)
    msg.steps = [Footstep(side=_SIDE_CODES[s.side], x=float(s.x), y=float(s.y),
                          yaw=float(s.yaw), duration=float(s.duration), z=float(s.z),
                          roll=float(s.roll), pitch=float(s.pitch)) for s in plan.steps]
    msg.com_height = [ComHeightKnot(t=float(k.t), dz=float(k.dz)) for k in plan.com_height]
    return msg


def plan_msg_from_fields(src: Any) -> Any:
    """A ``cp_walking_msgs/FootstepPlan`` with the fields of ``src``, a plan message of this
    or an older layout (e.g. a rosbags message decoded with a bag's schema), copied without
    validation; z, roll, pitch 0 where ``src`` has none."""
    from cp_walking_msgs.msg import ComHeightKnot, Footstep
    from cp_walking_msgs.msg import FootstepPlan as PlanMsg

    msg = PlanMsg()
    msg.header.stamp.sec, msg.header.stamp.nanosec = src.header.stamp.sec, \
        src.header.stamp.nanosec
    msg.header.frame_id = src.header.frame_id
    msg.revision = int(src.revision)

    def fill(dst: Any, p: Any) -> Any:
        for k in ("x", "y", "yaw", *_3D):
            setattr(dst, k, float(getattr(p, k, 0.0)))
        return dst

    fill(msg.initial_left, src.initial_left)
    fill(msg.initial_right, src.initial_right)
    msg.t_init, msg.t_final = float(src.t_init), float(src.t_final)
    msg.double_support = float(src.double_support)
    msg.steps = [fill(Footstep(side=int(s.side), duration=float(s.duration)), s)
                 for s in src.steps]
    msg.com_height = [ComHeightKnot(t=float(k.t), dz=float(k.dz)) for k in src.com_height]
    return msg


def plan_from_msg(msg: Any) -> FootstepPlan:
    """The plan of a ``cp_walking_msgs/FootstepPlan``, validated as a plan file is; raises
    PlanError naming the step (or knot) and field on a bad value (NaN, an unknown side code).
    A message of the layout before the 3D footholds (a bag's, decoded with its own schema:
    :mod:`cp_walking.ros.bags.reader`) has no z, roll, pitch: they are 0."""
    sides = {v: k for k, v in _SIDE_CODES.items()}

    def pose(p: Any) -> dict[str, float]:
        return {"x": p.x, "y": p.y, "yaw": p.yaw, **{k: getattr(p, k, 0.0) for k in _3D}}

    d = {"initial": {"left": pose(msg.initial_left), "right": pose(msg.initial_right)},
         "t_init": msg.t_init, "t_final": msg.t_final, "double_support": msg.double_support,
         "steps": [{"side": sides.get(s.side, f"code {s.side}"), "duration": s.duration,
                    **pose(s)} for s in msg.steps],
         "com_height": [{"t": k.t, "dz": k.dz} for k in msg.com_height]}
    return plan_from_dict({"plan": d})


# --- fall report: cp_walking_msgs/Fall (latched, once) ------------------------------------------

def fall_to_msg(fall: FallEvent) -> Any:
    """The ``cp_walking_msgs/Fall`` of the controller's fall detection ``fall``: stamped with
    the sim time of its tick, the tick, the criterion that fired with its value and threshold,
    every criterion's value and threshold (in the order of
    :class:`~cp_walking.core.control.fall_detection.FallCriterion`) and
    :meth:`~cp_walking.core.control.fall_detection.FallEvent.describe`."""
    from cp_walking_msgs.msg import Fall

    tick = tick_of_seconds(fall.t)
    criteria = [c for c in FallCriterion if c in fall.values]
    msg = Fall()
    msg.header.stamp = ns_to_time(tick * TICK_NS)
    msg.header.frame_id = WORLD_FRAME
    msg.tick = tick
    msg.criterion = str(fall.criterion)
    msg.value, msg.threshold = float(fall.value), float(fall.threshold)
    msg.criteria = [str(c) for c in criteria]
    msg.values = [float(fall.values[c]) for c in criteria]
    msg.thresholds = [float(fall.thresholds[c]) for c in criteria]
    msg.description = fall.describe()
    return msg


def fall_from_msg(msg: Any) -> tuple[int, FallEvent]:
    """(tick, fall) of a ``cp_walking_msgs/Fall`` (:func:`fall_to_msg`), the fall's time the
    stamp's (that of the states, bit for bit); MessageError naming the field if the stamp is
    not the tick's, a criterion is unknown or missing, or the arrays or the firing criterion's
    value and threshold disagree."""
    what = f"{FALL} (tick {msg.tick})"
    ns = time_to_ns(msg.header.stamp)
    if ns != int(msg.tick) * TICK_NS:
        raise MessageError(f"{what}: header.stamp {ns} ns is not the tick's "
                           f"{int(msg.tick) * TICK_NS} ns")
    names, values, thresholds = list(msg.criteria), list(msg.values), list(msg.thresholds)
    if not len(names) == len(values) == len(thresholds):
        raise MessageError(f"{what}: {len(names)} criteria, {len(values)} values and "
                           f"{len(thresholds)} thresholds")
    known = {str(c): c for c in FallCriterion}
    for name in (*names, msg.criterion):
        if name not in known:
            raise MessageError(f"{what}: unknown criterion {name!r} (known: {list(known)})")
    if sorted(names) != sorted(known) or msg.criterion not in names:
        raise MessageError(f"{what}: criteria {names} are not each of {list(known)} once")
    by = {known[n]: (float(v), float(th)) for n, v, th in zip(names, values, thresholds,
                                                               strict=True)}
    fired = known[msg.criterion]
    if by[fired] != (float(msg.value), float(msg.threshold)):
        raise MessageError(f"{what}: value {msg.value} and threshold {msg.threshold} are not "
                           f"those of criterion {msg.criterion} in the arrays {by[fired]}")
    fall = FallEvent(stamp_to_seconds(ns), fired, {c: by[c][0] for c in FallCriterion},
                     {c: by[c][1] for c in FallCriterion})
    return int(msg.tick), fall


# --- state and CP command: typed messages, byte-level codec (1 kHz) -----------------------------

_HDR = 4  # CDR encapsulation header


class RecordCodec:
    """A flat float64 row (``names``: ``t`` first, then the fields of a core record's
    ``to_array``) <-> one serialized typed message, without rclpy message objects.

    The message is a ``std_msgs/Header`` (stamp = ``t``; frame id :data:`WORLD_FRAME`), then
    ``float64`` fields only (``f64``: per row field, its width in the message and in the row:
    a 2-vector of the row is a ``geometry_msgs/Point`` with z = 0), then the small integer
    fields (``tail``: row field, struct code, allowed codes or None; a ``bool`` is a ``B``
    with the codes 0 and 1). The template is
    ``serialize_message`` of a default message, so the layout is the middleware's; encoding
    patches stamp and values in place, decoding reads them at offsets from the end of the
    received header (any frame id). Values are copied bit for bit.
    """

    def __init__(self, msgtype: str, names: Sequence[str],
                 f64: Sequence[tuple[str, int, int]],
                 tail: Sequence[tuple[str, str, tuple[int, ...] | None]]) -> None:
        self.msgtype = msgtype
        self.names = tuple(names)
        self.what = msgtype.rsplit("/", 1)[-1]

        def row_index(field: str, width: int) -> list[int]:
            labels = [field] if width == 1 else [f"{field}_{k}" for k in range(width)]
            return [self.names.index(label) for label in labels]

        msg_i: list[int] = []
        row_i: list[int] = []
        at = 0
        for field, msg_width, row_width in f64:
            row_i += row_index(field, row_width)
            msg_i += range(at, at + row_width)
            at += msg_width
        self.n_f64 = at
        self.msg_idx, self.row_idx = np.array(msg_i), np.array(row_i)
        self.tail = struct.Struct("<" + "".join(code for _, code, _ in tail))
        self.tail_idx = np.array([self.names.index(f) for f, _, _ in tail])
        self._tail_fields = [(f, codes) for f, _, codes in tail]
        self.codes = [(i, f"{self.what}.{f}", codes) for i, (f, codes)
                       in enumerate(self._tail_fields) if codes is not None]
        self.enc_idx = np.array([0, *self.tail_idx.tolist()])
        # decoding: one struct over the doubles and the tail (contiguous, no padding: the
        # doubles end 8-aligned), then the row picked from (t, *doubles, *tail)
        self._body = struct.Struct("<" + "d" * at + self.tail.format[1:])
        src = {r: 1 + m for r, m in zip(row_i, msg_i, strict=True)}
        src.update({r: 1 + at + k for k, r in enumerate(self.tail_idx.tolist())})
        src[0] = 0
        self._pick = operator.itemgetter(*(src[j] for j in range(len(self.names))))
        covered = {0, *row_i, *self.tail_idx.tolist()}
        if covered != set(range(len(self.names))) or len(row_i) + len(tail) + 1 != \
                len(self.names):
            raise ValueError(f"{msgtype}: the codec does not cover the row {self.names}")
        self._template: bytes | None = None

    @property
    def msg_class(self) -> type:
        """The rclpy class of the message (imports ``cp_walking_msgs``)."""
        import importlib

        pkg, _, name = self.msgtype.split("/")
        cls: type = getattr(importlib.import_module(f"{pkg}.msg"), name)
        return cls

    def template(self) -> bytes:
        """``serialize_message`` of a default message with frame id :data:`WORLD_FRAME`."""
        if self._template is None:
            from rclpy.serialization import serialize_message

            msg = self.msg_class()
            msg.header.frame_id = WORLD_FRAME
            self._template = bytes(serialize_message(msg))
        return self._template

    def f64_offset(self, b: bytes) -> int:
        _, off = cdr.header_end(b)
        off = _HDR + ((off - _HDR + 7) & ~7)
        if off + 8 * self.n_f64 + self.tail.size > len(b):
            raise CdrError(f"{len(b)} bytes, too short for a {self.what}")
        return off

    def encoder(self) -> RecordEncoder:
        """A serializer of this message with its own buffer (one per publisher)."""
        return RecordEncoder(self)

    def pack_raw(self, values: np.ndarray, encoder: RecordEncoder) -> bytes:
        """The serialized message of the row ``values``; MessageError naming the field on a
        NaN/inf, a negative ``t`` or a code outside its constants."""
        return encoder.encode(values)

    def unpack_raw(self, raw: bytes, source: str = "message") -> np.ndarray:
        """The row of a serialized message (``t`` from the stamp); MessageError naming the
        source and the field on a malformed message, a NaN/inf or an unknown code."""
        try:
            off = self.f64_offset(raw)
        except CdrError as exc:
            raise MessageError(f"{source}: malformed {self.what}: {exc}") from None
        sec, nsec = _STAMP.unpack_from(raw, _HDR)
        body = self._body.unpack_from(raw, off)
        row = np.array(self._pick((stamp_to_seconds(sec * NS_PER_S + nsec), *body)))
        if not math.isfinite(row.dot(row)):
            self.check_finite(row, source)
        self.check_codes(body[self.n_f64:], source)
        return row

    def check_codes(self, tail: Sequence[float], source: str) -> None:
        """MessageError naming the field if an integer field of ``tail`` (the message's small
        integer fields, in order) is not one of its codes."""
        for i, name, codes in self.codes:
            if tail[i] not in codes:
                raise MessageError(f"{source}: {name} = {tail[i]!r} is not one of the codes "
                                   f"{list(codes)}")

    def check_finite(self, row: np.ndarray, source: str) -> None:
        bad = np.flatnonzero(~np.isfinite(row))
        if bad.size:
            fields = ", ".join(f"{self.what}.{self.names[i]}={float(row[i])!r}"
                               for i in bad[:5])
            raise MessageError(f"{source}: non-finite field(s) {fields}")

    def to_msg(self, values: np.ndarray) -> Any:
        """The message object of a row (through the byte codec: one implementation)."""
        from rclpy.serialization import deserialize_message

        return deserialize_message(self.encoder().encode(values), self.msg_class)

    def from_msg(self, msg: Any, source: str = "message") -> np.ndarray:
        """The row of a message object (through the byte codec)."""
        from rclpy.serialization import serialize_message

        return self.unpack_raw(serialize_message(msg), source)


class RecordEncoder:
    """The per-publisher buffer of :meth:`RecordCodec.encoder`."""

    def __init__(self, codec: RecordCodec) -> None:
        self.codec = codec
        tmpl = codec.template()
        self._buf = bytearray(tmpl)
        off = codec.f64_offset(tmpl)
        gap = cdr.header_end(tmpl)[1]
        self._buf[gap:off] = bytes(off - gap)  # Fast CDR leaves alignment padding unset
        self._vals = np.frombuffer(self._buf, "<f8", codec.n_f64, off)
        self._tail_off = off + 8 * codec.n_f64

    def encode(self, values: np.ndarray) -> bytes:
        c = self.codec
        row = values if type(values) is np.ndarray and values.dtype == np.float64 \
            else np.asarray(values, dtype=float)
        if row.shape != (len(c.names),):
            raise MessageError(f"{c.what}: expected {len(c.names)} values, got shape "
                               f"{row.shape}")
        if not math.isfinite(row.dot(row)):
            c.check_finite(row, "pack")
        t, *tail = row[c.enc_idx].tolist()
        c.check_codes(tail, "pack")
        ns = round(t * 1e9)
        if ns < 0:
            raise MessageError(f"pack: {c.what}.t = {t!r} is negative")
        _STAMP.pack_into(self._buf, _HDR, ns // NS_PER_S, ns % NS_PER_S)
        self._vals[c.msg_idx] = row[c.row_idx]
        c.tail.pack_into(self._buf, self._tail_off, *map(int, tail))
        return bytes(self._buf)


_STAMP = struct.Struct("<iI")
# the allowed codes are the core's (CpState.CONTACT_*, CpCommand.PHASE_* / SWING_* equal them:
# test_typed_msgs)
_STATE_CODES = tuple(sorted(int(v) for v in CONTACT_CODES.values()))
_PHASE_CODES = tuple(sorted(int(v) for v in PHASE_CODES.values()))
_SWING_CODES = tuple(sorted(int(v) for v in SWING_CODES.values()))
_BOOL = (0, 1)  # a msg bool: one byte, 0 or 1
STATE_CODEC = RecordCodec(
    "cp_walking_msgs/msg/CpState", STATE_FIELDS,
    f64=(("com", 3, 3), ("com_vel", 3, 3), ("cp", 3, 2), ("omega", 1, 1), ("zmp", 3, 2),
         ("force", 3, 3), ("z_ddot", 1, 1), ("moment_terms", 3, 2), ("left_foot", 4, 4),
         ("right_foot", 4, 4), ("tilt", 1, 1)),
    tail=(("zmp_valid", "B", _BOOL), ("contact", "B", _STATE_CODES), ("anchor_left", "B", _BOOL)))
CP_COMMAND_CODEC = RecordCodec(
    "cp_walking_msgs/msg/CpCommand", CP_COMMAND_FIELDS,
    f64=(("xi_d", 3, 2), ("xi_target", 3, 2), ("zmp_desired", 3, 2), ("zmp_projected", 3, 2),
         ("swing_phase", 1, 1)),
    tail=(("segment", "i", None), ("gait_step", "i", None), ("plan_revision", "i", None),
          ("projected", "B", _BOOL),
          ("gait_phase", "B", _PHASE_CODES), ("support", "B", _STATE_CODES),
          ("swing", "B", _SWING_CODES)))


def state_to_msg(state: EstimatedState) -> Any:
    """``cp_walking_msgs/CpState`` of an estimated state (stamp = its ``t``)."""
    return STATE_CODEC.to_msg(state.to_array())


def state_from_msg(msg: Any, source: str = "state") -> EstimatedState:
    """The estimated state of a ``CpState``; MessageError/InputError naming the field."""
    return EstimatedState.from_array(STATE_CODEC.from_msg(msg, source))


def cp_command_to_msg(cmd: CpCommand) -> Any:
    """``cp_walking_msgs/CpCommand`` of a CP command (stamp = its ``t``)."""
    return CP_COMMAND_CODEC.to_msg(cmd.to_array())


def cp_command_from_msg(msg: Any, source: str = "cp_command") -> CpCommand:
    """The CP command of a ``CpCommand``; MessageError/InputError naming the field."""
    return CpCommand.from_array(CP_COMMAND_CODEC.from_msg(msg, source))


# --- sensors ------------------------------------------------------------------------------------

class SensorMessages:
    """Preallocated sensor messages of one tick (the sim bridge fills and publishes them)."""

    def __init__(self, joint_names: Sequence[str],
                 ft_frames: Mapping[str, str] = FT_FRAME) -> None:
        """``ft_frames``: the wrench messages' frame ids by side (the robot's F/T sites)."""
        self.joint_states = JointState(name=list(joint_names))
        self.imu = Imu()
        self.imu.header.frame_id = IMU_FRAME
        # covariances stay all zero: "unknown" in sensor_msgs/Imu
        self.wrench = {s: WrenchStamped() for s in ("left", "right")}
        for s, m in self.wrench.items():
            m.header.frame_id = ft_frames[s]

    def fill(self, tick: int, frame: SensorFrame, effort: np.ndarray) -> None:
        """Copy ``frame`` (and joint efforts [N m]) into the messages, stamped tick ``tick``."""
        stamp = ns_to_time(tick * TICK_NS)
        js = self.joint_states
        js.header.stamp = stamp
        js.position = frame.q.tolist()
        js.velocity = frame.dq.tolist()
        js.effort = effort.tolist()
        imu = self.imu
        imu.header.stamp = stamp
        w, x, y, z = (float(v) for v in frame.imu_quat)
        o = imu.orientation
        o.w, o.x, o.y, o.z = w, x, y, z
        g, a = imu.angular_velocity, imu.linear_acceleration
        g.x, g.y, g.z = (float(v) for v in frame.imu_gyro)
        a.x, a.y, a.z = (float(v) for v in frame.imu_acc)
        for side, force, torque in (("left", frame.left_force, frame.left_torque),
                                    ("right", frame.right_force, frame.right_torque)):
            m = self.wrench[side]
            m.header.stamp = stamp
            f, t = m.wrench.force, m.wrench.torque
            f.x, f.y, f.z = (float(v) for v in force)
            t.x, t.y, t.z = (float(v) for v in torque)


class RawSensorMessages:
    """The four sensor messages of one tick as serialized bytes (hot path of the sim bridge).

    Same content as :class:`SensorMessages` (the templates are serialized from it); per tick
    only the stamps and float64 values are written, then :meth:`fill` returns the bytes.
    """

    def __init__(self, joint_names: Sequence[str],
                 ft_frames: Mapping[str, str] = FT_FRAME) -> None:
        from rclpy.serialization import serialize_message

        n = len(joint_names)
        msgs = SensorMessages(joint_names, ft_frames)
        msgs.fill(0, SensorFrame(0.0, np.zeros(n), np.zeros(n), np.array((1.0, 0, 0, 0)),
                                 np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
                                 np.zeros(3), np.zeros(3)), np.zeros(n))
        self.js, (self._pos, self._vel, self._eff) = cdr.joint_state_templates(
            serialize_message(msgs.joint_states), n)
        self.imu = cdr.imu_template(serialize_message(msgs.imu))
        self.wrench = {s: cdr.wrench_template(serialize_message(m))
                       for s, m in msgs.wrench.items()}

    def fill(self, tick: int, frame: SensorFrame,
             effort: np.ndarray) -> tuple[bytes, bytes, bytes, bytes]:
        """(joint_states, imu, left wrench, right wrench) bytes of ``frame``, stamped ``tick``."""
        ns = tick * TICK_NS
        js, imu, lw, rw = self.js, self.imu, self.wrench["left"], self.wrench["right"]
        v = js.values
        v[self._pos], v[self._vel], v[self._eff] = frame.q, frame.dq, effort
        iv = imu.values  # orientation x y z w, cov, gyro, cov, acc, cov
        iv[0:3], iv[3] = frame.imu_quat[1:4], frame.imu_quat[0]
        iv[13:16], iv[25:28] = frame.imu_gyro, frame.imu_acc
        lw.values[0:3], lw.values[3:6] = frame.left_force, frame.left_torque
        rw.values[0:3], rw.values[3:6] = frame.right_force, frame.right_torque
        for m in (js, imu, lw, rw):
            m.set_stamp(ns)
        return js.encode(), imu.encode(), lw.encode(), rw.encode()


class RawSensorFrameAssembler:
    """Serialized sensor messages -> the :class:`SensorFrame` of each complete tick.

    :meth:`put` takes one message by kind (``joint_states``, ``imu``, ``left``, ``right``),
    checks it on its own (decodes, sizes, joint names, finite values) and files it under the
    tick of its stamp; it returns the tick once all four kinds of that tick are in (else
    None), and :meth:`frame` is then that tick's frame. Messages are keyed by tick: up to
    :data:`BUFFER_TICKS` incomplete ticks wait for their missing messages, the oldest beyond
    that are dropped. A message that cannot be used raises :class:`ValueError` naming it and
    is dropped alone, so that the real message of its tick still completes the tick:

    * malformed, of the wrong size or joint names, or holding NaN/inf;
    * a stamp that is not a whole tick (a foreign publisher), or more than
      :data:`MAX_AHEAD_TICKS` ahead of the last complete tick, unless two other kinds came
      within :data:`LEAD_TICKS` of it (then this node stalled and the sensors went on: it
      resynchronises to them);
    * a second message of the same kind for the same tick: the first one is kept, unless it
      ran more than :data:`LEAD_TICKS` ahead of every other sensor when it came (a stamp from
      the future: the four real messages of a tick come together); such a tentative message
      never completes a tick, and the second one replaces it.

    Messages of ticks at or before the last complete tick are late and ignored silently.
    Staleness (:meth:`lagging`): a kind that delivered nothing newer than the last complete
    tick while at least two other kinds delivered ticks that far ahead is named; one topic's
    future stamp alone cannot make the others look stale.
    """

    KINDS = ("joint_states", "imu", "left", "right")
    BUFFER_TICKS = 16
    MAX_AHEAD_TICKS = 1000
    #: a message more than this many ticks ahead of every other sensor is tentative (a real
    #: one runs ahead by at most the backlog of its queue, depth 10)
    LEAD_TICKS = 20

    def __init__(self, expected: Sequence[str]) -> None:
        self.expected = tuple(expected)
        self.last_tick = -1  # newest complete tick
        self._partial: dict[int, dict[str, Any]] = {}
        self._newest = dict.fromkeys(self.KINDS, -1)  # newest filed tick per kind
        #: per kind, the newest stamp dropped as more than MAX_AHEAD_TICKS ahead
        self._beyond = dict.fromkeys(self.KINDS, -1)
        self._complete: dict[str, Any] = {}
        self._names: bytes | None = None
        self._order = np.arange(len(self.expected))

    def put(self, kind: str, raw: bytes) -> int | None:
        """File one message; the tick it completes, or None. MessageError: message dropped."""
        try:
            ns = cdr.header_end(raw)[0]
        except CdrError as exc:
            raise MessageError(f"{kind}: malformed message dropped: {exc}") from None
        tick, rem = divmod(ns, TICK_NS)
        if rem or ns < 0:
            raise MessageError(f"{kind}: stamp {ns} ns is not a whole tick of {TICK_NS} ns: "
                             "foreign message dropped")
        if tick <= self.last_tick:
            return None  # late (real time) or a repeat
        if self.last_tick >= 0 and tick > self.last_tick + self.MAX_AHEAD_TICKS:
            # the whole sensor set that far ahead is this node having stalled (SIGSTOP, a
            # long pause): it resynchronises once two other kinds came within LEAD_TICKS of
            # this stamp; one topic's stamp from the future alone is dropped
            self._beyond[kind] = tick
            near = sum(1 for k in self.KINDS if k != kind and abs(
                max(self._newest[k], self._beyond[k]) - tick) <= self.LEAD_TICKS)
            if near < 2:
                raise MessageError(f"{kind}: stamp of tick {tick} is more than "
                                   f"{self.MAX_AHEAD_TICKS} ticks ahead of the last complete "
                                   f"tick {self.last_tick}: message from the future dropped")
        others = max(t for k, t in self._newest.items() if k != kind)
        slot = self._partial.get(tick)
        if slot is not None and kind in slot:
            first = slot[kind]
            if first[0] == raw:
                return None  # the same message again (the bridge re-sends an unanswered tick)
            if not first[2]:
                raise MessageError(f"{kind}: a second message for tick {tick} dropped (the "
                                 "first one is kept)")
            # the first ran ahead of every other sensor (a stamp from the future): replaced
        # a message far ahead of every other sensor is tentative: it never completes a tick,
        # and the real one of its tick, arriving with the others, replaces it
        values = raw, self._decode(kind, raw), others >= 0 and tick > others + self.LEAD_TICKS
        if tick > self._newest[kind]:
            self._newest[kind] = tick
        if slot is None:
            slot = self._partial[tick] = {}
            if len(self._partial) > self.BUFFER_TICKS:
                # drop the tick farthest from the front (the second newest tick of the four
                # kinds, robust to one topic's odd stamps), never the one just opened: a stale
                # tick that can no longer complete, or one from the future
                front = sorted(self._newest.values())[-2]
                del self._partial[max((t for t in self._partial if t != tick),
                                      key=lambda t: abs(t - front))]
        slot[kind] = values
        if len(slot) < len(self.KINDS) or any(v[2] for v in slot.values()):
            return None
        self._complete = slot
        self._partial = {k: v for k, v in self._partial.items() if k > tick}
        self.last_tick = tick
        return tick

    def _decode(self, kind: str, raw: bytes) -> Any:
        """The checked values of one message (MessageError naming the problem)."""
        values: tuple[np.ndarray, ...]
        try:
            if kind == "joint_states":
                start, end = cdr.joint_names_span(raw)
                if raw[start:end] != self._names:
                    order = joint_order(cdr.decode_joint_names(raw, (start, end)),
                                        self.expected)
                    self._order, self._names = order, raw[start:end]
                q, dq, _ = cdr.decode_joint_state(raw, end)
                n = len(self._order)
                if q.shape != (n,) or dq.shape != (n,):
                    raise MessageError(f"{q.size} positions and {dq.size} velocities, expected "
                                     f"{n} each")
                values = (q[self._order], dq[self._order])
            elif kind == "imu":
                values = (cdr.decode_imu(raw)[1],)
            else:
                values = (cdr.decode_wrench(raw)[1],)
        except MessageError as exc:  # CdrError, or the joint names
            raise MessageError(f"{kind}: message dropped: {exc}") from None
        for v in values:
            if not math.isfinite(float(v.dot(v))) and not np.isfinite(v).all():
                raise MessageError(f"{kind}: non-finite value(s) {v.tolist()}: message dropped")
        return values

    def lagging(self, ticks: int) -> dict[str, int]:
        """``{kind: its newest tick}`` of the kinds with nothing newer than the last complete
        tick while two others are at least ``ticks`` ticks past it (empty: nothing stale)."""
        ahead = [k for k, t in self._newest.items() if t >= self.last_tick + ticks]
        if len(ahead) < 2:
            return {}
        return {k: t for k, t in self._newest.items() if t <= self.last_tick}

    def frame(self) -> SensorFrame:
        """SensorFrame of the last complete tick (time [s] = ``stamp_to_seconds``)."""
        c = self._complete
        (q, dq), (imu,), (lw,), (rw,) = (c[k][1] for k in self.KINDS)
        return SensorFrame(
            t=stamp_to_seconds(self.last_tick * TICK_NS), q=q, dq=dq,
            imu_quat=imu[(3, 0, 1, 2),], imu_gyro=imu[13:16].copy(), imu_acc=imu[25:28].copy(),
            left_force=lw[0:3].copy(), left_torque=lw[3:6].copy(),
            right_force=rw[0:3].copy(), right_torque=rw[3:6].copy())


def stamp_tick(msg: JointState | Imu | WrenchStamped) -> int:
    """Tick of a sensor message's header stamp (floor of ns / TICK_NS)."""
    return time_to_ns(msg.header.stamp) // TICK_NS


def _v3(v: object) -> np.ndarray:
    return np.array((v.x, v.y, v.z))  # type: ignore[attr-defined]


def frame_from_msgs(js: JointState, imu: Imu, left: WrenchStamped, right: WrenchStamped,
                    order: np.ndarray) -> SensorFrame:
    """SensorFrame of one tick; ``order`` maps JointState entries to ``JOINT_NAMES`` order.

    Time [s] = ``stamp_to_seconds`` of the joint state stamp. Raises MessageError on a length
    mismatch; NaN/inf are left for :meth:`SensorFrame.check`.
    """
    q = np.asarray(js.position, dtype=float)
    dq = np.asarray(js.velocity, dtype=float)
    n = len(order)
    if q.shape != (n,) or dq.shape != (n,):
        raise MessageError(f"/joint_states has {q.size} positions and {dq.size} velocities, "
                         f"expected {n} each")
    o = imu.orientation
    return SensorFrame(
        t=stamp_to_seconds(time_to_ns(js.header.stamp)), q=q[order], dq=dq[order],
        imu_quat=np.array((o.w, o.x, o.y, o.z)), imu_gyro=_v3(imu.angular_velocity),
        imu_acc=_v3(imu.linear_acceleration),
        left_force=_v3(left.wrench.force), left_torque=_v3(left.wrench.torque),
        right_force=_v3(right.wrench.force), right_torque=_v3(right.wrench.torque))


def joint_order(names: Sequence[str], expected: Sequence[str]) -> np.ndarray:
    """Index array ``idx`` with ``names[idx[i]] == expected[i]``.

    MessageError if ``names`` is not a permutation of ``expected``.
    """
    names = list(names)
    if sorted(names) != sorted(expected) or len(set(names)) != len(names):
        raise MessageError(f"joint names {names} are not a permutation of {list(expected)}")
    return np.array([names.index(n) for n in expected])


# --- joint command ------------------------------------------------------------

def command_msg(msg: Float64MultiArray, tick: int, q: np.ndarray) -> Float64MultiArray:
    """Fill the joint position command [rad] answering tick ``tick`` (label ``tick=<k>``)."""
    msg.layout.dim = [MultiArrayDimension(label=f"tick={tick}", size=len(q), stride=len(q))]
    msg.data = q
    return msg


def command_tick(msg: Float64MultiArray) -> int | None:
    """The tick a command answers, or None when the label carries none (a foreign publisher)."""
    return label_tick([d.label for d in msg.layout.dim[:1]])


def label_tick(labels: Sequence[str]) -> int | None:
    """:func:`command_tick` from the dims' labels (of a serialized command)."""
    if not labels or not labels[0].startswith("tick="):
        return None
    try:
        return int(labels[0][5:])
    except ValueError:
        return None


# --- live parameter sets ----------------------------------------------------------------------
def live_parameters_msg(node: str, tick: int, changes: Mapping[str, Any]) -> Any:
    """The :data:`LIVE_PARAMETERS` event of a live set applied by ``node`` (fully qualified
    name) from ``tick`` on: a ParameterEvent stamped with the tick, its values as
    ``changed_parameters``."""
    return ParameterEvent(stamp=ns_to_time(tick * TICK_NS), node=node, changed_parameters=[
        Parameter(k, value=v).to_parameter_msg() for k, v in changes.items()])


def live_parameters_of(msg: Any) -> tuple[int, str, dict[str, Any]]:
    """(tick, node, values) of a :data:`LIVE_PARAMETERS` event (:func:`live_parameters_msg`);
    MessageError naming the node if its stamp is not a whole tick."""
    ns = time_to_ns(msg.stamp)
    tick, rem = divmod(ns, TICK_NS)
    if rem:
        raise MessageError(f"{LIVE_PARAMETERS} from '{msg.node}': stamp {ns} ns is not a "
                           f"whole tick of {TICK_NS} ns")
    return tick, msg.node, {p.name: parameter_value_to_python(p.value)
                            for p in msg.changed_parameters}
