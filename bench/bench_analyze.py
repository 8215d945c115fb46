"""Benchmark 5: ``seal-monitor analyze`` on long bags: wall time, real-time factor and peak RSS
(which must not grow with the bag's length; target: under 300 MB whatever the length).

The bags: healthy N370 measurement, 20 kHz axial displacement and face angle in 20 ms
``Waveform`` blocks, as the shipped ``bags/n370_healthy`` (60 Hz / 5 um axial, 20 urad tilt at
60 Hz as in bench/common.py, 1x runout 2 um at 5500 rpm, probe noise 0.05 um / 1 urad rms;
zstd mcap chunks by default). They are written once by ``seal-monitor simulate`` (which
synthesises the rotor motion block by block; it does not run the twin) into a cache directory
and reused on later runs, keyed by duration, preset, storage format and the scenario's options.
Default cache: ``$SEAL_MONITOR_BENCH_CACHE`` or ``/tmp/seal_monitor_bench_cache`` (outside the
repository on purpose: a 60-minute bag is about 1.1 GB, and test_colcon copies the working
tree). Generation time and simulate's own peak RSS are reported too.

Each analysis is the command a user runs, as a subprocess (``.venv/bin/seal-monitor analyze
BAG --preset n370``, stdout to a file, so no progress bar), in up to three modes: the plain
summary, ``--out RESULT_BAG`` (the investigator's result bag, written to a temporary folder,
its size reported, then deleted) and ``--report DIR`` (figures + Markdown). Peak RSS is the
command's own ``ru_maxrss`` (``os.wait4`` in a small helper process that forks it: a child
forked straight from a big parent would report the parent's RSS as well). Wall time is the
whole process (start-up, imports, the analysis, the output); "analysis" is the time analyze
itself reports (its loop over the bag). Real-time factor = bag duration / process wall time.
Each figure is one run (these are long), with the load average at its start beside it: the
machine is shared. A warm-up analyze of the small shipped bag runs first (again whenever the
seal_monitor sources changed since), so a stale numba cache is compiled there (that takes
about 90 s and 1.2 GB) and not inside a measured run; a run during which the sources were
edited is marked * and left out of the comparison.

    .venv/bin/python bench/bench_analyze.py [--quick] [--durations 1,10,60] [--storage mcap]
        [--modes analyze,out,report] [--cache-dir DIR] [--regenerate]
        [--baseline REV [--repeat N]]

``--baseline REV`` measures before and after in one run (issue 17): every measurement also
with the analyze pipeline's own files (``PIPELINE_FILES``: bags/analyze, accumulators,
analysis_state, results, types, write; twin/feed, outputs, diagnostics) as they are at git
revision REV, the twin and the bag reading as in the working tree, alternating, side by
side.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import common as C

PRESET = "n370"
DEFAULT_MINUTES = (1.0, 10.0, 60.0)
QUICK_MINUTES = (1.0, 3.0)
MODES = ("analyze", "out", "report")
TARGET_RSS_MB = 300.0
CACHE_ENV = "SEAL_MONITOR_BENCH_CACHE"
DEFAULT_CACHE = Path(tempfile.gettempdir()) / "seal_monitor_bench_cache"


def _exe() -> Path:
    """The venv's ``seal-monitor`` console script (next to this Python)."""
    exe = Path(sys.executable).parent / "seal-monitor"
    if not exe.is_file():
        exe = C.REPO / ".venv" / "bin" / "seal-monitor"
    return exe


def scenario_args(minutes: float) -> list[str]:
    """``seal-monitor simulate`` options of the healthy N370 bag of ``minutes``."""
    f_hz, amp_m = C.HEALTHY
    return ["--duration", f"{minutes * 60:g}", "--rate", f"{C.FS_HZ:g}",
            "--block", f"{C.BLOCK / C.FS_HZ:g}", "--seed", "1",
            "--axial", f"{f_hz:g}:{amp_m:g}", "--angle", f"{f_hz:g}:{C.ANGLE_AMP_RAD:g}:0.7",
            "--speed-rpm", "5500", "--runout", "1:2um",
            "--noise-m", "0.05um", "--noise-rad", "1urad", "--ramp-s", "0.02",
            "--description", f"bench_analyze: N370 healthy, {minutes:g} min"]


@dataclass
class Bag:
    minutes: float
    path: Path
    size_bytes: int
    messages: int
    gen_s: float  # wall time of the simulate run that wrote it
    gen_rss_mb: float  # its peak RSS
    cached: bool  # reused from an earlier run


@dataclass
class Run:
    rc: int
    wall_s: float
    rss_mb: float
    analysis_s: float | None  # what analyze reports for its loop ("analysed in X s")
    out_bytes: int | None  # --out: size of the result bag
    load1: float
    stderr: str
    code_changed: bool = False  # seal_monitor sources edited while it ran (not comparable)


def _load1() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


# Runs the command as its own child and writes that child's ru_maxrss [kB] to argv[1]. The
# detour matters: a child's ru_maxrss includes the memory of the process it was forked from
# (Linux carries the old address space's high-water mark across exec), so a child forked
# straight from this benchmark process (numpy, numba, ... loaded; more inside run_all.py)
# would report at least this process's RSS. Forked from this small helper (python -S, a few
# MB), the figure is the command's own.
_RSS_HELPER = r"""
import os, sys
pid = os.fork()
if pid == 0:
    try:
        os.execv(sys.argv[2], sys.argv[2:])
    finally:
        os._exit(127)
_, status, ru = os.wait4(pid, 0)
with open(sys.argv[1], "w") as f:
    f.write(str(ru.ru_maxrss))
code = os.waitstatus_to_exitcode(status)
sys.exit(code if code >= 0 else 128 - code)
"""


def run_child(cmd: list[str], *, cwd: Path | None = None, env: dict[str, str] | None = None
              ) -> tuple[int, float, float, str, str]:
    """(exit status, wall [s], peak RSS [MB], stdout, stderr) of one run of ``cmd`` (an
    executable path and its arguments). Peak RSS: the command's own ru_maxrss (see
    _RSS_HELPER)."""
    with tempfile.TemporaryDirectory(prefix="bench_rss-") as tmp:
        rss_file = Path(tmp) / "maxrss"
        out_file, err_file = Path(tmp) / "stdout", Path(tmp) / "stderr"
        with out_file.open("w") as out, err_file.open("w") as err:
            t0 = time.perf_counter()
            rc = subprocess.run([sys.executable, "-S", "-c", _RSS_HELPER, str(rss_file), *cmd],
                                stdout=out, stderr=err, stdin=subprocess.DEVNULL, cwd=cwd,
                                env=env, check=False).returncode
            wall = time.perf_counter() - t0
        try:
            rss_mb = int(rss_file.read_text()) / 1024.0
        except (OSError, ValueError):
            rss_mb = float("nan")
        return rc, wall, rss_mb, out_file.read_text(), err_file.read_text()


def _dir_size(path: Path) -> int:
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def get_bag(minutes: float, storage: str, cache: Path, regenerate: bool) -> Bag:
    """The cached bag of ``minutes``, written by ``seal-monitor simulate`` if missing."""
    args = scenario_args(minutes) + ["--storage", storage]
    key = hashlib.sha256(json.dumps([PRESET, storage, args]).encode()).hexdigest()[:10]
    name = f"{PRESET}_healthy_{minutes:g}min_{storage}_{key}"
    path = cache / name
    meta = cache / f"{name}.json"
    if not regenerate and path.is_dir() and meta.is_file():
        try:
            info = json.loads(meta.read_text())
            return Bag(minutes, path, int(info["size_bytes"]), int(info["messages"]),
                       float(info["gen_s"]), float(info["gen_rss_mb"]), True)
        except (ValueError, KeyError, OSError):
            pass  # an unreadable record: write the bag again
    cache.mkdir(parents=True, exist_ok=True)
    tmp = cache / f".{name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    cmd = [str(_exe()), "simulate", str(tmp), *args]
    print(f"  generating {minutes:g} min ({storage}) into {path} ...", flush=True)
    rc, wall, rss, out, err = run_child(cmd)
    if rc != 0:
        shutil.rmtree(tmp, ignore_errors=True)
        msg = f"seal-monitor simulate failed ({rc}): {err.strip() or out.strip()}"
        raise RuntimeError(msg)
    m = re.search(r"(\d+) messages", out)
    messages = int(m.group(1)) if m else -1
    size = _dir_size(tmp)
    meta.unlink(missing_ok=True)
    shutil.rmtree(path, ignore_errors=True)
    tmp.replace(path)
    meta.write_text(json.dumps({
        "size_bytes": size, "messages": messages, "gen_s": wall, "gen_rss_mb": rss,
        "command": ["seal-monitor", "simulate", name, *args], "summary": out.strip(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z")}, indent=2))
    return Bag(minutes, path, size, messages, wall, rss, False)


def source_stamp() -> dict[str, int]:
    """mtime of every seal_monitor source file: an edit during a run (the working tree is
    shared, the install editable) changes the code measured and usually means a numba
    recompile inside the run (seconds to minutes, about 1 GB of RSS)."""
    return {str(p): p.stat().st_mtime_ns for p in (C.REPO / "seal_monitor").rglob("*.py")}


def warm_up(env: dict[str, str] | None = None) -> tuple[float, float, int]:
    """One analyze of the small shipped bag before measuring, so a stale numba cache is
    recompiled here and not inside a measured run: (wall [s], peak RSS [MB], exit status)."""
    bag = C.REPO / "bags" / "n370_healthy"
    rc, wall, rss, _out, _err = run_child([str(_exe()), "analyze", str(bag), "--preset", PRESET],
                                          env=env)
    return wall, rss, rc


#: The files of the analyze pipeline that --baseline takes from another revision (issue 17:
#: analyze's own overhead; the twin and the bag reading stay the working tree's).
PIPELINE_FILES = (
    "seal_monitor/bags/analyze.py", "seal_monitor/bags/accumulators.py",
    "seal_monitor/bags/analysis_state.py", "seal_monitor/bags/results.py",
    "seal_monitor/bags/types.py", "seal_monitor/bags/write.py", "seal_monitor/twin/feed.py",
    "seal_monitor/twin/outputs.py", "seal_monitor/twin/diagnostics.py",
)


def baseline_tree(rev: str, dest: Path) -> Path:
    """A copy of the working tree's ``seal_monitor`` (and ``msg``) under ``dest`` with the
    :data:`PIPELINE_FILES` as they are at git revision ``rev`` (absent there: removed).
    Copied with their times and ``__pycache__``, so the numba cache of the engine is used."""
    for sub in ("seal_monitor", "msg"):
        shutil.copytree(C.REPO / sub, dest / sub, copy_function=shutil.copy2)
    for path in PIPELINE_FILES:
        old = subprocess.run(["git", "show", f"{rev}:{path}"], cwd=C.REPO, capture_output=True,
                             check=False)
        target = dest / path
        if old.returncode == 0:
            target.write_bytes(old.stdout)
        else:
            target.unlink(missing_ok=True)
    return dest


def analyze(bag: Bag, mode: str, work: Path, ref: dict[str, int],
            env: dict[str, str] | None = None) -> Run:
    """One ``seal-monitor analyze`` run of ``bag`` in ``mode`` (analyze / out / report);
    ``ref``: the sources' :func:`source_stamp` at the last warm-up; ``env``: the command's
    environment (a ``PYTHONPATH`` to the --baseline tree)."""
    cmd = [str(_exe()), "analyze", str(bag.path), "--preset", PRESET]
    out_bag = work / f"result_{bag.minutes:g}min"
    report = work / f"report_{bag.minutes:g}min"
    if mode == "out":
        cmd += ["--out", str(out_bag)]
    elif mode == "report":
        cmd += ["--report", str(report)]
    load1 = _load1()
    rc, wall, rss, out, err = run_child(cmd, env=env)
    changed = source_stamp() != ref
    m = re.search(r"analysed in ([0-9.]+) s", out)
    out_bytes = _dir_size(out_bag) if mode == "out" and out_bag.exists() else None
    shutil.rmtree(out_bag, ignore_errors=True)
    shutil.rmtree(report, ignore_errors=True)
    return Run(rc, wall, rss, float(m.group(1)) if m else None, out_bytes, load1, err.strip(),
               changed)


def compare(bags: list[Bag], modes: list[str], rev: str, repeat: int) -> None:
    """Before (the pipeline at ``rev``, :func:`baseline_tree`) and after (the working tree)
    side by side: per bag and mode, ``repeat`` runs of each, alternating, the best kept."""
    with tempfile.TemporaryDirectory(prefix="bench_analyze-") as tmp:
        base = baseline_tree(rev, Path(tmp) / "baseline")
        envs = {"before": dict(os.environ, PYTHONPATH=str(base)), "after": None}
        stamp = source_stamp()
        for name, env in envs.items():
            w_wall, w_rss, w_rc = warm_up(env)
            print(f"  warm-up {name}: {w_wall:.1f} s, peak RSS {w_rss:.0f} MB"
                  + (f", exit {w_rc}" if w_rc else ""), flush=True)
        rows = []
        for bag in bags:
            for mode in modes:
                best: dict[str, Run] = {}
                for _ in range(repeat):
                    for name, env in envs.items():
                        r = analyze(bag, mode, Path(tmp), stamp, env)
                        if r.rc != 0:
                            print(f"  {name} {mode}: exit {r.rc}: {r.stderr[-300:]}")
                        if name not in best or r.wall_s < best[name].wall_s:
                            best[name] = r
                b, a = best["before"], best["after"]
                dur = bag.minutes * 60.0
                rows.append([f"{bag.minutes:g}", mode,
                             f"{b.wall_s:.1f}", f"{a.wall_s:.1f}",
                             "" if b.analysis_s is None else f"{b.analysis_s:.1f}",
                             "" if a.analysis_s is None else f"{a.analysis_s:.1f}",
                             f"{dur / b.wall_s:.1f}", f"{dur / a.wall_s:.1f}",
                             f"{b.wall_s / a.wall_s:.2f}x",
                             f"{b.rss_mb:.0f}", f"{a.rss_mb:.0f}",
                             f"{b.load1:.1f} / {a.load1:.1f}"
                             + (" *" if a.code_changed or b.code_changed else "")])
                print(f"  {bag.minutes:g} min {mode}: before {b.wall_s:.1f} s, after "
                      f"{a.wall_s:.1f} s", flush=True)
    print(C.table(rows, ["bag [min]", "run", "wall before [s]", "wall after [s]",
                         "analysis before [s]", "analysis after [s]", "RTF before",
                         "RTF after", "speed-up", "peak RSS before [MB]",
                         "peak RSS after [MB]", "load before / after"]))
    print(f"  before: the pipeline files at {rev} (bench_analyze.PIPELINE_FILES), the rest "
          "as in the working tree; after: the working tree. RTF: bag duration / process wall "
          f"time; best of {repeat} alternating run(s) each; * sources edited meanwhile")


def _minutes(text: str) -> list[float]:
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected minutes like 1,10,60, got {text!r}") from None
    if not vals or any(v <= 0 for v in vals):
        raise argparse.ArgumentTypeError(f"expected positive minutes, got {text!r}")
    return vals


def _modes(text: str) -> list[str]:
    vals = [x.strip() for x in text.split(",") if x.strip()]
    bad = [v for v in vals if v not in MODES]
    if bad or not vals:
        raise argparse.ArgumentTypeError(f"modes are {', '.join(MODES)}; got {text!r}")
    return vals


def main(argv: list[str] | None = None, *, machine: bool = False) -> None:
    """Run the benchmark (``machine``: print the machine first, as the script does)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--quick", action="store_true",
                    help=f"bags of {', '.join(f'{m:g}' for m in QUICK_MINUTES)} minutes")
    ap.add_argument("--durations", type=_minutes, metavar="MIN,MIN",
                    help="bag lengths in minutes (default "
                         f"{','.join(f'{m:g}' for m in DEFAULT_MINUTES)}; overrides --quick)")
    ap.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                    help="bag storage (default mcap, what simulate writes by default)")
    ap.add_argument("--modes", type=_modes, default=list(MODES),
                    help="analyze runs: analyze (plain summary), out (--out RESULT_BAG), "
                         "report (--report DIR); default all three")
    ap.add_argument("--cache-dir", type=Path, default=None,
                    help=f"where the bags are kept (default ${CACHE_ENV} or {DEFAULT_CACHE})")
    ap.add_argument("--regenerate", action="store_true",
                    help="write the bags again even if cached")
    ap.add_argument("--baseline", metavar="REV",
                    help="before/after in one run: each measurement also with the analyze "
                         "pipeline's files (PIPELINE_FILES) as they are at git revision REV, "
                         "alternating, side by side")
    ap.add_argument("--repeat", type=int, default=1,
                    help="with --baseline: runs of each, the best (least disturbed) kept")
    args = ap.parse_args(argv)
    minutes = args.durations or list(QUICK_MINUTES if args.quick else DEFAULT_MINUTES)
    cache = args.cache_dir or Path(os.environ.get(CACHE_ENV) or DEFAULT_CACHE)
    if machine:
        C.print_machine()
    t_start = time.perf_counter()
    print(f"Benchmark 5: seal-monitor analyze on long bags ({PRESET} healthy, 20 kHz axial + "
          f"angle in 20 ms blocks, {args.storage}; one run each; cache {cache})")

    bags = [get_bag(m, args.storage, cache, args.regenerate) for m in minutes]
    if args.baseline:
        compare(bags, args.modes, args.baseline, max(args.repeat, 1))
        print(f"  total {time.perf_counter() - t_start:.0f} s")
        return

    def warm() -> dict[str, int]:
        stamp = source_stamp()
        w_wall, w_rss, w_rc = warm_up()
        print(f"  warm-up (analyze bags/n370_healthy, 3 s of data): {w_wall:.1f} s, peak RSS "
              f"{w_rss:.0f} MB" + (f", exit {w_rc}" if w_rc else "")
              + ("  <- numba cache was stale: compiled here" if w_wall > 30 else ""),
              flush=True)
        return stamp

    ref = warm()
    rows: list[list[str]] = []
    rss: dict[str, dict[float, float]] = {mode: {} for mode in args.modes}
    problems: list[str] = []
    with tempfile.TemporaryDirectory(prefix="bench_analyze-") as tmp:
        for bag in bags:
            for mode in args.modes:
                if source_stamp() != ref:  # edited since the warm-up: compile it there
                    print("  seal_monitor sources changed since the warm-up:", flush=True)
                    ref = warm()
                r = analyze(bag, mode, Path(tmp), ref)
                rtf = bag.minutes * 60.0 / r.wall_s
                label = {"analyze": "analyze", "out": "analyze --out",
                         "report": "analyze --report"}[mode]
                if r.rc != 0:
                    problems.append(f"{bag.minutes:g} min, {label}: exit {r.rc}: "
                                    f"{r.stderr[-500:]}")
                if r.code_changed:
                    problems.append(f"{bag.minutes:g} min, {label} (marked *): seal_monitor "
                                    "sources were edited while it ran (shared working tree); "
                                    "it measured a mix of versions and probably a numba "
                                    "recompile: not comparable")
                rss[mode][bag.minutes] = math.nan if r.code_changed else r.rss_mb
                gen = (f"{bag.gen_s:.1f}" + (" (cached)" if bag.cached else "")
                       if mode == args.modes[0] else "")
                rows.append([
                    f"{bag.minutes:g}",
                    f"{bag.size_bytes / 1e6:,.1f}" if mode == args.modes[0] else "",
                    gen,
                    f"{bag.gen_rss_mb:.0f}" if mode == args.modes[0] else "",
                    label + ("" if r.rc == 0 else f" (exit {r.rc})")
                    + (" *" if r.code_changed else ""),
                    f"{r.wall_s:.1f}",
                    "" if r.analysis_s is None else f"{r.analysis_s:.1f}",
                    f"{rtf:.1f}",
                    f"{r.rss_mb:.0f}",
                    f"{bag.messages:,}" if bag.messages >= 0 else "?",
                    "" if r.out_bytes is None else f"{r.out_bytes / 1e6:,.0f}",
                    f"{r.load1:.2f}",
                ])
                print(f"  {bag.minutes:g} min, {label}: {r.wall_s:.1f} s wall, "
                      f"{rtf:.1f}x real time, peak RSS {r.rss_mb:.0f} MB", flush=True)
    print(C.table(rows, ["bag [min]", "size [MB]", "generation [s]", "simulate RSS [MB]",
                         "run", "wall [s]", "analysis [s]", "RTF", "peak RSS [MB]",
                         "messages", "result bag [MB]", "load (1 min)"]))
    print("  RTF: bag duration / wall time of the whole process (start-up included); "
          "analysis: the loop alone, as analyze reports it")
    print()
    hdr = ["run"] + [f"peak RSS [MB], {m:g} min" for m in minutes] + ["growth [MB]"]
    side = []
    for mode, by_len in rss.items():
        vals = [by_len[m] for m in minutes]
        side.append([mode, *("*" if math.isnan(v) else f"{v:.0f}" for v in vals),
                     f"{vals[-1] - vals[0]:+.0f}" if not math.isnan(vals[-1] - vals[0])
                     else ""])
    print(C.table(side, hdr))
    valid = [v for d in rss.values() for v in d.values() if not math.isnan(v)]
    if valid:
        worst = max(valid)
        print(f"  target: peak RSS under {TARGET_RSS_MB:.0f} MB whatever the bag's length; "
              f"largest measured {worst:.0f} MB "
              f"({'met' if worst < TARGET_RSS_MB else 'MISSED'})")
    for p in problems:
        print(f"  problem: {p}")
    print(f"  total {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main(machine=True)
