"""The estimator on terrain (issue 21): the stance anchor at the plan's foothold height, the
ground plane of omega and the ZMP there, the tilt correction towards an inclined foothold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cp_walking.core.estimation.sensor_calibration import TiltCorrection
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE, load_node_params
from cp_walking.core.pipeline import make_estimator
from cp_walking.core.plan.footsteps import footholds_by_side, load_plan
from cp_walking.core.state import ContactState
from cp_walking.core.terrain import generate
from cp_walking.core.terrain.world import rotation_zyx


def _estimator(plan):
    from cp_walking.core.estimation.state_estimation import STATE_ESTIMATOR_PARAMS

    params = load_node_params("state_estimator", STATE_ESTIMATOR_PARAMS, DEFAULT_PARAMS_FILE)
    return make_estimator(RobotModel.load(), plan, params)


def test_flat_plans_have_no_footholds():
    assert footholds_by_side(load_plan(CONFIG_DIR / "paper_plan.yaml")) is None
    est = _estimator(load_plan(CONFIG_DIR / "paper_plan.yaml"))
    assert est.anchor_pose[2] == 0.0 and est._anchor_normal is None


def test_anchor_switches_to_the_foothold_height():
    _, plan = generate.stairs(0.15, 0.3, 4, down=True)
    est = _estimator(plan)
    assert est.anchor_pose[2] == pytest.approx(0.6)  # the initial left foot on the platform
    est._com_prev = [0.1, 0.0, 1.4]
    # the right foot estimated 0.148 m below the anchor, near its first foothold (0.3, -0.1)
    feet = {"left": list(est.anchor_pose), "right": [0.302, -0.099, 0.6 - 0.148, 0.0]}
    est._maybe_switch_anchor(ContactState.RIGHT, feet)
    assert est.anchor == "right"
    assert est.anchor_pose == pytest.approx((0.302, -0.099, 0.45, 0.0))
    # the estimate shifts by the estimated minus the planned height of the new anchor
    assert est._com_prev[2] == pytest.approx(1.4 - (0.452 - 0.45))


def test_anchor_on_a_slope_takes_the_foothold_normal():
    _, plan = generate.slope(math.radians(10), 2.0)
    est = _estimator(plan)
    assert est._anchor_normal is None  # the initial feet stand on the level floor
    step = plan.steps[2]  # a right foothold on the ramp
    assert step.side == "right" and step.pitch != 0.0
    est._maybe_switch_anchor(ContactState.RIGHT, {"left": list(est.anchor_pose),
                                                  "right": [step.x, step.y, step.z, 0.0]})
    n = est._anchor_normal
    assert n is not None and est.anchor_pose[2] == pytest.approx(step.z)
    assert n == pytest.approx(tuple(rotation_zyx(0.0, step.pitch, 0.0)[:, 2]))
    assert math.degrees(math.acos(n[2])) == pytest.approx(10.0)


def test_tilt_correction_towards_an_inclined_foothold():
    normal = tuple(rotation_zyx(0.2, -0.17, 0.05)[:, 2])
    on_it = rotation_zyx(0.2, -0.17, 0.05).tolist()  # the sole lies on the foothold
    tc = TiltCorrection(0.5, 0.001)
    for _ in range(100):
        tc.update(on_it, 1, normal)
    assert abs(tc.cx) < 1e-15 and abs(tc.cy) < 1e-15
    # a sole tilted 0.01 rad about x from the level is corrected as without a normal
    tilted = rotation_zyx(0.0, 0.0, 0.01).tolist()
    a, b = TiltCorrection(0.5, 0.001), TiltCorrection(0.5, 0.001)
    a.update(tilted, 1)
    b.update(tilted, 1, (0.0, 0.0, 1.0))
    assert (a.cx, a.cy) == pytest.approx((b.cx, b.cy), abs=1e-18)
    assert a.cx < 0.0  # towards -roll


@pytest.mark.slow
def test_estimated_com_on_the_platform_against_ground_truth(tmp_path):
    """Stairs down: the robot stands 0.6 m up for the first 1.3 s (walk start 0.5 s + t_init
    0.8 s); the estimated CoM is the true one within 5 mm, its height 0.6 m + ~0.8 m."""
    from cp_walking.app.runner import run_walk
    from cp_walking.core.terrain.world import dump_world

    world, plan = generate.stairs(0.15, 0.3, 4, down=True)
    w = tmp_path / "world.yaml"
    w.write_text(dump_world(world))
    res = run_walk(plan, "extended", overrides={"sim_bridge": {"world": str(w)}})
    t = res.log.column("t")
    standing = t < 1.3
    est, true = res.log.column("com")[standing], res.log.column("com_true")[standing]
    assert np.max(np.abs(est - true)) < 5e-3
    assert true[:, 2].min() > 1.35


def test_com_drop_is_measured_above_the_anchor_foothold():
    """On a 0.6 m platform the fall detector compares the CoM's height above the anchor
    foot with the planned z0 + dz, not the world height."""
    from cp_walking.core.control.cp_controller import CP_CONTROLLER_PARAMS
    from cp_walking.core.control.fall_detection import FallDetector, FallDetectorConfig
    from cp_walking.core.state import EstimatedState

    params = load_node_params("cp_controller", CP_CONTROLLER_PARAMS, DEFAULT_PARAMS_FILE)
    foot = RobotModel.load().foot
    det = FallDetector(FallDetectorConfig.from_params(params), foot.length, foot.width)

    def state(com_z: float) -> EstimatedState:
        return EstimatedState(
            t=1.0, com=np.array((0.0, 0.0, com_z)), com_vel=np.zeros(3), cp=np.zeros(2),
            omega=3.5, zmp=np.zeros(2), zmp_valid=True, force=np.array((0.0, 0.0, 490.0)),
            z_ddot=0.0, moment_terms=np.zeros(2), contact=ContactState.DOUBLE,
            left_foot=np.array((0.0, 0.1, 0.6, 0.0)), right_foot=np.array((0.0, -0.1, 0.6, 0.0)),
            anchor_left=True, tilt=0.0)

    assert det.update(state(0.6 + 0.80), 0.80) is None
    fall = det.update(state(0.6 + 0.65), 0.80)
    assert fall is not None and fall.criterion.value == "com_drop"
