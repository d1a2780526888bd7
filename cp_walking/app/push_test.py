"""``cp-walking push-test``: the largest push impulse [N s] the walk survives, by bisection.

The push (:class:`~sim_bridge.disturbance.Push`): a horizontal force on the pelvis for
``duration`` (0.1 s) from mid single support of the plan's second step (0-based step 1,
``step1.mid_single_support``; the paper plan by default), force = impulse / duration. Its
direction (:func:`direction_vectors`) is taken in the frame of that step's stance foot (its
yaw): ``forward``, ``backward``, ``inward`` (toward the stance foot's side: in the paper plan
step 1 swings the left foot, so inward is -y) and ``outward``.

A walk survives when :func:`~cp_walking.app.runner.run_walk` ends with ``metrics["fell"]``
false and every planned step made (``steps_completed == steps_planned``); a walk that raises a
:class:`~cp_walking.core.errors.CpWalkingError` (a state the stages refuse to go on from)
counts as a fall, its message kept in the result's ``errors``. A bad parameter or push is an
input error of the command (checked before the searches start), and any other exception is a
bug: it propagates, from a worker process too, and ends the command with its traceback.

The search (:func:`bisect_impulse`, pure) runs on the grid of ``resolution`` (0.5 N s): the
survived lower bound starts at 0 (the undisturbed walk is assumed to walk; it is not rerun),
the upper bound is bracketed from ``start`` (5 N s) by doubling until a fall, at most up to
``cap`` (80 N s; never falling there is reported as above the cap), then bisected until
hi - lo = resolution; the result is lo, the largest survived impulse. **Bisection assumes that
survival is monotone in the impulse**, which a walking robot need not be (a push may be
survived that a smaller one is not, e.g. when it happens to speed up a step); every tried
impulse and its outcome is in the result's ``tried``, so a reader can see what was walked.

Each combination of law x step adjustment (the ``cp_controller`` parameter
``step_adjustment``, as an override of :func:`run_walk`) x direction is one search, run in a
pool of ``--jobs`` spawned processes; the walks are deterministic, so the results do not depend
on the number of jobs.

``--plot-recovery OUT.png --impulse X --direction D`` walks one pushed walk instead and plots
it (:func:`~cp_walking.app.evaluation.recovery_plot.plot_recovery`).

Exit code: 0 done (whatever the figures), 1 only for ``--plot-recovery`` when the plotted walk
fell, 2 for a bad argument, plan or params file.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cp_walking.app.arg_types import positive_int
from cp_walking.app.suite import SuiteError, check_params, each_finished
from cp_walking.core.errors import CpWalkingError, ParameterError, PlanError
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE
from cp_walking.core.plan.footsteps import FootstepPlan, feet_before_steps, load_plan, other_side

if TYPE_CHECKING:
    from cp_walking.app.bag_commands import Subparsers
    from sim_bridge.disturbance import Push

LAWS = ("lip", "extended")
DIRECTIONS = ("forward", "backward", "inward", "outward")
DEFAULT_PLAN = CONFIG_DIR / "paper_plan.yaml"
#: a grid point within this fraction of ``resolution`` of an impulse is that impulse
_GRID_TOL = 1e-9


class PushTestError(CpWalkingError, ValueError):
    """An unusable argument, plan or params file of the push test (exit code 2)."""


# ---------------------------------------------------------------- the search (pure)


@dataclass(frozen=True)
class Bisection:
    """Outcome of :func:`bisect_impulse`: the largest survived impulse [N s] (0.0 when none
    was), whether even ``cap`` was survived (then the true figure is above it), and every
    tried impulse [N s] with its outcome, in the order tried."""

    max_survived: float
    above_cap: bool
    tried: tuple[tuple[float, bool], ...]

    @property
    def runs(self) -> int:
        """Number of walks the search took."""
        return len(self.tried)


def _grid(value: float, resolution: float, name: str) -> int:
    """``value`` [N s] as a whole number of ``resolution`` steps; PushTestError otherwise."""
    n = round(value / resolution)
    if n < 1 or abs(n * resolution - value) > _GRID_TOL * resolution:
        raise PushTestError(f"{name} = {value!r} N s must be a positive multiple of the "
                            f"resolution {resolution!r} N s")
    return n


def bisect_impulse(survives: Callable[[float], bool], resolution: float = 0.5,
                   start: float = 5.0, cap: float = 80.0) -> Bisection:
    """The largest impulse [N s] on the grid of ``resolution`` [N s] that ``survives``, found
    by bracketing then bisection (module docstring): survived lower bound 0 (not tried), upper
    bound from ``start`` doubled until ``survives`` is false or ``cap`` is reached (``start``
    and ``cap`` multiples of ``resolution``, ``start`` <= ``cap``), then halving until
    hi - lo = resolution. Assumes survival is monotone in the impulse: it returns *a* boundary
    between a survived and a fatal impulse, the largest one only when it is monotone."""
    if not (math.isfinite(resolution) and resolution > 0.0):
        raise PushTestError(f"resolution = {resolution!r} N s must be > 0")
    start_n, cap_n = _grid(start, resolution, "start"), _grid(cap, resolution, "cap")
    if start_n > cap_n:
        raise PushTestError(f"start = {start!r} N s must not exceed cap = {cap!r} N s")
    tried: list[tuple[float, bool]] = []

    def walk(n: int) -> bool:
        ok = bool(survives(n * resolution))
        tried.append((n * resolution, ok))
        return ok

    lo, n = 0, start_n
    while walk(n):
        lo = n
        if n == cap_n:
            return Bisection(cap_n * resolution, True, tuple(tried))
        n = min(2 * n, cap_n)
    hi = n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if walk(mid):
            lo = mid
        else:
            hi = mid
    return Bisection(lo * resolution, False, tuple(tried))


# ---------------------------------------------------------------- the pushes


def direction_vectors(plan: FootstepPlan, step: int = 1) -> dict[str, tuple[float, float]]:
    """Unit vectors (x, y) [world] of the :data:`DIRECTIONS` for a push during ``step``
    (0-based): forward along the yaw of that step's stance foot (the foot that does not
    swing), inward toward the stance foot's side (stance right: -y for yaw 0), backward and
    outward their opposites."""
    if not 0 <= step < len(plan.steps):
        raise PushTestError(f"push step {step}: the plan has {len(plan.steps)} steps "
                            f"(0..{len(plan.steps) - 1})")
    stance_side = other_side(plan.steps[step].side)
    yaw = feet_before_steps(plan)[step][stance_side].yaw
    c, s = math.cos(yaw), math.sin(yaw)
    sign = -1.0 if stance_side == "right" else 1.0  # the stance foot's side of the left axis
    vectors = {"forward": (c, s), "backward": (-c, -s),
               "inward": (-s * sign, c * sign), "outward": (s * sign, -c * sign)}
    return {k: (x + 0.0, y + 0.0) for k, (x, y) in vectors.items()}  # no -0.0


def axis_label(v: Sequence[float]) -> str:
    """``+x``, ``-y``, ... for an axis-aligned unit vector, else ``(x, y)`` to 2 decimals."""
    for k, axis in enumerate("xy"):
        if abs(abs(v[k]) - 1.0) < 1e-9:
            return f"{'+' if v[k] > 0 else '-'}{axis}"
    return f"({v[0]:.2f}, {v[1]:.2f})"


@dataclass(frozen=True)
class PushSetup:
    """Where, how long and how finely to push: ``duration`` [s] on ``body`` from ``phase``
    of plan step ``step`` (0-based); the search grid ``resolution``, its first bracket
    ``start`` and its ``cap`` [N s] (:func:`bisect_impulse`)."""

    duration: float = 0.1
    step: int = 1
    phase: str = "mid_single_support"
    body: str = "pelvis"
    resolution: float = 0.5
    start: float = 5.0
    cap: float = 80.0

    def push(self, impulse: float, unit: Sequence[float]) -> Push:
        """The :class:`Push` of ``impulse`` [N s] along the unit vector ``unit`` (x, y)."""
        from sim_bridge.disturbance import Push

        f = impulse / self.duration
        return Push((f * unit[0], f * unit[1], 0.0), self.duration, at_step=self.step,
                    at_phase=self.phase, body=self.body)

    @property
    def when(self) -> str:
        """The push's start as a spec (``step1.mid_single_support``)."""
        return f"step{self.step}.{self.phase}"

    def check(self, plan: FootstepPlan) -> None:
        """PushTestError naming the field for a setup that cannot run on ``plan``."""
        from sim_bridge.disturbance import PushError

        direction_vectors(plan, self.step)
        bisect_impulse(lambda _i: False, self.resolution, self.start, self.cap)  # the grid
        try:
            self.push(self.resolution, (1.0, 0.0))
        except PushError as exc:
            raise PushTestError(str(exc)) from None


@dataclass(frozen=True)
class Combination:
    """One search: CP law, step adjustment on or off, push direction."""

    law: str
    step_adjustment: bool
    direction: str

    def overrides(self) -> dict[str, dict[str, Any]]:
        """The ``run_walk`` overrides of this combination."""
        return {"cp_controller": {"step_adjustment": self.step_adjustment}}


def combinations(laws: Iterable[str], adjustments: Iterable[bool],
                 directions: Iterable[str]) -> list[Combination]:
    """Every law x step adjustment x direction, in that nesting order."""
    dirs, adj = list(directions), list(adjustments)
    return [Combination(law, a, d) for law in laws for a in adj for d in dirs]


def walk_survives(plan: FootstepPlan, combo: Combination, push: Push,
                  params_file: str | Path = DEFAULT_PARAMS_FILE) -> tuple[bool, str | None]:
    """Walk ``plan`` with ``push`` in the configuration of ``combo``: (survived, the error
    message of a walk that raised a :class:`CpWalkingError`, else None). Survived: no fall and
    every planned step. A bad parameter or push, and any exception that is not a
    :class:`CpWalkingError` (a bug), propagates."""
    from cp_walking.app.runner import run_walk  # MuJoCo and pinocchio: in the worker only
    from sim_bridge.disturbance import PushError

    try:
        m = run_walk(plan, combo.law, params_file, pushes=[push],
                     overrides=combo.overrides()).metrics
    except (ParameterError, PushError):
        raise  # bad input, not an outcome (checked before the searches start)
    except CpWalkingError as exc:  # a walk the stages refuse to go on with is a fall
        return False, f"{type(exc).__name__}: {exc}"
    return (not m["fell"] and m["steps_completed"] == m["steps_planned"]), None


def search(plan: FootstepPlan, combo: Combination, setup: PushSetup,
           params_file: str | Path = DEFAULT_PARAMS_FILE) -> dict[str, Any]:
    """One combination's :func:`bisect_impulse` over real walks; its result row (JSON-ready)
    with the wall time [s] under ``wall_time_s`` (not deterministic: drop it to compare)."""
    unit = direction_vectors(plan, setup.step)[combo.direction]
    errors: list[list[Any]] = []

    def survives(impulse: float) -> bool:
        ok, err = walk_survives(plan, combo, setup.push(impulse, unit), params_file)
        if err is not None:
            errors.append([impulse, err])
        return ok

    t0 = time.perf_counter()
    b = bisect_impulse(survives, setup.resolution, setup.start, setup.cap)
    return {"law": combo.law, "step_adjustment": combo.step_adjustment,
            "direction": combo.direction, "max_impulse_Ns": b.max_survived,
            "above_cap": b.above_cap, "force_direction": [unit[0], unit[1]],
            "tried": [[i, ok] for i, ok in b.tried], "runs": b.runs, "errors": errors,
            "push_at": setup.when, "push_duration_s": setup.duration, "body": setup.body,
            "resolution_Ns": setup.resolution, "cap_Ns": setup.cap,
            "wall_time_s": time.perf_counter() - t0}


def run_push_test(plan: FootstepPlan, combos: Sequence[Combination], setup: PushSetup,
                  params_file: str | Path = DEFAULT_PARAMS_FILE, jobs: int = 2,
                  say: Callable[[str], None] = lambda _s: None) -> list[dict[str, Any]]:
    """Every combination's :func:`search`; the rows in ``combos`` order. ``jobs`` > 1: a
    pool of spawned processes, one search per task (:func:`~cp_walking.app.suite.
    each_finished`: an exception in a worker propagates); ``say`` gets a line per finished
    one."""
    rows: list[dict[str, Any] | None] = [None] * len(combos)

    def finish(i: int, row: dict[str, Any]) -> None:
        rows[i] = row
        done = sum(r is not None for r in rows)
        say(f"[push-test] {done}/{len(combos)} {row['law']}, step adjustment "
            f"{'on' if row['step_adjustment'] else 'off'}, {row['direction']}: "
            f"{_cell(row)} N s ({row['runs']} walks, {row['wall_time_s']:.1f} s)")

    calls = [(plan, c, setup, str(params_file)) for c in combos]
    for i, row in each_finished(search, calls, jobs):
        finish(i, row)
    return rows  # type: ignore[return-value]


# ---------------------------------------------------------------- output


def _cell(row: dict[str, Any] | None) -> str:
    if row is None:
        return "-"
    return f"{'>' if row['above_cap'] else ''}{row['max_impulse_Ns']:.1f}"


def format_table(rows: Sequence[dict[str, Any]], markdown: bool = False) -> str:
    """Rows law x step adjustment (in order of appearance), columns the directions (in
    :data:`DIRECTIONS` order, with their world axis), cells the largest survived impulse
    [N s] (``>cap`` when the cap was survived; ``-`` not run)."""
    dirs = [d for d in DIRECTIONS if any(r["direction"] == d for r in rows)]
    axis = {r["direction"]: axis_label(r["force_direction"]) for r in rows}
    keys = list(dict.fromkeys((r["law"], r["step_adjustment"]) for r in rows))
    by = {(r["law"], r["step_adjustment"], r["direction"]): r for r in rows}
    head = ["law", "step adjustment", *(f"{d} {axis[d]} [N s]" for d in dirs)]
    body = [[law, "on" if adj else "off", *(_cell(by.get((law, adj, d))) for d in dirs)]
            for law, adj in keys]
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
        return "\n".join(lines + ["| " + " | ".join(c) + " |" for c in body])
    table = [head, *body]
    widths = [max(len(line[i]) for line in table) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                               for i, (c, w) in enumerate(zip(line, widths, strict=True)))
                     .rstrip() for line in table)


def write_json(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """``{"results": [row, ...]}`` (strict JSON) at ``path``."""
    Path(path).write_text(json.dumps({"results": list(rows)}, indent=2, allow_nan=False)
                          + "\n")


# ---------------------------------------------------------------- the recovery plot


@dataclass
class PelvisRecorder:
    """A read-only ``run_walk`` frame hook: the pelvis position (x, y) [m] at each logged
    tick."""

    ticks: list[int] = field(default_factory=list)
    xy: list[tuple[float, float]] = field(default_factory=list)

    def __call__(self, tick: int, sim: Any) -> None:  # noqa: ANN401 - a BipedSim
        pos, _quat = sim.base_pose()
        self.ticks.append(tick)
        self.xy.append((float(pos[0]), float(pos[1])))

    def at(self, tick: int) -> tuple[float, float]:
        """The pelvis position at the first logged tick >= ``tick`` (else the last one)."""
        for k, xy in zip(self.ticks, self.xy, strict=True):
            if k >= tick:
                return xy
        return self.xy[-1]


def plot_recovery_walk(plan: FootstepPlan, combo: Combination, impulse: float,
                       setup: PushSetup, path: str | Path,
                       params_file: str | Path = DEFAULT_PARAMS_FILE,
                       title: str = "") -> dict[str, Any]:
    """Walk ``plan`` pushed with ``impulse`` [N s] in ``combo``'s direction and write the
    :func:`~cp_walking.app.evaluation.recovery_plot.plot_recovery` PNG to ``path``; returns
    the walk's metrics."""
    from cp_walking.app.evaluation.recovery_plot import plot_recovery
    from cp_walking.app.runner import run_walk

    unit = direction_vectors(plan, setup.step)[combo.direction]
    pelvis = PelvisRecorder()
    res = run_walk(plan, combo.law, params_file, frame_hook=pelvis,
                   pushes=[setup.push(impulse, unit)], overrides=combo.overrides())
    (push,) = res.pushes
    # the adapted footsteps: the last plan revision the walk used
    used = int(res.log.column("plan_revision")[-1]) if res.log.n else 0
    plot_recovery(res.log, plan, push, pelvis.at(push.start), path, title=title or (
        f"{combo.law}, step adjustment {'on' if combo.step_adjustment else 'off'}: "
        f"{impulse:g} N s {combo.direction} at {setup.when} (footprint {setup.step + 1})"),
        adapted=res.revisions[used].plan if used else None)
    return res.metrics


# ---------------------------------------------------------------- command line


def _setup_from_args(args: argparse.Namespace) -> PushSetup:
    return PushSetup(duration=args.duration, resolution=args.resolution, start=args.start,
                     cap=args.cap)


def _laws(args: argparse.Namespace, one: bool) -> tuple[str, ...]:
    if args.controller is None:
        return ("extended",) if one or args.quick else LAWS
    if args.controller == "both":
        if one:
            raise PushTestError("--plot-recovery walks one law: --controller lip or extended")
        return LAWS
    return (args.controller,)


def _adjustments(args: argparse.Namespace, one: bool) -> tuple[bool, ...]:
    if args.step_adjustment is None:
        return (False,) if one else (False, True)
    if args.step_adjustment == "both":
        if one:
            raise PushTestError("--plot-recovery walks one configuration: --step-adjustment "
                                "on or off")
        return (False, True)
    return (args.step_adjustment == "on",)


def _prepare(args: argparse.Namespace) -> tuple[FootstepPlan, PushSetup, list[Combination]]:
    """Check every argument, the plan and the params file; PushTestError on the first bad."""
    one = args.plot_recovery is not None
    if one and args.impulse is None:
        raise PushTestError("--plot-recovery needs --impulse X [N s]")
    if not one and args.impulse is not None:
        raise PushTestError("--impulse is for --plot-recovery only")
    if one and (args.json or args.markdown):
        raise PushTestError("--json and --markdown are for the search, not --plot-recovery")
    if one and not (math.isfinite(args.impulse) and args.impulse > 0.0):
        raise PushTestError(f"--impulse = {args.impulse!r} must be > 0 [N s]")
    directions = tuple(dict.fromkeys(args.direction or DIRECTIONS))
    if one and len(directions) != 1:
        raise PushTestError("--plot-recovery walks one push: give one --direction")
    for out in (args.json, args.plot_recovery):
        if out is not None and not Path(out).resolve().parent.is_dir():
            raise PushTestError(f"no such folder for {out}")
    if not (math.isfinite(args.duration) and args.duration > 0.0):
        raise PushTestError(f"--duration = {args.duration!r} must be > 0 [s]")
    try:
        plan = load_plan(args.plan)
    except (PlanError, OSError) as exc:
        raise PushTestError(f"bad plan {args.plan}: {exc}") from None
    try:
        check_params(args.params)
    except SuiteError as exc:
        raise PushTestError(str(exc)) from None
    setup = _setup_from_args(args)
    setup.check(plan)
    return plan, setup, combinations(_laws(args, one), _adjustments(args, one), directions)


def cmd_push_test(args: argparse.Namespace) -> int:
    """CLI handler of ``cp-walking push-test``: 0 done, 1 the ``--plot-recovery`` walk fell;
    a bad input raises a :class:`PushTestError` (exit 2 in :func:`cp_walking.app.cli.main`)
    before any walk."""
    def say(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    plan, setup, combos = _prepare(args)
    t0 = time.perf_counter()
    if args.plot_recovery is not None:
        (combo,) = combos
        m = plot_recovery_walk(plan, combo, args.impulse, setup, args.plot_recovery,
                               args.params)
        walked = not m["fell"] and m["steps_completed"] == m["steps_planned"]
        print(f"{combo.law}, step adjustment {'on' if combo.step_adjustment else 'off'}: "
              f"{args.impulse:g} N s {combo.direction} at {setup.when}: "
              f"{'survived' if walked else 'fell'} ({m['steps_completed']}/"
              f"{m['steps_planned']} steps); plot written to {args.plot_recovery}")
        return 0 if walked else 1
    say(f"[push-test] {len(combos)} searches, {args.jobs} jobs")
    rows = run_push_test(plan, combos, setup, args.params, args.jobs, say)
    wall = time.perf_counter() - t0
    print(format_table(rows, args.markdown))
    print(f"\nlargest survived impulse [N s] of a {setup.duration:g} s push on the "
          f"{setup.body} at {setup.when} of {args.plan}, resolution {setup.resolution:g} N s "
          f"(bisection, assumes survival monotone in the impulse); "
          f"{sum(r['runs'] for r in rows)} walks in {wall:.1f} s wall time, {args.jobs} jobs")
    if args.json:
        write_json([{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows],
                   args.json)
    return 0


def add_parser(sub: Subparsers) -> None:
    """Register the ``push-test`` subcommand on an argparse subparsers object."""
    p = sub.add_parser(
        "push-test", help="largest survived push impulse per direction, law and step "
        "adjustment (bisection)",
        description="Bisect, per CP law x step adjustment x direction, the largest impulse "
        "[N s] of a push on the pelvis at mid single support of the plan's second step that "
        "the walk survives (no fall, every step).",
        epilog="exit code: 0 done, 1 the --plot-recovery walk fell, 2 bad argument, plan or "
        "params file")
    p.add_argument("--quick", action="store_true",
                   help="the extended law only (unless --controller says otherwise)")
    p.add_argument("--json", metavar="OUT.json", help='write {"results": [...]} here')
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.add_argument("--jobs", type=positive_int, default=2,
                   help="searches run in parallel processes (default 2)")
    p.add_argument("--plan", default=str(DEFAULT_PLAN), help="footstep plan YAML "
                   "(default: the paper plan)")
    p.add_argument("--params", default=str(DEFAULT_PARAMS_FILE), help="parameters YAML")
    p.add_argument("--controller", choices=(*LAWS, "both"), default=None,
                   help="CP law(s) (default both; extended with --quick or --plot-recovery)")
    p.add_argument("--step-adjustment", choices=("on", "off", "both"), default=None,
                   help="the cp_controller parameter step_adjustment (default both; off with "
                   "--plot-recovery)")
    p.add_argument("--direction", choices=DIRECTIONS, action="append", default=None,
                   help="push direction (repeatable; default all four)")
    p.add_argument("--resolution", type=float, default=0.5,
                   help="bisection resolution [N s] (default 0.5)")
    p.add_argument("--start", type=float, default=5.0,
                   help="first upper bracket [N s], doubled until a fall (default 5)")
    p.add_argument("--cap", type=float, default=80.0,
                   help="largest impulse tried [N s] (default 80)")
    p.add_argument("--duration", type=float, default=0.1, help="push duration [s] "
                   "(default 0.1)")
    p.add_argument("--plot-recovery", metavar="OUT.png",
                   help="instead of the search: walk one push (--impulse, --direction) and "
                   "plot the CP, xi_d, footsteps and the push")
    p.add_argument("--impulse", type=float, help="the --plot-recovery push [N s]")
    p.set_defaults(func=cmd_push_test)
