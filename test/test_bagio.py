"""Tests of seal_monitor.bagio and the ``simulate`` command: writing, reading, damaged bags."""

from __future__ import annotations

import argparse
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime as QT
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from seal_monitor import bags
from seal_monitor import bags as bagio
from seal_monitor.bags import (
    ALARM_STATE,
    DIAGNOSTIC_ARRAY,
    GAP_PREDICTION,
    SEAL_ALARM,
    WAVEFORM,
    BagCorrupt,
    BagError,
    BagExists,
    BagNotFound,
    BagSource,
    BagTopicMissing,
    BagTypeMismatch,
    BagUnsupported,
    QosProfile,
    ResultBagWriter,
    qualify_topic,
    read_recorded_qos,
    read_scenario,
    storage_rosbags,
    storage_sqlite,
    write_scenario_bag,
)
from seal_monitor.bags import types as bag_types
from seal_monitor.bags import write as bag_write
from seal_monitor.bags.scenario import Scenario, generate_blocks, generate_samples
from seal_monitor.commands import simulate

REAL_BAGS = Path(__file__).resolve().parents[2] / "shared" / "real-bags"
MSG_DIR = Path(__file__).resolve().parents[1] / "msg"


def small(**changes) -> Scenario:
    base = dict(
        duration_s=1.0,
        axial=[{"freq_hz": 120.0, "amplitude_m": 5e-5}],
        angular=[{"freq_hz": 120.0, "amplitude_rad": 1e-4, "phase_rad": 0.5}],
        noise_axial_m=1e-7,
        noise_angle_rad=1e-6,
        seed=3,
    )
    base.update(changes)
    return Scenario(**base)


def expected_channels(sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    blocks = list(generate_blocks(sc))
    return np.concatenate([b.z0_m for b in blocks]), np.concatenate([b.a0_rad for b in blocks])


def read_channels(path, **kw) -> dict[str, list[bagio.BagMessage]]:
    out: dict[str, list] = {}
    with BagSource(path) as src:
        for m in src.messages(msgtype="Waveform", **kw):
            out.setdefault(m.topic, []).append(m)
    return out


def concat(msgs) -> np.ndarray:
    return np.concatenate([m.msg.samples for m in msgs])


def own_typestore():
    """A typestore made in the test from the .msg files, independently of bagio."""
    store = get_typestore(Stores.ROS2_JAZZY)
    text = (MSG_DIR / "Waveform.msg").read_text()
    store.register(get_types_from_msg(text, "seal_monitor_msgs/msg/Waveform"))
    return store


def waveform(store, stamp_ns, samples, frame="probe", rate=20000.0, msgtype=WAVEFORM):
    cls = store.types[msgtype]
    hdr = store.types["std_msgs/msg/Header"]
    tim = store.types["builtin_interfaces/msg/Time"]
    sec, nsec = divmod(stamp_ns, 10**9)
    return cls(
        header=hdr(stamp=tim(sec=sec, nanosec=nsec), frame_id=frame),
        sample_rate_hz=rate,
        samples=np.asarray(samples, dtype=np.float64),
    )


QOS = Qos(
    QosHistory.KEEP_LAST,
    7,
    QosReliability.BEST_EFFORT,
    QosDurability.VOLATILE,
    QT(0, 0),
    QT(0, 0),
    QosLiveliness.AUTOMATIC,
    QT(0, 0),
    False,
)


def write_foreign_bag(path, storage, *, compression=None, msgdef=True, n=20, t0=10**18, topic="/x"):
    """A bag written with rosbags alone (no bagio), holding n Waveform blocks of 10 samples."""
    store = own_typestore()
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Writer(path, version=9, storage_plugin=plugin)
    if compression:
        writer.set_compression(compression, CompressionFormat.ZSTD)
    with writer:
        if msgdef:
            conn = writer.add_connection(
                topic, WAVEFORM, typestore=store, offered_qos_profiles=[QOS]
            )
        else:
            conn = writer.add_connection(
                topic, WAVEFORM, msgdef="", rihs01=store.hash_rihs01(WAVEFORM)
            )
        for i in range(n):
            msg = waveform(store, t0 + i * 10**6, np.arange(10) + 10.0 * i, frame=f"f{i}")
            writer.write(conn, t0 + i * 10**6 + 500, store.serialize_cdr(msg, WAVEFORM))
    return [np.arange(10) + 10.0 * i for i in range(n)]


# ------------------------------------------------------------------------------------------------
# types and names
# ------------------------------------------------------------------------------------------------
def test_typestore_holds_project_and_standard_types():
    store = bagio.make_typestore()
    for name in (WAVEFORM, GAP_PREDICTION, SEAL_ALARM, ALARM_STATE, DIAGNOSTIC_ARRAY, bagio.CLOCK):
        assert name in store.types
    assert store.types[SEAL_ALARM].DANGER == 2
    assert bagio.find_msg_dir() == MSG_DIR
    # RIHS01 hash as rosidl computes it from the same definition
    assert store.hash_rihs01(WAVEFORM) == own_typestore().hash_rihs01(WAVEFORM)


def test_msg_dir_missing_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setattr(bag_types, "__file__", str(tmp_path / "x" / "bagio.py"))
    monkeypatch.setattr(bag_types.sys, "prefix", str(tmp_path))
    with pytest.raises(bagio.MessageDefinitionsNotFound, match="cannot find the seal_monitor_msgs"):
        bagio.find_msg_dir()
    (tmp_path / "share" / "seal_monitor_msgs" / "msg").mkdir(parents=True)
    shutil.copy(MSG_DIR / "Waveform.msg", tmp_path / "share" / "seal_monitor_msgs" / "msg")
    assert bagio.find_msg_dir() == tmp_path / "share" / "seal_monitor_msgs" / "msg"


def test_qualify_topic():
    assert qualify_topic("rotor/angle") == "/rotor/angle"
    assert qualify_topic("rotor/angle", "pump1") == "/pump1/rotor/angle"
    assert qualify_topic("rotor/angle", "/plant/pump1/") == "/plant/pump1/rotor/angle"
    assert qualify_topic("/abs/x", "ns") == "/abs/x"
    for bad in ("", "rotor angle", "rotor//angle", "1rotor", "rotor/"):
        with pytest.raises(ValueError):
            qualify_topic(bad)


# ------------------------------------------------------------------------------------------------
# write + read round trips
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "storage, compression, mode",
    [
        ("mcap", "zstd", None),
        ("mcap", None, None),
        ("sqlite3", "zstd", None),
        ("sqlite3", None, None),
        ("mcap", "zstd", "file"),
        ("mcap", "zstd", "message"),
        ("sqlite3", "zstd", "file"),
    ],
)
def test_round_trip_samples_identical(tmp_path, storage, compression, mode):
    sc = small()
    path = tmp_path / "bag"
    res = write_scenario_bag(
        path, sc, storage=storage, compression=compression, compression_mode=mode, namespace="pump1"
    )
    assert res.messages == 2 * sc.n_blocks
    assert res.topics == ("/pump1/rotor/axial_displacement", "/pump1/rotor/angle")
    chans = read_channels(path)
    z, a = expected_channels(sc)
    axial = chans["/pump1/rotor/axial_displacement"]
    angle = chans["/pump1/rotor/angle"]
    assert np.array_equal(concat(axial), z)
    assert np.array_equal(concat(angle), a)
    first = 0
    for m in axial:
        n = len(m.msg.samples)
        assert bagio.stamp_to_ns(m.msg.header.stamp) == sc.sample_time_ns(first)
        assert m.log_time_ns == sc.sample_time_ns(first + n - 1) + 500_000
        assert m.msg.header.frame_id == "axial_probe"
        assert m.msg.sample_rate_hz == 20000.0
        assert m.msg.samples.dtype == np.float64
        first += n
    assert {m.msg.header.frame_id for m in angle} == {"angle_probe"}
    assert read_scenario(path) == sc


def test_messages_are_merged_in_receive_time_order(tmp_path):
    sc = small()
    write_scenario_bag(tmp_path / "a", sc)
    write_scenario_bag(tmp_path / "b", sc.replace(t0_s=sc.t0_s + 0.01), namespace="other")
    with BagSource([tmp_path / "a", tmp_path / "b"]) as src:
        times = [m.log_time_ns for m in src.messages()]
        assert len(times) == 4 * sc.n_blocks
        assert times == sorted(times)
        assert len(src.topics) == 4
        assert src.scenario() == sc


def test_mcap_bag_is_readable_by_the_mcap_library_with_crcs(tmp_path):
    sc = small()
    write_scenario_bag(tmp_path / "bag", sc)
    mcap_file = tmp_path / "bag" / "bag.mcap"
    with mcap_file.open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
        samples = [
            np.asarray(d.samples)
            for _s, ch, _m, d in reader.iter_decoded_messages()
            if ch.topic == "/rotor/axial_displacement"
        ]
    with mcap_file.open("rb") as f:
        from mcap.records import Chunk
        from mcap.stream_reader import StreamReader

        crcs = [
            r.uncompressed_crc
            for r in StreamReader(f, emit_chunks=True).records
            if isinstance(r, Chunk)
        ]
    assert crcs and all(crcs)
    assert np.array_equal(np.concatenate(samples), expected_channels(sc)[0])
    # and by rosbags' own high-level reader
    with AnyReader([tmp_path / "bag"]) as reader:
        assert sum(1 for _ in reader.messages()) == 2 * sc.n_blocks


def test_scenario_metadata_in_metadata_yaml_and_inside_the_storage_file(tmp_path):
    sc = small(description="healthy n370")
    for storage in ("mcap", "sqlite3"):
        path = tmp_path / storage
        write_scenario_bag(path, sc, storage=storage)
        meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert meta["version"] == 9
        assert Scenario.from_json(meta["custom_data"][bagio.SCENARIO_KEY]) == sc
        # a storage file on its own (metadata.yaml lost) still tells its scenario
        single = next(path.glob("*.mcap" if storage == "mcap" else "*.db3"))
        assert read_scenario(single) == sc
        with BagSource(single) as src:
            assert (
                len(concat(list(src.messages(topics=["rotor/axial_displacement"])))) == sc.n_samples
            )
    if REAL_BAGS.is_dir():  # a bag not made by simulate has no scenario
        assert read_scenario(REAL_BAGS / "mcap-talker") is None


def test_recorded_qos(tmp_path):
    write_scenario_bag(tmp_path / "bag", small(), qos_depth=42)
    with BagSource(tmp_path / "bag") as src:
        info = src.topics["/rotor/angle"]
        (qos,) = read_recorded_qos(info)
        assert qos.reliability == "reliable" and qos.depth == 42 and qos.durability == "volatile"
        assert qos.history == "keep_last"
    with AnyReader([tmp_path / "bag"]) as reader:
        (q2,) = read_recorded_qos(reader.connections[0])
    assert q2 == qos
    assert QosProfile.from_rosbags(qos.to_rosbags()) == qos


def test_output_exists_and_overwrite(tmp_path):
    sc = small()
    path = tmp_path / "bag"
    write_scenario_bag(path, sc)
    with pytest.raises(BagExists, match="exists already"):
        write_scenario_bag(path, sc)
    write_scenario_bag(path, sc.replace(seed=9), overwrite=True, storage="sqlite3")
    assert read_scenario(path).seed == 9
    assert not list(path.glob("*.mcap"))
    other = tmp_path / "notabag"
    other.mkdir()
    (other / "important.txt").write_text("keep me")
    with pytest.raises(BagExists, match="not a bag"):
        write_scenario_bag(other, sc, overwrite=True)
    assert (other / "important.txt").exists()
    # nested output folders are created
    write_scenario_bag(tmp_path / "a" / "b" / "bag", sc)


def test_failed_write_leaves_nothing_behind(tmp_path, monkeypatch):
    def boom(_scenario):
        yield from ()
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(bag_write, "generate_blocks", boom)
    with pytest.raises(bagio.BagWriteError, match="disk on fire"):
        write_scenario_bag(tmp_path / "bag", small())
    assert list(tmp_path.iterdir()) == []


def test_write_argument_errors(tmp_path):
    sc = small()
    with pytest.raises(ValueError, match="storage"):
        write_scenario_bag(tmp_path / "x", sc, storage="rosbag")
    with pytest.raises(ValueError, match="compression"):
        write_scenario_bag(tmp_path / "x", sc, compression="lz4")
    with pytest.raises(ValueError, match="mcap"):
        write_scenario_bag(tmp_path / "x", sc, storage="sqlite3", compression_mode="storage")
    with pytest.raises(ValueError, match="invalid topic"):
        write_scenario_bag(tmp_path / "x", sc, namespace="bad ns")
    with pytest.raises(ValueError, match="channel"):
        write_scenario_bag(tmp_path / "x", sc, topics={"pressure": "p"})
    assert not (tmp_path / "x").exists()


def test_axial_only_bag(tmp_path):
    write_scenario_bag(tmp_path / "bag", small(), topics={"angle": None})
    with BagSource(tmp_path / "bag") as src:
        assert src.waveform_topics() == ["/rotor/axial_displacement"]


# ------------------------------------------------------------------------------------------------
# bags written by others
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "storage, compression",
    [
        ("mcap", None),
        ("mcap", CompressionMode.STORAGE),
        ("mcap", CompressionMode.FILE),
        ("sqlite3", None),
        ("sqlite3", CompressionMode.MESSAGE),
        ("sqlite3", CompressionMode.FILE),
    ],
)
def test_bag_written_by_rosbags_directly_is_read(tmp_path, storage, compression):
    blocks = write_foreign_bag(tmp_path / "bag", storage, compression=compression)
    with BagSource(tmp_path / "bag") as src:
        info = src.topics["/x"]
        assert info.msgtype == WAVEFORM and info.count == 20 and info.has_definition
        assert read_recorded_qos(info)[0].reliability == "best_effort"
        msgs = list(src.messages(msgtype="Waveform"))
    assert [m.msg.header.frame_id for m in msgs] == [f"f{i}" for i in range(20)]
    assert np.array_equal(concat(msgs), np.concatenate(blocks))


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_bag_without_stored_definitions_is_decoded_with_the_projects(tmp_path, storage):
    blocks = write_foreign_bag(tmp_path / "bag", storage, msgdef=False)
    with BagSource(tmp_path / "bag") as src:
        assert not src.topics["/x"].has_definition
        assert "no stored definition" in src.describe().format()
        msgs = list(src.messages(msgtype="Waveform"))
    assert np.array_equal(concat(msgs), np.concatenate(blocks))


def make_humble_sqlite3_bag(path: Path) -> list[np.ndarray]:
    """A sqlite3 bag as Humble's rosbag2 wrote it: schema 3, metadata v5, no definitions."""
    blocks = write_foreign_bag(path, "sqlite3")
    db = path / f"{path.name}.db3"
    con = sqlite3.connect(db)
    con.executescript(
        """
        DROP TABLE message_definitions;
        UPDATE schema SET schema_version = 3, ros_distro = 'humble';
        CREATE TABLE topics2(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
          serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
        INSERT INTO topics2 SELECT id, name, type, serialization_format, offered_qos_profiles
          FROM topics;
        DROP TABLE topics;
        ALTER TABLE topics2 RENAME TO topics;
        """
    )
    con.commit()
    con.close()
    meta_path = path / "metadata.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    info = meta["rosbag2_bagfile_information"]
    info["version"] = 5
    for key in ("custom_data", "ros_distro"):
        info.pop(key, None)
    for t in info["topics_with_message_count"]:
        t["topic_metadata"].pop("type_description_hash", None)
        t["topic_metadata"]["offered_qos_profiles"] = ""
    meta_path.write_text(yaml.safe_dump(meta))
    return blocks


def test_humble_era_sqlite3_bag_without_definitions(tmp_path):
    blocks = make_humble_sqlite3_bag(tmp_path / "humble")
    with BagSource(tmp_path / "humble") as src:
        assert src.bags[0].metadata_version == 5
        assert not src.topics["/x"].has_definition
        msgs = list(src.messages(topics=["x"], msgtype=WAVEFORM))
    assert np.array_equal(concat(msgs), np.concatenate(blocks))


def test_split_bag_of_several_files(tmp_path):
    parts = []
    for i in range(3):
        parts.append(write_foreign_bag(tmp_path / f"part{i}", "mcap", n=10, t0=10**18 + i * 10**8))
    split = tmp_path / "split"
    split.mkdir()
    files = []
    for i in range(3):
        src_file = tmp_path / f"part{i}" / f"part{i}.mcap"
        shutil.copy(src_file, split / f"split_{i}.mcap")
        files.append(f"split_{i}.mcap")
    meta = yaml.safe_load((tmp_path / "part0" / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    info["relative_file_paths"] = files
    info["message_count"] = 30
    info["duration"] = {"nanoseconds": 2 * 10**8 + 9 * 10**6}
    info["topics_with_message_count"][0]["message_count"] = 30
    info["files"] = [
        {
            "path": f,
            "starting_time": {"nanoseconds_since_epoch": 10**18 + i * 10**8},
            "duration": {"nanoseconds": 9 * 10**6},
            "message_count": 10,
        }
        for i, f in enumerate(files)
    ]
    (split / "metadata.yaml").write_text(yaml.safe_dump(meta))
    with BagSource(split) as src:
        assert src.topics["/x"].count == 30
        assert len(src.bags[0].files) == 3
        msgs = list(src.messages(msgtype="Waveform"))
    assert np.array_equal(concat(msgs), np.concatenate([np.concatenate(p) for p in parts]))
    assert [m.log_time_ns for m in msgs] == sorted(m.log_time_ns for m in msgs)


def test_ros1_bag_is_read(tmp_path):
    from rosbags.rosbag1 import Writer as Writer1

    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg((MSG_DIR / "Waveform.msg").read_text(), WAVEFORM))
    cls, hdr, tim = (
        store.types[n] for n in (WAVEFORM, "std_msgs/msg/Header", "builtin_interfaces/msg/Time")
    )
    path = tmp_path / "old.bag"
    with Writer1(path) as writer:
        conn = writer.add_connection("/rotor/axial_displacement", WAVEFORM, typestore=store)
        for i in range(5):
            msg = cls(
                header=hdr(seq=i, stamp=tim(sec=100 + i, nanosec=0), frame_id="p"),
                sample_rate_hz=1e3,
                samples=np.arange(3.0) + i,
            )
            writer.write(conn, (100 + i) * 10**9, store.serialize_ros1(msg, WAVEFORM))
    with BagSource(path) as src:
        assert src.bags[0].storage == "ros1"
        msgs = list(src.messages(msgtype="Waveform"))
    assert [m.msg.header.stamp.sec for m in msgs] == [100, 101, 102, 103, 104]
    assert np.array_equal(msgs[4].msg.samples, [4.0, 5.0, 6.0])


def test_mcap_file_that_rosbags_refuses_is_read_with_the_mcap_library(tmp_path):
    """An mcap of another profile (rosbags: 'Profile is not ros2') from the mcap library."""
    from mcap.writer import Writer as McapWriter

    store = bagio.make_typestore()
    msgdef, _ = store.generate_msgdef(WAVEFORM, ros_version=2)
    path = tmp_path / "foreign.mcap"
    with path.open("wb") as f:
        w = McapWriter(f)
        w.start(profile="", library="test")
        sid = w.register_schema(WAVEFORM, "ros2msg", msgdef.encode())
        cid = w.register_channel("/rotor/axial_displacement", "cdr", sid)
        for i in range(5):
            raw = bytes(store.serialize_cdr(waveform(store, 10**9 * i, [float(i)] * 4), WAVEFORM))
            w.add_message(cid, log_time=10**9 * i + 1, data=raw, publish_time=10**9 * i)
        w.finish()
    with BagSource(path) as src:
        assert src.bags[0].readers == ("mcap",)
        assert "rosbags cannot open it" in src.describe().format()
        msgs = list(src.messages(msgtype="Waveform"))
    assert [float(m.msg.samples[0]) for m in msgs] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_falls_back_to_the_mcap_library_when_rosbags_yields_nothing(tmp_path, monkeypatch):
    sc = small()
    write_scenario_bag(tmp_path / "bag", sc)
    monkeypatch.setattr(storage_rosbags.Reader2, "messages", lambda self, *a, **k: iter(()))
    with BagSource(tmp_path / "bag") as src:
        msgs = list(src.messages(topics=["/rotor/axial_displacement"]))
        assert "rosbags yielded none" in src.describe().format()
    assert np.array_equal(concat(msgs), expected_channels(sc)[0])


# ------------------------------------------------------------------------------------------------
# real rosbag2 recordings (read-only)
# ------------------------------------------------------------------------------------------------
REAL = {
    "mcap-talker": {"/topic": 10, "/rosout": 10, "/parameter_events": 0},
    "sqlite3-talker": {"/topic": 10, "/rosout": 10, "/parameter_events": 0},
    "mcap-cdr_test": {"/test_topic": 3, "/array_topic": 4},
    "sqlite3-cdr_test": {"/test_topic": 3, "/array_topic": 4},
    "mcap-wbag": {n: None for n in ("AAA", "BBB", "CCC", "DDD", "EEE", "FFF", "GGG", "HHH")},
}


@pytest.mark.skipif(not REAL_BAGS.is_dir(), reason="shared/real-bags not present")
@pytest.mark.parametrize("name", sorted(REAL))
def test_real_bags_are_described_and_have_no_waveform_topics(name):
    with BagSource(REAL_BAGS / name) as src:
        desc = src.describe()
        topics = {t.name: t.count for t in desc.topics}
        assert set(topics) == set(REAL[name])
        for topic, count in REAL[name].items():
            if count is not None:
                assert topics[topic] == count
        assert desc.waveform_topics() == []
        assert "no seal_monitor_msgs/msg/Waveform topics" in desc.format()
        with pytest.raises(BagTopicMissing) as info:
            src.messages(msgtype="Waveform")
        text = str(info.value)
        assert "holds no seal_monitor_msgs/msg/Waveform topic" in text
        for topic in REAL[name]:
            assert topic in text and topic in info.value.available
        # every message of such a bag is still readable (rosbags alone yields none of the
        # talker bags' messages through its directory reader)
        n = sum(1 for _ in src.messages())
        assert n == desc.message_count
        assert n > 0


@pytest.mark.skipif(not REAL_BAGS.is_dir(), reason="shared/real-bags not present")
def test_real_talker_messages_are_decoded():
    with BagSource(REAL_BAGS / "mcap-talker") as src:
        texts = [m.msg.data for m in src.messages(topics=["/topic"])]
    assert len(texts) == 10 and texts[0] == "Hello, world! 0"


# ------------------------------------------------------------------------------------------------
# damaged bags
# ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def long_bags(tmp_path_factory):
    """10 s bags (several 1 MiB chunks): mcap zstd, mcap uncompressed, sqlite3."""
    root = tmp_path_factory.mktemp("long")
    sc = small(duration_s=10.0)
    out = {}
    for name, kw in {
        "zstd": {},
        "plain": {"compression": None},
        "sqlite3": {"storage": "sqlite3", "compression": None},
    }.items():
        write_scenario_bag(root / name, sc, **kw)
        out[name] = root / name
    return sc, out


def damaged_copy(src: Path, dst: Path, how: str) -> Path:
    shutil.copytree(src, dst)
    (file,) = [p for p in dst.iterdir() if p.suffix in (".mcap", ".db3")]
    data = bytearray(file.read_bytes())
    if how == "truncate":
        data = data[: len(data) // 2]
    elif file.suffix == ".db3":
        # SQLite keeps no checksums: bytes flipped inside a message's blob go unnoticed (see
        # docs/bags.md); damage to a page's structure is detected. Flip a page header.
        page = len(data) // 4096 // 2
        for i in range(page * 4096, page * 4096 + 16):
            data[i] ^= 0xFF
    else:
        mid = len(data) // 2
        for i in range(mid, mid + 64):
            data[i] ^= 0xFF
    file.write_bytes(bytes(data))
    return dst


def check_delivered_blocks_are_intact(sc: Scenario, msgs) -> None:
    """Every delivered block holds exactly the scenario's samples at its stamp (no garbage)."""
    for m in msgs:
        first = round((bagio.stamp_to_ns(m.msg.header.stamp) - sc.t0_ns) * sc.sample_rate_hz / 1e9)
        z, a = generate_samples(sc, first, first + len(m.msg.samples))
        want = z if m.topic.endswith("axial_displacement") else a
        assert np.array_equal(m.msg.samples, want)


@pytest.mark.parametrize("name", ["zstd", "plain", "sqlite3"])
def test_truncated_bag_gives_partial_data_then_bag_corrupt(tmp_path, long_bags, name):
    sc, bags = long_bags
    bag = damaged_copy(bags[name], tmp_path / "cut", "truncate")
    got = []
    with BagSource(bag) as src:
        with pytest.raises(BagCorrupt) as info:
            for m in src.messages(msgtype="Waveform"):
                got.append(m)
    err = info.value
    total = 2 * sc.n_blocks
    assert 0 < err.messages_read == len(got) < total
    assert err.last_good_ns == got[-1].log_time_ns
    assert err.lost and err.lost[0].end_ns is None  # lost to the end of the file
    assert err.expected_messages == total
    assert f"{total - len(got)} lost of {total}" in str(err)
    assert "truncated" in str(err) or "damaged or missing" in str(err)
    times = [m.log_time_ns for m in got]
    assert times == sorted(times)
    check_delivered_blocks_are_intact(sc, got)


@pytest.mark.parametrize("name", ["zstd", "plain", "sqlite3"])
def test_corrupt_chunk_is_skipped_and_reported(tmp_path, long_bags, name):
    sc, bags = long_bags
    bag = damaged_copy(bags[name], tmp_path / "flip", "corrupt")
    with BagSource(bag) as src:
        got = list(src.messages(msgtype="Waveform", on_corrupt="record"))
        err = src.corruption
    assert isinstance(err, BagCorrupt)
    total = 2 * sc.n_blocks
    assert 0 < err.messages_read == len(got) < total
    (lost,) = err.lost
    assert lost.start_ns is not None and lost.end_ns is not None and lost.messages
    assert len(got) + lost.messages == total
    # what follows the damaged part is still delivered
    assert got[-1].log_time_ns == sc.sample_time_ns(sc.n_samples - 1) + 500_000
    assert not any(lost.start_ns < m.log_time_ns < lost.end_ns for m in got)
    check_delivered_blocks_are_intact(sc, got)


def test_unreadable_bag_fails_at_open_with_bag_corrupt(tmp_path):
    bag = tmp_path / "bag"
    write_scenario_bag(bag, small())
    (bag / "bag.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 10)
    with pytest.raises(BagCorrupt, match="cannot read bag"):
        BagSource(bag).open()
    (bag / "bag.mcap").unlink()
    with pytest.raises(BagCorrupt, match="missing"):
        BagSource(bag).open()


def test_bag_without_metadata_yaml(tmp_path):
    sc = small()
    write_scenario_bag(tmp_path / "bag", sc)
    (tmp_path / "bag" / "metadata.yaml").unlink()
    with BagSource(tmp_path / "bag") as src:
        assert "no metadata.yaml" in src.describe().format()
        assert src.scenario() == sc  # from the metadata record inside the mcap file
        assert len(list(src.messages())) == 2 * sc.n_blocks


# ------------------------------------------------------------------------------------------------
# topic and type errors
# ------------------------------------------------------------------------------------------------
def test_missing_topic_lists_what_the_bag_holds(tmp_path):
    write_scenario_bag(tmp_path / "bag", small())
    with BagSource(tmp_path / "bag") as src:
        with pytest.raises(BagTopicMissing) as info:
            src.messages(topics=["/rotor/speed"])
    assert "/rotor/axial_displacement" in str(info.value)
    assert info.value.missing == ("/rotor/speed",)
    assert info.value.available["/rotor/angle"] == WAVEFORM


def test_relative_topic_names_resolve_and_ambiguity_is_reported(tmp_path):
    write_scenario_bag(tmp_path / "a", small(), namespace="pump1")
    write_scenario_bag(tmp_path / "b", small(), namespace="pump2")
    with BagSource(tmp_path / "a") as src:
        assert src.resolve_topic("rotor/angle") == "/pump1/rotor/angle"
        assert src.resolve_topic("/pump1/rotor/angle") == "/pump1/rotor/angle"
    with BagSource([tmp_path / "a", tmp_path / "b"]) as src:
        with pytest.raises(BagTopicMissing, match="ambiguous"):
            src.resolve_topic("rotor/angle")
        assert len(list(src.messages(topics=["/pump2/rotor/angle"]))) == small().n_blocks


def test_other_message_type_on_the_topic(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    path = tmp_path / "bag"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(
            "/rotor/axial_displacement", "std_msgs/msg/String", typestore=store
        )
        msg = store.types["std_msgs/msg/String"](data="hello")
        writer.write(conn, 1, store.serialize_cdr(msg, "std_msgs/msg/String"))
    with BagSource(path) as src:
        with pytest.raises(BagTypeMismatch) as info:
            src.messages(topics=["rotor/axial_displacement"], msgtype="Waveform")
        assert info.value.found == "std_msgs/msg/String"
        assert "carries std_msgs/msg/String, not seal_monitor_msgs/msg/Waveform" in str(info.value)
        with pytest.raises(BagTopicMissing, match="holds no seal_monitor_msgs/msg/Waveform"):
            src.messages(msgtype="Waveform")
        assert [m.msg.data for m in src.messages()] == ["hello"]


def test_waveform_with_another_definition_is_a_type_mismatch(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg("std_msgs/Header header\nfloat32[] data\n", WAVEFORM))
    path = tmp_path / "bag"
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection("/rotor/angle", WAVEFORM, typestore=store)
        msg = store.types[WAVEFORM](
            header=store.types["std_msgs/msg/Header"](
                stamp=store.types["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id=""
            ),
            data=np.zeros(3, np.float32),
        )
        writer.write(conn, 1, store.serialize_cdr(msg, WAVEFORM))
    with BagSource(path) as src:
        with pytest.raises(BagTypeMismatch, match="another definition"):
            src.messages(msgtype="Waveform")


def test_not_found_and_not_a_bag(tmp_path):
    with pytest.raises(BagNotFound, match="not found"):
        BagSource(tmp_path / "nope").open()
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(BagUnsupported, match="is not a bag"):
        BagSource(tmp_path / "notes.txt").open()
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagUnsupported, match="not a rosbag2 directory"):
        BagSource(tmp_path / "empty").open()
    for exc in (
        BagNotFound,
        BagUnsupported,
        BagCorrupt,
        BagTopicMissing,
        BagTypeMismatch,
        BagExists,
    ):
        assert issubclass(exc, BagError)


# ------------------------------------------------------------------------------------------------
# result bags
# ------------------------------------------------------------------------------------------------
def test_result_bag_writer_round_trip(tmp_path):
    sc = small()
    write_scenario_bag(tmp_path / "in", sc)
    out = tmp_path / "result"
    with BagSource(tmp_path / "in") as src, ResultBagWriter(out, custom_data={"k": "v"}) as w:
        copied = 0
        for m in src.messages(topics=["rotor/axial_displacement"]):
            w.write(m.topic, m)
            copied += 1
        w.write_waveform("/extra", 5 * 10**9, "p", 1000.0, [1.0, 2.0])
        w.write(
            "/seal/gap",
            {
                "header": {"stamp": 6 * 10**9, "frame_id": "axial_probe"},
                "seal_id": "s1",
                "gap_m": [3e-6, 2e-6],
                "gap_min_m": 2e-6,
                "interface_names": ["face", "springs"],
                "interface_contact": [True, False],
                "samples_rejected": 4,
            },
            msgtype="GapPrediction",
        )
        alarm = {
            "header": {"stamp": 7.5},
            "alarm_id": "LOW_GAP.DANGER",
            "kind": 2,
            "level": 2,
            "active": True,
            "onset": 7 * 10**9,
            "text": "gap low",
        }
        w.write("seal/alarms", alarm, msgtype="SealAlarm")
        w.write(
            "/seal/alarm_state",
            {
                "header": {"stamp": 8 * 10**9},
                "alarms": [alarm],
                "first_out_alarm_id": "LOW_GAP.DANGER",
            },
            msgtype=ALARM_STATE,
        )
        w.write(
            "/diagnostics",
            {
                "header": {"stamp": 9 * 10**9},
                "status": [
                    {
                        "level": b"\x01",
                        "name": "twin",
                        "message": "ok",
                        "values": [{"key": "a", "value": "1"}],
                    }
                ],
            },
            msgtype="DiagnosticArray",
        )
    with pytest.raises(ValueError, match="unknown field"):
        ResultBagWriter(tmp_path / "r2").write("/x", {"nope": 1}, msgtype="Waveform")

    # rosbags (with the definitions stored in the bag)
    with AnyReader([out]) as reader:
        got = {}
        for conn, ts, raw in reader.messages():
            got.setdefault(conn.topic, []).append((ts, reader.deserialize(raw, conn.msgtype)))
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    assert len(got["/rotor/axial_displacement"]) == copied
    gap = got["/seal/gap"][0][1]
    assert list(gap.gap_m) == [3e-6, 2e-6] and gap.samples_rejected == 4
    assert list(gap.interface_contact) == [True, False] and gap.interface_names == [
        "face",
        "springs",
    ]
    assert got["/seal/alarms"][0][0] == 7_500_000_000
    assert got["/seal/alarms"][0][1].onset.sec == 7
    assert got["/seal/alarm_state"][0][1].alarms[0].alarm_id == "LOW_GAP.DANGER"
    assert got["/diagnostics"][0][1].status[0].values[0].key == "a"
    assert qos["/seal/alarm_state"].durability == QosDurability.TRANSIENT_LOCAL
    assert qos["/seal/alarm_state"].depth == 1

    # the mcap library with the ROS 2 decoder (what Foxglove-like tools do)
    with next(out.glob("*.mcap")).open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        decoded = {ch.topic: d for _s, ch, _m, d in reader.iter_decoded_messages()}
    assert decoded["/seal/gap"].gap_min_m == 2e-6
    assert decoded["/seal/alarms"].alarm_id == "LOW_GAP.DANGER"
    assert list(decoded["/extra"].samples) == [1.0, 2.0]
    assert decoded["/seal/alarm_state"].alarms[0].text == "gap low"
    # and by BagSource
    with BagSource(out) as src:
        assert src.custom_data()["k"] == "v"
        assert src.topics["/seal/gap"].msgtype == GAP_PREDICTION


# ------------------------------------------------------------------------------------------------
# the simulate command
# ------------------------------------------------------------------------------------------------
def run_simulate(argv):
    parser = argparse.ArgumentParser(prog="seal-monitor simulate")
    simulate.add_arguments(parser)
    return simulate.run(parser.parse_args(argv))


def test_simulate_writes_a_bag_and_prints_one_line(tmp_path, capsys):
    out = tmp_path / "sim"
    rc = run_simulate(
        [
            str(out),
            "--axial",
            "120:50um",
            "--axial",
            "700:0.005mm:0.3",
            "--angle",
            "120:0.1mrad",
            "--speed-rpm",
            "9000",
            "--runout",
            "1:5um",
            "--runout-angle",
            "2:20urad",
            "--noise-m",
            "0.1um",
            "--noise-rad",
            "1e-6",
            "--drift-m-s",
            "1e-7",
            "--offset-m",
            "2um",
            "--offset-rad",
            "1e-5",
            "--ramp-s",
            "0.1",
            "--duration",
            "0.5",
            "--rate",
            "10kHz",
            "--block",
            "0.025",
            "--seed",
            "5",
            "--namespace",
            "pump1",
            "--save-scenario",
            str(tmp_path / "s.yaml"),
        ]
    )
    assert rc == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"wrote {out}")
    sc = read_scenario(out)
    assert sc.axial[0].amplitude_m == pytest.approx(50e-6)
    assert sc.axial[1].amplitude_m == pytest.approx(5e-6) and sc.axial[1].phase_rad == 0.3
    assert sc.angular[0].amplitude_rad == pytest.approx(1e-4)
    assert sc.runout_axial[0].order == 1 and sc.runout_angular[0].order == 2
    assert sc.sample_rate_hz == 10000.0 and sc.block_s == 0.025 and sc.seed == 5
    assert sc.offset_axial_m == pytest.approx(2e-6)
    with BagSource(out) as src:
        assert src.waveform_topics() == ["/pump1/rotor/angle", "/pump1/rotor/axial_displacement"]
    # a scenario file, with overrides, into sqlite3 uncompressed
    out2 = tmp_path / "sim2"
    rc = run_simulate(
        [
            str(out2),
            "--scenario",
            str(tmp_path / "s.yaml"),
            "--seed",
            "6",
            "--storage",
            "sqlite3",
            "--no-compression",
        ]
    )
    assert rc == 0
    assert read_scenario(out2) == sc.replace(seed=6)


@pytest.mark.parametrize(
    "argv, text",
    [
        (["--axial", "12000:1um"], "Nyquist"),
        (["--axial", "120"], "expected A:B[:PHASE]"),
        (["--axial", "120:5furlong"], "unknown unit"),
        (["--angle", "abc:1"], "cannot read"),
        (["--block", "5", "--duration", "1"], "longer than duration"),
        (["--rate", "0"], "sample_rate_hz must be > 0"),
        (["--seed", "x"], "--seed"),
        (["--runout", "1:5um"], "speed_rpm"),
        (["--namespace", "a b"], "invalid topic name"),
        (["--scenario", "/nonexistent/s.yaml"], "cannot read scenario file"),
    ],
)
def test_simulate_usage_errors_exit_2_without_traceback(tmp_path, capsys, argv, text):
    rc = run_simulate([str(tmp_path / "out"), "--duration", "0.1", *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert text in err and "Traceback" not in err
    assert err.startswith("seal-monitor simulate: error:")
    assert not (tmp_path / "out").exists()


def test_simulate_existing_output_and_force(tmp_path, capsys):
    out = tmp_path / "out"
    assert run_simulate([str(out), "--duration", "0.1"]) == 0
    assert run_simulate([str(out), "--duration", "0.1"]) == 2
    assert "--force" in capsys.readouterr().err
    assert run_simulate([str(out), "--duration", "0.2", "--force"]) == 0
    assert read_scenario(out).duration_s == 0.2


def test_simulate_other_failures_exit_1(tmp_path, capsys, monkeypatch):
    def broken(*_a, **_k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(bags, "write_scenario_bag", broken)
    assert run_simulate([str(tmp_path / "out"), "--duration", "0.1"]) == 1
    err = capsys.readouterr().err
    assert "No space left on device" in err and "Traceback" not in err


def test_simulate_through_the_cli():
    cli = pytest.importorskip("seal_monitor.cli")
    parser = cli.build_parser("simulate")
    args = parser.parse_args(["simulate", "/tmp/x", "--duration", "1"])
    assert args.func is simulate.run
    assert simulate.HELP.startswith("Write a rosbag2")


@pytest.mark.parametrize("block_s", [0.02, 0.05])  # 0.05 s: 8 kB rows in overflow pages
def test_sqlite_page_scan_recovers_every_row_of_an_intact_file(tmp_path, block_s):
    write_scenario_bag(
        tmp_path / "bag", small(block_s=block_s), storage="sqlite3", compression=None
    )
    db = tmp_path / "bag" / "bag.db3"
    con = sqlite3.connect(db)
    want = con.execute("SELECT id, topic_id, timestamp, data FROM messages ORDER BY id").fetchall()
    con.close()
    got = sorted(storage_sqlite.scan_message_rows(db.read_bytes()))
    assert got == [(r[0], r[1], r[2], bytes(r[3])) for r in want]


def test_cdr_with_trailing_slack_bytes_is_decoded(tmp_path):
    """rclpy's serialize_message can leave slack bytes; rosbags alone refuses them."""
    store = own_typestore()
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/w", WAVEFORM, typestore=store)
        raw = bytes(store.serialize_cdr(waveform(store, 5, []), WAVEFORM)) + b"\x00" * 8
        writer.write(conn, 5, raw)
    with BagSource(tmp_path / "bag") as src:
        (m,) = list(src.messages(msgtype="Waveform"))
    assert len(m.msg.samples) == 0 and m.msg.header.frame_id == "probe"


def test_single_zstd_compressed_mcap_file(tmp_path):
    sc = small()
    write_scenario_bag(tmp_path / "bag", sc, compression_mode="file")
    (single,) = (tmp_path / "bag").glob("*.mcap.zstd")
    with BagSource(single) as src:
        assert src.bags[0].compression == "zstd file"
        got = concat(list(src.messages(topics=["rotor/angle"])))
    assert np.array_equal(got, expected_channels(sc)[1])


def test_waveform_of_another_layout_with_trailing_bytes_is_refused(tmp_path):
    """issue 14: an mcap without definitions whose Waveform has another field layout (here a
    scale, a count and a fixed float64[400]) would decode as an empty 1 Hz block with 3.2 KB
    left over: refused, counted as lost with the reason, never accepted."""
    store = get_typestore(Stores.ROS2_JAZZY)
    other = ("std_msgs/Header header\nfloat64 scale\nuint32 flags\nfloat64[400] data\n")
    store.register(get_types_from_msg(other, WAVEFORM))
    cls = store.types[WAVEFORM]
    hdr, tim = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/w", WAVEFORM, msgdef="",
                                     rihs01=own_typestore().hash_rihs01(WAVEFORM))
        for i in range(3):
            msg = cls(header=hdr(stamp=tim(sec=i, nanosec=0), frame_id="probe"), scale=1.0,
                      flags=0, data=np.arange(400, dtype=np.float64))
            writer.write(conn, i * 10**9 + 5, bytes(store.serialize_cdr(msg, WAVEFORM)))
    with BagSource(tmp_path / "bag") as src:
        msgs = list(src.messages(msgtype="Waveform", on_corrupt="record"))
        err = src.corruption
    assert msgs == []
    assert err is not None and err.lost[0].messages == 3
    assert "3204 trailing bytes" in err.lost[0].reason
