"""The paper walk is bit-identical to the one recorded before the architecture rework (issue
12): every logged column (a hash) and every metric, to the bit.

``test/data/paper_walk_recorded.json`` holds the walk of the code before the rework (commit
6d97824), recorded per numeric platform: MuJoCo's own numerics differ in the last digits
between releases (4.0.1 vs 4.1.0: the mean CP error differs by 2.5e-11 mm), and so do the SIMD
kernels that numpy, MuJoCo and Eigen pick for the CPU at run time (the same MuJoCo 4.1.0 on an
x86-64-v3 CPU (AVX2) and on the CPU of the first recording: 7e-5 relative in the mean ZMP
tracking error, 2.7e-5 in the mean CP error y of the LIP walk, as contact chatter amplifies a
last-digit difference). The bits are only comparable on one platform, :func:`platform_key`:
the MuJoCo version and the CPU's x86-64 level. On a platform that was not recorded the test
checks every metric to :data:`CROSS_PLATFORM_REL` (relative) against the newest recording of the
same MuJoCo version (else the newest of all), and says so.

A change that is meant to alter the walk must re-record the file, saying why in its commit:
``python test/test_behaviour_unchanged.py --record`` adds (or replaces) this platform's entry.
Entries keyed by a MuJoCo version alone were recorded on a CPU that was not named.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cp_walking.app.runner import run_walk
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import load_plan

RECORD_FILE = Path(__file__).parent / "data" / "paper_walk_recorded.json"
RECORDED: dict = json.loads(RECORD_FILE.read_text())
LAWS = ("lip", "extended")
#: metric tolerance across platforms: 14x the largest difference measured between two CPUs
CROSS_PLATFORM_REL = 1e-3

#: log columns and metrics added after the recording, with the value every tick of an
#: undisturbed walk has (no step adjustment: the planner's plan throughout), or None for a
#: new evaluation-only reading (the soles' ground truth) that is not part of the hash
ADDED_COLUMNS: dict[str, float | None] = {"plan_revision": 0.0, "sole_tilt": None,
                                          "sole_edge": None}
ADDED_METRICS = {"plan_revisions": 0}


def cpu_level() -> str:
    """The x86-64 micro-architecture level numpy detected (``x86-64-v4`` with AVX-512,
    ``-v3`` with AVX2 and FMA), or the machine name elsewhere."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as features
    for level in ("X86_V4", "X86_V3", "X86_V2"):
        if features.get(level):
            return f"x86-64-v{level[-1]}"
    import platform
    return platform.machine() or "unknown"


def platform_key() -> str:
    """The key of this numeric platform in the recording: ``MUJOCO_VERSION/CPU_LEVEL``."""
    return f"{mujoco.__version__}/{cpu_level()}"


def _version(key: str) -> tuple[int, ...]:
    return tuple(int(p) for p in key.split("/")[0].split(".") if p.isdigit())


def paper_walk(law: str) -> dict:
    """The paper walk with ``law``: its tick count, the scalar metrics (the added ones checked
    and removed) and the SHA-256 of every recorded log column."""
    res = run_walk(load_plan(CONFIG_DIR / "paper_plan.yaml"), law)
    digest = hashlib.sha256()
    for col in sorted(res.log.data):
        if col in ADDED_COLUMNS:
            value = ADDED_COLUMNS[col]
            assert value is None or np.all(res.log.column(col) == value), col
            continue
        digest.update(res.log.column(col).tobytes())
    metrics = {k: v for k, v in res.metrics.items() if isinstance(v, (int, float, bool))}
    for k, v in ADDED_METRICS.items():
        assert metrics.pop(k) == v, k
    return {"n": res.log.n, "metrics": metrics, "sha_all": digest.hexdigest()}


@pytest.mark.slow
@pytest.mark.parametrize("law", LAWS)
def test_the_paper_walk_is_bit_identical(law: str) -> None:
    got, key = paper_walk(law), platform_key()
    if key in RECORDED:
        want = RECORDED[key][law]
        assert got["n"] == want["n"]
        assert {k: got["metrics"][k] for k in want["metrics"]} == want["metrics"]
        assert got["sha_all"] == want["sha_all"]
        return
    same = [k for k in RECORDED if k.split("/")[0] == mujoco.__version__]
    ref = max(same or RECORDED, key=_version)
    want = RECORDED[ref][law]
    where = f"platform {key} (not recorded; compared with {ref})"
    assert got["n"] == want["n"], where
    assert got["metrics"].keys() >= want["metrics"].keys()  # metrics added since: not compared
    for k, v in want["metrics"].items():
        assert got["metrics"][k] == pytest.approx(v, rel=CROSS_PLATFORM_REL, abs=1e-9), \
            f"{k} on {where}"


def record() -> None:
    """Add or replace this platform's entry of the recording (``--record``)."""
    RECORDED[platform_key()] = {law: paper_walk(law) for law in LAWS}
    RECORD_FILE.write_text(json.dumps(RECORDED, indent=1, sort_keys=True) + "\n")
    print(f"recorded {platform_key()} in {RECORD_FILE}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        raise SystemExit(f"usage: python {Path(__file__).name} --record")
    record()
