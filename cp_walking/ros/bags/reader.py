"""Open, validate, read and recover cp_walking bags (rosbag2 folder, ``.mcap`` files).

:func:`open_bag` checks the folder before anything reads it: a missing folder or file, a
malformed ``metadata.yaml``, a non-MCAP or corrupt file, a truncated file (ends inside a
record) and unknown message types raise :class:`BagError` with a message saying which. A bag
whose recorder was killed (file ends on a record boundary, no footer) opens with
``closed=False`` and reads up to its last flushed chunk; :func:`recover` makes such a bag (and
a truncated one) a closed MCAP that every reader accepts.

Older layouts: a ``cp_walking_msgs/FootstepPlan`` recorded before the 3D footholds (its
``FootPose`` and ``Footstep`` without z, roll, pitch) is read with z = roll = pitch = 0, the
flat floor those plans were made for: :func:`iter_raw` decodes it with the bag's own schema
and hands it on re-encoded in the current layout (:func:`upgrade_plan`), so ``report``,
``replay`` and ``replay --rerun`` see current messages, and :func:`open_bag` adds a warning
naming the topic.
"""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from cp_walking.core.errors import CpWalkingError
from cp_walking.ros.bags.topics import UnknownTypeError, msg_class
from cp_walking.ros.bags.writer import MAGIC, TAIL, TopicCount, write_metadata
from cp_walking.ros.errors import MessageError
from cp_walking.ros.names import namespace_of

_OP_CHUNK, _OP_DATA_END, _OP_FOOTER = 0x06, 0x0F, 0x02


class BagError(CpWalkingError, RuntimeError):
    """The bag cannot be read as asked; the message names the file and the problem."""


@dataclass
class RawMessage:
    """One recorded message: topic, type, log time [ns], CDR bytes."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass
class BagInfo:
    """What :func:`open_bag` found: files, topics with types and counts, closed or not."""

    folder: Path
    files: list[Path]
    topics: dict[str, str]
    counts: dict[str, int]
    closed: bool
    run_info: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    #: per topic the ros2msg schema text it was recorded with ('' if the file had none)
    schemas: dict[str, str] = field(default_factory=dict)
    #: topics recorded in an older layout of their type, converted when read (module doc)
    upgraded: set[str] = field(default_factory=set)


#: the types whose layout grew since bags were first recorded (module docstring)
PLAN_TYPE = "cp_walking_msgs/msg/FootstepPlan"


def upgrade_plan(schema_text: str, data: bytes) -> bytes:
    """A ``FootstepPlan`` serialized with the (older) schema ``schema_text``, serialized
    again in the current layout; the fields it lacks are 0 (BagError if it cannot be
    decoded with that schema)."""
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from cp_walking.ros.messages import plan_msg_from_fields

    try:
        ts = get_typestore(Stores.EMPTY)
        ts.register(get_types_from_msg(schema_text, PLAN_TYPE))
        old = ts.deserialize_cdr(data, PLAN_TYPE)
    except Exception as exc:  # rosbags raises its own parser and CDR errors
        raise BagError(f"a {PLAN_TYPE} of an older layout cannot be decoded with its "
                       f"schema: {type(exc).__name__}: {exc}") from None
    return bytes(serialize_message(plan_msg_from_fields(old)))


def _older_layout(msgtype: str, schema_text: str) -> bool:
    """True if ``schema_text`` is a recorded schema of ``msgtype`` other than the current."""
    if msgtype != PLAN_TYPE or not schema_text:
        return False
    from cp_walking.ros.bags.topics import schema_of

    try:
        return schema_text != schema_of(msgtype)[0]
    except UnknownTypeError:
        return False


def _scan(path: Path) -> tuple[int, bool, bool]:
    """Walk the record headers: (end of the last whole record, footer seen, truncated)."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        if f.read(8) != MAGIC:
            raise BagError(f"{path}: not an MCAP file (bad magic)")
        pos = 8
        while pos + 9 <= size:
            f.seek(pos)
            op, length = struct.unpack("<BQ", f.read(9))
            end = pos + 9 + length
            if end > size:
                return pos, False, True
            if op == _OP_FOOTER:
                f.seek(end)
                if f.read(8) != MAGIC:
                    raise BagError(f"{path}: corrupt footer (bad end magic)")
                return end + 8, True, False
            pos = end
        return pos, False, pos != size


def _metadata(folder: Path) -> dict:
    meta = folder / "metadata.yaml"
    if not meta.is_file():
        raise BagError(f"{folder}: no metadata.yaml (not a rosbag2 bag folder)")
    try:
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        files = list(info["relative_file_paths"])
        topics = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
                  for t in info["topics_with_message_count"] or []}
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{meta}: malformed rosbag2 metadata ({type(exc).__name__}: {exc})") \
            from None
    if info.get("storage_identifier") != "mcap":
        raise BagError(f"{meta}: storage '{info.get('storage_identifier')}' is not mcap")
    return {"files": files, "topics": topics}


def _records(path: Path, end: int) -> Iterator[object]:
    """Records of the first ``end`` bytes, chunks expanded (CRCs checked)."""
    with open(path, "rb") as f:
        data = f.read(end)
    yield from StreamReader(io.BytesIO(data), validate_crcs=True).records


def _iter_file(path: Path, end: int, closed: bool) -> Iterator[tuple[Schema | None, Channel,
                                                                      Message] | Metadata]:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    try:
        for rec in _records(path, end):
            for r in (rec,):
                if isinstance(r, Schema):
                    schemas[r.id] = r
                elif isinstance(r, Channel):
                    channels[r.id] = r
                elif isinstance(r, Message):
                    ch = channels.get(r.channel_id)
                    if ch is None:
                        raise BagError(f"{path}: message on unknown channel {r.channel_id}")
                    yield schemas.get(ch.schema_id), ch, r
                elif isinstance(r, Metadata):
                    yield r
    except EndOfFile:
        if closed:
            raise BagError(f"{path}: unexpected end of data before the footer") from None
    except (McapError, ValueError, struct.error, EOFError) as exc:
        raise BagError(f"{path}: corrupt MCAP data ({type(exc).__name__}: {exc})") from None


def graph_namespace(info: BagInfo) -> str:
    """The namespace the bag's graph ran in (``cp-walking launch --namespace``; ``/`` for a
    plain launch), found from its topics; BagError if the bag holds several graphs."""
    try:
        return namespace_of(info.topics)
    except MessageError as exc:
        raise BagError(f"{info.folder}: {exc}") from None


def open_bag(folder: str | Path) -> BagInfo:
    """Validate the bag folder and every file; raises :class:`BagError` (see module doc)."""
    folder = Path(folder)
    if not folder.exists():
        raise BagError(f"bag {folder} does not exist")
    if not folder.is_dir():
        raise BagError(f"bag {folder} is not a folder (a rosbag2 bag is a folder with "
                       "metadata.yaml and .mcap files)")
    meta = _metadata(folder)
    files = [folder / f for f in meta["files"]]
    info = BagInfo(folder, files, {}, {}, True)
    for path in files:
        if not path.is_file():
            raise BagError(f"{folder}: file {path.name} listed in metadata.yaml is missing")
        end, footer, truncated = _scan(path)
        if truncated:
            raise BagError(f"{path}: truncated (the last record is incomplete at byte "
                           f"{end} of {path.stat().st_size}); `cp-walking bag-recover "
                           f"{folder}` keeps the complete chunks")
        if not footer:
            info.closed = False
            info.warnings.append(f"{path.name} was not closed (recorder killed?): reading up "
                                 "to its last flushed chunk")
        for item in _iter_file(path, end, footer):
            if isinstance(item, Metadata):
                if item.name == "cp_walking":
                    info.run_info.update(item.metadata)
                continue
            schema, ch, _ = item
            msgtype = schema.name if schema is not None else meta["topics"].get(ch.topic, "")
            info.topics[ch.topic] = msgtype
            if ch.topic not in info.schemas:
                text = schema.data.decode(errors="replace") if schema is not None else ""
                info.schemas[ch.topic] = text
                if _older_layout(msgtype, text):
                    info.upgraded.add(ch.topic)
                    info.warnings.append(f"{ch.topic} was recorded with an older {msgtype} "
                                         "(before the 3D footholds): read with z = roll = "
                                         "pitch = 0")
            info.counts[ch.topic] = info.counts.get(ch.topic, 0) + 1
            if ch.message_encoding != "cdr":
                raise BagError(f"{path}: topic {ch.topic} has encoding "
                               f"'{ch.message_encoding}', not cdr")
    return info


def check_types(info: BagInfo, topics: Iterable[str] | None = None) -> None:
    """BagError if a (selected) topic's type is not installed for rclpy."""
    for topic in info.topics if topics is None else topics:
        try:
            msg_class(info.topics[topic])
        except UnknownTypeError as exc:
            raise BagError(f"{info.folder}: topic {topic}: {exc}") from None


def iter_raw(info: BagInfo, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
    """Messages in file order (= log time order for our recorder), optionally by topic; a
    plan of an older layout converted (module docstring)."""
    want = None if topics is None else set(topics)
    for path in info.files:
        end, footer, _ = _scan(path)
        for item in _iter_file(path, end, footer):
            if isinstance(item, Metadata):
                continue
            schema, ch, msg = item
            if want is None or ch.topic in want:
                data = msg.data
                if ch.topic in info.upgraded:
                    data = upgrade_plan(info.schemas[ch.topic], data)
                yield RawMessage(ch.topic, info.topics[ch.topic], msg.log_time, data)


def deserialize(raw: RawMessage) -> object:
    """The rclpy message of ``raw`` (BagError on an unknown type or bad CDR)."""
    from rclpy.serialization import deserialize_message

    try:
        cls = msg_class(raw.msgtype)
        return deserialize_message(raw.data, cls)
    except UnknownTypeError as exc:
        raise BagError(f"topic {raw.topic}: {exc}") from None
    except Exception as exc:  # rclpy raises a bare RuntimeError-like _rclpy.RCLError
        raise BagError(f"topic {raw.topic}: cannot deserialize {raw.msgtype}: {exc}") from None


def recover(folder: str | Path) -> BagInfo:
    """Close a killed/truncated bag in place: cut the incomplete tail, append DataEnd +
    Footer, rewrite ``metadata.yaml`` from the messages found. Returns the reopened bag."""
    folder = Path(folder)
    if not folder.is_dir():
        raise BagError(f"bag {folder} does not exist or is not a folder")
    meta = _metadata(folder)
    counts: dict[str, TopicCount] = {}
    for name in meta["files"]:
        path = folder / name
        if not path.is_file():
            raise BagError(f"{folder}: file {name} listed in metadata.yaml is missing")
        end, footer, _ = _scan(path)
        if not footer:
            with open(path, "r+b") as f:
                f.truncate(end)
                f.seek(end)
                f.write(TAIL)
                f.flush()
                os.fsync(f.fileno())
    for name in meta["files"]:
        path = folder / name
        end, footer, _ = _scan(path)
        for item in _iter_file(path, end, footer):
            if isinstance(item, Metadata):
                continue
            schema, ch, msg = item
            t = counts.setdefault(ch.topic, TopicCount(ch.topic, schema.name if schema else
                                                      meta["topics"].get(ch.topic, "")))
            t.count += 1
            t.first_ns = msg.log_time if t.first_ns is None else t.first_ns
            t.last_ns = msg.log_time
    for topic, msgtype in meta["topics"].items():
        counts.setdefault(topic, TopicCount(topic, msgtype))
    write_metadata(folder, meta["files"], list(counts.values()))
    return open_bag(folder)
