"""ZMP admittance controller stage (section V) with gait timing and whole-body kinematics.

Per tick: the position-based ZMP controller (21)-(22) turns the projected ZMP p_p into a
desired CoM position; the gait schedule gives the swing-foot pose; whole-body IK (pinocchio)
turns CoM + feet + pelvis targets into the 12 joint position commands.

The swing foot follows the gait state machine's state in the CP command
(:class:`~cp_walking.core.plan.gait.GaitStateMachine`: lift-off and touch-down, confirmed by
contact); this stage only latches where a foot lifted off and where it landed.

All targets live in the estimator's world frame (leg odometry anchored at the stance foot).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
import pinocchio as pin

from cp_walking.core.control.safe_posture import (
    SAFE_POSTURE_PARAMS,
    SafePosture,
    SafePostureConfig,
)
from cp_walking.core.control.swing import (
    free_pitch_cap,
    pivot_offset,
    retarget_offset,
    swing_pose,
    terrain_swing_pose,
    terrain_swing_tilt,
)
from cp_walking.core.control.zmp_admittance import ZmpAdmittance
from cp_walking.core.errors import InputError
from cp_walking.core.filters import lowpass_gain
from cp_walking.core.model.analytic_leg_ik import ClosedFormIK
from cp_walking.core.model.dls_ik import LEVEL, IKResult, WholeBodyIK
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.params import ParamsConfig, param, param_specs, retuned
from cp_walking.core.plan.footsteps import FootstepPlan, footholds_by_side, nearest_foothold
from cp_walking.core.plan.gait import GaitSchedule
from cp_walking.core.sensors import elapsed_periods
from cp_walking.core.state import (
    CpCommand,
    EstimatedState,
    GaitPhase,
    GaitState,
    SwingStatus,
    check_state,
)
from cp_walking.core.validation import require_finite, require_positive

#: [m] a foot that touches down this close to its foothold's plane (on terrain) is put on the
#: plane, as on the flat floor, a foot farther off where it touched (:meth:`WholeBodyStage.
#: _landed`): the touch-downs on the footholds of the generated stairs, slopes and blocks
#: are 0.0-0.15 mm above the plane, the one onto the plateau after a 2 m ramp of 10 deg
#: 2.1 mm (``test/perf/slope_trace.py``)
LANDING_TOLERANCE = 0.001


class IkSolver(StrEnum):
    """The whole-body IK of the ``ik_solver`` parameter."""

    CLOSED_FORM = "closed_form"  #: analytic legs (:mod:`cp_walking.core.model.analytic_leg_ik`)
    DLS = "dls"  #: damped least squares (:mod:`cp_walking.core.model.dls_ik`)


class ZmpModel(StrEnum):
    """F_z and z in (21)-(22), the ``zmp_model`` parameter."""

    MEASURED = "measured"  #: the paper's: the F/T sum and the estimated CoM height
    LIP = "lip"  #: F_z = m g and the planned CoM height


@dataclass(frozen=True)
class WholeBodyConfig(ParamsConfig):
    """Validated settings of :class:`WholeBodyStage` (see :data:`WHOLE_BODY_PARAMS`)."""

    zmp_model: str = param(
        "F_z and z in (21)-(22): 'measured' (the paper's: the F/T sum and the estimated CoM "
        "height, with the measured moment terms in the feedforward) or 'lip' (F_z = m g, the "
        "planned CoM height, no moment term); the same for both CP laws",
        choices=tuple(ZmpModel))
    k_f: float = param("force gain k_f of (21)-(22) [1/kg]", minimum=1e-6, maximum=10.0,
                       live=True)
    feedforward_gain: float = param("gain of the model feedforward F_x,d/m (0 = the paper's "
                                    "pure (22))", minimum=0.0, maximum=2.0)
    zmp_filter_time: float = param(
        "time constant of a first-order filter on the projected ZMP before (21)-(22) [s]: the "
        "ZMP control bandwidth; it keeps the commanded CoM acceleration from jumping, which "
        "stiff joints turn into foot tilting", minimum=0.0, maximum=0.2, live=True)
    accel_limit: float = param("bound on the commanded CoM acceleration [m/s^2]", minimum=0.1,
                               maximum=100.0)
    touchdown_depth: float = param(
        "how far below the expected ground a swing foot that has not touched down by its "
        "landing time searches [m]", minimum=0.0, maximum=0.05)
    touchdown_speed: float = param("vertical speed of the final approach and of the ground "
                                   "search [m/s]", minimum=0.001, maximum=1.0)
    swing_height: float = param("swing foot lift height [m]", minimum=0.0, maximum=0.3)
    walk_start_time: float = param("sim time at which the plan starts [s]", minimum=0.0,
                                   maximum=60.0)
    min_double_support: float = param(
        "both feet stay on the ground at least this long around each step switch, centred on "
        "it (see cp_controller) [s]", minimum=0.0, maximum=0.3)
    dt: float = param("control period [s]", minimum=1e-5, maximum=0.1)
    ik_solver: str = param(
        "whole-body IK: 'closed_form' (analytic legs, pelvis placed for the CoM; this biped's "
        "leg layout) or 'dls' (damped least squares on pinocchio Jacobians, any model)",
        choices=tuple(IkSolver))
    ik_max_iterations: int = param("IK iterations per tick", minimum=1, maximum=100)
    ik_tolerance: float = param("IK convergence tolerance [m, rad]", minimum=1e-10,
                                maximum=1e-3)


#: the ZMP admittance controller node's parameters: its config's, then the safe posture's
WHOLE_BODY_PARAMS = (*param_specs(WholeBodyConfig), *SAFE_POSTURE_PARAMS)


#: [rad] on terrain a swinging sole pitches so that its ankle pitch keeps this far from the
#: joint's limits (:meth:`WholeBodyStage._free_swing_pitch`)
ANKLE_MARGIN = 0.1
#: re-solves of the IK per tick for that pitch (the leg's other joints move a little with it)
FREE_PITCH_SOLVES = 4


@dataclass
class WholeBodyCommand:
    """Joint position commands (12,) [rad] and the targets that produced them."""

    joints: np.ndarray
    com_target: np.ndarray
    com_velocity: np.ndarray
    left_target: np.ndarray
    right_target: np.ndarray
    ik_ok: bool
    ik_reason: str




def _angle_mean(a: float, b: float) -> float:
    return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))


class WholeBodyStage:
    """ZMP admittance (21)-(22) + swing trajectory + whole-body IK, one :meth:`update` per tick."""

    def __init__(self, robot: RobotModel, plan: FootstepPlan, config: WholeBodyConfig,
                 q_full_init: np.ndarray, posture: SafePostureConfig) -> None:
        """``posture``: the crouch commanded once the gait state is FALLEN (a detected fall,
        :mod:`cp_walking.core.control.safe_posture`)."""
        self.config = config
        self.g = robot.gravity
        self.mass = robot.mass
        self.com_height = robot.nominal_com_height
        self.height = plan.com_height_profile()  # planned CoM height z0 + dz(t)
        #: on terrain (None: the flat floor) the footholds per side, and the CoM's world
        #: height z0 + h(t) + dz(t) with h the support height the CoM follows
        self._footholds = footholds_by_side(plan)
        self._planned = plan.planned_height()
        # the swing foot lifts half the executed double support after the switch, lands half
        # of it before the next one
        self.schedule = GaitSchedule(plan, config.min_double_support)
        # A loose IK tolerance makes the commands jitter by the tolerance from tick to tick,
        # which the stiff servos turn into vibration (measured: 1e-4 rad gave 13 mm of lateral
        # ZMP noise standing still, 1e-6 rad none).
        self.ik: WholeBodyIK | ClosedFormIK = (
            ClosedFormIK(robot, max_iterations=config.ik_max_iterations,
                         tol_pos=config.ik_tolerance)
            if config.ik_solver == IkSolver.CLOSED_FORM else
            WholeBodyIK(robot, max_iterations=config.ik_max_iterations,
                        tol_pos=config.ik_tolerance, tol_rot=config.ik_tolerance))
        self.admittance = ZmpAdmittance(config.k_f, config.dt, config.feedforward_gain,
                                        mass=robot.mass, accel_limit=config.accel_limit)
        self._q = np.array(q_full_init, dtype=float)
        # the commanded CoM starts where the initial posture puts it (the model's CoM, the frame
        # of the IK): the estimated CoM differs from it by the estimation error (IMU tilt)
        self._com_init = pin.centerOfMass(robot.model, robot.model.createData(),
                                          self._q)[:2].copy()
        self._grounded: dict[str, np.ndarray] | None = None
        #: the estimator's anchor foot of the previous tick (on terrain: its switches move the
        #: estimator's frame, :meth:`_reframe`)
        self._anchor = "left"
        self._zmp_alpha = lowpass_gain(config.dt, config.zmp_filter_time)
        self._t_prev = -math.inf  # time of the previous update [s]
        self._zmp_filtered = [0.0, 0.0]
        self._started = False
        #: (step, swing status) of the previous tick: the gait state's edges latch the poses
        self._seen: tuple[int, SwingStatus] = (-1, SwingStatus.NONE)
        self._lift_start = np.zeros(4)  # the swing foot's pose at its lift-off
        self.safe_posture = SafePosture(robot, posture,
                                        abs(plan.initial_left.y - plan.initial_right.y) / 2)
        self._lift_target = (0.0, 0.0, 0.0)  # its footprint (x, y, yaw) at lift-off
        self._lift_target_z = 0.0  # and its foothold height [m]
        #: on terrain the soles' (roll, pitch) [rad]: of the feet on the ground (their
        #: footholds'), at lift-off and of the swing's target foothold
        self._tilt = {"left": LEVEL[0], "right": LEVEL[0]}
        self._lift_tilts = (LEVEL[0], LEVEL[0])
        #: footprint moves of the swing in flight: (phase s0, dx, dy, dyaw) each
        self._retargets: list[tuple[float, float, float, float]] = []
        #: the plan revision in force (the CP command names the one of each tick)
        self.plan_revision = 0
        #: the foot in flight this tick (on terrain) and its swing phase
        self._swinging: tuple[str, float] | None = None
        #: per side the indices (hip pitch, knee, ankle pitch) among the 12 joints, and the
        #: ankle pitch's range [rad] shrunk by ANKLE_MARGIN
        self._pitch_joints: dict[str, tuple[tuple[int, int, int], float, float]] = {}
        for side in ("left", "right"):
            leg = robot.description.leg(side)
            hp, kn, ap = (robot.joint_names.index(leg[k]) for k in (2, 3, 4))
            self._pitch_joints[side] = ((hp, kn, ap), float(robot.q_lower[ap]) + ANKLE_MARGIN,
                                        float(robot.q_upper[ap]) - ANKLE_MARGIN)
        self._half_sole = 0.5 * robot.foot.length  # [m]

    def retune(self, changes: Mapping[str, Any],
               node: str = "zmp_admittance_controller") -> None:
        """Apply live parameters (``k_f``, ``zmp_filter_time``) from the next :meth:`update`
        on: checked as at start-up (:func:`~cp_walking.core.params.retuned`; a read-only or
        unknown one raises :class:`ParameterError` naming it, and nothing changes). The
        integrators and the filter keep their state."""
        config = retuned(self.config, WHOLE_BODY_PARAMS, changes, node)
        alpha = lowpass_gain(config.dt, config.zmp_filter_time)
        self.admittance.set_k_f(config.k_f)
        self.config, self._zmp_alpha = config, alpha

    def revise(self, plan: FootstepPlan, revision: int, swing_phase: float) -> None:
        """Use revision ``revision`` of the plan (a step adjustment: same timing, moved
        footprints, perhaps a lower CoM height profile) from this tick on, at the swing phase
        ``swing_phase`` of the step in progress. A foot in flight re-targets from where it is:
        the move of its footprint is blended in over the rest of the swing
        (:func:`~cp_walking.core.control.swing.retarget_offset`), so its pose and velocity
        stay continuous."""
        self.schedule = GaitSchedule(plan, self.config.min_double_support)
        self.plan_revision = revision
        if self._footholds is not None:
            self._footholds = footholds_by_side(plan)
        # a recovery may lower the CoM (step adjustment, vertical motion in recovery)
        self.height = plan.com_height_profile()
        self._planned = plan.planned_height()
        step, status = self._seen  # a revision keeps the number of steps
        if status is SwingStatus.SWINGING and 0 <= step < len(self.schedule.steps):
            was = self._swing_end()
            to = self.schedule.steps[step].swing_to
            d = (to.x - was[0], to.y - was[1], to.yaw - was[2])
            if d != (0.0, 0.0, 0.0) and swing_phase < 1.0:
                self._retargets.append((swing_phase, *d))

    def _on_ground(self, side: str, pose: np.ndarray) -> np.ndarray:
        """The sole pose (x, y, z, yaw) put on the ground as the estimator puts its anchor: at
        z = 0 on the flat floor, else on the plane of the nearest foothold of ``side`` (its
        height at (x, y); its roll and pitch are kept for the IK)."""
        x, y, _, yaw = pose.tolist()
        if self._footholds is None:
            return np.array((x, y, 0.0, yaw))
        best = nearest_foothold(self._footholds[side], x, y)
        self._tilt[side] = (best.roll, best.pitch)
        return np.array((x, y, best.height_at(x, y), yaw))

    def _landed(self, side: str, pose: np.ndarray) -> np.ndarray:
        """The sole pose (x, y, z, yaw) latched at the touch-down of ``side``: :meth:`_on_ground`
        (z = 0 on the flat floor, the foothold's plane on terrain), except on terrain for a
        foot that touched down more than :data:`LANDING_TOLERANCE` off its foothold's plane:
        that one is latched where it *is* (its estimated z), the ground being there in the
        estimator's frame. Leg odometry drifts along x (the soles creep downhill: 1.1 cm after
        2.2 m of a 10 deg ramp, with ideal sensors too), which an inclined plane turns into a
        height error (tan(10 deg) * 1.1 cm = 1.9 mm at the kink onto the plateau); the
        foothold's plane there pressed the stiff leg 2.1 mm into the ground (3.6 kN, both feet
        off the ground for 9 ms)."""
        on_plane = self._on_ground(side, pose)
        z = float(pose[2])
        if self._footholds is None or abs(z - float(on_plane[2])) <= LANDING_TOLERANCE:
            return on_plane
        return np.array((on_plane[0], on_plane[1], z, on_plane[3]))

    def _is_swinging(self, side: str, gait: GaitState) -> bool:
        """``side`` is the swing foot of the ``gait`` state's step and has not landed."""
        return (gait.step >= 0 and gait.swing is SwingStatus.SWINGING
                and self.schedule.steps[gait.step].swing_side == side)

    def _reframe(self, dz: float, anchor: str) -> None:
        """The estimator's world frame moved up by ``dz`` [m] at a switch of its anchor to
        ``anchor``: it puts the new anchor on its foothold's plane, which corrects the leg
        odometry's height error (the drift along x on a ramp seen as a height at the kink
        onto level ground: 1.8 mm after 2.2 m of a 10 deg ramp). The poses this stage latched
        in the old frame move with it: the other foot on the ground and the swing's start, so
        the commanded feet keep their real relative placement (2 mm between two stiff legs on
        the ground pressed one sole off the ground and put the ZMP at the other's heel)."""
        other = "right" if anchor == "left" else "left"
        assert self._grounded is not None
        self._grounded[other] = self._grounded[other] + np.array((0.0, 0.0, dz, 0.0))
        self._lift_start = self._lift_start + np.array((0.0, 0.0, dz, 0.0))

    def _swing_end(self) -> tuple[float, float, float]:
        """The footprint (x, y, yaw) the foot in flight is heading for."""
        x, y, yaw = self._lift_target
        for _, dx, dy, dyaw in self._retargets:
            x, y, yaw = x + dx, y + dy, yaw + dyaw
        return x, y, yaw

    def _feet_targets(self, state: EstimatedState, gait: GaitState,
                      tp: float) -> tuple[np.ndarray, np.ndarray]:
        """Sole targets (x, y, z, yaw) of both feet at plan time ``tp`` in the ``gait`` state.

        A foot on the ground is commanded where it *is* (its estimated pose, latched when it
        touched down; the anchor foot at the estimator's anchor pose): with stiff joints, a
        target a millimetre off the real foot position would press the legs against each other
        through the ground. A swinging foot (the gait state machine decides lift-off and
        touch-down) moves from its lift-off pose to the planned footprint at the swing phase s
        and approaches the ground at ``touchdown_speed``; if the F/T sensor has not confirmed
        contact by the landing time it keeps descending at that speed (at most
        ``touchdown_depth`` below the expected ground).
        """
        anchor = "left" if state.anchor_left else "right"
        est = {"left": state.left_foot, "right": state.right_foot}
        self._swinging = None
        if self._grounded is None:  # first tick: both feet are on the ground
            self._grounded = {s: self._on_ground(s, est[s]) for s in ("left", "right")}
        grounded = self._on_ground(anchor, est[anchor])
        if anchor != self._anchor and self._footholds is not None \
                and not self._is_swinging(anchor, gait):
            self._reframe(float(grounded[2] - self._grounded[anchor][2]), anchor)
        self._anchor = anchor
        self._grounded[anchor] = grounded
        seen, self._seen = self._seen, (gait.step, gait.swing)
        if seen[1] is SwingStatus.SWINGING and seen[0] != gait.step:
            # the step ended with its foot still swinging (its F/T sensor never confirmed the
            # touch-down, e.g. a long recovery step that lands unloaded): the foot is on the
            # ground where it is, as at a confirmed touch-down, instead of being sent back to
            # where it lifted off (a jump of a whole step in one tick)
            side = self.schedule.steps[seen[0]].swing_side
            self._grounded[side] = self._on_ground(side, est[side])
        poses = dict(self._grounded)
        if gait.step < 0 or gait.swing is SwingStatus.ON_GROUND:
            return poses["left"], poses["right"]
        step = self.schedule.steps[gait.step]
        side = step.swing_side
        if gait.swing is SwingStatus.LANDED:
            if seen != self._seen:  # the touch-down tick: the foot stays where it landed
                self._grounded[side] = self._landed(side, est[side])
                return self._grounded["left"], self._grounded["right"]
            return poses["left"], poses["right"]  # touched down: wait for the switch
        if seen != self._seen:  # the lift-off tick: the swing starts from the foot's pose
            self._lift_start = poses[side].copy()
            to = step.swing_to
            self._lift_target = (to.x, to.y, to.yaw)
            self._lift_target_z = to.z
            self._lift_tilts = (self._tilt[side], (to.roll, to.pitch))
            self._retargets = []
        t_land = step.t_start + step.duration - 0.5 * self.schedule.transfer
        s = gait.swing_phase
        tx, ty, tyaw = self._lift_target
        sx, sy, sz, syaw = self._lift_start.tolist()
        if self._footholds is None:
            px, py, pz, yaw = swing_pose(sx, sy, syaw, tx, ty, tyaw, s, self.config.swing_height)
        else:  # on terrain: lift above the higher foothold, move, descend
            px, py, pz, yaw = terrain_swing_pose(sx, sy, sz, syaw, tx, ty, self._lift_target_z,
                                                 tyaw, s, self.config.swing_height)
            self._tilt[side] = terrain_swing_tilt(*self._lift_tilts, s)
            self._swinging = (side, s)
        for s0, dx, dy, dyaw in self._retargets:  # the footprint moved in flight
            r = retarget_offset(s0, s)
            px, py, yaw = px + r * dx, py + r * dy, yaw + r * dyaw
        # Final approach at touchdown_speed (a stiff position-controlled leg must not hit the
        # ground fast: the ground height is only known to a few mm), continued as a ground
        # search below the expected ground if the touch-down is late.
        if self._footholds is None:  # the flat floor: the target foothold at z = 0
            z = sz * (1.0 - s) + pz
            if s >= 0.5:  # descending half: never faster than touchdown_speed near the ground
                approach = self.config.touchdown_speed * (t_land - tp)
                z = max(z, approach, -self.config.touchdown_depth)
        else:  # terrain_swing_pose's height, the same final approach to the foothold's
            tz = self._lift_target_z
            z = pz
            if s >= 0.5:
                approach = self.config.touchdown_speed * (t_land - tp)
                z = max(z, tz + approach, tz - self.config.touchdown_depth)
        poses[side] = np.array((px, py, z, yaw))
        return poses["left"], poses["right"]

    def update(self, state: EstimatedState, cmd: CpCommand,
               plan: FootstepPlan | None = None) -> WholeBodyCommand:
        """One tick: (21)-(22) -> CoM target; gait -> feet targets; IK -> joint commands.
        In the gait state FALLEN: the safe posture instead (:meth:`_fallen`).

        ``plan``: the plan of ``cmd.plan_revision`` when that is not the revision in force
        (:meth:`revise`); InputError if it is missing then."""
        if cmd.gait.phase is GaitPhase.FALLEN:
            return self._fallen(state)
        c = self.config
        check_state(state)
        if cmd.plan_revision != self.plan_revision:
            if plan is None:
                raise InputError(f"cp_command at t = {cmd.t} s uses plan revision "
                                 f"{cmd.plan_revision}, the stage has {self.plan_revision}: "
                                 "the revision's plan is missing")
            self.revise(plan, cmd.plan_revision, cmd.gait.swing_phase)
        zp = cmd.zmp_projected
        if not math.isfinite(float(zp.dot(zp))):
            require_finite("cp_command.zmp_projected", zp)
        # the integrators advance by the sim time since the previous update (whole ticks):
        # a stage that missed ticks (real-time mode) keeps the walk's time scale
        n = elapsed_periods(state.t, self._t_prev, c.dt) if self._started else 1
        if n < 1:
            raise InputError(f"state at t = {state.t} s is not after the previous one "
                             f"(t = {self._t_prev} s): repeated or out of order")
        self._t_prev = state.t
        if not self._started:
            self.admittance.reset(self._com_init, (0.0, 0.0))
            self._zmp_filtered = zp.tolist()
            self._started = True
        dt, alpha = (c.dt, self._zmp_alpha) if n == 1 else (
            n * c.dt, lowpass_gain(n * c.dt, c.zmp_filter_time))
        com = state.com.tolist()
        tp = state.t - c.walk_start_time
        z_plan = self.com_height + self.height.dz(tp) if self.height else self.com_height
        # on terrain the CoM target is in the world (above the footholds it follows), (21)-(22)
        # take the height above the ground plane: the anchor foothold's (the estimator's)
        z_world, ground = z_plan, 0.0
        if self._footholds is not None:
            z_world = self.com_height + self._planned.world_offset(tp)
            ground = float((state.left_foot if state.anchor_left else state.right_foot)[2])
        if c.zmp_model == ZmpModel.LIP:
            fz = self.mass * self.g
            z = z_plan
            mx = my = 0.0
        else:
            fz = float(state.force[2])
            z = com[2] if self._footholds is None else com[2] - ground
            mx, my = state.moment_terms.tolist()
            if not z > 0.0:
                require_positive("com_height", z)
        # first-order filter of the projected ZMP (see ``zmp_filter_time``)
        zx, zy = zp.tolist()
        pdx, pdy = self._zmp_filtered
        pdx += alpha * (zx - pdx)
        pdy += alpha * (zy - pdy)
        self._zmp_filtered = [pdx, pdy]
        px, py = state.zmp.tolist()
        adm = self.admittance
        adm.step(px, py, pdx, pdy, com[0], com[1], z, fz, mx, my, state.zmp_valid, dt)
        xd, yd = adm.position
        v_d = np.array(adm.velocity)
        left, right = self._feet_targets(state, cmd.gait, tp)
        com_target = np.array((xd, yd, z_world))
        ll, rr = left.tolist(), right.tolist()
        # on terrain each sole takes its foothold's (roll, pitch) (the swing one blends
        # between its two footholds'); on the flat floor both are level
        tilts = LEVEL if self._footholds is None else (self._tilt["left"], self._tilt["right"])
        res = self.ik.solve(com_target, left[:3], ll[3], right[:3], rr[3],
                            _angle_mean(ll[3], rr[3]), self._q, tilts)
        if self._swinging is not None:
            res = self._free_swing_pitch(res, com_target, left, right, tilts)
        self._q = res.q
        return WholeBodyCommand(res.joints, com_target, v_d, left, right, res.reachable,
                                res.reason)

    def _free_swing_pitch(self, res: IKResult, com: np.ndarray, left: np.ndarray,
                          right: np.ndarray,
                          tilts: tuple[tuple[float, float], tuple[float, float]]) -> IKResult:
        """On terrain: the IK result ``res`` with the swinging sole pitched (about its toe edge
        at the lift-off, about its centre once lifted: :func:`~cp_walking.core.control.swing.
        pivot_offset`; within
        :func:`~cp_walking.core.control.swing.free_pitch_cap`) so that its ankle pitch
        stays ANKLE_MARGIN [rad] inside its range: a foot lifted high behind the body going up
        stairs, or left on the higher tread going down, would need more dorsiflexion than the
        ankle has (the heel lift humans make there). The ankle pitch the sole needs follows
        from the leg's parallel pitch axes, hip pitch + knee + ankle pitch = the sole's pitch
        (level pelvis, Kajita et al. 2014, sec. 2.5); each re-solve moves the pitch by the
        ankle's distance to that bound (the ankle moves with the sole, so the knee and hip
        change a little: the error shrinks several times per solve),
        at most FREE_PITCH_SOLVES. Returns ``res`` itself when the level sole's ankle is
        inside (no re-solve)."""
        assert self._swinging is not None
        side, s = self._swinging
        (hp, kn, ap), lo, hi = self._pitch_joints[side]
        k = 0 if side == "left" else 1
        roll, pitch = tilts[k]
        cap = free_pitch_cap(s)
        extra = 0.0
        soles = [left[:3], right[:3]]
        yaw = float((left if k == 0 else right)[3])
        ll, rr = left.tolist(), right.tolist()
        for _ in range(FREE_PITCH_SOLVES):
            q = res.joints
            ankle = pitch + extra - (float(q[hp]) + float(q[kn]))  # without the joint limit
            if extra == 0.0 and lo <= ankle <= hi:
                break
            # the ankle at the bound it is turned away from (outside: the nearer one)
            bound = lo if extra > 0.0 or (extra == 0.0 and ankle < lo) else hi
            need = min(max(extra + bound - ankle, -cap), cap)
            if abs(need - extra) < 1e-6:
                break
            extra = need
            turned = list(tilts)
            turned[k] = (roll, pitch + extra)
            soles[k] = (left if k == 0 else right)[:3] + pivot_offset(extra, yaw,
                                                                      self._half_sole, s)
            res = self.ik.solve(com, soles[0], ll[3], soles[1], rr[3],
                                _angle_mean(ll[3], rr[3]), res.q, (turned[0], turned[1]))
        return res

    def _fallen(self, state: EstimatedState) -> WholeBodyCommand:
        """After a detected fall: the crouch of :class:`SafePosture` from the last joint
        command, open loop (no ZMP control, no IK; the state gives only the time). Reported
        as targets: the last commanded CoM (x, y) at the crouch's CoM height, the estimated
        soles on the ground."""
        check_state(state)
        joints = self.safe_posture.joints(state.t, self._q[7:])
        xd, yd = self.admittance.position
        return WholeBodyCommand(joints, np.array((xd, yd, self.safe_posture.com_height)),
                                np.zeros(2), self._on_ground("left", state.left_foot),
                                self._on_ground("right", state.right_foot), True,
                                "fallen: safe posture (crouch)")
