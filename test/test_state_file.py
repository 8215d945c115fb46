"""The node's alarm state file and the alarm store, offline (issue 14): the default path per
namespace, the lock, a folder or a FIFO given as the state file, a lost state raised as an
alarm, every field checked on restore, the HMAC, and what a refused request echoes back."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from seal_monitor.ros.errors import StartupError
from seal_monitor.ros.state_file import (
    STATE_LOST_ID,
    AlarmStateFile,
    StateFileLock,
    resolve_state_file,
)
from seal_monitor.twin.alarms import AlarmKind, AlarmLevel, AlarmManager, StateFileError
from seal_monitor.twin.alarms import default_setpoints as _defaults

SEAL = "k1_de"
FS = 20000.0


class Log:
    """A logger standing in for the node's."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, m: str) -> None:
        self.lines.append(("info", m))

    def warning(self, m: str) -> None:
        self.lines.append(("warning", m))

    def error(self, m: str) -> None:
        self.lines.append(("error", m))


def tripped() -> AlarmManager:
    """A manager with a latched, unacknowledged DANGER (and a shelved ALERT)."""
    m = AlarmManager(SEAL, _defaults())
    t = 100.0 + np.arange(100) / FS
    g = np.ones(100)
    g[50:] = 0.1
    m.update(t, {AlarmKind.LOW_GAP: g})
    m.shelve("GAP_OPENING.ALERT", 600.0, 100.01, "op")
    assert "LOW_GAP.DANGER" in standing_ids(m)
    return m


def standing_ids(m: AlarmManager) -> set[str]:
    return {a.alarm_id for a in m.standing().alarms}


def node_store(path: str) -> tuple[AlarmManager, AlarmStateFile, Log]:
    m = AlarmManager(SEAL, _defaults())
    log = Log()
    return m, AlarmStateFile(path, m, log, owner="/train_a/seal_monitor"), log


# ------------------------------------------------------------------ item 2: path and lock
def test_default_path_includes_the_namespace(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_HOME", str(tmp_path))
    a = resolve_state_file("", SEAL, "/train_a")
    b = resolve_state_file("", SEAL, "/train_b")
    assert a != b
    assert a == str(tmp_path / "seal_monitor" / "train_a" / f"{SEAL}.json")
    assert resolve_state_file("", SEAL, "/") == str(tmp_path / "seal_monitor" / f"{SEAL}.json")
    assert resolve_state_file("none", SEAL, "/x") == ""


def test_second_holder_of_a_state_file_refuses_naming_the_first(tmp_path):
    path = str(tmp_path / "k1.json")
    first = StateFileLock(path, "/train_a/seal_monitor")
    try:
        # another process: flock is per open file, the lock must hold across processes
        code = textwrap.dedent(f"""
            from seal_monitor.ros.state_file import StateFileLock
            from seal_monitor.ros.errors import StartupError
            try:
                StateFileLock({path!r}, "/train_b/seal_monitor")
            except StartupError as exc:
                print(exc)
                raise SystemExit(3)
        """)
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 3, r
        assert f"pid {os.getpid()}" in r.stdout and "/train_a/seal_monitor" in r.stdout, r
        with pytest.raises(StartupError, match="in use by another node"):
            AlarmStateFile(path, AlarmManager(SEAL, _defaults()), Log())
    finally:
        first.release()
    m, store, _ = node_store(path)  # free again
    store.release()


# ------------------------------------------------------------------ item 3: a folder
def test_a_folder_as_state_file_is_never_renamed(tmp_path):
    folder = tmp_path / "states"
    folder.mkdir()
    (folder / "other_seal.json").write_text("theirs")
    for value in (f"{folder}/", str(folder)):
        path = resolve_state_file(value, SEAL, "/")
        assert path == str(folder / f"{SEAL}.json")
    # a folder sitting where the file should be: refused, not renamed
    blocker = tmp_path / "blocked.json"
    (blocker / "inside").mkdir(parents=True)
    m, store, _ = node_store(str(blocker))
    with pytest.raises(StartupError, match="not a regular file"):
        store.restore(1.0)
    store.release()
    assert (blocker / "inside").is_dir()
    assert not list(tmp_path.glob("blocked.json.bad-*"))
    assert (folder / "other_seal.json").read_text() == "theirs"


def test_a_foreign_file_is_not_touched(tmp_path):
    path = tmp_path / "notes.json"
    path.write_text('{"my": "data"}\n')
    m, store, _ = node_store(str(path))
    with pytest.raises(StartupError, match="not a seal_monitor state file"):
        store.restore(1.0)
    store.release()
    assert path.read_text() == '{"my": "data"}\n'
    assert not list(tmp_path.glob("notes.json.bad-*"))


# ------------------------------------------------------------------ item 4: a FIFO
def test_a_fifo_as_state_file_does_not_block(tmp_path):
    """Run in a child process: before the fix, open() on a FIFO waits for a writer forever."""
    fifo = tmp_path / "k1.json"
    os.mkfifo(fifo)
    code = textwrap.dedent(f"""
        from seal_monitor.twin.alarms import AlarmManager, StateFileError
        m = AlarmManager("k1_de")
        try:
            m.load_state({str(fifo)!r})
        except StateFileError as exc:
            print("refused:", exc)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0 and "refused:" in r.stdout and "FIFO" in r.stdout, r
    m, store, _ = node_store(str(fifo))
    with pytest.raises(StartupError, match="not a regular file"):
        store.restore(1.0)
    store.release()
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # left as it was


# ------------------------------------------------------------------ item 6: state lost
def test_a_corrupt_state_file_raises_an_alarm_until_acknowledged(tmp_path):
    path = tmp_path / "k1.json"
    m0, store0, _ = node_store(str(path))
    tripped_state = tripped().to_dict()
    m0.restore(tripped_state)
    assert store0.save()
    store0.release()
    path.write_bytes(path.read_bytes().replace(b'"latched": true', b'"latched": false', 1))
    m, store, log = node_store(str(path))
    events = store.restore(1.7e9)
    assert [e.alarm_id for e in events if e.event.name == "RAISED"] == [STATE_LOST_ID]
    st = {a.alarm_id: a for a in m.standing().alarms}
    assert STATE_LOST_ID in st and not st[STATE_LOST_ID].acknowledged
    assert "saved alarm state lost" in st[STATE_LOST_ID].text
    assert "checksum" in store.error or "HMAC" in store.error
    assert list(tmp_path.glob("k1.json.bad-*"))  # our own file, set aside
    assert any(lv == "error" and "not used" in msg for lv, msg in log.lines)
    assert m.now_s != m.now_s  # the notice did not move the time base (still NaN)
    # the notice survives a restart until acknowledged
    assert store.save()
    store.release()
    m2, store2, _ = node_store(str(path))
    store2.restore(1.7e9 + 5)
    assert STATE_LOST_ID in standing_ids(m2)
    assert m2.acknowledge("all", 1.7e9 + 6, "jo").success
    assert STATE_LOST_ID not in standing_ids(m2) and store2.error == ""
    store2.release()


# ------------------------------------------------------------------ item 7: fields, HMAC
def _legacy_file(path, data: dict) -> None:
    """A state file as the node wrote them before keys (sha256 only)."""
    import hashlib

    body = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    doc = {"sha256": hashlib.sha256(body.encode()).hexdigest(), "state": data}
    path.write_text(json.dumps(doc, sort_keys=True, indent=1) + "\n")


@pytest.mark.parametrize("edit", [
    lambda d: d["alarms"][-1].update(shelved_until_s=1e300),  # shelved "forever"
    lambda d: d["alarms"][-1].update(shelved_until_s=d["now_s"] + 86400.0 * 2),
    lambda d: d["alarms"][0].update(onset_s="inf"),
    lambda d: d["alarms"][0].update(text="x" * 100_000),
    lambda d: d.update(now_s="inf"),
    lambda d: d.update(version="7"),
    lambda d: d["alarms"].append(dict(d["alarms"][0])),  # the same alarm twice
])
def test_every_field_is_checked_on_restore(edit):
    data = tripped().to_dict()
    assert any(a["shelved"] for a in data["alarms"])
    data["alarms"].sort(key=lambda a: a["shelved"])
    edit(data)
    fresh = AlarmManager(SEAL, _defaults())
    with pytest.raises(StateFileError):
        fresh.restore(data)
    assert fresh.standing().alarms == ()


def test_hmac_key_file_and_an_edited_file(tmp_path):
    path = tmp_path / "k1.json"
    m0, store0, _ = node_store(str(path))
    m0.restore(tripped().to_dict())
    assert store0.save()
    store0.release()
    key = tmp_path / "k1.json.key"
    assert stat.S_IMODE(os.stat(key).st_mode) == 0o600
    doc = json.loads(path.read_text())
    assert doc["format"] == "seal_monitor.alarm_state" and len(doc["hmac_sha256"]) == 64
    # a consistent edit (sha256 recomputed) is still detected: the HMAC needs the key
    data = doc["state"]
    data["alarms"] = [a for a in data["alarms"] if a["alarm_id"] != "LOW_GAP.DANGER"]
    _legacy_file(path, data)  # no HMAC at all, although a key exists
    m, store, _ = node_store(str(path))
    store.restore(1.0)
    assert STATE_LOST_ID in standing_ids(m) and "no HMAC" in store.error
    store.release()
    _legacy_file(path, data)
    doc = json.loads(path.read_text())
    doc["hmac_sha256"] = "0" * 64
    path.write_text(json.dumps(doc))
    m, store, _ = node_store(str(path))
    store.restore(1.0)
    assert "HMAC mismatch" in store.error
    store.release()
    # a key file others may read is refused
    os.chmod(key, 0o644)
    with pytest.raises(StartupError, match="0600"):
        node_store(str(path))


def test_a_valid_file_from_before_keys_is_accepted_once_and_rekeyed(tmp_path):
    path = tmp_path / "k1.json"
    _legacy_file(path, tripped().to_dict())
    m, store, _ = node_store(str(path))  # creates the key
    assert store.restore(1.0) == []
    assert "LOW_GAP.DANGER" in standing_ids(m) and STATE_LOST_ID not in standing_ids(m)
    assert "hmac_sha256" in json.loads(path.read_text())  # re-keyed at once
    store.release()
    m2, store2, _ = node_store(str(path))
    store2.restore(2.0)
    assert "LOW_GAP.DANGER" in standing_ids(m2) and store2.error == ""
    store2.release()


# ------------------------------------------------------------------ item 5: echoes
def test_a_huge_alarm_id_is_not_echoed_whole():
    m = AlarmManager(SEAL, _defaults())
    huge = "A" * 10_000_000
    for res in (m.acknowledge(huge, 1.0), m.reset(huge, 1.0), m.shelve(huge, 10.0, 1.0),
                m.configure(huge, setpoint=0.3), m.acknowledge(1.0, b"x" * 10**6)):
        assert not res.success and len(res.message) < 2000, len(res.message)
    res = m.acknowledge(huge, 1.0)
    assert "10000000 characters" in res.message


def test_state_lost_notice_level_and_channel():
    m = AlarmManager(SEAL, _defaults())
    ev = m.raise_notice(AlarmKind.MODEL_FAULT, AlarmLevel.ALERT, "state_file", 5.0, "lost")
    assert [(e.alarm_id, e.event.name) for e in ev] == [(STATE_LOST_ID, "RAISED"),
                                                         (STATE_LOST_ID, "CLEARED")]
    rec = {a.alarm_id: a for a in m.standing().alarms}[STATE_LOST_ID]
    assert not rec.active and not rec.acknowledged
