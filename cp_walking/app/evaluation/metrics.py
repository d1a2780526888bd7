"""Walk metrics (the paper's figure of merit: mean absolute CP tracking error, section VI).

The same function serves ``cp-walking simulate``, ``cp-walking launch`` and ``cp-walking
report``: each fills a :class:`WalkLog` (one row per 1 ms tick) and calls :func:`walk_metrics`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from itertools import accumulate
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cp_walking.core.control.fall_detection import FallEvent
from cp_walking.core.control.support_polygon import support_region
from cp_walking.core.errors import InputError
from cp_walking.core.model.robot_model import read_foot_geometry, read_world_constants
from cp_walking.core.plan.footsteps import FootstepPlan, footholds_by_side
from cp_walking.core.plan.gait import GaitSchedule
from cp_walking.core.sensors import TICK_NS, stamp_to_seconds
from cp_walking.core.state import GT, CpCommand, EstimatedState
from cp_walking.description.robot import load_robot

#: which CP each error is computed with (the same for both laws, whatever CP the law uses)
CP_ERROR_DEFINITION = (
    "cp_error_*: xi - xi_d (9) with the estimator's CP xi = x + xdot / omega(t), "
    "omega(t) = sqrt(g / z), x, xdot, z estimated from encoders, IMU and F/T; "
    "*_true: the same with MuJoCo's CoM position, velocity and height")

METRIC_KEYS = (
    "controller", "cp_error_definition", "fell", "steps_completed", "steps_planned",
    "cp_error_mean_abs_x_mm", "cp_error_mean_abs_y_mm",
    "cp_error_max_abs_x_mm", "cp_error_max_abs_y_mm",
    "cp_error_mean_abs_x_mm_true", "cp_error_mean_abs_y_mm_true",
    "cp_error_max_abs_x_mm_true", "cp_error_max_abs_y_mm_true",
    "cp_error_stepping_mean_abs_x_mm", "cp_error_stepping_mean_abs_y_mm",
    "cp_error_stepping_mean_abs_x_mm_true", "cp_error_stepping_mean_abs_y_mm_true",
    "com_estimation_error_max_mm", "com_estimation_error_mean_mm",
    "zmp_in_support_fraction", "zmp_desired_in_support_fraction", "zmp_projected_fraction",
    "zmp_tracking_error_mean_abs_x_mm", "zmp_tracking_error_mean_abs_y_mm",
    "sole_tilt_max_deg", "sole_edge_fraction",
    "ik_unreachable_ticks", "plan_revisions", "duration_s",
)

#: [s] a run (``cp-walking simulate``, ``launch``) goes on this long after the controller
#: detected a fall: the start of the safe posture is exercised and logged, and a fall costs
#: little run time (a push test walks many)
FALL_HOLD_S = 0.3
#: ``fall_detected_by`` names
BY_CONTROLLER, BY_GROUND_TRUTH = "controller", "ground truth"

LOG_COLUMNS = {
    "t": 1, "com": 3, "com_true": 3, "cp": 2, "cp_true": 2, "xi_d": 2, "xi_target": 2,
    "zmp": 2, "zmp_valid": 1, "zmp_desired": 2, "zmp_projected": 2, "projected": 1,
    "contact": 1, "zmp_in_support": 1, "zmp_desired_in_support": 1, "com_cmd": 2,
    "ik_ok": 1, "fallen": 1, "in_window": 1, "steps_completed": 1, "sp_lo": 2, "sp_hi": 2,
    "plan_revision": 1, "sole_tilt": 1, "sole_edge": 1,
}

#: the log's row width and each column's slice of a row
LOG_WIDTH = sum(LOG_COLUMNS.values())
LOG_SLICES = {k: slice(end - w, end) for (k, w), end
              in zip(LOG_COLUMNS.items(), accumulate(LOG_COLUMNS.values()), strict=True)}


@dataclass
class WalkLog:
    """Preallocated per-tick log; ``row(k)`` views are written by the loop without allocation."""

    capacity: int
    #: (first, last) sim time [s] of the stepping phase: from the first step's start to the
    #: last step's end (the plan window without its initial stance and final rest)
    stepping: tuple[float, float] = (np.nan, np.nan)
    #: per column (:data:`LOG_COLUMNS`) a (capacity, width) view of one row buffer
    data: dict[str, np.ndarray] = field(init=False)
    n: int = 0

    def __post_init__(self) -> None:
        self._rows = np.zeros((self.capacity, LOG_WIDTH))
        self._views()

    def _views(self) -> None:
        self.data = {k: self._rows[:, sl] for k, sl in LOG_SLICES.items()}

    def __getstate__(self) -> dict[str, Any]:  # pickled once: the views are rebuilt
        return {k: v for k, v in self.__dict__.items() if k != "data"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._views()

    def append(self, **values: object) -> None:
        """Store one tick; every column of :data:`LOG_COLUMNS` must be given."""
        k = self.n
        for name, arr in self.data.items():
            arr[k] = values[name]
        self.n += 1

    def append_row(self, row: list[float]) -> None:
        """Store one tick given as :data:`LOG_WIDTH` floats in the order of
        :data:`LOG_COLUMNS` (the loop's path: one assignment instead of one per column)."""
        self._rows[self.n] = row
        self.n += 1

    def column(self, name: str) -> np.ndarray:
        """The filled part of a column, squeezed to 1-D for scalar columns."""
        col = self.data[name][: self.n]
        return col[:, 0] if col.shape[1] == 1 else col


class WalkLogger:
    """Fills a :class:`WalkLog` from each tick's stage outputs and the ground truth: the one
    row builder of ``cp-walking simulate`` (:func:`cp_walking.app.runner.run_walk`) and
    ``cp-walking launch`` and ``report`` (:func:`log_from_rows`).

    ``g`` [m/s^2] and the sole ``length`` x ``width`` [m] are the robot model's; plan times are
    sim time minus ``walk_start`` [s]. The support-polygon columns are for evaluation only: the
    polygon of the soles the estimator reports in contact.
    """

    def __init__(self, capacity: int, plan: FootstepPlan, walk_start: float, g: float,
                 sole: tuple[float, float]) -> None:
        self.schedule = GaitSchedule(plan)
        self.log = WalkLog(capacity, (walk_start + plan.t_init,
                                      walk_start + self.schedule.walk_end))
        self.walk_start = walk_start
        self.walk_end = walk_start + self.schedule.end_time
        self.g = g
        self.half_sole = (0.5 * sole[0], 0.5 * sole[1])
        #: on terrain (False: the flat floor, ground z = 0) the true CP takes omega of the
        #: CoM height above the planned stance foothold (:meth:`ground_height`)
        self.terrain = footholds_by_side(plan) is not None
        #: the support region of the previous row's soles in contact, and its key
        self._region_key: tuple[Any, Any] | None = None
        self._region: tuple[Any, list[float], list[float]] = (None, [], [])
        self._feet_z = (plan.initial_height,
                        0.5 * (self.schedule.final_left.z + self.schedule.final_right.z))

    def ground_height(self, tp: float) -> float:
        """Height [m] of the ground under the CoM at plan time ``tp`` [s]: the stance
        foothold's z of the step in progress (the plan's, independent of the estimator), the
        initial feet's mean before the first step and the final feet's after the last."""
        step = self.schedule.step_at(tp)
        if step is not None:
            return step.stance.z
        return self._feet_z[0] if tp < self.schedule.plan.t_init else self._feet_z[1]

    def append(self, state: EstimatedState, cmd: CpCommand, com_cmd_xy: ArrayLike,
               ik_ok: bool, com_true: NDArray[np.float64], v_true: NDArray[np.float64],
               fallen: bool, sole: tuple[float, float]) -> None:
        """One row: the estimator's state, the CP command, the commanded CoM (x, y) [m] and
        the IK flag of the whole-body stage, MuJoCo's CoM [m] and its velocity [m/s], the
        latched fall flag, and the soles' ground truth (largest tilt of a loaded sole [rad],
        a loaded sole on an edge 1/0: :meth:`sim_bridge.physics.BipedSim.sole_contact_truth`;
        NaN when unknown, as in a bag recorded before it existed)."""
        # (2) with omega = sqrt(g / z), z the true CoM height above the ground
        z = com_true[2] - self.ground_height(state.t - self.walk_start) if self.terrain \
            else com_true[2]
        cp_true = com_true[:2] + v_true[:2] / np.sqrt(self.g / z)
        contact = state.contact
        lf, rf = state.left_foot.tolist(), state.right_foot.tolist()
        key = ((lf[0], lf[1], lf[3]) if contact.left else None,
               (rf[0], rf[1], rf[3]) if contact.right else None)
        if key != self._region_key:  # the soles moved (in single support they repeat)
            region = support_region(*key, *self.half_sole)
            verts = region.verts
            nan2 = [np.nan, np.nan]
            self._region = (region, [min(v[0] for v in verts), min(v[1] for v in verts)]
                            if verts else nan2,
                            [max(v[0] for v in verts), max(v[1] for v in verts)]
                            if verts else nan2)
            self._region_key = key
        region, sp_lo, sp_hi = self._region
        zx, zy = state.zmp.tolist()
        dx, dy = cmd.zmp_desired.tolist()
        has = bool(region.verts)
        in_sp = has and state.zmp_valid and region.contains(zx, zy, tol=1e-3)
        des_in = has and region.contains(dx, dy, tol=1e-9)
        tp = state.t - self.walk_start
        cx, cy = np.asarray(com_cmd_xy, dtype=float).tolist()
        # one row in the order of LOG_COLUMNS
        self.log.append_row([
            state.t, *state.com.tolist(), *com_true.tolist(), *state.cp.tolist(),
            *cp_true.tolist(), *cmd.xi_d.tolist(), *cmd.xi_target.tolist(), zx, zy,
            float(state.zmp_valid), dx, dy, *cmd.zmp_projected.tolist(), float(cmd.projected),
            float(contact.value != "none"), float(in_sp), float(des_in), cx, cy, float(ik_ok),
            float(fallen), float(0.0 <= tp <= self.walk_end - self.walk_start),
            float(self.schedule.steps_completed(tp)), *sp_lo, *sp_hi,
            float(cmd.plan_revision), float(sole[0]), float(sole[1])])


def log_from_rows(plan: FootstepPlan, walk_start: float, rows: dict[str, np.ndarray],
                  n: int, robot: str | None = None) -> WalkLog:
    """WalkLog of ``n`` ticks from the rows of the graph's topics (``state``, ``cp``, ``com``,
    ``gt``: one labelled array per tick, as ``cp-walking launch`` observes them and ``report``
    reads them from a bag), by ``run_walk``'s :class:`WalkLogger`; g and the sole are those
    of ``robot`` (a name or robot YAML path; None: the package's biped)."""
    desc = load_robot(robot)
    foot = read_foot_geometry(desc.model_path, "left", desc.feet["left"])
    g, _ = read_world_constants(desc.model_path)
    logger = WalkLogger(n, plan, walk_start, g, (foot.length, foot.width))
    for k in range(n):
        gt, com_cmd = rows["gt"][k], rows["com"][k]
        logger.append(EstimatedState.from_array(rows["state"][k]),
                      CpCommand.from_array(rows["cp"][k]), com_cmd[1:3], com_cmd[4] > 0.5,
                      gt[1:4], gt[4:7], gt[GT["fallen"]] > 0.5,
                      (gt[GT["sole_tilt"]], gt[GT["sole_edge"]]))
    return logger.log


def _mean_abs_mm(err: NDArray[np.float64], axis: int) -> float:
    """Mean absolute value [mm] of column ``axis`` of errors [m]; NaN for no rows."""
    return 1e3 * float(np.mean(np.abs(err[:, axis]))) if len(err) else float("nan")


def walk_metrics(log: WalkLog, controller: str, steps_planned: int) -> dict:
    """Metrics over the ticks flagged ``in_window`` (the walk, from plan start to plan end).

    CP error = estimated CP minus xi_d (9); the ``_true`` keys use MuJoCo's ground-truth CP.
    The ``cp_error_stepping_*`` keys average over the stepping phase only
    (:attr:`WalkLog.stepping`: without the initial stance and the final rest, where the
    error is small). ``zmp_desired_in_support_fraction`` is the fraction of ticks whose desired
    ZMP p_d of the CP law lay inside the support polygon before the projection,
    ``zmp_projected_fraction`` that the projection moved; ``zmp_in_support_fraction`` is the
    *measured* centre of pressure in the polygon of the soles in contact, which physics keeps
    inside flat soles (so it is nearly always 1). ``sole_tilt_max_deg`` and
    ``sole_edge_fraction`` are MuJoCo's (ground truth): the largest tilt of a loaded sole and
    the fraction of ticks with a loaded sole on an edge (NaN when the log has no such reading).
    ``fell`` is latched by the loop (pelvis too low, or a non-foot body touching the floor).
    """
    w = log.column("in_window") > 0.5
    if not np.any(w):
        raise InputError("the log holds no tick inside the walk window")
    err = log.column("cp")[w] - log.column("xi_d")[w]
    err_true = log.column("cp_true")[w] - log.column("xi_d")[w]
    t_all = log.column("t")
    st = w & (t_all >= log.stepping[0] - 1e-9) & (t_all <= log.stepping[1] + 1e-9)
    err_st = log.column("cp")[st] - log.column("xi_d")[st]
    err_st_true = log.column("cp_true")[st] - log.column("xi_d")[st]
    tilt, edge = log.column("sole_tilt")[w], log.column("sole_edge")[w]
    com_err = np.linalg.norm(log.column("com")[w] - log.column("com_true")[w], axis=1)
    t = log.column("t")
    # how far the measured ZMP lies from the projected desired ZMP (multi-body effects)
    valid = w & (log.column("zmp_valid") > 0.5)
    zmp_err = np.abs(log.column("zmp")[valid] - log.column("zmp_projected")[valid])
    zmp_err_mean = zmp_err.mean(axis=0) if len(zmp_err) else np.full(2, np.nan)
    return {
        "controller": controller,
        "cp_error_definition": CP_ERROR_DEFINITION,
        "fell": bool(np.any(log.column("fallen") > 0.5)),
        "steps_completed": int(log.column("steps_completed")[-1]),
        "steps_planned": int(steps_planned),
        "cp_error_mean_abs_x_mm": 1e3 * float(np.mean(np.abs(err[:, 0]))),
        "cp_error_mean_abs_y_mm": 1e3 * float(np.mean(np.abs(err[:, 1]))),
        "cp_error_max_abs_x_mm": 1e3 * float(np.max(np.abs(err[:, 0]))),
        "cp_error_max_abs_y_mm": 1e3 * float(np.max(np.abs(err[:, 1]))),
        "cp_error_mean_abs_x_mm_true": 1e3 * float(np.mean(np.abs(err_true[:, 0]))),
        "cp_error_mean_abs_y_mm_true": 1e3 * float(np.mean(np.abs(err_true[:, 1]))),
        "cp_error_max_abs_x_mm_true": 1e3 * float(np.max(np.abs(err_true[:, 0]))),
        "cp_error_max_abs_y_mm_true": 1e3 * float(np.max(np.abs(err_true[:, 1]))),
        "cp_error_stepping_mean_abs_x_mm": _mean_abs_mm(err_st, 0),
        "cp_error_stepping_mean_abs_y_mm": _mean_abs_mm(err_st, 1),
        "cp_error_stepping_mean_abs_x_mm_true": _mean_abs_mm(err_st_true, 0),
        "cp_error_stepping_mean_abs_y_mm_true": _mean_abs_mm(err_st_true, 1),
        "com_estimation_error_max_mm": 1e3 * float(np.max(com_err)),
        "com_estimation_error_mean_mm": 1e3 * float(np.mean(com_err)),
        "zmp_in_support_fraction": float(np.mean(log.column("zmp_in_support")[w] > 0.5)),
        "zmp_desired_in_support_fraction":
            float(np.mean(log.column("zmp_desired_in_support")[w] > 0.5)),
        "zmp_projected_fraction": float(np.mean(log.column("projected")[w] > 0.5)),
        "zmp_tracking_error_mean_abs_x_mm": 1e3 * float(zmp_err_mean[0]),
        "zmp_tracking_error_mean_abs_y_mm": 1e3 * float(zmp_err_mean[1]),
        "sole_tilt_max_deg": float(np.degrees(np.max(tilt))),
        "sole_edge_fraction": float(np.mean(edge)),
        "ik_unreachable_ticks": int(np.sum(log.column("ik_ok") < 0.5)),
        # step adjustments (0: the planner's plan throughout)
        "plan_revisions": int(np.max(log.column("plan_revision"))) if log.n else 0,
        "duration_s": float(t[-1] - t[0]) if log.n > 1 else 0.0,
    }


def fall_metrics(detected: tuple[int, FallEvent] | None, ground_truth_tick: int | None
                 ) -> dict:
    """The fall keys of the metrics of ``simulate`` and ``launch`` alike.

    ``detected``: (tick, fall) of the controller's fall detection (in process the stage's
    record, in the graph the ``cp_walking/fall`` message's:
    :func:`~cp_walking.ros.messages.fall_from_msg`); ``ground_truth_tick``: the first tick the
    simulator says fallen (evaluation only); ticks are the 1 ms physics ticks. ``fell`` is
    either (a detected fall stops the walk); ``fall_detected_by`` names who saw it;
    ``fall_detection`` is the controller's (tick, t [s], criterion, message: :meth:`~cp_walking.
    core.control.fall_detection.FallEvent.describe`) or None; ``fall_ground_truth_t`` [s] and
    ``fall_lead_time_s`` (ground truth minus detection) are None when unknown (the run
    stopped before the ground truth tripped)."""
    by = ([BY_CONTROLLER] if detected is not None else []) + (
        [BY_GROUND_TRUTH] if ground_truth_tick is not None else [])
    gt_t = None if ground_truth_tick is None else stamp_to_seconds(ground_truth_tick * TICK_NS)
    out: dict = {"fell": bool(by), "fall_detected_by": by, "fall_detection": None,
                 "fall_ground_truth_t": gt_t, "fall_lead_time_s": None}
    if detected is not None:
        tick, fall = detected
        t = stamp_to_seconds(tick * TICK_NS)
        out["fall_detection"] = {"tick": tick, "t": t, "criterion": str(fall.criterion),
                                 "message": fall.describe()}
        if gt_t is not None:
            out["fall_lead_time_s"] = gt_t - t
    return out


def stalled_short(metrics: Mapping[str, Any]) -> str | None:
    """Why a run that did not fall is no walk, or None: a node stalled (``stalled_nodes``, the
    first found) and the controllers walked fewer than the planned steps. The exit reason of
    ``launch`` and ``report`` alike (both exit 3 then)."""
    stalled = metrics.get("stalled_nodes") or {}
    if metrics["fell"] or not stalled or metrics["steps_completed"] >= metrics["steps_planned"]:
        return None
    node, st = next(iter(stalled.items()))
    return (f"node '{node}' stalled after tick {st['last_tick']}: steps "
            f"{metrics['steps_completed']} of {metrics['steps_planned']} walked")
