"""seal-monitor envelope: a small grid in parallel processes, CSV and figure written."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

VENV_BIN = Path(sys.executable).parent


def test_envelope_compare_writes_csv_and_figure(tmp_path: Path) -> None:
    out = tmp_path / "env"
    res = subprocess.run(
        [str(VENV_BIN / "seal-monitor"), "envelope", "--preset", "n370", "--compare",
         "n370_two_mass", "--freq", "400,800", "--amp", "150e-6", "--duration", "0.06",
         "--jobs", "2", "--out", str(out)],
        capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    rows = list(csv.DictReader((out / "envelope.csv").open()))
    assert len(rows) == 4
    worst = {(r["preset"], float(r["freq_hz"])): int(r["worst_level"]) for r in rows}
    assert worst[("n370", 800.0)] == 2  # rotor ring separation at 800 Hz / 150 um
    assert worst[("n370_two_mass", 800.0)] == 0
    assert (out / "envelope.png").stat().st_size > 0


def test_envelope_unknown_preset_is_refused(tmp_path: Path) -> None:
    res = subprocess.run([str(VENV_BIN / "seal-monitor"), "envelope", "--preset", "nope",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 1 and "unknown preset" in res.stderr
