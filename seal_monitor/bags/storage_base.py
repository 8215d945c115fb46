"""What the storage backends share: a stored topic, the raw message tuple, per-message zstd,
format sniffing and the rosbag2 metadata copy inside a storage file.

The backends (:mod:`.storage_rosbags`, :mod:`.storage_mcap`, :mod:`.storage_sqlite`) import
this module; :mod:`.storage` holds their protocol and the plugin table.
"""

from __future__ import annotations

import sqlite3
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..physics.safe_yaml import Refusal, load_yaml_tolerant
from .errors import LostData
from .qos import QosProfile

if sys.version_info >= (3, 14):  # pragma: no cover
    from compression import zstd
else:
    from backports import zstd

__all__ = [
    "MCAP_MAGIC",
    "ROS1_MAGIC",
    "SQLITE_MAGIC",
    "CHUNK_RATIO",
    "MAX_CHUNK_BYTES",
    "MIN_CHUNK_LIMIT_BYTES",
    "MAX_CUSTOM_DATA_BYTES",
    "MAX_MESSAGE_BYTES",
    "MAX_METADATA_BYTES",
    "SUFFIX_STORAGE",
    "MessageFile",
    "Raw",
    "StoredTopic",
    "bounded_decompress",
    "check_chunk_size",
    "chunk_size_limit",
    "clean_custom_data",
    "custom_data_from_file",
    "embedded_metadata",
    "message_compressed",
    "sniff",
    "zstd",
]

MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"
ROS1_MAGIC = b"#ROSBAG V2.0"
_ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"

#: Largest rosbag2 metadata text read (metadata.yaml or the copy in a storage file) [bytes].
MAX_METADATA_BYTES = 16 << 20
#: Largest ``custom_data`` accepted (keys and values together) [characters].
MAX_CUSTOM_DATA_BYTES = 1 << 20

#: Decompression bombs: a chunk may declare at most ``CHUNK_RATIO`` times its file's size
#: uncompressed, at least :data:`MIN_CHUNK_LIMIT_BYTES` and never more than
#: :data:`MAX_CHUNK_BYTES` [bytes] (rosbag2 writes chunks of about 1 MiB).
CHUNK_RATIO = 64
MIN_CHUNK_LIMIT_BYTES = 64 << 20
MAX_CHUNK_BYTES = 256 << 20
#: Largest message decompressed from a bag with per-message zstd [bytes] (a Waveform block of
#: ``max_block_samples`` is 1.6 MB).
MAX_MESSAGE_BYTES = 64 << 20

#: Storage of a file by its suffix.
SUFFIX_STORAGE = {".mcap": "mcap", ".db3": "sqlite3", ".bag": "ros1"}

#: One message as a storage file yields it: (receive time [ns], topic, msgtype, raw bytes).
Raw = tuple[int, str, str, Any]


@dataclass
class StoredTopic:
    """One topic (with one type) as a storage file or a bag's metadata holds it."""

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
        """``(topic, msgtype)``: how topics of several files are matched."""
        return (self.topic, self.msgtype)

    def copy(self) -> StoredTopic:
        """An independent copy (merging several files' views changes counts in place)."""
        return StoredTopic(
            self.topic,
            self.msgtype,
            self.defformat,
            self.msgdef,
            self.digest,
            self.count,
            self.qos,
            self.serialization,
        )


class MessageFile:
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
            return bounded_decompress(bytes(data), "zstd", MAX_MESSAGE_BYTES, what="message")
        except Exception as err:  # any decompression failure is a loss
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


def chunk_size_limit(file_size: int | None) -> int:
    """Largest uncompressed chunk [bytes] accepted in a file of ``file_size`` bytes (``None``:
    not known, the absolute limit)."""
    if file_size is None:
        return MAX_CHUNK_BYTES
    return min(MAX_CHUNK_BYTES, max(MIN_CHUNK_LIMIT_BYTES, CHUNK_RATIO * file_size))


def check_chunk_size(declared: int, file_size: int | None) -> None:
    """ValueError when a chunk declares more uncompressed bytes than
    :func:`chunk_size_limit` accepts (a decompression bomb, or a damaged header)."""
    limit = chunk_size_limit(file_size)
    if declared > limit:
        of = "" if file_size is None else f" for a file of {file_size} bytes"
        msg = (f"chunk declares {declared} bytes uncompressed, more than the {limit} "
               f"accepted{of} (decompression bomb or damaged header): not decompressed")
        raise ValueError(msg)


def bounded_decompress(data: bytes, compression: str, declared: int,
                       file_size: int | None = None, *, what: str = "chunk") -> bytes:
    """A chunk's records: ``data`` decompressed (``zstd``, ``lz4`` or ``""``: stored), never
    more than its ``declared`` uncompressed size [bytes] produced, however the compressed data
    or its frame header lie; ValueError when it would be more, or the declared size is more
    than :func:`check_chunk_size` accepts. Memory: the declared size, never more.
    ``what`` names it in the message (``chunk``, ``message``)."""
    check_chunk_size(declared, file_size)
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        reader = zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True)
        read = reader.read
    elif compression == "lz4":
        import lz4.frame

        dec = lz4.frame.LZ4FrameDecompressor()
        pending = [data]  # the input, given once; the decompressor keeps what it did not use

        def read(n: int) -> bytes:
            if dec.eof:
                return b""
            return dec.decompress(pending.pop() if pending else b"", max_length=n)
    else:
        msg = f"unsupported chunk compression {compression!r}"
        raise ValueError(msg)
    parts: list[bytes] = []
    total = 0
    while True:
        part = read(min(1 << 20, declared + 1 - total))
        if not part:
            break
        parts.append(part)
        total += len(part)
        if total > declared:
            msg = (f"{what} decompresses to more than the {declared} bytes uncompressed "
                   f"{'it declares' if what == 'chunk' else 'accepted'} (decompression bomb "
                   "or damaged data): not decompressed")
            raise ValueError(msg)
    return b"".join(parts)


def sniff(path: Path) -> str | None:
    """The storage of a file from its first bytes: ``mcap``, ``sqlite3``, ``ros1``, ``zstd``
    (a compressed file) or ``None``."""
    try:
        with path.open("rb") as f:
            head = f.read(16)
    except OSError:
        return None
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(SQLITE_MAGIC):
        return "sqlite3"
    if head.startswith(ROS1_MAGIC):
        return "ros1"
    if head.startswith(_ZSTD_MAGIC):
        return "zstd"
    return None


def embedded_metadata(path: Path, storage: str) -> Mapping[str, Any]:
    """The rosbag2 metadata copy inside a storage file (mcap record / sqlite3 table), or {}."""
    text = None
    try:
        if storage == "mcap":
            from mcap.reader import make_reader

            with path.open("rb") as f:
                for rec in make_reader(f).iter_metadata():
                    if rec.name == "rosbag2" and "serialized_metadata" in rec.metadata:
                        text = rec.metadata["serialized_metadata"]
                        break
        elif storage == "sqlite3":
            con = sqlite3.connect(f"file:{path}?immutable=1", uri=True)
            try:
                row = con.execute(
                    "SELECT metadata FROM metadata ORDER BY id DESC LIMIT 1"
                ).fetchone()
            finally:
                con.close()
            text = row[0] if row else None
    except Exception:  # the embedded metadata is optional
        return {}
    if not text or not isinstance(text, str) or len(text) > MAX_METADATA_BYTES:
        return {}
    try:
        doc, refusals = load_yaml_tolerant(text)
    except yaml.YAMLError:
        return {}
    info = doc
    if isinstance(doc, Mapping) and "rosbag2_bagfile_information" in doc:
        info = doc["rosbag2_bagfile_information"]
        refusals = [r for r in refusals if r.path[:1] == ("rosbag2_bagfile_information",)]
        refusals = [Refusal(r.path[1:], r.reason, r.line) for r in refusals]
    if not isinstance(info, Mapping):
        return {}
    if any(r.path[:1] != ("custom_data",) for r in refusals):
        return {}  # refused outside custom_data: the copy is not used
    if refusals:
        info = {**info, "custom_data": None}
    return info


def clean_custom_data(
    raw: Any, refusals: list[Refusal], where: str
) -> tuple[dict[str, str], str | None]:
    """A bag's ``custom_data`` (rosbag2: a map of strings to strings) as untrusted input:
    ``(data, None)`` when it is a mapping of scalars within :data:`MAX_CUSTOM_DATA_BYTES`,
    else ``({}, note)``: the whole custom_data treated as absent, the note saying why
    (``refusals``: the loader's, with paths inside custom_data)."""
    if refusals:
        why = refusals[0].describe() + (
            f" (and {len(refusals) - 1} more)" if len(refusals) > 1 else "")
        return {}, f"{where}: custom_data ignored: {why}"
    if raw is None:
        return {}, None
    if not isinstance(raw, Mapping):
        return {}, f"{where}: custom_data ignored: not a mapping of strings"
    out: dict[str, str] = {}
    size = 0
    for k, v in raw.items():
        if not isinstance(k, (str, int, float, bool)) or not isinstance(
            v, (str, int, float, bool, type(None))
        ):
            return {}, f"{where}: custom_data ignored: the value of {str(k)[:60]!r} is not text"
        key, value = str(k), str(v)
        size += len(key) + len(value)
        if size > MAX_CUSTOM_DATA_BYTES:
            return {}, (f"{where}: custom_data ignored: more than {MAX_CUSTOM_DATA_BYTES} "
                        "characters")
        out[key] = value
    return out, None


def custom_data_from_file(path: Path, storage: str) -> dict[str, str]:
    """custom_data from the rosbag2 metadata copy inside a storage file (no metadata.yaml);
    ``{}`` when it is missing or not acceptable (:func:`clean_custom_data`)."""
    return clean_custom_data(embedded_metadata(path, storage).get("custom_data"), [], "")[0]


def message_compressed(path: Path, storage: str) -> bool:
    """Whether a storage file's embedded metadata says its messages are zstd-compressed."""
    meta = embedded_metadata(path, storage)
    mode = str(meta.get("compression_mode") or "").lower()
    return mode == "message" and str(meta.get("compression_format") or "").lower() == "zstd"
