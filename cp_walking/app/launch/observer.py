"""The launcher's rclpy side: :class:`Observer` collects the observed topics' rows by tick and
the controller's fall report, and finds another graph in the domain or under the namespace.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
import rclpy
from cp_walking_msgs.msg import CpCommand, CpState, Fall
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from std_msgs.msg import Float64MultiArray

from cp_walking.app.evaluation.end_of_run import fall_hold_ticks, run_last_tick
from cp_walking.app.launch.config import OBSERVER_NODE, OTHER_GRAPH, TICK
from cp_walking.core.control.fall_detection import FallEvent
from cp_walking.core.state import CP_COMMAND_FIELDS, GT, STATE_FIELDS
from cp_walking.ros.errors import MessageError
from cp_walking.ros.layouts import LabelledLayout
from cp_walking.ros.loop import LeanLoop, LoopNode
from cp_walking.ros.messages import (
    COM_COMMAND,
    COM_COMMAND_LAYOUT,
    CP_COMMAND,
    CP_COMMAND_CODEC,
    FALL,
    GROUND_TRUTH,
    GROUND_TRUTH_LAYOUT,
    JOINT_COMMANDS,
    STATE,
    STATE_CODEC,
    RecordCodec,
    fall_from_msg,
    tick_of_seconds,
)
from cp_walking.ros.origin import qualified
from cp_walking.ros.qos import GRAPH_QOS, LATCHED_QOS
from cp_walking.ros.stall import PRODUCERS, StallWatch

#: [s] least and most a launcher that found another graph stays visible for it
#: (:meth:`Observer.linger`; Fast DDS announces a participant every 3 s)
OTHER_GRAPH_LINGER_MIN_S, OTHER_GRAPH_LINGER_S = 3.0, 6.0


class Observer:
    """rclpy side of the launcher: collects the four observed topics by tick (or only the
    ground truth, ``metrics=False``: progress and falls, no metrics, one delivery per tick),
    and the controller's fall report."""

    def __init__(self, domain_id: int, n: int, metrics: bool = True,
                 namespace: str = "/", periods: tuple[int, int] = (1, 1)) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = LoopNode(OBSERVER_NODE, context=self.context, namespace=namespace)
        self.domain_id = domain_id
        self.n = n
        self.rows = {"state": np.full((n, len(STATE_FIELDS)), np.nan),
                     "cp": np.full((n, len(CP_COMMAND_FIELDS)), np.nan),
                     "com": np.full((n, len(COM_COMMAND_LAYOUT.names)), np.nan),
                     "gt": np.full((n, len(GROUND_TRUTH_LAYOUT.names)), np.nan)}
        if not metrics:
            self.rows = {"gt": self.rows["gt"]}
        # the ticks whose rows are due: control ticks (state, cp, com), sensor ticks (gt)
        ticks = np.arange(n)
        control, sensor = (ticks % p == 0 for p in periods)  # is_control_tick, vectorised
        self.expect = {"state": control, "cp": control, "com": control, "gt": sensor}
        self.count = dict.fromkeys(self.rows, 0)
        self.fallen_at: int | None = None  # first tick the ground truth says fallen
        #: (tick, fall) of the controller's fall detection, from /fall
        self.controller_fall: tuple[int, FallEvent] | None = None
        self.fall_hold = fall_hold_ticks(TICK)  # ticks the run goes on after it
        self.last_tick = -1  # newest ground-truth tick
        self.last_row_ns = time.monotonic_ns()  # wall time of the newest row of any topic
        self.t_fall: float | None = None  # wall time a fall was first seen
        #: the newest tick of each row topic, and the nodes found stalled
        self.stall = StallWatch()
        self._foreign_topics = (GROUND_TRUTH, JOINT_COMMANDS)
        self._subs = [self._subscribe("state", STATE, STATE_CODEC, CpState),
                      self._subscribe("cp", CP_COMMAND, CP_COMMAND_CODEC, CpCommand),
                      self._subscribe("com", COM_COMMAND, COM_COMMAND_LAYOUT)] if metrics else []
        self.node.guarded_subscription(Fall, FALL, self._on_fall, LATCHED_QOS,
                                       ["cp_controller"], "fall report")
        # The bridge starts stepping once the ground truth has its observers, so subscribe to
        # it only after the other three topics are matched: no tick is published before the
        # launcher listens (transient-local history alone proved racy under load).
        self._gt: Callable[[], Subscription] | None = (
            lambda: self._subscribe("gt", GROUND_TRUTH, GROUND_TRUTH_LAYOUT))
        self.lean = LeanLoop(self.node, timeout_sec=0.05)

    def _subscribe(self, key: str, topic: str, layout: LabelledLayout | RecordCodec,
                   msg_type: type = Float64MultiArray) -> Subscription:
        """The rows of ``key`` on ``topic``, from this graph's producer of the topic only (a
        foreign one's rows are not ours)."""
        return self.node.guarded_subscription(msg_type, topic, self._row_callback(
            key, topic, layout), GRAPH_QOS, [PRODUCERS[key]], f"'{key}' row")

    def _row_callback(self, key: str, topic: str, layout: LabelledLayout | RecordCodec
                      ) -> Callable[[bytes, object], None]:
        """The callback that stores a row of ``key`` at its tick (the first one per tick)."""
        n = self.n

        def cb(raw: bytes, _origin: object) -> None:  # serialized: off the hot path
            try:
                a = layout.unpack_raw(raw, topic)
            except MessageError as exc:
                self.node.get_logger().error(f"{topic}: {exc}", throttle_duration_sec=1.0)
                return
            k = tick_of_seconds(float(a[0]))
            if 0 <= k < n and np.isnan(self.rows[key][k, 0]):
                self.rows[key][k] = a
                self.count[key] += 1
                self.last_row_ns = time.monotonic_ns()
                self.stall.saw(key, k)
                if key == "gt":
                    self.last_tick = max(self.last_tick, k)
                    if a[GT["fallen"]] > 0.5 and (self.fallen_at is None or k < self.fallen_at):
                        self.fallen_at = k
        return cb

    def _on_fall(self, raw: bytes, _origin: object) -> None:
        """The controller's fall report (``cp_walking_msgs/Fall``): the first one; a malformed
        one is logged and left out."""
        if self.controller_fall is not None:
            return
        try:
            self.controller_fall = fall_from_msg(deserialize_message(raw, Fall))
        except MessageError as exc:
            self.node.get_logger().error(f"fall report rejected: {exc}")

    def foreign_graph(self, wait_s: float = 0.5) -> list[str]:
        """Publishers already on the bridge's and the controller's topics before anything was
        started (another graph in this domain), as "topic: node" after ``wait_s`` s."""
        end = time.monotonic() + wait_s
        while time.monotonic() < end:
            self.lean.spin_once(20_000_000)
        return [f"{t}: {i.node_namespace.rstrip('/')}/{i.node_name}"
                for t in self._foreign_topics for i in self.node.get_publishers_info_by_topic(t)]

    def other_graph(self, names: Sequence[str]) -> str:
        """Why another graph runs under this namespace and domain (two nodes of one of
        ``names``, this graph's node names and the launcher's, or of the launcher), or ''.
        Called all the time the graph runs, not only at the start: a second launch with the
        same namespace, or a duplicate node name, is seen whenever it appears."""
        ns = self.node.get_namespace()
        counts: dict[str, int] = {}
        for name, node_ns in self.node.get_node_names_and_namespaces():
            if node_ns == ns and name in names:
                counts[name] = counts.get(name, 0) + 1
        twice = sorted(n for n, c in counts.items() if c > 1)
        if not twice:
            return ""
        return (f"{OTHER_GRAPH} {ns} in ROS_DOMAIN_ID={self.domain_id}: "
                + ", ".join(f"{counts[n]} nodes named {qualified(ns, n)}" for n in twice)
                + " (a second launch with this namespace, or a duplicate node name): its "
                "messages would mix with this graph's")

    def linger(self, names: Sequence[str], timeout_s: float = OTHER_GRAPH_LINGER_S,
               least_s: float = OTHER_GRAPH_LINGER_MIN_S) -> None:
        """Stay in the graph (this node alone, this graph's processes stopped) so that the
        other graph sees this one too and stops, whichever of the two saw the other first:
        at least ``least_s`` (a participant may take a discovery announcement period to be
        seen), then while the other graph's nodes (``names`` but the launcher's) are still
        there, at most ``timeout_s``."""
        t0 = time.monotonic()
        graph = set(names) - {OBSERVER_NODE}
        ns = self.node.get_namespace()
        while (elapsed := time.monotonic() - t0) < timeout_s:
            if elapsed >= least_s and not any(
                    node_ns == ns and name in graph
                    for name, node_ns in self.node.get_node_names_and_namespaces()):
                return  # the other graph stopped: it has seen this one
            self.lean.spin_once(50_000_000)

    def connect(self) -> bool:
        """Subscribe to the ground truth once the other topics have publishers; True when done."""
        if self._gt is None:
            return True
        if all(s.get_publisher_count() >= 1 for s in self._subs):
            self._gt()
            self._gt = None
            self.lean.rebuild()
            return True
        return False

    @property
    def end(self) -> int:
        """Ticks of the run: all, or up to and including the ground truth's fall or the tick
        :attr:`fall_hold` after the controller's detection
        (:func:`~cp_walking.app.evaluation.end_of_run.run_last_tick`, as ``run_walk``)."""
        detected = None if self.controller_fall is None else self.controller_fall[0]
        return run_last_tick(self.n, self.fallen_at, detected, self.fall_hold) + 1

    def ground_truth_fall(self) -> int | None:
        """The ground truth's fall tick if it lies within the run (after the controller's
        detection and its hold the bridge steps on until the teardown; not part of the run)."""
        if self.fallen_at is None or self.fallen_at >= self.end:
            return None
        return self.fallen_at

    def walked_through(self) -> bool:
        """The ground truth reached the end of the run (its last tick, or the fall)."""
        gt = np.flatnonzero(self.expect["gt"][:self.end])
        last = int(gt[-1]) if gt.size else self.end - 1
        return self.last_tick >= min(last, self.end - 1)

    def complete(self, end: int) -> np.ndarray:
        """Per tick < ``end``: True when every observed topic delivered its row."""
        return np.all([~np.isnan(r[:end, 0]) for r in self.rows.values()], axis=0)

    def _gaps(self, key: str, end: int | None = None) -> np.ndarray:
        """Ticks (< ``end``) whose row of ``key`` is due (a control tick for the controllers'
        topics, a sensor tick for the ground truth) and has not arrived."""
        rows = self.rows[key][:end]
        return np.flatnonzero(np.isnan(rows[:, 0]) & self.expect[key][:len(rows)])

    def delivered(self, end: int) -> bool:
        """Every row due before ``end`` has arrived."""
        return all(self._gaps(k, end).size == 0 for k in self.rows)

    def missing(self, end: int) -> dict[str, int]:
        """Per observed topic: how many of its rows due before ``end`` are missing."""
        return {k: int(self._gaps(k, end).size) for k in self.rows}

    def describe_gaps(self) -> str:
        """Per observed topic: rows received and the first missing tick (for error messages)."""
        parts = []
        for key in self.rows:
            missing = self._gaps(key)
            where = f"missing ticks {missing[:3].tolist()}..{missing[-3:].tolist()}" \
                if missing.size else "complete"
            parts.append(f"{key}: {self.count[key]} rows, {where}")
        return "; ".join(parts)

    def rows_of(self, ticks: np.ndarray) -> dict[str, np.ndarray]:
        """The rows of the given ticks (indices), every topic."""
        return {k: r[ticks] for k, r in self.rows.items()}

    def close(self) -> None:
        """Leave the graph: the node destroyed, the context shut down."""
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
