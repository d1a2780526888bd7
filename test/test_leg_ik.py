"""Closed-form whole-body IK (cp_walking.core.model.analytic_leg_ik): the soles land exactly where
commanded (checked
in MuJoCo, an independent FK), the CoM meets the tolerance, the answer equals the damped
least-squares solver's, and unreachable targets and foreign leg layouts are named."""

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cp_walking.core.errors import NonFiniteInputError
from cp_walking.core.model.analytic_leg_ik import ClosedFormIK, LegGeometry
from cp_walking.core.model.dls_ik import WholeBodyIK, standing_configuration
from cp_walking.core.model.robot_model import (
    DEFAULT_MODEL_PATH,
    RobotModel,
    pin_q,
    pin_to_mujoco_q,
)
from sim_bridge.physics import BipedSim

TOL = 1e-7


@pytest.fixture(scope="module")
def q_stand(robot):
    joints = standing_configuration(robot)
    return pin_q(np.array([0.0, 0.0, 0.8]), np.array([1.0, 0, 0, 0]), joints)


def _targets(rng, z0):
    """Random reachable targets around the stance: CoM, (left pos, yaw), (right pos, yaw)."""
    com = np.array([0.0, 0.0, z0]) + rng.uniform(-0.03, 0.03, 3)
    left = (np.array([0.0, 0.1, 0.0]) + rng.uniform((-0.15, -0.03, 0.0), (0.15, 0.03, 0.05)),
            rng.uniform(-0.25, 0.25))
    right = (np.array([0.0, -0.1, 0.0]) + rng.uniform((-0.15, -0.03, 0.0), (0.15, 0.03, 0.0)),
             rng.uniform(-0.25, 0.25))
    return com, left, right


def test_geometry_is_read_from_the_model(robot):
    left, right = LegGeometry.from_model(robot, "left"), LegGeometry.from_model(robot, "right")
    assert left.hip == pytest.approx((0.0, 0.1, 0.0)) and right.hip == pytest.approx((0.0, -0.1,
                                                                                       0.0))
    assert (left.thigh, left.shank, left.ankle_to_sole) == pytest.approx((0.4, 0.4, 0.1))


def test_soles_exact_com_within_tolerance_in_mujoco(robot, q_stand):
    ik = ClosedFormIK(robot, max_iterations=20, tol_pos=TOL)
    sim = BipedSim()
    rng = np.random.default_rng(3)
    for _ in range(20):
        com, (lp, ly), (rp, ry) = _targets(rng, robot.nominal_com_height)
        pelvis_yaw = 0.5 * (ly + ry)
        res = ik.solve(com, lp, ly, rp, ry, pelvis_yaw, q_stand)
        assert res.converged and res.reachable and res.reason == ""
        sim.data.qpos[:] = pin_to_mujoco_q(res.q)
        mujoco.mj_forward(sim.model, sim.data)
        assert np.abs(sim.true_com() - com).max() < TOL
        for side, p, yaw in (("left", lp, ly), ("right", rp, ry)):
            pos, rot = sim.sole_pose(side)
            assert np.abs(pos - p).max() < 1e-12
            rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0],
                           [0, 0, 1]])
            assert np.abs(rot - rz).max() < 1e-12  # flat, with the commanded heading
        _, quat = sim.base_pose()
        assert abs(quat[1]) < 1e-15 and abs(quat[2]) < 1e-15  # pelvis level
        assert 2.0 * math.atan2(quat[3], quat[0]) == pytest.approx(pelvis_yaw, abs=1e-12)
        assert np.abs(res.residual[3:]).max() == 0.0 and np.abs(res.residual[:3]).max() < TOL


def test_same_joints_as_the_damped_least_squares_solver(robot, q_stand):
    closed = ClosedFormIK(robot, max_iterations=20, tol_pos=1e-10)
    dls = WholeBodyIK(robot, max_iterations=50, tol_pos=1e-10, tol_rot=1e-10)
    rng = np.random.default_rng(4)
    for _ in range(10):
        com, (lp, ly), (rp, ry) = _targets(rng, robot.nominal_com_height)
        a = closed.solve(com, lp, ly, rp, ry, 0.5 * (ly + ry), q_stand)
        b = dls.solve(com, lp, ly, rp, ry, 0.5 * (ly + ry), q_stand)
        assert a.converged and b.converged
        assert np.abs(a.joints - b.joints).max() < 1e-8


def test_warm_start_only_changes_the_iterations(robot, q_stand):
    ik = ClosedFormIK(robot, max_iterations=20, tol_pos=TOL)
    lp, rp = np.array([0.0, 0.1, 0.0]), np.array([0.0, -0.1, 0.0])
    com = np.array([0.01, 0.0, robot.nominal_com_height])
    cold = ik.solve(com, lp, 0.0, rp, 0.0, 0.0, q_stand)
    q = cold.q
    iterations = []
    for k in range(1, 50):  # the 1 kHz loop: CoM moving at 0.2 m/s, q of the last solve
        res = ik.solve(com + (2e-4 * k, 0.0, 0.0), lp, 0.0, rp, 0.0, 0.0, q)
        q = res.q
        iterations.append(res.iterations)
    assert cold.iterations >= 1 and max(iterations[2:]) == 0  # extrapolated offset suffices
    other = ClosedFormIK(robot, max_iterations=20, tol_pos=TOL).solve(
        com + (2e-4 * 49, 0.0, 0.0), lp, 0.0, rp, 0.0, 0.0, q_stand)
    assert np.abs(other.joints - res.joints).max() < 1e-5


def test_stretched_leg_is_named_and_stays_within_limits(robot, q_stand):
    ik = ClosedFormIK(robot, max_iterations=10, tol_pos=TOL)
    com = np.array([0.0, 0.0, 1.05])  # higher than the legs reach
    res = ik.solve(com, np.array([0.0, 0.1, 0.0]), 0.0, np.array([0.0, -0.1, 0.0]), 0.0, 0.0,
                   q_stand)
    assert not res.reachable and not res.converged
    assert res.reason.startswith("unreachable: leg fully extended (knee straight)")
    assert np.all(res.joints >= robot.q_lower) and np.all(res.joints <= robot.q_upper)
    assert np.abs(res.residual[3:15]).max() > 1e-3  # the soles' miss is measured by FK


def test_joint_limit_is_named(robot, q_stand):
    ik = ClosedFormIK(robot, max_iterations=10, tol_pos=TOL)
    com = np.array([0.0, 0.0, robot.nominal_com_height])
    res = ik.solve(com, np.array([0.0, 0.1, 0.0]), 1.0, np.array([0.0, -0.1, 0.0]), 0.0, 0.0,
                   q_stand)  # left toe turned 1 rad out: hip yaw range is +-0.6 rad
    assert not res.reachable
    assert res.reason == "unreachable: joint limit reached: left_hip_yaw"
    assert res.joints[0] == pytest.approx(robot.q_upper[0])
    assert res.foot_rot_error == pytest.approx(0.4, abs=1e-9)


def test_non_finite_target_is_named(robot, q_stand):
    ik = ClosedFormIK(robot)
    with pytest.raises(NonFiniteInputError, match="left_pos"):
        ik.solve(np.array([0.0, 0.0, 0.85]), np.array([0.0, np.nan, 0.0]), 0.0,
                 np.array([0.0, -0.1, 0.0]), 0.0, 0.0, q_stand)
    with pytest.raises(ValueError, match=r"\(3,\)"):
        ik.solve(np.zeros(2), np.zeros(3), 0.0, np.zeros(3), 0.0, 0.0, q_stand)


def test_other_leg_layout_is_refused(tmp_path):
    xml = Path(DEFAULT_MODEL_PATH).read_text()
    knee = '<joint name="left_knee" axis="0 1 0"'
    assert knee in xml
    path = tmp_path / "biped.xml"
    path.write_text(xml.replace(knee, '<joint name="left_knee" axis="1 0 0"'))
    with pytest.raises(ValueError, match="left_knee is JointModelRX, needs JointModelRY"):
        ClosedFormIK(RobotModel.load(model_path=path))
