"""Floor of one hop inside one process: a ring of N nodes on one wait set (as ``container``).

Usage: .venv/bin/python test/perf/bench_hop_floor_inprocess.py [--hops 4] [--ticks 3000]
Node 0 publishes a pre-serialized Float64MultiArray (30 values); each node relays what it
takes to the next, all in one thread blocking on one reused wait set, until it comes back.
Prints the round trip median/p99 and the per-hop cost; compare with bench_hop_floor.py (one
process per hop). Not collected by pytest.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hops", type=int, default=4)
    ap.add_argument("--ticks", type=int, default=3000)
    a = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(30 + os.getpid() % 60))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    from cp_walking.ros.qos import GRAPH_QOS

    rclpy.init()
    n = a.hops
    nodes = [rclpy.create_node(f"ring{i}") for i in range(n)]
    pubs = [nd.create_publisher(Float64MultiArray, f"/ring{(i + 1) % n}", GRAPH_QOS)
            for i, nd in enumerate(nodes)]
    subs = [nd.create_subscription(Float64MultiArray, f"/ring{i}", lambda _m: None, GRAPH_QOS,
                                   raw=True) for i, nd in enumerate(nodes)]
    ws = _rclpy.WaitSet(n, 0, 0, 0, 0, 0, nodes[0].context.handle)
    payload = serialize_message(Float64MultiArray(data=[0.1] * 30))
    while any(p.get_subscription_count() < 1 for p in pubs):
        time.sleep(0.01)
    time.sleep(0.3)
    rtt = np.zeros(a.ticks, np.int64)
    for k in range(a.ticks):
        t0 = time.perf_counter_ns()
        pubs[0].publish(payload)
        back = False
        while not back:
            ws.clear_entities()
            for s in subs:
                ws.add_subscription(s.handle)
            ws.wait(1_000_000_000)
            for i, s in enumerate(subs):
                info = s.handle.take_message(Float64MultiArray, True)
                if info is None:
                    continue
                if i == 0:
                    back = True
                else:
                    pubs[i].publish(info[0])
        rtt[k] = time.perf_counter_ns() - t0
    med = np.median(rtt) / 1e3
    print(f"hops={n} in one process: round trip median {med:.0f} us, p99 "
          f"{np.percentile(rtt, 99) / 1e3:.0f} us, per hop {med / n:.1f} us")


if __name__ == "__main__":
    main()
