"""Bag reading and writing with the project's own message types, without ROS installed.

Built on ``rosbags`` (rosbag2 in mcap or sqlite3, any metadata version 1-9, ROS 1 bags) with the
``mcap`` library as a second reader for mcap files that rosbags cannot open or read completely.
Never imports rclpy. See ``docs/bags.md`` for the formats, conventions and error behaviour.

Public API (summary):

- :func:`make_typestore` / :func:`project_typestore`: a rosbags ``Typestore`` (ROS 2 Jazzy) with
  ``seal_monitor_msgs`` registered from the ``.msg`` files (:func:`find_msg_dir`).
- :func:`write_scenario_bag`: a rosbag2 of a :class:`~seal_monitor.bags.scenario.Scenario`.
- :class:`BagSource`: opens one or several bags, :meth:`BagSource.describe` lists what they hold,
  :meth:`BagSource.messages` iterates decoded messages merged in receive-time order.
- :class:`ResultBagWriter`: writes an analysis result bag (mcap).
- :func:`read_recorded_qos`, :func:`read_scenario`, :func:`qualify_topic`.
- Errors: :class:`BagError` and its subclasses; a command catches :class:`BagError` and prints
  ``str(err)``.
"""

from __future__ import annotations

import heapq
import io
import json
import os
import re
import shutil
import struct
import sys
import tempfile
import zlib
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path, PurePath
from typing import Any, NamedTuple

import numpy as np
import yaml
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2 import Reader as Reader2
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .scenario import Scenario, generate_blocks

if sys.version_info >= (3, 14):  # pragma: no cover
    from compression import zstd
else:
    from backports import zstd

__all__ = [
    "ALARM_STATE",
    "ANGLE_TOPIC",
    "AXIAL_TOPIC",
    "CLOCK",
    "DIAGNOSTIC_ARRAY",
    "GAP_PREDICTION",
    "SCENARIO_KEY",
    "SEAL_ALARM",
    "WAVEFORM",
    "BagCorrupt",
    "BagDescription",
    "BagError",
    "BagExists",
    "BagInfo",
    "BagMessage",
    "BagNotFound",
    "BagSource",
    "BagTopicMissing",
    "BagTypeMismatch",
    "BagUnsupported",
    "BagWriteError",
    "LostData",
    "MessageDefinitionsNotFound",
    "QosProfile",
    "ResultBagWriter",
    "TopicInfo",
    "WriteResult",
    "build_message",
    "find_msg_dir",
    "make_typestore",
    "project_typestore",
    "qualify_topic",
    "read_recorded_qos",
    "read_scenario",
    "stamp_to_ns",
    "write_scenario_bag",
]

MSG_PACKAGE = "seal_monitor_msgs"
WAVEFORM = "seal_monitor_msgs/msg/Waveform"
GAP_PREDICTION = "seal_monitor_msgs/msg/GapPrediction"
SEAL_ALARM = "seal_monitor_msgs/msg/SealAlarm"
ALARM_STATE = "seal_monitor_msgs/msg/AlarmState"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
CLOCK = "rosgraph_msgs/msg/Clock"

#: Short names accepted wherever a message type is asked for.
TYPE_ALIASES: dict[str, str] = {
    "Waveform": WAVEFORM,
    "GapPrediction": GAP_PREDICTION,
    "SealAlarm": SEAL_ALARM,
    "AlarmState": ALARM_STATE,
    "DiagnosticArray": DIAGNOSTIC_ARRAY,
    "Clock": CLOCK,
}

#: Relative topic names of the node's inputs (a bag records them fully qualified).
AXIAL_TOPIC = "rotor/axial_displacement"
ANGLE_TOPIC = "rotor/angle"
DEFAULT_FRAME_IDS = {"axial": "axial_probe", "angle": "angle_probe"}

#: rosbag2 ``custom_data`` key holding the scenario (JSON of ``Scenario.to_dict()``).
SCENARIO_KEY = "seal_monitor.scenario"
TOPICS_KEY = "seal_monitor.topics"
GENERATOR_KEY = "seal_monitor.generator"

#: Default transport latency added to a block's last-sample time for its receive timestamp.
DEFAULT_LATENCY_S = 0.0005

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_SQLITE_MAGIC = b"SQLite format 3\x00"
_ROS1_MAGIC = b"#ROSBAG V2.0"


# ------------------------------------------------------------------------------------------------
# Errors
# ------------------------------------------------------------------------------------------------
class BagError(Exception):
    """Base of every bag problem; ``str(err)`` is a complete sentence for a person."""

    def __init__(self, message: str, *, path: str | os.PathLike[str] | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.path = None if path is None else str(path)

    def __str__(self) -> str:
        return self.message


class BagNotFound(BagError):
    """The path does not exist."""


class BagUnsupported(BagError):
    """The path exists but is not a bag in a format this module reads."""


class MessageDefinitionsNotFound(BagError):
    """The ``seal_monitor_msgs`` .msg files could not be found."""


class BagWriteError(BagError):
    """Writing a bag failed."""


class BagExists(BagWriteError):
    """The output path exists and overwriting was not asked for (or it is not a bag)."""


@dataclass(frozen=True)
class LostData:
    """A part of a bag that could not be read.

    ``start_ns``/``end_ns`` bound the receive times of what was lost where known (``None``: not
    known, e.g. ``end_ns`` of a truncated file: to its end); ``messages`` is how many were lost
    where known.
    """

    bag: str
    file: str
    reason: str
    start_ns: int | None = None
    end_ns: int | None = None
    messages: int | None = None
    topics: tuple[str, ...] = ()

    def describe(self, t0_ns: int | None = None) -> str:
        """One line for people; times relative to ``t0_ns`` when given."""

        def fmt(ns: int | None) -> str:
            if ns is None:
                return "?"
            if t0_ns is not None:
                return f"{(ns - t0_ns) / 1e9:.3f} s"
            return f"{ns / 1e9:.6f}"

        span = ""
        if self.start_ns is not None or self.end_ns is not None:
            end = "end of file" if self.end_ns is None else fmt(self.end_ns)
            span = f" from {fmt(self.start_ns)} to {end}"
        count = "" if self.messages is None else f", {self.messages} message(s) lost"
        topics = f" on {', '.join(self.topics)}" if self.topics else ""
        return f"{self.file}: {self.reason}{span}{count}{topics}"


class BagCorrupt(BagError):
    """Part of a bag (or all of it) could not be read.

    Attributes: ``messages_read`` (messages delivered before this was raised), ``last_good_ns``
    (receive time of the last message delivered, ``None`` when none was), ``lost`` (what was lost,
    :class:`LostData`), ``expected_messages`` (what the bag's metadata announces, if it does).
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | os.PathLike[str] | None = None,
        messages_read: int = 0,
        last_good_ns: int | None = None,
        lost: Sequence[LostData] = (),
        expected_messages: int | None = None,
    ) -> None:
        super().__init__(message, path=path)
        self.messages_read = messages_read
        self.last_good_ns = last_good_ns
        self.lost = tuple(lost)
        self.expected_messages = expected_messages

    @property
    def last_good_time_ns(self) -> int | None:
        """Alias of ``last_good_ns``."""
        return self.last_good_ns


class BagTopicMissing(BagError):
    """A topic asked for is not in the bag(s); ``available`` maps what is there to its type."""

    def __init__(
        self,
        message: str,
        *,
        missing: Sequence[str] = (),
        available: Mapping[str, str] | None = None,
        path: str | None = None,
    ) -> None:
        super().__init__(message, path=path)
        self.missing = tuple(missing)
        self.available = dict(available or {})


class BagTypeMismatch(BagError):
    """A topic carries another message type (or another definition of it) than expected."""

    def __init__(
        self, message: str, *, topic: str, expected: str, found: str, path: str | None = None
    ) -> None:
        super().__init__(message, path=path)
        self.topic = topic
        self.expected = expected
        self.found = found


# ------------------------------------------------------------------------------------------------
# Types
# ------------------------------------------------------------------------------------------------
def find_msg_dir() -> Path:
    """The folder holding ``Waveform.msg`` etc.

    The source tree's ``<repo>/msg/`` (found relative to this file) first, then the installed
    interface package's ``<sys.prefix>/share/seal_monitor_msgs/msg/``.
    """
    candidates = [
        Path(__file__).resolve().parents[2] / "msg",
        Path(sys.prefix) / "share" / MSG_PACKAGE / "msg",
    ]
    for cand in candidates:
        if (cand / "Waveform.msg").is_file():
            return cand
    looked = ", ".join(str(c) for c in candidates)
    msg = (
        f"cannot find the {MSG_PACKAGE} message definitions (Waveform.msg, ...): looked in "
        f"{looked}. Run from the source tree or install the interface package."
    )
    raise MessageDefinitionsNotFound(msg)


@lru_cache(maxsize=1)
def _project_types() -> dict[str, Any]:
    msg_dir = find_msg_dir()
    typs: dict[str, Any] = {}
    for path in sorted(msg_dir.glob("*.msg")):
        typs.update(
            get_types_from_msg(path.read_text(encoding="utf-8"), f"{MSG_PACKAGE}/msg/{path.stem}")
        )
    return typs


def make_typestore() -> Typestore:
    """A new ROS 2 Jazzy typestore with the ``seal_monitor_msgs`` messages registered.

    It also holds ``std_msgs``, ``builtin_interfaces``, ``diagnostic_msgs`` and
    ``rosgraph_msgs/msg/Clock``.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(_project_types())
    return store


@lru_cache(maxsize=1)
def project_typestore() -> Typestore:
    """A shared instance of :func:`make_typestore` (do not register more types in it)."""
    return make_typestore()


def _full_type(msgtype: str) -> str:
    return TYPE_ALIASES.get(msgtype, msgtype)


def stamp_to_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` (``sec``, ``nanosec``) to integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _ns_to_time(store: Typestore, ns: int) -> Any:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)


def _dtype(basetype: str) -> np.dtype:
    return np.dtype({"bool": "bool_", "char": "uint8", "byte": "uint8"}.get(basetype, basetype))


def _default_value(store: Typestore, desc: tuple[Any, Any]) -> Any:
    nodetype, detail = desc
    kind = int(getattr(nodetype, "value", nodetype))
    if kind == 1:  # BASE
        base = detail[0]
        if base == "string":
            return ""
        if base == "bool":
            return False
        return 0.0 if base.startswith("float") else 0
    if kind == 2:  # NAME
        return build_message(store, detail, {})
    sub, length = detail
    if kind == 3:  # ARRAY
        if int(getattr(sub[0], "value", sub[0])) == 1 and sub[1][0] != "string":
            return np.zeros(length, dtype=_dtype(sub[1][0]))
        return [_default_value(store, sub) for _ in range(length)]
    # SEQUENCE
    if int(getattr(sub[0], "value", sub[0])) == 1 and sub[1][0] != "string":
        return np.zeros(0, dtype=_dtype(sub[1][0]))
    return []


def _convert(store: Typestore, desc: tuple[Any, Any], value: Any, where: str) -> Any:
    nodetype, detail = desc
    kind = int(getattr(nodetype, "value", nodetype))
    if kind == 1:
        if detail[0] in ("byte", "char", "uint8") and isinstance(value, (bytes, bytearray)):
            if len(value) != 1:
                msg = f"{where}: expected one byte, got {value!r}"
                raise ValueError(msg)
            return value[0]
        return value
    if kind == 2:
        if detail == "builtin_interfaces/msg/Time" and isinstance(value, (int, np.integer)):
            return _ns_to_time(store, int(value))
        if detail == "builtin_interfaces/msg/Time" and isinstance(value, float):
            return _ns_to_time(store, round(value * 1e9))
        return build_message(store, detail, value, _where=where)
    sub, _length = detail
    if int(getattr(sub[0], "value", sub[0])) == 1 and sub[1][0] != "string":
        return np.ascontiguousarray(value, dtype=_dtype(sub[1][0]))
    return [_convert(store, sub, item, f"{where}[{idx}]") for idx, item in enumerate(value)]


def build_message(store: Typestore, msgtype: str, value: Any = None, *, _where: str = "") -> Any:
    """A message object of ``msgtype`` from a plain value.

    ``value`` may be a message object already (returned as is), ``None`` or a mapping of field
    names to values (missing fields get ROS defaults: zero, empty, false). Nested messages may be
    mappings too; ``builtin_interfaces/msg/Time`` fields also take integer nanoseconds or float
    seconds; numeric arrays take any sequence or ndarray. Unknown field names raise
    :class:`ValueError`.
    """
    msgtype = _full_type(msgtype)
    if msgtype not in store.fielddefs:
        msg = f"unknown message type {msgtype!r}"
        raise ValueError(msg)
    cls = store.types[msgtype]
    if value is not None and not isinstance(value, Mapping):
        if getattr(value, "__msgtype__", None) == msgtype or hasattr(value, "__dataclass_fields__"):
            return value
        got = type(value).__name__
        msg = f"{_where or msgtype}: expected a mapping or a {msgtype} message, got {got}"
        raise ValueError(msg)
    data = dict(value or {})
    _consts, fields = store.fielddefs[msgtype]
    names = [name for name, _ in fields]
    unknown = sorted(set(data) - set(names))
    if unknown:
        msg = (
            f"{_where or msgtype}: unknown field(s) {', '.join(unknown)} "
            f"(fields: {', '.join(names)})"
        )
        raise ValueError(msg)
    kwargs = {}
    for name, desc in fields:
        where = f"{_where}.{name}" if _where else name
        if name in data:
            kwargs[name] = _convert(store, desc, data[name], where)
        else:
            kwargs[name] = _default_value(store, desc)
    return cls(**kwargs)


# ------------------------------------------------------------------------------------------------
# QoS
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class QosProfile:
    """An offered QoS profile as recorded in a bag, free of rosbags/rclpy types.

    Policy values are lower-case names (``reliable``/``best_effort``, ``volatile``/
    ``transient_local``, ``keep_last``/``keep_all``, ``automatic``, ``system_default``,
    ``unknown``). Durations are in ns as recorded; 0 means the default, and rosbag2 records
    "infinite" as a huge value (e.g. 2147483647 s + 4294967295 ns).
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    @classmethod
    def from_rosbags(cls, qos: Qos) -> QosProfile:
        """From a ``rosbags.interfaces.Qos``."""

        def dur(t: QosTime) -> int:
            return int(t.sec) * 1_000_000_000 + int(t.nsec)

        return cls(
            history=qos.history.name.lower(),
            depth=int(qos.depth),
            reliability=qos.reliability.name.lower(),
            durability=qos.durability.name.lower(),
            deadline_ns=dur(qos.deadline),
            lifespan_ns=dur(qos.lifespan),
            liveliness=qos.liveliness.name.lower(),
            liveliness_lease_duration_ns=dur(qos.liveliness_lease_duration),
            avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
        )

    def to_rosbags(self) -> Qos:
        """As a ``rosbags.interfaces.Qos`` (for ``Writer.add_connection``)."""

        def dur(ns: int) -> QosTime:
            sec, nsec = divmod(int(ns), 1_000_000_000)
            return QosTime(sec, nsec)

        return Qos(
            QosHistory[self.history.upper()],
            int(self.depth),
            QosReliability[self.reliability.upper()],
            QosDurability[self.durability.upper()],
            dur(self.deadline_ns),
            dur(self.lifespan_ns),
            QosLiveliness[self.liveliness.upper()],
            dur(self.liveliness_lease_duration_ns),
            bool(self.avoid_ros_namespace_conventions),
        )


def read_recorded_qos(connection: Any) -> list[QosProfile]:
    """The offered QoS profiles recorded for a topic (empty when the bag recorded none).

    ``connection`` is a :class:`TopicInfo` (from :class:`BagSource`), or a rosbags
    ``Connection`` (rosbag2: its ``ext.offered_qos_profiles``; ROS 1: a latched connection gives
    one reliable transient-local profile).
    """
    if isinstance(connection, TopicInfo):
        return list(connection.qos)
    ext = getattr(connection, "ext", None)
    profiles = getattr(ext, "offered_qos_profiles", None)
    if profiles is not None:
        return [QosProfile.from_rosbags(q) for q in profiles]
    latching = getattr(ext, "latching", None)
    if latching is not None:
        return [
            QosProfile(
                durability="transient_local" if latching else "volatile",
                depth=1 if latching else 10,
            )
        ]
    return []


def _default_qos(msgtype: str, depth: int = 100) -> QosProfile:
    if msgtype == ALARM_STATE:
        return QosProfile(depth=1, durability="transient_local")
    return QosProfile(depth=depth)


# ------------------------------------------------------------------------------------------------
# Topic names
# ------------------------------------------------------------------------------------------------
_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def qualify_topic(name: str, namespace: str = "") -> str:
    """Fully qualified topic name: ``rotor/angle`` in namespace ``pump1`` is ``/pump1/rotor/angle``.

    An absolute name (leading ``/``) is returned as is. Raises :class:`ValueError` on names ROS
    refuses.
    """
    if not name:
        msg = "empty topic name"
        raise ValueError(msg)
    if name.startswith("/"):
        full = name
    else:
        ns = namespace.strip("/")
        full = f"/{ns}/{name}" if ns else f"/{name}"
    tokens = full.strip("/").split("/")
    if full.endswith("/") or any(not _TOKEN.match(tok) for tok in tokens):
        msg = f"invalid topic name {full!r} (tokens of letters, digits and _ separated by /)"
        raise ValueError(msg)
    return full


def _match_topic(requested: str, available: Sequence[str]) -> list[str]:
    if requested in available:
        return [requested]
    if not requested.startswith("/") and f"/{requested}" in available:
        return [f"/{requested}"]
    if not requested.startswith("/"):
        return sorted(t for t in available if t.endswith(f"/{requested}"))
    return []


# ------------------------------------------------------------------------------------------------
# Writing
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class WriteResult:
    """What :func:`write_scenario_bag` wrote."""

    path: Path
    storage: str
    compression: str
    topics: tuple[str, ...]
    messages: int
    samples_per_channel: int
    start_ns: int
    end_ns: int
    size_bytes: int

    def summary(self) -> str:
        """One line for people."""
        return (
            f"wrote {self.path} ({self.storage}, {self.compression or 'uncompressed'}): "
            f"{', '.join(self.topics)}; {self.messages} messages, "
            f"{self.samples_per_channel} samples per channel, "
            f"{(self.end_ns - self.start_ns) / 1e9:.3f} s of receive time, "
            f"{self.size_bytes / 1e6:.2f} MB"
        )


def _looks_like_bag(path: Path) -> bool:
    if path.is_file():
        return path.suffix in {".mcap", ".db3", ".bag"}
    if not path.is_dir():
        return False
    entries = list(path.iterdir())
    if not entries:
        return True
    if (path / "metadata.yaml").is_file():
        return True
    bag_suffixes = (".mcap", ".db3", ".zstd", ".yaml")
    return all(e.is_file() and e.name.endswith(bag_suffixes) for e in entries)


def _remove_bag(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path)
    else:
        path.unlink()


def _compression_mode(storage: str, compression: str | None, mode: str | None) -> CompressionMode:
    if compression in (None, "", "none"):
        return CompressionMode.NONE
    if compression != "zstd":
        msg = f"unsupported compression {compression!r} (use 'zstd' or None)"
        raise ValueError(msg)
    if mode is None:
        mode = "storage" if storage == "mcap" else "message"
    modes = {
        "storage": CompressionMode.STORAGE,
        "message": CompressionMode.MESSAGE,
        "file": CompressionMode.FILE,
    }
    if mode not in modes:
        msg = f"unsupported compression mode {mode!r} (storage, message or file)"
        raise ValueError(msg)
    if mode == "storage" and storage != "mcap":
        msg = "storage-side (chunk) compression needs mcap storage"
        raise ValueError(msg)
    return modes[mode]


def _compression_label(mode: CompressionMode) -> str:
    return {
        CompressionMode.NONE: "",
        CompressionMode.STORAGE: "zstd mcap chunks",
        CompressionMode.MESSAGE: "zstd per message",
        CompressionMode.FILE: "zstd file",
    }[mode]


def _storage_plugin(storage: str) -> StoragePlugin:
    plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
    if storage not in plugins:
        msg = f"unsupported storage {storage!r} (use 'mcap' or 'sqlite3')"
        raise ValueError(msg)
    return plugins[storage]


def _add_mcap_chunk_crcs(path: Path) -> None:
    """Fill in the chunk CRCs that rosbags leaves at 0, so readers can detect corrupt chunks.

    rosbags' mcap writer writes ``uncompressed_crc = 0`` ("not computed"); the mcap library,
    rosbags and Foxglove verify a non-zero CRC. The CRC sits at a fixed offset inside each Chunk
    record, found through the summary's chunk indexes; nothing else in the file changes.
    """
    from mcap.reader import make_reader  # noqa: PLC0415

    with path.open("r+b") as f:
        summary = make_reader(f).get_summary()
        if summary is None:
            return
        for index in summary.chunk_indexes:
            f.seek(index.chunk_start_offset)
            record = f.read(index.chunk_length)
            if record[0] != 0x06:
                msg = f"{path}: no chunk record at offset {index.chunk_start_offset}"
                raise BagWriteError(msg, path=path)
            body = memoryview(record)[9:]
            _start, _end, usize, _crc = struct.unpack_from("<QQQI", body, 0)
            (clen,) = struct.unpack_from("<I", body, 28)
            compression = bytes(body[32 : 32 + clen]).decode()
            (dlen,) = struct.unpack_from("<Q", body, 32 + clen)
            data = bytes(body[40 + clen : 40 + clen + dlen])
            if compression == "zstd":
                data = zstd.decompress(data)
            elif compression not in ("", "none"):
                continue
            if len(data) != usize:
                msg = f"{path}: chunk at offset {index.chunk_start_offset} has the wrong size"
                raise BagWriteError(msg, path=path)
            f.seek(index.chunk_start_offset + 9 + 24)
            f.write(struct.pack("<I", zlib.crc32(data)))


class _StagedBag:
    """Write a bag next to its destination and move it into place on success."""

    def __init__(self, path: str | os.PathLike[str], overwrite: bool) -> None:
        self.path = Path(path)
        if self.path.exists():
            if not overwrite:
                msg = f"{self.path} exists already (overwrite it with --force)"
                raise BagExists(msg, path=self.path)
            if not _looks_like_bag(self.path):
                msg = f"{self.path} exists and is not a bag: refusing to overwrite it"
                raise BagExists(msg, path=self.path)
        parent = self.path.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            msg = f"cannot write {self.path}: cannot create folder {parent} ({err.strerror or err})"
            raise BagWriteError(msg, path=self.path) from None
        self.overwrite = overwrite
        self.stage = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.partial-", dir=parent))
        self.target = self.stage / self.path.name

    def commit(self) -> None:
        if self.path.exists():
            _remove_bag(self.path)
        self.target.replace(self.path)
        shutil.rmtree(self.stage, ignore_errors=True)

    def abort(self) -> None:
        shutil.rmtree(self.stage, ignore_errors=True)


def _open_writer(path: Path, storage: str, mode: CompressionMode) -> Writer:
    writer = Writer(path, version=9, storage_plugin=_storage_plugin(storage))
    if mode != CompressionMode.NONE:
        writer.set_compression(mode, CompressionFormat.ZSTD)
    return writer


def _finish_mcap(path: Path, storage: str, mode: CompressionMode) -> None:
    if storage == "mcap" and mode != CompressionMode.FILE:
        for file in sorted(path.glob("*.mcap")):
            _add_mcap_chunk_crcs(file)


def _dir_size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def write_scenario_bag(
    path: str | os.PathLike[str],
    scenario: Scenario,
    *,
    storage: str = "mcap",
    compression: str | None = "zstd",
    compression_mode: str | None = None,
    namespace: str = "",
    topics: Mapping[str, str | None] | None = None,
    frame_ids: Mapping[str, str] | None = None,
    latency_s: float = DEFAULT_LATENCY_S,
    qos_depth: int = 100,
    overwrite: bool = False,
    typestore: Typestore | None = None,
) -> WriteResult:
    """Write ``scenario`` as a rosbag2 directory of ``Waveform`` blocks.

    - Topics: ``topics['axial']`` (default ``rotor/axial_displacement``) and ``topics['angle']``
      (default ``rotor/angle``), qualified with ``namespace``; a ``None`` value leaves that channel
      out.
    - Each message: ``header.stamp`` = time of the block's first sample, ``frame_id`` = probe id
      (``frame_ids``, default ``axial_probe``/``angle_probe``); receive timestamp = time of its
      last sample + ``latency_s``.
    - ``storage`` ``mcap`` (default) or ``sqlite3``; ``compression`` ``"zstd"`` (default) or
      ``None``. ``compression_mode`` ``None`` picks zstd mcap chunk compression for mcap (read by
      rosbag2, Foxglove, PlotJuggler, the mcap library) and per-message zstd for sqlite3 (read by
      rosbag2 and rosbags); ``"message"``/``"file"`` force rosbag2's other modes.
    - Offered QoS recorded per topic: reliable, volatile, keep-last ``qos_depth``.
    - The scenario goes into the bag's ``custom_data`` under :data:`SCENARIO_KEY` (metadata.yaml,
      and the copy of the metadata inside the storage file); :func:`read_scenario` reads it back.
    - Written in a hidden folder next to ``path`` and moved into place when complete; an existing
      ``path`` raises :class:`BagExists` unless ``overwrite`` (and it looks like a bag).
    """
    store = typestore or project_typestore()
    mode = _compression_mode(storage, compression, compression_mode)
    _storage_plugin(storage)
    names = {"axial": AXIAL_TOPIC, "angle": ANGLE_TOPIC}
    if topics is not None:
        unknown = set(topics) - set(names)
        if unknown:
            msg = f"unknown channel(s) {sorted(unknown)} in topics (use 'axial' and 'angle')"
            raise ValueError(msg)
        names.update(topics)
    channels = {k: qualify_topic(v, namespace) for k, v in names.items() if v}
    if not channels:
        msg = "no channel to write (both topics are None)"
        raise ValueError(msg)
    if len(set(channels.values())) != len(channels):
        msg = f"the two channels need different topics, got {channels}"
        raise ValueError(msg)
    frames = dict(DEFAULT_FRAME_IDS)
    frames.update(frame_ids or {})
    if latency_s < 0 or not np.isfinite(latency_s):
        msg = f"latency_s must be >= 0, got {latency_s!r}"
        raise ValueError(msg)
    latency_ns = round(latency_s * 1e9)

    wave_cls = store.types[WAVEFORM]
    header_cls = store.types["std_msgs/msg/Header"]
    time_cls = store.types["builtin_interfaces/msg/Time"]
    qos = [_default_qos(WAVEFORM, qos_depth).to_rosbags()]

    staged = _StagedBag(path, overwrite)
    messages = 0
    start_ns = end_ns = 0
    try:
        writer = _open_writer(staged.target, storage, mode)
        writer.set_custom_data(SCENARIO_KEY, scenario.to_json())
        writer.set_custom_data(TOPICS_KEY, json.dumps(channels))
        writer.set_custom_data(GENERATOR_KEY, "seal-monitor simulate")
        with writer:
            conns = {
                key: writer.add_connection(
                    topic, WAVEFORM, typestore=store, offered_qos_profiles=qos
                )
                for key, topic in channels.items()
            }
            first = 0
            for block in generate_blocks(scenario):
                n = len(block.z0_m)
                stamp = scenario.sample_time_ns(first)
                recv = scenario.sample_time_ns(first + n - 1) + latency_ns
                sec, nsec = divmod(stamp, 1_000_000_000)
                for key, conn in conns.items():
                    samples = block.z0_m if key == "axial" else block.a0_rad
                    msg = wave_cls(
                        header=header_cls(
                            stamp=time_cls(sec=sec, nanosec=nsec), frame_id=frames[key]
                        ),
                        sample_rate_hz=float(scenario.sample_rate_hz),
                        samples=samples,
                    )
                    writer.write(conn, recv, store.serialize_cdr(msg, WAVEFORM))
                    messages += 1
                if first == 0:
                    start_ns = recv
                end_ns = recv
                first += n
        _finish_mcap(staged.target, storage, mode)
        size = _dir_size(staged.target)
        staged.commit()
    except BaseException as err:
        staged.abort()
        if not isinstance(err, Exception) or isinstance(err, (BagError, ValueError)):
            raise
        msg = f"writing {path} failed: {err}"
        raise BagWriteError(msg, path=path) from err
    return WriteResult(
        path=Path(path),
        storage=storage,
        compression=_compression_label(mode),
        topics=tuple(channels.values()),
        messages=messages,
        samples_per_channel=scenario.n_samples,
        start_ns=start_ns,
        end_ns=end_ns,
        size_bytes=size,
    )


class ResultBagWriter:
    """Write analysis results (and copies of inputs) to a rosbag2 in mcap storage.

    ::

        with ResultBagWriter("out/result") as out:
            gap = {"header": {"stamp": t_ns}, "gap_min_m": 1e-6}
            out.write("/seal/gap", gap, msgtype="GapPrediction")
            out.write("/rotor/axial_displacement", bag_message)      # a BagMessage: copied
            out.write_waveform("/rotor/angle", t_ns, "angle_probe", 20000.0, samples)

    A topic is registered on first use with its type (``msgtype``: full name or alias such as
    ``"SealAlarm"``; optional when the value is a message object or a :class:`BagMessage`) and
    default QoS (reliable, volatile; ``AlarmState`` transient-local depth 1) unless
    :meth:`add_topic` set them. The receive timestamp defaults to the message's
    ``header.stamp``. zstd chunk compression by default; chunk CRCs filled in.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        compression: str | None = "zstd",
        overwrite: bool = False,
        custom_data: Mapping[str, str] | None = None,
        typestore: Typestore | None = None,
    ) -> None:
        self.path = Path(path)
        self.store = typestore or project_typestore()
        self._mode = _compression_mode("mcap", compression, None)
        self._staged = _StagedBag(self.path, overwrite)
        try:
            self._writer = _open_writer(self._staged.target, "mcap", self._mode)
            for key, value in (custom_data or {}).items():
                self._writer.set_custom_data(key, value)
            self._writer.open()
        except BaseException:
            self._staged.abort()
            raise
        self._conns: dict[str, tuple[Any, str]] = {}
        self.counts: Counter[str] = Counter()
        self._closed = False

    def add_topic(
        self, topic: str, msgtype: str, *, qos: QosProfile | Sequence[QosProfile] | None = None
    ) -> None:
        """Register ``topic`` with its type and offered QoS (before its first message)."""
        topic = qualify_topic(topic)
        msgtype = _full_type(msgtype)
        if msgtype not in self.store.fielddefs:
            msg = f"unknown message type {msgtype!r}"
            raise ValueError(msg)
        if topic in self._conns:
            if self._conns[topic][1] != msgtype:
                msg = f"topic {topic} is already registered with type {self._conns[topic][1]}"
                raise ValueError(msg)
            return
        if qos is None:
            profiles = [_default_qos(msgtype)]
        elif isinstance(qos, QosProfile):
            profiles = [qos]
        else:
            profiles = list(qos)
        conn = self._writer.add_connection(
            topic,
            msgtype,
            typestore=self.store,
            offered_qos_profiles=[p.to_rosbags() for p in profiles],
        )
        self._conns[topic] = (conn, msgtype)

    def write(
        self, topic: str, value: Any, *, msgtype: str | None = None, log_time_ns: int | None = None
    ) -> None:
        """Write one message: a :class:`BagMessage`, a message object or a mapping of fields."""
        if self._closed:
            msg = "ResultBagWriter is closed"
            raise BagWriteError(msg, path=self.path)
        topic = qualify_topic(topic)
        raw = None
        if isinstance(value, BagMessage):
            msgtype = msgtype or value.msgtype
            if log_time_ns is None:
                log_time_ns = value.log_time_ns
            if (
                value.serialization == "cdr"
                and value.raw is not None
                and _full_type(msgtype) == value.msgtype
            ):
                raw = value.raw
            value = value.msg
        if msgtype is None:
            msgtype = (
                self._conns[topic][1]
                if topic in self._conns
                else getattr(value, "__msgtype__", None)
            )
        if msgtype is None:
            msg = f"write({topic!r}): give msgtype= for a plain value"
            raise ValueError(msg)
        msgtype = _full_type(msgtype)
        if topic not in self._conns:
            self.add_topic(topic, msgtype)
        conn, registered = self._conns[topic]
        if registered != msgtype:
            msg = f"topic {topic} has type {registered}, not {msgtype}"
            raise ValueError(msg)
        if raw is None:
            message = build_message(self.store, msgtype, value)
            raw = self.store.serialize_cdr(message, msgtype)
            if log_time_ns is None:
                header = getattr(message, "header", None)
                if header is None:
                    msg = f"write({topic!r}): {msgtype} has no header; give log_time_ns="
                    raise ValueError(msg)
                log_time_ns = stamp_to_ns(header.stamp)
        self._writer.write(conn, int(log_time_ns), raw)
        self.counts[topic] += 1

    def write_waveform(
        self,
        topic: str,
        stamp_ns: int,
        frame_id: str,
        sample_rate_hz: float,
        samples: Any,
        *,
        log_time_ns: int | None = None,
    ) -> None:
        """Write one ``Waveform`` block (``log_time_ns`` defaults to the stamp)."""
        self.write(
            topic,
            {
                "header": {"stamp": int(stamp_ns), "frame_id": frame_id},
                "sample_rate_hz": float(sample_rate_hz),
                "samples": np.asarray(samples, dtype=np.float64),
            },
            msgtype=WAVEFORM,
            log_time_ns=stamp_ns if log_time_ns is None else log_time_ns,
        )

    def close(self) -> None:
        """Finish the bag and move it into place."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.close()
            _finish_mcap(self._staged.target, "mcap", self._mode)
            self._staged.commit()
        except BaseException as err:
            self._staged.abort()
            if not isinstance(err, Exception) or isinstance(err, BagError):
                raise
            msg = f"writing {self.path} failed: {err}"
            raise BagWriteError(msg, path=self.path) from err

    def abort(self) -> None:
        """Discard the bag."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.abort()
        finally:
            self._staged.abort()

    def __enter__(self) -> ResultBagWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


# ------------------------------------------------------------------------------------------------
# Reading: per-file readers
# ------------------------------------------------------------------------------------------------
@dataclass
class _Conn:
    """One topic (with one type) as a storage file holds it."""

    topic: str
    msgtype: str
    defformat: str  # 'msg', 'idl', 'ros1' or '' (no definition stored)
    msgdef: str
    digest: str
    count: int | None
    qos: tuple[QosProfile, ...]
    serialization: str  # 'cdr', 'ros1' or another encoding (not decodable here)

    @property
    def key(self) -> tuple[str, str]:
        return (self.topic, self.msgtype)


Raw = tuple[int, str, str, Any]  # (receive time ns, topic, msgtype, raw bytes)


def _msgdef_format(fmt: Any) -> str:
    name = getattr(fmt, "name", str(fmt)).lower()
    return {"msg": "msg", "idl": "idl"}.get(name, "")


class _StorageFile:
    """What the per-file readers share; each sets ``bag``, ``display`` and ``message_zstd``."""

    bag: str
    display: str
    message_zstd: bool

    def _decompress(self, data: bytes, ts: int, topic: str, lost: list[LostData]) -> bytes | None:
        """The message as serialised: ``data`` unpacked where the bag compresses each message;
        ``None`` (and the message counted in ``lost``) where it cannot be."""
        if not self.message_zstd:
            return data
        try:
            return zstd.decompress(data)
        except Exception as err:  # noqa: BLE001 - any decompression failure is a loss
            lost.append(
                LostData(
                    self.bag,
                    self.display,
                    f"message cannot be decompressed ({err})",
                    ts,
                    ts,
                    1,
                    (topic,),
                )
            )
            return None


class _RosbagsFile(_StorageFile):
    """One storage file (or a ROS 1 bag) read with rosbags."""

    reader_name = "rosbags"

    def __init__(
        self, path: Path, display: str, bag: str, storage: str, message_zstd: bool
    ) -> None:
        self.path = path
        self.display = display
        self.bag = bag
        self.storage = storage
        self.message_zstd = message_zstd
        self.notes: list[str] = []
        self.reader: Any = None
        self.conns: list[_Conn] = []
        self._rb: dict[tuple[str, str], list[Any]] = {}

    def open(self) -> None:
        self.reader = Reader1(self.path) if self.storage == "ros1" else Reader2(self.path)
        self.reader.open()
        merged: dict[tuple[str, str], _Conn] = {}
        for c in self.reader.connections:
            if self.storage == "ros1":
                defformat, qos, ser = (
                    ("ros1" if c.msgdef.data else ""),
                    tuple(read_recorded_qos(c)),
                    "ros1",
                )
            else:
                defformat = _msgdef_format(c.msgdef.format) if c.msgdef.data.strip() else ""
                qos = tuple(read_recorded_qos(c))
                ser = c.ext.serialization_format
            key = (c.topic, c.msgtype)
            self._rb.setdefault(key, []).append(c)
            if key in merged:
                old = merged[key]
                old.count = (old.count or 0) + c.msgcount
                continue
            merged[key] = _Conn(
                c.topic,
                c.msgtype,
                defformat,
                c.msgdef.data if defformat else "",
                c.digest or "",
                c.msgcount,
                qos,
                ser,
            )
        self.conns = list(merged.values())

    def close(self) -> None:
        if self.reader is not None:
            try:
                self.reader.close()
            except Exception:  # noqa: BLE001 - closing a broken file must not hide the real error
                pass
            self.reader = None

    def messages(
        self, keys: set[tuple[str, str]], start: int | None, stop: int | None, lost: list[LostData]
    ) -> Iterator[Raw]:
        conns = [c for key in keys for c in self._rb.get(key, [])]
        if not conns:
            return
        expected = sum(c.msgcount for c in conns)
        seen = 0
        last_ts: int | None = None
        at_last: Counter[tuple[str, str]] = Counter()
        try:
            for conn, ts, raw in self.reader.messages(conns, start=start, stop=stop):
                if ts != last_ts:
                    last_ts = ts
                    at_last.clear()
                at_last[(conn.topic, conn.msgtype)] += 1
                seen += 1
                raw = self._decompress(raw, ts, conn.topic, lost)
                if raw is not None:
                    yield ts, conn.topic, conn.msgtype, raw
        except Exception as err:  # noqa: BLE001 - a reader error mid-file: recover what we can
            if self.storage == "mcap":
                self.notes.append(
                    f"rosbags stopped reading after {seen} messages ({err}); "
                    "the mcap library read the rest"
                )
                lib = _McapLibFile(self.path, self.display, self.bag, self.message_zstd)
                try:
                    lib.open()
                except Exception as err2:  # noqa: BLE001
                    lost.append(
                        LostData(
                            self.bag,
                            self.display,
                            f"unreadable after {seen} messages: {err}; {err2}",
                            last_ts,
                            None,
                            max(expected - seen, 0) or None,
                        )
                    )
                    return
                try:
                    yield from lib.messages(keys, start, stop, lost, resume=(last_ts, at_last))
                finally:
                    lib.close()
            else:
                lost.append(
                    LostData(
                        self.bag,
                        self.display,
                        f"read error after {seen} messages: {err}",
                        last_ts,
                        None,
                        (expected - seen) if expected > seen else None,
                        tuple(sorted({c.topic for c in conns})),
                    )
                )
            return
        if seen == 0 and expected > 0 and start is None and stop is None:
            if self.storage == "mcap":
                self.notes.append(
                    f"rosbags yielded none of the {expected} messages; read with the mcap library"
                )
                lib = _McapLibFile(self.path, self.display, self.bag, self.message_zstd)
                try:
                    lib.open()
                    yield from lib.messages(keys, start, stop, lost)
                finally:
                    lib.close()
            else:
                lost.append(
                    LostData(
                        self.bag,
                        self.display,
                        f"none of the {expected} messages listed could be read",
                        None,
                        None,
                        expected,
                    )
                )


def _chunk_message_count(f: Any, index: Any, size: int) -> tuple[int | None, tuple[int, ...]]:
    """Messages in a chunk, from its message index records (None if unreadable)."""
    from mcap.records import MessageIndex  # noqa: PLC0415
    from mcap.stream_reader import StreamReader  # noqa: PLC0415

    total = 0
    channels = tuple(index.message_index_offsets)
    try:
        for offset in index.message_index_offsets.values():
            f.seek(offset)
            record = next(StreamReader(f, skip_magic=True, record_size_limit=size).records)
            if not isinstance(record, MessageIndex):
                return None, channels
            total += len(record.records)
    except Exception:  # noqa: BLE001 - the count is informative only
        return None, channels
    return total, channels


class _McapLibFile(_StorageFile):
    """One mcap file read with the ``mcap`` library, chunk by chunk, skipping corrupt parts."""

    reader_name = "mcap"

    def __init__(self, path: Path, display: str, bag: str, message_zstd: bool = False) -> None:
        self.path = path
        self.display = display
        self.bag = bag
        self.message_zstd = message_zstd
        self.notes: list[str] = []
        self.conns: list[_Conn] = []
        self.summary: Any = None
        self.size = 0
        self._channels: dict[int, tuple[str, str]] = {}
        self._f: Any = None

    def open(self) -> None:
        from mcap.reader import make_reader  # noqa: PLC0415

        self.size = self.path.stat().st_size
        self._f = self.path.open("rb")
        try:
            reader = make_reader(self._f)
            try:
                summary = reader.get_summary()
            except Exception as err:  # noqa: BLE001 - no usable summary: scan the file
                self.notes.append(
                    "no readable summary or footer at the end of the file (truncated?; "
                    f"{type(err).__name__}): the file was scanned"
                )
                summary = None
            if summary is not None and summary.chunk_indexes:
                self.summary = summary
                counts = summary.statistics.channel_message_counts if summary.statistics else {}
                schemas, channels = summary.schemas, summary.channels
                self._set_conns(schemas, channels, counts)
            else:
                self._scan()
        except BaseException:
            self.close()
            raise

    def _set_conns(
        self,
        schemas: Mapping[int, Any],
        channels: Mapping[int, Any],
        counts: Mapping[int, int] | None,
    ) -> None:
        merged: dict[tuple[str, str], _Conn] = {}
        for cid, ch in channels.items():
            schema = schemas.get(ch.schema_id)
            msgtype = schema.name if schema is not None else ""
            enc = schema.encoding if schema is not None else ""
            text = schema.data.decode("utf-8", "replace") if schema is not None else ""
            defformat = (
                {"ros2msg": "msg", "ros2idl": "idl", "omgidl": "idl"}.get(enc, "")
                if text.strip()
                else ""
            )
            qos: tuple[QosProfile, ...] = ()
            if "offered_qos_profiles" in ch.metadata:
                try:
                    qos = tuple(
                        QosProfile.from_rosbags(q)
                        for q in parse_qos(ch.metadata["offered_qos_profiles"])
                    )
                except Exception:  # noqa: BLE001 - QoS is informative
                    qos = ()
            key = (ch.topic, msgtype)
            self._channels[cid] = key
            count = None if counts is None else counts.get(cid, 0)
            if key in merged:
                if merged[key].count is not None and count is not None:
                    merged[key].count += count
                continue
            merged[key] = _Conn(
                ch.topic,
                msgtype,
                defformat,
                text if defformat else "",
                "",
                count,
                qos,
                ch.message_encoding,
            )
        self.conns = list(merged.values())

    def _scan(self) -> None:
        """Find schemas, channels and message counts by reading the file through."""
        schemas: dict[int, Any] = {}
        channels: dict[int, Any] = {}
        counts: Counter[int] = Counter()
        notes_before = len(self.notes)
        for kind, rec in self._records(note_problems=True):
            if kind == "schema":
                schemas[rec.id] = rec
            elif kind == "channel":
                channels[rec.id] = rec
            elif kind == "message":
                counts[rec.channel_id] += 1
        if not channels and len(self.notes) > notes_before:
            raise ValueError(self.notes[-1])
        self._set_conns(schemas, channels, counts)

    def _records(
        self,
        *,
        note_problems: bool = False,
        lost: list[LostData] | None = None,
        last: list[int | None] | None = None,
    ) -> Iterator[tuple[str, Any]]:
        """Records of the data section in file order; chunks broken up, corrupt ones skipped."""
        from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema  # noqa: PLC0415
        from mcap.stream_reader import StreamReader, breakup_chunk  # noqa: PLC0415

        def problem(reason: str, start_ns: int | None, end_ns: int | None) -> None:
            if note_problems:
                self.notes.append(reason)
            if lost is not None:
                lost.append(LostData(self.bag, self.display, reason, start_ns, end_ns, None))

        f = self._f
        f.seek(0)
        reader = StreamReader(f, emit_chunks=True, record_size_limit=max(self.size, 1))
        records = reader.records
        while True:
            try:
                rec = next(records)
            except StopIteration:
                return
            except Exception as err:  # noqa: BLE001 - end of the readable part
                if f.tell() >= self.size:
                    reason = f"file ends in the middle of a record at byte {self.size} (truncated)"
                else:
                    detail = f"{type(err).__name__}: {err}" if str(err) else type(err).__name__
                    reason = f"unreadable record at byte {f.tell()} of {self.size} ({detail})"
                problem(reason, last[0] if last else None, None)
                return
            if isinstance(rec, (DataEnd, Footer)):
                return
            if isinstance(rec, Schema):
                yield "schema", rec
            elif isinstance(rec, Channel):
                yield "channel", rec
            elif isinstance(rec, Message):
                yield "message", rec
            elif isinstance(rec, Chunk):
                try:
                    inner = breakup_chunk(rec, validate_crc=True)
                except Exception as err:  # noqa: BLE001 - a corrupt chunk: skip it
                    reason = f"corrupt chunk ({type(err).__name__}: {err})"
                    problem(reason, rec.message_start_time, rec.message_end_time)
                    continue
                msgs = []
                for sub in inner:
                    if isinstance(sub, Schema):
                        yield "schema", sub
                    elif isinstance(sub, Channel):
                        yield "channel", sub
                    elif isinstance(sub, Message):
                        msgs.append(sub)
                msgs.sort(key=lambda m: m.log_time)
                for m in msgs:
                    yield "message", m

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None

    def messages(
        self,
        keys: set[tuple[str, str]],
        start: int | None,
        stop: int | None,
        lost: list[LostData],
        resume: tuple[int | None, Counter[tuple[str, str]]] | None = None,
    ) -> Iterator[Raw]:
        wanted = {cid for cid, key in self._channels.items() if key in keys}
        if not wanted and self.summary is not None:
            return
        skip_before, skip_at = resume if resume else (None, Counter())
        skip_at = Counter(skip_at)

        def accept(ts: int, key: tuple[str, str]) -> bool:
            if start is not None and ts < start:
                return False
            if stop is not None and ts >= stop:
                return False
            if skip_before is not None:
                if ts < skip_before:
                    return False
                if ts == skip_before and skip_at[key] > 0:
                    skip_at[key] -= 1
                    return False
            return True

        if self.summary is not None:
            yield from self._messages_indexed(wanted, accept, start, stop, skip_before, lost)
        else:
            yield from self._messages_stream(keys, accept, lost)

    def _messages_stream(
        self,
        keys: set[tuple[str, str]],
        accept: Callable[[int, tuple[str, str]], bool],
        lost: list[LostData],
    ) -> Iterator[Raw]:
        channels: dict[int, tuple[str, str]] = {}
        schemas: dict[int, Any] = {}
        last: list[int | None] = [None]
        for kind, rec in self._records(lost=lost, last=last):
            if kind == "schema":
                schemas[rec.id] = rec
            elif kind == "channel":
                schema = schemas.get(rec.schema_id)
                channels[rec.id] = (rec.topic, schema.name if schema is not None else "")
            else:
                key = channels.get(rec.channel_id)
                if key is None or key not in keys or not accept(rec.log_time, key):
                    continue
                last[0] = rec.log_time
                data = self._decompress(rec.data, rec.log_time, key[0], lost)
                if data is not None:
                    yield rec.log_time, key[0], key[1], data

    def _messages_indexed(
        self,
        wanted: set[int],
        accept: Callable[[int, tuple[str, str]], bool],
        start: int | None,
        stop: int | None,
        skip_before: int | None,
        lost: list[LostData],
    ) -> Iterator[Raw]:
        from mcap.data_stream import ReadDataStream  # noqa: PLC0415
        from mcap.records import Chunk, Message  # noqa: PLC0415
        from mcap.stream_reader import breakup_chunk  # noqa: PLC0415

        f = self._f
        lower = max(x for x in (start, skip_before, 0) if x is not None)
        chunks = [
            ci
            for ci in self.summary.chunk_indexes
            if ci.message_end_time >= lower
            and (stop is None or ci.message_start_time < stop)
            and (not ci.message_index_offsets or wanted & set(ci.message_index_offsets))
        ]
        chunks.sort(key=lambda ci: (ci.message_start_time, ci.chunk_start_offset))
        heap: list[tuple[int, int, int, int, bytes]] = []
        pos = 0
        while pos < len(chunks) or heap:
            while pos < len(chunks) and (not heap or chunks[pos].message_start_time <= heap[0][0]):
                ci = chunks[pos]
                pos += 1
                try:
                    if ci.chunk_start_offset + ci.chunk_length > self.size:
                        msg = "chunk extends past the end of the file"
                        raise ValueError(msg)
                    f.seek(ci.chunk_start_offset)
                    record = f.read(ci.chunk_length)
                    if not record or record[0] != 0x06:
                        msg = "no chunk record at its indexed offset"
                        raise ValueError(msg)
                    chunk = Chunk.read(ReadDataStream(io.BytesIO(record[9:])))
                    inner = breakup_chunk(chunk, validate_crc=True)
                except Exception as err:  # noqa: BLE001 - a corrupt chunk: skip it, report it
                    count, cids = _chunk_message_count(f, ci, self.size)
                    topics = tuple(
                        sorted({self._channels[c][0] for c in cids if c in self._channels})
                    )
                    lost.append(
                        LostData(
                            self.bag,
                            self.display,
                            f"corrupt chunk at byte {ci.chunk_start_offset} "
                            f"({type(err).__name__}: {err})",
                            ci.message_start_time,
                            ci.message_end_time,
                            count,
                            topics,
                        )
                    )
                    continue
                for idx, rec in enumerate(inner):
                    if isinstance(rec, Message) and rec.channel_id in wanted:
                        key = self._channels[rec.channel_id]
                        if accept(rec.log_time, key):
                            heapq.heappush(
                                heap,
                                (
                                    rec.log_time,
                                    ci.chunk_start_offset,
                                    idx,
                                    rec.channel_id,
                                    rec.data,
                                ),
                            )
            if heap:
                ts, _off, _idx, cid, data = heapq.heappop(heap)
                key = self._channels[cid]
                out = self._decompress(data, ts, key[0], lost)
                if out is not None:
                    yield ts, key[0], key[1], out


def _varint(buf: bytes, pos: int) -> tuple[int, int]:
    value = 0
    for i in range(9):
        byte = buf[pos + i]
        if i == 8:
            return (value << 8) | byte, pos + 9
        value = (value << 7) | (byte & 0x7F)
        if byte < 0x80:
            return value, pos + i + 1
    raise AssertionError  # pragma: no cover


_INT_SIZES = {1: 1, 2: 2, 3: 3, 4: 4, 5: 6, 6: 8}


def _scan_message_rows(data: bytes) -> Iterator[tuple[int, int, int, bytes]]:
    """Rows ``(id, topic_id, timestamp, data)`` of a rosbag2 ``messages`` table, found by reading
    every intact table-leaf page of an SQLite file directly (its b-tree may be unreachable)."""
    (page_size,) = struct.unpack_from(">H", data, 16)
    page_size = 65536 if page_size == 1 else page_size
    usable = page_size - data[20]
    max_local = usable - 35
    n_pages = len(data) // page_size
    for page in range(1, n_pages + 1):
        base = (page - 1) * page_size
        hdr = base + (100 if page == 1 else 0)
        if data[hdr] != 13:
            continue
        (n_cells,) = struct.unpack_from(">H", data, hdr + 3)
        for i in range(n_cells):
            try:
                (cell,) = struct.unpack_from(">H", data, hdr + 8 + 2 * i)
                pos = base + cell
                size, pos = _varint(data, pos)
                rowid, pos = _varint(data, pos)
                if size > max_local:
                    min_local = (usable - 12) * 32 // 255 - 23
                    local = min_local + (size - min_local) % (usable - 4)
                    local = local if local <= max_local else min_local
                    parts = [data[pos : pos + local]]
                    (nxt,) = struct.unpack_from(">I", data, pos + local)
                    remaining = size - local
                    while remaining > 0 and 0 < nxt <= n_pages:
                        start = (nxt - 1) * page_size
                        (nxt,) = struct.unpack_from(">I", data, start)
                        take = min(remaining, usable - 4)
                        parts.append(data[start + 4 : start + 4 + take])
                        remaining -= take
                    if remaining > 0:
                        continue
                    payload = b"".join(parts)
                else:
                    payload = data[pos : pos + size]
                hlen, q = _varint(payload, 0)
                types = []
                while q < hlen:
                    t, q = _varint(payload, q)
                    types.append(t)
                ints = (0, 8, 9, *_INT_SIZES)
                if len(types) != 4 or any(t not in ints for t in types[:3]):
                    continue
                if types[3] < 12 or types[3] % 2:
                    continue
                values = []
                for t in types[:3]:
                    if t in (0, 8, 9):  # NULL, the constants 0 and 1
                        values.append(1 if t == 9 else 0)
                        continue
                    n = _INT_SIZES[t]
                    values.append(int.from_bytes(payload[q : q + n], "big", signed=True))
                    q += n
                blob = payload[q : q + (types[3] - 12) // 2]
                if len(blob) != (types[3] - 12) // 2:
                    continue
                yield rowid, values[1], values[2], blob
            except (IndexError, struct.error, ValueError):
                continue


class _SqliteSalvageFile(_StorageFile):
    """A damaged or truncated rosbag2 sqlite3 file: read the rows that can still be read.

    A truncated file is copied with its header's page count set to the pages present (SQLite
    refuses the file otherwise); rows are read in storage (insertion) order, skipping damaged
    pages by probing for the next readable row id.
    """

    reader_name = "sqlite3-salvage"

    def __init__(
        self, path: Path, display: str, bag: str, message_zstd: bool, tmp: Callable[[], Path]
    ) -> None:
        self.path = path
        self.display = display
        self.bag = bag
        self.message_zstd = message_zstd
        self._tmp = tmp
        self.notes: list[str] = []
        self.conns: list[_Conn] = []
        self._topics: dict[int, tuple[str, str]] = {}
        self._con: Any = None

    def open(self) -> None:
        import sqlite3  # noqa: PLC0415

        data = self.path.read_bytes()
        if not data.startswith(_SQLITE_MAGIC) or len(data) < 100:
            msg = "not an SQLite database"
            raise ValueError(msg)
        (page_size,) = struct.unpack_from(">H", data, 16)
        page_size = 65536 if page_size == 1 else page_size
        pages = len(data) // page_size
        copy = self._tmp() / self.path.name
        fixed = bytearray(data[: pages * page_size])
        struct.pack_into(">I", fixed, 28, pages)
        copy.write_bytes(bytes(fixed))
        self.path = copy
        self._con = sqlite3.connect(f"file:{copy}?immutable=1", uri=True)
        cols = {row[1] for row in self._con.execute("PRAGMA table_info(topics)")}
        qos_col = ", offered_qos_profiles" if "offered_qos_profiles" in cols else ""
        rows = self._con.execute(
            f"SELECT id, name, type, serialization_format{qos_col} FROM topics"
        ).fetchall()
        defs: dict[str, tuple[str, str]] = {}
        try:
            for name, enc, text in self._con.execute(
                "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
            ):
                defs[name] = ({"ros2msg": "msg", "ros2idl": "idl"}.get(enc, ""), text or "")
        except sqlite3.DatabaseError:
            pass
        for row in rows:
            tid, name, msgtype, ser = row[:4]
            try:
                qos = (
                    tuple(QosProfile.from_rosbags(q) for q in parse_qos(row[4])) if qos_col else ()
                )
            except Exception:  # noqa: BLE001 - QoS is informative
                qos = ()
            fmt, text = defs.get(msgtype, ("", ""))
            self._topics[tid] = (name, msgtype)
            conn = _Conn(name, msgtype, fmt if text.strip() else "", text, "", None, qos, ser)
            self.conns.append(conn)
        self.notes.append("message counts unknown; rows are read in storage order")

    def close(self) -> None:
        if self._con is not None:
            self._con.close()
            self._con = None

    def _scan_pages(
        self,
        wanted: set[int],
        start: int | None,
        stop: int | None,
        lost: list[LostData],
        err: Exception,
    ) -> Iterator[Raw]:
        """The table's b-tree is unreachable: take the rows from the intact pages."""
        reason = (
            f"the messages table cannot be walked ({err}); rows recovered from the intact "
            "pages of the file, the others are lost"
        )
        lost.append(LostData(self.bag, self.display, reason))
        self.notes.append("rows recovered by scanning the file's pages")
        for _rid, tid, ts, data in _scan_message_rows(self.path.read_bytes()):
            if tid not in wanted:
                continue
            if (start is not None and ts < start) or (stop is not None and ts >= stop):
                continue
            name, msgtype = self._topics[tid]
            data = self._decompress(data, ts, name, lost)
            if data is not None:
                yield ts, name, msgtype, data

    def messages(
        self,
        keys: set[tuple[str, str]],
        start: int | None,
        stop: int | None,
        lost: list[LostData],
    ) -> Iterator[Raw]:
        import sqlite3  # noqa: PLC0415

        wanted = {tid for tid, key in self._topics.items() if key in keys}
        if not wanted:
            return
        query = "SELECT id, topic_id, timestamp, data FROM messages WHERE id >= ? ORDER BY id"
        try:
            self._con.execute(query + " LIMIT 1", (0,)).fetchall()
        except sqlite3.DatabaseError as err:
            yield from self._scan_pages(wanted, start, stop, lost, err)
            return
        pos = 0
        last_ts: int | None = None
        open_loss: int | None = None
        while True:
            try:
                for rid, tid, ts, data in self._con.execute(query, (pos,)):
                    pos = rid + 1
                    if open_loss is not None:
                        x = lost[open_loss]
                        lost[open_loss] = LostData(
                            x.bag, x.file, x.reason, x.start_ns, ts, x.messages, x.topics
                        )
                        open_loss = None
                    if tid not in wanted:
                        continue
                    if (start is not None and ts < start) or (stop is not None and ts >= stop):
                        continue
                    last_ts = ts
                    name, msgtype = self._topics[tid]
                    data = self._decompress(data, ts, name, lost)
                    if data is not None:
                        yield ts, name, msgtype, data
                return
            except sqlite3.DatabaseError as err:
                resumed = None
                step = 1
                while step <= 2**24:
                    try:
                        row = self._con.execute(
                            "SELECT id FROM messages WHERE id >= ? ORDER BY id LIMIT 1",
                            (pos + step,),
                        ).fetchone()
                    except sqlite3.DatabaseError:
                        step *= 2
                        continue
                    resumed = row[0] if row else None
                    break
                lost.append(
                    LostData(
                        self.bag,
                        self.display,
                        f"damaged or missing database pages ({err})",
                        last_ts,
                        None,
                        None if resumed is None else resumed - pos,
                    )
                )
                if resumed is None:
                    return
                open_loss = len(lost) - 1
                pos = resumed


# ------------------------------------------------------------------------------------------------
# Reading: bags
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TopicInfo:
    """A topic of one or several bags."""

    name: str
    msgtype: str
    count: int | None
    qos: tuple[QosProfile, ...] = ()
    serialization: str = "cdr"
    bags: tuple[str, ...] = ()
    has_definition: bool = False
    msgtypes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "type": self.msgtype,
            "count": self.count,
            "serialization": self.serialization,
            "definition_stored": self.has_definition,
            "qos": [vars(q) for q in self.qos],
            "bags": list(self.bags),
        }


@dataclass(frozen=True)
class BagInfo:
    """One bag as opened."""

    path: str
    format: str  # 'rosbag2', 'mcap file', 'sqlite3 file', 'ros1'
    storage: str  # 'mcap', 'sqlite3', 'ros1'
    files: tuple[str, ...]
    metadata_version: int | None
    compression: str
    ros_distro: str | None
    start_ns: int | None
    end_ns: int | None
    message_count: int | None
    custom_data: Mapping[str, str]
    readers: tuple[str, ...]
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["files"] = list(self.files)
        out["readers"] = list(self.readers)
        out["notes"] = list(self.notes)
        out["custom_data"] = dict(self.custom_data)
        return out


@dataclass(frozen=True)
class BagDescription:
    """What :meth:`BagSource.describe` found: bags, topics, known problems."""

    bags: tuple[BagInfo, ...]
    topics: tuple[TopicInfo, ...]
    start_ns: int | None
    end_ns: int | None
    message_count: int | None
    lost: tuple[LostData, ...] = ()
    scenario: Scenario | None = None

    def waveform_topics(self) -> list[str]:
        return [t.name for t in self.topics if WAVEFORM in (t.msgtypes or (t.msgtype,))]

    def to_dict(self) -> dict[str, Any]:
        return {
            "bags": [b.to_dict() for b in self.bags],
            "topics": [t.to_dict() for t in self.topics],
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "message_count": self.message_count,
            "lost": [vars(x) | {"topics": list(x.topics)} for x in self.lost],
            "scenario": None if self.scenario is None else self.scenario.to_dict(),
            "waveform_topics": self.waveform_topics(),
        }

    def format(self) -> str:
        """Multi-line text for people (as ``ros2 bag info`` prints)."""
        lines = []
        for bag in self.bags:
            files = f"{len(bag.files)} file(s)" if len(bag.files) != 1 else bag.files[0]
            version = f", metadata v{bag.metadata_version}" if bag.metadata_version else ""
            comp = f", {bag.compression}" if bag.compression else ""
            lines.append(
                f"bag {bag.path}: {bag.format} ({bag.storage}{version}{comp}), {files}, "
                f"read with {'/'.join(sorted(set(bag.readers))) or '-'}"
            )
            lines.extend(f"  note: {n}" for n in bag.notes)
        if self.start_ns is not None and self.end_ns is not None:
            lines.append(
                f"duration: {(self.end_ns - self.start_ns) / 1e9:.3f} s, "
                f"from {self.start_ns / 1e9:.6f} (epoch s)"
            )
        lines.append(f"messages: {'?' if self.message_count is None else self.message_count}")
        lines.append("topics:")
        width = max((len(t.name) for t in self.topics), default=0)
        for t in self.topics:
            count = "?" if t.count is None else str(t.count)
            extra = (
                "" if t.has_definition or t.serialization != "cdr" else " (no stored definition)"
            )
            lines.append(f"  {t.name:<{width}}  {t.msgtype}  {count} msgs{extra}")
        if not self.topics:
            lines.append("  (none)")
        wave = self.waveform_topics()
        if wave:
            lines.append(f"Waveform topics (analysable): {', '.join(wave)}")
        else:
            lines.append(f"no {WAVEFORM} topics: nothing the seal twin can analyse")
        if self.scenario is not None:
            lines.append(f"scenario: {self.scenario.summary()}")
        for x in self.lost:
            lines.append(f"LOST: {x.describe(self.start_ns)}")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.format()


class BagMessage(NamedTuple):
    """One message from :meth:`BagSource.messages`.

    ``log_time_ns``: receive timestamp recorded in the bag. ``msg``: the decoded message
    (``None`` with ``decode=False``), a rosbags message object with attribute access; numeric
    arrays are numpy arrays (``Waveform.samples``: float64, read-only view). ``raw``: serialized
    bytes (CDR, or ROS 1 serialization when ``serialization == 'ros1'``). ``bag``: the bag path as
    given.
    """

    topic: str
    msgtype: str
    log_time_ns: int
    msg: Any
    raw: Any
    bag: str
    serialization: str = "cdr"


def _sniff(path: Path) -> str | None:
    try:
        with path.open("rb") as f:
            head = f.read(16)
    except OSError:
        return None
    if head.startswith(_MCAP_MAGIC):
        return "mcap"
    if head.startswith(_SQLITE_MAGIC):
        return "sqlite3"
    if head.startswith(_ROS1_MAGIC):
        return "ros1"
    if head.startswith(b"\x28\xb5\x2f\xfd"):
        return "zstd"
    return None


_SUFFIX_STORAGE = {".mcap": "mcap", ".db3": "sqlite3", ".bag": "ros1"}


class _Bag:
    """One bag as the user named it: a rosbag2 directory, a storage file or a ROS 1 bag."""

    def __init__(self, path: Path, tmp: Callable[[], Path]) -> None:
        self.path = path
        self.display = str(path)
        self._tmp = tmp
        self.files: list[Any] = []
        self.lost: list[LostData] = []
        self.notes: list[str] = []
        self.meta_topics: dict[tuple[str, str], _Conn] = {}
        self.meta_version: int | None = None
        self.storage = ""
        self.format = ""
        self.compression = ""
        self.ros_distro: str | None = None
        self.custom: dict[str, str] = {}
        self.meta_start: int | None = None
        self.meta_end: int | None = None
        self.meta_count: int | None = None
        self.file_names: list[str] = []

    # -- opening ---------------------------------------------------------------------------------
    def open(self) -> None:
        path = self.path
        if not path.exists():
            msg = f"bag not found: {path}"
            raise BagNotFound(msg, path=path)
        if path.is_dir():
            self._open_dir()
        else:
            self._open_single()
        if not self.files:
            reasons = "; ".join(x.reason for x in self.lost) or "no readable storage file"
            msg = f"cannot read bag {path}: {reasons}"
            raise BagCorrupt(msg, path=path, lost=self.lost, expected_messages=self.meta_count)

    def _open_dir(self) -> None:
        meta = self.path / "metadata.yaml"
        self.format = "rosbag2"
        message_zstd = False
        file_zstd = False
        if meta.is_file():
            info = self._read_metadata(meta)
            storage = str(info.get("storage_identifier", ""))
            if storage not in ("mcap", "sqlite3"):
                msg = f"{self.path}: storage plugin {storage!r} is not supported (mcap or sqlite3)"
                raise BagUnsupported(msg, path=self.path)
            self.storage = storage
            comp_mode = str(info.get("compression_mode") or "").lower()
            comp_fmt = str(info.get("compression_format") or "").lower()
            if comp_mode and comp_mode != "none":
                if comp_fmt != "zstd":
                    msg = (
                        f"{self.path}: compression format {comp_fmt!r} is not supported (zstd only)"
                    )
                    raise BagUnsupported(msg, path=self.path)
                message_zstd = comp_mode == "message"
                file_zstd = comp_mode == "file"
                self.compression = f"zstd {comp_mode}"
            names = [PurePath(str(x)).name for x in info.get("relative_file_paths") or []]
            files = [self.path / n for n in names]
        else:
            self.notes.append(
                "no metadata.yaml (recording not closed cleanly?): storage files read directly"
            )
            files = sorted(
                p
                for p in self.path.iterdir()
                if p.is_file() and p.name.endswith((".mcap", ".db3", ".mcap.zstd", ".db3.zstd"))
            )
            if not files:
                msg = (
                    f"{self.path} is not a rosbag2 directory: no metadata.yaml and no .mcap "
                    "or .db3 file in it"
                )
                raise BagUnsupported(msg, path=self.path)
            kinds = {"mcap" if ".mcap" in p.name else "sqlite3" for p in files}
            self.storage = "/".join(sorted(kinds))
            file_zstd = any(p.suffix == ".zstd" for p in files)
        for file in files:
            self.file_names.append(file.name)
            if not file.exists():
                count = None
                self.lost.append(
                    LostData(self.display, file.name, "storage file is missing", None, None, count)
                )
                continue
            storage = "mcap" if ".mcap" in file.name else "sqlite3"
            if not meta.is_file() and file.suffix != ".zstd":
                message_zstd = _message_compressed(file, storage)
            self._open_file(
                file,
                storage,
                message_zstd=message_zstd,
                file_zstd=file_zstd or file.suffix == ".zstd",
            )

    def _read_metadata(self, meta: Path) -> Mapping[str, Any]:
        try:
            doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
            info = doc["rosbag2_bagfile_information"]
        except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
            msg = f"{meta}: cannot read the bag's metadata ({type(err).__name__}: {err})"
            raise BagCorrupt(msg, path=self.path) from None
        if not isinstance(info, Mapping):
            msg = f"{meta}: invalid bag metadata"
            raise BagCorrupt(msg, path=self.path)
        self.meta_version = info.get("version")
        self.ros_distro = info.get("ros_distro")
        self.custom = {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}
        try:
            count = int(info.get("message_count"))
            start = int(info["starting_time"]["nanoseconds_since_epoch"])
            duration = int(info["duration"]["nanoseconds"])
            self.meta_count = count
            if count:
                self.meta_start, self.meta_end = start, start + duration
        except (KeyError, TypeError, ValueError):
            pass
        for entry in info.get("topics_with_message_count") or []:
            try:
                tm = entry["topic_metadata"]
                qos_text = tm.get("offered_qos_profiles") or []
                try:
                    qos = tuple(QosProfile.from_rosbags(q) for q in parse_qos(qos_text))
                except Exception:  # noqa: BLE001 - QoS is informative
                    qos = ()
                conn = _Conn(
                    str(tm["name"]),
                    str(tm["type"]),
                    "",
                    "",
                    str(tm.get("type_description_hash") or ""),
                    int(entry.get("message_count", 0)),
                    qos,
                    str(tm.get("serialization_format") or "cdr"),
                )
            except (KeyError, TypeError, ValueError):
                continue
            if conn.key in self.meta_topics:
                old = self.meta_topics[conn.key]
                old.count = (old.count or 0) + (conn.count or 0)
            else:
                self.meta_topics[conn.key] = conn
        return info

    def _open_single(self) -> None:
        path = self.path
        kind = _SUFFIX_STORAGE.get(path.suffix) or _sniff(path)
        file_zstd = False
        if path.suffix == ".zstd" or kind == "zstd":
            file_zstd = True
            inner = path.name[: -len(".zstd")] if path.suffix == ".zstd" else path.name
            kind = _SUFFIX_STORAGE.get(PurePath(inner).suffix)
            if kind is None:
                msg = (
                    f"{path}: a zstd-compressed file, but not of a known bag storage "
                    "(.mcap.zstd or .db3.zstd)"
                )
                raise BagUnsupported(msg, path=path)
        if kind is None:
            msg = (
                f"{path} is not a bag: expected a rosbag2 directory, an .mcap or .db3 file "
                "or a ROS 1 .bag"
            )
            raise BagUnsupported(msg, path=path)
        self.storage = kind
        self.format = {"mcap": "mcap file", "sqlite3": "sqlite3 file", "ros1": "ROS 1 bag"}[kind]
        if file_zstd:
            self.compression = "zstd file"
        self.file_names.append(path.name)
        message_zstd = not file_zstd and kind != "ros1" and _message_compressed(path, kind)
        if message_zstd:
            self.compression = "zstd message"
        self._open_file(path, kind, message_zstd=message_zstd, file_zstd=file_zstd)

    def _open_file(self, file: Path, storage: str, *, message_zstd: bool, file_zstd: bool) -> None:
        readable = file
        if file_zstd:
            readable = self._tmp() / (
                file.name[: -len(".zstd")] if file.name.endswith(".zstd") else file.name
            )
            try:
                with (
                    file.open("rb") as src,
                    zstd.open(src, "rb") as zin,
                    readable.open("wb") as out,
                ):
                    shutil.copyfileobj(zin, out)
            except Exception as err:  # noqa: BLE001 - a damaged compressed file: read what came out
                self.lost.append(
                    LostData(
                        self.display,
                        file.name,
                        f"zstd file decompression failed ({err}); the decompressed part is read",
                        None,
                        None,
                        None,
                    )
                )
        expected_suffix = {"mcap": ".mcap", "sqlite3": ".db3", "ros1": ".bag"}[storage]
        if readable.suffix != expected_suffix:
            link = self._tmp() / (readable.name + expected_suffix)
            try:
                link.symlink_to(readable.resolve())
            except OSError:
                shutil.copyfile(readable, link)
            readable = link
        handle = _RosbagsFile(readable, file.name, self.display, storage, message_zstd)
        try:
            handle.open()
        except Exception as err:  # noqa: BLE001 - try the mcap library, else report the file
            handle.close()
            if storage == "mcap":
                lib = _McapLibFile(readable, file.name, self.display, message_zstd)
                try:
                    lib.open()
                except Exception as err2:  # noqa: BLE001
                    lib.close()
                    self.lost.append(
                        LostData(
                            self.display,
                            file.name,
                            f"cannot be read: {err}; mcap library: {type(err2).__name__}: {err2}",
                            None,
                            None,
                            None,
                        )
                    )
                    return
                lib.notes.insert(0, f"rosbags cannot open it ({err}); read with the mcap library")
                self.files.append(lib)
                return
            if storage == "sqlite3":
                salvage = _SqliteSalvageFile(
                    readable, file.name, self.display, message_zstd, self._tmp
                )
                try:
                    salvage.open()
                except Exception as err2:  # noqa: BLE001
                    salvage.close()
                    reason = f"cannot be read: {err}; salvage failed: {err2}"
                    self.lost.append(LostData(self.display, file.name, reason))
                    return
                salvage.notes.insert(0, f"rosbags cannot open it ({err}); salvaging its rows")
                self.files.append(salvage)
                return
            self.lost.append(LostData(self.display, file.name, f"cannot be read: {err}"))
            return
        self.files.append(handle)

    def close(self) -> None:
        for f in self.files:
            f.close()
        self.files.clear()

    # -- contents --------------------------------------------------------------------------------
    def conns(self) -> dict[tuple[str, str], _Conn]:
        """Topics of this bag, metadata.yaml's view completed with the files' definitions."""
        out: dict[tuple[str, str], _Conn] = {}
        for key, meta in self.meta_topics.items():
            out[key] = _Conn(
                meta.topic,
                meta.msgtype,
                "",
                "",
                meta.digest,
                meta.count,
                meta.qos,
                meta.serialization,
            )
        from_files: dict[tuple[str, str], _Conn] = {}
        for f in self.files:
            for c in f.conns:
                if c.key in from_files:
                    old = from_files[c.key]
                    old.count = (
                        None if old.count is None or c.count is None else old.count + c.count
                    )
                    if not old.msgdef and c.msgdef:
                        old.defformat, old.msgdef = c.defformat, c.msgdef
                else:
                    from_files[c.key] = _Conn(
                        c.topic,
                        c.msgtype,
                        c.defformat,
                        c.msgdef,
                        c.digest,
                        c.count,
                        c.qos,
                        c.serialization,
                    )
        for key, c in from_files.items():
            if key in out:
                o = out[key]
                o.defformat, o.msgdef = c.defformat, c.msgdef
                o.digest = o.digest or c.digest
                if not o.qos:
                    o.qos = c.qos
                if o.serialization == "cdr" and c.serialization != "cdr":
                    o.serialization = c.serialization
            else:
                out[key] = c
        if self.storage == "ros1":
            for c in out.values():
                c.serialization = "ros1"
        return out

    def custom_data(self) -> dict[str, str]:
        if self.custom:
            return dict(self.custom)
        for f in self.files:
            data = _custom_data_from_file(f.path, f.reader_name, self.storage)
            if data:
                return data
        return {}

    def info(self) -> BagInfo:
        conns = self.conns()
        counts = [c.count for c in conns.values()]
        count = (
            self.meta_count
            if self.meta_count is not None
            else (None if any(c is None for c in counts) else sum(counts))
        )
        start, end = self.meta_start, self.meta_end
        if start is None:
            starts, ends = [], []
            for f in self.files:
                r = getattr(f, "reader", None)
                if r is not None and getattr(r, "message_count", 0):
                    starts.append(r.start_time)
                    ends.append(r.end_time - 1)
                elif (
                    getattr(f, "summary", None) is not None
                    and f.summary.statistics
                    and f.summary.statistics.message_count
                ):
                    starts.append(f.summary.statistics.message_start_time)
                    ends.append(f.summary.statistics.message_end_time)
            if starts:
                start, end = min(starts), max(ends)
        notes = list(self.notes)
        for f in self.files:
            notes.extend(f"{f.display}: {n}" for n in f.notes)
        return BagInfo(
            path=self.display,
            format=self.format,
            storage=self.storage,
            files=tuple(self.file_names),
            metadata_version=self.meta_version,
            compression=self.compression,
            ros_distro=self.ros_distro,
            start_ns=start,
            end_ns=end,
            message_count=count,
            custom_data=self.custom_data(),
            readers=tuple(f.reader_name for f in self.files),
            notes=tuple(notes),
        )

    def messages(
        self, keys: set[tuple[str, str]], start: int | None, stop: int | None, lost: list[LostData]
    ) -> Iterator[Raw]:
        streams = [f.messages(keys, start, stop, lost) for f in self.files]
        if len(streams) == 1:
            return streams[0]
        return heapq.merge(*streams, key=lambda r: r[0])


def _embedded_metadata(path: Path, storage: str) -> Mapping[str, Any]:
    """The rosbag2 metadata copy inside a storage file (mcap record / sqlite3 table), or {}."""
    text = None
    try:
        if storage == "mcap":
            from mcap.reader import make_reader  # noqa: PLC0415

            with path.open("rb") as f:
                for rec in make_reader(f).iter_metadata():
                    if rec.name == "rosbag2" and "serialized_metadata" in rec.metadata:
                        text = rec.metadata["serialized_metadata"]
                        break
        elif storage == "sqlite3":
            import sqlite3  # noqa: PLC0415

            con = sqlite3.connect(f"file:{path}?immutable=1", uri=True)
            try:
                row = con.execute(
                    "SELECT metadata FROM metadata ORDER BY id DESC LIMIT 1"
                ).fetchone()
            finally:
                con.close()
            text = row[0] if row else None
    except Exception:  # noqa: BLE001 - the embedded metadata is optional
        return {}
    if not text:
        return {}
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError:
        return {}
    if isinstance(doc, Mapping) and "rosbag2_bagfile_information" in doc:
        doc = doc["rosbag2_bagfile_information"]
    return doc if isinstance(doc, Mapping) else {}


def _custom_data_from_file(path: Path, reader: str, storage: str) -> dict[str, str]:
    """custom_data from the rosbag2 metadata copy inside a storage file (no metadata.yaml)."""
    data = _embedded_metadata(path, storage).get("custom_data")
    return {str(k): str(v) for k, v in (data or {}).items()} if isinstance(data, Mapping) else {}


def _message_compressed(path: Path, storage: str) -> bool:
    """Whether a storage file's embedded metadata says its messages are zstd-compressed."""
    meta = _embedded_metadata(path, storage)
    mode = str(meta.get("compression_mode") or "").lower()
    return mode == "message" and str(meta.get("compression_format") or "").lower() == "zstd"


class _Decoder:
    """Picks a typestore per connection: the bag's stored definition, else the project's types."""

    def __init__(self, project: Typestore) -> None:
        self.project = project
        self._stores: dict[tuple[str, str, str], Typestore | Exception] = {}

    def store_for(self, conn: _Conn) -> Typestore:
        """The typestore to decode ``conn`` with; raises BagTypeMismatch when impossible."""
        if conn.serialization not in ("cdr", "ros1"):
            msg = (
                f"{conn.topic}: serialization {conn.serialization!r} cannot be decoded "
                "(cdr or ROS 1 only)"
            )
            raise BagTypeMismatch(
                msg, topic=conn.topic, expected=conn.msgtype, found=conn.serialization
            )
        if conn.msgdef:
            key = (conn.defformat, conn.msgtype, conn.msgdef)
            if key not in self._stores:
                try:
                    self._stores[key] = self._parse(conn)
                except Exception as err:  # noqa: BLE001 - fall back to the project's types
                    self._stores[key] = err
            store = self._stores[key]
            if isinstance(store, Typestore):
                return store
            if conn.msgtype not in self.project.fielddefs:
                msg = (
                    f"{conn.topic}: the stored definition of {conn.msgtype} cannot be parsed "
                    f"({store})"
                )
                raise BagTypeMismatch(
                    msg, topic=conn.topic, expected=conn.msgtype, found="unparseable definition"
                )
            return self.project
        if conn.msgtype not in self.project.fielddefs:
            msg = (
                f"{conn.topic}: the bag stores no definition of {conn.msgtype} and "
                "seal_monitor does not know that type"
            )
            raise BagTypeMismatch(
                msg, topic=conn.topic, expected=conn.msgtype, found="unknown type"
            )
        if conn.digest and conn.serialization == "cdr" and conn.digest.startswith("RIHS01_"):
            ours = self.project.hash_rihs01(conn.msgtype)
            if ours != conn.digest:
                msg = (
                    f"{conn.topic}: recorded with another definition of {conn.msgtype} "
                    f"({conn.digest}, seal_monitor's is {ours}) and the bag does not store it"
                )
                raise BagTypeMismatch(
                    msg, topic=conn.topic, expected=f"{conn.msgtype} ({ours})", found=conn.digest
                )
        return self.project

    @staticmethod
    def _parse(conn: _Conn) -> Typestore:
        typs: dict[str, Any] = {}
        if conn.defformat in ("msg", "ros1"):
            typs.update(get_types_from_msg(conn.msgdef, conn.msgtype))
        else:
            sep = "=" * 80 + "\n"
            if conn.msgdef.startswith(f"{sep}IDL: "):
                for part in conn.msgdef.split(sep)[1:]:
                    _hdr, idl = part.split("\n", 1)
                    typs.update(get_types_from_idl(idl))
            else:
                typs.update(get_types_from_idl(conn.msgdef))
        store = get_typestore(Stores.EMPTY)
        store.register(typs)
        if conn.msgtype not in store.fielddefs:
            msg = f"definition does not define {conn.msgtype}"
            raise ValueError(msg)
        return store

    @staticmethod
    def decode(store: Typestore, conn: _Conn, raw: Any) -> Any:
        if conn.serialization == "ros1":
            return store.deserialize_ros1(raw, conn.msgtype)
        try:
            return store.deserialize_cdr(raw, conn.msgtype)
        except Exception as err:
            if "size mismatch" not in str(err):
                raise
            # rclpy's serialize_message leaves slack bytes after some sequences: decode leniently.
            msgdef = store.get_msgdef(conn.msgtype)
            func = msgdef.deserialize_cdr_le if raw[1] else msgdef.deserialize_cdr_be
            message, _pos = func(memoryview(raw)[4:], 0, msgdef.cls, store)
            return message


def _fields_of(store: Typestore, msgtype: str, seen: set[str] | None = None) -> dict[str, Any]:
    """Field definitions of ``msgtype`` and its dependencies (for comparing definitions)."""
    seen = set() if seen is None else seen
    out: dict[str, Any] = {}

    def walk(name: str) -> None:
        if name in seen or name not in store.fielddefs:
            return
        seen.add(name)
        _consts, fields = store.fielddefs[name]
        out[name] = [(fname.lower(), repr(desc)) for fname, desc in fields]
        for _fname, desc in fields:
            for ref in re.findall(r"'([A-Za-z0-9_]+/msg/[A-Za-z0-9_]+)'", repr(desc)):
                walk(ref)

    walk(msgtype)
    return out


class BagSource:
    """Read one or several bags as one time-ordered stream of decoded messages.

    ``paths``: a path or a list of paths; each a rosbag2 directory (mcap or sqlite3 storage,
    metadata version 1-9, split into several files or not, zstd file/message/chunk compressed or
    not), a single ``.mcap`` or ``.db3`` file, or a ROS 1 ``.bag``. Use as a context manager (or
    call :meth:`open`/:meth:`close`)::

        with BagSource(["run1", "run2.mcap"]) as src:
            print(src.describe())
            try:
                for m in src.messages(msgtype="Waveform"):
                    analyse(m.topic, m.msg.header.stamp, m.msg.samples)
            except BagCorrupt as err:        # raised after every readable message was delivered
                report(err.lost)

    Opening raises :class:`BagNotFound`, :class:`BagUnsupported` or :class:`BagCorrupt` (when
    nothing of a bag can be read). Files of a bag that cannot be read are recorded in
    :attr:`lost` and reported by :meth:`messages` at the end.
    """

    def __init__(
        self,
        paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
        *,
        typestore: Typestore | None = None,
    ) -> None:
        if isinstance(paths, (str, os.PathLike)):
            paths = [paths]
        self.paths = [Path(p) for p in paths]
        if not self.paths:
            msg = "no bag given"
            raise BagNotFound(msg)
        self._typestore = typestore
        self._bags: list[_Bag] = []
        self._tmpdir: tempfile.TemporaryDirectory[str] | None = None
        self._decoder: _Decoder | None = None
        self.lost: list[LostData] = []
        self.corruption: BagCorrupt | None = None
        self.messages_read = 0
        self.last_good_ns: int | None = None
        self._expected: int | None = None
        self._open = False

    # -- lifecycle -------------------------------------------------------------------------------
    def _tmp(self) -> Path:
        if self._tmpdir is None:
            self._tmpdir = tempfile.TemporaryDirectory(prefix="seal_monitor_bag_")
        sub = Path(tempfile.mkdtemp(dir=self._tmpdir.name))
        return sub

    def open(self) -> BagSource:
        """Open every bag (idempotent)."""
        if self._open:
            return self
        self._decoder = _Decoder(self._typestore or project_typestore())
        try:
            for path in self.paths:
                bag = _Bag(path, self._tmp)
                self._bags.append(bag)
                bag.open()
                self.lost.extend(bag.lost)
        except BaseException:
            self.close()
            raise
        self._open = True
        return self

    def close(self) -> None:
        """Close every file and remove temporary copies."""
        for bag in self._bags:
            bag.close()
        self._bags.clear()
        if self._tmpdir is not None:
            self._tmpdir.cleanup()
            self._tmpdir = None
        self._open = False

    def __enter__(self) -> BagSource:
        return self.open()

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _check(self) -> None:
        if not self._open:
            msg = "BagSource is not open (use it in a with statement or call open())"
            raise BagError(msg)

    # -- contents --------------------------------------------------------------------------------
    def _all_conns(self) -> list[tuple[_Bag, _Conn]]:
        return [(bag, c) for bag in self._bags for c in bag.conns().values()]

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics of all bags by name (counts summed; ``None`` when a count is unknown)."""
        self._check()
        grouped: dict[str, list[tuple[_Bag, _Conn]]] = {}
        for bag, c in self._all_conns():
            grouped.setdefault(c.topic, []).append((bag, c))
        out = {}
        for name in sorted(grouped):
            items = grouped[name]
            types = tuple(dict.fromkeys(c.msgtype for _, c in items))
            counts = [c.count for _, c in items]
            out[name] = TopicInfo(
                name=name,
                msgtype=" | ".join(types),
                count=None if any(x is None for x in counts) else sum(counts),
                qos=next((c.qos for _, c in items if c.qos), ()),
                serialization=items[0][1].serialization,
                bags=tuple(dict.fromkeys(b.display for b, _ in items)),
                has_definition=all(bool(c.msgdef) for _, c in items),
                msgtypes=types,
            )
        return out

    @property
    def bags(self) -> list[BagInfo]:
        self._check()
        return [b.info() for b in self._bags]

    def describe(self) -> BagDescription:
        """Bags, topics with types and counts, time span, problems known so far, scenario."""
        self._check()
        infos = [b.info() for b in self._bags]
        starts = [i.start_ns for i in infos if i.start_ns is not None]
        ends = [i.end_ns for i in infos if i.end_ns is not None]
        counts = [i.message_count for i in infos]
        return BagDescription(
            bags=tuple(infos),
            topics=tuple(self.topics.values()),
            start_ns=min(starts) if starts else None,
            end_ns=max(ends) if ends else None,
            message_count=None if any(c is None for c in counts) else sum(counts),
            lost=tuple(self.lost),
            scenario=self.scenario(),
        )

    @property
    def start_ns(self) -> int | None:
        return self.describe().start_ns

    def custom_data(self) -> dict[str, str]:
        """The first bag's rosbag2 ``custom_data`` (metadata.yaml, else the storage file's copy)."""
        self._check()
        for bag in self._bags:
            data = bag.custom_data()
            if data:
                return data
        return {}

    def scenario(self) -> Scenario | None:
        """The scenario a ``simulate`` bag was made from (first bag holding one), else None."""
        self._check()
        for bag in self._bags:
            text = bag.custom_data().get(SCENARIO_KEY)
            if text:
                try:
                    return Scenario.from_json(text)
                except ValueError:
                    continue
        return None

    def waveform_topics(self) -> list[str]:
        """Names of the topics carrying ``seal_monitor_msgs/msg/Waveform``."""
        return [t.name for t in self.topics.values() if WAVEFORM in t.msgtypes]

    def _holdings(self, limit: int = 12) -> str:
        items = list(self.topics.values())
        parts = [
            f"{t.name} ({t.msgtype}, {'?' if t.count is None else t.count} msgs)"
            for t in items[:limit]
        ]
        if len(items) > limit:
            parts.append(f"and {len(items) - limit} more")
        return "; ".join(parts) if parts else "no topics at all"

    def resolve_topic(self, name: str) -> str:
        """The bag topic meant by ``name``: exact, with a leading ``/`` or a unique ``.../name``."""
        self._check()
        available = list(self.topics)
        found = _match_topic(name, available)
        where = ", ".join(str(p) for p in self.paths)
        if not found:
            msg = f"topic {name} is not in {where}; it holds: {self._holdings()}"
            raise BagTopicMissing(
                msg, missing=[name], available={t.name: t.msgtype for t in self.topics.values()}
            )
        if len(found) > 1:
            msg = f"topic {name} is ambiguous in {where}: {', '.join(found)} (give the full name)"
            raise BagTopicMissing(
                msg, missing=[name], available={t.name: t.msgtype for t in self.topics.values()}
            )
        return found[0]

    def check_topics(
        self, topics: Iterable[str] | None = None, msgtype: str | None = None
    ) -> list[str]:
        """Resolve ``topics`` (or all topics of ``msgtype``) and check their type.

        Raises :class:`BagTopicMissing` (listing what the bags hold) or
        :class:`BagTypeMismatch` (another type, or another definition of it than seal_monitor's).
        """
        self._check()
        msgtype = _full_type(msgtype) if msgtype else None
        infos = self.topics
        where = ", ".join(str(p) for p in self.paths)
        if topics is None:
            if msgtype is None:
                return list(infos)
            names = [t.name for t in infos.values() if msgtype in t.msgtypes]
            if not names:
                what = (
                    "the rotor measurement blocks the seal twin analyses"
                    if msgtype == WAVEFORM
                    else "asked for"
                )
                msg = f"{where} holds no {msgtype} topic ({what}); it holds: {self._holdings()}"
                raise BagTopicMissing(
                    msg,
                    missing=[f"<any {msgtype}>"],
                    available={t.name: t.msgtype for t in infos.values()},
                )
        else:
            names = [self.resolve_topic(t) for t in topics]
        if msgtype is not None:
            for name in names:
                info = infos[name]
                if msgtype not in info.msgtypes:
                    msg = f"topic {name} in {where} carries {info.msgtype}, not {msgtype}"
                    raise BagTypeMismatch(msg, topic=name, expected=msgtype, found=info.msgtype)
                self._check_definition(name, msgtype)
        return names

    def _check_definition(self, topic: str, msgtype: str) -> None:
        assert self._decoder is not None
        project = self._decoder.project
        if msgtype not in project.fielddefs:
            return
        ours = _fields_of(project, msgtype)
        for _bag, c in self._all_conns():
            if c.topic != topic or c.msgtype != msgtype:
                continue
            store = self._decoder.store_for(c)
            if store is project:
                continue
            theirs = _fields_of(store, msgtype)
            if theirs.get(msgtype) != ours.get(msgtype):
                names = [f for f, _ in theirs.get(msgtype, [])]
                msg = (
                    f"topic {topic} carries a {msgtype} with another definition "
                    f"(fields: {', '.join(names)}) than seal_monitor's "
                    f"(fields: {', '.join(f for f, _ in ours[msgtype])})"
                )
                raise BagTypeMismatch(
                    msg,
                    topic=topic,
                    expected=msgtype,
                    found=f"{msgtype} (fields {', '.join(names)})",
                )

    def messages(
        self,
        topics: Iterable[str] | None = None,
        *,
        msgtype: str | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
        decode: bool = True,
        on_corrupt: str = "raise",
    ) -> Iterator[BagMessage]:
        """Messages of the selected topics of all bags, merged in receive-time order.

        ``topics``: names as the bag records them, or relative (``rotor/angle`` matches
        ``/rotor/angle`` and ``/ns/rotor/angle`` when unique); ``None``: all topics, or all of
        ``msgtype`` when given (``"Waveform"`` or a full type name; the topics must carry it).
        ``start_ns``/``stop_ns`` bound the receive time (``[start, stop)``).

        Damaged data never stops the iteration: every readable message is delivered, corrupt
        chunks and undecodable messages are skipped and recorded in :attr:`lost`. At the end,
        if anything was lost, ``on_corrupt="raise"`` (default) raises :class:`BagCorrupt` with
        ``messages_read``, ``last_good_ns`` and ``lost``; ``"record"`` only sets
        :attr:`corruption`. Topic problems raise :class:`BagTopicMissing` or
        :class:`BagTypeMismatch` before the first message.
        """
        self._check()
        if on_corrupt not in ("raise", "record"):
            msg = f"on_corrupt must be 'raise' or 'record', got {on_corrupt!r}"
            raise ValueError(msg)
        names = self.check_topics(topics, msgtype)
        return self._iterate(set(names), start_ns, stop_ns, decode, on_corrupt)

    def _iterate(
        self, names: set[str], start: int | None, stop: int | None, decode: bool, on_corrupt: str
    ) -> Iterator[BagMessage]:
        assert self._decoder is not None
        decoder = self._decoder
        new_lost: list[LostData] = []
        streams = []
        conn_maps: list[dict[tuple[str, str], _Conn]] = []
        for idx, bag in enumerate(self._bags):
            conns = bag.conns()
            keys = {k for k in conns if k[0] in names}
            conn_maps.append(conns)
            if keys:
                streams.append(_tagged(idx, bag.messages(keys, start, stop, new_lost)))
        counts = [c.count for conns in conn_maps for k, c in conns.items() if k[0] in names]
        self._expected = None if any(c is None for c in counts) else sum(counts)
        if start is not None or stop is not None:
            self._expected = None
        merged = heapq.merge(*streams, key=lambda x: (x[0], x[1]))
        self.messages_read = 0
        self.last_good_ns = None
        stores: dict[tuple[int, str, str], Typestore | BagError] = {}
        for ts, idx, (_ts, topic, mtype, raw) in merged:
            bag = self._bags[idx]
            conn = conn_maps[idx].get((topic, mtype)) or _Conn(
                topic, mtype, "", "", "", None, (), "cdr"
            )
            msg = None
            if decode:
                ckey = (idx, topic, mtype)
                if ckey not in stores:
                    try:
                        stores[ckey] = decoder.store_for(conn)
                    except BagError as err:
                        stores[ckey] = err
                store = stores[ckey]
                if isinstance(store, BagError):
                    self._note_undecodable(new_lost, bag, topic, ts, store)
                    continue
                try:
                    msg = decoder.decode(store, conn, raw)
                except Exception as err:  # noqa: BLE001 - one bad message is a loss, not a crash
                    self._note_undecodable(new_lost, bag, topic, ts, err)
                    continue
            self.messages_read += 1
            self.last_good_ns = ts
            yield BagMessage(topic, mtype, ts, msg, raw, bag.display, conn.serialization)
        lost = [*self._open_lost(names), *new_lost]
        self.lost.extend(new_lost)
        if lost:
            self.corruption = self._corrupt(lost)
            if on_corrupt == "raise":
                raise self.corruption
        else:
            self.corruption = None

    def _open_lost(self, names: set[str]) -> list[LostData]:
        return [x for bag in self._bags for x in bag.lost if not x.topics or set(x.topics) & names]

    @staticmethod
    def _note_undecodable(
        lost: list[LostData], bag: _Bag, topic: str, ts: int, err: Exception
    ) -> None:
        for i, x in enumerate(lost):
            if (
                x.reason.startswith("undecodable message")
                and x.topics == (topic,)
                and x.bag == bag.display
            ):
                lost[i] = LostData(
                    x.bag, x.file, x.reason, x.start_ns, ts, (x.messages or 0) + 1, x.topics
                )
                return
        lost.append(
            LostData(
                bag.display,
                PurePath(bag.display).name,
                f"undecodable message(s) ({type(err).__name__}: {err})",
                ts,
                ts,
                1,
                (topic,),
            )
        )

    def _corrupt(self, lost: list[LostData]) -> BagCorrupt:
        t0 = self.describe().start_ns
        bags = sorted({x.bag for x in lost})
        counts = [x.messages for x in lost]
        total = None if any(c is None for c in counts) else sum(c for c in counts if c is not None)
        expected = self._expected
        if total is None and expected is not None and expected >= self.messages_read:
            total = expected - self.messages_read
        last = (
            "none"
            if self.last_good_ns is None
            else (
                f"{(self.last_good_ns - t0) / 1e9:.3f} s after the start"
                if t0 is not None
                else f"{self.last_good_ns} ns"
            )
        )
        head = (
            f"{', '.join(bags)}: part of the data could not be read; {self.messages_read} "
            f"messages were read (last at {last}), "
            f"{'an unknown number' if total is None else total} lost"
            f"{'' if expected is None else f' of {expected} listed'}"
        )
        details = "; ".join(x.describe(t0) for x in lost[:8])
        if len(lost) > 8:
            details += f"; and {len(lost) - 8} more"
        return BagCorrupt(
            f"{head}: {details}",
            path=bags[0] if bags else None,
            messages_read=self.messages_read,
            last_good_ns=self.last_good_ns,
            lost=lost,
            expected_messages=expected,
        )


def _tagged(idx: int, stream: Iterator[Raw]) -> Iterator[tuple[int, int, Raw]]:
    for raw in stream:
        yield raw[0], idx, raw


def read_scenario(path: str | os.PathLike[str]) -> Scenario | None:
    """The scenario stored in a bag written by :func:`write_scenario_bag` (None if none)."""
    with BagSource(path) as src:
        return src.scenario()
