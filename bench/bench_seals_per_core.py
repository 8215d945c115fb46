"""Benchmark 4: how many seals one core keeps up with in healthy operation.

K twins in one process (one thread), each fed its own 20 ms blocks at 20 kHz round-robin, as a
node serving several seals would: capacity = K x measurement time / CPU time (the number of
such seals one core could keep up with). Twice: the bare twin (twin/stream.py), and the
whole offline pipeline per seal (monitor.SealMonitor: input checks, channel alignment, the
twin, alarms), both with the angle in use and axial-only.

    .venv/bin/python bench/bench_seals_per_core.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import common as C
import numpy as np


def _signals(k: int, dur_s: float, angle: bool):
    rng = np.random.default_rng(k)
    f = C.HEALTHY[0] * (1 + 0.05 * rng.standard_normal())
    amp = C.HEALTHY[1] * (1 + 0.2 * rng.random())
    z, a = C.signal(f, amp, dur_s, angle=angle)
    return z, a


def twins(preset: str, k: int, dur_s: float, angle: bool) -> float:
    from seal_monitor.twin.stream import StreamingTwin

    cc = C.compiled(preset)
    tws = [StreamingTwin(cc, use_angle=angle) for _ in range(k)]
    sig = [_signals(i, dur_s, angle) for i in range(k)]
    for tw, (z, a) in zip(tws, sig, strict=True):
        tw.advance(0.0, C.FS_HZ, z[:1], None if a is None else a[:1])
    n = sig[0][0].size
    c0 = time.thread_time()
    for i in range(1, n, C.BLOCK):
        for tw, (z, a) in zip(tws, sig, strict=True):
            tw.advance(i / C.FS_HZ, C.FS_HZ, z[i:i + C.BLOCK],
                       None if a is None else a[i:i + C.BLOCK])
    cpu = time.thread_time() - c0
    return k * (n - 1) / C.FS_HZ / cpu


def monitors(preset: str, k: int, dur_s: float, angle: bool) -> float:
    from seal_monitor.physics.presets import load_preset
    from seal_monitor.twin.monitor import MonitorConfig, SealMonitor

    spec = load_preset(preset)
    mons = [SealMonitor(spec, MonitorConfig(seal_id=f"s{i}", use_angle=angle))
            for i in range(k)]
    sig = [_signals(i, dur_s, angle) for i in range(k)]
    t0 = 100.0
    for m, (z, a) in zip(mons, sig, strict=True):  # first block: initialise, load code
        if a is not None:
            m.push_angle(t0, C.FS_HZ, a[:C.BLOCK])
        m.push_axial(t0, C.FS_HZ, z[:C.BLOCK])
    n = sig[0][0].size
    c0 = time.thread_time()
    for i in range(C.BLOCK, n - C.BLOCK + 1, C.BLOCK):
        ts = t0 + i / C.FS_HZ
        for m, (z, a) in zip(mons, sig, strict=True):
            if a is not None:
                m.push_angle(ts, C.FS_HZ, a[i:i + C.BLOCK])
            m.push_axial(ts, C.FS_HZ, z[i:i + C.BLOCK])
    cpu = time.thread_time() - c0
    return k * (n - 2 * C.BLOCK) / C.FS_HZ / cpu


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    ap.add_argument("--preset", default="n370")
    args = ap.parse_args(argv)
    dur = 1.0 if args.quick else 4.0
    ks = (1, 8) if args.quick else (1, 8, 32)
    print(f"Benchmark 4: seals per core in healthy operation ({args.preset}, 60 Hz / 5 um, "
          f"20 ms blocks, {dur:g} s of measurement per seal; CPU time of one thread)")
    rows = []
    for angle in (True, False):
        for label, fn in (("twin", twins), ("SealMonitor (twin + checks + alarms)",
                                             monitors)):
            caps = [f"{fn(args.preset, k, dur, angle):,.0f}" for k in ks]
            rows.append([label, "axial + angle" if angle else "axial only", *caps])
    print(C.table(rows, ["per seal", "inputs", *[f"K = {k} seals: capacity" for k in ks]]))
    print("  capacity: seals one core keeps up with = K x measurement time / CPU time")


if __name__ == "__main__":
    main()
