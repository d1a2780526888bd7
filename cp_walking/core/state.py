"""The data passed between the control stages (and, flattened, between the ROS nodes).

Each record has a fixed field layout (``FIELDS``) so it can travel as one labelled
``std_msgs/Float64MultiArray`` per tick without loss: float64 in, float64 out, bit-identical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from cp_walking.core.errors import InputError
from cp_walking.core.validation import require_finite, require_finite_scalar


class ContactState(Enum):
    """Which feet are in contact; ``LEFT`` = single support on the left foot only."""

    NONE = "none"
    LEFT = "left"
    RIGHT = "right"
    DOUBLE = "double"

    @property
    def left(self) -> bool:
        """True when the left foot is in contact."""
        return self is ContactState.LEFT or self is ContactState.DOUBLE

    @property
    def right(self) -> bool:
        """True when the right foot is in contact."""
        return self is ContactState.RIGHT or self is ContactState.DOUBLE


def contact_state_from_flags(left: bool, right: bool) -> ContactState:
    """Map the two per-foot contact flags to a :class:`ContactState`."""
    if left:
        return ContactState.DOUBLE if right else ContactState.LEFT
    return ContactState.RIGHT if right else ContactState.NONE


class GaitPhase(Enum):
    """Phase of the gait state machine (:class:`cp_walking.core.plan.gait.GaitStateMachine`).

    ``STANDING``: before the first step (the initial CP shift) and after the last one, both
    feet support; ``DOUBLE_SUPPORT``: the transfer window centred on a step switch, both feet
    support; ``SINGLE_SUPPORT``: the planned swing window of a step, only the stance foot
    supports the ZMP; ``FALLEN``: the CP controller detected a fall from the sensors, the
    walk has stopped and the whole-body stage holds its safe posture (terminal).
    """

    STANDING = "standing"
    DOUBLE_SUPPORT = "double_support"
    SINGLE_SUPPORT = "single_support"
    FALLEN = "fallen"


class SwingStatus(Enum):
    """The swing foot of the step in progress: ``NONE`` (no step), ``ON_GROUND`` (not lifted
    yet; past the lift-off time it waits for the stance foot's contact: a late lift-off),
    ``SWINGING`` (lifted off), ``LANDED`` (touch-down confirmed by its F/T sensor)."""

    NONE = "none"
    ON_GROUND = "on_ground"
    SWINGING = "swinging"
    LANDED = "landed"


@dataclass(frozen=True, slots=True)
class GaitState:
    """Output of the gait state machine at one tick.

    ``phase``; ``step`` the index of the step in progress (-1 when standing or fallen);
    ``support`` the feet the plan lets carry the ZMP (``DOUBLE`` except in single support: the
    stance foot); ``swing`` the swing foot's status; ``swing_phase`` s in [0, 1] of its
    trajectory, from lift-off to the planned landing (0 before lift-off, frozen at touch-down).
    """

    phase: GaitPhase
    step: int
    support: ContactState
    swing: SwingStatus
    swing_phase: float


#: ContactState <-> float code in the flattened state vector.
CONTACT_CODES = {ContactState.NONE: 0, ContactState.LEFT: 1, ContactState.RIGHT: 2,
                 ContactState.DOUBLE: 3}
_CONTACT_FROM_CODE = {v: k for k, v in CONTACT_CODES.items()}
#: GaitPhase / SwingStatus <-> float code in the flattened CP command
PHASE_CODES = {p: float(i) for i, p in enumerate(GaitPhase)}
SWING_CODES = {w: float(i) for i, w in enumerate(SwingStatus)}
_PHASE_FROM_CODE = {int(v): k for k, v in PHASE_CODES.items()}
_SWING_FROM_CODE = {int(v): k for k, v in SWING_CODES.items()}


def _code(name: str, table: dict[int, Any], value: float) -> Any:
    """The enum member of a float code; InputError naming the field if there is none."""
    member = table.get(int(round(value))) if abs(value) < 1e9 else None
    if member is None or value != round(value):
        raise InputError(f"{name} = {value!r} is not one of the codes {sorted(table)}")
    return member


def contact_from_code(value: float, name: str = "contact") -> ContactState:
    """The :class:`ContactState` of a float ``contact`` code (:data:`CONTACT_CODES`);
    InputError naming ``name`` if it is not one of the codes."""
    state: ContactState = _code(name, _CONTACT_FROM_CODE, value)
    return state


def _layout(spec: tuple[tuple[str, int], ...]) -> tuple[tuple[str, ...], dict[str, slice]]:
    labels: list[str] = []
    slices: dict[str, slice] = {}
    i = 0
    for name, n in spec:
        slices[name] = slice(i, i + n)
        labels.extend([name] if n == 1 else [f"{name}_{k}" for k in range(n)])
        i += n
    return tuple(labels), slices


_STATE_SPEC = (
    ("t", 1), ("com", 3), ("com_vel", 3), ("cp", 2), ("omega", 1), ("zmp", 2),
    ("zmp_valid", 1), ("force", 3), ("z_ddot", 1), ("moment_terms", 2), ("contact", 1),
    ("left_foot", 4), ("right_foot", 4), ("anchor_left", 1), ("tilt", 1),
)
STATE_FIELDS, _STATE_SLICES = _layout(_STATE_SPEC)
_STATE_VECTOR_SLICES = tuple(_STATE_SLICES[n] for n in (
    "com", "com_vel", "cp", "zmp", "force", "moment_terms", "left_foot", "right_foot"))
_STATE_SCALAR_INDEX = tuple(_STATE_SLICES[n].start for n in (
    "t", "omega", "zmp_valid", "z_ddot", "contact", "anchor_left", "tilt"))


@dataclass
class EstimatedState:
    """Robot state estimated from joint encoders, the pelvis IMU and the two foot F/T sensors.

    Units: t [s] (sim time); com, com_vel [m, m/s] world; cp [m] (2) with omega(t) = sqrt(g/z)
    (eq. 2); zmp [m] measured ZMP on the ground (2); force [N] total ground reaction (world);
    z_ddot [m/s^2] = F_z/m - g; moment_terms [N m] the multi-body terms of (13) per horizontal
    axis (see :func:`cp_walking.core.control.lip.multibody_moment_terms`); contact: feet in
    contact;
    left_foot/right_foot: estimated sole poses (x [m], y [m], z [m], yaw [rad]);
    anchor_left: 1.0 when
    the kinematic chain is anchored at the left foot; tilt [rad]: the pelvis tilt from the
    vertical by the IMU's own attitude (before the stance-foot tilt correction; the fall
    detector's, :mod:`cp_walking.core.control.fall_detection`).
    """

    t: float
    com: np.ndarray
    com_vel: np.ndarray
    cp: np.ndarray
    omega: float
    zmp: np.ndarray
    zmp_valid: bool
    force: np.ndarray
    z_ddot: float
    moment_terms: np.ndarray
    contact: ContactState
    left_foot: np.ndarray
    right_foot: np.ndarray
    anchor_left: bool
    tilt: float

    def foot_xy_yaw(self, side: str) -> np.ndarray:
        """(x, y, yaw) of one sole, as the support polygon needs it."""
        pose = self.left_foot if side == "left" else self.right_foot
        return pose[[0, 1, 3]]

    def to_array(self, out: np.ndarray | None = None) -> np.ndarray:
        """Flatten into a float64 vector laid out as :data:`STATE_FIELDS`."""
        a = np.empty(len(STATE_FIELDS)) if out is None else out
        s = _STATE_SLICES
        a[0] = self.t
        a[s["com"]] = self.com
        a[s["com_vel"]] = self.com_vel
        a[s["cp"]] = self.cp
        a[s["omega"]] = self.omega
        a[s["zmp"]] = self.zmp
        a[s["zmp_valid"]] = float(self.zmp_valid)
        a[s["force"]] = self.force
        a[s["z_ddot"]] = self.z_ddot
        a[s["moment_terms"]] = self.moment_terms
        a[s["contact"]] = CONTACT_CODES[self.contact]
        a[s["left_foot"]] = self.left_foot
        a[s["right_foot"]] = self.right_foot
        a[s["anchor_left"]] = float(self.anchor_left)
        a[s["tilt"]] = self.tilt
        return a

    @classmethod
    def from_array(cls, a: np.ndarray) -> EstimatedState:
        """Inverse of :meth:`to_array`; raises naming the field on a NaN/inf.

        1 kHz path: one finiteness test of the whole vector (per field only to name a bad
        one), one copy; the vector fields are views of that private copy."""
        a = _checked_copy(a, len(STATE_FIELDS), "state", _STATE_SLICES)
        v = a.tolist()
        com, vel, cp, zmp, force, moments, left, right = map(a.__getitem__, _STATE_VECTOR_SLICES)
        t, omega, valid, z_ddot, contact, anchor, tilt = (v[i] for i in _STATE_SCALAR_INDEX)
        return cls(t=t, com=com, com_vel=vel, cp=cp, omega=omega, zmp=zmp,
                   zmp_valid=valid > 0.5, force=force, z_ddot=z_ddot, moment_terms=moments,
                   contact=contact_from_code(contact, "state.contact"), left_foot=left,
                   right_foot=right, anchor_left=anchor > 0.5, tilt=tilt)


def _checked_copy(a: np.ndarray, n: int, what: str, slices: dict[str, slice]) -> np.ndarray:
    """A float64 copy of the flat vector ``a`` of ``n`` values; ValueError on a wrong size,
    NonFiniteInputError naming the first non-finite field (``what.field``)."""
    a = np.array(a, dtype=float)
    if a.shape != (n,):
        raise InputError(f"{what} vector has {a.size} values, expected {n}")
    if not math.isfinite(a.dot(a)):  # a sum of squares is finite iff every entry is ...
        for name, sl in slices.items():  # ... or it overflowed: the exact check decides
            require_finite(f"{what}.{name}", a[sl])
    return a


_CMD_SPEC = (
    ("t", 1), ("xi_d", 2), ("xi_target", 2), ("zmp_desired", 2), ("zmp_projected", 2),
    ("projected", 1), ("segment", 1), ("gait_phase", 1), ("gait_step", 1), ("support", 1),
    ("swing", 1), ("swing_phase", 1), ("plan_revision", 1),
)
CP_COMMAND_FIELDS, _CMD_SLICES = _layout(_CMD_SPEC)


@dataclass
class CpCommand:
    """Output of the CP controller at one tick (section VI, Fig. 6).

    xi_d, xi_target [m]: reference CP (9) and target CP (10); zmp_desired [m]: p_d of the CP law
    ((5) or (17)-(18)); zmp_projected [m]: p_p, its Euclidean projection onto the support polygon
    (section IV); projected: whether the projection moved p_d; segment: reference segment index;
    gait: the gait state machine's state, which the whole-body stage follows; plan_revision:
    the revision of the footstep plan the command was computed with (0: the planner's; each
    step adjustment makes the next, :mod:`cp_walking.core.control.step_adjustment`), the one
    the whole-body stage must use for this tick.
    """

    t: float
    xi_d: np.ndarray
    xi_target: np.ndarray
    zmp_desired: np.ndarray
    zmp_projected: np.ndarray
    projected: bool
    segment: int
    gait: GaitState
    plan_revision: int = 0

    def to_array(self, out: np.ndarray | None = None) -> np.ndarray:
        """Flatten into a float64 vector laid out as :data:`CP_COMMAND_FIELDS`."""
        a = np.empty(len(CP_COMMAND_FIELDS)) if out is None else out
        s = _CMD_SLICES
        a[0] = self.t
        a[s["xi_d"]] = self.xi_d
        a[s["xi_target"]] = self.xi_target
        a[s["zmp_desired"]] = self.zmp_desired
        a[s["zmp_projected"]] = self.zmp_projected
        a[s["projected"]] = float(self.projected)
        a[s["segment"]] = float(self.segment)
        g = self.gait
        a[s["gait_phase"]] = PHASE_CODES[g.phase]
        a[s["gait_step"]] = float(g.step)
        a[s["support"]] = CONTACT_CODES[g.support]
        a[s["swing"]] = SWING_CODES[g.swing]
        a[s["swing_phase"]] = g.swing_phase
        a[s["plan_revision"]] = float(self.plan_revision)
        return a

    @classmethod
    def from_array(cls, a: np.ndarray) -> CpCommand:
        """Inverse of :meth:`to_array`; raises naming the field on a NaN/inf (one test of
        the whole vector, one copy, views: see :meth:`EstimatedState.from_array`)."""
        a = _checked_copy(a, len(CP_COMMAND_FIELDS), "cp_command", _CMD_SLICES)
        v = a.tolist()
        s = _CMD_SLICES
        gait = GaitState(_code("cp_command.gait_phase", _PHASE_FROM_CODE,
                               v[s["gait_phase"].start]),
                         int(round(v[s["gait_step"].start])),
                         contact_from_code(v[s["support"].start], "cp_command.support"),
                         _code("cp_command.swing", _SWING_FROM_CODE, v[s["swing"].start]),
                         v[s["swing_phase"].start])
        return cls(t=v[0], xi_d=a[s["xi_d"]], xi_target=a[s["xi_target"]],
                   zmp_desired=a[s["zmp_desired"]], zmp_projected=a[s["zmp_projected"]],
                   projected=v[s["projected"].start] > 0.5,
                   segment=int(round(v[s["segment"].start])), gait=gait,
                   plan_revision=int(round(v[s["plan_revision"].start])))


def check_state(state: EstimatedState) -> None:
    """Raise :class:`NonFiniteInputError` naming the first non-finite field of ``state``.

    Cheap when all are finite (one concatenation, one sum of squares), so every stage can
    afford it per tick.
    """
    t, zdd, w, tilt = float(state.t), float(state.z_ddot), float(state.omega), float(state.tilt)
    acc = t * t + zdd * zdd + w * w + tilt * tilt  # overflows to inf (not an error) if huge
    try:
        v = np.concatenate((state.com, state.com_vel, state.cp, state.zmp, state.force,
                            state.moment_terms, state.left_foot, state.right_foot), dtype=float)
        acc += float(v.dot(v))
    except (ValueError, TypeError):  # a field of the wrong shape or type: per field below
        acc = math.inf
    if not math.isfinite(acc):
        for name in ("t", "z_ddot", "omega", "tilt"):
            require_finite_scalar(f"state.{name}", getattr(state, name))
        for name in _STATE_VECTORS:
            require_finite(f"state.{name}", getattr(state, name))


_STATE_VECTORS = ("com", "com_vel", "cp", "zmp", "force", "moment_terms", "left_foot",
                  "right_foot")


#: the simulator's ground truth of one tick (evaluation only: ``/sim/ground_truth``, the
#: in-process loop's log): CoM [m], CoM velocity [m/s], pelvis position [m] and quaternion
#: (w, x, y, z), the fallen flag (pelvis below fall_height or a non-foot floor contact), the
#: largest tilt of a loaded sole [rad] and a loaded sole on an edge (1/0)
GROUND_TRUTH_FIELDS = (
    "t", "com_x", "com_y", "com_z", "com_vel_x", "com_vel_y", "com_vel_z",
    "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz", "fallen",
    "sole_tilt", "sole_edge")
#: index of each field of :data:`GROUND_TRUTH_FIELDS`
GT = {name: i for i, name in enumerate(GROUND_TRUTH_FIELDS)}
