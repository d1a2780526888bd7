"""The lockstep waterfall (cp_walking.app.waterfall) from hop traces: the segments of a hop
against hand-made timestamps, and a real traced graph run giving every hop of the chain."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cp_walking.app.waterfall import CHAIN, SEGMENTS, format_waterfall, waterfall
from cp_walking.ros.hop_trace import HopTrace, load_traces
from cp_walking.ros.names import CP_COMMAND, JOINT_COMMANDS, STATE


def _trace(directory: Path, label: str, topics: list[str],
           rows: list[tuple[int, ...]]) -> None:
    t = HopTrace(directory, label)
    assert [t.topic_index(topic) for topic in topics] == list(range(len(topics)))
    t._rows[: len(rows)] = rows  # noqa: SLF001 - the clock column "done" set by hand
    t._n = len(rows)  # noqa: SLF001
    t.dump()


def test_segments_of_a_hop_from_its_timestamps(tmp_path: Path) -> None:
    # per tick k (period 1000 us from 0): the CP controller takes the state at 100 us and
    # publishes its command with source stamp 400 us; the whole-body controller receives it at
    # 450, wakes at 470, has taken it at 480 and returns from the callback at 900
    n, us = 400, 1000
    ticks = np.arange(n) * 1000 * us
    cp = [(0, int(k + 50 * us), int(k + 80 * us), int(k + 90 * us), int(k + 100 * us),
           int(k + 420 * us)) for k in ticks]
    wbc = [(0, int(k + 400 * us), int(k + 450 * us), int(k + 470 * us), int(k + 480 * us),
            int(k + 900 * us)) for k in ticks]
    _trace(tmp_path, "cp_controller", [f"/{STATE}"], cp)
    _trace(tmp_path, "zmp_admittance_controller", [f"/{CP_COMMAND}"], wbc)
    w = waterfall(load_traces(tmp_path), skip=10)
    (hop,) = [h for h in w["hops"] if h["topic"] == CP_COMMAND]
    assert hop["messages"] == n - 10
    want = {"compute": 300.0, "dds": 50.0, "wakeup": 20.0, "take": 10.0, "dispatch": 420.0}
    assert {k: hop[k]["median"] for k in SEGMENTS} == pytest.approx(want)
    assert w["period"]["median"] is None  # no bridge in these traces
    assert any("cp_controller -> cp_walking/cp_command" in line for line in format_waterfall(w))


def test_a_message_that_came_while_the_loop_was_awake_has_no_wakeup(tmp_path: Path) -> None:
    # received after the wake-up (the loop was dispatching another message): wakeup 0, the
    # wait until its take counted as take
    rows = [(0, 1000 * k, 1000 * k + 200, 1000 * k + 100, 1000 * k + 500, 1000 * k + 600)
            for k in range(50)]
    _trace(tmp_path, "sim_bridge", [JOINT_COMMANDS], rows)
    (hop,) = waterfall(load_traces(tmp_path), skip=0)["hops"]
    assert hop["wakeup"]["median"] == 0.0 and hop["take"]["median"] == pytest.approx(0.3)
    assert waterfall(load_traces(tmp_path), skip=0)["period"]["median"] == pytest.approx(1.0)


@pytest.mark.slow  # a traced lockstep graph of five processes
def test_a_traced_lockstep_run_gives_every_hop_of_the_chain() -> None:
    from cp_walking.app.waterfall import traced_lockstep

    w = traced_lockstep(1.0)
    assert w["exit_code"] == 0
    got = {(h["publisher"], h["topic"], h["subscriber"]) for h in w["hops"]}
    assert got == set(CHAIN)
    for h in w["hops"]:
        assert h["messages"] > 500  # 1000 ticks, the first SKIP left out
        assert h["dds"]["median"] > 0.0 and h["dispatch"]["median"] > 0.0
    # a tick holds the four DDS transports of one path through the chain
    path = [w["hops"][i] for i in (0, 4, 6, 7)]
    assert w["period"]["median"] > sum(h["dds"]["median"] + h["compute"]["median"]
                                       for h in path)
