"""One process of the 5-node lockstep prototype (dummy compute, real message types).

Usage: bench_lockstep_nodes.py ROLE STRATEGY OUTDIR [--sim-time] [--best-effort] [--ticks N]
ROLE: sim_bridge | state_estimator | cp_controller | zmp_admittance | footstep_planner.
STRATEGY: spin | spin_once | waitset | events.
Each process records wall times (CLOCK_MONOTONIC, shared by all processes) per tick and writes
OUTDIR/ROLE.npz on exit. Not collected by pytest (name does not match test_*.py).
"""

from __future__ import annotations

import os
import signal
import sys
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

now = time.monotonic_ns
MAXT = 200_000
STOP = False


def busy(us: float) -> None:
    end = time.perf_counter_ns() + int(us * 1000)
    while time.perf_counter_ns() < end:
        pass


def qos(reliable: bool, depth: int = 10, latched: bool = False) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def stamp(k: int) -> Time:
    ns = k * 1_000_000
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def tick_of(t: Time) -> int:
    return (t.sec * 1_000_000_000 + t.nanosec) // 1_000_000


def farray(names: list[str], values: list[float]) -> Float64MultiArray:
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label=",".join(names), size=len(values), stride=1)]
    m.data = values
    return m


class Bench(Node):
    def __init__(self, role: str, sim_time: bool, best_effort: bool) -> None:
        super().__init__(role, parameter_overrides=[Parameter("use_sim_time", value=sim_time)])
        self.t_in = np.zeros(MAXT, np.int64)   # input complete (last needed msg taken)
        self.t_out = np.zeros(MAXT, np.int64)  # publish start
        self.sensor_qos = qos(not best_effort)
        self.rel = qos(True)


class SimBridge(Bench):
    def __init__(self, *a: object, ticks: int = 4000) -> None:
        super().__init__("sim_bridge", *a)
        self.ticks = ticks
        self.p_clock = self.create_publisher(Clock, "/clock", self.sensor_qos)
        self.p_js = self.create_publisher(JointState, "/joint_states", self.sensor_qos)
        self.p_imu = self.create_publisher(Imu, "/imu_sensor_broadcaster/imu", self.sensor_qos)
        self.p_lf = self.create_publisher(WrenchStamped, "/left_foot_ft/wrench", self.sensor_qos)
        self.p_rf = self.create_publisher(WrenchStamped, "/right_foot_ft/wrench", self.sensor_qos)
        self.create_subscription(Float64MultiArray, "/joint_position_controller/commands",
                                 self.on_cmd, self.rel)
        self.js = JointState(name=[f"j{i}" for i in range(12)], position=[0.0] * 12,
                             velocity=[0.0] * 12, effort=[0.0] * 12)
        self.imu, self.lf, self.rf, self.clock = Imu(), WrenchStamped(), WrenchStamped(), Clock()
        self.k = -1
        self.timeouts = 0
        self.timer = None

    def ready(self) -> bool:
        pubs = [self.p_js, self.p_imu, self.p_lf, self.p_rf]
        return all(p.get_subscription_count() >= 1 for p in pubs) and \
            self.count_publishers("/joint_position_controller/commands") >= 1 and \
            self.count_subscribers("/cp_walking/state") >= 2 and \
            self.count_subscribers("/cp_walking/zmp_desired") >= 1

    def publish_tick(self, k: int) -> None:
        self.k = k
        self.t_out[k] = now()
        st = stamp(k)
        self.clock.clock = st
        self.p_clock.publish(self.clock)
        for m in (self.js, self.imu, self.lf, self.rf):
            m.header.stamp = st
        self.js.position[0] = float(k)
        self.p_js.publish(self.js)
        self.p_imu.publish(self.imu)
        self.p_lf.publish(self.lf)
        self.p_rf.publish(self.rf)
        self.deadline = time.monotonic() + 0.05

    def on_cmd(self, msg: Float64MultiArray) -> None:
        k = int(msg.data[0])
        if k != self.k:
            return
        self.t_in[k] = now()
        busy(30)  # physics step
        self.advance()

    def advance(self) -> None:
        global STOP
        if self.k + 1 >= self.ticks:
            STOP = True
            return
        self.publish_tick(self.k + 1)

    def check_timeout(self) -> None:
        if self.k >= 0 and time.monotonic() > self.deadline:
            self.timeouts += 1
            self.advance()


class StateEstimator(Bench):
    def __init__(self, *a: object) -> None:
        super().__init__("state_estimator", *a)
        self.got: dict[int, int] = {}
        for T, topic in [(JointState, "/joint_states"), (Imu, "/imu_sensor_broadcaster/imu"),
                         (WrenchStamped, "/left_foot_ft/wrench"),
                         (WrenchStamped, "/right_foot_ft/wrench")]:
            self.create_subscription(T, topic, self.on_sensor, self.sensor_qos)
        self.pub = self.create_publisher(Float64MultiArray, "/cp_walking/state", self.rel)
        self.names = ["tick"] + [f"s{i}" for i in range(29)]

    def on_sensor(self, msg: object) -> None:
        k = tick_of(msg.header.stamp)
        n = self.got.get(k, 0) + 1
        if n < 4:
            self.got[k] = n
            return
        self.got.pop(k, None)
        for old in [t for t in self.got if t < k]:
            del self.got[old]
        self.t_in[k] = now()
        busy(50)
        self.t_out[k] = now()
        self.pub.publish(farray(self.names, [float(k)] + [0.1] * 29))


class CpController(Bench):
    def __init__(self, *a: object) -> None:
        super().__init__("cp_controller", *a)
        self.create_subscription(Float64MultiArray, "/cp_walking/state", self.on_state, self.rel)
        self.pub = self.create_publisher(Float64MultiArray, "/cp_walking/zmp_desired", self.rel)
        self.names = ["tick"] + [f"z{i}" for i in range(9)]

    def on_state(self, msg: Float64MultiArray) -> None:
        k = int(msg.data[0])
        self.t_in[k] = now()
        busy(20)
        self.t_out[k] = now()
        self.pub.publish(farray(self.names, [float(k)] + [0.0] * 9))


class ZmpAdmittance(Bench):
    def __init__(self, *a: object) -> None:
        super().__init__("zmp_admittance", *a)
        self.state_k = -1
        self.zmp_k = -1
        self.create_subscription(Float64MultiArray, "/cp_walking/state", self.on_state, self.rel)
        self.create_subscription(Float64MultiArray, "/cp_walking/zmp_desired", self.on_zmp,
                                 self.rel)
        self.pub = self.create_publisher(Float64MultiArray, "/joint_position_controller/commands",
                                         self.rel)
        self.cmd = Float64MultiArray()

    def on_state(self, msg: Float64MultiArray) -> None:
        self.state_k = int(msg.data[0])
        self.step()

    def on_zmp(self, msg: Float64MultiArray) -> None:
        self.zmp_k = int(msg.data[0])
        self.step()

    def step(self) -> None:
        k = self.state_k
        if k < 0 or k != self.zmp_k:
            return
        self.t_in[k] = now()
        busy(80)
        self.t_out[k] = now()
        self.cmd.data = [float(k)] + [0.0] * 11
        self.pub.publish(self.cmd)


class Planner(Bench):
    def __init__(self, *a: object) -> None:
        super().__init__("footstep_planner", *a)
        self.pub = self.create_publisher(Float64MultiArray, "/cp_walking/footstep_plan",
                                         qos(True, 1, latched=True))
        self.pub.publish(farray(["x", "y"], [0.0, 0.0]))


ROLES = {"sim_bridge": SimBridge, "state_estimator": StateEstimator,
         "cp_controller": CpController, "zmp_admittance": ZmpAdmittance,
         "footstep_planner": Planner}


def lean_waitset(node: Node, on_idle: object, timeout_ns: int) -> None:
    """Block on the node's subscriptions with one reused rcl wait set; take and dispatch."""
    subs = list(node.subscriptions)
    if not subs:
        while not STOP:
            time.sleep(0.01)
        return
    ws = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, node.context.handle)
    handles = [(s.handle, s.handle.pointer, s.msg_type, s.callback) for s in subs]
    while not STOP:
        ws.clear_entities()
        for h, _, _, _ in handles:
            ws.add_subscription(h)
        ws.wait(timeout_ns)
        ready = ws.get_ready_entities("subscription")
        if not ready:
            on_idle()
            continue
        for h, ptr, mt, cb in handles:
            if ptr in ready:
                info = h.take_message(mt, False)
                if info is not None:
                    cb(info[0])
        on_idle()


def main() -> int:
    role, strategy, outdir = sys.argv[1:4]
    sim_time = "--sim-time" in sys.argv
    best_effort = "--best-effort" in sys.argv
    ticks = int(sys.argv[sys.argv.index("--ticks") + 1]) if "--ticks" in sys.argv else 4000

    def stop(*_: object) -> None:
        global STOP
        STOP = True

    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    kw = {"ticks": ticks} if role == "sim_bridge" else {}
    node = ROLES[role](sim_time, best_effort, **kw)
    if role == "sim_bridge":
        ex0 = rclpy.executors.SingleThreadedExecutor()
        ex0.add_node(node)
        t_end = time.monotonic() + 10.0
        while not node.ready() and time.monotonic() < t_end and not STOP:
            ex0.spin_once(timeout_sec=0.05)
        time.sleep(0.5)
        ex0.remove_node(node)
        ex0.shutdown()
        node.t_start = now()
        node.publish_tick(0)
        idle = node.check_timeout
    else:
        def idle() -> None:
            return None
    cpu0 = time.process_time()
    wall0 = time.monotonic()
    if strategy in ("spin", "spin_once", "events"):
        if strategy == "events":
            from rclpy.experimental import EventsExecutor
            ex = EventsExecutor()
        else:
            ex = rclpy.executors.SingleThreadedExecutor()
        ex.add_node(node)
        if role == "sim_bridge":
            node.create_timer(0.01, node.check_timeout)
        if strategy == "spin":
            import threading
            # Python signal handlers run only in the main thread, between bytecodes: spin()
            # blocks in rcl_wait, so it runs in a thread and the main thread watches STOP.
            th = threading.Thread(target=ex.spin, daemon=True)
            th.start()
            while not STOP:
                time.sleep(0.01)
            ex.shutdown(timeout_sec=1.0)
        else:
            while not STOP:
                ex.spin_once(timeout_sec=0.01)
                if role == "sim_bridge":
                    node.check_timeout()
    elif strategy == "waitset":
        lean_waitset(node, idle, 10_000_000)
    else:
        raise SystemExit(f"unknown strategy {strategy}")
    cpu = time.process_time() - cpu0
    wall = time.monotonic() - wall0
    extra = {}
    if role == "sim_bridge":
        extra = {"timeouts": node.timeouts, "k": node.k, "t_start": node.t_start,
                 "t_end": now()}
    np.savez(os.path.join(outdir, f"{role}.npz"), t_in=node.t_in, t_out=node.t_out,
             cpu=cpu, wall=wall, **extra)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
