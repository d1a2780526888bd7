"""Cost of one rclpy ``publish()`` (raw bytes) on the publisher's thread vs remote subscribers.

Usage: .venv/bin/python test/perf/bench_publish_remote.py [--subs 1] [--qos graph|volatile]
Publishes a pre-serialized Float64MultiArray (30 values, 380 bytes) 3000 times at about 1 kHz
to ``--subs`` subscriber processes (reliable) and prints the median/p99 of the publish call;
first with no subscriber at all. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np


def _qos(kind: str):  # noqa: ANN202
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    depth, dur = (1000, DurabilityPolicy.TRANSIENT_LOCAL) if kind == "graph" else \
        (10, DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=dur)


def subscriber(kind: str, seconds: float) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node(f"sub{os.getpid()}")
    node.create_subscription(Float64MultiArray, "/pubcost", lambda _m: None, _qos(kind),
                             raw=True)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--subs", type=int, default=1)
    ap.add_argument("--qos", choices=("graph", "volatile"), default="graph")
    ap.add_argument("--role", default="pub", help=argparse.SUPPRESS)
    a = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(30 + os.getpid() % 60))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if a.role == "sub":
        subscriber(a.qos, 15.0)
        return
    import rclpy
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node("pubcost")
    pub = node.create_publisher(Float64MultiArray, "/pubcost", _qos(a.qos))
    payload = serialize_message(Float64MultiArray(data=[0.1] * 30))
    t0 = time.perf_counter_ns()
    for _ in range(2000):
        pub.publish(payload)
    print(f"no subscriber: {(time.perf_counter_ns() - t0) / 2000 / 1e3:.1f} us per publish")
    procs = [subprocess.Popen([sys.executable, __file__, "--role", "sub", "--qos", a.qos],
                              env=os.environ) for _ in range(a.subs)]
    try:
        while pub.get_subscription_count() < a.subs:
            time.sleep(0.05)
        time.sleep(1.0)
        ts = np.zeros(3000, np.int64)
        for k in range(len(ts)):
            t = time.perf_counter_ns()
            pub.publish(payload)
            ts[k] = time.perf_counter_ns() - t
            time.sleep(0.001)
        print(f"{a.subs} remote subscriber(s), qos {a.qos}: publish median "
              f"{np.median(ts) / 1e3:.1f} us, p99 {np.percentile(ts, 99) / 1e3:.1f} us")
    finally:
        for p in procs:
            p.kill()


if __name__ == "__main__":
    main()
