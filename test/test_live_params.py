"""Parameters that do what they say (issue 20, item 3): every node parameter is read-only at
run time (a set returns successful=false with the reason) or live (t_ech, k_f,
zmp_filter_time: checked as at start-up, applied by the stage at a tick boundary, logged);
use_sim_time is refused and no set kills a node."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cp_walking.app import bench
from cp_walking.app.runner import build_stages
from cp_walking.core.errors import ParameterError
from cp_walking.core.params import CONFIG_DIR, DEFAULT_PARAMS_FILE
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.ros.node_params import node_params

PLAN = CONFIG_DIR / "paper_plan.yaml"
LIVE = {"cp_controller": {"t_ech"}, "zmp_admittance_controller": {"k_f", "zmp_filter_time"}}


def test_the_live_parameters_are_the_gains_a_user_tunes() -> None:
    live = {node: {s.name for s in specs if s.live} for node, specs in node_params().items()}
    assert {n: v for n, v in live.items() if v} == LIVE


@pytest.fixture(scope="module")
def frames() -> list:
    out: list = []
    bench.closed_loop(load_plan(PLAN), "extended", 1200, out)  # standing into the 1st step
    return out


def _replay(frames: list, retune_at: int | None, cp: dict, wb: dict,
            built: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The desired ZMPs and joint commands of the stages fed ``frames`` (open loop), with
    ``cp`` / ``wb`` applied by ``retune`` before tick ``retune_at``; ``built``: overrides the
    stages are built with instead."""
    st = build_stages(load_plan(PLAN), DEFAULT_PARAMS_FILE, "extended", overrides=built)
    zmp, q = [], []
    for k, frame in enumerate(frames):
        if k == retune_at:
            st.cp.retune(cp)
            st.whole_body.retune(wb)
        s = st.estimator.update(frame)
        cmd = st.cp.update(s)
        zmp.append(cmd.zmp_desired.copy())
        q.append(np.array(st.whole_body.update(s, cmd).joints, dtype=float))
    return np.array(zmp), np.array(q)


def test_a_live_set_is_the_walk_built_with_it_and_changes_it_from_its_tick(frames) -> None:
    new_cp, new_wb = {"t_ech": 0.12}, {"k_f": 0.3, "zmp_filter_time": 0.04}
    base = _replay(frames, None, {}, {})
    at0 = _replay(frames, 0, new_cp, new_wb)
    built = _replay(frames, None, {}, {}, {"cp_controller": new_cp,
                                           "zmp_admittance_controller": new_wb})
    # applied at tick 0 it is the stage built with the values, bit for bit
    assert np.array_equal(at0[0], built[0]) and np.array_equal(at0[1], built[1])
    late = _replay(frames, 600, new_cp, new_wb)
    for a, b in zip(base, late, strict=True):
        assert np.array_equal(a[:600], b[:600])  # nothing before its tick
        assert not np.array_equal(a[600:], b[600:])  # the walk changes after it


def test_a_read_only_or_bad_value_is_refused_by_the_stage_and_changes_nothing() -> None:
    st = build_stages(load_plan(PLAN), DEFAULT_PARAMS_FILE, "extended")
    cfg, wcfg = st.cp.config, st.whole_body.config
    with pytest.raises(ParameterError, match="'support_margin' is read-only at run time"):
        st.cp.retune({"t_ech": 0.1, "support_margin": 0.0})
    with pytest.raises(ParameterError, match=r"'t_ech' = 5.0 is out of range"):
        st.cp.retune({"t_ech": 5.0})
    with pytest.raises(ParameterError, match="'k_f' must be a double"):
        st.whole_body.retune({"k_f": 1})
    with pytest.raises(ParameterError, match="'nope' is not one of this stage's"):
        st.whole_body.retune({"nope": 1.0})
    assert st.cp.config is cfg and st.whole_body.config is wcfg
    assert st.whole_body.admittance.k_f == wcfg.k_f


SET_PROBE = """
import json, sys
import rclpy
from rclpy.parameter import Parameter
rclpy.init(args=sys.argv)
from cp_walking.core.filters import lowpass_gain
from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import load_plan
from cp_walking.ros.nodes.cp_controller_node import CpControllerNode
from cp_walking.ros.nodes.zmp_admittance_node import ZmpAdmittanceNode
from cp_walking.ros.nodes.state_estimator_node import StateEstimatorNode
from sim_bridge.node import SimBridgeNode
out = {}
def sets(node, *params):
    for p in params:
        r = node.set_parameters([p])[0]
        out.setdefault(node.get_name(), []).append([p.name, r.successful, r.reason])
plan = load_plan(CONFIG_DIR / "paper_plan.yaml")
cp, wb = CpControllerNode(), ZmpAdmittanceNode()
est, br = StateEstimatorNode(), SimBridgeNode()
for n in (cp, wb, est, br):
    sets(n, Parameter("use_sim_time", value=False))
sets(cp, Parameter("fall_cp_distance", value=5.0), Parameter("t_ech", value=5.0),
     Parameter("t_ech", value=0.1))
sets(br, Parameter("command_timeout", value=60.0), Parameter("clock_rate", value=50.0))
sets(est, Parameter("dt", value=0.002))
sets(wb, Parameter("k_f", value=0.3))
out["before_plan"] = [cp.live_pending, wb.live_pending]
cp._on_plan_msg(0, plan); wb._on_plan_msg(0, plan)
out["built"] = [cp.stage.config.t_ech, wb.stage.admittance.k_f]
sets(cp, Parameter("t_ech", value=0.2))
sets(wb, Parameter("zmp_filter_time", value=0.05))
cp.apply_live(7); wb.apply_live(7)
out["applied"] = [cp.stage.config.t_ech, cp.get_parameter("t_ech").value,
                  wb.stage._zmp_alpha == lowpass_gain(wb.stage.config.dt, 0.05),
                  cp.live_pending, wb.live_pending]
out["clock"] = [n.get_parameter("use_sim_time").value for n in (cp, wb, est, br)]
print("OUT " + json.dumps(out))
for n in (cp, wb, est, br):
    n.destroy_node()
rclpy.shutdown()
"""


def test_a_running_node_refuses_read_only_sets_and_use_sim_time_and_takes_live_ones() -> None:
    """On the nodes themselves (rclpy's set_parameters, the path of the SetParameters
    service): refusals carry the reason, the live values reach the stage at a tick."""
    from test_node_process import run_probe

    # as cp-walking launch starts them: with sim time (a /clock subscription)
    res = run_probe(SET_PROBE, "--params-file", str(DEFAULT_PARAMS_FILE), "-p",
                    "use_sim_time:=true")
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.split("OUT ", 1)[1])
    for node in ("cp_controller", "zmp_admittance_controller", "state_estimator",
                 "sim_bridge"):
        name, ok, reason = out[node][0]
        assert (name, ok) == ("use_sim_time", False), out[node]
        assert "use_sim_time cannot change on a running node" in reason, reason
    assert out["clock"] == [True] * 4  # unchanged, the /clock subscription kept
    cp, br, est = out["cp_controller"], out["sim_bridge"], out["state_estimator"]
    assert cp[1][:2] == ["fall_cp_distance", False] and "read-only" in cp[1][2]
    assert cp[2][:2] == ["t_ech", False] and "t_ech" in cp[2][2]  # out of range: reason
    assert cp[3] == ["t_ech", True, ""]
    assert [r[1] for r in br] == [False, False, False] and all("read-only" in r[2]
                                                               for r in br[1:])
    assert est[1][:2] == ["dt", False] and "read-only" in est[1][2]
    assert out["before_plan"] == [{"t_ech": 0.1}, {"k_f": 0.3}]
    assert out["built"] == [0.1, 0.3]  # set before the plan: the stage is built with it
    assert out["applied"] == [0.2, 0.2, True, {}, {}]
    assert "tick 7: live parameter(s) applied: t_ech = 0.2 (was 0.1)" in res.stderr
    assert "tick 7: live parameter(s) applied: zmp_filter_time = 0.05 (was 0.02)" \
        in res.stderr
