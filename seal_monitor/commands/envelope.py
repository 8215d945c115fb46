"""``seal-monitor envelope``: the design-stage operating map of a seal."""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from seal_monitor.twin.names import DEFAULT_PRESET

HELP = """Map a seal's operating envelope: over a grid of axial vibration frequency and
amplitude (optionally with a tilt amplitude), run the twin and alarms as live and record the
minimum and maximum gap, rotor ring lift-off and the worst alarm each point raises. Writes a
CSV and a figure; --compare B puts a second preset beside the first (e.g. n370 against
n370_two_mass shows the paper's point: the two-mass safe frequency is more than twice the
three-mass one). Grid points run in parallel processes."""


def _floats(text: str) -> list[float]:
    """'100:2000:20' (start:stop:count, linear) or '100,200,400'."""
    import numpy as np

    if ":" in text:
        a, b, n = text.split(":")
        return [float(x) for x in np.linspace(float(a), float(b), int(n))]
    return [float(x) for x in text.split(",") if x]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Preset(s), grid, output."""
    parser.add_argument("--preset", default=DEFAULT_PRESET,
                        help=f"seal preset (default {DEFAULT_PRESET})")
    parser.add_argument("--compare", metavar="PRESET", help="a second preset beside it")
    parser.add_argument("--freq", type=_floats, default=_floats("100:2500:13"),
                        help="frequencies [Hz]: start:stop:count or a,b,c (default 100:2500:13)")
    parser.add_argument("--amp", type=_floats, default=_floats("25e-6:200e-6:8"),
                        help="axial amplitudes [m] (default 25e-6:200e-6:8)")
    parser.add_argument("--angle", type=float, default=0.0, help="tilt amplitude [rad]")
    parser.add_argument("--duration", type=float, default=0.1,
                        help="simulated time per point [s] (default 0.1)")
    parser.add_argument("--jobs", type=int, default=None, help="processes (default: cores)")
    parser.add_argument("--out", type=Path, default=Path("envelope"),
                        help="output folder for envelope.csv and envelope.png")


def run(args: argparse.Namespace) -> int:
    """0 when the map was written, 1 on a bad preset."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..physics.presets import PresetError, load_preset
    from ..twin.envelope import grid

    presets = [args.preset] + ([args.compare] if args.compare else [])
    try:
        for p in presets:
            load_preset(p)
    except PresetError as exc:
        print(f"seal-monitor envelope: {exc}", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    results = {p: grid(p, args.freq, args.amp, args.angle, args.duration, args.jobs)
               for p in presets}
    csv_path = args.out / "envelope.csv"
    with csv_path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["preset", "freq_hz", "axial_amp_m", "angle_amp_rad", "gap_min_m",
                    "gap_max_m", "liftoff_max_m", "separation_max_m", "worst_level", "alarms"])
        for p, rs in results.items():
            for r in rs:
                w.writerow([p, r.freq_hz, r.axial_amp_m, r.angle_amp_rad, r.gap_min_m,
                            r.gap_max_m, r.liftoff_max_m, r.separation_max_m, r.worst_level,
                            " ".join(r.alarms)])
    fig, axs = plt.subplots(1, len(presets), figsize=(6 * len(presets), 4.5), squeeze=False)
    nf, na = len(args.freq), len(args.amp)
    for ax, (p, rs) in zip(axs[0], results.items(), strict=True):
        lvl = np.array([r.worst_level for r in rs], float).reshape(na, nf)
        gmin = np.array([r.gap_min_m for r in rs], float).reshape(na, nf) * 1e6
        ax.pcolormesh(args.freq, np.array(args.amp) * 1e6, lvl, cmap="RdYlGn_r", vmin=0,
                      vmax=2, shading="nearest")
        if nf >= 2 and na >= 2 and np.isfinite(gmin).any():
            cs = ax.contour(args.freq, np.array(args.amp) * 1e6, gmin, colors="k",
                            linewidths=0.6)
            ax.clabel(cs, fontsize=7, fmt="%.1f um")
        ax.set_title(f"{p}: worst alarm (green none, yellow ALERT, red DANGER)\n"
                     "contours: minimum gap", fontsize=9)
        ax.set_xlabel("axial vibration frequency [Hz]")
        ax.set_ylabel("axial amplitude [um]")
    fig.tight_layout()
    png = args.out / "envelope.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    for p, rs in results.items():
        for a in args.amp:
            safe = [r.freq_hz for r in rs if r.axial_amp_m == a and r.worst_level == 0]
            top = max(safe) if safe else float("nan")
            print(f"{p}: amplitude {a * 1e6:.0f} um: highest safe frequency on the grid "
                  f"{top:.0f} Hz")
    print(f"wrote {csv_path} and {png}")
    return 0
