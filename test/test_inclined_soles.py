"""Inclined soles (issue 21, slopes): both whole-body IKs put a sole at a foothold's roll and
pitch exactly (pinocchio FK), agree with each other, and give the level result bit for bit
when both tilts are zero; the swing sole turns between its footholds' tilts; a foothold's
plane height off its centre."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from cp_walking.core.control.swing import MOVE_END, MOVE_START, terrain_swing_tilt
from cp_walking.core.model.analytic_leg_ik import ClosedFormIK
from cp_walking.core.model.dls_ik import WholeBodyIK, sole_rotation, standing_configuration
from cp_walking.core.model.robot_model import pin_q
from cp_walking.core.plan.footsteps import FootPose

TOL = 1e-9


@pytest.fixture(scope="module")
def q_stand(robot):
    return pin_q(np.array([0.0, 0.0, 0.8]), np.array([1.0, 0, 0, 0]),
                 standing_configuration(robot))


def _cases(n: int):
    rng = np.random.default_rng(5)
    for _ in range(n):
        com = np.array([0.0, 0.0, 0.8]) + rng.uniform(-0.03, 0.03, 3)
        lp = np.array([0.0, 0.1, 0.0]) + rng.uniform((-0.1, -0.02, -0.03), (0.1, 0.02, 0.03))
        rp = np.array([0.0, -0.1, 0.0]) + rng.uniform((-0.1, -0.02, -0.03), (0.1, 0.02, 0.03))
        ly, ry = rng.uniform(-0.2, 0.2, 2).tolist()
        tilts = (tuple(rng.uniform(-0.2, 0.2, 2).tolist()),
                 tuple(rng.uniform(-0.2, 0.2, 2).tolist()))
        yield com, lp, ly, rp, ry, tilts


def test_sole_rotation_is_rz_ry_rx():
    yaw, roll, pitch = 0.3, -0.1, 0.2
    want = (pin.utils.rotate("z", yaw) @ pin.utils.rotate("y", pitch)
            @ pin.utils.rotate("x", roll))
    assert np.array(sole_rotation(yaw, roll, pitch)) == pytest.approx(want, abs=1e-15)
    pose = FootPose(0.0, 0.0, yaw, 0.0, roll, pitch)
    assert np.array(pose.normal) == pytest.approx(want[:, 2], abs=1e-15)


def test_closed_form_puts_inclined_soles_exactly(robot, q_stand):
    ik = ClosedFormIK(robot, max_iterations=30, tol_pos=TOL)
    data = robot.model.createData()
    for com, lp, ly, rp, ry, tilts in _cases(30):
        res = ik.solve(com, lp, ly, rp, ry, 0.5 * (ly + ry), q_stand, tilts)
        assert res.converged and res.reachable, res.reason
        assert np.abs(res.residual).max() < TOL
        pin.framesForwardKinematics(robot.model, data, res.q)
        for side, p, yaw, (roll, pitch) in (("left", lp, ly, tilts[0]),
                                            ("right", rp, ry, tilts[1])):
            placed = data.oMf[robot.sole_frame[side]]
            assert placed.translation == pytest.approx(p, abs=1e-12)
            assert placed.rotation == pytest.approx(np.array(sole_rotation(yaw, roll, pitch)),
                                                    abs=1e-12)
        assert pin.centerOfMass(robot.model, data, res.q) == pytest.approx(com, abs=TOL)


def test_closed_form_equals_dls_on_inclined_soles(robot, q_stand):
    closed = ClosedFormIK(robot, max_iterations=30, tol_pos=1e-10)
    dls = WholeBodyIK(robot, max_iterations=60, tol_pos=1e-10, tol_rot=1e-10)
    for com, lp, ly, rp, ry, tilts in _cases(10):
        a = closed.solve(com, lp, ly, rp, ry, 0.5 * (ly + ry), q_stand, tilts)
        b = dls.solve(com, lp, ly, rp, ry, 0.5 * (ly + ry), q_stand, tilts)
        assert a.converged and b.converged
        assert a.joints == pytest.approx(b.joints, abs=1e-7)
    # back to level soles: the DLS targets are level again
    com, lp, ly, rp, ry, _ = next(_cases(1))
    a = closed.solve(com, lp, ly, rp, ry, 0.0, q_stand)
    b = dls.solve(com, lp, ly, rp, ry, 0.0, q_stand)
    assert a.joints == pytest.approx(b.joints, abs=1e-7)


@pytest.mark.parametrize("solver", ["closed_form", "dls"])
def test_level_tilts_are_the_level_solve_bit_for_bit(robot, q_stand, solver):
    def make():
        return (ClosedFormIK(robot, max_iterations=10, tol_pos=1e-6) if solver == "closed_form"
                else WholeBodyIK(robot, max_iterations=10, tol_pos=1e-6, tol_rot=1e-6))

    plain, tilted = make(), make()
    for com, lp, ly, rp, ry, _ in _cases(5):
        a = plain.solve(com, lp, ly, rp, ry, 0.0, q_stand)
        b = tilted.solve(com, lp, ly, rp, ry, 0.0, q_stand, ((0.0, 0.0), (0.0, 0.0)))
        assert a.q.tobytes() == b.q.tobytes()


def test_an_unreachable_inclined_sole_is_named(robot, q_stand):
    ik = ClosedFormIK(robot, max_iterations=10, tol_pos=1e-6)
    res = ik.solve(np.array([0.0, 0.0, 0.8]), np.array([0.0, 0.1, -0.3]), 0.0,
                   np.array([0.0, -0.1, 0.0]), 0.0, 0.0, q_stand, ((0.0, -0.2), (0.0, 0.0)))
    assert not res.reachable and "left" in res.reason
    assert np.isfinite(res.residual).all() and res.foot_pos_error > 0.1


def test_swing_tilt_holds_at_both_ends_and_blends_across():
    a, b = (0.0, -0.17), (0.05, 0.0)
    assert terrain_swing_tilt(a, b, 0.0) == a
    assert terrain_swing_tilt(a, b, MOVE_START) == a
    assert terrain_swing_tilt(a, b, MOVE_END) == pytest.approx(b, abs=1e-15)
    assert terrain_swing_tilt(a, b, 1.0) == pytest.approx(b, abs=1e-15)
    mid = terrain_swing_tilt(a, b, 0.5 * (MOVE_START + MOVE_END))
    assert mid == pytest.approx((0.025, -0.085))
    assert terrain_swing_tilt(a, a, 0.4) is a


def test_foothold_plane_height_off_its_centre():
    angle = math.radians(10.0)
    up = FootPose(1.0, 0.0, 0.0, 0.2, 0.0, -angle)  # rising along +x
    assert up.height_at(1.0, 0.3) == 0.2
    assert up.height_at(1.1, 0.0) == pytest.approx(0.2 + 0.1 * math.tan(angle), abs=1e-15)
    level = FootPose(1.0, 0.0, 0.3, 0.15)
    assert level.height_at(5.0, -2.0) == 0.15
