"""Storage backend: salvaging a damaged or truncated rosbag2 sqlite3 file.

rosbags (:mod:`.storage_rosbags`) reads intact sqlite3 files; :class:`SqliteSalvageFile` takes
over when SQLite refuses one ("database disk image is malformed"): a truncated copy gets its
header's page count set to the pages present, rows are read in storage order skipping damaged
pages, and when the ``messages`` table's b-tree itself is unreachable
:func:`scan_message_rows` takes the rows from the file's intact table-leaf pages.

Why a page scanner of our own and not SQLite's recovery route: SQLite's recovery
(``sqlite3_recover``, the shell's ``.recover``) needs the ``sqlite_dbpage`` virtual table, which
neither Python's ``sqlite3`` here (SQLite 3.40.1) nor the installed ``apsw`` (3.54.1, built
without ``SQLITE_ENABLE_DBPAGE_VTAB``) provides (``SELECT * FROM sqlite_dbpage``: "no such
table" in both, checked for issue 12); only the ``sqlite3`` command-line shell has it, and it is
not a Python dependency of the package. PyPI has forensic carvers (``sqlite-dissect``,
``sqbrite``) and a rosbag2 repairer (``ros2bag-repairer`` 0.1.0); none is in the venv, each
would be a new dependency for this last-resort path, and none was evaluated against the
salvage test_bagio.py pins (rows in storage order, the loss counted), so they were not adopted.
A rosbag2 ``messages`` row is four columns (id, topic_id, timestamp, data), so the scanner is
small (about 80 lines) and tested (test_bagio.py).
"""

from __future__ import annotations

import sqlite3
import struct
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .errors import LostData
from .qos import parse_recorded_qos
from .storage_base import SQLITE_MAGIC, MessageFile, Raw, StoredTopic

__all__ = ["SqliteSalvageFile", "scan_message_rows"]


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


def scan_message_rows(data: bytes) -> Iterator[tuple[int, int, int, bytes]]:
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


class SqliteSalvageFile(MessageFile):
    """A damaged or truncated rosbag2 sqlite3 file: read the rows that can still be read.

    A truncated file is copied with its header's page count set to the pages present (SQLite
    refuses the file otherwise); rows are read in storage (insertion) order, skipping damaged
    pages by probing for the next readable row id.
    """

    reader_name = "sqlite3-salvage"
    #: How :func:`.storage.open_storage_file` notes this fallback, and words its failure.
    fallback_note = "salvaging its rows"

    @staticmethod
    def fallback_failure(err: Exception) -> str:
        """How a failure of this backend is worded in the loss it records."""
        return f"salvage failed: {err}"

    def __init__(
        self,
        path: Path,
        display: str,
        bag: str,
        message_zstd: bool,
        *,
        storage: str = "sqlite3",
        tmp: Callable[[], Path],
    ) -> None:
        self.path = path
        self.display = display
        self.bag = bag
        self.message_zstd = message_zstd
        self._tmp = tmp
        self.notes: list[str] = []
        self.conns: list[StoredTopic] = []
        self._topics: dict[int, tuple[str, str]] = {}
        self._con: Any = None

    def open(self) -> None:
        """Copy the file with its page count fixed, open it read-only and list its topics."""
        data = self.path.read_bytes()
        if not data.startswith(SQLITE_MAGIC) or len(data) < 100:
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
            qos = parse_recorded_qos(row[4]) if qos_col else ()
            fmt, text = defs.get(msgtype, ("", ""))
            self._topics[tid] = (name, msgtype)
            conn = StoredTopic(name, msgtype, fmt if text.strip() else "", text, "", None, qos, ser)
            self.conns.append(conn)
        self.notes.append("message counts unknown; rows are read in storage order")

    def close(self) -> None:
        """Close the copy's connection (idempotent)."""
        if self._con is not None:
            self._con.close()
            self._con = None

    def time_span(self) -> tuple[int, int] | None:
        """Not known without reading the rows: ``None``."""
        return None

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
        for _rid, tid, ts, data in scan_message_rows(self.path.read_bytes()):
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
        """Rows of the ``(topic, msgtype)`` keys in ``[start, stop)`` [ns] in storage order,
        skipping damaged pages (appended to ``lost``)."""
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
