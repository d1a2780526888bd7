"""Hostile client of a running cp_walking graph: bad messages on its topics, and an independent
check of the ground truth.

    python test/fault_injector.py --domain D --faults commands,wrench,future,joint_states,qos
        --every 20 --report OUT.json

On every ``--every``-th tick (seen on /clock, which the bridge publishes every 10th tick by
default; a multiple of 10 is exact) it publishes, with that tick's stamp or label:

* ``commands``: from a *volatile* reliable publisher (as ``ros2 topic pub`` and ros2_control
  clients), a wrong-length command and a partly-NaN one on /joint_position_controller/commands;
* ``wrench``: a NaN WrenchStamped on /left_foot_ft/wrench (stamped :data:`AHEAD` ticks on);
* ``future``: WrenchStamped stamped 500 and 100000 ticks ahead on /right_foot_ft/wrench;
* ``joint_states``: a JointState with 5 positions (stamped :data:`AHEAD` ticks on);
* ``qos``: (once) a best-effort publisher on the command topic, which the bridge's reliable
  subscription cannot match (the bridge must log it by name).

Forged input from this node (``fault_injector``, which is not one of the graph's publishers):

* ``labelled``: the real joint command (the zmp_admittance_controller's) of every N-th tick
  answered again with +0.05 rad, labelled with the same tick; ``unlabelled``: the same
  without a label (as ``ros2 topic pub`` sends);
* ``forged_plan``: (once, at tick 200) valid plans as revision 1, revision 4294967295 (walking
  backwards) and revision 0 (a different plan); ``big_plan``: (once) ten 10,000-step plans;
* ``push``: (every 500 ticks) a 1e7 N push and a 50 N one on sim/push;
* ``params``: (once, at tick 200, from a node ``param_prober``) the SetParameters of
  :data:`REFUSED_SETS`; ``live_param``: the live set :data:`LIVE_SET`. The results go to the
  report's ``param_sets``.

``--trusted NAME`` adds a second node of that name (for the launch's
``accept_commands_from`` / ``accept_pushes_from``): the ``commands`` faults come from it (a
source the bridge takes, so their contents are checked), with ``big_push`` it sends pushes
beyond the bridge's bounds (1e7 N; 10 N for 10 s), and with ``trusted_unlabelled`` a finite,
unlabelled command (all zeros), which in lockstep must answer no tick.

Independently of the launcher it records the ground truth (/sim/ground_truth: the newest tick
and whether the fallen flag was ever set) and the joint commands that are non-finite although
they do not come from it. On SIGINT/SIGTERM it writes the report JSON and exits 0.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import signal
import sys
import threading
from pathlib import Path

import rclpy
from cp_walking_msgs.msg import FootstepPlan as FootstepPlanMsg
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from cp_walking.core.model.robot_model import JOINT_NAMES
from cp_walking.core.sensors import TICK_NS
from cp_walking.core.state import GT
from cp_walking.ros import messages as M
from cp_walking.ros.cdr import decode_f64_array
from cp_walking.ros.loop import LeanLoop, LoopNode
from cp_walking.ros.qos import GRAPH_QOS, REVISIONS_QOS
from cp_walking.ros.stamps import ns_to_time

FAULTS = ("commands", "wrench", "future", "joint_states", "qos", "labelled", "unlabelled",
          "forged_plan", "big_plan", "push", "big_push", "trusted_unlabelled", "params",
          "live_param")
#: (once, at PLAN_TICK) the parameter sets of ``params``: each must be refused (read-only,
#: use_sim_time, live ones out of range)
REFUSED_SETS = (("cp_controller", "use_sim_time", False), ("cp_controller", "t_ech", 5.0),
                ("cp_controller", "fall_cp_distance", 5.0),
                ("zmp_admittance_controller", "k_f", 20.0),
                ("zmp_admittance_controller", "use_sim_time", False),
                ("sim_bridge", "command_timeout", 60.0), ("state_estimator", "dt", 0.002))
#: the set of ``live_param``: a live gain, taken at a tick boundary
LIVE_SET = ("cp_controller", "t_ech", 0.12)
#: tick (seen on /clock) of the one-off forged plans
PLAN_TICK = 200
PUSH_EVERY = 500  # [ticks] between forged pushes
AHEAD = 5  # [ticks] stamp of the sensor faults past the /clock tick they were triggered by
VOLATILE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
BEST_EFFORT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)


class Injector(LoopNode):
    def __init__(self, faults: set[str], every: int, trusted: LoopNode | None = None) -> None:
        super().__init__("fault_injector")
        self.faults, self.every = faults, every
        self.report = {"injected": dict.fromkeys(sorted(faults), 0), "gt_last_tick": -1,
                       "gt_fallen": False, "foreign_nonfinite_commands": 0}
        source = trusted or self  # where the malformed commands come from
        self.cmd_pub = source.create_publisher(Float64MultiArray, M.JOINT_COMMANDS, VOLATILE)
        self.forge_pub = self.create_publisher(Float64MultiArray, M.JOINT_COMMANDS, GRAPH_QOS)
        self.plan_pub = self.create_publisher(FootstepPlanMsg, M.FOOTSTEP_PLAN, REVISIONS_QOS)
        self.push_pub = self.create_publisher(WrenchStamped, M.PUSH, VOLATILE)
        self.trusted_push = None if trusted is None else trusted.create_publisher(
            WrenchStamped, M.PUSH, VOLATILE)
        self.left = self.create_publisher(WrenchStamped, M.WRENCH["left"], VOLATILE)
        self.right = self.create_publisher(WrenchStamped, M.WRENCH["right"], VOLATILE)
        self.js_pub = self.create_publisher(JointState, M.JOINT_STATES, VOLATILE)
        if "qos" in faults:
            self.be_pub = self.create_publisher(Float64MultiArray, M.JOINT_COMMANDS,
                                                BEST_EFFORT)
            self.report["injected"]["qos"] = 1
        # serialized and on the lean loop: the injector must not starve the graph it probes
        self.create_subscription(Clock, M.CLOCK, self._on_clock, VOLATILE)
        self.create_subscription(Float64MultiArray, M.GROUND_TRUTH, self._on_gt, GRAPH_QOS,
                                 raw=True)
        # the controller's own commands only (the guard drops ours and any other)
        self.guarded_subscription(Float64MultiArray, M.JOINT_COMMANDS, self._on_cmd, VOLATILE,
                                  ["zmp_admittance_controller"], "joint command")
        self._last = self._last_answered = -1
        self._planned = False
        self._setter: threading.Thread | None = None
        self._sets_due = threading.Event()
        sets = (REFUSED_SETS if "params" in faults else ()) \
            + ((LIVE_SET,) if "live_param" in faults else ())
        if sets:  # a service client needs an executor: its own node and thread
            self._setter = threading.Thread(target=self._set_parameters, args=(sets,),
                                            daemon=True)
            self._setter.start()

    def _on_gt(self, raw: bytes) -> None:
        _, data = decode_f64_array(raw)
        tick = round(data[0] / (TICK_NS * 1e-9))
        self.report["gt_last_tick"] = max(self.report["gt_last_tick"], tick)
        self.report["gt_fallen"] = bool(self.report["gt_fallen"] or data[GT["fallen"]] > 0.5)

    def _on_cmd(self, raw: bytes, _origin: object) -> None:
        labels, data = decode_f64_array(raw)
        if not all(math.isfinite(v) for v in data):
            self.report["foreign_nonfinite_commands"] += 1
            return
        tick = M.label_tick(labels)
        # the first command seen of each window of `every` ticks (every tick would starve this
        # 2-core machine: the graph, not the checks; a starved injector still answers some)
        if tick is None or tick // self.every <= self._last_answered // self.every:
            return
        self._last_answered = tick
        forged = [float(v) + 0.05 for v in data]
        inj = self.report["injected"]
        if "labelled" in self.faults and tick is not None:
            self.forge_pub.publish(M.command_msg(Float64MultiArray(), tick, forged))
            inj["labelled"] += 1
        if "unlabelled" in self.faults:
            self.forge_pub.publish(Float64MultiArray(data=forged))
            inj["unlabelled"] += 1

    def _set_parameters(self, sets: tuple[tuple[str, str, object], ...]) -> None:
        """SetParameters on the graph's nodes, as ``ros2 param set`` does; each result
        (node, name, value, successful, reason) goes to the report's ``param_sets``."""
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        node = Node("param_prober", context=self.context)
        ex = SingleThreadedExecutor(context=self.context)
        ex.add_node(node)
        out = self.report.setdefault("param_sets", [])
        try:
            # the services are discovered from the start (a real-time walk does not wait for
            # this injector), the sets sent once the clock passed PLAN_TICK
            clients = {}
            for target in dict.fromkeys(t for t, _, _ in sets):
                clients[target] = AsyncParameterClient(node, target)
                clients[target].wait_for_services(timeout_sec=30.0)
            while not self._sets_due.wait(0.05):
                if self.stop_requested:  # the walk ended before PLAN_TICK
                    return
            for target, name, value in sets:
                client = clients[target]
                if not client.services_are_ready():
                    out.append([target, name, value, None, "no parameter service"])
                    continue
                future = client.set_parameters([Parameter(name, value=value)])
                ex.spin_until_future_complete(future, timeout_sec=30.0)
                res = future.result()
                r = res.results[0] if res is not None else None
                out.append([target, name, value, None if r is None else r.successful,
                            "no answer" if r is None else r.reason])
        finally:
            ex.shutdown()
            node.destroy_node()

    def _forge_plans(self) -> None:
        """Plans from a node that is not the graph's planner or controller."""
        from cp_walking.core.params import CONFIG_DIR
        from cp_walking.core.plan.footsteps import load_plan

        paper = load_plan(CONFIG_DIR / "paper_plan.yaml")
        inj = self.report["injected"]
        if "forged_plan" in self.faults:
            back = dataclasses.replace(paper, steps=tuple(
                dataclasses.replace(st, x=-st.x) for st in paper.steps))
            for plan, revision in ((paper, 1), (back, 4294967295), (back, 0)):
                self.plan_pub.publish(M.plan_to_msg(plan, 0, revision))
                inj["forged_plan"] += 1
        if "big_plan" in self.faults:
            from cp_walking_msgs.msg import Footstep

            for revision in range(10):
                msg = M.plan_to_msg(paper, 0, revision)
                msg.steps = [Footstep(side=k % 2, x=0.1 * k, y=0.1 if k % 2 == 0 else -0.1,
                                      yaw=0.0, duration=0.8) for k in range(10_000)]
                self.plan_pub.publish(msg)
                inj["big_plan"] += 1

    def _push(self, pub: object, fy: float, frame: str) -> None:
        msg = WrenchStamped()
        msg.header.frame_id = frame
        msg.wrench.force.y = fy
        pub.publish(msg)  # type: ignore[attr-defined]

    def _command(self, tick: int, values: list[float]) -> None:
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=f"tick={tick}", size=len(values),
                                              stride=len(values))]
        msg.data = values
        self.cmd_pub.publish(msg)

    def _wrench(self, pub: object, tick: int, fz: float) -> None:
        msg = WrenchStamped()
        msg.header.stamp = ns_to_time(tick * TICK_NS)
        msg.wrench.force.z = fz
        pub.publish(msg)  # type: ignore[attr-defined]

    def _on_clock(self, msg: Clock) -> None:
        tick = (msg.clock.sec * 1_000_000_000 + msg.clock.nanosec) // TICK_NS
        # the first (newest: the loop conflates) tick seen of each window of `every` ticks
        if tick // self.every <= self._last // self.every:
            return
        pushing = tick // PUSH_EVERY > max(self._last, 0) // PUSH_EVERY
        self._last = tick
        inj = self.report["injected"]
        if tick >= PLAN_TICK and not self._planned:
            self._planned = True
            self._forge_plans()
            for fault, n in (("params", len(REFUSED_SETS)), ("live_param", 1)):
                if fault in self.faults:
                    inj[fault] += n
            self._sets_due.set()
        if pushing:  # the first tick seen of each PUSH_EVERY window but the first
            if "push" in self.faults:
                self._push(self.push_pub, 1e7, "pelvis:0.1")
                self._push(self.push_pub, 50.0, "pelvis:0.1")
                inj["push"] += 2
            if "big_push" in self.faults and self.trusted_push is not None:
                self._push(self.trusted_push, 1e7, "pelvis:0.1")
                self._push(self.trusted_push, 10.0, "pelvis:10.0")
                inj["big_push"] += 2
        if "commands" in self.faults:
            self._command(tick, [0.1] * 5)
            self._command(tick, [0.0] * 11 + [math.nan])
            inj["commands"] += 2
        if "trusted_unlabelled" in self.faults:
            self.cmd_pub.publish(Float64MultiArray(data=[0.0] * len(JOINT_NAMES)))
            inj["trusted_unlabelled"] += 1
        # sensor faults are stamped a few ticks ahead, so that they arrive before the real
        # message of their tick (a message of a completed tick is only late, not a fault)
        ahead = tick + AHEAD
        if "wrench" in self.faults:
            self._wrench(self.left, ahead, math.nan)
            inj["wrench"] += 1
        if "future" in self.faults:
            self._wrench(self.right, tick + 500, 250.0)
            self._wrench(self.right, tick + 100_000, 250.0)
            inj["future"] += 2
        if "joint_states" in self.faults:
            bad = JointState(name=list(JOINT_NAMES[:5]), position=[0.0] * 5,
                             velocity=[0.0] * 5)
            bad.header.stamp = ns_to_time(ahead * TICK_NS)
            self.js_pub.publish(bad)
            inj["joint_states"] += 1
        if "qos" in self.faults:
            self.be_pub.publish(Float64MultiArray(data=[0.0] * 12))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--faults", default=",".join(FAULTS))
    ap.add_argument("--every", type=int, default=20, help="inject on every N-th tick")
    ap.add_argument("--report", required=True)
    ap.add_argument("--trusted", default="", help="name of a second node (a source the "
                    "launch accepts commands and pushes from)")
    args = ap.parse_args()
    faults = set(args.faults.split(",")) if args.faults else set()
    unknown = faults - set(FAULTS)
    if unknown:
        print(f"unknown faults {sorted(unknown)}", file=sys.stderr)
        return 2
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    rclpy.init(domain_id=args.domain)
    trusted = LoopNode(args.trusted) if args.trusted else None
    node = Injector(faults, args.every, trusted)
    # conflated: a starved injector acts on the newest tick, not on a backlog of old ones
    loop = LeanLoop([node, *([trusted] if trusted else [])], timeout_sec=0.05, conflate=True)
    try:
        while not stop and rclpy.ok():
            loop.spin_once()
    finally:
        if node._setter is not None:
            node.request_stop()
            node._setter.join(timeout=10.0)
        Path(args.report).write_text(json.dumps(node.report, indent=1) + "\n")
        node.destroy_node()
        if trusted is not None:
            trusted.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
