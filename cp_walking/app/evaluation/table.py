"""Plain-text table of walk metrics, as ``cp-walking simulate`` and ``report`` print them."""

from __future__ import annotations

import sys
import textwrap
from typing import TextIO

#: (column header, metrics key) of the table; :data:`LEGEND` says what the headers mean
TABLE_KEYS = (
    ("fell", "fell"), ("steps", "steps_completed"),
    ("mean|e_x| mm", "cp_error_mean_abs_x_mm"), ("mean|e_y| mm", "cp_error_mean_abs_y_mm"),
    ("step|e_x| mm", "cp_error_stepping_mean_abs_x_mm"),
    ("step|e_y| mm", "cp_error_stepping_mean_abs_y_mm"),
    ("max|e_x| mm", "cp_error_max_abs_x_mm"),
    ("true|e_x| mm", "cp_error_mean_abs_x_mm_true"),
    ("true step|e_x|", "cp_error_stepping_mean_abs_x_mm_true"),
    ("p_d in SP", "zmp_desired_in_support_fraction"), ("projected", "zmp_projected_fraction"),
    ("tilt deg", "sole_tilt_max_deg"), ("on edge", "sole_edge_fraction"),
    ("CoP in SP", "zmp_in_support_fraction"),
)
LEGEND = (
    "mean|e|: CP error over the plan window (plan start to end); step|e|: over the stepping "
    "phase (first step's start to last step's end); true: with MuJoCo's CoM; p_d in SP: "
    "fraction of ticks with the CP law's desired ZMP inside the support polygon before the "
    "projection; projected: fraction the projection moved; tilt deg, on edge: largest tilt "
    "of a loaded sole and fraction of ticks with a loaded sole on an edge (MuJoCo contacts); "
    "CoP in SP: measured centre of pressure in the soles in contact (flat soles keep it "
    "there: nearly always 1)")


def _fmt(v: object) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "-" if v != v else f"{v:.3f}"
    return str(v)


def print_table(rows: list[dict], file: TextIO = sys.stdout, legend: bool = True) -> None:
    """Print metrics of one or more runs as a plain text table (a missing reading: '-'),
    then the :data:`LEGEND`."""
    head = ["controller"] + [h for h, _ in TABLE_KEYS]
    lines = [head] + [[r["controller"]] + [_fmt(r.get(k)) for _, k in TABLE_KEYS] for r in rows]
    widths = [max(len(line[i]) for line in lines) for i in range(len(head))]
    for line in lines:
        print("  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)), file=file)
    if legend:
        print(textwrap.fill(LEGEND, 100), file=file)
