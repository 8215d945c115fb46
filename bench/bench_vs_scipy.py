"""Benchmark 2: the engine against what a user would otherwise write, scipy's solve_ivp (Radau
and LSODA) on the same equations (the compiled right-hand side and Jacobian, events located
by solve_ivp and the integration restarted in the new mode: physics/reference.py), with
tolerances chosen to match the engine's accuracy.

Accuracy is the largest gap error (axial gap and rotor-ring lift-off) against a tight
reference (Radau, rtol 1e-12, atol 1e-14 m on positions), itself checked against the engine
run at gap_tol 1e-13 m (the two independent solutions agree to the figure in the last
column: the reference's own uncertainty). For each solve_ivp method the tolerance is loosened
from tight until it is as loose as it can be while its error stays at or below the engine's;
that run's time is compared with the engine's (default twin) over the same samples.

    .venv/bin/python bench/bench_vs_scipy.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import common as C
import numpy as np

RTOLS = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]


def _err(res: dict, ref: dict) -> float:
    e = np.max(np.abs(res["gap_axial_m"][1:] - ref["gap_axial_m"][1:]))
    el = np.max(np.abs(res["liftoff_m"][1:] - ref["liftoff_m"][1:]))
    return float(max(e, el))


def _scipy(cc, z, method: str, rtol: float, atol_scale: float | None = None
           ) -> tuple[dict, float]:
    from seal_monitor.physics.reference import reference_run

    t0 = time.perf_counter()
    # atol follows rtol: at rtol 1e-6 it is the engine's own atol (gap_tol 0.1 nm)
    r = reference_run(cc, C.FS_HZ, z, None, method=method, rtol=rtol,
                      atol_scale=rtol * 1e6 if atol_scale is None else atol_scale,
                      use_tilt=False)
    return r, time.perf_counter() - t0


def _nm(e: float) -> str:
    return f"{e * 1e9:.3g}"


def case_rows(preset: str, label: str, f: float, amp: float, dur: float,
              ramp_s: float) -> list[list[str]]:
    cc, why = C.try_compiled(preset)
    if cc is None:
        return [[preset, label, "does not build: " + why[:50], "", "", "", ""]]
    z, _ = C.signal(f, amp, dur, ramp_s=ramp_s)
    ref, t_ref = _scipy(cc, z, "Radau", 1e-12, atol_scale=1e-4)

    def as_res(run):
        return {"gap_axial_m": np.concatenate([[ref["gap_axial_m"][0]], run.gap_axial_m]),
                "liftoff_m": np.concatenate([[ref["liftoff_m"][0]], run.liftoff_m])}

    check = _err(as_res(C.run_twin(cc, z, None, use_angle=False, repeat=1,
                                   gap_tol_m=1e-13)), ref)
    run = C.run_twin(cc, z, None, use_angle=False, repeat=3)
    e_eng = _err(as_res(run), ref)
    rows = [[preset, label, f"engine (rodas4, gap_tol 0.1 nm), {run.per_sample(4) * 100:.0f} %"
             " fast path", _nm(e_eng), f"{run.wall_s * 1e3:,.1f}", "1",
             f"reference {t_ref:,.0f} s; engine at gap_tol 1e-13 m agrees to {_nm(check)} nm"]]
    for method in ("Radau", "LSODA"):
        chosen = None
        for rtol in RTOLS:
            try:
                r, t = _scipy(cc, z, method, rtol)
            except RuntimeError as exc:
                rows.append([preset, label, f"{method} rtol {rtol:g}", "failed", str(exc)[:40],
                             "", ""])
                continue
            e = _err(r, ref)
            chosen = (rtol, e, t, int(r["nfev"]))
            if e <= e_eng:
                break
        if chosen is None:
            continue
        rtol, e, t, nfev = chosen
        note = "" if e <= e_eng else "never as accurate as the engine; tightest tried"
        rows.append([preset, label, f"solve_ivp {method}, rtol {rtol:g}", _nm(e),
                     f"{t * 1e3:,.0f}", f"{t / run.wall_s:,.0f}",
                     f"{nfev:,} RHS evaluations {note}".strip()])
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    args = ap.parse_args(argv)
    q = 0.5 if args.quick else 1.0
    cases = [("n370", "healthy 60 Hz / 5 um", *C.HEALTHY, 0.05 * q, 0.02)]
    for p, (f, a) in C.FAILURE.items():
        cases.append((p, f"failure {f:.0f} Hz / {a * 1e6:.0f} um", f, a, 0.01 * q, 0.0))
    print("Benchmark 2: engine vs solve_ivp at matched accuracy, axial (wall time; error: "
          "largest gap / lift-off error against Radau rtol 1e-12)")
    rows: list[list[str]] = []
    for c in cases:
        rows += case_rows(*c)
    print(C.table(rows, ["preset", "case", "solver", "error [nm]", "time [ms]",
                         "time / engine", "note"]))


if __name__ == "__main__":
    main()
