"""``cp-walking terrain stairs|slope|blocks ... --out DIR``: a world and a plan walking it.

Writes ``DIR/world.yaml`` (:mod:`cp_walking.core.terrain.world`) and ``DIR/plan.yaml`` (the
footholds on the terrain, :mod:`cp_walking.core.terrain.generate`), both headed by the
command that made them; walk them with ``cp-walking simulate --world DIR/world.yaml --plan
DIR/plan.yaml``. A plan the robot cannot walk (a step too high or too long for its reach
limits, a tread too short for the sole, a swing that would pass into the terrain with the
default ``swing_height``) exits 2 with one line naming the step.
"""

from __future__ import annotations

import argparse
import math
import shlex
from pathlib import Path

from cp_walking.app.arg_types import finite_number
from cp_walking.core.plan.footsteps import FootstepPlan, dump_plan
from cp_walking.core.terrain import generate
from cp_walking.core.terrain.world import World, dump_world

#: the argparse types of the kinds' numeric arguments
FINITE, POSITIVE = finite_number(float), finite_number(float, 0.0, strict=True)
NONNEGATIVE, COUNT, SEED = finite_number(float, 0.0), finite_number(int, 1), finite_number(int, 0)


def _generate(args: argparse.Namespace) -> tuple[World, FootstepPlan]:
    """The world and plan of the command, the plan checked against the world with the
    default parameters' swing (:func:`cp_walking.core.terrain.clearance.check_plan_on_world`,
    as ``simulate --world`` checks it)."""
    from cp_walking.app.world_check import swing_height_of
    from cp_walking.core.model.robot_model import RobotModel
    from cp_walking.core.params import DEFAULT_PARAMS_FILE
    from cp_walking.core.terrain.clearance import check_plan_on_world

    limits = RobotModel.load(args.robot).reach_limits()
    if args.kind == "stairs":
        world, plan = generate.stairs(args.rise, args.run, args.count, args.down, limits=limits)
    elif args.kind == "slope":
        world, plan = generate.slope(math.radians(args.angle), args.length, args.down,
                                     step_length=args.step_length, limits=limits)
    else:
        world, plan = generate.blocks(args.height, args.seed, size=args.size,
                                      length=args.length, limits=limits)
    check_plan_on_world(world, plan, swing_height_of(DEFAULT_PARAMS_FILE), limits.sole_length,
                        limits.sole_width)
    return world, plan


def cmd_terrain(args: argparse.Namespace) -> int:
    """CLI handler of ``cp-walking terrain KIND``: 0 written; a plan the robot cannot walk
    (a :class:`PlanError`, :class:`WorldError` or :class:`RobotModelError`), a refused
    argument or an unwritable ``--out`` exits 2 in ``cli.main``, as ``cp-walking terrain
    KIND: message`` (the kind's parser sets ``command``), before anything is written."""
    world, plan = _generate(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    made = "made by: cp-walking terrain " + " ".join(shlex.quote(a) for a in args.argv)
    (out / "world.yaml").write_text(dump_world(world, made), encoding="utf-8")
    (out / "plan.yaml").write_text(f"# {made}\n# walk it: cp-walking simulate --world "
                                   f"{out / 'world.yaml'} --plan {out / 'plan.yaml'}\n"
                                   + dump_plan(plan), encoding="utf-8")
    zs = [s.z for s in plan.steps]
    print(f"{out / 'world.yaml'}: {len(world.boxes())} boxes")
    print(f"{out / 'plan.yaml'}: {len(plan.steps)} steps of {plan.steps[0].duration:g} s, "
          f"footholds z from {min(zs):+.3f} to {max(zs):+.3f} m, plan {plan.duration:g} s")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``terrain`` command and its three kinds."""
    p = sub.add_parser("terrain", help="write a world (stairs, slope, blocks) and a plan "
                       "walking it")
    kinds = p.add_subparsers(dest="kind", required=True)
    st = kinds.add_parser("stairs", help="count stairs of rise x run, up or --down")
    st.add_argument("--rise", type=FINITE, required=True, help="stair height [m]")
    st.add_argument("--run", type=POSITIVE, required=True, help="tread depth [m] = step length")
    st.add_argument("--count", type=COUNT, required=True, help="number of stairs")
    sl = kinds.add_parser("slope", help="a ramp of --angle deg over --length m, up or --down")
    sl.add_argument("--angle", type=FINITE, required=True, help="inclination [deg]")
    sl.add_argument("--length", type=POSITIVE, required=True, help="horizontal length [m]")
    sl.add_argument("--step-length", type=POSITIVE, default=0.2, help="step length [m] "
                    "(default 0.2, the paper's)")
    bl = kinds.add_parser("blocks", help="random blocks, tops in [0, 2 H] (+-H about H)")
    bl.add_argument("--height", type=NONNEGATIVE, required=True, help="H [m]: tops vary by +-H")
    bl.add_argument("--seed", type=SEED, required=True, help="seed of the block heights")
    bl.add_argument("--size", type=POSITIVE, default=0.25, help="block side [m] = step length "
                    "(default 0.25)")
    bl.add_argument("--length", type=POSITIVE, default=2.0, help="length of the block field "
                    "[m] (default 2.0)")
    from cp_walking.app.robot_args import add_robot_argument

    for k in (st, sl):
        k.add_argument("--down", action="store_true", help="start on top and walk down")
    for kind, k in (("stairs", st), ("slope", sl), ("blocks", bl)):
        k.add_argument("--out", required=True, metavar="DIR", help="write DIR/world.yaml and "
                       "DIR/plan.yaml")
        add_robot_argument(k)
        # command: cli.main's error line names the kind, ``cp-walking terrain stairs: ...``
        k.set_defaults(func=cmd_terrain, command=f"terrain {kind}")
