"""Operating envelope: run the monitor (twin + alarms, exactly as live) on synthetic rotor
vibration and report the gap extremes and the alarms each point raises.

Used by ``seal-monitor envelope`` (grids of frequency x amplitude, in parallel processes)
and by the validation against the paper (``seal-monitor validate``). Pure numpy/scipy. The
monitor is driven by the same :class:`~seal_monitor.twin.feed.MonitorFeed` loop as the live
node and ``analyze``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass

import numpy as np

from .alarms import AlarmLevel, EventType
from .feed import MonitorFeed, NullSink
from .monitor import MonitorConfig, MonitorOutput, SealMonitor, load_spec

DEFAULT_FS_HZ = 20000.0


@dataclass(frozen=True)
class PointResult:
    """Outcome of one vibration case (SI units). Gap statistics over the settled part
    (after the ramp-in and one more ramp length)."""

    preset: str
    freq_hz: float
    axial_amp_m: float
    angle_amp_rad: float
    gap_min_m: float
    gap_max_m: float
    gap_equilibrium_m: float
    liftoff_max_m: float
    separation_max_m: float
    separation_fraction: float
    first_liftoff_s: float  # measurement time of the first rotor ring lift-off (NaN: none)
    impacts: int  # closings of the rotor ring's second stop
    alarms: tuple[str, ...]  # alarm ids raised (ALERT and DANGER)
    worst_level: int  # 0 none, 1 ALERT, 2 DANGER (process alarms only)
    ok: bool

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def safe(self) -> bool:
        """No process alarm at all (the seal operates normally)."""
        return self.worst_level == 0


def vibration(freq_hz: float, amp_m: float, duration_s: float, fs_hz: float = DEFAULT_FS_HZ,
              ramp_s: float = 0.02, angle_amp_rad: float = 0.0
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sampled rotor face motion: t [s], z0 [m], a0 [rad]; amplitude faded in over ramp_s."""
    t = np.arange(int(round(duration_s * fs_hz))) / fs_hz
    env = np.where(t < ramp_s, 0.5 * (1 - np.cos(np.pi * t / max(ramp_s, 1e-12))), 1.0)
    s = np.sin(2 * np.pi * freq_hz * t)
    return t, amp_m * env * s, angle_amp_rad * env * s


class _PointSink(NullSink):
    """What :func:`run_point` keeps of the monitor's outputs: the gap, lift-off, separation and
    second-stop closings of each processed block, and the process alarms they raised. The
    outputs of the final flush (``flushing``) give their gap only."""

    def __init__(self, stop_iface: int | None) -> None:
        self.stop_iface = stop_iface
        self.flushing = False
        self.ok = True
        self.gaps: list[np.ndarray] = []
        self.lifts: list[np.ndarray] = []
        self.seps: list[np.ndarray] = []
        self.stop_closed: list[np.ndarray] = []
        self.raised: list[str] = []
        self.worst = 0

    def on_output(self, out: MonitorOutput) -> None:
        """One output: its arrays, and the process alarms (kinds below 6) it raised."""
        if self.flushing:
            self.gaps.append(out.gap_m)
            return
        res = out.result
        if res is None:
            self.ok = False
            return
        self.ok = self.ok and res.ok
        self.gaps.append(out.gap_m)
        self.lifts.append(res.rotor_ring_liftoff_m)
        self.seps.append(res.stator_separation_m)
        if self.stop_iface is not None:
            self.stop_closed.append(res.interface_contact[:, self.stop_iface])
        for ev in out.events:
            if ev.event == EventType.RAISED and ev.kind < 6:
                self.raised.append(ev.alarm_id)
                self.worst = max(self.worst, int(ev.level))


def run_point(preset: str, freq_hz: float, amp_m: float, angle_amp_rad: float = 0.0,
              duration_s: float = 0.15, ramp_s: float = 0.02, fs_hz: float = DEFAULT_FS_HZ,
              block: int = 400) -> PointResult:
    """Run one vibration case (``freq_hz`` [Hz], axial amplitude ``amp_m`` [m], tilt
    ``angle_amp_rad`` [rad], ``duration_s`` [s] faded in over ``ramp_s`` [s], sampled at
    ``fs_hz`` [Hz] in blocks of ``block`` samples) through the monitor and summarise it."""
    spec = load_spec(preset=preset)
    use_angle = angle_amp_rad > 0
    mon = SealMonitor(spec, MonitorConfig(seal_id="envelope", use_angle=use_angle))
    t, z, a = vibration(freq_hz, amp_m, duration_s, fs_hz, ramp_s, angle_amp_rad)
    stop_e = [e for e, n in enumerate(mon.twin.cc.element_names) if n.endswith("/stop")]
    sink = _PointSink(int(mon.twin.cc.eiface[stop_e[0]]) if stop_e else None)
    feed = MonitorFeed(mon, sink)
    for i in range(0, t.size, block):
        if use_angle:
            feed.push("angle", float(t[i]), fs_hz, a[i:i + block])
        feed.push("axial", float(t[i]), fs_hz, z[i:i + block])
    sink.flushing = True
    feed.flush()
    gap = np.concatenate(sink.gaps) if sink.gaps else np.zeros(0)
    lift = np.concatenate(sink.lifts) if sink.lifts else np.zeros(0)
    sep = np.concatenate(sink.seps) if sink.seps else np.zeros(0)
    settle = min(int((2 * ramp_s) * fs_hz), max(gap.size - 1, 0))
    g = gap[settle:]
    g = g[np.isfinite(g)]
    first = np.nonzero(lift > 0)[0]
    impacts = 0
    if sink.stop_closed:
        sc = np.concatenate(sink.stop_closed).astype(int)
        impacts = int(np.sum(np.diff(sc) == 1))
    return PointResult(
        preset=preset, freq_hz=float(freq_hz), axial_amp_m=float(amp_m),
        angle_amp_rad=float(angle_amp_rad),
        gap_min_m=float(g.min()) if g.size else math.nan,
        gap_max_m=float(g.max()) if g.size else math.nan,
        gap_equilibrium_m=float(mon.equilibrium_gap_m),
        liftoff_max_m=float(lift.max()) if lift.size else 0.0,
        separation_max_m=float(sep.max()) if sep.size else 0.0,
        separation_fraction=float(np.mean(sep > 1e-8)) if sep.size else 0.0,
        first_liftoff_s=float(t[first[0]]) if first.size else math.nan,
        impacts=impacts, alarms=tuple(dict.fromkeys(sink.raised)), worst_level=sink.worst,
        ok=sink.ok,
    )


def safe_frequency(preset: str, amp_m: float, f_lo_hz: float, f_hi_hz: float,
                   level: int = AlarmLevel.ALERT, tol_hz: float = 10.0,
                   duration_s: float = 0.12) -> float:
    """Largest vibration frequency [Hz] in [f_lo, f_hi] at amplitude amp_m [m] raising no
    process alarm of `level` or above (bisection; assumes one boundary in the bracket).
    Returns f_hi if the whole bracket is safe, NaN if f_lo is already unsafe."""
    def unsafe(f: float) -> bool:
        return run_point(preset, f, amp_m, duration_s=duration_s).worst_level >= level

    if unsafe(f_lo_hz):
        return math.nan
    if not unsafe(f_hi_hz):
        return f_hi_hz
    lo, hi = f_lo_hz, f_hi_hz
    while hi - lo > tol_hz:
        mid = 0.5 * (lo + hi)
        if unsafe(mid):
            hi = mid
        else:
            lo = mid
    return lo


def _grid_worker(args: tuple) -> PointResult:
    return run_point(*args)


def grid(preset: str, freqs_hz: Iterable[float], amps_m: Iterable[float],
         angle_amp_rad: float = 0.0, duration_s: float = 0.12, processes: int | None = None
         ) -> list[PointResult]:
    """run_point over a frequency x amplitude grid, in parallel processes."""
    jobs = [(preset, float(f), float(a), angle_amp_rad, duration_s)
            for a in amps_m for f in freqs_hz]
    if processes == 1 or len(jobs) == 1:
        return [_grid_worker(j) for j in jobs]
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(processes) as pool:
        return pool.map(_grid_worker, jobs)
