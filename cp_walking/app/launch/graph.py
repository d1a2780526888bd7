"""``cp-walking launch``: the walk as five ROS 2 processes (a Python stand-in for ros2 launch).

Validates every node's parameters and the plan first (exit 2 before any process starts), then
starts the five executables with the parameter file in the caller's ``ROS_DOMAIN_ID`` (or an
isolated free one, ``--isolated-domain``), refuses to start next to another running graph,
observes ``/cp_walking/state``, ``/cp_walking/cp_command``, ``/cp_walking/com_command``,
``/sim/ground_truth`` and ``/cp_walking/fall``, shows progress, tears the group down on
completion, a fall, Ctrl-C or a dead node (named, with its exit code), and writes the metrics
of ``cp-walking simulate`` (same :func:`cp_walking.app.evaluation.metrics.walk_metrics`, same log
columns)
for what ran: ``fell`` and the steps from the ground truth and the controller's fall detection
(``/cp_walking/fall``: the run then ends :data:`~cp_walking.app.evaluation.metrics.FALL_HOLD_S`
later, as ``run_walk`` ends it), the CP errors over the ticks with all four rows, the missing
rows counted per topic.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from cp_walking.app.evaluation.metrics import (
    WalkLog,
    fall_metrics,
    log_from_rows,
    stalled_short,
    walk_metrics,
)
from cp_walking.app.launch.config import (
    LAYOUTS,
    NODES,
    OBSERVER_NODE,
    OTHER_GRAPH,
    REALTIME_CONTROL_RATE,
    TICK,
    LaunchConfig,
    LaunchError,
)
from cp_walking.app.launch.processes import (
    Exited,
    ProcessGroup,
    find_executable,
    namespace_remaps,
    node_command,
    ros_arg,
    ros_env,
)
from cp_walking.app.plant_args import add_plant_argument
from cp_walking.app.push_args import add_push_arguments, pushes_from_args
from cp_walking.app.robot_args import add_robot_argument
from cp_walking.core.errors import InputError
from cp_walking.core.params import DEFAULT_PARAMS_FILE, node_key
from cp_walking.core.plan.gait import GaitSchedule
from cp_walking.core.sensors import TICK_NS, stamp_to_seconds
from cp_walking.ros.domain import caller_domain, free_domain
from cp_walking.ros.errors import DomainError
from sim_bridge.disturbance import Push, PushError

if TYPE_CHECKING:
    from cp_walking.app.launch.observer import Observer
    from cp_walking.app.launch.record import LaunchRecording

__all__ = ["LAYOUTS", "NODES", "REALTIME_CONTROL_RATE", "VIEW_PROCESS", "LaunchError",
           "LaunchResult", "add_parser", "cmd_launch", "executable", "process_command",
           "run_launch"]

MODULES = {"footstep_planner": "cp_walking.ros.nodes.footstep_planner_node",
           "state_estimator": "cp_walking.ros.nodes.state_estimator_node",
           "cp_controller": "cp_walking.ros.nodes.cp_controller_node",
           "zmp_admittance_controller": "cp_walking.ros.nodes.zmp_admittance_node",
           "sim_bridge": "sim_bridge.node"}
CONTAINER_MODULE = "cp_walking.ros.nodes.container"
#: the live view (``--view``): a Foxglove WebSocket server, one more process
VIEW_PROCESS = "live_view"
VIEW_MODULE = "cp_walking.app.live_view_node"
#: niceness of the live view's process (all its threads, DDS readers included): on a loaded
#: machine it yields the CPU to the walk's nodes
VIEW_NICE = 10
#: the sim bridge's statistics, in the launch's temp folder
STATS_FILE = "sim_bridge_stats.json"
#: [s] between two checks for another graph under the namespace (node names counted)
GRAPH_CHECK_S = 0.25
STALL_LOG_S = 1.0  # [s] between two log lines naming a stalled node
#: [s] after the ground truth reached the end, at most this long for the other topics' rows
#: (a late-joining reliable reader can wait up to a 3 s heartbeat for its repairs)
ROWS_GRACE_S = 5.0
#: [s] real time (where ticks are skipped): not longer than this without a new row
ROWS_QUIET_S = 0.3


@dataclass
class LaunchResult:
    """Outcome of one graph run: exit code, log, metrics, child exits, bridge statistics."""

    code: int
    log: WalkLog | None = None
    metrics: dict = field(default_factory=dict)
    exits: list[Exited] = field(default_factory=list)
    message: str = ""


def executable(name: str) -> list[str]:
    """The command of node executable ``name`` of the graph (:func:`find_executable`)."""
    module = {"container": CONTAINER_MODULE, VIEW_PROCESS: VIEW_MODULE}.get(name) \
        or MODULES[name]
    return find_executable(name, module)


def process_command(proc: str, nodes: tuple[str, ...], params_file: Path,
                    overrides: Mapping[str, Mapping[str, str]],
                    wrap: Callable[[str, str], list[str]] | None = None,
                    tmp: Path | None = None, namespace: str = "/") -> list[str]:
    """Command line of one process of a layout, its nodes under ``namespace``. A container
    gets its nodes as arguments and each node's overrides in a params file of its own
    (``tmp/overrides_<proc>.yaml``, sections ``/**/NODE``, which rcl matches in any namespace;
    a ``-p NODE:NAME:=VALUE`` rule matches only the root namespace); ``wrap(proc, module)``
    (the recording's publication counter) replaces the executable."""
    single = len(nodes) == 1
    name, module = (proc, MODULES[proc]) if single else ("container", CONTAINER_MODULE)
    exe = executable(name) if wrap is None else wrap(proc, module)
    remaps = namespace_remaps(namespace)
    if single:
        return node_command(exe, params_file, overrides[proc], remaps)
    out = Path(tempfile.mkdtemp(prefix="cp_walking_")) if tmp is None else tmp
    per_node = out / f"overrides_{proc}.yaml"
    per_node.write_text(yaml.safe_dump({  # values as rcl would parse them from -p
        node_key(n): {"ros__parameters": {k: yaml.safe_load(v)
                                          for k, v in overrides[n].items()}}
        for n in nodes}))
    return node_command([*exe, *nodes], [params_file, per_node], None, remaps)


def _cpu_ticks(pid: int) -> int:
    """CPU ticks (user + system) process ``pid`` has used so far; 0 once it is gone."""
    try:
        f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(f[11]) + int(f[12])
    except (OSError, IndexError, ValueError):
        return 0


def run_launch(plan_path: str | Path, controller: str = "extended", mode: str = "lockstep",
               duration: float | None = None, params_file: str | Path = DEFAULT_PARAMS_FILE,
               metrics_out: str | Path | None = None, record: str | None = None,
               use_sim_time: bool = True, domain_id: int | None = None,
               progress: bool = True, stall_timeout: float = 20.0,
               record_overwrite: bool = False, compose: str = "none",
               metrics: bool = True, isolated: bool = False,
               namespace: str = "/", view: bool = False, view_port: int = 8765,
               view_rate: float | None = None,
               control_rate: float | None = None,
               pushes: Sequence[Push] = (), robot: str | None = None,
               push_sources: Sequence[str] = (), world: str | Path | None = None,
               plant: str | None = None) -> LaunchResult:
    """Run the graph once; see the module docstring. Exit code 0 walked, 1 fell, 2 usage
    (a bad parameter, plan or domain: before any process starts), 3 a node died / the graph
    stalled, 130 interrupted; the metrics of what ran are written in every case that started
    the graph. ``compose`` picks the process layout (:data:`LAYOUTS`). ``metrics=False``
    observes only the ground truth. Domain: ``domain_id``, else a free one with ``isolated``
    (localhost discovery), else the caller's ``ROS_DOMAIN_ID`` and discovery range. Every node,
    the observer and the recorder run under ``namespace`` (its own /clock too), so several
    robots can share a domain. ``control_rate`` [Hz] (None: the params file's) sets the
    estimator's and the bridge's ``control_rate``. ``view``
    also starts the live view (:mod:`cp_walking.app.live_view_node`: a Foxglove WebSocket
    server on ``view_port``, sending ``view_rate`` frames/s, default its parameter's).
    ``robot`` (a name or robot YAML path) is every node's ``robot`` parameter (None: the
    params file's, the biped). ``push_sources``: the nodes whose live pushes on ``sim/push``
    the bridge takes (its ``accept_pushes_from``; none by default). ``world``: a world file
    whose terrain the bridge builds into its model (its ``world`` parameter; the bag's run
    information records the file's text). ``plant``: a preset of
    :data:`sim_bridge.plant.PLANT_PRESETS` (its bridge parameters; the run information records
    them); None: the params file's values.

    The phases: the arguments validated (:meth:`LaunchConfig.build`), the launch set up
    (:func:`_start`), the graph run and watched (:func:`_run_graph`), the report
    (:func:`_report`)."""
    say = _progress_printer(progress)
    try:
        cfg = LaunchConfig.build(
            say, plan_path=plan_path, controller=controller, mode=mode, duration=duration,
            params_file=params_file, metrics_out=metrics_out, record=record,
            record_overwrite=record_overwrite, use_sim_time=use_sim_time,
            domain_id=domain_id, isolated=isolated, stall_timeout=stall_timeout,
            compose=compose, metrics=metrics, namespace=namespace, view=view,
            view_port=view_port, view_rate=view_rate, control_rate=control_rate,
            pushes=pushes, robot=robot, push_sources=push_sources, world=world, plant=plant)
        run = _start(cfg, say)
    except LaunchError as exc:  # nothing started: a usage error
        return LaunchResult(2, message=str(exc))
    return _report(run, _run_graph(run))


def _progress_printer(progress: bool) -> Callable[[str], None]:
    """The launch's progress lines on stderr (``[launch] ...``), or silence."""
    def say(msg: str) -> None:
        if progress:
            print(f"[launch] {msg}", file=sys.stderr, flush=True)
    return say


@dataclass(frozen=True)
class _Run:
    """A launch set up (:func:`_start`), no process started yet."""

    cfg: LaunchConfig
    say: Callable[[str], None]
    domain_id: int
    env: dict[str, str]  # the children's environment
    tmp: Path  # the launch's temp folder (removed by the report)
    #: the processes to start: the config's layout, the recorder in the container if it
    #: records there
    layout: Mapping[str, tuple[str, ...]]
    #: every node's overrides as ``-p`` values (:func:`_command_overrides`)
    overrides: dict[str, dict[str, str]]
    rec: LaunchRecording | None
    obs: Observer

    @property
    def stats_file(self) -> Path:
        """The sim bridge's statistics, written once it stops stepping."""
        return self.tmp / STATS_FILE


@dataclass
class _Outcome:
    """How the graph's run ended (:func:`_run_graph`): its code (0 ran to its end, fell or not;
    3 a node died, the graph stalled, another graph appeared or the recorder did not start;
    130 interrupted) and message, the CPU percent per process, the children's exits, the wall
    time [s] of the run and since the fall was seen (None: none)."""

    code: int = 0
    message: str = ""
    cpu: dict[str, float] = field(default_factory=dict)
    exits: list[Exited] = field(default_factory=list)
    wall: float = 0.0
    after_fall: float | None = None


# --- start: the domain, the temp folder, the recording, the overrides, the processes ---------
def _start(cfg: LaunchConfig, say: Callable[[str], None]) -> _Run:
    """Set the launch up: its ROS domain, its temp folder, the recording, every node's
    command-line overrides and the launcher's node. LaunchError when no domain is usable or
    another graph runs in it."""
    domain_id, env = _domain(cfg)
    if cfg.isolated:
        say(f"isolated ROS_DOMAIN_ID={domain_id} (checked free, localhost discovery)")
    if cfg.namespace != "/":
        say(f"namespace {cfg.namespace} (its own {cfg.namespace}/clock)")
    tmp = Path(tempfile.mkdtemp(prefix="cp_walking_launch_"))
    rec = _recording(cfg, tmp)
    layout = dict(cfg.layout)
    if rec is not None and rec.host == "container":  # the recorder runs in the container
        layout["container"] = ("recorder", *layout["container"])
    overrides = _command_overrides(cfg, tmp, rec)
    return _Run(cfg, say, domain_id, env, tmp, layout, overrides, rec,
                _observer(cfg, domain_id, tmp))


def _domain(cfg: LaunchConfig) -> tuple[int, dict[str, str]]:
    """The ROS domain (``domain_id``, else a free one with ``isolated``, else the caller's)
    and the children's environment; LaunchError if the domain is not usable."""
    try:
        domain_id = cfg.domain_id
        if domain_id is None:
            domain_id = free_domain() if cfg.isolated else caller_domain()
        elif cfg.isolated:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        return domain_id, ros_env(domain_id, localhost=cfg.isolated)
    except DomainError as exc:
        raise LaunchError(str(exc)) from exc


def _recording(cfg: LaunchConfig, tmp: Path) -> LaunchRecording | None:
    """The recording of ``--record`` (None: none), with the run information it stores; it
    runs inside the container when the container holds the sim bridge."""
    if cfg.record is None:
        return None
    # the recording hook; loaded only to record (it brings rclpy and the MCAP writer)
    from cp_walking.app.launch.record import LaunchRecording

    rec = LaunchRecording(Path(cfg.record), tmp, cfg.record_overwrite, cfg.namespace, {
        "plan": Path(cfg.plan_path).read_text(), "plan_file": str(cfg.plan_path),
        "controller": cfg.controller, "walk_start_time": cfg.walk_start, "mode": cfg.mode,
        "ticks": cfg.ticks, "params": cfg.params_file.read_text(), **cfg.robot_values,
        "periods": list(cfg.periods),
        **({"world": Path(cfg.world).read_text()} if cfg.world else {}),
        **({"plant": json.dumps({"preset": cfg.plant, **cfg.plant_values})}
           if cfg.plant_values else {})})
    if "sim_bridge" in cfg.layout.get("container", ()):
        rec.host = "container"
    return rec


def _command_overrides(cfg: LaunchConfig, tmp: Path, rec: LaunchRecording | None
                       ) -> dict[str, dict[str, str]]:
    """Every node's overrides as ``-p`` values (:func:`ros_arg`): the config's
    (:func:`~cp_walking.app.launch.config.node_overrides`) after ``use_sim_time``, and the
    sim bridge's run values: its statistics file, the observers it waits for (the launcher,
    and the recorder in a process of its own), the ticks to run, the pushes and the nodes it
    takes live pushes from; the recorder's own when it runs in the container."""
    bridge: dict[str, Any] = {
        "stats_file": str(tmp / STATS_FILE),
        "observers": [OBSERVER_NODE, *(["recorder"] if rec and rec.host == "recorder" else [])],
        "max_ticks": cfg.ticks}
    if cfg.push_ticks:
        bridge["pushes"] = [p.spec(TICK) for p in cfg.push_ticks]
    if cfg.push_sources:
        bridge["accept_pushes_from"] = list(cfg.push_sources)
    values = {node: {"use_sim_time": cfg.use_sim_time, **over}
              for node, over in cfg.overrides.items()}
    values["sim_bridge"].update(bridge)
    out = {node: {k: ros_arg(v) for k, v in over.items()} for node, over in values.items()}
    if rec is not None and rec.host == "container":
        out["recorder"] = {**rec.node_params(), "writer": "process"}
    return out


def _observer(cfg: LaunchConfig, domain_id: int, tmp: Path) -> Observer:
    """The launcher's node in the graph; LaunchError (the temp folder removed) if another
    graph already publishes in the domain."""
    # rclpy loads only when a graph runs: the CLI imports this module to build its parser
    from cp_walking.app.launch.observer import Observer

    obs = Observer(domain_id, cfg.ticks, cfg.metrics, cfg.namespace, cfg.periods)
    foreign = obs.foreign_graph()
    if foreign:
        obs.close()
        shutil.rmtree(tmp, ignore_errors=True)
        raise LaunchError(f"another graph runs in ROS_DOMAIN_ID={domain_id} "
                          f"({'; '.join(foreign)}): use another domain or --isolated-domain")
    return obs


def _run_graph(run: _Run) -> _Outcome:
    """Start the recorder and the graph's processes, watch the run to its end and stop them;
    the launcher's node then leaves the graph (after lingering for another graph found)."""
    out = _Outcome()
    t_start = time.monotonic()
    try:
        with ProcessGroup(env=run.env) as rec_group, ProcessGroup(env=run.env) as group:
            _start_processes(run, group, rec_group)
            out.code, out.message, out.cpu = _watch(run, group)
            out.exits = _stop(run, group, rec_group, out.code)
    except RuntimeError as exc:  # the recorder did not start
        out.code, out.message = 3, str(exc)
    finally:
        if out.message.startswith(OTHER_GRAPH):
            run.obs.linger(_graph_names(run.layout))
        run.obs.close()
    out.wall = time.monotonic() - t_start
    out.after_fall = None if run.obs.t_fall is None else time.monotonic() - run.obs.t_fall
    return out


def _start_processes(run: _Run, group: ProcessGroup, rec_group: ProcessGroup) -> None:
    """The recorder's process first (once it subscribes to every graph topic), then the
    layout's processes, then the live view."""
    cfg, rec, say = run.cfg, run.rec, run.say
    if rec is not None and rec.host == "recorder":
        rec.start(rec_group, run.obs.node)
        say(f"recorder started, recording to {cfg.record}")
    for proc_name, nodes in run.layout.items():
        cmd = process_command(proc_name, nodes, cfg.params_file, run.overrides,
                              None if rec is None else rec.wrap, run.tmp, cfg.namespace)
        proc = group.start(proc_name, cmd)
        say(f"started {proc_name} (pid {proc.pid}): {cmd[0]}" if len(nodes) == 1 else
            f"started {proc_name}: {', '.join(nodes)} (pid {proc.pid}): {cmd[0]}")
    if cfg.view:
        _start_view(cfg, group, say)
    say(f"ROS_DOMAIN_ID={run.domain_id}; waiting for the graph to connect "
        f"({cfg.mode}, {cfg.controller}, {cfg.ticks} ticks)")


def _start_view(cfg: LaunchConfig, group: ProcessGroup, say: Callable[[str], None]) -> None:
    """The live view's process (niced: :data:`VIEW_NICE`)."""
    values: dict[str, Any] = {"port": cfg.view_port, **cfg.robot_values, **cfg.world_values}
    if cfg.view_rate is not None:
        values["rate"] = float(cfg.view_rate)
    nice = ["nice", "-n", str(VIEW_NICE)] if shutil.which("nice") else []
    proc = group.start(VIEW_PROCESS, [*nice, *node_command(
        executable(VIEW_PROCESS), None, {k: ros_arg(v) for k, v in values.items()},
        namespace_remaps(cfg.namespace))])
    say(f"started {VIEW_PROCESS} (pid {proc.pid}): Foxglove WebSocket "
        f"ws://localhost:{cfg.view_port}")


def _stop(run: _Run, group: ProcessGroup, rec_group: ProcessGroup, code: int) -> list[Exited]:
    """After a run to its end, wait for the bridge's statistics and for the recorder to have
    every message published; then stop the graph and the recorder. Returns their exits."""
    rec = run.rec
    t_stats = time.monotonic() + 5.0  # the bridge writes them once it stops stepping
    while code in (0, 1) and not run.stats_file.exists() and time.monotonic() < t_stats:
        time.sleep(0.01)
    if rec is not None and code in (0, 1) and not rec.settle(group):
        run.say("warning: the recorder still lacks messages after 5 s; stopping anyway")
    # a contained recorder drains and closes its bag before the container exits
    exits = group.shutdown(timeout=5.0 if rec is None else 10.0)
    if rec is not None:
        exits += rec_group.shutdown(timeout=10.0)
    return exits


def _graph_names(layout: Mapping[str, tuple[str, ...]]) -> list[str]:
    """The node names of this graph and its launcher (:meth:`Observer.other_graph`)."""
    return [OBSERVER_NODE, *(nm for nodes in layout.values() for nm in nodes)]


# --- watch: the observer's loop --------------------------------------------------------------
def _watch(run: _Run, group: ProcessGroup) -> tuple[int, str, dict[str, float]]:
    """Observe the run until its end: the last tick or the fall, plus a short grace for the
    other topics' rows. Returns (code, message, CPU percent per process): 0 (fell or not is
    decided from the rows), 3 a process died, the ground truth stalled or another graph runs
    under the namespace, 130 interrupted."""
    cfg, obs, say = run.cfg, run.obs, run.say
    stall_timeout, lockstep = cfg.stall_timeout, cfg.mode == "lockstep"
    schedule = GaitSchedule(cfg.plan)
    last_progress = last_new = time.monotonic()
    seen = -1
    cpu0: dict[str, tuple[int, float]] = {}
    code, message = 0, ""
    t_end: float | None = None  # wall time the ground truth reached the end
    names = _graph_names(run.layout)
    next_graph_check = next_stall_log = 0.0
    while True:
        obs.connect()
        obs.lean.spin_once()
        now = time.monotonic()
        if now >= next_graph_check:  # another graph under this namespace: never ours to report
            next_graph_check = now + GRAPH_CHECK_S
            other = obs.other_graph(names)
            if other:
                code, message = 3, other
                break
        if obs.t_fall is None and (obs.fallen_at is not None
                                   or obs.controller_fall is not None):
            obs.t_fall = now
        if obs.walked_through():
            t_end = t_end or now
            end = obs.end
            quiet = not lockstep and time.monotonic_ns() - obs.last_row_ns > ROWS_QUIET_S * 1e9
            if obs.delivered(end) or now - t_end > ROWS_GRACE_S or quiet:
                break
            continue
        dead = group.poll()
        if dead:
            code, message = 3, _died(dead[0], run.layout)
            break
        if group.stop_requested:
            code, message = 130, "interrupted"
            break
        if obs.last_tick != seen:
            if seen < 0:
                say("graph connected; walking")
                cpu0 = {nm: (_cpu_ticks(p.pid), now) for nm, p in group.procs.items()}
            seen, last_new = obs.last_tick, now
        elif now - last_new > (stall_timeout if seen >= 0 else 3 * stall_timeout):
            code = 3
            message = (f"graph stalled at tick {seen} ({obs.describe_gaps()})"
                       if seen >= 0 else "graph did not connect")
            break
        if now >= next_stall_log and (stall := obs.stall.check()) is not None:
            next_stall_log = now + STALL_LOG_S
            say(f"node '{stall[0]}' has answered nothing since tick {stall[1]} (the ground "
                f"truth is at tick {obs.stall.tick['gt']}): stalled")
        if now - last_progress > 0.5 and seen >= 0:
            _say_progress(cfg, schedule, seen, say)
            last_progress = now
    _say_falls(obs, say)
    return code, message, _cpu_percent(group, cpu0)


def _died(dead: Exited, layout: Mapping[str, tuple[str, ...]]) -> str:
    """The message of a process that died: the node, or the process and its nodes."""
    what = layout.get(dead.name, (dead.name,))
    if len(what) == 1:
        return f"node '{dead.name}' died with exit code {dead.returncode}"
    return (f"process '{dead.name}' ({', '.join(what)}) died with exit code "
            f"{dead.returncode}")


def _say_progress(cfg: LaunchConfig, schedule: GaitSchedule, seen: int,
                  say: Callable[[str], None]) -> None:
    """The progress line at ground-truth tick ``seen``: sim time, step, ticks."""
    steps = schedule.steps_completed(seen * TICK - cfg.walk_start)
    say(f"sim t={seen * TICK:6.3f} s  step {steps} of {len(cfg.plan.steps)}  "
        f"({seen + 1}/{cfg.ticks} ticks)")


def _say_falls(obs: Observer, say: Callable[[str], None]) -> None:
    """The falls seen (the controller's, the ground truth's) and the run's last tick."""
    if obs.controller_fall is not None:
        k, fall = obs.controller_fall
        say(f"the controller detected a fall at tick {k}: {fall.describe()}")
    if (gt := obs.ground_truth_fall()) is not None:
        say(f"the robot fell at tick {gt} (ground truth)")
    if obs.controller_fall is not None or gt is not None:
        say(f"the run ends at tick {obs.end - 1}")


def _cpu_percent(group: ProcessGroup, cpu0: Mapping[str, tuple[int, float]]
                 ) -> dict[str, float]:
    """CPU percent per process since ``cpu0`` (its CPU ticks and wall time at the start)."""
    hz = os.sysconf("SC_CLK_TCK")
    now = time.monotonic()
    return {nm: 100.0 * (_cpu_ticks(p.pid) - cpu0[nm][0]) / hz / (now - cpu0[nm][1])
            for nm, p in group.procs.items() if nm in cpu0 and now > cpu0[nm][1]}


# --- report: the metrics, their JSON, the result ---------------------------------------------
def _report(run: _Run, out: _Outcome) -> LaunchResult:
    """The result of the run: the metrics of what ran (also written to ``metrics_out``), the
    exit code from them (1 fell; 3 standing but a node stalled for good, or the recording
    failed); the temp folder removed."""
    cfg, say = run.cfg, run.say
    result = LaunchResult(out.code, exits=out.exits, message=out.message)
    if result.code not in (0, 1):
        say(f"ERROR: {result.message}; all nodes stopped")
    m, result.log = _run_metrics(run.obs, cfg)
    m["zmp_model"] = cfg.params["zmp_admittance_controller"]["zmp_model"]
    stats = json.loads(run.stats_file.read_text()) if run.stats_file.exists() else {}
    m.update({"mode": cfg.mode, "compose": cfg.compose, "ros_domain_id": run.domain_id,
              "control_rate": cfg.control_rate,
              "wall_time_s": out.wall, "wall_after_fall_s": out.after_fall,
              "cpu_percent": out.cpu, "sim_bridge": stats, "stalled_nodes": run.obs.stall.stalled,
              "real_time_factor": stats.get("real_time_factor", float("nan")),
              "exit_reason": result.message or ("fell" if m["fell"] else "walked")})
    if run.rec is not None:
        m["recording"] = run.rec.finish(list(run.layout), result.exits)
    result.metrics = m
    if result.code in (0, 1):
        result.code = 1 if m["fell"] else 0
    if result.code == 0 and (short := stalled_short(m)) is not None:
        # standing, but not walked: a node stalled and the controllers never ran the rest
        _fail(result, short, say)
    if run.rec is not None:
        _check_recording(result, cfg.record, say)
    say(f"done: {m['duration_s']:.2f} s simulated, fell={m['fell']}, steps "
        f"{m['steps_completed']}/{len(cfg.plan.steps)}, missing rows {m.get('missing_ticks')}, "
        f"lockstep timeouts {stats.get('timeouts')}, "
        f"bridge RTF {m['real_time_factor']:.2f}")
    if cfg.metrics_out:
        Path(cfg.metrics_out).write_text(json.dumps(m, indent=2) + "\n")
    shutil.rmtree(run.tmp, ignore_errors=True)
    return result


def _fail(result: LaunchResult, message: str, say: Callable[[str], None]) -> None:
    """Exit code 3 with ``message``; the metrics' ``exit_reason`` agrees."""
    result.code, result.message = 3, message
    result.metrics["exit_reason"] = message
    say(f"ERROR: {message}")


def _check_recording(result: LaunchResult, bag: str | None, say: Callable[[str], None]
                     ) -> None:
    """Say what the recording got; exit code 3 if it failed in a run that ended well."""
    r = result.metrics["recording"]
    say(f"recorded {r['recorded_total']} of {r['published_total']} published messages to "
        f"{bag}: {r['lost_total']} lost")
    if (r["error"] or r["recorder_exit_code"]) and result.code in (0, 1):
        _fail(result, f"recording failed: {r['error'] or r['recorder_exit_code']}", say)


def _run_metrics(obs: Observer, cfg: LaunchConfig) -> tuple[dict, WalkLog | None]:
    """The metrics of what ran: ``fell`` and the other ``fall_*`` keys from the ground truth
    and the controller's fall report (:func:`~cp_walking.app.evaluation.metrics.fall_metrics`,
    whatever rows are missing), ``steps_completed`` (up to the last tick that has all four rows;
    the ground truth's end with ``--no-metrics``), the CP metrics over the ticks that have all
    four rows, and the missing rows counted per topic; and the log of those ticks."""
    plan, walk_start = cfg.plan, cfg.walk_start
    end = min(obs.end, max(obs.last_tick + 1, 0))
    t_last = (end - 1) * TICK - walk_start
    m: dict = {"controller": cfg.controller,
               **fall_metrics(obs.controller_fall, obs.ground_truth_fall()),
               "steps_completed": GaitSchedule(plan).steps_completed(t_last) if end > 0 else 0,
               "steps_planned": len(plan.steps),
               "duration_s": stamp_to_seconds(max(end - 1, 0) * TICK_NS),
               "ticks_observed": end, "missing_ticks": obs.missing(end)}
    if not cfg.metrics:
        m["note"] = "--no-metrics: only the ground truth was observed"
        return m, None
    ticks = np.flatnonzero(obs.complete(end))
    # the steps the controllers ran: up to the last tick with all rows, not the ground
    # truth's end (a node that stalled for good walked no further)
    m["steps_completed"] = GaitSchedule(plan).steps_completed(
        int(ticks[-1]) * TICK - walk_start) if ticks.size else 0
    log = None
    if ticks.size:
        log = log_from_rows(plan, walk_start, obs.rows_of(ticks), int(ticks.size), cfg.robot)
        try:
            cp = walk_metrics(log, cfg.controller, len(plan.steps))
        except InputError as exc:  # e.g. --duration shorter than walk_start_time
            m["note"] = str(exc)
        else:
            m.update({k: v for k, v in cp.items() if k not in m})
    return m, log


def cmd_launch(args: argparse.Namespace) -> int:
    """CLI handler of ``cp-walking launch`` (argparse namespace from ``cli.build_parser``)."""
    try:
        pushes = pushes_from_args(args)
    except PushError as exc:
        print(f"cp-walking launch: {exc}", file=sys.stderr)
        return 2
    res = run_launch(args.plan, args.controller, args.mode, args.duration,
                     args.params, args.metrics, args.record,
                     record_overwrite=args.overwrite,
                     compose=args.compose,
                     metrics=not args.no_metrics,
                     isolated=args.isolated_domain,
                     namespace=args.namespace,
                     view=args.view, view_port=args.view_port, view_rate=args.view_rate,
                     control_rate=args.control_rate, pushes=pushes, robot=args.robot,
                     push_sources=[n for n in (args.accept_pushes_from or "").split(",")
                                   if n.strip()], world=args.world, plant=args.plant)
    if res.code == 2:
        print(f"cp-walking launch: {res.message}", file=sys.stderr)
    return res.code


# argparse._SubParsersAction is bag_commands.Subparsers; not imported from there, because
# bag_commands -> rerun -> launch would make an import cycle in cp_walking.app (import-linter)
def add_parser(sub: argparse._SubParsersAction, default_plan: str,
               default_params: str) -> None:
    """Register the ``launch`` subcommand on an argparse subparsers object."""
    p = sub.add_parser("launch", help="walk a plan as a ROS 2 node graph (5 processes)")
    p.add_argument("--plan", default=default_plan, help="footstep plan YAML")
    p.add_argument("--controller", choices=("lip", "extended"), default="extended")
    p.add_argument("--world", metavar="W.yaml", help="world file: the terrain the sim bridge "
                   "builds into its model (its 'world' parameter); default the flat floor")
    add_plant_argument(p)
    add_robot_argument(p)
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--duration", type=float, help="sim seconds (default: plan + 0.5 s)")
    p.add_argument("--params", default=default_params, help="parameters YAML")
    p.add_argument("--record", metavar="BAG_DIR", help="record every graph topic into an "
                   "MCAP bag (rosbag2 folder)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing BAG_DIR")
    p.add_argument("--compose", choices=tuple(LAYOUTS), default="none",
                   help="process layout: every node its own process (none), the three "
                   "controllers in one container process (controllers), or the controllers "
                   "and the sim bridge in one (all); same nodes and topics")
    p.add_argument("--metrics", help="write the metrics JSON here (also when the run fails "
                   "after it started: the metrics of what ran)")
    p.add_argument("--isolated-domain", action="store_true", help="run in a ROS domain of "
                   "its own (checked free, printed; localhost discovery) instead of the "
                   "caller's ROS_DOMAIN_ID and discovery range")
    p.add_argument("--control-rate", type=float, metavar="HZ", help="rate of estimation and "
                   "control (1000 / HZ an integer: 1000, 500, 250, ...; default: the params "
                   f"file's control_rate, in realtime mode {REALTIME_CONTROL_RATE:g} Hz if the "
                   "file keeps 1000); the bridge holds 1 kHz and extrapolates in between")
    p.add_argument("--namespace", default="/", metavar="NS", help="run the whole robot "
                   "under NS (node-relative topics become /NS/..., its /clock /NS/clock): "
                   "several robots in one domain")
    p.add_argument("--no-metrics", action="store_true", help="observe only the ground truth "
                   "(progress, falls, run statistics; no CP metrics): the graph without the "
                   "launcher's other three 1 kHz subscriptions")
    p.add_argument("--view", action="store_true", help="also start the live view: a Foxglove "
                   "WebSocket server (open ws://localhost:PORT in Foxglove) showing the robot, "
                   "footsteps, CP, ZMP, support polygon and the CP error")
    p.add_argument("--view-port", type=int, default=8765, metavar="PORT",
                   help="TCP port of the live view (default 8765)")
    p.add_argument("--view-rate", type=float, metavar="HZ",
                   help="live view frames per second (default: the node's rate parameter, 30)")
    add_push_arguments(p)
    p.add_argument("--accept-pushes-from", metavar="NODE[,NODE]", help="nodes whose live "
                   "pushes on sim/push the bridge takes (names in the namespace, fnmatch "
                   "patterns: '_ros2cli_*' for ros2 topic pub); default none")
    p.set_defaults(func=cmd_launch)
