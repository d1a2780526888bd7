"""A per-tick trace of one walk: what the soles, the CoP and the CP law did before a fall.

Usage: .venv/bin/python test/perf/fall_trace.py PLAN LAW SEED [--from T] [--to T]
       [--every MS] [--solimp "DMIN DMAX WIDTH"] [--world WORLD]

PLAN is a suite plan name (``15_com_bobbing_4cm``) or a plan file, LAW lip or extended, SEED
the sensor seed. ``--solimp`` walks the biped with another contact impedance (e.g.
``"0.95 0.99 0.001"``, the contact before 2026-12-18; resource/docs/results.md, "the sole
contact") by editing the MJCF text in memory. ``--world`` walks on terrain
(``cp-walking terrain ... --out DIR``: DIR/plan.yaml and DIR/world.yaml).

Prints one line every ``--every`` ms between ``--from`` and ``--to`` [s of sim time]: the
gait state, the estimator's contact, the CP error (estimated and true) [mm], the desired,
projected and measured ZMP [m], each sole's floor force [N] (MuJoCo), the largest tilt of a
loaded sole [deg] and whether a loaded sole is on an edge, the commanded and true CoM height;
then a summary: the fall, the fraction of ticks on an edge and how often the measured CoP
leapt more than 3 cm in one tick (from one sole edge to the other) per second of single
support. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import sim_bridge.physics as physics
from cp_walking.app.runner import run_walk
from cp_walking.app.suite import suite_dir
from cp_walking.core.control import whole_body_controller as wbc
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.description import MODEL_PATH

#: [m] a move of the measured CoP this large within one tick is a leap from edge to edge
JUMP_M = 0.03


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("plan")
    ap.add_argument("law", choices=("lip", "extended"))
    ap.add_argument("seed", type=int)
    ap.add_argument("--from", dest="t0", type=float, default=0.0)
    ap.add_argument("--to", dest="t1", type=float, default=math.inf)
    ap.add_argument("--every", type=int, default=10, help="one line every this many ms")
    ap.add_argument("--solimp", help="the contact's solimp instead of the MJCF's")
    ap.add_argument("--world", help="a world file (cp-walking terrain's world.yaml) to walk on")
    a = ap.parse_args()
    path = Path(a.plan) if Path(a.plan).is_file() else suite_dir() / f"{a.plan}.yaml"
    plan = load_plan(path)

    if a.solimp:  # the biped with another contact impedance, built from the MJCF text
        text = Path(MODEL_PATH).read_text()
        start = text.index('solimp="', text.index("<default>")) + len('solimp="')
        text = text[:start] + a.solimp + text[text.index('"', start):]
        init = physics.BipedSim.__init__

        def patched(self, model_path=None, xml=None, robot=None):  # noqa: ANN001, ANN202
            init(self, None, xml if xml is not None else text, robot)
        physics.BipedSim.__init__ = patched  # type: ignore[method-assign]

    sim_rows: dict[int, tuple[float, float]] = {}
    step = physics.BipedSim.step

    def traced_step(self, q):  # noqa: ANN001, ANN202
        k = int(round(self.data.time * 1000))
        sim_rows[k] = (self.sole_floor_force_truth("left"), self.sole_floor_force_truth("right"))
        step(self, q)
    physics.BipedSim.step = traced_step  # type: ignore[method-assign]
    gait: dict[int, str] = {}
    update = wbc.WholeBodyStage.update

    def traced_update(self, state, cmd, plan=None):  # noqa: ANN001, ANN202
        gait[int(round(state.t * 1000))] = f"{cmd.gait.phase.value}/{cmd.gait.swing.value}"
        return update(self, state, cmd, plan)
    wbc.WholeBodyStage.update = traced_update  # type: ignore[method-assign]

    sim = {"sensor_seed": a.seed, **({"world": a.world} if a.world else {})}
    res = run_walk(plan, a.law, overrides={"sim_bridge": sim})
    log = res.log
    t = log.column("t")
    err, err_t = (log.column(c) - log.column("xi_d") for c in ("cp", "cp_true"))
    zd, zp, z = (log.column(c) for c in ("zmp_desired", "zmp_projected", "zmp"))
    tilt, edge = log.column("sole_tilt"), log.column("sole_edge")
    for k in range(log.n):
        tick = int(round(t[k] * 1000))
        if not a.t0 <= t[k] <= a.t1 or tick % a.every:
            continue
        fl, fr = sim_rows.get(tick, (math.nan, math.nan))
        print(f"t={t[k]:.3f} {gait.get(tick, '?'):>26} e=({1e3 * err[k, 0]:6.1f},"
              f"{1e3 * err[k, 1]:6.1f}) true=({1e3 * err_t[k, 0]:6.1f},{1e3 * err_t[k, 1]:6.1f})"
              f" p_d=({zd[k, 0]:.3f},{zd[k, 1]:.3f}) p_p=({zp[k, 0]:.3f},{zp[k, 1]:.3f})"
              f" p=({z[k, 0]:.3f},{z[k, 1]:.3f}) F=({fl:5.0f},{fr:5.0f}) N"
              f" tilt={math.degrees(tilt[k]):5.2f} deg edge={int(edge[k])}"
              f" z={log.column('com_true')[k, 2]:.4f}")
    m = res.metrics
    single = np.array([gait.get(int(round(x * 1000)), "").startswith("single") for x in t])
    jump = np.linalg.norm(np.diff(z, axis=0), axis=1) > JUMP_M  # the CoP leapt in one tick
    jumps = int(np.sum(jump & single[1:]))
    print(f"fell: {m['fell']} ({m['fall_detection']['message'] if m['fall_detection'] else '-'})"
          f"; steps {m['steps_completed']}/{m['steps_planned']}; ticks with a loaded sole on "
          f"an edge {np.mean(edge[log.column('in_window') > 0.5]):.3f}; jumps of the measured "
          f"CoP by more than {100 * JUMP_M:.0f} cm in one tick, per second of single support: "
          f"{jumps / max(1e-3 * np.sum(single), 1e-9):.1f}")


if __name__ == "__main__":
    main()
