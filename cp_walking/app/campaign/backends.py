"""Where a campaign's runs execute: local processes (the default) or an existing Ray cluster.

Both backends call :func:`cp_walking.app.campaign.runs.execute_run` on each spec, the longest
plans first (for balance), and hand every finished run to the caller's ``on_done`` in the
parent process as it completes; only the parent writes the store. A run's result does not
depend on where it ran (each run is deterministic), so the order in which runs finish does
not matter: the table is built from the records in campaign order.

``on_done(spec, record, wall_time_s, failure)``: ``record`` is the run's record, or None with
``failure`` the message when the run could not be executed at all (a worker process or a Ray
node died): such a run is not a result and is not stored, so a later campaign retries it. Any
other exception of a run (a bug: :func:`~cp_walking.app.campaign.runs.execute_run` records a
walk's :class:`~cp_walking.core.errors.CpWalkingError`) propagates from :meth:`Backend.run`,
the runs not started are dropped, and the command ends with its traceback; the runs stored
until then stay.

Ray is imported only by :class:`RayBackend` (``pip install cp_walking[ray]``).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import socket
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from cp_walking.app.campaign.runs import CampaignError, RunSpec, execute_run

OnDone = Callable[[RunSpec, "dict[str, Any] | None", float, "str | None"], None]


class Backend(Protocol):
    """Executes runs and reports each as it finishes."""

    #: ``local`` or ``ray``
    name: str

    def describe(self) -> str:
        """What runs where, for the start line (``2 local processes``)."""
        ...

    def run(self, specs: Sequence[RunSpec], on_done: OnDone) -> None:
        """Execute every spec; ``on_done`` once per spec, in the parent, as each finishes."""
        ...


def _balanced(specs: Sequence[RunSpec]) -> list[RunSpec]:
    """The specs, the longest plans first (stable: campaign order among equals)."""
    return sorted(specs, key=lambda s: -s.plan.duration)


def _failure(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


#: [s] how often a pool worker checks that the campaign process is still there
PARENT_POLL_S = 0.5


def _exit_with_parent(parent: int) -> None:
    """Pool worker initializer: a daemon thread ends this worker (``os._exit``) once the
    campaign process ``parent`` is gone, e.g. killed with SIGKILL, whose pool could not stop
    its workers: an orphan would finish its run for nobody (its result is never stored) and
    then wait forever."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


class LocalBackend:
    """A pool of ``jobs`` spawned processes (fresh interpreters: nothing forked mid-state),
    each ending itself when this process is gone; one job runs in this process."""

    name = "local"

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs

    def describe(self) -> str:
        return f"{self.jobs} local process{'es' if self.jobs > 1 else ''}"

    def run(self, specs: Sequence[RunSpec], on_done: OnDone) -> None:
        todo = _balanced(specs)
        if self.jobs <= 1 or len(todo) <= 1:
            for spec in todo:  # no worker to lose: an exception is the command's
                on_done(spec, *execute_run(spec), None)
            return
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(self.jobs, len(todo)), mp_context=ctx,
                                 initializer=_exit_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            futures: dict[Future, RunSpec] = {pool.submit(execute_run, s): s for s in todo}
            try:
                for fut in as_completed(futures):
                    try:
                        record, wall = fut.result()
                    except BrokenProcessPool as exc:  # the worker died: reported, not stored
                        on_done(futures[fut], None, 0.0, _failure(exc))
                        continue
                    on_done(futures[fut], record, wall, None)
            finally:
                pool.shutdown(cancel_futures=True)  # after an error: start no further run


def check_address(address: str) -> None:
    """CampaignError unless a TCP connection to ``address`` (``HOST:PORT``, optionally
    ``ray://``; ``auto`` is left to Ray) opens within 3 s: an unreachable cluster is named
    before anything runs."""
    if address == "auto":
        return
    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise CampaignError(f"--address {address}: expected HOST:PORT (the head node's GCS "
                            "address that `ray start --head` prints) or auto")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=3.0):
            pass
    except OSError as exc:
        raise CampaignError(f"--address {address}: cannot reach a Ray cluster there "
                            f"({exc.strerror or exc})") from None


class RayBackend:
    """Each run a Ray task (one CPU) on the cluster at ``address``; :meth:`connect` first."""

    name = "ray"

    def __init__(self, address: str) -> None:
        self.address = address
        self._ray: Any = None

    def connect(self) -> None:
        """Check the address, import Ray and join the cluster; CampaignError (exit 2) if Ray
        is not installed or the cluster cannot be reached."""
        check_address(self.address)
        try:
            import ray
        except ImportError:
            raise CampaignError("--backend ray: Ray is not installed (pip install "
                                "'cp_walking[ray]', or pip install ray)") from None
        try:
            ray.init(address=self.address, logging_level=logging.WARNING,
                     log_to_driver=False, configure_logging=True)
        except Exception as exc:  # noqa: BLE001 - Ray raises ConnectionError, RuntimeError, ...
            raise CampaignError(f"--address {self.address}: cannot join the Ray cluster: "
                                f"{_failure(exc)}") from None
        self._ray = ray

    def describe(self) -> str:
        if self._ray is None:
            return f"the Ray cluster at {self.address}"
        cpus = self._ray.cluster_resources().get("CPU", 0)
        return f"the Ray cluster at {self.address} ({cpus:g} CPUs)"

    def run(self, specs: Sequence[RunSpec], on_done: OnDone) -> None:
        if self._ray is None:
            self.connect()
        ray = self._ray
        # a worker that dies is retried (runs are deterministic); a walk that raises a
        # CpWalkingError is a record, any other exception a bug: nothing else to retry
        task = ray.remote(num_cpus=1, max_retries=2)(execute_run)
        pending = {task.remote(s): s for s in _balanced(specs)}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    spec = pending.pop(ref)
                    try:
                        record, wall = ray.get(ref)
                    except ray.exceptions.RayTaskError:
                        raise  # execute_run raised: a bug, the campaign's error
                    except ray.exceptions.RayError as exc:  # its worker or node was lost
                        on_done(spec, None, 0.0, _failure(exc))
                        continue
                    on_done(spec, record, wall, None)
        finally:
            ray.shutdown()  # this driver only: the cluster keeps running
