"""The node process (ros/parameters.py, ros/process.py, ros/loop.py): parameter validation on
real rclpy nodes (one subprocess and DDS domain per case), the lean loop, labelled arrays and
exact stamps."""

import itertools
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from builtin_interfaces.msg import Time

from cp_walking.ros.errors import LabelError
from cp_walking.ros.layouts import LabelledLayout
from cp_walking.ros.stamps import ns_to_time, seconds_to_ns, tick_to_time, time_to_ns, time_to_tick

_DOMAINS = itertools.count()

PARAM_NODE = """
import sys
from cp_walking.ros.loop import LoopNode
from cp_walking.ros.parameters import declare_parameters
from cp_walking.ros.process import run_node
from cp_walking.core.params import ParamSpec
SPECS = [ParamSpec("rate", "float", "loop rate [Hz]", minimum=1.0, maximum=2000.0),
         ParamSpec("steps", "int", "number of steps", default=4, minimum=0, maximum=100),
         ParamSpec("gains", "float_list", "gains [1/s]", default=[1.0, 2.0], minimum=0.0),
         ParamSpec("side", "str", "first swing side", default="left")]
def make():
    node = LoopNode("param_probe")
    print("VALUES", declare_parameters(node, SPECS), flush=True)
    node.request_stop()
    return node
run_node(make, sys.argv[1:])
"""

LOOP_NODE = """
from std_msgs.msg import Float64MultiArray
from cp_walking.ros.loop import LeanLoop, LoopNode
from cp_walking.ros.process import run_node
from cp_walking.ros.qos import SENSOR_QOS
class Echo(LoopNode):
    def __init__(self):
        super().__init__("lean_probe")
        self.got = []
        self.timeouts = 0
        self.pub = self.create_publisher(Float64MultiArray, "/probe", SENSOR_QOS)
        self.create_subscription(Float64MultiArray, "/probe", self.on_msg, SENSOR_QOS)
    def on_msg(self, msg):
        self.got.append(msg.data[0])
        if len(self.got) == 5:
            print("GOT", self.got, "TIMEOUTS>0", self.timeouts > 0, flush=True)
            self.request_stop()
        else:
            self.pub.publish(Float64MultiArray(data=[len(self.got) + 0.0]))
    def kick(self):
        self.timeouts += 1
        self.pub.publish(Float64MultiArray(data=[0.0]))
    def run(self):
        LeanLoop(self, timeout_sec=0.05, on_timeout=self.kick).run()
run_node(Echo)
"""

SHARED_LOOP = """
import threading, time
import rclpy
from rcl_interfaces.srv import GetParameters
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Float64MultiArray
from cp_walking.ros.loop import LeanLoop, LoopNode
from cp_walking.ros.qos import GRAPH_QOS
rclpy.init()
a, b = LoopNode("probe_a"), LoopNode("probe_b")
a.declare_parameter("gain", 2.5)
pub = a.create_publisher(Float64MultiArray, "/shared", GRAPH_QOS)
got = []
b.create_subscription(Float64MultiArray, "/shared", lambda m: got.append(m.data[0]), GRAPH_QOS)
loop = LeanLoop([a, b], timeout_sec=0.05)
th = threading.Thread(target=loop.run)
th.start()
ctx = rclpy.Context()
rclpy.init(context=ctx)
c = rclpy.create_node("probe_client", context=ctx)
cli = c.create_client(GetParameters, "/probe_a/get_parameters")
assert cli.wait_for_service(timeout_sec=10.0)
ex = SingleThreadedExecutor(context=ctx)
ex.add_node(c)
fut = cli.call_async(GetParameters.Request(names=["gain"]))
ex.spin_until_future_complete(fut, timeout_sec=10.0)
for k in range(3):
    pub.publish(Float64MultiArray(data=[k + 0.5]))
t_end = time.monotonic() + 10
while len(got) < 3 and time.monotonic() < t_end:
    time.sleep(0.01)
print("GAIN", fut.result().values[0].double_value, "GOT", got, flush=True)
b.request_stop()
th.join(timeout=5)
print("STOPPED", not th.is_alive(), flush=True)
"""


def run_probe(code: str, *ros_args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str((os.getpid() * 7 + next(_DOMAINS)) % 100 + 1),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    args = ["--ros-args", *ros_args] if ros_args else []
    return subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                          text=True, timeout=30)


def test_valid_parameters_are_returned_typed():
    out = run_probe(PARAM_NODE, "-p", "rate:=1000.0", "-p", "gains:=[0.5, 3.0]")
    assert out.returncode == 0, out.stderr
    assert "'rate': 1000.0, 'steps': 4, 'gains': [0.5, 3.0], 'side': 'left'" in out.stdout


@pytest.mark.parametrize(
    ("ros_args", "param", "phrase"),
    [
        ((), "rate", "not set"),
        (("-p", "rate:=1000"), "rate", "must be a double"),
        (("-p", "rate:=5000.0"), "rate", "out of range"),
        (("-p", "rate:=10.0", "-p", "steps:=101"), "steps", "out of range"),
        (("-p", "rate:=10.0", "-p", "gains:=[1, 2]"), "gains", "must be a list of doubles"),
        (("-p", "rate:=10.0", "-p", "gains:=[1.0, -2.0]"), "gains", "out of range"),
        (("-p", "rate:=10.0", "-p", "side:=3"), "side", "must be a string"),
    ],
)
def test_bad_parameter_exits_2_naming_node_and_parameter(ros_args, param, phrase):
    out = run_probe(PARAM_NODE, *ros_args)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert "node 'param_probe'" in out.stderr and f"parameter '{param}'" in out.stderr
    assert phrase in out.stderr
    assert "Traceback" not in out.stderr


def test_lean_loop_dispatches_messages_and_timeouts_and_stops():
    out = run_probe(LOOP_NODE)
    assert out.returncode == 0, out.stderr
    assert "GOT [0.0, 1.0, 2.0, 3.0, 4.0] TIMEOUTS>0 True" in out.stdout


def test_shared_lean_loop_serves_two_nodes_and_their_parameter_services():
    """The container's loop: one wait set over two nodes; a stop on either ends it; the
    parameter services (polled outside the wait set) still answer."""
    out = run_probe(SHARED_LOOP)
    assert out.returncode == 0, out.stderr
    assert "GAIN 2.5 GOT [0.5, 1.5, 2.5]" in out.stdout
    assert "STOPPED True" in out.stdout


LAYOUT = LabelledLayout(("stamp_ns", "com_x", "com_y"))


def test_labelled_round_trip():
    msg = LAYOUT.pack([1e9, 0.25, -0.5])
    assert msg.layout.dim[0].label == "stamp_ns,com_x,com_y"
    np.testing.assert_array_equal(LAYOUT.unpack(msg), [1e9, 0.25, -0.5])
    assert LAYOUT.unpack_dict(LAYOUT.pack_dict({"com_y": 2.0, "com_x": 1.0, "stamp_ns": 0.0})) \
        == {"stamp_ns": 0.0, "com_x": 1.0, "com_y": 2.0}


def test_label_mismatch_names_the_field():
    msg = LabelledLayout(("stamp_ns", "com_x", "cop_y")).pack([0.0, 0.0, 0.0])
    with pytest.raises(LabelError, match=r"/cp_walking/state.*'cop_y' != 'com_y'"):
        LAYOUT.unpack(msg, "/cp_walking/state")


def test_nan_value_names_the_field():
    msg = LAYOUT.pack([0.0, 0.0, 0.0])
    msg.data[2] = math.nan
    with pytest.raises(LabelError, match="com_y=nan"):
        LAYOUT.unpack(msg, "/cp_walking/state")
    with pytest.raises(LabelError, match="com_x=inf"):
        LAYOUT.pack([0.0, math.inf, 0.0])


def test_stamps_are_exact_integer_nanoseconds():
    for k in (0, 1, 999, 1000, 1001, 123_456_789):
        t = tick_to_time(k)
        assert time_to_ns(t) == k * 1_000_000
        assert time_to_tick(t) == k
    assert (tick_to_time(1001).sec, tick_to_time(1001).nanosec) == (1, 1_000_000)
    assert time_to_ns(ns_to_time(3_000_000_001)) == 3_000_000_001
    # float seconds would drift: 0.001 * 1e9 * k accumulates error; ns stay exact
    assert seconds_to_ns(0.001 * 7) == 7_000_000
    with pytest.raises(ValueError, match="not a multiple"):
        time_to_tick(Time(sec=0, nanosec=1_500_000))


def test_param_spec_rejects_an_unknown_kind_and_core_defaults_apply():
    from cp_walking.core.params import ParamSpec, validate_params

    with pytest.raises(TypeError, match="unknown kind 'double'"):
        ParamSpec("x", "double", "a typo")
    specs = (ParamSpec("gain", "float", "required"),
             ParamSpec("n", "int", "optional", minimum=1, default=3),
             ParamSpec("w", "float_list", "weights", minimum=0.0, default=[1.0]))
    assert validate_params("probe", specs, {"gain": 0.5}) == {"gain": 0.5, "n": 3, "w": [1.0]}
    with pytest.raises(ValueError, match=r"'w' = \[1.0, -2.0\] is out of range \[0.0, inf\]"):
        validate_params("probe", specs, {"gain": 0.5, "w": [1.0, -2.0]})
    with pytest.raises(ValueError, match="'gain' is missing"):
        validate_params("probe", specs, {})


@pytest.mark.parametrize("configs, specs", [
    (["cp_walking.core.estimation.state_estimation:EstimatorConfig"],
     "cp_walking.core.estimation.state_estimation:STATE_ESTIMATOR_PARAMS"),
    (["cp_walking.core.control.cp_controller:CpControllerConfig",
      "cp_walking.core.control.fall_detection:FallDetectorConfig"],
     "cp_walking.core.control.cp_controller:CP_CONTROLLER_PARAMS"),
    (["cp_walking.core.control.whole_body_controller:WholeBodyConfig",
      "cp_walking.core.control.safe_posture:SafePostureConfig"],
     "cp_walking.core.control.whole_body_controller:WHOLE_BODY_PARAMS"),
])
def test_stage_configs_have_one_field_per_declared_parameter(configs, specs):
    """A node's spec table is covered by its stage's config classes, field by field, in
    order; each class takes its own fields from the node's parameters."""
    import dataclasses
    import importlib

    def load(path: str):  # noqa: ANN202
        module, name = path.split(":")
        return getattr(importlib.import_module(module), name)

    classes, spec_list = [load(c) for c in configs], load(specs)
    assert [f.name for cls in classes for f in dataclasses.fields(cls)] == \
        [s.name for s in spec_list]
    params = {s.name: s.default for s in spec_list}
    for cls in classes:
        names = [f.name for f in dataclasses.fields(cls)]
        assert cls.from_params(params) == cls(**{n: params[n] for n in names})
        missing = {k: v for k, v in params.items() if k != names[0]}
        with pytest.raises(KeyError, match=names[0]):
            cls.from_params(missing)


BRIDGE_PARAM_SET = """
import sys
import rclpy
from rclpy.parameter import Parameter
rclpy.init(args=sys.argv)
from sim_bridge.node import SimBridgeNode
node = SimBridgeNode()
node.get_clock().now()  # the node's own clock, not a message
res = node.set_parameters([Parameter("clock_rate", value=50.0)])
print("SET", res[0].successful, node.get_parameter("clock_rate").value, res[0].reason)
node.destroy_node()
rclpy.shutdown()
"""


def test_a_parameter_set_on_the_sim_bridge_is_refused_with_its_reason() -> None:
    """``ros2 param set /sim_bridge clock_rate ...`` returns (the bridge's /clock message once
    shadowed the node's clock and the set raised); the bridge has no live parameter, so it is
    refused with the reason (test_live_params.py) and the value stays."""
    from cp_walking.core.params import DEFAULT_PARAMS_FILE

    out = run_probe(BRIDGE_PARAM_SET, "--params-file", str(DEFAULT_PARAMS_FILE))
    assert out.returncode == 0, out.stderr
    assert "SET False 100.0 Trying to set a read-only parameter: clock_rate" in out.stdout, \
        out.stdout


HANGING_NODE = """
import sys, time
from cp_walking.ros.loop import LoopNode
from cp_walking.ros.process import run_node
class Stuck(LoopNode):
    def __init__(self):
        super().__init__("stuck_probe")
        print("READY", flush=True)
    def destroy_node(self):
        time.sleep(3600)  # a shutdown that never returns (a DDS teardown hang, say)
run_node(Stuck, sys.argv[1:], exit_deadline_s=1.0)
"""


def test_a_hung_shutdown_ends_at_the_exit_deadline_with_the_stacks():
    """A node whose launcher died (PR_SET_PDEATHSIG sends SIGINT) has no one to escalate: a
    teardown that hangs must still end the process, and say where it hung."""
    import signal
    import time

    env = dict(os.environ, ROS_DOMAIN_ID=str((os.getpid() * 7 + next(_DOMAINS)) % 100 + 1),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([sys.executable, "-c", HANGING_NODE], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "READY"
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    assert "in destroy_node" in err, err  # faulthandler's dump names the hung frame
    assert took < 10, took
