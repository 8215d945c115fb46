"""Hostile files (issue 14): seal files, bag metadata and mcap chunks crafted to hang, exhaust
memory or crash the tools. Each is refused or read in part with one line on stderr, the
documented exit status, no traceback, no hang. Offline; every CLI run has a timeout and a
memory limit (RLIMIT_AS), so a regression fails fast instead of taking the machine down.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from seal_monitor.bags.scenario import Scenario
from seal_monitor.bags.write import write_scenario_bag
from seal_monitor.physics.presets import PRESET_DIR, PresetError, load_seal_file

CLI = [sys.executable, "-m", "seal_monitor.cli"]
#: Address space of a CLI run [bytes]: analyze needs about 1.3 GB virtual here.
MEMORY_LIMIT = 3 << 30


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def cli(*argv: str, timeout: float = 60) -> subprocess.CompletedProcess:
    """``seal-monitor ARGV`` in a subprocess (memory-limited; TimeoutExpired fails the test)."""
    return subprocess.run([*CLI, *argv], capture_output=True, text=True, timeout=timeout,
                          preexec_fn=_limit_memory, stdin=subprocess.DEVNULL)


def assert_one_line(p: subprocess.CompletedProcess, code: int, *fragments: str) -> str:
    """Exit ``code``, no traceback, the fragments on stderr; returns stderr."""
    err = p.stderr
    assert "Traceback" not in err, err
    assert p.returncode == code, (p.returncode, err[-2000:])
    for frag in fragments:
        assert frag in err, (frag, err[-2000:])
    return err


def laughs(levels: int = 9) -> list[str]:
    """YAML lines of a billion-laughs bomb: anchor a0 .. a<levels>, 9 aliases per level."""
    lines = ['x0: &a0 ["laugh","laugh","laugh","laugh","laugh","laugh","laugh","laugh","laugh"]']
    for i in range(1, levels + 1):
        lines.append(f"x{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]")
    return lines


def nc63_text() -> str:
    return (PRESET_DIR / "nc63.yaml").read_text()


@pytest.fixture
def bomb_seal_file(tmp_path: Path) -> Path:
    """A valid nc63 seal file whose description is a 9-level alias bomb (2 KB)."""
    text = nc63_text().replace("name: nc63", "\n".join(laughs()) + "\nname: nc63")
    text = "\n".join("description: *a9" if line.startswith("description:") else line
                     for line in text.splitlines())
    path = tmp_path / "bomb.yaml"
    path.write_text(text + "\n")
    assert path.stat().st_size < 4096
    return path


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory) -> Path:
    """A 0.3 s rosbag2 (mcap, zstd chunks) of a healthy nc63 scenario."""
    path = tmp_path_factory.mktemp("bags") / "small"
    sc = Scenario(duration_s=0.3, axial=[{"freq_hz": 120.0, "amplitude_m": 2e-6}],
                  noise_axial_m=1e-8, seed=3)
    write_scenario_bag(path, sc, topics={"axial": "rotor/axial_displacement", "angle": None})
    return path


def bag_copy(small_bag: Path, tmp_path: Path) -> Path:
    out = tmp_path / "bag"
    out.mkdir()
    for f in small_bag.iterdir():
        (out / f.name).write_bytes(f.read_bytes())
    return out


def set_custom_data(bag: Path, text: str) -> None:
    """Replace the ``custom_data:`` block of the bag's metadata.yaml by ``text`` (YAML lines
    at the indentation of custom_data's entries)."""
    meta = bag / "metadata.yaml"
    lines = meta.read_text().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("custom_data:"))
    end = start + 1
    while end < len(lines) and lines[end].startswith("    "):
        end += 1
    new = ["  custom_data:", *("    " + ln for ln in text.splitlines())]
    meta.write_text("\n".join(lines[:start] + new + lines[end:]) + "\n")


# -- 1. alias bombs --------------------------------------------------------------------------
def test_alias_bomb_seal_file_is_refused_at_once(bomb_seal_file):
    p = cli("presets", "--check", str(bomb_seal_file), timeout=30)
    err = assert_one_line(p, 1, "alias", "*a")
    assert len(err.strip().splitlines()) == 1, err
    with pytest.raises(PresetError, match="alias"):
        load_seal_file(bomb_seal_file)


def test_a_single_alias_is_refused_too(tmp_path):
    text = nc63_text().replace("  mass_kg: 0.30", "  mass_kg: &m 0.30").replace(
        "  mass_kg: 0.20", "  mass_kg: *m")
    path = tmp_path / "alias.yaml"
    path.write_text(text)
    with pytest.raises(PresetError, match=r"spring_ring\.mass_kg.*alias"):
        load_seal_file(path)


def test_alias_bomb_in_custom_data_is_dropped_and_the_bag_analysed(small_bag, tmp_path):
    bag = bag_copy(small_bag, tmp_path)
    set_custom_data(bag, "\n".join([*laughs(), "seal_monitor.generator: *a9"]))
    p = cli("analyze", str(bag), "--preset", "nc63", "--no-angle", "--json", timeout=45)
    assert_one_line(p, 0)
    from seal_monitor.bags import BagSource

    with BagSource(bag) as src:
        info = src.bags[0]
        assert any("custom_data" in n and "alias" in n for n in info.notes), info.notes
        assert "seal_monitor.generator" not in info.custom_data or (
            len(info.custom_data["seal_monitor.generator"]) < 100)


# -- 2. /dev/zero, FIFOs, huge files ---------------------------------------------------------
@pytest.mark.parametrize("kind", ["dev_zero", "fifo", "directory", "huge"])
def test_seal_file_that_is_not_a_small_regular_file_is_refused(kind, tmp_path):
    if kind == "dev_zero":
        path, words = Path("/dev/zero"), "a device, not a regular file"
    elif kind == "fifo":
        path, words = tmp_path / "fifo.yaml", "a FIFO, not a regular file"
        os.mkfifo(path)
    elif kind == "directory":
        path, words = tmp_path, "a directory, not a regular file"
    else:
        path, words = tmp_path / "huge.yaml", "more than the 1048576"
        with path.open("wb") as f:
            f.truncate(50 << 20)  # sparse: 50 MB of zeros
    p = cli("presets", "--check", str(path), timeout=20)
    err = assert_one_line(p, 1, "seal_file", words)
    assert len(err.strip().splitlines()) == 1, err
