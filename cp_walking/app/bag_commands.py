"""Bag subcommands of ``cp-walking``: ``replay`` (and ``--rerun``), ``report``, ``bag-recover``.

The handlers import the bag modules when they run, so ``cp-walking --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cp_walking.app.errors import blame
from cp_walking.core.errors import CpWalkingError
from cp_walking.core.params import DEFAULT_PARAMS_FILE

Subparsers = argparse._SubParsersAction  # the type of ArgumentParser.add_subparsers()


def cmd_recover(args: argparse.Namespace) -> int:
    """``cp-walking bag-recover BAG``: close a killed/truncated bag in place (0 ok; a bad bag
    raises a :class:`CpWalkingError` or an :class:`OSError`: exit 2 in ``cli.main``)."""
    from cp_walking.ros.bags.reader import recover

    info = recover(args.bag)
    print(f"{info.folder}: closed, {sum(info.counts.values())} messages on "
          f"{len(info.counts)} topics")
    return 0


def add_parsers(sub: Subparsers) -> None:
    """Register ``replay``, ``report`` and ``bag-recover``."""
    add_replay_parser(sub)
    add_report_parser(sub)
    p = sub.add_parser("bag-recover", help="make a bag whose recorder was killed readable "
                       "by every MCAP reader (keeps the complete chunks)")
    p.add_argument("bag", help="bag folder")
    p.set_defaults(func=cmd_recover)


def cmd_replay(args: argparse.Namespace) -> int:
    """CLI handler of ``cp-walking replay``: 0 done, 1 rerun deviation above tolerance,
    3 rerun nodes failed, 130 interrupted; a bad bag / usage raises a :class:`CpWalkingError`
    or an :class:`OSError` (exit 2 in ``cli.main``)."""
    try:
        return _replay(args)
    except KeyboardInterrupt:  # Ctrl-C ends a --loop replay (or a rerun): not an error
        return 130


def _replay(args: argparse.Namespace) -> int:
    """:func:`cmd_replay` but its Ctrl-C."""
    from cp_walking.app.rerun import cmd_rerun
    from cp_walking.ros.bags.reader import open_bag
    from cp_walking.ros.bags.replay import replay

    info = open_bag(args.bag)
    for w in info.warnings:
        print(f"cp-walking replay: warning: {w}", file=sys.stderr)
    if args.rerun:
        return cmd_rerun(info, args)
    n = replay(info, args.rate, args.topics, args.loop, args.wait_subscribers,
               min_subscribers=args.min_subscribers)
    print(f"replayed {n} messages from {info.folder}", file=sys.stderr)
    return 0


def add_replay_parser(sub: Subparsers) -> None:
    """Register ``cp-walking replay`` on an argparse subparsers object."""
    p = sub.add_parser("replay", help="publish a recorded bag, or re-run nodes against it")
    p.add_argument("bag", help="bag folder (rosbag2 layout, MCAP)")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    p.add_argument("--topics", nargs="+", help="topics to publish (default: all)")
    p.add_argument("--loop", action="store_true", help="replay until Ctrl-C")
    p.add_argument("--wait-subscribers", type=float, default=0.0, metavar="S",
                   help="wait up to S s for subscribers on every topic before starting")
    p.add_argument("--min-subscribers", type=int, default=1, metavar="N",
                   help="with --wait-subscribers: wait for N matched subscribers per topic")
    p.add_argument("--rerun", metavar="NODE[,NODE...]", help="re-run these nodes "
                   "(state_estimator, cp_controller, zmp_admittance_controller) on the "
                   "recorded inputs and compare their outputs with the recorded ones")
    p.add_argument("--params", default=None, help="parameters YAML for --rerun (default: "
                   f"the one stored in the bag, else {DEFAULT_PARAMS_FILE})")
    p.add_argument("--tolerance", type=float, help="--rerun: exit 1 if a deviation exceeds "
                   "this or an output is missing")
    p.set_defaults(func=cmd_replay)


def cmd_report(args: argparse.Namespace) -> int:
    """CLI handler of ``cp-walking report``: 0 walked, 1 fell, 3 the bag lacks part of its
    run (said in the first line; 0 / 1 with ``--allow-incomplete``) or a node stalled and the
    plan's steps were not all walked (a ``STALLED:`` line); a bad bag / usage or video
    raises a :class:`CpWalkingError` or an :class:`OSError` (exit 2 in ``cli.main``)."""
    from cp_walking.app.evaluation import video  # first: it picks MuJoCo's GL backend
    from cp_walking.app.evaluation.bag_report import report
    from cp_walking.app.evaluation.metrics import stalled_short
    from cp_walking.app.evaluation.table import print_table
    from cp_walking.core.terrain.world import load_world

    video_opts = video.options_from_args(args)
    world = None if args.world is None else load_world(args.world)
    metrics, log, run, info = report(args.bag, args.params, args.controller)
    if run.incomplete:
        print(f"INCOMPLETE bag: {run.incomplete}: the report covers {run.n} of "
              f"{run.end} ticks ({metrics['ticks_missing']} missing; messages missing per "
              f"row topic: {run.missing})")
    for w in info.warnings:
        print(f"cp-walking report: warning: {w}", file=sys.stderr)
    print(f"bag: {info.folder} ({sum(info.counts.values())} messages, {run.n} ticks)")
    for node, st in metrics["stalled_nodes"].items():
        print(f"STALLED: node '{node}' answered nothing after tick {st['last_tick']} while "
              f"its input went on {st['lag_ticks']} ticks")
    for ls in metrics["live_parameter_sets"]:
        print(f"live parameter set from tick {ls['tick']}: {ls['node']} " + ", ".join(
            f"{k} = {v!r}" for k, v in ls["values"].items()))
    print_table([metrics])
    if args.metrics:
        Path(args.metrics).write_text(json.dumps(metrics, indent=2) + "\n")
    if args.plot:
        from cp_walking.app.evaluation.cp_tracking_plot import plot_cp_tracking
        from cp_walking.app.evaluation.support_plots import (
            companion_paths,
            plot_top_view,
            plot_zmp_support,
        )

        out = Path(args.plot)
        zmp_out, top_out = companion_paths(out)
        from cp_walking.app.evaluation.bag_report import load_pushes

        plot_cp_tracking({run.controller: log}, out, title=f"{info.folder.name}",
                         pushes=load_pushes(info))
        plot_zmp_support(log, zmp_out, title=f"{info.folder.name}: ZMP vs support polygon")
        plot_top_view(log, run.plan, top_out, title=f"{info.folder.name}: top view")
        print(f"plots written to {out}, {zmp_out}, {top_out}")
    if video_opts is not None:
        with blame("video", CpWalkingError, OSError):
            video.render_bag_video(info, run, log, video_opts, world=world)
        print(f"video written to {video_opts.path}")
    if run.incomplete and not args.allow_incomplete:
        return 3
    if metrics["fell"]:
        return 1
    if stalled_short(metrics) is not None:
        return 3  # standing, not walked: as the launcher's exit code
    return 0


def add_report_parser(sub: Subparsers) -> None:
    """Register ``cp-walking report`` on an argparse subparsers object."""
    p = sub.add_parser("report", help="metrics and plots of a recorded bag")
    p.add_argument("bag", help="bag folder (rosbag2 layout, MCAP)")
    p.add_argument("--plot", metavar="OUT.png", help="Fig. 7-style plot; also writes "
                   "OUT_zmp.png (ZMP vs support polygon) and OUT_top.png (top view)")
    p.add_argument("--metrics", metavar="OUT.json", help="write the metrics JSON here")
    p.add_argument("--allow-incomplete", action="store_true", help="exit 0 / 1 on a bag that "
                   "lacks part of its run (a killed or failed recording) instead of 3")
    p.add_argument("--params", default=str(DEFAULT_PARAMS_FILE),
                   help="parameters YAML (walk start) when the bag has no cp_walking metadata")
    p.add_argument("--controller", choices=("lip", "extended"),
                   help="controller name (default: from the bag)")
    p.add_argument("--world", metavar="W.yaml",
                   help="the terrain --video draws (default: the world the launch recorded "
                   "in the bag, else the flat floor); checked first, exit 2 if bad")
    from cp_walking.app.evaluation.video import add_video_arguments

    add_video_arguments(p, "qpos from /joint_states and /sim/ground_truth")
    p.set_defaults(func=cmd_report)
