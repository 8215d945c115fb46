"""``seal-monitor fleet BAGS_OR_FOLDERS... --seals seals.yaml``: many seals, many bags, on Dask."""

from __future__ import annotations

import argparse
import datetime as _dt
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from seal_monitor.fleet import FleetRun
    from seal_monitor.fleet.report import SealRisk

HELP = """Analyse a fleet: every seal of a seals file in every bag found, one Dask task per bag
and seal, each with exactly the code of `seal-monitor analyze`. Writes a fleet table (one row
per bag and seal, Parquet and CSV), a per-seal trend across bags, figures and a Markdown
report ranking the seals by risk.

Bags: rosbag2 folders (with metadata.yaml) and .mcap/.db3/.bag files; other folders are
searched recursively. The seals file maps topics or namespaces to seal ids and their preset or
seal file (format: docs/fleet.md), so one bag can hold several seals.

Engine: Dask distributed. By default an embedded LocalCluster of one single-threaded worker
process per core (--workers N to choose); --scheduler tcp://HOST:PORT runs the job on an
existing cluster (its workers need seal_monitor installed and the bags at the same paths).

examples:
  seal-monitor fleet recordings/ --seals seals.yaml --out fleet_report
  seal-monitor fleet /data/bags --seals plant.yaml --scheduler tcp://10.0.0.5:8786 --fail-on DANGER

exit status:
  0  every bag found was analysed for its seals (with or without alarms)
  1  some (bag, seal) could not be analysed (unreadable bag, missing topic, a task failed
     after the engine's retries; its row says why), or the cluster cannot be reached
  2  usage error: bad option, seals file invalid (or a preset / seal file in it), no bag found
  3  a bag is damaged: its readable part was analysed and its rows are marked partial
  4  --fail-on LEVEL: an alarm of that level or above was raised by some seal (takes
     precedence over 1 and 3; 1 takes precedence over 3)"""

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_DAMAGED = 3
EXIT_FAIL_ON = 4

PROG = "seal-monitor fleet"
_RANK = {"": 0, "ALERT": 1, "DANGER": 2}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``seal-monitor fleet``."""
    parser.add_argument("paths", nargs="+", metavar="BAG_OR_FOLDER",
                        help="bags, or folders searched for bags")
    parser.add_argument("--seals", required=True, metavar="SEALS_YAML",
                        help="seals file: which topics or namespace belong to which seal")
    parser.add_argument("--out", default="fleet_report", metavar="DIR",
                        help="output folder (default fleet_report; files in it are replaced)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run on this existing Dask cluster instead of an embedded one")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes of the embedded cluster (default: cores)")
    parser.add_argument("--retries", type=int, default=2, metavar="N",
                        help="engine retries of a task that raised (default 2)")
    parser.add_argument("--fail-on", choices=("ALERT", "DANGER"),
                        help="exit 4 when an alarm of this level or above was raised")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar (it is shown only on a terminal anyway)")


def _error(text: str) -> None:
    print(f"{PROG}: error: {text}", file=sys.stderr)


def _log(line: str) -> None:
    print(f"{PROG}: {line}", file=sys.stderr, flush=True)


def _summary(run: FleetRun, ranked: list[SealRisk], files: list[Path]) -> str:
    """The text summary printed on stdout."""
    rows = run.rows
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "partial", "error",
                                                               "skipped")}
    lines = [f"rows: {len(rows)} ({', '.join(f'{v} {k}' for k, v in counts.items())}); "
             f"{run.tasks} analyses on {run.workers} worker(s) in {run.wall_s:.1f} s"]
    lines.append("seals by risk (worst first):")
    for k, s in enumerate(ranked, 1):
        gap = "-" if s.gap_min_m is None else f"{s.gap_min_m * 1e6:.3f} um"
        lines.append(f"  {k:>3}. {s.seal_id:<20} worst {s.worst_level or 'none':<6} "
                     f"min gap {gap:>12}  separation {s.separation_s_per_h:8.1f} s/h  "
                     f"{s.bags} bag(s), {s.hours:.3g} h")
    for r in rows:
        if r["status"] in ("error", "partial") or (r["attempts"] or 1) > 1:
            note = f" [attempts {r['attempts']}: {r['retry_note']}]" if (
                r["attempts"] or 1) > 1 else ""
            msg = (r["message"] or "").splitlines()[0][:200] if r["message"] else ""
            lines.append(f"{r['status'].upper()}: {r['seal_id'] or '(no seal)'} @ {r['bag']}"
                         f"{note}{': ' + msg if msg else ''}")
    lines.append(f"report: {files[-1]}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Find the bags, run the fleet, write the outputs; returns the exit status (see HELP)."""
    try:
        from seal_monitor.fleet import (
            FleetError,
            NoBagsFound,
            Outcome,
            SealsFileError,
            find_bags,
            fleet_client,
            load_seals,
            run_fleet,
        )
        from seal_monitor.fleet.report import rank_seals, write_outputs
        from seal_monitor.fleet.table import error_row
    except Exception as err:  # a broken install is reported, not traced
        _error(f"cannot load the fleet analysis: {type(err).__name__}: {err}")
        return EXIT_ERROR
    if args.workers is not None and args.workers < 1:
        _error("--workers must be >= 1")
        return EXIT_USAGE
    if args.retries < 0:
        _error("--retries must be >= 0")
        return EXIT_USAGE
    try:
        seals = load_seals(args.seals)
        bags, missing = find_bags(args.paths)
    except (SealsFileError, NoBagsFound) as err:
        _error(str(err))
        return EXIT_USAGE
    _log(f"{len(bags)} bag(s), {len(seals)} seal(s)"
         + (f"; on {args.scheduler}" if args.scheduler else
            f"; embedded cluster of {args.workers or 'one worker per core'}"))
    progress = not args.no_progress and sys.stderr.isatty()
    t0 = time.perf_counter()
    try:
        with fleet_client(args.scheduler, args.workers) as client:
            result = run_fleet(client, bags, seals, retries=args.retries, log=_log,
                               progress_bar=progress)
    except (OSError, TimeoutError) as err:
        _error(f"cannot reach the Dask cluster: {type(err).__name__}: {err}")
        return EXIT_ERROR
    except FleetError as err:
        _error(str(err))
        return EXIT_ERROR
    for p in missing:
        result.rows.append(error_row("", str(p), f"BagNotFound: bag not found: {p}"))
        result.outcomes.append(Outcome("", str(p), error=f"BagNotFound: bag not found: {p}"))
    engine = args.scheduler or f"embedded LocalCluster, {result.workers} processes"
    meta = {"date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
            "bags": len(bags) + len(missing), "seals": len(seals), "seals_file": args.seals,
            "engine": engine}
    try:
        files = write_outputs(result, args.out, meta)
    except OSError as err:
        _error(f"the fleet was analysed, but {args.out} could not be written: {err}")
        return EXIT_ERROR
    print(_summary(result, rank_seals(result.rows), files))
    _log(f"done in {time.perf_counter() - t0:.1f} s; outputs in {args.out}")
    status = EXIT_OK
    if any(r["status"] == "error" for r in result.rows):
        status = EXIT_ERROR
    elif any(r["status"] == "partial" for r in result.rows):
        status = EXIT_DAMAGED
    if args.fail_on:
        hits = sorted({f"{r['seal_id']} {r['worst_level']}" for r in result.rows
                       if _RANK[r["worst_level"] or ""] >= _RANK[args.fail_on]})
        if hits:
            print(f"{PROG}: --fail-on {args.fail_on}: {', '.join(hits)}", file=sys.stderr)
            status = EXIT_FAIL_ON
    return status
