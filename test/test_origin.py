"""Origin checks (cp_walking.ros.origin): who may publish on a control input, the GID take,
and the lean loop's guarded dispatch on real rclpy nodes (one subprocess and domain)."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from cp_walking.ros import origin as o
from cp_walking.ros.rcl_take import check_layout


@dataclass
class _Info:  # the fields of rclpy's TopicEndpointInfo the guard reads
    node_name: str
    node_namespace: str
    endpoint_gid: list[int]


def _gid(k: int) -> bytes:
    return bytes([k] * 16)


def _guard(infos: list[_Info], allowed: tuple[str, ...] = ("ctrl",),
           namespace: str = "/r1") -> tuple[o.OriginGuard, list[str]]:
    logs: list[str] = []
    guard = o.OriginGuard("/r1/cmd", o.OriginPolicy.of(namespace, allowed),
                          lambda _topic: list(infos), logs.append, "joint command")
    return guard, logs


def test_a_policy_names_nodes_relative_to_the_namespace_absolute_or_by_pattern() -> None:
    p = o.OriginPolicy.of("/r1", ["ctrl", "/teleop", "_ros2cli_*", " "])
    assert p.names == ("/r1/ctrl", "/teleop", "/r1/_ros2cli_*")
    assert p.allows("/r1/ctrl") and p.allows("/teleop") and p.allows("/r1/_ros2cli_4242")
    assert not p.allows("/ctrl") and not p.allows("/r2/ctrl") and not p.allows("/r1/teleop")
    assert o.OriginPolicy.of("/", ["ctrl"]).names == ("/ctrl",)
    assert o.OriginPolicy.of("/", []).describe() == "nobody"


def test_a_foreign_publisher_is_refused_counted_per_publisher_and_logged_once() -> None:
    guard, logs = _guard([_Info("ctrl", "/r1", list(_gid(1))),
                          _Info("intruder", "/r1", list(_gid(2))),
                          _Info("ctrl", "/r2", list(_gid(3)))])
    mine = guard.judge(_gid(1))
    assert mine is not None and mine.allowed and mine.node == "/r1/ctrl"
    for gid in (_gid(2), _gid(2), _gid(3)):
        origin = guard.judge(gid)
        assert origin is not None and not origin.allowed and origin.reason == o.NOT_NAMED
        guard.refuse(origin)
    assert len(logs) == 2  # once per publisher
    assert "node '/r1/intruder' (gid 02.02." in logs[0] and "/r1/ctrl" in logs[0]
    assert guard.summary() == {f"/r1/intruder ({o.gid_text(_gid(2))}): not named": 2,
                               f"/r2/ctrl ({o.gid_text(_gid(3))}): not named": 1}


def test_a_second_publisher_under_an_accepted_name_is_refused() -> None:
    """Two graphs under one namespace have the same node names: the GID first accepted under
    a name is pinned, a second one is another graph's."""
    guard, logs = _guard([_Info("ctrl", "/r1", list(_gid(1))),
                          _Info("ctrl", "/r1", list(_gid(9)))])
    assert guard.judge(_gid(1)).allowed  # type: ignore[union-attr]
    dup = guard.judge(_gid(9))
    assert dup is not None and not dup.allowed and dup.reason == o.DUPLICATE
    guard.refuse(dup)
    assert "second publisher named '/r1/ctrl'" in logs[0] and "another graph" in logs[0]


def test_messages_of_an_unknown_publisher_wait_in_order_until_it_is_known() -> None:
    infos: list[_Info] = [_Info(o.UNKNOWN_NODE, "/", list(_gid(1)))]
    guard, logs = _guard(infos)
    assert guard.judge(_gid(1)) is None  # its node's name is not announced yet
    guard.defer(_gid(1), b"a", 0)
    guard.defer(_gid(1), b"b", 0)
    assert guard.judge(_gid(1)) is None  # older messages wait: this one waits behind them
    assert guard.release(0) == []  # still unknown
    infos[0] = _Info("ctrl", "/r1", list(_gid(1)))
    out = guard.release(o.RESOLVE_PERIOD_NS)
    assert [raw for raw, _ in out] == [b"a", b"b"] and guard.pending == 0
    # one that never becomes known is dropped after the timeout, counted
    guard.defer(_gid(5), b"x", 0)
    assert guard.release(10 * o.RESOLVE_PERIOD_NS) == []
    assert guard.release(o.PENDING_TIMEOUT_NS * 3) == [] and guard.pending == 0
    assert any("unresolved" in k for k in guard.summary()), guard.summary()
    assert len(logs) == 1


def test_a_known_publisher_s_new_message_waits_behind_its_older_ones() -> None:
    """Its node became known after a message of it was kept: the next one must not pass it
    (a plan revision before the one it follows)."""
    infos: list[_Info] = [_Info(o.UNKNOWN_NODE, "/", list(_gid(1)))]
    guard, _ = _guard(infos)
    assert guard.judge(_gid(1)) is None
    guard.defer(_gid(1), b"a", 0)
    infos[0] = _Info("ctrl", "/r1", list(_gid(1)))
    guard._refresh()  # another message's judge learnt it
    assert guard.verdicts[_gid(1)].allowed
    assert guard.judge(_gid(1)) is None  # behind "a"
    guard.defer(_gid(1), b"b", 0)
    assert [raw for raw, _ in guard.release(o.RESOLVE_PERIOD_NS)] == [b"a", b"b"]
    assert guard.judge(_gid(1)) is not None  # nothing waits: dispatched at once


def test_the_message_info_layout_is_the_installed_rmw_headers() -> None:
    include = Path(sys.prefix) / "include"
    if not (include / "rmw" / "rmw" / "types.h").is_file():
        import pytest

        pytest.skip("no rmw headers in this prefix")
    assert check_layout(include) == []


GUARDED_LOOP = """
import time
import rclpy
from std_msgs.msg import Float64MultiArray
from cp_walking.ros.loop import LeanLoop, LoopNode
from cp_walking.ros.qos import GRAPH_QOS
from cp_walking.ros.rcl_take import raw_taker
rclpy.init()
sub, ctrl, intruder = LoopNode("probe_sub"), LoopNode("probe_ctrl"), LoopNode("intruder")
got = []
s = sub.guarded_subscription(Float64MultiArray, "/cmd", lambda raw, origin: got.append(
    (len(raw), origin.node)), GRAPH_QOS, ["probe_ctrl"], "probe command")
pubs = [n.create_publisher(Float64MultiArray, "/cmd", GRAPH_QOS) for n in (ctrl, intruder)]
loop = LeanLoop(sub, timeout_sec=0.05)
end = time.monotonic() + 10
while s.get_publisher_count() < 2 and time.monotonic() < end:
    loop.spin_once(10_000_000)
for k in range(3):
    for p in pubs:
        p.publish(Float64MultiArray(data=[float(k)]))
end = time.monotonic() + 10
while len(got) < 3 and time.monotonic() < end:
    loop.spin_once(10_000_000)
loop.spin_once(50_000_000)
print("GOT", got, flush=True)
guard = sub.origin_guards[s]
print("DROPPED", sorted(guard.summary().values()), flush=True)
gids = {i.node_name: bytes(i.endpoint_gid) for i in sub.get_publishers_info_by_topic("/cmd")}
pubs[0].publish(Float64MultiArray(data=[7.0]))
time.sleep(0.2)
raw, gid = raw_taker().take(s.handle.pointer)
print("GID_MATCH", gid == gids["probe_ctrl"], len(raw) > 0, flush=True)
"""


def test_the_lean_loop_dispatches_only_the_allowed_publishers_messages() -> None:
    env = dict(os.environ, ROS_DOMAIN_ID=str(os.getpid() % 90 + 5),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, "-c", GUARDED_LOOP], env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "GOT [(" in out.stdout and "'/intruder'" not in out.stdout.split("DROPPED")[0]
    got = out.stdout.split("GOT ")[1].split("\n")[0]
    assert got.count("'/probe_ctrl'") == 3, out.stdout
    assert "DROPPED [3]" in out.stdout, out.stdout
    assert "GID_MATCH True True" in out.stdout, out.stdout
    assert out.stderr.count("foreign publisher on /cmd: node '/intruder'") == 1, out.stderr
