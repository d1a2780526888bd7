"""Node tests on real processes over DDS (own ROS_DOMAIN_ID, localhost, everything killed):
startup parameter validation, bad input on each subscribed topic, the bridge's command
handling (wrong length, NaN, all-NaN, timeout hold, real-time extrapolation)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cp_walking.app.launch.graph import executable
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE
from cp_walking.core.state import GT

pytestmark = pytest.mark.slow  # ROS processes, a graph or full walks: not in the fast tier

DOMAIN = 20 + os.getpid() % 20
PAPER = CONFIG_DIR / "paper_plan.yaml"


def _env() -> dict[str, str]:
    return dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def _start(name: str, log: Path, *ros: str) -> subprocess.Popen:
    cmd = [*executable(name), "--ros-args", "--params-file", str(DEFAULT_PARAMS_FILE), *ros]
    return subprocess.Popen(cmd, env=_env(), stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(*procs: subprocess.Popen) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    for p in procs:
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


@pytest.mark.parametrize(("node", "override", "phrase"), [
    ("cp_controller", "t_ech:=5.0", "'t_ech'"),
    ("cp_controller", "controller:=foo", "must be one of"),
    ("sim_bridge", "rate:=1000", "'rate'"),
    ("zmp_admittance_controller", "joints:=[a,b]", "'joints'"),
    ("zmp_admittance_controller", "ik_solver:=analytic", "must be one of"),
    ("footstep_planner", "plan_file:=/nonexistent.yaml", "'plan_file'"),
    ("state_estimator", "tilt_correction_time:=-1.0", "'tilt_correction_time'"),
    ("state_estimator", "ft_rezero:=1.0", "'ft_rezero'"),
    ("cp_controller", "min_double_support:=0.5", "'min_double_support'"),
    ("zmp_admittance_controller", "zmp_model:=extended", "must be one of"),
    ("zmp_admittance_controller", "k_f:=0.0", "'k_f'"),
    ("sim_bridge", "encoder_bits:=4", "'encoder_bits'"),
    ("sim_bridge", "ft_force_noise:=-1.0", "'ft_force_noise'"),
    ("sim_bridge", "imu_tilt_accuracy:=1", "'imu_tilt_accuracy'"),
    ("sim_bridge", "model_mass_scale:=3.0", "'model_mass_scale'"),
    ("sim_bridge", "model_com_offset:=[0.1,0.0,0.0]", "'model_com_offset'"),
])
def test_bad_parameter_exits_2_naming_it(node: str, override: str, phrase: str) -> None:
    cmd = [*executable(node), "--ros-args", "--params-file", str(DEFAULT_PARAMS_FILE),
           "-p", override]
    out = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=30)
    assert out.returncode == 2, out.stderr
    assert phrase in out.stderr


def test_recorder_refuses_an_unknown_writer_naming_it(tmp_path: Path) -> None:
    from cp_walking.app.launch.record import recorder_executable

    cmd = [*recorder_executable(), "--ros-args", "-p", f"output:={tmp_path / 'bag'}",
           "-p", "writer:=disk"]
    out = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=30)
    assert out.returncode == 2, out.stderr
    assert "'writer'" in out.stderr and "must be one of" in out.stderr
    assert not (tmp_path / "bag").exists()  # refused before the bag folder is made


class _Probe:
    """rclpy test node in this process (own context)."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.node import Node

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=DOMAIN)
        self.node = Node("test_probe", context=self.ctx)
        from rclpy.executors import SingleThreadedExecutor

        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self._named: dict[str, Any] = {}

    def named(self, name: str) -> Any:
        """A second node of this probe named as one of the graph's (``footstep_planner``,
        ``zmp_admittance_controller``): the nodes take their control inputs only from those
        (origin checks, :mod:`cp_walking.ros.origin`)."""
        if name not in self._named:
            from rclpy.node import Node

            self._named[name] = Node(name, context=self.ctx)
            self.ex.add_node(self._named[name])
        return self._named[name]

    def spin_until(self, cond, timeout: float) -> bool:  # noqa: ANN001
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.01)
        return cond()

    def close(self) -> None:
        self.ex.shutdown()
        for node in (self.node, *self._named.values()):
            node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def _controller_side(probe: _Probe) -> tuple[list, list, object]:
    """What the bridge waits for before it steps: readers of its four sensor topics and of the
    ground truth, and a command publisher. Returns (joint states, ground truth, publisher)."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray

    from cp_walking.ros import messages as M
    from cp_walking.ros.qos import GRAPH_QOS, SENSOR_QOS

    n = probe.node
    joint_states: list = []
    truth: list = []
    n.create_subscription(JointState, M.JOINT_STATES, joint_states.append, SENSOR_QOS)
    n.create_subscription(Imu, M.IMU, lambda m: None, SENSOR_QOS)
    for t in M.WRENCH.values():
        n.create_subscription(WrenchStamped, t, lambda m: None, SENSOR_QOS)
    n.create_subscription(Float64MultiArray, M.GROUND_TRUTH, truth.append, GRAPH_QOS)
    controller = probe.named("zmp_admittance_controller")  # the bridge's command source
    return joint_states, truth, controller.create_publisher(Float64MultiArray,
                                                            M.JOINT_COMMANDS, GRAPH_QOS)


def _plan_pub(probe: _Probe):  # noqa: ANN202
    from cp_walking_msgs.msg import FootstepPlan

    from cp_walking.ros.messages import FOOTSTEP_PLAN
    from cp_walking.ros.qos import LATCHED_QOS

    return probe.named("footstep_planner").create_publisher(FootstepPlan, FOOTSTEP_PLAN,
                                                            LATCHED_QOS)


def test_estimator_and_admittance_reject_bad_input_and_keep_running(tmp_path: Path) -> None:
    from cp_walking_msgs.msg import CpState
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray

    from cp_walking.core.model.robot_model import RobotModel
    from cp_walking.core.pipeline import initial_configuration
    from cp_walking.core.plan.footsteps import load_plan
    from cp_walking.ros import messages as M
    from cp_walking.ros.qos import GRAPH_QOS, SENSOR_QOS
    from sim_bridge.physics import JOINT_NAMES, BipedSim
    from sim_bridge.sensor_frame import read_sensor_frame

    est_log, adm_log = tmp_path / "est.log", tmp_path / "adm.log"
    est = _start("state_estimator", est_log)
    adm = _start("zmp_admittance_controller", adm_log)
    probe = _Probe()
    try:
        n = probe.node
        plan_pub = _plan_pub(probe)
        states: list = []
        commands: list = []
        n.create_subscription(CpState, M.STATE, states.append, GRAPH_QOS)
        n.create_subscription(Float64MultiArray, M.JOINT_COMMANDS, commands.append, GRAPH_QOS)
        pubs = {"js": n.create_publisher(JointState, M.JOINT_STATES, SENSOR_QOS),
                "imu": n.create_publisher(Imu, M.IMU, SENSOR_QOS),
                "left": n.create_publisher(WrenchStamped, M.WRENCH["left"], SENSOR_QOS),
                "right": n.create_publisher(WrenchStamped, M.WRENCH["right"], SENSOR_QOS)}
        state_pub = n.create_publisher(CpState, M.STATE, GRAPH_QOS)
        # 1. malformed plan (an unknown side code): logged, nodes keep waiting
        plan = load_plan(PAPER)
        bad_plan = M.plan_to_msg(plan)
        bad_plan.steps[1].side = 7
        plan_pub.publish(bad_plan)
        assert probe.spin_until(lambda: "malformed footstep plan" in est_log.read_text()
                                and "malformed footstep plan" in adm_log.read_text(), 20)
        assert "step 1 field 'side'" in est_log.read_text()
        plan_pub.publish(M.plan_to_msg(plan))
        assert probe.spin_until(lambda: all(p.get_subscription_count() >= 1
                                            for p in pubs.values()), 30), est_log.read_text()
        assert probe.spin_until(lambda: state_pub.get_subscription_count() >= 2, 30)
        sim = BipedSim()
        q0 = initial_configuration(RobotModel.load(), plan)
        sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0))
        msgs = M.SensorMessages(JOINT_NAMES)

        def send(tick: int, nan_wrench: bool = False) -> None:
            msgs.fill(tick, read_sensor_frame(sim, tick * 1e-3), sim.joint_efforts())
            if nan_wrench:
                msgs.wrench["left"].wrench.force.z = float("nan")
            for key, m in (("js", msgs.joint_states), ("imu", msgs.imu),
                           ("left", msgs.wrench["left"]), ("right", msgs.wrench["right"])):
                pubs[key].publish(m)

        # 2. a valid tick gives a state; 3. a NaN wrench is rejected; 4. the next tick works
        send(0)
        assert probe.spin_until(lambda: len(states) == 1, 10)
        send(1, nan_wrench=True)
        assert probe.spin_until(lambda: "/left_foot_ft/wrench: left: non-finite value(s)"
                                in est_log.read_text(), 10)
        send(2)
        assert probe.spin_until(lambda: len(states) == 2, 10)
        assert [M.stamp_tick(s) for s in states] == [0, 2]
        assert states[-1].header.frame_id == M.WORLD_FRAME
        # 5. a state with NaN, and one with an unknown contact code, reach the admittance
        # controller: rejected naming the field
        good = M.STATE_CODEC.from_msg(states[-1])  # (the probe hears its own states too)
        bad = M.STATE_CODEC.to_msg(good)
        bad.com.y = float("nan")
        state_pub.publish(bad)
        assert probe.spin_until(lambda: "non-finite field(s) CpState.com_1=nan"
                                in adm_log.read_text(), 10), adm_log.read_text()
        probe.spin_until(lambda: False, 1.1)  # error logs are throttled to one per second
        bad = M.STATE_CODEC.to_msg(good)
        bad.contact = 9
        state_pub.publish(bad)
        assert probe.spin_until(lambda: "CpState.contact = 9 is not one of the codes"
                                in adm_log.read_text(), 10), adm_log.read_text()
        # 6. the IMU stops while the other sensors go on: the estimator names it, then resumes
        imu_pub, pubs["imu"] = pubs["imu"], n.create_publisher(Imu, "/unused_imu", SENSOR_QOS)
        for tick in range(3, 3 + 60):
            send(tick)
        assert probe.spin_until(lambda: "stale sensor" in est_log.read_text(), 10)
        text = est_log.read_text()
        assert "no complete tick since tick 2" in text, text
        assert "/imu_sensor_broadcaster/imu (last tick 2)" in text, text
        assert "/joint_states" not in text.split("stale sensor")[1].split("\n")[0]
        pubs["imu"] = imu_pub
        send(70)
        assert probe.spin_until(lambda: any(M.stamp_tick(m) == 70 for m in states),
                                10), est_log.read_text()[-500:]
        assert est.poll() is None and adm.poll() is None  # both keep running
        # no CP command was ever sent, so no joint command; none carries NaN anyway
        assert all(np.all(np.isfinite(c.data)) for c in commands)
    finally:
        probe.close()
        _stop(est, adm)
    assert "non-finite" in est_log.read_text() or "not finite" in est_log.read_text()


def test_bridge_rejects_bad_commands_holds_on_timeout_and_never_emits_nan(
        tmp_path: Path) -> None:
    from std_msgs.msg import Float64MultiArray

    from cp_walking.core.plan.footsteps import load_plan
    from cp_walking.ros import messages as M

    log, stats = tmp_path / "bridge.log", tmp_path / "stats.json"
    bridge = _start("sim_bridge", log, "-p", "command_timeout:=0.02", "-p",
                    f"stats_file:={stats}")
    probe = _Probe()
    try:
        _plan_pub(probe).publish(M.plan_to_msg(load_plan(PAPER)))
        joint_states, truth, cmd_pub = _controller_side(probe)
        answered: set[int] = set()

        def answer() -> bool:
            if not joint_states:
                return False
            k = M.stamp_tick(joint_states[-1])
            if k not in answered and k <= 5:
                answered.add(k)
                q = np.array(joint_states[-1].position)
                data = {0: q[:5], 1: np.where(np.arange(12) == 3, np.nan, q),
                        2: np.full(12, np.nan)}.get(k, q)
                cmd_pub.publish(M.command_msg(Float64MultiArray(), k, data))
            return k >= 30

        assert probe.spin_until(answer, 40), log.read_text()
        assert bridge.poll() is None
    finally:
        probe.close()
        _stop(bridge)
    s = json.loads(stats.read_text())
    text = log.read_text()
    assert s["rejected"] == 2
    assert s["timeouts"] >= 20  # after tick 5 nobody answers: the bridge holds and steps on
    assert "5 values, expected 12" in text
    assert "non-finite value(s) for ['left_knee']" in text
    assert "holding the last command" in text
    gt = np.array([m.data for m in truth])
    assert np.all(np.isfinite(gt)) and gt[-1][GT["fallen"]] == 0.0  # held: standing, not fallen
    assert all(np.all(np.isfinite(m.position)) for m in joint_states)


def test_realtime_bridge_extrapolates_a_silent_controller_briefly_then_holds(
        tmp_path: Path) -> None:
    """Real-time mode: commands ramping one joint, then silence (the controller died). The
    bridge extrapolates the ramp for at most ``command_extrapolation`` ticks, then holds; the
    setpoint never runs away and nothing goes NaN. A command for a future tick is rejected
    (it would otherwise make every later command look stale)."""
    from std_msgs.msg import Float64MultiArray

    from cp_walking.core.plan.footsteps import load_plan
    from cp_walking.ros import messages as M

    log, stats = tmp_path / "bridge.log", tmp_path / "stats.json"
    bridge = _start("sim_bridge", log, "-p", "mode:=realtime", "-p", "max_ticks:=2000",
                    "-p", "command_extrapolation:=20", "-p", f"stats_file:={stats}")
    probe = _Probe()
    ramp, knee = 2e-4, 3  # rad per tick on left_knee
    try:
        _plan_pub(probe).publish(M.plan_to_msg(load_plan(PAPER)))
        joint_states, _, cmd_pub = _controller_side(probe)
        assert probe.spin_until(lambda: bool(joint_states), 30), log.read_text()
        standing = np.array(joint_states[0].position)
        bogus = standing.copy()
        bogus[knee] += 0.5
        cmd_pub.publish(M.command_msg(Float64MultiArray(), 10**6, bogus))  # a future tick
        assert probe.spin_until(lambda: "future tick" in log.read_text(), 10), log.read_text()
        k0 = M.stamp_tick(joint_states[-1])
        sent: dict[int, np.ndarray] = {}

        def answer() -> bool:
            k = M.stamp_tick(joint_states[-1])
            if k0 <= k <= k0 + 300 and k not in sent:
                q = standing.copy()
                q[knee] += ramp * (k - k0)
                sent[k] = q
                cmd_pub.publish(M.command_msg(Float64MultiArray(), k, q))
            return stats.exists()

        assert probe.spin_until(answer, 60), log.read_text()
        assert bridge.poll() is None
    finally:
        probe.close()
        _stop(bridge)
    s = json.loads(stats.read_text())
    last_tick = max(sent) - k0
    final = np.array(joint_states[-1].position)
    reached = final[knee] - standing[knee]
    print(f"\n[real time, controller silent after tick {last_tick}] extrapolated "
          f"{s['extrapolated']} ticks; knee setpoint ramp reached {reached * 1e3:.2f} mrad "
          f"(last command {ramp * last_tick * 1e3:.2f} mrad, cap +{ramp * 20 * 1e3:.1f})")
    assert s["rejected"] == 1 and "command for future tick 1000000 rejected" in log.read_text()
    assert s["extrapolated"] >= 20  # at least the silent ticks after the last command
    # extrapolated 20 ticks past the last command, then held (servo error well below 1 mrad):
    # a hold would stop at the last command, an unbounded ramp would run on to the end
    assert abs(reached - ramp * (last_tick + 20)) < 1e-3
    assert all(np.all(np.isfinite(m.position)) for m in joint_states)
