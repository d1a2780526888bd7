"""Take a serialized message together with its publisher's GID (rcl, through ctypes).

rclpy's ``take_message`` returns a message info without the publisher GID (this Jazzy build
gives the timestamps and sequence numbers only), so the origin checks
(:mod:`cp_walking.ros.origin`) call rcl's ``rcl_take_serialized_message`` on the subscription's
rcl handle (``Subscription.handle.pointer``) themselves: the CDR bytes and the
``rmw_message_info_t`` with ``publisher_gid``, the same GID that
``Node.get_publishers_info_by_topic`` gives as ``endpoint_gid``. The structs below follow
``rmw/types.h`` and ``rcutils/types/uint8_array.h`` of Jazzy (``RMW_GID_STORAGE_SIZE`` 16);
:func:`check_layout` compares them with the installed headers when they are there.

Cost (``python test/perf/bench_origin.py``): about the same as rclpy's raw take; see the
resource/docs/ros_interface.md, Topics.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from pathlib import Path

#: bytes of a publisher GID (``RMW_GID_STORAGE_SIZE`` of Jazzy)
GID_SIZE = 16
_TAKE_FAILED = 401  # RCL_RET_SUBSCRIPTION_TAKE_FAILED: nothing to take
_INITIAL_CAPACITY = 4096  # [bytes] of the reused buffer (rcl grows it when a message is larger)


class _Allocator(ctypes.Structure):
    _fields_ = [("allocate", ctypes.c_void_p), ("deallocate", ctypes.c_void_p),
                ("reallocate", ctypes.c_void_p), ("zero_allocate", ctypes.c_void_p),
                ("state", ctypes.c_void_p)]


class _SerializedMessage(ctypes.Structure):  # rcutils_uint8_array_t
    _fields_ = [("buffer", ctypes.c_void_p), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


class _MessageInfo(ctypes.Structure):  # rmw_message_info_t
    _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                ("publication_sequence_number", ctypes.c_uint64),
                ("reception_sequence_number", ctypes.c_uint64),
                ("gid_implementation", ctypes.c_void_p),
                ("gid_data", ctypes.c_uint8 * GID_SIZE),
                ("from_intra_process", ctypes.c_bool)]


#: offset of the GID bytes in rmw_message_info_t
_GID_OFFSET = _MessageInfo.gid_data.offset


def _library(name: str) -> ctypes.CDLL:
    """A ROS library the rclpy extension already loaded (found by the dynamic linker, as
    rclpy finds it: the wheels put their lib folder on LD_LIBRARY_PATH)."""
    try:
        return ctypes.CDLL(f"lib{name}.so")
    except OSError:
        found = ctypes.util.find_library(name)
        if found is None:
            raise
        return ctypes.CDLL(found)


class RawTaker:
    """One reused serialized-message buffer and message info; :meth:`take` fills them.

    Not thread-safe (one per loop thread); the buffer is rcl's, grown by rcl as needed and
    never freed (one per process, a few kB)."""

    def __init__(self) -> None:
        import rclpy  # noqa: F401  (loads rcl and its dependencies first)

        rcl, rcutils = _library("rcl"), _library("rcutils")
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        init = rcutils.rcutils_uint8_array_init
        init.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
        init.restype = ctypes.c_int
        self._msg = _SerializedMessage()
        self._info = _MessageInfo()
        alloc = rcutils.rcutils_get_default_allocator()
        rc = init(ctypes.addressof(self._msg), _INITIAL_CAPACITY, ctypes.addressof(alloc))
        if rc != 0:
            raise MemoryError(f"rcutils_uint8_array_init failed ({rc})")
        take = rcl.rcl_take_serialized_message
        take.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        take.restype = ctypes.c_int
        self._take = take
        self._msg_addr = ctypes.addressof(self._msg)
        self._info_addr = ctypes.addressof(self._info)
        self._info_view = memoryview(self._info).cast("B")

    def take(self, pointer: int) -> tuple[bytes, bytes] | None:
        """(CDR bytes, publisher GID) of the next message of the subscription whose rcl handle
        is at ``pointer`` (``Subscription.handle.pointer``), or None when there is none.
        Raises OSError on an rcl error (other than "nothing to take")."""
        rc = self._take(pointer, self._msg_addr, self._info_addr, None)
        if rc:
            if rc == _TAKE_FAILED:
                return None
            raise OSError(f"rcl_take_serialized_message failed ({rc})")
        msg = self._msg
        return (ctypes.string_at(msg.buffer, msg.buffer_length),
                self._info_view[_GID_OFFSET:_GID_OFFSET + GID_SIZE].tobytes())

    def stamps(self) -> tuple[int, int]:
        """(source, received) DDS timestamps [ns, system clock] of the last message taken
        (:mod:`cp_walking.ros.hop_trace`)."""
        info = self._info
        return info.source_timestamp, info.received_timestamp


_TAKER: list[RawTaker] = []


def raw_taker() -> RawTaker:
    """The process's :class:`RawTaker` (built on first use). The loops that use it run in one
    thread per process (a node's or a container's LeanLoop)."""
    if not _TAKER:
        _TAKER.append(RawTaker())
    return _TAKER[0]


def check_layout(include_dir: Path) -> list[str]:
    """Differences between the structs here and the headers under ``include_dir`` (a venv's
    ``include``): the GID size and the fields of ``rmw_message_info_t`` in order. Empty when
    they agree (the test runs it where the headers are installed)."""
    import re

    types_h = (include_dir / "rmw" / "rmw" / "types.h").read_text()
    problems = []
    size = re.search(r"#define RMW_GID_STORAGE_SIZE (\d+)u?", types_h)
    if size is None or int(size.group(1)) != GID_SIZE:
        problems.append(f"RMW_GID_STORAGE_SIZE {size and size.group(1)} != {GID_SIZE}")
    body = re.search(r"typedef struct RMW_PUBLIC_TYPE rmw_message_info_s\s*\{(.*?)\}",
                     types_h, re.S)
    if body is None:
        return [*problems, "rmw_message_info_s not found"]
    code = re.sub(r"/\*.*?\*/|//[^\n]*", "", body.group(1), flags=re.S)
    fields = [line.split()[-1].rstrip(";") for line in code.splitlines() if line.strip()]
    want = ["source_timestamp", "received_timestamp", "publication_sequence_number",
            "reception_sequence_number", "publisher_gid", "from_intra_process"]
    if fields != want:
        problems.append(f"rmw_message_info_t fields {fields} != {want}")
    return problems
