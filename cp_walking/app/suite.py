"""``cp-walking suite``: walk every plan of a folder with each CP law and print one table.

The default plans are ``config/suite/*.yaml`` (sorted by name; each file's first line says what
it tests), on the flat floor. ``--terrain`` walks the terrain suite instead,
``config/terrain/<case>/`` (stairs, slopes, blocks: each case folder holds the ``world.yaml``
and ``plan.yaml`` that ``cp-walking terrain --out`` wrote, :func:`suite_cases`); ``--world
W.yaml`` walks the selected plans on one world. Every plan and world is loaded and validated
before anything runs (a bad one: exit 2). The
walks (plan x law, each :func:`cp_walking.app.runner.run_walk`) run in a pool of ``--jobs``
processes; each walk is deterministic, so the rows do not depend on the number of jobs. A fall
is a result (``metrics["fell"]``). A walk that raises a :class:`CpWalkingError` (an input or a
state the stages refuse, e.g. the estimator giving up) is a row marked fell with the message;
any other exception is a bug and propagates, from a worker process too: no row, a traceback.

Exit code: 0 when every run walked (no fall, all planned steps), 1 otherwise, 2 for a bad plan
file, params file or argument.

``--quick`` keeps only :data:`QUICK_PLANS` (the paper plan, the paper plan without double
support, the left arc turn) of the selected plans: 6 walks, about 6 s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from cp_walking.app.arg_types import positive_int
from cp_walking.app.evaluation.metrics import METRIC_KEYS
from cp_walking.core import params
from cp_walking.core.errors import CpWalkingError, ParameterError, PlanError, RobotModelError
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.plan.footsteps import DEFAULT_LIMITS, FootstepPlan, ReachLimits, load_plan

if TYPE_CHECKING:
    from cp_walking.app.bag_commands import Subparsers

LAWS = ("lip", "extended")
R = TypeVar("R")
#: plan names (file stems) that ``--quick`` keeps
QUICK_PLANS = ("01_paper", "02_paper_no_double_support", "11_turn_arc_left_15deg")
#: (header, markdown header, row key, format) of each table column (what the headers mean:
#: :data:`cp_walking.app.evaluation.table.LEGEND`)
COLUMNS: tuple[tuple[str, str, str, str], ...] = (
    ("plan", "plan", "plan", "s"),
    ("law", "law", "law", "s"),
    ("fell", "fell", "fell", "yes/no"),
    ("steps", "steps", "steps", "s"),
    ("mean|e_x| mm", "mean abs e_x [mm]", "cp_error_mean_abs_x_mm", ".2f"),
    ("step|e_x| mm", "stepping mean abs e_x [mm]", "cp_error_stepping_mean_abs_x_mm", ".2f"),
    ("mean|e_y| mm", "mean abs e_y [mm]", "cp_error_mean_abs_y_mm", ".2f"),
    ("max|e_x| mm", "max abs e_x [mm]", "cp_error_max_abs_x_mm", ".1f"),
    ("true|e_x| mm", "true-CP mean abs e_x [mm]", "cp_error_mean_abs_x_mm_true", ".2f"),
    ("p_d in SP", "p_d in SP (fraction)", "zmp_desired_in_support_fraction", ".3f"),
    ("tilt deg", "max sole tilt [deg]", "sole_tilt_max_deg", ".2f"),
    ("on edge", "sole on edge (fraction)", "sole_edge_fraction", ".3f"),
    ("CoP in SP", "CoP in SP (fraction)", "zmp_in_support_fraction", ".3f"),
)


class SuiteError(CpWalkingError, ValueError):
    """A plan file, the params file or an argument is unusable (exit code 2)."""


def suite_dir() -> Path:
    """The package's plan suite folder, ``config/suite`` next to the params file."""
    return params.CONFIG_DIR / "suite"


def terrain_dir() -> Path:
    """The package's terrain suite folder, ``config/terrain`` (one case folder per terrain)."""
    return params.CONFIG_DIR / "terrain"


@dataclass(frozen=True)
class SuitePlan:
    """A loaded plan of the suite: its name (the file stem, or a terrain case's folder name),
    file, validated plan, and the world file it is walked on (None: the flat floor)."""

    name: str
    path: Path
    plan: FootstepPlan
    world: Path | None = None

    def overrides(self) -> dict[str, dict[str, Any]]:
        """run_walk's overrides for the plan's world (the ``sim_bridge`` parameter ``world``,
        an absolute path); none for the flat floor."""
        return {} if self.world is None else {"sim_bridge": {"world": str(self.world)}}


@dataclass(frozen=True)
class SuiteCase:
    """A plan file found by :func:`suite_cases`, with its world file (None: none)."""

    name: str
    plan: Path
    world: Path | None = None


# ---------------------------------------------------------------- selecting and loading

#: a terrain case is a folder holding these two files, as ``cp-walking terrain --out DIR``
#: writes them
CASE_PLAN, CASE_WORLD = "plan.yaml", "world.yaml"


def _terrain_case(folder: Path) -> SuiteCase | None:
    plan, world = folder / CASE_PLAN, folder / CASE_WORLD
    return SuiteCase(folder.name, plan, world) if plan.is_file() and world.is_file() else None


def suite_cases(specs: Iterable[str | Path], world: str | Path | None = None,
                ) -> list[SuiteCase]:
    """The cases of ``specs``, in the given order:

    - a terrain case folder (``plan.yaml`` and ``world.yaml``, what ``cp-walking terrain
      --out DIR`` writes) gives its plan on its world, named by the folder;
    - another folder gives its ``*.yaml`` plans (sorted by name) and its terrain case
      sub-folders (sorted by name), in that order;
    - a file gives itself.

    ``world`` (``--world``): the world of every plan that has none of its own; a case folder
    with its own world and ``world`` given is a conflict. Raises :class:`SuiteError` for a
    missing path, a folder with no plan, or the conflict."""
    cases: list[SuiteCase] = []
    for spec in map(Path, specs):
        if spec.is_dir():
            own = _terrain_case(spec)
            found = [own] if own else (
                [SuiteCase(f.stem, f) for f in sorted(spec.glob("*.yaml"))]
                + [c for d in sorted(x for x in spec.iterdir() if x.is_dir())
                   if (c := _terrain_case(d))])
            if not found:
                raise SuiteError(f"no *.yaml plan file and no terrain case folder "
                                 f"({CASE_PLAN} + {CASE_WORLD}) in {spec}")
            cases.extend(found)
        elif spec.is_file():
            cases.append(SuiteCase(spec.stem, spec))
        else:
            raise SuiteError(f"no such plan file or folder: {spec}")
    if world is None:
        return cases
    clash = [c.name for c in cases if c.world is not None]
    if clash:
        raise SuiteError(f"--world {world}: the terrain case(s) {', '.join(clash)} have a "
                         f"world of their own ({CASE_WORLD}); give them without --world")
    return [SuiteCase(c.name, c.plan, Path(world)) for c in cases]


def load_plans(files: Iterable[Path | SuiteCase], limits: ReachLimits = DEFAULT_LIMITS,
               params_file: str | Path = params.DEFAULT_PARAMS_FILE) -> list[SuitePlan]:
    """Load and validate every plan (with a robot's ``limits``) and every case's world file,
    with the plan checked against it (:func:`~cp_walking.app.world_check.load_world_for`, the
    swing of ``params_file``); a :class:`SuiteError` lists each bad file and its error. A
    world is kept as an absolute path."""
    from cp_walking.app.world_check import WorldError, load_world_for

    plans, errors = [], []
    for item in files:
        case = item if isinstance(item, SuiteCase) else SuiteCase(item.stem, item)
        try:
            plan = load_plan(case.plan, limits)
        except (PlanError, OSError) as exc:
            errors.append(f"bad plan {case.plan}: {exc}")
            continue
        world = None
        if case.world is not None:
            try:
                load_world_for(case.world, plan, params_file, limits)
            except (WorldError, PlanError, ParameterError, OSError) as exc:
                errors.append(f"bad world {case.world} for {case.plan}: {exc}")
                continue
            world = case.world.resolve()
        plans.append(SuitePlan(case.name, case.plan, plan, world))
    if errors:
        raise SuiteError("\n".join(errors))
    return plans


def quick_subset(plans: list[SuitePlan]) -> list[SuitePlan]:
    """The plans named in :data:`QUICK_PLANS`; raises :class:`SuiteError` if there is none."""
    kept = [p for p in plans if p.name in QUICK_PLANS]
    if not kept:
        raise SuiteError(f"--quick: none of {', '.join(QUICK_PLANS)} among the selected plans")
    return kept


def check_params(params_file: str | Path) -> None:
    """Validate the sections ``run_walk`` reads, so a bad params file fails once, up front."""
    from cp_walking.core.control.cp_controller import CP_CONTROLLER_PARAMS
    from cp_walking.core.control.whole_body_controller import WHOLE_BODY_PARAMS
    from cp_walking.core.estimation.state_estimation import STATE_ESTIMATOR_PARAMS

    try:
        for node, specs in (("state_estimator", STATE_ESTIMATOR_PARAMS),
                            ("cp_controller", CP_CONTROLLER_PARAMS),
                            ("zmp_admittance_controller", WHOLE_BODY_PARAMS)):
            params.load_node_params(node, specs, params_file)
    except (ParameterError, OSError) as exc:
        raise SuiteError(f"bad params file {params_file}: {exc}") from exc


# ---------------------------------------------------------------- running


def _row(name: str, path: Path, law: str, steps_planned: int, metrics: dict[str, Any] | None,
         error: str | None = None, world: Path | None = None) -> dict[str, Any]:
    """One result row: plan, plan file, world file (None: flat floor), law, walked, error and
    the metrics (None after an error)."""
    m = metrics or {"fell": True, "steps_planned": steps_planned}
    row: dict[str, Any] = {"plan": name, "plan_file": str(path),
                           "world": None if world is None else str(world), "law": law}
    row.update({k: m.get(k) for k in METRIC_KEYS if k != "controller"})
    row["late_liftoffs"] = m.get("late_liftoffs")
    row["walked"] = not row["fell"] and row["steps_completed"] == row["steps_planned"]
    row["error"] = error
    return row


def walk_row(sp: SuitePlan, law: str, params_file: str,
             robot: str | None = None) -> tuple[dict[str, Any], float]:
    """Walk one plan (on its world) with one law; the row and the wall time [s]. A walk that
    raises a :class:`CpWalkingError` gives a row marked fell with the error message; any
    other exception (a bug) propagates."""
    from cp_walking.app.runner import run_walk  # MuJoCo and pinocchio: in the worker only

    t0 = time.perf_counter()
    try:
        res = run_walk(sp.plan, law, params_file, robot=robot, overrides=sp.overrides())
        metrics, error = {**res.metrics, "late_liftoffs": res.late_liftoffs}, None
    except CpWalkingError as exc:  # refused by a stage: the walk's result, not a crash
        metrics, error = None, f"{type(exc).__name__}: {exc}"
    return (_row(sp.name, sp.path, law, len(sp.plan.steps), metrics, error, sp.world),
            time.perf_counter() - t0)


def _progress_line(done: int, total: int, row: dict[str, Any], wall: float) -> str:
    status = ("walked" if row["walked"] else "fell" if row["fell"] else "stopped") + (
        f" ({row['error']})" if row["error"] else "")
    steps = f"{_cell(row, 'steps', 's')} steps"
    return f"[suite] {done}/{total} {row['plan']} {row['law']}: {status}, {steps}, {wall:.1f} s"


def run_suite(plans: list[SuitePlan], laws: Iterable[str], params_file: str | Path,
              jobs: int = 1, say: Callable[[str], None] = lambda _s: None,
              robot: str | None = None) -> list[dict[str, Any]]:
    """Every plan with every law; the rows in plan order, then law order. ``jobs`` > 1: a pool
    of spawned processes (the longest plans first, for balance); ``say`` gets one progress
    line per finished walk."""
    runs = [(p, law) for p in plans for law in laws]
    rows: list[dict[str, Any] | None] = [None] * len(runs)

    def finish(i: int, row: dict[str, Any], wall: float) -> None:
        rows[i] = row
        say(_progress_line(sum(r is not None for r in rows), len(runs), row, wall))

    args = [(p, law, str(params_file), robot) for p, law in runs]
    order = sorted(range(len(runs)), key=lambda i: -runs[i][0].plan.duration)
    for i, (row, wall) in each_finished(walk_row, args, jobs, order):
        finish(i, row, wall)
    return rows  # type: ignore[return-value]


def each_finished(fn: Callable[..., R], calls: Sequence[tuple[Any, ...]], jobs: int,
                  order: Sequence[int] | None = None) -> Iterator[tuple[int, R]]:
    """``(i, fn(*calls[i]))`` for every call, as each finishes: in this process, in the given
    order, when ``jobs`` <= 1 or there is one call; else in a pool of ``jobs`` spawned
    processes, submitted in ``order`` (default the given one; ``fn`` a module-level function,
    the arguments picklable). An exception of a call, in a worker too, propagates here (and the
    calls not started are cancelled)."""
    if jobs <= 1 or len(calls) <= 1:
        for i, call in enumerate(calls):
            yield i, fn(*call)
        return
    ctx = multiprocessing.get_context("spawn")  # fresh interpreters: nothing forked mid-state
    with ProcessPoolExecutor(max_workers=min(jobs, len(calls)), mp_context=ctx) as pool:
        futures: dict[Future[R], int] = {
            pool.submit(fn, *calls[i]): i for i in (range(len(calls)) if order is None
                                                   else order)}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            pool.shutdown(cancel_futures=True)  # after an error: start no further call


# ---------------------------------------------------------------- output


def _cell(row: dict[str, Any], key: str, fmt: str) -> str:
    """One table cell; '-' for a metric the run did not produce (a walk that raised)."""
    if key == "steps":
        done = row["steps_completed"]
        return f"{'-' if done is None else done}/{row['steps_planned']}"
    v = row.get(key)
    if fmt == "yes/no":
        return "yes" if v else "no"
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, fmt)


def summary(rows: list[dict[str, Any]]) -> str:
    """``k of n runs walked (no fall, all steps)``, with the counts of the others."""
    walked = sum(r["walked"] for r in rows)
    fell = sum(bool(r["fell"]) for r in rows)
    parts = [f"{fell} fell"] if fell else []
    if len(rows) - walked - fell:
        parts.append(f"{len(rows) - walked - fell} stopped short")
    if any(r["error"] for r in rows):
        parts.append(f"{sum(bool(r['error']) for r in rows)} raised")
    return (f"{walked} of {len(rows)} runs walked (no fall, all steps)"
            + (f"; {', '.join(parts)}" if parts else ""))


def format_table(rows: list[dict[str, Any]], markdown: bool = False) -> str:
    """The rows as one table (plain text, or Markdown) followed by the :func:`summary` line."""
    cells = [[_cell(r, key, fmt) for _h, _m, key, fmt in COLUMNS] for r in rows]
    if markdown:
        head = [m for _h, m, _k, _f in COLUMNS]
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
        lines += ["| " + " | ".join(c) + " |" for c in cells]
        return "\n".join(lines) + "\n\n" + summary(rows)
    table = [[h for h, _m, _k, _f in COLUMNS], *cells]
    widths = [max(len(line[i]) for line in table) for i in range(len(COLUMNS))]
    text = ["  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                      for i, (c, w) in enumerate(zip(line, widths, strict=True))).rstrip()
            for line in table]
    return "\n".join(text + [summary(rows)])


def _json_ready(v: Any) -> Any:  # noqa: ANN401
    """Non-finite floats as null (strict JSON)."""
    return None if isinstance(v, float) and not math.isfinite(v) else v


def write_json(rows: list[dict[str, Any]], path: str | Path) -> None:
    """All rows, with the walked count, as a JSON document."""
    doc = {"runs": len(rows), "walked": sum(r["walked"] for r in rows),
           "rows": [{k: _json_ready(v) for k, v in r.items()} for r in rows]}
    Path(path).write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")


# ---------------------------------------------------------------- command line


def cmd_suite(args: argparse.Namespace) -> int:
    """CLI handler of ``cp-walking suite``: 0 every run walked, 1 otherwise; a bad input
    raises a :class:`SuiteError` (exit 2 in :func:`cp_walking.app.cli.main`) before any walk."""
    def say(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    try:
        limits = RobotModel.load(args.robot).reach_limits()
    except RobotModelError as exc:
        raise SuiteError(f"bad robot {args.robot}: {exc}") from exc
    check_params(args.params)
    plans = load_plans(selected_cases(args), limits, args.params)
    if args.quick:
        plans = quick_subset(plans)
    laws = LAWS if args.controller == "both" else (args.controller,)
    say(f"[suite] {len(plans)} plans x {len(laws)} laws, {args.jobs} jobs")
    rows = run_suite(plans, laws, args.params, args.jobs, say, args.robot)
    print(format_table(rows, args.markdown))
    if args.json:
        write_json(rows, args.json)
    return 0 if all(r["walked"] for r in rows) else 1


def selected_cases(args: argparse.Namespace) -> list[SuiteCase]:
    """The cases of ``--plans`` / ``--terrain`` / ``--world`` (:func:`add_plan_arguments`);
    SuiteError for a bad selection."""
    if args.terrain and args.plans:
        raise SuiteError("--terrain and --plans: give one (--terrain is --plans "
                         f"{terrain_dir()})")
    specs = [terrain_dir()] if args.terrain else (args.plans or [suite_dir()])
    return suite_cases(specs, args.world)


def add_plan_arguments(p: argparse.ArgumentParser) -> None:
    """``--plans``, ``--terrain`` and ``--world`` of suite and campaign (:func:`suite_cases`)."""
    p.add_argument("--plans", nargs="+", metavar="DIR_OR_FILE",
                   help="plan files, folders of them (their *.yaml, sorted) and terrain case "
                   f"folders ({CASE_PLAN} + {CASE_WORLD}, as `cp-walking terrain --out DIR` "
                   f"writes them; default: {suite_dir()})")
    p.add_argument("--terrain", action="store_true",
                   help=f"the terrain suite: every case folder of {terrain_dir()}")
    p.add_argument("--world", metavar="W.yaml",
                   help="walk every plan on this world's terrain (built into the simulated "
                   "model; a terrain case folder brings its own)")


def add_parser(sub: Subparsers) -> None:
    """Register the ``suite`` subcommand on an argparse subparsers object."""
    from cp_walking.app.robot_args import add_robot_argument

    p = sub.add_parser("suite", help="walk every plan of a folder with each CP law; one table",
                       description="Walk every plan (default: the package's config/suite) with "
                       "each CP law and print one table.",
                       epilog="exit code: 0 every run walked (no fall, all steps), 1 otherwise, "
                       "2 bad plan file, params file or argument")
    add_plan_arguments(p)
    p.add_argument("--controller", choices=(*LAWS, "both"), default="both")
    p.add_argument("--params", default=str(params.DEFAULT_PARAMS_FILE), help="parameters YAML")
    add_robot_argument(p)
    p.add_argument("--jobs", type=positive_int, default=os.cpu_count() or 1,
                   help="walks run in parallel (default: the number of CPUs)")
    p.add_argument("--json", metavar="OUT.json", help="write all rows as JSON here")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.add_argument("--quick", action="store_true",
                   help=f"only the plans {', '.join(QUICK_PLANS)} (a fast check)")
    p.set_defaults(func=cmd_suite)
