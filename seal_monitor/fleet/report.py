"""The fleet's outputs in ``--out DIR``: tables, per-task JSON, figures and ``report.md``.

- ``fleet.parquet`` / ``fleet.csv``: one row per (bag, seal) (:data:`FLEET_SCHEMA`);
- ``trend.parquet`` / ``trend.csv``: per seal, across its bags in time order;
- ``results/<seal>/<bag>-<hash>.json``: each analysis's ``analyze --json`` document;
- ``trend.png`` (minimum gap, time in separation, contact episodes, per hour of bag, over
  time per seal) and ``risk.png`` (the ranking);
- ``report.md``: the job, the seals ranked by risk (and how), the trend, the problems.

The ranking (:func:`rank_seals`) is lexicographic, worst first: (1) the worst level of a
seal-condition alarm (FACE_CONTACT, LOW_GAP, ROTOR/STATOR_RING_SEPARATION, GAP_OPENING; not the
SENSOR/MODEL_FAULT data-quality alarms) in any of its bags, DANGER > ALERT > none; (2) time in
separation per hour of bag; (3) FACE_CONTACT ALERT episodes per hour of bag; (4) the smallest
minimum gap over its bags as a fraction of its equilibrium gap (smaller first); (5) the drift
of that fraction across bags (least-squares slope per day, falling first).

Figures are ``matplotlib.figure.Figure`` drawn by the Agg canvas (no pyplot, no display).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..bags.report import matplotlib_agg
from .engine import FleetRun
from .table import (
    FLEET_SCHEMA,
    LEVELS,
    TREND_SCHEMA,
    alarm_column,
    trend_rows,
    write_table,
)

__all__ = ["SealRisk", "rank_seals", "write_outputs", "CONDITION_KINDS"]

#: Alarm kinds that say something about the seal itself (the rank's first key).
CONDITION_KINDS = ("FACE_CONTACT", "LOW_GAP", "ROTOR_RING_SEPARATION",
                   "STATOR_RING_SEPARATION", "GAP_OPENING")
_RANK = {"": 0, "ALERT": 1, "DANGER": 2}
_LEVEL_COLOURS = {"": "#4c9a2a", "ALERT": "#f0a020", "DANGER": "#d62728"}
_DPI = 110


@dataclass
class SealRisk:
    """One seal's risk figures over its analysed bags (``hours``: hours of bag analysed)."""

    seal_id: str
    worst_level: str  # worst seal-condition alarm level ("" none)
    bags: int  # bags analysed (ok or partial)
    hours: float
    separation_s_per_h: float
    contact_episodes_per_h: float
    gap_min_m: float | None
    gap_min_ratio: float | None  # smallest minimum gap / equilibrium gap
    ratio_slope_per_day: float | None  # drift of gap_min_ratio across bags [1/day]
    partial: int  # bags damaged (analysed in part)
    errors: int  # bags not analysed
    retried: int  # tasks the engine re-ran
    all_levels: str  # worst level of any alarm (as --fail-on sees it)

    def key(self) -> tuple[float, ...]:
        """Sort key, worst first (see the module docstring)."""
        ratio = self.gap_min_ratio if self.gap_min_ratio is not None else math.inf
        slope = self.ratio_slope_per_day if self.ratio_slope_per_day is not None else 0.0
        return (-_RANK[self.worst_level], -self.separation_s_per_h,
                -self.contact_episodes_per_h, ratio, slope)


def _slope_per_day(ts: Sequence[float], ys: Sequence[float]) -> float | None:
    pts = [(t, y) for t, y in zip(ts, ys, strict=True) if t is not None and y is not None]
    if len(pts) < 2:
        return None
    n = len(pts)
    mt = sum(t for t, _ in pts) / n
    my = sum(y for _, y in pts) / n
    var = sum((t - mt) ** 2 for t, _ in pts)
    if var <= 0:
        return None
    return sum((t - mt) * (y - my) for t, y in pts) / var * 86400.0


def rank_seals(rows: Sequence[Mapping[str, Any]]) -> list[SealRisk]:
    """The seals of the fleet table ``rows``, worst first (rank: the module docstring)."""
    by_seal: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        if r["seal_id"]:
            by_seal.setdefault(r["seal_id"], []).append(r)
    out = []
    trend = trend_rows(rows)
    for sid, rs in by_seal.items():
        done = [r for r in rs if r["status"] in ("ok", "partial")]
        dur = sum(r["duration_s"] or 0.0 for r in done)
        hours = dur / 3600.0
        worst = ""
        for r in done:
            for k in CONDITION_KINDS:
                for lv in LEVELS:
                    if (r[alarm_column(k, lv, "n")] or 0) and _RANK[lv] > _RANK[worst]:
                        worst = lv
        sep = sum(r["separation_time_s"] or 0.0 for r in done)
        contact = sum(r[alarm_column("FACE_CONTACT", "ALERT", "n")] or 0 for r in done)
        gaps = [r["gap_min_m"] for r in done if r["gap_min_m"] is not None]
        tr = [t for t in trend if t["seal_id"] == sid]
        ratios = [t["gap_min_ratio"] for t in tr if t["gap_min_ratio"] is not None]
        all_worst = max((r["worst_level"] or "" for r in done), key=_RANK.__getitem__,
                        default="")
        out.append(SealRisk(
            seal_id=sid, worst_level=worst, bags=len(done), hours=hours,
            separation_s_per_h=sep / hours if hours > 0 else 0.0,
            contact_episodes_per_h=contact / hours if hours > 0 else 0.0,
            gap_min_m=min(gaps) if gaps else None,
            gap_min_ratio=min(ratios) if ratios else None,
            ratio_slope_per_day=_slope_per_day([t["start_time_s"] for t in tr],
                                               [t["gap_min_ratio"] for t in tr]),
            partial=sum(r["status"] == "partial" for r in rs),
            errors=sum(r["status"] == "error" for r in rs),
            retried=sum((r["attempts"] or 1) > 1 for r in rs),
            all_levels=all_worst,
        ))
    out.sort(key=lambda s: (s.key(), s.seal_id))
    return out


# ------------------------------------------------------------------------------------------------
# files
# ------------------------------------------------------------------------------------------------
def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "_"


def _result_name(seal_id: str, bag: str) -> str:
    digest = hashlib.sha1(f"{seal_id}\0{bag}".encode()).hexdigest()[:8]
    return f"{_safe(seal_id or 'no_seal')}/{_safe(Path(bag).name)}-{digest}.json"


def _when(t_s: float) -> _dt.datetime:
    return _dt.datetime.fromtimestamp(t_s, tz=_dt.UTC)


def _trend_figure(trend: Sequence[Mapping[str, Any]], path: Path) -> None:
    figure_cls, canvas_cls = matplotlib_agg()
    fig = figure_cls(figsize=(9, 7.5), dpi=_DPI)
    canvas_cls(fig)
    axes = fig.subplots(3, 1, sharex=True)
    seals = sorted({t["seal_id"] for t in trend})
    for sid in seals:
        pts = [t for t in trend if t["seal_id"] == sid and t["start_time_s"] is not None]
        x = [_when(t["start_time_s"]) for t in pts]
        gap = [t["gap_min_m"] * 1e6 if t["gap_min_m"] is not None else math.nan for t in pts]
        axes[0].plot(x, gap, marker="o", label=sid)
        axes[1].plot(x, [t["separation_s_per_h"] or 0.0 for t in pts], marker="o", label=sid)
        axes[2].plot(x, [t["contact_episodes_per_h"] or 0.0 for t in pts], marker="o",
                     label=sid)
    axes[0].set_ylabel("minimum gap [um]")
    axes[1].set_ylabel("separation [s per h]")
    axes[2].set_ylabel("FACE_CONTACT episodes\n[per h]")
    axes[0].set_title("Per seal across its bags (bag start, UTC); impacts: not counted by "
                      "analyze", fontsize=10)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if seals:
        axes[0].legend(fontsize=8, ncol=min(len(seals), 4), loc="best")
    fig.autofmt_xdate()
    fig.tight_layout()
    fig.savefig(path)


def _risk_figure(ranked: Sequence[SealRisk], path: Path) -> None:
    figure_cls, canvas_cls = matplotlib_agg()
    from matplotlib.patches import Patch

    n = max(len(ranked), 1)
    fig = figure_cls(figsize=(9, 1.6 + 0.4 * n), dpi=_DPI)
    canvas_cls(fig)
    ax_gap, ax_sep = fig.subplots(1, 2, sharey=True)
    order = list(ranked)[::-1]  # highest risk at the top
    labels = [s.seal_id for s in order]
    cols = [_LEVEL_COLOURS[s.worst_level] for s in order]
    ratios = [s.gap_min_ratio if s.gap_min_ratio is not None else 0.0 for s in order]
    ax_gap.barh(labels, ratios, color=cols)
    for y, s in enumerate(order):
        if s.gap_min_ratio is None:
            ax_gap.text(0.02, y, "n/a (no gas film)", va="center", fontsize=8,
                        transform=ax_gap.get_yaxis_transform())
    ax_gap.set_xlabel("smallest minimum gap / equilibrium gap")
    ax_sep.barh(labels, [s.separation_s_per_h for s in order], color=cols)
    ax_sep.set_xlabel("time in separation [s per hour of bag]")
    for ax in (ax_gap, ax_sep):
        ax.set_xlim(left=0)
        ax.grid(True, axis="x", alpha=0.3)
    fig.legend(handles=[Patch(color=c, label=lv or "no alarm")
                        for lv, c in _LEVEL_COLOURS.items()],
               loc="upper center", ncol=3, fontsize=8, frameon=False,
               title="colour: worst seal-condition alarm; top: highest risk", title_fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 1.0 - 0.9 / (1.6 + 0.4 * n)))
    fig.savefig(path)


def _um(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x * 1e6:.3f}"


def _f(x: float | None, fmt: str = ".3g") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, fmt)


def _md_report(run: FleetRun, ranked: Sequence[SealRisk], trend: Sequence[Mapping[str, Any]],
               meta: Mapping[str, Any], figures: Sequence[str]) -> str:
    rows = run.rows
    status = {s: sum(r["status"] == s for r in rows) for s in ("ok", "partial", "error",
                                                               "skipped")}
    lines = [
        "# Fleet report", "",
        f"Generated {meta.get('date', '')} by `seal-monitor fleet` from {meta.get('bags', 0)} "
        f"bag(s) and {meta.get('seals', 0)} seal(s) of `{meta.get('seals_file', '')}`, on "
        f"{run.workers} Dask worker(s) ({meta.get('engine', '')}) in {run.wall_s:.1f} s: "
        f"{run.tasks} analysis task(s); rows {status['ok']} ok, {status['partial']} partial "
        f"(damaged bag analysed in part), {status['error']} error, {status['skipped']} "
        "skipped (no seal of the file in the bag).", "",
        "Every row is what `seal-monitor analyze` gives for that bag and seal (the command "
        "line is in the table's `analyze_command` column, its JSON in `results/`).", "",
        "## Seals ranked by risk", "",
        "Highest risk first. The rank compares, in this order: (1) the worst seal-condition "
        "alarm in any of its bags (DANGER > ALERT > none; FACE_CONTACT, LOW_GAP, "
        "ROTOR/STATOR_RING_SEPARATION, GAP_OPENING, not the SENSOR/MODEL_FAULT data-quality "
        "alarms), (2) time in separation per hour of bag, (3) FACE_CONTACT ALERT episodes per "
        "hour of bag, (4) the smallest minimum gap as a fraction of the seal's equilibrium "
        "gap, (5) that fraction's drift across bags (slope per day, falling first).", "",
        "| rank | seal | worst | bags | hours | min gap [um] | min gap / eq. | sep. [s/h] "
        "| contact [1/h] | drift [1/day] | partial | error | retried |",
        "| ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: "
        "| ---: |",
    ]
    for k, s in enumerate(ranked, 1):
        lines.append(
            f"| {k} | {s.seal_id} | {s.worst_level or 'none'} | {s.bags} | {s.hours:.3g} | "
            f"{_um(s.gap_min_m)} | {_f(s.gap_min_ratio)} | {s.separation_s_per_h:.3g} | "
            f"{s.contact_episodes_per_h:.3g} | {_f(s.ratio_slope_per_day)} | {s.partial} | "
            f"{s.errors} | {s.retried} |")
    if run.seals_without_bag:
        lines += ["", "Seals of the file found in no bag: "
                  + ", ".join(run.seals_without_bag) + "."]
    lines += ["", *[f"![{Path(f).stem}]({f})" for f in figures], "",
              "## Trend per seal", "",
              "Impacts per hour: `analyze` does not count impacts (yet), so there is no "
              "impacts column; FACE_CONTACT ALERT episodes per hour stand next to it as what "
              "the analysis does report. Damage totals: not available until the "
              "damage-accounting issue (16) lands.", "",
              "| seal | bag start (UTC) | bag | status | min gap [um] | min gap / eq. | "
              "sep. [s] | contact [1/h] | worst |",
              "| --- | --- | --- | --- | ---: | ---: | ---: | ---: | --- |"]
    for t in trend:
        lines.append(f"| {t['seal_id']} | {t['start_utc']} | {Path(t['bag']).name} | "
                     f"{t['status']} | {_um(t['gap_min_m'])} | {_f(t['gap_min_ratio'])} | "
                     f"{_f(t['separation_time_s'])} | {_f(t['contact_episodes_per_h'])} | "
                     f"{t['worst_level'] or '-'} |")
    problems = [r for r in rows if r["status"] != "ok" or (r["attempts"] or 1) > 1]
    lines += ["", "## Problems", ""]
    if not problems:
        lines.append("None: every bag was read completely, no task was retried.")
    for r in problems:
        retry = f" (attempts {r['attempts']}: {r['retry_note']})" if (r["attempts"] or 1) > 1 \
            else ""
        msg = (r["message"] or "").replace("\n", " ")
        lines.append(f"- `{r['bag']}`, seal {r['seal_id'] or '(none)'}: **{r['status']}**"
                     f"{retry}{': ' + msg if msg else ''}")
    return "\n".join(lines) + "\n"


def write_outputs(run: FleetRun, out_dir: str | os.PathLike[str],
                  meta: Mapping[str, Any] | None = None) -> list[Path]:
    """Write the fleet's outputs (the module docstring) into ``out_dir``; returns the files,
    ``report.md`` last. ``meta``: ``date``, ``bags``, ``seals``, ``seals_file``, ``engine``
    for the report's first paragraph. Sets each row's ``result_json``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    for row, o in zip(run.rows, run.outcomes, strict=True):
        if o.doc is None:
            continue
        rel = Path("results") / _result_name(o.seal_id, o.bag)
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_text(json.dumps(o.doc, indent=2, allow_nan=False) + "\n")
        row["result_json"] = str(rel)
        files.append(out / rel)
    files += write_table(run.rows, FLEET_SCHEMA, out / "fleet")
    trend = trend_rows(run.rows)
    files += write_table(trend, TREND_SCHEMA, out / "trend")
    ranked = rank_seals(run.rows)
    figures = []
    if trend:
        _trend_figure(trend, out / "trend.png")
        figures.append("trend.png")
    if ranked:
        _risk_figure(ranked, out / "risk.png")
        figures.append("risk.png")
    files += [out / f for f in figures]
    report = out / "report.md"
    report.write_text(_md_report(run, ranked, trend, meta or {}, figures))
    files.append(report)
    return files
