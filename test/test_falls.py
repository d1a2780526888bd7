"""Falls: the fall detector on constructed states, the IMU tilt, the safe posture, and walks
that fall (detected from the sensors before the ground truth) or do not (no false alarm).

The graph's side (the launcher exits 1, lockstep equals the in-process loop through a fall) is
in test_faults.py and test_pushes.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cp_walking.app.evaluation.metrics import BY_CONTROLLER, BY_GROUND_TRUTH, FALL_HOLD_S
from cp_walking.app.runner import build_stages, run_walk
from cp_walking.core.control.fall_detection import (
    FallCriterion,
    FallDetector,
    FallDetectorConfig,
)
from cp_walking.core.control.safe_posture import SafePosture, SafePostureConfig
from cp_walking.core.estimation.state_estimation import base_tilt
from cp_walking.core.model.robot_model import JOINT_NAMES, RobotModel
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE, load_node_params
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.core.sensors import TICK_NS, stamp_to_seconds
from cp_walking.core.state import ContactState, EstimatedState, GaitPhase

PAPER = load_plan(CONFIG_DIR / "paper_plan.yaml")
CONFIG = FallDetectorConfig(fall_cp_distance=0.3, fall_tilt=0.52, fall_com_drop=0.1,
                            fall_no_contact_time=0.1)
Z_PLAN = 0.85
SOLE = (0.2, 0.1)  # [m] the model's sole (checked below)
#: a push the robot does not survive, even with step adjustment: 200 N for 0.1 s inward (toward
#: the stance foot: the swing foot cannot cross) at mid single support
FATAL = "0,-200,0@step1.mid_single_support:0.1"
#: pushes it survives (measured: no fall, no detection): forward 150 N, sideways 60 N
SURVIVED = ("150,0,0@step1.mid_single_support:0.1", "0,60,0@step1.mid_single_support:0.1")


def _state(t: float = 1.0, cp: tuple[float, float] = (0.0, 0.0), tilt: float = 0.0035,
           com_z: float = Z_PLAN, contact: ContactState = ContactState.DOUBLE,
           left: tuple[float, ...] = (0.0, 0.1, 0.0, 0.0),
           right: tuple[float, ...] = (0.0, -0.1, 0.0, 0.0)) -> EstimatedState:
    """A standing robot on the paper plan's initial feet (IMU tilt its 0.2 deg error)."""
    return EstimatedState(
        t=t, com=np.array((cp[0], cp[1], com_z)), com_vel=np.zeros(3), cp=np.array(cp),
        omega=math.sqrt(9.81 / com_z), zmp=np.zeros(2), zmp_valid=True,
        force=np.array((0.0, 0.0, 490.0)), z_ddot=0.0, moment_terms=np.zeros(2),
        contact=contact, left_foot=np.array(left), right_foot=np.array(right),
        anchor_left=True, tilt=tilt)


def _detector() -> FallDetector:
    return FallDetector(CONFIG, *SOLE)


def test_the_sole_of_these_tests_is_the_models() -> None:
    foot = RobotModel.load().foot
    assert (foot.length, foot.width) == SOLE


def test_no_criterion_fires_standing_or_walking() -> None:
    det = _detector()
    assert det.update(_state(), Z_PLAN) is None  # standing, CP between the feet
    # single support on the right foot, the left swinging 0.1 m up and 0.2 m ahead, the CP
    # 0.12 m ahead of the stance foot (on its way to the next footprint): a walk
    walking = _state(t=1.001, cp=(0.12, -0.02), contact=ContactState.RIGHT,
                     left=(0.2, 0.1, 0.1, 0.0))
    assert det.update(walking, Z_PLAN) is None
    assert det.cp_outside(walking) == 0.0  # inside the hull of both soles


@pytest.mark.parametrize("criterion, below, above", [
    (FallCriterion.CAPTURE_POINT, {"cp": (0.0, 0.15 + 0.29)}, {"cp": (0.0, 0.15 + 0.31)}),
    (FallCriterion.CAPTURE_POINT, {"cp": (-0.1 - 0.29, 0.0)}, {"cp": (-0.1 - 0.31, 0.0)}),
    (FallCriterion.TILT, {"tilt": 0.51}, {"tilt": 0.53}),
    (FallCriterion.COM_DROP, {"com_z": Z_PLAN - 0.09}, {"com_z": Z_PLAN - 0.11}),
])
def test_each_criterion_fires_alone_beyond_its_threshold(criterion: FallCriterion,
                                                        below: dict, above: dict) -> None:
    """The soles span y in [-0.15, 0.15] m and x in [-0.1, 0.1] m: a CP 0.31 m beyond an
    edge fires, 0.29 m does not; the same for the tilt and the CoM drop."""
    assert _detector().update(_state(**below), Z_PLAN) is None
    event = _detector().update(_state(**above), Z_PLAN)
    assert event is not None and event.criterion is criterion
    assert event.value > event.threshold == CONFIG.__getattribute__(
        {FallCriterion.CAPTURE_POINT: "fall_cp_distance", FallCriterion.TILT: "fall_tilt",
         FallCriterion.COM_DROP: "fall_com_drop"}[criterion])
    assert [c for c in FallCriterion if event.values[c] > event.thresholds[c]] == [criterion]


def test_no_foot_in_contact_for_longer_than_its_time_fires() -> None:
    det = _detector()
    assert det.update(_state(t=1.0), Z_PLAN) is None  # last tick in contact
    for k in range(1, 100):  # airborne 0.001 .. 0.099 s
        assert det.update(_state(t=1.0 + k * 1e-3, contact=ContactState.NONE), Z_PLAN) is None
    event = det.update(_state(t=1.101, contact=ContactState.NONE), Z_PLAN)
    assert event is not None and event.criterion is FallCriterion.NO_CONTACT
    assert event.value == pytest.approx(0.101)
    # a foot touching resets the timer
    det2 = _detector()
    det2.update(_state(t=1.0), Z_PLAN)
    det2.update(_state(t=1.09, contact=ContactState.NONE), Z_PLAN)
    det2.update(_state(t=1.095, contact=ContactState.LEFT), Z_PLAN)
    assert det2.update(_state(t=1.18, contact=ContactState.NONE), Z_PLAN) is None


def test_the_capture_point_test_equals_the_hull_distance_everywhere() -> None:
    """The cheap nearest-sole prefilter never hides a CP beyond the threshold: on random feet
    and CPs the test fires exactly when the CP's distance to the hull of both soles does."""
    rng = np.random.default_rng(3)
    for _ in range(2000):
        left = (*rng.uniform(-0.3, 0.3, 2), 0.0, rng.uniform(-0.6, 0.6))
        right = (*rng.uniform(-0.3, 0.3, 2), 0.0, rng.uniform(-0.6, 0.6))
        s = _state(cp=tuple(rng.uniform(-0.8, 0.8, 2)), left=left, right=right)
        det = _detector()
        fired = det.update(s, Z_PLAN) is not None
        assert fired == (det.cp_outside(s) > CONFIG.fall_cp_distance)


def test_the_description_names_the_criterion_first_and_every_value() -> None:
    event = _detector().update(_state(tilt=0.6, com_z=Z_PLAN - 0.2), Z_PLAN)
    assert event is not None and event.criterion is FallCriterion.TILT  # first in the order
    text = event.describe()
    assert text.startswith("tilt: pelvis tilt (IMU) 0.6000 rad = 34.4 deg (limit 0.52)")
    assert "CoM below the planned height 0.2000 m (limit 0.1)" in text
    assert "capture point outside both soles 0.0000 m" in text
    assert "no foot in contact for 0.0000 s" in text


@pytest.mark.parametrize("axis, angle", [((1, 0, 0), 0.3), ((0, 1, 0), -0.7),
                                         ((1, 1, 0), 1.2), ((0, 0, 1), 2.0)])
def test_base_tilt_is_the_angle_of_the_base_z_axis_from_the_vertical(axis: tuple,
                                                                      angle: float) -> None:
    a = np.array(axis, dtype=float) / np.linalg.norm(axis)
    q = (math.cos(angle / 2), *(math.sin(angle / 2) * a))
    want = 0.0 if axis == (0, 0, 1) else abs(angle)  # a yaw is no tilt
    assert base_tilt(q, (1.0, 0.0, 0.0, 0.0)) == pytest.approx(want, abs=1e-12)
    # an IMU mounted rolled by 0.2 rad measures q_imu = q_base * q_imu_in_base
    m = (math.cos(0.1), math.sin(0.1), 0.0, 0.0)
    q_imu = _mul(q, m)
    assert base_tilt(q_imu, (m[0], -m[1], -m[2], -m[3])) == pytest.approx(want, abs=1e-12)


def _mul(a: tuple, b: tuple) -> tuple:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def test_the_estimator_reports_the_imu_tilt_before_its_correction() -> None:
    """The state's tilt is the IMU's: the standing robot's 0.2 deg IMU error (sim_bridge's
    imu_tilt_accuracy) shows up in it, though the estimator corrects its own attitude."""
    from sim_bridge.config import SIM_BRIDGE_PARAMS
    from sim_bridge.physics import simulated_robot
    from sim_bridge.sensor_frame import read_sensor_frame
    from sim_bridge.sensor_model import SensorModel, SensorModelConfig

    st = build_stages(PAPER)
    sim_p = load_node_params("sim_bridge", SIM_BRIDGE_PARAMS, DEFAULT_PARAMS_FILE)
    sim, sensors = simulated_robot(sim_p), SensorModel(SensorModelConfig.from_params(sim_p))
    q0 = st.q_full_init
    sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0))
    state = st.estimator.update(sensors.measure(read_sensor_frame(sim, 0.0)))
    assert state.tilt == pytest.approx(sim_p["imu_tilt_accuracy"], rel=0.2)


def _posture(speed: float = 4.0) -> SafePosture:
    return SafePosture(RobotModel.load(), SafePostureConfig(-0.2, speed), 0.1)


def test_the_crouch_is_within_the_joint_limits_and_lower() -> None:
    robot = RobotModel.load()
    p = _posture()
    lo, hi = robot.model.lowerPositionLimit[7:], robot.model.upperPositionLimit[7:]
    assert np.all(p.crouch > lo + 0.2) and np.all(p.crouch < hi - 0.2)  # 0.2 rad clear
    assert p.com_height == pytest.approx(robot.nominal_com_height - 0.2)
    knee = JOINT_NAMES.index("left_knee")
    assert p.crouch[knee] > 1.5  # knees well bent


@pytest.mark.parametrize("speed", [2.0, 4.0])
def test_the_move_into_the_crouch_is_smooth_with_bounded_joint_speed(speed: float) -> None:
    p = _posture(speed)
    walking = build_stages(PAPER).q_full_init[7:] + 0.3 * np.sin(np.arange(12))
    t0 = 2.0
    qs = [p.joints(t0, walking)] + [p.joints(t0 + k * 1e-3, np.full(12, 9.9))
                                    for k in range(1, 2000)]
    q = np.array(qs)
    assert np.array_equal(q[0], walking)  # starts at the last command, later ones ignored
    assert np.array_equal(q[-1], p.crouch)  # ends in the crouch and holds it
    rate = np.abs(np.diff(q, axis=0)).max(axis=0) / 1e-3
    assert rate.max() <= speed * 1.0001
    assert rate.max() >= speed * 0.99  # the bound is the speed of the largest joint move
    assert p.duration == pytest.approx(1.875 * np.abs(p.crouch - walking).max() / speed)
    acc = np.abs(np.diff(q, 2, axis=0)).max() / 1e-6
    assert acc < 6.0 * speed / p.duration  # bounded: min-jerk peak 5.77 span / T^2


# --- walks ---------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_fatal_push_is_detected_from_the_sensors_before_the_ground_truth() -> None:
    """200 N x 0.1 s inward: the controller sees the fall (capture point) and the run goes
    on (fall_hold 3 s) until the ground truth trips, more than 0.3 s later."""
    from sim_bridge.disturbance import parse_push

    m = run_walk(PAPER, "extended", pushes=[parse_push(FATAL)], fall_hold=3.0).metrics
    assert m["fell"] is True
    assert m["fall_detected_by"] == [BY_CONTROLLER, BY_GROUND_TRUTH]
    d = m["fall_detection"]
    assert d["criterion"] == "capture_point" and d["message"].startswith("capture_point: ")
    assert m["fall_lead_time_s"] == pytest.approx(m["fall_ground_truth_t"] - d["t"])
    assert m["fall_lead_time_s"] > 0.3


@pytest.mark.slow
def test_by_default_a_detected_fall_ends_the_walk_after_the_hold() -> None:
    from sim_bridge.disturbance import parse_push

    res = run_walk(PAPER, "extended", pushes=[parse_push(FATAL)])
    m = res.metrics
    assert m["fell"] is True and m["fall_detected_by"] == [BY_CONTROLLER]
    assert m["fall_ground_truth_t"] is None and m["fall_lead_time_s"] is None
    assert res.fall is not None and res.fall.criterion is FallCriterion.CAPTURE_POINT
    tick = m["fall_detection"]["tick"]
    assert res.log.column("t")[-1] == stamp_to_seconds((tick + round(FALL_HOLD_S * 1e3))
                                                      * TICK_NS)
    assert not np.any(res.log.column("fallen"))  # the ground truth column stays the truth


@pytest.mark.slow
@pytest.mark.parametrize("law", ["lip", "extended"])
def test_no_false_alarm_undisturbed_or_on_a_survived_push(law: str) -> None:
    from sim_bridge.disturbance import parse_push

    for pushes in ((), *((p,) for p in SURVIVED)):
        m = run_walk(PAPER, law, pushes=[parse_push(p) for p in pushes]).metrics
        assert m["fall_detection"] is None and m["fall_detected_by"] == [], (pushes, m)
        assert m["fell"] is False and m["steps_completed"] == 4, pushes


@pytest.mark.slow
def test_after_the_detection_the_stages_command_a_bounded_crouch() -> None:
    """The walk of the fatal push, stage by stage: from the detection on (2 s) every CP
    command carries FALLEN (no step) and every joint command is finite, within the joint
    limits and moves no joint faster than fall_joint_speed, until it holds the crouch."""
    from sim_bridge.command_extrapolation import CommandHistory
    from sim_bridge.config import SIM_BRIDGE_PARAMS
    from sim_bridge.disturbance import PushSchedule, parse_push, resolve_pushes
    from sim_bridge.physics import simulated_robot
    from sim_bridge.sensor_frame import read_sensor_frame
    from sim_bridge.sensor_model import SensorModel, SensorModelConfig

    st = build_stages(PAPER, DEFAULT_PARAMS_FILE, "extended")
    sim_p = load_node_params("sim_bridge", SIM_BRIDGE_PARAMS, DEFAULT_PARAMS_FILE)
    sim, sensors = simulated_robot(sim_p), SensorModel(SensorModelConfig.from_params(sim_p))
    q0 = st.q_full_init
    sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0))
    pushes = PushSchedule(resolve_pushes([parse_push(FATAL)], sim.timestep,
                                         st.whole_body.schedule, st.cp.config.walk_start_time))
    commands = CommandHistory(q0[7:].copy(), 0)
    after: list[tuple] = []
    for tick in range(8000):
        state = st.estimator.update(
            sensors.measure(read_sensor_frame(sim, stamp_to_seconds(tick * TICK_NS))))
        cmd = st.cp.update(state)
        wb = st.whole_body.update(state, cmd, st.plan_of(cmd))
        if st.cp.fall is not None:
            after.append((cmd.gait, wb.joints.copy(), np.isfinite(cmd.to_array()).all()))
        if len(after) > 2000:  # 2 s of the safe posture
            break
        commands.push(wb.joints, tick)
        pushes.apply(sim, tick)
        sim.step(commands.setpoint(tick))
    assert len(after) > 2000
    assert all(g.phase is GaitPhase.FALLEN and g.step == -1 for g, _, _ in after)
    assert all(ok for _, _, ok in after)
    q = np.array([j for _, j, _ in after])
    assert np.all(np.isfinite(q))
    model = st.robot.model
    assert np.all(q >= model.lowerPositionLimit[7:]) and np.all(q <= model.upperPositionLimit[7:])
    speed = st.whole_body.safe_posture.config.fall_joint_speed
    assert np.abs(np.diff(q, axis=0)).max() / 1e-3 <= speed * 1.0001
    assert st.whole_body.safe_posture.duration < 1.95
    assert np.array_equal(q[-1], st.whole_body.safe_posture.crouch)  # reached, held


def test_these_thresholds_are_the_configured_ones() -> None:
    from cp_walking.core.control.cp_controller import CP_CONTROLLER_PARAMS

    assert FallDetectorConfig.from_params(
        load_node_params("cp_controller", CP_CONTROLLER_PARAMS)) == CONFIG
