"""The result of ``seal-monitor analyze`` (:func:`seal_monitor.bags.analyze.analyze_bag`) and its
JSON document: :class:`AnalysisResult` with its :class:`AlarmEpisode` list, :class:`Envelope`
traces, :class:`Spectrum` (with :class:`Peak` lines) and :class:`Zoom` windows.

Times are measurement times in s since the bag's start (the first analysed sample's stamp);
SI units throughout (m, rad, s, Hz).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["AlarmEpisode", "AnalysisResult", "Envelope", "Peak", "Spectrum", "Zoom", "to_json"]


@dataclass
class AlarmEpisode:
    """One alarm from its raise to its return (or to the end of the bag).

    ``onset_s``: measurement time the condition first crossed its setpoint, ``raised_s``: when
    the alarm was annunciated (after its on-delay), ``cleared_s``: when it returned (``None``:
    still active at the end of the bag); all in s since the bag's start. ``extreme`` is the
    extreme monitored value over the episode, in ``unit`` ("m", "ratio" or "" for state alarms).
    """

    alarm_id: str
    kind: str
    level: str
    channel: str
    onset_s: float
    raised_s: float
    cleared_s: float | None
    extreme: float
    unit: str
    setpoint: float
    text: str
    latched: bool = False
    first_out: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``onset``/``raised``/``cleared`` in s since the bag's start)."""
        return {
            "kind": self.kind,
            "level": self.level,
            "alarm_id": self.alarm_id,
            "channel": self.channel,
            "onset": _jt(self.onset_s),
            "raised": _jt(self.raised_s),
            "cleared": None if self.cleared_s is None else _jt(self.cleared_s),
            "extreme": _jf(self.extreme),
            "unit": self.unit,
            "setpoint": _jf(self.setpoint),
            "latched": self.latched,
            "first_out": self.first_out,
            "text": self.text,
        }


@dataclass
class Envelope:
    """Min/max/mean of a quantity in time bins (``t_s``: bin starts, s since the bag's start)."""

    bin_s: float
    t_s: np.ndarray
    vmin: np.ndarray
    vmax: np.ndarray
    vmean: np.ndarray


@dataclass
class Peak:
    """A dominant frequency of an input spectrum."""

    freq_hz: float
    psd: float  # power spectral density at the peak [unit^2/Hz]
    amplitude: float  # sinusoid amplitude estimate from the peak's power [unit]
    name: str  # e.g. "800.0 Hz" or "91.7 Hz (1x shaft, 5500 rpm)"

    def to_dict(self) -> dict[str, Any]:
        """JSON form (NaN and infinities as None)."""
        return {"freq_hz": _jf(self.freq_hz), "psd": _jf(self.psd),
                "amplitude": _jf(self.amplitude), "name": self.name}


@dataclass
class Spectrum:
    """Welch power spectral density of one input channel (Hann window, 50 % overlap)."""

    channel: str
    unit: str
    sample_rate_hz: float
    segments: int
    freqs_hz: np.ndarray
    psd: np.ndarray  # [unit^2/Hz], one-sided
    peaks: list[Peak]


@dataclass
class Zoom:
    """Full-resolution samples around one moment (the first alarm, or the smallest gap)."""

    reason: str
    t_mark_s: float  # the moment (s since the bag's start)
    t_s: np.ndarray
    gap_m: np.ndarray
    z0_m: np.ndarray  # rotor face axial displacement fed to the twin [m]
    separation_m: np.ndarray  # rotor ring lift-off or stator separation [m]


@dataclass
class AnalysisResult:
    """What :func:`analyze_bag` found; :meth:`to_dict` is the ``--json`` document."""

    bags: list[str]
    preset: str
    seal_file: str
    model: str
    model_type: str
    topics: dict[str, str | None]
    start_time_s: float  # epoch measurement time of the first sample (the time origin)
    duration_s: float  # measurement time covered (first to last sample + one period)
    bag_start_ns: int | None
    bag_end_ns: int | None
    blocks: int
    samples_in: int
    samples_processed: int
    samples_rejected: int
    samples_missing: int
    channels: dict[str, dict[str, Any]]
    gap_min_m: float
    gap_max_m: float
    gap_mean_m: float
    gap_min_time_s: float
    equilibrium_gap_m: float
    contact_gap_m: float
    separation_name: str  # "rotor ring lift-off", "stator ring separation" or ""
    separation_max_m: float
    alarms: list[AlarmEpisode]
    events: int
    reinitialisations: int
    model_faults: int
    lost: list[dict[str, Any]]
    damage: str  # the BagCorrupt message ("" when the bag was read completely)
    notes: list[str]
    scenario: dict[str, Any] | None
    setpoints: dict[str, dict[str, Any]]
    speed_rpm: float
    wall_s: float  # wall time of the analysis proper [s]
    setup_s: float = 0.0  # wall time to load the seal and build its model [s]
    out: str | None = None
    gap: Envelope | None = None
    separation: Envelope | None = None
    z0: Envelope | None = None
    block_table: dict[str, np.ndarray] = field(default_factory=dict)
    spectra: list[Spectrum] = field(default_factory=list)
    zoom_alarm: Zoom | None = None
    zoom_min_gap: Zoom | None = None

    @property
    def damaged(self) -> bool:
        """Part of the bag could not be read (the readable part was analysed)."""
        return bool(self.lost)

    def alarm_kinds(self, min_level: str = "ALERT") -> set[str]:
        """Kinds of the alarms raised at ``min_level`` or above."""
        rank = {"ALERT": 1, "DANGER": 2}
        return {a.kind for a in self.alarms if rank[a.level] >= rank[min_level]}

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of ``seal-monitor analyze --json``."""
        return {
            "bags": list(self.bags),
            "preset": self.preset,
            "seal_file": self.seal_file or None,
            "model": self.model,
            "model_type": self.model_type,
            "topics": dict(self.topics),
            "axial_only": self.topics.get("angle") is None,
            "start_time_s": self.start_time_s,
            "duration_s": _jf(self.duration_s),
            "blocks": self.blocks,
            "samples_in": self.samples_in,
            "samples_processed": self.samples_processed,
            "samples_rejected": self.samples_rejected,
            "samples_missing": self.samples_missing,
            "channels": self.channels,
            "gap_min_m": _jf(self.gap_min_m),
            "gap_max_m": _jf(self.gap_max_m),
            "gap_mean_m": _jf(self.gap_mean_m),
            "gap_min_time_s": _jt(self.gap_min_time_s),
            "equilibrium_gap_m": _jf(self.equilibrium_gap_m),
            "contact_gap_m": _jf(self.contact_gap_m),
            "separation": {"name": self.separation_name or None,
                           "max_m": _jf(self.separation_max_m)},
            "alarms": [a.to_dict() for a in self.alarms],
            "alarm_kinds": sorted(self.alarm_kinds()),
            "events": self.events,
            "reinitialisations": self.reinitialisations,
            "model_faults": self.model_faults,
            "damaged": self.damaged,
            "lost": self.lost,
            "damage": self.damage or None,
            "notes": list(self.notes),
            "dominant_frequencies": {
                s.channel: [p.to_dict() for p in s.peaks] for s in self.spectra
            },
            "scenario": self.scenario,
            "wall_s": round(self.wall_s, 3),
            "setup_s": round(self.setup_s, 3),
            "real_time_factor": _jf(self.duration_s / self.wall_s) if self.wall_s > 0 else None,
            "out": self.out,
        }


def _jt(x: float | None) -> float | None:
    """A time for JSON: s since the start, to 0.1 us (an epoch-based float64 carries about
    0.2 us anyway)."""
    v = _jf(x)
    return None if v is None else round(v, 7)


def _jf(x: float | None) -> float | None:
    """A float for JSON (NaN/inf become None)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def to_json(d: dict[str, Any]) -> str:
    """A dict as compact JSON with sorted keys (the result bag's metadata)."""
    return json.dumps(d, sort_keys=True)
