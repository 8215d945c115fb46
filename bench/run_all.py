"""Run the benchmarks of issue 6 and print their figures (no pass/fail).

    .venv/bin/python bench/run_all.py [--quick] [--only 1,2,4,6] [--baseline COMMIT]

1 engine throughput per preset (bench_engine.py); 2 the engine against solve_ivp at matched
accuracy (bench_vs_scipy.py); 3 live node latency (bench_live_latency.py); 4 seals per core
(bench_seals_per_core.py); 5 ``analyze`` on long bags (bench_analyze.py); 6 node start-up
(bench_startup.py). A new benchmark plugs in by adding its module (with a ``main(argv)``)
to BENCHMARKS. Benchmark 3's hour-long soak is a command of its own:
``bench/bench_live_latency.py --cases n370_healthy --duration 3600``.
See docs/performance.md for the figures measured so far and what they mean.
"""

from __future__ import annotations

import argparse
import importlib
import time
import traceback
from pathlib import Path

import common as C

BENCHMARKS = {
    1: ("engine throughput per preset", "bench_engine"),
    2: ("engine vs solve_ivp at matched accuracy", "bench_vs_scipy"),
    3: ("live node latency", "bench_live_latency"),
    4: ("seals per core", "bench_seals_per_core"),
    5: ("analyze on 10 / 60 minute bags", "bench_analyze"),
    6: ("node start-up", "bench_startup"),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (rougher figures)")
    ap.add_argument("--only", default="", help="comma-separated benchmark numbers")
    ap.add_argument("--baseline", metavar="COMMIT",
                    help="benchmark 1 also times the engine as it was at COMMIT")
    args = ap.parse_args()
    only = {int(x) for x in args.only.split(",") if x.strip()} or set(BENCHMARKS)
    print("seal_monitor benchmarks (issue 6)")
    C.print_machine()
    here = Path(__file__).resolve().parent
    for num, (title, mod) in BENCHMARKS.items():
        if num not in only:
            continue
        print()
        if not (here / f"{mod}.py").is_file():
            print(f"Benchmark {num} ({title}): not in bench/ yet ({mod}.py)")
            continue
        argv: list[str] = []
        if args.quick and num in (1, 2, 4, 5):
            argv.append("--quick")
        if args.quick and num == 3:
            argv += ["--duration", "6"]
        if num == 1 and args.baseline:
            argv += ["--baseline", args.baseline]
        t0 = time.perf_counter()
        try:
            importlib.import_module(mod).main(argv)
        except Exception:  # report and go on with the others
            print(f"Benchmark {num} ({title}) failed:")
            traceback.print_exc()
        print(f"  ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
