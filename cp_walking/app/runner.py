"""The in-process 1 kHz closed loop: physics, estimator, CP controller, ZMP control, IK.

Each tick runs exactly the stages the ROS nodes run (``StateEstimator`` ->
``CpControllerStage`` -> ``WholeBodyStage``), in the same order, on the same sensor data, so the
node graph in lockstep reproduces this loop. It is deterministic: the same plan and parameters
give a bit-identical trajectory. MuJoCo's ground truth is read only for the log (evaluation).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cp_walking.app.evaluation.end_of_run import fall_hold_ticks, run_last_tick
from cp_walking.app.evaluation.metrics import (
    FALL_HOLD_S,
    WalkLog,
    WalkLogger,
    fall_metrics,
    walk_metrics,
)
from cp_walking.core.control.fall_detection import FallEvent
from cp_walking.core.control_rate import control_period, is_control_tick
from cp_walking.core.errors import ParameterError
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.params import DEFAULT_PARAMS_FILE, load_node_params
from cp_walking.core.pipeline import STAGE_NODES, Stages
from cp_walking.core.plan.footsteps import FootstepPlan
from cp_walking.core.sensors import TICK_NS, stamp_to_seconds
from cp_walking.ros.node_params import check_graph, validate_graph

if TYPE_CHECKING:
    from cp_walking.core.control.cp_controller import PlanRevision
    from sim_bridge.disturbance import Push, TickPush
    from sim_bridge.physics import BipedSim

#: called once per logged tick with (tick, the simulation) before the step; it must only read
FrameHook = Callable[[int, "BipedSim"], None]
#: parameter overrides by node: typed values replacing the params file's (validated as it is)
Overrides = Mapping[str, Mapping[str, Any]]
#: the nodes whose sections the in-process walk reads, hence those ``overrides`` may name
WALK_NODES = (*STAGE_NODES, "sim_bridge")


def stage_overrides(controller: str | None = None, overrides: Overrides | None = None,
                    robot: str | None = None) -> dict[str, dict[str, Any]]:
    """``overrides`` as plain dicts, with ``controller`` (when given) as the ``cp_controller``
    section's CP law and ``robot`` (a name or robot YAML path) as every stage's ``robot`` on
    top. ParameterError for a node the walk does not read."""
    unknown = sorted(set(overrides or {}) - set(WALK_NODES))
    if unknown:
        raise ParameterError(f"overrides for unknown node(s) {unknown}; the walk reads "
                             f"{list(WALK_NODES)}")
    out = {node: dict(values) for node, values in (overrides or {}).items()}
    if controller:
        out.setdefault("cp_controller", {})["controller"] = controller
    if robot:
        for node in STAGE_NODES:
            out.setdefault(node, {})["robot"] = str(robot)
    return out


def build_stages(plan: FootstepPlan, params_file: str | Path = DEFAULT_PARAMS_FILE,
                 controller: str | None = None, robot: RobotModel | str | None = None,
                 overrides: Overrides | None = None) -> Stages:
    """Estimator, CP controller and whole-body stage from the nodes' sections of one params
    file, validated as the nodes validate them.

    ``controller`` (lip | extended) overrides the CP law of the ``cp_controller`` section and
    nothing else: the estimator and the ZMP controller are the same for both laws.
    ``overrides`` (typed values by node, e.g. ``{"cp_controller": {"step_adjustment": True}}``)
    replace the file's values and are validated with them (an unknown name or a bad value:
    ParameterError); ``controller`` wins over an override of the law. ``robot``: a model, or
    a robot name or YAML path (every stage's ``robot`` parameter); None: the parameters'."""
    model, name = (robot, None) if isinstance(robot, RobotModel) else (None, robot)
    merged = stage_overrides(controller, overrides, name)
    p = validate_graph(params_file, STAGE_NODES,
                       {node: merged.get(node, {}) for node in STAGE_NODES}, plan)
    if model is None:
        model = RobotModel.load(p["cp_controller"]["robot"])
    return Stages.from_params(model, plan, p)


@dataclass
class WalkResult:
    """Log and metrics of one in-process walk."""

    log: WalkLog
    metrics: dict
    late_liftoffs: int
    #: the pushes of the walk, resolved to ticks (empty: undisturbed)
    pushes: tuple[TickPush, ...] = ()
    #: the plan revisions of the walk (the planner's first; then one per step adjustment)
    revisions: tuple[PlanRevision, ...] = ()
    #: the controller's fall detection (None: none); the metrics' ``fall_*`` keys say more
    fall: FallEvent | None = None


def run_walk(plan: FootstepPlan, controller: str | None = "extended",
             params_file: str | Path = DEFAULT_PARAMS_FILE,
             extra_time: float = 0.5, frame_hook: FrameHook | None = None,
             pushes: Sequence[Push] = (), overrides: Overrides | None = None,
             fall_hold: float = FALL_HOLD_S, robot: str | None = None) -> WalkResult:
    """Walk ``plan`` in MuJoCo at 1 kHz with the CP law ``controller`` (None: the params
    file's); the simulated robot (its model error), its sensors and the fall height are the
    ``sim_bridge`` section's. ``frame_hook(tick, sim)`` (a video's
    :class:`~cp_walking.app.evaluation.video.QposRecorder`) sees the simulation at every
    logged tick, after the log row and before the step. ``pushes``
    (:class:`~sim_bridge.disturbance.Push`) act on the steps of their ticks
    (:func:`~sim_bridge.disturbance.resolve_push`; a gait phase on this plan's schedule);
    a bad push raises :class:`~sim_bridge.disturbance.PushError` before the walk.
    ``overrides``: parameter values by node (:data:`WALK_NODES`) replacing the params file's,
    validated as the nodes validate them (:func:`build_stages`). ``robot``: a robot name or
    YAML path (:mod:`cp_walking.description.robot`; None: the parameters', the biped).
    The walk ends at the ground truth's fall or ``fall_hold`` [s] after the controller detected
    one (the safe posture runs meanwhile), as ``cp-walking launch`` ends it
    (:func:`~cp_walking.app.evaluation.end_of_run.run_last_tick`).
    Returns the log and metrics."""
    from sim_bridge.command_extrapolation import CommandHistory
    from sim_bridge.config import SIM_BRIDGE_PARAMS  # only needed here
    from sim_bridge.disturbance import PushSchedule, check_push_limits, resolve_pushes
    from sim_bridge.physics import simulated_robot
    from sim_bridge.sensor_frame import read_sensor_frame
    from sim_bridge.sensor_model import SensorModel, SensorModelConfig

    stages = build_stages(plan, params_file, controller, robot, overrides=overrides)
    sim_p = load_node_params("sim_bridge", SIM_BRIDGE_PARAMS, params_file)  # as written
    sim_over = stage_overrides(None, overrides).get("sim_bridge")
    if sim_over:
        sim_p = load_node_params("sim_bridge", SIM_BRIDGE_PARAMS, params_file, sim_over)
    check_graph({"sim_bridge": sim_p})
    sensors = SensorModel(SensorModelConfig.from_params(sim_p))
    fall_height = sim_p["fall_height"]
    sim = simulated_robot(sim_p, stages.robot.description)
    q0 = stages.q_full_init
    sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0), plan.initial_height)
    dt = sim.timestep
    start = stages.cp.config.walk_start_time
    push_ticks = resolve_pushes(pushes, dt, stages.whole_body.schedule, start)
    check_push_limits(push_ticks, dt, sim_p["max_push_force"], sim_p["max_push_duration"])
    schedule = PushSchedule(push_ticks)
    schedule.check_bodies(sim)
    end = start + stages.whole_body.schedule.end_time
    n_ticks = int(round((end + extra_time) / dt))
    logger = WalkLogger(n_ticks, plan, start, stages.robot.gravity,
                        (stages.robot.foot.length, stages.robot.foot.width))
    log = logger.log
    fallen = False
    gt_tick: int | None = None  # first tick the ground truth says fallen
    detected: int | None = None  # tick of the controller's fall detection
    hold = fall_hold_ticks(dt, fall_hold)
    period = control_period(stages.estimator.config.control_rate)
    # the joint interface between control updates: as the sim bridge's (extrapolation only
    # when the control runs slower than the physics)
    commands = CommandHistory(q0[7:].copy(), sim_p["command_extrapolation"] if period > 1 else 0)
    for tick in range(n_ticks):
        frame = sensors.measure(read_sensor_frame(sim, stamp_to_seconds(tick * TICK_NS)))
        if is_control_tick(tick, period):
            state = stages.estimator.update(frame)
            cmd = stages.cp.update(state)
            if detected is None and stages.cp.fall is not None:
                detected = tick
            wb = stages.whole_body.update(state, cmd, stages.plan_of(cmd))
            commands.push(wb.joints, tick)
            fallen = fallen or sim.has_fallen(fall_height)  # ground truth: evaluation only
            logger.append(state, cmd, wb.com_target[:2], wb.ik_ok, sim.true_com(),
                          sim.true_com_velocity(), fallen, sim.sole_contact_truth())
            if frame_hook is not None:
                frame_hook(tick, sim)
        elif sim.has_fallen(fall_height):  # between control ticks: the last row says so
            fallen = True
            log.data["fallen"][log.n - 1] = 1.0
        if fallen:
            gt_tick = tick  # the metrics report the fall
        if tick >= run_last_tick(n_ticks, gt_tick, detected, hold):
            break  # the walk is over, by the launcher's rule too (end_of_run)
        schedule.apply(sim, tick)
        sim.step(commands.setpoint(tick))
    metrics = walk_metrics(log, stages.cp.config.controller, len(plan.steps))
    metrics["zmp_model"] = stages.whole_body.config.zmp_model
    fall = stages.cp.fall
    metrics.update(fall_metrics(None if detected is None or fall is None
                                else (detected, fall), gt_tick))
    return WalkResult(log, metrics, stages.cp.gait.late_steps, tuple(schedule.pushes),
                      tuple(stages.cp.revisions), fall)
