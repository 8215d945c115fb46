"""Many seals, one process (issue 18 s1): ``seal-monitor node --seals plant.yaml`` runs one
seal monitor per entry, each in its own namespace with its own parameters and state file, in
one executor; /diagnostics shows each seal's CPU; a bad entry refuses the start naming the
seal and the key (exit 2). Discovery and results are waited for, never slept through."""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from test_node import FS, UM, VENV_BIN, Driver, scenario

pytestmark = pytest.mark.ros

SEALS = {  # namespace -> (seal_id, preset, healthy motion)
    "/k1/de": ("k1_de", "n370", dict(axial=[(60.0, 5 * UM)], speed_rpm=5500.0,
                                     runout_um=2.0)),
    "/k1/nde": ("k1_nde", "contact_compressor", dict(axial=[(60.0, 50 * UM)],
                                                     noise_urad=0.0)),
}


def _plant(tmp: Path) -> Path:
    """A two-seal plant file: one seal's state file in a folder, the other's a relative
    path (taken from the plant file's folder)."""
    doc = {
        "defaults": {"use_angle": False, "stale_s": 60.0,
                     "axial": {"nominal_rate_hz": 20000}},  # an int where a double is wanted
        "seals": [
            {"namespace": "/k1/de", "parameters": {
                "seal_id": "k1_de", "preset": "n370", "state_file": str(tmp / "de") + "/"}},
            {"namespace": "/k1/nde", "parameters": {
                "seal_id": "k1_nde", "preset": "contact_compressor",
                "state_file": "state/nde.json",
                "alarms": {"LOW_GAP": {"ALERT": {"setpoint": 0.55}}}}},
        ],
    }
    path = tmp / "plant" / "plant.yaml"
    path.parent.mkdir()
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_two_seals_in_one_process(ros_env, tmp_path):
    """Blocks published to both namespaces give each seal's gap with its own seal_id;
    /diagnostics carries cpu_s and cpu_percent per seal; SIGTERM stops both (exit 0), each
    writing its own state file."""
    plant = _plant(tmp_path)
    log = tmp_path / "plant.log"
    env = dict(ros_env, ROS_HOME=str(tmp_path / "ros_home"))
    with log.open("w") as f:
        proc = subprocess.Popen([str(VENV_BIN / "seal-monitor"), "node", "--seals", str(plant)],
                                env=env, stdout=f, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
    drv = Driver("test_plant_driver")
    try:
        drv.watch_diagnostics()
        pubs = {}
        for ns in SEALS:
            drv.watch(ns, state=False)
            pubs[ns] = drv.waveform_pub(ns, "axial")
        drv.wait_matched(list(pubs.values()))
        for ns in SEALS:
            drv.wait_node_outputs(ns)
        cases = {ns: scenario(**kw) for ns, (_, _, kw) in SEALS.items()}
        nblocks = dict.fromkeys(SEALS, 0)
        for ns, (t0, z, _) in cases.items():
            for i in range(0, z.size, 400):
                drv.send(pubs[ns], t0 + i / FS, FS, z[i:i + 400])
                nblocks[ns] += 1
        assert drv.spin_until(lambda: all(len(drv.gaps[ns]) >= nblocks[ns] for ns in SEALS),
                              120.0), ({ns: len(drv.gaps[ns]) for ns in SEALS},
                                       log.read_text()[-3000:])
        assert len({drv.gaps[ns][0].model for ns in SEALS}) == 2  # each its own preset
        for ns, (sid, _, _) in SEALS.items():
            gaps = drv.gaps[ns]
            assert {m.seal_id for m in gaps} == {sid}, ns
            g = np.concatenate([np.frombuffer(m.gap_m, np.float64) for m in gaps])
            assert g.size == cases[ns][1].size and np.isfinite(g).all(), ns

        def cpu_seen() -> bool:
            for sid, _, _ in SEALS.values():
                d = drv.diag(sid, "twin")
                if d is None or "cpu_s" not in d[2] or float(d[2]["cpu_s"]) <= 0.0:
                    return False
            return True

        assert drv.spin_until(cpu_seen, 30.0), [drv.diag(s, "twin") for s, _, _ in
                                                SEALS.values()]
        for ns, (sid, _, _) in SEALS.items():
            _, _, tw = drv.diag(sid, "twin")
            assert 0.0 < float(tw["cpu_percent"]) <= 100.0 * 1.5, tw  # one core at most
            st = next(s for a in reversed(drv.diags) for s in a.status
                      if s.hardware_id == sid)
            assert st.name.startswith(f"{ns}/seal_monitor: "), st.name
        _, _, nde = drv.diag("k1_nde", "axial")
        assert nde["nominal_sample_rate_hz"] == "20000"
    finally:
        drv.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            rc = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            rc = proc.wait()
    out = log.read_text()
    assert rc == 0, out[-3000:]
    assert "Traceback" not in out, out
    assert (tmp_path / "de" / "k1_de.json").is_file(), out[-2000:]
    assert (tmp_path / "plant" / "state" / "nde.json").is_file(), out[-2000:]


def _refused(tmp: Path, env: dict[str, str], entry_params: dict, exe: str = "seal_monitor_node"
             ) -> str:
    """Start a two-seal plant whose second seal has ``entry_params``: exit 2, one line."""
    doc = {"seals": [
        {"namespace": "/k1/de", "parameters": {"seal_id": "k1_de", "state_file": "none"}},
        {"namespace": "/k1/nde", "parameters": {"seal_id": "k1_nde", "state_file": "none",
                                                **entry_params}}]}
    path = tmp / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    args = [str(VENV_BIN / exe)] + (["node"] if exe == "seal-monitor" else [])
    res = subprocess.run([*args, "--seals", str(path)], env=dict(env, ROS_HOME=str(tmp)),
                         capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL)
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    # (the seals built before the bad one may have logged that they started: [INFO] lines)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip() and not ln.startswith("[INFO]")]
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith("seal_monitor: cannot start: "), lines
    return lines[0]


def test_bad_seal_entry_is_refused_naming_seal_and_key(ros_env, tmp_path):
    """Out of range, unknown, wrongly typed and refused-by-the-alarm-manager values: exit 2,
    one line naming the seal and the key."""
    line = _refused(tmp_path, ros_env, {"axial": {"scale": 0.0}})
    assert "seal k1_nde" in line and "axial.scale" in line, line
    line = _refused(tmp_path, ros_env, {"axail": {"scale": 1.0}}, exe="seal-monitor")
    assert "seal k1_nde" in line and "axail.scale" in line, line
    line = _refused(tmp_path, ros_env, {"use_angle": "yes"})
    assert "seal k1_nde" in line and "use_angle" in line, line
    # only the seal's node can tell: an alarm setpoint the alarm manager refuses, and one
    # the seal does not have
    line = _refused(tmp_path, ros_env, {"alarms": {"LOW_GAP": {"DANGER": {"setpoint": 0.9}}}})
    assert "seal k1_nde" in line and "alarms.LOW_GAP.DANGER.setpoint" in line, line
    line = _refused(tmp_path, ros_env, {"alarms": {"LOW_GAP": {"WARNING": {"setpoint": 0.9}}}})
    assert "seal k1_nde" in line and "alarms.LOW_GAP.WARNING.setpoint" in line, line


def test_plant_file_checks(repo_root, tmp_path):
    """The shipped tandem example loads (two N370 seals, own namespaces, ids and probes);
    a duplicated namespace or seal_id, a missing namespace or a key outside the format is
    refused naming the seal."""
    from seal_monitor.ros.errors import StartupError
    from seal_monitor.ros.plant import load_plant

    seals = load_plant(repo_root / "seal_monitor" / "params" / "tandem_example.yaml")
    assert [s.namespace for s in seals] == ["/k101/de", "/k101/nde"]
    assert [s.parameters["seal_id"] for s in seals] == ["k101_de", "k101_nde"]
    assert {s.parameters["preset"] for s in seals} == {"n370"}
    assert seals[1].parameters["axial.sign"] == -1.0
    # a shipped ROS parameter file as a seal's base, its own parameters over it
    path = tmp_path / "pf.yaml"
    path.write_text(yaml.safe_dump({"seals": [{"namespace": "/a", "params_file": "nc63.yaml",
                                               "parameters": {"seal_id": "x"}}]}))
    (one,) = load_plant(path)
    assert one.parameters["preset"] == "nc63" and one.parameters["seal_id"] == "x"
    assert one.parameters["alarms.LOW_GAP.DANGER.latching"] is True
    cases = {
        "namespace /a is also seal": [{"namespace": "/a", "parameters": {"seal_id": "x"}},
                                      {"namespace": "/a", "parameters": {"seal_id": "y"}}],
        "seal_id 'x' is also seal": [{"namespace": "/a", "parameters": {"seal_id": "x"}},
                                     {"namespace": "/b", "parameters": {"seal_id": "x"}}],
        "seal y: namespace": [{"parameters": {"seal_id": "y"}}],
        "seal y: unknown key 'preset'": [{"namespace": "/b", "preset": "n370",
                                          "parameters": {"seal_id": "y"}}],
    }
    for i, (want, seals_doc) in enumerate(cases.items()):
        path = tmp_path / f"p{i}.yaml"
        path.write_text(yaml.safe_dump({"seals": seals_doc}))
        with pytest.raises(StartupError, match=want.replace("'", ".")):
            load_plant(path)
