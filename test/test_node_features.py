"""One live node (N370, axial + angle) serving several checks in turn: /diagnostics content,
run-time parameter validation and setpoint changes, the alarm services through
``seal-monitor alarm``, and the ``seal-monitor watch`` console."""

from __future__ import annotations

import os
import subprocess
import threading
import time

import numpy as np
import pytest

from test_node import FS, UM, VENV_BIN, Driver, NodeProc, stamp_s

pytestmark = pytest.mark.ros

SEAL = "k1_de"
NS = "/train_a/k1_de"
T0 = 2000.0
BLOCK = 1000


class Streamer(threading.Thread):
    """A probe pair publishing in real time: 50 ms blocks stamped with the wall clock
    (contiguous sample stamps), optionally with NaNs in a block, angle on or off."""

    def __init__(self, drv: Driver, ax, an) -> None:
        super().__init__(daemon=True)
        self.drv, self.ax, self.an = drv, ax, an
        self.angle = False
        self.nan_blocks = 0
        self.sent = 0
        self.halt = threading.Event()

    def run(self) -> None:
        start = time.time()
        k = 0
        while not self.halt.is_set():
            t0 = start + k / FS
            delay = t0 + BLOCK / FS - time.time()
            if delay > 0 and self.halt.wait(delay):
                break
            kk = np.arange(k, k + BLOCK, dtype=float)
            z = 5 * UM * np.sin(2 * np.pi * 60 * kk / FS)
            if self.nan_blocks:
                z[100:110] = np.nan
                self.nan_blocks -= 1
            if self.angle:
                self.drv.send(self.an, t0, FS, 2e-5 * np.sin(2 * np.pi * 45 * kk / FS))
            self.drv.send(self.ax, t0, FS, z)
            k += BLOCK
            self.sent += 1


class Live:
    """The node, the driver and a real-time stream running through all the checks."""

    def __init__(self, tmp) -> None:
        env = dict(os.environ)
        self.env = env
        self.node = NodeProc(tmp, {"preset": "n370", "seal_id": SEAL, "stale_s": 5.0,
                                   "diagnostics_period_s": 0.25,
                                   "axial.nominal_rate_hz": 20000.0,
                                   "axial.nominal_block_rate_hz": 20.0}, env, ns=NS)
        self.drv = Driver()
        self.drv.watch(NS)
        self.drv.watch_diagnostics()
        self.ax = self.drv.waveform_pub(NS, "axial")
        self.an = self.drv.waveform_pub(NS, "angle")
        self.drv.wait_matched([self.ax, self.an])
        self.drv.wait_node_outputs(NS)
        self.src = Streamer(self.drv, self.ax, self.an)
        self.src.start()

    def stream(self, seconds: float) -> None:
        """Let the probes run for ``seconds`` (collecting what the node says)."""
        self.drv.spin_for(seconds)

    def nan_block(self) -> None:
        """NaNs in the next block (SENSOR_FAULT ALERT on the axial input)."""
        self.src.nan_blocks = 1
        assert self.drv.spin_until(lambda: self.src.nan_blocks == 0, 5.0)

    def cli(self, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
        """Run seal-monitor in its own process while this process keeps spinning."""
        proc = subprocess.Popen([str(VENV_BIN / "seal-monitor"), *args], env=self.env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                stdin=subprocess.DEVNULL)
        self.drv.spin_until(lambda: proc.poll() is not None, timeout)
        out, err = proc.communicate(timeout=10)
        return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)

    def state(self):
        return self.drv.states[NS][-1] if self.drv.states[NS] else None

    def standing(self) -> dict[str, object]:
        st = self.state()
        return {a.alarm_id: a for a in st.alarms} if st is not None else {}


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    lv = Live(tmp_path_factory.mktemp("features"))
    try:
        yield lv
    finally:
        lv.src.halt.set()
        lv.src.join(timeout=5)
        lv.drv.close()
        rc = lv.node.stop()
        assert rc == 0, lv.node.output()
        assert "Traceback" not in lv.node.output(), lv.node.output()


def test_diagnostics_content(live):
    """Per channel and twin, hardware_id = seal_id, plain numbers, measured vs configured
    rates, accounting; axial-only until the angle comes, then axial+angle."""
    drv = live.drv
    assert drv.spin_until(lambda: (d := drv.diag(SEAL, "axial")) is not None
                          and int(d[2]["samples_processed"]) >= 5 * BLOCK, 20.0)
    _, msg, tw = drv.diag(SEAL, "twin")
    assert tw["mode"] == "axial-only" and "axial-only" in msg
    _, amsg, _ = drv.diag(SEAL, "angle")
    assert "axial-only" in amsg
    live.src.angle = True
    assert drv.spin_until(lambda: drv.diag(SEAL, "twin")[2]["mode"] == "axial+angle", 10.0)
    live.stream(0.6)
    lv, msg, ax = drv.diag(SEAL, "axial")
    assert lv == 0 and msg == "OK", msg
    for key in ("samples_received", "samples_processed", "samples_rejected", "samples_queued",
                "samples_missing", "samples_shed", "sample_rate_hz", "measured_sample_rate_hz",
                "nominal_sample_rate_hz", "block_rate_hz", "nominal_block_rate_hz", "age_s",
                "stale", "accounted"):
        assert key in ax, key
    assert ax["accounted"] == "true" and ax["stale"] == "false"
    assert int(ax["samples_processed"]) + int(ax["samples_rejected"]) + int(
        ax["samples_queued"]) == int(ax["samples_received"])
    assert float(ax["measured_sample_rate_hz"]) == pytest.approx(FS, rel=1e-6)
    assert float(ax["block_rate_hz"]) == pytest.approx(20.0, rel=0.3)
    assert float(ax["age_s"]) < 1.0
    _, _, tw = drv.diag(SEAL, "twin")
    for key in ("real_time_factor", "processing_latency_s", "gap_min_m", "gap_mean_m",
                "gap_max_m", "equilibrium_gap_m", "reinitialisations", "model_faults",
                "samples_shed", "standing_alarms", "callback_max_s", "state_file"):
        assert key in tw, key
    assert float(tw["real_time_factor"]) > 1.0 and 0 <= float(tw["processing_latency_s"]) < 1
    assert 2.9e-6 < float(tw["gap_mean_m"]) < 3.1e-6
    arr = drv.diags[-1]
    assert {s.hardware_id for s in arr.status} == {SEAL}
    assert stamp_s(arr.header.stamp) == pytest.approx(time.time(), abs=30.0)  # node clock
    # a configured sample rate that differs from the measured one: a warning
    res = drv.set_params(live.node.fqn, {"axial.nominal_rate_hz": 10000.0})
    assert res[0].successful, res[0].reason
    assert drv.spin_until(lambda: "configured 10000 Hz" in drv.diag(SEAL, "axial")[1], 10.0)
    assert drv.diag(SEAL, "axial")[0] == 1  # WARN
    drv.set_params(live.node.fqn, {"axial.nominal_rate_hz": 20000.0})


def test_runtime_parameters_are_validated(live):
    drv, fqn = live.drv, live.node.fqn
    refused = {
        "qos.reliability": "best_effort",
        "preset": "nc63",
        "axial.scale": 1e-6,
        "use_angle": False,
    }
    for name, value in refused.items():
        (r,) = drv.set_params(fqn, {name: value})
        assert not r.successful and "model parameter" in r.reason and "restart" in r.reason, (
            name, r.reason)
    for name, value, why in [("stale_s", 0.0, "range"), ("max_latency_s", -1.0, "range"),
                             ("alarms.LOW_GAP.ALERT.setpoint", 2.0, "fraction"),
                             ("alarms.LOW_GAP.ALERT.on_delay_s", 7200.0, "range"),
                             ("alarms.LOW_GAP.DANGER.setpoint", 0.6, "above")]:
        (r,) = drv.set_params(fqn, {name: value})
        assert not r.successful and why in r.reason, (name, r.reason)
    (r,) = drv.set_params(fqn, {"alarms.LOW_GAP.ALERT.setpoint": 0.45})
    assert r.successful, r.reason
    (r,) = drv.set_params(fqn, {"stale_s": 45.0})
    assert r.successful, r.reason
    assert drv.get_params(fqn, ["alarms.LOW_GAP.ALERT.setpoint", "stale_s",
                                "qos.reliability"]) == [0.45, 45.0, "reliable"]
    # a run-time change of latching, used by the next test
    (r,) = drv.set_params(fqn, {"alarms.SENSOR_FAULT.ALERT.latching": True})
    assert r.successful, r.reason


def test_alarm_services_through_the_cli(live):
    """ack / reset / shelve from a shell, with unknown ids and bad durations refused."""
    drv = live.drv
    aid = "SENSOR_FAULT.ALERT.axial"
    live.src.nan_blocks = 10**9  # NaNs in every block from now on: the condition stands
    assert drv.spin_until(lambda: aid in live.standing(), 10.0)
    assert live.standing()[aid].latched and not live.standing()[aid].acknowledged
    r = live.cli("alarm", "reset", "--ns", NS, aid)
    assert r.returncode == 1 and "still stands" in r.stdout, r  # condition not returned yet
    live.src.nan_blocks = 0
    r = live.cli("alarm", "ack", "--ns", NS, "NO_SUCH.ALARM")
    assert r.returncode == 1 and "unknown alarm id" in r.stdout, r
    for dur in ("-5", "1e9", "nan"):
        r = live.cli("alarm", "shelve", "--ns", NS, aid, "--duration", dur)
        assert r.returncode == 1, (dur, r)
    r = live.cli("alarm", "shelve", "--ns", NS, aid)
    assert r.returncode == 1 and "--duration" in r.stderr
    # good data for longer than the off-delay: returned, still latched
    assert drv.spin_until(lambda: not live.standing()[aid].active, 10.0)
    assert live.standing()[aid].latched
    r = live.cli("alarm", "ack", "--ns", NS, "all", "--operator", "jo")
    assert r.returncode == 0 and aid in r.stdout, r
    assert drv.spin_until(lambda: live.standing()[aid].acknowledged, 10.0)
    r = live.cli("alarm", "reset", "--ns", NS, aid, "--operator", "jo")
    assert r.returncode == 0, r
    assert drv.spin_until(lambda: aid not in live.standing(), 10.0)
    # shelve for 1 s (node clock, stamps follow it): it comes back by itself
    live.src.nan_blocks = 10**9
    assert drv.spin_until(lambda: aid in live.standing(), 10.0)
    r = live.cli("alarm", "shelve", "--ns", NS, aid, "--duration", "1.0", "--operator", "jo")
    assert r.returncode == 0 and "shelved" in r.stdout, r
    assert drv.spin_until(lambda: live.standing().get(aid) is not None
                          and live.standing()[aid].shelved, 10.0)
    t_shelved = time.monotonic()
    assert drv.spin_until(lambda: not live.standing()[aid].shelved, 10.0)
    assert time.monotonic() - t_shelved < 3.0
    assert live.standing()[aid].active  # re-annunciated: the NaNs still come
    live.src.nan_blocks = 0
    now = time.time()
    assert all(abs(stamp_s(a.header.stamp) - now) < 60 for a in drv.alarms[NS])
    r = live.cli("alarm", "ack", "--ns", NS, "all")
    assert r.returncode == 0, r


def test_watch_console(live):
    """Standing alarms on start, alarm events as they come, gap statistics every second."""
    env = dict(live.env)
    proc = subprocess.Popen([str(VENV_BIN / "seal-monitor"), "watch", "--plain", "--ns", NS,
                             "--duration", "3.5", "--timeout", "30"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)
    try:
        # the watcher's subscriptions appear in the graph: it is listening
        assert live.drv.spin_until(
            lambda: live.drv.node.count_subscribers(f"{NS}/seal/gap") >= 2, 30.0)
        live.stream(1.0)
        live.nan_block()
        live.drv.spin_until(lambda: proc.poll() is not None, 30.0)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    lines = out.splitlines()
    assert "standing alarms" in lines[0], out
    assert "SENSOR_FAULT.ALERT.axial" in out.split("\n", 2)[1], out  # shelved/latched one
    assert any(" ALARM " in ln and "SENSOR_FAULT.ALERT.axial" in ln for ln in lines), out
    stats = [ln for ln in lines if "gap min" in ln]
    assert len(stats) >= 2, out
    # issue 18: the equilibrium gap is on the seal's model line now, every line < 100 columns
    assert any("equilibrium gap 3.027 um" in ln for ln in lines), out
    assert all(len(ln) <= 100 for ln in lines), out


def test_watch_and_alarm_fail_cleanly_without_a_node(live):
    r = live.cli("watch", "--ns", "/nobody/here", "--timeout", "1")
    assert r.returncode == 1 and "no seal_monitor node" in r.stderr, r
    r = live.cli("alarm", "ack", "--ns", "/nobody/here", "all", "--timeout", "1")
    assert r.returncode == 1 and "no node offers" in r.stderr, r
