"""Benchmark: ``seal-monitor fleet`` on Dask distributed, 2 workers against 1 on the same bags.

The bags: ``--seals`` seals (default 4), each recorded in ``--bags-per-seal`` bags (default 2)
a day apart, ``--duration`` s each (default 60): healthy N370 measurement as the shipped
``bags/n370_healthy`` (20 kHz axial and angle in 20 ms blocks; 60 Hz / 5 um axial, 20 urad tilt
at 60 Hz, 1x runout 2 um at 5500 rpm, probe noise 0.05 um / 1 urad rms), one namespace per
seal, zstd mcap. Written once into ``$SEAL_MONITOR_BENCH_CACHE`` (default
``/tmp/seal_monitor_bench_cache``) ``/fleet_<key>/`` and reused.

Each configuration (1 worker, then 2) is an embedded ``LocalCluster`` of that many processes,
1 thread each, as ``seal-monitor fleet`` makes it. Its workers are warmed up first (the
analysis modules imported and one 0.2 s bag analysed, so the numba kernels are loaded from
their disk cache) and the job is then timed: :func:`seal_monitor.fleet.run_fleet` from the
first submit to the last result (planning tasks included; the outputs are not written).
Best of ``--repeat`` runs (default 1; the machine is shared).

Printed per configuration: wall time, the share of the time the workers had a task, and the
CPU time the tasks obtained (the machine is shared: on a loaded machine a worker gets a fraction
of a core). Then the speed-up of 2 workers over 1 (target 1.8x on 2 cores), measured in wall
time, and as it would be on cores of their own: task CPU time / (workers x busy share), which
keeps the engine's idle gaps and any CPU cost of running two workers side by side but not the
other programs' load. The throughput per core in hours of bag per minute (per minute of wall
time on the shared core, and per CPU-minute), and, by calculation from the per-CPU-minute
figure, the cost of a 100-seal, one-year fleet (876,000 h of bag, recorded continuously) on N
workers.

    .venv/bin/python bench/bench_fleet.py [--seals 4] [--bags-per-seal 2] [--duration 60]
        [--workers 1,2] [--repeat 1] [--cache-dir DIR]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import common as C

CACHE_ENV = "SEAL_MONITOR_BENCH_CACHE"
DEFAULT_CACHE = Path(tempfile.gettempdir()) / "seal_monitor_bench_cache"
PRESET = "n370"
T0_S = 1_700_000_000.0
FLEET_SEALS = 100
FLEET_HOURS = 100 * 365 * 24  # 100 seals recorded for a year [h]
TARGET_SPEEDUP = 1.8


def _scenario(duration_s: float, t0_s: float, seed: int) -> object:
    from seal_monitor.bags.scenario import Scenario

    return Scenario.from_dict({
        "duration_s": duration_s, "t0_s": t0_s, "seed": seed, "speed_rpm": 5500.0,
        "axial": [{"freq_hz": 60.0, "amplitude_m": 5e-6}],
        "angular": [{"freq_hz": 60.0, "amplitude_rad": 20e-6}],
        "runout_axial": [{"order": 1, "amplitude_m": 2e-6}],
        "noise_axial_m": 5e-8, "noise_angle_rad": 1e-6, "ramp_s": 0.02,
        "description": "bench_fleet: healthy N370"})


def make_bags(cache: Path, seals: int, per_seal: int, duration_s: float) -> tuple[Path, Path]:
    """The bag folder and seals file (written once per configuration)."""
    from seal_monitor.bags import write_scenario_bag

    key = hashlib.sha1(json.dumps([seals, per_seal, duration_s, 1]).encode()).hexdigest()[:10]
    root = cache / f"fleet_{key}"
    bags = root / "bags"
    seals_file = root / "seals.yaml"
    if not seals_file.exists():
        t0 = time.perf_counter()
        for s in range(seals):
            for b in range(per_seal):
                path = bags / f"s{s:02d}_day{b}"
                if not path.exists():
                    write_scenario_bag(path, _scenario(duration_s, T0_S + 86400 * b,
                                                       seed=100 * s + b),
                                       namespace=f"/s{s:02d}")
        write_scenario_bag(root / "warm", _scenario(0.2, T0_S, 0), namespace="/s00",
                           overwrite=True)
        seals_file.write_text(f"defaults:\n  preset: {PRESET}\nseals:\n" + "".join(
            f"  - id: S{s:02d}\n    namespace: /s{s:02d}\n" for s in range(seals)))
        print(f"  bags written in {time.perf_counter() - t0:.1f} s into {root}")
    return bags, seals_file


def _warm(job: object) -> float:
    """Run on each worker: import the analysis and analyse the small warm-up bag."""
    from seal_monitor.fleet import analyse_job

    t0 = time.perf_counter()
    analyse_job(job)
    return time.perf_counter() - t0


def run_config(workers: int, bags: list[Path], seals: list, warm_bag: Path,
               repeat: int) -> dict[str, float]:
    """Best-of-``repeat`` wall time of the fleet job on ``workers`` embedded workers."""
    from seal_monitor.fleet import Job, fleet_client, run_fleet

    t_start = time.perf_counter()
    with fleet_client(None, workers) as client:
        client.wait_for_workers(workers)
        startup = time.perf_counter() - t_start
        warm_job = Job(seals[0], str(warm_bag), "/s00/rotor/axial_displacement")
        warm = client.run(_warm, warm_job)
        best: dict[str, float] | None = None
        for _ in range(repeat):
            load = os.getloadavg()[0]
            run = run_fleet(client, bags, seals)
            bad = [r for r in run.rows if r["status"] != "ok"]
            if bad:
                raise SystemExit(f"fleet rows not ok: {bad[:2]}")
            bag_s = sum(r["duration_s"] for r in run.rows)
            task_s = sum(o.wall_s for o in run.outcomes)
            cpu_s = sum(o.cpu_s for o in run.outcomes)
            res = {"wall_s": run.wall_s, "bag_s": bag_s, "task_s": task_s, "cpu_s": cpu_s,
                   "load": load, "startup_s": startup,
                   "warm_s": max(warm.values()) if warm else 0.0}
            if best is None or res["wall_s"] < best["wall_s"]:
                best = res
    assert best is not None
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seals", type=int, default=4)
    ap.add_argument("--bags-per-seal", type=int, default=2)
    ap.add_argument("--duration", type=float, default=60.0, help="s of bag each")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--cache-dir", type=Path,
                    default=Path(os.environ.get(CACHE_ENV, DEFAULT_CACHE)))
    args = ap.parse_args()
    from seal_monitor.fleet import find_bags, load_seals

    print("bench_fleet: seal-monitor fleet on Dask distributed (LocalCluster, processes)")
    C.print_machine()
    bag_dir, seals_file = make_bags(args.cache_dir, args.seals, args.bags_per_seal,
                                    args.duration)
    bags, _ = find_bags([bag_dir])
    seals = load_seals(seals_file)
    n_workers = [int(x) for x in args.workers.split(",")]
    print(f"  {len(bags)} bags x {args.duration:g} s ({len(seals)} seals, "
          f"{len(bags) * args.duration / 3600:.3f} h of bag), preset {PRESET}")
    results = {}
    for w in n_workers:
        r = run_config(w, bags, seals, seals_file.parent / "warm", args.repeat)
        results[w] = r
        busy = r["task_s"] / (r["wall_s"] * w)
        r["dedicated_s"] = r["cpu_s"] / (w * busy)  # the wall time on w cores of our own
        print(f"  {w} worker(s): {r['wall_s']:7.2f} s wall ({r['bag_s'] / r['wall_s']:.1f}x "
              f"real time); tasks {r['task_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU "
              f"({r['cpu_s'] / r['wall_s']:.2f} cores obtained); workers busy "
              f"{busy * 100:.0f} % of the time; load {r['load']:.2f} at start; cluster "
              f"start {r['startup_s']:.1f} s, warm-up {r['warm_s']:.1f} s")
    if 1 in results and 2 in results:
        sp = results[1]["wall_s"] / results[2]["wall_s"]
        sp_ded = results[1]["dedicated_s"] / results[2]["dedicated_s"]
        print(f"  speed-up 2 workers vs 1: measured {sp:.2f}x (wall, on the shared machine); "
              f"on dedicated cores {sp_ded:.2f}x (task CPU time / (workers x busy share)); "
              f"target {TARGET_SPEEDUP}x")
    base_w = min(results)
    r = results[base_w]
    per_core = r["bag_s"] / 3600.0 / (r["wall_s"] / 60.0) / base_w
    per_cpu = r["bag_s"] / 3600.0 / (r["cpu_s"] / 60.0)
    print(f"  throughput per core ({base_w} worker): {per_core:.3f} h of bag per minute "
          f"of wall time (shared core), {per_cpu:.3f} h of bag per CPU-minute (a core of "
          "its own)")
    per_core = per_cpu
    core_h = FLEET_HOURS / per_core / 60.0
    print(f"  {FLEET_SEALS}-seal, one-year fleet ({FLEET_HOURS:,} h of bag), from "
          f"{per_core:.3f} h per CPU-minute: {core_h:,.0f} core-hours")
    for n in (1, 2, 8, 32, 128, 512):
        wall_h = core_h / n
        print(f"    on {n:>3} workers: {wall_h:10,.1f} h ({wall_h / 24:8,.1f} days)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
