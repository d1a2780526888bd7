"""Where a lockstep tick's time goes: the per-hop waterfall of the node chain.

One lockstep tick passes sim_bridge -> state_estimator -> cp_controller ->
zmp_admittance_controller -> sim_bridge (four DDS hops). A traced run
(:mod:`cp_walking.ros.hop_trace`: every process records its takes) gives, per hop, from the
publisher's input to the subscriber's dispatch [us, median and p99 over the ticks]:

* ``compute``: the publisher's last input taken -> its output's DDS source timestamp (the
  node's decode, compute and serialisation; the bridge's includes the physics step);
* ``dds``: source timestamp -> the subscriber's DDS reception (transport);
* ``wakeup``: reception -> the subscriber's ``rcl_wait`` returned (0 if the message came
  while the loop was already awake);
* ``take``: -> the take (and the origin check) returned;
* ``dispatch``: -> the callback returned (decode, compute and publishes made in the
  callback: the CP controller and the whole-body controller publish there).

The per-tick period is the time between two joint-command takes of the bridge.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from typing import Any

import numpy as np

from cp_walking.ros.hop_trace import COLUMNS, TRACE_ENV, load_traces
from cp_walking.ros.names import CP_COMMAND, IMU, JOINT_COMMANDS, JOINT_STATES, STATE, WRENCH

#: the lockstep chain's hops in tick order: (publisher node, topic, subscriber node)
CHAIN = (
    ("sim_bridge", JOINT_STATES, "state_estimator"),
    ("sim_bridge", IMU, "state_estimator"),
    ("sim_bridge", WRENCH["left"], "state_estimator"),
    ("sim_bridge", WRENCH["right"], "state_estimator"),
    ("state_estimator", STATE, "cp_controller"),
    ("state_estimator", STATE, "zmp_admittance_controller"),
    ("cp_controller", CP_COMMAND, "zmp_admittance_controller"),
    ("zmp_admittance_controller", JOINT_COMMANDS, "sim_bridge"),
)
#: the segments of a hop, in order
SEGMENTS = ("compute", "dds", "wakeup", "take", "dispatch")
#: messages per topic left out at the start (discovery, the first ticks' warm-up)
SKIP = 300
_I = {c: i for i, c in enumerate(COLUMNS)}


def _stats(us: np.ndarray) -> dict[str, float | None]:
    if not len(us):
        return {"median": None, "p99": None}
    return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99))}


def _loop_of(traces: Mapping[str, Mapping[str, np.ndarray]],
             node: str) -> Mapping[str, np.ndarray]:
    """The events by topic of the loop that serves ``node`` (a trace's label holds its nodes'
    names joined by '+', then '-' and the pid); empty if no trace has it."""
    for label, topics in traces.items():
        if node in label.rsplit("-", 1)[0].split("+"):
            return topics
    return {}


def _find(traces: Mapping[str, Mapping[str, np.ndarray]], node: str,
          topic: str) -> np.ndarray | None:
    """The events of ``topic`` taken by the loop that serves ``node`` (topics match by their
    unresolved name's end)."""
    for name, events in _loop_of(traces, node).items():
        if name.endswith("/" + topic.lstrip("/")) or name == topic:
            return events
    return None


def _takes_of(traces: Mapping[str, Mapping[str, np.ndarray]], node: str) -> np.ndarray:
    """The take times [ns] of every message the loop serving ``node`` took, sorted."""
    topics = _loop_of(traces, node)
    if not topics:
        return np.zeros(0, dtype=np.int64)
    return np.sort(np.concatenate([e[:, _I["taken"]] for e in topics.values()]))


def waterfall(traces: Mapping[str, Mapping[str, np.ndarray]],
              skip: int = SKIP) -> dict[str, Any]:
    """The waterfall of a traced lockstep run (:func:`~cp_walking.ros.hop_trace.load_traces`):
    ``hops``, one row per hop of :data:`CHAIN` found in the traces (publisher, topic,
    subscriber, messages, and per segment of :data:`SEGMENTS` its median and p99 [us]), and
    ``period`` (the bridge's joint-command take to the next, [us])."""
    rows = []
    for pub, topic, sub in CHAIN:
        ev = _find(traces, sub, topic)
        if ev is None or len(ev) <= skip:
            continue
        ev = ev[skip:]
        source, received = ev[:, _I["source"]], ev[:, _I["received"]]
        wake, taken, done = ev[:, _I["wake"]], ev[:, _I["taken"]], ev[:, _I["done"]]
        woke = np.clip(wake - received, 0, None)  # 0: the loop was already awake
        takes = _takes_of(traces, pub)
        i = np.searchsorted(takes, source) - 1  # the publisher's last take before publishing
        ok = i >= 0
        seg = {"compute": (source[ok] - takes[i[ok]]), "dds": received - source,
               "wakeup": woke, "take": taken - received - woke, "dispatch": done - taken}
        rows.append({"publisher": pub, "topic": topic, "subscriber": sub,
                     "messages": int(len(ev)),
                     **{k: _stats(v * 1e-3) for k, v in seg.items()}})
    cmd = _find(traces, "sim_bridge", JOINT_COMMANDS)
    period = _stats(np.diff(cmd[skip:, _I["taken"]]) * 1e-3) if cmd is not None \
        else _stats(np.zeros(0))
    return {"hops": rows, "period": period}


def traced_lockstep(duration: float, robot: str | None = None,
                    **launch: Any) -> dict[str, Any]:  # noqa: ANN401 - run_launch's options
    """Launch the paper plan in lockstep, one process per node, for ``duration`` [s of sim
    time] with every loop traced; its waterfall, with the launch's exit code and RTF."""
    from cp_walking.app.launch.graph import run_launch
    from cp_walking.core.params import CONFIG_DIR

    with tempfile.TemporaryDirectory() as trace_dir:
        before = os.environ.get(TRACE_ENV)
        os.environ[TRACE_ENV] = trace_dir
        try:
            res = run_launch(CONFIG_DIR / "paper_plan.yaml", "extended", "lockstep", duration,
                             progress=False, isolated=True, robot=robot, **launch)
        finally:
            if before is None:
                os.environ.pop(TRACE_ENV, None)
            else:
                os.environ[TRACE_ENV] = before
        out = waterfall(load_traces(trace_dir))
    out["exit_code"] = res.code
    out["rtf"] = (res.metrics or {}).get("sim_bridge", {}).get("real_time_factor")
    return out


def format_waterfall(w: Mapping[str, Any]) -> list[str]:
    """The waterfall as text lines: one per hop, median (p99) per segment [us]."""
    def cell(s: Mapping[str, float | None]) -> str:
        return "-" if s["median"] is None else f"{s['median']:.0f} ({s['p99']:.0f})"

    width = 16
    lines = [f"{'hop':58s}" + "".join(f"{k:>{width}s}" for k in SEGMENTS)]
    for r in w["hops"]:
        name = f"{r['publisher']} -> {r['topic']} -> {r['subscriber']}"
        lines.append(f"{name:58s}" + "".join(f"{cell(r[k]):>{width}s}" for k in SEGMENTS))
    lines.append(f"tick period (bridge's command take to the next): {cell(w['period'])} us "
                 "median (p99)")
    return lines


