"""The terrain table (resource/docs/terrain.md): the terrain suite (config/terrain) as one
campaign over sensor seeds, both laws, each plant preset given; printed as terrain | law |
plant | walked | rate [95 % CI] | median (p95) stepping-phase mean abs e_x [mm] | falls by cause.

    python test/perf/terrain_table.py [--seeds 20] [--plant rigid compliant] [--jobs 2]
                                      [--store DIR] [--json OUT.json] [--cases NAME ...]

It runs ``cp-walking campaign --terrain`` (or ``--plans`` of the named cases) with ``--store``
(a rerun resumes) and formats the campaign's JSON; not collected by pytest.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from cp_walking.app.suite import terrain_dir


def _rate(c: dict[str, Any]) -> str:
    lo, hi = c["ci95"]
    return f"{100 * c['success_rate']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def _err(c: dict[str, Any]) -> str:
    q = c["stepping_mean_abs_e_x_mm"]
    return "-" if q["median"] is None else f"{q['median']:.2f} ({q['p95']:.2f})"


def table(doc: dict[str, Any]) -> str:
    """The Markdown table of a campaign JSON."""
    lines = ["| terrain | law | plant | walked | rate [95 % CI] | stepping mean abs e_x, "
             "median (p95) [mm] | not walked, by cause |", "|---|---|---|---|---|---|---|"]
    for c in doc["cells"]:
        causes = ", ".join(f"{k} {n}" for k, n in c["falls_by_cause"].items()) or "-"
        lines.append(f"| {c['plan']} | {c['law']} | {c.get('plant', 'params')} | "
                     f"{c['walked']}/{c['runs']} | {_rate(c)} | {_err(c)} | {causes} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="20")
    ap.add_argument("--plant", nargs="+", default=["rigid"])
    ap.add_argument("--jobs", default="2")
    ap.add_argument("--store", default=str(Path(tempfile.gettempdir()) / "terrain_campaign"))
    ap.add_argument("--json", default=None)
    ap.add_argument("--cases", nargs="+", help="case folder names of config/terrain")
    ap.add_argument("--controller", default="both")
    args = ap.parse_args()
    out = Path(args.json or Path(args.store) / "terrain.json")
    Path(args.store).mkdir(parents=True, exist_ok=True)
    sel = ["--plans", *(str(terrain_dir() / c) for c in args.cases)] if args.cases \
        else ["--terrain"]
    cmd = [sys.executable, "-m", "cp_walking.app.cli", "campaign", *sel, "--seeds", args.seeds,
           "--plant", *args.plant, "--jobs", args.jobs, "--store", args.store,
           "--controller", args.controller, "--json", str(out)]
    print("$ " + " ".join(cmd), file=sys.stderr, flush=True)
    code = subprocess.run(cmd, check=False).returncode
    if code not in (0, 1):
        raise SystemExit(code)
    print(table(json.loads(out.read_text())))


if __name__ == "__main__":
    main()
