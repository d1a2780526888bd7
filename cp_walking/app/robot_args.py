"""``--robot NAME_OR_PATH`` of the commands: the robot, and plans validated for it."""

from __future__ import annotations

import argparse
from pathlib import Path

from cp_walking.core.model.robot_model import RobotModel
from cp_walking.core.plan.footsteps import FootstepPlan, load_plan
from cp_walking.description.robot import DEFAULT_ROBOT, ROBOTS_DIR


def add_robot_argument(parser: argparse.ArgumentParser) -> None:
    """``--robot``: a robot of the package or the path of a robot YAML."""
    known = sorted(p.parent.name for p in ROBOTS_DIR.glob("*/robot.yaml"))
    parser.add_argument("--robot", default=DEFAULT_ROBOT, metavar="NAME_OR_PATH",
                        help=f"the robot: one of {', '.join(known)} or the path of a robot "
                        f"YAML (cp_walking/description/robot.py; default {DEFAULT_ROBOT})")


def load_plan_for(path: str | Path, robot: str) -> FootstepPlan:
    """The plan at ``path`` validated with the reach limits and the sole of ``robot``
    (PlanError naming the step and field, RobotModelError for a bad robot)."""
    return load_plan(path, RobotModel.load(robot).reach_limits())
