"""``seal-monitor watch`` (issue 18, section 4): the status screen and the plain lines as pure
functions over hand-made messages (no DDS), at most 100 columns, "no gap data yet", times
in ISO-8601 UTC; and the alarm texts' times in ISO UTC. The live check (``watch --plain``
against a node) is ``test_node_features.py::test_watch_console``."""

from __future__ import annotations

import dataclasses
import io
import math
import re

import numpy as np
import pytest
from seal_monitor_msgs.msg import AlarmState, GapPrediction, SealAlarm

from seal_monitor.ros import watch
from seal_monitor.ros.watch_screen import (
    CLEAR_BELOW,
    CLEAR_EOL,
    HOME,
    WIDTH,
    SealView,
    fit,
    plain_alarm_line,
    plain_gap_line,
    plain_model_line,
    plain_state_lines,
    plain_twin_line,
    render_screen,
    screen_frame,
)
from seal_monitor.twin import alarms as A
from seal_monitor.twin.timefmt import iso_utc, iso_utc_time

T0 = 1700000000.0979  # 2023-11-14T22:13:20.098Z
ISO = re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?Z")
NS = "/train_a/k1_de_with_a_rather_long_namespace"


def _stamp(msg, t_s: float) -> None:
    sec = math.floor(t_s)
    msg.sec, msg.nanosec = int(sec), int(round((t_s - sec) * 1e9))


def gap_msg(t_s: float = T0, gap_min_m: float = 2.345e-6, rejected: int = 0,
            liftoff_m: float = 0.125e-6) -> GapPrediction:
    m = GapPrediction()
    _stamp(m.header.stamp, t_s)
    m.seal_id, m.model = "k1_de", "n370 (three-mass)"
    m.sample_rate_hz = 20000.0
    m.gap_m = list(np.full(400, 3.0e-6))
    m.gap_min_m, m.gap_max_m, m.gap_mean_m = gap_min_m, 3.712e-6, 3.027e-6
    m.gap_equilibrium_m = 3.027e-6
    m.rotor_ring_liftoff_max_m = liftoff_m
    m.angle_used = True
    m.samples_rejected = rejected
    return m


def alarm_msg(alarm_id: str = "LOW_GAP.DANGER", t_s: float = T0, active: bool = True,
              text: str = "LOW_GAP DANGER: gap low", **kw) -> SealAlarm:
    a = SealAlarm()
    _stamp(a.header.stamp, t_s)
    _stamp(a.onset, t_s - 1.0)
    a.seal_id, a.alarm_id, a.kind, a.level = "k1_de", alarm_id, 2, 2
    a.active, a.text = active, text
    a.value, a.setpoint, a.unit = 0.2, 0.3, "ratio"
    for k, v in kw.items():
        setattr(a, k, v)
    return a


def state_msg(*alarms: SealAlarm) -> AlarmState:
    st = AlarmState()
    _stamp(st.header.stamp, T0)
    st.seal_id = "k1_de"
    st.alarms = list(alarms)
    st.first_out_alarm_id = alarms[0].alarm_id if alarms else ""
    return st


def fed_view(ns: str = NS, contact_line_m: float = 0.25e-6) -> SealView:
    v = SealView(ns)
    v.on_gap(gap_msg(), rx_s=100.0)
    v.on_gap(gap_msg(T0 + 0.02, gap_min_m=2.5e-6, rejected=3), rx_s=100.02)
    v.contact_line_m, v.contact_note = contact_line_m, ""
    sh = alarm_msg("SENSOR_FAULT.ALERT.axial", active=False, shelved=True, latched=True,
                   acknowledged=True)
    _stamp(sh.shelved_until, T0 + 600)
    v.on_state(state_msg(alarm_msg(first_out=True), sh))
    v.on_twin_status(b"\x00", "axial+angle, n370 (three-mass)", 100.0)
    v.roll()
    return v


def test_iso_utc():
    assert iso_utc(T0) == "2023-11-14T22:13:20.098Z"
    assert iso_utc(T0, 0) == "2023-11-14T22:13:20Z"
    assert iso_utc(T0, 6) == "2023-11-14T22:13:20.097900Z"
    assert iso_utc_time(T0) == "22:13:20.098Z"
    assert iso_utc(0.0) == "1970-01-01T00:00:00.000Z"
    assert iso_utc(1700000000.9999) == "2023-11-14T22:13:21.000Z"  # rounding carries
    assert iso_utc(math.nan) == "none" and iso_utc(math.nan, none="never") == "never"
    assert iso_utc(1e300) == "1e+300 s" and iso_utc(math.inf) == "inf s"


def test_alarm_texts_say_iso_utc_not_epoch_seconds():
    base = A.default_setpoints()[A.make_alarm_id(A.AlarmKind.LOW_GAP, A.AlarmLevel.ALERT)]
    m = A.AlarmManager("k1_de", [dataclasses.replace(base, setpoint=0.5, enabled=True)])
    t = T0 + np.arange(4000) / 20000.0
    ev = m.update(t, {A.AlarmKind.LOW_GAP: np.full_like(t, 0.1)})
    raised = [e for e in ev if e.event == A.EventType.RAISED]
    assert raised and "condition since 2023-11-14T22:13:20.098Z" in raised[0].text, raised
    assert "1700000000" not in raised[0].text
    assert raised[0].onset_s == pytest.approx(T0)  # the numbers stay seconds
    r = m.shelve("LOW_GAP.ALERT", 60.0, T0)
    assert r.success and "until 2023-11-14T22:14:20.098Z" in r.message, r
    assert all("1700000" not in e.text for e in r.events)


def test_no_gap_data_yet_and_never_never():
    v = SealView("/")
    assert v.label == "seal"
    screen = render_screen([v], now_s=5.0)
    text = "\n".join(screen)
    assert "no gap data yet" in text and "never" not in text
    assert "standing alarms not received yet" in text and "no /diagnostics yet" in text
    line = plain_gap_line(v, v.roll(), now_s=5.0)
    assert line == "[seal] no gap data yet; 0 standing alarms"
    # data that stopped: its age
    v.on_gap(gap_msg(), rx_s=1.0)
    v.roll()
    assert "no gap data for 9.0 s (newest 2023-11-14T22:13:20.098Z)" in plain_gap_line(
        v, v.roll(), now_s=10.0)


def test_screen_block_per_seal_within_100_columns():
    views = [fed_view(), fed_view("/train_a/k1_nde", contact_line_m=math.nan)]
    views[1].contact_note = "contact line unknown: no preset 'x', ValueError"
    views[0].on_gap(gap_msg(), rx_s=100.5)  # a new window that is not closed yet
    events = [plain_alarm_line(NS, alarm_msg(text="x" * 300)) for _ in range(30)]
    lines = render_screen(views, now_s=100.5, events=events, wall_s=T0, width=160)
    assert all(len(ln) <= WIDTH for ln in lines), [len(ln) for ln in lines]
    text = "\n".join(lines)
    assert "seal-monitor watch  2023-11-14T22:13:20Z  2 seals" in lines[0]
    assert text.count("== ") == 2  # one block per namespace
    # the last closed window: min over both blocks, max lift-off, margin = gap - contact line
    assert "min 2.345  mean 3.027  max 3.712 um   equilibrium 3.027 um" in text
    assert "lift-off  0.125 um   margin 2.095 um (contact line 0.250 um)" in text
    assert "margin n/a (contact line unknown: no preset 'x', ValueError)" in text
    assert "newest 2023-11-14T22:13:20.118Z, age 0.5 s, 2 blocks/period, 3 rejected" in text
    assert "twin      OK    axial+angle, n370 (three-mass)" in text
    assert "2 standing, first-out LOW_GAP.DANGER" in text
    row = next(ln for ln in lines if "SENSOR_FAULT.ALERT.axial" in ln)
    assert "returned acked" in row and "shelved to 22:23:20Z" in row and "latched" in row
    row = next(ln for ln in lines if ln.strip().startswith("LOW_GAP.DANGER"))
    assert "ACTIVE" in row and "UNACKED" in row and "first-out" in row
    assert row.endswith("since 22:13:19Z")  # the date as the record's: time of day only
    assert "recent alarm events" in text and text.count(" ALARM ") == 30
    assert "1700000000" not in text
    # a small terminal: cut to its size, the events first to go
    small = render_screen(views, now_s=100.5, events=events, width=60, height=12)
    assert len(small) == 12 and all(len(ln) <= 60 for ln in small)
    assert "recent alarm events" not in "\n".join(small)
    # redrawn in place: cursor home, each line cleared, the rest cleared; no final newline
    frame = screen_frame(lines)
    assert frame.startswith(HOME) and frame.endswith(CLEAR_BELOW)
    assert frame.count(CLEAR_EOL) == len(lines) and not frame.endswith("\n" + CLEAR_BELOW)


def test_plain_lines_under_100_columns_with_iso_times():
    long_lines = plain_state_lines(fed_view()) + [plain_model_line(fed_view())]
    assert long_lines[0] == fit(f"[{NS}] seal k1_de: 2 standing alarms, first-out "
                                "LOW_GAP.DANGER")  # a long namespace: cut to 100 columns
    assert all(len(ln) <= WIDTH for ln in long_lines)
    v = fed_view("/train_a/k1_de")
    lines = plain_state_lines(v)
    assert plain_state_lines(fed_view("/k1"))[0] == (
        "[/k1] seal k1_de: 2 standing alarms, first-out LOW_GAP.DANGER")
    row = plain_state_lines(fed_view("/k1"))[2]
    assert row.startswith("[/k1]   SENSOR_FAULT.ALERT.axial returned acked    latched, "), row
    assert "shelved to 22:23:20Z  since 22:13:19Z" in row
    lines.append(plain_model_line(v))
    assert "equilibrium gap 3.027 um, contact line 0.250 um" in lines[-1]
    v.on_gap(gap_msg(), rx_s=101.0)
    lines.append(plain_gap_line(v, v.roll(), now_s=101.0))
    assert lines[-1] == ("[/train_a/k1_de] 2023-11-14T22:13:20.098Z gap min 2.345 um, "
                         "lift 0.125 um, margin 2.095 um, 1 blk")
    short = SealView("/k1")
    short.on_gap(gap_msg(rejected=5), 1.0)
    assert plain_gap_line(short, short.roll(), 1.0) == (
        "[/k1] 2023-11-14T22:13:20.098Z gap min 2.345 um, lift 0.125 um, margin n/a, 1 blk, "
        "5 rejected")
    lines.append(plain_alarm_line(v.label, alarm_msg(text="why " * 100)))
    assert " 2023-11-14T22:13:20.098Z ALARM LOW_GAP.DANGER ACTIVE UNACKED: why" in lines[-1]
    assert lines[-1].endswith("...")
    lines.append(plain_twin_line(v))
    assert lines[-1] == "[/train_a/k1_de] twin OK: axial+angle, n370 (three-mass)"
    assert all(len(ln) <= WIDTH and "\n" not in ln for ln in lines), lines
    assert all(ISO.search(ln) for ln in lines[4:6]), lines
    assert not any("1700000000" in ln for ln in lines)
    assert fit("a\nb") == "a b" and len(fit("x" * 500)) == WIDTH


def test_plain_chosen_off_a_terminal(monkeypatch):
    monkeypatch.setenv("TERM", "xterm")
    assert watch._use_plain(io.StringIO())

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert not watch._use_plain(Tty())
    monkeypatch.setenv("TERM", "dumb")
    assert watch._use_plain(Tty())


def test_contact_line_of_the_model_named():
    line, note = watch.contact_line_for_model("n370 (three-mass)", wait=True)
    assert line == pytest.approx(0.25e-6) and note == ""
    line, note = watch.contact_line_for_model("no_such_seal (seal file)", wait=True)
    assert math.isnan(line) and "no preset 'no_such_seal'" in note
