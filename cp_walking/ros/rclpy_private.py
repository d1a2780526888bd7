"""The private rclpy API this package uses, all of it, in one place.

rclpy 7 (Jazzy) has no public wait set: :class:`~cp_walking.ros.loop.LeanLoop` uses the
implementation's ``WaitSet``, as ``rclpy.wait_for_message`` does, because the public executor
rebuilds its wait set, entity lists and coroutines on every ``spin_once``. Measured with
``python test/perf/bench_lockstep.py --ticks 2000`` (five processes in lockstep, 2026-12-22):
``spin`` 172 Hz, ``spin_once`` 187 Hz, the reused wait set 428 Hz, so 2.3-2.5x.

Besides the wait set the loop calls methods of the subscriptions' and services' handles
(``Subscription.handle``, ``Service.handle``), which rclpy types as its implementation's
classes. ``test/test_rclpy_private.py`` calls every name listed here on a real node, so an
rclpy release that changes them fails that test by name, not a walk by a timeout.
"""

from __future__ import annotations

from typing import Any

from rclpy.context import Context
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

#: what an rcl call raises once its context or entity is gone (a shutdown under way)
RCL_ERRORS: tuple[type[Exception], ...] = (_rclpy.RCLError, _rclpy.InvalidHandle)
#: the ``WaitSet`` methods :class:`~cp_walking.ros.loop.LeanLoop` calls
WAIT_SET_METHODS = ("clear_entities", "add_subscription", "add_guard_condition", "wait",
                    "get_ready_entities")
#: the subscription handle's methods and attributes the loop uses (``pointer``: the rcl
#: handle that :mod:`cp_walking.ros.rcl_take` takes from)
SUBSCRIPTION_HANDLE_NAMES = ("take_message", "get_topic_name", "pointer")
#: the service handle's method the loop polls requests with
SERVICE_HANDLE_NAMES = ("service_take_request",)


def wait_set(subscriptions: int, guard_conditions: int, context: Context) -> Any:  # noqa: ANN401
    """An rcl wait set for ``subscriptions`` subscriptions and ``guard_conditions`` guard
    conditions (no timers, clients, services or events) of ``context``."""
    return _rclpy.WaitSet(subscriptions, guard_conditions, 0, 0, 0, 0, context.handle)
