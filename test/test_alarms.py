"""Alarm logic (seal_monitor.alarms): setpoints, delays in measurement time, deadband, latching,
acknowledge / reset / shelve, first-out, chattering, NaN, time jumps, state file, block splits."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from seal_monitor.twin import alarms as A
from seal_monitor.twin.alarms import (
    AlarmEvent,
    AlarmKind,
    AlarmLevel,
    AlarmManager,
    EventType,
    StateFileError,
)

K, L, E = AlarmKind, AlarmLevel, EventType
REPO = Path(__file__).resolve().parent.parent
FS = 20_000.0


def sp(kind, level, setpoint=None, **kw):
    """A setpoint with the defaults of default_setpoints() unless overridden."""
    base = A.default_setpoints()[A.make_alarm_id(kind, level)]
    if setpoint is not None:
        kw["setpoint"] = setpoint
    kw.setdefault("enabled", True)
    return dataclasses.replace(base, **kw)


def mgr(*sps, **kw):
    return AlarmManager("k1_de", list(sps), **kw)


def times(n, t0=0.0, fs=FS):
    return t0 + np.arange(n) / fs


def kinds(events, etype=None):
    return [(e.event, e.alarm_id) for e in events if etype is None or e.event == etype]


def norm(x):
    """Events/records as comparable tuples (NaN equal to NaN)."""
    if isinstance(x, (list, tuple)):
        return [norm(e) for e in x]
    d = x.to_dict()
    return tuple(sorted((k, "nan" if v is None else v) for k, v in d.items()))


# ------------------------------------------------------------------ interfaces and config


def test_kind_and_level_values_match_the_message_definition():
    text = (REPO / "msg" / "SealAlarm.msg").read_text()
    consts = dict(re.findall(r"^uint8 (\w+) = (\d+)", text, flags=re.M))
    for k in AlarmKind:
        assert int(consts[k.name]) == int(k)
    for lv in AlarmLevel:
        assert int(consts[lv.name]) == int(lv)
    assert A.make_alarm_id(K.SENSOR_FAULT, L.DANGER, "axial") == "SENSOR_FAULT.DANGER.axial"
    assert A.parse_alarm_id("LOW_GAP.DANGER") == (K.LOW_GAP, L.DANGER, "")
    for bad in ("LOW_GAP", "LOW.DANGER", "LOW_GAP.DANGER.a.b", "LOW_GAP.DANGER.a b"):
        with pytest.raises(ValueError):
            A.parse_alarm_id(bad)


def test_event_carries_every_sealalarm_field():
    text = (REPO / "msg" / "SealAlarm.msg").read_text()
    fields = set()
    for line in text.splitlines():
        line = line.split("#")[0].strip()
        if line and "=" not in line:
            fields.add(line.split()[1])
    names = {f for f in AlarmEvent.__dataclass_fields__}
    mapping = {"header": "t_s", "shelved_until": "shelved_until_s", "onset": "onset_s"}
    for f in fields:
        assert mapping.get(f, f) in names, f


def test_default_setpoints():
    d = A.default_setpoints()
    assert d["LOW_GAP.ALERT"].setpoint == 0.5 and d["LOW_GAP.DANGER"].setpoint == 0.25
    assert d["LOW_GAP.DANGER"].direction == "low" and d["LOW_GAP.DANGER"].unit == "ratio"
    assert d["FACE_CONTACT.ALERT"].setpoint == 1e-6
    assert d["FACE_CONTACT.DANGER"].setpoint == 0.01 and d["FACE_CONTACT.DANGER"].latching
    assert d["ROTOR_RING_SEPARATION.ALERT"].setpoint == 1e-6
    assert d["ROTOR_RING_SEPARATION.DANGER"].setpoint == 10e-6
    assert d["STATOR_RING_SEPARATION.ALERT"].setpoint == 0.5e-6
    assert d["STATOR_RING_SEPARATION.DANGER"].setpoint == 2e-6
    assert d["GAP_OPENING.ALERT"].setpoint == 2.0 and d["GAP_OPENING.DANGER"].setpoint == 4.0
    assert d["SENSOR_FAULT.DANGER"].direction == "state"
    assert all(s.latching == (s.level == L.DANGER and s.kind in A.ANALOG_KINDS)
               for s in d.values())
    # gas-film seal: no stator separation; contact seal: no film alarms
    assert not d["STATOR_RING_SEPARATION.DANGER"].enabled and d["LOW_GAP.DANGER"].enabled
    c = A.default_setpoints(contact_seal=True)
    assert c["STATOR_RING_SEPARATION.DANGER"].enabled and not c["FACE_CONTACT.ALERT"].enabled
    AlarmManager("x", d)
    AlarmManager("x", c)


@pytest.mark.parametrize("kw", [
    {"setpoint": math.nan}, {"setpoint": math.inf}, {"deadband": -0.1},
    {"on_delay_s": -1.0}, {"off_delay_s": math.nan}, {"off_delay_s": 1e6},
    {"setpoint": 1.2}, {"setpoint": 0.5, "deadband": 0.6}, {"latching": "false"},
    {"direction": "high"}, {"unit": "um"}, {"setpoint": "0.3"},
])
def test_setpoint_validation(kw):
    with pytest.raises(ValueError):
        sp(K.LOW_GAP, L.DANGER, **kw)


def test_setpoint_unit_slip_refused():
    with pytest.raises(ValueError, match="SI metres"):
        sp(K.ROTOR_RING_SEPARATION, L.DANGER, 10.0)  # 10 "um" given as metres
    with pytest.raises(ValueError, match="never returns"):
        sp(K.FACE_CONTACT, L.ALERT, 1e-6, deadband=1e-6)


def test_danger_less_severe_than_alert_refused():
    with pytest.raises(ValueError, match="above"):
        mgr(sp(K.LOW_GAP, L.ALERT, 0.3), sp(K.LOW_GAP, L.DANGER, 0.4))
    with pytest.raises(ValueError, match="below"):
        mgr(sp(K.GAP_OPENING, L.ALERT, 4.0), sp(K.GAP_OPENING, L.DANGER, 2.0))


# ------------------------------------------------------------------ delays, deadband, NaN


def test_on_delay_in_measurement_time():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, on_delay_s=0.01, off_delay_s=0.0))
    t = times(4000, t0=10.0)
    g = np.ones_like(t)
    g[1000:1150] = 0.3  # 7.5 ms: shorter than the on-delay
    g[2000:3000] = 0.3  # 50 ms
    ev = m.update(t, {K.LOW_GAP: g})
    assert kinds(ev) == [(E.RAISED, "LOW_GAP.ALERT"), (E.CLEARED, "LOW_GAP.ALERT")]
    raised, cleared = ev
    assert raised.t_s == t[2200]  # 10 ms after the crossing, on a sample (rounding tolerated)
    assert raised.onset_s == t[2000]
    assert cleared.t_s == t[3000] and cleared.value == 1.0


def test_delays_follow_stamps_not_sample_counts():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, on_delay_s=0.003, off_delay_s=0.002))
    t = np.array([0.0, 0.001, 0.0015, 0.0039, 0.004, 0.0041, 0.005, 0.0069, 0.007, 0.1])
    g = np.array([1.0, 0.3, 0.3, 0.3, 0.3, 0.3, 0.9, 0.9, 0.9, 0.9])
    ev = m.update(t, {K.LOW_GAP: g})
    assert [(e.event, e.t_s) for e in ev] == [(E.RAISED, 0.004), (E.CLEARED, 0.007)]


def test_off_delay_holds_through_short_returns():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, deadband=0.0, off_delay_s=0.1))
    t = times(20000)
    g = np.ones_like(t)
    g[100:200] = 0.4
    g[1000:1100] = 0.4  # back within 40 ms: still the same alarm
    ev = m.update(t, {K.LOW_GAP: g})
    assert kinds(ev) == [(E.RAISED, "LOW_GAP.ALERT"), (E.CLEARED, "LOW_GAP.ALERT")]
    assert ev[0].t_s == t[100]
    assert ev[1].t_s == pytest.approx(t[1100] + 0.1)


def test_deadband():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, deadband=0.05, off_delay_s=0.0))
    t = times(8)
    g = np.array([0.6, 0.5, 0.52, 0.549, 0.54, 0.545, 0.56, 0.4])
    ev = m.update(t, {K.LOW_GAP: g})
    # raised at 0.5 (<= setpoint), held in the band [0.5, 0.55], returned past 0.55
    assert [(e.event, e.t_s) for e in ev] == [(E.RAISED, t[1]), (E.CLEARED, t[6]),
                                              (E.RAISED, t[7])]
    assert ev[0].extreme_value == 0.5


def test_high_alarm_and_extreme_over_the_episode():
    m = mgr(sp(K.ROTOR_RING_SEPARATION, L.ALERT, 1e-6, off_delay_s=0.01))
    t = times(2000)
    x = np.zeros_like(t)
    x[100:110] = np.linspace(1e-6, 5e-6, 10)
    x[110:120] = 2e-6
    ev = m.update(t, {K.ROTOR_RING_SEPARATION: x})
    assert kinds(ev) == [(E.RAISED, "ROTOR_RING_SEPARATION.ALERT"),
                         (E.CLEARED, "ROTOR_RING_SEPARATION.ALERT")]
    assert ev[0].value == 1e-6 and ev[0].extreme_value == 1e-6 and ev[0].unit == "m"
    assert ev[1].extreme_value == 5e-6
    assert ev[1].t_s == pytest.approx(t[120] + 0.01)
    assert "um" in ev[0].text


def test_nan_is_no_information():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, on_delay_s=0.001, off_delay_s=0.001))
    t = times(200)
    g = np.full_like(t, np.nan)
    assert m.update(t, {K.LOW_GAP: g}) == []
    t2 = times(200, t0=t[-1] + 1 / FS)
    g2 = np.ones_like(t2)
    g2[10] = 0.3
    g2[11:100] = np.nan  # the on-delay expires inside the NaN stretch
    g2[100] = 0.3
    g2[101:] = np.nan
    ev = m.update(t2, {K.LOW_GAP: g2})
    assert [(e.event, e.t_s) for e in ev] == [(E.RAISED, t2[100])]
    assert ev[0].onset_s == t2[10]
    # NaN never clears: a probe gone NaN is no all-clear
    t3 = times(5000, t0=t2[-1] + 1 / FS)
    assert m.update(t3, {K.LOW_GAP: np.full_like(t3, np.nan)}) == []
    assert m.update(times(10, t0=t3[-1] + 1), {}) == []  # kind left out: no information
    assert m.standing().alarms[0].active


def test_non_monotone_time_rejected_and_reset_time():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, off_delay_s=0.0))
    t = times(10)
    g = np.full(10, 0.3)
    m.update(t, {K.LOW_GAP: g})
    v0 = m.version
    with pytest.raises(ValueError, match="strictly increasing"):
        m.update(np.array([1.0, 2.0, 2.0]), {K.LOW_GAP: np.ones(3)})
    with pytest.raises(ValueError, match="strictly increasing"):
        m.update(np.array([1.0, np.nan, 3.0]), {K.LOW_GAP: np.ones(3)})
    with pytest.raises(ValueError, match="backwards"):
        m.update(t, {K.LOW_GAP: np.ones(10)})
    with pytest.raises(ValueError, match="values for"):
        m.update(times(3, 5.0), {K.LOW_GAP: np.ones(4)})
    with pytest.raises(ValueError, match="set_state"):
        m.update(times(3, 5.0), {K.SENSOR_FAULT: np.ones(3)})
    with pytest.raises(ValueError, match="unknown alarm kind"):
        m.update(times(3, 5.0), {99: np.ones(3)})
    assert m.version == v0 and m.standing().alarms[0].active  # nothing changed
    m.reset_time()
    ev = m.update(t, {K.LOW_GAP: np.ones(10)})  # the replay looped: accepted after reset_time
    assert kinds(ev) == [(E.CLEARED, "LOW_GAP.ALERT")]
    assert m.standing().alarms[0].alarm_id == "LOW_GAP.ALERT"  # returned, unacknowledged


def test_reset_time_forgets_pending_timers_keeps_standing():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, on_delay_s=0.01),
            sp(K.LOW_GAP, L.DANGER, 0.25, off_delay_s=0.01, latching=True))
    t = times(100, t0=100.0)
    g = np.full(100, 0.2)
    g[-50:] = 0.4  # ALERT pending (2.5 ms of 10), DANGER returning (2.5 ms of 10)
    ev = m.update(t, {K.LOW_GAP: g})
    assert kinds(ev) == [(E.RAISED, "LOW_GAP.DANGER")]
    m.reset_time(0.0)
    t2 = times(400, t0=0.0)
    ev = m.update(t2, {K.LOW_GAP: np.full(400, 0.4)})
    # both timers restarted at the first sample of the new time base
    assert [(e.event, e.alarm_id, e.t_s) for e in ev] == [
        (E.RAISED, "LOW_GAP.ALERT", t2[200]), (E.CLEARED, "LOW_GAP.DANGER", t2[200])]
    assert "LOW_GAP.DANGER" in [r.alarm_id for r in m.standing().alarms]


def test_reset_time_keeps_remaining_shelving_time():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5))
    m.shelve("LOW_GAP.ALERT", 60.0, 100.0)  # until 160
    m.update(times(10, t0=110.0), {K.LOW_GAP: np.ones(10)})
    m.reset_time(5.0)  # the replay looped back from ~110 s to 5 s: 50 s of shelving left
    assert m.tick(54.9) == []
    ev = m.tick(60.0)
    assert [(e.event, e.t_s) for e in ev] == [(E.UNSHELVED, pytest.approx(55.0, abs=1e-3))]
    with pytest.raises(ValueError):
        m.tick(math.nan)
    with pytest.raises(ValueError):
        m.reset_time(math.inf)


# ------------------------------------------------------------------ chattering


def _square(t, lo, hi, f=1000.0):
    return np.where(np.sin(2 * np.pi * f * t + 0.1) > 0, lo, hi)


def test_chattering_condition_raises_one_alarm():
    t = times(int(2 * FS))
    g = _square(t, 0.4, 0.7)  # crosses the 0.5 setpoint 2000 times a second
    tail = times(int(2 * FS), t0=2.0)
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, deadband=0.05, off_delay_s=1.0))
    ev = m.update(t, {K.LOW_GAP: g}) + m.update(tail, {K.LOW_GAP: np.ones_like(tail)})
    assert kinds(ev) == [(E.RAISED, "LOW_GAP.ALERT"), (E.CLEARED, "LOW_GAP.ALERT")]
    assert ev[1].t_s == pytest.approx(2.0 + 1.0, abs=1e-3)
    assert ev[1].extreme_value == 0.4
    # a deadband wider than the chatter does it too
    m2 = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, deadband=0.25, off_delay_s=0.0))
    assert kinds(m2.update(t, {K.LOW_GAP: g})) == [(E.RAISED, "LOW_GAP.ALERT")]
    # without either, the same signal is a flood (what the two settings prevent)
    m3 = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, deadband=0.0, off_delay_s=0.0))
    assert len(m3.update(t, {K.LOW_GAP: g})) > 3000


# ------------------------------------------------------------------ latching, ack, reset


def test_latching_and_reset_refused_while_active():
    m = mgr(sp(K.FACE_CONTACT, L.DANGER, 0.01, off_delay_s=0.0))
    t = times(100)
    f = np.zeros(100)
    f[10:20] = 0.05
    f[20:] = 0.02  # in the deadband: still active
    m.update(t, {K.FACE_CONTACT: f})
    r = m.reset("FACE_CONTACT.DANGER", 1.0, "ann")
    assert not r.success and "still stands" in r.message and r.events == ()
    t2 = times(100, t0=t[-1] + 1 / FS)
    ev = m.update(t2, {K.FACE_CONTACT: np.zeros(100)})
    assert kinds(ev) == [(E.CLEARED, "FACE_CONTACT.DANGER")]
    assert ev[0].latched and not ev[0].active
    r = m.acknowledge("FACE_CONTACT.DANGER", 2.0, "ann")
    assert r.success and [r.alarm_id for r in m.standing().alarms] == ["FACE_CONTACT.DANGER"]
    r = m.reset("FACE_CONTACT.DANGER", 3.0, "ann")
    assert r.success and r.alarm_ids == ("FACE_CONTACT.DANGER",)
    assert kinds(r.events) == [(E.RESET, "FACE_CONTACT.DANGER")] and r.events[0].t_s == 3.0
    assert r.events[0].operator == "ann" and not r.events[0].latched
    assert m.standing().alarms == ()
    r = m.reset("FACE_CONTACT.DANGER", 3.0)
    assert not r.success and "not latched" in r.message


def test_reset_all_resets_returned_and_names_active():
    m = mgr(sp(K.LOW_GAP, L.DANGER, 0.25, off_delay_s=0.0, latching=True),
            sp(K.GAP_OPENING, L.DANGER, 4.0, off_delay_s=0.0, latching=True))
    t = times(10)
    g = np.array([0.2] * 5 + [0.9] * 5)
    o = np.full(10, 5.0)
    m.update(t, {K.LOW_GAP: g, K.GAP_OPENING: o})
    r = m.reset("all", 1.0)
    assert r.success and r.alarm_ids == ("LOW_GAP.DANGER",)
    assert "GAP_OPENING.DANGER" in r.message
    # reset also acknowledges: the returned one is gone, the active one stays
    assert [x.alarm_id for x in m.standing().alarms] == ["GAP_OPENING.DANGER"]


def test_acknowledge_one_and_all():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, off_delay_s=0.0),
            sp(K.GAP_OPENING, L.ALERT, 2.0, off_delay_s=0.0))
    t = times(10)
    m.update(t, {K.LOW_GAP: np.array([0.3] * 5 + [1.0] * 5), K.GAP_OPENING: np.full(10, 3.0)})
    s = m.standing()
    assert [(x.alarm_id, x.active, x.acknowledged) for x in s.alarms] == [
        ("LOW_GAP.ALERT", False, False), ("GAP_OPENING.ALERT", True, False)]
    r = m.acknowledge("LOW_GAP.ALERT", 1.0, "bob")
    assert r.success and r.alarm_ids == ("LOW_GAP.ALERT",)
    assert r.events[0].acknowledged and r.events[0].operator == "bob"
    assert [x.alarm_id for x in m.standing().alarms] == ["GAP_OPENING.ALERT"]  # returned+acked
    r = m.acknowledge("LOW_GAP.ALERT", 1.0)  # retried call: harmless
    assert r.success and r.events == ()
    r = m.acknowledge("all", 2.0)
    assert r.alarm_ids == ("GAP_OPENING.ALERT",)
    rec = m.standing().alarms[0]
    assert rec.active and rec.acknowledged and rec.event == E.ACKNOWLEDGED
    assert m.acknowledge("all", 3.0).message == "nothing to acknowledge"


def test_reraise_within_episode_needs_new_ack():
    m = mgr(sp(K.LOW_GAP, L.DANGER, 0.25, deadband=0.05, off_delay_s=0.0, latching=True))
    t = times(30)
    g = np.array([0.2] * 10 + [0.9] * 10 + [0.1] * 10)
    ev = m.update(t[:10], {K.LOW_GAP: g[:10]})
    m.acknowledge("all", t[9])
    ev = m.update(t[10:], {K.LOW_GAP: g[10:]})
    assert kinds(ev) == [(E.CLEARED, "LOW_GAP.DANGER"), (E.RAISED, "LOW_GAP.DANGER")]
    assert not ev[1].acknowledged and ev[1].onset_s == t[0]  # same episode (latched)
    assert ev[1].extreme_value == 0.1


# ------------------------------------------------------------------ shelving


def test_shelve_suppresses_and_expires_via_tick():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, off_delay_s=0.0))
    r = m.shelve("LOW_GAP.ALERT", 10.0, 0.0, "eve")
    assert r.success and kinds(r.events) == [(E.SHELVED, "LOW_GAP.ALERT")]
    assert r.events[0].shelved and r.events[0].shelved_until_s == 10.0
    t = times(100, t0=1.0)
    assert m.update(t, {K.LOW_GAP: np.full(100, 0.3)}) == []  # suppressed
    s = m.standing()
    assert [(x.alarm_id, x.shelved) for x in s.alarms] == [("LOW_GAP.ALERT", True)]
    assert s.first_out_id == ""  # shelved alarms are not first-out
    assert m.tick(9.9) == []
    ev = m.tick(12.0)
    assert [(e.event, e.t_s) for e in ev] == [(E.UNSHELVED, 10.0), (E.RAISED, 10.0)]
    assert ev[1].active and not ev[1].acknowledged and ev[1].first_out
    assert ev[1].onset_s == t[0]
    assert m.tick(13.0) == []


def test_shelve_expiry_inside_a_block_is_exact_and_split_invariant():
    def run(blocks):
        m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, off_delay_s=0.0))
        out = list(m.shelve("LOW_GAP.ALERT", 0.00251, 0.0).events)
        t = times(200)
        g = np.array([0.3, 0.9] * 100)
        for a, b in zip(blocks[:-1], blocks[1:], strict=True):
            out += m.update(t[a:b], {K.LOW_GAP: g[a:b]})
        return out

    ev = run([0, 200])
    assert ev[1].event == E.UNSHELVED and ev[1].t_s == 0.00251
    assert ev[2].event == E.RAISED and ev[2].t_s == pytest.approx(0.00251)  # re-annunciated
    assert ev[3].event == E.CLEARED and ev[3].t_s == times(200)[51]
    assert norm(run([0, 7, 50, 51, 52, 200])) == norm(ev)


def test_unshelve_reannunciates_active_alarm():
    m = mgr(sp(K.GAP_OPENING, L.ALERT, 2.0, off_delay_s=0.0))
    t = times(10)
    m.update(t, {K.GAP_OPENING: np.full(10, 3.0)})
    m.acknowledge("all", 0.001)
    m.shelve("GAP_OPENING.ALERT", 100.0, 0.001)
    r = m.unshelve("GAP_OPENING.ALERT", 5.0, "eve")
    assert r.success and kinds(r.events) == [(E.UNSHELVED, "GAP_OPENING.ALERT"),
                                             (E.RAISED, "GAP_OPENING.ALERT")]
    assert not r.events[1].acknowledged and r.events[1].t_s == 5.0
    assert m.unshelve("GAP_OPENING.ALERT", 5.0).events == ()
    # a shelved alarm that returned while shelved comes back normal
    m.shelve("GAP_OPENING.ALERT", 100.0, 6.0)
    m.update(times(10, t0=7.0), {K.GAP_OPENING: np.ones(10) * 1.5})
    r = m.shelve("GAP_OPENING.ALERT", 0, 8.0)  # 0 unshelves (ShelveAlarm.srv)
    assert kinds(r.events) == [(E.UNSHELVED, "GAP_OPENING.ALERT")] and m.standing().alarms == ()


def test_latching_alarm_tripped_while_shelved_stands_after():
    m = mgr(sp(K.FACE_CONTACT, L.DANGER, 0.01, off_delay_s=0.0))
    m.shelve("FACE_CONTACT.DANGER", 1.0, 0.0)
    f = np.zeros(100)
    f[5:10] = 0.5
    assert m.update(times(100, t0=0.1), {K.FACE_CONTACT: f}) == []
    ev = m.tick(2.0)
    assert kinds(ev) == [(E.UNSHELVED, "FACE_CONTACT.DANGER")]
    assert ev[0].latched and not ev[0].acknowledged and not ev[0].active
    assert ev[0].extreme_value == 0.5 and ev[0].first_out
    assert m.standing().first_out_id == "FACE_CONTACT.DANGER"


# ------------------------------------------------------------------ first-out


def test_first_out_alert_before_danger_on_one_sample_and_across_kinds():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, off_delay_s=0.0),
            sp(K.LOW_GAP, L.DANGER, 0.25, off_delay_s=0.0, latching=False),
            sp(K.FACE_CONTACT, L.ALERT, 1e-6, off_delay_s=0.0))
    t = times(10)
    g = np.array([1.0, 0.2] + [0.2] * 8)
    f = np.array([0.0, 0.0, 0.0, 0.1] + [0.1] * 6)
    ev = m.update(t, {K.LOW_GAP: g, K.FACE_CONTACT: f})
    assert [(e.alarm_id, e.t_s, e.first_out) for e in ev] == [
        ("LOW_GAP.ALERT", t[1], True), ("LOW_GAP.DANGER", t[1], False),
        ("FACE_CONTACT.ALERT", t[3], False)]
    s = m.standing()
    assert s.first_out_id == "LOW_GAP.ALERT"
    assert [x.alarm_id for x in s.alarms] == ["LOW_GAP.ALERT", "LOW_GAP.DANGER",
                                              "FACE_CONTACT.ALERT"]
    assert [x.first_out for x in s.alarms] == [True, False, False]
    # the first-out returns and is acknowledged: the next one annunciated takes over
    t2 = times(10, t0=t[-1] + 1 / FS)
    m.update(t2, {K.LOW_GAP: np.full(10, 0.8), K.FACE_CONTACT: f})
    r = m.acknowledge("LOW_GAP.ALERT", 1.0)
    assert r.events[0].first_out is False
    assert m.standing().first_out_id == "LOW_GAP.DANGER"


def test_standing_changed_semantics():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, off_delay_s=0.0))
    s = m.standing()
    assert s.alarms == () and s.first_out_id == "" and math.isnan(s.t_s)
    assert m.changed_since(-1)  # a publisher starting with -1 publishes the state once
    assert not m.changed_since(s.version)
    m.update(times(10), {K.LOW_GAP: np.ones(10)})
    assert not m.changed_since(s.version)  # healthy data: nothing to republish
    assert m.standing() == s  # standing() has no side effects
    m.update(times(10, t0=1.0), {K.LOW_GAP: np.full(10, 0.3)})
    assert m.changed_since(s.version)
    s = m.standing()
    assert s.version == m.version and s.t_s == 1.0 and not m.changed_since(s.version)
    m.acknowledge("all", 2.0)
    assert m.changed_since(s.version) and m.standing().t_s == 2.0


# ------------------------------------------------------------------ state alarms


def test_state_alarm_delays_channels_and_text():
    m = mgr(sp(K.SENSOR_FAULT, L.DANGER, on_delay_s=0.5, off_delay_s=1.0),
            channels={K.SENSOR_FAULT: ["axial", "angle"]})
    assert "SENSOR_FAULT.DANGER.angle" in m.alarm_ids()
    assert m.set_state(K.SENSOR_FAULT, L.DANGER, True, 10.0, "axial stale 2 s", "axial") == []
    ev = m.tick(11.0)  # the raise is stamped when the on-delay expired, not when noticed
    assert [(e.event, e.alarm_id, e.t_s) for e in ev] == [
        (E.RAISED, "SENSOR_FAULT.DANGER.axial", 10.5)]
    assert ev[0].text.endswith("axial stale 2 s") and ev[0].channel == "axial"
    assert ev[0].value == 1.0 and ev[0].unit == ""
    assert m.is_active("SENSOR_FAULT.DANGER.axial") and m.condition("SENSOR_FAULT.DANGER.axial")
    assert not m.is_active("SENSOR_FAULT.DANGER.angle") and not m.is_active("nope")
    assert m.set_state(K.SENSOR_FAULT, L.DANGER, False, 12.0, "data back", "axial") == []
    assert m.is_active("SENSOR_FAULT.DANGER.axial")  # off-delay running
    assert not m.condition("SENSOR_FAULT.DANGER.axial")
    assert m.set_state(K.SENSOR_FAULT, L.DANGER, True, 12.5, "stale", "axial") == []
    assert m.set_state(K.SENSOR_FAULT, L.DANGER, False, 13.0, "data back", "axial") == []
    ev = m.update(times(5, t0=14.5), {})
    assert [(e.event, e.t_s) for e in ev] == [(E.CLEARED, 14.0)]
    assert ev[0].text.endswith("data back")
    # an undeclared channel is created: a fault is never lost
    ev = m.set_state(K.SENSOR_FAULT, L.DANGER, True, 20.0, "x", "probe3")
    assert m.tick(21.0)[0].alarm_id == "SENSOR_FAULT.DANGER.probe3"
    # an earlier stamp is taken as the alarm's latest time
    ev = m.set_state(K.SENSOR_FAULT, L.DANGER, False, 5.0, "ok", "probe3")
    assert m.tick(30.0)[0].t_s == 22.0
    with pytest.raises(ValueError):
        m.set_state(K.LOW_GAP, L.DANGER, True, 1.0)
    with pytest.raises(ValueError):
        m.set_state(K.MODEL_FAULT, L.DANGER, True, 1.0)  # not configured here
    with pytest.raises(ValueError):
        m.set_state(K.SENSOR_FAULT, L.DANGER, True, math.nan)
    with pytest.raises(ValueError):
        m.set_state(K.SENSOR_FAULT, L.DANGER, True, 1.0, "", "a.b")


# ------------------------------------------------------------------ operator input refused


@pytest.mark.parametrize("call", [
    lambda m: m.acknowledge("NOPE.ALERT", 1.0),
    lambda m: m.acknowledge(None, 1.0),
    lambda m: m.acknowledge("all", math.nan),
    lambda m: m.acknowledge("all", 1.0, operator=3),
    lambda m: m.reset("LOW_GAP.DANGER.x", 1.0),
    lambda m: m.unshelve("", 1.0),
    lambda m: m.shelve("LOW_GAP.ALERT", math.nan, 1.0),
    lambda m: m.shelve("LOW_GAP.ALERT", math.inf, 1.0),
    lambda m: m.shelve("LOW_GAP.ALERT", -5.0, 1.0),
    lambda m: m.shelve("LOW_GAP.ALERT", 86400.5, 1.0),
    lambda m: m.shelve("LOW_GAP.ALERT", "10", 1.0),
    lambda m: m.shelve("LOW_GAP.ALERT", True, 1.0),
    lambda m: m.shelve("LOW_GAP.ALERT", 10.0, "now"),
    lambda m: m.shelve("all", 10.0, 1.0),
    lambda m: m.shelve("GAP_OPENING.ALERT", 10.0, 1.0),
    lambda m: m.configure("LOW_GAP.ALERT", setpoint=math.nan),
    lambda m: m.configure("LOW_GAP.ALERT", on_delay_s=-1.0),
    lambda m: m.configure("LOW_GAP.ALERT", setpoint=0.2),  # below DANGER 0.25
    lambda m: m.configure("LOW_GAP.ALERT", direction="high"),
    lambda m: m.configure("LOW_GAP.ALERT", latching="yes"),
    lambda m: m.configure("LOW_GAP", setpoint=0.4),
    lambda m: m.configure("LOW_GAP.ALERT", t_s=math.nan, setpoint=0.4),
])
def test_bad_operator_input_is_refused_not_raised(call):
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5), sp(K.LOW_GAP, L.DANGER, 0.25),
            sp(K.GAP_OPENING, L.ALERT, 2.0, shelvable=False))
    v = m.version
    r = call(m)
    assert isinstance(r, A.ManagementResult)
    assert not r.success and r.message and r.events == () and r.alarm_ids == ()
    assert m.version == v


def test_unknown_id_message_names_known_ids():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5))
    r = m.acknowledge("LOW_GAP.DANGR", 0.0)
    assert "unknown alarm id 'LOW_GAP.DANGR'" in r.message and "LOW_GAP.ALERT" in r.message


# ------------------------------------------------------------------ run-time configuration


def test_configure_keeps_standing_state():
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, off_delay_s=0.0),
            sp(K.LOW_GAP, L.DANGER, 0.25, off_delay_s=0.0))
    t = times(10)
    m.update(t, {K.LOW_GAP: np.full(10, 0.45)})
    r = m.configure("LOW_GAP.ALERT", setpoint=0.4, deadband=0.02, off_delay_s=0.5)
    assert r.success and "setpoint 0.5 -> 0.4" in r.message and r.events == ()
    assert m.setpoints["LOW_GAP.ALERT"].setpoint == 0.4
    s = m.standing()
    assert s.alarms[0].active and not s.alarms[0].acknowledged  # nothing lost
    t2 = times(20000, t0=t[-1] + 1 / FS)
    ev = m.update(t2, {K.LOW_GAP: np.full(20000, 0.45)})  # 0.45 > 0.42: normal now
    assert [(e.event, e.t_s) for e in ev] == [(E.CLEARED, pytest.approx(t2[0] + 0.5))]
    # disabling an active alarm returns it; it still needs its acknowledgement
    m.update(times(10, t0=2.0), {K.LOW_GAP: np.full(10, 0.1)})
    r = m.configure("LOW_GAP.DANGER", t_s=3.0, enabled=False)
    assert r.success and kinds(r.events) == [(E.CLEARED, "LOW_GAP.DANGER")]
    assert r.events[0].t_s == 3.0 and "out of service" in r.events[0].text
    assert m.update(times(10, t0=4.0), {K.LOW_GAP: np.full(10, 0.1)}) == []
    assert "LOW_GAP.DANGER" in [x.alarm_id for x in m.standing().alarms]


# ------------------------------------------------------------------ persistence


def _tripped():
    m = AlarmManager("k1_de", A.default_setpoints())
    t = times(100)
    f = np.zeros(100)
    f[10:20] = 0.5
    g = np.ones(100)
    g[50:] = 0.1
    m.update(t, {K.FACE_CONTACT: f, K.LOW_GAP: g})
    m.acknowledge("LOW_GAP.ALERT", 0.01, "op")
    m.shelve("GAP_OPENING.DANGER", 3600.0, 0.01, "op")
    m.set_state(K.SENSOR_FAULT, L.DANGER, True, 0.004, "angle stale", "angle")
    return m


def test_state_round_trip_through_save_and_load(tmp_path):
    m = _tripped()
    before = m.standing()
    assert "FACE_CONTACT.DANGER" in [r.alarm_id for r in before.alarms]
    json.dumps(m.to_dict(), allow_nan=False)  # strict JSON
    path = tmp_path / "alarms.json"
    m.save_state(path)
    assert sorted(os.listdir(tmp_path)) == ["alarms.json"]  # no temp file left over
    m2 = AlarmManager("k1_de", A.default_setpoints())
    after = m2.load_state(path)
    assert norm(after.alarms) == norm(before.alarms)
    assert after.first_out_id == before.first_out_id
    m3 = AlarmManager.from_dict(json.loads(json.dumps(m.to_dict())))
    assert norm(m3.standing().alarms) == norm(before.alarms)
    # the restart never cleared the DANGER nobody saw: it returns, and still needs a reset
    n = int(3 * FS)
    ev = m2.update(times(n, t0=10.0), {K.FACE_CONTACT: np.zeros(n), K.LOW_GAP: np.ones(n)})
    assert (E.CLEARED, "FACE_CONTACT.DANGER") in kinds(ev)
    assert m2.reset("FACE_CONTACT.DANGER", 13.5).success
    ids = [r.alarm_id for r in m2.standing().alarms]
    assert "LOW_GAP.DANGER" in ids and "FACE_CONTACT.DANGER" not in ids
    assert "SENSOR_FAULT.DANGER.angle" in ids  # stands until the caller clears it
    assert kinds(m2.tick(3700.0)) == [(E.UNSHELVED, "GAP_OPENING.DANGER")]  # shelving kept


def test_save_is_atomic(tmp_path, monkeypatch):
    m = _tripped()
    path = tmp_path / "alarms.json"
    m.save_state(path)
    good = path.read_bytes()
    m.acknowledge("all", 1.0)

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(A.os, "replace", boom)
    with pytest.raises(OSError):
        m.save_state(path)
    assert path.read_bytes() == good and sorted(os.listdir(tmp_path)) == ["alarms.json"]


@pytest.mark.parametrize("mangle", [
    lambda b: b[: len(b) // 2],  # truncated
    lambda b: b.replace(b'"latched": true', b'"latched": false', 1),  # edited
    lambda b: b"",
    lambda b: b"\x00\xff garbage",
    lambda b: b"[]",
    lambda b: json.dumps({"sha256": "0", "state": {}}).encode(),
    lambda b: b.replace(b'"k1_de"', b'"k2_nde"'),  # another seal (checksum still fails)
])
def test_corrupt_state_file_refused(tmp_path, mangle):
    m = _tripped()
    path = tmp_path / "alarms.json"
    m.save_state(path)
    path.write_bytes(mangle(path.read_bytes()))
    fresh = AlarmManager("k1_de", A.default_setpoints())
    v = fresh.version
    with pytest.raises(StateFileError, match=re.escape(str(path))):
        fresh.load_state(path)
    assert fresh.standing().alarms == () and fresh.version == v  # unchanged


def test_state_for_another_seal_refused_and_missing_file(tmp_path):
    m = _tripped()
    other = AlarmManager("k2_nde", A.default_setpoints())
    with pytest.raises(StateFileError, match="seal"):
        other.restore(m.to_dict())
    with pytest.raises(FileNotFoundError):
        other.load_state(tmp_path / "none.json")
    bad = m.to_dict()
    bad["alarms"][0]["active"] = "yes"
    with pytest.raises(StateFileError):
        AlarmManager("k1_de").restore(bad)


def test_saved_alarm_no_longer_configured_comes_back_disabled():
    m = _tripped()
    sps = {k: v for k, v in A.default_setpoints().items() if not k.startswith("FACE_CONTACT")}
    m2 = AlarmManager.from_dict(m.to_dict(), sps)
    rec = {r.alarm_id: r for r in m2.standing().alarms}["FACE_CONTACT.DANGER"]
    assert rec.latched and not rec.active
    assert not m2.setpoints["FACE_CONTACT.DANGER"].enabled
    assert m2.acknowledge("FACE_CONTACT.DANGER", 1.0).success
    assert m2.reset("FACE_CONTACT.DANGER", 1.0).success


# ------------------------------------------------------------------ helpers


def test_monitored_values_and_stamps():
    v = A.monitored_values(gap_min_m=np.array([2e-6, 1e-6]), gap_equilibrium_m=4e-6,
                           gap_axial_m=np.array([4e-6, 4e-6]),
                           contact_force_n=np.array([0.0, 5.0]), closing_force_n=500.0,
                           rotor_ring_liftoff_m=np.zeros(2))
    assert np.allclose(v[K.LOW_GAP], [0.5, 0.25])
    assert np.allclose(v[K.GAP_OPENING], [1.5, 1.75])
    assert np.allclose(v[K.FACE_CONTACT], [0.0, 0.01])
    c = A.monitored_values(gap_min_m=np.zeros(2), gap_equilibrium_m=0.0,
                           stator_separation_m=np.ones(2) * 1e-6)
    assert set(c) == {K.STATOR_RING_SEPARATION}
    assert A.to_sec_nanosec(12.5) == (12, 500_000_000)
    assert A.to_sec_nanosec(math.nan) == (0, 0)
    assert A.to_sec_nanosec(1.9999999999) == (2, 0)


# ------------------------------------------------------------------ block-split invariance

_LEVELS = [0.1, 0.2, 0.24, 0.26, 0.29, 0.31, 0.45, 0.5, 0.53, 0.56, 1.0, math.nan]


def _split_manager(shelve_s):
    m = mgr(sp(K.LOW_GAP, L.ALERT, 0.5, deadband=0.05, on_delay_s=0.004, off_delay_s=0.01),
            sp(K.LOW_GAP, L.DANGER, 0.25, deadband=0.05, on_delay_s=0.0, off_delay_s=0.005),
            sp(K.FACE_CONTACT, L.ALERT, 0.5, deadband=0.1, on_delay_s=0.002,
               off_delay_s=0.0),
            sp(K.GAP_OPENING, L.DANGER, 4.0, deadband=0.5, off_delay_s=0.003))
    ev = []
    if shelve_s:
        ev += m.shelve("LOW_GAP.ALERT", shelve_s, 0.0).events
    return m, ev


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    runs=st.lists(st.tuples(st.sampled_from(_LEVELS), st.integers(1, 25)), min_size=1,
                  max_size=40),
    dts=st.lists(st.sampled_from([5e-5, 1e-4, 5e-4, 1e-3]), min_size=1, max_size=5),
    cuts=st.lists(st.floats(0.0, 1.0), max_size=12),
    shelve_s=st.sampled_from([0.0, 0.003, 0.0101, 0.05]),
)
def test_block_split_invariance(runs, dts, cuts, shelve_s):
    g = np.concatenate([np.full(r, lv) for lv, r in runs])
    n = g.size
    dt = np.array([dts[i % len(dts)] for i in range(n)])
    t = 1000.0 + np.cumsum(dt)
    f = 1.0 - g  # contact grows as the gap closes
    o = 1.0 / g
    vals = {K.LOW_GAP: g, K.FACE_CONTACT: f, K.GAP_OPENING: o}

    def feed(bounds):
        m, ev = _split_manager(shelve_s)
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            ev += m.update(t[a:b], {k: v[a:b] for k, v in vals.items()})
        ev += m.tick(t[-1] + 1.0)
        return ev, m.standing()

    whole, s1 = feed([0, n])
    bounds = sorted({0, n, *(int(c * n) for c in cuts)})
    split, s2 = feed(bounds)
    single, s3 = feed(list(range(n + 1)))
    assert norm(split) == norm(whole)
    assert norm(single) == norm(whole)
    assert norm(s2.alarms) == norm(s1.alarms) == norm(s3.alarms)
    assert s1.first_out_id == s2.first_out_id == s3.first_out_id
    times_ = [e.t_s for e in whole]
    assert times_ == sorted(times_)


def _reference(t, v, sp_, db, on, off, high):
    """A plain sample-by-sample model of one alarm (never acknowledged), as the spec says."""
    cond, since, active, onset, ext, out = False, None, False, None, None, []
    pick = max if high else min
    for ti, vi in zip(t.tolist(), v.tolist(), strict=True):
        if math.isnan(vi):
            continue  # no information: no transition on a NaN sample
        if onset is not None:
            ext = pick(ext, vi)
        if (vi >= sp_ if high else vi <= sp_) and not cond:
            cond, since = True, ti
        elif (vi < sp_ - db if high else vi > sp_ + db) and cond:
            cond, since = False, ti
        delay = on if cond else off
        thr = since + delay if since is not None else math.inf
        if cond != active and ti >= thr - (1e-9 + abs(thr) * 1e-15):
            active = cond
            if active and onset is None:
                onset = since
                ext = pick(vi for tj, vi in zip(t.tolist(), v.tolist(), strict=True)
                           if since <= tj <= ti and not math.isnan(vi))
            out.append((E.RAISED if active else E.CLEARED, ti, vi, onset, ext))
    return out


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    runs=st.lists(st.tuples(st.sampled_from([0.0, 0.3, 0.45, 0.48, 0.5, 0.52, 0.6, 0.9,
                                             math.nan]), st.integers(1, 20)),
                  min_size=1, max_size=30),
    dts=st.lists(st.sampled_from([5e-5, 1e-4, 3e-4]), min_size=1, max_size=4),
    db=st.sampled_from([0.0, 0.02, 0.1]),
    on=st.sampled_from([0.0, 1e-4, 5e-4, 2e-3]),
    off=st.sampled_from([0.0, 1e-4, 5e-4, 2e-3]),
    high=st.booleans(),
    cuts=st.lists(st.floats(0.0, 1.0), max_size=8),
)
def test_matches_sample_by_sample_reference(runs, dts, db, on, off, high, cuts):
    x = np.concatenate([np.full(r, lv) for lv, r in runs])
    n = x.size
    t = 50.0 + np.cumsum([dts[i % len(dts)] for i in range(n)])
    if high:  # rotor ring lift-off [m] around a 5 um setpoint
        kind, sp_, dbv, v = K.ROTOR_RING_SEPARATION, 5e-6, db * 1e-5, x * 1e-5
    else:  # min gap / equilibrium gap around 0.5
        kind, sp_, dbv, v = K.LOW_GAP, 0.5, db, x
    m = mgr(sp(kind, L.ALERT, sp_, deadband=dbv, on_delay_s=on, off_delay_s=off))
    ev = []
    bounds = sorted({0, n, *(int(c * n) for c in cuts)})
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        ev += m.update(t[a:b], {kind: v[a:b]})
    got = [(e.event, e.t_s, e.value, e.onset_s, e.extreme_value) for e in ev]
    assert got == _reference(t, v, sp_, dbv, on, off, high)


# ------------------------------------------------------------------ performance sanity


def test_healthy_million_samples_complete():
    m = AlarmManager("k1_de", A.default_setpoints(contact_seal=False))
    n = 1_000_000
    t = times(n, t0=1.7e9)
    rng = np.random.default_rng(1)
    g = 1.0 + 0.05 * rng.standard_normal(n)
    vals = {K.LOW_GAP: g, K.GAP_OPENING: 2.0 - g, K.FACE_CONTACT: np.zeros(n),
            K.ROTOR_RING_SEPARATION: np.zeros(n), K.STATOR_RING_SEPARATION: np.zeros(n)}
    assert m.update(t, vals) == []
    assert m.standing().alarms == ()
