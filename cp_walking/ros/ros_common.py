"""Shared rclpy plumbing of the cp_walking nodes: QoS, parameters, main(), lean loop, stamps.

Design (measured with ``test/perf/bench_lockstep.py``, see the module's report): in lockstep the
nodes block on their input subscriptions with one reused rcl wait set (:class:`LeanLoop`)
instead of the default executor, which rebuilds its wait set, entity lists and coroutines on
every ``spin_once`` and cost about 2x the loop rate here. Sim time is carried in message stamps
as exact integer nanoseconds (tick ``k`` at 1 ms is ``k * 1_000_000`` ns).
"""

from __future__ import annotations

import faulthandler
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar, cast

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from numpy.typing import NDArray
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.duration import Duration
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from cp_walking.core.errors import ParameterError
from cp_walking.core.params import ParamSpec, check_bounds, check_value
from cp_walking.core.sensors import NS_PER_S, TICK_NS
from cp_walking.ros.cdr import LabelledArrayEncoder, decode_f64_array
from cp_walking.ros.errors import CdrError, LabelError, MessageError
from cp_walking.ros.hop_trace import trace_for
from cp_walking.ros.origin import RESOLVE_PERIOD_NS, Origin, OriginGuard, OriginPolicy
from cp_walking.ros.rcl_take import raw_taker
from cp_walking.ros.rclpy_private import RCL_ERRORS, wait_set

# --------------------------------------------------------------------------------------------
# QoS. Everything in the loop is RELIABLE: a reliable publisher also matches best-effort
# subscribers (rclpy's /clock TimeSource, rviz), and in lockstep a dropped message costs a
# timeout. Depth 10 absorbs a late reader for 10 ticks without loss.

SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: The sensor subscriptions of a real-time estimator (``sensor_reliability: best_effort``): the
#: newest messages, no waiting for the repair of older ones after a stall
SENSOR_BEST_EFFORT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                    reliability=ReliabilityPolicy.BEST_EFFORT,
                                    durability=DurabilityPolicy.VOLATILE)
#: The graph's own topics (plan excepted): reliable, transient local, depth 1000 (1 s of ticks:
#: an observer such as the launcher may lag the lockstep chain by that much without losing a
#: sample). A node that joins late (startup) still gets the tick it missed, so lockstep never
#: loses tick 0; a reliable volatile subscriber (ros2_control, rviz) matches these writers too.
GRAPH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Publisher side of the sensor topics and /clock: the same deep transient-local history, so
#: that a reader starved of CPU for a while, or matched a little late (the MCAP recorder, under
#: load), still gets every sample. Depth and a transient-local writer are compatible with the
#: volatile SENSOR_QOS readers and with rclpy's best-effort /clock reader.
SENSOR_PUB_QOS = GRAPH_QOS
#: Subscription of the joint commands: reliable and VOLATILE, like ros2_control's forward
#: command controller, so that both volatile publishers (``ros2 topic pub``, ros2_control
#: clients) and our transient-local one match (a transient-local subscription never matches a
#: volatile publisher, and nothing but a QoS event says so).
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Publisher side of the latched plan: the last 10 re-publications stay in the writer's
#: history, so a recorder matched late (endpoint discovery under load can take more than the
#: 1 s re-publication period) still records every one; a depth-1 LATCHED_QOS reader (a node)
#: gets only the newest, as before.
LATCHED_PUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The plan topic as the graph's nodes read it, and the cp_controller's plan revisions as it
#: writes them: every revision must reach every node (a CP command may name any of them), so
#: both sides keep 100 (a strong push makes a few tens); transient local like the planner's.
REVISIONS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)

# --------------------------------------------------------------------------------------------
# Parameters


#: rclpy parameter type and the wording of a type error, per ParamSpec kind
_TYPES: dict[str, tuple[Parameter.Type, str]] = {
    "float": (Parameter.Type.DOUBLE, "a double (e.g. 1000.0, not 1000)"),
    "int": (Parameter.Type.INTEGER, "an integer"),
    "bool": (Parameter.Type.BOOL, "a bool"),
    "str": (Parameter.Type.STRING, "a string"),
    "float_list": (Parameter.Type.DOUBLE_ARRAY, "a list of doubles (e.g. [1.0, 2.0])"),
    "str_list": (Parameter.Type.STRING_ARRAY, "a list of strings"),
}


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    # read-only unless live: a set on the running node is refused with rclpy's reason
    d = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind][0].value,
                            description=spec.description, read_only=not spec.live)
    lo, hi = spec.minimum, spec.maximum
    if spec.kind == "float" and (lo is not None or hi is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if lo is None else float(lo),
            to_value=math.inf if hi is None else float(hi), step=0.0)]
    if spec.kind == "int" and (lo is not None or hi is not None):
        d.integer_range = [IntegerRange(from_value=-(2**63) if lo is None else int(lo),
                                        to_value=2**63 - 1 if hi is None else int(hi), step=0)]
    return d


def declare_parameters(node: Node, specs: Sequence[Any]) -> dict[str, Any]:
    """Declare ``specs`` (:class:`cp_walking.core.params.ParamSpec`, the single spec type of the
    core tables and the nodes) on ``node``; return ``{name: value}`` (lists as Python lists).

    Raises :class:`ParameterError` naming the node and parameter on a missing value, a wrong
    type (a YAML ``1000`` for a double included), an out-of-range value or a value not among
    the spec's choices.
    """
    name = node.get_name()
    out: dict[str, Any] = {}
    for spec in specs:
        ptype, what = _TYPES[spec.kind]
        default = ptype if spec.default is None else spec.default
        try:
            param = node.declare_parameter(spec.name, default, _descriptor(spec))
        except InvalidParameterTypeException as exc:
            raise ParameterError(f"node '{name}': parameter '{spec.name}' must be {what}: "
                                 f"{exc}") from None
        except InvalidParameterValueException as exc:
            raise ParameterError(f"node '{name}': parameter '{spec.name}' is out of range "
                                 f"[{spec.minimum}, {spec.maximum}]: {exc}") from None
        except ParameterException as exc:
            raise ParameterError(f"node '{name}': parameter '{spec.name}': {exc}") from None
        value = param.value
        if param.type_ == Parameter.Type.NOT_SET or value is None:
            raise ParameterError(f"node '{name}': required parameter '{spec.name}' is not set "
                                 f"({spec.description})")
        if param.type_ != ptype:
            raise ParameterError(f"node '{name}': parameter '{spec.name}' must be {what}, got "
                                 f"{value!r}")
        if spec.kind in ("float_list", "str_list"):
            value = list(value)
        check_bounds(f"node '{name}': parameter '{spec.name}'", spec, value)
        out[spec.name] = value
        if spec.live and isinstance(node, LoopNode):
            node.live_specs[spec.name] = spec
    return out


# --------------------------------------------------------------------------------------------
# Node base with a stop flag, the lean loop and the main() runner


class LoopNode(Node):
    """A Node with a thread/signal-safe stop request that its loop polls (and is woken by).

    Override :meth:`run` to use a custom loop, e.g. ``LeanLoop(self).run()``; the default runs
    a SingleThreadedExecutor with a bounded ``spin_once`` timeout until a stop is requested.
    """

    #: :class:`LeanLoop` dispatches only the newest queued message of each subscription
    #: when it conflates (real time); False: every queued message, in order (the recorder,
    #: the estimator, the sim bridge)
    conflatable: bool = True
    #: subscriptions never conflated, also in a conflating loop (the plan revisions)
    every_message: Collection[Subscription] = ()
    #: subscriptions the node takes itself, kept out of the loop's wait set (the bridge's
    #: ChainWatch)
    polled_subscriptions: Collection[Subscription] = ()

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._stop = threading.Event()
        self.stop_guard = self.create_guard_condition(lambda: None)
        #: the origin check of each guarded subscription (:meth:`guarded_subscription`);
        #: LeanLoop takes their messages with the publisher GID
        self.origin_guards: dict[Any, OriginGuard] = {}
        #: the live parameters (:attr:`ParamSpec.live`, registered by declare_parameters):
        #: the only ones a set on the running node may change
        self.live_specs: dict[str, ParamSpec] = {}
        #: live parameters set and checked, waiting for the node's next tick boundary
        self.live_pending: dict[str, Any] = {}
        # first of the on-set callbacks (rclpy inserts at the front): it refuses use_sim_time
        # before rclpy's TimeSource would swap the clock and its /clock subscription
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Refuse every run-time set but of a live parameter with a valid value (checked by
        :func:`~cp_walking.core.params.check_value` and :meth:`check_live`), which then waits
        in :attr:`live_pending` for the node's next tick. A declaration passes. Never raises:
        no parameter set kills a node."""
        name = self.get_name()
        try:
            changes: dict[str, Any] = {}
            for p in params:
                if not self.has_parameter(p.name):
                    continue  # a declaration (with the start-up overrides): declare_parameters
                if p.name == "use_sim_time":
                    return SetParametersResult(successful=False, reason=(
                        f"node '{name}': use_sim_time cannot change on a running node (its "
                        "clock and /clock subscription are fixed at start-up)"))
                spec = self.live_specs.get(p.name)
                if spec is None:
                    return SetParametersResult(successful=False, reason=(
                        f"node '{name}': parameter '{p.name}' is read-only at run time "
                        "(restart the node to change it)"))
                changes[p.name] = check_value(name, spec, p.value)
            if changes:
                self.check_live({**self.live_pending, **changes})
                self.live_pending.update(changes)
                self.get_logger().info(
                    "live parameter(s) set: " + ", ".join(f"{k} = {v!r}" for k, v in
                                                          changes.items())
                    + "; applied at the next tick")
            return SetParametersResult(successful=True)
        except Exception as exc:  # noqa: BLE001  (a set must never kill the node)
            return SetParametersResult(successful=False, reason=str(exc))

    def after_dispatch(self) -> None:
        """Called by :class:`LeanLoop` once per wake-up after the node's messages were
        dispatched (override: the estimator runs the newest complete tick there); the loop
        calls only overrides."""

    def check_live(self, changes: dict[str, Any]) -> None:
        """Raise :class:`ParameterError` if ``changes`` (live parameters, each valid alone)
        cannot be applied together (override: e.g. a dry run on the stage)."""

    def guarded_subscription(self, msg_type: Any, topic: str,
                             callback: Callable[[bytes, Origin], None], qos: QoSProfile,
                             allowed: Sequence[str], what: str) -> Any:
        """A serialized subscription whose messages reach ``callback(raw, origin)`` only from
        the nodes ``allowed`` (names relative to this node's namespace, absolute ones, or
        ``fnmatch`` patterns; :mod:`cp_walking.ros.origin`): the others are dropped unparsed,
        counted and logged once per publisher. Served by :class:`LeanLoop` only."""
        # rclpy would pass a message info as the second argument; LeanLoop passes the origin
        sub = self.create_subscription(msg_type, topic, cast(Any, callback), qos, raw=True)
        self.origin_guards[sub] = OriginGuard(
            sub.topic_name, OriginPolicy.of(self.get_namespace(), allowed),
            self.get_publishers_info_by_topic, self.get_logger().error, what)
        return sub

    @property
    def stop_requested(self) -> bool:
        """True once :meth:`request_stop` was called (SIGINT/SIGTERM via :func:`run_node`)."""
        return self._stop.is_set()

    def request_stop(self) -> None:
        """Ask the loop to return; wakes a blocked wait."""
        self._stop.set()
        self.stop_guard.trigger()

    def run(self) -> None:
        """Default loop: executor ``spin_once`` (timeout 0.1 s) until a stop is requested."""
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        qos, next_check = QosWatch(self), 0.0
        try:
            while not self.stop_requested and self.context.ok():
                executor.spin_once(timeout_sec=0.1)
                if (now := time.monotonic()) >= next_check:
                    next_check = now + QOS_CHECK_NS * 1e-9
                    qos.check()
        finally:
            executor.remove_node(self)
            executor.shutdown(timeout_sec=0.0)


SERVICE_POLL_NS = 20_000_000  # [ns] LeanLoop's service poll period
_NEWEST, _ALL, _ONE = "newest", "all", "one"  # LeanLoop's take modes
QOS_CHECK_NS = 1_000_000_000  # [ns] period of the QoS compatibility check of every endpoint


class KeyedThrottle:
    """Error logs throttled per key (rclpy's throttle is per call site, so one fault's lines
    would hide another's): at most one line per key every ``period`` s, with the count of the
    lines suppressed since."""

    def __init__(self, node: Node, period: float = 1.0) -> None:
        self.node, self.period_ns = node, int(period * 1e9)
        self._next: dict[str, int] = {}
        self._dropped: dict[str, int] = {}

    def error(self, key: str, msg: str) -> None:
        now = time.monotonic_ns()
        if now < self._next.get(key, 0):
            self._dropped[key] = self._dropped.get(key, 0) + 1
            return
        self._next[key] = now + self.period_ns
        more = self._dropped.pop(key, 0)
        self.node.get_logger().error(msg + (f" ({more} more since the last line)" if more
                                            else ""))


def _used_policies(qos: QoSProfile) -> QoSProfile:
    """The policies this package sets (reliability, durability), with the others at their
    defaults: the graph API reports an unset deadline or lifespan of a remote endpoint as a
    huge finite duration, which ``qos_check_compatible`` takes for a set one."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=qos.reliability,
                      durability=qos.durability)


#: what a graph query raises once the context is shutting down
_GRAPH_QUERY_ERRORS: tuple[type[Exception], ...] = (*RCL_ERRORS, RuntimeError)


class QosWatch:
    """Logs, once per peer, every endpoint whose QoS is incompatible with one of a node's
    subscriptions or publishers (an incompatible pair never connects and nothing else says
    so). Uses the graph API (``get_*_info_by_topic`` + ``qos_check_compatible``): called from
    the node's loop every :data:`QOS_CHECK_NS`, off the hot path."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self._reported: set[tuple[str, bytes]] = set()

    def check(self) -> list[str]:
        """Check now; returns the new messages (also logged as errors)."""
        from rclpy.qos import QoSCompatibility, qos_check_compatible

        node = self.node
        new: list[str] = []
        pairs = [(sub.topic_name, node.get_publishers_info_by_topic, sub.qos_profile, "sub")
                 for sub in node.subscriptions]
        pairs += [(pub.topic_name, node.get_subscriptions_info_by_topic, pub.qos_profile,
                   "pub") for pub in node.publishers]
        for topic, peers, ours, side in pairs:
            try:
                infos = peers(topic)
            except _GRAPH_QUERY_ERRORS:
                return new  # the context is shutting down
            for info in infos:
                key = (topic, bytes(info.endpoint_gid))
                if key in self._reported or info.node_name == "_NODE_NAME_UNKNOWN_":
                    continue  # reported, or its node's name not discovered yet: next time
                theirs = _used_policies(info.qos_profile)
                pub_qos, sub_qos = (theirs, _used_policies(ours)) if side == "sub" else \
                    (_used_policies(ours), theirs)
                compat, reason = qos_check_compatible(pub_qos, sub_qos)
                if compat == QoSCompatibility.ERROR:
                    self._reported.add(key)
                    peer = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                    role = "publisher" if side == "sub" else "subscription"
                    msg = (f"QoS incompatible on {topic}: the {role} of node '{peer}' never "
                           f"connects to ours: {reason.strip()}")
                    node.get_logger().error(msg)
                    new.append(msg)
        return new


class LeanLoop:
    """Block on the subscriptions of one or several nodes with one reused rcl wait set; take
    and dispatch.

    Faster than the default executor (no per-wake rebuild of the wait set, no coroutines).
    Serves the nodes' subscriptions (including rclpy's /clock TimeSource when use_sim_time is
    set) and services (parameter services) present at the first wait (see :meth:`rebuild`);
    timers are NOT served. Services stay out of the wait set (a node has six parameter
    services: adding them every tick cost more than the tick's own messages); they are polled
    after a wait, at most every ``SERVICE_POLL_NS``, so a request waits at most one
    ``timeout_sec``. ``on_timeout()`` is called after ``timeout_sec`` without any message
    (the timeout also bounds the reaction time to SIGINT/SIGTERM handlers). Several nodes of
    one process (:mod:`cp_walking.ros.nodes.container`) share one loop, so a message published by
    one is taken by the next in the same thread (Fast DDS intra-process delivery). Uses rclpy's
    implementation WaitSet, as ``rclpy.wait_for_message`` does (rclpy 7 has no public one).
    """

    def __init__(self, node: LoopNode | Sequence[LoopNode], *, timeout_sec: float = 0.1,
                 on_timeout: Callable[[], None] | None = None, conflate: bool = False) -> None:
        self.nodes: tuple[LoopNode, ...] = tuple(node) if isinstance(node, Sequence) \
            else (node,)
        #: dispatch only the newest queued message of each subscription (a node that fell
        #: behind in real-time mode skips to the latest tick; lockstep queues hold one),
        #: except for a node whose ``conflatable`` is False (the recorder, the estimator, the
        #: sim bridge), which gets every queued message, in order
        self.conflate = conflate
        self.timeout_ns = int(round(timeout_sec * 1e9))
        self.on_timeout = on_timeout
        self._built = False
        #: the message timestamps of the waterfall (None: not traced, the default)
        self._trace = trace_for("+".join(n.get_name() for n in self.nodes))
        self._trace_index: dict[int, int] = {}
        self._qos = [QosWatch(n) for n in self.nodes]
        self._next_qos_check = 0
        self._qos_turn = 0

    @property
    def stop_requested(self) -> bool:
        """A stop was requested on any of the nodes."""
        return any(n.stop_requested for n in self.nodes)

    def rebuild(self) -> None:
        """Re-read the nodes' subscriptions/services (call after creating new ones)."""
        # per subscription: NEWEST (conflate), ALL (a node that must see every message:
        # every queued one is dispatched, in order) or ONE (a plain loop: one per wake-up)
        # (a node's ``every_message`` subscriptions are never conflated: the plan revisions)
        # a guarded subscription (an origin check) is taken with the publisher GID; a node's
        # ``polled_subscriptions`` stay out (it takes them itself: the bridge's ChainWatch)
        self._subs = [(s.handle, s.handle.pointer, s.msg_type, s.raw, s.callback,
                       (_NEWEST if n.conflatable and s not in n.every_message else _ALL)
                       if self.conflate else _ONE, n.origin_guards.get(s))
                      for n in self.nodes for s in n.subscriptions
                      if s not in n.polled_subscriptions]
        self._guards = [g for *_, g in self._subs if g is not None]
        if self._guards:
            self._take_gid = raw_taker().take
            self._take_stamps = raw_taker().stamps
        self._srvs = [s for n in self.nodes for s in n.services]
        self._next_service_poll = 0
        self._gcs = [n.stop_guard.handle for n in self.nodes]
        #: ``after_dispatch()`` of the nodes that have one, called once per wake-up after its
        #: messages were dispatched (the estimator runs the newest complete tick there)
        self._after = [n.after_dispatch for n in self.nodes
                       if type(n).after_dispatch is not LoopNode.after_dispatch]
        self._ws = wait_set(len(self._subs), len(self._gcs), self.nodes[0].context)
        if self._trace is not None:  # one trace per loop, its topics kept across rebuilds
            self._trace_index = {s[1]: self._trace.topic_index(s[0].get_topic_name())
                                 for s in self._subs}
        self._built = True

    def spin_once(self, timeout_ns: int | None = None) -> int:
        """Wait once (default timeout), dispatch every ready message; return how many."""
        if not self._built:
            self.rebuild()
        ws = self._ws
        ws.clear_entities()
        for handle, *_ in self._subs:
            ws.add_subscription(handle)
        for gc in self._gcs:
            ws.add_guard_condition(gc)
        timeout = self.timeout_ns if timeout_ns is None else timeout_ns
        waiting = [g for g in self._guards if g.pending]
        if waiting:  # messages wait for their publisher's name: look again soon
            timeout = min(timeout, RESOLVE_PERIOD_NS)
        ws.wait(timeout)
        trace = self._trace
        wake = time.time_ns() if trace is not None else 0
        ready = ws.get_ready_entities("subscription")
        n = 0
        if waiting:
            n += self._release(waiting)
        for handle, pointer, msg_type, raw, callback, mode, guard in self._subs:
            if pointer in ready:
                if guard is not None:
                    n += self._take_guarded(pointer, callback, mode, guard, wake)
                    continue
                info = handle.take_message(msg_type, raw)
                if mode is _NEWEST:
                    while info is not None and (newer := handle.take_message(msg_type, raw)):
                        info = newer
                while info is not None:
                    taken = time.time_ns() if trace is not None else 0
                    callback(info[0])
                    if trace is not None:
                        meta = info[1]
                        trace.record(self._trace_index[pointer], meta["source_timestamp"],
                                     meta["received_timestamp"], wake, taken)
                    n += 1
                    info = handle.take_message(msg_type, raw) if mode is _ALL else None
        for hook in self._after:
            hook()
        now = time.monotonic_ns()
        if self._srvs and now >= self._next_service_poll:
            self._next_service_poll = now + SERVICE_POLL_NS
            for srv in self._srvs:
                srv_type: Any = srv.srv_type  # rclpy types it as an unbound TypeVar
                request, header = srv.handle.service_take_request(srv_type.Request)
                if header is not None:
                    srv.send_response(srv.callback(request, srv_type.Response()), header)
        if now >= self._next_qos_check:  # one node per slot: no stall of the loop
            self._next_qos_check = now + QOS_CHECK_NS // max(len(self._qos), 1)
            self._qos[self._qos_turn % len(self._qos)].check()
            self._qos_turn += 1
        return n

    def _take_guarded(self, pointer: int, callback: Callable[[bytes, Origin], None],
                      mode: str, guard: OriginGuard, wake: int) -> int:
        """Take a guarded subscription's messages with their publisher GID; dispatch those
        of allowed publishers (``mode`` as for the others, conflating among the allowed
        ones only); count and drop the others unparsed; keep those of unknown publishers.
        ``wake``: the wake-up's time for the trace (:mod:`~cp_walking.ros.hop_trace`)."""
        take, verdicts, trace = self._take_gid, guard.verdicts, self._trace
        # the newest allowed message with the trace's (source, received, taken) stamps
        newest: tuple[bytes, Origin, tuple[int, int, int]] | None = None
        stamps = (0, 0, 0)
        n = 0
        while (got := take(pointer)) is not None:
            data, gid = got
            if trace is not None:
                stamps = (*self._take_stamps(), time.time_ns())
            # (while messages wait, judge: a publisher's newer message must not pass them)
            origin = guard.judge(gid) if guard.pending else verdicts.get(gid) or guard.judge(gid)
            if origin is None:
                guard.defer(gid, data)
            elif not origin.allowed:
                guard.refuse(origin)
            elif mode is _NEWEST:
                newest = (data, origin, stamps)
            else:
                callback(data, origin)
                if trace is not None:
                    trace.record(self._trace_index[pointer], *stamps[:2], wake, stamps[2])
                n += 1
                if mode is _ONE:
                    break
        if newest is not None:
            data, origin, (source, received, taken) = newest
            callback(data, origin)
            if trace is not None:
                trace.record(self._trace_index[pointer], source, received, wake, taken)
            n += 1
        return n

    def _release(self, guards: list[OriginGuard]) -> int:
        """Dispatch the waiting messages whose publisher became known (in order)."""
        now, n = time.monotonic_ns(), 0
        callbacks = {g: cb for *_, cb, _mode, g in self._subs if g is not None}
        for guard in guards:
            for data, origin in guard.release(now):
                callbacks[guard](data, origin)
                n += 1
        return n

    def wait(self, timeout_ns: int) -> int:
        """:meth:`spin_once` for up to ``timeout_ns``, in slices of the loop's timeout, with
        ``on_timeout()`` after each slice that dispatched nothing (a node that drives the
        loop, the sim bridge, still gives the others their idle calls); returns the number
        of messages dispatched (it returns after the first slice that dispatched any)."""
        end = time.monotonic_ns() + timeout_ns
        while (left := end - time.monotonic_ns()) > 0:
            n = self.spin_once(min(left, self.timeout_ns))
            if n:
                return n
            if self.on_timeout is not None and not self.stop_requested:
                self.on_timeout()
            if self.stop_requested:
                break
        return 0

    def run(self) -> None:
        """Loop until a stop is requested on a node or the context shuts down."""
        ctx = self.nodes[0].context
        try:
            while not self.stop_requested and ctx.ok():
                if self.spin_once() == 0 and self.on_timeout is not None \
                        and not self.stop_requested:
                    self.on_timeout()
        finally:
            if self._trace is not None:
                self._trace.dump()


def flush_publishers(node: Node, budget_s: float = 0.5) -> bool:
    """Before a node is destroyed: wait (at most ``budget_s``) until every reliable reader
    acknowledged every sample of every publisher, so a recorder still gets the retransmissions
    of what it missed (a destroyed writer takes its history along). All publishers are polled
    together: a dead reader that never acks one of them does not starve the others' repairs.
    True if all were acknowledged."""
    end = time.monotonic() + budget_s
    now = Duration(nanoseconds=0)
    pending = list(node.publishers)
    try:
        while pending:
            pending = [p for p in pending if not p.wait_for_all_acked(now)]
            if not pending or time.monotonic() >= end:
                break
            time.sleep(0.01)
    except RCL_ERRORS:  # context already shut down
        return False
    return not pending


#: seconds a node's shutdown may take once a stop was requested (the launcher escalates to
#: SIGKILL after 10 s, but a node whose launcher died by SIGKILL has no one to escalate)
EXIT_DEADLINE_S = 10.0
_deadline_armed: list[float] = []


def run_node(node_factory: Callable[[], Node], args: list[str] | None = None,
             exit_deadline_s: float = EXIT_DEADLINE_S) -> None:
    """Jazzy main(): init, build the node, run its loop, shut down cleanly on SIGINT/SIGTERM.

    A :class:`ParameterError` is printed to stderr and exits with code 2. The node is always
    destroyed and rclpy shut down. The node's loop is ``node.run()`` if it has one, else a
    SingleThreadedExecutor spin until a stop is requested. A shutdown that hangs longer than
    ``exit_deadline_s`` dumps every thread's stack to stderr and exits with code 1
    (:func:`arm_exit_deadline`).
    """
    run_nodes([node_factory], args, exit_deadline_s=exit_deadline_s)


#: the node type of :func:`run_nodes` (its factories make them, its ``loop`` gets them)
NodeT = TypeVar("NodeT", bound=Node)


def run_nodes(factories: Sequence[Callable[[], NodeT]], args: list[str] | None = None,
              loop: Callable[[list[NodeT]], None] | None = None,
              exit_deadline_s: float = EXIT_DEADLINE_S) -> None:
    """:func:`run_node` for several nodes in one process: ``loop(nodes)`` runs them (default:
    the single node's loop). SIGINT/SIGTERM request a stop on every node."""
    stop = threading.Event()
    holder: list[NodeT] = []
    handling: list[bool] = []

    def on_signal(signum: int, _frame: object) -> None:
        # once only: a second signal arriving inside Event.set (several came at once when the
        # launcher died) would wait forever on the lock the first one holds
        if handling:
            return
        handling.append(True)
        arm_exit_deadline(exit_deadline_s)
        stop.set()
        for n in holder:
            if hasattr(n, "request_stop"):
                n.request_stop()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    code = 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        for factory in factories:
            holder.append(factory())
            if stop.is_set() and hasattr(holder[-1], "request_stop"):
                holder[-1].request_stop()
        if loop is not None:
            loop(holder)
        elif hasattr(holder[0], "run"):
            holder[0].run()
        else:
            executor = SingleThreadedExecutor()
            executor.add_node(holder[0])
            while not stop.is_set() and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
            executor.shutdown(timeout_sec=0.0)
    except ParameterError as exc:
        print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
        code = 2
    except KeyboardInterrupt:
        pass
    finally:
        arm_exit_deadline(exit_deadline_s)  # no-op if a signal armed it already
        for node in holder:
            flush_publishers(node)
            node.destroy_node()
        rclpy.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
    disarm_exit_deadline()  # the process may go on (a caller in-process, a test)
    if code:
        raise SystemExit(code)


def arm_exit_deadline(seconds: float) -> None:
    """From now on the process has ``seconds`` to exit; past that a C watchdog thread (the
    stdlib's :func:`faulthandler.dump_traceback_later`, which needs neither the GIL nor a
    responsive main thread) prints every thread's stack to stderr and ends the process with
    exit code 1. Once per process: later calls keep the first deadline."""
    if _deadline_armed:
        return
    _deadline_armed.append(time.monotonic() + seconds)
    faulthandler.dump_traceback_later(seconds, exit=True, file=sys.stderr)


def disarm_exit_deadline() -> None:
    """Cancel :func:`arm_exit_deadline` (the shutdown finished in time)."""
    faulthandler.cancel_dump_traceback_later()
    _deadline_armed.clear()


# --------------------------------------------------------------------------------------------
# Sim time stamps: exact integer nanoseconds


def ns_to_time(ns: int) -> Time:
    """builtin_interfaces/Time of ``ns`` (int nanoseconds >= 0), exact."""
    ns = int(ns)
    if ns < 0:
        raise MessageError(f"stamp must be >= 0 ns, got {ns}")
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def time_to_ns(stamp: Time) -> int:
    """Int nanoseconds of a builtin_interfaces/Time, exact."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def tick_to_time(k: int, tick_ns: int = TICK_NS) -> Time:
    """Stamp of tick ``k`` (sim time ``k * tick_ns`` ns)."""
    return ns_to_time(int(k) * tick_ns)


def time_to_tick(stamp: Time, tick_ns: int = TICK_NS) -> int:
    """Tick index of ``stamp``; raises MessageError if it is not a whole number of ticks."""
    k, rem = divmod(time_to_ns(stamp), tick_ns)
    if rem:
        raise MessageError(f"stamp {stamp.sec}s {stamp.nanosec}ns is not a multiple of "
                         f"{tick_ns} ns")
    return k


def seconds_to_ns(t: float) -> int:
    """Nearest int nanoseconds of ``t`` s (exact for whole ms below ~100 days)."""
    return int(round(float(t) * 1e9))


# --------------------------------------------------------------------------------------------
# Labelled Float64MultiArray: layout.dim[0].label = comma-separated field names



@dataclass(frozen=True)
class LabelledLayout:
    """Field names of a labelled ``std_msgs/Float64MultiArray`` (fixed order)."""

    names: tuple[str, ...]

    def __post_init__(self) -> None:
        bad = [n for n in self.names if not n or "," in n or n != n.strip()]
        if bad or len(set(self.names)) != len(self.names):
            raise ValueError(f"invalid or duplicate field names: {self.names!r}")

    @property
    def label(self) -> str:
        """The comma-separated label carried in ``layout.dim[0].label``."""
        return ",".join(self.names)

    def pack(self, values: Sequence[float] | NDArray[np.float64],
             msg: Float64MultiArray | None = None) -> Float64MultiArray:
        """Fill (or create) a message with ``values`` in field order; all must be finite."""
        arr = np.asarray(values, dtype=float)
        if arr.shape != (len(self.names),):
            raise LabelError(f"expected {len(self.names)} values, got shape {arr.shape}")
        self._check_finite(arr, "pack")
        if msg is None:
            msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=self.label, size=len(self.names),
                                              stride=len(self.names))]
        msg.data = arr
        return msg

    def encoder(self) -> LabelledArrayEncoder:
        """Serializer of this layout for ``publish(bytes)`` (see :meth:`pack_raw`)."""
        return LabelledArrayEncoder(self.label, len(self.names))

    def pack_raw(self, values: NDArray[np.float64], encoder: LabelledArrayEncoder) -> bytes:
        """:meth:`pack` as serialized bytes (``encoder`` from :meth:`encoder`); all finite."""
        arr = np.asarray(values, dtype=float)
        if arr.shape != (len(self.names),):
            raise LabelError(f"expected {len(self.names)} values, got shape {arr.shape}")
        self._check_finite(arr, "pack")
        return encoder.encode(arr)

    def pack_dict(self, values: dict[str, float]) -> Float64MultiArray:
        """Pack ``{field: value}`` (exactly the layout's fields)."""
        if set(values) != set(self.names):
            raise LabelError(f"fields {sorted(set(values) ^ set(self.names))} do not match")
        return self.pack([values[n] for n in self.names])

    def unpack(self, msg: Float64MultiArray, source: str = "message") -> NDArray[np.float64]:
        """Values of ``msg`` in field order; raises LabelError on label mismatch or NaN/inf."""
        dims = msg.layout.dim
        return self.check_values(dims[0].label if dims else "", msg.data, source)

    def unpack_raw(self, raw: bytes, source: str = "message") -> NDArray[np.float64]:
        """:meth:`unpack` of a serialized message (``raw=True`` subscription), no rclpy objects.

        Raises LabelError as :meth:`unpack` (a malformed CDR buffer too)."""
        try:
            labels, data = decode_f64_array(raw)
        except CdrError as exc:
            raise LabelError(f"{source}: malformed Float64MultiArray: {exc}") from None
        return self.check_values(labels[0] if labels else "", data, source)

    def check_values(self, label: str, data: Any, source: str) -> NDArray[np.float64]:
        """Checked copy of ``data`` [float64] given the message's label (see :meth:`unpack`)."""
        if label != self.label:
            got = label.split(",") if label else []
            diff = [f"{i}: {g!r} != {w!r}" for i, (g, w) in enumerate(zip(got, self.names,
                                                                           strict=False))
                    if g != w]
            raise LabelError(f"{source}: labels do not match (got {len(got)} fields, want "
                             f"{len(self.names)}; first differences {diff[:3]})")
        arr = np.array(data, dtype=float)
        if arr.shape != (len(self.names),):
            raise LabelError(f"{source}: {arr.size} values for {len(self.names)} fields")
        self._check_finite(arr, source)
        return arr

    def unpack_dict(self, msg: Float64MultiArray, source: str = "message") -> dict[str, float]:
        """``{field: value}`` of ``msg`` (same checks as :meth:`unpack`)."""
        return dict(zip(self.names, self.unpack(msg, source).tolist(), strict=True))

    def _check_finite(self, arr: NDArray[np.float64], source: str) -> None:
        if math.isfinite(arr.dot(arr)):  # a finite sum of squares: all finite (1 kHz path)
            return
        bad = np.flatnonzero(~np.isfinite(arr))  # NaN/inf, or an overflow of huge values
        if bad.size:
            fields = ", ".join(f"{self.names[i]}={float(arr[i])!r}" for i in bad[:5])
            raise LabelError(f"{source}: non-finite field(s) {fields}")
