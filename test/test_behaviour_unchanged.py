"""The paper walk is bit-identical to the one recorded before the architecture rework (issue
12): every logged column (a hash) and every metric, to the bit.

``test/data/paper_walk_recorded.json`` holds the walk of the code before the rework (commit
6d97824), recorded once per MuJoCo version: MuJoCo's own numerics differ in the last digits
between releases (4.0.1 vs 4.1.0: the mean CP error differs by 2.5e-11 mm), so the bits are only
comparable within one version. On a version that was not recorded the test still checks every
metric to 1e-6 (relative) against the newest recorded one, and says so.

A change that is meant to alter the walk must re-record the file, saying why in its commit.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cp_walking.app.runner import run_walk
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import load_plan

RECORDED = json.loads((Path(__file__).parent / "data" / "paper_walk_recorded.json").read_text())


#: log columns and metrics added after the recording, with the value every tick of an
#: undisturbed walk has (no step adjustment: the planner's plan throughout)
ADDED_COLUMNS = {"plan_revision": 0.0}
ADDED_METRICS = {"plan_revisions": 0}


def _key(version: str) -> tuple[int, ...]:
    return tuple(int(p) for p in version.split(".") if p.isdigit())


@pytest.mark.slow
@pytest.mark.parametrize("law", ["lip", "extended"])
def test_the_paper_walk_is_bit_identical(law: str) -> None:
    res = run_walk(load_plan(CONFIG_DIR / "paper_plan.yaml"), law)
    digest = hashlib.sha256()
    for col in sorted(res.log.data):
        if col in ADDED_COLUMNS:
            assert np.all(res.log.column(col) == ADDED_COLUMNS[col]), col
            continue
        digest.update(res.log.column(col).tobytes())
    metrics = {k: v for k, v in res.metrics.items() if isinstance(v, (int, float, bool))}
    for k, v in ADDED_METRICS.items():
        assert metrics.pop(k) == v, k
    version = mujoco.__version__
    if version in RECORDED:
        want = RECORDED[version][law]
        assert res.log.n == want["n"]
        assert metrics == want["metrics"]
        assert digest.hexdigest() == want["sha_all"]
        return
    newest = max(RECORDED, key=_key)
    want = RECORDED[newest][law]
    assert res.log.n == want["n"], f"MuJoCo {version} (not recorded; compared with {newest})"
    assert metrics.keys() == want["metrics"].keys()
    for k, v in want["metrics"].items():
        assert metrics[k] == pytest.approx(v, rel=1e-6, abs=1e-9), \
            f"{k} on MuJoCo {version} (not recorded; compared with {newest})"
