"""Reliability of the monitor's input handling against the attacks of issue 14 (no ROS):
far-off stamps, a false all-clear of a dead probe, a mislabelled sample rate, stamps past
2^31 s, two publishers on one channel, lost blocks, a channel that never received data.
Each test failed before its fix."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seal_monitor.twin.monitor import ANGLE, AXIAL, MonitorConfig, SealMonitor, load_spec

FS = 20000.0
T0 = 1000.0
BS = 1000  # samples per block (50 ms)


@pytest.fixture(scope="module")
def n370():
    return load_spec("n370")


def mon(spec, **kw) -> SealMonitor:
    return SealMonitor(spec, MonitorConfig(**kw))


def z_at(k: np.ndarray, amp: float = 5e-6, f: float = 130.0) -> np.ndarray:
    return amp * np.sin(2 * np.pi * f * k / FS)


def a_at(k: np.ndarray) -> np.ndarray:
    return 2e-5 * np.sin(2 * np.pi * 50 * k / FS)


def ids(events, kind: str = "SENSOR_FAULT") -> list[tuple[str, str]]:
    return [(e.alarm_id, e.event.value) for e in events if e.alarm_id.startswith(kind)]


def all_events(outs, m: SealMonitor) -> list:
    return [e for o in outs for e in o.events] + m.take_events()


# ------------------------------------------------------------------ 1: far-off stamps
def test_a_far_future_stamp_is_rejected_and_cannot_blind_the_twin(n370):
    """1 s healthy on both channels, one axial block stamped 2147483000 s, then more data:
    the odd block is refused with SENSOR_FAULT, every other block gives a gap, nothing waits."""
    m = mon(n370)
    outs = []
    k = 0
    for _ in range(20):
        outs += m.push_angle(T0 + k / FS, FS, a_at(np.arange(k, k + BS)))
        outs += m.push_axial(T0 + k / FS, FS, z_at(np.arange(k, k + BS)))
        k += BS
    outs += m.push_axial(2147483000.0, FS, z_at(np.arange(BS)))
    for _ in range(10):
        outs += m.push_angle(T0 + k / FS, FS, a_at(np.arange(k, k + BS)))
        outs += m.push_axial(T0 + k / FS, FS, z_at(np.arange(k, k + BS), 150e-6, 800.0))
        k += BS
    assert m.queued_blocks <= 1
    far = [o for o in outs if o.stamp_s > 1e9]
    assert len(far) == 1 and far[0].samples_rejected == BS
    assert all(np.isfinite(o.gap_m).all() for o in outs if o.stamp_s < 1e9)
    assert len(outs) >= 30
    ev = all_events(outs, m)
    assert ("SENSOR_FAULT.ALERT.axial", "RAISED") in ids(ev)
    assert "time base" in m.stats[AXIAL].last_problem or any(
        "time base" in n for n in m.notes)
    assert ("ROTOR_RING_SEPARATION.DANGER", "RAISED") in ids(ev, "ROTOR")


def test_a_far_stamp_confirmed_by_the_next_block_is_a_new_time_base(n370):
    """A stream that really moved on (two blocks in a row on the new base) is taken as a
    new time base after one refused block: the twin re-initialised there."""
    m = mon(n370, use_angle=False)
    outs = []
    for i in range(10):
        outs += m.push_axial(T0 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)))
    t1 = T0 + 1e6
    for i in range(5):
        outs += m.push_axial(t1 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)))
    assert m.stats[AXIAL].samples_block_rejected == BS
    assert all(np.isfinite(o.gap_m).all() for o in outs[11:])
    assert m.reinitialisations == 1


def test_a_forward_jump_of_one_channel_does_not_stall_the_twin(n370):
    """One axial block 5 s ahead (within the far-stamp limit), then both channels go on
    as before: the block is released once the angle moved on past channel_skew_s, not after
    the 5 s the angle needs to reach it; while it waits it ages (backlog age > 0)."""
    m = mon(n370, channel_skew_s=0.1)
    outs = []
    k = 0
    for _ in range(10):
        outs += m.push_angle(T0 + k / FS, FS, a_at(np.arange(k, k + BS)))
        outs += m.push_axial(T0 + k / FS, FS, z_at(np.arange(k, k + BS)))
        k += BS
    outs += m.push_axial(T0 + 5.0 + k / FS, FS, z_at(np.arange(k, k + BS)))
    assert m.queued_blocks == 1
    q = m._queue[0]
    assert m.backlog_age_s(wall_now=q.wall_s + 0.3) == pytest.approx(0.3)
    for _ in range(6):
        outs += m.push_angle(T0 + k / FS, FS, a_at(np.arange(k, k + BS)))
        outs += m.push_axial(T0 + k / FS, FS, z_at(np.arange(k, k + BS)))
        k += BS
    assert m.queued_blocks <= 3, m.queued_blocks
    assert len(outs) >= 14


# ------------------------------------------------------------------ 2: false all-clear
def test_old_queued_blocks_do_not_clear_a_stale_probe(n370):
    """2 s of axial data queued, then silence: the stale fault stands while the queue is
    worked off (those blocks arrived before the probe went stale); only new data clears it,
    and /diagnostics says stale as long as the alarm's reason stands."""
    m = mon(n370, use_angle=False, stale_s=0.5)
    clock = 10.0
    for i in range(0, 40):
        m.push_axial(T0 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)),
                     clock_s=clock, defer=True)
        clock += 0.05
    ev = m.tick(m.measurement_now(clock + 0.6), clock_s=clock + 0.6)
    assert ("SENSOR_FAULT.DANGER.axial", "RAISED") in ids(ev)
    outs = m.flush()
    ev = all_events(outs, m) + m.tick(m.measurement_now(clock + 3.0), clock_s=clock + 3.0)
    assert ("SENSOR_FAULT.DANGER.axial", "CLEARED") not in ids(ev)
    assert m.alarms.is_active("SENSOR_FAULT.DANGER.axial")
    assert "stale" in m.fault_reasons()["SENSOR_FAULT.DANGER.axial"]
    assert m.diagnostics()[AXIAL]["stale"]
    # new data: the reason clears, the alarm returns after its off-delay
    outs = []
    k0 = 40 * BS + int(5 * FS)
    for i in range(30):
        outs += m.push_axial(T0 + (k0 + i * BS) / FS, FS, z_at(np.arange(BS)),
                             clock_s=clock + 5.0 + 0.05 * i)
    assert ("SENSOR_FAULT.DANGER.axial", "CLEARED") in ids(all_events(outs, m))
    assert not m.diagnostics()[AXIAL]["stale"]


# ------------------------------------------------------------------ 3: mislabelled rate
def test_a_mislabelled_sample_rate_is_a_sensor_fault_naming_both_rates(n370):
    """Blocks stamped as 10 kHz that carry 20 kHz (the stamps advance at 20 kHz)."""
    m = mon(n370, use_angle=False)
    outs = []
    for i in range(20):
        outs += m.push_axial(T0 + i * BS / FS, FS / 2, z_at(np.arange(i * BS, (i + 1) * BS)))
    ev = all_events(outs, m)
    raised = [e for e in ev if e.alarm_id.startswith("SENSOR_FAULT")
              and e.event.value == "RAISED" and e.alarm_id.endswith("axial")]
    assert raised, ids(ev)
    reasons = m.fault_reasons()
    assert any("rate" in r for v in reasons.values() for r in v), reasons
    text = raised[0].text
    assert "10000" in text and "20000" in text, text


def test_a_correct_rate_with_a_few_lost_blocks_is_no_rate_fault(n370):
    m = mon(n370, use_angle=False)
    outs = []
    for i in range(30):
        if i % 7 == 3:
            continue  # a lost block now and then
        outs += m.push_axial(T0 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)))
    assert not ids(all_events(outs, m)), ids(all_events(outs, m))


# ------------------------------------------------------------------ 4: stamps past 2^31 s
@pytest.mark.parametrize("t0", [2.0**31 - 0.01, 2.0**31 + 5.0, 5e9])
def test_stamps_past_2_to_the_31_are_refused(n370, t0):
    m = mon(n370, use_angle=False)
    outs = m.push_axial(t0, FS, z_at(np.arange(BS)))
    outs += m.push_angle(t0, FS, a_at(np.arange(BS)))
    assert len(outs) == 1 and outs[0].samples_rejected == BS
    assert m.stats[AXIAL].samples_block_rejected == BS
    assert "2^31" in m.stats[AXIAL].last_problem
    assert ("SENSOR_FAULT.ALERT.axial", "RAISED") in ids(all_events(outs, m))
    assert m.internal_errors == 0
    assert all(e.t_s < 2.0**31 for e in all_events(outs, m))


# ------------------------------------------------------------------ 5: two publishers
def test_a_second_source_interleaving_on_one_channel_is_a_sensor_fault(n370):
    """A second publisher sends healthy blocks 0.1 ms ahead of the real ones."""
    m = mon(n370, use_angle=False)
    outs = []
    for i in range(20):
        k = np.arange(i * BS, (i + 1) * BS)
        outs += m.push_axial(T0 + i * BS / FS, FS, z_at(k), "probe_a")
        outs += m.push_axial(T0 + i * BS / FS + 1e-4, FS, z_at(k), "probe_a")
    ev = all_events(outs, m)
    assert ("SENSOR_FAULT.ALERT.axial", "RAISED") in ids(ev)
    assert any("source" in r for v in m.fault_reasons().values() for r in v)


def test_two_frame_ids_or_publishers_on_one_channel_are_a_sensor_fault(n370):
    for how in ("frame_id", "publisher"):
        m = mon(n370, use_angle=False)
        outs = []
        for i in range(12):
            k = np.arange(i * BS, (i + 1) * BS)
            src = f"p{i % 2}"
            if how == "frame_id":
                outs += m.push_axial(T0 + i * BS / FS, FS, z_at(k), src)
            else:
                m.note_source(AXIAL, src)
                outs += m.push_axial(T0 + i * BS / FS, FS, z_at(k), "probe")
        assert ("SENSOR_FAULT.ALERT.axial", "RAISED") in ids(all_events(outs, m)), how


def test_interleaved_publication_sequence_numbers_are_a_sensor_fault(n370):
    """Two publishers with the same frame_id and disjoint stamps: the node passes each
    block's publication sequence number (DDS message info; rclpy gives no publisher GID)."""
    m = mon(n370, use_angle=False)
    outs = []
    for i in range(14):
        m.note_sequence(AXIAL, (100 if i % 2 else 5) + i // 2)
        outs += m.push_axial(T0 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)),
                             "probe")
    assert ("SENSOR_FAULT.ALERT.axial", "RAISED") in ids(all_events(outs, m))
    # one publisher restarting (its numbers start again) is no second source
    m = mon(n370, use_angle=False)
    outs = []
    for i in range(14):
        m.note_sequence(AXIAL, 1 + i if i < 7 else i - 6)
        outs += m.push_axial(T0 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)),
                             "probe")
    assert not ids(all_events(outs, m))


def test_a_frame_id_change_mid_stream_is_noted_without_alarm(n370):
    m = mon(n370, use_angle=False)
    outs = []
    for i in range(20):
        fid = "probe_a" if i < 10 else "probe_b"
        outs += m.push_axial(T0 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)), fid)
    assert any("frame_id" in n and "probe_b" in n for n in m.notes), list(m.notes)
    assert not ids(all_events(outs, m))


# ------------------------------------------------------------------ 6: lost blocks
def test_lost_blocks_are_counted_missing_on_both_channels(n370):
    """Every other block lost on the angle channel; axial blocks shed by load shedding with
    lost blocks between them: missing samples counted from the stamps."""
    m = mon(n370, max_latency_s=1.0)
    for i in range(0, 40):
        k = np.arange(i * BS, (i + 1) * BS)
        if i % 2 == 0 or i >= 30:
            m.push_angle(T0 + i * BS / FS, FS, a_at(k))
    assert m.stats[ANGLE].samples_missing == 15 * BS
    m2 = mon(n370, use_angle=False, max_latency_s=1.0)
    for i in range(0, 4):
        m2.push_axial(T0 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)))
    wall = None
    for i in range(4, 24, 2):  # every other block lost, the rest queued and then shed
        m2.push_axial(T0 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)),
                      defer=True)
        wall = m2._queue[-1].wall_s
    shed = m2.shed_stale_backlog(wall_now=wall + 100.0)
    assert shed == 10 * BS
    m2.process()
    for i in range(25, 30):
        m2.push_axial(T0 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)))
    assert m2.stats[AXIAL].samples_missing == 11 * BS


# ------------------------------------------------------------------ 7: never fed
def test_a_channel_that_never_received_data_is_not_ok_after_the_start_up_inhibit(n370):
    m = mon(n370, startup_inhibit_s=5.0)
    clock = 100.0
    assert not m.tick(m.measurement_now(clock), clock_s=clock)
    assert not m.tick(m.measurement_now(clock + 4.9), clock_s=clock + 4.9)
    ev = m.tick(m.measurement_now(clock + 5.1), clock_s=clock + 5.1)
    raised = [e for e in ev if e.alarm_id.startswith("SENSOR_FAULT")
              and e.alarm_id.endswith("axial")]
    assert raised and raised[0].t_s == pytest.approx(clock + 5.1)
    assert "never" in raised[0].text or "no data" in raised[0].text
    # data arrives: the reason clears
    outs = []
    for i in range(30):
        outs += m.push_axial(clock + 6 + i * BS / FS, FS, z_at(np.arange(i * BS, (i + 1) * BS)),
                             clock_s=clock + 6 + i * 0.05)
    assert not m.fault_reasons(), m.fault_reasons()
    assert math.isfinite(outs[-1].gap_min_m)
