"""The world file, the terrain built into the MuJoCo model (MjSpec) and the generated plans
(issue 21): the builder against the model it makes, footholds on the surfaces."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from cp_walking.core.plan.footsteps import load_plan
from cp_walking.core.terrain import generate
from cp_walking.core.terrain.world import (
    Blocks,
    Box,
    Slope,
    Stairs,
    World,
    WorldError,
    dump_world,
    load_world,
    world_from_dict,
)
from cp_walking.description import MODEL_PATH
from sim_bridge.physics import BipedSim, simulated_robot
from sim_bridge.terrain import TERRAIN_PREFIX, box_quat, model_with_world

MIXED = World((Stairs(0.1, 0.3, 3, start_x=0.15), Slope(math.radians(10), 1.0, start_x=3.0),
               Blocks(0.02, 0.25, 7, start_x=5.0, length=1.0),
               Box((1.0, 1.5, 0.05), (0.4, 0.3, 0.1), yaw=0.3, pitch=0.05, roll=-0.1)))


def _ray_down(model: mujoco.MjModel, x: float, y: float) -> tuple[float, str]:
    """(z [m], geom name) of the first static geom straight below (x, y, 2 m)."""
    data = mujoco.MjData(model)
    data.qpos[2] = 100.0  # the robot (free base) out of the way
    mujoco.mj_forward(model, data)
    gid = np.array([-1], dtype=np.int32)
    d = mujoco.mj_ray(model, data, np.array((x, y, 2.0)), np.array((0.0, 0.0, -1.0)), None, 1,
                      -1, gid)
    return 2.0 - d, model.geom(int(gid[0])).name


def test_world_yaml_round_trip():
    text = dump_world(MIXED, "a header\nof two lines")
    assert text.startswith("# a header\n# of two lines\nworld:")
    assert world_from_dict(yaml.safe_load(text)) == MIXED


@pytest.mark.parametrize("feature, message", [
    ({"type": "stairs", "rise": 0.1, "run": 0.3}, r"feature 0 \(stairs\) field 'count': "
     "missing field"),
    ({"type": "stairs", "rise": 0.1, "run": 0.3, "count": 2, "steps": 1},
     "field 'steps': unknown field"),
    ({"type": "stairs", "rise": -0.1, "run": 0.3, "count": 2}, "field 'rise': must be > 0"),
    ({"type": "stairs", "rise": 0.1, "run": 0.3, "count": 2, "direction": "left"},
     "field 'direction': must be up or down"),
    ({"type": "slope", "angle": 2.0, "length": 1.0}, r"field 'angle': must be in \(0, pi/2\)"),
    ({"type": "blocks", "height": 0.02, "size": 0.2, "seed": 1, "level": 0.01},
     "field 'level'"),
    ({"type": "box", "center": [0, 0], "size": [1, 1, 1]}, "field 'center': must be a list of 3"),
    ({"type": "wall"}, "field 'type': must be one of stairs, slope, blocks, box"),
])
def test_bad_world_names_the_feature_and_field(feature, message, tmp_path: Path):
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump({"world": {"terrain": [feature]}}))
    with pytest.raises(WorldError, match=message):
        load_world(path)


def test_builder_against_the_model_it_makes():
    model = model_with_world(MIXED, MODEL_PATH)
    plain = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    boxes = MIXED.boxes()
    assert model.ngeom == plain.ngeom + len(boxes)
    assert model.geom(0).name == "floor"
    floor = plain.geom("floor")
    for box in boxes:
        g = model.geom(box.name)
        assert g.type[0] == mujoco.mjtGeom.mjGEOM_BOX
        assert g.bodyid[0] == 0  # static, in the world body
        np.testing.assert_allclose(g.pos, box.center, atol=1e-12)
        np.testing.assert_allclose(g.size, box.half, atol=1e-12)
        np.testing.assert_allclose(g.quat, box_quat(box), atol=1e-12)
        for attr in ("friction", "solref", "solimp", "condim", "contype", "conaffinity"):
            np.testing.assert_array_equal(getattr(g, attr), getattr(floor, attr))
    # the robot's own geoms are those of the plain model
    robot = [plain.geom(i).name for i in range(1, plain.ngeom)]
    assert [model.geom(i).name for i in range(1 + len(boxes), model.ngeom)] == robot
    # stairs: box i spans [0.15 + (i-1) 0.3, 0.15 + i 0.3] (the last one + the landing),
    # top at i * 0.1
    st = [b for b in boxes if b.name.startswith("terrain_stairs0_")]
    assert [round(b.center[2] + b.half[2], 12) for b in st] == [0.1, 0.2, 0.3]
    assert [round(b.center[0] - b.half[0], 12) for b in st] == [0.15, 0.45, 0.75]
    assert round(st[-1].center[0] + st[-1].half[0], 12) == 2.05  # 0.15 + 0.9 + 1.0
    # the model's surface is the world's: rays down at the stairs, the ramp and a block
    for x, y in ((0.3, 0.0), (0.95, 0.2), (3.5, 0.1), (3.99, -0.3), (5.1, 0.1), (1.0, 1.5)):
        z_model, name = _ray_down(model, x, y)
        z, _, face = MIXED.surface(x, y)
        assert name == face and z_model == pytest.approx(z, abs=1e-9), (x, y)


def test_slope_geometry():
    a = math.radians(10)
    for direction, x_on_ramp in (("up", 0.5), ("down", 0.5)):
        s = Slope(a, 2.0, direction, start_x=0.0)
        w = World((s,))
        z, n, face = w.surface(x_on_ramp, 0.0)
        assert face == "terrain_slope0_0"
        expect = x_on_ramp * math.tan(a) if direction == "up" else s.height - x_on_ramp * \
            math.tan(a)
        assert z == pytest.approx(expect, abs=1e-12)
        assert math.degrees(math.acos(n[2])) == pytest.approx(10.0)
        plateau_x = 2.5 if direction == "up" else -0.5
        assert w.surface(plateau_x, 0.0)[0] == pytest.approx(s.height, abs=1e-12)


def test_blocks_are_seeded():
    a, b, c = (Blocks(0.02, 0.25, s, length=1.0).tops() for s in (3, 3, 4))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.shape == (4, 4) and a.min() >= 0.0 and a.max() <= 0.04


@pytest.mark.parametrize("make", [
    lambda: generate.stairs(0.15, 0.3, 4),
    lambda: generate.stairs(0.15, 0.3, 4, down=True),
    lambda: generate.slope(math.radians(10), 2.0),
    lambda: generate.slope(math.radians(10), 2.0, down=True),
    lambda: generate.blocks(0.02, 5),
], ids=["stairs_up", "stairs_down", "slope_up", "slope_down", "blocks"])
def test_generated_footholds_lie_on_the_model_surface(make):
    world, plan = make()
    model = model_with_world(world, MODEL_PATH)
    poses = [plan.initial_left, plan.initial_right] + [s.pose for s in plan.steps]
    for p in poses:
        for dx, dy in ((0.0, 0.0), (0.09, 0.04), (-0.09, -0.04)):  # centre and inside corners
            z_model, _ = _ray_down(model, p.x + dx, p.y + dy)
            plane = p.z - math.tan(p.pitch) * dx + math.tan(p.roll) * dy / math.cos(p.pitch)
            assert z_model == pytest.approx(plane, abs=1e-6), (p, dx, dy)
    assert plan.steps[-1].x == plan.steps[-2].x  # the closing step
    assert plan.com_height[0].dz == generate.GAIT.com_dz


def test_slope_footholds_are_pitched_and_stairs_durations():
    _, up = generate.slope(math.radians(10), 2.0)
    on_ramp = [s for s in up.steps if s.z > 0.0 and s.pitch != 0.0]
    assert on_ramp and all(s.pitch == pytest.approx(-math.radians(10)) for s in on_ramp)
    # 0.15 m over 0.9 of the step within half of max_com_accel (1.5 m/s^2):
    # T = sqrt(5.774 * 0.15 / 1.5) / 0.9 = 0.844 -> 0.85 s; 0.10 m: 0.69 s -> the paper's 0.8 s
    assert {s.duration for s in generate.stairs(0.15, 0.3, 4)[1].steps} == {0.85}
    assert {s.duration for s in generate.stairs(0.10, 0.3, 4)[1].steps} == {0.8}
    # 0.15 m at max_com_accel 2: T = sqrt(5.774 * 0.15 / 1) / 0.9 = 1.03 -> 1.05 s
    from dataclasses import replace

    from cp_walking.core.plan.footsteps import DEFAULT_LIMITS
    lim = replace(DEFAULT_LIMITS, max_com_accel=2.0)
    assert generate.step_duration([0.0, 0.15], lim) == pytest.approx(1.05)


@pytest.mark.parametrize("length", [1.0, 1.5, 2.0])
@pytest.mark.parametrize("down", [False, True], ids=["up", "down"])
def test_slope_footholds_keep_clear_of_the_kinks(length: float, down: bool):
    """Every sole keeps SLOPE_CLEARANCE from both kinks (the ramp's ends at start_x and
    start_x + length): a sole whose toe or heel was planned on a kink landed across it after
    the leg odometry's drift down the ramp (resource/docs/limitations.md)."""
    world, plan = generate.slope(math.radians(10), length, down)
    (feature,) = world.terrain
    half = 0.5 * 0.2 + generate.SLOPE_CLEARANCE  # half the biped's sole + the clearance
    kinks = (feature.start_x, feature.start_x + length)
    xs = [s.x for s in plan.steps]
    for x in xs:
        for k in kinks:
            assert x + half <= k + 1e-9 or x - half >= k - 1e-9, (x, k)
    assert all(0.0 <= b - a <= 0.45 for a, b in zip(xs, xs[1:], strict=False))  # in reach
    assert 0.6 in xs and 0.8 in xs  # clean grid points (0.2 m) stay where they were


def test_a_tread_shorter_than_the_sole_is_refused():
    with pytest.raises(WorldError, match="straddles an edge"):
        generate.stairs(0.1, 0.18, 3)


def test_sim_stands_on_the_top_platform():
    world, plan = generate.stairs(0.15, 0.3, 4, down=True)
    assert plan.initial_height == pytest.approx(0.6)
    from cp_walking.core.model.robot_model import RobotModel
    from cp_walking.core.pipeline import initial_configuration

    sim = BipedSim(model=model_with_world(world, MODEL_PATH))
    q0 = initial_configuration(RobotModel.load(), plan)
    sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0), plan.initial_height)
    for _ in range(300):
        sim.step(q0[7:])
    weight = sim.total_mass * 9.81
    support = sim.sole_floor_force_truth("left") + sim.sole_floor_force_truth("right")
    assert support == pytest.approx(weight, rel=0.05)
    assert not sim.has_fallen(0.45 + 0.6) and not sim.non_foot_floor_contact()
    assert sim.sole_pose("left")[0][2] == pytest.approx(0.6, abs=2e-3)
    tilt, edge = sim.sole_contact_truth()
    assert tilt < 0.01 and edge == 0.0


def test_no_world_is_the_plain_model():
    params = {"world": ""}
    from sim_bridge.config import SIM_BRIDGE_PARAMS

    for spec in SIM_BRIDGE_PARAMS:
        params.setdefault(spec.name, spec.default)
    sim = simulated_robot(params)
    plain = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    assert sim.model.ngeom == plain.ngeom
    assert not any(sim.model.geom(i).name.startswith(TERRAIN_PREFIX)
                   for i in range(sim.model.ngeom))


def test_terrain_cli(tmp_path: Path):
    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "cp_walking.app.cli", "terrain", *args],
                              capture_output=True, text=True, timeout=120)

    out = tmp_path / "st"
    res = run("stairs", "--rise", "0.1", "--run", "0.3", "--count", "3", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert load_world(out / "world.yaml") == generate.stairs(0.1, 0.3, 3)[0]
    assert load_plan(out / "plan.yaml") == generate.stairs(0.1, 0.3, 3)[1]
    assert "cp-walking terrain stairs --rise 0.1" in (out / "plan.yaml").read_text()
    for args in (("slope", "--angle", "10", "--length", "1.5", "--down"),
                 ("blocks", "--height", "0.02", "--seed", "3")):
        res = run(*args, "--out", str(tmp_path / args[0]))
        assert res.returncode == 0, res.stderr
        load_plan(tmp_path / args[0] / "plan.yaml")
    res = run("stairs", "--rise", "0.2", "--run", "0.3", "--count", "3", "--out",
              str(tmp_path / "high"))
    assert res.returncode == 2
    assert res.stderr.strip() == ("cp-walking terrain stairs: step 0 field 'z': step height "
                                  "+0.200 m relative to the stance foothold exceeds the "
                                  "robot's limit of 0.15 m")
    assert not (tmp_path / "high").exists()


def test_simulate_refuses_a_bad_world(tmp_path: Path):
    bad = tmp_path / "w.yaml"
    bad.write_text("world:\n  terrain:\n    - {type: stairs, rise: 0.1}\n")
    res = subprocess.run([sys.executable, "-m", "cp_walking.app.cli", "simulate", "--world",
                          str(bad)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "feature 0 (stairs) field 'run': missing field" in res.stderr


@pytest.mark.slow
def test_lockstep_graph_on_a_world_equals_run_walk(tmp_path: Path):
    """``launch --world``: the bridge builds the same terrain as ``simulate --world``; the
    robot stands on the top platform of stairs down (0.6 m) for 1.2 s, before its first step,
    and the lockstep graph's ground truth equals the in-process walk's bit for bit; the bag
    records the world."""
    from cp_walking.app.launch.graph import run_launch
    from cp_walking.app.runner import run_walk
    from cp_walking.core.plan.footsteps import save_plan

    world, plan = generate.stairs(0.15, 0.3, 4, down=True)
    w, p = tmp_path / "world.yaml", tmp_path / "plan.yaml"
    w.write_text(dump_world(world))
    save_plan(plan, p)
    graph = run_launch(p, "extended", "lockstep", 1.2, progress=False, isolated=True,
                       compose="all", world=w, record=str(tmp_path / "bag"))
    assert graph.log is not None, graph.message
    from cp_walking.ros.bags.reader import open_bag

    assert open_bag(tmp_path / "bag").run_info["world"] == w.read_text()  # for report --video
    ref = run_walk(plan, "extended", overrides={"sim_bridge": {"world": str(w)}})
    n = graph.log.n
    a, b = ref.log.column("com_true")[:n], graph.log.column("com_true")
    assert np.array_equal(a, b)
    assert b[:, 2].min() > 0.6 + 0.7  # standing on the platform, not fallen from it
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: {terrain: [{type: slope}]}\n")
    res = run_launch(p, "extended", "lockstep", 1.2, progress=False, isolated=True, world=bad)
    assert res.code == 2 and "field 'angle': missing field" in res.message
