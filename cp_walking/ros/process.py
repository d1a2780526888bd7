"""A node process's ``main()``: signals, the loop, a bounded shutdown that flushes the
publishers, and the exit deadline of a shutdown that hangs."""

from __future__ import annotations

import faulthandler
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import TypeVar

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from cp_walking.core.errors import ParameterError
from cp_walking.ros.rclpy_private import RCL_ERRORS


def flush_publishers(node: Node, budget_s: float = 0.5) -> bool:
    """Before a node is destroyed: wait (at most ``budget_s``) until every reliable reader
    acknowledged every sample of every publisher, so a recorder still gets the retransmissions
    of what it missed (a destroyed writer takes its history along). All publishers are polled
    together: a dead reader that never acks one of them does not starve the others' repairs.
    True if all were acknowledged."""
    end = time.monotonic() + budget_s
    now = Duration(nanoseconds=0)
    pending = list(node.publishers)
    try:
        while pending:
            pending = [p for p in pending if not p.wait_for_all_acked(now)]
            if not pending or time.monotonic() >= end:
                break
            time.sleep(0.01)
    except RCL_ERRORS:  # context already shut down
        return False
    return not pending


#: seconds a node's shutdown may take once a stop was requested (the launcher escalates to
#: SIGKILL after 10 s, but a node whose launcher died by SIGKILL has no one to escalate)
EXIT_DEADLINE_S = 10.0


_deadline_armed: list[float] = []


def run_node(node_factory: Callable[[], Node], args: list[str] | None = None,
             exit_deadline_s: float = EXIT_DEADLINE_S) -> None:
    """Jazzy main(): init, build the node, run its loop, shut down cleanly on SIGINT/SIGTERM.

    A :class:`ParameterError` is printed to stderr and exits with code 2. The node is always
    destroyed and rclpy shut down. The node's loop is ``node.run()`` if it has one, else a
    SingleThreadedExecutor spin until a stop is requested. A shutdown that hangs longer than
    ``exit_deadline_s`` dumps every thread's stack to stderr and exits with code 1
    (:func:`arm_exit_deadline`).
    """
    run_nodes([node_factory], args, exit_deadline_s=exit_deadline_s)


#: the node type of :func:`run_nodes` (its factories make them, its ``loop`` gets them)
NodeT = TypeVar("NodeT", bound=Node)


def run_nodes(factories: Sequence[Callable[[], NodeT]], args: list[str] | None = None,
              loop: Callable[[list[NodeT]], None] | None = None,
              exit_deadline_s: float = EXIT_DEADLINE_S) -> None:
    """:func:`run_node` for several nodes in one process: ``loop(nodes)`` runs them (default:
    the single node's loop). SIGINT/SIGTERM request a stop on every node."""
    stop = threading.Event()
    holder: list[NodeT] = []
    handling: list[bool] = []

    def on_signal(signum: int, _frame: object) -> None:
        # once only: a second signal arriving inside Event.set (several came at once when the
        # launcher died) would wait forever on the lock the first one holds
        if handling:
            return
        handling.append(True)
        arm_exit_deadline(exit_deadline_s)
        stop.set()
        for n in holder:
            if hasattr(n, "request_stop"):
                n.request_stop()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    code = 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        for factory in factories:
            holder.append(factory())
            if stop.is_set() and hasattr(holder[-1], "request_stop"):
                holder[-1].request_stop()
        if loop is not None:
            loop(holder)
        elif hasattr(holder[0], "run"):
            holder[0].run()
        else:
            executor = SingleThreadedExecutor()
            executor.add_node(holder[0])
            while not stop.is_set() and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
            executor.shutdown(timeout_sec=0.0)
    except ParameterError as exc:
        print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
        code = 2
    except KeyboardInterrupt:
        pass
    finally:
        arm_exit_deadline(exit_deadline_s)  # no-op if a signal armed it already
        for node in holder:
            flush_publishers(node)
            node.destroy_node()
        rclpy.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
    disarm_exit_deadline()  # the process may go on (a caller in-process, a test)
    if code:
        raise SystemExit(code)


def arm_exit_deadline(seconds: float) -> None:
    """From now on the process has ``seconds`` to exit; past that a C watchdog thread (the
    stdlib's :func:`faulthandler.dump_traceback_later`, which needs neither the GIL nor a
    responsive main thread) prints every thread's stack to stderr and ends the process with
    exit code 1. Once per process: later calls keep the first deadline."""
    if _deadline_armed:
        return
    _deadline_armed.append(time.monotonic() + seconds)
    faulthandler.dump_traceback_later(seconds, exit=True, file=sys.stderr)


def disarm_exit_deadline() -> None:
    """Cancel :func:`arm_exit_deadline` (the shutdown finished in time)."""
    faulthandler.cancel_dump_traceback_later()
    _deadline_armed.clear()
