"""Publish a recorded bag again (``cp-walking replay BAG_DIR [--rate R] [--topics ...]``).

Publishes the recorded CDR bytes (not re-encoded) with their original log-time spacing divided
by ``--rate``, plus ``/clock`` (the recorded one when the bag has it, even if ``--topics``
leaves it out; else the log time). Each graph topic goes out from a node named as the graph's
publisher of it (:data:`~cp_walking.ros.names.PUBLISHER`, in the recorded namespace; the plan's
revisions > 0 from ``cp_controller``), so that the origin checks of a live view or a node
listening take it as they took the original; other topics from ``cp_walking_replay``.
Publishers are RELIABLE, depth 1000, TRANSIENT_LOCAL (a subscriber matched late still gets
the history).
The ``cp-walking replay`` command (and its ``--rerun``) is in :mod:`cp_walking.app.bag_commands`.
"""

from __future__ import annotations

import time
from typing import Any

from cp_walking.core.errors import ParameterError
from cp_walking.ros.bags.reader import BagError, BagInfo, check_types, graph_namespace, iter_raw
from cp_walking.ros.bags.topics import msg_class
from cp_walking.ros.cdr import decode_plan_head
from cp_walking.ros.messages import CLOCK, FOOTSTEP_PLAN, resolve
from cp_walking.ros.names import PLAN_REVISION_PUBLISHER, PUBLISHER

ACK_WAIT_S = 4.0  # [s] how long replay waits at the end for subscribers to acknowledge


def replay(info: BagInfo, rate: float = 1.0, topics: list[str] | None = None,
           loop: bool = False, wait_subscribers: float = 0.0, domain_id: int | None = None,
           max_loops: int | None = None, min_subscribers: int = 1) -> int:
    """Publish the bag; returns the number of messages published. See the module doc."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from cp_walking.ros.process import flush_publishers
    from cp_walking.ros.stamps import ns_to_time

    if rate <= 0 or rate != rate:
        raise ParameterError(f"--rate must be > 0, got {rate}")
    selected = list(info.topics) if not topics else topics
    unknown = [t for t in selected if t not in info.topics]
    if unknown:
        raise BagError(f"{info.folder}: topics {unknown} are not in the bag (it has "
                       f"{sorted(info.topics)})")
    check_types(info, selected)
    read = set(selected) | ({CLOCK} if CLOCK in info.topics else set())
    messages = list(iter_raw(info, read))
    if not messages:
        raise BagError(f"{info.folder}: no messages on {sorted(read)}")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("cp_walking_replay", context=ctx)
    ns = graph_namespace(info)
    nodes = {"cp_walking_replay": node}

    def publisher_node(name: str) -> Any:
        if name not in nodes:
            nodes[name] = rclpy.create_node(name, namespace=ns, context=ctx)
        return nodes[name]

    # transient local everywhere: a subscriber that matches a little late (one of several
    # recorders, say) still gets the last 1000 samples of each topic
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    by_name = {resolve(t, ns): who for t, who in PUBLISHER.items()}
    if ns != "/":
        by_name[resolve("clock", ns)] = PUBLISHER[CLOCK]
    pubs = {}
    revision_pub = None
    for t in read:
        pubs[t] = publisher_node(by_name.get(t, "cp_walking_replay")).create_publisher(
            msg_class(info.topics[t]), t, qos)
        if t == resolve(FOOTSTEP_PLAN, ns):
            revision_pub = publisher_node(PLAN_REVISION_PUBLISHER).create_publisher(
                msg_class(info.topics[t]), t, qos)
    clock_pub = pubs.get(CLOCK) or node.create_publisher(Clock, CLOCK, 10)
    synth_clock = CLOCK not in info.topics
    published = loops = 0
    try:
        # a subscriber matched after the first message is a late joiner, which Fast DDS may
        # leave without data until a heartbeat (eProsima/Fast-DDS#3822): wait for them all
        end = time.monotonic() + wait_subscribers
        while time.monotonic() < end and not all(
                p.get_subscription_count() >= min_subscribers for p in pubs.values()):
            time.sleep(0.02)
        while True:
            t0_log, t0_wall = messages[0].log_time_ns, time.monotonic_ns()
            for raw in messages:
                due = t0_wall + int((raw.log_time_ns - t0_log) / rate)
                delay = due - time.monotonic_ns()
                if delay > 0:
                    time.sleep(delay * 1e-9)
                pub = pubs[raw.topic]
                if pub is not None and revision_pub is not None \
                        and raw.topic == resolve(FOOTSTEP_PLAN, ns) \
                        and decode_plan_head(raw.data)[0] > 0:
                    pub = revision_pub  # a step adjustment: the cp_controller's
                pub.publish(raw.data)
                published += raw.topic in selected
                if synth_clock:
                    clock_pub.publish(Clock(clock=ns_to_time(raw.log_time_ns)))
            loops += 1
            if not loop or (max_loops is not None and loops >= max_loops):
                break
        # let reliable subscribers take the last messages and repairs (a dead subscriber
        # never acks: bounded to ACK_WAIT_S)
        for n in nodes.values():
            flush_publishers(n, ACK_WAIT_S / len(nodes))
    finally:
        for n in nodes.values():
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return published
