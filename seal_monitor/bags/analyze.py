"""Offline analysis of a recorded bag through the same monitor the live node runs (no rclpy).

:func:`analyze_bag` streams a bag's ``Waveform`` topics (merged in receive-time order by
:class:`seal_monitor.bags.BagSource`) through one :class:`seal_monitor.twin.monitor.SealMonitor`
driven by the same :class:`seal_monitor.twin.feed.MonitorFeed` loop as the live node: each axial
block is pushed on ``axial``, each angle block on ``angle``; the outputs they release go, with
their events, then the events produced outside a block, then the standing alarms when they
changed, to an :class:`AnalyzeSink`, which feeds the bounded accumulators
(:mod:`seal_monitor.bags.accumulators`) and, with ``out``, writes a result bag. Where the node
runs timers on its clock (``tick`` every 0.1 s and ``/diagnostics`` every second), the analysis
fires them on measurement time (:class:`seal_monitor.twin.feed.TickClock`), just before the
first block reaching them.

Memory stays bounded whatever the bag's length: nothing per sample of the whole bag is kept.
What is kept: per-block summaries and min/max envelopes of the gap, the ring separation and the
input at 10 ms resolution (coarsened by merging neighbouring bins when they grow past a limit),
a streamed Welch spectrum of each input, and full-resolution windows around the first alarm and
around the smallest gap (for the report's zoom).

Times in the result are **measurement times in seconds since the bag's start**, the start being
the measurement time (header stamp) of the first sample analysed (``start_time_s``, epoch s).
SI units throughout (m, rad, s, Hz). The result types are in :mod:`seal_monitor.bags.results`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..twin import outputs
from ..twin.alarms import AlarmEvent, StandingAlarms
from ..twin.diagnostics import compose, standard_tasks
from ..twin.feed import MonitorFeed, NullSink
from ..twin.monitor import MonitorConfig, MonitorOutput, SealMonitor, load_spec
from ..twin.names import (
    ALARMS_TOPIC,
    ANGLE_TOPIC,
    AXIAL_TOPIC,
    DEFAULT_PRESET,
    DIAG_TOPIC,
    GAP_TOPIC,
    NODE_NAME,
    STATE_TOPIC,
)
from . import (
    ALARM_STATE,
    DIAGNOSTIC_ARRAY,
    GAP_PREDICTION,
    SEAL_ALARM,
    WAVEFORM,
    BagCorrupt,
    BagMessage,
    BagSource,
    BagTopicMissing,
    LostData,
    ResultBagWriter,
    qualify_topic,
    stamp_to_ns,
)
from .accumulators import (
    EnvelopeAcc,
    Welch,
    bin_plan,
    find_peaks,
)
from .analysis_state import AnalysisState
from .results import AlarmEpisode, AnalysisResult, Envelope, Peak, Spectrum, Zoom, to_json

__all__ = [
    "DEFAULT_PRESET",
    "AlarmEpisode",
    "AnalysisResult",
    "AnalyzeSink",
    "Envelope",
    "Peak",
    "Spectrum",
    "Zoom",
    "analyze_bag",
    "contact_gap_m",
]

# The accumulators under the names they had here (tests reach them).
_EnvelopeAcc = EnvelopeAcc
_Welch = Welch
_bin_plan = bin_plan
_find_peaks = find_peaks

#: The extra /diagnostics value that tells a result bag's from the node's.
DIAG_SOURCE = {"source": "seal-monitor analyze"}


def contact_gap_m(mon: SealMonitor) -> float:
    """Gap at which asperity contact of the faces sets in [m] (0 for a contact seal)."""
    return mon.contact_gap_m


def _stamp_s(msg: Any) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _samples(msg: Any) -> np.ndarray:
    return np.asarray(msg.samples, dtype=np.float64)


def _namespace_of(topic: str) -> str:
    """The namespace a node would run in to subscribe ``topic`` as rotor/axial_displacement."""
    suffix = "/" + AXIAL_TOPIC
    return topic[: -len(suffix)] if topic.endswith(suffix) else ""


def _resolve(src: BagSource, axial_topic: str, angle_topic: str | None, angle_explicit: bool,
             notes: list[str]) -> tuple[str, str | None]:
    if not src.waveform_topics():
        src.check_topics(None, msgtype=WAVEFORM)  # raises BagTopicMissing listing the holdings
    try:
        axial = src.check_topics([axial_topic], msgtype=WAVEFORM)[0]
    except BagTopicMissing as err:
        wave = ", ".join(src.waveform_topics())
        raise BagTopicMissing(
            f"{err} (its Waveform topics: {wave}; choose one with --axial-topic)",
            missing=err.missing, available=err.available) from None
    angle = None
    if angle_topic:
        try:
            angle = src.check_topics([angle_topic], msgtype=WAVEFORM)[0]
        except BagTopicMissing:
            if angle_explicit:
                raise
            notes.append(f"no {angle_topic} topic: analysed axial-only (as the node with "
                         "use_angle:=false)")
    if angle == axial:
        raise BagTopicMissing(f"the axial and angle topics are both {axial}",
                              missing=[angle_topic or ""], available={})
    return axial, angle




def _lost_dict(x: LostData, t0_ns: int | None) -> dict[str, Any]:
    def rel(ns: int | None) -> float | None:
        if ns is None or t0_ns is None:
            return None
        return (ns - t0_ns) / 1e9

    return {"bag": x.bag, "file": x.file, "reason": x.reason,
            "start": rel(x.start_ns), "end": rel(x.end_ns), "messages": x.messages,
            "topics": list(x.topics), "text": x.describe(t0_ns)}


def _copy_input(writer: ResultBagWriter, m: BagMessage) -> None:
    """Copy an input message (CDR byte for byte; other serializations re-encoded)."""
    if m.serialization == "cdr" and m.raw is not None:
        writer.write(m.topic, m, msgtype=WAVEFORM)
        return
    msg = m.msg
    writer.write_waveform(m.topic, stamp_to_ns(msg.header.stamp), msg.header.frame_id,
                          float(msg.sample_rate_hz), _samples(msg), log_time_ns=m.log_time_ns)



@dataclass
class _Topics:
    """The fully qualified output topics of one result bag."""

    gap: str
    alarms: str
    state: str


class AnalyzeSink(NullSink):
    """The :class:`~seal_monitor.twin.feed.Sink` of ``analyze``: every output and event into
    the accumulators (``acc``), and with a ``writer`` into the result bag as the node would
    publish them, at log time :attr:`log_ns` [ns] (the input message's, or a timer's)."""

    def __init__(self, mon: SealMonitor, acc: AnalysisState, cfg: MonitorConfig, sep_name: str,
                 node_fqn: str, writer: ResultBagWriter | None, topics: _Topics | None,
                 on_output: Callable[[MonitorOutput], None] | None = None) -> None:
        self.mon = mon
        self.acc = acc
        self.cfg = cfg
        self.sep_name = sep_name
        self.node_fqn = node_fqn
        self.writer = writer
        self.topics = topics
        self.user_on_output = on_output
        #: measurement time of the first sample (epoch s; None until the first block)
        self.origin: float | None = None
        #: log time of what is written now [ns]
        self.log_ns = 0

    def on_output(self, out: MonitorOutput) -> None:
        """Accumulate one output; write its ``seal/gap``."""
        self.acc.output(self.mon, out, self.origin or 0.0, self.cfg, self.sep_name)
        if self.user_on_output is not None:
            self.user_on_output(out)
        if self.writer is not None:
            assert self.topics is not None
            self.writer.write(self.topics.gap, outputs.gap_prediction(self.mon, out),
                              msgtype=GAP_PREDICTION, log_time_ns=self.log_ns)

    def on_events(self, events: Sequence[AlarmEvent]) -> None:
        """Accumulate the events (alarm episodes); write them on ``seal/alarms``."""
        for ev in events:
            self.acc.event(self.mon, ev, self.origin or 0.0)
            if self.writer is not None:
                assert self.topics is not None
                self.writer.write(self.topics.alarms, outputs.seal_alarm(ev),
                                  msgtype=SEAL_ALARM, log_time_ns=self.log_ns)

    def on_state(self, standing: StandingAlarms) -> None:
        """Write the standing alarms on ``seal/alarm_state``."""
        if self.writer is not None:
            assert self.topics is not None
            self.writer.write(self.topics.state,
                              outputs.alarm_state(standing, now_s=self.log_ns * 1e-9),
                              msgtype=ALARM_STATE, log_time_ns=self.log_ns)

    def on_timer(self, t_s: float) -> None:
        """A timer at measurement time ``t_s`` [s]: what follows is logged then."""
        self.log_ns = round(t_s * 1e9)

    def on_diagnostics(self, t_s: float) -> None:
        """Write /diagnostics as the node publishes it (a new window each period)."""
        if self.writer is not None:
            self.writer.write(DIAG_TOPIC, _diagnostics(self.mon, t_s, self.node_fqn),
                              msgtype=DIAGNOSTIC_ARRAY, log_time_ns=self.log_ns)


def _diagnostics(mon: SealMonitor, t_s: float, node_fqn: str) -> dict[str, Any]:
    """/diagnostics as the node publishes it (a new window each period)."""
    return compose(mon, t_s, node_fqn, standard_tasks(DIAG_SOURCE), reset_window=True)


def _open_writer(out: str | Path, overwrite: bool, src: BagSource, paths: list[str | Path],
                 preset: str, seal_file: str, axial: str, angle: str | None, ns: str
                 ) -> tuple[ResultBagWriter, _Topics]:
    """The result bag: the input topics (with their recorded QoS) and the node's outputs."""
    writer = ResultBagWriter(out, overwrite=overwrite, custom_data={
        "seal_monitor.generator": "seal-monitor analyze",
        "seal_monitor.analysis": to_json({"bags": [str(p) for p in paths], "preset": preset,
                                          "seal_file": seal_file, "axial": axial,
                                          "angle": angle}),
    })
    try:
        topics_info = src.topics
        for name in (axial, angle):
            if name:
                writer.add_topic(name, WAVEFORM, qos=topics_info[name].qos or None)
        topics = _Topics(qualify_topic(GAP_TOPIC, ns), qualify_topic(ALARMS_TOPIC, ns),
                         qualify_topic(STATE_TOPIC, ns))
        writer.add_topic(topics.gap, GAP_PREDICTION)
        writer.add_topic(topics.alarms, SEAL_ALARM)
        writer.add_topic(topics.state, ALARM_STATE)
        writer.add_topic(DIAG_TOPIC, DIAGNOSTIC_ARRAY)
    except BaseException:
        writer.abort()
        raise
    return writer, topics


@dataclass
class _Run:
    """What streaming the bag found besides the accumulators."""

    origin: float | None
    t_end: float
    corruption: BagCorrupt | None


def _stream(src: BagSource, feed: MonitorFeed, sink: AnalyzeSink, axial: str,
            angle: str | None, start_ns: int | None, span_ns: int,
            progress: Callable[[float, float], None] | None) -> _Run:
    """Every Waveform message through the feed, in receive-time order; then the flush."""
    writer = sink.writer
    acc = sink.acc
    cfg = sink.cfg
    last_log_ns = start_ns or 0
    last_progress = 0.0
    sink.log_ns = start_ns or 0
    feed.publish_state()  # the node publishes its (empty) standing alarms at start
    names = [n for n in (axial, angle) if n]
    t_end = -math.inf
    for m in src.messages(names, msgtype=WAVEFORM, on_corrupt="record"):
        msg = m.msg
        t0 = _stamp_s(msg)
        x = _samples(msg)
        fs = float(msg.sample_rate_hz)
        if sink.origin is None and math.isfinite(t0):
            sink.origin = t0
        blk_end = t0 + (x.size - 1) / fs if x.size and fs > 0 and math.isfinite(fs) else t0
        if math.isfinite(blk_end):
            t_end = max(t_end, blk_end + (1.0 / fs if fs > 0 else 0.0))
            feed.advance(blk_end)
        if writer is not None:
            _copy_input(writer, m)
        sink.log_ns = m.log_time_ns
        if m.topic == axial:
            acc.input(t0, x, fs, "axial", cfg)
            feed.push("axial", t0, fs, x, msg.header.frame_id)
        else:
            acc.input(t0, x, fs, "angle", cfg)
            feed.push("angle", t0, fs, x)
        last_log_ns = m.log_time_ns
        if progress is not None and span_ns > 0:
            now = time.perf_counter()
            if now - last_progress > 0.1:
                last_progress = now
                origin = sink.origin
                progress(min(max((m.log_time_ns - (start_ns or 0)) / span_ns, 0.0), 1.0),
                         (t_end - origin) if origin is not None else 0.0)
    sink.log_ns = last_log_ns
    feed.flush()
    acc.flush()
    return _Run(sink.origin, t_end, src.corruption)


def _channels(mon: SealMonitor) -> dict[str, dict[str, Any]]:
    """The per-channel sample accounting of the result."""
    diag = mon.diagnostics()
    chans = {ch: {k: diag[ch][k] for k in ("samples_received", "samples_processed",
                                           "samples_rejected", "samples_missing", "blocks",
                                           "blocks_rejected", "sample_rate_hz")}
             for ch in ("axial", "angle")}
    for ch in chans.values():
        if isinstance(ch["sample_rate_hz"], float) and not math.isfinite(ch["sample_rate_hz"]):
            ch["sample_rate_hz"] = None
    return chans


def analyze_bag(
    paths: str | Path | Sequence[str | Path],
    *,
    preset: str = "",
    seal_file: str = "",
    axial_topic: str = AXIAL_TOPIC,
    angle_topic: str | None = ANGLE_TOPIC,
    angle_explicit: bool = False,
    config: MonitorConfig | None = None,
    out: str | Path | None = None,
    overwrite: bool = False,
    progress: Callable[[float, float], None] | None = None,
    on_output: Callable[[MonitorOutput], None] | None = None,
    trace_bin_s: float = 0.01,
    zoom_pre_s: float = 0.1,
    zoom_post_s: float = 0.25,
    welch_nperseg: int = 4096,
) -> AnalysisResult:
    """Run the seal twin over the ``Waveform`` topics of one or several bags at full speed.

    ``paths``: bag(s), merged in time order. ``preset`` or ``seal_file`` chooses the seal (the
    node's default preset when neither is given). ``axial_topic`` / ``angle_topic``: names as
    recorded or relative (``rotor/angle`` matches ``/ns/rotor/angle``); ``angle_topic=None``
    runs axial-only (as the node with ``use_angle:=false``); a missing default angle topic
    also runs axial-only, a missing ``angle_explicit`` one is an error. ``config``: the
    monitor's settings (defaults: the node's). ``out``: write a result bag there (inputs copied,
    ``seal/gap``, ``seal/alarms``, ``seal/alarm_state``, ``/diagnostics``; mcap).
    ``progress(fraction, measurement_s)`` is called now and then; ``on_output`` gets every
    :class:`MonitorOutput` (for tests; the analysis itself keeps none). ``trace_bin_s`` [s]:
    the envelopes' bin width; ``zoom_pre_s`` / ``zoom_post_s`` [s]: the zoom windows;
    ``welch_nperseg``: the spectra's segment length [samples].

    Raises :class:`seal_monitor.bags.BagError` subclasses for bags it cannot analyse at all
    (not found, not a bag, nothing readable, topics missing, other message types) and
    ``ValueError`` (``PresetError``) for a bad seal. A bag that is damaged part-way is analysed
    as far as it can be read: the result's ``lost`` / ``damage`` say what was lost.
    """
    setup0 = time.perf_counter()
    if not preset and not seal_file:
        preset = DEFAULT_PRESET
    spec = load_spec(preset if not seal_file else "", seal_file)
    cfg = config or MonitorConfig()
    if angle_topic is None:
        cfg.use_angle = False
    notes: list[str] = []
    three = spec.model_type == "three_mass"
    contact = spec.model_type == "contact_single"
    sep_name = "rotor ring lift-off" if three else ("stator ring separation" if contact else "")
    speed_rpm = float(spec.get("operating_point.speed_rpm", 0.0) or 0.0)

    paths_list = [paths] if isinstance(paths, (str, Path)) else list(paths)
    src = BagSource(paths_list)
    src.open()
    writer: ResultBagWriter | None = None
    try:
        axial, angle = _resolve(src, axial_topic, angle_topic if cfg.use_angle else None,
                                angle_explicit, notes)
        if angle is None:
            # no angle in the bag: analyse as a node configured axial-only (use_angle false),
            # which processes each axial block at once instead of waiting for an angle
            cfg.use_angle = False
        mon = SealMonitor(spec, cfg)
        job = _Job(paths_list, spec.name, spec.model_type, str(seal_file) if seal_file else "",
                   axial, angle, notes, sep_name, speed_rpm, mon.equilibrium_gap_m,
                   out=str(out) if out is not None else None, setup0=setup0)
        desc = src.describe()
        job.desc = desc
        if desc.scenario is not None and desc.scenario.speed_rpm > 0:
            job.speed_rpm = desc.scenario.speed_rpm
        start_ns, end_ns = desc.start_ns, desc.end_ns
        span_ns = (end_ns - start_ns) if start_ns is not None and end_ns is not None else 0
        ns = _namespace_of(axial)
        node_fqn = f"{ns}/{NODE_NAME}" if ns else f"/{NODE_NAME}"
        topics = None
        if out is not None:
            writer, topics = _open_writer(out, overwrite, src, paths_list, preset, seal_file,
                                          axial, angle, ns)
        acc = AnalysisState(trace_bin_s, zoom_pre_s, zoom_post_s, welch_nperseg)
        sink = AnalyzeSink(mon, acc, cfg, sep_name, node_fqn, writer, topics, on_output)
        run = _stream(src, MonitorFeed(mon, sink), sink, axial, angle, start_ns, span_ns,
                      progress)
        if writer is not None:
            writer.close()
            writer = None
        if progress is not None:
            progress(1.0, (run.t_end - run.origin) if run.origin is not None else 0.0)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    finally:
        src.close()
    return _result(job, mon, acc, run)


@dataclass
class _Job:
    """What one analysis was asked and set up (for its result)."""

    paths: list[str | Path]
    preset: str  # the seal's name
    model_type: str
    seal_file: str
    axial: str
    angle: str | None
    notes: list[str]
    sep_name: str
    speed_rpm: float
    equilibrium_gap_m: float
    out: str | None
    setup0: float  # perf_counter at the start of the set-up [s]
    wall0: float = field(default_factory=time.perf_counter)  # ... of the analysis proper [s]
    desc: Any = None  # the bags' BagDescription


def _result(job: _Job, mon: SealMonitor, acc: AnalysisState, run: _Run) -> AnalysisResult:
    """The :class:`AnalysisResult` of a finished run (raises when nothing was readable)."""
    corruption = run.corruption
    origin = run.origin
    if origin is None:
        raise BagTopicMissing(
            f"{', '.join(str(p) for p in job.paths)}: no readable {job.axial} message"
            + (f" ({corruption})" if corruption is not None else ""),
            missing=[job.axial], available={})
    desc = job.desc
    scenario = desc.scenario
    sep_name = job.sep_name
    shaft_hz = job.speed_rpm / 60.0
    episodes = acc.finish_alarms(mon, origin)
    chans = _channels(mon)
    lost = [] if corruption is None else [_lost_dict(x, desc.start_ns) for x in corruption.lost]
    spectra = [s for s in (acc.welch["axial"].result("axial", "m", shaft_hz),
                           acc.welch["angle"].result("angle", "rad", shaft_hz)
                           if job.angle else None) if s is not None]
    notes = job.notes
    notes.extend(dict.fromkeys(mon.notes))
    return AnalysisResult(
        bags=[str(p) for p in job.paths],
        preset=job.preset,
        seal_file=job.seal_file,
        model=mon.model_name,
        model_type=job.model_type,
        topics={"axial": job.axial, "angle": job.angle},
        start_time_s=origin,
        duration_s=run.t_end - origin,
        bag_start_ns=desc.start_ns,
        bag_end_ns=desc.end_ns,
        blocks=acc.blocks,
        samples_in=sum(c["samples_received"] for c in chans.values()),
        samples_processed=sum(c["samples_processed"] for c in chans.values()),
        samples_rejected=sum(c["samples_rejected"] for c in chans.values()),
        samples_missing=sum(c["samples_missing"] for c in chans.values()),
        channels=chans,
        gap_min_m=acc.gap_min,
        gap_max_m=acc.gap_max,
        gap_mean_m=acc.gap_sum / acc.gap_n if acc.gap_n else math.nan,
        gap_min_time_s=acc.gap_min_t,
        equilibrium_gap_m=job.equilibrium_gap_m,
        contact_gap_m=contact_gap_m(mon),
        separation_name=sep_name,
        separation_max_m=acc.sep_max if sep_name else math.nan,
        alarms=episodes,
        events=acc.n_events,
        reinitialisations=mon.reinitialisations,
        model_faults=mon.model_faults,
        lost=lost,
        damage=str(corruption) if corruption is not None else "",
        notes=notes,
        scenario=scenario.to_dict() if scenario is not None else None,
        setpoints={aid: sp.to_dict() for aid, sp in mon.alarms.setpoints.items()},
        speed_rpm=job.speed_rpm,
        wall_s=time.perf_counter() - job.wall0,
        setup_s=job.wall0 - job.setup0,
        out=job.out,
        gap=acc.env_gap.result(),
        separation=acc.env_sep.result() if sep_name else None,
        z0=acc.env_z0.result(),
        block_table=acc.table.result(),
        spectra=spectra,
        zoom_alarm=acc.zoom_alarm.result(),
        zoom_min_gap=acc.zoom_min.result(),
    )
