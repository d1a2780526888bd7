"""Real time: which node of the control chain went silent, seen from the sim bridge.

When the joint commands stop, the bridge alone cannot tell whether the whole-body controller
or a node upstream of it stopped. :class:`ChainWatch` holds two subscriptions (depth 1, best
effort: the newest message only) to the state and the CP command. They are not in the
bridge's wait set: they cost nothing per tick and are taken only while the commands are
silent. Their header stamps, the bridge's own tick and the newest command's label go to
:class:`~cp_walking.ros.stall.StallWatch`, which names the node.
"""

from __future__ import annotations

from typing import Any

from cp_walking_msgs.msg import CpCommand, CpState
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from cp_walking.core.sensors import TICK_NS
from cp_walking.ros.cdr import header_end
from cp_walking.ros.errors import CdrError
from cp_walking.ros.names import CP_COMMAND, STATE
from cp_walking.ros.stall import StallWatch

#: the newest message only; best effort matches the graph's reliable transient-local writers
PEEK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
#: [ticks] between two stall checks (and log lines naming the node) while the commands are
#: silent: 1 s of sim time
CHECK_EVERY = 1000


class ChainWatch:
    """The state and CP command ticks as the bridge last saw them, and the stalled node."""

    def __init__(self, node: Any) -> None:
        self._subs = {key: node.create_subscription(cls, topic, lambda _raw: None, PEEK_QOS,
                                                    raw=True)
                      for key, cls, topic in (("state", CpState, STATE),
                                              ("cp", CpCommand, CP_COMMAND))}
        #: not in the bridge's wait set (:class:`~cp_walking.ros.ros_common.LeanLoop`)
        node.polled_subscriptions = tuple(self._subs.values())
        self.watch = StallWatch()
        self._next = 0

    def check(self, k: int, com_tick: int) -> tuple[str, int, int] | None:
        """At most every :data:`CHECK_EVERY` ticks: (stalled node, its last tick, ticks
        behind its input) with the bridge at tick ``k`` and the newest command answering tick
        ``com_tick``, or None (also between checks)."""
        if k < self._next:
            return None
        self._next = k + CHECK_EVERY
        for key, sub in self._subs.items():
            taken = sub.handle.take_message(sub.msg_type, True)
            if taken is not None:
                try:
                    self.watch.saw(key, header_end(taken[0])[0] // TICK_NS)
                except CdrError:
                    pass  # not a stamped message: it names no tick
        self.watch.saw("gt", k)
        self.watch.saw("com", com_tick)
        found = self.watch.check()
        if found is None:
            return None
        node, last = found
        return node, last, self.watch.stalled[node]["lag_ticks"]
