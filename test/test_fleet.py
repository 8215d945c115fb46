"""``seal-monitor fleet``: a real Dask ``LocalCluster`` (2 worker processes) over small generated
bags (two seals in one bag, a damaged and an unreadable bag, a bag of no seal); every row is what
a single ``analyze_bag`` / ``analyze --json`` run gives; a worker killed mid-job is retried by
the engine and the table says so; the outputs (Parquet, CSV, trend, report) and the command.

The cluster is shared by the module's tests (module-scoped fixture), as is the first fleet run.
"""

from __future__ import annotations

import functools
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from seal_monitor import cli
from seal_monitor.bags import ResultBagWriter, write_scenario_bag
from seal_monitor.bags.analyze import analyze_bag
from seal_monitor.bags.scenario import Scenario, generate_blocks
from seal_monitor.fleet import (
    FLEET_SCHEMA,
    TREND_SCHEMA,
    Job,
    Outcome,
    SealsFileError,
    analyse_job,
    find_bags,
    load_seals,
    row_from_doc,
    run_fleet,
)
from seal_monitor.fleet.report import rank_seals, write_outputs

VENV_BIN = Path(sys.executable).parent
#: Columns the engine fills (timing, retries, file names): not part of the analysis.
ENGINE_COLUMNS = {"attempts", "retry_note", "wall_s", "analyze_command", "result_json"}
#: Keys of the analyze --json document that are wall times.
TIMING_KEYS = {"wall_s", "setup_s", "real_time_factor"}
T0_S = 1_700_000_000.0
SEALS_YAML = """\
defaults:
  preset: contact_compressor
seals:
  - id: C1
    namespace: /c1
  - id: C2
    namespace: /c2
"""


def _scenario(amplitude_m: float, duration_s: float = 1.0, t0_s: float = T0_S,
              seed: int = 0) -> Scenario:
    """Axial vibration at 390 Hz (in the contact seal's separation band above ~60 um)."""
    return Scenario.from_dict({"duration_s": duration_s, "t0_s": t0_s, "seed": seed,
                               "axial": [{"freq_hz": 389.93, "amplitude_m": amplitude_m}],
                               "noise_axial_m": 5e-8, "noise_angle_rad": 1e-6,
                               "ramp_s": 0.1})


def _two_seal_bag(path: Path, scenarios: dict[str, Scenario]) -> None:
    """One bag holding the Waveform topics of several seals, one namespace each."""
    gens = {ns: generate_blocks(sc) for ns, sc in scenarios.items()}
    first = 0
    with ResultBagWriter(path) as w:
        for blocks in zip(*gens.values(), strict=True):
            for (ns, sc), b in zip(scenarios.items(), blocks, strict=True):
                n = len(b.z0_m)
                stamp = sc.sample_time_ns(first)
                recv = sc.sample_time_ns(first + n - 1) + 1_000_000
                w.write_waveform(f"{ns}/rotor/axial_displacement", stamp, "axial_probe",
                                 sc.sample_rate_hz, b.z0_m, log_time_ns=recv)
                w.write_waveform(f"{ns}/rotor/angle", stamp, "angle_probe",
                                 sc.sample_rate_hz, b.a0_rad, log_time_ns=recv)
            first += len(blocks[0].z0_m)


@pytest.fixture(scope="module")
def fleet_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Bags (in nested folders) and the seals file."""
    d = tmp_path_factory.mktemp("fleet")
    bags = d / "bags"
    write_scenario_bag(bags / "site_a" / "c1_day1", _scenario(120e-6), namespace="/c1")
    write_scenario_bag(bags / "site_a" / "c1_day2", _scenario(20e-6, t0_s=T0_S + 86400),
                       namespace="/c1")
    _two_seal_bag(bags / "site_b" / "both_day1",
                  {"/c1": _scenario(60e-6, t0_s=T0_S + 3600),
                   "/c2": _scenario(120e-6, t0_s=T0_S + 3600, seed=1)})
    # damaged: a 3.5 s bag has two mcap chunks; cutting the file keeps the first one readable
    dmg = bags / "site_b" / "c2_damaged"
    write_scenario_bag(dmg, _scenario(120e-6, duration_s=3.5, t0_s=T0_S + 7200),
                       namespace="/c2")
    (f,) = dmg.glob("*.mcap")
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * 0.95)])
    (bags / "site_b" / "unreadable.mcap").write_bytes(b"\x89MCAP0\r\n" + os.urandom(4000))
    write_scenario_bag(bags / "other_plant", _scenario(20e-6, duration_s=0.2),
                       namespace="/k9")
    (d / "seals.yaml").write_text(SEALS_YAML)
    return d


@pytest.fixture(scope="module")
def client():
    """A real LocalCluster: 2 worker processes, 1 thread each; workers warmed up."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as c:
        c.run(_warm)
        yield c


def _warm() -> bool:
    import seal_monitor.bags.analyze  # noqa: F401 - load the engine once per worker

    return True


@pytest.fixture(scope="module")
def fleet_run(client, fleet_dir):
    bags, missing = find_bags([fleet_dir / "bags"])
    assert not missing
    seals = load_seals(fleet_dir / "seals.yaml")
    return run_fleet(client, bags, seals), seals


def _by(run, seal_id: str, bag_name: str) -> tuple[dict, Outcome]:
    (hit,) = [(r, o) for r, o in zip(run.rows, run.outcomes, strict=True)
              if r["seal_id"] == seal_id and Path(r["bag"]).name == bag_name]
    return hit


def _analysis(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in ENGINE_COLUMNS}


def _doc(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k not in TIMING_KEYS}


# ------------------------------------------------------------------------------------------------
# the seals file and the bag search (no cluster)
# ------------------------------------------------------------------------------------------------
def test_bag_search_finds_folders_and_bare_files(fleet_dir):
    bags, missing = find_bags([fleet_dir / "bags", fleet_dir / "nowhere"])
    names = sorted(p.name for p in bags)
    assert names == ["both_day1", "c1_day1", "c1_day2", "c2_damaged", "other_plant",
                     "unreadable.mcap"]
    assert missing == [fleet_dir / "nowhere"]


def test_seals_file_forms_and_errors(tmp_path):
    (tmp_path / "s.yaml").write_text(
        "seals:\n  A: {namespace: /a, preset: nc63}\n"
        "  B: {axial_topic: /b/z, angle_topic: /b/tilt, bags: ['b_*']}\n"
        "  C: {no_angle: true}\n")
    a, b, c = load_seals(tmp_path / "s.yaml")
    assert (a.axial_topic, a.angle_topic, a.preset) == (
        "/a/rotor/axial_displacement", "/a/rotor/angle", "nc63")
    assert b.angle_explicit and b.preset == "n370" and b.wants("b_1.mcap")
    assert not b.wants("a_1.mcap")
    assert c.angle_topic is None and c.axial_topic == "rotor/axial_displacement"
    assert b.command_line("bag") == ("seal-monitor analyze bag --preset n370 --axial-topic "
                                     "/b/z --angle-topic /b/tilt")
    for text, fragment in [
        ("seals: []\n", "no seal"),
        ("seals:\n  - {id: A}\n  - {id: A}\n", "listed twice"),
        ("seals:\n  - {id: A, preset: nosuch}\n", "preset nosuch"),
        ("seals:\n  - {id: A, colour: red}\n", "unknown key(s) colour"),
        ("seals:\n  - {id: A, preset: n370, seal_file: x.yaml}\n", "not both"),
        ("seals:\n  - {id: A}\n  - {id: B}\n", "both read"),
        ("nothing: 1\n", "'seals'"),
    ]:
        (tmp_path / "bad.yaml").write_text(text)
        with pytest.raises(SealsFileError, match=re.escape(fragment)):
            load_seals(tmp_path / "bad.yaml")


def test_fleet_modules_do_not_import_rclpy():
    code = ("import sys, seal_monitor.fleet, seal_monitor.fleet.report, "
            "seal_monitor.commands.fleet\nprint('rclpy' in sys.modules)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "False"


# ------------------------------------------------------------------------------------------------
# the fleet on a real cluster
# ------------------------------------------------------------------------------------------------
def test_one_row_per_bag_and_seal_with_status(fleet_run):
    run, _ = fleet_run
    got = sorted((r["seal_id"], Path(r["bag"]).name, r["status"]) for r in run.rows)
    assert got == [("", "other_plant", "skipped"), ("", "unreadable.mcap", "error"),
                   ("C1", "both_day1", "ok"), ("C1", "c1_day1", "ok"),
                   ("C1", "c1_day2", "ok"), ("C2", "both_day1", "ok"),
                   ("C2", "c2_damaged", "partial")]
    assert run.tasks == 5 and run.workers == 2
    row, _ = _by(run, "", "unreadable.mcap")
    assert row["message"].startswith("Bag") and "unreadable.mcap" in row["message"]
    row, _ = _by(run, "C2", "c2_damaged")
    assert "could not be read" in row["message"]
    assert 0 < row["samples_in"] < 2 * 70000
    assert row["samples_in"] == row["samples_processed"] + row["samples_rejected"]
    for r in run.rows:
        assert r["attempts"] == 1 and r["retry_note"] == ""


def test_rows_match_single_analyze_runs_exactly(fleet_run):
    run, seals = fleet_run
    by_id = {s.seal_id: s for s in seals}
    checked = 0
    for row, o in zip(run.rows, run.outcomes, strict=True):
        if row["status"] not in ("ok", "partial"):
            continue
        seal = by_id[row["seal_id"]]
        single = analyze_bag([row["bag"]], **Job(seal, row["bag"],
                                                 row["axial_topic"]).analyze_kwargs())
        doc = single.to_dict()
        doc["report"] = None
        assert _doc(o.doc) == _doc(doc), row["bag"]
        assert _analysis(row) == _analysis(row_from_doc(row["seal_id"], row["bag"], doc))
        checked += 1
    assert checked == 5
    # the two seals of one bag: each on its own namespace
    r1, _ = _by(run, "C1", "both_day1")
    r2, _ = _by(run, "C2", "both_day1")
    assert (r1["axial_topic"], r2["axial_topic"]) == ("/c1/rotor/axial_displacement",
                                                      "/c2/rotor/axial_displacement")
    assert r1["gap_max_m"] != r2["gap_max_m"]


def test_row_matches_the_analyze_command_json(fleet_run):
    """The command line in the row, run on its own, prints the document the row came from."""
    run, _ = fleet_run
    row, o = _by(run, "C1", "both_day1")
    argv = row["analyze_command"].split()
    assert argv[:2] == ["seal-monitor", "analyze"]
    p = subprocess.run([str(VENV_BIN / "seal-monitor"), *argv[1:]], capture_output=True,
                       text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert p.returncode == 0, p.stderr
    assert _doc(json.loads(p.stdout)) == _doc(o.doc)


def _kill_worker_once(job: Job, marker: str, victim: str) -> Outcome:
    """Analyse ``job``; the first time ``victim`` is analysed, kill this worker process just
    before returning (the work is lost with it)."""
    out = analyse_job(job)
    if Path(job.bag).name == victim:
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return out
        os.close(fd)
        os._exit(17)
    return out


def test_worker_killed_mid_job_is_retried_by_the_engine(client, fleet_dir, fleet_run, tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        first, seals = fleet_run
        bags, _ = find_bags([fleet_dir / "bags" / "site_a"])
        marker = tmp_path / "killed"
        task = functools.partial(_kill_worker_once, marker=str(marker), victim="c1_day2")
        run = run_fleet(client, bags, seals, task=task)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert marker.exists()  # a worker did die
    same = [r for r in first.rows if Path(r["bag"]).parent.name == "site_a"]
    assert len(run.rows) == len(same) == 2
    assert [_analysis(r) for r in run.rows] == [_analysis(r) for r in same]
    row, _ = _by(run, "C1", "c1_day2")
    assert row["status"] == "ok" and row["attempts"] == 2
    assert row["retry_note"] == "worker lost 1x"
    assert all(r["attempts"] == 1 for r in run.rows if r is not row)
    client.wait_for_workers(2, timeout=60)  # the nanny restarted it


# ------------------------------------------------------------------------------------------------
# outputs and the command
# ------------------------------------------------------------------------------------------------
def test_outputs_tables_figures_report(fleet_run, tmp_path):
    run, _ = fleet_run
    files = write_outputs(run, tmp_path, {"date": "today", "bags": 6, "seals": 2})
    names = {f.name for f in files}
    assert {"fleet.parquet", "fleet.csv", "trend.parquet", "trend.csv", "trend.png",
            "risk.png", "report.md"} <= names
    table = pq.read_table(tmp_path / "fleet.parquet")
    assert table.schema.names == FLEET_SCHEMA.names and table.num_rows == len(run.rows)
    assert pacsv.read_csv(tmp_path / "fleet.csv").num_rows == len(run.rows)
    rows = table.to_pylist()
    for r in rows:
        if r["result_json"]:
            doc = json.loads((tmp_path / r["result_json"]).read_text())
            assert _analysis(r) == _analysis(row_from_doc(r["seal_id"], r["bag"], doc))
    trend = pq.read_table(tmp_path / "trend.parquet")
    assert trend.schema.names == TREND_SCHEMA.names
    c1 = [t for t in trend.to_pylist() if t["seal_id"] == "C1"]
    assert [Path(t["bag"]).name for t in c1] == ["c1_day1", "both_day1", "c1_day2"]  # time
    assert all(t["impacts_per_h"] is None for t in c1)
    ranked = rank_seals(run.rows)
    assert [s.seal_id for s in ranked] == ["C2", "C1"]  # C2 separates in all its bags
    report = (tmp_path / "report.md").read_text()
    assert "## Seals ranked by risk" in report and "| 1 | C2 | DANGER |" in report
    assert "impacts" in report and "issue (16)" in report
    assert "unreadable.mcap" in report and "**partial**" in report


def test_command_on_an_existing_cluster(client, fleet_dir, tmp_path, capsys):
    addr = client.scheduler.address
    out = tmp_path / "out"
    bags = fleet_dir / "bags"
    argv = [str(VENV_BIN / "seal-monitor"), "fleet", str(bags / "site_a" / "c1_day1"),
            str(bags / "site_b" / "unreadable.mcap"), str(fleet_dir / "nowhere"),
            "--seals", str(fleet_dir / "seals.yaml"), "--out", str(out), "--scheduler", addr]
    p = subprocess.run([*argv, "--fail-on", "DANGER"], capture_output=True, text=True,
                       timeout=180, stdin=subprocess.DEVNULL)
    assert p.returncode == 4, p.stderr  # DANGER raised (takes precedence over 1)
    assert "Traceback" not in p.stderr
    assert "--fail-on DANGER: C1 DANGER" in p.stderr
    assert "1. C1" in p.stdout and "ERROR: (no seal) @" in p.stdout
    rows = pq.read_table(out / "fleet.parquet").to_pylist()
    assert sorted(r["status"] for r in rows) == ["error", "error", "ok"]
    assert any(r["message"].startswith("BagNotFound") for r in rows)
    assert (out / "report.md").is_file() and (out / "trend.png").is_file()
    # in-process: without --fail-on, the missing bag's error row gives exit 1
    assert cli.main([*argv[1:3], *argv[4:]]) == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text("seals: []\n")
    p = subprocess.run([str(VENV_BIN / "seal-monitor"), "fleet", str(fleet_dir / "bags"),
                        "--seals", str(bad), "--scheduler", addr],
                       capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert p.returncode == 2 and "no seal listed" in p.stderr, p.stderr
