"""``seal-monitor analyze BAG...``: run the seal twin offline over recorded bags and report."""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, TextIO

from seal_monitor.twin.names import ANGLE_TOPIC, AXIAL_TOPIC, DEFAULT_PRESET

HELP = """Run the digital twin offline, at full speed, over the Waveform topics of one or several
recorded bags (merged in time order), through the same monitor the live node runs, and report
the predicted face gap and the alarms.

Bags: rosbag2 directories (mcap or sqlite3, any metadata version, split, zstd), single .mcap /
.db3 files, ROS 1 .bag files. Topics: rotor/axial_displacement and rotor/angle by default (as
recorded, or relative: a namespaced /pump1/rotor/angle is found); without an angle topic the
twin runs axial-only. Times are measurement times in s since the bag's start (its first
sample's stamp).

examples:
  seal-monitor analyze bags/n370_separation_800hz --preset n370
  seal-monitor analyze run1 run2.mcap --preset nc63 --json > result.json
  seal-monitor analyze bag --preset n370 --out result_bag --report report/ --fail-on DANGER

exit status:
  0  the analysis ran (with or without alarms)
  1  the bag(s) cannot be analysed: not found, not a bag, nothing readable, the topics are
     missing (the message lists what the bag holds) or carry another message type
  2  usage error: bad option, unknown preset or invalid seal file, --out exists (use --force)
  3  the bag is damaged (truncated, corrupt chunk or pages): the readable part was analysed
     and reported, the message says which part was lost
  4  --fail-on LEVEL: an alarm of that level or above was raised (takes precedence over 3)"""

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_DAMAGED = 3
EXIT_FAIL_ON = 4

PROG = "seal-monitor analyze"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``seal-monitor analyze``."""
    parser.add_argument("bags", nargs="+", metavar="BAG", help="bag(s) to analyse, merged")
    seal = parser.add_mutually_exclusive_group()
    seal.add_argument("--preset", default="",
                      help=f"seal preset (default: {DEFAULT_PRESET}, as the node)")
    seal.add_argument("--seal-file", default="", metavar="FILE",
                      help="seal data file in the preset format")
    parser.add_argument("--axial-topic", default=AXIAL_TOPIC, metavar="T",
                        help=f"axial displacement topic (default {AXIAL_TOPIC})")
    parser.add_argument("--angle-topic", default=None, metavar="T",
                        help=f"angle topic (default {ANGLE_TOPIC} when the bag has it)")
    parser.add_argument("--no-angle", action="store_true",
                        help="ignore the angle topic: axial-only (node: use_angle:=false)")
    parser.add_argument("--json", action="store_true", help="print a JSON document on stdout")
    parser.add_argument("--out", metavar="RESULT_BAG",
                        help="write a result bag (inputs + seal/gap, seal/alarms, "
                             "seal/alarm_state, /diagnostics; mcap)")
    parser.add_argument("--force", action="store_true", help="overwrite --out if it is a bag")
    parser.add_argument("--report", metavar="DIR", help="write figures and report.md into DIR")
    parser.add_argument("--fail-on", choices=("ALERT", "DANGER"),
                        help="exit 4 when an alarm of this level or above was raised")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar (it is shown only on a terminal anyway)")


#: The messages _error printed in this run (``--json`` turns the last into an error object).
_ERRORS: list[str] = []


def _error(text: str) -> None:
    """Print one error line on stderr (and keep it for ``--json``)."""
    _ERRORS.append(text)
    print(f"{PROG}: error: {text}", file=sys.stderr)


class _Progress:
    """The progress bar on stderr (tqdm; used only when stderr is a terminal): the fraction of
    the bag read, the measurement time analysed and its real-time factor."""

    def __init__(self, stream: TextIO) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=1.0, desc="analyze", file=stream, leave=False, unit="bag",
                        ascii=".#", bar_format="{desc} [{bar:30}] {percentage:5.1f}%{postfix}")
        self.t0 = time.perf_counter()

    def __call__(self, fraction: float, measured_s: float) -> None:
        """The bag read to ``fraction`` (0..1), ``measured_s`` [s] of data analysed."""
        wall = time.perf_counter() - self.t0
        rtf = f", {measured_s / wall:.2f}x real time" if wall > 0.5 and measured_s > 0 else ""
        self.bar.n = fraction
        self.bar.set_postfix_str(f"{measured_s:.2f} s of data{rtf}", refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        """Clear the bar's line."""
        self.bar.close()


def format_summary(r: Any) -> str:
    """The text summary printed on stdout."""
    from seal_monitor.bags.report import fmt_um, fmt_value

    lines = [f"bags: {', '.join(r.bags)}",
             f"seal: {r.preset}: {r.model}" + (f" (file {r.seal_file})" if r.seal_file else ""),
             f"topics: axial {r.topics['axial']}, "
             + (f"angle {r.topics['angle']}" if r.topics.get("angle")
                else "no angle (axial-only)"),
             f"measured: {r.duration_s:.3f} s from epoch {r.start_time_s:.6f} s, {r.blocks} "
             f"blocks; samples {r.samples_in} in, {r.samples_processed} processed, "
             f"{r.samples_rejected} rejected, {r.samples_missing} missing; "
             f"{r.reinitialisations} re-initialisation(s)",
             f"gap: min {fmt_um(r.gap_min_m)} at {r.gap_min_time_s:.4f} s, max "
             f"{fmt_um(r.gap_max_m)}, mean {fmt_um(r.gap_mean_m)} (equilibrium "
             f"{fmt_um(r.equilibrium_gap_m)}, contact line {fmt_um(r.contact_gap_m)})"]
    if r.separation_name:
        lines.append(f"{r.separation_name}: max {fmt_um(r.separation_max_m)}")
    for s in r.spectra:
        if s.peaks:
            lines.append(f"dominant {s.channel} frequencies: "
                         + "; ".join(p.name for p in s.peaks[:3]))
    if r.alarms:
        lines.append(f"alarms ({len(r.alarms)}):")
        for a in r.alarms:
            cleared = "still active" if a.cleared_s is None else f"cleared {a.cleared_s:.4f} s"
            lines.append(f"  {a.kind:<24} {a.level:<6} onset {a.onset_s:8.4f} s  {cleared:<18}"
                         f" extreme {fmt_value(a.extreme, a.unit)}")
    else:
        lines.append("alarms: none")
    for x in r.lost:
        lines.append(f"LOST: {x['text']}")
    rtf = r.duration_s / r.wall_s if r.wall_s > 0 else math.nan
    lines.append(f"analysed in {r.wall_s:.1f} s ({rtf:.2f}x real time)"
                 + (f"; result bag {r.out}" if r.out else ""))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Analyse, print, write the optional outputs; returns the exit status (see HELP).

    With ``--json``, a run that fails before its result prints a JSON object on stdout too:
    ``{"error": "<the message>", "exit_code": N}``."""
    _ERRORS.clear()
    status, printed = _run(args)
    if args.json and not printed:
        json.dump({"error": _ERRORS[-1] if _ERRORS else "failed", "exit_code": status},
                  sys.stdout)
        sys.stdout.write("\n")
        sys.stdout.flush()
    return status


def _report_folder_problem(folder: str) -> str | None:
    """Why ``--report FOLDER`` cannot be written, found before the analysis (None: it can)."""
    path = Path(folder)
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".seal_monitor-write-test-"):
            pass
    except OSError as err:
        return f"--report {folder}: cannot write there: {err.strerror or err}"
    return None


def _run(args: argparse.Namespace) -> tuple[int, bool]:
    """The run; returns (exit status, whether the result was printed)."""
    if args.report and (problem := _report_folder_problem(args.report)):
        _error(problem)
        return EXIT_USAGE, False
    try:
        from seal_monitor import bags
        from seal_monitor.bags.analyze import analyze_bag
        from seal_monitor.physics.presets import PresetError
    except Exception as err:  # a broken install is reported, not traced
        _error(f"cannot load the analysis: {type(err).__name__}: {err}")
        return EXIT_ERROR, False
    angle_topic = None if args.no_angle else (args.angle_topic or ANGLE_TOPIC)
    progress = None
    if not args.no_progress and sys.stderr.isatty():
        progress = _Progress(sys.stderr)
    try:
        result = analyze_bag(
            args.bags, preset=args.preset, seal_file=args.seal_file,
            axial_topic=args.axial_topic, angle_topic=angle_topic,
            angle_explicit=args.angle_topic is not None, out=args.out,
            overwrite=args.force, progress=progress,
        )
    except bags.BagExists as err:
        _error(str(err))
        return EXIT_USAGE, False
    except (bags.BagTopicMissing, bags.BagTypeMismatch) as err:
        _error(f"{err}. Nothing analysed.")
        return EXIT_ERROR, False
    except bags.BagError as err:
        _error(str(err))
        return EXIT_ERROR, False
    except PresetError as err:
        _error(f"invalid seal: {err}")
        return EXIT_USAGE, False
    except OSError as err:
        _error(f"{err.filename or ''}: {err.strerror or err}")
        return EXIT_ERROR, False
    except ValueError as err:
        _error(f"cannot set up the seal model: {err}")
        return EXIT_USAGE, False
    except Exception as err:  # never a traceback for the user
        _error(f"the analysis failed: {type(err).__name__}: {err}")
        return EXIT_ERROR, False
    finally:
        if progress is not None:
            progress.close()
    status = EXIT_OK
    if args.report:
        try:
            from seal_monitor.bags.report import write_report

            files = write_report(result, args.report)
        except Exception as err:
            _error(f"analysis done, but the report could not be written to {args.report}: "
                   f"{type(err).__name__}: {err}")
            status = EXIT_ERROR
        else:
            if not args.json:
                print(f"report: {files[-1]} ({len(files) - 1} figures)", file=sys.stderr)
    doc = result.to_dict()
    doc["report"] = args.report or None
    if args.json:
        json.dump(doc, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(format_summary(result))
    sys.stdout.flush()
    if result.damaged:
        _error(f"the bag is damaged; the readable part was analysed. {result.damage}")
        status = status or EXIT_DAMAGED
    if args.fail_on:
        rank = {"ALERT": 1, "DANGER": 2}
        hits = [a for a in result.alarms if rank[a.level] >= rank[args.fail_on]]
        if hits:
            kinds = ", ".join(sorted({f"{a.kind} {a.level}" for a in hits}))
            print(f"{PROG}: --fail-on {args.fail_on}: {kinds}", file=sys.stderr)
            status = EXIT_FAIL_ON
    return status, True
