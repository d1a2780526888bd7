"""The compliant plant (sim_bridge/plant.py, plant_model.py): the simulated model it builds
against what the parameters ask for, the ankle spring's static deflection tau / k, the
controller's unchanged view (joints, encoders, pinocchio model), bad values, and the paper plan
walked with the compliant preset."""

from __future__ import annotations

import json
import math
from typing import Any

import mujoco
import numpy as np
import pytest

from cp_walking.core.errors import ParameterError
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE, load_node_params
from cp_walking.core.pipeline import initial_configuration
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.description import JOINT_NAMES, MODEL_PATH
from cp_walking.ros.node_params import check_graph
from sim_bridge.config import SIM_BRIDGE_PARAMS
from sim_bridge.physics import BipedSim, simulated_robot
from sim_bridge.plant import (
    BIPED_MASS,
    HRP2_ANKLE_DAMPING,
    HRP2_ANKLE_STIFFNESS,
    HRP2_MASS,
    PITCH_SUFFIX,
    PLANT_PRESETS,
    ROLL_SUFFIX,
    Plant,
    mass_scaled,
    spring_joint_names,
)
from sim_bridge.plant_model import SPRING_ARMATURE

SOLES = ("left_sole", "right_sole")
G = 9.81


def _params(**values: Any) -> dict:
    """The sim_bridge parameters of the package's params file with ``values`` over them."""
    return load_node_params("sim_bridge", SIM_BRIDGE_PARAMS, DEFAULT_PARAMS_FILE, values)


def _q0() -> np.ndarray:
    return initial_configuration(RobotModel.load(), load_plan(CONFIG_DIR / "paper_plan.yaml"))


def test_the_default_plant_is_rigid_and_builds_nothing() -> None:
    p = _params()
    assert (p["ankle_stiffness"], p["ankle_damping"], p["servo_bandwidth"]) == (0.0, 0.0, 0.0)
    assert Plant.from_params(p).is_rigid and Plant(**PLANT_PRESETS["rigid"]).is_rigid
    sim = simulated_robot(p)
    ref = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    assert (sim.model.nq, sim.model.nv, sim.model.na, sim.model.njnt) == \
        (ref.nq, ref.nv, ref.na, ref.njnt) == (19, 18, 0, 13)
    assert sim.spring_joints == {}
    assert np.array_equal(sim.model.jnt_stiffness, ref.jnt_stiffness)
    assert np.array_equal(sim.model.dof_damping, ref.dof_damping)
    assert np.array_equal(sim.model.actuator_dyntype, ref.actuator_dyntype)


def test_the_compliant_model_has_the_springs_it_was_asked_for() -> None:
    preset = PLANT_PRESETS["compliant"]
    k, c = preset["ankle_stiffness"], preset["ankle_damping"]
    sim = simulated_robot(_params(**PLANT_PRESETS["compliant"]))
    m = sim.model
    assert (m.nq, m.nv, m.nu, m.na) == (23, 22, 12, 0)
    names = [n for s in SOLES for n in spring_joint_names(s)]
    assert sorted(sim.spring_joints) == sorted(names)
    for sole in SOLES:
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, sole)
        for name, axis in zip(spring_joint_names(sole), ((0, 1, 0), (1, 0, 0)), strict=True):
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            dof = int(m.jnt_dofadr[j])
            assert int(m.jnt_bodyid[j]) == body
            assert int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)
            assert np.array_equal(m.jnt_axis[j], axis)
            assert np.array_equal(m.jnt_pos[j], np.zeros(3))  # through the F/T site
            assert m.jnt_stiffness[j] == k and m.qpos_spring[m.jnt_qposadr[j]] == 0.0
            assert m.dof_damping[dof] == c
            assert m.dof_armature[dof] == SPRING_ARMATURE
            assert not m.jnt_limited[j]
    ref = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    # the rest of the robot is the MJCF's: bodies, masses, sensors, actuators
    assert np.array_equal(m.body_mass, ref.body_mass)
    assert (m.nsensordata, m.nsensor) == (ref.nsensordata, ref.nsensor)
    assert np.array_equal(m.actuator_gainprm, ref.actuator_gainprm)
    assert np.array_equal(m.actuator_dyntype, ref.actuator_dyntype)  # no servo lag asked for


def test_the_plant_composes_with_the_model_error_and_the_terrain(tmp_path) -> None:  # noqa: ANN001
    from cp_walking.core.terrain import generate
    from cp_walking.core.terrain.world import dump_world
    from sim_bridge.terrain import TERRAIN_PREFIX

    world, _ = generate.stairs(0.05, 0.3, 2)
    path = tmp_path / "world.yaml"
    path.write_text(dump_world(world))
    plant = {**PLANT_PRESETS["compliant"], "servo_bandwidth": 30.0}
    sim = simulated_robot(_params(**plant, model_mass_scale=1.1, world=str(path)))
    ref = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    m = sim.model
    assert len(sim.spring_joints) == 4 and m.na == 12
    assert np.allclose(m.body_mass[1:], 1.1 * ref.body_mass[1:], rtol=1e-12)
    assert sum(m.geom(g).name.startswith(TERRAIN_PREFIX) for g in range(m.ngeom)) == \
        len(world.boxes())


def test_the_servo_lag_is_a_first_order_filter_of_the_asked_bandwidth() -> None:
    sim = simulated_robot(_params(servo_bandwidth=8.0))
    m = sim.model
    assert (m.nq, m.na) == (19, 12)
    assert np.all(m.actuator_dyntype == int(mujoco.mjtDyn.mjDYN_FILTEREXACT))
    assert np.allclose(m.actuator_dynprm[:, 0], 1.0 / (2.0 * math.pi * 8.0), rtol=0, atol=0)
    assert np.all(m.actuator_actearly)
    q0 = _q0()
    sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0))
    assert np.array_equal(sim.data.act, q0[7:])  # the filter starts at rest at the posture
    # a step of the reference: the filter state follows 1 - exp(-t / tau)
    target = q0[7:].copy()
    target[3] += 0.01  # left knee
    n = 20
    for _ in range(n):
        sim.step(target)
    tau = 1.0 / (2.0 * math.pi * 8.0)
    expected = q0[10] + 0.01 * (1.0 - math.exp(-n * m.opt.timestep / tau))
    assert sim.data.act[3] == pytest.approx(expected, abs=1e-12)


def test_the_controller_sees_the_same_robot_joints_and_encoders() -> None:
    sim = simulated_robot(_params(**PLANT_PRESETS["compliant"]))
    rigid = BipedSim()
    q0 = _q0()
    for s in (sim, rigid):
        s.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0))
    assert sim.joint_positions().shape == rigid.joint_positions().shape == (12,)
    assert np.array_equal(sim.joint_positions(), rigid.joint_positions())
    # a spring deflection moves the sole, not the encoders
    for name, (qadr, _) in sim.spring_joints.items():
        sim.data.qpos[qadr] = 0.02 if name.endswith(PITCH_SUFFIX) else -0.01
    mujoco.mj_forward(sim.model, sim.data)
    assert np.array_equal(sim.joint_positions(), rigid.joint_positions())
    assert not np.allclose(sim.sole_pose("left")[1], rigid.sole_pose("left")[1])
    # the controller's model is the MJCF file's: 12 joints, nq 19
    robot = RobotModel.load()
    assert robot.model.nq == 19 and tuple(robot.model.names[2:]) == tuple(JOINT_NAMES)


def _upper_body_com_x(sim: BipedSim) -> tuple[float, float]:
    """(mass [kg], CoM x [m]) of every body above the ankle springs (all but the soles)."""
    m, d = sim.model, sim.data
    soles = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, s) for s in SOLES}
    bodies = [b for b in range(1, m.nbody) if b not in soles]
    mass = float(sum(m.body_mass[b] for b in bodies))
    return mass, float(sum(m.body_mass[b] * d.xipos[b][0] for b in bodies)) / mass


def test_standing_each_spring_deflects_by_its_torque_over_k() -> None:
    k, c = 352.1, 100.0  # the preset's stiffness, near-critical damping: at rest within 6 s
    sim = simulated_robot(_params(ankle_stiffness=k, ankle_damping=c))
    q0 = _q0()
    q = q0[7:].copy()
    for i in (4, 10):  # ankle pitch -0.03 rad (toes up): the robot leans forward
        q[i] -= 0.03
    sim.reset(q, (float(q0[0]), float(q0[1]), 0.0))
    for _ in range(6000):
        sim.step(q)
    assert np.max(np.abs(sim.data.qvel)) < 1e-5  # at rest
    mujoco.mj_forward(sim.model, sim.data)  # the sensors of this state
    deflection = {n: float(sim.data.qpos[a]) for n, (a, _) in sim.spring_joints.items()}
    # the whole weight's offset: the gravity moment of the upper body about the spring axes
    # (both at the F/T sites, the same x) is held by the two pitch springs
    mass, com_x = _upper_body_com_x(sim)
    axis_x = float(np.mean([sim.sensor_pose(s)[0][0] for s in ("left", "right")]))
    moment = mass * G * (com_x - axis_x)
    # the lean loads them: 0.03 rad moves the CoM about 25 mm forward, and the springs' own tilt
    # (gravity acting on it) twice that
    assert moment > 15.0
    pitch_sum = deflection["left_sole" + PITCH_SUFFIX] + deflection["right_sole" + PITCH_SUFFIX]
    assert -k * pitch_sum == pytest.approx(moment, rel=2e-3)
    # each spring on its own: tau / k, tau the torque the F/T sensor (on the spring axis) reads:
    # the sole's torque on the ankle, the spring's k q
    for side in ("left", "right"):
        _, torque = sim.foot_wrench(side)  # in the sole frame
        assert deflection[f"{side}_sole{PITCH_SUFFIX}"] == pytest.approx(torque[1] / k,
                                                                         rel=1e-4)
        assert deflection[f"{side}_sole{ROLL_SUFFIX}"] == pytest.approx(torque[0] / k,
                                                                        rel=1e-3, abs=1e-7)
    # the encoders read the commanded posture within the servos' error tau / kp (0.2 mrad at
    # the knees), not the springs' tilt (36 mrad each)
    assert np.max(np.abs(sim.joint_positions() - q)) < 0.01 * abs(pitch_sum) / 2


def test_the_preset_is_hrp2s_flexibility_scaled_by_mass() -> None:
    from sim_bridge.plant import HRP2_OLD_ANKLE_DAMPING, HRP2_OLD_ANKLE_STIFFNESS, HRP2_OLD_MASS

    old = PLANT_PRESETS["compliant_stiffer"]
    assert old["ankle_stiffness"] == pytest.approx(
        HRP2_OLD_ANKLE_STIFFNESS * BIPED_MASS / HRP2_OLD_MASS, abs=0.05)
    assert old["ankle_damping"] == pytest.approx(
        HRP2_OLD_ANKLE_DAMPING * BIPED_MASS / HRP2_OLD_MASS, abs=0.005)
    p = PLANT_PRESETS["compliant"]
    assert p["ankle_stiffness"] == pytest.approx(HRP2_ANKLE_STIFFNESS * BIPED_MASS / HRP2_MASS,
                                                 abs=0.05)
    assert p["ankle_damping"] == pytest.approx(mass_scaled(HRP2_ANKLE_DAMPING, BIPED_MASS),
                                               abs=0.005)
    assert p["servo_bandwidth"] == 0.0
    # BIPED_MASS is the model's mass
    assert BipedSim().total_mass == pytest.approx(BIPED_MASS, abs=1e-9)


@pytest.mark.parametrize(("name", "value"), [("ankle_stiffness", -1.0),
                                             ("ankle_damping", float("nan")),
                                             ("servo_bandwidth", float("inf")),
                                             ("servo_bandwidth", -5.0)])
def test_a_bad_value_names_the_parameter(name: str, value: float) -> None:
    with pytest.raises(ParameterError, match=f"'{name}'"):
        _params(**{name: value})


def test_damping_without_stiffness_is_refused() -> None:
    p = _params(ankle_damping=5.0)
    with pytest.raises(ParameterError, match="'ankle_damping'.*'ankle_stiffness'"):
        check_graph({"sim_bridge": p})
    with pytest.raises(ParameterError, match="'ankle_damping'"):
        Plant.from_params(p)


#: [N m/rad], [N m s/rad]: a bush 8.5x stiffer than the preset's, with its damping ratio c / k; the
#: extended law walks the paper plan from about 2000 N m/rad on, the LIP law from about 10000
#: (resource/docs/results.md, "Compliant plant")
STIFF_BUSH = {"ankle_stiffness": 3000.0, "ankle_damping": 75.0, "servo_bandwidth": 0.0}


@pytest.mark.slow
def test_the_paper_plan_walks_in_process_on_a_compliant_plant() -> None:
    from cp_walking.app.runner import run_walk

    plan = load_plan(CONFIG_DIR / "paper_plan.yaml")
    res = run_walk(plan, "extended", overrides={"sim_bridge": STIFF_BUSH})
    m = res.metrics
    assert not m["fell"] and m["steps_completed"] == m["steps_planned"], m["fall_detection"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="known limitation (resource/docs/results.md, "
                   "'Compliant plant'): with "
                   "HRP-2's ankle flexibility the controller, which models a rigid robot, "
                   "falls on the paper plan with either law")
@pytest.mark.parametrize("law", ["lip", "extended"])
def test_the_paper_plan_with_the_compliant_preset(law: str) -> None:
    from cp_walking.app.runner import run_walk

    plan = load_plan(CONFIG_DIR / "paper_plan.yaml")
    res = run_walk(plan, law, overrides={"sim_bridge": PLANT_PRESETS["compliant"]})
    m = res.metrics
    assert not m["fell"] and m["steps_completed"] == m["steps_planned"], m["fall_detection"]


def test_simulate_and_launch_take_the_preset_by_name() -> None:
    from cp_walking.app.cli import build_parser
    from cp_walking.app.plant_args import plant_params

    parser = build_parser()
    for command in ("simulate", "launch"):
        assert parser.parse_args([command, "--plant", "compliant"]).plant == "compliant"
        assert parser.parse_args([command]).plant is None  # the params file's values
        with pytest.raises(SystemExit) as exc:
            parser.parse_args([command, "--plant", "soft"])
        assert exc.value.code == 2
    assert plant_params("compliant") == PLANT_PRESETS["compliant"]
    assert plant_params(None) == {}
    # a preset is plain sim_bridge parameters: the override a campaign passes
    p = _params(**plant_params("compliant"))
    assert Plant.from_params(p) == Plant(**PLANT_PRESETS["compliant"])


@pytest.mark.slow
def test_lockstep_graph_on_the_compliant_plant_equals_run_walk(tmp_path) -> None:  # noqa: ANN001
    """``launch --plant compliant``: the bridge builds the same plant as ``simulate --plant``
    (its parameters forwarded), and the lockstep graph's ground truth equals the in-process
    walk's bit for bit; the bag records the preset."""
    from cp_walking.app.launch.graph import run_launch
    from cp_walking.app.runner import run_walk
    from cp_walking.ros.bags.reader import open_bag

    path = CONFIG_DIR / "paper_plan.yaml"
    graph = run_launch(path, "extended", "lockstep", 2.0, progress=False, isolated=True,
                       compose="all", plant="compliant", record=str(tmp_path / "bag"))
    assert graph.log is not None, graph.message
    assert json.loads(open_bag(tmp_path / "bag").run_info["plant"]) == {
        "preset": "compliant", **PLANT_PRESETS["compliant"]}
    ref = run_walk(load_plan(path), "extended",
                   overrides={"sim_bridge": PLANT_PRESETS["compliant"]})
    n = graph.log.n
    assert np.array_equal(ref.log.column("com_true")[:n], graph.log.column("com_true"))
    rigid = run_walk(load_plan(path), "extended")
    assert not np.array_equal(rigid.log.column("com_true")[:n], graph.log.column("com_true"))
    bad = run_launch(path, "extended", "lockstep", 1.0, progress=False, isolated=True,
                     plant="soft")
    assert bad.code == 2 and "--plant must be one of" in bad.message
