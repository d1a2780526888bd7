"""The launch's configuration: the graph's nodes and layouts, and :class:`LaunchConfig`, the
arguments of :func:`~cp_walking.app.launch.graph.run_launch` validated once, before any
process starts (every failure a :class:`LaunchError`, the launch's exit 2).

The parameter values the launch sets on the nodes over the params file are built in one place,
:func:`node_overrides`, typed: they are validated as they are, and formatted for the command
line by :func:`~cp_walking.app.launch.processes.ros_arg`.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from cp_walking.app.plant_args import plant_params
from cp_walking.app.world_check import WorldError, load_world_for
from cp_walking.core.control_rate import CONTROL_RATE_PARAM, control_period, sensor_period
from cp_walking.core.errors import CpWalkingError, InputError, ParameterError, PlanError
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.plan.footsteps import FootstepPlan
from cp_walking.core.plan.gait import GaitSchedule
from cp_walking.core.sensors import TICK_NS, stamp_to_seconds
from cp_walking.ros.errors import MessageError
from cp_walking.ros.names import normalize_namespace
from cp_walking.ros.node_params import load_planner_plan, validate_graph
from sim_bridge.disturbance import (
    Push,
    PushError,
    PushSchedule,
    TickPush,
    check_push_limits,
    resolve_pushes,
)
from sim_bridge.plant import PLANT_PRESETS

NODES = ("footstep_planner", "state_estimator", "cp_controller", "zmp_admittance_controller",
         "sim_bridge")
CONTROLLERS = ("state_estimator", "cp_controller", "zmp_admittance_controller")
#: process layouts of ``--compose``: process name -> the nodes it runs (a container when
#: several, :mod:`cp_walking.ros.nodes.container`); the graph and its topics are the same
LAYOUTS: dict[str, dict[str, tuple[str, ...]]] = {
    "none": {n: (n,) for n in NODES},
    "controllers": {"footstep_planner": ("footstep_planner",), "controllers": CONTROLLERS,
                    "sim_bridge": ("sim_bridge",)},
    "all": {"footstep_planner": ("footstep_planner",),
            "container": (*CONTROLLERS, "sim_bridge")},
}
#: the launcher's node: the sim bridge starts once it subscribes to the ground truth; on each
#: observed topic it takes the rows of one node (anyone else's are dropped)
OBSERVER_NODE = "cp_walking_launcher"
#: the message of another graph found under the namespace while this one runs
OTHER_GRAPH = "another graph runs under namespace"
EXTRA_TIME = 0.5  # [s] after the plan's end, as run_walk
#: control rate of a real-time launch whose params file keeps the default (1000 Hz) and no
#: --control-rate is given: on 2 cores one process per node walks the paper plan in real time
#: at 250 Hz in 6 of 6 runs with the bridge at 999.3-999.9 Hz, at 500 Hz in 3 of 6, at
#: 1000 Hz in 0 of 6 (test/perf/bench_realtime.py, README "Control rate")
REALTIME_CONTROL_RATE = 250.0
TICK = stamp_to_seconds(TICK_NS)  # [s] one control tick


class LaunchError(CpWalkingError, RuntimeError):
    """The launch cannot start: a bad argument, parameter, plan, world or push, no usable ROS
    domain, or another graph in it; the message says which (exit code 2)."""


@dataclass(frozen=True)
class LaunchConfig:
    """One launch, validated (:meth:`build`): the arguments of ``run_launch`` and what they
    resolve to (the plan, the validated parameters, the pushes in ticks, the run's ticks)."""

    plan_path: str | Path
    controller: str
    mode: str
    params_file: Path
    metrics_out: str | Path | None
    record: str | None
    record_overwrite: bool
    use_sim_time: bool
    domain_id: int | None
    isolated: bool
    stall_timeout: float
    compose: str
    metrics: bool
    namespace: str  # normalized: "/" or "/a/b"
    view: bool
    view_port: int
    view_rate: float | None
    robot: str | None
    push_sources: tuple[str, ...]
    world: str | Path | None
    plant: str | None
    #: the process layout of ``compose`` (:data:`LAYOUTS`)
    layout: Mapping[str, tuple[str, ...]]
    plan: FootstepPlan
    #: the nodes' parameters, validated (params file, robot, overrides)
    params: Mapping[str, dict[str, Any]]
    #: the values the launch sets over the params file, by node (:func:`node_overrides`)
    overrides: Mapping[str, Mapping[str, Any]]
    robot_values: Mapping[str, str]  # {"robot": ...} or {}
    world_values: Mapping[str, str]  # {"world": absolute path} or {}
    plant_values: Mapping[str, float]  # the sim bridge's values of the preset, or {}
    push_ticks: tuple[TickPush, ...]
    ticks: int  # ticks to run (:func:`walk_ticks`)

    @classmethod
    def build(cls, say: Callable[[str], None], *, plan_path: str | Path, controller: str,
              mode: str, duration: float | None, params_file: str | Path,
              metrics_out: str | Path | None, record: str | None, record_overwrite: bool,
              use_sim_time: bool, domain_id: int | None, isolated: bool, stall_timeout: float,
              compose: str, metrics: bool, namespace: str, view: bool, view_port: int,
              view_rate: float | None, control_rate: float | None, pushes: Sequence[Push],
              robot: str | None, push_sources: Sequence[str], world: str | Path | None,
              plant: str | None) -> LaunchConfig:
        """Validate the arguments of ``run_launch`` (in this order: the bag folder, the view's
        port, the layout, the namespace, the plant, the plan, the world, every node's
        parameters, the pushes); LaunchError naming the first problem. ``say`` hears the
        real-time control rate when it is picked here (:data:`REALTIME_CONTROL_RATE`)."""
        _check_bag_folder(record, record_overwrite)
        if view:
            _check_view_port(view_port)
        layout = _layout(compose)
        ns = _namespace(namespace)
        plant_values = _plant_values(plant)
        params_path = Path(params_file)
        robot_values = {"robot": str(robot)} if robot else {}
        plan = _load_plan(plan_path, robot_values)
        world_values = _checked_world(world, plan, params_path, robot)
        overrides, params = _validated_params(
            say, plan, params_path, mode, control_rate, partial(
                node_overrides, plan_path, controller, mode, robot_values, world_values,
                plant_values))
        walk_start = params["cp_controller"]["walk_start_time"]
        push_ticks = _checked_pushes(pushes, plan, params, walk_start, robot)
        return cls(plan_path, controller, mode, params_path, metrics_out, record,
                   record_overwrite, use_sim_time, domain_id, isolated, stall_timeout, compose,
                   metrics, ns, view, view_port, view_rate, robot, tuple(push_sources), world,
                   plant, layout, plan, params, overrides, robot_values, world_values,
                   plant_values, tuple(push_ticks), walk_ticks(plan, walk_start, duration))

    @property
    def walk_start(self) -> float:
        """[s] the CP controller's walk start time."""
        return self.params["cp_controller"]["walk_start_time"]

    @property
    def control_rate(self) -> float:
        """[Hz] the rate of estimation and control."""
        return self.params["state_estimator"]["control_rate"]

    @property
    def periods(self) -> tuple[int, int]:
        """Ticks between two rows: of the control (state, commands), of the sensors (the
        ground truth)."""
        bridge = self.params["sim_bridge"]
        return (control_period(bridge["control_rate"]),
                sensor_period(bridge["sensor_rate"], bridge["control_rate"]))


def node_overrides(plan_path: str | Path, controller: str, mode: str,
                   robot_values: Mapping[str, str], world_values: Mapping[str, str],
                   plant_values: Mapping[str, float],
                   control_rate: float | None = None) -> dict[str, dict[str, Any]]:
    """The values the launch sets on each node over the params file, typed: the plan, the CP
    law, the mode (in real time the estimator takes the newest sensor messages), the control
    rate (None: the file's), the robot, the world and the plant preset."""
    rate = {} if control_rate is None else {"control_rate": float(control_rate)}
    sensors = {"sensor_reliability": "best_effort"} if mode == "realtime" else {}
    return {
        "footstep_planner": {"plan_file": str(Path(plan_path).resolve()), **robot_values},
        "state_estimator": {**rate, **robot_values, **sensors},
        "cp_controller": {"controller": controller, **robot_values},
        "zmp_admittance_controller": dict(robot_values),
        "sim_bridge": {"mode": mode, **rate, **robot_values, **world_values, **plant_values}}


def walk_ticks(plan: FootstepPlan, walk_start: float, duration: float | None) -> int:
    """Ticks to run: ``duration`` [s], or the plan plus 0.5 s as ``run_walk`` does."""
    if duration is not None:
        return max(1, int(round(duration / TICK)))
    return int(round((walk_start + GaitSchedule(plan).end_time + EXTRA_TIME) / TICK))


def view_port_problem(port: int) -> str:
    """Why the live view cannot serve on ``port`` (out of range, in use), or ''."""
    if not 0 <= port <= 65535:
        return f"--view-port must be in 0..65535, got {port}"
    if port == 0:
        return ""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError as exc:
            return f"--view-port {port} is not free ({exc.strerror}): pick another"
    return ""


def _check_bag_folder(record: str | None, overwrite: bool) -> None:
    """The bag folder of ``--record`` is free (or to be overwritten)."""
    if record is None:
        return
    # the recording hook; loaded only to record (it brings rclpy and the MCAP writer)
    from cp_walking.app.launch.record import check_output

    try:
        check_output(record, overwrite)
    except FileExistsError as exc:
        raise LaunchError(str(exc)) from exc


def _check_view_port(port: int) -> None:
    """The live view can serve on ``port``."""
    problem = view_port_problem(port)
    if problem:
        raise LaunchError(problem)


def _layout(compose: str) -> Mapping[str, tuple[str, ...]]:
    """The process layout named ``compose``."""
    if compose not in LAYOUTS:
        raise LaunchError(f"--compose must be one of {sorted(LAYOUTS)}, got '{compose}'")
    return LAYOUTS[compose]


def _namespace(namespace: str) -> str:
    """``namespace`` normalized (``"/"`` or ``"/a/b"``)."""
    try:
        return normalize_namespace(namespace)
    except MessageError as exc:
        raise LaunchError(str(exc)) from exc


def _plant_values(plant: str | None) -> dict[str, float]:
    """The sim bridge's values of the plant preset ({} for None: the params file's)."""
    if plant is not None and plant not in PLANT_PRESETS:
        raise LaunchError(f"--plant must be one of {sorted(PLANT_PRESETS)}, got '{plant}'")
    return plant_params(plant)


def _load_plan(plan_path: str | Path, robot_values: Mapping[str, str]) -> FootstepPlan:
    """The plan, loaded as the footstep planner loads it for the robot."""
    try:
        return load_planner_plan({"plan_file": str(plan_path), **robot_values})
    except (ParameterError, PlanError, OSError) as exc:
        raise LaunchError(str(exc)) from exc


def _checked_world(world: str | Path | None, plan: FootstepPlan, params_file: Path,
                   robot: str | None) -> dict[str, str]:
    """The sim bridge's ``world`` value ({} for none), the world checked against the plan."""
    if not world:
        return {}
    try:
        load_world_for(world, plan, params_file, RobotModel.load(robot).reach_limits())
    except (WorldError, PlanError, ParameterError, OSError) as exc:
        raise LaunchError(f"bad world {world}: {exc}") from exc
    return {"world": str(Path(world).resolve())}


def _validated_params(say: Callable[[str], None], plan: FootstepPlan, params_file: Path,
                      mode: str, control_rate: float | None,
                      overrides_at: Callable[[float | None], dict[str, dict[str, Any]]]
                      ) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """Every node's parameters validated with the overrides ``overrides_at(rate)`` at
    ``control_rate`` (None: the file's; in real time :data:`REALTIME_CONTROL_RATE` if the
    file keeps the default). Returns those overrides and the validated parameters."""
    try:
        overrides = overrides_at(control_rate)
        params = validate_graph(params_file, NODES, overrides, plan)
        if control_rate is None and mode == "realtime" and \
                params["state_estimator"]["control_rate"] == CONTROL_RATE_PARAM.default:
            say(f"realtime: control_rate {REALTIME_CONTROL_RATE:g} Hz (the bridge holds 1 kHz; "
                "--control-rate to change)")
            overrides = overrides_at(REALTIME_CONTROL_RATE)
            params = validate_graph(params_file, NODES, overrides, plan)
    except (ParameterError, PlanError, OSError) as exc:
        raise LaunchError(str(exc)) from exc
    return overrides, params


def _checked_pushes(pushes: Sequence[Push], plan: FootstepPlan,
                    params: Mapping[str, dict[str, Any]], walk_start: float,
                    robot: str | None) -> list[TickPush]:
    """The pushes resolved to ticks (gait phases on the plan's schedule: the bridge knows no
    gait, it gets sim times), checked against the robot's bodies and the bridge's bounds."""
    try:
        push_ticks = resolve_pushes(pushes, TICK, GaitSchedule(
            plan, params["zmp_admittance_controller"]["min_double_support"]), walk_start)
        if push_ticks:
            # the simulator (MuJoCo) only to check the pushed bodies
            from sim_bridge.physics import BipedSim

            PushSchedule(push_ticks).check_bodies(BipedSim(robot=robot))
            bounds = params["sim_bridge"]
            check_push_limits(push_ticks, TICK, bounds["max_push_force"],
                              bounds["max_push_duration"])
    except (PushError, InputError) as exc:
        raise LaunchError(str(exc)) from exc
    return push_ticks
