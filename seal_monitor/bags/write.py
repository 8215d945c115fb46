"""Writing bags: :func:`write_scenario_bag` (a rosbag2 of a synthetic
:class:`~.scenario.Scenario`, the code behind ``seal-monitor simulate``) and
:class:`ResultBagWriter` (an analysis result bag, mcap).

Both write through :class:`BagWriter`, rosbags' rosbag2 writer whose mcap storage is the
``mcap`` library (chunk CRCs computed), into a hidden folder next to the destination that is
moved into place when complete. See docs/bags.md, "Writing".
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys.store import Typestore

from ..twin.names import ANGLE_TOPIC, AXIAL_TOPIC, DEFAULT_FRAME_IDS
from .errors import BagError, BagExists, BagWriteError
from .info import BagMessage
from .qos import QosProfile, default_qos
from .scenario import Scenario, generate_blocks
from .storage_mcap import McapStorageWriter
from .topics import qualify_topic
from .types import (
    GENERATOR_KEY,
    SCENARIO_KEY,
    TOPICS_KEY,
    WAVEFORM,
    build_message,
    full_type,
    project_typestore,
    stamp_to_ns,
)

__all__ = [
    "DEFAULT_LATENCY_S",
    "BagWriter",
    "ResultBagWriter",
    "WriteResult",
    "write_scenario_bag",
]

#: Default transport latency [s] added to a block's last-sample time for its receive timestamp.
DEFAULT_LATENCY_S = 0.0005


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
            raise BagWriteError(msg, path=self.path) from err
        self.overwrite = overwrite
        self.stage = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.partial-", dir=parent))
        self.target = self.stage / self.path.name

    def commit(self) -> None:
        """Move the staged bag into place (replacing the old one)."""
        if self.path.exists():
            _remove_bag(self.path)
        self.target.replace(self.path)
        shutil.rmtree(self.stage, ignore_errors=True)

    def abort(self) -> None:
        """Discard the staged bag."""
        shutil.rmtree(self.stage, ignore_errors=True)


class BagWriter(Writer):
    """rosbags' rosbag2 writer with the ``mcap`` library as its mcap storage plugin.

    rosbags writes metadata.yaml (version 9) and the sqlite3 storage; mcap files are written by
    :class:`~.storage_mcap.McapStorageWriter`, which fills in every chunk's CRC (rosbags' own
    mcap writer leaves them at 0, so no reader could tell a damaged chunk from a good one).
    """

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: McapStorageWriter}

    def close(self) -> None:
        """Close the bag; its metadata names the ROS distribution (``ros_distro: jazzy``, as
        rosbag2 writes it) where rosbags writes ``rosbags``, in metadata.yaml and in the copy
        the storage file keeps."""
        storage = self.storage
        if storage is not None:
            close_storage = storage.close

            def close_with_distro(version: int, metadata: str) -> None:
                close_storage(version, _with_distro(metadata))

            storage.close = close_with_distro  # type: ignore[method-assign]
        super().close()
        if self.metapath.is_file():
            self.metapath.write_text(_with_distro(self.metapath.read_text("utf8")), "utf8")


#: The ROS distribution the project's bags say they were written for.
ROS_DISTRO = "jazzy"


def _with_distro(metadata: str) -> str:
    return metadata.replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}")


def _open_writer(path: Path, storage: str, mode: CompressionMode) -> Writer:
    writer = BagWriter(path, version=9, storage_plugin=_storage_plugin(storage))
    if mode != CompressionMode.NONE:
        writer.set_compression(mode, CompressionFormat.ZSTD)
    return writer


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
    qos = [default_qos(WAVEFORM, qos_depth).to_rosbags()]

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
    ``header.stamp``. zstd chunk compression by default; chunk CRCs computed.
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
        msgtype = full_type(msgtype)
        if msgtype not in self.store.fielddefs:
            msg = f"unknown message type {msgtype!r}"
            raise ValueError(msg)
        if topic in self._conns:
            if self._conns[topic][1] != msgtype:
                msg = f"topic {topic} is already registered with type {self._conns[topic][1]}"
                raise ValueError(msg)
            return
        if qos is None:
            profiles = [default_qos(msgtype)]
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
                and full_type(msgtype) == value.msgtype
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
        msgtype = full_type(msgtype)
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
