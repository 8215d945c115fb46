"""Rough edges of the command line a new user hit (issue 18, section 4)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from seal_monitor import cli

BAGS = Path(__file__).resolve().parent.parent / "bags"


def test_an_unknown_option_prints_the_commands_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["analyze", str(BAGS / "n370_healthy"), "--bogus"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: seal-monitor analyze"), err
    assert "unrecognized arguments: --bogus" in err


def test_json_failure_prints_an_error_object(tmp_path, capsys):
    code = cli.main(["analyze", str(tmp_path / "no_such_bag"), "--json"])
    out = capsys.readouterr().out
    doc = json.loads(out)
    assert code == doc["exit_code"] == 1
    assert "no_such_bag" in doc["error"]


def test_existing_out_says_force_once(tmp_path, capsys):
    out = tmp_path / "result"
    out.mkdir()
    code = cli.main(["analyze", str(BAGS / "n370_healthy"), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("--force") == 1, err


def test_unwritable_report_folder_is_found_before_the_analysis(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    p = subprocess.run([sys.executable, "-m", "seal_monitor.cli", "analyze",
                        str(BAGS / "n370_healthy"), "--report", str(blocker / "report")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert "--report" in p.stderr and "cannot write there" in p.stderr
    assert "analysed in" not in p.stdout  # refused before the work, not after it


def test_written_bags_say_jazzy(tmp_path):
    """A result bag (and any bag the project writes) names its ROS distribution as rosbag2
    does, in metadata.yaml and in the storage file's own copy."""
    from mcap.reader import make_reader

    out = tmp_path / "result"
    assert cli.main(["analyze", str(BAGS / "n370_healthy"), "--out", str(out)]) == 0
    meta = (out / "metadata.yaml").read_text()
    assert "ros_distro: jazzy" in meta and "rosbags" not in meta.split("ros_distro:")[1][:20]
    (mcap_file,) = out.glob("*.mcap")
    with mcap_file.open("rb") as f:
        records = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert "ros_distro: jazzy" in records["rosbag2"]["serialized_metadata"]


def test_first_alarm_state_is_not_stamped_1970(tmp_path):
    """The snapshot published at start (nothing changed yet) carries the bag's start offline
    (the node's clock live), not 0."""
    from rosbags.highlevel import AnyReader

    from seal_monitor.bags import project_typestore

    out = tmp_path / "result"
    assert cli.main(["analyze", str(BAGS / "n370_healthy"), "--out", str(out)]) == 0
    with AnyReader([out], default_typestore=project_typestore()) as r:
        conns = [c for c in r.connections if c.topic.endswith("seal/alarm_state")]
        first = next(r.messages(connections=conns))
        msg = r.deserialize(first[2], conns[0].msgtype)
        start_ns = r.start_time
    stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    assert stamp_ns > 0
    assert abs(stamp_ns - start_ns) < 1_000_000_000
