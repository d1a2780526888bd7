"""Footstep plan types, YAML/dict round trip and validation errors naming step and field."""

import copy
import json
import math

import numpy as np
import pytest
import yaml

from cp_walking.core.errors import PlanError
from cp_walking.core.plan.com_height import ComHeightKnot
from cp_walking.core.plan.footsteps import (
    DEFAULT_LIMITS,
    FootPose,
    Footstep,
    FootstepPlan,
    ReachLimits,
    dump_plan,
    feet_before_steps,
    load_plan,
    plan_from_dict,
    plan_to_dict,
    save_plan,
    straight_plan,
    turning_plan,
    validate_plan,
)

CONFIGS = ["config/paper_plan.yaml", "config/plan_long_30cm.yaml", "config/plan_turn_15deg.yaml",
           "config/suite/15_com_bobbing_4cm.yaml", "config/suite/16_com_lowering_5cm.yaml"]
BOBBING = "config/suite/15_com_bobbing_4cm.yaml"
LOWERING = "config/suite/16_com_lowering_5cm.yaml"


@pytest.mark.parametrize("path", CONFIGS)
def test_config_plans_load_and_round_trip(path, tmp_path):
    plan = load_plan(path)
    assert plan_from_dict(plan_to_dict(plan)) == plan
    json.dumps(plan_to_dict(plan))  # plain types (the planner node sends it)
    out = tmp_path / "p.yaml"
    save_plan(plan, out)
    assert load_plan(out) == plan
    assert plan_from_dict(yaml.safe_load(dump_plan(plan))) == plan


def test_paper_plan_content():
    plan = load_plan("config/paper_plan.yaml")
    assert plan.initial_left == FootPose(0.0, 0.1, 0.0)
    assert plan.initial_right == FootPose(0.0, -0.1, 0.0)
    assert [(s.side, s.x, s.y) for s in plan.steps] == [
        ("right", 0.2, -0.1), ("left", 0.4, 0.1), ("right", 0.6, -0.1), ("left", 0.8, 0.1)]
    assert all(s.duration == 0.8 for s in plan.steps)
    assert plan.t_init == 0.8 and plan.t_final == pytest.approx(1.5)
    gen = straight_plan(4, 0.2, 0.8)
    for a, b in zip(gen.steps, plan.steps, strict=True):
        assert (a.side, a.yaw, a.duration) == (b.side, b.yaw, b.duration)
        assert a.x == pytest.approx(b.x) and a.y == pytest.approx(b.y)


def test_other_configs_content():
    long = load_plan("config/plan_long_30cm.yaml")
    assert len(long.steps) == 8 and all(s.duration == 0.6 for s in long.steps)
    assert [s.x for s in long.steps] == pytest.approx([0.3 * k for k in range(1, 9)])
    turn = load_plan("config/plan_turn_15deg.yaml")
    assert len(turn.steps) == 8
    yaws = [s.yaw for s in turn.steps]
    assert yaws == pytest.approx([math.radians(15) * k for k in range(1, 9)], abs=1e-4)


def test_generators():
    t = turning_plan(8, 0.15, math.radians(15))
    assert t.steps[-1].yaw == pytest.approx(math.radians(120))
    c = straight_plan(4, 0.2, 0.8, closing_step=True)
    assert len(c.steps) == 5 and c.steps[-1].side == "right"
    assert c.steps[-1].x == pytest.approx(0.8)
    final = feet_before_steps(c)[-1]
    assert final["left"].x == pytest.approx(final["right"].x)
    with pytest.raises(PlanError, match="field 'yaw'"):
        turning_plan(4, 0.15, 0.7)
    with pytest.raises(PlanError, match="step 0 field 'x'"):
        straight_plan(8, 0.3, 0.6, limits=ReachLimits(max_dx=0.25))


def base():
    return plan_to_dict(load_plan("config/paper_plan.yaml"))


def _set(i, key, value):
    def f(d):
        d["plan"]["steps"][i][key] = value
    return f


def _del(i, key):
    def f(d):
        del d["plan"]["steps"][i][key]
    return f


BAD_STEPS = {
    "negative duration": (_set(3, "duration", -0.1), 3, "duration", "must be > 0, got -0.1"),
    "zero duration": (_set(1, "duration", 0.0), 1, "duration", "> 0"),
    "nan x": (_set(1, "x", math.nan), 1, "x", "finite"),
    "inf y": (_set(0, "y", -math.inf), 0, "y", "finite"),
    "inf yaw": (_set(2, "yaw", math.inf), 2, "yaw", "finite"),
    "string x": (_set(1, "x", "abc"), 1, "x", "number"),
    "bool duration": (_set(1, "duration", True), 1, "duration", "number"),
    "forward reach": (_set(0, "x", 0.5), 0, "x", "beyond reach"),
    "backward reach": (_set(1, "x", -0.3), 1, "x", "beyond reach"),
    "lateral reach": (_set(0, "y", -0.55), 0, "y", "beyond reach"),
    "crossing": (_set(0, "y", 0.15), 0, "y", "crossing"),
    "overlap": (_set(0, "y", 0.02), 0, "y", "overlap"),
    "too close": (_set(0, "y", -0.01), 0, "y", "below"),
    "side repeated": (_set(1, "side", "right"), 1, "side", "alternate"),
    "bad side": (_set(0, "side", "middle"), 0, "side", "'left' or 'right'"),
    "unknown field": (_set(2, "foo", 1.0), 2, "foo", "unknown field"),
    "missing field": (_del(3, "duration"), 3, "duration", "missing"),
    "yaw too large": (_set(0, "yaw", 0.7), 0, "yaw", "yaw change"),
}


@pytest.mark.parametrize("case", sorted(BAD_STEPS))
def test_bad_step_names_step_and_field(case):
    mutate, idx, field, text = BAD_STEPS[case]
    d = base()
    mutate(d)
    with pytest.raises(PlanError) as exc:
        plan_from_dict(d)
    msg = str(exc.value)
    assert msg.startswith(f"step {idx} field '{field}':"), msg
    assert text in msg, msg
    assert exc.value.step_index == idx and exc.value.field_name == field


def test_exact_message_format():
    d = base()
    d["plan"]["steps"][3]["duration"] = -0.1
    with pytest.raises(PlanError, match=r"^step 3 field 'duration': must be > 0, got -0.1$"):
        plan_from_dict(d)


def test_rotated_swing_foot_overlap_uses_yaw():
    d = base()
    # stance left foot at y = 0.1: 13 cm apart laterally but rotated into the stance sole
    d["plan"]["steps"][0].update(y=-0.03, yaw=-0.55)
    with pytest.raises(PlanError, match="step 0 field 'y': soles overlap"):
        plan_from_dict(d)
    d["plan"]["steps"][0].update(y=-0.03, yaw=0.0)  # same distance, aligned: valid
    plan_from_dict(d)


def test_first_step_may_use_either_side():
    d = base()
    for s in d["plan"]["steps"]:
        s["side"] = "left" if s["side"] == "right" else "right"
        s["y"] = -s["y"]
    plan = plan_from_dict(d)
    assert plan.steps[0].side == "left"


PLAN_LEVEL = {
    "t_init": (lambda d: d["plan"].update(t_init=-1.0), "t_init"),
    "t_final": (lambda d: d["plan"].update(t_final=math.nan), "t_final"),
    "unknown plan key": (lambda d: d["plan"].update(speed=1.0), "speed"),
    "unknown top key": (lambda d: d.update(other=1), "other"),
    "initial crossing": (lambda d: d["plan"]["initial"]["left"].update(y=-0.2), "left.y"),
    "initial unknown": (lambda d: d["plan"]["initial"]["right"].update(height=0.0), "height"),
    "steps not list": (lambda d: d["plan"].update(steps={"a": 1}), "steps"),
}


@pytest.mark.parametrize("case", sorted(PLAN_LEVEL))
def test_bad_plan_level_fields(case):
    mutate, field = PLAN_LEVEL[case]
    d = copy.deepcopy(base())
    mutate(d)
    with pytest.raises(PlanError, match=f"field '{field}'"):
        plan_from_dict(d)


def test_yaml_nan_and_empty_steps(tmp_path):
    text = (
        "plan:\n"
        "  initial: {left: {x: 0.0, y: 0.1, yaw: 0.0}, right: {x: 0.0, y: -0.1, yaw: 0.0}}\n"
        "  t_init: 0.8\n  t_final: 1.5\n  steps:\n"
        "    - {side: right, x: .nan, y: -0.1, yaw: 0.0, duration: 0.8}\n")
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(PlanError, match="step 0 field 'x': must be finite"):
        load_plan(p)
    p.write_text(text.split("  steps:")[0] + "  steps: []\n")
    assert load_plan(p).steps == ()


def test_validate_plan_on_constructed_plan():
    plan = FootstepPlan(FootPose(0, 0.1), FootPose(0, -0.1),
                        [Footstep("right", 0.2, -0.1, 0.0, 0.8)], 0.8, 1.5)
    assert isinstance(plan.steps, tuple)
    assert validate_plan(plan) is plan
    bad = FootstepPlan(FootPose(0, 0.1), FootPose(0, -0.1),
                       (Footstep("right", 0.2, -0.1, 0.0, float("inf")),), 0.8, 1.5)
    with pytest.raises(PlanError, match="step 0 field 'duration'"):
        validate_plan(bad)


# ---------------------------------------------------------------- com_height

#: dump_plan of config/paper_plan.yaml before the com_height field existed
PAPER_DUMP = """plan:
  initial:
    left: {x: 0.0, y: 0.1, yaw: 0.0}
    right: {x: 0.0, y: -0.1, yaw: 0.0}
  t_init: 0.8
  t_final: 1.5
  double_support: 0.1
  steps:
  - {side: right, x: 0.2, y: -0.1, yaw: 0.0, duration: 0.8}
  - {side: left, x: 0.4, y: 0.1, yaw: 0.0, duration: 0.8}
  - {side: right, x: 0.6, y: -0.1, yaw: 0.0, duration: 0.8}
  - {side: left, x: 0.8, y: 0.1, yaw: 0.0, duration: 0.8}
"""


def test_plan_without_profile_dumps_as_before():
    plan = load_plan("config/paper_plan.yaml")
    assert plan.com_height == () and not plan.com_height_profile()
    assert dump_plan(plan) == PAPER_DUMP
    assert "com_height" not in plan_to_dict(plan)["plan"]


def test_profile_round_trips_through_dict_and_yaml(tmp_path):
    plan = load_plan(BOBBING)
    d = plan_to_dict(plan)
    assert d["plan"]["com_height"][:2] == [{"t": 0.0, "dz": 0.0}, {"t": 0.8, "dz": -0.04}]
    assert plan_from_dict(json.loads(json.dumps(d))) == plan
    assert "com_height:\n  - {t: 0.0, dz: 0.0}\n" in dump_plan(plan)
    assert all(isinstance(k, ComHeightKnot) for k in plan.com_height)
    d["plan"]["com_height"] = None  # like steps: null is empty
    assert plan_from_dict(d).com_height == ()


def _step_windows(plan):
    t = plan.t_init
    for step in plan.steps:
        yield t, t + step.duration
        t += step.duration


def test_bobbing_plan_content():
    plan = load_plan(BOBBING)
    paper = load_plan("config/paper_plan.yaml")
    assert (plan.steps, plan.t_init, plan.t_final, plan.double_support) == (
        paper.steps, paper.t_init, paper.t_final, paper.double_support)
    prof = plan.com_height_profile()
    assert prof.dz(0.0) == 0.0 and prof.dz(plan.duration) == 0.0
    for t0, t1 in _step_windows(plan):  # 4 cm peak-to-peak once per step
        dz = [prof.dz(t) for t in np.linspace(t0, t1, 801)]
        assert max(dz) - min(dz) == pytest.approx(0.04, abs=1e-12)
        assert [max(dz), min(dz)] == pytest.approx([0.0, -0.04], abs=1e-12)
        # highest at mid single support, lowest at the switches (times summed: ~1e-16 off)
        assert prof.dz(0.5 * (t0 + t1)) == pytest.approx(0.0, abs=1e-12)
        assert [prof.dz(t0), prof.dz(t1)] == pytest.approx([-0.04, -0.04], abs=1e-12)
    assert prof.peak_accel() <= DEFAULT_LIMITS.max_com_accel


def test_lowering_plan_content():
    plan = load_plan(LOWERING)
    assert len(plan.steps) == 8 and all(s.duration == 0.8 for s in plan.steps)
    assert [s.x for s in plan.steps] == pytest.approx([0.2 * k for k in range(1, 9)])
    assert plan.double_support == 0.1
    win = list(_step_windows(plan))
    prof = plan.com_height_profile()
    def at(*ts):
        return pytest.approx([prof.dz(t) for t in ts], abs=1e-12)  # step times are sums

    assert [0.0, -0.05] == at(win[1][0], win[2][1])  # lowered over steps 2-3
    assert [-0.05] * 50 == at(*np.linspace(win[3][0], win[4][1], 50))  # low in steps 4-5
    assert [-0.05, 0.0] == at(win[5][0], win[6][1])  # raised over steps 6-7
    assert prof.dz(plan.duration) == 0.0
    assert prof.dz(0.5 * (win[1][0] + win[2][1])) == pytest.approx(-0.025)


def bobbing():
    return plan_to_dict(load_plan(BOBBING))


def _knot(i, key, value):
    def f(d):
        d["plan"]["com_height"][i][key] = value
    return f


def _del_knot(i, key):
    def f(d):
        del d["plan"]["com_height"][i][key]
    return f


def _replace_knot(i, value):
    def f(d):
        d["plan"]["com_height"][i] = value
    return f


BAD_KNOTS = {
    "nan t": (_knot(2, "t", math.nan), 2, "t", "must be finite"),
    "inf dz": (_knot(1, "dz", math.inf), 1, "dz", "must be finite"),
    "string dz": (_knot(3, "dz", "low"), 3, "dz", "must be a number"),
    "bool t": (_knot(0, "t", True), 0, "t", "must be a number"),
    "negative t": (_knot(0, "t", -0.1), 0, "t", "must be >= 0, got -0.1"),
    "decreasing t": (_knot(4, "t", 1.5), 4, "t", "increase strictly, got 1.5 after 1.6"),
    "repeated t": (_knot(4, "t", 1.6), 4, "t", "increase strictly"),
    "dz too high": (_knot(2, "dz", 0.03), 2, "dz", "beyond reach: 0.03 m outside"),
    "dz too low": (_knot(3, "dz", -0.15), 3, "dz", "beyond reach"),
    "acceleration": (_knot(2, "t", 0.9), 2, "dz", "peak vertical acceleration 23.094 m/s^2 "
                     "from knot 1 exceeds 3.0 m/s^2"),
    "unknown key": (_knot(5, "z", 0.0), 5, "z", "unknown field (allowed: t, dz)"),
    "missing key": (_del_knot(6, "dz"), 6, "dz", "missing field"),
    "not a mapping": (_replace_knot(1, [0.8, -0.04]), 1, "knot", "must be a mapping"),
}


@pytest.mark.parametrize("case", sorted(BAD_KNOTS))
def test_bad_knot_names_knot_and_field(case):
    mutate, idx, field, text = BAD_KNOTS[case]
    d = bobbing()
    mutate(d)
    with pytest.raises(PlanError) as exc:
        plan_from_dict(d)
    msg = str(exc.value)
    assert msg.startswith(f"com_height knot {idx} field '{field}':"), msg
    assert text in msg, msg
    assert exc.value.knot_index == idx and exc.value.field_name == field
    assert exc.value.step_index is None


@pytest.mark.parametrize("value", [{"t": 0.0, "dz": 0.0}, 0.5, "knots"])
def test_com_height_must_be_a_list(value):
    d = bobbing()
    d["plan"]["com_height"] = value
    with pytest.raises(PlanError, match=r"^plan field 'com_height': must be a list, got "):
        plan_from_dict(d)


def test_knot_limits_come_from_reach_limits():
    plan = load_plan(BOBBING)  # peak acceleration 1.44 m/s^2, dz in [-0.04, 0]
    with pytest.raises(PlanError, match="knot 2 field 'dz': peak vertical acceleration"):
        validate_plan(plan, ReachLimits(max_com_accel=1.4))
    with pytest.raises(PlanError, match="knot 1 field 'dz': beyond reach"):
        validate_plan(plan, ReachLimits(min_com_dz=-0.03))
    with pytest.raises(PlanError, match="knot 0 field 'dz': beyond reach"):
        validate_plan(plan, ReachLimits(max_com_dz=-0.01))
    assert validate_plan(plan, ReachLimits(max_com_accel=1.45)) is plan


def test_validate_plan_checks_constructed_knots():
    base_plan = straight_plan(2, 0.2, 0.8)
    ok = FootstepPlan(base_plan.initial_left, base_plan.initial_right, base_plan.steps, 0.8, 1.5,
                      com_height=[ComHeightKnot(0.5, 0.0), ComHeightKnot(1.5, -0.05)])
    assert isinstance(ok.com_height, tuple) and validate_plan(ok) is ok
    assert ok.com_height_profile().dz(1.0) == pytest.approx(-0.025)
    bad = FootstepPlan(base_plan.initial_left, base_plan.initial_right, base_plan.steps, 0.8, 1.5,
                       com_height=(ComHeightKnot(0.5, 0.0), ComHeightKnot(math.nan, -0.05)))
    with pytest.raises(PlanError, match=r"^com_height knot 1 field 't': must be finite"):
        validate_plan(bad)
