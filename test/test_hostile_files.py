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

from seal_monitor.bags.scenario import Scenario
from seal_monitor.bags.write import write_scenario_bag
from seal_monitor.physics.presets import PRESET_DIR, PresetError, load_seal_file

CLI = [sys.executable, "-m", "seal_monitor.cli"]
#: Address space of a CLI run [bytes] (analyze runs within 1 GiB here).
MEMORY_LIMIT = 3 << 30
#: For the decompression bombs [bytes]: analyze runs in 1 GiB here; 1 GiB decompressed fails.
BOMB_MEMORY_LIMIT = 3 << 29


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


# -- 3. decompression bombs ------------------------------------------------------------------
def zeros_frame(size: int, *, content_size: bool = True) -> bytes:
    """A zstd frame of ``size`` zero bytes (1 GiB: 32 KB), compressed in 1 MiB steps; its
    header states the size or (``content_size`` false) not."""
    import zstandard

    cctx = zstandard.ZstdCompressor(level=1, write_content_size=content_size)
    obj = cctx.compressobj(size=size if content_size else -1)
    block = bytes(1 << 20)
    parts = [obj.compress(block) for _ in range(size >> 20)]
    return b"".join([*parts, obj.flush()])


def write_bomb_mcap(small_bag: Path, out: Path, frame: bytes, declared: int) -> Path:
    """An mcap of ``small_bag``'s messages in small zstd chunks, the second chunk's data
    replaced by ``frame`` and its declared uncompressed size by ``declared`` [bytes]."""
    from mcap import writer as mcap_writer
    from mcap.reader import make_reader

    src = next(small_bag.glob("*.mcap"))
    with src.open("rb") as f:
        items = list(make_reader(f).iter_messages())
    calls = [0]
    real_compress, real_chunk = mcap_writer.zstandard.compress, mcap_writer.Chunk

    def compress(data: bytes) -> bytes:
        calls[0] += 1
        return frame if calls[0] == 2 else real_compress(data)

    def chunk(**kw):
        if calls[0] == 2 and kw["data"] is frame:
            kw["uncompressed_size"] = declared
        return real_chunk(**kw)

    mcap_writer.zstandard.compress, mcap_writer.Chunk = compress, chunk
    try:
        with out.open("wb") as f:
            w = mcap_writer.Writer(f, chunk_size=12000,
                                   compression=mcap_writer.CompressionType.ZSTD)
            w.start(profile="ros2", library="test")
            schemas: dict[int, int] = {}
            channels: dict[int, int] = {}
            for schema, channel, msg in items:
                if schema.id not in schemas:
                    schemas[schema.id] = w.register_schema(schema.name, schema.encoding,
                                                           schema.data)
                if channel.id not in channels:
                    channels[channel.id] = w.register_channel(
                        channel.topic, channel.message_encoding, schemas[schema.id],
                        dict(channel.metadata))
                w.add_message(channels[channel.id], msg.log_time, msg.data, msg.publish_time)
            w.finish()
    finally:
        mcap_writer.zstandard.compress, mcap_writer.Chunk = real_compress, real_chunk
    assert calls[0] >= 4
    return out


@pytest.fixture(scope="module")
def gib_frame() -> bytes:
    return zeros_frame(1 << 30)


@pytest.mark.parametrize("variant", ["declares_4_GiB", "declares_1_MiB_holds_1_GiB"])
def test_decompression_bomb_chunk_is_reported_damaged_and_the_rest_analysed(
        variant, small_bag, tmp_path, gib_frame):
    if variant == "declares_4_GiB":
        # no size in the frame header: the mcap library allocates the declared size
        frame, declared = zeros_frame(1 << 20, content_size=False), 4 << 30
    else:
        frame, declared = gib_frame, 1 << 20
    bag = write_bomb_mcap(small_bag, tmp_path / "bomb.mcap", frame, declared)
    assert bag.stat().st_size < 200_000
    p = subprocess.run(
        [*CLI, "analyze", str(bag), "--preset", "nc63", "--no-angle", "--json"],
        capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (BOMB_MEMORY_LIMIT,) * 2))
    err = assert_one_line(p, 3, "damaged", "uncompressed")
    import json

    doc = json.loads(p.stdout)
    assert doc["damaged"] and doc["blocks"] > 0, doc
    assert any("uncompressed" in x["reason"] for x in doc["lost"]), doc["lost"]
    assert "MemoryError" not in err


def _read_bag_in_subprocess(path: Path) -> subprocess.CompletedProcess:
    code = (
        "import sys\n"
        "from seal_monitor.bags import BagSource, BagCorrupt\n"
        "with BagSource(sys.argv[1]) as src:\n"
        "    n = 0\n"
        "    try:\n"
        "        for _ in src.messages(): n += 1\n"
        "    except BagCorrupt as err:\n"
        "        print('LOST', err)\n"
        "    print('READ', n)\n"
    )
    return subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=60,
        stdin=subprocess.DEVNULL,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (BOMB_MEMORY_LIMIT,) * 2))


def test_per_message_zstd_bomb_is_a_lost_message(tmp_path, gib_frame):
    """A bag with per-message zstd whose one message holds 1 GiB of zeros (32 KB)."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    path = tmp_path / "msgbomb"
    w = Writer(path, version=9)
    w.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    with w:
        conn = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        for i in range(3):
            msg = ts.types["std_msgs/msg/String"](data=f"hello {i}")
            w.write(conn, 1000 + i, ts.serialize_cdr(msg, "std_msgs/msg/String"))
    # replace the second message's compressed bytes by the bomb (sqlite3 storage)
    import sqlite3

    db = next(path.glob("*.db3"))
    con = sqlite3.connect(db)
    con.execute("UPDATE messages SET data = ? WHERE timestamp = 1001", (gib_frame,))
    con.commit()
    con.close()
    p = _read_bag_in_subprocess(path)
    assert "Traceback" not in p.stderr, p.stderr[-2000:]
    assert "READ 2" in p.stdout and "message decompresses to more than" in p.stdout, p.stdout


def test_zstd_file_bomb_is_read_to_a_bound(tmp_path, small_bag, gib_frame):
    """A ``.mcap.zstd`` file of a real mcap followed by 1 GiB of zeros (33 KB)."""
    import zstandard

    mcap = next(small_bag.glob("*.mcap")).read_bytes()
    path = tmp_path / "bomb.mcap.zstd"
    path.write_bytes(zstandard.compress(mcap) + gib_frame)
    p = _read_bag_in_subprocess(path)
    assert "Traceback" not in p.stderr, p.stderr[-2000:]
    assert "READ 15" in p.stdout and "decompresses to more than" in p.stdout, p.stdout


# -- 4. one line instead of a traceback ------------------------------------------------------
def _nonutf8(tmp_path: Path) -> Path:
    path = tmp_path / "latin1.yaml"
    path.write_bytes(nc63_text().replace("graphite stator ring", "graphite \xe9 ring")
                     .encode("latin-1"))
    return path


def _deep(tmp_path: Path) -> Path:
    path = tmp_path / "deep.yaml"
    path.write_text("name: " + "[" * 20000 + "]" * 20000 + "\n")
    return path


def _restitution(tmp_path: Path) -> Path:
    path = tmp_path / "restitution.yaml"
    text = (PRESET_DIR / "contact_compressor.yaml").read_text()
    assert "  restitution: 0.3" in text
    path.write_text(text.replace("  restitution: 0.3", "  restitution: 5.0"))
    return path


@pytest.mark.parametrize(("make", "words"), [
    (_restitution, "face_contact.restitution"),
    (_nonutf8, "not UTF-8 text (byte 0xe9 at offset"),
    (_deep, "nested deeper than 64 levels"),
])
def test_bad_seal_files_give_one_line(make, words, tmp_path):
    path = make(tmp_path)
    p = cli("presets", "--check", str(path), timeout=30)
    err = assert_one_line(p, 1, words, str(path))
    assert len(err.strip().splitlines()) == 1, err
    with pytest.raises(PresetError, match=words.split(" (")[0].replace(".", r"\.")):
        load_seal_file(path)


@pytest.mark.ros
@pytest.mark.parametrize(("make", "words"), [
    (_nonutf8, "seal_file: cannot read"),
    (_deep, "nested deeper than 64 levels"),
])
def test_the_node_refuses_them_in_one_line(make, words, tmp_path):
    path = make(tmp_path)
    p = cli("node", "--ros-args", "-p", f"seal_file:={path}", timeout=60)
    err = assert_one_line(p, 2, "seal_monitor: cannot start:", words, str(path))
    assert len(err.strip().splitlines()) == 1, err


def test_non_utf8_metadata_is_named(small_bag, tmp_path):
    bag = bag_copy(small_bag, tmp_path)
    meta = bag / "metadata.yaml"
    meta.write_bytes(meta.read_bytes().replace(b"seal-monitor simulate", b"seal-monitor \xff"))
    p = cli("analyze", str(bag), "--preset", "nc63", "--no-angle", timeout=45)
    err = assert_one_line(p, 1, "metadata.yaml", "not UTF-8 text (byte 0xff at offset")
    assert "seal model" not in err


@pytest.mark.parametrize("where", ["yaml", "scenario_json"])
def test_deeply_nested_custom_data_is_ignored_and_the_waveforms_analysed(
        where, small_bag, tmp_path):
    bag = bag_copy(small_bag, tmp_path)
    if where == "yaml":
        set_custom_data(bag, "seal_monitor.generator: " + "[" * 20000 + "]" * 20000)
    else:
        set_custom_data(bag, "seal_monitor.scenario: '" + "[" * 20000 + "]" * 20000 + "'")
    p = cli("analyze", str(bag), "--preset", "nc63", "--no-angle", "--json", timeout=45)
    assert_one_line(p, 0)
    import json

    doc = json.loads(p.stdout)
    assert doc["blocks"] == 15 and not doc["damaged"], doc
    if where == "scenario_json":
        assert doc["scenario"] is None


# -- 5. a namespace that is not a ROS name ---------------------------------------------------
@pytest.mark.parametrize(("argv", "code"), [
    (["alarm", "ack", "--ns", "!!bad", "all", "--timeout", "1"], 1),
    (["watch", "--ns", "!!bad", "--timeout", "1", "--plain"], 2),
    (["watch", "--ns", "/ok", "--ns", "a//b/9x", "--timeout", "1", "--plain"], 2),
])
def test_bad_namespace_is_one_line(argv, code):
    p = cli(*argv, timeout=30)
    err = assert_one_line(p, code, "not a ROS namespace")
    assert len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("loader", ["plant", "fleet", "opcua"])
def test_configuration_files_refuse_alias_bombs_and_fifos(loader, tmp_path):
    """The plant file (node --seals), the fleet's seals file and the OPC UA configuration are
    read as the seal files are: no aliases, regular files only, bounded size."""
    from seal_monitor.fleet.errors import SealsFileError
    from seal_monitor.fleet.seals import load_seals
    from seal_monitor.opcua.config import load_config
    from seal_monitor.opcua.errors import ConfigError
    from seal_monitor.ros.errors import StartupError
    from seal_monitor.ros.plant import load_plant

    load, error = {"plant": (load_plant, StartupError), "fleet": (load_seals, SealsFileError),
                   "opcua": (load_config, ConfigError)}[loader]
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join(laughs()) + "\n")
    with pytest.raises(error, match="alias"):
        load(bomb)
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    with pytest.raises(error, match="FIFO"):
        load(fifo)
