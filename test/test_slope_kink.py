"""The kink between a 10 deg ramp and the level ground (issue 21): the whole-body stage
commands a foot that landed off its foothold's plane where it touched down and keeps its
latched feet in the estimator's frame when that frame moves at an anchor switch; on the flat
floor both are the former code.

The measurement behind it (``test/perf/slope_trace.py``, resource/docs/limitations.md): the leg
odometry drifts 1.1 cm along x down the ramp, so the estimator's frame is 1.9 mm high at the
kink; the foot landing on the plateau touched 1.9 mm above its foothold, was commanded down to
the foothold (3.6 kN, both feet off the ground), and the anchor switch then moved the frame
under a foot latched in the old one (the front sole lifted, the ZMP at the rear heel)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cp_walking.app.runner import build_stages
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.core.state import (
    ContactState,
    EstimatedState,
    GaitPhase,
    GaitState,
    SwingStatus,
)
from cp_walking.core.terrain import generate

DRIFT = 0.0019  # [m] the estimator's frame above the true ground at the kink (measured)


def _state(t: float, left: tuple, right: tuple, anchor_left: bool) -> EstimatedState:
    z = np.zeros(2)
    return EstimatedState(t=t, com=np.array((left[0], 0.0, 1.1)), com_vel=np.zeros(3), cp=z,
                          omega=3.5, zmp=z, zmp_valid=True, force=np.array((0.0, 0.0, 500.0)),
                          z_ddot=0.0, moment_terms=z, contact=ContactState.DOUBLE,
                          left_foot=np.array(left, dtype=float),
                          right_foot=np.array(right, dtype=float), anchor_left=anchor_left,
                          tilt=0.0)


def _gait(step: int, swing: SwingStatus, s: float) -> GaitState:
    return GaitState(GaitPhase.SINGLE_SUPPORT, step, ContactState.DOUBLE, swing, s)


@pytest.fixture(scope="module")
def kink():
    """The stage of the 10 deg slope up, the first plateau step and its stance foothold."""
    _, plan = generate.slope(math.radians(10), 2.0)
    i = next(k for k, s in enumerate(plan.steps) if s.z > 0.0 and s.pitch == 0.0)
    return plan, i


def _walk_to_touchdown(plan, i: int):
    """A whole-body stage that swung step ``i`` (its stance foot the anchor on the ramp)
    and saw it touch down DRIFT above its foothold; returns the stage, the stance pose and
    the landed pose (x, y, z, yaw) the estimator gave."""
    wb = build_stages(plan).whole_body
    land, stance = plan.steps[i], plan.steps[i - 1]
    assert land.side == "left" and stance.side == "right" and stance.pitch != 0.0
    st = (stance.x, stance.y, stance.z, 0.0)  # the anchor: on its foothold's plane
    before = (plan.steps[i - 2].x, plan.steps[i - 2].y, plan.steps[i - 2].z, 0.0)
    tp = 10.0
    wb._feet_targets(_state(tp, before, st, False), _gait(-1, SwingStatus.NONE, 0.0), tp)
    wb._feet_targets(_state(tp, before, st, False), _gait(i, SwingStatus.SWINGING, 0.1), tp)
    touched = (land.x, land.y, land.z + DRIFT, 0.0)
    left, right = wb._feet_targets(_state(tp, touched, st, False),
                                   _gait(i, SwingStatus.LANDED, 1.0), tp)
    return wb, st, touched, left, right


def test_a_foot_lands_where_it_touched_down(kink):
    plan, i = kink
    wb, st, touched, left, right = _walk_to_touchdown(plan, i)
    assert left.tolist() == pytest.approx(list(touched), abs=1e-12)  # not the foothold's z
    assert wb._tilt["left"] == (0.0, 0.0)  # the plateau foothold's tilt for the IK
    assert right.tolist() == pytest.approx(list(st), abs=1e-12)


def test_a_foot_touching_down_near_its_foothold_is_put_on_its_plane(kink):
    """Within LANDING_TOLERANCE (the touch-downs elsewhere: 0.0-0.15 mm) the former code: the
    foothold's plane, which presses the sole on."""
    from cp_walking.core.control.whole_body_controller import LANDING_TOLERANCE

    plan, i = kink
    wb = build_stages(plan).whole_body
    land, stance = plan.steps[i], plan.steps[i - 1]
    st = (stance.x, stance.y, stance.z, 0.0)
    before = (plan.steps[i - 2].x, plan.steps[i - 2].y, plan.steps[i - 2].z, 0.0)
    wb._feet_targets(_state(10.0, before, st, False), _gait(-1, SwingStatus.NONE, 0.0), 10.0)
    wb._feet_targets(_state(10.0, before, st, False), _gait(i, SwingStatus.SWINGING, 0.1), 10.0)
    touched = (land.x, land.y, land.z + 0.9 * LANDING_TOLERANCE, 0.0)
    left, _ = wb._feet_targets(_state(10.0, touched, st, False),
                               _gait(i, SwingStatus.LANDED, 1.0), 10.0)
    assert left.tolist() == [land.x, land.y, land.z, 0.0]


def test_an_anchor_switch_moves_the_latched_foot_with_the_frame(kink):
    plan, i = kink
    wb, st, touched, _, _ = _walk_to_touchdown(plan, i)
    land = plan.steps[i]
    # the right foot lifts; the estimator anchors the left one on its foothold: its frame
    # moves down by DRIFT, the right foot's latched pose (and its swing start) with it
    on_plateau = (land.x, land.y, land.z, 0.0)
    left, right = wb._feet_targets(_state(10.1, on_plateau, st, True),
                                   _gait(i + 1, SwingStatus.ON_GROUND, 0.0), 10.1)
    assert left.tolist() == pytest.approx(list(on_plateau), abs=1e-12)
    assert right[2] == pytest.approx(st[2] - DRIFT, abs=1e-12)
    assert right[[0, 1, 3]].tolist() == pytest.approx([st[0], st[1], st[3]], abs=1e-12)
    # the relative placement of the two feet is the one at the touch-down
    assert (left - right).tolist() == pytest.approx(
        (np.array(touched) - np.array(st)).tolist(), abs=1e-12)


def test_on_the_flat_floor_a_landed_foot_is_put_at_z_0():
    """The former code: the touch-down latch is at z = 0 and an anchor switch moves nothing
    (the estimator's frame does not move in z on the flat floor)."""
    plan = load_plan(CONFIG_DIR / "paper_plan.yaml")
    wb = build_stages(plan).whole_body
    step = plan.steps[0]
    side_l = step.side == "left"
    a, b = (0.0, 0.1, 0.0, 0.0), (0.0, -0.1, 0.0, 0.0)
    wb._feet_targets(_state(1.0, a, b, True), _gait(-1, SwingStatus.NONE, 0.0), 1.0)
    wb._feet_targets(_state(1.0, a, b, side_l is False), _gait(0, SwingStatus.SWINGING, 0.1),
                     1.0)
    touched = (step.x, step.y, 0.0012, step.yaw)
    left, right = wb._feet_targets(
        _state(1.5, touched if side_l else a, b if side_l else touched, not side_l),
        _gait(0, SwingStatus.LANDED, 1.0), 1.5)
    landed = left if side_l else right
    assert landed.tolist() == [step.x, step.y, 0.0, step.yaw]


def test_the_cp_stage_projects_a_ramp_sole_onto_the_horizontal(kink):
    """The CP controller's support polygon of a sole on the ramp (pitch -10 deg) is its
    projection: L cos(10 deg) long, the (margin-shrunk) sole's half lengths."""
    plan, i = kink
    cp = build_stages(plan).cp
    stance = plan.steps[i - 1]
    region = cp._support(None, np.array((stance.x, stance.y, stance.z, 0.0)))
    hl, hw = cp._half_sole
    xs, ys = [v[0] for v in region.verts], [v[1] for v in region.verts]
    assert max(xs) - min(xs) == pytest.approx(2 * hl * math.cos(stance.pitch), abs=1e-12)
    assert max(ys) - min(ys) == pytest.approx(2 * hw, abs=1e-12)
    land = plan.steps[i]  # level: the sole's own rectangle
    level = cp._support(np.array((land.x, land.y, land.z, 0.0)), None)
    xs = [v[0] for v in level.verts]
    assert max(xs) - min(xs) == pytest.approx(2 * hl, abs=1e-12)
