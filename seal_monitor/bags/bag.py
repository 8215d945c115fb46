"""One bag as the user named it: a rosbag2 directory, a storage file or a ROS 1 bag.

:class:`Bag` finds the bag's storage files (from metadata.yaml, else the directory's files, else
the file itself), decompresses zstd files, opens each file through the storage plugin table
(:func:`.storage.open_storage_file`) and merges the topics metadata.yaml lists with what the
files store (definitions, QoS). :class:`~.read.BagSource` reads one or several of them.

metadata.yaml is read here and not with rosbags' ``DirectoryReader``: that reader refuses the
whole bag when a storage file is missing, a key is missing or the serialization is not CDR,
where seal_monitor reads the files that are there and reports the rest as lost (and it matches
files to metadata by QoS too; docs/bags.md, "Quirks handled"). rosbags' parsers are used for
the parts they serve: :func:`rosbags.rosbag2.metadata.parse_qos` for the QoS profiles.
"""

from __future__ import annotations

import heapq
import shutil
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path, PurePath
from typing import Any

import yaml

from ..physics.safe_yaml import (
    Refusal,
    UntrustedFileError,
    YamlRefused,
    decode_utf8,
    load_yaml_tolerant,
    read_regular_file,
)
from .errors import BagCorrupt, BagNotFound, BagUnsupported, LostData
from .info import BagInfo
from .qos import parse_recorded_qos
from .storage import StorageFile, open_storage_file
from .storage_base import (
    MAX_METADATA_BYTES,
    SUFFIX_STORAGE,
    Raw,
    StoredTopic,
    clean_custom_data,
    custom_data_from_file,
    message_compressed,
    sniff,
    zstd,
)

__all__ = ["Bag"]

#: A zstd-compressed storage file is decompressed (to a temporary file) to at most
#: ``ZSTD_FILE_RATIO`` times its size, and at least :data:`MIN_ZSTD_FILE_LIMIT_BYTES`.
ZSTD_FILE_RATIO = 64
MIN_ZSTD_FILE_LIMIT_BYTES = 256 << 20


def _load_metadata(text: str) -> tuple[Any, list[Refusal]]:
    """metadata.yaml parsed (:func:`.load_yaml_tolerant`). Nesting too deep for the scanner
    refuses the whole text; when it lies in ``custom_data``, the text is parsed again without
    that block (rosbag2 writes block style: the block is the lines indented deeper than its
    key) and the refusal kept, so the bag is read without its custom_data."""
    try:
        return load_yaml_tolerant(text)
    except YamlRefused as err:
        lines = text.splitlines()
        start = next((i for i, ln in enumerate(lines) if ln.lstrip().startswith("custom_data:")),
                     None)
        if start is None:
            raise
        indent = len(lines[start]) - len(lines[start].lstrip())
        end = start + 1
        while end < len(lines) and (not lines[end].strip() or
                                    len(lines[end]) - len(lines[end].lstrip()) > indent):
            end += 1
        kept = [*lines[:start], " " * indent + "custom_data: {}", *lines[end:]]
        doc, refusals = load_yaml_tolerant("\n".join(kept))
        return doc, [*refusals, Refusal(("rosbag2_bagfile_information", "custom_data"),
                                        err.reason, err.line)]


class Bag:
    """One bag as the user named it: a rosbag2 directory, a storage file or a ROS 1 bag."""

    def __init__(self, path: Path, tmp: Callable[[], Path]) -> None:
        self.path = path
        self.display = str(path)
        self._tmp = tmp
        self.files: list[StorageFile] = []
        self.lost: list[LostData] = []
        self.notes: list[str] = []
        self.meta_topics: dict[tuple[str, str], StoredTopic] = {}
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
        """Find and open the storage files; raises BagNotFound, BagUnsupported, or BagCorrupt
        when no file of the bag can be read."""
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
                message_zstd = message_compressed(file, storage)
            self._open_file(
                file,
                storage,
                message_zstd=message_zstd,
                file_zstd=file_zstd or file.suffix == ".zstd",
            )

    def _read_metadata(self, meta: Path) -> Mapping[str, Any]:
        top = "rosbag2_bagfile_information"
        try:
            raw = read_regular_file(meta, MAX_METADATA_BYTES, what="bag's metadata.yaml")
            doc, refusals = _load_metadata(decode_utf8(raw, what="bag's metadata.yaml"))
            info = doc[top]
        except UntrustedFileError as err:
            msg = f"{meta}: cannot read the bag's metadata: {err}"
            raise BagCorrupt(msg, path=self.path) from None
        except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
            msg = f"{meta}: cannot read the bag's metadata ({type(err).__name__}: {err})"
            raise BagCorrupt(msg, path=self.path) from err
        if not isinstance(info, Mapping):
            msg = f"{meta}: invalid bag metadata"
            raise BagCorrupt(msg, path=self.path)
        outside = [r for r in refusals if r.path[:2] != (top, "custom_data")]
        if outside:
            msg = f"{meta}: cannot read the bag's metadata: {outside[0].describe()}"
            raise BagCorrupt(msg, path=self.path)
        self.meta_version = info.get("version")
        self.ros_distro = info.get("ros_distro")
        custom_refused = [Refusal(r.path[2:], r.reason, r.line) for r in refusals]
        self.custom, note = clean_custom_data(info.get("custom_data"), custom_refused,
                                              "metadata.yaml")
        if note:
            self.notes.append(note)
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
                qos = parse_recorded_qos(tm.get("offered_qos_profiles") or [])
                conn = StoredTopic(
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
        kind = SUFFIX_STORAGE.get(path.suffix) or sniff(path)
        file_zstd = False
        if path.suffix == ".zstd" or kind == "zstd":
            file_zstd = True
            inner = path.name[: -len(".zstd")] if path.suffix == ".zstd" else path.name
            kind = SUFFIX_STORAGE.get(PurePath(inner).suffix)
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
        message_zstd = not file_zstd and kind != "ros1" and message_compressed(path, kind)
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
                limit = max(MIN_ZSTD_FILE_LIMIT_BYTES, ZSTD_FILE_RATIO * file.stat().st_size)
                with (
                    file.open("rb") as src,
                    zstd.open(src, "rb") as zin,
                    readable.open("wb") as out,
                ):
                    written = 0
                    while block := zin.read(min(1 << 20, limit + 1 - written)):
                        out.write(block)
                        written += len(block)
                        if written > limit:
                            out.truncate(limit)
                            msg = (f"it decompresses to more than {limit} bytes, "
                                   f"{ZSTD_FILE_RATIO} times its size (decompression bomb?)")
                            raise ValueError(msg)
            except Exception as err:  # a damaged compressed file: read what came out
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
        handle = open_storage_file(
            readable,
            file.name,
            self.display,
            storage,
            message_zstd=message_zstd,
            tmp=self._tmp,
            lost=self.lost,
        )
        if handle is not None:
            self.files.append(handle)

    def close(self) -> None:
        """Close every storage file."""
        for f in self.files:
            f.close()
        self.files.clear()

    # -- contents --------------------------------------------------------------------------------
    def conns(self) -> dict[tuple[str, str], StoredTopic]:
        """Topics of this bag, metadata.yaml's view completed with the files' definitions."""
        out: dict[tuple[str, str], StoredTopic] = {}
        for key, meta in self.meta_topics.items():
            out[key] = StoredTopic(
                meta.topic, meta.msgtype, "", "", meta.digest, meta.count, meta.qos,
                meta.serialization,
            )
        from_files: dict[tuple[str, str], StoredTopic] = {}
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
                    from_files[c.key] = c.copy()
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
        """rosbag2 ``custom_data``: metadata.yaml's, else the first storage file's copy."""
        if self.custom:
            return dict(self.custom)
        for f in self.files:
            data = custom_data_from_file(f.path, self.storage)
            if data:
                return data
        return {}

    def info(self) -> BagInfo:
        """The bag as opened (times [ns] from metadata.yaml, else from the files' indexes)."""
        conns = self.conns()
        counts = [c.count for c in conns.values()]
        count = (
            self.meta_count
            if self.meta_count is not None
            else (None if any(c is None for c in counts) else sum(counts))
        )
        start, end = self.meta_start, self.meta_end
        if start is None:
            spans = [span for f in self.files if (span := f.time_span()) is not None]
            if spans:
                start, end = min(a for a, _ in spans), max(b for _, b in spans)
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
        """Messages of every storage file, merged in receive-time order."""
        streams = [f.messages(keys, start, stop, lost) for f in self.files]
        if len(streams) == 1:
            return streams[0]
        return heapq.merge(*streams, key=lambda r: r[0])
