"""ROS 2 bags (rosbag2 folders, MCAP or SQLite storage, CDR) of Hydra's scene-graph updates, read and written
with ``rosbags`` (pure Python, no ROS install). Needs the ``[ros]`` extra.

Hydra-ROS publishes its graph as ``hydra_msgs/msg/DsgUpdate``: a ``std_msgs/Header``, the spark_dsg binary
graph in ``layer_contents``, the ids of deleted nodes and edges, ``full_update`` (the whole graph, or only
the nodes that changed) and a ``sequence_number``. The type is registered from its field list
(``DSG_UPDATE_DEFINITION``) beside the ROS 2 Jazzy types that rosbags ships (``visualization_msgs``,
``std_msgs``, ...).

Reading never stops at one bad message: a message that does not decode, a topic of another type, a bag cut
off while recording (an MCAP file without its end, read record by record with ``mcap`` up to the cut) are
each one warning naming the topic and the time, and the readable rest goes on.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning
from beliefscene.core.files import one_line

DSG_UPDATE = "hydra_msgs/msg/DsgUpdate"
DSG_UPDATE_DEFINITION = """std_msgs/Header header
uint8[] layer_contents
uint64[] deleted_nodes
uint64[] deleted_edges
bool full_update
int64 sequence_number
"""
"""The fields of Hydra-ROS's ``hydra_msgs/msg/DsgUpdate.msg``."""
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
STRING = "std_msgs/msg/String"
STORAGES = ("mcap", "sqlite3")
"""rosbag2 storage plugins written (``--storage``); both are read."""
BAG_VERSION = 8
"""rosbag2 metadata version written (8: read by ROS 2 Humble and later)."""

Warn = Callable[[str], None]


def _warn(message: str) -> None:
    warnings.warn(message, BeliefSceneWarning, stacklevel=3)


def rosbags_module() -> Any:
    """The ``rosbags`` package, or one clear error when the ``[ros]`` extra is not installed."""
    try:
        import rosbags.rosbag2
        import rosbags.typesys
    except ImportError:
        raise BeliefSceneError("ROS 2 bags need rosbags: pip install 'beliefscene[ros]'") from None
    return rosbags


@lru_cache(maxsize=1)
def typestore() -> Any:
    """rosbags' ROS 2 Jazzy type store with ``hydra_msgs/msg/DsgUpdate`` added."""
    rosbags = rosbags_module()
    store = rosbags.typesys.get_typestore(rosbags.typesys.Stores.ROS2_JAZZY)
    store.register(rosbags.typesys.get_types_from_msg(DSG_UPDATE_DEFINITION, DSG_UPDATE))
    return store


def where(topic: str, time_ns: int) -> str:
    """``/hydra/dsg at 12.345678901 s``: a message's topic and bag time (ns since the epoch, as seconds)."""
    return f"{topic} at {time_ns // 1_000_000_000}.{time_ns % 1_000_000_000:09d} s"


@dataclass(frozen=True)
class GraphMessage:
    """One decoded ``DsgUpdate``: its topic, bag time (ns), header stamp (sec, nanosec) and frame, the graph
    bytes and the update's flags."""

    topic: str
    time_ns: int
    stamp: tuple[int, int]
    frame_id: str
    contents: bytes
    full_update: bool
    deleted_nodes: tuple[int, ...]
    sequence: int


@dataclass(frozen=True)
class RawMessage:
    """One message as stored: topic, type name, bag time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    time_ns: int
    data: bytes


def _decode(raw: RawMessage) -> GraphMessage:
    message = typestore().deserialize_cdr(raw.data, DSG_UPDATE)
    stamp = (int(message.header.stamp.sec), int(message.header.stamp.nanosec))
    return GraphMessage(raw.topic, raw.time_ns, stamp, str(message.header.frame_id),
                        bytes(message.layer_contents), bool(message.full_update),
                        tuple(int(n) for n in message.deleted_nodes), int(message.sequence_number))  # fmt: skip


def read_graph_messages(path: str | Path, topics: Sequence[str] = (), warn: Warn = _warn) -> Iterator[GraphMessage]:
    """The ``DsgUpdate`` messages of a bag in time order (``topics``: only these; empty: every topic of that
    type). ``path``: a rosbag2 folder, or an MCAP file or a folder of them without ``metadata.yaml`` (a
    recording that was killed). A message that does not decode, a chosen topic of another type and a cut-off
    file each give one ``warn`` line naming topic and time; a bag that cannot be opened, or holds no graph
    topic, is one ``BeliefSceneError``."""
    path = Path(path)
    for raw in _raw_messages(path, topics, warn):
        try:
            yield _decode(raw)
        except Exception as error:  # rosbags raises struct.error, IndexError, UnicodeDecodeError, ...
            warn(f"{path}: {where(raw.topic, raw.time_ns)}: not a readable {DSG_UPDATE} ({_reason(error)}); skipped")


def _reason(error: BaseException) -> str:
    return one_line(f"{type(error).__name__}: {str(error).strip() or 'no details'}")


def _chosen(path: Path, types: dict[str, str], topics: Sequence[str], warn: Warn) -> set[str]:
    """The topics to read of ``types`` (topic -> type name): those asked for that carry ``DsgUpdate``."""
    if topics:
        for topic in topics:
            if topic not in types:
                warn(f"{path}: the bag has no topic {topic}")
            elif types[topic] != DSG_UPDATE:
                warn(f"{path}: {topic} carries {types[topic]}, not {DSG_UPDATE}; skipped")
    chosen = {t for t, kind in types.items() if kind == DSG_UPDATE and (not topics or t in topics)}
    if not chosen:
        listed = ", ".join(f"{t} ({kind})" for t, kind in sorted(types.items())[:8]) or "none"
        raise BeliefSceneError(f"no {DSG_UPDATE} topic to read (topics: {listed})", path)
    return chosen


def _raw_messages(path: Path, topics: Sequence[str], warn: Warn) -> Iterator[RawMessage]:
    if not path.exists():
        raise BeliefSceneError("not found", path)
    if path.is_dir() and (path / "metadata.yaml").is_file():
        yield from _rosbag2_messages(path, topics, warn)
        return
    files = [path] if path.is_file() else sorted(path.glob("*.mcap"))
    if not files or any(f.suffix.lower() != ".mcap" for f in files):
        raise BeliefSceneError("not a rosbag2 folder (no metadata.yaml) nor an MCAP file", path)
    for file in files:
        yield from _stream_mcap(file, topics, warn)


def _rosbag2_messages(path: Path, topics: Sequence[str], warn: Warn) -> Iterator[RawMessage]:
    """Messages through rosbags' reader; an MCAP bag it cannot open (cut off: no summary at its end) is
    read record by record instead."""
    rosbags = rosbags_module()
    reader = rosbags.rosbag2.Reader(path)
    try:
        reader.open()
    except Exception as error:  # ReaderError, and what a damaged file makes the storage raise
        mcaps = sorted(path.glob("*.mcap"))
        if not mcaps:
            raise BeliefSceneError(f"not a readable rosbag2 bag ({_reason(error)})", path) from None
        warn(f"{path}: the bag does not open as a whole ({_reason(error)}); its MCAP records are read one by one")
        for file in mcaps:
            yield from _stream_mcap(file, topics, warn)
        return
    last = ("", 0)
    try:
        types = {c.topic: c.msgtype for c in reader.connections}
        chosen = _chosen(path, types, topics, warn)
        connections = [c for c in reader.connections if c.topic in chosen]
        for connection, time_ns, data in reader.messages(connections=connections):
            last = (connection.topic, time_ns)
            yield RawMessage(connection.topic, connection.msgtype, time_ns, bytes(data))
    except BeliefSceneError:
        raise
    except Exception as error:  # a damaged page or chunk part-way through
        after = f"after {where(*last)}" if last[0] else "before its first message"
        warn(f"{path}: the bag is damaged {after} ({_reason(error)}); the messages before it are used")
    finally:
        reader.close()


MCAP_MAGIC = b"\x89MCAP0\r\n"
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x03, 0x04, 0x05, 0x06
"""MCAP record opcodes read here (mcap.dev/spec); the others are passed over."""


class _Cut(Exception):
    """The data ends inside a record."""


class _Bytes:
    """A cursor over bytes that raises ``_Cut`` where they end."""

    def __init__(self, data: bytes) -> None:
        self.data, self.at = data, 0

    def take(self, size: int) -> bytes:
        if self.at + size > len(self.data):
            raise _Cut
        self.at += size
        return self.data[self.at - size : self.at]

    def number(self, size: int) -> int:
        """An unsigned little-endian integer of ``size`` bytes."""
        return int.from_bytes(self.take(size), "little")

    def text(self) -> str:
        return self.take(self.number(4)).decode("utf-8", "replace")

    @property
    def left(self) -> int:
        return len(self.data) - self.at


def _unpack_chunk(body: _Bytes) -> bytes:
    """The records of a chunk, as many as its (maybe cut) data hold."""
    body.take(28)  # start and end time, uncompressed size and CRC
    compression = body.text()
    size = body.number(8)
    data = body.data[body.at : body.at + size]
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompressobj().decompress(data)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.LZ4FrameDecompressor().decompress(data)
    raise ValueError(f"unknown chunk compression {compression!r}")


def _mcap_records(data: bytes) -> Iterator[tuple[int, _Bytes]]:
    """(opcode, body) of every record of an MCAP file's bytes, chunks opened, up to where they are cut off
    (then ``_Cut``)."""
    stream = _Bytes(data)
    if stream.take(8) != MCAP_MAGIC:
        raise ValueError("not an MCAP file (no MCAP magic at its start)")
    while stream.left:
        opcode, length = stream.number(1), stream.number(8)
        cut = stream.left < length
        body = _Bytes(stream.take(min(length, stream.left)))
        if opcode == _CHUNK:
            inner = _Bytes(_unpack_chunk(body))
            while inner.left:
                inner_opcode, inner_length = inner.number(1), inner.number(8)
                yield inner_opcode, _Bytes(inner.take(inner_length))
        elif not cut:
            yield opcode, body
        if cut:
            raise _Cut


def _stream_mcap(file: Path, topics: Sequence[str], warn: Warn) -> Iterator[RawMessage]:
    """The messages of one MCAP file read front to back, record by record, up to where it is cut off or
    damaged (a warning); for a recording without its summary or ``metadata.yaml``."""
    try:
        data = file.read_bytes()
    except OSError as error:
        raise BeliefSceneError(f"cannot read: {error.strerror or error}", file) from None
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    last = ("", 0)
    try:
        for opcode, body in _mcap_records(data):
            if opcode == _SCHEMA:
                schema = body.number(2)
                schemas[schema] = body.text()
            elif opcode == _CHANNEL:
                channel, schema = body.number(2), body.number(2)
                topic = body.text()
                channels[channel] = (topic, schemas.get(schema, ""))
            elif opcode == _MESSAGE and (channel := body.number(2)) in channels:
                topic, kind = channels[channel]
                body.take(4)  # sequence
                time_ns = body.number(8)
                body.take(8)  # publish time
                if kind == DSG_UPDATE and (not topics or topic in topics):
                    last = (topic, time_ns)
                    yield RawMessage(topic, kind, time_ns, body.data[body.at :])
    except Exception as error:  # _Cut, a bad magic, a chunk that does not decompress, ...
        after = f"after {where(*last)}" if last[0] else "before its first graph message"
        why = "it ends inside a record" if isinstance(error, _Cut) else _reason(error)
        warn(f"{file}: the MCAP file is cut off or damaged {after} ({why}); the messages before it are used")
    if not last[0]:
        _chosen(file, dict(channels.values()), topics, warn)  # no graph message: says why, or raises


def header(stamp: tuple[int, int], frame_id: str) -> Any:
    """A ``std_msgs/Header``."""
    store = typestore()
    time = store.types["builtin_interfaces/msg/Time"](sec=stamp[0], nanosec=stamp[1])
    return store.types["std_msgs/msg/Header"](stamp=time, frame_id=frame_id)


def dsg_update(stamp: tuple[int, int], frame_id: str, contents: bytes, sequence: int) -> Any:
    """A full-graph ``hydra_msgs/msg/DsgUpdate`` holding ``contents`` (``graph.to_binary()``)."""
    import numpy as np

    empty = np.zeros(0, np.uint64)
    return typestore().types[DSG_UPDATE](header=header(stamp, frame_id),
                                         layer_contents=np.frombuffer(contents, np.uint8), deleted_nodes=empty,
                                         deleted_edges=empty, full_update=True, sequence_number=sequence)  # fmt: skip


def string_message(text: str) -> Any:
    """A ``std_msgs/msg/String``."""
    return typestore().types[STRING](data=text)


class BagWriter:
    """A rosbag2 folder being written (``with BagWriter(path, "mcap") as bag: bag.write(...)``); the folder
    must not exist yet. Each topic gets its connection the first time it is written."""

    def __init__(self, path: str | Path, storage: str = "mcap") -> None:
        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {', '.join(STORAGES)}, not {storage!r}")
        rosbags = rosbags_module()
        plugin = getattr(rosbags.rosbag2.StoragePlugin, storage.upper())
        self.path = Path(path)
        self._writer = rosbags.rosbag2.Writer(self.path, version=BAG_VERSION, storage_plugin=plugin)
        self._connections: dict[str, Any] = {}
        self.counts: dict[str, int] = {}

    def __enter__(self) -> BagWriter:
        try:
            self._writer.open()
        except Exception as error:
            raise BeliefSceneError(f"cannot write the bag ({_reason(error)})", self.path) from None
        return self

    def __exit__(self, *exc: object) -> None:
        self._writer.close()

    def write(self, topic: str, msgtype: str, time_ns: int, message: Any) -> None:
        """Serialise ``message`` (a rosbags message of ``msgtype``) and write it at bag time ``time_ns``."""
        store = typestore()
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=store)
        self._writer.write(self._connections[topic], time_ns, bytes(store.serialize_cdr(message, msgtype)))
        self.counts[topic] = self.counts.get(topic, 0) + 1
