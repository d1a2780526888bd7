"""Origin checks: a control input is taken only from the graph's own publishers.

The Fast DDS of the PyPI wheels has no DDS Security, so anyone who reaches the domain can
publish on any topic. Each control input (the joint commands at the bridge, the plan at every
node that reads it, the live pushes, and the topics the launcher observes) is therefore
subscribed with an :class:`OriginGuard`: :class:`~cp_walking.ros.loop.LeanLoop` takes
its messages with the publisher GID (:mod:`cp_walking.ros.rcl_take`) and the guard maps the
GID to the publishing node (``Node.get_publishers_info_by_topic``: node name, namespace,
``endpoint_gid``) once per publisher. A message of a publisher that the guard's
:class:`OriginPolicy` does not name is dropped before it is parsed, counted per publisher and
logged once per publisher (node, namespace, GID).

* A publisher is named by its node's fully qualified name (``/r1/zmp_admittance_controller``).
  A policy lists names relative to the node's namespace or absolute ones; ``fnmatch``
  wildcards are allowed (``_ros2cli_*``; ``*`` is anyone, named explicitly).
* One GID per name (pinned): a second publisher under a name already accepted on the topic is
  another graph under the same namespace (or a duplicate node name) and is refused.
* A GID the graph does not know yet (endpoint discovery, or the node name not announced yet)
  waits, in order, until it is known (:data:`PENDING_TIMEOUT_NS` at most; then it is dropped
  and counted as unresolved).
"""

from __future__ import annotations

import fnmatch
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

#: [ns] most a message of a publisher the graph does not know yet waits for its node's name
PENDING_TIMEOUT_NS = 2_000_000_000
#: most messages waiting per guard (beyond: the oldest is dropped, counted)
PENDING_MAX = 1000
#: [ns] between two graph queries of a guard with waiting messages
RESOLVE_PERIOD_NS = 2_000_000
#: the name rmw gives an endpoint whose node it has not heard of yet
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
#: why a publisher is refused (the keys of the per-publisher counts)
NOT_NAMED, DUPLICATE, UNRESOLVED = "not named", "duplicate name", "unresolved"


def qualified(namespace: str, name: str) -> str:
    """``/ns/name`` of a node ``name`` in ``namespace`` ("/" or "/a/b")."""
    return f"{namespace.rstrip('/')}/{name}"


def gid_text(gid: bytes) -> str:
    """A GID as dotted hex, as ``ros2 topic info -v`` prints it."""
    return ".".join(f"{b:02x}" for b in gid)


@dataclass(frozen=True)
class OriginPolicy:
    """Who may publish on one input: fully qualified node names or ``fnmatch`` patterns."""

    names: tuple[str, ...]

    @classmethod
    def of(cls, namespace: str, names: Iterable[str]) -> OriginPolicy:
        """Names relative to ``namespace`` (or absolute, with a leading ``/``), empty ones
        skipped."""
        return cls(tuple(n if n.startswith("/") else qualified(namespace, n)
                         for n in (s.strip() for s in names) if n))

    def allows(self, node: str) -> bool:
        """True if the fully qualified ``node`` is named (or matches a pattern)."""
        return any(node == p or fnmatch.fnmatchcase(node, p) for p in self.names)

    def describe(self) -> str:
        """The names, for log lines."""
        return ", ".join(self.names) if self.names else "nobody"


@dataclass(frozen=True)
class Origin:
    """The publisher of a message: its node (fully qualified), its GID, whether the guard
    takes its messages and, if not, why (:data:`NOT_NAMED`, :data:`DUPLICATE`)."""

    node: str
    gid: bytes
    allowed: bool
    reason: str = ""

    @property
    def key(self) -> str:
        """``node (gid)``: the key of the per-publisher counts."""
        return f"{self.node} ({gid_text(self.gid)})"


@dataclass
class _Pending:
    since_ns: int
    gid: bytes
    raw: bytes


@dataclass(eq=False)  # one per subscription: hashed by identity
class OriginGuard:
    """The origin check of one subscription (see the module doc).

    ``lookup(topic)`` is the graph query (``node.get_publishers_info_by_topic``) and ``log``
    the error logger of the node; ``what`` names the input in log lines ("joint commands").
    """

    topic: str
    policy: OriginPolicy
    lookup: Callable[[str], Sequence[Any]]
    log: Callable[[str], None]
    what: str
    verdicts: dict[bytes, Origin] = field(default_factory=dict)
    #: messages dropped, per publisher ``node (gid)`` and reason
    dropped: dict[str, int] = field(default_factory=dict)
    _pinned: dict[str, bytes] = field(default_factory=dict)
    _pending: deque[_Pending] = field(default_factory=deque)
    _next_resolve_ns: int = 0

    @property
    def pending(self) -> int:
        """Messages waiting for their publisher's name."""
        return len(self._pending)

    def judge(self, gid: bytes) -> Origin | None:
        """The origin of ``gid`` (cached), or None while the graph does not know it (or older
        messages of it still wait)."""
        if any(p.gid == gid for p in self._pending):
            return None  # in order: behind the waiting ones
        origin = self.verdicts.get(gid)
        if origin is None:
            self._refresh()
            origin = self.verdicts.get(gid)
        return origin

    def _refresh(self) -> None:
        """Learn every publisher the graph knows on the topic."""
        try:
            infos = self.lookup(self.topic)
        except Exception:  # noqa: BLE001  (the context is shutting down: nothing to learn)
            return
        for info in infos:
            gid = bytes(info.endpoint_gid)
            if gid in self.verdicts or info.node_name == UNKNOWN_NODE:
                continue
            node = qualified(info.node_namespace, info.node_name)
            if not self.policy.allows(node):
                origin = Origin(node, gid, False, NOT_NAMED)
            elif self._pinned.setdefault(node, gid) != gid:
                origin = Origin(node, gid, False, DUPLICATE)
            else:
                origin = Origin(node, gid, True)
            self.verdicts[gid] = origin

    def refuse(self, origin: Origin, reason: str | None = None) -> None:
        """Count a dropped message of ``origin``; log the first one of each publisher and
        reason (``reason`` overrides the origin's, e.g. a plan revision from the planner)."""
        why = reason or origin.reason
        key = f"{origin.key}: {why}"
        n = self.dropped.get(key, 0)
        self.dropped[key] = n + 1
        if n:
            return
        if why == NOT_NAMED:
            text = (f"foreign publisher on {self.topic}: node '{origin.node}' (gid "
                    f"{gid_text(origin.gid)}) is not one of this graph's {self.what} "
                    f"sources ({self.policy.describe()}): its messages are dropped (logged "
                    "once)")
        elif why == DUPLICATE:
            text = (f"second publisher named '{origin.node}' on {self.topic} (gid "
                    f"{gid_text(origin.gid)}; the one in use is gid "
                    f"{gid_text(self._pinned[origin.node])}): another graph under this "
                    "namespace, or a duplicate node name; its messages are dropped (logged "
                    "once)")
        else:
            text = (f"{self.what} on {self.topic} from node '{origin.node}' (gid "
                    f"{gid_text(origin.gid)}) rejected: {why} (logged once per publisher)")
        self.log(text)

    def defer(self, gid: bytes, raw: bytes, now_ns: int | None = None) -> None:
        """Keep a message of a publisher the graph does not know yet (arrived at ``now_ns``,
        default now)."""
        if len(self._pending) >= PENDING_MAX:
            old = self._pending.popleft()
            self.refuse(Origin("?", old.gid, False, UNRESOLVED))
        self._pending.append(_Pending(time.monotonic_ns() if now_ns is None else now_ns,
                                      gid, raw))

    def release(self, now_ns: int) -> list[tuple[bytes, Origin]]:
        """The waiting messages whose publisher is known now, in arrival order (refused ones
        are counted and left out); those waiting longer than :data:`PENDING_TIMEOUT_NS` are
        dropped as unresolved. At most one graph query every :data:`RESOLVE_PERIOD_NS`."""
        if not self._pending or now_ns < self._next_resolve_ns:
            return []
        self._next_resolve_ns = now_ns + RESOLVE_PERIOD_NS
        self._refresh()
        out: list[tuple[bytes, Origin]] = []
        keep: deque[_Pending] = deque()
        blocked: set[bytes] = set()  # a publisher whose older message still waits
        for p in self._pending:
            origin = None if p.gid in blocked else self.verdicts.get(p.gid)
            if origin is None:
                if now_ns - p.since_ns > PENDING_TIMEOUT_NS:
                    self.refuse(Origin("?", p.gid, False, UNRESOLVED),
                                "its node never became known (unresolved publisher)")
                    continue
                blocked.add(p.gid)
                keep.append(p)
            elif origin.allowed:
                out.append((p.raw, origin))
            else:
                self.refuse(origin)
        self._pending = keep
        return out

    def allowed_publishers(self) -> list[str]:
        """The fully qualified nodes that publish on the topic and may (for start-up checks:
        a foreign publisher does not count as the input being connected)."""
        self._refresh()
        return [o.node for o in self.verdicts.values() if o.allowed]

    def summary(self) -> dict[str, int]:
        """Messages dropped per ``node (gid): reason`` (for run statistics)."""
        return dict(self.dropped)
