"""Benchmark 1: engine throughput per preset at 20 kHz, healthy operation and the failure
cases with impacts, in 20 ms blocks (the live node's): samples per second and real-time
factor on one core, with what the engine did per sample (Rosenbrock steps, rejected steps,
events, share of samples on the exact linear fast path).

    .venv/bin/python bench/bench_engine.py [--quick] [--baseline COMMIT] [--presets A,B]
                                            [--case TEXT ...]

--baseline COMMIT also times the engine as it was at COMMIT (e.g. 4624e63) on the same runs.
"""

from __future__ import annotations

import argparse

import common as C

PRESETS = ["n370", "n370_two_mass", "nc63", "type28sc_stage2", "contact_compressor",
           "contact_compressor_fixed"]


def cases(quick: bool) -> list[tuple[str, str, float, float, bool, float, dict]]:
    """(preset, label, f, amp, use_angle, duration, twin options)."""
    hd = 1.0 if quick else 10.0  # healthy: long enough that the best of the runs is stable
    fd = 0.1 if quick else 0.5
    out = []
    for p in PRESETS:
        out.append((p, "healthy 60 Hz / 5 um, axial", *C.HEALTHY, False, hd, {}))
        out.append((p, "healthy 60 Hz / 5 um + 20 urad tilt", *C.HEALTHY, True, hd, {}))
    for p, (f, a) in C.FAILURE.items():
        lab = f"failure {f:.0f} Hz / {a * 1e6:.0f} um, axial"
        out.append((p, lab, f, a, False, fd, {}))
        out.append((p, lab + ", gap_tol 1 nm", f, a, False, fd, {"gap_tol_m": 1e-9}))
    return out


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    ap.add_argument("--baseline", metavar="COMMIT", help="also time the engine at COMMIT")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--presets", help="comma-separated presets to run (default: all)")
    ap.add_argument("--case", action="append", default=[], metavar="TEXT",
                    help="run only the cases whose label contains TEXT (repeatable)")
    args = ap.parse_args(argv)
    only = set(args.presets.split(",")) if args.presets else None
    base = None
    if args.baseline:
        try:
            base = C.baseline(args.baseline)
        except Exception as exc:
            print(f"  baseline {args.baseline}: not available ({exc})")
    print("Benchmark 1: engine throughput at 20 kHz, 20 ms blocks (best of "
          f"{args.repeat}; CPU time of this thread, wall time in brackets)")
    rows, results = [], []
    for preset, label, f, amp, ang, dur, kw in cases(args.quick):
        if (only is not None and preset not in only) or (
                args.case and not any(c in label for c in args.case)):
            continue
        cc, why = C.try_compiled(preset)
        if cc is None:
            rows.append([preset, label, "does not build", why[:60], "", "", "", "", ""])
            continue
        z, a = C.signal(f, amp, dur, angle=ang)
        r = C.run_twin(cc, z, a, use_angle=ang, repeat=args.repeat, **kw)
        row = [preset, label, f"{r.samples_per_s / 1e3:,.0f} k",
               f"{r.rtf_cpu:,.1f} ({r.rtf_wall:,.1f})", f"{r.per_sample(0):.2f}",
               f"{r.per_sample(1):.2f}", f"{r.stats[2] / r.sim_s:,.0f}",
               f"{100 * r.per_sample(4):.0f} %"]
        res = {"preset": preset, "case": label, "rtf_cpu": r.rtf_cpu, "rtf_wall": r.rtf_wall,
               "steps_per_sample": r.per_sample(0), "fast_path": r.per_sample(4), "ok": r.ok}
        if base is not None and not kw:
            btwin, bbuild = base
            bcc = bbuild(preset)
            br = C.run_twin(bcc, z, a, use_angle=ang, repeat=args.repeat, twin_cls=btwin)
            row.append(f"{br.rtf_cpu:,.2f} ({br.per_sample(0):.1f} st/s)")
            res["baseline_rtf_cpu"] = br.rtf_cpu
        else:
            row.append("")
        if not r.ok:
            row[1] += " (ENGINE FAILED)"
        rows.append(row)
        results.append(res)
    hdr = ["preset", "case", "samples/s", "real-time factor", "steps/sample", "rejected/sample",
           "events/s", "fast path", "before: RTF (steps/sample)"]
    print(C.table(rows, hdr))
    return results


if __name__ == "__main__":
    main()
