"""Reading bags: :class:`BagSource` opens one or several bags and yields their decoded messages
merged in receive-time order; :func:`read_scenario` reads the scenario a ``simulate`` bag holds.

Damaged data never stops the iteration: every readable message is delivered and what was lost
is raised (or recorded) at the end as :class:`~.errors.BagCorrupt`. See docs/bags.md.
"""

from __future__ import annotations

import heapq
import os
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path, PurePath
from typing import Any

from rosbags.typesys.store import Typestore

from .bag import Bag
from .errors import BagCorrupt, BagError, BagNotFound, BagTopicMissing, BagTypeMismatch, LostData
from .info import BagDescription, BagInfo, BagMessage, TopicInfo
from .scenario import Scenario
from .storage_base import Raw, StoredTopic
from .topics import match_topic
from .types import SCENARIO_KEY, WAVEFORM, Decoder, full_type, project_typestore

__all__ = ["BagSource", "read_scenario"]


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
        self._bags: list[Bag] = []
        self._tmpdir: tempfile.TemporaryDirectory[str] | None = None
        self._decoder: Decoder | None = None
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
        self._decoder = Decoder(self._typestore or project_typestore())
        try:
            for path in self.paths:
                bag = Bag(path, self._tmp)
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
    def _all_conns(self) -> list[tuple[Bag, StoredTopic]]:
        return [(bag, c) for bag in self._bags for c in bag.conns().values()]

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics of all bags by name (counts summed; ``None`` when a count is unknown)."""
        self._check()
        grouped: dict[str, list[tuple[Bag, StoredTopic]]] = {}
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
        """Each bag as opened."""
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
        """Receive time [ns] of the first message of all bags (``None``: not known)."""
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
                except ValueError as err:  # untrusted custom_data: ignored, with a note
                    note = f"custom_data {SCENARIO_KEY} ignored: {err}"
                    if note not in bag.notes:
                        bag.notes.append(note)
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
        found = match_topic(name, available)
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
        msgtype = full_type(msgtype) if msgtype else None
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
        self._decoder.check_definition(topic, msgtype, (c for _bag, c in self._all_conns()))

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
        conn_maps: list[dict[tuple[str, str], StoredTopic]] = []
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
            conn = conn_maps[idx].get((topic, mtype)) or StoredTopic(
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
                    _note_undecodable(new_lost, bag, topic, ts, store)
                    continue
                try:
                    msg = decoder.decode(store, conn, raw)
                except Exception as err:  # one bad message is a loss, not a crash
                    _note_undecodable(new_lost, bag, topic, ts, err)
                    continue
            self.messages_read += 1
            self.last_good_ns = ts
            yield BagMessage(topic, mtype, ts, msg, raw, bag.display, conn.serialization)
        lost = [*self._open_lost(names), *new_lost]
        self.lost.extend(new_lost)
        if lost:
            self.corruption = _corrupt(
                lost, self.describe().start_ns, self.messages_read, self.last_good_ns,
                self._expected,
            )
            if on_corrupt == "raise":
                raise self.corruption
        else:
            self.corruption = None

    def _open_lost(self, names: set[str]) -> list[LostData]:
        return [x for bag in self._bags for x in bag.lost if not x.topics or set(x.topics) & names]


def _tagged(idx: int, stream: Iterator[Raw]) -> Iterator[tuple[int, int, Raw]]:
    for raw in stream:
        yield raw[0], idx, raw


def read_scenario(path: str | os.PathLike[str]) -> Scenario | None:
    """The scenario stored in a bag written by :func:`write_scenario_bag` (None if none)."""
    with BagSource(path) as src:
        return src.scenario()


def _note_undecodable(
    lost: list[LostData], bag: Bag, topic: str, ts: int, err: Exception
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


def _corrupt(
    lost: list[LostData],
    t0: int | None,
    messages_read: int,
    last_good_ns: int | None,
    expected: int | None,
) -> BagCorrupt:
    """The :class:`BagCorrupt` summing up ``lost`` (times relative to ``t0`` [ns])."""
    bags = sorted({x.bag for x in lost})
    counts = [x.messages for x in lost]
    total = None if any(c is None for c in counts) else sum(c for c in counts if c is not None)
    if total is None and expected is not None and expected >= messages_read:
        total = expected - messages_read
    last = (
        "none"
        if last_good_ns is None
        else (
            f"{(last_good_ns - t0) / 1e9:.3f} s after the start"
            if t0 is not None
            else f"{last_good_ns} ns"
        )
    )
    head = (
        f"{', '.join(bags)}: part of the data could not be read; {messages_read} "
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
        messages_read=messages_read,
        last_good_ns=last_good_ns,
        lost=lost,
        expected_messages=expected,
    )
