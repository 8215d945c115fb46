"""The monitor's fast paths change nothing: every stream, healthy or hostile, gives the same
outputs, events, messages and diagnostics, bit for bit, as with each fast path replaced by the
straightforward computation it stands for (as the code was before they were added).

The fast paths (issue 6: the cost of the monitor around the twin in healthy operation) are
shortcuts for the common case: no conversion of the probe signal, a healthy block (no mask),
the angle sampled at its own stamps, quiet sensor/model fault reasons, alarms far from their
setpoints, statistics taken once. Here each is switched off (monkeypatched with the
reference) and the two runs compared. No ROS, no stored numbers: the reference is computed.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import warnings
from collections import deque

import numpy as np
import pytest

import seal_monitor.twin.monitor as M
from seal_monitor.twin import advance as D
from seal_monitor.twin import outputs as O
from seal_monitor.twin import results as R
from seal_monitor.twin.alarms import (
    ANALOG_KINDS,
    AlarmKind,
    AlarmLevel,
    AlarmManager,
    AlarmSetpoint,
    default_setpoints,
    make_alarm_id,
    monitored_values,
)

FS = 20000.0


# ------------------------------------------------------------------ the references
def _ref_sample(self, t, key=None):
    """_AngleBuffer.sample as before: np.interp over all stored samples, sorted."""
    if not self.blocks:
        return np.full(t.shape, self.last_value)
    tt = np.concatenate([self._times(b) for b in self.blocks])
    vv = np.concatenate([b[1] for b in self.blocks])
    if np.any(np.diff(tt) <= 0):
        order = np.argsort(tt, kind="stable")
        tt, vv = tt[order], vv[order]
    return np.interp(t, tt, vv)


def _ref_convert_valid(self, ch, raw):
    """Conversion always with the error-state context, validity on the converted values."""
    c = self.config.axial if ch == M.AXIAL else self.config.angle
    with np.errstate(all="ignore"):
        z = c.sign * c.scale * raw + c.offset
    return z, np.isfinite(z) & (np.abs(z) <= c.max_abs)


def _ref_finite_stats(x):
    g = x[np.isfinite(x)]
    if not g.size:
        return math.nan, math.nan, math.nan, 0, 0.0
    return float(g.min()), float(g.mean()), float(g.max()), int(g.size), float(g.sum())


def _ref_lohi_finite(x, out):
    out[1] = out[2] = math.nan  # no extremes handed on: statistics from scratch
    return bool(np.isfinite(x).all())


def _ref_output_stats(self):
    return _ref_finite_stats(self.gap_m)[:3]


def _ref_make_plan(self):
    """No nearest-setpoint shortcut: every alarm evaluated on its own, every block."""
    plan = [(k, k not in ANALOG_KINDS, a, None, False) for k, a in self._by_kind.items()]
    self._plan_gen = -1
    return plan


def _eager_lazy_begin(self):
    self._fo_lazy = False
    self._fo_init = self._fo_set()


def _slow_paths(mp: pytest.MonkeyPatch) -> None:
    mp.setattr(M._AngleBuffer, "sample", _ref_sample)
    mp.setattr(M.InputChecks, "convert_valid", _ref_convert_valid)
    mp.setattr(M.Faults, "quiet", lambda self, keys: False)
    mp.setattr(R, "_finite_stats", _ref_finite_stats)
    mp.setattr(D, "_lohi_finite", _ref_lohi_finite)
    mp.setattr(M.MonitorOutput, "_stats", _ref_output_stats)
    mp.setattr(AlarmManager, "update_increasing", AlarmManager.update)
    mp.setattr(AlarmManager, "_make_plan", _ref_make_plan)
    mp.setattr(AlarmManager, "_lazy_begin", _eager_lazy_begin)


def _ref_nanmax(x, default=0.0):
    x = np.asarray(x, np.float64)
    x = x[np.isfinite(x)]
    return float(x.max()) if x.size else default


def _ref_gap_prediction(mon, out):
    """outputs.gap_prediction as before (any/mean of the flags, _nanmax by indexing)."""
    res = out.result
    model = mon.twin.cc
    if res is not None and res.face_contact.size:
        face = res.face_contact
        nface = face.size
        cf = res.contact_force_n
        iface = res.interface_contact.any(axis=0)
        ring_z = res.ring_z_m[-1] if res.ring_z_m.shape[0] else np.zeros(model.n_rings)
        sep = _ref_nanmax(res.stator_separation_m)
    else:
        face = np.zeros(0, bool)
        nface = 0
        cf = np.zeros(0)
        iface = np.zeros(len(model.interface_names), bool)
        ring_z = np.full(model.n_rings, np.nan)
        sep = 0.0
    lift = out.liftoff_m if mon.spec.model_type == "three_mass" else np.zeros(0)
    g = out.gap_m[np.isfinite(out.gap_m)]
    f = O._f
    return {
        "header": O.header(out.stamp_s, out.frame_id),
        "seal_id": mon.config.seal_id,
        "model": mon.model_name,
        "sample_rate_hz": f(out.sample_rate_hz),
        "gap_m": np.asarray(out.gap_m, np.float64),
        "gap_min_m": f(float(g.min()) if g.size else math.nan),
        "gap_max_m": f(float(g.max()) if g.size else math.nan),
        "gap_mean_m": f(float(g.mean()) if g.size else math.nan),
        "gap_equilibrium_m": float(mon.equilibrium_gap_m),
        "rotor_ring_liftoff_m": np.asarray(lift, np.float64),
        "rotor_ring_liftoff_max_m": _ref_nanmax(lift),
        "stator_ring_separation_max_m": sep,
        "face_contact": bool(face.any()) if nface else False,
        "face_contact_fraction": float(face.mean()) if nface else 0.0,
        "contact_force_max_n": _ref_nanmax(cf),
        "interface_names": list(model.interface_names),
        "interface_contact": [bool(b) for b in iface],
        "ring_names": list(model.ring_names),
        "ring_z_m": np.asarray(ring_z, np.float64),
        "angle_used": bool(out.angle_used),
        "samples_rejected": int(out.samples_rejected),
    }


# ------------------------------------------------------------------ recording
def canon(x):
    """A comparable image of a value: arrays and floats by their bytes (NaN == NaN)."""
    if isinstance(x, np.ndarray):
        return ("nd", x.dtype.str, x.shape, np.ascontiguousarray(x).tobytes())
    if isinstance(x, enum.Enum):
        return ("enum", type(x).__name__, x.value)
    if isinstance(x, (bool, np.bool_)):
        return ("b", bool(x))
    if isinstance(x, (float, np.floating)):
        return ("f", type(x).__name__, np.float64(x).tobytes())
    if isinstance(x, (int, np.integer)):
        return ("i", type(x).__name__, int(x))
    if isinstance(x, (str, bytes)) or x is None:
        return x
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return ("dc", type(x).__name__,
                tuple((f.name, canon(getattr(x, f.name))) for f in dataclasses.fields(x)))
    if isinstance(x, dict):
        return ("d", tuple((canon(k), canon(v)) for k, v in x.items()))
    if isinstance(x, (list, tuple, deque)):
        return (type(x).__name__, tuple(canon(v) for v in x))
    raise TypeError(type(x))


class Clock:
    """The monitor's wall clock, driven by the test (deterministic latency and shedding)."""

    def __init__(self) -> None:
        self.now = 1000.0

    def monotonic(self) -> float:
        return self.now

    perf_counter = monotonic


class Recorder:
    def __init__(self, m: M.SealMonitor, clock: Clock, check_messages: bool) -> None:
        self.m, self.clock, self.items = m, clock, []
        self.check_messages = check_messages
        self.raised: set[str] = set()  # alarms raised (what the stream went through)

    def add(self, tag, v):
        self.items.append((tag, canon(v)))

    def outs(self, tag, outs):
        for o in outs:
            self.add(tag, o)
            gp = O.gap_prediction(self.m, o)
            if self.check_messages:
                # the message, also against the straightforward formulas
                assert canon(gp) == canon(_ref_gap_prediction(self.m, o)), tag
                g = o.gap_m[np.isfinite(o.gap_m)]
                ref = (float(g.min()), float(g.mean()), float(g.max())) if g.size else (
                    math.nan,) * 3
                assert canon((o.gap_min_m, o.gap_mean_m, o.gap_max_m)) == canon(ref)
            self.add(tag + ":msg", gp)
            self.add(tag + ":alarms", [O.seal_alarm(e) for e in o.events])
            self.raised.update(e.alarm_id for e in o.events if e.event.value == "RAISED")
        return outs

    def state(self, tag, reset=False, t=0.0):
        m = self.m
        self.add(tag + ":diag", O.diagnostics(m, t, "node", reset_window=reset))
        self.add(tag + ":more", (list(m.notes), m.fault_reasons(), m.alarms.standing(),
                                 m.alarms.to_dict(), m.reinitialisations,
                                 m.last_reinit_reason, m.model_faults, m.internal_errors,
                                 m.blocks_shed, m.queued_blocks, m.angle_active,
                                 None if m.twin.y is None else m.twin.y.copy()))

    def axial(self, t0, fs, x, tag="x", defer=False, dt=0.02):
        self.clock.now += dt
        self.outs(tag, self.m.push_axial(t0, fs, x, "f", clock_s=self.clock.now,
                                         defer=defer))

    def angle(self, t0, fs, x, tag="a", defer=False, dt=0.0):
        self.clock.now += dt
        self.outs(tag, self.m.push_angle(t0, fs, x, clock_s=self.clock.now, defer=defer))

    def tick(self):
        self.add("tick", self.m.tick(self.m.measurement_now(self.clock.now),
                                     clock_s=self.clock.now))


# ------------------------------------------------------------------ the streams
def sine(f, amp, k0, n, ph=0.0):
    return amp * np.sin(2 * np.pi * f * (k0 + np.arange(n)) / FS + ph)


def stream_healthy(r: Recorder, f=60.0, amp=5e-6, dur=0.5, blk=400):
    for b, k in enumerate(range(0, int(dur * FS), blk)):
        t0 = 100.0 + k / FS
        r.angle(t0, FS, sine(f, 20e-6, k, blk, 0.7))
        r.axial(t0, FS, sine(f, amp, k, blk))
        if b % 10 == 9:
            r.tick()
            r.state("st", reset=True, t=t0)
    r.outs("fl", r.m.flush())
    r.state("end")


def stream_hostile(r: Recorder):
    k = 0

    def za(n=400):
        return sine(130.0, 5e-6, k, n) + sine(870.0, 1e-6, k, n), sine(50.0, 2e-5, k, n)

    def good(nb=3, n=400):
        nonlocal k
        for _ in range(nb):
            z, a = za(n)
            r.angle(100.0 + k / FS, FS, a)
            r.axial(100.0 + k / FS, FS, z)
            k += n

    good()
    z, a = za()
    z[[3, 50, 51, 399]] = [np.nan, np.inf, 1.0, -np.inf]
    a[[5, 6]] = [1.0, np.nan]
    r.angle(100.0 + k / FS, FS, a)
    r.axial(100.0 + k / FS, FS, z, "nan")
    k += 400
    good(2)
    z, a = za()
    z[:] = np.nan
    r.angle(100.0 + k / FS, FS, a)
    r.axial(100.0 + k / FS, FS, z, "allnan")
    k += 400
    z, a = za()
    z[:] = -0.0  # converted to +0.0 as 1.0 * x + 0.0 does
    r.angle(100.0 + k / FS, FS, a)
    r.axial(100.0 + k / FS, FS, z, "zero")
    k += 400
    good(2)
    r.axial(100.0 + (k - 400) / FS, FS, za()[0], "dup")
    r.axial(100.0 + (k - 200) / FS, FS, za()[0], "overlap")
    k += 200
    good(2)
    k += 200  # a short gap: bridged
    good(2)
    k += 12000  # 0.6 s: re-initialised
    good(2)
    for rate in (0.0, -FS, math.nan, math.inf, 1e8, True):
        r.axial(100.0 + k / FS, rate, za()[0], "rate")
        r.angle(100.0 + k / FS, rate, za()[1], "arate")
    r.axial(math.nan, FS, za()[0], "stamp")
    r.axial(100.0 + k / FS, FS, [], "empty")
    r.axial(100.0 + k / FS, FS, "abc", "text")
    r.axial(100.0 + k / FS, FS, np.zeros(6000), "huge")
    good(2)
    for _ in range(3):  # 40 kHz for a while
        t0 = 100.0 + k / FS
        r.angle(t0, 2 * FS, sine(20.0, 2e-5, 2 * k, 800))
        r.axial(t0, 2 * FS, sine(130.0, 5e-6, 2 * k, 800), "x40")
        k += 400
    good(2)
    for _ in range(8):  # the angle stops: stale, then back
        r.axial(100.0 + k / FS, FS, za()[0], "noangle")
        r.tick()
        k += 400
    good(3)
    for j in range(8):  # the angle 0.3 s behind
        r.axial(100.0 + k / FS, FS, za()[0], "lag")
        if j >= 3:
            r.angle(100.0 + (k - 1200) / FS, FS, za()[1], "lag")
        k += 400
    r.outs("fl", r.m.flush())
    good(3)
    for _ in range(55):  # flat-lined probe
        z, a = za()
        z[:] = 1e-6
        r.angle(100.0 + k / FS, FS, a)
        r.axial(100.0 + k / FS, FS, z, "flat")
        k += 400
    good(3)
    k -= 100000  # stamps jump back 5 s
    good(3)
    for _ in range(6):  # a short replay loop
        k -= 4000
        good(2)
    for _ in range(5):  # no data: stale by the clock
        r.clock.now += 0.2
        r.tick()
    good(3)
    r.m.inject_model_fault_at_s = [100.0 + (k + 100) / FS]
    good(3)
    z, a = np.concatenate([za()[0], za()[0]]), np.concatenate([za()[1], za()[1]])
    r.angle(100.0 + k / FS, FS, a, defer=True)  # out of order, deferred
    r.axial(100.0 + (k + 400) / FS, FS, z[400:], "ooo", defer=True)
    r.axial(100.0 + k / FS, FS, z[:400], "ooo", defer=True)
    r.outs("pr", r.m.process())
    k += 800
    good(2)
    r.axial(100.0 + (k - 800) / FS, FS, za()[0], "late")
    good(2)
    r.outs("fl", r.m.flush())
    r.state("end")


def stream_burst(r: Recorder):
    """Ten times the nominal rate (by the clock) with a processing budget of one chunk per
    call: the backlog grows, load shedding."""
    k = 0
    for j in range(60):
        r.clock.now += 0.005
        if r.m.config.use_angle:
            r.angle(100.0 + k / FS, FS, sine(50.0, 2e-5, k, 1000), defer=True)
        r.axial(100.0 + k / FS, FS, sine(60.0, 5e-6, k, 1000) + sine(870.0, 1e-6, k, 1000),
                defer=True, dt=0.0)
        k += 1000
        r.add("shed", r.m.shed_stale_backlog())
        r.outs("pr", r.m.process(max_wall_s=0.0))
        if j % 10 == 0:
            r.tick()
            r.state("st", reset=True)
    r.outs("fl", r.m.flush())
    r.state("end")
    assert r.m.stats[M.AXIAL].samples_shed > 0


def stream_random(r: Recorder, seed: int):
    """Random hostile blocks, as the property tests draw them."""
    rng = np.random.default_rng(seed)
    pos = {"x": 0, "a": 0}
    ofs = {"x": 0.0, "a": 0.0}
    for _ in range(int(rng.integers(4, 20))):
        ch = "x" if rng.random() < 0.67 else "a"
        n = int(rng.integers(0, 161))
        kind = str(rng.choice(["good"] * 3 + ["specials", "rate", "stamp", "dup", "back",
                                              "gap", "huge"]))
        x = (5e-6 if ch == "x" else 2e-5) * np.sin(
            2 * np.pi * rng.choice([60.0, 870.0]) * np.arange(n) / FS + rng.uniform(0, 6))
        rate = FS
        if kind == "specials" and n:
            for i in rng.integers(0, n, size=int(rng.integers(1, 6))):
                x[i] = rng.choice([math.nan, math.inf, -math.inf, 1.0, 1e300, 5e-3, -0.0])
        elif kind == "rate":
            rate = float(rng.choice([0.0, -FS, math.nan, 2 * FS]))
        elif kind == "huge":
            x = np.zeros(2001)
        k0 = pos[ch]
        t0 = 500.0 + ofs[ch] + k0 / FS
        if kind == "stamp":
            t0 = math.nan
        elif kind == "dup":
            t0 = 500.0 + ofs[ch] + max(k0 - n, 0) / FS
        elif kind in ("back", "gap"):
            ofs[ch] += -0.7 if kind == "back" else float(rng.choice([0.01, 0.6]))
            t0 = 500.0 + ofs[ch] + k0 / FS
        if ch == "x":
            r.axial(t0, rate, x, defer=bool(n % 2), dt=0.01)
        else:
            r.angle(t0, rate, x, defer=bool(n % 2), dt=0.01)
        if kind != "dup" and math.isfinite(rate) and rate == FS:
            pos[ch] = k0 + len(x)
        if n % 3 == 0:
            r.add("tick", r.m.tick(500.0 + ofs["x"] + pos["x"] / FS, clock_s=r.clock.now))
            r.outs("pr", r.m.process(max_wall_s=0.0))
        if n % 5 == 0:
            r.add("shed", r.m.shed_stale_backlog(max_age_s=0.015))
    r.outs("fl", r.m.flush())
    r.state("end")


@pytest.fixture(scope="module")
def specs():
    return {p: M.load_spec(p) for p in ("n370", "contact_compressor")}


def record(monkeypatch, specs, preset, cfg, stream, slow, *args, raised=()):
    with monkeypatch.context() as mp:
        clock = Clock()
        mp.setattr(M, "time", types.SimpleNamespace(monotonic=clock.monotonic,
                                                    perf_counter=clock.perf_counter))
        if slow:
            _slow_paths(mp)
        m = M.SealMonitor(specs[preset], cfg)
        r = Recorder(m, clock, check_messages=not slow)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no new warnings either
            stream(r, *args)
        assert m.internal_errors == 0, list(m.notes)
        assert set(raised) <= r.raised, r.raised  # the stream did go through these
        return r.items


def same(fast, slow):
    assert len(fast) == len(slow)
    for i, (a, b) in enumerate(zip(fast, slow, strict=True)):
        assert a == b, f"item {i} ({a[0]}) differs"


SENSOR = ("SENSOR_FAULT.ALERT.axial", "SENSOR_FAULT.DANGER.axial", "SENSOR_FAULT.ALERT.angle",
          "MODEL_FAULT.ALERT", "MODEL_FAULT.DANGER")
CASES = [
    ("healthy", "n370", dict(), stream_healthy, (), ()),
    ("healthy axial-only", "n370", dict(use_angle=False), stream_healthy, (), ()),
    ("healthy contact seal", "contact_compressor", dict(), stream_healthy, (60.0, 5e-6, 0.2),
     ()),
    ("failure 800 Hz / 150 um", "n370", dict(), stream_healthy, (800.0, 150e-6, 0.1),
     ("ROTOR_RING_SEPARATION.ALERT", "ROTOR_RING_SEPARATION.DANGER")),
    ("hostile", "n370", dict(max_block_samples=5000, stale_s=0.2), stream_hostile, (),
     SENSOR),
    ("hostile axial-only", "n370", dict(use_angle=False, max_block_samples=5000, stale_s=0.2),
     stream_hostile, (), SENSOR[:2] + SENSOR[3:]),
    ("hostile chunked", "n370", dict(chunk_samples=150, stale_s=0.2), stream_hostile, (),
     SENSOR),
    ("burst", "n370", dict(chunk_samples=500, max_latency_s=0.05), stream_burst, (),
     ("MODEL_FAULT.ALERT",)),
    ("burst with angle", "n370", dict(chunk_samples=500, max_latency_s=0.05, use_angle=True),
     stream_burst, (), ("MODEL_FAULT.ALERT",)),
]


@pytest.mark.parametrize("name,preset,kw,stream,args,raised", CASES,
                         ids=[c[0] for c in CASES])
def test_fast_paths_change_nothing(monkeypatch, specs, name, preset, kw, stream, args, raised):
    cfg = M.MonitorConfig(seal_id="s1", **kw)
    fast = record(monkeypatch, specs, preset, cfg, stream, False, *args, raised=raised)
    slow = record(monkeypatch, specs, preset, dataclasses.replace(cfg), stream, True, *args)
    same(fast, slow)


@pytest.mark.parametrize("seed", range(12))
def test_fast_paths_change_nothing_on_random_streams(monkeypatch, specs, seed):
    preset = ("n370", "contact_compressor")[seed % 2]
    cfg = M.MonitorConfig(use_angle=bool(seed % 3), chunk_samples=(17, 64, 2048)[seed % 3],
                          max_block_samples=2000, stale_s=0.05)
    fast = record(monkeypatch, specs, preset, cfg, stream_random, False, seed)
    slow = record(monkeypatch, specs, preset, dataclasses.replace(cfg), stream_random, True,
                  seed)
    same(fast, slow)


def test_probe_conversion_takes_the_general_path(monkeypatch, specs):
    """A configured conversion (sign, scale, offset) is not the fast path's: the same."""
    cfg = M.MonitorConfig(seal_id="s1", axial=M.ChannelConfig(sign=-1.0, scale=1e-6,
                                                              offset=1e-7))
    fast = record(monkeypatch, specs, "n370", cfg, stream_hostile, False)
    slow = record(monkeypatch, specs, "n370", dataclasses.replace(cfg), stream_hostile, True)
    same(fast, slow)


# ------------------------------------------------------------------ the pieces
def test_validity_read_off_the_raw_samples():
    """Without a conversion the validity of x equals that of 1.0 * x + 0.0, and no
    floating-point warning comes of it, not even for a signalling NaN."""
    snan = np.array([0x7FF0000000000001], np.uint64).view(np.float64)[0]
    x = np.array([0.0, -0.0, 5e-3, -5e-3, np.nextafter(5e-3, 1), 1e-300, 1e300, np.inf,
                  -np.inf, np.nan, snan, 1e-6])
    m = M.SealMonitor(M.load_spec("n370"), M.MonitorConfig(use_angle=False))
    for sub in (x, x[[0, 1, 2, 3, 5, 11]]):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            z, valid = m.inputs.convert_valid(M.AXIAL, sub.copy())
        zr, vr = _ref_convert_valid(m, M.AXIAL, sub.copy())
        assert valid.tobytes() == vr.tobytes()
        assert z.tobytes() == zr.tobytes()


def test_angle_at_its_own_stamps_is_what_interpolation_gives():
    buf = M._AngleBuffer()
    rng = np.random.default_rng(1)
    for t0, fs, n in [(100.0, FS, 400), (1.7e9, FS, 400), (1e8, 1e7, 64), (0.0, 1.0, 3)]:
        buf.clear()
        for j in range(3):
            v = rng.standard_normal(n)
            buf.add_block(t0 + j * n / fs, fs, v)
        for j in range(3):
            tj = t0 + j * n / fs
            t = tj + np.arange(n) / fs
            for key in ((tj, fs), None):
                assert buf.sample(t, key).tobytes() == _ref_sample(buf, t).tobytes()
        t = t0 + (np.arange(3 * n) + 0.5) / fs  # between the samples
        assert buf.sample(t).tobytes() == _ref_sample(buf, t).tobytes()


def test_alarm_plan_and_lazy_first_out_change_nothing(monkeypatch):
    """Random values around the setpoints, random blocks, NaN stretches, delays, shelving,
    acknowledging, resets, state alarms: the events and standing alarms equal those of the
    evaluation alarm by alarm with the first-out set taken before every block."""
    def run(slow: bool, seed: int):
        rng = np.random.default_rng(seed)
        sps = {}
        for aid, sp in default_setpoints(contact_seal=seed % 3 == 0).items():
            d = sp.to_dict()
            if sp.kind in ANALOG_KINDS:
                d["on_delay_s"] = float(rng.choice([0.0, 0.001, 0.01]))
                d["off_delay_s"] = float(rng.choice([0.0, 0.002, 0.05]))
            sps[aid] = AlarmSetpoint.from_dict(d)
        am = AlarmManager("s", sps, channels={AlarmKind.SENSOR_FAULT: ["axial", "angle"]})
        n = 4000
        t = 10.0 + np.arange(n) / FS
        k = np.arange(n)
        base = {AlarmKind.LOW_GAP: 0.5 + 0.4 * np.sin(k / 97.0),
                AlarmKind.GAP_OPENING: 1.9 + 1.5 * np.sin(k / 53.0),
                AlarmKind.FACE_CONTACT: np.maximum(0, 0.02 * rng.standard_normal(n)),
                AlarmKind.ROTOR_RING_SEPARATION: np.maximum(0, 8e-6 * np.sin(k / 71.0)),
                AlarmKind.STATOR_RING_SEPARATION: np.maximum(0, 3e-6 * np.sin(k / 33.0))}
        for v in base.values():
            v += 0.01 * np.abs(v).max() * rng.standard_normal(n)
            for _ in range(4):
                a = int(rng.integers(0, n))
                v[a:a + int(rng.integers(1, 300))] = np.nan
        out = []
        i = 0
        while i < n:
            b = int(rng.choice([1, 7, 50, 400]))
            tt = t[i:i + b]
            vals = {kd: v[i:i + b] for kd, v in base.items() if rng.random() < 0.9}
            out.append(am.update(tt, vals))
            x = rng.random()
            te = float(tt[-1])
            if x < 0.05:
                aid = str(rng.choice(am.alarm_ids()))
                out.append(am.shelve(aid, float(rng.choice([0.001, 0.01, 0.1])), te, "op"))
            elif x < 0.08:
                out.append(am.acknowledge("all", te))
            elif x < 0.1:
                out.append(am.reset("all", te))
            elif x < 0.12:
                out.append(am.set_state(AlarmKind.SENSOR_FAULT, AlarmLevel.ALERT,
                                        bool(rng.integers(0, 2)), te, "x", channel="axial"))
            elif x < 0.13:
                out.append(am.tick(te + 0.001))
            elif x < 0.14:
                out.append(am.configure("LOW_GAP.ALERT", te,
                                        setpoint=float(rng.choice([0.4, 0.5]))))
            out.append(am.standing())
            i += b
        out.append(am.to_dict())
        return canon(out)

    for seed in range(6):
        fast = run(False, seed)
        with monkeypatch.context() as mp:
            mp.setattr(AlarmManager, "_make_plan", _ref_make_plan)
            mp.setattr(AlarmManager, "_lazy_begin", _eager_lazy_begin)
            slow = run(True, seed)
        assert fast == slow, seed


def test_monitored_values_and_alarm_ids():
    rng = np.random.default_rng(2)
    g = rng.random(50) * 1e-5
    g[3] = np.nan
    gax = g * 1.1
    gax[7] = np.inf
    mv = monitored_values(gap_min_m=g, gap_equilibrium_m=3e-6, gap_axial_m=gax,
                          contact_force_n=g, closing_force_n=10.0)
    with np.errstate(all="ignore"):
        ref = (2.0 * gax - g) / 3e-6
    assert mv[AlarmKind.GAP_OPENING].tobytes() == ref.tobytes()
    assert mv[AlarmKind.LOW_GAP].tobytes() == (g / 3e-6).tobytes()
    # broadcasting as before
    mv = monitored_values(gap_min_m=np.float64(2e-6), gap_equilibrium_m=3e-6, gap_axial_m=gax)
    assert mv[AlarmKind.GAP_OPENING].tobytes() == ((2.0 * gax - 2e-6) / 3e-6).tobytes()
    for kind in AlarmKind:
        for level in AlarmLevel:
            for ch in ("", "axial", "b-2"):
                for k, lv in ((kind, level), (int(kind), int(level))):
                    base = f"{AlarmKind(k).name}.{AlarmLevel(lv).name}"
                    want = f"{base}.{ch}" if ch else base
                    assert make_alarm_id(k, lv, ch) == want
                    assert make_alarm_id(k, lv, ch) == want  # memoised
    assert make_alarm_id(1, 1, 1) == "FACE_CONTACT.ALERT.1"  # not memoised: not a str
    assert make_alarm_id(1, 1, True) == "FACE_CONTACT.ALERT.True"
    with pytest.raises(ValueError):
        make_alarm_id(99, 1)
