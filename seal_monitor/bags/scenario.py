"""Synthetic measured rotor motion for ``seal-monitor simulate`` (numpy only).

A :class:`Scenario` describes what the two probes of a seal would measure: the rotor face axial
displacement ``z0`` [m] (positive towards the stator ring, closing the faces) and the rotor face
tilt angle ``a0`` [rad], as the sum of

- sinusoidal vibration components (``axial``, ``angular``), optionally ramped in smoothly over
  ``ramp_s`` seconds (raised cosine) so a vibration starts without a step;
- shaft-synchronous runout harmonics at ``order * speed_rpm / 60`` Hz (``runout_axial``,
  ``runout_angular``; not ramped: runout is there as soon as the shaft turns);
- broadband (white, Gaussian) probe noise of a given RMS (``noise_axial_m``, ``noise_angle_rad``);
- a slow linear drift (``drift_axial_m_s``, ``drift_angle_rad_s``) and a DC offset
  (``offset_axial_m``, ``offset_angle_rad``).

Time inside a scenario runs from 0 at the first sample; ``t0_s`` is the absolute epoch time of
that sample, used for the bag's stamps (a fixed default so that bags are reproducible).

:func:`generate_blocks` streams the series in blocks of ``block_s`` without ever building the
whole series: memory is bounded whatever the duration. Every sample is computed inside fixed
internal frames of :data:`FRAME_SAMPLES` samples, and the noise of a frame is drawn from a
generator keyed by ``(seed, channel, frame index)``, so the value of the sample at a given time is
bit-identical whatever the block length, and does not change when the duration is extended.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

__all__ = [
    "DEFAULT_T0_S",
    "FRAME_SAMPLES",
    "AngularComponent",
    "AngularRunout",
    "AxialComponent",
    "AxialRunout",
    "Block",
    "Scenario",
    "generate_blocks",
    "generate_samples",
    "load_scenario",
    "save_scenario",
]

#: Default absolute time of the first sample: 2023-11-14T22:13:20Z, a whole second, so that bag
#: stamps are exact integers of nanoseconds and reproducible.
DEFAULT_T0_S = 1_700_000_000.0

#: Size of the internal computation frames (samples). Part of the reproducibility contract: the
#: noise drawn for a seed depends on it, so changing it changes every noisy bag.
FRAME_SAMPLES = 16384
#: Longest scenario text read (JSON from a bag's custom_data, a scenario file) [characters].
MAX_SCENARIO_CHARS = 1 << 20

_CHANNEL_AXIAL = 0
_CHANNEL_ANGLE = 1


def _finite(name: str, value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        msg = f"{name} must be a number, got {value!r}"
        raise ValueError(msg) from None
    if not math.isfinite(out):
        msg = f"{name} must be finite, got {value!r}"
        raise ValueError(msg)
    return out


def _non_negative(name: str, value: Any) -> float:
    out = _finite(name, value)
    if out < 0:
        msg = f"{name} must be >= 0, got {out!r}"
        raise ValueError(msg)
    return out


def _check_keys(kind: str, data: Mapping[str, Any], allowed: Sequence[str]) -> None:
    if not isinstance(data, Mapping):
        msg = f"{kind} must be a mapping, got {type(data).__name__}"
        raise ValueError(msg)
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        msg = (
            f"{kind}: unknown key(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(allowed)}"
        )
        raise ValueError(msg)


def _order(value: Any) -> int:
    if isinstance(value, bool) or not float(_finite("order", value)).is_integer():
        msg = f"runout order must be a whole number, got {value!r}"
        raise ValueError(msg)
    out = int(value)
    if out < 1:
        msg = f"runout order must be >= 1, got {out}"
        raise ValueError(msg)
    return out


class _Item:
    """Validation shared by the component and runout dataclasses, field by field in order:
    ``order`` a whole number >= 1, ``phase_rad`` finite, the others (frequency, amplitude)
    finite and >= 0."""

    def __post_init__(self) -> None:
        for fld in dataclasses.fields(self):
            value = getattr(self, fld.name)
            if fld.name == "order":
                value = _order(value)
            elif fld.name == "phase_rad":
                value = _finite(fld.name, value)
            else:
                value = _non_negative(fld.name, value)
            object.__setattr__(self, fld.name, value)


@dataclass(frozen=True)
class AxialComponent(_Item):
    """Axial vibration ``amplitude_m * sin(2 pi freq_hz t + phase_rad)`` [m]."""

    freq_hz: float
    amplitude_m: float
    phase_rad: float = 0.0


@dataclass(frozen=True)
class AngularComponent(_Item):
    """Angular (tilt) vibration ``amplitude_rad * sin(2 pi freq_hz t + phase_rad)`` [rad]."""

    freq_hz: float
    amplitude_rad: float
    phase_rad: float = 0.0


@dataclass(frozen=True)
class AxialRunout(_Item):
    """Axial runout harmonic at ``order`` times the shaft speed [m]."""

    order: int
    amplitude_m: float
    phase_rad: float = 0.0


@dataclass(frozen=True)
class AngularRunout(_Item):
    """Angular runout (face wobble) harmonic at ``order`` times the shaft speed [rad]."""

    order: int
    amplitude_rad: float
    phase_rad: float = 0.0


_ITEM_TYPES: dict[str, type] = {
    "axial": AxialComponent,
    "angular": AngularComponent,
    "runout_axial": AxialRunout,
    "runout_angular": AngularRunout,
}


def _items(name: str, value: Any) -> tuple[Any, ...]:
    cls = _ITEM_TYPES[name]
    if value is None:
        return ()
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        msg = f"{name} must be a list of {cls.__name__}, got {type(value).__name__}"
        raise ValueError(msg)
    out = []
    allowed = [f.name for f in dataclasses.fields(cls)]
    for idx, item in enumerate(value):
        if isinstance(item, cls):
            out.append(item)
            continue
        _check_keys(f"{name}[{idx}]", item, allowed)
        try:
            out.append(cls(**item))
        except (TypeError, ValueError) as err:
            msg = f"{name}[{idx}]: {err}"
            raise ValueError(msg) from None
    return tuple(out)


@dataclass(frozen=True)
class Scenario:
    """Measured rotor motion to synthesise (all SI: s, Hz, m, rad, rpm).

    Frozen and hashable; ``to_dict``/``from_dict`` (and the JSON/YAML helpers) round-trip
    exactly. Invalid values raise :class:`ValueError` naming the field.
    """

    duration_s: float
    sample_rate_hz: float = 20000.0
    block_s: float = 0.02
    seed: int = 0
    axial: tuple[AxialComponent, ...] = ()
    angular: tuple[AngularComponent, ...] = ()
    speed_rpm: float = 0.0
    runout_axial: tuple[AxialRunout, ...] = ()
    runout_angular: tuple[AngularRunout, ...] = ()
    noise_axial_m: float = 0.0
    noise_angle_rad: float = 0.0
    drift_axial_m_s: float = 0.0
    drift_angle_rad_s: float = 0.0
    offset_axial_m: float = 0.0
    offset_angle_rad: float = 0.0
    ramp_s: float = 0.0
    t0_s: float = DEFAULT_T0_S
    description: str = ""

    def __post_init__(self) -> None:
        setv = object.__setattr__
        setv(self, "duration_s", _finite("duration_s", self.duration_s))
        setv(self, "sample_rate_hz", _finite("sample_rate_hz", self.sample_rate_hz))
        setv(self, "block_s", _finite("block_s", self.block_s))
        if self.duration_s <= 0:
            msg = f"duration_s must be > 0, got {self.duration_s!r}"
            raise ValueError(msg)
        if self.sample_rate_hz <= 0:
            msg = f"sample_rate_hz must be > 0, got {self.sample_rate_hz!r}"
            raise ValueError(msg)
        if self.block_s <= 0:
            msg = f"block_s must be > 0, got {self.block_s!r}"
            raise ValueError(msg)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            if not (isinstance(self.seed, float) and self.seed.is_integer()):
                msg = f"seed must be a whole number, got {self.seed!r}"
                raise ValueError(msg)
        setv(self, "seed", int(self.seed))
        if self.seed < 0:
            msg = f"seed must be >= 0, got {self.seed}"
            raise ValueError(msg)
        for name in _ITEM_TYPES:
            setv(self, name, _items(name, getattr(self, name)))
        setv(self, "speed_rpm", _non_negative("speed_rpm", self.speed_rpm))
        for name in ("noise_axial_m", "noise_angle_rad", "ramp_s"):
            setv(self, name, _non_negative(name, getattr(self, name)))
        for name in (
            "drift_axial_m_s",
            "drift_angle_rad_s",
            "offset_axial_m",
            "offset_angle_rad",
            "t0_s",
        ):
            setv(self, name, _finite(name, getattr(self, name)))
        if self.t0_s < 0:
            msg = f"t0_s must be >= 0 (seconds since the epoch), got {self.t0_s!r}"
            raise ValueError(msg)
        if not isinstance(self.description, str):
            msg = f"description must be a string, got {type(self.description).__name__}"
            raise ValueError(msg)

        if self.n_samples < 1:
            msg = f"duration_s {self.duration_s} s holds no sample at {self.sample_rate_hz} Hz"
            raise ValueError(msg)
        if self.block_samples < 1:
            msg = (
                f"block_s {self.block_s} s is shorter than one sample period "
                f"({1.0 / self.sample_rate_hz:g} s)"
            )
            raise ValueError(msg)
        if self.block_samples > self.n_samples:
            msg = f"block_s {self.block_s} s is longer than duration_s {self.duration_s} s"
            raise ValueError(msg)
        if (self.runout_axial or self.runout_angular) and self.speed_rpm <= 0:
            msg = "runout harmonics need speed_rpm > 0"
            raise ValueError(msg)

        nyquist = self.sample_rate_hz / 2.0
        for name, freq in self._frequencies():
            if freq >= nyquist:
                msg = (
                    f"{name}: {freq:g} Hz is at or above the Nyquist frequency {nyquist:g} Hz "
                    f"of the {self.sample_rate_hz:g} Hz sample rate (it would alias)"
                )
                raise ValueError(msg)

    def _frequencies(self) -> Iterator[tuple[str, float]]:
        for idx, comp in enumerate(self.axial):
            yield f"axial[{idx}]", comp.freq_hz
        for idx, comp in enumerate(self.angular):
            yield f"angular[{idx}]", comp.freq_hz
        shaft_hz = self.speed_rpm / 60.0
        for idx, harm in enumerate(self.runout_axial):
            yield f"runout_axial[{idx}] (order {harm.order})", harm.order * shaft_hz
        for idx, harm in enumerate(self.runout_angular):
            yield f"runout_angular[{idx}] (order {harm.order})", harm.order * shaft_hz

    # --- derived quantities -------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Number of samples per channel: ``round(duration_s * sample_rate_hz)``."""
        return round(self.duration_s * self.sample_rate_hz)

    @property
    def block_samples(self) -> int:
        """Samples per block: ``round(block_s * sample_rate_hz)`` (the last may be shorter)."""
        return round(self.block_s * self.sample_rate_hz)

    @property
    def n_blocks(self) -> int:
        """Number of blocks per channel."""
        return -(-self.n_samples // self.block_samples)

    @property
    def shaft_hz(self) -> float:
        """Shaft rotation frequency [Hz]."""
        return self.speed_rpm / 60.0

    @property
    def t0_ns(self) -> int:
        """Absolute time of the first sample [ns since the epoch] (exact for whole ms)."""
        whole = math.floor(self.t0_s)
        return whole * 1_000_000_000 + round((self.t0_s - whole) * 1e9)

    def sample_time_ns(self, index: int) -> int:
        """Absolute time of sample ``index`` [ns since the epoch], rounded to the nanosecond."""
        return self.t0_ns + round(index * 1e9 / self.sample_rate_hz)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    # --- serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain dict of built-in types (lists of dicts for the components)."""
        out: dict[str, Any] = {}
        for fld in dataclasses.fields(self):
            value = getattr(self, fld.name)
            if fld.name in _ITEM_TYPES:
                value = [dataclasses.asdict(x) for x in value]
            out[fld.name] = value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """Build from a dict as written by :meth:`to_dict`; unknown keys are refused."""
        allowed = [f.name for f in dataclasses.fields(cls)]
        _check_keys("scenario", data, allowed)
        if "duration_s" not in data:
            msg = "scenario: missing key duration_s"
            raise ValueError(msg)
        return cls(**dict(data))

    def to_json(self, **kwargs: Any) -> str:
        """JSON text (floats round-trip exactly)."""
        return json.dumps(self.to_dict(), **kwargs)

    @classmethod
    def from_json(cls, text: str) -> Scenario:
        """Parse JSON text as written by :meth:`to_json`."""
        if len(text) > MAX_SCENARIO_CHARS:
            msg = f"scenario JSON is longer than {MAX_SCENARIO_CHARS} characters"
            raise ValueError(msg)
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            msg = f"scenario JSON is invalid: {err}"
            raise ValueError(msg) from None
        except RecursionError:  # [[[[... from an untrusted bag's custom_data
            msg = "scenario JSON is nested too deeply"
            raise ValueError(msg) from None
        return cls.from_dict(data)

    def to_yaml(self) -> str:
        """YAML text (a block mapping, keys in field order)."""
        import yaml  # optional dependency, only for YAML

        return yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=None)

    @classmethod
    def from_yaml(cls, text: str) -> Scenario:
        """Parse YAML (safely: no tags that construct objects) or JSON text."""
        import yaml  # optional dependency, only for YAML

        from ..physics.safe_yaml import load_yaml  # no aliases, no deep nesting

        try:
            data = load_yaml(text)
        except yaml.YAMLError as err:
            msg = f"scenario YAML is invalid: {err}"
            raise ValueError(msg) from None
        if data is None:
            msg = "scenario file is empty"
            raise ValueError(msg)
        if isinstance(data, Mapping) and "scenario" in data and "duration_s" not in data:
            data = data["scenario"]
        return cls.from_dict(data)

    def summary(self) -> str:
        """One line for people: duration, rate, components."""
        parts = [f"{self.duration_s:g} s at {self.sample_rate_hz:g} Hz"]
        parts.extend(f"axial {c.freq_hz:g} Hz {c.amplitude_m * 1e6:g} um" for c in self.axial)
        parts.extend(f"angle {c.freq_hz:g} Hz {c.amplitude_rad * 1e3:g} mrad" for c in self.angular)
        if self.speed_rpm:
            parts.append(f"{self.speed_rpm:g} rpm")
        if self.runout_axial or self.runout_angular:
            parts.append(f"{len(self.runout_axial) + len(self.runout_angular)} runout harmonics")
        if self.noise_axial_m or self.noise_angle_rad:
            parts.append(
                f"noise {self.noise_axial_m * 1e6:g} um / {self.noise_angle_rad * 1e3:g} mrad rms"
            )
        parts.append(f"seed {self.seed}")
        return ", ".join(parts)


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario from a YAML or JSON file (:class:`ValueError` if invalid)."""
    from ..physics.safe_yaml import UntrustedFileError, decode_utf8, read_regular_file

    path = Path(path)
    try:
        text = decode_utf8(read_regular_file(path, MAX_SCENARIO_CHARS, what="scenario file"),
                           what="scenario file")
    except UntrustedFileError as err:
        msg = f"cannot read scenario file {str(path)!r}: {err}"
        raise ValueError(msg) from None
    except OSError as err:
        msg = f"cannot read scenario file {str(path)!r}: {err.strerror or err}"
        raise ValueError(msg) from None
    try:
        return Scenario.from_yaml(text)
    except ValueError as err:
        msg = f"{path}: {err}"
        raise ValueError(msg) from None


def save_scenario(scenario: Scenario, path: str | Path) -> None:
    """Write a scenario as YAML (``.json`` suffix: JSON)."""
    path = Path(path)
    text = scenario.to_json(indent=2) + "\n" if path.suffix == ".json" else scenario.to_yaml()
    path.write_text(text, encoding="utf-8")


class Block(NamedTuple):
    """One block of both channels.

    ``t0_s`` is the absolute measurement time of the first sample [s since the epoch,
    ``scenario.t0_s + first_index / sample_rate_hz``]; ``z0_m`` and ``a0_rad`` are float64 arrays
    of equal length.
    """

    t0_s: float
    z0_m: np.ndarray
    a0_rad: np.ndarray


def _ramp(t: np.ndarray, ramp_s: float) -> np.ndarray | float:
    if ramp_s <= 0:
        return 1.0
    x = np.clip(t / ramp_s, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * x))


def _frame(scenario: Scenario, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """Both channels for internal frame ``frame`` (always FRAME_SAMPLES long)."""
    start = frame * FRAME_SAMPLES
    k = np.arange(start, start + FRAME_SAMPLES, dtype=np.float64)
    t = k / scenario.sample_rate_hz
    two_pi_t = 2.0 * np.pi * t
    ramp = _ramp(t, scenario.ramp_s)

    z = np.full(FRAME_SAMPLES, scenario.offset_axial_m, dtype=np.float64)
    a = np.full(FRAME_SAMPLES, scenario.offset_angle_rad, dtype=np.float64)
    if scenario.drift_axial_m_s:
        z += scenario.drift_axial_m_s * t
    if scenario.drift_angle_rad_s:
        a += scenario.drift_angle_rad_s * t

    vib_z = np.zeros(FRAME_SAMPLES)
    for comp in scenario.axial:
        if comp.amplitude_m:
            vib_z += comp.amplitude_m * np.sin(comp.freq_hz * two_pi_t + comp.phase_rad)
    vib_a = np.zeros(FRAME_SAMPLES)
    for comp in scenario.angular:
        if comp.amplitude_rad:
            vib_a += comp.amplitude_rad * np.sin(comp.freq_hz * two_pi_t + comp.phase_rad)
    z += vib_z * ramp
    a += vib_a * ramp

    shaft_hz = scenario.shaft_hz
    for harm in scenario.runout_axial:
        if harm.amplitude_m:
            z += harm.amplitude_m * np.sin(harm.order * shaft_hz * two_pi_t + harm.phase_rad)
    for harm in scenario.runout_angular:
        if harm.amplitude_rad:
            a += harm.amplitude_rad * np.sin(harm.order * shaft_hz * two_pi_t + harm.phase_rad)

    if scenario.noise_axial_m:
        z += scenario.noise_axial_m * _noise(scenario.seed, _CHANNEL_AXIAL, frame)
    if scenario.noise_angle_rad:
        a += scenario.noise_angle_rad * _noise(scenario.seed, _CHANNEL_ANGLE, frame)
    return z, a


def _noise(seed: int, channel: int, frame: int) -> np.ndarray:
    """Unit-variance white noise of one frame, keyed by (seed, channel, frame)."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, channel, frame])))
    return rng.standard_normal(FRAME_SAMPLES)


class _FrameCache:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.index = -1
        self.z = np.empty(0)
        self.a = np.empty(0)

    def get(self, frame: int) -> tuple[np.ndarray, np.ndarray]:
        if frame != self.index:
            self.z, self.a = _frame(self.scenario, frame)
            self.index = frame
        return self.z, self.a


def _samples(cache: _FrameCache, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
    z = np.empty(stop - start)
    a = np.empty(stop - start)
    pos = start
    while pos < stop:
        frame, offset = divmod(pos, FRAME_SAMPLES)
        take = min(stop - pos, FRAME_SAMPLES - offset)
        fz, fa = cache.get(frame)
        z[pos - start : pos - start + take] = fz[offset : offset + take]
        a[pos - start : pos - start + take] = fa[offset : offset + take]
        pos += take
    return z, a


def generate_samples(scenario: Scenario, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples ``start <= k < stop`` of both channels (``z0`` [m], ``a0`` [rad]).

    Indices past ``n_samples`` are allowed (the signal is defined for all k >= 0).
    """
    if start < 0 or stop < start:
        msg = f"invalid sample range [{start}, {stop})"
        raise ValueError(msg)
    return _samples(_FrameCache(scenario), start, stop)


def generate_blocks(scenario: Scenario) -> Iterator[Block]:
    """Yield the scenario as consecutive blocks of ``scenario.block_samples`` samples.

    The last block holds the remaining samples (it may be shorter). Memory use is bounded by one
    internal frame and one block, whatever the duration.
    """
    cache = _FrameCache(scenario)
    n_total = scenario.n_samples
    step = scenario.block_samples
    rate = scenario.sample_rate_hz
    for start in range(0, n_total, step):
        stop = min(start + step, n_total)
        z, a = _samples(cache, start, stop)
        yield Block(scenario.t0_s + start / rate, z, a)
