"""Metrics of a recorded walk from its bag alone (``cp-walking report``,
:mod:`cp_walking.app.bag_commands`).

Rebuilds the per-tick rows of ``/cp_walking/state``, ``/cp_walking/cp_command``,
``/cp_walking/com_command`` and ``/sim/ground_truth`` (one per tick, first message wins, as the
launcher's observer) and feeds them to :func:`cp_walking.app.evaluation.metrics.log_from_rows` and
:func:`cp_walking.app.evaluation.metrics.walk_metrics`, so the keys and values equal those of the
live
``cp-walking launch`` run. The plan, controller and walk start come from the bag's
``cp_walking`` metadata (written by ``launch --record``), else from the plan topic and the
parameters file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cp_walking.app.evaluation.end_of_run import fall_hold_ticks, run_last_tick
from cp_walking.app.evaluation.metrics import (
    WalkLog,
    fall_metrics,
    log_from_rows,
    walk_metrics,
)
from cp_walking.core.control.fall_detection import FallEvent
from cp_walking.core.errors import PlanError
from cp_walking.core.params import DEFAULT_PARAMS_FILE, load_node_params
from cp_walking.core.plan.footsteps import FootstepPlan, plan_from_yaml
from cp_walking.core.sensors import TICK_NS
from cp_walking.core.state import CP_COMMAND_FIELDS, GT, STATE_FIELDS
from cp_walking.description.robot import load_robot
from cp_walking.ros import messages as m
from cp_walking.ros.bags.live_sets import live_sets
from cp_walking.ros.bags.reader import (
    BagError,
    BagInfo,
    check_types,
    deserialize,
    graph_namespace,
    iter_raw,
    open_bag,
)
from cp_walking.ros.errors import LabelError, MessageError
from cp_walking.ros.layouts import LabelledLayout
from cp_walking.ros.stall import stalls_in_run

ROW_TOPICS: dict[str, tuple[str, m.RecordCodec | LabelledLayout]] = {
    "state": (m.STATE, m.STATE_CODEC), "cp": (m.CP_COMMAND, m.CP_COMMAND_CODEC),
    "com": (m.COM_COMMAND, m.COM_COMMAND_LAYOUT), "gt": (m.GROUND_TRUTH, m.GROUND_TRUTH_LAYOUT)}
#: bags recorded before the typed interfaces: state and CP command as labelled arrays
_LEGACY = {m.STATE: LabelledLayout(STATE_FIELDS), m.CP_COMMAND: LabelledLayout(CP_COMMAND_FIELDS)}
_ARRAY = "std_msgs/msg/Float64MultiArray"


if TYPE_CHECKING:
    from sim_bridge.disturbance import TickPush

@dataclass
class BagRun:
    """What a bag says about its walk: plan, controller, walk start [s], per-tick rows."""

    plan: FootstepPlan
    controller: str
    walk_start: float
    rows: dict[str, np.ndarray]
    n: int
    fallen_at: int | None
    #: ticks the recorded run had (its planned ticks up to its end: a fall, the controller's
    #: detection plus the hold), and per row topic the ticks of it that have no message
    end: int = 0
    missing: dict[str, int] = field(default_factory=dict)
    #: why the bag does not hold the whole run ('' if it does: :func:`completeness`)
    incomplete: str = ""
    #: the control nodes that stalled (:func:`~cp_walking.ros.stall.stalls_in_run`): node ->
    #: its last tick before the gap and the ticks its input went on
    stalled: dict[str, dict[str, int]] = field(default_factory=dict)
    #: the tick of each row (0..n-1 in lockstep; the control ticks of a decimated real-time
    #: run), and the period [ticks] on which every row is due
    ticks: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    period: int = 1


def bag_topic(info: BagInfo, topic: str) -> str:
    """The recorded name of graph topic ``topic`` (node-relative): under the namespace the
    bag's graph ran in (``cp-walking launch --namespace``), ``/`` for a plain launch."""
    return m.resolve(topic, graph_namespace(info))


def _plan(info: BagInfo) -> FootstepPlan:
    text = info.run_info.get("plan")
    try:
        if text is not None:
            return plan_from_yaml(text)
        topic = bag_topic(info, m.FOOTSTEP_PLAN)
        if topic in info.topics:
            check_types(info, [topic])
        for raw in iter_raw(info, [topic]):
            msg: Any = deserialize(raw)
            # a bag recorded before the typed interfaces: the plan YAML in a std_msgs/String
            return plan_from_yaml(msg.data) if raw.msgtype == "std_msgs/msg/String" \
                else m.plan_from_msg(msg)
        raise BagError(f"{info.folder}: no footstep plan (no cp_walking metadata and no "
                       f"{m.FOOTSTEP_PLAN} message)")
    except PlanError as exc:
        raise BagError(f"{info.folder}: the recorded footstep plan is invalid: {exc}") from None


def unpack_row(key: str, layout: m.RecordCodec | LabelledLayout, raw: bytes,
                topic: str) -> np.ndarray:
    """One row of ``topic``; a ground truth recorded before the sole readings
    (:data:`~cp_walking.ros.messages.GROUND_TRUTH_LAYOUT_V1`) gets them as NaN."""
    try:
        return layout.unpack_raw(raw, topic)
    except LabelError:
        if key != "gt":
            raise
        old = m.GROUND_TRUTH_LAYOUT_V1.unpack_raw(raw, topic)
        return np.concatenate([old, np.full(len(GT) - len(old), np.nan)])


def load_run(info: BagInfo, params_file: str | Path = DEFAULT_PARAMS_FILE,
             controller: str | None = None) -> BagRun:
    """Rows by tick from the bag; BagError if a needed topic is missing or malformed."""
    row_topics = {key: (bag_topic(info, t), _LEGACY.get(t, layout) if info.topics.get(
        bag_topic(info, t)) == _ARRAY else layout) for key, (t, layout) in ROW_TOPICS.items()}
    check_types(info, [t for t, _ in row_topics.values() if t in info.topics])
    missing = [t for t, _ in row_topics.values() if t not in info.topics]
    if missing:
        raise BagError(f"{info.folder}: topics {missing} are not in the bag (record them for "
                       "a report)")
    plan = _plan(info)
    ri = info.run_info
    if "walk_start_time" in ri:
        walk_start = float(ri["walk_start_time"])
    else:
        from cp_walking.core.control.cp_controller import CP_CONTROLLER_PARAMS

        walk_start = load_node_params("cp_controller", CP_CONTROLLER_PARAMS,
                                      params_file)["walk_start_time"]
    controller = controller or ri.get("controller") or "extended"
    by_topic = {topic: (key, layout) for key, (topic, layout) in row_topics.items()}
    found: dict[str, dict[int, np.ndarray]] = {k: {} for k in ROW_TOPICS}
    for raw in iter_raw(info, by_topic):
        key, layout = by_topic[raw.topic]
        try:
            a = unpack_row(key, layout, raw.data, raw.topic)
        except ValueError as exc:
            raise BagError(f"{info.folder}: {exc}") from None
        found[key].setdefault(m.tick_of_seconds(float(a[0])), a)
    n_max = int(ri["ticks"]) if "ticks" in ri else 1 + max(
        (max(d) for d in found.values() if d), default=-1)
    fallen = sorted(k for k, a in found["gt"].items() if a[GT["fallen"]] > 0.5)
    fallen_at = fallen[0] if fallen else None
    # the run ends by the loops' rule (the bridge steps on until the teardown: not part of
    # the run)
    detected = controller_fall(info)
    end = 1 + run_last_tick(n_max, fallen_at, None if detected is None else detected[0],
                            fall_hold_ticks(TICK_NS * 1e-9))
    # the ticks that have every row (as the launcher's metrics take them): all of them in
    # lockstep, the control ticks a real-time run with a decimated control delivered
    ticks = [k for k in sorted(found["gt"]) if k < end and all(k in d for d in found.values())]
    if not ticks:
        raise BagError(f"{info.folder}: no tick has all of {list(by_topic)}")
    rows = {k: np.array([found[k][i] for i in ticks]) for k in ROW_TOPICS}
    # the rows due: state and commands on control ticks, the ground truth on sensor ticks
    periods = ri.get("periods", [1, 1])  # (the bag's metadata holds values as text)
    control, sensor = (int(p) for p in (json.loads(periods) if isinstance(periods, str)
                                        else periods))
    due = {"state": control, "cp": control, "com": control, "gt": sensor}
    lacking = {k: sum(1 for i in range(0, end, due[k]) if i not in d) for k, d in found.items()}
    return BagRun(plan, controller, walk_start, rows, len(ticks), fallen_at, end, lacking,
                  completeness(info, end, lacking, found["gt"], sensor),
                  stalls_in_run({k: sorted(d) for k, d in found.items()}),
                  np.array(ticks, dtype=np.int64), math.lcm(control, sensor))


#: the type of the controller's fall report (``cp_walking/fall``)
FALL_TYPE = "cp_walking_msgs/msg/Fall"


def controller_fall(info: BagInfo) -> tuple[int, FallEvent] | None:
    """(tick, fall) of the controller's fall report (``cp_walking/fall``, a
    ``cp_walking_msgs/Fall``: :func:`~cp_walking.ros.messages.fall_from_msg`) in the bag, or
    None (none, or a bag recorded before the topic was). BagError naming the topic if it has
    another type (a bag recorded before the typed report: a std_msgs/String) or a malformed
    message."""
    topic = bag_topic(info, m.FALL)
    if topic not in info.topics:
        return None
    if info.topics[topic] != FALL_TYPE:
        raise BagError(f"{info.folder}: topic {topic} has type {info.topics[topic]}, not "
                       f"{FALL_TYPE} (a bag recorded before the typed fall report?): the "
                       "controller's fall cannot be read")
    check_types(info, [topic])
    for raw in iter_raw(info, [topic]):
        try:
            return m.fall_from_msg(deserialize(raw))
        except MessageError as exc:
            raise BagError(f"{info.folder}: {exc}") from None
    return None


def completeness(info: BagInfo, end: int, missing: dict[str, int],
                 gt: dict[int, Any], sensor_period: int = 1) -> str:
    """Why the bag lacks part of its run, or '': not closed (a killed recorder), the ground
    truth (published on every sensor tick, every ``sensor_period`` ticks) ending before the
    run's ``end``, or, in lockstep (every row on every tick), a missing row."""
    why = [w for w in info.warnings if "not closed" in w]
    last = max(gt, default=-1)
    if last + sensor_period < end:
        why.append(f"the recording stops at tick {last}, the run had {end} ticks")
    if info.run_info.get("mode") == "lockstep" and any(missing.values()):
        why.append("missing rows " + ", ".join(f"{k} {v}" for k, v in missing.items() if v))
    return "; ".join(why)


def bag_robot(info: BagInfo) -> str | None:
    """The robot (name or YAML path) the bag's launch ran (``cp-walking launch --robot``,
    stored in the bag's cp_walking metadata); None: the package's biped."""
    robot = info.run_info.get("robot")
    return str(robot) if robot else None


def load_joint_positions(info: BagInfo, ticks: Iterable[int]) -> dict[int, np.ndarray]:
    """The 12 joint angles [rad] (the recorded robot's joint order, :func:`bag_robot`) of
    ``/joint_states`` at ``ticks`` (tick -> angles; the first message of a tick wins, absent
    ticks are left out); BagError if the bag has no joint states or a message is malformed."""
    from cp_walking.core.sensors import TICK_NS
    from cp_walking.ros.cdr import header_end
    from cp_walking.ros.errors import CdrError

    topic = bag_topic(info, m.JOINT_STATES)
    if topic not in info.topics:
        raise BagError(f"{info.folder}: topic {topic} is not in the bag (record it for a "
                       "video)")
    check_types(info, [topic])
    want = set(ticks)
    joints = load_robot(bag_robot(info)).joints
    out: dict[int, np.ndarray] = {}
    for raw in iter_raw(info, [topic]):
        try:
            tick = header_end(raw.data)[0] // TICK_NS
            if tick not in want or tick in out:
                continue
            msg: Any = deserialize(raw)
            q = np.array(msg.position, dtype=np.float64)
            order = m.joint_order(msg.name, joints)
            if q.shape != (len(joints),):
                raise MessageError(f"{q.size} positions, expected {len(joints)}")
        except (CdrError, MessageError) as exc:
            raise BagError(f"{info.folder}: {topic}: {exc}") from None
        out[tick] = q[order]
    return out


def load_pushes(info: BagInfo) -> list[TickPush]:
    """The pushes of a bag's ``sim/push_applied`` (none if not recorded): runs of consecutive
    ticks with the same body and force [N, world] become one push each."""
    from cp_walking.core.sensors import TICK_NS
    from sim_bridge.disturbance import TickPush

    topic = bag_topic(info, m.PUSH_APPLIED)
    if topic not in info.topics:
        return []
    check_types(info, [topic])
    ticks: dict[tuple[str, int], tuple[float, float, float]] = {}
    for raw in iter_raw(info, [topic]):
        msg: Any = deserialize(raw)
        tick = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // TICK_NS
        f = msg.wrench.force
        ticks.setdefault((msg.header.frame_id, tick), (f.x, f.y, f.z))
    out: list[TickPush] = []
    for (body, tick), force in sorted(ticks.items()):
        last = out[-1] if out else None
        if last is not None and last.body == body and last.end == tick and last.force == force:
            out[-1] = TickPush(force, body, last.start, last.n_ticks + 1)
        else:
            out.append(TickPush(force, body, tick, 1))
    return out


def report(bag: str | Path, params_file: str | Path = DEFAULT_PARAMS_FILE,
           controller: str | None = None) -> tuple[dict, WalkLog, BagRun, BagInfo]:
    """Metrics (keys of ``walk_metrics``), the log, the run and the bag info."""
    info = open_bag(bag)
    run = load_run(info, params_file, controller)
    log = log_from_rows(run.plan, run.walk_start, run.rows, run.n, bag_robot(info))
    metrics = walk_metrics(log, run.controller, len(run.plan.steps))
    # the fall keys as the launcher writes them: the controller's report, the ground truth's
    # fall within the run
    gt_fall = run.fallen_at if run.fallen_at is not None and run.fallen_at < run.end else None
    metrics.update(fall_metrics(controller_fall(info), gt_fall))
    metrics.update({"complete": not run.incomplete, "incomplete_reason": run.incomplete,
                    "ticks_expected": run.end,
                    "ticks_missing": max(len(range(0, run.end, run.period)) - run.n, 0),
                    "messages_missing": dict(run.missing),
                    "live_parameter_sets": [vars(ls) for ls in live_sets(info)],
                    "stalled_nodes": run.stalled})
    return metrics, log, run, info
