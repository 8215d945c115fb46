"""SealMonitor (the core the node and the analyser share): stamps, alignment, accounting,
bad input, faults, load shedding. No ROS here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seal_monitor.physics.presets import PresetError, parse_spec
from seal_monitor.twin.monitor import (
    ANGLE,
    AXIAL,
    ChannelConfig,
    MonitorConfig,
    SealMonitor,
    load_spec,
    setpoints_for,
)

FS = 20000.0
T0 = 1000.0


def z_at(k: np.ndarray) -> np.ndarray:
    """A smooth axial motion [m] at sample indices k (20 kHz)."""
    t = k / FS
    return 5e-6 * np.sin(2 * np.pi * 130 * t) + 1e-6 * np.sin(2 * np.pi * 870 * t)


def a_at(k: np.ndarray) -> np.ndarray:
    """A smooth tilt [rad] at sample indices k."""
    return 2e-5 * np.sin(2 * np.pi * 50 * k / FS)


def blk(i0: int, n: int, f=z_at) -> tuple[float, float, np.ndarray]:
    return T0 + i0 / FS, FS, f(np.arange(i0, i0 + n, dtype=float))


@pytest.fixture(scope="module")
def n370():
    return load_spec("n370")


def mon(spec, **kw) -> SealMonitor:
    return SealMonitor(spec, MonitorConfig(**kw))


def events(outs, m: SealMonitor) -> list[tuple[str, str, float]]:
    ev = [e for o in outs for e in o.events] + m.take_events()
    return [(e.alarm_id, e.event.value, round(e.t_s - T0, 6)) for e in ev]


def accounted(m: SealMonitor) -> None:
    """The accounting invariant: received = processed + rejected + queued, per reason."""
    d = m.diagnostics()
    for ch in (AXIAL, ANGLE):
        c = d[ch]
        assert c["accounted"], (ch, c)
        assert (c["samples_processed"] + c["samples_rejected"] + c["samples_queued"]
                == c["samples_received"])
    assert m.internal_errors == 0, list(m.notes)


def run(m: SealMonitor, n: int, bs: int, angle: bool = True, defer: bool = False):
    outs = []
    for i in range(0, n, bs):
        if angle:
            outs += m.push_angle(*blk(i, min(bs, n - i), a_at), defer=defer)
        outs += m.push_axial(*blk(i, min(bs, n - i)), defer=defer)
        if defer:
            outs += m.process(max_wall_s=0.001)
    outs += m.flush()
    return outs


# ---------------------------------------------------------------------------- streaming
def test_result_does_not_depend_on_blocks_chunks_or_deferral(n370):
    """Block sizes, processing chunks and deferred (budgeted) processing: same gap, same
    events, one output per input block in order."""
    ref = None
    for bs, chunk, defer in [(1000, 2048, False), (700, 300, False), (3000, 2048, True),
                             (137, 50, True)]:
        m = mon(n370, chunk_samples=chunk)
        outs = run(m, 9000, bs, defer=defer)
        assert [o.stamp_s for o in outs] == pytest.approx([T0 + i / FS
                                                           for i in range(0, 9000, bs)])
        g = np.concatenate([o.gap_m for o in outs])
        assert g.size == 9000 and np.isfinite(g).all()
        assert all(o.angle_used for o in outs)
        ev = events(outs, m)
        if ref is None:
            ref = (g, ev)
        else:
            np.testing.assert_array_equal(g, ref[0])
            assert ev == ref[1]
        accounted(m)
        assert m.diagnostics()[AXIAL]["samples_processed"] == 9000


def test_probe_conversion_sign_scale_offset(n370):
    """A probe reporting um the other way round, configured, gives the same gap."""
    m1 = mon(n370, use_angle=False)
    m2 = SealMonitor(n370, MonitorConfig(use_angle=False, axial=ChannelConfig(
        sign=-1.0, scale=1e-6, offset=1e-7)))
    t0, fs, z = blk(0, 2000)
    g1 = m1.push_axial(t0, fs, z + 1e-7)[0].gap_m
    g2 = m2.push_axial(t0, fs, -z * 1e6)[0].gap_m
    np.testing.assert_allclose(g1, g2, rtol=0, atol=1e-15)


def test_setpoint_overrides_name_the_key(n370):
    data = dict(n370.data)
    data["alarms"] = {"ROTOR_RING_SEPARATION": {"ALERT": 1.0}}  # um given as m
    spec = parse_spec(data, "x.yaml")
    with pytest.raises(PresetError) as exc:
        setpoints_for(spec)
    assert exc.value.key == "alarms.ROTOR_RING_SEPARATION.ALERT"
    data["alarms"] = {"NO_SUCH": {"ALERT": 1e-6}}
    with pytest.raises(PresetError, match="alarms.NO_SUCH"):
        setpoints_for(parse_spec(data, "x.yaml"))


# ---------------------------------------------------------------------------- bad input
def test_nan_inf_and_absurd_samples_are_rejected_counted_and_alarmed(n370):
    m = mon(n370, use_angle=False)
    m.push_axial(*blk(0, 1000))
    t0, fs, z = blk(1000, 1000)
    z[10:20] = np.nan
    z[30] = np.inf
    z[40] = 1.0  # 1 m: absurd
    out = m.push_axial(t0, fs, z)[0]
    assert out.samples_rejected == 12
    assert np.isnan(out.gap_m[[10, 19, 30, 40]]).all()
    assert np.isfinite(out.gap_m).sum() == 988
    ev = events([out], m)
    assert ("SENSOR_FAULT.ALERT.axial", "RAISED", round(1010 / FS, 6)) in ev
    d = m.diagnostics()[AXIAL]
    assert d["samples_invalid"] == 12 and d["samples_rejected"] == 12
    accounted(m)


@pytest.mark.parametrize("rate", [0.0, -20000.0, math.nan, math.inf])
def test_bad_sample_rate_rejects_the_block(n370, rate):
    m = mon(n370, use_angle=False)
    m.push_axial(*blk(0, 1000))
    t0, _, z = blk(1000, 1000)
    out = m.push_axial(t0, rate, z)[0]
    assert out.samples_rejected == 1000 and out.result is None
    assert "sample_rate_hz" in out.notes[0]
    assert ("SENSOR_FAULT.ALERT.axial", "RAISED", round(1000 / FS, 6)) in events([out], m)
    d = m.diagnostics()[AXIAL]
    assert d["samples_block_rejected"] == 1000 and d["blocks_rejected"] == 1
    accounted(m)
    # the next good block is processed (the rejected one shows as missing) and clears it
    out2 = m.push_axial(*blk(2000, 1000))[0]
    assert np.isfinite(out2.gap_m).all()
    assert m.diagnostics()[AXIAL]["samples_missing"] == 1000


def test_empty_huge_and_non_numeric_blocks(n370):
    m = mon(n370, use_angle=False)
    m.push_axial(*blk(0, 1000))
    assert m.push_axial(T0 + 0.05, FS, [])[0].notes == ["block rejected: empty block"]
    huge = m.push_axial(T0 + 0.05, FS, np.zeros(1_000_000))[0]
    assert huge.samples_rejected == 1_000_000 and "max_block_samples" in huge.notes[0]
    assert huge.gap_m.size == 0
    assert m.push_axial(T0 + 0.05, FS, "not samples")[0].samples_rejected == 0
    assert m.push_axial(math.nan, FS, z_at(np.arange(10.0)))[0].samples_rejected == 10
    d = m.diagnostics()[AXIAL]
    assert d["samples_received"] == 1000 + 1_000_000 + 10
    assert d["samples_block_rejected"] == 1_000_010
    accounted(m)


def test_duplicated_overlapping_late_blocks_are_rejected_without_alarm(n370):
    m = mon(n370, use_angle=False)
    outs = m.push_axial(*blk(0, 1000))
    outs += m.push_axial(*blk(0, 1000))  # duplicate
    outs += m.push_axial(*blk(500, 1000))  # half overlaps
    outs += m.push_axial(*blk(1700, 300))  # gap of 200 samples: bridged
    outs += m.push_axial(*blk(1500, 200))  # the late block that was missing
    assert [o.samples_rejected for o in outs] == [0, 1000, 500, 0, 200]
    assert np.isfinite(outs[3].gap_m).all()
    d = m.diagnostics()[AXIAL]
    assert d["samples_duplicate"] == 1700 and d["samples_missing"] == 200
    assert m.reinitialisations == 0
    assert not [e for e in events(outs, m) if e[0].startswith("SENSOR_FAULT")]
    accounted(m)


def test_out_of_order_blocks_are_put_back_in_order_when_queued(n370):
    m = mon(n370, use_angle=False)
    outs = []
    for i0 in (0, 2000, 1000, 3000):  # 1000 and 2000 swapped on the way
        outs += m.push_axial(*blk(i0, 1000), defer=True)
    outs += m.process()
    assert [round((o.stamp_s - T0) * FS) for o in outs] == [0, 1000, 2000, 3000]
    assert sum(o.samples_rejected for o in outs) == 0
    assert m.diagnostics()[AXIAL]["samples_missing"] == 0
    accounted(m)


def test_gap_longer_than_reinit_gap_reinitialises(n370):
    m = mon(n370, use_angle=False, reinit_gap_s=0.5)
    outs = m.push_axial(*blk(0, 1000))
    outs += m.push_axial(*blk(1000 + 20000, 1000))  # 1 s later
    assert m.reinitialisations == 1
    assert "gap of" in m.last_reinit_reason
    assert np.isfinite(outs[-1].gap_m).all()
    ev = events(outs, m)
    assert ("MODEL_FAULT.ALERT", "RAISED", round(21000 / FS, 6)) in ev
    assert m.diagnostics()[AXIAL]["samples_missing"] == 20000
    # the re-initialisation notice returns by itself (off-delay) once the twin runs again
    more = run_axial(m, 22000, 46000)
    assert ("MODEL_FAULT.ALERT", "CLEARED") in [e[:2] for e in events(more, m)]
    accounted(m)


def run_axial(m: SealMonitor, i0: int, i1: int, bs: int = 1000):
    outs = []
    for i in range(i0, i1, bs):
        outs += m.push_axial(*blk(i, bs))
    return outs


def test_backward_jump_reinitialises_and_alarms_keep_working(n370):
    m = mon(n370, use_angle=False)
    run_axial(m, 0, 20000)  # 1 s
    outs = m.push_axial(*blk(0, 1000))  # the replay looped
    assert m.reinitialisations == 1 and "jumped back" in m.last_reinit_reason
    assert outs[0].samples_rejected == 0 and np.isfinite(outs[0].gap_m).all()
    assert m.diagnostics()[AXIAL]["time_jumps_back"] == 1
    more = run_axial(m, 1000, 30000)
    assert all(np.isfinite(o.gap_m).all() for o in more)
    accounted(m)


def test_short_replay_loop_is_seen_as_time_going_back(n370):
    """A loop shorter than reinit_gap_s: the old stamps are rejected only until they have
    lasted reinit_gap_s, then the time base is taken to have gone back."""
    m = mon(n370, use_angle=False, reinit_gap_s=0.5)
    run_axial(m, 0, 4000)  # 0.2 s
    outs = []
    for _ in range(4):  # the 0.2 s loop again, four times
        outs += run_axial(m, 0, 4000)
    assert m.reinitialisations >= 1 and "time went back" in m.last_reinit_reason
    fate = [o.samples_rejected for o in outs]
    assert 0 in fate and 1000 in fate  # old stamps rejected, then processed after the jump
    assert sum(fate) < 16000
    accounted(m)


def test_rate_change_mid_stream_is_noted_and_processed(n370):
    m = mon(n370, use_angle=False)
    run_axial(m, 0, 2000)
    t1 = T0 + 2000 / FS
    out = m.push_axial(t1, 2 * FS, z_at(2000 + np.arange(2000) / 2))[0]
    assert np.isfinite(out.gap_m).all() and out.samples_rejected == 0
    d = m.diagnostics()[AXIAL]
    assert d["rate_changes"] == 1 and d["sample_rate_hz"] == 2 * FS
    assert m.reinitialisations == 0
    accounted(m)


def test_angle_without_axial_raises_sensor_fault_on_axial(n370):
    m = mon(n370, stale_s=0.5)
    for i in range(0, 20000, 1000):
        m.push_angle(*blk(i, 1000, a_at))
    ev = events([], m)
    assert ("SENSOR_FAULT.DANGER.axial", "RAISED") in [e[:2] for e in ev]
    d = m.diagnostics()
    assert d[ANGLE]["samples_processed"] == 20000 and d[AXIAL]["samples_received"] == 0
    assert len(m._angle.blocks) < 50  # history bounded
    accounted(m)


def test_channels_drifting_apart_raise_sensor_fault_on_angle(n370):
    m = mon(n370, channel_skew_s=0.1)
    outs = []
    for i in range(0, 12000, 1000):  # angle stamps 0.3 s behind the axial ones
        outs += m.push_angle(*blk(max(i - 6000, 0), 1000, a_at))
        outs += m.push_axial(*blk(i, 1000))
    ev = events(outs, m)
    assert ("SENSOR_FAULT.ALERT.angle", "RAISED") in [e[:2] for e in ev]
    assert "drift apart" in m.stats[ANGLE].last_problem
    assert all(np.isfinite(o.gap_m).all() for o in outs)
    accounted(m)


def test_processing_backlog_longer_than_the_angle_history_is_no_drift(n370):
    """Both channels arrive together but processing lags 3 s behind (longer than
    angle_keep_s, shorter than shedding would act on): the angle kept covers the queued axial
    blocks, so no SENSOR_FAULT on the angle and the same gap as without the backlog."""
    n = 3 * int(FS) + 4000
    lagged = mon(n370, angle_keep_s=2.0, max_latency_s=1e6)
    for i in range(0, n, 1000):
        lagged.push_angle(*blk(i, 1000, a_at), defer=True)
        lagged.push_axial(*blk(i, 1000), defer=True)
    outs = lagged.flush()
    ev = events(outs, lagged)
    assert not [e for e in ev if e[0].startswith("SENSOR_FAULT")], ev
    ref = run(mon(n370), n, 1000)
    np.testing.assert_array_equal(np.concatenate([o.gap_m for o in outs]),
                                  np.concatenate([o.gap_m for o in ref]))
    accounted(lagged)


def test_time_budget_shrinks_chunks_to_the_measured_rate_with_the_same_result(n370,
                                                                              monkeypatch):
    """Under a time budget far below what a 512-sample chunk of the impact case costs, the
    monitor sizes its chunks from the measured processing rate (so one call is not held by a
    long chunk); the result is the one processed without a budget."""
    import seal_monitor.twin.monitor as M

    def z_imp(k):
        return 150e-6 * np.sin(2 * np.pi * 800.0 * k / FS)

    sizes = []
    orig = M.SealMonitor._process_chunk

    def spy(self, q, i0, i1):
        sizes.append(i1 - i0)
        return orig(self, q, i0, i1)

    n = 4000
    ref = mon(n370, use_angle=False, chunk_samples=512)
    want = ref.push_axial(*blk(0, n, z_imp))
    monkeypatch.setattr(M.SealMonitor, "_process_chunk", spy)
    m = mon(n370, use_angle=False, chunk_samples=512)
    m.push_axial(*blk(0, n, z_imp), defer=True)
    outs = []
    while not outs:
        outs = m.process(max_wall_s=0.002)
    assert sum(sizes) == n and sizes[0] == 512
    assert max(sizes[1:]) <= 256 and min(sizes[:-1]) >= M.MIN_CHUNK  # (last: the rest)
    np.testing.assert_array_equal(outs[0].gap_m, want[0].gap_m)
    accounted(m)


def test_stale_probe_faults_then_recovers_with_reinit(n370):
    """Staleness on the caller's clock (node or sim time), stamped in measurement time."""
    m = mon(n370, use_angle=False, stale_s=0.5)
    clock = 50.0
    for i in range(0, 4000, 1000):
        m.push_axial(*blk(i, 1000), clock_s=clock)
        clock += 0.05
    last_end = T0 + 3999 / FS
    ev = m.tick(m.measurement_now(clock + 0.3), clock_s=clock + 0.3)
    assert not ev and not m.stats[AXIAL].stale
    ev = m.tick(m.measurement_now(clock + 0.6), clock_s=clock + 0.6)
    raised = [e for e in ev if e.alarm_id == "SENSOR_FAULT.DANGER.axial"]
    # stamped last stamp + time since that block arrived (0.65 s on the caller's clock)
    assert raised and raised[0].t_s == pytest.approx(last_end + 0.65, abs=1e-6)
    assert m.diagnostics()[AXIAL]["stale"]
    # data returns 2 s later: the twin is re-initialised, the fault clears (off-delay 1 s)
    outs = []
    for i in range(4000 + 40000, 4000 + 40000 + 30000, 1000):
        outs += m.push_axial(*blk(i, 1000), clock_s=clock + 2.0)
    assert m.reinitialisations == 1
    ev = events(outs, m)
    assert ("SENSOR_FAULT.DANGER.axial", "CLEARED") in [e[:2] for e in ev]
    assert not m.diagnostics()[AXIAL]["stale"]
    accounted(m)


def test_flat_lined_probe_is_a_sensor_fault(n370):
    m = mon(n370, use_angle=False)
    outs = []
    for i in range(0, 30000, 1000):
        outs += m.push_axial(T0 + i / FS, FS, np.full(1000, 1e-6))
    assert ("SENSOR_FAULT.DANGER.axial", "RAISED") in [e[:2] for e in events(outs, m)]
    assert m.diagnostics()[AXIAL]["flatlined"]


# ---------------------------------------------------------------------------- faults
def test_injected_model_fault_reinitialises_and_keeps_running(n370):
    m = mon(n370, use_angle=False)
    m.inject_model_fault_at_s = [T0 + 0.12]
    outs = run_axial(m, 0, 40000)
    assert m.model_faults == 1
    bad = sum(int(np.isnan(o.gap_m).sum()) for o in outs)
    assert bad == 1 == m.diagnostics()[AXIAL]["samples_model_fault"]
    ev = [e[:2] for e in events(outs, m)]
    assert ("MODEL_FAULT.DANGER", "RAISED") in ev and ("MODEL_FAULT.DANGER", "CLEARED") in ev
    assert np.isfinite(outs[-1].gap_m).all()
    accounted(m)


def test_a_timer_tick_before_a_backlog_is_processed_keeps_its_events_stamps(n370):
    """Twelve blocks queued before the first is processed (a loaded machine, a node just
    started) and the node's timer ticking at the newest arrival: the model fault in the
    fifth block is still stamped at its own sample, as offline."""
    m = mon(n370, use_angle=False)
    m.inject_model_fault_at_s = [T0 + 0.2]
    clock = 50.0
    for i in range(0, 12000, 1000):
        m.push_axial(*blk(i, 1000), clock_s=clock, defer=True)
    ev = m.tick(m.measurement_now(clock + 0.01), clock_s=clock + 0.01)  # before processing
    outs = m.process()
    raised = [e for e in events(outs, m) if e[:2] == ("MODEL_FAULT.DANGER", "RAISED")]
    assert raised == [("MODEL_FAULT.DANGER", "RAISED", 0.2)], (ev, raised)
    assert sum(int(np.isnan(o.gap_m).sum()) for o in outs) == 1


def test_engine_exception_and_non_finite_output_are_model_faults(n370, monkeypatch):
    m = mon(n370, use_angle=False)
    run_axial(m, 0, 2000)
    real = m.twin.advance
    calls = {"n": 0}

    def flaky(t0, fs, z, a=None):
        calls["n"] += 1
        if calls["n"] == 1:
            raise ZeroDivisionError("division by zero")
        r = real(t0, fs, z, a)
        if calls["n"] == 2:
            r.gap_m[3] = np.inf
        return r

    monkeypatch.setattr(m.twin, "advance", flaky)
    outs = run_axial(m, 2000, 6000)
    assert m.model_faults == 2
    assert m.diagnostics()[AXIAL]["samples_model_fault"] == 2
    assert all(np.isfinite(o.gap_m).sum() >= 998 for o in outs)
    assert "ZeroDivisionError" in " ".join(m.notes)
    accounted(m)


# ---------------------------------------------------------------------------- load
def test_load_shedding_counts_and_reinitialises(n370):
    m = mon(n370, use_angle=False, max_latency_s=1.0)
    outs = []
    for i in range(0, 10000, 1000):
        outs += m.push_axial(*blk(i, 1000), defer=True)
    wall = m._queue[0].wall_s
    for k, q in enumerate(m._queue):  # pretend they arrived over 3 s
        q.wall_s = wall + 0.3 * k
    shed = m.shed_stale_backlog(wall_now=wall + 2.9)  # keeps the last block
    assert shed > 0
    outs += m.process()
    assert len(outs) == 10
    assert sum(o.shed for o in outs) * 1000 == shed
    assert all(np.isnan(o.gap_m).all() for o in outs if o.shed)
    assert np.isfinite(outs[-1].gap_m).all()
    d = m.diagnostics()
    assert d[AXIAL]["samples_shed"] == shed and d["twin"]["load_shedding"]
    assert m.reinitialisations == 1 and "load shed" in m.last_reinit_reason
    assert d[AXIAL]["samples_missing"] == 0
    accounted(m)


def test_deferred_processing_respects_its_budget(n370):
    m = mon(n370, use_angle=False, chunk_samples=500)
    for i in range(0, 20000, 2000):
        m.push_axial(*blk(i, 2000), defer=True)
    assert m.diagnostics()[AXIAL]["samples_queued"] == 20000
    accounted(m)
    outs = m.process(max_wall_s=0.0)  # one chunk at most
    assert not outs and m.diagnostics()[AXIAL]["samples_queued"] == 19500
    accounted(m)
    outs = m.process()
    assert len(outs) == 10
    accounted(m)


def test_bad_angle_samples_and_blocks_are_rejected_and_alarmed_on_the_angle(n370):
    m = mon(n370)
    outs = run(m, 2000, 1000)
    t0, fs, a = blk(2000, 1000, a_at)
    a[5] = 1.0  # 1 rad: absurd
    a[6] = np.nan
    outs += m.push_angle(t0, fs, a)
    outs += m.push_angle(t0 + 0.05, -1.0, a)  # a bad rate: refused whole
    outs += m.push_axial(*blk(2000, 2000))
    outs += m.flush()
    ev = [e[:2] for e in events(outs, m)]
    assert ("SENSOR_FAULT.ALERT.angle", "RAISED") in ev
    d = m.diagnostics()[ANGLE]
    assert d["samples_invalid"] == 2 and d["samples_block_rejected"] == 1000
    assert all(np.isfinite(o.gap_m).all() for o in outs)  # the twin holds/extrapolates
    accounted(m)
