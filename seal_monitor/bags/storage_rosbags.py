"""Storage backend: one rosbag2 storage file (mcap or sqlite3) or a ROS 1 bag read with rosbags.

rosbags' per-file readers are used, not its directory reader: the directory reader matches each
file's connections to metadata.yaml's by topic, type *and* QoS, and yields nothing from bags
whose metadata.yaml records other QoS than the storage file (docs/bags.md, "Quirks handled").
When rosbags stops inside an mcap file, or yields none of the messages its index lists, the
``mcap`` library (:class:`~.storage_mcap.McapLibFile`) reads the rest.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2
from rosbags.rosbag2 import storage_mcap as rosbags_mcap

from .errors import LostData
from .qos import connection_qos
from .storage_base import MessageFile, Raw, StoredTopic, bounded_decompress, check_chunk_size
from .storage_mcap import McapLibFile

# rosbags decompresses an mcap chunk without bound (``zstd.decompress(data)``), whatever size
# it declares: its table of chunk decompressors is given bounded ones (at most the declared
# size, which is capped; a bomb raises ValueError, and the chunk is read as corrupt by the
# mcap library, which reports it). rosbags calls them as ``DECOMPRESSORS[c](data, size)``.
for _name in ("zstd", "lz4"):
    if _name in rosbags_mcap.DECOMPRESSORS:
        rosbags_mcap.DECOMPRESSORS[_name] = (
            lambda data, size, _c=_name: bounded_decompress(data, _c, size))

__all__ = ["Reader1", "Reader2", "RosbagsFile"]


def _msgdef_format(fmt: Any) -> str:
    name = getattr(fmt, "name", str(fmt)).lower()
    return {"msg": "msg", "idl": "idl"}.get(name, "")


class RosbagsFile(MessageFile):
    """One storage file (or a ROS 1 bag) read with rosbags."""

    reader_name = "rosbags"

    def __init__(
        self,
        path: Path,
        display: str,
        bag: str,
        message_zstd: bool,
        *,
        storage: str,
        tmp: Callable[[], Path] | None = None,
    ) -> None:
        self.path = path
        self.display = display
        self.bag = bag
        self.storage = storage
        self.message_zstd = message_zstd
        self.notes: list[str] = []
        self.reader: Any = None
        self.conns: list[StoredTopic] = []
        self._rb: dict[tuple[str, str], list[Any]] = {}

    def open(self) -> None:
        """Open the file and list its topics (rosbags' connections merged by topic and type)."""
        self.reader = Reader1(self.path) if self.storage == "ros1" else Reader2(self.path)
        self.reader.open()
        if self.storage == "mcap":
            size = self.path.stat().st_size
            for storage in getattr(self.reader, "storages", ()):
                for chunk in getattr(storage, "chunks", ()):
                    try:
                        check_chunk_size(chunk.uncompressed_size, size)
                    except ValueError as err:  # the mcap library reads the other chunks
                        msg = f"chunk at byte {chunk.chunk_start_offset}: {err}"
                        raise ValueError(msg) from None
        merged: dict[tuple[str, str], StoredTopic] = {}
        for c in self.reader.connections:
            if self.storage == "ros1":
                defformat, qos, ser = (
                    ("ros1" if c.msgdef.data else ""),
                    tuple(connection_qos(c)),
                    "ros1",
                )
            else:
                defformat = _msgdef_format(c.msgdef.format) if c.msgdef.data.strip() else ""
                qos = tuple(connection_qos(c))
                ser = c.ext.serialization_format
            key = (c.topic, c.msgtype)
            self._rb.setdefault(key, []).append(c)
            if key in merged:
                old = merged[key]
                old.count = (old.count or 0) + c.msgcount
                continue
            merged[key] = StoredTopic(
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
        """Close the file (a broken file's close error is dropped: it must not hide the real
        one)."""
        if self.reader is not None:
            try:
                self.reader.close()
            except Exception:
                pass
            self.reader = None

    def time_span(self) -> tuple[int, int] | None:
        """First and last receive time [ns] from rosbags' index (``None``: no message)."""
        r = self.reader
        if r is not None and getattr(r, "message_count", 0):
            return r.start_time, r.end_time - 1
        return None

    def _mcap_library(self) -> McapLibFile:
        return McapLibFile(self.path, self.display, self.bag, self.message_zstd)

    def messages(
        self, keys: set[tuple[str, str]], start: int | None, stop: int | None, lost: list[LostData]
    ) -> Iterator[Raw]:
        """Messages of the ``(topic, msgtype)`` keys in ``[start, stop)`` [ns], in file order;
        what cannot be read is appended to ``lost``."""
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
        except Exception as err:  # a reader error mid-file: recover what we can
            if self.storage == "mcap":
                self.notes.append(
                    f"rosbags stopped reading after {seen} messages ({err}); "
                    "the mcap library read the rest"
                )
                lib = self._mcap_library()
                try:
                    lib.open()
                except Exception as err2:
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
                lib = self._mcap_library()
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
