"""``cp-walking bench``: the 1 kHz loop's costs and the control quality, in one run.

Measures, side by side on the same (shared, noisy) machine: per-stage core compute on recorded
sensor frames, the in-process real-time factor and the loop's tick against ``mj_step`` timed
in the same run (``tick_over_mj_step``), its scaling with the plan length, the ROS graph in
lockstep (RTF, CPU per node, sensor->command latency, and the per-hop waterfall of one traced
run: :mod:`cp_walking.app.waterfall`) and in real time (rate, period jitter, latency,
unanswered ticks), the recording overhead, the whole paper walk in real time (composed), the
walks per second of ``cp-walking campaign``, and the walk quality of ``run_walk`` per plan and
CP law (eqs. (5) LIP and (17)-(18) extended). Prints figures; asserts nothing.
Times in us (1 tick = 1000 us), RTF = sim seconds per wall second.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE
from cp_walking.core.plan.footsteps import FootstepPlan, load_plan, straight_plan
from cp_walking.core.sensors import TICK_NS, SensorFrame, stamp_to_seconds

if TYPE_CHECKING:
    from cp_walking.app.bag_commands import Subparsers
    from cp_walking.core.pipeline import Stages
    from sim_bridge.physics import BipedSim

PLANS = ("paper_plan.yaml", "plan_long_30cm.yaml", "plan_turn_15deg.yaml")
CONTROLLERS = ("lip", "extended")
STAGES = ("estimator", "cp_reference", "cp_law_projection", "admittance", "kinematics")
QUALITY_KEYS = ("fell", "steps_completed", "steps_planned", "cp_error_mean_abs_x_mm",
                "cp_error_mean_abs_y_mm", "cp_error_max_abs_x_mm", "cp_error_max_abs_y_mm",
                "zmp_in_support_fraction")
PERIOD_US = 1000.0


def _stats(us: np.ndarray) -> dict[str, float]:
    return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99))}


def sim_for(stages: Stages) -> BipedSim:
    """The nominal simulated robot standing in the stages' initial configuration."""
    from sim_bridge.physics import BipedSim

    sim = BipedSim(robot=stages.robot.description)
    q0 = stages.q_full_init
    sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0))
    return sim


def closed_loop(plan: FootstepPlan, controller: str, n: int,
                frames: list[SensorFrame] | None = None,
                params_file: str | Path = DEFAULT_PARAMS_FILE,
                robot: str | None = None) -> dict[str, float]:
    """Run the in-process loop (sensors, three stages, physics) for ``n`` ticks.

    Returns the RTF, the stage compute per tick [us], the whole tick's and ``mj_step``'s
    median wall time [us] and their ratio ``tick_over_mj_step`` (how much the loop adds to
    the physics, measured in the same run); appends the sensor frames to ``frames`` when
    given (for :func:`core_timing`)."""
    from cp_walking.app.runner import build_stages
    from cp_walking.core.params import load_node_params
    from sim_bridge.config import SIM_BRIDGE_PARAMS
    from sim_bridge.sensor_frame import read_sensor_frame
    from sim_bridge.sensor_model import SensorModel, SensorModelConfig

    st = build_stages(plan, params_file, controller, robot)
    sensors = SensorModel(SensorModelConfig.from_params(
        load_node_params("sim_bridge", SIM_BRIDGE_PARAMS, params_file)))
    sim = sim_for(st)
    comp, tick, phys = np.zeros(n), np.zeros(n), np.zeros(n)
    pc = time.perf_counter_ns
    t0 = pc()
    for k in range(n):
        start = pc()
        frame = sensors.measure(read_sensor_frame(sim, stamp_to_seconds(k * TICK_NS)))
        if frames is not None:
            frames.append(frame)
        a = pc()
        s = st.estimator.update(frame)
        wb = st.whole_body.update(s, st.cp.update(s))
        b = pc()
        sim.command(wb.joints)
        c = pc()
        sim.advance()
        end = pc()
        comp[k], phys[k], tick[k] = (b - a) * 1e-3, (end - c) * 1e-3, (end - start) * 1e-3
    wall = (pc() - t0) * 1e-9
    tick_us, mj_us = float(np.median(tick)), float(np.median(phys))
    return {"rtf": n * TICK_NS * 1e-9 / wall, "compute_us_median": float(np.median(comp)),
            "compute_us_p99": float(np.percentile(comp, 99)), "tick_us_median": tick_us,
            "mj_step_us_median": mj_us, "tick_over_mj_step": tick_us / mj_us}


def _timed(fn: Callable, acc: list[int]) -> Callable:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t = time.perf_counter_ns()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[0] += time.perf_counter_ns() - t
    return wrapper


def core_timing(plan: FootstepPlan, controller: str, frames: list[SensorFrame],
                robot: str | None = None) -> dict[str, dict[str, float]]:
    """Per-stage compute [us] of fresh stages replaying ``frames`` (bench-only wrappers: the
    CP reference (9)-(10) and the IK are timed by wrapping their instance methods, which adds
    the wrappers' own cost, about 0.3 us per call, to the totals)."""
    from cp_walking.app.runner import build_stages

    st = build_stages(plan, DEFAULT_PARAMS_FILE, controller, robot)
    ref_acc, ik_acc = [0], [0]
    ref = st.cp.reference
    for name in ("xi_d_xy", "segment_index"):  # the stage's calls into the reference
        object.__setattr__(ref, name, _timed(getattr(ref, name), ref_acc))
    # bench-only: wrap this instance's IK method (mypy forbids assigning to a method)
    st.whole_body.ik.solve = _timed(st.whole_body.ik.solve, ik_acc)  # type: ignore[method-assign]
    out = {k: np.zeros(len(frames)) for k in (*STAGES, "total")}
    pc = time.perf_counter_ns
    for i, frame in enumerate(frames):
        ref_acc[0] = ik_acc[0] = 0
        a = pc()
        s = st.estimator.update(frame)
        b = pc()
        c = st.cp.update(s)
        d = pc()
        st.whole_body.update(s, c)
        e = pc()
        out["estimator"][i] = b - a
        out["cp_reference"][i] = ref_acc[0]
        out["cp_law_projection"][i] = d - b - ref_acc[0]
        out["kinematics"][i] = ik_acc[0]
        out["admittance"][i] = e - d - ik_acc[0]
        out["total"][i] = e - a
    return {k: {**_stats(v * 1e-3), "fraction_of_period": float(np.median(v) * 1e-3
                                                                / PERIOD_US)}
            for k, v in out.items()}


def _walk_rows(plan: FootstepPlan, frames: list[SensorFrame],
               robot: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The state and CP command rows of the last of ``frames`` (a walk in single support,
    typically), as the nodes publish them."""
    from cp_walking.app.runner import build_stages

    st = build_stages(plan, DEFAULT_PARAMS_FILE, "extended", robot)
    s = c = None
    for frame in frames:
        s = st.estimator.update(frame)
        c = st.cp.update(s)
    assert s is not None and c is not None
    return s.to_array(), c.to_array()


def _launch_paper(mode: str, duration: float | None, **kwargs: Any) -> Any:  # noqa: ANN401
    """``run_launch`` of the paper plan with the extended law, quiet, on the bench's domain
    (``duration`` None: the whole plan); returns its LaunchResult."""
    from cp_walking.app.launch.graph import run_launch

    return run_launch(CONFIG_DIR / "paper_plan.yaml", "extended", mode, duration,
                      progress=False, isolated=True, **kwargs)


def graph_run(mode: str, duration: float, record: str | None = None,
              compose: str = "none", metrics: bool = True,
              robot: str | None = None) -> dict[str, Any]:
    """One ``run_launch`` of the paper plan; its bridge statistics and CPU per process.
    ``metrics=False``: the launcher observes only the ground truth (``--no-metrics``)."""
    res = _launch_paper(mode, duration, record=record, compose=compose, metrics=metrics,
                        robot=robot)
    m = res.metrics or {}
    return {"code": res.code, "message": res.message, "compose": compose,
            "observed": "4 topics" if metrics else "ground truth",
            "stats": m.get("sim_bridge", {}), "cpu_percent": m.get("cpu_percent", {}),
            "fell": m.get("fell")}


#: graph configurations of the bench: (mode, compose, launcher observes all 4 topics,
#: record). Each runs ``repeats`` times, interleaved, so slow phases of this shared machine
#: hit every configuration alike; the figures are medians over the repeats.
GRAPH_CONFIGS: tuple[tuple[str, str, bool, bool], ...] = (
    ("lockstep", "none", True, False),
    ("lockstep", "none", True, True),
    ("lockstep", "controllers", True, False),
    ("lockstep", "all", True, False),
    ("lockstep", "all", True, True),
    ("lockstep", "none", False, False),
    ("lockstep", "all", False, False),
    ("realtime", "none", True, False),
    ("realtime", "all", True, False),
    ("realtime", "all", False, False),
)


def config_key(mode: str, compose: str, observe_all: bool, record: bool) -> str:
    """``mode/compose[/record][/gt-only]``, e.g. ``lockstep/all/gt-only``."""
    return "/".join((mode, compose, *(("record",) if record else ()),
                     *(() if observe_all else ("gt-only",))))


def realtime_walk(compose: str = "all", robot: str | None = None) -> dict[str, Any]:
    """The whole paper walk in real-time mode (``compose`` layout, extended law): whether it
    walks, its CP error and the bridge's rate, latency and extrapolated ticks."""
    res = _launch_paper("realtime", None, compose=compose, robot=robot)
    m = res.metrics or {}
    st = m.get("sim_bridge", {})
    lat = st.get("latency_median_ms")
    return {"compose": compose, "code": res.code, "fell": m.get("fell"),
            "steps_completed": m.get("steps_completed"), "steps_planned": m.get("steps_planned"),
            "cp_error_mean_abs_x_mm": m.get("cp_error_mean_abs_x_mm"),
            "cp_error_mean_abs_y_mm": m.get("cp_error_mean_abs_y_mm"),
            "zmp_in_support_fraction": m.get("zmp_in_support_fraction"),
            "rate_hz": st.get("rate_hz"), "latency_us_median": None if lat is None
            else lat * 1e3, "ticks": st.get("ticks"), "extrapolated": st.get("extrapolated")}


def layout_figures(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over the repeats of one configuration: RTF/rate, command latency, loop-thread
    CPU, unanswered ticks, CPU per process (plus the RTF of every repeat)."""
    def med(key: str, scale: float = 1.0) -> float | None:
        v = [r["stats"][key] * scale for r in runs if r["stats"].get(key) is not None]
        return float(np.median(v)) if v else None

    cpu: dict[str, list[float]] = {}
    for r in runs:
        for name, c in r["cpu_percent"].items():
            cpu.setdefault(name, []).append(c)
    return {"compose": runs[0]["compose"], "observed": runs[0]["observed"],
            "codes": [r["code"] for r in runs], "messages": [r["message"] for r in runs if
                                                            r["message"]],
            "rtf": med("real_time_factor"),
            "rtf_runs": [r["stats"].get("real_time_factor") for r in runs],
            "rate_hz": med("rate_hz"), "latency_us_median": med("latency_median_ms", 1e3),
            "latency_us_p99": med("latency_p99_ms", 1e3),
            "jitter_us_p99": med("period_jitter_us_p99"),
            "loop_cpu_us_per_tick": med("loop_cpu_us_per_tick"),
            "unanswered": med("unanswered"), "overruns": med("overruns"),
            "cpu_percent": {k: float(np.median(v)) for k, v in cpu.items()}}


def graph_bench(duration: float, repeats: int, say: Callable[[str], None] = print,
                robot: str | None = None) -> dict[str, dict[str, Any]]:
    """Every :data:`GRAPH_CONFIGS` entry ``repeats`` times (round-robin), aggregated."""
    runs: dict[str, list[dict[str, Any]]] = {config_key(*c): [] for c in GRAPH_CONFIGS}
    with tempfile.TemporaryDirectory(prefix="cp_walking_bench_") as tmp:
        for rep in range(repeats):
            for mode, compose, observe_all, record in GRAPH_CONFIGS:
                key = config_key(mode, compose, observe_all, record)
                say(f"graph {rep + 1}/{repeats}: {key}, {duration} s")
                bag = str(Path(tmp) / f"{key.replace('/', '_')}_{rep}") if record else None
                runs[key].append(graph_run(mode, duration, bag, compose, observe_all, robot))
    return {key: layout_figures(r) for key, r in runs.items()}


def quality(plans: tuple[str, ...] = PLANS,
            robot: str | None = None) -> list[dict[str, Any]]:
    """``run_walk`` metrics per plan (file in config/) and controller (whole walks) of
    ``robot`` (a plan its reach limits refuse is skipped)."""
    from cp_walking.app.runner import run_walk
    from cp_walking.core.errors import PlanError
    from cp_walking.core.model.robot_model import RobotModel

    rows = []
    limits = RobotModel.load(robot).reach_limits()
    for name in plans:
        try:
            plan = load_plan(CONFIG_DIR / name, limits)
        except PlanError:
            continue
        for ctrl in CONTROLLERS:
            t = time.perf_counter()
            m = run_walk(plan, ctrl, robot=robot).metrics
            rows.append({"plan": name, "controller": ctrl,
                         **{k: m.get(k) for k in QUALITY_KEYS},
                         "wall_s": time.perf_counter() - t})
    return rows


def _best_us(fn: Callable[[], object], n: int, repeats: int = 5) -> float:
    """Best of ``repeats`` means [us per call] (shared machine: best = least disturbed)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


def message_codec_figures(state_row: np.ndarray, cmd_row: np.ndarray,
                          n: int = 20000) -> dict[str, dict[str, float]]:
    """Per-tick cost of the 1 kHz state and CP command messages: size [bytes], encode and
    decode [us] of the typed ``cp_walking_msgs`` codec (after) and of the labelled
    ``Float64MultiArray`` it replaced (before), on rows of a real walk."""
    from cp_walking.core.state import CP_COMMAND_FIELDS, STATE_FIELDS
    from cp_walking.ros.layouts import LabelledLayout
    from cp_walking.ros.messages import CP_COMMAND_CODEC, STATE_CODEC

    out = {}
    for name, fields, codec, row in (("state", STATE_FIELDS, STATE_CODEC, state_row),
                                     ("cp_command", CP_COMMAND_FIELDS, CP_COMMAND_CODEC,
                                      cmd_row)):
        old = LabelledLayout(fields)
        old_enc, new_enc = old.encoder(), codec.encoder()
        old_raw, new_raw = old.pack_raw(row, old_enc), new_enc.encode(row)
        out[name] = {
            "bytes_before": len(old_raw), "bytes_after": len(new_raw),
            "encode_us_before": _best_us(lambda: old.pack_raw(row, old_enc), n),  # noqa: B023
            "encode_us_after": _best_us(lambda: new_enc.encode(row), n),  # noqa: B023
            "decode_us_before": _best_us(lambda: old.unpack_raw(old_raw), n),  # noqa: B023
            "decode_us_after": _best_us(lambda: codec.unpack_raw(new_raw), n),  # noqa: B023
        }
    return out


def run_bench(quick: bool = False, skip_graph: bool = False,
              say: Callable[[str], None] = print, tiny: bool = False,
              robot: str | None = None) -> dict[str, Any]:
    """All measurements; returns the JSON document (see the module docstring).

    ``tiny`` (tests only): a few ticks and the paper plan's quality only."""
    n_core = 50 if tiny else 1500 if quick else 6000
    n_scale = 20 if tiny else 300 if quick else 2000
    dur = 1.5 if quick else 5.0
    paper = load_plan(CONFIG_DIR / "paper_plan.yaml")
    out: dict[str, Any] = {"quick": quick, "cpus": os.cpu_count(),
                           "load_avg_1min": os.getloadavg()[0], "robot": robot or "biped"}
    say(f"core: recording {n_core} sensor frames of the paper plan (extended)")
    frames: list[SensorFrame] = []
    loop = closed_loop(paper, "extended", n_core, frames, robot=robot)
    core = core_timing(paper, "extended", frames, robot)
    out["core_stages_us"] = core
    out["core_tick_us_median"] = core["total"]["median"]
    out["core_tick_us_p99"] = core["total"]["p99"]
    out["inprocess_rtf"] = loop["rtf"]
    out["inprocess_tick_us_median"] = loop["tick_us_median"]
    out["mj_step_us_median"] = loop["mj_step_us_median"]
    out["tick_over_mj_step"] = loop["tick_over_mj_step"]
    say("messages: state and CP command codec (typed vs the labelled arrays before)")
    out["message_codec"] = message_codec_figures(*_walk_rows(paper, frames, robot),
                                                 n=500 if tiny else 20000)
    say("scaling: straight plans of 10, 100 and 1000 steps (3 rounds, interleaved)")
    runs: dict[int, list[dict[str, float]]] = {n: [] for n in (10, 100, 1000)}
    for _ in range(3):  # round-robin: a slow phase of the machine hits every plan alike
        for n_steps, r in runs.items():
            r.append(closed_loop(straight_plan(n_steps, 0.1, 0.8), "extended", n_scale,
                                 robot=robot))
    out["scaling"] = [{"steps": n_steps, "ticks": n_scale, "rounds": len(r),
                       **{k: float(np.median([x[k] for x in r])) for k in r[0]}}
                      for n_steps, r in runs.items()]
    out["graph_lockstep_rtf"] = out["realtime_rate_hz"] = None
    out["realtime_latency_us_median"] = out["realtime_latency_us_p99"] = None
    out["record_overhead_fraction"] = None
    if not skip_graph:
        g = out["graph"] = graph_bench(dur, 2 if quick else 3, say, robot)
        ls, rt, rec = g["lockstep/none"], g["realtime/none"], g["lockstep/none/record"]
        out["graph_lockstep_rtf"] = ls["rtf"]
        out["graph_lockstep_rtf_by_layout"] = {k: v["rtf"] for k, v in g.items()
                                               if k.startswith("lockstep")}
        if ls["latency_us_median"] is not None:
            out["graph_lockstep_latency_us_median"] = ls["latency_us_median"]
            out["graph_lockstep_per_hop_us"] = ls["latency_us_median"] / 4
        out["realtime_rate_hz"] = rt["rate_hz"]
        out["realtime_latency_us_median"] = rt["latency_us_median"]
        out["realtime_latency_us_p99"] = rt["latency_us_p99"]
        out["realtime_jitter_us_p99"] = rt["jitter_us_p99"]
        out["realtime_unanswered_ticks"] = rt["unanswered"]
        out["realtime_overruns"] = rt["overruns"]
        for suffix, base, recorded in (("", ls, rec),
                                       ("_composed", g["lockstep/all"], g["lockstep/all/record"])):
            if all(c == 0 for c in recorded["codes"]) and recorded["rtf"] and base["rtf"]:
                out[f"record_overhead_fraction{suffix}"] = 1.0 - recorded["rtf"] / base["rtf"]
                out[f"record_overhead_per_repeat{suffix}"] = [
                    1.0 - a / b for a, b in zip(recorded["rtf_runs"], base["rtf_runs"],
                                                strict=True) if a and b]
            else:
                out[f"record_overhead_reason{suffix}"] = (f"recording run failed: "
                                                          f"{recorded['messages']}")
        say("waterfall: one traced lockstep run, one process per node (cp_walking.app."
            "waterfall)")
        from cp_walking.app.waterfall import traced_lockstep

        out["graph_waterfall"] = traced_lockstep(dur, robot)
        say("real-time walk: the whole paper plan, --mode realtime --compose all")
        out["realtime_walk"] = realtime_walk("all", robot)
    else:
        out["graph_skipped_reason"] = "--no-graph"
    say("campaign: walks per second of cp-walking campaign (paper plan, both laws)")
    out["campaign"] = campaign_throughput(1 if tiny else 2 if quick else 4)
    out["campaign_walks_per_s"] = out["campaign"]["walks_per_s"]
    say("quality: run_walk per plan and controller")
    out["quality"] = quality(PLANS[:1] if tiny else PLANS, robot)
    return out


def campaign_throughput(seeds: int, jobs: int | None = None) -> dict[str, Any]:
    """Walks per second of ``cp-walking campaign`` (the paper plan, both laws, sensor seeds 1
    to ``seeds``, ``jobs`` local processes: the machine's cores by default) into a fresh
    store, its output discarded: the throughput of a success-rate campaign."""
    import contextlib
    import io

    from cp_walking.app.campaign.cli import add_parser

    jobs = jobs or os.cpu_count() or 1
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers())
    with tempfile.TemporaryDirectory() as store:
        argv = ["--plans", str(CONFIG_DIR / "paper_plan.yaml"), "--controller", "both",
                "--seeds", str(seeds), "--jobs", str(jobs), "--store", store]
        args = parser.parse_args(["campaign", *argv])
        args.argv = argv
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            code = int(args.func(args))
        wall = time.perf_counter() - t0
    walks = 2 * seeds
    return {"walks": walks, "jobs": jobs, "wall_s": wall, "exit_code": code,
            "walks_per_s": walks / wall}


def _row(cells: list[str], widths: list[int]) -> str:
    return "  ".join(c.rjust(w) for c, w in zip(cells, widths, strict=True))


def print_report(r: dict[str, Any], file=sys.stdout) -> None:  # noqa: ANN001
    """The bench document as plain text tables."""
    def f(v: Any, nd: int = 1) -> str:
        return "-" if v is None else (f"{v:.{nd}f}" if isinstance(v, float) else str(v))

    p = lambda s="": print(s, file=file)  # noqa: E731
    p(f"core tick (paper plan, extended, {r['quick'] and 'quick' or 'full'}), us:")
    w = [18, 8, 8, 9]
    p(_row(["stage", "median", "p99", "% period"], w))
    for k, v in r["core_stages_us"].items():
        p(_row([k, f(v["median"]), f(v["p99"]), f(100 * v["fraction_of_period"])], w))
    p()
    if "message_codec" in r:
        w = [11, 13, 17, 17]
        p(_row(["message", "bytes", "encode us", "decode us"], w))
        for k, v in r["message_codec"].items():
            p(_row([k, f"{v['bytes_before']} -> {v['bytes_after']}",
                    f"{v['encode_us_before']:.2f} -> {v['encode_us_after']:.2f}",
                    f"{v['decode_us_before']:.2f} -> {v['decode_us_after']:.2f}"], w))
        p("(before: labelled Float64MultiArray; after: cp_walking_msgs CpState / CpCommand)")
        p()
    p(_row(["steps", "ticks", "us/tick", "p99", "RTF"], [6, 6, 8, 8, 6]))
    for s in r["scaling"]:
        p(_row([str(s["steps"]), str(s["ticks"]), f(s["compute_us_median"]),
                f(s["compute_us_p99"]), f(s["rtf"], 2)], [6, 6, 8, 8, 6]))
    p()
    keys = ("core_tick_us_median", "core_tick_us_p99", "inprocess_rtf",
            "inprocess_tick_us_median", "mj_step_us_median", "tick_over_mj_step",
            "campaign_walks_per_s", "graph_lockstep_rtf",
            "graph_lockstep_latency_us_median", "graph_lockstep_per_hop_us", "realtime_rate_hz",
            "realtime_jitter_us_p99", "realtime_latency_us_median", "realtime_latency_us_p99",
            "realtime_unanswered_ticks", "realtime_overruns", "record_overhead_fraction",
            "record_overhead_fraction_composed")
    for k in keys:
        p(f"{k:34s} {f(r.get(k), 3)}")
    for suffix in ("", "_composed"):
        if r.get(f"record_overhead_reason{suffix}"):
            p(f"{'':34s} ({r[f'record_overhead_reason{suffix}']})")
    if r.get("graph_waterfall"):
        from cp_walking.app.waterfall import format_waterfall

        p()
        p("lockstep waterfall (one process per node; median (p99) us per hop segment):")
        for line in format_waterfall(r["graph_waterfall"]):
            p(line)
    if "graph" in r:
        g = r["graph"]
        for key in ("lockstep/none", "realtime/none"):
            cpu = ", ".join(f"{n} {v:.0f}%" for n, v in g[key]["cpu_percent"].items())
            p(f"CPU per process ({key}): {cpu}")
        p()
        p("graph configurations, paper plan, extended (medians over the repeats; RTF of each "
          "repeat in brackets):")
        w = [22, 6, 14, 8, 11, 11, 13, 10]
        p(_row(["mode/compose/observer", "RTF", "RTF runs", "rate Hz", "lat med us",
                "lat p99 us", "loop cpu us/t", "unanswered"], w))
        for key, x in g.items():
            runs = "[" + " ".join(f(v, 2) for v in x["rtf_runs"]) + "]"
            p(_row([key, f(x["rtf"], 2), runs, f(x["rate_hz"], 0), f(x["latency_us_median"], 0),
                    f(x["latency_us_p99"], 0), f(x["loop_cpu_us_per_tick"], 0),
                    f(x["unanswered"], 0)], w))
        w_ = r.get("realtime_walk")
        if w_:
            p()
            p(f"real-time walk (paper plan, extended, --compose {w_['compose']}): "
              f"{'fell' if w_['fell'] else 'walked'}, steps {w_['steps_completed']}/"
              f"{w_['steps_planned']}, mean|ex| {f(w_['cp_error_mean_abs_x_mm'], 2)} mm, "
              f"mean|ey| {f(w_['cp_error_mean_abs_y_mm'], 2)} mm, ZMP in SP "
              f"{f(w_['zmp_in_support_fraction'], 3)}, {f(w_['rate_hz'], 0)} Hz, latency "
              f"{f(w_['latency_us_median'], 0)} us, {w_['extrapolated']} of {w_['ticks']} "
              "ticks extrapolated")
    p()
    qk = ["plan", "controller", "fell", "steps", "mean|ex|", "mean|ey|", "max|ex|", "max|ey|",
          "ZMP in SP"]
    w = [22, 10, 5, 6, 9, 9, 9, 9, 9]
    p(_row(qk, w))
    for q in r["quality"]:
        p(_row([q["plan"], q["controller"], "yes" if q["fell"] else "no",
                f"{q['steps_completed']}/{q['steps_planned']}",
                f(q["cp_error_mean_abs_x_mm"]), f(q["cp_error_mean_abs_y_mm"]),
                f(q["cp_error_max_abs_x_mm"]), f(q["cp_error_max_abs_y_mm"]),
                f(q["zmp_in_support_fraction"], 3)], w))


def cmd_bench(args: argparse.Namespace) -> int:
    """CLI handler of ``cp-walking bench``."""
    r = run_bench(args.quick, args.no_graph,
                  say=lambda s: print(f"[bench] {s}", file=sys.stderr, flush=True),
                  robot=args.robot)
    print_report(r)
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2, default=float) + "\n")
    return 0


def add_parser(sub: Subparsers) -> None:
    """Register the ``bench`` subcommand on an argparse subparsers object."""
    p = sub.add_parser("bench", help="measure the 1 kHz loop (core, in-process, ROS graph) "
                       "and the walk quality")
    p.add_argument("--quick", action="store_true", help="short runs (under ~2 minutes)")
    p.add_argument("--no-graph", action="store_true", help="skip the ROS graph runs")
    from cp_walking.app.robot_args import add_robot_argument

    add_robot_argument(p)
    p.add_argument("--json", metavar="OUT.json", help="write the results as JSON here")
    p.set_defaults(func=cmd_bench)
