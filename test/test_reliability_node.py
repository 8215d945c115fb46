"""Reliability of the live node (issue 7), each node in its own process: an injected model
fault, a block of a million samples and hostile Waveform streams (hypothesis) through one
node; a 10 s burst at ten times the nominal rate; SIGKILL mid-stream and restart with the
standing alarms kept; SIGTERM writes the state and exits 0."""

from __future__ import annotations

import json
import math
import os
import signal
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from test_node import FS, UM, Driver, NodeProc, scenario, stamp_s

pytestmark = pytest.mark.ros

BLOCK = 1000
T0 = 3000.0
NSF = "/faulty"
NSK = "/k1"


def sine_block(k0: int, n: int = BLOCK, amp: float = 5 * UM) -> np.ndarray:
    return amp * np.sin(2 * np.pi * 60 * np.arange(k0, k0 + n, dtype=float) / FS)


class Probe:
    """A contiguous axial stream into one node (stamps from T0)."""

    def __init__(self, drv: Driver, pub, t0: float = T0) -> None:
        self.drv, self.pub, self.t0 = drv, pub, t0
        self.k = 0
        self.sent = 0
        self.samples = 0

    def send(self, z: np.ndarray | None = None, n: int = BLOCK, fs: float = FS,
             t0: float | None = None) -> None:
        z = sine_block(self.k, n) if z is None else z
        self.drv.send(self.pub, self.t0 + self.k / FS if t0 is None else t0, fs, z)
        self.k += len(z)
        self.sent += 1
        self.samples += len(z)


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    """One node with a model fault injected at T0 + 0.2 s (test-only environment hook)."""
    tmp = tmp_path_factory.mktemp("faulty")
    node = NodeProc(tmp, {"preset": "n370", "seal_id": "faulty", "use_angle": False,
                          "stale_s": 600.0, "diagnostics_period_s": 0.2}, dict(os.environ),
                    ns="/faulty", extra_env={"SEAL_MONITOR_INJECT_MODEL_FAULT_AT": f"{T0 + 0.2}"})
    drv = Driver("faulty_driver")
    drv.watch(NSF)
    drv.watch_diagnostics()
    pub = drv.waveform_pub(NSF, "axial")
    drv.wait_matched([pub])
    drv.wait_node_outputs(NSF)
    try:
        yield node, drv, Probe(drv, pub)
    finally:
        drv.close()
        rc = node.stop()
        assert rc == 0, node.output()[-3000:]
        assert "Traceback" not in node.output()


def accounted(drv: Driver, seal: str, received: int, timeout: float = 20.0) -> dict:
    assert drv.spin_until(lambda: (d := drv.diag(seal, "axial")) is not None
                          and d[2]["samples_received"] == str(received)
                          and d[2]["samples_queued"] == "0", timeout), (
        received, drv.diag(seal, "axial"))
    ax = drv.diag(seal, "axial")[2]
    assert ax["accounted"] == "true"
    assert int(ax["samples_processed"]) + int(ax["samples_rejected"]) == received
    return ax


def test_injected_model_fault_live(faulty):
    """The engine fails (non-finite state): MODEL_FAULT at that measurement time, the twin
    re-initialised, the node keeps running and predicting."""
    node, drv, probe = faulty
    for _ in range(12):  # 0.6 s
        probe.send()
    assert drv.spin_until(lambda: len(drv.gaps[NSF]) >= probe.sent, 30.0)
    assert drv.spin_until(lambda: "MODEL_FAULT.DANGER" in {a.alarm_id for a in drv.alarms[NSF]},
                          10.0)
    mf = [a for a in drv.alarms[NSF] if a.alarm_id == "MODEL_FAULT.DANGER" and a.active][0]
    # stamped at the sample of the injection, however far processing lags behind the
    # arrivals (on a loaded machine all twelve blocks may be queued before the first is done)
    assert f"could not advance at t={T0 + 0.2:.6f} s" in mf.text
    assert T0 + 0.15 <= stamp_s(mf.header.stamp) <= T0 + 0.2 + 1e-6
    g = [np.frombuffer(m.gap_m, np.float64) for m in drv.gaps[NSF]]
    assert sum(int(np.isnan(x).sum()) for x in g) == 1  # one sample not predicted
    assert np.isfinite(g[-1]).all()  # predicting again
    ax = accounted(drv, "faulty", probe.samples)
    assert ax["samples_model_fault"] == "1"
    assert drv.diag("faulty", "twin")[2]["model_faults"] == "1"
    assert node.alive()


def test_million_sample_block_is_rejected_and_counted(faulty):
    node, drv, probe = faulty
    n_before = probe.sent
    probe.send(np.zeros(1_000_000))
    probe.send()
    assert drv.spin_until(lambda: len(drv.gaps[NSF]) >= probe.sent, 60.0)
    big = drv.gaps[NSF][n_before]
    assert big.samples_rejected == 1_000_000 and math.isnan(big.gap_min_m)
    assert len(big.gap_m) == 0  # no 8 MB echo of NaNs
    ax = accounted(drv, "faulty", probe.samples)
    assert int(ax["samples_block_rejected"]) >= 1_000_000
    assert any(a.alarm_id == "SENSOR_FAULT.ALERT.axial" and a.active
               and "max_block_samples" in a.text for a in drv.alarms[NSF])
    assert node.alive()


HOSTILE = st.lists(st.tuples(
    st.sampled_from(["good", "nan", "inf", "absurd", "empty", "rate0", "rate_neg", "rate_nan",
                     "rate_inf", "dup", "back", "future", "zero_stamp"]),
    st.integers(1, 800)), min_size=1, max_size=6)


@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(ops=HOSTILE)
def test_hostile_streams_through_the_live_node(faulty, ops):
    """Whatever comes in, the node stays up, answers every block and accounts for every
    sample in /diagnostics."""
    node, drv, probe = faulty
    for kind, n in ops:
        z = sine_block(probe.k, n)
        fs, t0 = FS, None
        if kind == "nan":
            z[::7] = np.nan
        elif kind == "inf":
            z[0] = np.inf
        elif kind == "absurd":
            z[n // 2] = 1.0
        elif kind == "empty":
            z = np.zeros(0)
        elif kind.startswith("rate"):
            fs = {"rate0": 0.0, "rate_neg": -FS, "rate_nan": math.nan, "rate_inf": math.inf}[kind]
        elif kind == "dup":
            t0 = probe.t0 + max(probe.k - n, 0) / FS
        elif kind == "back":
            probe.t0 -= 2.0
        elif kind == "future":
            t0 = 2.0**31 - 10.0
        elif kind == "zero_stamp":
            t0 = 0.0
        probe.send(z, fs=fs, t0=t0)
    assert drv.spin_until(lambda: len(drv.gaps[NSF]) >= probe.sent, 60.0), (
        len(drv.gaps[NSF]), probe.sent)
    accounted(drv, "faulty", probe.samples)
    assert node.alive()


def test_burst_of_ten_times_the_rate_sheds_load_and_stays_responsive(ros_env, tmp_path):
    """10 s at 10x the nominal rate (20 kHz in 50 ms blocks: 200 blocks/s): the node sheds
    what it cannot process (counted, diagnosed), answers every block, and its executor
    keeps serving /diagnostics and parameter requests."""
    node = NodeProc(tmp_path, {"preset": "n370", "seal_id": "burst", "use_angle": False,
                               "stale_s": 600.0, "diagnostics_period_s": 0.5,
                               "max_latency_s": 1.0, "axial.nominal_block_rate_hz": 20.0},
                    ros_env, ns="/burst")
    drv = Driver("burst_driver")
    try:
        drv.watch("/burst")
        drv.watch_diagnostics()
        pub = drv.waveform_pub("/burst", "axial")
        drv.wait_matched([pub])
        drv.wait_node_outputs("/burst")
        probe = Probe(drv, pub)
        # broadband probe noise: the most expensive motion for the twin (real-time factor
        # about 1 on this machine), so ten times the rate cannot be kept up with
        noise = np.random.default_rng(7).normal(0.0, 1 * UM, (10, BLOCK))
        t_start = time.monotonic()
        diag_wall: list[float] = []
        n_diag = len(drv.diags)
        replies: list[float] = []
        from rclpy.parameter_client import AsyncParameterClient

        params = AsyncParameterClient(drv.node, "/burst/seal_monitor")
        assert params.wait_for_services(timeout_sec=20.0)
        pending = None
        while (el := time.monotonic() - t_start) < 10.0:
            while probe.sent < int(el * 200):
                probe.send(noise[probe.sent % 10])
            if pending is None:
                pending = (params.get_parameters(["stale_s"]), time.monotonic())
            elif pending[0].done():
                replies.append(time.monotonic() - pending[1])
                pending = None
            drv.rclpy.spin_once(drv.node, timeout_sec=0.002)
            while len(drv.diags) > n_diag:
                diag_wall.append(time.monotonic())
                n_diag += 1
        sent = probe.sent
        assert sent >= 1900
        assert drv.spin_until(lambda: len(drv.gaps["/burst"]) >= sent, 120.0), (
            len(drv.gaps["/burst"]), sent)
        ax = accounted(drv, "burst", probe.samples, timeout=30.0)
        shed = int(ax["samples_shed"])
        print(f"burst: {probe.samples} samples, {shed} shed ({shed / probe.samples:.0%}), "
              f"diagnostics interval max {np.diff(diag_wall).max():.2f} s, parameter replies "
              f"max {max(replies):.2f} s")
        assert shed > 0 and int(ax["samples_processed"]) > 0
        assert int(ax["samples_processed"]) + shed == probe.samples
        assert sum(1 for g in drv.gaps["/burst"] if g.samples_rejected == BLOCK) * BLOCK == shed
        # shedding was diagnosed while it happened
        msgs = [s.message for arr in drv.diags for s in arr.status if s.name.endswith("twin")]
        assert any("load shedding" in m for m in msgs), msgs[-5:]
        # never blocked: diagnostics kept coming, parameter requests were answered
        gaps_between = np.diff(diag_wall)
        assert len(diag_wall) >= 12 and gaps_between.max() < 2.0, gaps_between
        assert len(replies) >= 5 and max(replies) < 2.0, replies
        callback_max = max(float(kv.value) for arr in drv.diags for s in arr.status
                           for kv in s.values if kv.key == "callback_max_s")
        assert callback_max < 1.0
    finally:
        drv.close()
        rc = node.stop()
    assert rc == 0, node.output()[-3000:]


def test_sigkill_restart_keeps_standing_alarms_then_sigterm_writes_state(ros_env, tmp_path):
    """The node is killed (SIGKILL) mid-stream after a latched DANGER; restarted on the same
    state file it still shows the DANGER unacknowledged; SIGTERM ends it with the state
    written and exit 0."""
    state = tmp_path / "state" / "k1.json"
    params = {"preset": "n370", "seal_id": "k1", "stale_s": 600.0,
              "state_file": str(state)}
    t0, z, a = scenario([(800.0, 150 * UM)], speed_rpm=5500.0, runout_um=2.0, ramp_s=0.2,
                        duration_s=0.13)
    node = NodeProc(tmp_path, params, ros_env, ns=NSK, name="first")
    drv = Driver("kill_driver")
    restarted = None
    try:
        drv.watch(NSK)
        ax, an = drv.waveform_pub(NSK, "axial"), drv.waveform_pub(NSK, "angle")
        drv.wait_matched([ax, an])
        drv.wait_node_outputs(NSK)
        for i in range(0, z.size, 400):
            drv.send(an, t0 + i / FS, FS, a[i:i + 400])
            drv.send(ax, t0 + i / FS, FS, z[i:i + 400])
        danger = "ROTOR_RING_SEPARATION.DANGER"
        assert drv.spin_until(lambda: drv.states[NSK] and danger in {
            x.alarm_id for x in drv.states[NSK][-1].alarms}, 60.0)
        # more data keeps coming; the node dies in the middle of it
        k = z.size
        for _ in range(4):
            drv.send(an, t0 + k / FS, FS, np.zeros(400) + 1e-6 * np.sin(k))
            drv.send(ax, t0 + k / FS, FS, z[-400:])
            k += 400
        node.kill()
        assert json.loads(state.read_text())["state"]["seal_id"] == "k1"
        restarted = NodeProc(tmp_path, params, ros_env, ns=NSK, name="second")
        late = Driver("late_joiner")
        late.watch_state(NSK)
        assert late.spin_until(lambda: late.states[NSK] and danger in {
            x.alarm_id for x in late.states[NSK][-1].alarms}, 60.0)
        rec = {x.alarm_id: x for x in late.states[NSK][-1].alarms}[danger]
        assert rec.latched and not rec.acknowledged
        assert stamp_s(rec.onset) == pytest.approx(t0 + 0.1068, abs=0.01)  # measurement time
        # healthy data into the new node: the latched DANGER still stands until reset
        _, hz, ha = scenario([(60.0, 5 * UM)], speed_rpm=5500.0, runout_um=2.0,
                             duration_s=2.6)  # > the DANGER off-delay (2 s)
        t1 = t0 + 5.0
        for i in range(0, hz.size, 1000):
            drv.send(an, t1 + i / FS, FS, ha[i:i + 1000])
            drv.send(ax, t1 + i / FS, FS, hz[i:i + 1000])
        assert drv.spin_until(lambda: sum(stamp_s(g.header.stamp) >= t1 for g in drv.gaps[NSK])
                              >= hz.size // 1000, 60.0)
        late.spin_for(0.3)
        rec = {x.alarm_id: x for x in late.states[NSK][-1].alarms}[danger]
        assert rec.latched and not rec.active and not rec.acknowledged
        late.node.destroy_node()
    finally:
        drv.close()
        if node.alive():
            node.kill()
    rc = restarted.stop(signal.SIGTERM)
    assert rc == 0, restarted.output()[-3000:]
    assert "Traceback" not in restarted.output()
    from seal_monitor.twin.alarms import AlarmManager
    from seal_monitor.twin.monitor import load_spec, setpoints_for

    mgr = AlarmManager("k1", setpoints_for(load_spec("n370")))
    saved = {x.alarm_id: x for x in mgr.load_state(state).alarms}
    assert saved[danger].latched and not saved[danger].acknowledged
    assert not list(state.parent.glob(".*.tmp"))  # atomic: no temp file left behind


# ------------------------------------------------------------------ issue 14, second round
NSG = "/guard"
GUARD = "g1"


def _legacy_state_file(path, data: dict) -> None:
    """A state file with a valid SHA-256, as anyone can write one (no HMAC)."""
    import hashlib

    body = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    doc = {"sha256": hashlib.sha256(body.encode()).hexdigest(), "state": data}
    path.write_text(json.dumps(doc, sort_keys=True, indent=1) + "\n")


_CLIENTS: dict = {}


def _call(drv: Driver, srv_type, name: str, timeout: float = 30.0, **fields):
    """Call a service of the node; one client per service, kept (a client created right
    after another one on the same service may miss its first answer in Fast DDS)."""
    client = _CLIENTS.get((id(drv), name))
    if client is None:
        client = _CLIENTS[(id(drv), name)] = drv.node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=timeout), name
    req = srv_type.Request()
    for k, v in fields.items():
        setattr(req, k, v)
    fut = client.call_async(req)
    assert drv.spin_until(fut.done, timeout), name
    return fut.result()


@pytest.fixture(scope="module")
def guard(tmp_path_factory):
    """One node whose ``state_file`` is a folder (other seals' files in it) holding an edited
    state file of its own: a latched DANGER, and a DANGER 'shelved until 1e300 s'."""
    from seal_monitor.twin.alarms import AlarmKind, AlarmManager
    from seal_monitor.twin.monitor import load_spec, setpoints_for

    tmp = tmp_path_factory.mktemp("guard")
    folder = tmp / "states"
    folder.mkdir()
    (folder / "other_seal.json").write_text("another seal's state\n")
    mgr = AlarmManager(GUARD, setpoints_for(load_spec("n370")))
    g = np.ones(100)
    g[50:] = 0.1
    mgr.update(T0 + np.arange(100) / 20000.0, {AlarmKind.LOW_GAP: g})
    assert mgr.shelve("LOW_GAP.DANGER", 600.0, T0 + 0.01, "mallory").success
    data = mgr.to_dict()
    for a in data["alarms"]:
        if a["alarm_id"] == "LOW_GAP.DANGER":
            a["shelved_until_s"] = 1e300  # shelved forever
    _legacy_state_file(folder / f"{GUARD}.json", data)
    node = NodeProc(tmp, {"preset": "n370", "seal_id": GUARD, "use_angle": False,
                          "stale_s": 600.0, "diagnostics_period_s": 0.2,
                          "state_file": f"{folder}/"}, dict(os.environ), ns=NSG)
    drv = Driver("guard_driver")
    drv.watch(NSG)
    drv.watch_diagnostics()
    drv.wait_node_outputs(NSG)
    try:
        yield node, drv, folder
    finally:
        drv.close()
        rc = node.stop()
        assert rc == 0, node.output()[-3000:]
        assert "Traceback" not in node.output()


def _standing(drv: Driver, ns: str) -> dict:
    return {a.alarm_id: a for a in drv.states[ns][-1].alarms} if drv.states[ns] else {}


def test_state_file_folder_is_never_renamed(guard):
    """Issue 14 item 6: ``state_file:=folder/`` means ``folder/<seal_id>.json``; the folder
    and the other seals' files in it stay; only the node's own (untrusted) file is set aside;
    the new file carries an HMAC, its key (mode 0600) next to it."""
    node, drv, folder = guard
    assert drv.spin_until(lambda: bool(drv.states[NSG]), 30.0)
    assert folder.is_dir() and not list(folder.parent.glob("states.bad-*"))
    assert (folder / "other_seal.json").read_text() == "another seal's state\n"
    assert list(folder.glob(f"{GUARD}.json.bad-*"))
    assert drv.spin_until(lambda: "hmac_sha256" in json.loads(
        (folder / f"{GUARD}.json").read_text() or "{}"), 10.0)
    key = folder / f"{GUARD}.json.key"
    assert key.stat().st_mode & 0o777 == 0o600


def test_restored_fields_are_checked_and_a_lost_state_is_alarmed(guard):
    """Issue 14 degraded items: a DANGER 'shelved until 1e300 s' is not restored (the 24 h
    limit is checked on restore); the state set aside raises MODEL_FAULT.ALERT.state_file,
    standing unacknowledged, and /diagnostics fills ``state_file_error``."""
    node, drv, _ = guard
    lost = "MODEL_FAULT.ALERT.state_file"
    assert drv.spin_until(lambda: lost in _standing(drv, NSG), 30.0), _standing(drv, NSG)
    st = _standing(drv, NSG)
    assert not st[lost].acknowledged and "saved alarm state lost" in st[lost].text
    assert not any(a.shelved for a in st.values())
    assert drv.spin_until(lambda: (d := drv.diag(GUARD)) is not None
                          and "shelved until" in d[2]["state_file_error"], 10.0)
    assert drv.diag(GUARD)[0] >= 1  # WARN at least


def test_use_sim_time_is_refused_at_run_time(guard):
    """Issue 14 item 3: switching the clock at run time would stop the watchdog."""
    node, drv, _ = guard
    (r,) = drv.set_params(node.fqn, {"use_sim_time": True})
    assert not r.successful and "use_sim_time" in r.reason, r.reason
    assert drv.get_params(node.fqn, ["use_sim_time"]) == [False]
    n = len(drv.diags)
    assert drv.spin_until(lambda: len(drv.diags) >= n + 3, 10.0)  # the clock still runs


def test_weakening_changes_are_refused_and_operator_actions_logged(guard):
    """Issue 14 access: no disabling an alarm, no less severe DANGER setpoint, no shelving a
    DANGER without allow_runtime_weakening; every operator action is logged."""
    from seal_monitor_msgs.srv import AcknowledgeAlarm, ShelveAlarm

    node, drv, _ = guard
    for name, value in (("alarms.LOW_GAP.DANGER.enabled", False),
                        ("alarms.ROTOR_RING_SEPARATION.DANGER.setpoint", 2e-5),
                        ("alarms.LOW_GAP.DANGER.setpoint", 0.1),
                        ("alarms.LOW_GAP.DANGER.latching", False)):
        (r,) = drv.set_params(node.fqn, {name: value})
        assert not r.successful and "weakens protection" in r.reason, (name, r.reason)
    (r,) = drv.set_params(node.fqn, {"alarms.LOW_GAP.DANGER.setpoint": 0.3})  # more severe
    assert r.successful, r.reason
    res = _call(drv, ShelveAlarm, f"{NSG}/seal/alarm/shelve", alarm_id="LOW_GAP.DANGER",
                duration_s=60.0, operator_name="mallory")
    assert not res.success and "DANGER cannot be shelved" in res.message, res.message
    res = _call(drv, ShelveAlarm, f"{NSG}/seal/alarm/shelve", alarm_id="LOW_GAP.ALERT",
                duration_s=60.0, operator_name="jo")
    assert res.success, res.message
    res = _call(drv, AcknowledgeAlarm, f"{NSG}/seal/alarm/acknowledge", alarm_id="all",
                operator_name="jo")
    assert res.success, res.message
    assert drv.spin_until(lambda: "MODEL_FAULT.ALERT.state_file" not in _standing(drv, NSG),
                          10.0)
    out = node.output()
    assert "operator shelve: alarm_id='LOW_GAP.DANGER', operator='mallory'" in out, out[-3000:]
    assert "operator acknowledge: alarm_id='all', operator='jo'" in out
    assert "parameter change: 'alarms.LOW_GAP.DANGER.enabled'=False: refused" in out


def test_a_huge_alarm_id_is_not_echoed_back(guard):
    """Issue 14 degraded: a 1 MB alarm_id is refused with a short answer and a short log."""
    from seal_monitor_msgs.srv import AcknowledgeAlarm

    node, drv, _ = guard
    res = _call(drv, AcknowledgeAlarm, f"{NSG}/seal/alarm/acknowledge",
                alarm_id="X" * 1_000_000, operator_name="o" * 100_000)
    assert not res.success and len(res.message) < 4096, len(res.message)
    assert "1000000 characters" in res.message
    assert drv.spin_until(lambda: "operator acknowledge: alarm_id='XXX" in node.output(), 10.0)
    assert max(len(ln) for ln in node.output().splitlines()) < 5000


def _refused_start(tmp, params: dict, name: str) -> tuple[int, str]:
    p = NodeProc(tmp, params, dict(os.environ), ns=f"/{name}", name=name)
    try:
        rc = p.proc.wait(timeout=120)
    except Exception:
        p.stop(signal.SIGKILL)
        return -1, p.output()
    return rc, p.output()


def test_a_second_node_on_the_same_state_file_refuses_naming_the_first(guard, tmp_path):
    """Issue 14 item 5: the state file is locked; a second holder refuses to start (exit 2)
    naming the first (pid and node name)."""
    node, drv, folder = guard
    rc, out = _refused_start(tmp_path, {"preset": "n370", "seal_id": GUARD,
                                        "use_angle": False,
                                        "state_file": str(folder / f"{GUARD}.json")}, "second")
    assert rc == 2, out[-3000:]
    assert f"pid {node.proc.pid}" in out and "/guard/seal_monitor" in out, out[-3000:]
    assert node.alive()


def test_a_fifo_as_state_file_is_refused_without_hanging(tmp_path):
    """Issue 14 item 7: a FIFO at the state file's path never blocks start-up."""
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    rc, out = _refused_start(tmp_path, {"preset": "n370", "seal_id": "ff",
                                        "use_angle": False, "state_file": str(fifo)}, "fifo")
    assert rc == 2 and "not a regular file" in out, out[-3000:]
    assert "Traceback" not in out


def test_sim_time_without_clock_is_diagnosed_and_alarmed(tmp_path):
    """Issue 14 item 3: on sim time with no /clock the node says so in /diagnostics (ERROR,
    published from a steady timer) and raises SENSOR_FAULT.DANGER.clock; /clock coming
    clears it."""
    node = NodeProc(tmp_path, {"preset": "n370", "seal_id": "nc", "use_angle": False,
                               "use_sim_time": True, "clock_timeout_s": 1.0,
                               "diagnostics_period_s": 0.5, "state_file": "none"},
                    dict(os.environ), ns="/noclock")
    drv = Driver("noclock_driver")
    try:
        drv.watch("/noclock")
        drv.watch_diagnostics()
        drv.wait_node_outputs("/noclock")
        aid = "SENSOR_FAULT.DANGER.clock"
        assert drv.spin_until(lambda: aid in _standing(drv, "/noclock")
                              and _standing(drv, "/noclock")[aid].active, 60.0), (
            _standing(drv, "/noclock"), node.output()[-2000:])
        assert drv.spin_until(lambda: (d := drv.diag("nc")) is not None and d[0] == 2
                              and "no /clock" in d[1], 10.0), drv.diag("nc")
        assert "no /clock" in drv.diag("nc")[2]["clock_error"]
        t = 500.0
        while not drv.spin_until(lambda: not _standing(drv, "/noclock").get(aid).active, 0.1):
            t += 0.1
            drv.clock(t)
            assert t < 560.0, "the clock fault did not return"
    finally:
        drv.close()
        rc = node.stop()
    assert rc == 0, node.output()[-3000:]
