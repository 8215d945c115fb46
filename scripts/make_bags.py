#!/usr/bin/env python3
"""Regenerate the small bags shipped in ``bags/`` (healthy and failing cases of the paper's seals).

    .venv/bin/python scripts/make_bags.py                # write every bag into bags/ (--force)
    .venv/bin/python scripts/make_bags.py --only n370_healthy
    .venv/bin/python scripts/make_bags.py --measure      # analyse each bag, print the outcomes
    .venv/bin/python scripts/make_bags.py --check        # analyse and compare with expected.yaml

Every bag is written by :func:`seal_monitor.bags.write_scenario_bag` from a
:class:`seal_monitor.bags.scenario.Scenario` (seeded: the same bytes of samples every time); the
scenario is stored in the bag's metadata. ``bags/README.md`` lists them; ``bags/expected.yaml``
holds the outcome the tests expect, measured with ``--measure`` (never written by hand from
theory: see the README).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from seal_monitor.bags import write_scenario_bag  # noqa: E402
from seal_monitor.bags.scenario import Scenario  # noqa: E402

UM = 1e-6
MRAD = 1e-3


@dataclass(frozen=True)
class ShippedBag:
    """One shipped bag: its name (folder in bags/), preset, storage and scenario."""

    name: str
    preset: str
    storage: str
    scenario: Scenario
    axial_only: bool = False  # no rotor/angle topic (a contact seal watched by one probe)


def _sc(description: str, *, duration_s: float, axial: list[tuple[float, float]],
        angular: list[tuple[float, float]] = (), speed_rpm: float = 0.0,
        runout_um: float = 0.0, noise_um: float = 0.05, noise_urad: float = 1.0,
        ramp_s: float = 0.0, seed: int = 1) -> Scenario:
    return Scenario.from_dict({
        "duration_s": duration_s,
        "sample_rate_hz": 20000.0,
        "block_s": 0.02,
        "seed": seed,
        "axial": [{"freq_hz": f, "amplitude_m": a} for f, a in axial],
        "angular": [{"freq_hz": f, "amplitude_rad": a} for f, a in angular],
        "speed_rpm": speed_rpm,
        "runout_axial": [{"order": 1, "amplitude_m": runout_um * UM}] if runout_um else [],
        "noise_axial_m": noise_um * UM,
        "noise_angle_rad": noise_urad * 1e-6,
        "ramp_s": ramp_s,
        "description": description,
    })


BAGS: list[ShippedBag] = [
    ShippedBag("n370_healthy", "n370", "mcap", _sc(
        "N370 healthy: 60 Hz 5 um axial, 1x runout 2 um at 5500 rpm, probe noise 0.05 um / "
        "1 urad rms",
        duration_s=3.0, axial=[(60.0, 5 * UM)], speed_rpm=5500.0, runout_um=2.0)),
    ShippedBag("n370_separation_800hz", "n370", "mcap", _sc(
        "N370 paper case: 800 Hz 150 um axial (AMB rotor), ramped in over 0.2 s, 1x runout "
        "2 um at 5500 rpm, noise 0.05 um / 1 urad rms",
        duration_s=2.0, axial=[(800.0, 150 * UM)], speed_rpm=5500.0, runout_um=2.0,
        ramp_s=0.2)),
    ShippedBag("type28sc_stage2_healthy", "type28sc_stage2", "sqlite3", _sc(
        "Type 28SC stage 2 healthy: 60 Hz 5 um axial, 1x runout 2 um at 30000 rpm, "
        "noise 0.05 um / 1 urad rms",
        duration_s=2.0, axial=[(60.0, 5 * UM)], speed_rpm=30000.0, runout_um=2.0)),
    ShippedBag("type28sc_stage2_separation_500hz", "type28sc_stage2", "mcap", _sc(
        "Type 28SC stage 2 measured case: 500 Hz 55 um axial, ramped in over 0.2 s, "
        "noise 0.05 um / 1 urad rms",
        duration_s=2.0, axial=[(500.0, 55 * UM)], speed_rpm=30000.0, ramp_s=0.2)),
    ShippedBag("nc63_healthy", "nc63", "mcap", _sc(
        "NC-6.3 healthy: 100 Hz 20 um axial and 0.1 mrad angular, 1x runout 2 um at 7300 rpm, "
        "noise 0.05 um / 1 urad rms",
        duration_s=2.0, axial=[(100.0, 20 * UM)], angular=[(100.0, 0.1 * MRAD)],
        speed_rpm=7300.0, runout_um=2.0, noise_urad=1.0)),
    ShippedBag("nc63_impact_200hz", "nc63", "mcap", _sc(
        "NC-6.3 paper case (Fig. 7): 200 Hz 250 um axial and 1 mrad angular, ramped in over "
        "0.2 s, noise 0.05 um / 1 urad rms",
        duration_s=2.0, axial=[(200.0, 250 * UM)], angular=[(200.0, 1.0 * MRAD)],
        speed_rpm=7300.0, noise_urad=1.0, ramp_s=0.2)),
    ShippedBag("contact_compressor_healthy", "contact_compressor", "sqlite3", _sc(
        "Contact seal healthy, axial probe only: 60 Hz 50 um axial, noise 0.05 um rms",
        duration_s=2.0, axial=[(60.0, 50 * UM)], noise_urad=0.0), axial_only=True),
    ShippedBag("contact_compressor_separation_390hz", "contact_compressor", "mcap", _sc(
        "Contact seal in its separation band (paper Fig. 3), axial probe only: 120 um at "
        "2450 rad/s (390 Hz), ramped in over 0.1 s, noise 0.05 um rms",
        duration_s=2.0, axial=[(2450.0 / (2 * 3.141592653589793), 120 * UM)], ramp_s=0.1,
        noise_urad=0.0), axial_only=True),
]


def _selected(only: set[str] | None) -> list[ShippedBag]:
    """The bags named in ``only`` (all of them when it is empty or None), in BAGS order."""
    return [b for b in BAGS if not only or b.name in only]


def write_bags(out_dir: Path, only: set[str] | None = None) -> list[Path]:
    """Write the bags (replacing existing ones) and return their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for b in _selected(only):
        path = out_dir / b.name
        if path.exists() and not (path / "metadata.yaml").exists():
            shutil.rmtree(path)  # a half-written folder from an older run
        res = write_scenario_bag(path, b.scenario, storage=b.storage, overwrite=True,
                                 topics={"angle": None} if b.axial_only else None)
        print(f"{res.summary()}")
        paths.append(path)
    return paths


def measure(out_dir: Path, only: set[str] | None = None) -> dict[str, Any]:
    """Analyse each bag with its preset; returns name -> measured outcome."""
    from seal_monitor.bags.analyze import analyze_bag

    results: dict[str, Any] = {}
    for b in _selected(only):
        t = time.perf_counter()
        try:
            r = analyze_bag(out_dir / b.name, preset=b.preset)
        except Exception as err:  # report every bag
            results[b.name] = {"error": f"{type(err).__name__}: {err}"}
            print(f"{b.name}: ERROR {type(err).__name__}: {err}")
            continue
        alarms = [(a.kind, a.level, round(a.onset_s, 4)) for a in r.alarms]
        results[b.name] = {
            "preset": b.preset,
            "kinds": sorted(r.alarm_kinds()),
            "alarms": alarms,
            "gap_min_um": round(r.gap_min_m * 1e6, 4),
            "gap_max_um": round(r.gap_max_m * 1e6, 4),
            "separation_max_um": round(r.separation_max_m * 1e6, 4)
            if r.separation_name else None,
            "wall_s": round(time.perf_counter() - t, 2),
        }
        print(f"{b.name}: {results[b.name]}")
    return results


def check(out_dir: Path, only: set[str] | None = None) -> int:
    """Compare the measured outcomes with bags/expected.yaml; returns 0 when all match."""
    import yaml

    expected = yaml.safe_load((out_dir / "expected.yaml").read_text())["bags"]
    measured = measure(out_dir, only)
    bad = 0
    for name, m in measured.items():
        e = expected.get(name)
        if e is None:
            print(f"{name}: not in expected.yaml")
            bad += 1
            continue
        if "error" in m:
            bad += 1
            continue
        missing = set(e.get("expect", [])) - set(m["kinds"])
        forbidden = set(e.get("forbid", [])) & set(m["kinds"])
        if missing or forbidden:
            bad += 1
            print(f"{name}: MISMATCH missing {sorted(missing)} forbidden {sorted(forbidden)}")
        else:
            print(f"{name}: as expected")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(REPO / "bags"), help="folder (default bags/)")
    ap.add_argument("--only", action="append", help="only this bag (repeatable)")
    ap.add_argument("--measure", action="store_true", help="analyse the bags, print outcomes")
    ap.add_argument("--check", action="store_true", help="analyse and compare with expected")
    args = ap.parse_args(argv)
    out = Path(args.out)
    only = set(args.only) if args.only else None
    unknown = (only or set()) - {b.name for b in BAGS}
    if unknown:
        ap.error(f"unknown bag(s) {sorted(unknown)}; known: {[b.name for b in BAGS]}")
    if not (args.measure or args.check):
        write_bags(out, only)
    if args.measure:
        measure(out, only)
    if args.check:
        return check(out, only)
    return 0


if __name__ == "__main__":
    sys.exit(main())
