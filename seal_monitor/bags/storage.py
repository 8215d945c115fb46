"""The storage protocol and the plugin table: which readers open a storage file, in what order.

As in rosbags' ``rosbag2/reader.py``: a :class:`StorageFile` protocol that every backend
implements, and a table (:data:`READERS`) from the storage name to its backends. The first
backend is rosbags (:class:`~.storage_rosbags.RosbagsFile`); when it cannot open a file, the
next one is tried (:class:`~.storage_mcap.McapLibFile` for mcap,
:class:`~.storage_sqlite.SqliteSalvageFile` for sqlite3); ROS 1 bags have no fallback.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Protocol

from .errors import LostData
from .storage_base import Raw, StoredTopic
from .storage_mcap import McapLibFile
from .storage_rosbags import RosbagsFile
from .storage_sqlite import SqliteSalvageFile

__all__ = ["READERS", "StorageFile", "open_storage_file"]


class StorageFile(Protocol):
    """One storage file of a bag, as a backend reads it.

    ``path``: the file read (maybe a temporary copy); ``display``: its name for people;
    ``bag``: the bag it belongs to, as the user named it; ``reader_name``: the backend's name
    (``describe()`` says which read each file); ``notes``: what people should know about how
    it was read; ``conns``: its topics (after :meth:`open`).
    """

    path: Path
    display: str
    bag: str
    reader_name: str
    notes: list[str]
    conns: list[StoredTopic]

    def __init__(
        self,
        path: Path,
        display: str,
        bag: str,
        message_zstd: bool,
        *,
        storage: str,
        tmp: Callable[[], Path],
    ) -> None: ...

    def open(self) -> None:
        """Open the file and list its topics; raises when this backend cannot read it."""

    def close(self) -> None:
        """Close the file (idempotent)."""

    def time_span(self) -> tuple[int, int] | None:
        """Receive times [ns] of the first and last message from the file's index, if any."""

    def messages(
        self, keys: set[tuple[str, str]], start: int | None, stop: int | None, lost: list[LostData]
    ) -> Iterator[Raw]:
        """Messages of the ``(topic, msgtype)`` keys with receive time in ``[start, stop)``
        [ns], in receive-time order; what cannot be read is appended to ``lost``."""
        ...


#: Backends per storage, tried in order. A fallback backend words how it took over
#: (``fallback_note``) and how it failed too (``fallback_failure(err)``).
READERS: Mapping[str, tuple[type[StorageFile], ...]] = {
    "mcap": (RosbagsFile, McapLibFile),
    "sqlite3": (RosbagsFile, SqliteSalvageFile),
    "ros1": (RosbagsFile,),
}


def open_storage_file(
    path: Path,
    display: str,
    bag: str,
    storage: str,
    *,
    message_zstd: bool,
    tmp: Callable[[], Path],
    lost: list[LostData],
) -> StorageFile | None:
    """Open ``path`` (a ``storage`` file, shown as ``display``, of ``bag``) with the first backend
    of :data:`READERS` that can; ``None`` (and the reason appended to ``lost``) when none can."""
    primary, *fallbacks = READERS[storage]
    handle = primary(path, display, bag, message_zstd, storage=storage, tmp=tmp)
    try:
        handle.open()
    except Exception as err:  # the next backend, else report the file
        handle.close()
        failures = []
        for backend in fallbacks:
            other = backend(path, display, bag, message_zstd, storage=storage, tmp=tmp)
            try:
                other.open()
            except Exception as err2:
                other.close()
                failures.append(backend.fallback_failure(err2))  # type: ignore[attr-defined]
                continue
            note = backend.fallback_note  # type: ignore[attr-defined]
            other.notes.insert(0, f"rosbags cannot open it ({err}); {note}")
            return other
        reason = "; ".join([f"cannot be read: {err}", *failures])
        lost.append(LostData(bag, display, reason))
        return None
    return handle
