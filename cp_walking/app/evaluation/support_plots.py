"""Extra report plots (``cp-walking report --plot``): ZMP vs support polygon, top view.

Companions of :func:`cp_walking.app.evaluation.cp_tracking_plot.plot_cp_tracking` (Fig. 7 style).
Units: m, s.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cp_walking.app.evaluation.metrics import WalkLog
from cp_walking.core.plan.footsteps import FootPose, Footstep, FootstepPlan

if TYPE_CHECKING:
    from matplotlib.axes import Axes


def companion_paths(out: str | Path) -> tuple[Path, Path]:
    """``OUT_zmp.png`` and ``OUT_top.png`` next to ``OUT.png``."""
    out = Path(out)
    return (out.with_name(f"{out.stem}_zmp{out.suffix or '.png'}"),
            out.with_name(f"{out.stem}_top{out.suffix or '.png'}"))


def _plt():  # noqa: ANN202
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_zmp_support(log: WalkLog, path: str | Path, title: str = "") -> None:
    """Measured ZMP, desired and projected ZMP (section IV) against the support polygon's
    axis-aligned bounds, in x and y over time; ticks with the ZMP outside are marked."""
    plt = _plt()
    t = log.column("t")
    zmp = log.column("zmp").copy()
    zmp[log.column("zmp_valid") < 0.5] = np.nan
    outside = (log.column("zmp_in_support") < 0.5) & (log.column("zmp_valid") > 0.5)
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for k, (ax, name) in enumerate(zip(axes, ("x", "y"), strict=True)):
        ax.fill_between(t, log.column("sp_lo")[:, k], log.column("sp_hi")[:, k],
                        color="tan", alpha=0.4, label="support polygon extent")
        ax.plot(t, log.column("zmp_desired")[:, k], color="gray", lw=0.8, label="desired ZMP")
        ax.plot(t, log.column("zmp_projected")[:, k], color="green", lw=1.0,
                label="projected desired ZMP")
        ax.plot(t, zmp[:, k], color="black", lw=0.8, label="measured ZMP")
        if np.any(outside):
            ax.plot(t[outside], zmp[outside, k], "r.", ms=2, label="measured ZMP outside")
        ax.set_ylabel(f"{name} [m]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    axes[1].set_xlabel("time [s]")
    axes[0].set_title(title or "ZMP vs support polygon")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_top_view(log: WalkLog, plan: FootstepPlan, path: str | Path, title: str = "",
                  sole: tuple[float, float] | None = None) -> None:
    """Top view: planned footholds (sole rectangles), CoM, measured CP and CP reference
    paths in the ground plane (x forward, y left)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5))
    draw_top_view(ax, log, plan, sole)
    ax.set_title(title or "footsteps and CoM/CP paths (top view)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_footprints(ax: Axes, plan: FootstepPlan, sole: tuple[float, float] | None = None,
                    ls: str = "-", label: str | None = None) -> None:
    """The plan's footholds as sole rectangles [m] (``sole``: length x width, default the
    robot's), left blue, right orange, numbered by step (L, R: the initial feet)."""
    from matplotlib.patches import Polygon

    from cp_walking.core.model.robot_model import read_foot_geometry

    if sole is None:
        foot = read_foot_geometry()
        sole = (foot.length, foot.width)
    half = np.array(sole) / 2
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * half
    feet: list[tuple[str, FootPose | Footstep]] = [("left", plan.initial_left),
                                                   ("right", plan.initial_right)]
    feet += [(s.side, s) for s in plan.steps]
    for i, (side, f) in enumerate(feet):
        c, s = np.cos(f.yaw), np.sin(f.yaw)
        pts = corners @ np.array([[c, s], [-s, c]]) + (f.x, f.y)
        ax.add_patch(Polygon(pts, closed=True, fill=False, lw=1.0, ls=ls,
                             ec="tab:blue" if side == "left" else "tab:orange",
                             label=label if i == 0 else None))
        ax.annotate(str(i - 1) if i >= 2 else side[0].upper(), (f.x, f.y), fontsize=7,
                    ha="center", va="center")


def draw_top_view(ax: Axes, log: WalkLog, plan: FootstepPlan,
                  sole: tuple[float, float] | None = None) -> None:
    """On ``ax``: the plan's footholds (:func:`draw_footprints`), the estimated CoM, the
    measured CP and the CP reference xi_d paths [m] in the ground plane (x forward, y left)."""
    draw_footprints(ax, plan, sole)
    ax.plot(*log.column("com")[:, :2].T, color="black", lw=1.0, label="CoM (estimated)")
    ax.plot(*log.column("cp").T, color="tab:pink", lw=1.0, label="CP measured")
    ax.plot(*log.column("xi_d").T, color="red", lw=1.0, ls="--", label="CP reference $\\xi_d$")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
