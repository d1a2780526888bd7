"""The live parameter sets a bag recorded (``cp_walking/live_parameters``, one
rcl_interfaces/ParameterEvent per set a node applied, stamped with the tick it acted from):
``cp-walking report`` lists them, ``replay --rerun`` applies them at the same ticks."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cp_walking.ros import messages as m
from cp_walking.ros.bags.reader import BagError, BagInfo, deserialize, graph_namespace, iter_raw
from cp_walking.ros.errors import MessageError


@dataclass(frozen=True)
class LiveSet:
    """One applied live set: from ``tick`` on, ``node`` (fully qualified) used ``values``."""

    tick: int
    node: str
    values: dict[str, Any]


def live_sets(info: BagInfo) -> list[LiveSet]:
    """The bag's live sets in recorded order (none for a bag recorded before the topic was, or
    of a walk nobody retuned); BagError naming the bag on an event whose stamp is no tick."""
    topic = m.resolve(m.LIVE_PARAMETERS, graph_namespace(info))
    if topic not in info.topics:
        return []
    out = []
    for raw in iter_raw(info, [topic]):
        try:
            out.append(LiveSet(*m.live_parameters_of(deserialize(raw))))
        except MessageError as exc:
            raise BagError(f"{info.folder}: {exc}") from None
    return out
