"""The private rclpy API of :mod:`cp_walking.ros.rclpy_private`, called on a real node: an rclpy
release that renames or changes one of these fails here, by name, instead of a walk timing
out."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from cp_walking.ros import rclpy_private
from cp_walking.ros.domain import free_domain

PROBE = """
import time
import rclpy
from std_msgs.msg import Float64MultiArray
from cp_walking.ros.rclpy_private import (RCL_ERRORS, SERVICE_HANDLE_NAMES,
    SUBSCRIPTION_HANDLE_NAMES, WAIT_SET_METHODS, wait_set)
ctx = rclpy.Context()
rclpy.init(context=ctx)
node = rclpy.create_node("rclpy_private_probe", context=ctx)
sub = node.create_subscription(Float64MultiArray, "/probe", lambda _m: None, 10, raw=True)
pub = node.create_publisher(Float64MultiArray, "/probe", 10)
gc = node.create_guard_condition(lambda: None)
ws = wait_set(1, 1, ctx)
missing = [m for m in WAIT_SET_METHODS if not hasattr(ws, m)]
missing += [f"Subscription.handle.{m}" for m in SUBSCRIPTION_HANDLE_NAMES
            if not hasattr(sub.handle, m)]
missing += [f"Service.handle.{m}" for srv in list(node.services)[:1] for m in SERVICE_HANDLE_NAMES
            if not hasattr(srv.handle, m)]
print("MISSING", missing, flush=True)
pub.publish(Float64MultiArray(data=[1.0, 2.0]))
ready = []
end = time.monotonic() + 10
while not ready and time.monotonic() < end:
    ws.clear_entities()
    ws.add_subscription(sub.handle)
    ws.add_guard_condition(gc.handle)
    ws.wait(100_000_000)
    ready = ws.get_ready_entities("subscription")
print("READY", sub.handle.pointer in ready, isinstance(sub.handle.pointer, int), flush=True)
raw, info = sub.handle.take_message(Float64MultiArray, True)
print("TAKE", type(raw).__name__, sorted(k for k in info if k.endswith("_timestamp")),
      flush=True)
print("TOPIC", sub.handle.get_topic_name(), flush=True)
srv = next(iter(node.services))
request, header = srv.handle.service_take_request(srv.srv_type.Request)
print("SERVICE", request is None and header is None, flush=True)
print("ERRORS", all(isinstance(e, type) and issubclass(e, Exception) for e in RCL_ERRORS),
      flush=True)
node.destroy_node()
rclpy.shutdown(context=ctx)
"""


def test_every_private_rclpy_name_the_loop_uses_works_on_a_real_node() -> None:
    env = dict(os.environ, ROS_DOMAIN_ID=str(free_domain()),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = dict(line.split(" ", 1) for line in out.stdout.splitlines() if " " in line)
    assert lines["MISSING"] == "[]", lines["MISSING"]
    assert lines["READY"] == "True True", out.stdout
    assert lines["TAKE"] == "bytes ['received_timestamp', 'source_timestamp']", out.stdout
    assert lines["TOPIC"] == "/probe" and lines["SERVICE"] == "True", out.stdout
    assert lines["ERRORS"] == "True", out.stdout


def test_the_module_is_the_only_user_of_rclpy_s_implementation() -> None:
    """Nothing else in the package imports ``rclpy.impl`` (the private API stays in one
    place)."""
    root = Path(rclpy_private.__file__).resolve().parents[2]
    users = [str(p.relative_to(root)) for pkg in ("cp_walking", "sim_bridge")
             for p in (root / pkg).rglob("*.py")
             if "rclpy.impl" in p.read_text() and p.name != "rclpy_private.py"]
    assert users == [], users
