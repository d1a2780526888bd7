"""Command line entry point ``cp-walking``.

``cp-walking simulate``: the in-process 1 kHz walk in MuJoCo (no ROS needed).
``cp-walking launch``: the same walk as a ROS 2 node graph (see ``cp_walking.app.launch.graph``).
``cp-walking suite``: every plan of ``config/suite`` with each CP law, one table (see
``cp_walking.app.suite``).
``cp-walking campaign``: plans x CP laws x sensor seeds (x model error, x pushes), success
rates with Wilson intervals, resumable (see ``cp_walking.app.campaign``).
``cp-walking push-test``: the largest survived push impulse per direction, law and step
adjustment, by bisection (see ``cp_walking.app.push_test``).
``cp-walking terrain``: a world with stairs, a slope or blocks, and a plan walking it (see
``cp_walking.app.terrain_cli``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cp_walking.app.errors import blame
from cp_walking.app.evaluation.table import print_table
from cp_walking.app.push_args import add_push_arguments, pushes_from_args
from cp_walking.core.errors import CpWalkingError, ParameterError, PlanError, RobotModelError
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE

if TYPE_CHECKING:
    from cp_walking.app.evaluation.metrics import WalkLog
    from cp_walking.app.evaluation.video import QposRecorder, VideoOptions
    from cp_walking.core.plan.footsteps import FootstepPlan
    from sim_bridge.disturbance import Push, TickPush

DEFAULT_PLAN = CONFIG_DIR / "paper_plan.yaml"
#: the ``sim_bridge`` overrides of ``simulate`` (``--world``, ``--plant``); None: none
SimOverrides = dict[str, dict[str, object]] | None


# ---------------------------------------------------------------- simulate


@dataclass(frozen=True)
class LawWalk:
    """One law's walk of ``simulate``: its metrics row (with wall time, real-time factor and
    late lift-offs), log, pushes resolved to ticks and video frames (None: no video)."""

    metrics: dict[str, Any]
    log: WalkLog
    pushes: tuple[TickPush, ...]
    frames: QposRecorder | None


def cmd_simulate(args: argparse.Namespace) -> int:
    """CLI handler of ``cp-walking simulate``: 0 every law walked, 1 a fall; bad input raises
    a :class:`CpWalkingError` (exit 2 in :func:`main`) before any walk."""
    from cp_walking.app.evaluation import video  # first: it picks MuJoCo's GL backend

    video_opts = video.options_from_args(args)
    pushes = pushes_from_args(args)
    plan = _plan_for_robot(args)
    overrides = _sim_overrides(args, plan)
    laws = ["lip", "extended"] if args.controller == "both" else [args.controller]
    walks = {law: _walk_law(args, plan, law, pushes, overrides, video_opts) for law in laws}
    _write_results(args, plan, walks)
    if video_opts is not None:
        _write_videos(walks, plan, video_opts)
    return 1 if any(w.metrics["fell"] for w in walks.values()) else 0


def _plan_for_robot(args: argparse.Namespace) -> FootstepPlan:
    """``--plan`` validated for ``--robot``."""
    from cp_walking.app.robot_args import load_plan_for  # loads pinocchio: not for --help

    with blame(f"bad robot {args.robot}", RobotModelError), \
            blame(f"bad plan {args.plan} for the robot {args.robot}", PlanError, OSError):
        return load_plan_for(args.plan, args.robot)


def _sim_overrides(args: argparse.Namespace, plan: FootstepPlan) -> SimOverrides:
    """The ``sim_bridge`` overrides of ``--world`` (the world checked, and ``plan`` against
    it, before any walk) and ``--plant``."""
    overrides: SimOverrides = None
    if args.world:
        from cp_walking.app.world_check import WorldError, load_world_for  # not for --help
        from cp_walking.core.model.robot_model import RobotModel

        with blame(f"bad world {args.world}", WorldError, PlanError, ParameterError, OSError):
            load_world_for(args.world, plan, args.params,
                           RobotModel.load(args.robot).reach_limits())
        overrides = {"sim_bridge": {"world": str(Path(args.world).resolve())}}
    if args.plant is not None:
        from cp_walking.app.plant_args import plant_params  # sim_bridge.plant: not for --help

        overrides = overrides or {"sim_bridge": {}}
        overrides["sim_bridge"].update(plant_params(args.plant))
    return overrides


def _walk_law(args: argparse.Namespace, plan: FootstepPlan, law: str, pushes: list[Push],
              overrides: SimOverrides, video_opts: VideoOptions | None) -> LawWalk:
    """Walk ``plan`` with ``law``; its timing (and a detected fall) on stderr."""
    from cp_walking.app.evaluation.video import QposRecorder
    from cp_walking.app.runner import run_walk  # MuJoCo and pinocchio: not for --help

    t0 = time.perf_counter()
    frames = QposRecorder(video_opts.fps) if video_opts else None
    with blame(f"bad parameters {args.params}", ParameterError, OSError):
        res = run_walk(plan, law, args.params, frame_hook=frames, pushes=pushes,
                       robot=args.robot, overrides=overrides)
    wall = time.perf_counter() - t0
    m = dict(res.metrics)
    m["wall_time_s"] = wall
    m["real_time_factor"] = m["duration_s"] / wall if wall > 0 else float("nan")
    m["late_liftoffs"] = res.late_liftoffs
    print(f"[simulate] {law}: {m['duration_s']:.2f} s simulated in {wall:.2f} s "
          f"(real-time factor {m['real_time_factor']:.1f})", file=sys.stderr)
    if (d := m["fall_detection"]) is not None:
        gt = m["fall_ground_truth_t"]
        print(f"[simulate] {law}: the controller detected a fall at tick {d['tick']}: "
              f"{d['message']}; ground truth: "
              + ("no fall within the run" if gt is None else f"fell at {gt:.3f} s"),
              file=sys.stderr)
    return LawWalk(m, res.log, res.pushes, frames)


def _write_results(args: argparse.Namespace, plan: FootstepPlan,
                   walks: dict[str, LawWalk]) -> None:
    """The plan line and the metrics table on stdout; the ``--metrics`` JSON and the
    ``--plot`` PNG (the pushes of the last law's walk)."""
    results = [w.metrics for w in walks.values()]
    print(f"plan: {args.plan} ({len(plan.steps)} steps)"
          + (f", world: {args.world}" if args.world else "")
          + (f", plant: {args.plant}" if args.plant else ""))
    print_table(results)
    if args.metrics:
        out = results[0] if len(results) == 1 else {"runs": results}
        Path(args.metrics).write_text(json.dumps(out, indent=2) + "\n")
    if args.plot:
        from cp_walking.app.evaluation.cp_tracking_plot import plot_cp_tracking  # matplotlib

        last = list(walks.values())[-1]
        plot_cp_tracking({law: w.log for law, w in walks.items()}, args.plot,
                         title=f"{Path(args.plan).name}", pushes=last.pushes)
        print(f"plot written to {args.plot}")


def _write_videos(walks: dict[str, LawWalk], plan: FootstepPlan, opts: VideoOptions) -> None:
    """One video per law: ``walk.mp4``, or ``walk_lip.mp4`` and ``walk_extended.mp4`` with
    two laws."""
    from cp_walking.app.evaluation import video

    for law, w in walks.items():
        assert w.frames is not None
        out = opts.path if len(walks) == 1 else video.suffixed(opts.path, law)
        with blame("video", video.VideoError):
            track = video.track_from_log(w.log, w.frames.ticks, w.frames.qpos, plan,
                                         video.law_label(law))
            video.render_video(w.frames.model, track, replace(opts, path=out))
        print(f"video written to {out}")


# ---------------------------------------------------------------- the parser and main


def build_parser() -> argparse.ArgumentParser:
    from cp_walking.app.robot_args import add_robot_argument

    parser = argparse.ArgumentParser(prog="cp-walking", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="walk a plan in-process in MuJoCo at 1 kHz (no ROS)")
    sim.add_argument("--plan", default=str(DEFAULT_PLAN), help="footstep plan YAML")
    sim.add_argument("--controller", choices=("lip", "extended", "both"), default="both")
    sim.add_argument("--params", default=str(DEFAULT_PARAMS_FILE), help="parameters YAML")
    add_robot_argument(sim)
    sim.add_argument("--world", metavar="W.yaml", help="world file: the terrain built into the "
                     "simulated model (the controller sees it only through the plan's "
                     "footholds); default the flat floor")
    from cp_walking.app.plant_args import add_plant_argument

    add_plant_argument(sim)
    sim.add_argument("--metrics", help="write the metrics JSON here")
    sim.add_argument("--plot", help="write a Fig. 7-style PNG here")
    from cp_walking.app.evaluation.video import add_video_arguments

    add_push_arguments(sim)
    add_video_arguments(sim, "with --controller both: one video per law, OUT_lip.mp4 and "
                        "OUT_extended.mp4")
    sim.set_defaults(func=cmd_simulate)
    from cp_walking.app.launch.graph import add_parser as add_launch_parser

    add_launch_parser(sub, str(DEFAULT_PLAN), str(DEFAULT_PARAMS_FILE))
    from cp_walking.app.bench import add_parser as add_bench_parser

    add_bench_parser(sub)
    from cp_walking.app.bag_commands import add_parsers as add_bag_parsers

    add_bag_parsers(sub)
    from cp_walking.app.suite import add_parser as add_suite_parser

    add_suite_parser(sub)
    from cp_walking.app.campaign.cli import add_parser as add_campaign_parser

    add_campaign_parser(sub)
    from cp_walking.app.push_test import add_parser as add_push_test_parser

    add_push_test_parser(sub)
    from cp_walking.app.terrain_cli import add_parser as add_terrain_parser

    add_terrain_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; its exit code. The one error boundary of every command: a
    :class:`CpWalkingError` (bad input) or an :class:`OSError` (a user file missing or
    unwritable; the message names it) is one line ``cp-walking COMMAND: message`` on stderr
    and exit code 2. Anything else is a bug and propagates (a traceback)."""
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)[1:]  # after the command name
    try:
        return int(args.func(args))
    except (CpWalkingError, OSError) as exc:
        print(f"cp-walking {args.command}: {one_line(exc)}", file=sys.stderr)
        return 2


def one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (a list of bad files joined with ``; ``)."""
    return str(exc).replace("\n", "; ")


if __name__ == "__main__":
    sys.exit(main())
