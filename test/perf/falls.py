"""Fall detection and the safe posture, measured (the figures of resource/docs/design.md, "Falls").

Usage: .venv/bin/python test/perf/falls.py [detection] [posture] [--jobs 2]

``detection``: every plan of the suite with both laws, and the paper plan pushed on the pelvis
for 0.1 s at mid single support of step 1 and step 2 with 40..200 N (every 20 N) forward,
backward, left and right, both laws (178 walks). Each walk runs with the configured detector
and a hold of 3 s after a detection, so the ground truth's fall (evaluation only) comes too.
Prints per walk whether it fell (ground truth), the detection and the lead time, then the
largest value of each criterion on the walks that did not fall, the false positives, and the
lead times (min / median) with the criterion that fired first.

``posture``: a false alarm forced at 8 instants of the undisturbed paper walk (standing, single
support): does the robot stay up for 3 s with the crouch at several joint speeds and depths, or
with the last joint command held? And in 6 real falls (150 N pushes), how fast does the CoM
come down when the body hits the floor, crouching or holding? Not collected by pytest.
"""

from __future__ import annotations

import argparse
import glob
import math
import os
import re
import tempfile
from collections import Counter
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from cp_walking.app.runner import build_stages, run_walk
from cp_walking.core.control.fall_detection import FallCriterion, FallDetector, FallEvent
from cp_walking.core.control.safe_posture import SafePosture, SafePostureConfig
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE, load_node_params
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.core.sensors import TICK_NS, stamp_to_seconds
from sim_bridge.command_extrapolation import CommandHistory
from sim_bridge.config import SIM_BRIDGE_PARAMS
from sim_bridge.disturbance import PushSchedule, parse_push, resolve_pushes
from sim_bridge.physics import simulated_robot
from sim_bridge.sensor_frame import read_sensor_frame
from sim_bridge.sensor_model import SensorModel, SensorModelConfig

PAPER = str(CONFIG_DIR / "paper_plan.yaml")
DIRECTIONS = {"forward": (1, 0), "backward": (-1, 0), "left": (0, 1), "right": (0, -1)}
_peaks: dict[FallCriterion, float] = {}
_update = FallDetector.update


def _recording_update(self: FallDetector, state, z_planned: float):  # noqa: ANN001, ANN202
    """FallDetector.update that also keeps the peak of every criterion's value (exact)."""
    event = _update(self, state, z_planned)
    airborne = float(state.t) - self._t_contact
    for c, v in ((FallCriterion.CAPTURE_POINT, self.cp_outside(state)),
                 (FallCriterion.TILT, float(state.tilt)),
                 (FallCriterion.COM_DROP, z_planned - float(state.com[2])),
                 (FallCriterion.NO_CONTACT, airborne)):
        _peaks[c] = max(_peaks.get(c, -np.inf), v)
    return event


def _walk(job: tuple[str, str, str, tuple[str, ...]]) -> dict:
    name, plan, law, pushes = job
    _peaks.clear()
    FallDetector.update = _recording_update  # type: ignore[method-assign]
    m = run_walk(load_plan(plan), law, pushes=[parse_push(p) for p in pushes],
                 fall_hold=3.0).metrics
    # the peaks up to the detection (after it the stage no longer asks the detector)
    return {"name": name, "gt": m["fall_ground_truth_t"], "detection": m["fall_detection"],
            "lead": m["fall_lead_time_s"], "peaks": {str(k): v for k, v in _peaks.items()}}


def detection(jobs: int) -> None:
    work = [(f"suite {os.path.basename(p)[:-5]} {law}", p, law, ())
            for p in sorted(glob.glob(str(CONFIG_DIR / "suite" / "*.yaml")))
            for law in ("lip", "extended")]
    work += [(f"push step{s} {d} {f} N {law}", PAPER, law,
              (f"{fx * f},{fy * f},0@step{s}.mid_single_support:0.1",))
             for s in (1, 2) for f in range(40, 201, 20) for d, (fx, fy) in DIRECTIONS.items()
             for law in ("lip", "extended")]
    with Pool(jobs) as pool:
        res = pool.map(_walk, work)
    for r in res:
        d = r["detection"]
        gt = "-" if r["gt"] is None else f"{r['gt']:.3f} s"
        det = "-" if d is None else f"{d['t']:.3f} s {d['criterion']}"
        lead = "-" if r["lead"] is None else f"{r['lead']:.3f} s"
        print(f"{r['name']:45s} ground truth {gt:9s} detected {det:24s} lead {lead}")
    walked = [r for r in res if r["gt"] is None]
    fell = [r for r in res if r["gt"] is not None]
    print(f"\n{len(walked)} walks did not fall (ground truth), {len(fell)} fell")
    for c in FallCriterion:
        top = sorted(walked, key=lambda r: -r["peaks"][str(c)])[:2]
        print(f"  largest {c} on the walks that did not fall: "
              + ", ".join(f"{r['peaks'][str(c)]:.4f} ({r['name']})" for r in top))
    caught = [r for r in walked if r["detection"] is not None]
    print(f"detected, and then the ground truth did not fall (a false alarm, or the safe "
          f"posture caught the robot): {len(caught)}")
    with tempfile.TemporaryDirectory() as tmp:  # the same walks without the fall detector
        off = Path(tmp) / "no_detection.yaml"
        text = DEFAULT_PARAMS_FILE.read_text()
        for name, high in (("fall_cp_distance", "5.0"), ("fall_tilt", "1.57"),
                           ("fall_com_drop", "1.0"), ("fall_no_contact_time", "10.0")):
            text = re.sub(rf"^(\s+{name}:) \S+", rf"\g<1> {high}", text, count=1,
                          flags=re.M)
        off.write_text(text)
        for r in caught:
            job = next(w for w in work if w[0] == r["name"])
            m = run_walk(load_plan(job[1]), job[2], off, pushes=[parse_push(x) for x in job[3]],
                         extra_time=3.0).metrics
            print(f"  {r['name']}: detected at {r['detection']['t']:.3f} s "
                  f"({r['detection']['criterion']}); without the detector the ground truth "
                  f"falls at {m['fall_ground_truth_t']} s")
    missed = [r["name"] for r in fell if r["lead"] is None or r["lead"] < 0]
    leads = np.array([r["lead"] for r in fell if r["lead"] is not None and r["lead"] >= 0])
    print(f"falls detected before the ground truth: {len(leads)} of {len(fell)} (missed "
          f"{missed}); lead min {leads.min():.3f} s, median {np.median(leads):.3f} s")
    print("criterion that fired:", dict(Counter(r["detection"]["criterion"] for r in fell
                                                 if r["detection"] is not None)))


def _react(t_alarm: float | None, speed: float | None, dz: float,
           push: str | None = None) -> tuple[bool, float, float]:
    """The paper walk (pushed by ``push``) with the crouch at ``speed`` [rad/s] to ``dz`` [m]
    (None: hold the last joint command) after a fall detected by the controller or, with
    ``t_alarm`` [s], forced at that time (a false alarm); 3 s more. Returns (the ground truth
    fell, the pelvis height at the end [m], the CoM vertical speed [m/s] when a body other
    than the soles first touched the floor, nan if none did)."""
    stages = build_stages(load_plan(PAPER), DEFAULT_PARAMS_FILE, "extended")
    wb = stages.whole_body
    if speed is None:  # hold: a crouch that is the last command itself
        held: list[np.ndarray] = []
        wb.safe_posture.joints = (  # type: ignore[method-assign]
            lambda t, cur: held[0] if held else held.append(np.array(cur)) or held[0])
    else:
        wb.safe_posture = SafePosture(stages.robot, SafePostureConfig(dz, speed), 0.1)
    det = stages.cp.fall_detector
    if t_alarm is not None:
        det.update = (  # type: ignore[method-assign]
            lambda st, z: FallEvent(st.t, FallCriterion.TILT, dict.fromkeys(FallCriterion, 0.0),
                                    det.thresholds) if st.t >= t_alarm else None)
    sim_p = load_node_params("sim_bridge", SIM_BRIDGE_PARAMS, DEFAULT_PARAMS_FILE)
    sensors = SensorModel(SensorModelConfig.from_params(sim_p))
    sim = simulated_robot(sim_p)
    q0 = stages.q_full_init
    sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0))
    pushes = PushSchedule(resolve_pushes([parse_push(push)] if push else [], sim.timestep,
                                         wb.schedule, stages.cp.config.walk_start_time))
    commands = CommandHistory(q0[7:].copy(), 0)
    fell, vz, end = False, float("nan"), 20000
    for tick in range(20000):
        state = stages.estimator.update(
            sensors.measure(read_sensor_frame(sim, stamp_to_seconds(tick * TICK_NS))))
        commands.push(wb.update(state, stages.cp.update(state)).joints, tick)
        if stages.cp.fall is not None and end == 20000:
            end = tick + 3000
        fell = fell or sim.has_fallen(sim_p["fall_height"])
        if math.isnan(vz) and sim.non_foot_floor_contact():
            vz = float(sim.true_com_velocity()[2])
        if tick >= end:
            break
        pushes.apply(sim, tick)
        sim.step(commands.setpoint(tick))
    return fell, float(sim.base_pose()[0][2]), vz


def posture(jobs: int) -> None:
    alarms = (0.3, 1.0, 1.4, 1.7, 2.0, 2.3, 2.55, 2.8)
    cases = [(None, 0.0), (2.0, -0.2), (4.0, -0.2), (6.0, -0.2), (8.0, -0.2), (4.0, -0.1),
             (4.0, -0.3)]
    with Pool(jobs) as pool:
        res = pool.starmap(_react, [(t, v, dz) for v, dz in cases for t in alarms])
    for i, (v, dz) in enumerate(cases):
        part = res[i * len(alarms):(i + 1) * len(alarms)]
        how = "hold the last command" if v is None else f"crouch dz {dz} m at {v} rad/s"
        print(f"false alarm, {how:32s}: fell after {sum(f for f, _, _ in part)} of "
              f"{len(alarms)} (at t = {alarms} s); pelvis at the end "
              f"{', '.join(f'{z:.3f}' for _, z, _ in part)} m")
    falls = [f"{f}@step{s}.mid_single_support:0.1" for s in (1, 2)
             for f in ("0,150,0", "0,-150,0", "-150,0,0")]
    with Pool(jobs) as pool:
        res = pool.starmap(_react, [(None, v, dz, f) for v, dz in cases[:3] for f in falls])
    for i, (v, dz) in enumerate(cases[:3]):
        part = res[i * len(falls):(i + 1) * len(falls)]
        how = "hold the last command" if v is None else f"crouch dz {dz} m at {v} rad/s"
        print(f"fall, {how:32s}: CoM vertical speed at the first non-sole floor contact "
              f"{', '.join(f'{vz:.2f}' for _, _, vz in part)} m/s (pushes {falls})")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", nargs="*", default=["detection", "posture"],
                    choices=("detection", "posture"))
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    if "detection" in a.what:
        detection(a.jobs)
    if "posture" in a.what:
        posture(a.jobs)


if __name__ == "__main__":
    main()
