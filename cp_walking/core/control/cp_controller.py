"""CP controller stage (Fig. 6): reference (9)-(10), CP law (5) or (17)-(18), projection (IV).

One call per 1 ms tick. The stage is shared by the ``cp_controller`` node and the in-process
loop, so both produce the same desired ZMP from the same estimated state.

Which omega each part uses (g and the nominal CoM height z0 from the robot model; z_plan(t) =
z0 + the plan's ``com_height`` offset, :mod:`cp_walking.core.plan.com_height`):

* reference (9)-(10): per segment omega_i = sqrt(g / mean z_plan over the segment)
  (:func:`cp_walking.core.control.cp_reference.build_reference`; sqrt(g / z0) without a height
  profile);
* LIP law (5): omega = sqrt(g / z_plan(t)) for the gain k_d and for the CP x + xdot / omega
  it feeds back (the LIP knows the planned height, not its rate: no z_dot, z_ddot terms);
* extended law (17)-(18): omega(t) = sqrt(g / z) with the estimated CoM height z, and the
  measured z_dot, z_ddot = F_z / m - g and angular-momentum terms (section III).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import Any

import numpy as np

from cp_walking.core.control.cp_laws import extended_zmp_xy, k_d, lip_zmp_xy
from cp_walking.core.control.cp_reference import CpReference, build_reference
from cp_walking.core.control.fall_detection import (
    FALL_DETECTION_PARAMS,
    FallDetector,
    FallDetectorConfig,
    FallEvent,
)
from cp_walking.core.control.lip import omega as lip_omega
from cp_walking.core.control.step_adjustment import (
    StepAdjustment,
    adjust_step,
    lowered_com,
    needs_lower_com,
)
from cp_walking.core.control.support_polygon import SupportRegion, support_region
from cp_walking.core.errors import ParameterError
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.params import ParamsConfig, param, param_specs, retuned
from cp_walking.core.plan.footsteps import (
    FootPose,
    FootstepPlan,
    footholds_by_side,
    nearest_foothold,
)
from cp_walking.core.plan.gait import GaitSchedule, GaitStateMachine
from cp_walking.core.state import (
    ContactState,
    CpCommand,
    EstimatedState,
    GaitState,
    SwingStatus,
    check_state,
)
from cp_walking.core.validation import require_positive


class CpLaw(StrEnum):
    """The CP tracking law of the ``controller`` parameter."""

    LIP = "lip"  #: (5), omega of the planned CoM height
    EXTENDED = "extended"  #: (17)-(18), omega(t), z-acceleration and moments measured

#: [m, rad] the support polygon is rebuilt once a foot pose (x, y, yaw) has moved this far
#: from the poses it was built for: with the realistic sensors the non-anchor foot's estimate
#: jitters by up to 2e-5 m and 5e-5 rad (standard deviation 1e-5 m, 5e-5 rad standing), and
#: rebuilding the hull costs ~11 us; the projection is then exact to 0.1 mm
REGION_REUSE_TOL = 1e-4


@dataclass(frozen=True)
class CpControllerConfig(ParamsConfig):
    """Validated settings of the CP controller (see :data:`CP_CONTROLLER_PARAMS`)."""

    controller: str = param("CP tracking law: 'lip' (5) or 'extended' (17)-(18)",
                            choices=tuple(CpLaw))
    t_ech: float = param("end-of-control-horizon time T_ech of (5)/(18) [s]", minimum=1e-3,
                         maximum=2.0, live=True)
    walk_start_time: float = param("sim time at which the plan starts [s]", minimum=0.0,
                                   maximum=60.0)
    min_double_support: float = param(
        "both feet support at least this long around each step switch, centred on it, also "
        "when the plan's ZMP reference has no double support (double_support: 0, the "
        "paper's) [s]", minimum=0.0, maximum=0.3)
    support_margin: float = param(
        "the support polygon used for the projection is the hull of the soles shrunk by this "
        "margin on every side [m] (0 = the paper's)", minimum=0.0, maximum=0.04)
    preview_steps: int = param("footprints after the current one in the backward recursion "
                               "(paper: 3)", minimum=1, maximum=1000)
    step_adjustment: bool = param(
        "move the swinging foot's footprint (and the plan after it) when the CP cannot reach "
        "its end-of-step reference with the ZMP in the support polygon "
        "(:mod:`cp_walking.core.control.step_adjustment`)")
    step_adjustment_threshold: float = param(
        "a step adjustment that would move the footprint less than this is not made [m]: it "
        "bounds the plan revisions of a push", minimum=1e-4, maximum=0.1)
    step_adjustment_window: float = param(
        "the swing foot's footprint may move until this swing phase s in (0, 1]: later the "
        "foot cannot follow", minimum=0.05, maximum=1.0)
    step_adjustment_com_drop: float = param(
        "vertical motion in recovery: when a step adjustment puts the footprint "
        "step_adjustment_lower_reach or farther from the stance foot, the planned CoM height "
        "is lowered by this much for the rest of the walk, once, as fast as the plan's "
        "vertical acceleration bound allows [m] (0: never; below fall_com_drop)", minimum=0.0,
        maximum=0.1)
    step_adjustment_lower_reach: float = param(
        "an adjusted footprint this far or farther ahead of or behind the stance foot (stance "
        "frame) lowers the CoM by step_adjustment_com_drop: the legs do not reach it at the "
        "nominal height [m]", minimum=0.1, maximum=1.0)


#: the CP controller node's parameters: its config's, then the fall detector's
CP_CONTROLLER_PARAMS = (*param_specs(CpControllerConfig), *FALL_DETECTION_PARAMS)


def check_recovery_drop(config: CpControllerConfig, fall: FallDetectorConfig) -> None:
    """ParameterError unless ``step_adjustment_com_drop`` < ``fall_com_drop``: the CoM the
    recovery lowers (:func:`~cp_walking.core.control.step_adjustment.lowered_com`) must stay
    above the height at which the fall detector of the unlowered plan would call a fall (the
    detector compares with the plan in force, :meth:`CpControllerStage.planned_com_height`)."""
    if not config.step_adjustment_com_drop < fall.fall_com_drop:
        raise ParameterError(f"node 'cp_controller': parameter 'step_adjustment_com_drop' = "
                             f"{config.step_adjustment_com_drop!r} m must be below "
                             f"'fall_com_drop' = {fall.fall_com_drop!r} m")


@dataclass(frozen=True)
class PlanRevision:
    """Revision ``number`` of the walk's footstep plan (0: the planner's), decided at sim time
    ``t`` [s] by ``adjustment`` (None for revision 0); it is used from the next control tick
    on, by every stage at the same tick (the CP command names it)."""

    number: int
    t: float
    plan: FootstepPlan
    adjustment: StepAdjustment | None = None


class CpControllerStage:
    """Target CP from the plan, desired ZMP from the CP law, projected onto the support polygon;
    with ``step_adjustment`` it also revises the plan
    (:mod:`cp_walking.core.control.step_adjustment`)."""

    def __init__(self, plan: FootstepPlan, config: CpControllerConfig,
                 robot: RobotModel, fall: FallDetectorConfig) -> None:
        """The mass [kg], g [m/s^2], nominal CoM height z0 [m] and the sole size [m] come from
        the robot model (the MJCF); ``fall`` holds the fall detector's thresholds."""
        check_recovery_drop(config, fall)
        self.config = config
        self.mass = robot.mass
        m = config.support_margin
        self.sole = (robot.foot.length - 2.0 * m, robot.foot.width - 2.0 * m)
        self.g = robot.gravity
        self.omega0 = lip_omega(robot.nominal_com_height, self.g)
        self.z0 = robot.nominal_com_height
        #: the plan revisions of the walk; the last one is in force (:attr:`plan`)
        self.revisions: list[PlanRevision] = [PlanRevision(0, -math.inf, plan)]
        self.plan = plan
        #: on terrain (None: the flat floor) the footholds per side: an inclined one's sole
        #: enters the support polygon projected onto the horizontal
        self._footholds = footholds_by_side(plan)
        self.reference: CpReference = self._reference(plan)
        self.schedule = GaitSchedule(plan, config.min_double_support)
        #: the gait state machine of the walk; its state goes out with every command
        self.gait = GaitStateMachine(self.schedule, config.walk_start_time)
        self._k_lip = k_d(self.omega0, config.t_ech)  # (5) gain with the constant omega0
        self.height = plan.com_height_profile()
        #: on terrain (None: the flat floor) the CoM's planned world height z0 + h(t) + dz(t)
        #: (h the support height the CoM follows): the fall detector's planned height and the
        #: extended law's omega(t) are taken above the anchor foothold
        self._planned = plan.planned_height() if footholds_by_side(plan) is not None else None
        self._half_sole = (0.5 * self.sole[0], 0.5 * self.sole[1])
        #: the feet poses ((x, y, yaw) or None each) the current region was built for
        self._region_feet: tuple | None = None
        self._region = support_region(None, None, *self._half_sole)
        self.fall_detector = FallDetector(fall, robot.foot.length, robot.foot.width)
        #: the detected fall (None while walking): from its tick on the gait state is FALLEN
        self.fall: FallEvent | None = None

    def _reference(self, plan: FootstepPlan) -> CpReference:
        return build_reference(plan, self.omega0, preview=self.config.preview_steps,
                               z_nominal=self.z0)

    def retune(self, changes: Mapping[str, Any], node: str = "cp_controller") -> None:
        """Apply live parameters (``t_ech``) from the next :meth:`update` on: checked as at
        start-up (:func:`~cp_walking.core.params.retuned`; a read-only or unknown one raises
        :class:`ParameterError` naming it, and nothing changes)."""
        config = retuned(self.config, CP_CONTROLLER_PARAMS, changes, node)
        k_lip = k_d(self.omega0, config.t_ech)
        self.config, self._k_lip = config, k_lip

    @property
    def revision(self) -> int:
        """The number of the plan revision in force."""
        return self.revisions[-1].number

    def revise(self, t: float, adjustment: StepAdjustment) -> None:
        """Put the adjusted plan in force from the next tick (decided at sim time ``t`` [s]):
        the CP reference (9)-(10) and the schedule's footprints are rebuilt from it; the step
        timing, and so the gait state, is unchanged."""
        plan = adjustment.plan
        self.revisions.append(PlanRevision(self.revision + 1, t, plan, adjustment))
        self.plan = plan
        if self._footholds is not None:
            self._footholds = footholds_by_side(plan)
        self.reference = self._reference(plan)
        self.schedule = GaitSchedule(plan, self.config.min_double_support)
        self.gait.schedule = self.schedule
        self.height = plan.com_height_profile()
        if self._planned is not None:  # the support height and a lowered CoM (terrain)
            self._planned = plan.planned_height()

    def planned_com_height(self, tp: float, ground: float | None = None) -> float:
        """The planned CoM height [m] at plan time ``tp`` [s], of the plan in force (a recovery
        may have lowered it): z0 + dz(tp) above the footholds (the LIP law's omega; the height
        the whole-body stage commands above them). With ``ground``, the anchor foothold's height
        [m], on terrain: the planned world height z0 + h(tp) + dz(tp) less ``ground`` (h the
        support height the CoM follows from foothold to foothold), the fall detector's "CoM
        below plan"; on the floor both are z0 + dz(tp)."""
        if ground is not None and self._planned is not None:
            return self.z0 + self._planned.world_offset(tp) - ground
        return self.z0 + self.height.dz(tp) if self.height else self.z0

    def planned_support(self, contact: ContactState, gait: GaitState) -> ContactState:
        """Feet that are in ``contact`` *and* planned to support in the ``gait`` state.

        Both feet support during the double-support transfer around each step switch (and in
        the initial and final phases); in single support only the stance foot does, even while
        the swing foot still or already touches the ground. The projection then keeps the ZMP
        on the stance foot, which unloads the swing foot before it lifts and lands it softly.
        """
        if gait.support is ContactState.DOUBLE:
            return contact
        if gait.support is ContactState.RIGHT:
            return ContactState.RIGHT if contact.right else ContactState.NONE
        return ContactState.LEFT if contact.left else ContactState.NONE

    def _sole(self, side: str, pose: np.ndarray) -> tuple[float, ...]:
        """The support polygon's pose of the sole ``side`` at ``pose`` (x, y, z, yaw): (x, y,
        yaw) [m, rad], with the roll and pitch [rad] of its nearest foothold appended when that
        one is inclined (the sole is then projected onto the horizontal)."""
        if self._footholds is None:
            return _xy_yaw(pose)
        x, y, _, yaw = pose.tolist()
        best = nearest_foothold(self._footholds[side], x, y)
        if best.roll == 0.0 and best.pitch == 0.0:
            return x, y, yaw
        return x, y, yaw, best.roll, best.pitch

    def _support(self, left: np.ndarray | None, right: np.ndarray | None) -> SupportRegion:
        """Support polygon of the supporting soles (poses (x, y, z, yaw) or None), reused while
        no pose moved more than :data:`REGION_REUSE_TOL` from the poses it was built for."""
        feet = (None if left is None else self._sole("left", left),
                None if right is None else self._sole("right", right))
        built = self._region_feet
        if built is None or not (_near(feet[0], built[0]) and _near(feet[1], built[1])):
            self._region = support_region(*feet, *self._half_sole)
            self._region_feet = feet
        return self._region

    @staticmethod
    def _ground(state: EstimatedState) -> float:
        """Height [m] of the ground plane: the anchor foot's (the estimator's anchor)."""
        return float((state.left_foot if state.anchor_left else state.right_foot)[2])

    def plan_time(self, t: float) -> float:
        """Plan time [s] of sim time ``t`` [s]; negative before the walk starts."""
        return t - self.config.walk_start_time

    def update(self, state: EstimatedState) -> CpCommand:
        """One control tick: (10) -> (5) or (17)-(18) -> Euclidean projection (section IV).

        The fall detector sees every state; once it fired (:attr:`fall`) the gait state is
        FALLEN (no more steps) and the command still goes out, with that phase
        (:meth:`_fallen`)."""
        c = self.config
        check_state(state)
        tp = max(self.plan_time(state.t), 0.0)
        if self.fall is None:  # fall detection from the sensors: FALLEN from this tick on
            z_planned = self.planned_com_height(tp, self._ground(state))
            if (fall := self.fall_detector.update(state, z_planned)) is not None:
                self.fall = fall
                self.gait.fall()
        if self.gait.fallen:
            return self._fallen(state, tp)
        ref = self.reference
        xi_d = ref.xi_d_xy(tp)
        xi_target = ref.xi_d_xy(tp + c.t_ech)  # (10): xi_target(t) = xi_d(t + T_ech)
        com = state.com.tolist()
        if c.controller == CpLaw.LIP or not state.zmp_valid:
            # no contact force (flight): (17) is undefined, fall back to the LIP law
            # LIP baseline: omega of the planned height, the CP defined with it too (eq. 2)
            vx, vy = state.com_vel.tolist()[:2]
            w0, k = self.omega0, self._k_lip
            if self.height:
                w0 = math.sqrt(self.g / self.planned_com_height(tp))
                k = k_d(w0, c.t_ech)
            xi = (com[0] + vx / w0, com[1] + vy / w0)
            p_d = lip_zmp_xy(xi, xi_target, k)
        else:
            if not com[2] > 0.0:  # omega(t) = sqrt(g / z) needs z > 0
                require_positive("z", com[2])
            cx, cy = state.cp.tolist()
            xi = (cx, cy)
            # omega(t) = sqrt(g / z) of the CoM height above the ground plane: the anchor
            # foothold's on terrain (the estimator's CP uses the same), z = 0 on the floor
            z = com[2] if self._planned is None else com[2] - self._ground(state)
            if not z > 0.0:
                require_positive("z", z)
            p_d = extended_zmp_xy(xi, xi_target, com, z,
                               float(state.com_vel[2]), float(state.z_ddot),
                               state.moment_terms.tolist(), self.mass, c.t_ech, self.g)
        gait = self.gait.update(state.t, state.contact)
        support = self.planned_support(state.contact, gait)
        region = self._support(state.left_foot if support.left else None,
                               state.right_foot if support.right else None)
        if not region.verts:  # no foot in contact: nothing to project onto
            p_p, projected = np.array(p_d), False
        else:
            res = region.project(p_d[0], p_d[1])
            p_p, projected = res.point, res.projected
        segment = ref.segment_index(tp)
        cmd = CpCommand(state.t, np.array(xi_d), np.array(xi_target), np.array(p_d), p_p,
                        projected, segment, gait, self.revision)
        if (c.step_adjustment and gait.swing is SwingStatus.SWINGING
                and gait.swing_phase <= c.step_adjustment_window):
            self._adjust(state.t, tp, segment, gait.step, xi, xi_d, region)
        return cmd

    def _adjust(self, t: float, tp: float, segment: int, step: int, xi: tuple[float, float],
                xi_d: tuple[float, float], region: SupportRegion) -> None:
        """Step adjustment of the swinging ``step`` in reference ``segment`` at plan time
        ``tp`` [s] for the CP ``xi`` the law fed back and its reference ``xi_d`` [m]."""
        seg = self.reference.segments[segment]
        tau = seg.t_end - tp
        if seg.step_index != step or not tau > 0.0 or not region.verts:
            return  # (no stance contact: no ZMP to hold, nothing to predict with)
        zmp_ref = self.reference.zmp_ref(tp).tolist()
        stance = self.schedule.steps[step].stance
        adj = adjust_step(self.plan, step, stance,
                          (xi[0] - xi_d[0], xi[1] - xi_d[1]), (zmp_ref[0], zmp_ref[1]),
                          seg.omega, tau, region, self.config.step_adjustment_threshold)
        if adj is not None:
            self.revise(t, self._lowered(tp, stance, adj))

    @property
    def com_lowered(self) -> bool:
        """Whether a recovery lowered the planned CoM (:meth:`_lowered`) in this walk."""
        return any(r.adjustment is not None and r.adjustment.com_drop > 0.0
                   for r in self.revisions)

    def _lowered(self, tp: float, stance: FootPose, adj: StepAdjustment) -> StepAdjustment:
        """``adj`` with the CoM lowered by ``step_adjustment_com_drop`` from plan time ``tp``
        [s] on when its footprint lies ``step_adjustment_lower_reach`` or farther from
        ``stance`` and no earlier recovery lowered it (vertical motion in recovery,
        :mod:`cp_walking.core.control.step_adjustment`, 5); else ``adj`` as it is."""
        c = self.config
        drop = c.step_adjustment_com_drop
        if not drop > 0.0 or self.com_lowered or not needs_lower_com(
                stance, adj.plan.steps[adj.step].pose, c.step_adjustment_lower_reach):
            return adj
        plan = lowered_com(adj.plan, tp, drop)
        return adj if plan is None else replace(adj, plan=plan, com_drop=drop)

    def _fallen(self, state: EstimatedState, tp: float) -> CpCommand:
        """The command after a fall: the gait state FALLEN, the reference (9)-(10) of the plan
        time ``tp`` [s] as ever, and no desired ZMP of a CP law (none is tracked: p_d = p_p =
        the measured ZMP); the whole-body stage commands its safe posture."""
        ref = self.reference
        gait = self.gait.update(state.t, state.contact)
        return CpCommand(state.t, np.array(ref.xi_d_xy(tp)),
                         np.array(ref.xi_d_xy(tp + self.config.t_ech)), state.zmp.copy(),
                         state.zmp.copy(), False, ref.segment_index(tp), gait, self.revision)


def _xy_yaw(pose: np.ndarray) -> tuple[float, float, float]:
    x, y, _, yaw = pose.tolist()
    return x, y, yaw


def _near(a: tuple[float, ...] | None, b: tuple[float, ...] | None) -> bool:
    """Both None, or two poses (x, y, yaw[, roll, pitch]) of one length within
    :data:`REGION_REUSE_TOL` per component."""
    if a is None or b is None:
        return a is None and b is None
    if len(a) != len(b):
        return False
    tol = REGION_REUSE_TOL
    return all(abs(u - v) <= tol for u, v in zip(a, b, strict=True))
