"""What ``seal-monitor watch`` shows, as pure functions over received messages (no rclpy, no
DDS: the tests feed recorded or hand-made messages): the state kept per seal
(:class:`SealView`), the status screen redrawn in place (:func:`render_screen`) and the lines
of the plain scrolling mode (``plain_*``). Times for people are ISO-8601 UTC; every line is at
most :data:`WIDTH` columns. Messages are read by field name only (``seal_monitor_msgs``
GapPrediction, SealAlarm, AlarmState)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..twin.alarms import AlarmKind
from ..twin.timefmt import iso_utc

__all__ = [
    "CLEAR_BELOW", "CLEAR_EOL", "HOME", "KIND_NAMES", "LEVEL_NAMES", "STALE_AFTER_S", "WIDTH",
    "SealView", "Window", "fit", "format_alarm", "plain_alarm_line", "plain_gap_line",
    "plain_model_line", "plain_state_lines", "plain_twin_line", "render_screen", "screen_frame",
    "stamp_s",
]

#: Widest line printed [columns].
WIDTH = 100
#: ANSI: cursor home, clear to the end of the line, clear below the cursor.
HOME, CLEAR_EOL, CLEAR_BELOW = "\x1b[H", "\x1b[K", "\x1b[J"
#: SealAlarm.kind -> its name (the alarm manager's table, not a copy).
KIND_NAMES = {k.value: k.name for k in AlarmKind}
#: diagnostic_msgs/DiagnosticStatus levels.
LEVEL_NAMES = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
#: Data older than this (receive time) is shown as "no gap data for ..." [s].
STALE_AFTER_S = 3.0


def stamp_s(stamp: Any) -> float:
    """``builtin_interfaces/Time`` in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def fit(text: str, width: int = WIDTH) -> str:
    """``text`` on one line of at most ``width`` columns (cut with "..." when longer)."""
    text = " ".join(text.splitlines())
    return text if len(text) <= width else text[:max(width - 3, 0)] + "..."


def _um(x_m: float) -> str:
    """A length [m] in micrometres, 3 decimals; "n/a" when not finite."""
    return f"{x_m * 1e6:.3f}" if math.isfinite(x_m) else "n/a"


def _age(age_s: float) -> str:
    if not math.isfinite(age_s):
        return "n/a"
    return f"{age_s:.1f} s" if age_s < 600 else f"{age_s / 60:.0f} min"


@dataclass
class Window:
    """seal/gap blocks of one seal over one statistics period."""

    blocks: int = 0
    samples: int = 0
    rejected: int = 0
    gap_min_m: float = math.inf
    gap_max_m: float = -math.inf
    gap_sum_m: float = 0.0
    gap_n: int = 0
    liftoff_max_m: float = -math.inf

    def add(self, msg: Any) -> None:
        """Take one GapPrediction into the window."""
        self.blocks += 1
        n_all = len(msg.gap_m)
        self.samples += n_all
        self.rejected += int(msg.samples_rejected)
        if math.isfinite(msg.gap_min_m):
            self.gap_min_m = min(self.gap_min_m, msg.gap_min_m)
            self.gap_max_m = max(self.gap_max_m, msg.gap_max_m)
            n = n_all - int(msg.samples_rejected)
            if n > 0 and math.isfinite(msg.gap_mean_m):
                self.gap_sum_m += msg.gap_mean_m * n
                self.gap_n += n
        if math.isfinite(msg.rotor_ring_liftoff_max_m):
            self.liftoff_max_m = max(self.liftoff_max_m, msg.rotor_ring_liftoff_max_m)

    @property
    def gap_mean_m(self) -> float:
        """Sample-weighted mean gap of the window [m] (NaN without samples)."""
        return self.gap_sum_m / self.gap_n if self.gap_n else math.nan

    @property
    def gap_lo_m(self) -> float:
        """Smallest gap [m], NaN when none was predicted."""
        return self.gap_min_m if math.isfinite(self.gap_min_m) else math.nan

    @property
    def gap_hi_m(self) -> float:
        """Largest gap [m], NaN when none was predicted."""
        return self.gap_max_m if math.isfinite(self.gap_max_m) else math.nan

    @property
    def liftoff_m(self) -> float:
        """Largest rotor ring lift-off [m], NaN when none was reported."""
        return self.liftoff_max_m if math.isfinite(self.liftoff_max_m) else math.nan


@dataclass
class SealView:
    """What the console knows of one seal (one namespace). Receive times ``*_rx_s`` are the
    console's monotonic clock [s]; ``last_stamp_s`` is measurement time [s since the epoch]."""

    ns: str
    label: str = ""
    seal_id: str = ""
    model: str = ""
    equilibrium_m: float = math.nan
    angle_used: bool = False
    window: Window = field(default_factory=Window)
    last: Window | None = None
    last_stamp_s: float = math.nan
    last_rx_s: float = math.nan
    #: Gap at which asperity contact sets in [m] (NaN: unknown, ``contact_note`` says why).
    contact_line_m: float = math.nan
    contact_note: str = "contact line not known yet"
    state: Any = None
    twin_level: int | None = None
    twin_message: str = ""
    twin_rx_s: float = math.nan
    events: int = 0

    def __post_init__(self) -> None:
        if not self.label:
            self.label = self.ns if self.ns not in ("", "/") else "seal"

    def on_gap(self, msg: Any, rx_s: float) -> None:
        """A GapPrediction received at ``rx_s`` [s, monotonic]."""
        self.window.add(msg)
        self.last_stamp_s = stamp_s(msg.header.stamp)
        self.equilibrium_m = float(msg.gap_equilibrium_m)
        self.seal_id, self.model = msg.seal_id, msg.model
        self.angle_used = bool(msg.angle_used)
        self.last_rx_s = rx_s

    def on_state(self, msg: Any) -> None:
        """An AlarmState (the standing alarms)."""
        self.state = msg
        if msg.seal_id and not self.seal_id:
            self.seal_id = msg.seal_id

    def on_twin_status(self, level: Any, message: str, rx_s: float) -> bool:
        """The twin's /diagnostics status; True when level or message changed."""
        lv = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
        changed = (lv, message) != (self.twin_level, self.twin_message)
        self.twin_level, self.twin_message, self.twin_rx_s = lv, message, rx_s
        return changed

    def roll(self) -> Window | None:
        """Close the statistics window: the closed one (also kept as ``last``), or None when
        no block came in it."""
        w, self.window = self.window, Window()
        if w.blocks == 0:
            return None
        self.last = w
        return w

    def margin_m(self, w: Window | None) -> float:
        """Minimum gap minus the contact line [m] (NaN when either is unknown)."""
        if w is None:
            return math.nan
        return w.gap_lo_m - self.contact_line_m

    @property
    def standing(self) -> tuple[Any, ...]:
        """The standing SealAlarm records (none before the latched state came)."""
        return tuple(self.state.alarms) if self.state is not None else ()

    def data_text(self, now_s: float) -> str:
        """"no gap data yet", or the newest block's time and the age of the data."""
        if math.isnan(self.last_rx_s):
            return "no gap data yet"
        age = now_s - self.last_rx_s
        if age > STALE_AFTER_S:
            return f"no gap data for {_age(age)} (newest {iso_utc(self.last_stamp_s)})"
        return f"newest {iso_utc(self.last_stamp_s)}, age {_age(age)}"


# ---------------------------------------------------------------- alarms
def _flags(a: Any) -> list[str]:
    flags = ["ACTIVE  " if a.active else "returned", "acked  " if a.acknowledged else "UNACKED"]
    if a.latched:
        flags.append("latched")
    if a.first_out:
        flags.append("first-out")
    if a.shelved:
        flags.append(f"shelved to {_day_time(stamp_s(a.shelved_until), stamp_s(a.header.stamp))}")
    return flags


def _day_time(t_s: float, ref_s: float) -> str:
    """ISO UTC to the second; the time of day only when on the same date as ``ref_s``."""
    text, ref = iso_utc(t_s, 0), iso_utc(ref_s, 0)
    return text.split("T", 1)[1] if text[:10] == ref[:10] and "T" in text else text


def format_alarm(a: Any, width: int = WIDTH - 4) -> str:
    """One row for a standing SealAlarm record: id (kind.level[.channel]), active/returned,
    acked/UNACKED, latched/first-out/shelved, the onset (ISO UTC to the second; the time of
    day only when on the record's date)."""
    flags = _flags(a)
    row = f"{a.alarm_id:<24} {flags[0]} {flags[1]}"
    if len(flags) > 2:
        row += "  " + ", ".join(flags[2:])
    row += f"  since {_day_time(stamp_s(a.onset), stamp_s(a.header.stamp))}"
    return fit(row, width)


def plain_alarm_line(label: str, a: Any, width: int = WIDTH) -> str:
    """The plain line of one alarm event: time (ISO UTC), ALARM, id, state, the text."""
    flags = " ".join(f.strip() for f in _flags(a))
    return fit(f"[{label}] {iso_utc(stamp_s(a.header.stamp))} ALARM {a.alarm_id} {flags}: "
               f"{a.text}", width)


def plain_state_lines(view: SealView, width: int = WIDTH) -> list[str]:
    """The standing alarms of one seal: a summary line, then one line per alarm."""
    st = view.state
    if st is None:
        return [fit(f"[{view.label}] standing alarms not received yet", width)]
    fo = f", first-out {st.first_out_alarm_id}" if st.first_out_alarm_id else ""
    sid = f"seal {st.seal_id}: " if st.seal_id else ""
    lines = [fit(f"[{view.label}] {sid}{len(st.alarms)} standing alarms{fo}", width)]
    pre = f"[{view.label}]   "
    lines += [pre + format_alarm(a, max(20, width - len(pre))) for a in st.alarms]
    return lines


# ---------------------------------------------------------------- plain lines
def plain_model_line(view: SealView, width: int = WIDTH) -> str:
    """Which seal and model a namespace runs, its equilibrium gap and contact line."""
    line = (f"[{view.label}] seal {view.seal_id or '?'}, {view.model or '?'}, "
            f"equilibrium gap {_um(view.equilibrium_m)} um, ")
    if math.isfinite(view.contact_line_m):
        line += f"contact line {_um(view.contact_line_m)} um"
    else:
        line += f"margin n/a ({view.contact_note})"
    return fit(line, width)


def plain_gap_line(view: SealView, w: Window | None, now_s: float,
                   width: int = WIDTH) -> str:
    """The plain line of one statistics period: the newest block's time (ISO UTC), minimum
    gap, lift-off and margin [um], blocks and rejected samples; or "no gap data yet/for"."""
    if w is None:
        return fit(f"[{view.label}] {view.data_text(now_s)}; {len(view.standing)} standing "
                   "alarms", width)
    lift = _um(w.liftoff_m)
    margin = _um(view.margin_m(w))
    margin = f"{margin} um" if margin != "n/a" else margin
    rej = f", {w.rejected} rejected" if w.rejected else ""
    return fit(f"[{view.label}] {iso_utc(view.last_stamp_s)} gap min {_um(w.gap_lo_m)} um, "
               f"lift {lift} um, margin {margin}, {w.blocks} blk{rej}", width)


def plain_twin_line(view: SealView, width: int = WIDTH) -> str:
    """The twin's status (level and message) from /diagnostics."""
    level = LEVEL_NAMES.get(view.twin_level or 0, str(view.twin_level))
    return fit(f"[{view.label}] twin {level}: {view.twin_message}", width)


# ---------------------------------------------------------------- the screen
def _seal_block(view: SealView, now_s: float, width: int, max_alarms: int) -> list[str]:
    w = view.last
    mode = "axial+angle" if view.angle_used else "axial-only"
    head = f"== {view.label}"
    if view.seal_id:
        head += f"  seal {view.seal_id}"
    if view.model:
        head += f"  {view.model}  {mode}"
    head = fit(head + " ", width)
    lines = [head + "=" * max(0, width - len(head))]
    rej = f", {w.rejected} rejected samples" if w is not None and w.rejected else ""
    blk = f", {w.blocks} blocks/period{rej}" if w is not None else ""
    lines.append(f" data      {view.data_text(now_s)}{blk}")
    if w is not None:
        lines.append(f" gap       min {_um(w.gap_lo_m)}  mean {_um(w.gap_mean_m)}  max "
                     f"{_um(w.gap_hi_m)} um   equilibrium {_um(view.equilibrium_m)} um")
        if math.isfinite(view.contact_line_m):
            margin = (f"{_um(view.margin_m(w))} um (contact line "
                      f"{_um(view.contact_line_m)} um)")
        else:
            margin = f"n/a ({view.contact_note})"
        lines.append(f" lift-off  {_um(w.liftoff_m)} um   margin {margin}")
    else:
        lines.append(" gap       n/a")
    if view.twin_level is None:
        lines.append(" twin      no /diagnostics yet")
    else:
        level = LEVEL_NAMES.get(view.twin_level, str(view.twin_level))
        lines.append(f" twin      {level:<5} {view.twin_message}")
    st = view.state
    if st is None:
        lines.append(" alarms    standing alarms not received yet")
    else:
        fo = f", first-out {st.first_out_alarm_id}" if st.first_out_alarm_id else ""
        lines.append(f" alarms    {len(st.alarms)} standing{fo}")
        shown = list(st.alarms)[:max_alarms]
        lines += [f"   {format_alarm(a, width - 3)}" for a in shown]
        if len(st.alarms) > len(shown):
            lines.append(f"   ... and {len(st.alarms) - len(shown)} more")
    return [fit(ln, width) for ln in lines]


def render_screen(views: Sequence[SealView], now_s: float, events: Sequence[str] = (),
                  *, wall_s: float = math.nan, width: int = WIDTH, height: int = 0,
                  max_alarms: int = 8) -> list[str]:
    """The status screen as lines (each at most ``width`` columns, at most ``height`` lines
    when > 0): a title, a block per seal (data time and age, gap min/mean/max, lift-off,
    margin, twin status, standing alarms), then the newest alarm event lines that fit.
    ``now_s``: the console's monotonic clock [s]; ``wall_s``: wall time for the title."""
    width = max(20, min(int(width), WIDTH))
    when = f"  {iso_utc(wall_s, 0)}" if math.isfinite(wall_s) else ""
    lines = [fit(f"seal-monitor watch{when}  {len(views)} seal"
                 f"{'s' if len(views) != 1 else ''}  (Ctrl-C quits)", width), ""]
    for view in views:
        lines += _seal_block(view, now_s, width, max_alarms)
        lines.append("")
    if events:
        room = len(events) if height <= 0 else max(0, height - len(lines) - 1)
        if room:
            lines.append("recent alarm events")
            lines += [fit(e, width) for e in list(events)[-room:]]
    if height > 0:
        lines = lines[:height]
    return lines


def screen_frame(lines: Sequence[str]) -> str:
    """The text that redraws the terminal in place: cursor home, each line cleared to its
    end, the rest of the screen cleared (no newline after the last line: no scroll)."""
    return HOME + "\n".join(f"{ln}{CLEAR_EOL}" for ln in lines) + CLEAR_BELOW
