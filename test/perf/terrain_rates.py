"""Walk rates on generated terrain over sensor seeds (the figures of resource/docs/terrain.md).

Usage: python test/perf/terrain_rates.py CASE [CASE ...] [--laws lip extended] [--seeds 1 2 3]
       [--robot NAME]

CASE is the argument list of ``cp-walking terrain`` joined by commas, e.g.
``slope,--angle,10,--length,2.0`` or ``stairs,--rise,0.15,--run,0.30,--count,4,--down``. Each
case is generated exactly as the CLI does (:mod:`cp_walking.core.terrain.generate`), walked
in-process (:func:`cp_walking.app.runner.run_walk`, the default parameters with the sim
bridge's ``sensor_seed`` and ``world`` overridden), one walk at a time; ``--robot`` (e.g.
``talos``) generates with that robot's reach limits and sole and walks it. Prints one line per
walk (steps, fall, mean |e_x| stepping [mm], IK unreachable ticks) and per case and law
"walked N of M". Not collected by pytest.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

from cp_walking.app.runner import run_walk
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.plan.footsteps import DEFAULT_LIMITS, FootstepPlan, ReachLimits
from cp_walking.core.terrain import generate
from cp_walking.core.terrain.world import World, dump_world


def build(case: str, limits: ReachLimits = DEFAULT_LIMITS) -> tuple[World, FootstepPlan]:
    """World and plan of ``case`` (``kind,--opt,value,...``, see the module docstring) for a
    robot of ``limits``."""
    kind, *rest = case.split(",")
    opts: dict[str, str | bool] = {}
    i = 0
    while i < len(rest):
        key = rest[i].lstrip("-").replace("-", "_")
        if i + 1 < len(rest) and not rest[i + 1].startswith("--"):
            opts[key], i = rest[i + 1], i + 2
        else:
            opts[key], i = True, i + 1
    down = bool(opts.pop("down", False))
    if kind == "stairs":
        return generate.stairs(float(opts["rise"]), float(opts["run"]), int(opts["count"]),
                               down, limits=limits)
    if kind == "slope":
        extra = {"step_length": float(opts["step_length"])} if "step_length" in opts else {}
        return generate.slope(math.radians(float(opts["angle"])), float(opts["length"]),
                              down, limits=limits, **extra)
    if kind == "blocks":
        return generate.blocks(float(opts["height"]), int(opts["seed"]), limits=limits)
    raise SystemExit(f"unknown terrain {kind!r}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="+")
    ap.add_argument("--laws", nargs="+", default=["extended", "lip"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--robot", help="a robot name or YAML (default: the biped)")
    args = ap.parse_args()
    limits = RobotModel.load(args.robot).reach_limits() if args.robot else DEFAULT_LIMITS
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            world, plan = build(case, limits)
            w = Path(tmp) / "world.yaml"
            w.write_text(dump_world(world))
            for law in args.laws:
                walked, errors = 0, []
                for seed in args.seeds:
                    res = run_walk(plan, law, robot=args.robot, overrides={
                        "sim_bridge": {"world": str(w), "sensor_seed": seed}})
                    m = res.metrics
                    ok = not m["fell"] and m["steps_completed"] == m["steps_planned"]
                    walked += ok
                    e = m["cp_error_stepping_mean_abs_x_mm"]
                    if ok:
                        errors.append(e)
                    print(f"{case} {law} seed {seed}: {m['steps_completed']} of "
                          f"{m['steps_planned']} steps, fell {m['fell']}, stepping e_x "
                          f"{e:.2f} mm, IK unreachable {m['ik_unreachable_ticks']} ticks",
                          flush=True)
                mean = f", mean e_x of the walks {sum(errors) / len(errors):.2f} mm" \
                    if errors else ""
                print(f"== {case} {law}: walked {walked} of {len(args.seeds)}{mean}",
                      flush=True)


if __name__ == "__main__":
    main()
