"""``footstep_planner`` node: publishes the footstep plan, latched.

Topic: ``/cp_walking/footstep_plan``.

The plan travels as ``cp_walking_msgs/FootstepPlan`` (initial feet, timing, steps with
their durations, CoM height knots: everything of the plan file, float64), stamped with the
node's clock at startup; every receiver validates it again. It is re-published every
``publish_period`` s (the same message).
"""

from __future__ import annotations

from cp_walking_msgs.msg import FootstepPlan as FootstepPlanMsg

from cp_walking.core.errors import ParameterError
from cp_walking.ros.loop import LoopNode
from cp_walking.ros.messages import FOOTSTEP_PLAN, plan_to_msg
from cp_walking.ros.node_params import (
    FOOTSTEP_PLANNER_PARAMS,
    PLAN_LIMIT_PARAMS,
    ROBOT_PARAM,
    load_planner_plan,
    plan_path,
)
from cp_walking.ros.parameters import declare_parameters
from cp_walking.ros.process import run_node
from cp_walking.ros.qos import LATCHED_PUB_QOS

__all__ = ["FOOTSTEP_PLANNER_PARAMS", "FootstepPlannerNode", "main"]


class FootstepPlannerNode(LoopNode):
    """Loads and validates the plan at startup (exit 2 if invalid or beyond
    ``max_plan_steps`` / ``max_plan_bytes``: the receivers would reject it), then publishes it."""

    def __init__(self) -> None:
        super().__init__("footstep_planner")
        p = declare_parameters(self, (*FOOTSTEP_PLANNER_PARAMS, ROBOT_PARAM, *PLAN_LIMIT_PARAMS))
        path = plan_path(p)
        plan = load_planner_plan(p)
        self.msg = plan_to_msg(plan, self.get_clock().now().nanoseconds)
        from rclpy.serialization import serialize_message

        size = len(serialize_message(self.msg))
        if size > p["max_plan_bytes"]:
            raise ParameterError(f"node 'footstep_planner': parameter 'plan_file' = '{path}': "
                                 f"the plan message has {size} bytes, above parameter "
                                 f"'max_plan_bytes' = {p['max_plan_bytes']}")
        self.pub = self.create_publisher(FootstepPlanMsg, FOOTSTEP_PLAN, LATCHED_PUB_QOS)
        self.pub.publish(self.msg)
        self.create_timer(p["publish_period"], lambda: self.pub.publish(self.msg))
        topic = self.resolve_topic_name(FOOTSTEP_PLAN)
        self.get_logger().info(f"publishing {path} ({len(plan.steps)} steps) on {topic}")


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking footstep_planner --ros-args -p plan_file:=PLAN.yaml``."""
    run_node(FootstepPlannerNode, args)


if __name__ == "__main__":
    main()
