"""The monitor's settings: probe conversion and plausibility limits per channel, and the
monitor's own (SI units; times are measurement time unless noted)."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["ChannelConfig", "MonitorConfig"]


@dataclass
class ChannelConfig:
    """Probe conversion and plausibility limits of one input channel (SI after conversion)."""

    sign: float = 1.0
    scale: float = 1.0
    offset: float = 0.0
    max_abs: float = 5e-3  # [m] axial / [rad] angle
    flatline_s: float = 1.0  # identical samples for this long = dead probe [s]
    nominal_rate_hz: float = 0.0  # configured sample rate [Hz]; 0: not checked
    nominal_block_rate_hz: float = 0.0  # configured blocks per second [Hz]; 0: not checked


@dataclass
class MonitorConfig:
    """Settings of one seal monitor (SI units; times are measurement time unless noted)."""

    seal_id: str = "seal"
    use_angle: bool = True
    axial: ChannelConfig = field(default_factory=ChannelConfig)
    angle: ChannelConfig = field(default_factory=lambda: ChannelConfig(max_abs=0.02))
    reinit_gap_s: float = 0.5
    channel_skew_s: float = 0.1
    stale_s: float = 0.5
    max_block_samples: int = 200_000
    gap_tol_m: float = 1e-10
    chunk_samples: int = 2048  # processing granularity (results do not depend on it)
    max_latency_s: float = 2.0  # [s] wall clock: queued longer than this is shed
    max_missing_gap_s: float = 60.0  # longer forward gaps: a time jump, not missing samples
    angle_keep_s: float = 2.0  # [s] angle history kept for alignment beyond what axial needs
    rate_range_hz: tuple[float, float] = (1.0, 1e7)  # plausible sample rates [Hz]
    #: [s] a block stamped further than this from its channel's own time base (the end of
    #: the last block accepted, carried on by the caller's clock when it is known) is refused
    #: (SENSOR_FAULT ALERT); a second block continuing it starts a new time base there
    max_stamp_jump_s: float = 60.0
    #: [s] of the caller's clock (or measurement time offline) from the first tick after which
    #: an axial channel that never received data is Not-OK (SENSOR_FAULT)
    startup_inhibit_s: float = 10.0
    #: the sample rate measured from the stamps may differ this much (fraction) from the
    #: stamped one before it is a SENSOR_FAULT (the median over ``rate_blocks`` blocks)
    rate_tolerance: float = 0.05
    rate_blocks: int = 8
