"""The control pipeline of one walk (paper Fig. 6), built once for every way it runs.

``StateEstimator`` (sensors -> state) -> ``CpControllerStage`` (reference (9)-(10), law (5) or
(17)-(18), projection) -> ``WholeBodyStage`` (ZMP control (21)-(22), gait, swing, IK -> joint
commands). Each ROS node builds its stage with one of the ``make_*`` functions from its own
declared parameters; the in-process loop (:func:`cp_walking.app.runner.run_walk`) builds all
three with :meth:`Stages.from_params`, which calls the same functions, so the graph in lockstep
and the loop run identical stages.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from cp_walking.core.control.cp_controller import CpControllerConfig, CpControllerStage
from cp_walking.core.control.fall_detection import FallDetectorConfig
from cp_walking.core.control.safe_posture import SafePostureConfig
from cp_walking.core.control.whole_body_controller import WholeBodyConfig, WholeBodyStage
from cp_walking.core.errors import UnreachableError
from cp_walking.core.estimation.state_estimation import EstimatorConfig, StateEstimator
from cp_walking.core.model.dls_ik import WholeBodyIK, standing_configuration
from cp_walking.core.model.robot_model import RobotModel, pin_q
from cp_walking.core.plan.footsteps import FootstepPlan, footholds_by_side
from cp_walking.core.state import CpCommand

#: the nodes whose stages make up the pipeline, in the order of the chain
STAGE_NODES = ("state_estimator", "cp_controller", "zmp_admittance_controller")


def initial_configuration(robot: RobotModel, plan: FootstepPlan) -> np.ndarray:
    """Full pinocchio q of the robot standing on the plan's initial feet, CoM above their
    middle at the robot's nominal CoM height plus the plan's height offset at its start
    (the sim bridge's initial state and the whole-body stage's first IK guess); on terrain
    the feet at their footholds' heights and the CoM that much higher (the sim bridge uses
    the joints and x, y only: it stands the robot on the ground itself)."""
    com_height = robot.nominal_com_height + plan.com_height_profile().dz(0.0)
    half_width = abs(plan.initial_left.y - plan.initial_right.y) / 2
    guess_joints = standing_configuration(robot, com_height, feet_y=half_width)
    lf, rf = plan.initial_left, plan.initial_right
    if footholds_by_side(plan) is not None:
        com_height = com_height + plan.support_height_profile().dz(0.0)
    mid = np.array(((lf.x + rf.x) / 2, (lf.y + rf.y) / 2, com_height))
    q0 = pin_q(np.array((mid[0], mid[1], com_height)), np.array((1.0, 0.0, 0.0, 0.0)),
               guess_joints)
    ik = WholeBodyIK(robot, max_iterations=100)
    res = ik.solve(mid, np.array((lf.x, lf.y, lf.z)), lf.yaw, np.array((rf.x, rf.y, rf.z)),
                   rf.yaw, (lf.yaw + rf.yaw) / 2, q0)
    if not res.reachable:
        raise UnreachableError(f"initial stance not reachable: {res.reason}")
    return res.q


def make_estimator(robot: RobotModel, plan: FootstepPlan,
                   params: Mapping[str, Any]) -> StateEstimator:
    """State estimator anchored at the plan's initial feet (x [m], y [m], yaw [rad]), and at
    the plan's footholds when they are not all flat at z = 0 (:class:`StateEstimator`)."""
    lf, rf = plan.initial_left, plan.initial_right
    return StateEstimator(robot, EstimatorConfig.from_params(params), (lf.x, lf.y, lf.yaw),
                          (rf.x, rf.y, rf.yaw), footholds_by_side(plan))



def make_cp_controller(robot: RobotModel, plan: FootstepPlan,
                       params: Mapping[str, Any]) -> CpControllerStage:
    """CP controller (reference (9)-(10), law (5) or (17)-(18), projection of section IV, fall
    detection)."""
    return CpControllerStage(plan, CpControllerConfig.from_params(params), robot,
                             FallDetectorConfig.from_params(params))


def make_whole_body(robot: RobotModel, plan: FootstepPlan,
                    params: Mapping[str, Any]) -> tuple[WholeBodyStage, np.ndarray]:
    """ZMP admittance (21)-(22) + IK stage (with the safe posture after a fall) and the initial
    full configuration it starts from."""
    q_init = initial_configuration(robot, plan)
    return WholeBodyStage(robot, plan, WholeBodyConfig.from_params(params), q_init,
                          SafePostureConfig.from_params(params)), q_init


@dataclass
class Stages:
    """The three control stages of one walk."""

    robot: RobotModel
    estimator: StateEstimator
    cp: CpControllerStage
    whole_body: WholeBodyStage
    q_full_init: np.ndarray

    def plan_of(self, cmd: CpCommand) -> FootstepPlan | None:
        """The plan revision ``cmd`` was computed with if the whole-body stage does not use it
        yet (the in-process hand-over of a step adjustment; in the graph the plan topic
        carries it), else None."""
        if cmd.plan_revision == self.whole_body.plan_revision:
            return None
        return self.cp.revisions[cmd.plan_revision].plan

    @classmethod
    def from_params(cls, robot: RobotModel, plan: FootstepPlan,
                    params: Mapping[str, Mapping[str, Any]]) -> Stages:
        """The stages of the validated parameter sections ``params[node]`` of
        :data:`STAGE_NODES` (as the nodes declare them)."""
        estimator = make_estimator(robot, plan, params["state_estimator"])
        cp = make_cp_controller(robot, plan, params["cp_controller"])
        whole_body, q_init = make_whole_body(robot, plan, params["zmp_admittance_controller"])
        return cls(robot, estimator, cp, whole_body, q_init)
