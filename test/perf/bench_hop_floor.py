"""Floor of one rclpy hop: a ping-pong chain of N relay processes with raw (bytes) messages.

Usage: .venv/bin/python test/perf/bench_hop_floor.py [--hops 4] [--ticks 3000] [--qos graph|lean]
The head process publishes a Float64MultiArray (30 values, pre-serialized bytes) and waits for it
to come back through ``hops - 1`` relays (each: one raw take + one raw publish, blocking on a
reused wait set), ``ticks`` times in lockstep. Prints the chain rate (ticks/s), the median/p99
round trip [us] and the per-hop cost (round trip / hops). This is the minimum the lockstep graph
(4 hops per tick) can reach with rclpy on this machine, with zero compute. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np


def qos(kind: str):  # noqa: ANN201
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    depth, dur = (100, DurabilityPolicy.TRANSIENT_LOCAL) if kind == "graph" else \
        (10, DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=dur)


def node_proc(idx: int, hops: int, ticks: int, kind: str) -> None:
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node(f"hop{idx}")
    pub = node.create_publisher(Float64MultiArray, f"/hop{(idx + 1) % hops}", qos(kind))
    sub = node.create_subscription(Float64MultiArray, f"/hop{idx}", lambda _m: None, qos(kind),
                                   raw=True)
    ws = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
    h = sub.handle
    payload = serialize_message(Float64MultiArray(data=[0.1] * 30))

    def take(timeout_ns: int) -> bytes | None:
        ws.clear_entities()
        ws.add_subscription(h)
        ws.wait(timeout_ns)
        info = h.take_message(Float64MultiArray, True)
        return None if info is None else info[0]

    while pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1:
        time.sleep(0.01)  # do not take here: the first message must stay queued
    rtt = np.zeros(ticks, np.int64)
    if idx == 0:
        time.sleep(0.5)
        for k in range(ticks):
            t0 = time.perf_counter_ns()
            pub.publish(payload)
            while take(200_000_000) is None:
                pub.publish(payload)  # lost before all readers matched (volatile): resend
            rtt[k] = time.perf_counter_ns() - t0
        r = rtt[ticks // 10:] / 1e3
        print(f"hops={hops} qos={kind}: {1e6 / r.mean():7.1f} ticks/s  round trip median "
              f"{np.median(r):6.0f} us p99 {np.percentile(r, 99):6.0f} us  per hop "
              f"{np.median(r) / hops:5.0f} us", flush=True)
    else:
        while True:
            msg = None
            while msg is None:
                msg = take(1_000_000_000)
            pub.publish(msg)
    node.destroy_node()
    rclpy.try_shutdown()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hops", type=int, default=4)
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--qos", choices=("graph", "lean"), default="graph")
    ap.add_argument("--role", type=int, default=-1, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.role >= 0:
        node_proc(a.role, a.hops, a.ticks, a.qos)
        return
    run_roles([[sys.executable, __file__, "--hops", str(a.hops), "--ticks", str(a.ticks),
                "--qos", a.qos, "--role", str(i)] for i in range(a.hops)], timeout=120)


def run_roles(commands: list[list[str]], timeout: float) -> None:
    """Start one process per command in a domain of their own (localhost discovery), wait
    for the first (the head, which prints the figures) at most ``timeout`` s, then stop them
    all."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(40 + os.getpid() % 50),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    procs = [subprocess.Popen(cmd, env=env) for cmd in commands]
    try:
        procs[0].wait(timeout=timeout)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()


if __name__ == "__main__":
    main()
