"""The sensitivity and model-error tables of resource/docs/results.md: the paper plan with one
change at a time, each change a campaign over sensor seeds.

Each row is the default ``config/cp_walking.yaml`` with the listed parameter changes, walked
with both CP laws at sensor seeds 1..N by ``cp-walking campaign`` (its store under ``--store``
makes a rerun resume). Prints a Markdown table per set of rows: runs walked per law, the
median stepping-phase and plan-window mean abs e_x, the median true-CP stepping error, and
the ratio of the LIP and extended medians (stepping phase). The T_ech study walks the extended
law over the plans where T_ech decides (the paper plan, 30 cm strides, 0.5 s steps, CoM
bobbing) and prints its runs walked and median stepping error per plan.

    python test/perf/readme_figures.py [--rows sensitivity|model_error|t_ech|all] [--seeds N]
                                       [--jobs N] [--store DIR]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE

Z = "zmp_admittance_controller"
SENSITIVITY: dict[str, dict[str, Any]] = {
    "none": {},
    "t_ech: 0.1": {"cp_controller.t_ech": 0.1},
    "t_ech: 0.15": {"cp_controller.t_ech": 0.15},
    "k_f: 0.2": {f"{Z}.k_f": 0.2},
    "k_f: 1.0": {f"{Z}.k_f": 1.0},
    "k_f: 0.03": {f"{Z}.k_f": 0.03},
    "zmp_model: lip": {f"{Z}.zmp_model": "lip"},
    "zmp_filter_time: 0.03": {f"{Z}.zmp_filter_time": 0.03},
    "accel_limit: 15.0": {f"{Z}.accel_limit": 15.0},
    "ideal_sensors: true": {"sim_bridge.ideal_sensors": True},
    "tilt_correction_time: 0.0, ft_rezero: false": {
        "state_estimator.tilt_correction_time": 0.0, "state_estimator.ft_rezero": False},
    "feedforward_gain: 1.0": {f"{Z}.feedforward_gain": 1.0},
    "feedforward_gain: 1.0, k_f: 0.005": {f"{Z}.feedforward_gain": 1.0, f"{Z}.k_f": 0.005},
    "feedforward_gain: 1.0, k_f: 0.005, zmp_model: lip": {
        f"{Z}.feedforward_gain": 1.0, f"{Z}.k_f": 0.005, f"{Z}.zmp_model": "lip"},
}
MODEL_ERROR: dict[str, dict[str, Any]] = {
    "exact": {},
    "mass +10 %": {"sim_bridge.model_mass_scale": 1.1},
    "mass -10 %": {"sim_bridge.model_mass_scale": 0.9},
    "CoM +1 cm in x": {"sim_bridge.model_com_offset": [0.01, 0.0, 0.0]},
    "CoM -1 cm in x": {"sim_bridge.model_com_offset": [-0.01, 0.0, 0.0]},
    "CoM +1 cm in y": {"sim_bridge.model_com_offset": [0.0, 0.01, 0.0]},
    "leg links +1 %": {"sim_bridge.model_length_scale": 1.01},
    "leg links -1 %": {"sim_bridge.model_length_scale": 0.99},
    "mass +10 %, CoM +1 cm x, links +1 %": {
        "sim_bridge.model_mass_scale": 1.1, "sim_bridge.model_com_offset": [0.01, 0.0, 0.0],
        "sim_bridge.model_length_scale": 1.01},
}
T_ECH = (0.05, 0.06, 0.07, 0.08, 0.10)
T_ECH_PLANS = ("01_paper", "05_stride_30cm", "07_step_500ms", "15_com_bobbing_4cm")


def params_file(overrides: dict[str, Any], folder: Path, label: str) -> Path:
    """The default params file with ``{'node.param': value}`` changed, written to ``folder``."""
    params = yaml.safe_load(DEFAULT_PARAMS_FILE.read_text())
    for key, value in overrides.items():
        node, name = key.split(".")
        params[f"/**/{node}"]["ros__parameters"][name] = value
    path = folder / f"{''.join(c if c.isalnum() else '_' for c in label)}.yaml"
    path.write_text(yaml.safe_dump(params))
    return path


def campaign(params: Path, seeds: int, jobs: int, store: Path,
             plans: tuple[str, ...] = ("01_paper",), controller: str = "both"
             ) -> dict[tuple[str, str], dict[str, Any]]:
    """``plans`` (suite names) with ``controller`` at seeds 1..``seeds``: the JSON's cells by
    (plan, law)."""
    out = params.with_suffix(".json")
    cmd = [sys.executable, "-m", "cp_walking.app.cli", "campaign", "--plans",
           *(str(CONFIG_DIR / "suite" / f"{p}.yaml") for p in plans), "--controller",
           controller, "--seeds", str(seeds), "--params", str(params), "--jobs", str(jobs),
           "--store", str(store), "--json", str(out)]
    subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)
    return {(c["plan"], c["law"]): c for c in json.loads(out.read_text())["cells"]}


def _median(cell: dict[str, Any], key: str) -> str:
    v = cell[key]["median"]
    return "-" if v is None else f"{v:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", choices=("sensitivity", "model_error", "t_ech", "all"),
                    default="all")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--store", type=Path, default=Path(tempfile.gettempdir()) / "readme_figures")
    args = ap.parse_args()
    args.store.mkdir(parents=True, exist_ok=True)
    tables = {"sensitivity": SENSITIVITY, "model_error": MODEL_ERROR}
    for name, rows in tables.items():
        if args.rows not in (name, "all"):
            continue
        print(f"\n{name} (paper plan, sensor seeds 1-{args.seeds}; medians over the walks that "
              "walked):\n")
        print("| change | walked LIP / extended | stepping e_x LIP / extended [mm] | plan-window "
              "e_x LIP / extended [mm] | true-CP stepping e_x LIP / extended [mm] | LIP / "
              "extended |")
        print("|---|---|---|---|---|---|")
        for label, over in rows.items():
            c = campaign(params_file(over, args.store, label), args.seeds, args.jobs, args.store)
            lip, ext = c["01_paper", "lip"], c["01_paper", "extended"]
            a, b = (x["stepping_mean_abs_e_x_mm"]["median"] for x in (lip, ext))
            ratio = "" if a is None or b is None else f"{a / b:.2f}"
            print(f"| {label} | {lip['walked']}/{lip['runs']} / {ext['walked']}/{ext['runs']} | "
                  f"{_median(lip, 'stepping_mean_abs_e_x_mm')} / "
                  f"{_median(ext, 'stepping_mean_abs_e_x_mm')} | "
                  f"{_median(lip, 'mean_abs_e_x_mm')} / {_median(ext, 'mean_abs_e_x_mm')} | "
                  f"{_median(lip, 'true_stepping_mean_abs_e_x_mm')} / "
                  f"{_median(ext, 'true_stepping_mean_abs_e_x_mm')} | {ratio} |", flush=True)
    if args.rows in ("t_ech", "all"):
        t_ech_study(args)


def t_ech_study(args: argparse.Namespace) -> None:
    """The extended law at each T_ech over :data:`T_ECH_PLANS`: walked / runs and the median
    stepping-phase mean abs e_x [mm] per plan."""
    print(f"\nT_ech (extended law, sensor seeds 1-{args.seeds}; walked, median stepping e_x "
          "[mm]):\n")
    print("| T_ech [s] | walked | " + " | ".join(T_ECH_PLANS) + " |")
    print("|---|---|" + "---|" * len(T_ECH_PLANS))
    for t_ech in T_ECH:
        label = f"t_ech: {t_ech}"
        c = campaign(params_file({"cp_controller.t_ech": t_ech}, args.store, label), args.seeds,
                     args.jobs, args.store, T_ECH_PLANS, "extended")
        cells = [c[p, "extended"] for p in T_ECH_PLANS]
        walked = sum(x["walked"] for x in cells)
        runs = sum(x["runs"] for x in cells)
        print(f"| {t_ech:.2f} | {walked}/{runs} | " + " | ".join(
            f"{x['walked']}/{x['runs']}, {_median(x, 'stepping_mean_abs_e_x_mm')}"
            for x in cells) + " |", flush=True)


if __name__ == "__main__":
    main()
