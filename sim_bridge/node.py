"""``sim_bridge`` node: the MuJoCo biped behind a ros2_control-like interface at 1 kHz sim time.

Publishes per tick ``k`` (stamp ``k * TICK_NS`` ns): ``/clock``, ``/joint_states``,
``/imu_sensor_broadcaster/imu``, ``/left_foot_ft/wrench``, ``/right_foot_ft/wrench`` and the
ground truth ``/sim/ground_truth`` (evaluation only); takes
``/joint_position_controller/commands``.

Modes: ``lockstep`` (default, deterministic) steps when the command answering tick ``k``
(``layout.dim[0].label == "tick=k"``) arrived, or after ``command_timeout`` wall seconds
(counted, the last valid command is held); ``realtime`` steps on a wall-clock period of
``1/rate`` and applies commands as they arrive (achieved rate and sensor->command latency
reported at exit). A command of the wrong length or holding NaN/inf is logged and rejected (the
last valid command is held); an all-NaN command means "no command" (ros2_control).

Pushes (:mod:`sim_bridge.disturbance`): the ``pushes`` parameter's from tick 0 on (as
``run_walk(pushes=...)``: lockstep with the same pushes is bit-identical), and live ones from
``sim/push`` (WrenchStamped, force in world; ``header.frame_id`` "" | "BODY" | "BODY:DURATION_S"
| ":DURATION_S", else ``push_duration``), acting from the tick that is waiting for its step on.
The force acting on tick k's step is published as ``sim/push_applied`` (stamp k, frame_id the
body) on the ticks a push acts.

The initial state equals ``run_walk``'s: ``initial_configuration(robot, plan)``. The sensors
are those of :mod:`sim_bridge.sensor_model` (quantised, noisy, offset, one tick of delay), as
in ``run_walk``.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from cp_walking.core.control_rate import control_period, is_control_tick, sensor_period
from cp_walking.core.errors import InputError, ParameterError
from cp_walking.core.pipeline import initial_configuration
from cp_walking.core.plan.footsteps import FootstepPlan
from cp_walking.core.sensors import TICK_NS, stamp_to_seconds
from cp_walking.core.state import GT
from cp_walking.ros.cdr import decode_f64_array
from cp_walking.ros.errors import CdrError
from cp_walking.ros.messages import (
    CLOCK,
    GROUND_TRUTH,
    GROUND_TRUTH_LAYOUT,
    IMU,
    JOINT_COMMANDS,
    JOINT_STATES,
    PUSH,
    PUSH_APPLIED,
    WRENCH,
    RawSensorMessages,
    joint_order,
    label_tick,
)
from cp_walking.ros.node_params import check_graph
from cp_walking.ros.nodes.graph_node import GraphNode
from cp_walking.ros.origin import Origin
from cp_walking.ros.process import run_node
from cp_walking.ros.qos import COMMAND_QOS, GRAPH_QOS, SENSOR_PUB_QOS
from cp_walking.ros.stamps import ns_to_time
from sim_bridge.chain_watch import ChainWatch
from sim_bridge.command_extrapolation import CommandHistory
from sim_bridge.config import LOCKSTEP, REALTIME, SIM_BRIDGE_PARAMS
from sim_bridge.disturbance import (
    DEFAULT_BODY,
    Push,
    PushError,
    PushSchedule,
    TickPush,
    parse_push,
    push_limit_problem,
    resolve_push,
)
from sim_bridge.physics import simulated_robot
from sim_bridge.sensor_frame import read_sensor_frame
from sim_bridge.sensor_model import SensorModel, SensorModelConfig

#: the node whose joint commands the bridge takes (besides ``accept_commands_from``)
COMMAND_SOURCE = "zmp_admittance_controller"
MATCH_WAIT_S = 2.0  # [s] most the bridge waits for discovered subscribers to match
SILENCE_TICKS = 50  # real time: ticks without a valid command before the bridge says so
#: [ns] lockstep: a tick still unanswered after this long has its sensor messages published
#: again (a subscriber that matched after they went out, a lost sample; the estimator ignores
#: a repeat); the command timeout still bounds the wait
RESEND_NS = 100_000_000



class SimBridgeNode(GraphNode):
    """Owns :class:`BipedSim`; publishes the sensors of tick k, steps on its command."""

    drives_loop = True
    #: every queued command is taken and checked: conflating to the newest would let a bad
    #: command that arrived last discard the tick's real one
    conflatable = False

    def __init__(self) -> None:
        super().__init__("sim_bridge", SIM_BRIDGE_PARAMS)
        p = self.params
        check_graph({"sim_bridge": p})  # joints, rate, model error
        self._cmd_order = joint_order(p["joints"], self.robot.joints)  # q = data[order]
        self.sim = simulated_robot(p, self.robot)
        self.pushes = PushSchedule(self._param_pushes())
        self._push_msg = WrenchStamped()
        self.k = 0
        #: the valid commands (ticks of their labels, or of their arrival); None until the plan
        self.commands: CommandHistory | None = None
        self.answered = False
        self.fallen = False
        self.stats = {"mode": p["mode"], "ticks": 0, "timeouts": 0, "stale": 0, "rejected": 0,
                      "unlabelled": 0, "overruns": 0, "extrapolated": 0, "resent": 0}
        self._lat: list[int] = []
        self._last_cmd_tick = -1
        self._last_answer_k = -1  # tick at which the last valid command arrived
        self._silent_since: int | None = None  # real time: tick since which none arrived
        self.fell_at: int | None = None  # the tick at which the ground truth says fallen
        self._t_pub = np.zeros(1 << 16, dtype=np.int64)
        self._gt = np.zeros(len(GROUND_TRUTH_LAYOUT.names))
        self._gt_enc = GROUND_TRUTH_LAYOUT.encoder()
        self._clock_every = max(1, int(round(p["rate"] / p["clock_rate"])))
        self._clock_msg = Clock()  # (not _clock: that is rclpy's Node clock)

    def on_plan(self, plan: FootstepPlan) -> None:
        q0 = initial_configuration(self.robot_model, plan)
        self.sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0), plan.initial_height)
        # lockstep steps on the tick's own command, or holds it on a timeout: no extrapolation,
        # unless the control runs slower than the physics (then as in real time, in between)
        self._period = control_period(self.params["control_rate"], "sim_bridge")
        self._sensor_period = sensor_period(self.params["sensor_rate"],
                                            self.params["control_rate"])
        self.commands = CommandHistory(q0[7:].copy(), self.params["command_extrapolation"]
                                       if self.params["mode"] == REALTIME or self._period > 1
                                       else 0)
        self.sensors = SensorModel(SensorModelConfig.from_params(self.params))
        self.msgs = RawSensorMessages(self.robot.joints,
                                      {s: f.ft_site for s, f in self.robot.feet.items()})
        self.p_clock = self.create_publisher(Clock, CLOCK, SENSOR_PUB_QOS)
        self.p_js = self.create_publisher(JointState, JOINT_STATES, SENSOR_PUB_QOS)
        self.p_imu = self.create_publisher(Imu, IMU, SENSOR_PUB_QOS)
        self.p_ft = {s: self.create_publisher(WrenchStamped, t, SENSOR_PUB_QOS)
                     for s, t in WRENCH.items()}
        self.p_gt = self.create_publisher(Float64MultiArray, GROUND_TRUTH, GRAPH_QOS)
        # control inputs: only from this graph's own publishers and the sources named
        self.sub_cmd = self.guarded_subscription(
            Float64MultiArray, JOINT_COMMANDS, self._on_command, COMMAND_QOS,
            [COMMAND_SOURCE, *self.params["accept_commands_from"]], "joint command")
        self.cmd_guard = self.origin_guards[self.sub_cmd]
        self.p_push = self.create_publisher(WrenchStamped, PUSH_APPLIED, GRAPH_QOS)
        self.sub_push = self.guarded_subscription(
            WrenchStamped, PUSH, self._on_push_raw, COMMAND_QOS,
            self.params["accept_pushes_from"], "push")
        self.push_guard = self.origin_guards[self.sub_push]

    # --- pushes -----------------------------------------------------------------------------
    def _param_pushes(self) -> list[TickPush]:
        """The ``pushes`` parameter's pushes by tick; ParameterError naming the bad one (a
        gait phase is not resolvable here: the launcher resolves them to times)."""
        out = []
        dt = self.sim.timestep
        for spec in self.params["pushes"]:
            if not spec.strip():
                continue
            try:
                push = parse_push(spec)
                if push.at_time is None:
                    raise PushError(f"push {spec!r}: the bridge takes sim times only (a gait "
                                    "phase is resolved by cp-walking launch --push / --push-file)")
                tp = resolve_push(push, dt)
                self.sim.body_id(tp.body)
                problem = push_limit_problem(tp, dt, self.params["max_push_force"],
                                             self.params["max_push_duration"])
                if problem is not None:
                    raise PushError(f"push {spec!r}: {problem}")
            except (PushError, InputError) as exc:
                raise ParameterError(f"node 'sim_bridge': parameter 'pushes': {exc}") from None
            out.append(tp)
        return out

    def _on_push_raw(self, raw: bytes, origin: Origin) -> None:
        """A live push from a node of ``accept_pushes_from`` (anyone else's is dropped unparsed
        by the origin check): parsed, then :meth:`_on_push`."""
        from rclpy.serialization import deserialize_message

        self._on_push(deserialize_message(raw, WrenchStamped), origin)

    def _on_push(self, msg: WrenchStamped, origin: Origin | None = None) -> None:
        """A live push: force [N, world] on the body of ``header.frame_id`` for its duration
        (or ``push_duration``), acting from the current tick's step on. It is checked as a
        push of the parameter or the CLI is (:class:`~sim_bridge.disturbance.Push`,
        :func:`~sim_bridge.disturbance.resolve_push`): a non-finite force, a torque, an unknown
        body or a bad duration is rejected, logged by name and counted; one beyond
        ``max_push_force`` or ``max_push_duration`` is rejected, counted and logged once per
        publisher."""
        frame = msg.header.frame_id.strip()
        body, _, dur_s = frame.partition(":")
        f, tq = msg.wrench.force, msg.wrench.torque
        try:
            if tq.x or tq.y or tq.z:
                raise PushError(f"torque ({tq.x}, {tq.y}, {tq.z}) is not supported (must be 0)")
            try:
                duration = float(dur_s) if dur_s.strip() else float(self.params["push_duration"])
            except ValueError:
                raise PushError(f"duration {dur_s!r} of frame_id {frame!r} is not a number [s] "
                                "(frame_id BODY:DURATION_S)") from None
            push = Push((f.x, f.y, f.z), duration, at_time=0.0, body=body.strip() or DEFAULT_BODY)
            tp = replace(resolve_push(push, self.sim.timestep), start=self.k)
            PushSchedule([tp]).check_bodies(self.sim)
        except PushError as exc:
            self.stats["pushes_rejected"] = self.stats.get("pushes_rejected", 0) + 1
            self.get_logger().error(f"push on {PUSH} rejected: frame_id {frame!r}: {exc}",
                                    throttle_duration_sec=1.0)
            return
        problem = push_limit_problem(tp, self.sim.timestep, self.params["max_push_force"],
                                     self.params["max_push_duration"])
        if problem is not None:
            self.stats["pushes_rejected"] = self.stats.get("pushes_rejected", 0) + 1
            key = problem.split(" ", 1)[0]  # force / duration: logged once per publisher each
            if origin is not None:
                self.push_guard.refuse(origin, f"push beyond its bound ({key}); first: "
                                       f"{problem}")
            return
        self.pushes.add(tp)
        self.stats["pushes_live"] = self.stats.get("pushes_live", 0) + 1
        self.get_logger().info(f"push {tp.force} N on {tp.body} acts on ticks [{tp.start}, "
                               f"{tp.end}) ({duration} s)")

    # --- commands -------------------------------------------------------------------------
    def _on_command(self, raw: bytes, origin: Origin) -> None:
        """Take a command only once it is usable. Only this namespace's
        zmp_admittance_controller and the nodes of ``accept_commands_from`` get here (the
        origin check drops anyone else's unparsed). A malformed, wrong-length, partly
        non-finite or future command is rejected (counted, logged) and never stands in for the
        tick's answer, so the real command arriving after it still counts; in lockstep an
        unlabelled one (no ``tick=k``) answers no tick (counted, logged once per publisher);
        an all-NaN command means "no command" (ros2_control) and answers nothing."""
        log = self.get_logger()
        try:
            labels, values = decode_f64_array(raw)
        except CdrError as exc:
            self.stats["rejected"] += 1
            log.error(f"malformed command rejected: {exc}", throttle_duration_sec=1.0)
            return
        tick = label_tick(labels)
        if tick is not None and tick > self.k:  # its sensors are not even published yet
            self.stats["rejected"] += 1
            log.error(f"command for future tick {tick} rejected (now {self.k})",
                      throttle_duration_sec=1.0)
            return
        data = np.array(values, dtype=float)
        if data.shape != (len(self.robot.joints),):
            self.stats["rejected"] += 1
            log.error(f"command for tick {tick} rejected: {data.size} values, expected "
                      f"{len(self.robot.joints)} (parameter 'joints'); holding the last valid "
                      "command", throttle_duration_sec=1.0)
            return
        if np.all(np.isnan(data)):
            return  # ros2_control: all-NaN = no command; hold
        if not np.all(np.isfinite(data)):
            self.stats["rejected"] += 1
            bad = [self.params["joints"][i] for i in np.flatnonzero(~np.isfinite(data))]
            log.error(f"command for tick {tick} rejected: non-finite value(s) for {bad}; "
                      "holding the last valid command", throttle_duration_sec=1.0)
            return
        lockstep = self.params["mode"] == LOCKSTEP
        if tick is None and lockstep:
            self.stats["unlabelled"] += 1
            self.cmd_guard.refuse(origin, "an unlabelled command (no 'tick=k' label) answers "
                                  "no lockstep tick")
            return
        if tick is not None and (tick != self.k if lockstep else tick <= self._last_cmd_tick):
            self.stats["stale"] += 1
            return
        if tick is not None:
            self._last_cmd_tick = tick
            self._lat.append(time.monotonic_ns() - int(self._t_pub[tick % len(self._t_pub)]))
        if self._silent_since is not None:
            log.info(f"joint commands resumed at tick {self.k} after "
                     f"{self.k - self._silent_since} ticks without one")
            self._silent_since = None
        self._last_answer_k = self.k
        self.answered = True
        assert self.commands is not None
        self.commands.push(data[self._cmd_order], self.k if tick is None else tick)

    # --- one tick ---------------------------------------------------------------------------
    def _publish_tick(self) -> None:
        k, sim = self.k, self.sim
        t = stamp_to_seconds(k * TICK_NS)
        frame = self.sensors.measure(read_sensor_frame(sim, t))  # sampled every tick
        if not self.fallen and sim.has_fallen(self.params["fall_height"]):
            self.fallen, self.fell_at = True, k
            self.stats["fell_at_tick"] = k
        if k % self._clock_every == 0:
            self._clock_msg.clock = ns_to_time(k * TICK_NS)
            self.p_clock.publish(self._clock_msg)
        if not is_control_tick(k, self._sensor_period) and self.fell_at != k:
            return  # broadcast at sensor_rate (the tick of a fall is always published)
        self._tick_msgs = self.msgs.fill(k, frame, sim.joint_efforts())
        self._t_pub[k % len(self._t_pub)] = time.monotonic_ns()
        self._send_sensors()
        pos, quat = sim.base_pose()
        gt = self._gt
        gt[0] = t
        gt[1:4] = sim.true_com()
        gt[4:7] = sim.true_com_velocity()
        gt[7:10] = pos
        gt[10:14] = quat
        gt[GT["fallen"]] = float(self.fallen)
        gt[GT["sole_tilt"]], gt[GT["sole_edge"]] = sim.sole_contact_truth()
        self.p_gt.publish(GROUND_TRUTH_LAYOUT.pack_raw(gt, self._gt_enc))

    def _send_sensors(self) -> None:
        """Publish the sensor messages of the current tick (again, when re-sent)."""
        js, imu, lw, rw = self._tick_msgs
        self.p_js.publish(js)
        self.p_imu.publish(imu)
        self.p_ft["left"].publish(lw)
        self.p_ft["right"].publish(rw)

    def _step(self) -> None:
        assert self.commands is not None
        q = self.commands.setpoint(self.k)
        self.stats["extrapolated"] += int(q is not self.commands.last)
        for body, f in self.pushes.apply(self.sim, self.k).items():  # ground truth of pushes
            m = self._push_msg
            m.header.stamp = ns_to_time(self.k * TICK_NS)
            m.header.frame_id = body
            m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = f
            self.p_push.publish(m)
        self.sim.step(q)
        self.k += 1
        self.stats["ticks"] = self.k
        self.answered = False

    def _connected(self) -> bool:
        pubs = (self.p_js, self.p_imu, *self.p_ft.values())
        return all(p.get_subscription_count() >= 1 for p in pubs) \
            and self.sub_cmd.get_publisher_count() >= 1 \
            and bool(self.cmd_guard.allowed_publishers()) \
            and self._observers_present()

    def _observers_present(self) -> bool:
        """Every node of the ``observers`` parameter subscribes to the ground truth."""
        want = [o for o in self.params["observers"] if o]
        if not want:
            return True
        have = {i.node_name for i in self.get_subscriptions_info_by_topic(GROUND_TRUTH)}
        return all(o in have for o in want)

    def _unmatched(self) -> list[str]:
        """Topics of our publishers with a subscriber the graph knows but our writer has not
        matched yet. A reader matched after tick 0 is a late joiner, and Fast DDS can leave a
        late-joining reliable reader without data until a heartbeat (eProsima/Fast-DDS#3822):
        a recorder then misses samples."""
        pubs = (self.p_clock, self.p_js, self.p_imu, *self.p_ft.values(), self.p_gt)
        return [p.topic_name for p in pubs
                if p.get_subscription_count() < self.count_subscribers(p.topic_name)]

    def run(self) -> None:
        lean = self.lean
        while not self.stop_requested and self.context.ok() and (
                self.commands is None or not self._connected()):
            lean.spin_once(50_000_000)
        # every subscriber discovered so far matched (at most MATCH_WAIT_S: an incompatible
        # subscriber never matches and must not block the start)
        end = time.monotonic() + MATCH_WAIT_S
        unmatched: list[str] = []
        while not self.stop_requested and self.context.ok():
            unmatched = self._unmatched()
            if not unmatched or time.monotonic() >= end:
                break
            lean.spin_once(10_000_000)
        if self.stop_requested or not self.context.ok():
            return
        if unmatched:
            self.get_logger().warning(f"starting with unmatched subscribers on {unmatched} "
                                      "(incompatible QoS?)")
        self.get_logger().info(f"graph connected; starting in {self.params['mode']} mode")
        t0, cpu0 = time.monotonic_ns(), time.thread_time_ns()
        try:
            if self.params["mode"] == LOCKSTEP:
                self._run_lockstep()
            else:
                self._run_realtime()
        finally:
            self._report(time.monotonic_ns() - t0, time.thread_time_ns() - cpu0)
        while not self.stop_requested and self.context.ok():  # max_ticks reached: idle
            lean.spin_once(50_000_000)

    def _finished(self) -> bool:
        """``max_ticks`` ticks have been stepped, or the robot fell (``stop_on_fall``): the
        tick of the fall was published, nothing is stepped after it."""
        if self.fell_at is not None and self.params["stop_on_fall"]:
            self.get_logger().warning(f"the robot fell at tick {self.fell_at} (ground truth): "
                                      "simulation stopped")
            return True
        return 0 < self.params["max_ticks"] <= self.k

    def _run_lockstep(self) -> None:
        p, lean, log = self.params, self.lean, self.get_logger()
        self._publish_tick()
        if self._finished():
            return
        deadline = time.monotonic_ns() + int(p["startup_timeout"] * 1e9)
        resend = time.monotonic_ns() + RESEND_NS
        timeout_ns = int(p["command_timeout"] * 1e9)
        while not self.stop_requested and self.context.ok():
            now = time.monotonic_ns()
            if not self.answered and not is_control_tick(self.k, self._period):
                self.answered = True  # no command is due between control ticks
            if not self.answered and now < deadline:
                if now >= resend:  # a sensor message lost, or a subscriber matched late
                    self._send_sensors()
                    self.stats["resent"] += 1
                    resend = now + RESEND_NS
                lean.wait(min(deadline, resend) - now)
                continue
            if not self.answered:
                self.stats["timeouts"] += 1
                log.warning(f"no command for tick {self.k} within the timeout: holding the "
                            f"last command ({self.stats['timeouts']} timeouts)",
                            throttle_duration_sec=1.0)
            self._step()
            if 0 < p["max_ticks"] <= self.k:
                self._finished()
                return
            self._publish_tick()
            if self._finished():
                return
            deadline = time.monotonic_ns() + timeout_ns
            resend = time.monotonic_ns() + RESEND_NS

    def _run_realtime(self) -> None:
        """Wall-clock loop on absolute deadlines ``t0 + k * period`` (no rclpy timer).

        Records each tick's start for the period jitter and counts control ticks stepped
        without a command answering them (late or dropped commands). A tick that ends more than
        a period late is an overrun; the ticks after it run back to back until the loop is on
        its deadlines again, so the average rate stays ``rate`` (a scheduler hiccup costs no
        sim time), unless it is more than ``catch_up`` s behind: then the deadlines restart
        from now (a resync, counted)."""
        assert self.commands is not None  # run() starts the loop once the plan is there
        lean = self.lean
        period = int(round(1e9 / self.params["rate"]))
        catch_up = int(self.params["catch_up"] * 1e9)
        self.stats["resyncs"] = 0
        starts = self._starts = np.zeros(1 << 20, dtype=np.int64)
        chain = self.chain_watch = ChainWatch(self)
        lean.rebuild()
        t_next = time.monotonic_ns()
        while not self.stop_requested and self.context.ok():
            if self.k < len(starts):
                starts[self.k] = time.monotonic_ns()
            self._publish_tick()
            if self.fell_at is not None and self._finished():
                return
            t_next += period
            if time.monotonic_ns() >= t_next:  # catching up: take what arrived, no wait
                lean.spin_once(0)
            while (now := time.monotonic_ns()) < t_next and not self.stop_requested:
                lean.spin_once(t_next - now)
            if self._last_cmd_tick != self.k and is_control_tick(self.k, self._period):
                self.stats["unanswered"] = self.stats.get("unanswered", 0) + 1
            if self._silent_since is None and self.k - self._last_answer_k >= SILENCE_TICKS:
                self._silent_since = self._last_answer_k + 1
                self.get_logger().warning(
                    f"no joint command since tick {self._last_answer_k} ({SILENCE_TICKS} "
                    f"ticks): {'extrapolating, then ' if self.commands.max_ticks else ''}"
                    "holding the last one")
            if self._silent_since is not None and (
                    stall := chain.check(self.k, self._last_cmd_tick)) is not None:
                self.get_logger().error(
                    f"node '{stall[0]}' has answered nothing since tick {stall[1]} ({stall[2]} "
                    f"ticks behind its input; the bridge is at tick {self.k}): stalled")
            self._step()
            if 0 < self.params["max_ticks"] <= self.k:
                return
            late = time.monotonic_ns() - t_next
            if late > period:  # this tick ended more than a period late
                self.stats["overruns"] += 1
                if late > catch_up:  # too far behind to catch up: new deadlines from now
                    self.stats["resyncs"] += 1
                    t_next = time.monotonic_ns()

    def _report(self, wall_ns: int, cpu_ns: int) -> None:
        s = self.stats
        s["wall_s"] = wall_ns * 1e-9
        # CPU of the loop thread per tick (in a container: the nodes it serves included)
        s["loop_cpu_us_per_tick"] = cpu_ns * 1e-3 / self.k if self.k else None
        s["sim_time_s"] = self.k * TICK_NS * 1e-9
        s["rate_hz"] = self.k / s["wall_s"] if wall_ns > 0 else 0.0
        s["real_time_factor"] = s["sim_time_s"] / s["wall_s"] if wall_ns > 0 else 0.0
        lat = np.array(self._lat[1:], dtype=float) * 1e-6  # ms; the first one includes startup
        #: messages the origin checks and bounds dropped, per input and publisher
        s["foreign"] = {g.topic: g.summary() for g in self.origin_guards.values()
                        if g.summary()}
        chain = getattr(self, "chain_watch", None)  # real time: the nodes found stalled
        if chain is not None and chain.watch.stalled:
            s["stalled_nodes"] = chain.watch.stalled
        s["latency_median_ms"] = float(np.median(lat)) if lat.size else None
        s["latency_p99_ms"] = float(np.percentile(lat, 99)) if lat.size else None
        starts = getattr(self, "_starts", None)
        if starts is not None and self.k > 2:
            dev = np.abs(np.diff(starts[1:min(self.k, len(starts))]) * 1e-3
                         - 1e6 / self.params["rate"])  # us
            s["period_jitter_us_p99"] = float(np.percentile(dev, 99))
            s["period_jitter_us_median"] = float(np.median(dev))
            s["latency_samples"] = int(lat.size)
        self.get_logger().info("run statistics: " + json.dumps(s))
        if self.params["stats_file"]:  # atomically: a launcher may be polling for it
            out = Path(self.params["stats_file"])
            tmp = out.with_name(out.name + ".tmp")
            tmp.write_text(json.dumps(s, indent=2) + "\n")
            tmp.replace(out)


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking sim_bridge --ros-args --params-file config/cp_walking.yaml``."""
    run_node(SimBridgeNode, args)


if __name__ == "__main__":
    main()
