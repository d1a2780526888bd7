"""The nodes' base class and their loop: :class:`LoopNode` (a stop flag, the live
parameters, origin-guarded subscriptions) and :class:`LeanLoop`, which blocks on the
subscriptions of one or several nodes with one reused rcl wait set instead of the default
executor, which rebuilds its wait set, entity lists and coroutines on every ``spin_once``
(:mod:`cp_walking.ros.rclpy_private`: 2.3-2.5x the loop rate).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Collection, Sequence
from typing import Any, cast

from rcl_interfaces.msg import (
    SetParametersResult,
)
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from cp_walking.core.params import ParamSpec, check_value
from cp_walking.ros.hop_trace import trace_for
from cp_walking.ros.origin import RESOLVE_PERIOD_NS, Origin, OriginGuard, OriginPolicy
from cp_walking.ros.qos import QOS_CHECK_NS, QosWatch
from cp_walking.ros.rcl_take import raw_taker
from cp_walking.ros.rclpy_private import wait_set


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
