"""Sim time in message stamps as exact integer nanoseconds (tick ``k`` at 1 ms is
``k * 1_000_000`` ns)."""

from __future__ import annotations

from builtin_interfaces.msg import Time

from cp_walking.core.sensors import NS_PER_S, TICK_NS
from cp_walking.ros.errors import MessageError


def ns_to_time(ns: int) -> Time:
    """builtin_interfaces/Time of ``ns`` (int nanoseconds >= 0), exact."""
    ns = int(ns)
    if ns < 0:
        raise MessageError(f"stamp must be >= 0 ns, got {ns}")
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def time_to_ns(stamp: Time) -> int:
    """Int nanoseconds of a builtin_interfaces/Time, exact."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def tick_to_time(k: int, tick_ns: int = TICK_NS) -> Time:
    """Stamp of tick ``k`` (sim time ``k * tick_ns`` ns)."""
    return ns_to_time(int(k) * tick_ns)


def time_to_tick(stamp: Time, tick_ns: int = TICK_NS) -> int:
    """Tick index of ``stamp``; raises MessageError if it is not a whole number of ticks."""
    k, rem = divmod(time_to_ns(stamp), tick_ns)
    if rem:
        raise MessageError(f"stamp {stamp.sec}s {stamp.nanosec}ns is not a multiple of "
                         f"{tick_ns} ns")
    return k


def seconds_to_ns(t: float) -> int:
    """Nearest int nanoseconds of ``t`` s (exact for whole ms below ~100 days)."""
    return int(round(float(t) * 1e9))
