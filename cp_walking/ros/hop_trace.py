"""Timestamps of every message a node's loop takes, for the lockstep chain's waterfall.

Off unless the environment variable :data:`TRACE_ENV` names a directory (``cp-walking bench``
sets it for its traced lockstep run, :mod:`cp_walking.app.waterfall`). Then each
:class:`~cp_walking.ros.loop.LeanLoop` records, per dispatched message, on the system
clock [ns] (the clock of the DDS timestamps, the same for all processes of one host):

* ``source``: the publisher's DDS source timestamp (set inside ``publish``, after the message
  was serialized);
* ``received``: the subscriber's DDS reception timestamp;
* ``wake``: when the loop's ``rcl_wait`` returned (the wake-up that found the message);
* ``taken``: when the take (and the origin check of a guarded subscription) returned;
* ``done``: when the callback returned (decode, compute and the publishes it made).

The loop writes them to ``<dir>/<nodes>-<pid>.npz`` when it stops (and at exit), with the
topic of each subscription. Recording costs two clock reads and one row store per message.
"""

from __future__ import annotations

import atexit
import os
import time
from pathlib import Path

import numpy as np

#: the directory to write the traces to (unset: no tracing)
TRACE_ENV = "CP_WALKING_HOP_TRACE"
#: the columns of a trace's ``events`` array (int64 ns, except the subscription index)
COLUMNS = ("sub", "source", "received", "wake", "taken", "done")
#: rows kept per loop (about 25 s of a lockstep walk's four to six messages per tick)
CAPACITY = 150_000


class HopTrace:
    """The events of one loop; :meth:`record` per dispatched message, :meth:`dump` once."""

    def __init__(self, directory: str | Path, label: str) -> None:
        self.path = Path(directory) / f"{label}-{os.getpid()}.npz"
        #: the topics of the loop's subscriptions, in the order of their indices
        self.topics: list[str] = []
        self._rows = np.zeros((CAPACITY, len(COLUMNS)), dtype=np.int64)
        self._n = 0
        self._dumped = False
        atexit.register(self.dump)

    def topic_index(self, topic: str) -> int:
        """The index of ``topic`` in this trace (added if new): a loop that rebuilds its
        wait set keeps one trace and its indices."""
        if topic not in self.topics:
            self.topics.append(topic)
        return self.topics.index(topic)

    def record(self, sub: int, source: int, received: int, wake: int, taken: int) -> None:
        """One message of subscription ``sub`` dispatched now (``done`` is the clock now);
        past :data:`CAPACITY` rows the newest are dropped."""
        if self._n < CAPACITY:
            self._rows[self._n] = (sub, source, received, wake, taken, time.time_ns())
            self._n += 1

    def dump(self) -> None:
        """Write the trace (once; later calls do nothing)."""
        if self._dumped:
            return
        self._dumped = True
        self.path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(self.path, events=self._rows[: self._n], topics=np.array(self.topics),
                 columns=np.array(COLUMNS))


def trace_for(label: str) -> HopTrace | None:
    """A :class:`HopTrace` when :data:`TRACE_ENV` is set, else None."""
    directory = os.environ.get(TRACE_ENV)
    return HopTrace(directory, label) if directory else None


def load_traces(directory: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """The traces of a directory by file stem: per topic the events (an (n, 6) int64 array
    of :data:`COLUMNS`, the ``sub`` column dropped into the key), in take order."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for f in sorted(Path(directory).glob("*.npz")):
        with np.load(f) as z:
            events, topics = z["events"], [str(t) for t in z["topics"]]
        out[f.stem] = {topic: events[events[:, 0] == i] for i, topic in enumerate(topics)}
    return out
