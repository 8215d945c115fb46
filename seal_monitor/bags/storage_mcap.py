"""Storage backend: mcap files with the ``mcap`` library, reading and writing.

- :class:`McapLibFile` reads an mcap file chunk by chunk, checking each chunk's CRC and skipping
  corrupt chunks (rosbags' reader stops at the first); without a usable summary (a truncated
  file) it scans the file's records. A chunk is decompressed to at most the size it declares,
  and that size is capped against the file's (:func:`.storage_base.check_chunk_size`): a
  decompression bomb is a corrupt chunk, never an allocation of its declared size. It reads
  what rosbags cannot open (no footer, a profile other than ``ros2``) and the rest of a file
  rosbags stopped in.
- :class:`McapStorageWriter` is the mcap storage plugin of the rosbag2 writer
  (:class:`.write.BagWriter`): rosbags' writer writes metadata.yaml, the ``mcap`` library the
  file, with the chunk CRCs rosbags' own mcap writer leaves at 0 ("not computed").
"""

from __future__ import annotations

import heapq
import io
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from importlib.metadata import version as package_version
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, MessageIndex, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Connection, MessageDefinitionFormat
from rosbags.rosbag2 import CompressionMode

from .errors import LostData
from .qos import parse_recorded_qos
from .storage_base import MessageFile, Raw, StoredTopic, bounded_decompress

__all__ = ["McapLibFile", "McapStorageWriter"]

#: rosbag2's chunk size: a chunk is closed once its records exceed 1 MiB (as rosbags does).
CHUNK_SIZE = 1 << 20


def _chunk_message_count(f: Any, index: Any, size: int) -> tuple[int | None, tuple[int, ...]]:
    """Messages in a chunk, from its message index records (None if unreadable)."""
    total = 0
    channels = tuple(index.message_index_offsets)
    try:
        for offset in index.message_index_offsets.values():
            f.seek(offset)
            record = next(StreamReader(f, skip_magic=True, record_size_limit=size).records)
            if not isinstance(record, MessageIndex):
                return None, channels
            total += len(record.records)
    except Exception:  # the count is informative only
        return None, channels
    return total, channels


def _breakup(chunk: Chunk, file_size: int) -> list[Any]:
    """A chunk's records, its CRC checked; decompressed with :func:`.bounded_decompress` (the
    mcap library would allocate the size the chunk declares, and decompress without bound)."""
    raw = bounded_decompress(chunk.data, chunk.compression, chunk.uncompressed_size, file_size)
    stored = Chunk(
        message_start_time=chunk.message_start_time,
        message_end_time=chunk.message_end_time,
        uncompressed_size=len(raw),
        uncompressed_crc=chunk.uncompressed_crc,
        compression="",
        data=raw,
    )
    return breakup_chunk(stored, validate_crc=True)


class McapLibFile(MessageFile):
    """One mcap file read with the ``mcap`` library, chunk by chunk, skipping corrupt parts."""

    reader_name = "mcap"
    #: How :func:`.storage.open_storage_file` notes this fallback, and words its failure.
    fallback_note = "read with the mcap library"

    @staticmethod
    def fallback_failure(err: Exception) -> str:
        """How a failure of this backend is worded in the loss it records."""
        return f"mcap library: {type(err).__name__}: {err}"

    def __init__(
        self,
        path: Path,
        display: str,
        bag: str,
        message_zstd: bool = False,
        *,
        storage: str = "mcap",
        tmp: Callable[[], Path] | None = None,
    ) -> None:
        self.path = path
        self.display = display
        self.bag = bag
        self.message_zstd = message_zstd
        self.notes: list[str] = []
        self.conns: list[StoredTopic] = []
        self.summary: Any = None
        self.size = 0
        self._channels: dict[int, tuple[str, str]] = {}
        self._f: Any = None

    def open(self) -> None:
        """Open the file: topics from its summary, else from scanning its records."""
        self.size = self.path.stat().st_size
        self._f = self.path.open("rb")
        try:
            reader = make_reader(self._f)
            try:
                summary = reader.get_summary()
            except Exception as err:  # no usable summary: scan the file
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

    def time_span(self) -> tuple[int, int] | None:
        """First and last receive time [ns] from the summary's statistics (``None``: none)."""
        stats = self.summary.statistics if self.summary is not None else None
        if stats and stats.message_count:
            return stats.message_start_time, stats.message_end_time
        return None

    def _set_conns(
        self,
        schemas: Mapping[int, Any],
        channels: Mapping[int, Any],
        counts: Mapping[int, int] | None,
    ) -> None:
        merged: dict[tuple[str, str], StoredTopic] = {}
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
            qos = parse_recorded_qos(ch.metadata.get("offered_qos_profiles") or [])
            key = (ch.topic, msgtype)
            self._channels[cid] = key
            count = None if counts is None else counts.get(cid, 0)
            if key in merged:
                if merged[key].count is not None and count is not None:
                    merged[key].count += count
                continue
            merged[key] = StoredTopic(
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
            except Exception as err:  # end of the readable part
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
                    inner = _breakup(rec, self.size)
                except Exception as err:  # a corrupt chunk: skip it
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
        """Close the file (idempotent)."""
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
        """Messages of the ``(topic, msgtype)`` keys in ``[start, stop)`` [ns], in receive-time
        order; ``resume`` skips what rosbags delivered before it stopped (its last time and the
        messages at that time per key). Corrupt chunks are skipped and appended to ``lost``."""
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
                    inner = _breakup(chunk, self.size)
                except Exception as err:  # a corrupt chunk: skip it, report it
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


class McapStorageWriter:
    """The mcap storage of a rosbag2 written through the ``mcap`` library.

    It implements rosbags' ``StorageWriter`` protocol (``rosbags.rosbag2.writer``) and writes
    what rosbags' own ``McapWriter`` writes: profile ``ros2``, one schema per type (``ros2msg``
    or ``ros2idl``), one channel per connection with its ``offered_qos_profiles``, chunks of
    1 MiB (zstd with rosbag2's "storage" compression), message indexes, statistics, summary and
    the ``rosbag2`` metadata record (``serialized_metadata``) after the last chunk. Unlike
    rosbags', every chunk carries its CRC-32, so readers detect a damaged chunk.
    """

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        self.path = path / f"{path.name}.mcap"
        self._file = self.path.open("xb")
        zstd_chunks = compression == CompressionMode.STORAGE
        self._writer = McapWriter(
            self._file,
            chunk_size=CHUNK_SIZE,
            compression=CompressionType.ZSTD if zstd_chunks else CompressionType.NONE,
        )
        library = f"seal_monitor/mcap-python {package_version('mcap')}"
        self._writer.start(profile="ros2", library=library)
        self._schemas: dict[str, int] = {}
        self._channels: dict[int, int] = {}

    def add_msgtype(self, connection: Connection) -> None:
        """Register the schema of ``connection``'s type."""
        fmt = connection.msgdef.format
        encoding = "ros2msg" if fmt == MessageDefinitionFormat.MSG else "ros2idl"
        self._schemas[connection.msgtype] = self._writer.register_schema(
            connection.msgtype, encoding, connection.msgdef.data.encode()
        )

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """Register a channel for ``connection`` (its QoS as rosbag2 serialises it)."""
        self._channels[connection.id] = self._writer.register_channel(
            connection.topic,
            connection.ext.serialization_format,
            self._schemas[connection.msgtype],
            {"offered_qos_profiles": offered_qos_profiles},
        )

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Write one message; ``timestamp`` [ns] is its log and publish time."""
        self._writer.add_message(self._channels[connection.id], timestamp, bytes(data), timestamp)

    def close(self, version: int, metadata: str) -> None:
        """Finish the file: the last chunk, the ``rosbag2`` metadata record, the summary."""
        self._writer.flush()
        self._writer.add_metadata("rosbag2", {"serialized_metadata": metadata})
        self._writer.finish()
        self._file.close()

    def abort(self) -> None:
        """Close the file without its summary."""
        self._file.close()
