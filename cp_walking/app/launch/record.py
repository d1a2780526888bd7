"""``cp-walking launch --record BAG_DIR``: the recorder as a sixth process (or inside the
container of ``--compose all``), plus the count check.

Inside the container (``host`` = "container") the recorder taps the container's publishers
(:meth:`cp_walking.ros.bags.recorder_node.RecorderNode.tap_publishers`) and subscribes to the
planner's topic; the bridge then needs no second observer and there is no recorder process to
wait for. Otherwise: the recorder starts first, in its own process group, and the graph nodes
only once the launcher sees the recorder's subscriptions on every graph topic; the sim bridge
then waits for two ground-truth observers (launcher + recorder) and for every subscriber it
discovered to be matched before tick 0. In both cases, after the last tick the launcher waits
until the recorder received everything published so far (live counts), then stops the graph
(and the recorder process), and the recorder drains DDS and closes the bag. Each graph process
runs under :mod:`cp_walking.ros.bags.pubcount`, so the published count per topic is known exactly
and compared with the recorded one (``lost`` must be 0).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from cp_walking.app.launch.processes import (
    Exited,
    ProcessGroup,
    find_executable,
    namespace_remaps,
    node_command,
    ros_arg,
)
from cp_walking.ros.bags.topics import graph_topics
from cp_walking.ros.bags.writer import BagExistsError


def recorder_executable() -> list[str]:
    """The ``recorder`` executable, found as the graph's nodes are (:func:`find_executable`:
    the install space's, else the venv's console script, else ``python -m``)."""
    return find_executable("recorder", "cp_walking.ros.bags.recorder_node")


def check_output(bag_dir: str | Path, overwrite: bool) -> None:
    """BagExistsError early (before any process starts) if the folder exists."""
    if Path(bag_dir).exists() and not overwrite:
        raise BagExistsError(f"bag folder {bag_dir} already exists (use --overwrite to "
                             "replace it)")


@dataclass
class LaunchRecording:
    """State of one recorded launch: files in ``tmp``, the recorder process group."""

    bag_dir: Path
    tmp: Path
    overwrite: bool = False
    #: the graph's namespace: the recorder runs there, its topics are the graph's
    namespace: str = "/"
    run_info: dict = field(default_factory=dict)
    group: ProcessGroup | None = None
    #: the process that runs the recorder: its own ("recorder") or the graph's "container"
    host: str = "recorder"

    @property
    def topics(self) -> dict[str, str]:
        """The recorded graph's topics (fully qualified) and their types."""
        return graph_topics(self.namespace)

    @property
    def stats_file(self) -> Path:
        return self.tmp / "recorder_stats.json"

    def counts_file(self, node: str) -> Path:
        return self.tmp / f"published_{node}.json"

    def wrap(self, node: str, module: str) -> list[str]:
        """Command of graph node ``node`` with its publications counted."""
        return [sys.executable, "-m", "cp_walking.ros.bags.pubcount", str(self.counts_file(node)),
                module]

    def node_params(self) -> dict[str, str]:
        """The recorder node's parameters (``-p`` values) for this recording."""
        info_file = self.tmp / "run_info.json"
        info_file.write_text(json.dumps(self.run_info))
        return {"output": str(self.bag_dir), "overwrite": ros_arg(self.overwrite),
                "topics": ros_arg(list(self.topics)),
                "stats_file": str(self.stats_file),
                "progress_file": str(self.tmp / "recorder_progress.json"),
                "run_info": f"file:{info_file}"}

    def start(self, group: ProcessGroup, graph_node: object, timeout: float = 30.0) -> None:
        """Start the recorder in ``group``; return once ``graph_node`` (an rclpy node) sees
        its subscriptions on every graph topic. RuntimeError on timeout or early exit."""
        self.group = group
        proc = group.start("recorder", node_command(recorder_executable(), None,
                                                    self.node_params(),
                                                    namespace_remaps(self.namespace)))
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if proc.poll() is not None:
                raise RuntimeError(f"recorder exited with code {proc.returncode} before the "
                                   "walk")
            ready = all(any(i.node_name == "recorder" for i in
                            graph_node.get_subscriptions_info_by_topic(t))  # type: ignore[attr-defined]
                        for t in self.topics)
            if ready:
                return
            time.sleep(0.05)
        raise RuntimeError(f"recorder did not subscribe to the graph topics within {timeout} s")

    def published_so_far(self, procs: list[str]) -> dict[str, int]:
        """Per topic, what the graph processes ``procs`` published up to now (their live
        :mod:`cp_walking.ros.bags.pubcount` files)."""
        total: dict[str, int] = {}
        for proc in procs:
            try:
                counts = json.loads(self.counts_file(proc).read_text())
            except (OSError, ValueError):
                continue
            for topic, n in counts.items():
                total[topic] = total.get(topic, 0) + n
        return total

    def settle(self, graph: ProcessGroup, timeout: float = 5.0) -> bool:
        """Before the graph stops, while every publisher still lives (a destroyed writer takes
        the samples a reader still lacks along): wait until the recorder received everything
        published so far on every graph topic (the bridge is idle after its last tick, so the
        counts stand still). ``timeout`` covers one Fast DDS heartbeat period (3 s), after
        which a reader that missed samples gets them resent. False on timeout (the loss is
        then reported by :meth:`finish`)."""
        progress = self.tmp / "recorder_progress.json"
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                received = json.loads(progress.read_text())
            except (OSError, ValueError):
                received = {}
            published = self.published_so_far(list(graph.procs))
            if published and all(received.get(t, 0) >= n for t, n in published.items()
                                 if t in self.topics):
                return True
            time.sleep(0.05)
        return False

    def finish(self, nodes: list[str], exits: list[Exited]) -> dict:
        """After both groups shut down (``exits``: theirs): recorded vs published per topic
        (+ totals, error, the exit code of the recorder's host process)."""
        stats = json.loads(self.stats_file.read_text()) if self.stats_file.exists() else {}
        published: dict[str, int] = {}
        for node in nodes:
            f = self.counts_file(node)
            for topic, n in (json.loads(f.read_text()) if f.exists() else {}).items():
                published[topic] = published.get(topic, 0) + n
        recorded = stats.get("recorded", {})
        rec_code = {e.name: e.returncode for e in exits}.get(self.host)
        per_topic = {t: {"published": published.get(t, 0), "recorded": recorded.get(t, 0),
                         "lost": published.get(t, 0) - recorded.get(t, 0)}
                     for t in self.topics}
        return {"bag": str(self.bag_dir), "recorder_host": self.host, "topics": per_topic,
                "published_total": sum(v["published"] for v in per_topic.values()),
                "recorded_total": sum(v["recorded"] for v in per_topic.values()),
                "lost_total": sum(v["lost"] for v in per_topic.values()),
                "recorder_exit_code": rec_code, "error": stats.get("error"),
                "max_backlog": stats.get("max_backlog")}
