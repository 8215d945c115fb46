"""Message types of the bag layer: type names, the project typestore and message building.

- Type names (:data:`WAVEFORM`, ...) and their short aliases (``"Waveform"``); the keys
  seal_monitor writes into a bag's rosbag2 ``custom_data`` (:data:`SCENARIO_KEY`, ...).
- :func:`make_typestore` / :func:`project_typestore`: a rosbags ``Typestore`` (ROS 2 Jazzy) with
  ``seal_monitor_msgs`` registered from the ``.msg`` files (:func:`find_msg_dir`).
- :func:`build_message`: a message object from a plain mapping of fields.
- :class:`Decoder`: which typestore decodes a stored topic (the bag's own definition, else the
  project's), and the check that a stored definition matches the project's.
"""

from __future__ import annotations

import re
import struct
import sys
from collections.abc import Iterable, Mapping
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .errors import BagTypeMismatch, MessageDefinitionsNotFound

if TYPE_CHECKING:
    from .storage_base import StoredTopic

__all__ = [
    "ALARM_STATE",
    "CLOCK",
    "DIAGNOSTIC_ARRAY",
    "GAP_PREDICTION",
    "GENERATOR_KEY",
    "MSG_PACKAGE",
    "SCENARIO_KEY",
    "SEAL_ALARM",
    "TOPICS_KEY",
    "TYPE_ALIASES",
    "WAVEFORM",
    "Decoder",
    "build_message",
    "find_msg_dir",
    "full_type",
    "make_typestore",
    "project_typestore",
    "stamp_to_ns",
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

#: rosbag2 ``custom_data`` key holding the scenario (JSON of ``Scenario.to_dict()``).
SCENARIO_KEY = "seal_monitor.scenario"
#: ... holding the channels' topics (JSON ``{"axial": ..., "angle": ...}``).
TOPICS_KEY = "seal_monitor.topics"
#: ... naming the writer (``seal-monitor simulate``).
GENERATOR_KEY = "seal_monitor.generator"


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


def full_type(msgtype: str) -> str:
    """The full type name of ``msgtype`` (an alias such as ``"Waveform"`` or a full name)."""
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
    kind = int(nodetype)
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
        if int(sub[0]) == 1 and sub[1][0] != "string":
            return np.zeros(length, dtype=_dtype(sub[1][0]))
        return [_default_value(store, sub) for _ in range(length)]
    # SEQUENCE
    if int(sub[0]) == 1 and sub[1][0] != "string":
        return np.zeros(0, dtype=_dtype(sub[1][0]))
    return []


def _convert(store: Typestore, desc: tuple[Any, Any], value: Any, where: str) -> Any:
    nodetype, detail = desc
    kind = int(nodetype)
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
    if int(sub[0]) == 1 and sub[1][0] != "string":
        return np.ascontiguousarray(value, dtype=_dtype(sub[1][0]))
    return [_convert(store, sub, item, f"{where}[{idx}]") for idx, item in enumerate(value)]


_FIELDS: dict[tuple[int, str], tuple[Typestore, Any, frozenset[str]]] = {}


def _fields_and_names(store: Typestore, msgtype: str) -> tuple[Any, frozenset[str]]:
    """``store.fielddefs[msgtype]``'s fields and the set of their names (kept per store)."""
    hit = _FIELDS.get((id(store), msgtype))
    if hit is None or hit[0] is not store:
        fields = store.fielddefs[msgtype][1]
        hit = (store, fields, frozenset(name for name, _ in fields))
        _FIELDS[(id(store), msgtype)] = hit
    return hit[1], hit[2]


def build_message(store: Typestore, msgtype: str, value: Any = None, *, _where: str = "") -> Any:
    """A message object of ``msgtype`` from a plain value.

    ``value`` may be a message object already (returned as is), ``None`` or a mapping of field
    names to values (missing fields get ROS defaults: zero, empty, false). Nested messages may be
    mappings too; ``builtin_interfaces/msg/Time`` fields also take integer nanoseconds or float
    seconds; numeric arrays take any sequence or ndarray. Unknown field names raise
    :class:`ValueError`.
    """
    msgtype = full_type(msgtype)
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
    fields, names = _fields_and_names(store, msgtype)
    unknown = sorted(set(data) - names) if not names.issuperset(data) else None
    if unknown:
        msg = (
            f"{_where or msgtype}: unknown field(s) {', '.join(unknown)} "
            f"(fields: {', '.join(name for name, _ in fields)})"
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


class Decoder:
    """Picks a typestore per stored topic: the bag's stored definition, else the project's types."""

    def __init__(self, project: Typestore) -> None:
        self.project = project
        self._stores: dict[tuple[str, str, str], Typestore | Exception] = {}
        self._waveform_ok: dict[int, bool] = {}  # id(store): lays Waveform out as ours

    def store_for(self, conn: StoredTopic) -> Typestore:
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
                except Exception as err:  # an unparseable definition: the project's types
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

    def check_definition(self, topic: str, msgtype: str, conns: Iterable[StoredTopic]) -> None:
        """Raise :class:`BagTypeMismatch` when a stored definition of ``msgtype`` on ``topic``
        (among ``conns``) has other fields than the project's."""
        project = self.project
        if msgtype not in project.fielddefs:
            return
        ours = _fields_of(project, msgtype)
        for c in conns:
            if c.topic != topic or c.msgtype != msgtype:
                continue
            store = self.store_for(c)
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

    @staticmethod
    def _parse(conn: StoredTopic) -> Typestore:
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

    def decode(self, store: Typestore, conn: StoredTopic, raw: Any) -> Any:
        """The message of ``raw`` (CDR or ROS 1 bytes of ``conn``) decoded with ``store``.

        CDR bytes left after the message are refused (:class:`BagTypeMismatch`: another
        field layout, e.g. a bag without definitions recorded with another Waveform) beyond
        :data:`CDR_SLACK_BYTES` of alignment slack, which rclpy's ``serialize_message`` can
        leave after a trailing empty sequence. A little-endian ``Waveform`` of the project's
        layout is decoded by :func:`_decode_waveform` (the same message, ~5x faster)."""
        if conn.serialization == "ros1":
            return store.deserialize_ros1(raw, conn.msgtype)
        if conn.msgtype == WAVEFORM and self._project_waveform(store):
            msg = _decode_waveform(store, raw)
            if msg is not None:
                return msg
        try:
            return store.deserialize_cdr(raw, conn.msgtype)
        except Exception as err:
            if "size mismatch" not in str(err):
                raise
        # rclpy's serialize_message leaves slack bytes after some sequences: decode leniently,
        # up to CDR_SLACK_BYTES. More is another layout: when the bag's stored definition is
        # what does not fit (an old bag's stub), the project's own definition of the type may.
        message, extra, pos = _decode_lenient(store, conn.msgtype, raw)
        if extra > CDR_SLACK_BYTES and store is not self.project:
            if conn.msgtype in self.project.fielddefs:
                try:
                    ours = _decode_lenient(self.project, conn.msgtype, raw)
                except Exception:
                    ours = None
                if ours is not None and ours[1] <= CDR_SLACK_BYTES:
                    return ours[0]
        if extra > CDR_SLACK_BYTES:
            msg = (
                f"{conn.topic}: {extra} trailing bytes after the {pos} bytes of a "
                f"{conn.msgtype} (recorded with another field layout?)"
            )
            raise BagTypeMismatch(
                msg, topic=conn.topic, expected=conn.msgtype, found=f"{extra} trailing bytes"
            )
        return message

    def _project_waveform(self, store: Typestore) -> bool:
        """Whether ``store`` lays out ``Waveform`` (and its header) as the project does."""
        key = id(store)
        ok = self._waveform_ok.get(key)
        if ok is None:
            ok = store is self.project or (
                WAVEFORM in store.fielddefs
                and _fields_of(store, WAVEFORM) == _fields_of(self.project, WAVEFORM)
            )
            self._waveform_ok[key] = ok
        return ok


def _decode_lenient(store: Typestore, msgtype: str, raw: Any) -> tuple[Any, int, int]:
    """(message, bytes left after it, bytes it took) of CDR ``raw``, whatever is left."""
    msgdef = store.get_msgdef(msgtype)
    func = msgdef.deserialize_cdr_le if raw[1] else msgdef.deserialize_cdr_be
    message, pos = func(memoryview(raw)[4:], 0, msgdef.cls, store)
    return message, len(raw) - 4 - pos, pos


#: Bytes a CDR message may have after its last field (rclpy's slack: up to 7 after an empty
#: trailing ``float64[]``, and a whole 8-byte unit in a test bag); more is refused.
CDR_SLACK_BYTES = 8

_HEAD = struct.Struct("<iII")  # header.stamp.sec, .nanosec, frame_id length (with its NUL)
_RATE_SIZE = struct.Struct("<dI")  # sample_rate_hz (8-aligned), samples count


def _decode_waveform(store: Typestore, raw: Any) -> Any | None:
    """A little-endian CDR ``Waveform`` (header, float64 sample_rate_hz, float64[] samples)
    decoded straight from ``raw``: the same message object rosbags' decoder makes (samples a
    read-only float64 view of the bytes), or ``None`` for anything irregular (big-endian,
    not ``bytes``, bad lengths, no string terminator, more than :data:`CDR_SLACK_BYTES`
    left), which the general decoder then handles or refuses."""
    if type(raw) is not bytes or len(raw) < 4 + _HEAD.size or raw[1] != 1 or _BIG_ENDIAN:
        return None
    sec, nanosec, length = _HEAD.unpack_from(raw, 4)
    end = 4 + _HEAD.size + length  # after the string
    if length < 1 or end > len(raw) or raw[end - 1] != 0:
        return None
    try:
        frame_id = raw[4 + _HEAD.size:end - 1].decode()
    except UnicodeDecodeError:
        return None
    pos = 4 + ((end - 4 + 7) & -8)  # sample_rate_hz, 8-aligned in the CDR body
    if pos + _RATE_SIZE.size > len(raw):
        return None
    rate, size = _RATE_SIZE.unpack_from(raw, pos)
    pos += _RATE_SIZE.size
    if size:
        pos = 4 + ((pos - 4 + 7) & -8)
    stop = pos + 8 * size
    if stop > len(raw) or len(raw) - stop > CDR_SLACK_BYTES or size > store.max_sequence_length:
        return None
    samples = np.frombuffer(raw, dtype=np.float64, count=size, offset=pos)
    types = store.types
    return types[WAVEFORM](
        types["std_msgs/msg/Header"](types["builtin_interfaces/msg/Time"](sec, nanosec), frame_id),
        rate,
        samples,
    )


_BIG_ENDIAN = sys.byteorder != "little"
