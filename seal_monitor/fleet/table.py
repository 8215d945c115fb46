"""The fleet table (one row per bag and seal) and the per-seal trend table; Parquet and CSV.

Every value of a row comes from the ``analyze --json`` document of that (bag, seal) analysis
(:func:`row_from_doc`), plus what the engine knows: ``status``, ``attempts``, ``retry_note``,
``wall_s``. Lengths in m, times in s (``*_time_s``: epoch measurement time; ``onset_s``: s since
the bag's start, as ``analyze``), rates per hour of bag.
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa

__all__ = [
    "ALARM_KINDS", "LEVELS", "SEPARATION_KINDS", "FLEET_SCHEMA", "TREND_SCHEMA",
    "row_from_doc", "error_row", "separation_time_s", "trend_rows", "write_table",
    "alarm_column",
]

#: Alarm kinds and levels of ``SealAlarm.msg`` (columns ``<kind>_<level>_n`` / ``_onset_s``).
ALARM_KINDS = ("FACE_CONTACT", "LOW_GAP", "ROTOR_RING_SEPARATION", "STATOR_RING_SEPARATION",
               "GAP_OPENING", "SENSOR_FAULT", "MODEL_FAULT")
LEVELS = ("ALERT", "DANGER")
#: The kinds whose episodes count as time in separation.
SEPARATION_KINDS = ("ROTOR_RING_SEPARATION", "STATOR_RING_SEPARATION")
_RANK = {"": 0, "ALERT": 1, "DANGER": 2}


def alarm_column(kind: str, level: str, what: str) -> str:
    """Column name of an alarm count (``what="n"``) or first onset (``"onset_s"``)."""
    return f"{kind.lower()}_{level.lower()}_{what}"


_STR, _F, _I = pa.string(), pa.float64(), pa.int64()
_BASE = [
    ("seal_id", _STR), ("bag", _STR), ("status", _STR), ("message", _STR),
    ("preset", _STR), ("seal_file", _STR), ("model", _STR),
    ("axial_topic", _STR), ("angle_topic", _STR),
    ("start_time_s", _F), ("end_time_s", _F), ("start_utc", _STR), ("end_utc", _STR),
    ("duration_s", _F),
    ("samples_in", _I), ("samples_processed", _I), ("samples_rejected", _I),
    ("samples_missing", _I),
    ("gap_min_m", _F), ("gap_mean_m", _F), ("gap_max_m", _F), ("gap_min_time_s", _F),
    ("equilibrium_gap_m", _F), ("contact_gap_m", _F),
    ("separation_max_m", _F), ("separation_time_s", _F),
    ("alarms", _I), ("worst_level", _STR), ("alarm_kinds", _STR),
]
_ALARMS = [(alarm_column(k, lv, w), _I if w == "n" else _F)
           for k in ALARM_KINDS for lv in LEVELS for w in ("n", "onset_s")]
_ENGINE = [("attempts", _I), ("retry_note", _STR), ("wall_s", _F), ("analyze_command", _STR),
           ("result_json", _STR)]
#: Columns of the fleet table, in order.
FLEET_SCHEMA = pa.schema(_BASE + _ALARMS + _ENGINE)
#: Columns of the trend table (one row per seal and bag analysed, in time order per seal).
TREND_SCHEMA = pa.schema([
    ("seal_id", _STR), ("bag", _STR), ("start_time_s", _F), ("start_utc", _STR),
    ("duration_s", _F), ("status", _STR), ("gap_min_m", _F), ("gap_min_ratio", _F),
    ("separation_time_s", _F), ("separation_s_per_h", _F), ("contact_episodes_per_h", _F),
    ("impacts_per_h", _F), ("worst_level", _STR),
])


def _utc(t_s: float | None) -> str | None:
    if t_s is None or not math.isfinite(t_s):
        return None
    return _dt.datetime.fromtimestamp(t_s, tz=_dt.UTC).isoformat(timespec="milliseconds")


def separation_time_s(doc: Mapping[str, Any]) -> float:
    """Measurement time covered by separation alarm episodes (either level), in s: the union
    of [onset, cleared] (an episode still active runs to the end of the bag)."""
    end = doc.get("duration_s") or 0.0
    spans = sorted((a["onset"], a["cleared"] if a["cleared"] is not None else end)
                   for a in doc.get("alarms", []) if a["kind"] in SEPARATION_KINDS
                   and a["onset"] is not None)
    total, cur_a, cur_b = 0.0, None, None
    for a, b in spans:
        if cur_b is None or a > cur_b:
            if cur_b is not None:
                total += cur_b - cur_a
            cur_a, cur_b = a, b
        else:
            cur_b = max(cur_b, b)
    if cur_b is not None:
        total += cur_b - cur_a
    return total


def _empty_row(seal_id: str, bag: str) -> dict[str, Any]:
    row: dict[str, Any] = {name: None for name in FLEET_SCHEMA.names}
    row.update(seal_id=seal_id, bag=bag, attempts=1, retry_note="")
    return row


def row_from_doc(seal_id: str, bag: str, doc: Mapping[str, Any]) -> dict[str, Any]:
    """The fleet-table row of one ``analyze --json`` document (engine columns at defaults:
    ``attempts`` 1, ``wall_s``/``analyze_command`` None)."""
    row = _empty_row(seal_id, bag)
    damaged = bool(doc.get("damaged"))
    start = doc.get("start_time_s")
    dur = doc.get("duration_s")
    end = start + dur if start is not None and dur is not None else None
    row.update(
        status="partial" if damaged else "ok",
        message=(doc.get("damage") or "") if damaged else "",
        preset=doc.get("preset"), seal_file=doc.get("seal_file"), model=doc.get("model"),
        axial_topic=doc["topics"].get("axial"), angle_topic=doc["topics"].get("angle"),
        start_time_s=start, end_time_s=end, start_utc=_utc(start), end_utc=_utc(end),
        duration_s=dur,
        **{k: doc.get(k) for k in ("samples_in", "samples_processed", "samples_rejected",
                                   "samples_missing", "gap_min_m", "gap_mean_m", "gap_max_m",
                                   "gap_min_time_s", "equilibrium_gap_m", "contact_gap_m")},
        separation_max_m=(doc.get("separation") or {}).get("max_m"),
        separation_time_s=separation_time_s(doc),
    )
    alarms = doc.get("alarms", [])
    row["alarms"] = len(alarms)
    worst = ""
    for k in ALARM_KINDS:
        for lv in LEVELS:
            hits = [a for a in alarms if a["kind"] == k and a["level"] == lv]
            row[alarm_column(k, lv, "n")] = len(hits)
            onsets = [a["onset"] for a in hits if a["onset"] is not None]
            row[alarm_column(k, lv, "onset_s")] = min(onsets) if onsets else None
    for a in alarms:
        if _RANK[a["level"]] > _RANK[worst]:
            worst = a["level"]
    row["worst_level"] = worst
    row["alarm_kinds"] = " ".join(sorted({f"{a['kind']}:{a['level']}" for a in alarms}))
    return row


def error_row(seal_id: str, bag: str, message: str, *, status: str = "error") -> dict[str, Any]:
    """A row for a (bag, seal) that was not analysed: ``status`` ``error`` (or ``skipped``: the
    bag holds no seal of the seals file) and why."""
    row = _empty_row(seal_id, bag)
    row.update(status=status, message=message, alarms=0, worst_level="")
    return row


def _per_h(count: float, duration_s: float | None) -> float | None:
    if not duration_s or duration_s <= 0:
        return None
    return count * 3600.0 / duration_s


def trend_rows(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The per-seal trend across bags: for every analysed row (ok or partial), in time order per
    seal: minimum gap (and its ratio to the equilibrium gap), time in separation (s, s per
    hour), FACE_CONTACT ALERT episodes per hour. ``impacts_per_h`` is None: ``analyze`` does not
    count impacts (yet)."""
    out = []
    analysed = [r for r in rows if r["status"] in ("ok", "partial")]
    for r in sorted(analysed, key=lambda r: (r["seal_id"], r["start_time_s"] or 0.0, r["bag"])):
        eq = r["equilibrium_gap_m"]
        gmin = r["gap_min_m"]
        out.append({
            "seal_id": r["seal_id"], "bag": r["bag"], "start_time_s": r["start_time_s"],
            "start_utc": r["start_utc"], "duration_s": r["duration_s"], "status": r["status"],
            "gap_min_m": gmin,
            "gap_min_ratio": gmin / eq if gmin is not None and eq else None,
            "separation_time_s": r["separation_time_s"],
            "separation_s_per_h": _per_h(r["separation_time_s"] or 0.0, r["duration_s"]),
            "contact_episodes_per_h": _per_h(r[alarm_column("FACE_CONTACT", "ALERT", "n")] or 0,
                                             r["duration_s"]),
            "impacts_per_h": None,
            "worst_level": r["worst_level"],
        })
    return out


def write_table(rows: Sequence[Mapping[str, Any]], schema: pa.Schema, stem: Path) -> list[Path]:
    """Write ``rows`` as ``stem.parquet`` and ``stem.csv`` (columns of ``schema``, in order)."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist([{k: r.get(k) for k in schema.names} for r in rows],
                                 schema=schema)
    stem.parent.mkdir(parents=True, exist_ok=True)
    pq_path, csv_path = stem.with_suffix(".parquet"), stem.with_suffix(".csv")
    pq.write_table(table, pq_path)
    pacsv.write_csv(table, csv_path)
    return [pq_path, csv_path]
