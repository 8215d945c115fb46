"""``seal-monitor analyze``: shipped bags give their expected alarms; foreign, damaged and wrong
bags get clear messages; JSON, result bag and report are produced and readable.

The analyses of the shipped bags are cached per test session (:func:`analysed`), so each bag is
analysed once whatever the number of tests using it (test_replay.py reuses the cache).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
)
from rosbags.interfaces import (
    QosTime as QT,
)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from seal_monitor.bags.analyze import AnalysisResult, _EnvelopeAcc, analyze_bag

REPO = Path(__file__).resolve().parent.parent
BAGS = REPO / "bags"
EXPECTED = yaml.safe_load((BAGS / "expected.yaml").read_text())["bags"]
REAL_BAGS = Path("/work/shared/real-bags")
VENV_BIN = Path(sys.executable).parent
WAVEFORM = "seal_monitor_msgs/msg/Waveform"

_CACHE: dict[str, tuple[AnalysisResult, list[np.ndarray]]] = {}


def analysed(name: str) -> tuple[AnalysisResult, list[np.ndarray]]:
    """The analysis of shipped bag ``name`` with its preset, and the gap of every block."""
    if name not in _CACHE:
        gaps: list[np.ndarray] = []
        res = analyze_bag(BAGS / name, preset=EXPECTED[name]["preset"],
                          on_output=lambda o: gaps.append(np.array(o.gap_m)))
        _CACHE[name] = (res, gaps)
    return _CACHE[name]


def cli(*argv: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``seal-monitor analyze ARGV`` (stdout/stderr piped: no terminal)."""
    return subprocess.run([str(VENV_BIN / "seal-monitor"), "analyze", *argv],
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def assert_clean_failure(p: subprocess.CompletedProcess, code: int, *fragments: str) -> None:
    assert p.returncode == code, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr and "Traceback" not in p.stdout, p.stderr
    for f in fragments:
        assert f in p.stderr, (f, p.stderr)


# ------------------------------------------------------------------------------------------------
# shipped bags
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_shipped_bag_gives_its_expected_alarms(name):
    exp = EXPECTED[name]
    res, gaps = analysed(name)
    kinds = res.alarm_kinds("ALERT")
    assert set(exp["expect"]) <= kinds, f"{name}: expected {exp['expect']}, got {sorted(kinds)}"
    assert not (set(exp["forbid"]) & {a.kind for a in res.alarms}), (
        f"{name}: forbidden kinds raised: {[(a.kind, a.level) for a in res.alarms]}")
    # every received sample accounted for; the whole bag analysed
    assert res.samples_in == res.samples_processed + res.samples_rejected
    assert res.samples_rejected == 0 and res.samples_missing == 0 and not res.lost
    assert res.blocks == len(gaps) and sum(g.size for g in gaps) == res.channels["axial"][
        "samples_received"]
    assert res.duration_s == pytest.approx(res.scenario["duration_s"], abs=1e-6)
    for a in res.alarms:
        assert 0.0 <= a.onset_s <= res.duration_s and a.onset_s <= a.raised_s + 1e-9


def test_bags_readme_lists_every_bag_of_expected_yaml():
    text = (BAGS / "README.md").read_text()
    for name in EXPECTED:
        assert name in text and (BAGS / name / "metadata.yaml").is_file()
    storages = {yaml.safe_load((BAGS / n / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]["storage_identifier"] for n in EXPECTED}
    assert storages == {"mcap", "sqlite3"}
    size = sum(f.stat().st_size for f in BAGS.rglob("*") if f.is_file())
    assert size < 8e6, f"shipped bags take {size / 1e6:.1f} MB"


# ------------------------------------------------------------------------------------------------
# the command: JSON, result bag, report, exit status, progress
# ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    """One CLI run with every output on a failing (fast) bag."""
    d = tmp_path_factory.mktemp("analyze")
    bag = BAGS / "contact_compressor_separation_390hz"
    p = cli(str(bag), "--preset", "contact_compressor", "--json", "--out", str(d / "result"),
            "--report", str(d / "report"), "--fail-on", "DANGER")
    return p, d


def test_json_document(full_run):
    p, d = full_run
    assert p.returncode == 4, p.stderr  # --fail-on DANGER with a DANGER alarm
    assert "--fail-on DANGER: STATOR_RING_SEPARATION DANGER" in p.stderr
    assert "\r" not in p.stderr  # no progress bar when not on a terminal
    doc = json.loads(p.stdout)
    for key in ("preset", "alarms", "gap_min_m", "gap_max_m", "samples_in",
                "samples_processed", "samples_rejected", "samples_missing", "topics", "lost",
                "reinitialisations", "duration_s", "start_time_s"):
        assert key in doc, key
    assert doc["preset"] == "contact_compressor"
    assert doc["topics"] == {"axial": "/rotor/axial_displacement", "angle": None}
    assert doc["samples_in"] == 40000 == doc["samples_processed"] + doc["samples_rejected"]
    assert doc["lost"] == [] and doc["damaged"] is False
    assert doc["duration_s"] == pytest.approx(2.0)
    assert 0.0 <= doc["gap_min_m"] < doc["gap_max_m"] < 1e-3
    by_id = {a["alarm_id"]: a for a in doc["alarms"]}
    a = by_id["STATOR_RING_SEPARATION.DANGER"]
    assert a["kind"] == "STATOR_RING_SEPARATION" and a["level"] == "DANGER"
    assert 0.0 < a["onset"] < 0.5 and a["cleared"] is None and a["unit"] == "m"
    assert a["extreme"] == pytest.approx(doc["separation"]["max_m"])
    assert a["extreme"] > a["setpoint"]
    # the same numbers as the in-process analysis
    res, _ = analysed("contact_compressor_separation_390hz")
    assert doc["gap_max_m"] == res.gap_max_m
    assert [x["onset"] for x in doc["alarms"]] == [round(x.onset_s, 7) for x in res.alarms]


def test_result_bag_is_readable_by_rosbags_and_the_mcap_library(full_run):
    p, d = full_run
    doc = json.loads(p.stdout)
    from rosbags.highlevel import AnyReader

    from seal_monitor.bags import project_typestore

    counts: Counter[str] = Counter()
    alarm_ids = []
    gap_n = 0
    diag_levels = set()
    with AnyReader([d / "result"], default_typestore=project_typestore()) as r:
        for conn, _ts, raw in r.messages():
            counts[conn.topic] += 1
            msg = r.deserialize(raw, conn.msgtype)
            if conn.topic == "/seal/alarms":
                alarm_ids.append(msg.alarm_id)
            elif conn.topic == "/seal/gap":
                gap_n += len(msg.gap_m)
            elif conn.topic == "/diagnostics":
                diag_levels |= {int(s.level) for s in msg.status}
                assert {s.hardware_id for s in msg.status} == {"seal"}
    assert counts["/rotor/axial_displacement"] == 100 == counts["/seal/gap"]
    assert gap_n == doc["samples_in"]
    assert counts["/diagnostics"] == 1  # one per whole second of measurement time (0-2 s)
    assert counts["/seal/alarm_state"] >= 2
    assert sorted(alarm_ids) == sorted(a["alarm_id"] for a in doc["alarms"])
    assert diag_levels <= {0, 1, 2, 3}

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_file,) = (d / "result").glob("*.mcap")
    counts2: Counter[str] = Counter()
    with open(mcap_file, "rb") as f:
        for _s, ch, _m, dec in make_reader(f, decoder_factories=[DecoderFactory()]
                                           ).iter_decoded_messages():
            counts2[ch.topic] += 1
            if ch.topic == "/seal/alarm_state":
                assert dec.seal_id == "seal"
    assert counts2 == counts


def test_report_is_written(full_run):
    _p, d = full_run
    rep = d / "report"
    md = (rep / "report.md").read_text()
    for png in ("gap.png", "separation.png", "spectrum.png", "first_alarm.png"):
        data = (rep / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, png
        assert f"]({png})" in md
    assert "STATOR_RING_SEPARATION" in md and "| predicted gap |" in md
    assert "389.9 Hz" in md  # the dominant frequency (2450 rad/s), named


def test_text_summary_exit_0_and_fail_on_without_alarm():
    p = cli(str(BAGS / "contact_compressor_healthy"), "--preset", "contact_compressor",
            "--fail-on", "ALERT")
    assert p.returncode == 0, p.stderr
    assert "alarms: none" in p.stdout and "no angle (axial-only)" in p.stdout
    assert "\r" not in p.stderr


def test_progress_bar_only_on_a_terminal(monkeypatch):
    import argparse
    import io

    from seal_monitor.commands import analyze as cmd

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    out = Tty()
    monkeypatch.setattr(sys, "stderr", out)
    monkeypatch.setattr(sys, "stdout", io.StringIO())
    args = argparse.Namespace(
        bags=[str(BAGS / "contact_compressor_healthy")], preset="contact_compressor",
        seal_file="", axial_topic="rotor/axial_displacement", angle_topic=None,
        no_angle=False, json=False, out=None, force=False, report=None, fail_on=None,
        no_progress=False)
    assert cmd.run(args) == 0
    assert "\ranalyze [" in out.getvalue()
    out2 = Tty()
    monkeypatch.setattr(sys, "stderr", out2)
    args.no_progress = True
    assert cmd.run(args) == 0
    assert "\r" not in out2.getvalue()


# ------------------------------------------------------------------------------------------------
# bags written independently with rosbags
# ------------------------------------------------------------------------------------------------
def own_store():
    store = get_typestore(Stores.ROS2_JAZZY)
    text = (REPO / "msg" / "Waveform.msg").read_text()
    store.register(get_types_from_msg(text, WAVEFORM))
    return store


QOS = Qos(QosHistory.KEEP_LAST, 50, QosReliability.RELIABLE, QosDurability.VOLATILE, QT(0, 0),
          QT(0, 0), QosLiveliness.AUTOMATIC, QT(0, 0), False)


def separation_samples(n: int, fs: float = 20000.0) -> np.ndarray:
    t = np.arange(n) / fs
    return 120e-6 * np.minimum(t / 0.05, 1.0) * np.sin(2450.0 * t)


def write_rosbags_bag(path: Path, storage: str, *, compression: CompressionMode | None = None,
                      msgdef: bool = True, topic: str = "/rotor/axial_displacement",
                      n_blocks: int = 15, block: int = 400, blocks: range | None = None
                      ) -> np.ndarray:
    """A Waveform bag written with rosbags alone (no seal_monitor code); ``blocks`` writes
    only those of the ``n_blocks`` (a part of the recording)."""
    store = own_store()
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    z = separation_samples(n_blocks * block)
    writer = Writer(path, version=9, storage_plugin=plugin)
    if compression is not None:
        writer.set_compression(compression, CompressionFormat.ZSTD)
    t0 = 1_600_000_000 * 10**9
    cls = store.types[WAVEFORM]
    hdr = store.types["std_msgs/msg/Header"]
    tim = store.types["builtin_interfaces/msg/Time"]
    with writer:
        if msgdef:
            conn = writer.add_connection(topic, WAVEFORM, typestore=store,
                                         offered_qos_profiles=[QOS])
        else:
            conn = writer.add_connection(topic, WAVEFORM, msgdef="",
                                         rihs01=store.hash_rihs01(WAVEFORM))
        for i in blocks if blocks is not None else range(n_blocks):
            stamp = t0 + i * block * 50_000
            sec, ns = divmod(stamp, 10**9)
            msg = cls(header=hdr(stamp=tim(sec=sec, nanosec=ns), frame_id="probe"),
                      sample_rate_hz=20000.0, samples=z[i * block:(i + 1) * block])
            writer.write(conn, stamp + block * 50_000, store.serialize_cdr(msg, WAVEFORM))
    return z


@pytest.mark.parametrize("storage,compression,msgdef", [
    ("mcap", None, True),
    ("mcap", CompressionMode.STORAGE, True),
    ("mcap", None, False),
    ("sqlite3", None, True),
    ("sqlite3", CompressionMode.MESSAGE, True),
    ("sqlite3", CompressionMode.FILE, True),
    ("sqlite3", None, False),
])
def test_bag_written_by_rosbags_is_analysed(tmp_path, storage, compression, msgdef):
    z = write_rosbags_bag(tmp_path / "bag", storage, compression=compression, msgdef=msgdef)
    gaps: list[np.ndarray] = []
    res = analyze_bag(tmp_path / "bag", preset="contact_compressor",
                      on_output=lambda o: gaps.append(o.gap_m))
    assert res.samples_in == z.size == res.samples_processed
    assert res.topics == {"axial": "/rotor/axial_displacement", "angle": None}
    assert "STATOR_RING_SEPARATION" in res.alarm_kinds()
    # the same as the monitor fed directly with the same samples
    from seal_monitor.twin.monitor import MonitorConfig, SealMonitor, load_spec

    mon = SealMonitor(load_spec("contact_compressor"), MonitorConfig())
    direct = [o.gap_m for i in range(0, z.size, 400)
              for o in mon.push_axial(1.6e9 + i / 20000.0, 20000.0, z[i:i + 400])]
    direct += [o.gap_m for o in mon.flush()]
    np.testing.assert_array_equal(np.concatenate(gaps), np.concatenate(direct))


def test_several_bags_are_merged_in_time_order(tmp_path):
    z = write_rosbags_bag(tmp_path / "whole", "mcap")
    write_rosbags_bag(tmp_path / "late", "sqlite3", blocks=range(8, 15))
    write_rosbags_bag(tmp_path / "early", "mcap", blocks=range(0, 8))
    whole: list[np.ndarray] = []
    parts: list[np.ndarray] = []
    analyze_bag(tmp_path / "whole", preset="contact_compressor",
                on_output=lambda o: whole.append(o.gap_m))
    res = analyze_bag([tmp_path / "late", tmp_path / "early"], preset="contact_compressor",
                      on_output=lambda o: parts.append(o.gap_m))
    assert res.samples_in == z.size and res.samples_missing == 0 and len(res.bags) == 2
    np.testing.assert_array_equal(np.concatenate(parts), np.concatenate(whole))


def test_namespaced_topics_and_topic_options(tmp_path):
    write_rosbags_bag(tmp_path / "ns", "mcap", topic="/pump1/rotor/axial_displacement")
    res = analyze_bag(tmp_path / "ns", preset="contact_compressor")
    assert res.topics["axial"] == "/pump1/rotor/axial_displacement"
    write_rosbags_bag(tmp_path / "other", "mcap", topic="/probe/z")
    p = cli(str(tmp_path / "other"), "--preset", "contact_compressor")
    assert_clean_failure(p, 1, "rotor/axial_displacement is not in", "/probe/z",
                         "--axial-topic")
    p = cli(str(tmp_path / "other"), "--preset", "contact_compressor", "--axial-topic",
            "/probe/z", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["topics"]["axial"] == "/probe/z"
    p = cli(str(tmp_path / "other"), "--preset", "contact_compressor", "--axial-topic",
            "/probe/z", "--angle-topic", "/probe/tilt")
    assert_clean_failure(p, 1, "/probe/tilt")


# ------------------------------------------------------------------------------------------------
# bags that cannot be analysed
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(p.name for p in REAL_BAGS.iterdir() if p.is_dir())
                         if REAL_BAGS.is_dir() else [])
def test_real_rosbag2_recordings_are_listed_and_refused(name):
    p = cli(str(REAL_BAGS / name))
    assert_clean_failure(p, 1, "holds no seal_monitor_msgs/msg/Waveform topic", "it holds:")
    with open(REAL_BAGS / name / "metadata.yaml") as f:
        meta = yaml.safe_load(f)["rosbag2_bagfile_information"]
    for t in meta["topics_with_message_count"]:
        assert t["topic_metadata"]["name"] in p.stderr


def test_bag_without_the_topics(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(tmp_path / "strings", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        msg = store.types["std_msgs/msg/String"](data="hello")
        w.write(c, 10**9, store.serialize_cdr(msg, "std_msgs/msg/String"))
    p = cli(str(tmp_path / "strings"))
    assert_clean_failure(p, 1, "holds no seal_monitor_msgs/msg/Waveform topic",
                         "/chatter (std_msgs/msg/String, 1 msgs)")


def test_other_message_type_on_the_topic(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    own = own_store()
    with Writer(tmp_path / "typed", version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c = w.add_connection("/rotor/axial_displacement", "std_msgs/msg/Float64MultiArray",
                             typestore=store)
        c2 = w.add_connection("/rotor/angle", WAVEFORM, typestore=own)
        arr = store.types["std_msgs/msg/Float64MultiArray"](
            layout=store.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
            data=np.zeros(4))
        w.write(c, 10**9, store.serialize_cdr(arr, "std_msgs/msg/Float64MultiArray"))
        del c2
    p = cli(str(tmp_path / "typed"))
    assert_clean_failure(p, 1, "/rotor/axial_displacement",
                         "carries std_msgs/msg/Float64MultiArray, not "
                         "seal_monitor_msgs/msg/Waveform")


def test_not_a_bag_and_missing_path(tmp_path):
    (tmp_path / "notes.txt").write_text("not a bag\n")
    assert_clean_failure(cli(str(tmp_path / "notes.txt")), 1, "is not a bag")
    assert_clean_failure(cli(str(tmp_path / "nowhere")), 1, "not found")
    (tmp_path / "empty").mkdir()
    assert_clean_failure(cli(str(tmp_path / "empty")), 1)


def test_usage_errors_exit_2(tmp_path):
    bag = str(BAGS / "contact_compressor_healthy")
    assert_clean_failure(cli(bag, "--preset", "no_such_seal"), 2, "unknown preset")
    bad = tmp_path / "seal.yaml"
    bad.write_text("name: x\nmodel: three_mass\n")
    assert_clean_failure(cli(bag, "--seal-file", str(bad)), 2, "invalid seal")
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    assert_clean_failure(cli(bag, "--preset", "contact_compressor", "--out", str(out)), 2,
                         "--force")


@pytest.fixture(scope="module")
def two_chunk_bag(tmp_path_factory):
    """A contact-seal separation bag of 3.5 s with both channels: two mcap chunks (rosbags
    closes a chunk at 1 MiB), so a cut file keeps a readable first chunk."""
    from seal_monitor.bags import write_scenario_bag
    from seal_monitor.bags.scenario import Scenario

    sc = Scenario.from_dict({"duration_s": 3.5, "axial": [{"freq_hz": 389.93,
                                                            "amplitude_m": 120e-6}],
                             "noise_axial_m": 5e-8, "noise_angle_rad": 1e-6, "ramp_s": 0.1})
    path = tmp_path_factory.mktemp("long") / "bag"
    write_scenario_bag(path, sc)
    return path


@pytest.mark.parametrize("name", ["two_chunk_mcap", "contact_compressor_healthy"])
def test_truncated_bag_is_analysed_as_far_as_readable(tmp_path, name, two_chunk_bag):
    src = two_chunk_bag if name == "two_chunk_mcap" else BAGS / name
    total = 70000 * 2 if name == "two_chunk_mcap" else 40000
    dst = tmp_path / "cut"
    shutil.copytree(src, dst)
    (f,) = [p for p in dst.iterdir() if p.suffix in (".mcap", ".db3")]
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * (0.95 if f.suffix == ".mcap" else 0.6))])
    p = cli(str(dst), "--preset", "contact_compressor", "--json")
    assert_clean_failure(p, 3, "the bag is damaged; the readable part was analysed",
                         "could not be read")
    doc = json.loads(p.stdout)
    assert doc["damaged"] and doc["lost"]
    assert 0 < doc["samples_in"] < total
    assert doc["samples_in"] == doc["samples_processed"] + doc["samples_rejected"]
    assert any(x["file"] == f.name for x in doc["lost"])
    if name == "two_chunk_mcap":
        assert "STATOR_RING_SEPARATION" in doc["alarm_kinds"]  # found in the readable part


# ------------------------------------------------------------------------------------------------
# bounded memory
# ------------------------------------------------------------------------------------------------
def test_envelope_stays_bounded_and_keeps_extremes():
    acc = _EnvelopeAcc(bin_s=0.01, max_bins=64)
    rng = np.random.default_rng(1)
    allv = []
    for k in range(2000):  # 40 s of 20 ms blocks at 1 kHz
        t = k * 0.02 + np.arange(20) / 1000.0
        v = rng.normal(size=20)
        allv.append(v)
        acc.add(t, v)
    env = acc.result()
    assert env.t_s.size <= 64 and env.bin_s > 0.01
    allv = np.concatenate(allv)
    assert env.vmin.min() == allv.min() and env.vmax.max() == allv.max()
    assert np.average(env.vmean, weights=np.diff(np.r_[env.t_s, 40.0])) == pytest.approx(
        allv.mean(), abs=0.05)
