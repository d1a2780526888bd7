"""Floor of the lockstep graph's own message pattern: its five processes with zero compute.

Usage: .venv/bin/python test/perf/bench_chain_floor.py [--ticks 3000] [--observer metrics|gt|none]
                                                     [--sensors 4|1] [--state-readers 2|1]

``bench_hop_floor.py`` is a ring of single hops. The graph's tick has more messages than four:

* the bridge publishes four sensor messages (``joint_states``, the IMU, two foot wrenches) and
  the ground truth; the estimator dispatches once it holds all four (``--sensors 1``: one
  message of their summed size instead, the "one sensor message per tick" variant);
* the estimator's state goes to the CP controller and to the whole-body controller
  (``--state-readers 1``: to the CP controller only);
* the whole-body controller waits for the state and the CP command, and publishes the joint
  command and the CoM command;
* the launcher's observer reads state, CP command, CoM command and ground truth (``metrics``),
  the ground truth only (``gt``, as ``--no-metrics``) or nothing (``none``).

Every process here takes raw bytes with a reused wait set and publishes pre-serialized payloads
of the real messages' sizes (the project's types, TRANSIENT_LOCAL reliable as GRAPH_QOS), with
no decode, no compute and no encode. The head (the bridge) times sensor publish -> command
take. That is the least a tick of this graph costs over rclpy here; the control code's compute
comes on top. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from bench_hop_floor import qos, run_roles  # the same folder: the ring's QoS and runner

ROLES = ("bridge", "estimator", "cp_controller", "whole_body", "observer")
SENSOR_TOPICS = ("joint_states", "imu", "wrench_left", "wrench_right")


def _payloads(sensors: int) -> dict[str, tuple[type, bytes]]:
    """Per topic: the message type and a serialized payload of the real message's size."""
    from cp_walking_msgs.msg import CpCommand, CpState
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray

    joints = [f"leg_joint_{i}" for i in range(12)]
    js = JointState(name=joints, position=[0.1] * 12, velocity=[0.1] * 12, effort=[0.1] * 12)
    out: dict[str, tuple[type, bytes]] = {
        "joint_states": (JointState, serialize_message(js)),
        "imu": (Imu, serialize_message(Imu())),
        "wrench_left": (WrenchStamped, serialize_message(WrenchStamped())),
        "wrench_right": (WrenchStamped, serialize_message(WrenchStamped())),
        "state": (CpState, serialize_message(CpState())),
        "cp": (CpCommand, serialize_message(CpCommand())),
        "com": (Float64MultiArray, serialize_message(Float64MultiArray(data=[0.1] * 10))),
        "command": (Float64MultiArray, serialize_message(Float64MultiArray(data=[0.1] * 13))),
        "gt": (Float64MultiArray, serialize_message(Float64MultiArray(data=[0.1] * 30))),
    }
    if sensors == 1:
        size = sum(len(out[t][1]) for t in SENSOR_TOPICS)
        for t in SENSOR_TOPICS:
            del out[t]
        out["sensors"] = (Float64MultiArray,
                          serialize_message(Float64MultiArray(data=[0.1] * ((size - 40) // 8))))
    return out


def _wiring(sensors: int, state_readers: int, observer: str) -> dict[str, tuple[list, list]]:
    """Per role: (topics published, topics taken) of the graph's pattern."""
    sensor_topics = list(SENSOR_TOPICS) if sensors == 4 else ["sensors"]
    observed = {"metrics": ["state", "cp", "com", "gt"], "gt": ["gt"], "none": []}[observer]
    return {
        "bridge": (sensor_topics + ["gt"], ["command"]),
        "estimator": (["state"], sensor_topics),
        "cp_controller": (["cp"], ["state"]),
        "whole_body": (["command", "com"], ["cp"] + (["state"] if state_readers == 2 else [])),
        "observer": ([], observed),
    }


def node_proc(role: str, a: argparse.Namespace) -> None:
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    rclpy.init()
    node = rclpy.create_node(f"floor_{role}")
    payloads = _payloads(a.sensors)
    wiring = _wiring(a.sensors, a.state_readers, a.observer)
    published, taken = wiring[role]
    graph_qos = qos("graph")
    pubs = {t: node.create_publisher(payloads[t][0], f"/floor/{t}", graph_qos) for t in published}
    subs = {t: node.create_subscription(payloads[t][0], f"/floor/{t}", lambda _m: None, graph_qos,
                                        raw=True) for t in taken}
    readers = {t: sum(t in w[1] for w in wiring.values()) for t in published}
    ws = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, node.context.handle)
    handles = {t: s.handle for t, s in subs.items()}

    def take_all(timeout_ns: int) -> list[str]:
        """Wait once, take every ready message; the topics that delivered."""
        ws.clear_entities()
        for h in handles.values():
            ws.add_subscription(h)
        ws.wait(timeout_ns)
        got = []
        for t, h in handles.items():
            while h.take_message(payloads[t][0], True) is not None:
                got.append(t)
        return got

    while any(p.get_subscription_count() < readers[t] for t, p in pubs.items()) or \
            any(s.get_publisher_count() < 1 for s in subs.values()):
        time.sleep(0.01)  # do not take here: the first messages must stay queued
    if role == "observer" or not subs:
        while True:
            take_all(1_000_000_000)
    need = set(taken)  # a role fires once it holds one message of each topic it takes
    if role == "bridge":
        time.sleep(0.5)
        rtt = np.zeros(a.ticks, np.int64)
        for k in range(a.ticks):
            t0 = time.perf_counter_ns()
            for t in published:
                pubs[t].publish(payloads[t][1])
            while not take_all(200_000_000):
                pass
            rtt[k] = time.perf_counter_ns() - t0
        r = rtt[a.ticks // 10:] / 1e3
        print(f"sensors={a.sensors} state_readers={a.state_readers} observer={a.observer}: "
              f"{1e6 / r.mean():7.1f} ticks/s  tick median {np.median(r):6.0f} us "
              f"p99 {np.percentile(r, 99):6.0f} us", flush=True)
    else:
        have: set[str] = set()
        while True:
            have.update(take_all(1_000_000_000))
            if need <= have:
                have.clear()
                for t in published:
                    pubs[t].publish(payloads[t][1])
    node.destroy_node()
    rclpy.try_shutdown()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--observer", choices=("metrics", "gt", "none"), default="metrics")
    ap.add_argument("--sensors", type=int, choices=(4, 1), default=4)
    ap.add_argument("--state-readers", type=int, choices=(2, 1), default=2)
    ap.add_argument("--role", default="", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.role:
        node_proc(a.role, a)
        return
    roles = [r for r in ROLES if r != "observer" or a.observer != "none"]
    args = ["--ticks", str(a.ticks), "--observer", a.observer, "--sensors", str(a.sensors),
            "--state-readers", str(a.state_readers)]
    run_roles([[sys.executable, __file__, *args, "--role", r] for r in roles], timeout=180)


if __name__ == "__main__":
    main()
