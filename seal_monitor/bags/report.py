"""The report of ``seal-monitor analyze --report DIR``: figures (matplotlib, Agg) and report.md.

:func:`write_report` takes an :class:`seal_monitor.bags.results.AnalysisResult` and writes into DIR:

- ``gap.png``: predicted minimum face gap over time (min/max envelope per 10 ms), the alarm
  intervals shaded (ALERT amber, DANGER red), the equilibrium gap and the contact line (4 sigma
  of the combined roughness; 0 for a contact seal, where the "gap" is the face separation);
- ``separation.png``: rotor ring lift-off from its seat (three-mass seals) or stator ring
  separation (contact seals) over time with the alarm setpoints (a note for models without);
- ``spectrum.png``: Welch spectrum of each input with the dominant frequencies named (in Hz
  and as orders of the shaft speed where they match one);
- ``first_alarm.png``: the samples around the first alarm's onset at full resolution (without
  alarm: ``min_gap.png``, around the smallest gap);
- ``report.md``: a summary table, the alarms, links to the figures, lost data and notes.

Pyplot is not used (no global state, no display): each figure is a ``matplotlib.figure.Figure``
drawn by the Agg canvas.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .results import AlarmEpisode, AnalysisResult, Spectrum, Zoom

__all__ = ["write_report", "fmt_value", "fmt_um", "matplotlib_agg"]

_LEVEL_COLOURS = {"ALERT": "#f0a020", "DANGER": "#d62728"}
_DPI = 110


def matplotlib_agg() -> Any:
    """matplotlib's ``Figure`` and Agg canvas classes, imported with a writable config dir even
    when HOME is not writable (a plant PC's service account, CI)."""
    if "MPLCONFIGDIR" not in os.environ:
        home = os.environ.get("HOME", "")
        cfg = Path(home) / ".config" if home else None
        if not (cfg and (os.access(cfg, os.W_OK) or (not cfg.exists()
                                                     and os.access(home, os.W_OK)))):
            os.environ["MPLCONFIGDIR"] = tempfile.mkdtemp(prefix="seal_monitor_mpl_")
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    return Figure, FigureCanvasAgg


def fmt_um(x_m: float | None, digits: int = 3) -> str:
    """A length in m shown in um (``-`` for none)."""
    if x_m is None or not math.isfinite(x_m):
        return "-"
    return f"{x_m * 1e6:.{digits}f} um"


def fmt_value(x: float | None, unit: str) -> str:
    """A monitored value in its unit (m shown in um)."""
    if x is None or not math.isfinite(x):
        return "-"
    if unit == "m":
        return fmt_um(x)
    if unit == "ratio":
        return f"{x:.3g}"
    return f"{x:g}"


def _t(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.4f}"


def _new_fig(width: float = 10.0, height: float = 4.6) -> Any:
    figure_cls, canvas_cls = matplotlib_agg()
    fig = figure_cls(figsize=(width, height), dpi=_DPI, layout="constrained")
    canvas_cls(fig)
    return fig


def _alarm_spans(ax: Any, alarms: list[AlarmEpisode], t_end: float) -> None:
    """Shade each alarm interval (from its raise to its return or the end) by level."""
    labelled: set[str] = set()
    for a in sorted(alarms, key=lambda a: a.level):  # ALERT below DANGER
        start = a.raised_s if math.isfinite(a.raised_s) else a.onset_s
        end = a.cleared_s if a.cleared_s is not None else t_end
        if not (math.isfinite(start) and math.isfinite(end)):
            continue
        label = f"{a.level}: {a.kind}"
        ax.axvspan(start, max(end, start + 1e-4), color=_LEVEL_COLOURS.get(a.level, "grey"),
                   alpha=0.10 if a.level == "ALERT" else 0.13, lw=0, zorder=1,
                   label=None if label in labelled else label)
        labelled.add(label)


def _title(r: AnalysisResult) -> str:
    bags = ", ".join(Path(b).name for b in r.bags)
    return f"{bags}  ({r.model})"


def _alarm_strip(ax: Any, alarms: list[AlarmEpisode], t_end: float) -> None:
    """One row per alarm id, a bar from its raise to its return (or the end of the bag)."""
    ids = list(dict.fromkeys(a.alarm_id for a in alarms))
    for row, aid in enumerate(ids):
        for a in (x for x in alarms if x.alarm_id == aid):
            start = a.raised_s if math.isfinite(a.raised_s) else a.onset_s
            end = a.cleared_s if a.cleared_s is not None else t_end
            ax.barh(row, max(end - start, 1e-4), left=start, height=0.6,
                    color=_LEVEL_COLOURS.get(a.level, "grey"), alpha=0.9)
            ax.plot([a.onset_s], [row], "k|", ms=10)
    ax.set_yticks(range(len(ids)))
    ax.set_yticklabels(ids, fontsize=7)
    ax.set_ylim(len(ids) - 0.4, -0.6)
    ax.grid(True, axis="x", alpha=0.3)


def _plot_gap(r: AnalysisResult, path: Path) -> None:
    n_ids = len({a.alarm_id for a in r.alarms})
    fig = _new_fig(10.0, 4.6 + (0.25 * n_ids + 0.5 if n_ids else 0.0))
    if n_ids:
        gs = fig.add_gridspec(2, 1, height_ratios=[4.0, 0.35 * n_ids + 0.4])
        ax = fig.add_subplot(gs[0])
        strip = fig.add_subplot(gs[1], sharex=ax)
    else:
        ax = fig.add_subplot(1, 1, 1)
        strip = None
    env = r.gap
    _alarm_spans(ax, r.alarms, r.duration_s)
    if env is not None and env.t_s.size:
        ax.fill_between(env.t_s + env.bin_s / 2, env.vmin * 1e6, env.vmax * 1e6,
                        color="#1f77b4", alpha=0.75, lw=0.6, zorder=3,
                        label=f"predicted gap (min-max per {env.bin_s * 1e3:g} ms)")
    if math.isfinite(r.equilibrium_gap_m) and r.equilibrium_gap_m > 0:
        ax.axhline(r.equilibrium_gap_m * 1e6, color="#2ca02c", ls="--", lw=1.2, zorder=4,
                   label=f"equilibrium {fmt_um(r.equilibrium_gap_m)}")
    contact_label = ("contact (4 sigma roughness, "
                     f"{fmt_um(r.contact_gap_m)})" if r.contact_gap_m > 0
                     else "contact (faces touching, 0)")
    ax.axhline(r.contact_gap_m * 1e6, color="#8c1010", ls=":", lw=1.5, zorder=4,
               label=contact_label)
    ax.set_xlim(0.0, max(r.duration_s, 1e-3))
    lo = float(np.nanmin(env.vmin)) * 1e6 if env is not None and env.vmin.size else 0.0
    ax.set_ylim(bottom=min(0.0, lo))
    ylabel = ("face separation [um]" if r.model_type == "contact_single"
              else "predicted minimum face gap [um]")
    ax.set_ylabel(ylabel)
    ax.set_title(f"Predicted face gap - {_title(r)}", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
    xlabel = "measurement time since the start of the bag [s]"
    if strip is not None:
        _alarm_strip(strip, r.alarms, r.duration_s)
        strip.set_xlabel(xlabel)
        for lab in ax.get_xticklabels():
            lab.set_visible(False)
    else:
        ax.set_xlabel(xlabel)
    fig.savefig(path)


def _plot_separation(r: AnalysisResult, path: Path) -> None:
    fig = _new_fig(10.0, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    env = r.separation
    kind = ("ROTOR_RING_SEPARATION" if r.model_type == "three_mass"
            else "STATOR_RING_SEPARATION")
    if env is None or not r.separation_name:
        ax.text(0.5, 0.5, f"The {r.model_type.replace('_', '-')} model of this seal has no "
                "rotor ring on a seat:\nno lift-off to show.", ha="center", va="center",
                transform=ax.transAxes, fontsize=11)
        ax.set_axis_off()
        ax.set_title(f"Rotor ring lift-off - {_title(r)}", fontsize=10)
    else:
        name = r.separation_name
        if env.t_s.size:
            ax.fill_between(env.t_s + env.bin_s / 2, env.vmin * 1e6, env.vmax * 1e6,
                            color="#9467bd", alpha=0.6, lw=0.6,
                            label=f"{name} (min-max per {env.bin_s * 1e3:g} ms)")
        for level, ls in (("ALERT", "--"), ("DANGER", "-.")):
            sp = r.setpoints.get(f"{kind}.{level}")
            if sp and sp.get("enabled", True):
                ax.axhline(float(sp["setpoint"]) * 1e6, color=_LEVEL_COLOURS[level], ls=ls,
                           lw=1.2, label=f"{level} setpoint {fmt_um(float(sp['setpoint']))}")
        _alarm_spans(ax, [a for a in r.alarms if a.kind == kind], r.duration_s)
        ax.set_xlim(0.0, max(r.duration_s, 1e-3))
        ax.set_xlabel("measurement time since the start of the bag [s]")
        ax.set_ylabel(f"{name} [um]")
        title = "Rotor ring lift-off" if r.model_type == "three_mass" else "Stator ring separation"
        ax.set_title(f"{title} - {_title(r)}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
    fig.savefig(path)


def _plot_spectrum(r: AnalysisResult, path: Path) -> None:
    spectra = [s for s in r.spectra if s.psd.size > 2]
    n = max(len(spectra), 1)
    fig = _new_fig(10.0, 3.4 * n + 0.6)
    if not spectra:
        ax = fig.add_subplot(1, 1, 1)
        ax.text(0.5, 0.5, "not enough samples for a spectrum", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_axis_off()
    for k, s in enumerate(spectra):
        ax = fig.add_subplot(n, 1, k + 1)
        _one_spectrum(ax, s)
    fig.suptitle(f"Input spectrum (Welch) - {_title(r)}", fontsize=10)
    fig.savefig(path)


def _one_spectrum(ax: Any, s: Spectrum) -> None:
    scale, unit = (1e6, "um") if s.unit == "m" else (1e3, "mrad")
    f = s.freqs_hz[1:]
    p = s.psd[1:] * scale**2
    pos = p[p > 0]
    if not pos.size or float(pos.max()) <= 1e-12 * max(float(s.psd[0]) * scale**2, 1e-300):
        ax.text(0.5, 0.5, f"{s.channel} input is constant: no vibration to show",
                ha="center", va="center", transform=ax.transAxes)
        ax.set_yticks([])
        ax.set_xlabel("frequency [Hz]")
        ax.set_title(f"{s.channel}", fontsize=9)
        return
    if pos.size:
        ax.semilogy(f, np.where(p > 0, p, np.nan), color="#1f77b4", lw=0.9)
        floor = max(float(np.nanmax(pos)) * 1e-9, float(np.nanmin(pos)))
        ax.set_ylim(bottom=floor, top=float(np.nanmax(pos)) * 30)
    top_f = max((pk.freq_hz for pk in s.peaks), default=0.0)
    ax.set_xlim(0.0, min(s.sample_rate_hz / 2, max(2.5 * top_f, 500.0)))
    for j, pk in enumerate(s.peaks):
        y = pk.psd * scale**2
        amp = pk.amplitude * scale
        ax.plot([pk.freq_hz], [y], "v", color="#d62728", ms=6)
        ax.annotate(f"{pk.name}\n~{amp:.3g} {unit}", (pk.freq_hz, y),
                    textcoords="offset points", xytext=(8, 4 - 14 * (j % 2)), fontsize=8,
                    color="#8c1010")
    if not s.peaks:
        ax.text(0.98, 0.92, "broadband only: no line above 10x the noise floor", ha="right",
                va="top", transform=ax.transAxes, fontsize=9, color="#555555")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"{s.channel} PSD [{unit}^2/Hz]")
    ax.grid(True, which="both", alpha=0.25)
    ax.set_title(f"{s.channel}: {s.segments} segment(s) of "
                 f"{(s.freqs_hz.size - 1) * 2} samples, resolution "
                 f"{s.sample_rate_hz / ((s.freqs_hz.size - 1) * 2):.2f} Hz", fontsize=9)


def _plot_zoom(r: AnalysisResult, z: Zoom, path: Path) -> None:
    f_dom = next((s.peaks[0].freq_hz for s in r.spectra if s.channel == "axial" and s.peaks),
                 0.0)
    pre = max(3.0 / f_dom, 0.01) if f_dom > 0 else 0.02
    post = max(6.0 / f_dom, 0.02) if f_dom > 0 else 0.04
    keep = (z.t_s >= z.t_mark_s - pre) & (z.t_s <= z.t_mark_s + post)
    if keep.sum() < 2:
        keep = np.ones(z.t_s.size, bool)
    t_ms = (z.t_s[keep] - z.t_mark_s) * 1e3
    has_sep = bool(r.separation_name) and np.isfinite(z.separation_m[keep]).any()
    rows = 3 if has_sep else 2
    fig = _new_fig(10.0, 2.6 * rows + 0.6)
    ax = fig.add_subplot(rows, 1, 1)
    ax.plot(t_ms, z.gap_m[keep] * 1e6, color="#1f77b4", lw=1.0, label="predicted gap")
    if math.isfinite(r.equilibrium_gap_m) and r.equilibrium_gap_m > 0:
        ax.axhline(r.equilibrium_gap_m * 1e6, color="#2ca02c", ls="--", lw=1.0,
                   label="equilibrium")
    ax.axhline(r.contact_gap_m * 1e6, color="#8c1010", ls=":", lw=1.3, label="contact")
    ax.set_ylabel("gap [um]")
    ax.legend(loc="upper right", fontsize=8)
    axes = [ax]
    ax2 = fig.add_subplot(rows, 1, 2, sharex=ax)
    ax2.plot(t_ms, z.z0_m[keep] * 1e6, color="#7f7f7f", lw=1.0)
    ax2.set_ylabel("rotor axial z0 [um]")
    axes.append(ax2)
    if has_sep:
        ax3 = fig.add_subplot(rows, 1, 3, sharex=ax)
        ax3.plot(t_ms, z.separation_m[keep] * 1e6, color="#9467bd", lw=1.0)
        kind = ("ROTOR_RING_SEPARATION" if r.model_type == "three_mass"
                else "STATOR_RING_SEPARATION")
        for level in ("ALERT", "DANGER"):
            sp = r.setpoints.get(f"{kind}.{level}")
            if sp and sp.get("enabled", True):
                ax3.axhline(float(sp["setpoint"]) * 1e6, color=_LEVEL_COLOURS[level],
                            ls="--", lw=1.0, label=f"{level} setpoint")
        ax3.set_ylabel(f"{r.separation_name} [um]", fontsize=8)
        ax3.legend(loc="upper left", fontsize=8)
        axes.append(ax3)
    for a in axes:
        a.axvline(0.0, color="#d62728", lw=1.2, alpha=0.8)
        a.grid(True, alpha=0.3)
    axes[-1].set_xlabel(f"time from the {'onset' if 'alarm' in z.reason else 'smallest gap'}"
                        f" at {z.t_mark_s:.4f} s [ms]")
    fig.suptitle(f"Zoom on the {z.reason} - {_title(r)}", fontsize=10)
    fig.savefig(path)


def _md_table(rows: list[tuple[str, str]]) -> list[str]:
    out = ["| quantity | value |", "|---|---|"]
    out += [f"| {k} | {v} |" for k, v in rows]
    return out


def _epoch(t_s: float) -> str:
    try:
        return _dt.datetime.fromtimestamp(t_s, _dt.UTC).isoformat(timespec="milliseconds")
    except (OverflowError, OSError, ValueError):
        return f"{t_s:.6f}"


def summary_rows(r: AnalysisResult) -> list[tuple[str, str]]:
    """The summary table rows (also used by the command's text output)."""
    seal = f"{r.preset}: {r.model}" + (f" (seal file {r.seal_file})" if r.seal_file else "")
    topics = f"axial {r.topics['axial']}; " + (
        f"angle {r.topics['angle']}" if r.topics.get("angle") else "no angle (axial-only)")
    worst = max((a for a in r.alarms), key=lambda a: (a.level == "DANGER", -a.onset_s),
                default=None)
    verdict = "no alarm" if worst is None else (
        f"{len(r.alarms)} alarm(s); worst {worst.kind} {worst.level} at "
        f"{_t(worst.onset_s)} s")
    rows = [
        ("bag(s)", ", ".join(r.bags)),
        ("seal", seal),
        ("topics", topics),
        ("measured", f"{r.duration_s:.3f} s from {_epoch(r.start_time_s)} "
                     f"(epoch {r.start_time_s:.6f} s)"),
        ("blocks", str(r.blocks)),
        ("samples", f"{r.samples_in} in: {r.samples_processed} processed, "
                    f"{r.samples_rejected} rejected; {r.samples_missing} missing"),
        ("predicted gap", f"min {fmt_um(r.gap_min_m)} at {_t(r.gap_min_time_s)} s, "
                          f"max {fmt_um(r.gap_max_m)}, mean {fmt_um(r.gap_mean_m)}"),
        ("equilibrium gap", fmt_um(r.equilibrium_gap_m)),
        ("contact line", fmt_um(r.contact_gap_m)),
    ]
    if r.separation_name:
        rows.append((r.separation_name, f"max {fmt_um(r.separation_max_m)}"))
    rows.append(("re-initialisations", str(r.reinitialisations)))
    for s in r.spectra:
        scale, unit = (1e6, "um") if s.unit == "m" else (1e3, "mrad")
        peaks = "; ".join(f"{p.name} (~{p.amplitude * scale:.3g} {unit})" for p in s.peaks[:3])
        rows.append((f"dominant {s.channel} frequencies", peaks or "-"))
    rows.append(("outcome", verdict))
    if r.damaged:
        rows.append(("damaged bag", "part of the bag could not be read (see Lost data)"))
    return rows


def write_report(r: AnalysisResult, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the figures and ``report.md`` into ``out_dir`` (created); returns the files."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    figs: list[tuple[str, str, str]] = []

    p = d / "gap.png"
    _plot_gap(r, p)
    files.append(p)
    figs.append(("Predicted face gap", p.name,
                 "Minimum face gap over time (min-max envelope), alarm intervals shaded, "
                 "equilibrium and contact lines."))
    p = d / "separation.png"
    _plot_separation(r, p)
    files.append(p)
    figs.append(("Rotor ring lift-off" if r.model_type != "contact_single"
                 else "Stator ring separation", p.name,
                 "Lift-off of the rotor ring from its seat (three-mass seals) or separation of "
                 "the stator ring (contact seals), with the alarm setpoints."))
    p = d / "spectrum.png"
    _plot_spectrum(r, p)
    files.append(p)
    figs.append(("Input spectrum", p.name,
                 "Welch power spectral density of the measured inputs; the dominant "
                 "frequencies are marked and named."))
    zoom = r.zoom_alarm or r.zoom_min_gap
    if zoom is not None and zoom.t_s.size > 1:
        p = d / ("first_alarm.png" if r.zoom_alarm is not None else "min_gap.png")
        _plot_zoom(r, zoom, p)
        files.append(p)
        figs.append(("Zoom on the first alarm" if r.zoom_alarm is not None
                     else "Zoom on the smallest gap (no alarm)", p.name,
                     f"Samples at full resolution around the {zoom.reason} "
                     f"({zoom.t_mark_s:.4f} s)."))

    lines = [f"# Seal analysis: {', '.join(Path(b).name for b in r.bags)}", ""]
    lines += _md_table(summary_rows(r))
    lines += ["", "## Alarms", ""]
    if r.alarms:
        lines += ["| kind | level | alarm id | onset [s] | raised [s] | cleared [s] | extreme "
                  "| setpoint |", "|---|---|---|---|---|---|---|---|"]
        for a in r.alarms:
            cleared = "still active" if a.cleared_s is None else _t(a.cleared_s)
            lines.append(f"| {a.kind} | {a.level} | {a.alarm_id} | {_t(a.onset_s)} | "
                         f"{_t(a.raised_s)} | {cleared} | {fmt_value(a.extreme, a.unit)} | "
                         f"{fmt_value(a.setpoint, a.unit)} |")
    else:
        lines.append("No alarm was raised.")
    lines += ["", "Times are measurement times in seconds since the start of the bag "
              "(the stamp of its first sample).", "", "## Figures", ""]
    for title, name, text in figs:
        lines += [f"### {title}", "", text, "", f"![{title}]({name})", ""]
    if r.lost:
        lines += ["## Lost data", "", "The readable part of the bag was analysed; this part "
                  "could not be read:", ""]
        lines += [f"- {x['text']}" for x in r.lost]
        lines.append("")
    if r.notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in r.notes] + [""]
    if r.scenario:
        lines += ["## Scenario stored in the bag", "", "```", _scenario_text(r.scenario),
                  "```", ""]
    p = d / "report.md"
    p.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    files.append(p)
    return files


def _scenario_text(sc: dict[str, Any]) -> str:
    import yaml

    return yaml.safe_dump(sc, sort_keys=False, default_flow_style=None).strip()
