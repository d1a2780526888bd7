"""``recorder`` node: records topics of the running graph into an MCAP bag, at full rate.

``ros2 run cp_walking recorder --ros-args -p output:=BAG_DIR [-p topics:="['/a','/b']"]``.
An empty ``topics`` (the default) records every topic it discovers (rclpy's ``/rosout`` and
``/parameter_events`` excepted), re-checking every ``discovery_period`` s.

Off the hot path: it is its own process; subscriptions are RELIABLE, KEEP_LAST ``qos_depth``
(default 1000, i.e. 1 s of 1 kHz data) and take the CDR bytes undecoded (``raw=True``). The
graph's own topics are subscribed up front TRANSIENT_LOCAL, as all their publishers offer, so a
writer matched late (endpoint discovery under load) still delivers its history; a volatile
publisher appearing on one of them makes the recorder resubscribe volatile. Discovered topics
take the durability and reliability all their publishers offer. The
callback only appends ``(channel, receive time, bytes)`` to a deque that a background thread
writes (:class:`cp_walking.ros.bags.writer.ThreadedBagWriter`). Durability: see
:mod:`cp_walking.ros.bags.writer`. SIGINT/SIGTERM drain what DDS still holds (at most
``drain_timeout`` s), close the bag and exit 0; an existing ``output`` exits 2 unless
``overwrite``; a write error (disk full) closes the bag up to the last whole chunk and exits 1.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.subscription import Subscription

from cp_walking.core.errors import ParameterError
from cp_walking.core.params import ParamSpec
from cp_walking.ros.bags.topics import (
    HIDDEN_TOPICS,
    UnknownTypeError,
    graph_topics,
    msg_class,
    schema_of,
)
from cp_walking.ros.bags.writer import BagExistsError, BagWriter, ThreadedBagWriter
from cp_walking.ros.bags.writer_process import ProcessBagWriter
from cp_walking.ros.loop import LeanLoop, LoopNode
from cp_walking.ros.names import PUBLISHER
from cp_walking.ros.parameters import declare_parameters
from cp_walking.ros.process import run_node

RECORDER_PARAMS = (
    ParamSpec("output", "str", "bag folder to create (rosbag2 layout, MCAP storage)"),
    ParamSpec("topics", "str_list", "topics to record; empty = all discovered topics",
              default=[""]),
    ParamSpec("overwrite", "bool", "replace an existing bag folder", default=False),
    ParamSpec("chunk_size", "int", "MCAP chunk size [bytes]", default=1 << 20, minimum=1024,
              maximum=1 << 28),
    ParamSpec("flush_period", "float", "close the open chunk at least this often [s]: the most "
              "a SIGKILL can lose", default=0.5, minimum=0.01, maximum=60.0),
    ParamSpec("compression", "str", "chunk compression", default="none",
              choices=("none", "zstd", "lz4")),
    ParamSpec("writer", "str", "where the bag is written: 'thread' (a thread of this process) "
              "or 'process' (a child process: no GIL shared with the nodes of a container; "
              "the launcher's choice there)", default="thread", choices=("thread", "process")),
    ParamSpec("qos_depth", "int", "KEEP_LAST depth of every subscription", default=1000, minimum=1,
              maximum=100000),
    ParamSpec("discovery_period", "float", "topic discovery period [s]", default=0.5, minimum=0.05,
              maximum=60.0),
    ParamSpec("drain_timeout", "float", "after a stop request, keep taking messages until none "
              "came for 0.2 s or this many s passed [s]", default=2.0, minimum=0.0, maximum=60.0),
    ParamSpec("run_info", "str", "JSON object stored as MCAP metadata 'cp_walking' (plan, "
              "controller, parameters of the run); 'file:PATH' reads it from PATH", default=""),
    ParamSpec("stats_file", "str", "write the per-topic recorded counts as JSON here at exit",
              default=""),
    ParamSpec("progress_file", "str", "rewrite the per-topic received counts as JSON here "
              "every 0.2 s (the launcher waits on it before stopping the graph)", default=""),
)


def _qos(depth: int, transient: bool, reliable: bool = True) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient
                      else DurabilityPolicy.VOLATILE)


class RecorderNode(LoopNode):
    """Raw subscriptions feeding a :class:`ThreadedBagWriter`; in a container, also taps of the
    co-located nodes' publishers (:meth:`tap_publishers`)."""

    #: in a container: never paces the shared loop, and every queued message of its
    #: subscriptions is taken (no conflation: a recorder keeps every sample)
    drives_loop = False
    conflatable = False

    def __init__(self) -> None:
        super().__init__("recorder")
        p = self.params = declare_parameters(self, RECORDER_PARAMS)
        # relative names resolve in the recorder's namespace, as the graph's topics do
        self.wanted = [self.resolve_topic_name(t) for t in p["topics"] if t]
        self.graph = graph_topics(self.get_namespace())
        try:
            text = p["run_info"]
            if text.startswith("file:"):
                text = Path(text[5:]).read_text()
            run_info = json.loads(text) if text else {}
            if not isinstance(run_info, dict):
                raise ValueError("not a JSON object")
        except (ValueError, OSError) as exc:
            raise ParameterError(f"node 'recorder': parameter 'run_info': {exc}") from None
        self.error: str | None = None
        try:
            if p["writer"] == "process":
                self.bag: ThreadedBagWriter | ProcessBagWriter = ProcessBagWriter(
                    p["output"], overwrite=p["overwrite"], chunk_size=p["chunk_size"],
                    compression=p["compression"], run_info=run_info,
                    flush_period=p["flush_period"], on_error=self._on_write_error)
            else:
                self.bag = ThreadedBagWriter(
                    BagWriter(p["output"], overwrite=p["overwrite"],
                              chunk_size=p["chunk_size"], compression=p["compression"],
                              run_info=run_info), p["flush_period"], self._on_write_error)
        except (BagExistsError, OSError) as exc:
            raise ParameterError(f"node 'recorder': {exc}") from None
        self.subscribed: dict[str, int] = {}
        self.received: dict[str, int] = {}
        self._subs: dict[str, Subscription] = {}
        self._types: dict[str, str] = {}
        self.lean = LeanLoop(self, timeout_sec=0.05)
        self.tapped: set[str] = set()
        self._next_discovery = time.monotonic() + p["discovery_period"]  # after _discover()
        self._progress_done: threading.Event | None = None
        for topic in self.wanted:  # known types: subscribe now, before the graph starts
            if topic in self.graph:  # all of them offer TRANSIENT_LOCAL (see topics.py)
                self._subscribe(topic, self.graph[topic], True, True)
        self._discover()
        self.get_logger().info(f"recording to {p['output']}: "
                               f"{', '.join(self.wanted) if self.wanted else 'all topics'}")

    def _on_write_error(self, msg: str) -> None:
        self.error = msg
        self.request_stop()

    def _subscribe(self, topic: str, msgtype: str, transient: bool, reliable: bool) -> None:
        try:
            cls = msg_class(msgtype)
            schema_of(msgtype)
        except UnknownTypeError as exc:
            self.get_logger().error(f"{topic} not recorded: {exc}")
            self.subscribed[topic] = -1
            return
        cid = self._channel(topic, msgtype)
        self._types[topic] = msgtype
        put, now, received = self.bag.put, time.time_ns, self.received

        def cb(data: bytes) -> None:
            received[topic] += 1
            put(cid, now(), data)

        self._subs[topic] = self.create_subscription(
            cls, topic, cb, _qos(self.params["qos_depth"], transient, reliable), raw=True)
        self.lean.rebuild()

    def _channel(self, topic: str, msgtype: str) -> int:
        """The bag channel of ``topic``, registered on first use (a resubscription or a tap
        keeps the channel and the received count)."""
        cid = self.subscribed.get(topic, -1)
        if cid < 0:
            cid = self.bag.add_topic(topic, msgtype)
            self.subscribed[topic] = cid
            self.received[topic] = 0
        return cid

    def tap_publishers(self, node: Node) -> None:
        """Record what ``node`` (in this process) publishes on the recorded topics at the
        publish call itself: the CDR bytes it hands to ``publish`` (or the serialized message)
        go to the bag with the publish time, no DDS hop, no take. Covers its existing
        publishers and every one it creates later (the graph nodes create theirs when the
        plan arrives). A tapped topic's own subscription is dropped (no sample twice), so a
        topic whose graph producer is another node (:data:`~cp_walking.ros.names.PUBLISHER`)
        is not tapped: the plan, whose revisions the cp_controller publishes, comes first from
        the footstep planner, which runs outside (dropping the subscription when the
        controller created its publisher lost the planner's plan whenever the controller
        took it first)."""
        name = node.get_name()
        for pub in list(node.publishers):
            self._tap(pub, name)
        create = node.create_publisher

        def create_publisher(*args: Any, **kwargs: Any) -> Publisher:
            pub = create(*args, **kwargs)
            self._tap(pub, name)
            return pub

        node.create_publisher = create_publisher  # type: ignore[method-assign]

    def _tap(self, pub: Publisher, node: str) -> None:
        topic = pub.topic_name
        if (self.wanted and topic not in self.wanted) or (not self.wanted
                                                          and topic in HIDDEN_TOPICS):
            return
        ns = self.get_namespace().rstrip("/")
        producer = PUBLISHER.get(topic[len(ns) + 1:] if topic.startswith(ns + "/") else topic)
        if producer is not None and producer != node:
            return  # another node's topic: its subscription records both
        cls: Any = pub.msg_type  # rclpy types it as an unbound TypeVar
        msgtype = self.graph.get(topic, f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}")
        try:
            schema_of(msgtype)
        except UnknownTypeError as exc:
            self.get_logger().error(f"{topic} not recorded: {exc}")
            return
        sub = self._subs.pop(topic, None)
        if sub is not None:
            self.destroy_subscription(sub)
            self.lean.rebuild()
        cid = self._channel(topic, msgtype)
        self.tapped.add(topic)
        put, now, received, publish = self.bag.put, time.time_ns, self.received, pub.publish

        def tapped_publish(msg: Any) -> None:
            publish(msg)
            put(cid, now(), msg if isinstance(msg, bytes) else serialize_message(msg))
            received[topic] += 1

        pub.publish = tapped_publish  # type: ignore[method-assign]

    def _adapt_durability(self, topic: str, pubs: list) -> None:
        """A transient-local subscription never matches a volatile publisher: once one
        appears on ``topic``, resubscribe volatile (same bag channel) and say so."""
        sub = self._subs.get(topic)
        if sub is None or sub.qos_profile.durability != DurabilityPolicy.TRANSIENT_LOCAL:
            return
        volatile = [i.node_name for i in pubs
                    if i.qos_profile.durability != DurabilityPolicy.TRANSIENT_LOCAL]
        if not volatile:
            return
        self.get_logger().warning(f"{topic}: publisher(s) {volatile} are volatile; "
                                  "resubscribing volatile (a late match now loses history)")
        reliable = sub.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        self.destroy_subscription(sub)
        self._subscribe(topic, self._types[topic], False, reliable)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.tapped:
                continue
            if self.subscribed.get(topic, -1) >= 0:
                self._adapt_durability(topic, self.get_publishers_info_by_topic(topic))
                continue
            if topic in self.subscribed:
                continue
            if self.wanted and topic not in self.wanted:
                continue
            if not self.wanted and topic in HIDDEN_TOPICS:
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue
            if len(types) != 1:
                self.get_logger().error(f"{topic} not recorded: several types {types}")
                self.subscribed[topic] = -1
                continue
            transient = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                            for i in pubs)
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                           for i in pubs)
            self._subscribe(topic, types[0], transient, reliable)

    def run(self) -> None:
        """Standalone: take messages until a stop is requested, then :meth:`finish`."""
        self.start_progress()
        while not self.stop_requested and self.context.ok():
            self.lean.spin_once()
            self.on_idle()
        self.finish()

    # --- also called by a container (cp_walking.ros.nodes.container), whose loop is shared -----
    def on_idle(self) -> None:
        """Topic discovery every ``discovery_period`` (in a container: its idle hook)."""
        now = time.monotonic()
        if now >= self._next_discovery:
            self._discover()
            self._next_discovery = now + self.params["discovery_period"]

    def start_progress(self) -> None:
        """Rewrite ``progress_file`` every 0.2 s from a thread (in a container the loop is
        paced by another node); stopped by :meth:`finish`."""
        path = self.params["progress_file"]
        if not path or self._progress_done is not None:
            return
        done = self._progress_done = threading.Event()

        def write() -> None:
            while not done.wait(0.2):
                _write_progress(path, self.received)

        threading.Thread(target=write, name="recorder-progress", daemon=True).start()

    def finish(self) -> None:
        """End of the run: drain the subscriptions, close the bag, write the stats
        (SystemExit(1) on a write error)."""
        if self._progress_done is not None:
            self._progress_done.set()
        self._drain()
        self._close()

    def _drain(self) -> None:
        if self.error is not None or not self.context.ok():
            return
        end = time.monotonic() + self.params["drain_timeout"]
        quiet_since = time.monotonic()
        while time.monotonic() < end and time.monotonic() - quiet_since < 0.2:
            if self.lean.spin_once(20_000_000):
                quiet_since = time.monotonic()

    def _close(self) -> None:
        log = self.get_logger()
        try:
            counts = {t.topic: t.count for t in self.bag.close() if t.topic}
        except OSError as exc:
            self.error = self.error or str(exc)
            counts = {t.topic: t.count for t in self.bag.topics if t.topic}
        stats = {"output": self.params["output"], "recorded": counts,
                 "received": dict(self.received), "dropped": self.bag.dropped,
                 "max_backlog": self.bag.max_backlog, "error": self.error}
        if self.params["stats_file"]:
            Path(self.params["stats_file"]).write_text(json.dumps(stats, indent=2) + "\n")
        if self.error is not None:
            log.error(f"recording failed: {self.error}")
            print(f"[recorder] ERROR: {self.error}", file=sys.stderr, flush=True)
            raise SystemExit(1)
        log.info(f"bag closed: {sum(counts.values())} messages on {len(counts)} topics")


def _write_progress(path: str, received: dict[str, int]) -> None:
    """The per-topic received counts as JSON into ``path``, atomically."""
    tmp = Path(path + ".tmp")
    tmp.write_text(json.dumps(dict(received)))
    tmp.replace(path)


#: the recorder may need longer to hand a backlog to its writer process before it exits
RECORDER_EXIT_DEADLINE_S = 60.0


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking recorder --ros-args -p output:=BAG_DIR``."""
    run_node(RecorderNode, args, exit_deadline_s=RECORDER_EXIT_DEADLINE_S)


if __name__ == "__main__":
    main()
