"""Base of the graph's nodes: declared parameters, the latched footstep plan, the lean loop.

A node declares its spec table (the core tables are the single source of truth), waits for a
valid plan on ``/cp_walking/footstep_plan``, then builds its stage and its hot-path entities
(:meth:`GraphNode.on_plan`). The plan is taken through
:class:`~cp_walking.ros.plan_input.PlanInput`: only from this namespace's footstep planner
(revision 0) and CP controller (revisions > 0), within ``max_plan_steps`` and
``max_plan_bytes``. A malformed plan is logged and ignored; the
node keeps waiting. Later messages on the topic with ``revision`` > 0 are the cp_controller's
step adjustments (:meth:`GraphNode.on_plan_revision`); the CP command names the revision each
tick uses.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import ParameterEvent

from cp_walking.core.errors import CpWalkingError
from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.params import retuned
from cp_walking.core.plan.footsteps import FootstepPlan
from cp_walking.ros.loop import LeanLoop, LoopNode
from cp_walking.ros.messages import LIVE_PARAMETERS, live_parameters_msg
from cp_walking.ros.node_params import PLAN_LIMIT_PARAMS, ROBOT_PARAM, node_robot, robot_values
from cp_walking.ros.parameters import declare_parameters
from cp_walking.ros.plan_input import PlanInput
from cp_walking.ros.qos import REVISIONS_QOS


class GraphNode(LoopNode):
    """LoopNode with validated parameters (:attr:`params`) and the plan subscription."""

    #: its :meth:`run` paces the loop itself (the sim bridge); in a container it drives the
    #: shared loop, the other nodes are served from inside its waits
    drives_loop = False

    def __init__(self, node_name: str, specs: Sequence[Any]) -> None:
        super().__init__(node_name)
        table = (*specs, ROBOT_PARAM, *PLAN_LIMIT_PARAMS)
        declared = declare_parameters(self, table)
        #: the robot (parameter ``robot``); its YAML's parameters for this node win over the
        #: params file's (a node cannot tell a file value from a ``-p`` one)
        self.robot = node_robot(node_name, declared)
        self.params: dict[str, Any] = robot_values(node_name, table, declared, self.robot)
        self.spec_table = table
        #: the node's stage once the plan is in (:meth:`on_plan`): live parameters retune it
        self.stage: Any = None
        self._robot_model: RobotModel | None = None
        self.plan: FootstepPlan | None = None
        self.plan_input = PlanInput(self, REVISIONS_QOS, self.params, self._on_plan_msg)
        #: subscriptions whose every queued message is dispatched (LeanLoop): a CP command
        #: may name any plan revision, none may be skipped
        self.every_message = (self.plan_input.subscription,)
        self.lean = LeanLoop(self, timeout_sec=0.1, on_timeout=self.on_idle, conflate=True)
        #: the applied live sets, each stamped with its first tick (recorded: a rerun applies
        #: them at the same ticks); only nodes with live parameters have one
        self.live_pub = self.create_publisher(ParameterEvent, LIVE_PARAMETERS, REVISIONS_QOS) \
            if self.live_specs else None

    def _on_plan_msg(self, revision: int, plan: FootstepPlan) -> None:
        if revision > 0:
            if self.plan is not None:
                self.on_plan_revision(revision, plan)
            return
        if self.plan is not None:
            if plan != self.plan:
                self.get_logger().warning("a new footstep plan arrived while walking: ignored")
            return
        self.plan = plan
        if self.live_pending:  # set before the plan: the stage starts with it (tick 0)
            self.params.update(self.live_pending)
            self._publish_live(0, self.live_pending)
            self.live_pending = {}
        self.on_plan(plan)
        self.lean.rebuild()
        self.get_logger().info(f"footstep plan received ({len(plan.steps)} steps); ready")

    def check_live(self, changes: dict[str, Any]) -> None:
        """A dry run of ``changes`` on the stage's config (the path of :meth:`apply_live`)."""
        if self.stage is not None:
            retuned(self.stage.config, tuple(self.spec_table), changes, self.get_name())

    def apply_live(self, tick: int) -> None:
        """Apply the live parameters set since the last tick (:attr:`live_pending`) to the
        stage, at the boundary before ``tick``; logged with the tick. Call only when
        :attr:`live_pending` is not empty (the hot path tests it)."""
        changes, self.live_pending = self.live_pending, {}
        was = {k: self.params.get(k) for k in changes}
        try:
            self.stage.retune(changes, self.get_name())
        except CpWalkingError as exc:  # checked at the set: only a bug gets here
            self.get_logger().error(f"tick {tick}: live parameters {changes} not applied: "
                                    f"{exc}")
            return
        self.params.update(changes)
        self._publish_live(tick, changes)
        self.get_logger().info(f"tick {tick}: live parameter(s) applied: " + ", ".join(
            f"{k} = {v!r} (was {was[k]!r})" for k, v in changes.items()))

    def _publish_live(self, tick: int, changes: dict[str, Any]) -> None:
        if self.live_pub is not None:
            self.live_pub.publish(live_parameters_msg(self.get_fully_qualified_name(), tick,
                                                      changes))

    @property
    def robot_model(self) -> RobotModel:
        """The pinocchio model of :attr:`robot` (built on first use)."""
        if self._robot_model is None:
            self._robot_model = RobotModel.load(self.robot)
        return self._robot_model

    def on_plan(self, plan: FootstepPlan) -> None:
        """Build the stage and create the hot-path subscriptions/publishers (override)."""

    def on_plan_revision(self, revision: int, plan: FootstepPlan) -> None:
        """A step adjustment's plan revision arrived (override where it is used)."""

    def on_idle(self) -> None:
        """Called after 0.1 s without any message (override)."""

    def run(self) -> None:
        self.lean.run()
