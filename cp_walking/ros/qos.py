"""The graph's QoS profiles, and the check that logs every endpoint whose QoS never
connects to a node's.

Everything in the loop is RELIABLE: a reliable publisher also matches best-effort subscribers
(rclpy's /clock TimeSource, rviz), and in lockstep a dropped message costs a timeout.
Depth 10 absorbs a late reader for 10 ticks without loss.
"""

from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from cp_walking.ros.rclpy_private import RCL_ERRORS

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


QOS_CHECK_NS = 1_000_000_000  # [ns] period of the QoS compatibility check of every endpoint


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
