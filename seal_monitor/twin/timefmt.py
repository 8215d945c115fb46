"""Times for people: ISO-8601 UTC text from seconds since the Unix epoch (measurement time).

Machine output (JSON, message fields) keeps its numbers; texts that a person reads (alarm
texts, the ``watch`` console) use :func:`iso_utc`, e.g. ``1700000000.0979`` ->
``2023-11-14T22:13:20.098Z``.
"""

from __future__ import annotations

import datetime as _dt
import math

__all__ = ["iso_utc", "iso_utc_time"]

_EPOCH = _dt.datetime(1970, 1, 1, tzinfo=_dt.UTC)


def iso_utc(t_s: float, digits: int = 3, none: str = "none") -> str:
    """ISO-8601 UTC text (``YYYY-MM-DDTHH:MM:SS.fffZ``) of a time ``t_s`` [s since the epoch],
    rounded to ``digits`` decimals of a second (0..6). ``none`` for NaN; a time outside the
    calendar (beyond year 1..9999, or infinite) as plain seconds (``1e+300 s``)."""
    digits = max(0, min(6, int(digits)))
    try:
        t = float(t_s)
    except (TypeError, ValueError):
        return str(t_s)
    if math.isnan(t):
        return none
    if not math.isfinite(t) or abs(t) > 2.5e11:
        return f"{t:.6g} s"
    scale = 10**digits
    ticks = round(t * scale)  # whole units of 10^-digits s (exact for |t| < 2.5e11 s at ms)
    whole, frac = divmod(ticks, scale)
    try:
        when = _EPOCH + _dt.timedelta(seconds=whole)
    except OverflowError:
        return f"{t:.6g} s"
    text = when.strftime("%Y-%m-%dT%H:%M:%S")
    if when.year < 1000:  # strftime's %Y does not pad on every platform
        text = f"{when.year:04d}{text[len(str(when.year)):]}"
    return f"{text}.{frac:0{digits}d}Z" if digits else f"{text}Z"


def iso_utc_time(t_s: float, digits: int = 3, none: str = "none") -> str:
    """The time of day of :func:`iso_utc` only (``HH:MM:SS.fffZ``), for lines that already
    show the date."""
    text = iso_utc(t_s, digits, none)
    return text.split("T", 1)[1] if "T" in text else text
