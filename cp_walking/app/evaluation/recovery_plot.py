"""The plot of one push recovery (``cp-walking push-test --plot-recovery``): top view and CP.

Left, the top view of :func:`~cp_walking.app.evaluation.support_plots.draw_top_view` (planned
footholds, CoM, measured CP, CP reference xi_d) with the push as an arrow ending at the pelvis
position at the push's first tick, its length proportional to the impulse
(:data:`ARROW_M_PER_NS`); right, the CP and xi_d in x and y over time with the push shaded
(:func:`~cp_walking.app.evaluation.cp_tracking_plot.draw_pushes`). Units: m, s, N, N s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cp_walking.app.evaluation.cp_tracking_plot import draw_pushes
from cp_walking.app.evaluation.metrics import WalkLog
from cp_walking.app.evaluation.support_plots import draw_footprints, draw_top_view
from cp_walking.core.plan.footsteps import FootstepPlan

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from sim_bridge.disturbance import TickPush

#: arrow length [m] per N s of horizontal impulse (10 N s: 0.2 m, one stride of the paper plan)
ARROW_M_PER_NS = 0.02


def push_impulse(push: TickPush, dt: float = 1e-3) -> float:
    """Horizontal impulse [N s] of ``push``: |F_xy| times its duration (ticks of ``dt`` [s])."""
    return math.hypot(push.force[0], push.force[1]) * push.n_ticks * dt


def plot_recovery(log: WalkLog, plan: FootstepPlan, push: TickPush,
                  pelvis_xy: Sequence[float], path: str | Path, title: str = "",
                  adapted: FootstepPlan | None = None, dt: float = 1e-3) -> Figure:
    """Write a PNG of one pushed walk: ``log`` (its CP and xi_d), the planned footholds of
    ``plan`` and, when given and different, those of ``adapted`` (dashed: the plan after step
    adjustment; the walk log does not carry it yet, so callers pass None until it does), and
    ``push`` (ticks of ``dt`` [s]) as an arrow ending at ``pelvis_xy`` [m], the pelvis
    position at the push's first tick. Returns the (closed) figure, for inspection."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 6.5))
    grid = fig.add_gridspec(2, 2, width_ratios=(3, 2))
    top = fig.add_subplot(grid[:, 0])
    ax_x = fig.add_subplot(grid[0, 1])
    ax_y = fig.add_subplot(grid[1, 1], sharex=ax_x)
    draw_top_view(top, log, plan)
    if adapted is not None and adapted != plan:
        draw_footprints(top, adapted, ls="--", label="adapted footsteps")
    _draw_push_arrow(top, push, pelvis_xy, dt)
    top.legend(loc="best", fontsize=8)
    t = log.column("t")
    cp, xi_d = log.column("cp"), log.column("xi_d")
    for k, (ax, name) in enumerate(((ax_x, "x"), (ax_y, "y"))):
        ax.plot(t, xi_d[:, k], color="red", lw=1.2, ls="--", label="CP reference $\\xi_d$")
        ax.plot(t, cp[:, k], color="tab:pink", lw=1.0, label="CP measured")
        ax.plot(t, log.column("sp_lo")[:, k], color="brown", lw=0.6,
                label="support polygon limits")
        ax.plot(t, log.column("sp_hi")[:, k], color="brown", lw=0.6)
        ax.set_ylabel(f"{name} [m]")
        ax.grid(True, alpha=0.3)
    draw_pushes((ax_x, ax_y), (push,), dt)
    for ax in (ax_x, ax_y):
        ax.legend(loc="best", fontsize=7)
    ax_y.set_xlabel("time [s]")
    top.set_title(title or "push recovery (top view)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fig


def _draw_push_arrow(ax: Axes, push: TickPush, pelvis_xy: Sequence[float],
                     dt: float) -> None:
    """The horizontal push as an arrow whose head is at ``pelvis_xy`` [m], labelled with its
    impulse [N s], force [N] and duration [s]."""
    fxy = np.array(push.force[:2], dtype=float)
    impulse = push_impulse(push, dt)
    head = np.asarray(pelvis_xy, dtype=float)[:2]
    norm = float(np.linalg.norm(fxy))
    tail = head - (fxy / norm) * ARROW_M_PER_NS * impulse if norm > 0 else head
    label = (f"push {impulse:.1f} N s ({norm:.0f} N, {push.n_ticks * dt:g} s) "
             "at the pelvis")
    ax.annotate("", xy=tuple(head), xytext=tuple(tail),
                arrowprops={"arrowstyle": "-|>", "color": "darkorange", "lw": 2.0})
    ax.plot(*head, "o", color="darkorange", ms=4, label=label)
