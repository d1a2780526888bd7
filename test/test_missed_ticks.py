"""Stages that miss ticks (real-time mode, a slow consumer) keep the walk's time scale.

The estimator's CoM velocity and filters and the whole-body stage's ZMP filter and admittance
integrator (21)-(22) advance by the sim time since their previous update, in whole ticks; in
lockstep (one tick per update) nothing changes to the bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from cp_walking.footsteps import load_plan
from cp_walking.params import CONFIG_DIR, DEFAULT_PARAMS_FILE
from cp_walking.sensors import TICK_NS, elapsed_periods, stamp_to_seconds
from cp_walking.state_estimation import EstimationError
from cp_walking.walking_loop import build_stages
from cp_walking.zmp_admittance import ZmpAdmittance

PLAN = load_plan(CONFIG_DIR / "paper_plan.yaml")
TICKS = 1600  # the first step's weight shift and lift-off: the CoM moves at up to ~0.2 m/s


@pytest.fixture(scope="module")
def frames() -> list:
    """Sensor frames of the first 1.6 s of the in-process paper walk."""
    from sim_bridge.physics import BipedSim
    from sim_bridge.sensor_frame import read_sensor_frame

    st = build_stages(PLAN, DEFAULT_PARAMS_FILE, "extended")
    sim = BipedSim()
    q0 = st.q_full_init
    sim.reset(q0[7:], (float(q0[0]), float(q0[1]), 0.0))
    out = []
    for k in range(TICKS):
        frame = read_sensor_frame(sim, stamp_to_seconds(k * TICK_NS))
        out.append(frame)
        s = st.estimator.update(frame)
        sim.step(st.whole_body.update(s, st.cp.update(s)).joints)
    return out


def test_elapsed_periods_rounds_stamps_to_ticks() -> None:
    t = [stamp_to_seconds(k * TICK_NS) for k in (0, 1, 3, 1000, 1001)]
    assert elapsed_periods(t[1], t[0], 1e-3) == 1
    assert elapsed_periods(t[2], t[1], 1e-3) == 2
    assert elapsed_periods(t[4], t[3], 1e-3) == 1
    assert elapsed_periods(t[3], t[3], 1e-3) == 0


def test_estimator_velocity_keeps_its_scale_when_frames_are_missed(frames: list) -> None:
    """Every frame vs every second frame: the CoM velocity agrees (the old fixed-dt finite
    difference doubled it)."""
    every = build_stages(PLAN, DEFAULT_PARAMS_FILE, "extended").estimator
    half = build_stages(PLAN, DEFAULT_PARAMS_FILE, "extended").estimator
    v_all, v_half = [], []
    for k, frame in enumerate(frames):
        s = every.update(frame)
        if k % 2 == 0:
            v_all.append(s.com_vel[:2].copy())
            v_half.append(half.update(frame).com_vel[:2].copy())
    v_all, v_half = np.array(v_all), np.array(v_half)
    peak = np.abs(v_all).max()
    dev = np.abs(v_half - v_all).max()
    print(f"\n[CoM velocity, every 2nd frame vs every frame] peak {peak:.3f} m/s, "
          f"max deviation {dev * 1e3:.2f} mm/s")
    assert peak > 0.05  # the window really moves the CoM
    assert dev < 0.1 * peak


def test_estimator_refuses_a_repeated_frame_and_stays_unchanged(frames: list) -> None:
    est = build_stages(PLAN, DEFAULT_PARAMS_FILE, "extended").estimator
    for frame in frames[:20]:
        est.update(frame)
    with pytest.raises(EstimationError, match="not after the previous one"):
        est.update(frames[19])
    with pytest.raises(EstimationError, match="repeated or out of order"):
        est.update(frames[5])
    ref = build_stages(PLAN, DEFAULT_PARAMS_FILE, "extended").estimator
    for frame in frames[:20]:
        ref.update(frame)
    a, b = est.update(frames[20]), ref.update(frames[20])
    assert np.array_equal(a.to_array(), b.to_array())


def test_admittance_integrates_the_given_time_step() -> None:
    """(21)-(22), semi-implicit Euler over dt: v += a dt, x += v dt."""
    adm = ZmpAdmittance(0.01, 1e-3, 1.0, mass=50.0)
    adm.reset((0.01, 0.0), (0.1, 0.0))
    x, v, a = adm.update((0.02, 0.0), (0.0, 0.0), (0.01, 0.0), 0.85, 490.5, dt=3e-3)
    assert v[0] == pytest.approx(0.1 + a[0] * 3e-3, abs=1e-15)
    assert x[0] == pytest.approx(0.01 + v[0] * 3e-3, abs=1e-15)
    with pytest.raises(ValueError, match="dt"):
        adm.update((0.02, 0.0), (0.0, 0.0), (0.01, 0.0), 0.85, 490.5, dt=0.0)


def test_whole_body_stage_advances_by_the_elapsed_ticks(frames: list) -> None:
    """Fed every second tick, the commanded CoM moves as far per sim second as when fed every
    tick (the old fixed-dt integrator moved it half as far)."""
    ref = build_stages(PLAN, DEFAULT_PARAMS_FILE, "extended")
    states = [ref.estimator.update(f) for f in frames]
    cmds = [ref.cp.update(s) for s in states]
    every = build_stages(PLAN, DEFAULT_PARAMS_FILE, "extended").whole_body
    half = build_stages(PLAN, DEFAULT_PARAMS_FILE, "extended").whole_body
    c_all, c_half = [], []
    for k, (s, c) in enumerate(zip(states, cmds, strict=True)):
        w = every.update(s, c)
        if k % 2 == 0:
            c_all.append(w.com_target[:2].copy())
            c_half.append(half.update(s, c).com_target[:2].copy())
    travel = np.abs(np.array(c_all)[-1] - np.array(c_all)[0]).max()
    dev = np.abs(np.array(c_half) - np.array(c_all)).max()
    print(f"\n[CoM command, every 2nd state vs every state] travel {travel * 1e3:.1f} mm, "
          f"max deviation {dev * 1e3:.2f} mm")
    assert travel > 0.02
    assert dev < 0.1 * travel
    with pytest.raises(ValueError, match="not after the previous one"):
        half.update(states[-2], cmds[-2])
