"""Per-message cost of the origin check on the 1 kHz path: rclpy's raw take against the
guarded take (rcl take with the publisher GID + the verdict lookup), in one process.

Usage (from the repository root): .venv/bin/python test/perf/bench_origin.py [--messages 2000]
    [--rounds 7]

A publisher queues ``--messages`` joint commands (12 doubles, labelled) into two
subscriptions of another node, one plain (``raw=True``), one guarded
(:meth:`~cp_walking.ros.loop.LoopNode.guarded_subscription`); each is then drained by
its LeanLoop path, rounds interleaved. Prints the median and best per-message time of each, in
microseconds (the take, the CDR copy, the dispatch to an empty callback). Not collected by
pytest.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray

    from cp_walking.ros.cdr import encode_f64_array
    from cp_walking.ros.loop import LeanLoop, LoopNode

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.messages,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    rclpy.init(domain_id=os.getpid() % 100 + 1)
    pub_node = LoopNode("zmp_admittance_controller")
    plain_node, guarded_node = LoopNode("plain"), LoopNode("guarded")
    pub = pub_node.create_publisher(Float64MultiArray, "/bench_cmd", qos)
    count = [0]

    def cb(*_args: object) -> None:
        count[0] += 1

    plain_node.create_subscription(Float64MultiArray, "/bench_cmd", cb, qos, raw=True)
    guarded_node.guarded_subscription(Float64MultiArray, "/bench_cmd", cb, qos,
                                      ["zmp_admittance_controller"], "joint command")
    loops = {"plain": LeanLoop(plain_node, conflate=True),
             "guarded": LeanLoop(guarded_node, conflate=True)}
    for node in (plain_node, guarded_node):
        node.conflatable = False  # type: ignore[attr-defined]  (every message: the bridge's)
    raw = encode_f64_array("tick=1", np.linspace(0.0, 1.0, 12))
    time.sleep(1.0)  # discovery
    for loop in loops.values():
        loop.spin_once(10_000_000)
    per: dict[str, list[float]] = {k: [] for k in loops}
    for _ in range(args.rounds):
        for _k in range(args.messages):
            pub.publish(raw)
        time.sleep(0.3)  # all delivered to both readers
        for name, loop in loops.items():
            count[0] = 0
            t0 = time.perf_counter_ns()
            while count[0] < args.messages:
                loop.spin_once(100_000_000)
            per[name].append((time.perf_counter_ns() - t0) / args.messages * 1e-3)
    print(f"{args.messages} messages x {args.rounds} rounds, us per message (median / best):")
    for name, values in per.items():
        print(f"  {name:8s} {statistics.median(values):6.2f} / {min(values):6.2f}")
    print(f"  added    {statistics.median(per['guarded']) - statistics.median(per['plain']):+6.2f}"
          " (median)")
    rclpy.shutdown()


if __name__ == "__main__":
    main()
