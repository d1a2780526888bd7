"""The footstep plan as the graph's nodes take it: origin, role, size, then the parse.

Every node that reads ``cp_walking/footstep_plan`` (the estimator, the CP controller, the
whole-body controller, the sim bridge, the live view) subscribes through :class:`PlanInput`:

* origin (:mod:`cp_walking.ros.origin`): only this namespace's ``footstep_planner`` and
  ``cp_controller`` publish plans; anyone else's message is dropped unparsed;
* role: revision 0 only from the footstep planner, revisions > 0 (step adjustments) only from
  the CP controller (the revision is read from the CDR bytes,
  :func:`~cp_walking.ros.cdr.decode_plan_head`);
* bounds: at most ``max_plan_bytes`` serialized bytes and ``max_plan_steps`` steps (checked on
  the bytes, before the parse);
* a re-publication of the revision-0 plan already taken (the same bytes) is not parsed again.

What is refused is counted per publisher and reason and logged once (the guard's
:meth:`~cp_walking.ros.origin.OriginGuard.refuse`); a plan that does not validate is logged
and ignored, as before.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cp_walking.core.errors import PlanError
from cp_walking.core.plan.footsteps import FootstepPlan
from cp_walking.ros.cdr import decode_plan_head
from cp_walking.ros.errors import CdrError
from cp_walking.ros.messages import FOOTSTEP_PLAN, plan_from_msg
from cp_walking.ros.node_params import PLAN_LIMIT_PARAMS
from cp_walking.ros.origin import Origin, OriginGuard, qualified

__all__ = ["CONTROLLER", "PLANNER", "PLAN_LIMIT_PARAMS", "PlanInput", "plan_limit_problem"]

PLANNER, CONTROLLER = "footstep_planner", "cp_controller"


def plan_limit_problem(n_bytes: int, n_steps: int, limits: dict[str, Any]) -> str | None:
    """Why a plan of ``n_bytes`` serialized bytes and ``n_steps`` steps is out of
    ``limits`` (the values of :data:`PLAN_LIMIT_PARAMS`), or None."""
    if n_bytes > limits["max_plan_bytes"]:
        return f"{n_bytes} bytes, above max_plan_bytes {limits['max_plan_bytes']}"
    if n_steps > limits["max_plan_steps"]:
        return f"{n_steps} steps, above max_plan_steps {limits['max_plan_steps']}"
    return None


class PlanInput:
    """The plan subscription of one node; ``on_plan(revision, plan)`` gets what passes."""

    def __init__(self, node: Any, qos: Any, limits: dict[str, Any],
                 on_plan: Callable[[int, FootstepPlan], None]) -> None:
        from cp_walking_msgs.msg import FootstepPlan as FootstepPlanMsg

        self._msg_type = FootstepPlanMsg
        self.node, self.limits, self.on_plan = node, dict(limits), on_plan
        ns = node.get_namespace()
        self.roles = {0: qualified(ns, PLANNER), 1: qualified(ns, CONTROLLER)}
        self.subscription = node.guarded_subscription(
            FootstepPlanMsg, FOOTSTEP_PLAN, self._on_raw, qos, [PLANNER, CONTROLLER],
            "footstep plan")
        self.guard: OriginGuard = node.origin_guards[self.subscription]
        self._taken0: bytes | None = None  # the bytes of the revision-0 plan taken

    def _on_raw(self, raw: bytes, origin: Origin) -> None:
        if raw == self._taken0:
            return  # the planner's re-publication: parsed once
        try:
            revision, n_steps = decode_plan_head(raw)
        except CdrError as exc:
            self.guard.refuse(origin, f"malformed footstep plan: {exc}")
            return
        want = self.roles[0 if revision == 0 else 1]
        if origin.node != want:
            self.guard.refuse(origin, "a plan revision " + ("0" if revision == 0 else "> 0")
                              + f" is published only by {want}")
            return
        problem = plan_limit_problem(len(raw), n_steps, self.limits)
        if problem is not None:
            self.guard.refuse(origin, f"plan revision {revision} too large: {problem}")
            return
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(raw, self._msg_type)
        try:
            plan = plan_from_msg(msg)
        except PlanError as exc:
            topic = self.node.resolve_topic_name(FOOTSTEP_PLAN)
            self.node.get_logger().error(f"malformed footstep plan (revision {revision}) on "
                                         f"{topic} ignored: {exc}")
            return
        if revision == 0:
            self._taken0 = raw
        self.on_plan(revision, plan)
