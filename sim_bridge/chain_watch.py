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
#: [ticks] between two stall checks while the commands are silent (a node is named by two in
#: a row), and between two log lines naming it: 0.25 s and 1 s of sim time
CHECK_EVERY, LOG_EVERY = 250, 1000


class ChainWatch:
    """The state and CP command ticks as the bridge last saw them, and the stalled node."""

    def __init__(self, node: Any) -> None:
        self._subs = {key: node.create_subscription(cls, topic, lambda _raw: None, PEEK_QOS,
                                                    raw=True)
                      for key, cls, topic in (("state", CpState, STATE),
                                              ("cp", CpCommand, CP_COMMAND))}
        #: not in the bridge's wait set (:class:`~cp_walking.ros.loop.LeanLoop`)
        node.polled_subscriptions = tuple(self._subs.values())
        # a node is named when two checks in a row find it: its input may have just resumed
        # with a burst it has not answered yet
        self.watch = StallWatch(confirm=2)
        self._next = self._next_log = 0

    def check(self, k: int, com_tick: int) -> tuple[str, int, int] | None:
        """Every :data:`CHECK_EVERY` ticks, with the bridge at tick ``k`` and the newest
        command answering tick ``com_tick``: (stalled node, its last tick, ticks behind its
        input) to log, at most every :data:`LOG_EVERY` ticks; else None."""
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
        if found is None or k < self._next_log:
            return None
        self._next_log = k + LOG_EVERY
        node, last = found
        return node, last, self.watch.stalled[node]["lag_ticks"]
