"""Start, monitor and stop a group of named node processes (no rclpy: plain subprocesses).

Each child runs in its own session/process group, so a shutdown signals the child and anything
it spawned; ``shutdown`` escalates SIGINT -> SIGTERM -> SIGKILL and leaves no orphans. A child
also gets SIGINT from the kernel when the launcher itself dies (even by SIGKILL).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType, TracebackType
from typing import IO, Any

from cp_walking.ros.errors import DomainError
from cp_walking.ros.names import CLOCK, normalize_namespace, resolve


def ros_env(domain_id: int, base: Mapping[str, str] | None = None,
            localhost: bool = True) -> dict[str, str]:
    """Environment for children: ``ROS_DOMAIN_ID`` (0..232) and, with ``localhost``,
    localhost-only discovery (otherwise the caller's discovery range is kept)."""
    if not 0 <= domain_id <= 232:
        raise DomainError(f"ROS_DOMAIN_ID must be in 0..232, got {domain_id}")
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    if localhost:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def ros_arg(value: object) -> str:
    """A typed parameter value as the VALUE of ``-p NAME:=VALUE`` (rcl reads it as YAML): a
    string as it is, a bool as true / false, a list of strings as ``['a','b']``, a number
    by ``repr``."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(f"'{v}'" if isinstance(v, str) else ros_arg(v)
                              for v in value) + "]"
    return repr(value)


def node_command(exe: str | Sequence[str], params_file: str | Path | Sequence[str | Path] | None
                 = None, overrides: Mapping[str, str] | None = None,
                 remaps: Mapping[str, str] | None = None) -> list[str]:
    """``[exe..., --ros-args, --params-file f..., -p name:=value ..., -r from:=to ...]`` (a
    later file or -p wins)."""
    cmd = [exe] if isinstance(exe, str) else list(exe)
    ros = []
    files = [] if params_file is None else (
        [params_file] if isinstance(params_file, (str, Path)) else list(params_file))
    for f in files:
        ros += ["--params-file", str(f)]
    for name, value in (overrides or {}).items():
        ros += ["-p", f"{name}:={value}"]
    for src, dst in (remaps or {}).items():
        ros += ["-r", f"{src}:={dst}"]
    return cmd + (["--ros-args", *ros] if ros else [])


def find_executable(name: str, module: str) -> list[str]:
    """The command of node executable ``name`` (its Python module ``module``), looked up as
    ``ros2 run`` would:

    1. ``<prefix>/lib/cp_walking/<name>`` of the install space this code runs from (a plain
       ``colcon build``: ``install/cp_walking``);
    2. the console script next to this interpreter (a venv or a source checkout's venv);
    3. ``lib/cp_walking/<name>`` of the prefix the ament index names, then one on ``PATH``;
    4. ``python -m module``.
    """
    here = Path(__file__).resolve().parents[3]  # .../site-packages, or the source checkout
    own = [here.parents[2]] if here.name == "site-packages" else []
    for candidate in [*(p / "lib" / "cp_walking" / name for p in own),
                      Path(sys.executable).parent / name,
                      *(p / "lib" / "cp_walking" / name for p in _ament_prefix()),
                      *(Path(w) for w in [shutil.which(name)] if w)]:
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return [str(candidate)]
    return [sys.executable, "-m", module]


def _ament_prefix() -> list[Path]:
    """cp_walking's prefix in the ament index (``AMENT_PREFIX_PATH``), if it is there."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    except ImportError:
        return []
    try:
        return [Path(get_package_prefix("cp_walking"))]
    except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset
        return []


def namespace_remaps(namespace: str) -> dict[str, str]:
    """Remappings that put a whole robot under ``namespace`` (``"/"``: none): the node
    namespace, and the global /clock moved to ``<namespace>/clock``, so a second simulated
    robot in the domain keeps its own sim time."""
    ns = normalize_namespace(namespace)
    return {} if ns == "/" else {"__ns": ns, CLOCK: resolve("clock", ns)}


def _die_with_parent() -> None:
    """In the child, before exec: the kernel sends it SIGINT when the launcher dies, even by
    SIGKILL (Linux ``PR_SET_PDEATHSIG``), so a killed launcher leaves no node behind."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGINT)


PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class Exited:
    """A child that terminated: its name and exit code (negative = killed by that signal)."""

    name: str
    returncode: int


@dataclass
class ProcessGroup:
    """Named child processes sharing one environment; a context manager that shuts them down.

    While the group is open (``__enter__`` .. ``__exit__``) the launcher's own SIGINT/SIGTERM
    set :attr:`stop_requested` instead of killing the launcher abruptly.
    """

    env: Mapping[str, str] | None = None
    cwd: str | Path | None = None
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)
    stop_requested: bool = False
    _old_handlers: dict[int, object] = field(default_factory=dict)

    def start(self, name: str, cmd: Sequence[str], *, stdout: int | IO[Any] | None = None,
              stderr: int | IO[Any] | None = None) -> subprocess.Popen[bytes]:
        """Start ``cmd`` as child ``name`` in a new session (own process group)."""
        if name in self.procs:
            raise ValueError(f"process {name!r} already started")
        proc = subprocess.Popen(list(cmd), env=None if self.env is None else dict(self.env),
                                cwd=self.cwd, start_new_session=True, stdout=stdout,
                                stderr=stderr, preexec_fn=_die_with_parent)
        self.procs[name] = proc
        return proc

    def poll(self) -> list[Exited]:
        """Children that have exited so far, in start order."""
        return [Exited(n, p.returncode) for n, p in self.procs.items() if p.poll() is not None]

    def running(self) -> list[str]:
        """Names of the children still running."""
        return [n for n, p in self.procs.items() if p.poll() is None]

    def wait_any(self, timeout: float | None = None, interval: float = 0.05) -> list[Exited]:
        """Block until a child exits, a stop is requested or ``timeout`` s pass; ``poll()``."""
        end = None if timeout is None else time.monotonic() + timeout
        while not self.stop_requested and not self.poll():
            if end is not None and time.monotonic() >= end:
                break
            time.sleep(interval)
        return self.poll()

    def _signal_all(self, sig: int) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass

    def _wait_all(self, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while any(p.poll() is None for p in self.procs.values()):
            if time.monotonic() >= end:
                return False
            time.sleep(0.02)
        return True

    def shutdown(self, timeout: float = 5.0) -> list[Exited]:
        """SIGINT, wait ``timeout``; SIGTERM, wait ``timeout``; SIGKILL. Returns all exits."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._signal_all(sig)
            if self._wait_all(timeout):
                break
        else:
            self._signal_all(signal.SIGKILL)
            self._wait_all(timeout)
        # Reap grandchildren left in the children's groups (a child may die before them).
        for proc in self.procs.values():
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        return self.poll()

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        self.stop_requested = True

    def __enter__(self) -> ProcessGroup:
        if threading.current_thread() is not threading.main_thread():
            return self  # signal handlers can only be set from the main thread
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old_handlers[sig] = signal.signal(sig, self._on_signal)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            self.shutdown()
        finally:
            for sig, handler in self._old_handlers.items():
                signal.signal(sig, handler)  # type: ignore[arg-type]
            self._old_handlers.clear()
