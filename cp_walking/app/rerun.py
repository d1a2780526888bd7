"""``cp-walking replay BAG --rerun NODE[,NODE...]``: regression check of nodes on recorded data.

Starts fresh instances of the named nodes (their console scripts, in a private
``ROS_DOMAIN_ID``, with the parameters stored in the bag or ``--params``), publishes the
recorded plan and, tick by tick, only the recorded *inputs* of the node set (inputs one node
of the set produces for another are left to it), waits for the set's outputs of that tick,
and compares each output with the recorded one: max |rerun - recorded| over all values and
ticks, per topic. In lockstep the graph is deterministic, so unchanged code reproduces the
recorded outputs exactly (deviation 0). Live parameter sets recorded on
``cp_walking/live_parameters`` are set on the rerun nodes before the tick they acted from, so a
walk retuned while it ran reruns exactly too.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from cp_walking.app.launch.graph import executable
from cp_walking.app.launch.processes import (
    ProcessGroup,
    namespace_remaps,
    node_command,
    ros_env,
)
from cp_walking.core.errors import ParameterError
from cp_walking.core.params import DEFAULT_PARAMS_FILE
from cp_walking.ros import messages as m
from cp_walking.ros.bags.live_sets import LiveSet, live_sets
from cp_walking.ros.bags.reader import (
    BagError,
    BagInfo,
    RawMessage,
    check_types,
    deserialize,
    graph_namespace,
    iter_raw,
)
from cp_walking.ros.bags.topics import msg_class
from cp_walking.ros.errors import MessageError
from cp_walking.ros.loop import LeanLoop, LoopNode
from cp_walking.ros.names import PLAN_REVISION_PUBLISHER, PUBLISHER
from cp_walking.ros.qos import GRAPH_QOS, REVISIONS_QOS, SENSOR_QOS

#: rerunnable nodes: (inputs, outputs); the plan is an input of all of them
NODE_IO: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "state_estimator": ((m.JOINT_STATES, m.IMU, m.WRENCH["left"], m.WRENCH["right"]),
                        (m.STATE,)),
    "cp_controller": ((m.STATE,), (m.CP_COMMAND,)),
    "zmp_admittance_controller": ((m.STATE, m.CP_COMMAND), (m.JOINT_COMMANDS, m.COM_COMMAND)),
}
_WB = "zmp_admittance_controller"
ALIASES = {"estimator": "state_estimator", "controller": "cp_controller", "admittance": _WB,
           "zmp_admittance": _WB, "whole_body": _WB}


def resolve_nodes(spec: str) -> list[str]:
    """Node names of ``a,b,...`` (aliases allowed); ParameterError naming the valid ones."""
    names = []
    for part in (p.strip() for p in spec.split(",")):
        name = ALIASES.get(part, part)
        if name not in NODE_IO:
            raise ParameterError(f"cannot rerun node '{part}': choose from {sorted(NODE_IO)} "
                             f"(aliases {sorted(ALIASES)})")
        if name not in names:
            names.append(name)
    if not names:
        raise ParameterError("--rerun needs at least one node")
    return names


def io_of(nodes: list[str]) -> tuple[list[str], list[str]]:
    """(inputs to replay, outputs to compare) of a node set."""
    outputs = [t for n in nodes for t in NODE_IO[n][1]]
    inputs = [t for n in nodes for t in NODE_IO[n][0] if t not in outputs]
    return list(dict.fromkeys(inputs)), list(dict.fromkeys(outputs))


def tick_of(topic: str, msg: object) -> int:
    """Tick a graph message belongs to: header stamp, ``tick=`` label or the ``t`` field."""
    if topic.endswith("/" + m.JOINT_COMMANDS):
        k = m.command_tick(msg)
        if k is None:
            raise MessageError(f"{topic}: command without a tick label")
        return k
    if hasattr(msg, "header"):
        return m.stamp_tick(msg)
    return m.tick_of_seconds(float(msg.data[0]))  # type: ignore[attr-defined]


@dataclass
class TopicDeviation:
    """Comparison of one output topic: ticks compared, max |deviation|, missing / extra."""

    topic: str
    compared: int = 0
    max_dev: float = 0.0
    worst_tick: int | None = None
    missing: int = 0
    extra: int = 0


@dataclass
class RerunResult:
    """Per-topic deviations and the number of ticks fed."""

    nodes: list[str]
    ticks: int
    topics: dict[str, TopicDeviation] = field(default_factory=dict)


def _values(msg: object) -> np.ndarray:
    """The values of an output message: the row of a typed state / CP command (as
    ``STATE_FIELDS`` / ``CP_COMMAND_FIELDS``), else the data of a labelled array."""
    for codec in (m.STATE_CODEC, m.CP_COMMAND_CODEC):
        if isinstance(msg, codec.msg_class):
            return codec.from_msg(msg)
    return np.asarray(msg.data, dtype=float)  # type: ignore[attr-defined]


def rerun(info: BagInfo, nodes: list[str], params_file: str | Path | None = None,
          domain_id: int | None = None, tick_timeout: float = 5.0,
          startup_timeout: float = 60.0) -> RerunResult:
    """Run the comparison (see the module doc); BagError on a bag without the needed topics,
    RuntimeError if a node dies or does not answer a tick within ``tick_timeout`` s."""
    ns = graph_namespace(info)  # the recorded graph's namespace: rerun there
    rec = _read_recording(info, nodes, ns)
    tmp = Path(tempfile.mkdtemp(prefix="cp_walking_rerun_"))
    params = _params_file(info, params_file, tmp)
    domain_id = domain_id if domain_id is not None else 1 + (os.getpid() + 37) % 100
    env = ros_env(domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    feeder = _Feeder(info, rec, nodes, ns, domain_id)
    try:
        with ProcessGroup(env=env) as group:
            _start_nodes(group, nodes, params, info.run_info.get("controller"), ns)
            feeder.connect(group, startup_timeout)
            for k in rec.ticks:
                feeder.feed(k, group, tick_timeout)
    finally:
        feeder.close()
    return RerunResult(nodes, len(rec.ticks), _deviations(rec, feeder.got))


@dataclass
class _Recording:
    """What a rerun replays and compares, read from the bag: the node set's inputs and
    outputs (fully qualified; ``rel_inputs`` relative), the plan's topic and first message,
    the inputs and the plan revisions by tick, the recorded outputs by topic and tick, the
    live sets of the rerun nodes by the tick they acted from, and the ticks to feed (those
    with every input)."""

    inputs: list[str]
    outputs: list[str]
    rel_inputs: list[str]
    plan_topic: str
    plan_raw: RawMessage
    feed: dict[int, list[RawMessage]]
    revisions: dict[int, list[RawMessage]]
    recorded: dict[str, dict[int, np.ndarray]]
    live: dict[int, list[LiveSet]]
    ticks: list[int]


def _read_recording(info: BagInfo, nodes: list[str], ns: str) -> _Recording:
    """The recording of the node set ``nodes`` in the graph of namespace ``ns``; BagError if
    the bag lacks a topic or holds a message without a tick."""
    rel_inputs, rel_outputs = io_of(nodes)
    inputs, outputs = ([m.resolve(t, ns) for t in ts] for ts in (rel_inputs, rel_outputs))
    plan_topic = m.resolve(m.FOOTSTEP_PLAN, ns)
    need = [*inputs, *outputs, plan_topic]
    missing = [t for t in need if t not in info.topics]
    if missing:
        raise BagError(f"{info.folder}: rerun of {nodes} needs topics {missing}, not in the bag")
    check_types(info, need)
    feed: dict[int, list[RawMessage]] = {}
    recorded: dict[str, dict[int, np.ndarray]] = {t: {} for t in outputs}
    plan_raw = None
    revisions: dict[int, list[RawMessage]] = {}  # plan revisions by tick (an input here)
    for raw in iter_raw(info, need):
        if raw.topic == plan_topic:
            revision = getattr(deserialize(raw), "revision", 0)
            if revision == 0:
                plan_raw = plan_raw or raw
            elif "cp_controller" not in nodes:
                # a step adjustment's plan revision, fed with the tick that decided it (the
                # CP commands from the next tick on name it)
                revisions.setdefault(tick_of(raw.topic, deserialize(raw)), []).append(raw)
            continue
        try:
            msg = deserialize(raw)
            k = tick_of(raw.topic, msg)
        except (ValueError, IndexError) as exc:
            raise BagError(f"{info.folder}: {raw.topic}: {exc}") from None
        if raw.topic in outputs:
            recorded[raw.topic].setdefault(k, _values(msg))
        if raw.topic in inputs:
            feed.setdefault(k, []).append(raw)
    assert plan_raw is not None
    ticks = sorted(k for k, msgs in feed.items() if {r.topic for r in msgs} >= set(inputs))
    return _Recording(inputs, outputs, rel_inputs, plan_topic, plan_raw, feed, revisions,
                      recorded, _live_sets_by_tick(info, nodes, ns), ticks)


def _live_sets_by_tick(info: BagInfo, nodes: list[str], ns: str) -> dict[int, list[LiveSet]]:
    """The recorded live sets of the rerun nodes, by the tick they acted from."""
    fqns = {m.resolve(n, ns) for n in nodes}
    live: dict[int, list[LiveSet]] = {}
    for ls in live_sets(info):
        if ls.node in fqns:
            live.setdefault(ls.tick, []).append(ls)
    return live


def _params_file(info: BagInfo, params_file: str | Path | None, tmp: Path) -> str | Path:
    """The rerun nodes' parameters: ``params_file``, else those the bag stores (written to
    ``tmp``), else the default file."""
    if params_file is not None:
        return params_file
    if "params" in info.run_info:
        path = tmp / "params.yaml"
        path.write_text(info.run_info["params"])
        return path
    return DEFAULT_PARAMS_FILE


def _start_nodes(group: ProcessGroup, nodes: list[str], params_file: str | Path,
                 controller: str | None, ns: str) -> None:
    """Fresh instances of ``nodes`` under ``ns`` on sim time, with the recorded CP law."""
    for name in nodes:
        over = {"use_sim_time": "true"}
        if controller and name in ("cp_controller", "zmp_admittance_controller"):
            over["controller"] = controller
        group.start(name, node_command(executable(name), params_file, over,
                                       remaps=namespace_remaps(ns)))


class _Feeder:
    """The rerun's rclpy side: publishes the recorded plan, inputs and plan revisions,
    collects the rerun nodes' outputs by topic and tick (:attr:`got`)."""

    def __init__(self, info: BagInfo, rec: _Recording, nodes: list[str], ns: str,
                 domain_id: int) -> None:
        self.rec = rec
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = LoopNode("cp_walking_rerun", context=self.ctx)
        sensors = {m.resolve(t, ns) for t in NODE_IO["state_estimator"][0]}
        self.pubs = {t: self.node.create_publisher(msg_class(info.topics[t]), t,
                                                   SENSOR_QOS if t in sensors else GRAPH_QOS)
                     for t in rec.inputs}
        # the plan from nodes named as the graph's publishers of it: the rerun nodes' origin
        # checks take revision 0 only from the footstep planner, revisions > 0 only from the CP
        # controller (rerun here when it is not one of the rerun nodes)
        self.planner = LoopNode(PUBLISHER[m.FOOTSTEP_PLAN], context=self.ctx, namespace=ns)
        self.adjuster = LoopNode(PLAN_REVISION_PUBLISHER, context=self.ctx, namespace=ns) \
            if "cp_controller" not in nodes else None
        plan_type = msg_class(info.topics[rec.plan_topic])
        self.plan_pub = self.planner.create_publisher(plan_type, rec.plan_topic, REVISIONS_QOS)
        self.revision_pub = self.adjuster.create_publisher(
            plan_type, rec.plan_topic, REVISIONS_QOS) if self.adjuster is not None else None
        self.got: dict[str, dict[int, np.ndarray]] = {t: {} for t in rec.outputs}
        sub_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
        self.subs = {t: self.node.create_subscription(msg_class(info.topics[t]), t,
                                                      self._receiver(t), sub_qos)
                     for t in rec.outputs}
        self.lean = LeanLoop(self.node, timeout_sec=0.05)
        self.consumers = {m.resolve(t, ns): sum(t in NODE_IO[n][0] for n in nodes)
                          for t in rec.rel_inputs}

    def _receiver(self, topic: str) -> Callable[[object], None]:
        """The callback keeping the first output of each tick on ``topic``."""
        def cb(msg: object) -> None:
            self.got[topic].setdefault(tick_of(topic, msg), _values(msg))
        return cb

    def connect(self, group: ProcessGroup, timeout: float) -> None:
        """Publish the plan, then wait until every input has its consumers and every output
        a publisher (RuntimeError after ``timeout`` s or if a node died)."""
        self.plan_pub.publish(self.rec.plan_raw.data)
        end = time.monotonic() + timeout
        while not (all(p.get_subscription_count() >= self.consumers[t]
                       for t, p in self.pubs.items())
                   and all(s.get_publisher_count() >= 1 for s in self.subs.values())):
            _check(group, end, "the rerun nodes did not connect")
            time.sleep(0.02)

    def feed(self, k: int, group: ProcessGroup, tick_timeout: float) -> None:
        """Tick ``k``: the live sets recorded from it (or a tick not fed) on, its inputs and
        plan revisions; then wait for every output of the tick."""
        rec = self.rec
        for at in sorted(at for at in rec.live if at <= k):
            for ls in rec.live.pop(at):
                set_live(self.ctx, ls.node, ls.values, tick_timeout)
        for raw in rec.feed[k]:
            self.pubs[raw.topic].publish(raw.data)
        for raw in rec.revisions.get(k, ()):
            assert self.revision_pub is not None  # revisions are fed without cp_controller
            self.revision_pub.publish(raw.data)
        deadline = time.monotonic() + tick_timeout
        while not all(k in self.got[t] for t in rec.outputs):
            self.lean.spin_once()
            _check(group, deadline, f"no output for tick {k} within {tick_timeout} s "
                   f"(have {[t for t in rec.outputs if k in self.got[t]]})")

    def close(self) -> None:
        """Destroy the nodes and shut the context down."""
        for n in (self.node, self.planner, self.adjuster):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def _deviations(rec: _Recording, got: dict[str, dict[int, np.ndarray]]
                ) -> dict[str, TopicDeviation]:
    """Per output topic: the rerun's outputs against the recorded ones."""
    fed = set(rec.ticks)
    out = {}
    for t in rec.outputs:
        dev = TopicDeviation(t)
        for k, a in got[t].items():
            ref = rec.recorded[t].get(k)
            if ref is None:
                dev.extra += 1
                continue
            d = float(np.max(np.abs(a - ref))) if a.shape == ref.shape else float("inf")
            dev.compared += 1
            if d > dev.max_dev or dev.worst_tick is None:
                dev.max_dev, dev.worst_tick = d, k
        dev.missing = sum(1 for k in rec.recorded[t] if k not in got[t] and k in fed)
        out[t] = dev
    return out


def set_live(ctx: object, node: str, values: dict[str, object], timeout: float) -> None:
    """Set the live parameters ``values`` on the running node ``node`` (SetParameters, as
    ``ros2 param set``) and wait for the answer: it then waits in the node's live_pending for
    the next tick fed. RuntimeError if the node refuses or does not answer."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    setter = Node("cp_walking_rerun_params", context=ctx)  # type: ignore[arg-type]
    ex = SingleThreadedExecutor(context=ctx)  # type: ignore[arg-type]
    ex.add_node(setter)
    try:
        client = AsyncParameterClient(setter, node)
        if not client.wait_for_services(timeout_sec=timeout):
            raise RuntimeError(f"node '{node}': no parameter service for the recorded live "
                               f"set {values}")
        future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        ex.spin_until_future_complete(future, timeout_sec=timeout)
        res = future.result()
        if res is None:
            raise RuntimeError(f"node '{node}': no answer to the recorded live set {values}")
        refused = [r.reason for r in res.results if not r.successful]
        if refused:
            raise RuntimeError(f"node '{node}' refused the recorded live set {values}: "
                               f"{refused[0]}")
    finally:
        ex.shutdown()
        setter.destroy_node()


def _check(group: object, deadline: float, what: str) -> None:
    dead = group.poll()  # type: ignore[attr-defined]
    if dead:
        raise RuntimeError(f"node '{dead[0].name}' died with exit code {dead[0].returncode}")
    if group.stop_requested:  # type: ignore[attr-defined]
        raise KeyboardInterrupt
    if time.monotonic() > deadline:
        raise RuntimeError(what)


def print_result(res: RerunResult, file: object = None) -> None:
    """Table: topic, ticks compared, max |deviation|, worst tick, missing, extra."""
    file = file or sys.stdout
    print(f"rerun {','.join(res.nodes)}: {res.ticks} ticks fed", file=file)  # type: ignore[arg-type]
    w = max(len(t) for t in res.topics)
    print(f"{'topic'.ljust(w)}  compared  max|dev|      worst tick  missing  extra", file=file)  # type: ignore[arg-type]
    for d in res.topics.values():
        print(f"{d.topic.ljust(w)}  {d.compared:8d}  {d.max_dev:.6e}  {str(d.worst_tick):>10}  "
              f"{d.missing:7d}  {d.extra:5d}", file=file)  # type: ignore[arg-type]


def cmd_rerun(info: BagInfo, args: argparse.Namespace) -> int:
    """``--rerun`` part of ``cp-walking replay`` (exit codes: ``replay.cmd_replay``)."""
    try:
        nodes = resolve_nodes(args.rerun)
        res = rerun(info, nodes, args.params)
    except RuntimeError as exc:
        print(f"cp-walking replay --rerun: {exc}", file=sys.stderr)
        return 3
    print_result(res)
    tol = args.tolerance
    if getattr(args, "json", None):
        Path(args.json).write_text(json.dumps({t: vars(d) for t, d in res.topics.items()}))
    if tol is not None and any(d.max_dev > tol or d.missing for d in res.topics.values()):
        return 1
    return 0
