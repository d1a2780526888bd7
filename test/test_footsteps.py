"""Footstep plan types, YAML/dict round trip and validation errors naming step and field."""

import copy
import json
import math

import pytest
import yaml

from cp_walking.footsteps import (
    FootPose,
    Footstep,
    FootstepPlan,
    PlanError,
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

CONFIGS = ["config/paper_plan.yaml", "config/plan_long_30cm.yaml", "config/plan_turn_15deg.yaml"]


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
    "initial unknown": (lambda d: d["plan"]["initial"]["right"].update(z=0.0), "z"),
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
