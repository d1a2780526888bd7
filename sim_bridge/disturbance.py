"""Pushes: external forces on a body of the simulated robot (pure: no ROS, no MuJoCo).

A :class:`Push` is a force [N] (3-vector, world frame) on a named body (default the pelvis),
acting for ``duration`` [s], starting at a sim time ``at_time`` [s] or at a gait phase of a
planned step (``at_step``, ``at_phase``; steps are numbered from 0 as ``gait_step`` of
``cp_walking/cp_command``). :func:`resolve_pushes` turns pushes into :class:`TickPush` es: the
force acts on the physics steps of the ticks ``[start, start + round(duration / dt))``, tick k's
step advancing the simulation from ``k * dt`` to ``(k + 1) * dt``; the first state it changes
is tick ``start + 1``'s (its
readings, computed in MuJoCo's forward pass of the next step, show it from ``start + 2`` on).

Spec strings (``cp-walking simulate --push``, the bridge's ``pushes`` parameter):
``FX,FY,FZ@WHEN:DURATION[:BODY]``, WHEN a sim time [s] or ``stepN.PHASE``
(``30,0,0@1.25:0.1``, ``0,40,0@step2.mid_single_support:0.1:pelvis``). Scenario files
(``--push-file``) list the same as YAML (:func:`load_push_file`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from cp_walking.core.errors import InputError
from cp_walking.core.plan.gait import GaitSchedule

DEFAULT_BODY = "pelvis"
#: gait phases a push can start at, as the fraction of the step's single support window
#: ``[t_start + d/2, t_start + T - d/2]`` (d: the executed double support) at which it starts;
#: ``step_start`` is the step's switch instant ``t_start`` itself
PHASES: dict[str, float | None] = {"step_start": None, "single_support_start": 0.0,
                                   "mid_single_support": 0.5, "single_support_end": 1.0}


class PushError(InputError):
    """A push that cannot be applied (bad field, unknown step or body); names the field."""


@dataclass(frozen=True)
class Push:
    """One push as written: force [N, world], duration [s], a start time [s] or gait phase."""

    force: tuple[float, float, float]
    duration: float
    at_time: float | None = None
    at_step: int | None = None
    at_phase: str | None = None
    body: str = DEFAULT_BODY

    def __post_init__(self) -> None:
        f = tuple(float(v) for v in self.force)
        if len(f) != 3 or not all(math.isfinite(v) for v in f):
            raise PushError(f"push field 'force' = {self.force!r} must be 3 finite values [N]")
        object.__setattr__(self, "force", f)
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise PushError(f"push field 'duration' = {self.duration!r} must be a finite "
                            "duration > 0 [s]")
        if (self.at_time is None) == (self.at_step is None):
            raise PushError("a push needs exactly one of 'at_time' [s] and 'at_phase' "
                            "(step and phase)")
        if self.at_time is not None and not (math.isfinite(self.at_time)
                                             and self.at_time >= 0.0):
            raise PushError(f"push field 'at_time' = {self.at_time!r} must be a finite sim "
                            "time >= 0 [s]")
        if self.at_step is not None:
            if isinstance(self.at_step, bool) or not isinstance(self.at_step, int) \
                    or self.at_step < 0:
                raise PushError(f"push field 'step' = {self.at_step!r} must be a step index "
                                ">= 0")
            if self.at_phase not in PHASES:
                raise PushError(f"push field 'phase' = {self.at_phase!r} must be one of "
                                f"{list(PHASES)}")
        if not isinstance(self.body, str) or not self.body:
            raise PushError(f"push field 'body' = {self.body!r} must be a body name")


@dataclass(frozen=True)
class TickPush:
    """A push resolved to ticks: ``force`` [N, world] on ``body`` during the physics steps of
    ticks ``[start, start + n_ticks)``."""

    force: tuple[float, float, float]
    body: str
    start: int
    n_ticks: int

    @property
    def end(self) -> int:
        """First tick after the push (exclusive)."""
        return self.start + self.n_ticks

    def spec(self, dt: float) -> str:
        """The time-based spec string of this push (``parse_push`` gives it back exactly)."""
        f = ",".join(repr(v) for v in self.force)
        return f"{f}@{self.start * dt!r}:{self.n_ticks * dt!r}:{self.body}"


def _float(text: str, field: str, spec: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise PushError(f"push {spec!r}: field '{field}' = {text!r} is not a number") from None


def parse_push(spec: str) -> Push:
    """A :class:`Push` from ``FX,FY,FZ@WHEN:DURATION[:BODY]`` (module docstring)."""
    if "@" not in spec:
        raise PushError(f"push {spec!r}: expected FX,FY,FZ@WHEN:DURATION[:BODY] (no '@')")
    force_s, rest = spec.split("@", 1)
    parts = force_s.split(",")
    if len(parts) != 3:
        raise PushError(f"push {spec!r}: field 'force' = {force_s!r} must be FX,FY,FZ [N]")
    force = tuple(_float(p, "force", spec) for p in parts)
    fields = rest.split(":")
    if len(fields) not in (2, 3):
        raise PushError(f"push {spec!r}: expected WHEN:DURATION[:BODY] after '@'")
    when, dur = fields[0].strip(), _float(fields[1], "duration", spec)
    body = fields[2].strip() if len(fields) == 3 else DEFAULT_BODY
    try:
        if when.startswith("step"):
            idx, _, phase = when[4:].partition(".")
            if not idx.isdigit():
                raise PushError(f"push {spec!r}: field 'step' = {idx!r} must be a step index "
                                ">= 0 (stepN.PHASE)")
            return Push(force, dur, at_step=int(idx), at_phase=phase or None,  # type: ignore[arg-type]
                        body=body)
        return Push(force, dur, at_time=_float(when, "at_time", spec),  # type: ignore[arg-type]
                    body=body)
    except PushError as exc:
        if str(exc).startswith("push "):
            raise
        raise PushError(f"push {spec!r}: {exc}") from None


def push_from_mapping(d: Any, where: str = "push") -> Push:
    """A :class:`Push` from a scenario entry: ``force: [FX, FY, FZ]``, ``duration``, and
    ``at_time`` or ``at_phase: {step: N, phase: PHASE}``, optionally ``body``."""
    if not isinstance(d, dict):
        raise PushError(f"{where}: must be a mapping, got {d!r}")
    unknown = set(d) - {"force", "duration", "at_time", "at_phase", "body"}
    if unknown:
        raise PushError(f"{where}: unknown field(s) {sorted(unknown)}")
    for key in ("force", "duration"):
        if key not in d:
            raise PushError(f"{where}: field '{key}' is missing")
    force = d["force"]
    if not isinstance(force, list | tuple) or len(force) != 3 or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in force):
        raise PushError(f"{where}: field 'force' = {force!r} must be [FX, FY, FZ] [N]")
    dur = d["duration"]
    if isinstance(dur, bool) or not isinstance(dur, int | float):
        raise PushError(f"{where}: field 'duration' = {dur!r} must be a number [s]")
    at_step = at_phase = at_time = None
    if "at_phase" in d:
        ph = d["at_phase"]
        if not isinstance(ph, dict) or set(ph) != {"step", "phase"}:
            raise PushError(f"{where}: field 'at_phase' = {ph!r} must be {{step: N, phase: "
                            f"{'|'.join(PHASES)}}}")
        at_step, at_phase = ph["step"], ph["phase"]
    if "at_time" in d:
        at_time = d["at_time"]
        if isinstance(at_time, bool) or not isinstance(at_time, int | float):
            raise PushError(f"{where}: field 'at_time' = {at_time!r} must be a number [s]")
        at_time = float(at_time)
    try:
        return Push(tuple(float(v) for v in force), float(dur), at_time, at_step,  # type: ignore[arg-type]
                    at_phase, d.get("body", DEFAULT_BODY))
    except PushError as exc:
        raise PushError(f"{where}: {exc}") from None


def load_push_file(path: str | Path) -> list[Push]:
    """The pushes of a scenario YAML: ``pushes: [ {force, duration, at_time | at_phase,
    body}, ... ]``; PushError naming the file, the entry and the field."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise PushError(f"push file {path}: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("pushes"), list):
        raise PushError(f"push file {path}: expected a mapping with a list 'pushes'")
    return [push_from_mapping(e, f"push file {path}: pushes[{i}]")
            for i, e in enumerate(data["pushes"])]


def resolve_push(push: Push, dt: float, schedule: GaitSchedule | None = None,
                 walk_start: float = 0.0) -> TickPush:
    """The ticks of ``push`` at time step ``dt`` [s]: a gait phase is resolved on
    ``schedule`` (plan time + ``walk_start`` [s] = sim time), then rounded to a tick."""
    if push.at_time is not None:
        t = push.at_time
    else:
        assert push.at_step is not None and push.at_phase is not None
        if schedule is None:
            raise PushError("a push at a gait phase needs the plan's gait schedule")
        if push.at_step >= len(schedule.steps):
            raise PushError(f"push field 'step' = {push.at_step}: the plan has "
                            f"{len(schedule.steps)} steps (0..{len(schedule.steps) - 1})")
        s = schedule.steps[push.at_step]
        frac = PHASES[push.at_phase]
        half = 0.5 * schedule.transfer
        t = walk_start + (s.t_start if frac is None else
                          s.t_start + half + frac * (s.duration - 2.0 * half))
    n = int(round(push.duration / dt))
    if n < 1:
        raise PushError(f"push field 'duration' = {push.duration} s is shorter than half a "
                        f"time step ({dt} s)")
    return TickPush(push.force, push.body, int(round(t / dt)), n)


def push_limit_problem(push: TickPush, dt: float, max_force: float,
                       max_duration: float) -> str | None:
    """Why ``push`` is beyond the bounds (its force's norm above ``max_force`` [N], or its
    duration, ``n_ticks * dt``, above ``max_duration`` [s]), or None."""
    norm = math.sqrt(sum(f * f for f in push.force))
    if norm > max_force:
        return f"force {norm:.6g} N above max_push_force {max_force:g} N"
    if push.n_ticks * dt > max_duration + 1e-12:
        return f"duration {push.n_ticks * dt:.6g} s above max_push_duration {max_duration:g} s"
    return None


def check_push_limits(pushes: Sequence[TickPush], dt: float, max_force: float,
                      max_duration: float) -> None:
    """PushError naming the first push of a run (``simulate`` / ``launch``: ``--push``,
    ``--push-file``) beyond the sim bridge's bounds (:func:`push_limit_problem`)."""
    for tp in pushes:
        problem = push_limit_problem(tp, dt, max_force, max_duration)
        if problem is not None:
            raise PushError(f"push {tp.spec(dt)!r}: {problem} (sim_bridge parameters)")


def resolve_pushes(pushes: Iterable[Push], dt: float, schedule: GaitSchedule | None = None,
                   walk_start: float = 0.0) -> list[TickPush]:
    """:func:`resolve_push` of each push."""
    return [resolve_push(p, dt, schedule, walk_start) for p in pushes]


class PushSchedule:
    """The pushes of a run by tick: :meth:`forces_at` gives the summed force per body acting
    on tick k's step. Pushes may be added while it runs (the bridge's ``sim/push`` topic)."""

    def __init__(self, pushes: Sequence[TickPush] = ()) -> None:
        self.pushes: list[TickPush] = list(pushes)
        self._applied: dict[str, tuple[float, float, float]] = {}

    def add(self, push: TickPush) -> None:
        """Schedule one more push."""
        self.pushes.append(push)

    def __bool__(self) -> bool:
        return bool(self.pushes)

    def forces_at(self, tick: int) -> dict[str, tuple[float, float, float]]:
        """Body -> summed force [N, world] acting on the physics step of ``tick`` (only the
        bodies pushed then)."""
        out: dict[str, tuple[float, float, float]] = {}
        for p in self.pushes:
            if p.start <= tick < p.end:
                f = out.get(p.body, (0.0, 0.0, 0.0))
                out[p.body] = (f[0] + p.force[0], f[1] + p.force[1], f[2] + p.force[2])
        return out

    def apply(self, sim: ForceTarget, tick: int) -> dict[str, tuple[float, float, float]]:
        """Set on ``sim`` the forces acting on ``tick``'s step (only when they change) and
        return them (empty: none)."""
        if not self.pushes:
            return _NONE
        f = self.forces_at(tick)
        if f != self._applied:
            sim.set_external_forces(f)
            self._applied = f
        return f

    def check_bodies(self, sim: ForceTarget) -> None:
        """Raise (naming it) if a push's body is not in ``sim``'s model."""
        for p in self.pushes:
            try:
                sim.body_id(p.body)
            except ValueError as exc:
                raise PushError(f"push field 'body': {exc}") from None


_NONE: dict[str, tuple[float, float, float]] = {}


class ForceTarget(Protocol):
    """What :meth:`PushSchedule.apply` needs of a simulation (:class:`~sim_bridge.physics.
    BipedSim`)."""

    def set_external_forces(self, forces: Mapping[str, tuple[float, float, float]]) -> None:
        ...

    def body_id(self, name: str) -> int:
        ...
