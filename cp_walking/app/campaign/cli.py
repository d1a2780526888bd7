"""``cp-walking campaign``: the command line, the checks before any run, resume and exit code.

Every argument is checked before anything runs (exit 2 with one line naming the culprit): the
seeds, the model-error bounds, the robot, the plans, the params file, the push scenarios, the
backend and the Ray address (reached over TCP first), the store. Then the runs already in the
store are skipped, the others run on the backend and each is stored as it finishes, with a
progress line on stderr; the table is computed from the store's records in campaign order.

Exit code: 0 when every run walked (no fall, all planned steps), 1 otherwise, 2 on bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cp_walking.app.arg_types import positive_int
from cp_walking.app.campaign import report, stats
from cp_walking.app.campaign.backends import Backend, LocalBackend, RayBackend
from cp_walking.app.campaign.runs import (
    NO_PUSH,
    PARAMS_PLANT,
    CampaignError,
    ModelErrorBounds,
    PlantChoice,
    PushScenario,
    RunSpec,
    check_pushes,
    make_specs,
    parse_seeds,
    run_record,
)
from cp_walking.app.campaign.store import RunStore, open_store
from cp_walking.app.suite import (
    LAWS,
    add_plan_arguments,
    check_params,
    load_plans,
    selected_cases,
)
from cp_walking.core import params

if TYPE_CHECKING:
    from cp_walking.app.bag_commands import Subparsers

#: the default ``--seeds``
DEFAULT_SEEDS = "20"
#: ``cause`` of a run that could not be executed at all (a worker died): not stored
NOT_EXECUTED = "not_executed"


def _duration(seconds: float) -> str:
    """``42 s``, ``12 min 5 s``, ``2 h 3 min``."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60} s"
    return f"{s // 3600} h {s % 3600 // 60} min"


def _n(count: int, word: str) -> str:
    """``1 plan``, ``17 plans``."""
    return f"{count} {word}{'' if count == 1 else 's'}"


def _status(record: dict[str, Any]) -> str:
    if record["walked"]:
        return "walked"
    cause = record["cause"]
    if cause in ("raised", NOT_EXECUTED):
        return f"{cause.replace('_', ' ')} ({record['error']})"
    return "stopped short" if cause == "stopped_short" else f"fell ({cause})"


def run_campaign(specs: Sequence[RunSpec], store: RunStore, backend: Backend,
                 say: Callable[[str], None] = lambda _s: None,
                 ) -> tuple[list[dict[str, Any]], dict[str, int]]:
    """Run the specs that ``store`` does not hold on ``backend``, storing each as it
    finishes; the records of all specs in campaign order (from the store, plus a
    ``not_executed`` record for a run whose worker failed) and the counts (total, stored
    before, executed, failed)."""
    have = store.keys()
    todo = list({s.key: s for s in specs if s.key not in have}.values())
    before = len({s.key for s in specs} & have)
    total = before + len(todo)
    say(f"[campaign] {total} runs: {before} already in the store, {len(todo)} to run on "
        f"{backend.describe()}")
    failures: dict[str, dict[str, Any]] = {}
    done = 0
    t0 = time.perf_counter()

    def on_done(spec: RunSpec, record: dict[str, Any] | None, wall: float,
                failure: str | None) -> None:
        nonlocal done
        done += 1
        if record is None:
            record = {**run_record(spec, None, failure), "cause": NOT_EXECUTED}
            failures[spec.key] = record
        else:
            store.put(record, wall)
        left = len(todo) - done
        eta = f", ETA {_duration((time.perf_counter() - t0) / done * left)}" if left else ""
        say(f"[campaign] {before + done}/{total} {spec.label()}: {_status(record)}, "
            f"{record['steps']} steps, {wall:.1f} s{eta}")

    if todo:
        backend.run(todo, on_done)
    stored = store.records(s.key for s in specs)
    # the names are the campaign's own (the key hashes the files' content, not their names:
    # a plan renamed, or given twice under two names, is the same run)
    records = [{**(stored[s.key] if s.key in stored else failures[s.key]),
                "plan": s.plan_name, "plan_file": s.plan_file, "world": s.world_file,
                "pushes": s.push.name, "plant": s.plant.name}
               for s in specs]
    return records, {"total": total, "from_store": before, "executed": done - len(failures),
                     "failed": len(failures)}


# ---------------------------------------------------------------- command line


def _seeds_text(seeds: Sequence[int]) -> str:
    return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])


def _prepare(args: argparse.Namespace) -> tuple[list[RunSpec], Backend, dict[str, Any]]:
    """Check every argument and build the runs, the backend and the JSON's settings;
    CampaignError or SuiteError naming the culprit."""
    from cp_walking.core.errors import ParameterError, RobotModelError
    from cp_walking.core.model.robot_model import RobotModel
    from sim_bridge.config import SIM_BRIDGE_PARAMS
    from sim_bridge.disturbance import PushError, load_push_file

    seeds = parse_seeds(args.seeds)
    bounds = None
    if args.model_error == "sample":
        bounds = ModelErrorBounds(args.mass_error, args.com_error, args.length_error)
        bounds.check()
    if args.backend == "ray" and not args.address:
        raise CampaignError("--backend ray needs --address ADDR (the cluster's HOST:PORT, "
                            "which `ray start --head` prints, or auto)")
    if args.backend == "local" and args.address:
        raise CampaignError(f"--address {args.address}: only with --backend ray")
    try:
        limits = RobotModel.load(args.robot).reach_limits()
    except RobotModelError as exc:
        raise CampaignError(f"bad robot {args.robot}: {exc}") from None
    check_params(args.params)
    plans = load_plans(selected_cases(args), limits, args.params)
    scenarios = [NO_PUSH]
    if args.push_file:
        try:
            scenarios = [PushScenario(Path(f).stem, tuple(load_push_file(f)))
                         for f in args.push_file]
        except PushError as exc:
            raise CampaignError(str(exc)) from None
        check_pushes(scenarios, plans)
    laws = LAWS if args.controller == "both" else (args.controller,)
    plants = [PlantChoice.preset(n) for n in dict.fromkeys(args.plant)] if args.plant \
        else [PARAMS_PLANT]
    specs = make_specs(plans, laws, seeds, bounds, scenarios, args.params, args.robot, plants)
    try:  # the sim bridge's section, with a run's seed and draw, as run_walk reads it
        params.load_node_params("sim_bridge", SIM_BRIDGE_PARAMS, args.params,
                                specs[0].overrides()["sim_bridge"])
    except (ParameterError, OSError) as exc:
        raise CampaignError(f"bad params file {args.params}: {exc}") from None
    backend: Backend
    if args.backend == "ray":
        ray_backend = RayBackend(args.address)
        ray_backend.connect()  # before any run: an unreachable cluster is bad input
        backend = ray_backend
    else:
        backend = LocalBackend(args.jobs)
    settings = {
        "plans": [p.name for p in plans], "plan_files": [str(p.path) for p in plans],
        "worlds": [None if p.world is None else str(p.world) for p in plans],
        "laws": list(laws), "seeds": _seeds_text(seeds), "n_seeds": len(seeds),
        "model_error": args.model_error,
        "model_error_bounds": None if bounds is None else bounds.as_dict(),
        "pushes": [s.name for s in scenarios], "plants": [pl.name for pl in plants],
        "params": str(args.params),
        "robot": args.robot, "backend": args.backend, "address": args.address,
        "jobs": args.jobs, "store": args.store,
    }
    return specs, backend, settings


def cmd_campaign(args: argparse.Namespace) -> int:
    """CLI handler of ``cp-walking campaign``: 0 every run walked, 1 otherwise; a bad input
    raises a :class:`CampaignError` or :class:`~cp_walking.app.suite.SuiteError` (exit 2 in
    :func:`cp_walking.app.cli.main`) before any run."""
    def say(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    specs, backend, settings = _prepare(args)
    store = open_store(args.store)
    s = settings
    say(f"[campaign] {_n(len(s['plans']), 'plan')} x {_n(len(s['laws']), 'law')} x "
        f"{_n(s['n_seeds'], 'seed')} ({s['seeds']})"
        + (f" x {_n(len(s['pushes']), 'push scenario')}" if args.push_file else "")
        + (f" x {_n(len(s['plants']), 'plant')}" if args.plant else "")
        + f", model error {s['model_error']}"
        + (f", store {Path(args.store) / 'campaign.sqlite'}" if args.store else ", no store"))
    try:
        records, counts = run_campaign(specs, store, backend, say)
    finally:
        store.close()
    cells = stats.cells(records)
    print(report.format_table(cells, records, args.markdown, counts["failed"]))
    wall = time.perf_counter() - t0
    say(f"[campaign] {counts['executed']} runs executed, {counts['from_store']} from the "
        f"store, in {_duration(wall)}")
    if args.json:
        report.write_json(args.json, {**settings, **counts, "wall_time_s": wall}, cells,
                          records)
    if args.plot:
        report.plot(args.plot, cells, records,
                    f"campaign: {_n(len(s['plans']), 'plan')}, seeds {s['seeds']}, model error "
                    f"{s['model_error']}")
        say(f"[campaign] plot written to {args.plot}")
    return 0 if all(r["walked"] for r in records) else 1


def add_parser(sub: Subparsers) -> None:
    """Register the ``campaign`` subcommand on an argparse subparsers object."""
    from cp_walking.app.robot_args import add_robot_argument

    b = ModelErrorBounds()
    p = sub.add_parser(
        "campaign", help="Monte-Carlo study: plans x CP laws x sensor seeds (x model error, "
        "x pushes); success rates with Wilson intervals",
        description="Walk every plan with each CP law at each sensor seed (optionally with a "
        "model error drawn per seed, and push scenarios); one row per plan and law: the "
        "success rate with its Wilson 95 %% interval and the error statistics of the runs "
        "that walked. With --store, every finished run is stored at once and a restarted "
        "campaign runs only what is missing.",
        epilog="exit code: 0 every run walked (no fall, all steps), 1 otherwise, 2 bad input")
    add_plan_arguments(p)
    p.add_argument("--controller", choices=(*LAWS, "both"), default="both")
    p.add_argument("--seeds", default=DEFAULT_SEEDS, metavar="N|A-B",
                   help="sensor seeds (sim_bridge sensor_seed): N for 1 to N, A-B for A to B "
                   f"(default {DEFAULT_SEEDS})")
    p.add_argument("--model-error", choices=("none", "sample"), default="none",
                   help="sample: per seed one model error, uniform within the bounds below, "
                   "the same for every plan and law (default none: the params file's)")
    p.add_argument("--mass-error", type=float, default=b.mass, metavar="F",
                   help=f"model_mass_scale in [1 - F, 1 + F] (default {b.mass})")
    p.add_argument("--com-error", type=float, default=b.com, metavar="M",
                   help=f"each component of model_com_offset in [-M, M] [m] (default {b.com})")
    p.add_argument("--length-error", type=float, default=b.length, metavar="F",
                   help=f"model_length_scale in [1 - F, 1 + F] (default {b.length})")
    p.add_argument("--push-file", nargs="+", metavar="SCENARIO.yaml",
                   help="push scenarios (as simulate --push-file), one more axis of the "
                   "campaign: every run once per scenario (default: no push)")
    p.add_argument("--plant", nargs="+", metavar="PRESET",
                   help="plant presets (sim_bridge/plant.py PLANT_PRESETS: rigid, compliant, "
                   "compliant_stiffer), "
                   "one more axis: every run once per plant (default: the params file's)")
    p.add_argument("--params", default=str(params.DEFAULT_PARAMS_FILE), help="parameters YAML")
    add_robot_argument(p)
    p.add_argument("--jobs", type=positive_int, default=os.cpu_count() or 1,
                   help="local backend: runs in parallel (default: the number of CPUs)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local: a pool of --jobs processes (default); ray: tasks on the Ray "
                   "cluster at --address (pip install 'cp_walking[ray]')")
    p.add_argument("--address", metavar="ADDR",
                   help="with --backend ray: the cluster's HOST:PORT (ray start --head prints "
                   "it) or auto")
    p.add_argument("--store", metavar="DIR",
                   help="keep every finished run in DIR/campaign.sqlite; a campaign started "
                   "again with the same DIR runs only the missing runs (default: memory only)")
    p.add_argument("--json", metavar="OUT.json", help="write the cells and every run here")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.add_argument("--plot", metavar="OUT.png",
                   help="plot the success rates (Wilson intervals) and error distributions")
    p.set_defaults(func=cmd_campaign)
