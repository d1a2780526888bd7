"""``container`` executable: several graph nodes in one process and one thread.

``ros2 run cp_walking container state_estimator cp_controller zmp_admittance_controller
--ros-args --params-file config/cp_walking.yaml``

A Python counterpart of a ROS 2 component container. Each node keeps its name, its
parameter section and its topics (``-p NODE:NAME:=VALUE`` sets one node's parameter); the
graph is the same graph. What changes is the transport: the nodes share one
:class:`~cp_walking.ros.loop.LeanLoop`, so a message one of them publishes is
delivered in-process by Fast DDS and taken by the next node in the same thread, without a
context switch (a hop costs about 6 us instead of 65-120 us between processes, see
``test/perf/bench_hop_floor.py``). With ``sim_bridge`` among the nodes its lockstep or
real-time loop paces the container and serves the others from inside its waits.

Containable: the four per-tick nodes below and the ``recorder``. The footstep planner (a
timer) runs on its own. A contained recorder taps the other nodes' publishers (it records the
bytes each ``publish`` call hands over, at that call; no DDS hop, no take, see
:meth:`~cp_walking.ros.bags.recorder_node.RecorderNode.tap_publishers`) and subscribes only to the
topics published outside the container; it closes its bag when the container stops.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Protocol, cast

from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from cp_walking.core.errors import ParameterError
from cp_walking.ros.loop import LeanLoop
from cp_walking.ros.nodes.graph_node import GraphNode
from cp_walking.ros.process import run_nodes

#: node name -> (module, class) of the nodes a container can hold
CONTAINABLE: dict[str, tuple[str, str]] = {
    "state_estimator": ("cp_walking.ros.nodes.state_estimator_node", "StateEstimatorNode"),
    "cp_controller": ("cp_walking.ros.nodes.cp_controller_node", "CpControllerNode"),
    "zmp_admittance_controller": ("cp_walking.ros.nodes.zmp_admittance_node", "ZmpAdmittanceNode"),
    "sim_bridge": ("sim_bridge.node", "SimBridgeNode"),
    "recorder": ("cp_walking.ros.bags.recorder_node", "RecorderNode"),
}

USAGE = ("usage: container NODE [NODE ...] [--ros-args ...]; NODE in "
         + ", ".join(CONTAINABLE))


class _Recorder(Protocol):
    """What the container uses of a contained recorder (a ``RecorderNode``)."""

    def tap_publishers(self, node: Node) -> None: ...

    def start_progress(self) -> None: ...

    def finish(self) -> None: ...


def node_factories(names: list[str]) -> list[Callable[[], GraphNode]]:
    """The node classes of ``names``; ParameterError naming an unknown or repeated node."""
    if not names:
        raise ParameterError("no node given")
    unknown = [n for n in names if n not in CONTAINABLE]
    if unknown:
        raise ParameterError(f"unknown node(s) {unknown}")
    if len(set(names)) != len(names):
        raise ParameterError(f"a node is named twice in {names}")
    return [getattr(importlib.import_module(CONTAINABLE[n][0]), CONTAINABLE[n][1])
            for n in names]


def share_loop(nodes: list[GraphNode]) -> LeanLoop:
    """One LeanLoop over all ``nodes`` (idle callbacks of each), installed as their ``lean``."""
    def on_idle() -> None:
        for n in nodes:
            n.on_idle()

    loop = LeanLoop(nodes, timeout_sec=0.1, on_timeout=on_idle, conflate=True)
    for n in nodes:
        n.lean = loop
    return loop


def run_container(nodes: list[GraphNode]) -> None:
    """Run ``nodes`` on a shared loop, paced by the node that drives (the bridge) if any; a
    contained recorder taps the others' publishers and closes its bag at the end."""
    loop = share_loop(nodes)
    recorders = [cast(_Recorder, n) for n in nodes if hasattr(n, "tap_publishers")]
    for rec in recorders:
        for n in nodes:
            if n is not rec:
                rec.tap_publishers(n)
        rec.start_progress()
    driver = next((n for n in nodes if n.drives_loop), None)
    if driver is not None:
        driver.run()
    else:
        loop.run()
    for rec in recorders:
        rec.finish()


def main(args: list[str] | None = None) -> None:
    """``ros2 run cp_walking container NODE [NODE ...] --ros-args --params-file ...``."""
    argv = sys.argv if args is None else args
    names = remove_ros_args(argv)[1:]
    try:
        factories = node_factories(names)
    except ParameterError as exc:
        print(f"[ERROR] container: {exc}; {USAGE}", file=sys.stderr, flush=True)
        raise SystemExit(2) from None
    run_nodes(factories, argv, loop=run_container)


if __name__ == "__main__":
    main()
