"""TALOS (cp_walking/description/robots/talos): the builder makes the MJCF from the URDF of the
installed example-robot-data into a cache (here a temporary one); MuJoCo and pinocchio load
the robot of that URDF, the code reads it with robot.yaml's names, the closed-form leg IK
accepts its legs, it stands on its nominal posture, the builder reproduces the file and reuses
the cache; the repository ships neither the URDF nor anything made from it."""

import dataclasses
import hashlib
import os
import shutil
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import cp_walking.description.robot as robot_yaml
from cp_walking.core.errors import RobotModelError
from cp_walking.core.model.analytic_leg_ik import ClosedFormIK, LegGeometry
from cp_walking.core.model.robot_model import (
    RobotModel,
    mujoco_to_pin_q,
    read_foot_geometry,
    read_world_constants,
)
from cp_walking.core.plan.footsteps import ReachLimits
from cp_walking.description.robot import FootNames, RobotDescriptionError, load_robot
from cp_walking.description.robots.talos import build_mjcf as builder
from sim_bridge.physics import BipedSim

G = 9.81
#: the sum of the URDF's link masses [kg]
URDF_MASS = 90.272192
ROBOT_DIR = Path(builder.__file__).resolve().parent


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Iterator[Path]:
    """load_robot's cache directory (robot.CACHE_DIR) for this module: a temporary one."""
    path = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(robot_yaml, "CACHE_DIR", path)
        yield path


@pytest.fixture(scope="module")
def desc(cache):
    return load_robot("talos")


@pytest.fixture(scope="module")
def model_path(desc) -> Path:
    return desc.model_path


@pytest.fixture(scope="module")
def urdf() -> Path:
    return builder.find_urdf()


@pytest.fixture(scope="module")
def talos(desc) -> RobotModel:
    return RobotModel.load(desc)


@pytest.fixture(scope="module")
def nominal(talos):
    """The 12 joint angles of the keyframe "nominal" (pinocchio reads MuJoCo's keyframes)."""
    return np.array(talos.model.referenceConfigurations["nominal"][7:])


def test_the_urdf_comes_from_the_installed_package_and_is_the_known_one(urdf):
    assert urdf.as_posix().endswith("share/" + builder.URDF_IN_SHARE)
    data = urdf.read_bytes()
    assert hashlib.sha256(data).hexdigest() == builder.URDF_SHA256
    assert b"Attribution-NonCommercial-NoDerivs 3.0" in data[:2000]  # why it is not shipped


def test_the_repository_ships_no_urdf_and_no_model_made_of_one():
    description = ROBOT_DIR.parent.parent
    assert not list(description.rglob("*.urdf"))
    assert sorted(p.name for p in ROBOT_DIR.iterdir() if p.is_file()) == [
        "README.md", "__init__.py", "build_mjcf.py", "robot.yaml"]


def test_the_model_is_built_into_the_cache(cache, model_path, urdf):
    key = builder.cache_key(urdf.read_bytes())
    assert model_path == cache / "talos" / key / builder.MODEL_FILE
    assert len(key) == 16 and int(key, 16) >= 0
    assert sorted(os.listdir(model_path.parent)) == [builder.MODEL_FILE]  # no temporary left
    assert builder.URDF_SHA256 in model_path.read_text(encoding="utf-8")[:2000]


def test_robot_yaml_names_are_the_builders(desc):
    assert desc.name == "talos"
    assert desc.joints == tuple(builder.leg_joints())
    assert desc.joints[:6] == tuple(f"leg_left_{k}_joint" for k in range(1, 7))
    assert (desc.base_body, desc.torso_body) == (builder.BASE, builder.TORSO)
    assert desc.imu_site == builder.IMU["site"]
    assert desc.imu_sensors == (builder.IMU["quat"], builder.IMU["gyro"],
                                builder.IMU["accelerometer"])
    assert desc.encoder_templates == builder.ENCODERS
    for side in ("left", "right"):
        assert desc.feet[side] == FootNames(**builder.foot_names(side))
    assert desc.parameters == {}


def test_the_reach_limits_are_reach_limits_fields(desc):
    fields = {f.name for f in dataclasses.fields(ReachLimits)}
    assert set(desc.reach) <= fields
    limits = ReachLimits(**desc.reach)
    assert (limits.max_dx, limits.min_lateral, limits.max_lateral, limits.max_dyaw) == (
        0.40, 0.15, 0.36, 0.6)
    assert (limits.min_com_dz, limits.max_com_dz, limits.max_com_accel) == (-0.15, 0.01, 3.0)


def test_mujoco_loads_it_with_robot_yamls_names(desc):
    sim = BipedSim(robot=desc)  # checks joint, actuator and sensor names and order
    m = sim.model
    assert (m.nq, m.nv, m.nu) == (19, 18, 12)
    assert [m.actuator(i).name for i in range(m.nu)] == list(desc.joints)
    assert m.geom(0).name == "floor"
    robot_geoms = range(1, m.ngeom)
    assert all(m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 1 for g in robot_geoms)


def test_the_name_talos_loads_everywhere(cache):
    talos = RobotModel.load("talos")
    sim = BipedSim(robot="talos")
    assert talos.description.model_path.is_relative_to(cache / "talos")
    assert talos.joint_names == talos.description.joints
    assert sim.total_mass == pytest.approx(talos.mass, abs=1e-9)


def test_the_nodes_parameter_robot_talos_gives_talos_joints(cache):
    from cp_walking.ros.node_params import ROBOT_NODES, validate_graph

    params = validate_graph(overrides={node: {"robot": "talos"} for node in ROBOT_NODES})
    for node in ("zmp_admittance_controller", "sim_bridge"):
        assert params[node]["joints"] == list(builder.leg_joints())


def test_pinocchio_loads_the_same_mass_as_mujoco_and_the_urdf(talos, desc, model_path, urdf):
    sim = BipedSim(robot=desc)
    assert talos.joint_names == desc.joints
    assert talos.mass == pytest.approx(URDF_MASS, abs=1e-9)
    assert sim.total_mass == pytest.approx(URDF_MASS, abs=1e-9)
    links = builder.read_urdf(urdf)[0]
    assert sum(link.mass for link in links.values()) == pytest.approx(URDF_MASS, abs=1e-9)
    with warnings.catch_warnings():  # the explicit root joint is deprecated in pinocchio 4
        warnings.simplefilter("ignore", DeprecationWarning)
        explicit = pin.buildModelFromMJCF(str(model_path), pin.JointModelFreeFlyer(), "root")
    explicit = explicit[0] if isinstance(explicit, tuple) else explicit
    assert explicit.nq == 19 and pin.computeTotalMass(explicit) == pytest.approx(URDF_MASS,
                                                                                  abs=1e-9)


def test_com_and_frames_match_mujoco_and_the_urdf_at_random_configurations(talos, desc, urdf):
    """pinocchio (the MJCF) = MuJoCo (the MJCF) = pinocchio (the URDF, the same joints
    locked) to 1e-9: CoM, soles, F/T sensors and IMU."""
    sim = BipedSim(robot=desc)
    ref = builder.urdf_reference(urdf)
    ref_data = ref.createData()
    offset = builder.urdf_origin(urdf)
    rng = np.random.default_rng(1)
    for _ in range(10):
        qpos = np.zeros(19)
        qpos[0:3] = rng.uniform(-1, 1, 3)
        quat = rng.normal(size=4)
        qpos[3:7] = quat / np.linalg.norm(quat)
        qpos[7:] = rng.uniform(talos.q_lower, talos.q_upper)
        sim.data.qpos[:] = qpos
        mujoco.mj_forward(sim.model, sim.data)
        q = mujoco_to_pin_q(qpos)
        com = pin.centerOfMass(talos.model, talos.data, q)
        assert np.max(np.abs(com - sim.true_com())) < 1e-9
        q_urdf = builder.urdf_configuration(ref, q, offset)
        assert np.max(np.abs(pin.centerOfMass(ref, ref_data, q_urdf) - com)) < 1e-9
        pin.framesForwardKinematics(talos.model, talos.data, q)
        pin.framesForwardKinematics(ref, ref_data, q_urdf)
        for side in ("left", "right"):
            sole = talos.data.oMf[talos.sole_frame[side]]
            for placement, (p, rot) in ((sole, sim.sole_pose(side)),
                                        (talos.data.oMf[talos.sensor_frame[side]],
                                         sim.sensor_pose(side))):
                assert np.max(np.abs(placement.translation - p)) < 1e-9
                assert np.max(np.abs(placement.rotation - rot)) < 1e-9
            urdf_sole = ref_data.oMf[ref.getFrameId(f"{side}_sole_link")]
            assert np.max(np.abs(urdf_sole.translation - sole.translation)) < 1e-9
            assert np.max(np.abs(urdf_sole.rotation - sole.rotation)) < 1e-9
        imu = talos.data.oMf[talos.imu_frame]
        imu_site = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, desc.imu_site)
        assert np.max(np.abs(imu.translation - sim.data.site_xpos[imu_site])) < 1e-9


def test_the_soles_parse_with_robot_yamls_names(talos, desc, model_path):
    for side in ("left", "right"):
        foot = read_foot_geometry(model_path, side, desc.feet[side])
        assert foot == talos.foot
        assert (foot.length, foot.width) == pytest.approx((0.21, 0.13))
        assert foot.sensor_height == pytest.approx(0.107)  # F/T at the ankle centre
        assert foot.sole_mass == pytest.approx(0.01)
        assert foot.sole_com_in_sensor == pytest.approx((0.0, 0.0, -0.107))
    g, h = read_world_constants(model_path)
    assert g == pytest.approx(G)
    assert h == talos.nominal_com_height
    assert 0.85 < h < 0.95


def test_the_closed_form_leg_ik_accepts_the_legs_and_finds_the_nominal_posture(talos, nominal):
    """TALOS's legs have the classic layout (hip yaw-roll-pitch intersecting, ankle pitch-roll
    intersecting, no lateral offsets): the analytic IK applies; at the nominal CoM height with
    the soles under the hips it returns the keyframe's posture."""
    for side, y in (("left", 0.085), ("right", -0.085)):
        geo = LegGeometry.from_model(talos, side)
        assert geo.hip == pytest.approx((0.0, y, 0.0))
        assert (geo.thigh, geo.shank, geo.ankle_to_sole) == pytest.approx((0.38, 0.325, 0.107))
    q0 = talos.model.referenceConfigurations["nominal"].copy()
    com = pin.centerOfMass(talos.model, talos.data, q0)  # y = 1.2 mm: the URDF's asymmetry
    assert com[0] == pytest.approx(0.0, abs=1e-5)
    assert com[2] == pytest.approx(talos.nominal_com_height, abs=1e-6)
    res = ClosedFormIK(talos, tol_pos=1e-8).solve(
        np.array([0.0, com[1], talos.nominal_com_height]), np.array([0.0, 0.085, 0.0]), 0.0,
        np.array([0.0, -0.085, 0.0]), 0.0, 0.0, q0)
    assert res.converged
    assert np.max(np.abs(res.joints - nominal)) < 1e-5
    assert nominal[3] == pytest.approx(builder.NOMINAL_KNEE)


def test_standing_on_the_nominal_posture_for_3_s(desc, talos, nominal):
    """Under the servos holding the nominal posture: the base moves < 1 mm, the F/T sensors
    read the weight (plus the soles below them) within 1 %, only the soles touch."""
    sim = BipedSim(robot=desc)
    sim.reset(nominal)
    base = [sim.base_pose()[0]]
    for _ in range(3000):
        sim.step(nominal)
        base.append(sim.base_pose()[0])
    assert np.max(np.linalg.norm(np.array(base) - base[0], axis=1)) < 1e-3
    fl, _ = sim.foot_wrench("left")
    fr, _ = sim.foot_wrench("right")
    assert fl[2] > 0.4 * talos.mass * G and fr[2] > 0.4 * talos.mass * G
    total = fl[2] + fr[2] + 2 * talos.foot.sole_mass * G
    assert total == pytest.approx(talos.mass * G, rel=0.01)
    assert not sim.non_foot_floor_contact()
    assert not sim.has_fallen(0.45)
    assert np.max(np.abs(sim.joint_positions() - sim.data.ctrl)) < 1e-3
    assert np.all(np.abs(sim.joint_efforts()) < sim.model.actuator_forcerange[:, 1])


def test_a_fallen_talos_touches_the_floor_with_its_body(desc, nominal):
    sim = BipedSim(robot=desc)
    sim.reset(nominal)
    sim.data.qpos[2] = 0.2
    sim.data.qpos[3:7] = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)  # on its side
    mujoco.mj_forward(sim.model, sim.data)
    assert sim.non_foot_floor_contact()


def test_the_builder_is_deterministic(model_path, urdf, tmp_path):
    assert builder.build_mjcf(urdf) == model_path.read_text(encoding="utf-8")
    again = builder.build_model(tmp_path)
    assert again != model_path and again.read_bytes() == model_path.read_bytes()


def test_the_cache_is_reused_and_keyed_by_urdf_and_builder(model_path, urdf, monkeypatch):
    before = model_path.stat().st_mtime_ns

    def no_build(*_: object) -> str:
        raise AssertionError("rebuilt although the cache has the model")

    monkeypatch.setattr(builder, "build_mjcf", no_build)
    assert builder.build_model(model_path.parent.parent) == model_path
    assert model_path.stat().st_mtime_ns == before
    data = urdf.read_bytes()
    source = Path(builder.__file__).read_bytes()
    assert builder.cache_key(data) == builder.cache_key(data, source) == model_path.parent.name
    assert builder.cache_key(data + b"\n") != model_path.parent.name  # another URDF
    assert builder.cache_key(data, source + b"\n") != model_path.parent.name  # another builder


def test_another_urdf_is_built_with_a_warning(urdf, tmp_path, monkeypatch):
    other = tmp_path / "talos_reduced_box.urdf"
    other.write_bytes(urdf.read_bytes() + b"<!-- another version -->\n")
    monkeypatch.setattr(builder, "find_urdf", lambda: other)
    with pytest.warns(UserWarning, match="not the URDF this builder was checked against"):
        path = builder.build_model(tmp_path / "cache")
    assert path.parent.name == builder.cache_key(other.read_bytes())
    assert hashlib.sha256(other.read_bytes()).hexdigest() in path.read_text(encoding="utf-8")


def test_without_example_robot_data_the_error_names_the_package(monkeypatch, tmp_path):
    def missing(name: str) -> None:
        raise builder.importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(builder.importlib.metadata, "distribution", missing)
    monkeypatch.setattr(builder, "_prefixes", lambda: [tmp_path])
    with pytest.raises(FileNotFoundError, match="pip install 'example-robot-data>=5,<7'"):
        builder.find_urdf()
    # through the robot YAML: robot.py loads the builder from its file as a module of its own
    monkeypatch.setattr(robot_yaml, "CACHE_DIR", tmp_path / "cache")
    load_robot("talos")  # registers it (its URDF search uses the patched importlib.metadata)
    monkeypatch.setattr(sys.modules["cp_walking_robot_builder_talos"], "_prefixes",
                        lambda: [tmp_path])
    with pytest.raises(RobotDescriptionError, match="example-robot-data is not installed"):
        load_robot("talos")
    with pytest.raises(RobotModelError, match="model_builder"):
        RobotModel.load("talos")


def test_the_command_line_builds_into_a_cache(tmp_path, capsys, model_path):
    assert builder.main(["--cache", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    built = tmp_path / model_path.parent.name / builder.MODEL_FILE
    assert str(built) in out and built.read_bytes() == model_path.read_bytes()


def test_the_check_report_passes(model_path, urdf):
    report = builder.check_report(model_path, urdf, seconds=0.5)
    assert all(c.ok for c in report), "\n".join(str(c) for c in report)


def test_a_copy_of_the_package_data_builds_the_same(tmp_path, urdf, model_path, monkeypatch):
    """Found anywhere below a prefix's share/ (a ROS or conda install), the URDF makes the
    same model."""
    copy = tmp_path / "prefix" / "share" / builder.URDF_IN_SHARE
    copy.parent.mkdir(parents=True)
    shutil.copyfile(urdf, copy)
    monkeypatch.setattr(builder.importlib.metadata, "distribution",
                        lambda name: (_ for _ in ()).throw(
                            builder.importlib.metadata.PackageNotFoundError(name)))
    monkeypatch.setattr(builder, "_prefixes", lambda: [tmp_path / "prefix"])
    assert builder.find_urdf() == copy.resolve()
    assert builder.build_model(tmp_path / "cache").read_bytes() == model_path.read_bytes()
