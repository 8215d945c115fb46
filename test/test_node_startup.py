"""A node started with a bad configuration refuses to start: one line naming the offending
parameter or seal-file key, exit status 2, no traceback. The cases run in parallel, at most
:data:`PARALLEL` at once (nine at once failed on a loaded machine, issue 14): each process is
waited for until it exits (its own event), never for a fixed time."""

from __future__ import annotations

import copy
import subprocess

import pytest
import yaml

from seal_monitor.twin.monitor import load_spec
from test_node import VENV_BIN

pytestmark = pytest.mark.ros

#: Node processes started at once (the machine has 2 cores shared with other work).
PARALLEL = 3
#: How long one refusing node may take, from its own start [s] (a loaded machine).
EXIT_TIMEOUT_S = 120


def _seal_file(tmp, name: str, edit) -> str:
    data = copy.deepcopy(load_spec("n370").data)
    edit(data)
    p = tmp / f"{name}.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


def test_bad_configurations_are_refused_naming_the_key(ros_env, tmp_path):
    pwned = tmp_path / "pwned"
    evil = tmp_path / "evil.yaml"
    evil.write_text(f"!!python/object/apply:os.system ['touch {pwned}']\n")
    # the seal-file checks themselves are covered in-process (test_reliability.py); here the
    # node's way of reporting them, one process per case, all at once
    seal_files = {
        "missing key": (lambda d: d["rotor_ring"].pop("mass_kg"), "rotor_ring.mass_kg"),
        "negative mass": (lambda d: d["stator_ring"].update(mass_kg=-0.35),
                          "stator_ring.mass_kg"),
        "um for m in a setpoint": (
            lambda d: d.update(alarms={"ROTOR_RING_SEPARATION": {"ALERT": 1.0}}),
            "alarms.ROTOR_RING_SEPARATION.ALERT"),
    }
    cases = {
        "unknown preset": (["preset:=nope"], "unknown preset 'nope'"),
        "reliability": (["qos.reliability:=sometimes"], "qos.reliability"),
        "scale 0": (["axial.scale:=0.0"], "axial.scale"),
        "integer for a double": (["stale_s:=1"], "stale_s"),
        "setpoint": (["alarms.LOW_GAP.ALERT.setpoint:=2.0"], "alarms.LOW_GAP.ALERT.setpoint"),
        "code-executing tag": ([f"seal_file:={evil}"], "seal_file"),
    }
    for i, (name, (edit, key)) in enumerate(seal_files.items()):
        cases[name] = ([f"seal_file:={_seal_file(tmp_path, f'seal{i}', edit)}"], key)
    env = dict(ros_env, ROS_HOME=str(tmp_path / "ros_home"))

    def start(params: list[str]) -> subprocess.Popen:
        args = [str(VENV_BIN / "seal-monitor"), "node", "--ros-args"]
        for p in params:
            args += ["-p", p]
        return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, stdin=subprocess.DEVNULL)

    def finish(p: subprocess.Popen) -> tuple[int | None, str]:
        try:
            out, err = p.communicate(timeout=EXIT_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
        return p.returncode, out + err

    results: dict[str, tuple[int | None, str]] = {}
    todo = list(cases)
    running: dict[str, subprocess.Popen] = {}
    while todo or running:
        while todo and len(running) < PARALLEL:
            name = todo.pop(0)
            running[name] = start(cases[name][0])
        oldest = next(iter(running))  # started first: the first expected to exit
        results[oldest] = finish(running.pop(oldest))
    for name, (_, key) in cases.items():
        rc, text = results[name]
        assert rc == 2, (name, rc, text)
        assert "Traceback" not in text, (name, text)
        line = [ln for ln in text.splitlines() if "cannot start" in ln]
        assert line and key in line[0], (name, text)
    assert not pwned.exists()
