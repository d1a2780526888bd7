"""Foot wrench -> world ground reaction, CoP/ZMP, z̈ and L̇ estimates (paper sec. III, VI)."""

from __future__ import annotations

import numpy as np
import pytest

from cp_walking.core.errors import InsufficientNormalForceError, NonFiniteInputError
from cp_walking.core.estimation.wrench_estimation import (
    angular_momentum_rate,
    foot_cop,
    ground_reaction_wrench,
    sensor_wrench_to_world,
    vertical_acceleration,
    zmp_from_wrenches,
)

G = 9.81


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues rotation matrix (independent of the code under test)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def synthetic_reading(cop, force, yaw_moment, sensor_pos, rot, sole_mass=0.0, sole_com_s=None):
    """Sensor reading (sensor frame) for a ground reaction ``force`` acting at ``cop`` (3,)
    with free moment ``yaw_moment`` about z, a static sole of ``sole_mass`` below the sensor."""
    cop, force, s = (np.asarray(v, float) for v in (cop, force, sensor_pos))
    f_w = force.copy()
    t_w = np.cross(cop - s, force) + np.array([0.0, 0.0, yaw_moment])
    if sole_mass > 0.0:
        c = rot @ np.asarray(sole_com_s, float) + s
        weight = np.array([0.0, 0.0, -sole_mass * G])
        f_w = f_w + weight
        t_w = t_w + np.cross(c - s, weight)
    return rot.T @ f_w, rot.T @ t_w


CASES = [
    # (sensor rotation, sensor position, cop, ground force, yaw moment)
    (np.eye(3), [0.1, 0.2, 0.0], [0.12, 0.18, 0.0], [0.0, 0.0, 500.0], 0.0),
    (rotation([0, 0, 1], 0.7), [0.3, -0.1, 0.09], [0.34, -0.12, 0.0], [30.0, -12.0, 420.0], 2.5),
    (
        rotation([1, 2, 0.5], 0.15),
        [-0.2, 0.1, 0.11],
        [-0.25, 0.07, 0.0],
        [-40.0, 25.0, 610.0],
        -1.0,
    ),
    (rotation([0.3, -1, 0.2], 2.9), [0.0, 0.0, 0.07], [0.05, 0.03, 0.0], [5.0, 60.0, 80.0], 7.0),
]


@pytest.mark.parametrize("sole_mass", [0.0, 1.3])
@pytest.mark.parametrize("rot, s, cop, force, yaw", CASES)
def test_single_foot_cop_recovered(rot, s, cop, force, yaw, sole_mass):
    com_s = np.array([0.01, -0.005, -0.05])
    f_s, t_s = synthetic_reading(cop, force, yaw, s, rot, sole_mass, com_s)
    about = np.array([0.7, -0.4, 0.9])  # arbitrary common point
    f, t = ground_reaction_wrench(f_s, t_s, s, rot, about, sole_mass, com_s if sole_mass else None)
    np.testing.assert_allclose(f, force, atol=1e-9)
    p = foot_cop(f, t, about)
    assert np.max(np.abs(p - np.asarray(cop)[:2])) < 1e-9
    # the torque about the CoP itself is the pure yaw moment
    _, t_cop = sensor_wrench_to_world(f_s, t_s, s, rot, np.asarray(cop, float))
    if sole_mass == 0.0:
        np.testing.assert_allclose(t_cop, [0.0, 0.0, yaw], atol=1e-9)


def test_sole_weight_ignored_biases_cop():
    rot, s, cop, force, yaw = CASES[1]
    com_s = np.array([0.04, 0.0, -0.05])
    f_s, t_s = synthetic_reading(cop, force, yaw, s, rot, 2.0, com_s)
    f, t = ground_reaction_wrench(f_s, t_s, s, rot, np.zeros(3))  # no compensation
    assert abs(f[2] - force[2]) > 19.0
    assert np.linalg.norm(foot_cop(f, t, np.zeros(3)) - np.asarray(cop)[:2]) > 1e-4


def test_cop_on_raised_plane():
    rot, s = rotation([1, 1, 1], 0.4), np.array([0.2, 0.1, 0.25])
    cop, force = np.array([0.22, 0.05, 0.15]), np.array([20.0, -7.0, 300.0])
    f_s, t_s = synthetic_reading(cop, force, 1.5, s, rot)
    o = np.array([-0.3, 0.2, 0.0])
    f, t = ground_reaction_wrench(f_s, t_s, s, rot, o)
    assert np.max(np.abs(foot_cop(f, t, o, plane_z=0.15) - cop[:2])) < 1e-9


def test_double_support_combined_cop():
    o = np.array([0.1, 0.0, 0.5])
    rl, rr = rotation([0, 0, 1], 0.2), rotation([0.2, 1, 0], 0.1)
    sl, sr = np.array([0.05, 0.1, 0.08]), np.array([0.25, -0.1, 0.08])
    cl, cr = np.array([0.07, 0.12, 0.0]), np.array([0.22, -0.08, 0.0])
    fl, fr = np.array([15.0, -20.0, 250.0]), np.array([-35.0, 10.0, 450.0])
    com_s = np.array([0.0, 0.0, -0.06])
    wl = ground_reaction_wrench(
        *synthetic_reading(cl, fl, 1.0, sl, rl, 0.8, com_s), sl, rl, o, 0.8, com_s
    )
    wr = ground_reaction_wrench(
        *synthetic_reading(cr, fr, -3.0, sr, rr, 0.8, com_s), sr, rr, o, 0.8, com_s
    )
    est = zmp_from_wrenches(wl[0], wl[1], wr[0], wr[1], o)
    # on flat ground the combined CoP is the F_z-weighted mean of the foot CoPs
    expected = (fl[2] * cl[:2] + fr[2] * cr[:2]) / (fl[2] + fr[2])
    assert est.valid and est.left_used and est.right_used
    assert np.max(np.abs(est.zmp - expected)) < 1e-9
    np.testing.assert_allclose(est.force, fl + fr, atol=1e-9)


def test_zmp_of_an_inclined_and_a_level_sole_on_the_horizontal_plane():
    """The kink of a 10 deg ramp (resource/docs/terrain.md): the rear sole pitched -10 deg
    on the ramp
    with its pressure at the heel, the front one level 1.8 cm higher. The ZMP is on the
    horizontal plane z0 of the estimator's ground (the rear foothold's height), where the
    total moment's horizontal part vanishes: with point forces f_i at c_i,
    p = sum(c_i,xy f_i,z - (c_i,z - z0) f_i,xy) / sum f_i,z, each line of action carried to
    the plane. The 1 kHz path of the estimator (wrench_about about its base point B, then
    zmp_estimate) gives it from the sensor readings in the tilted sensor frames."""
    from cp_walking.core.estimation.wrench_estimation import wrench_about, zmp_estimate
    from cp_walking.core.model.dls_ik import sole_rotation

    a = np.radians(10.0)
    rear_rot, front_rot = np.array(sole_rotation(0.0, 0.0, -a)), np.eye(3)
    rear_sole, front_sole = np.array([2.2, -0.1, 0.335]), np.array([2.4, 0.1, 0.3527])
    z0 = rear_sole[2]
    # contact points on the soles' planes: the rear heel, the front toe corner
    heel = rear_sole + rear_rot @ np.array([-0.1, 0.05, 0.0])
    toe = front_sole + np.array([0.1, -0.05, 0.0])
    f_heel, f_toe = np.array([40.0, -5.0, 380.0]), np.array([-12.0, 8.0, 120.0])
    sensors = []
    for rot, sole, c, f in ((rear_rot, rear_sole, heel, f_heel),
                            (front_rot, front_sole, toe, f_toe)):
        s = sole + rot @ np.array([0.0, 0.0, 0.06])  # the sensor 6 cm above the sole
        sensors.append((synthetic_reading(c, f, 0.0, s, rot), s, rot))
    b = [0.3, -0.2, 1.1]  # the estimator's base point, about which it sums the wrenches
    (fr, tr), (fl, tl) = (wrench_about(r[0].tolist(), r[1].tolist(), rot.tolist(), s.tolist(),
                                       b) for r, s, rot in sensors)
    est = zmp_estimate(fl, tl, fr, tr, b, z0, 5.0)
    num = sum(c[:2] * f[2] - (c[2] - z0) * f[:2] for c, f in ((heel, f_heel), (toe, f_toe)))
    expected = num / (f_heel[2] + f_toe[2])
    assert est.valid and est.left_used and est.right_used
    np.testing.assert_allclose(est.zmp, expected, atol=1e-9)
    assert heel[2] == pytest.approx(z0 - 0.1 * np.sin(a), abs=1e-12)  # 1.7 cm below z0


def test_low_fz_flagged_and_fallback_to_loaded_foot():
    o = np.zeros(3)
    f_r, t_r = np.array([3.0, 1.0, 600.0]), np.array([-0.5 * 600, 0.1 * 600, 0.0])
    with pytest.raises(InsufficientNormalForceError):
        foot_cop(np.array([0.0, 0.0, 2.0]), np.zeros(3), o, min_fz=5.0)
    # left foot barely loaded with a junk torque: ignored, right foot's CoP returned
    est = zmp_from_wrenches([0.0, 0.0, 1.0], [9.0, -9.0, 0.0], f_r, t_r, o, min_fz=5.0)
    assert est.valid and est.right_used and not est.left_used
    np.testing.assert_allclose(est.zmp, foot_cop(f_r, t_r, o), atol=1e-12)
    none = zmp_from_wrenches([0.0, 0.0, 1.0], np.zeros(3), [0, 0, -2.0], np.zeros(3), o)
    assert not none.valid and not none.left_used and not none.right_used


def test_vertical_acceleration_hand_computed():
    assert vertical_acceleration(800.0, 80.0) == pytest.approx(10.0 - 9.81, abs=1e-12)
    assert vertical_acceleration(0.0, 50.0) == pytest.approx(-9.81, abs=1e-12)
    with pytest.raises(ValueError):
        vertical_acceleration(100.0, 0.0)


def test_angular_momentum_rate_hand_computed():
    f = np.array([10.0, -5.0, 800.0])
    com = np.array([0.1, 0.05, 0.8])
    ld = angular_momentum_rate(f, com, np.array([0.02, 0.0]))
    np.testing.assert_allclose(ld, [-44.0, 56.0, 0.9], atol=1e-12)
    # paper's L̇_y = F_x z - F_z (x - p_x) is the negative of the true y component
    assert 10.0 * 0.8 - 800.0 * (0.1 - 0.02) == pytest.approx(-ld[1])


def test_angular_momentum_rate_consistent_with_eq13():
    m, g = 62.0, G
    com = np.array([0.13, -0.04, 0.78])
    xdd, ydd, zdd = 0.7, -0.3, 0.9
    ly_paper, lx_lateral = 4.2, -2.7  # multibody terms of (13) for x and its y counterpart
    f = np.array([m * xdd, m * ydd, m * (g + zdd)])
    z = com[2]
    # solve (13) for the ZMP: x - p_x = (x_dd - L̇/(m z)) z / (g + z_dd)
    px = com[0] - (xdd - ly_paper / (m * z)) * z / (g + zdd)
    py = com[1] - (ydd - lx_lateral / (m * z)) * z / (g + zdd)
    ld = angular_momentum_rate(f, com, np.array([px, py]))
    assert ld[1] == pytest.approx(-ly_paper, abs=1e-9)
    assert ld[0] == pytest.approx(lx_lateral, abs=1e-9)
    assert vertical_acceleration(f[2], m) == pytest.approx(zdd, abs=1e-12)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: foot_cop([0, 0, np.nan], np.zeros(3), np.zeros(3)), "force_w"),
        (lambda: foot_cop([0, 0, 100.0], [np.inf, 0, 0], np.zeros(3)), "torque_w_about_o"),
        (
            lambda: sensor_wrench_to_world(
                np.ones(3), np.ones(3), np.zeros(3), np.full((3, 3), np.nan), np.zeros(3)
            ),
            "sensor_rot",
        ),
        (
            lambda: ground_reaction_wrench(
                np.ones(3), np.ones(3), np.zeros(3), np.eye(3), np.zeros(3), np.nan
            ),
            "sole_mass",
        ),
        (
            lambda: zmp_from_wrenches(
                np.ones(3), np.ones(3), [1, np.nan, 1], np.ones(3), np.zeros(3)
            ),
            "force_right",
        ),
        (lambda: vertical_acceleration(np.inf, 50.0), "f_z_total"),
        (lambda: angular_momentum_rate(np.ones(3), np.ones(3), [0.0, np.nan]), "zmp"),
    ],
)
def test_non_finite_inputs_raise_naming_quantity(call, name):
    with pytest.raises(NonFiniteInputError, match=name):
        call()


def test_estimator_ground_reaction_is_ground_reaction_wrench():
    """The estimator's 1 kHz path (pinocchio SE3 action) and the reference function agree."""
    import pinocchio as pin

    from cp_walking.app.runner import build_stages
    from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE
    from cp_walking.core.plan.footsteps import load_plan

    est = build_stages(load_plan(CONFIG_DIR / "paper_plan.yaml"), DEFAULT_PARAMS_FILE).estimator
    foot = est.robot.foot
    assert est.config.compensate_sole_weight and foot.sole_mass > 0.0
    rng = np.random.default_rng(3)
    for _ in range(20):
        pose = pin.SE3(pin.Quaternion(rng.normal(size=4)).normalized().matrix(),
                       rng.normal(size=3))
        f, t = rng.normal(size=3) * 100.0, rng.normal(size=3) * 10.0
        got = est._ground_reaction([*f.tolist(), *t.tolist()], pose)
        want = ground_reaction_wrench(f, t, pose.translation, pose.rotation, np.zeros(3),
                                      foot.sole_mass, foot.sole_com_in_sensor, est.g)
        np.testing.assert_allclose(got[0], want[0], atol=1e-12)
        np.testing.assert_allclose(got[1], want[1], atol=1e-12)
