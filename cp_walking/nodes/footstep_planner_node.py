"""``footstep_planner`` node: publishes the footstep plan, latched.

Topic: ``/cp_walking/footstep_plan``.

The plan travels as ``std_msgs/String`` holding the plan YAML (format of
``cp_walking.footsteps``): lossless, validated again by every receiver, and it carries the
durations that a ``PoseArray`` cannot. It is re-published every ``publish_period`` s.
"""

from __future__ import annotations

from pathlib import Path

from std_msgs.msg import String

from cp_walking.footsteps import PlanError, load_plan
from cp_walking.nodes.messages import FOOTSTEP_PLAN, plan_to_msg
from cp_walking.nodes.ros_common import LATCHED_PUB_QOS, LoopNode, declare_parameters, run_node
from cp_walking.params import CONFIG_DIR, ParameterError, ParamSpec

FOOTSTEP_PLANNER_PARAMS = (
    ParamSpec("plan_file", "str", "footstep plan YAML; empty = the package's "
              "config/paper_plan.yaml", default=""),
    ParamSpec("publish_period", "float", "re-publication period of the latched plan [s]",
              default=1.0, minimum=0.01, maximum=3600.0),
)


class FootstepPlannerNode(LoopNode):
    """Loads and validates the plan at startup (exit 2 if invalid), then publishes it."""

    def __init__(self) -> None:
        super().__init__("footstep_planner")
        p = declare_parameters(self, FOOTSTEP_PLANNER_PARAMS)
        path = Path(p["plan_file"] or CONFIG_DIR / "paper_plan.yaml")
        try:
            plan = load_plan(path)
        except (PlanError, OSError, ValueError, TypeError, AttributeError) as exc:
            raise ParameterError(f"node 'footstep_planner': parameter 'plan_file' = "
                                 f"'{path}': invalid plan: {exc}") from None
        self.msg = plan_to_msg(plan)
        self.pub = self.create_publisher(String, FOOTSTEP_PLAN, LATCHED_PUB_QOS)
        self.pub.publish(self.msg)
        self.create_timer(p["publish_period"], lambda: self.pub.publish(self.msg))
        self.get_logger().info(f"publishing {path} ({len(plan.steps)} steps) on {FOOTSTEP_PLAN}")


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking footstep_planner --ros-args -p plan_file:=PLAN.yaml``."""
    run_node(FootstepPlannerNode, args)


if __name__ == "__main__":
    main()
