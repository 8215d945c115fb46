"""The live node in its own process, fed over DDS; compared with the offline monitor.

Also the harness the other node tests import (``from test_node import ...``): a node process
(:class:`NodeProc`, output to a log file, its own ROS_HOME) and an in-process driver
(:class:`Driver`) that publishes Waveform blocks and /clock, collects the node's outputs and
/diagnostics, sets parameters. Discovery and results are always waited for, never slept.
"""

from __future__ import annotations

import array
import signal
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.ros

FS = 20000.0
VENV_BIN = Path(sys.executable).parent
UM = 1e-6


# ---------------------------------------------------------------------------- harness
def ros_value(v: Any) -> str:
    """A value as `-p name:=value` wants it (doubles always with a point)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        r = repr(v)
        return r if any(c in r for c in ".en") else r + ".0"
    return str(v)


class NodeProc:
    """``seal-monitor node`` in its own process; output in a log file, ROS_HOME private."""

    def __init__(self, tmp: Path, params: dict[str, Any], env: dict[str, str], ns: str = "",
                 params_file: Path | None = None, name: str = "node",
                 extra_env: dict[str, str] | None = None) -> None:
        self.log = tmp / f"{name}.log"
        self.ns = ns
        args = [str(VENV_BIN / "seal-monitor"), "node", "--ros-args"]
        if params_file is not None:
            args += ["--params-file", str(params_file)]
        for k, v in params.items():
            args += ["-p", f"{k}:={ros_value(v)}"]
        if ns:
            args += ["-r", f"__ns:={ns}"]
        e = dict(env)
        e["ROS_HOME"] = str(tmp / "ros_home")
        e.update(extra_env or {})
        self._f = self.log.open("w")
        self.proc = subprocess.Popen(args, env=e, stdout=self._f, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL)

    @property
    def fqn(self) -> str:
        return f"{self.ns.rstrip('/')}/seal_monitor"

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        if not self._f.closed:
            self._f.flush()
        return self.log.read_text()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 30.0) -> int:
        """Signal the node and wait for it; kills it after ``timeout``."""
        if self.alive():
            self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._f.close()
        return self.proc.returncode

    def kill(self) -> None:
        """SIGKILL (no chance to clean up)."""
        self.proc.kill()
        self.proc.wait()
        self._f.close()


def stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class Driver:
    """The test's side of DDS: publishers, subscriptions, parameter and service clients."""

    def __init__(self, name: str = "test_driver") -> None:
        import rclpy

        self.rclpy = rclpy
        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node(name)
        self.gaps: dict[str, list] = defaultdict(list)
        self.alarms: dict[str, list] = defaultdict(list)
        self.states: dict[str, list] = defaultdict(list)
        self.diags: list = []
        self._clock_pub = None

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()

    @staticmethod
    def topic(ns: str, rel: str) -> str:
        return f"{ns.rstrip('/')}/{rel}" if ns else rel

    def qos(self, best_effort: bool = False):
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        return QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                          else ReliabilityPolicy.RELIABLE)

    def watch(self, ns: str = "", state: bool = True) -> None:
        """Collect seal/gap, seal/alarms (and seal/alarm_state) of the node in ``ns``."""
        from seal_monitor_msgs.msg import GapPrediction, SealAlarm

        self.node.create_subscription(GapPrediction, self.topic(ns, "seal/gap"),
                                      self.gaps[ns].append, self.qos())
        self.node.create_subscription(SealAlarm, self.topic(ns, "seal/alarms"),
                                      self.alarms[ns].append, self.qos())
        if state:
            self.watch_state(ns)

    def watch_state(self, ns: str = "") -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from seal_monitor_msgs.msg import AlarmState

        late = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(AlarmState, self.topic(ns, "seal/alarm_state"),
                                      self.states[ns].append, late)

    def watch_diagnostics(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diags.append, 100)

    def waveform_pub(self, ns: str, channel: str, best_effort: bool = False):
        from seal_monitor_msgs.msg import Waveform

        rel = "rotor/axial_displacement" if channel == "axial" else "rotor/angle"
        return self.node.create_publisher(Waveform, self.topic(ns, rel), self.qos(best_effort))

    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                return False
            self.rclpy.spin_once(self.node, timeout_sec=0.02)
        return True

    def spin_for(self, seconds: float) -> None:
        """Process incoming messages for a while (to collect what is in flight)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=0.02)

    def wait_matched(self, pubs: list, timeout: float = 180.0) -> None:
        assert self.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs),
                               timeout), "node did not come up (no subscriber matched)"

    def wait_node_outputs(self, ns: str = "", timeout: float = 180.0) -> None:
        assert self.spin_until(
            lambda: self.node.count_publishers(self.topic(ns, "seal/gap")) >= 1, timeout)

    @staticmethod
    def send(pub, t0: float, fs: float, samples: np.ndarray, frame_id: str = "probe") -> None:
        from seal_monitor_msgs.msg import Waveform

        msg = Waveform()
        ns_total = int(round(t0 * 1e9))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns_total, 1_000_000_000)
        msg.header.frame_id = frame_id
        msg.sample_rate_hz = float(fs)
        msg.samples = array.array("d", np.ascontiguousarray(samples, np.float64).tobytes())
        pub.publish(msg)

    def clock(self, t_s: float) -> None:
        from rosgraph_msgs.msg import Clock

        if self._clock_pub is None:
            self._clock_pub = self.node.create_publisher(Clock, "/clock", 10)
        msg = Clock()
        ns_total = int(round(t_s * 1e9))
        msg.clock.sec, msg.clock.nanosec = divmod(ns_total, 1_000_000_000)
        self._clock_pub.publish(msg)

    def diag(self, seal_id: str, which: str = "twin") -> tuple[int, str, dict[str, str]] | None:
        """(level, message, values) of the newest /diagnostics status ``which`` (twin,
        axial, angle) with hardware_id = seal_id, or None."""
        for arr in reversed(self.diags):
            for s in arr.status:
                if s.hardware_id == seal_id and s.name.endswith(
                        ": twin" if which == "twin" else f": {which} input"):
                    lv = s.level if isinstance(s.level, int) else s.level[0]
                    return lv, s.message, {kv.key: kv.value for kv in s.values}
        return None

    def set_params(self, node_name: str, values: dict[str, Any], timeout: float = 20.0):
        """Set parameters of a remote node one by one; the SetParametersResult list."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self.node, node_name)
        assert client.wait_for_services(timeout_sec=timeout)
        fut = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        assert self.spin_until(fut.done, timeout)
        return fut.result().results

    def get_params(self, node_name: str, names: list[str], timeout: float = 20.0) -> list:
        from rclpy.parameter import parameter_value_to_python
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self.node, node_name)
        assert client.wait_for_services(timeout_sec=timeout)
        fut = client.get_parameters(names)
        assert self.spin_until(fut.done, timeout)
        return [parameter_value_to_python(v) for v in fut.result().values]


def active_ids(alarms: list) -> set[str]:
    return {a.alarm_id for a in alarms if a.active}


def scenario(axial, angular=(), speed_rpm=0.0, runout_um=0.0, noise_urad=1.0, ramp_s=0.0,
             duration_s=0.3):
    """Rotor motion as the shipped bags' scenarios (20 kHz, stamps from 1.7e9 s)."""
    from seal_monitor.bags.scenario import Scenario, generate_samples

    sc = Scenario.from_dict({
        "duration_s": duration_s, "sample_rate_hz": FS, "block_s": 0.02, "seed": 1,
        "axial": [{"freq_hz": f, "amplitude_m": a} for f, a in axial],
        "angular": [{"freq_hz": f, "amplitude_rad": a} for f, a in angular],
        "speed_rpm": speed_rpm,
        "runout_axial": [{"order": 1, "amplitude_m": runout_um * UM}] if runout_um else [],
        "noise_axial_m": 0.05 * UM, "noise_angle_rad": noise_urad * 1e-6, "ramp_s": ramp_s})
    z, a = generate_samples(sc, 0, sc.n_samples)
    return sc.t0_s, z, a


def offline(preset: str, t0: float, z: np.ndarray, a: np.ndarray | None, block: int = 1000,
            **cfg):
    """The offline monitor over the same samples: (gap, [(alarm_id, event, t)])."""
    from seal_monitor.twin.monitor import MonitorConfig, SealMonitor, load_spec

    m = SealMonitor(load_spec(preset), MonitorConfig(use_angle=a is not None, **cfg))
    outs = []
    for i in range(0, z.size, block):
        if a is not None:
            outs += m.push_angle(t0 + i / FS, FS, a[i:i + block])
        outs += m.push_axial(t0 + i / FS, FS, z[i:i + block])
    outs += m.flush()
    ev = [(e.alarm_id, e.event.value, e.t_s) for o in outs for e in o.events]
    ev += [(e.alarm_id, e.event.value, e.t_s) for e in m.take_events()]
    return np.concatenate([o.gap_m for o in outs]), ev


# ---------------------------------------------------------------------------- tests
def test_node_gap_matches_offline_engine_and_state_is_latched(ros_env, tmp_path):
    """Blocks of mixed sizes delivered live give the offline gap (same samples, other
    blocks) and the same alarm events at the same measurement times; the standing alarms
    reach a late joiner; /diagnostics says axial-only and accounts for every sample."""
    t0, z, _ = scenario([(2450.0 / (2 * np.pi), 120 * UM)], ramp_s=0.1, noise_urad=0.0,
                        duration_s=0.4)  # contact seal in its separation band
    sizes = [400, 173, 1000, 27, 600]
    node = NodeProc(tmp_path, {"preset": "contact_compressor", "seal_id": "test_seal",
                               "use_angle": False, "stale_s": 60.0}, ros_env)
    drv = Driver()
    try:
        drv.watch()
        drv.watch_diagnostics()
        pub = drv.waveform_pub("", "axial")
        drv.wait_matched([pub])
        drv.wait_node_outputs()
        bounds, i, k = [], 0, 0
        while i < z.size:
            n = sizes[k % len(sizes)]
            drv.send(pub, t0 + i / FS, FS, z[i:i + n])
            bounds.append(i)
            i += n
            k += 1
        assert drv.spin_until(lambda: len(drv.gaps[""]) >= len(bounds), 120.0), \
            f"got {len(drv.gaps[''])} of {len(bounds)}"
        gaps = drv.gaps[""]
        live = np.concatenate([np.frombuffer(g.gap_m, np.float64) for g in gaps])
        stamps = [stamp_s(g.header.stamp) for g in gaps]
        assert stamps == pytest.approx([t0 + b / FS for b in bounds], abs=1e-9)
        off, off_ev = offline("contact_compressor", t0, z, None, block=1000)
        np.testing.assert_allclose(live, off, rtol=0, atol=1e-15)
        raised = [e for e in off_ev if e[1] == "RAISED"]
        assert {"STATOR_RING_SEPARATION.ALERT", "STATOR_RING_SEPARATION.DANGER"} <= {
            e[0] for e in raised}
        assert drv.spin_until(lambda: len([a for a in drv.alarms[""] if a.active])
                              >= len(raised), 20.0)
        live_raised = sorted((a.alarm_id, stamp_s(a.header.stamp)) for a in drv.alarms[""]
                             if a.active)
        assert [a for a, _ in live_raised] == sorted(a for a, _, _ in raised)
        for (aid, t), (aid2, _, t2) in zip(live_raised, sorted(raised), strict=True):
            assert aid == aid2 and t == pytest.approx(t2, abs=1e-6)  # measurement time
        # a late joiner gets the standing alarms at once (transient local)
        late = Driver("late_joiner")  # a second node in this process
        late.watch_state()
        assert late.spin_until(lambda: len(late.states[""]) >= 1, 20.0)
        st = late.states[""][-1]
        assert any(a.alarm_id == "STATOR_RING_SEPARATION.DANGER" and a.latched
                   for a in st.alarms)
        assert st.first_out_alarm_id == "STATOR_RING_SEPARATION.ALERT"
        late.node.destroy_node()
        # /diagnostics: axial-only, every sample accounted for
        assert drv.spin_until(lambda: (d := drv.diag("test_seal", "axial")) is not None
                              and d[2]["samples_processed"] == str(z.size), 10.0)
        lv, msg, ax = drv.diag("test_seal", "axial")
        assert ax["samples_received"] == str(z.size) and ax["samples_rejected"] == "0"
        assert ax["accounted"] == "true"
        _, amsg, _ = drv.diag("test_seal", "angle")
        assert "axial-only" in amsg
        _, tmsg, tw = drv.diag("test_seal", "twin")
        assert tw["mode"] == "axial-only" and tmsg.startswith("axial-only")
    finally:
        drv.close()
        rc = node.stop()
    assert rc == 0, node.output()
    assert "Traceback" not in node.output()


HEALTHY = {  # the presets no shipped bag covers (test_replay plays the others into the node)
    "n370_two_mass": dict(axial=[(60.0, 5 * UM)], speed_rpm=5500.0, runout_um=2.0),
    "contact_compressor_fixed": dict(axial=[(60.0, 50 * UM)], noise_urad=0.0),
}
PRESETS = ("n370", "n370_two_mass", "type28sc_stage2", "nc63", "contact_compressor",
           "contact_compressor_fixed")


def test_parameter_files_load_through_rcl_for_every_preset(repo_root, tmp_path, monkeypatch):
    """Each shipped parameter file, parsed by rcl as `--params-file` does, sets every
    parameter the node declares to the preset's values (in this process: no behaviour)."""
    import rclpy

    from seal_monitor.ros.node import SealMonitorNode
    from seal_monitor.ros.params import PARAMS
    from seal_monitor.twin.monitor import load_spec, setpoints_for

    monkeypatch.setenv("ROS_HOME", str(tmp_path))  # the default state file goes there
    for preset in PRESETS:
        path = repo_root / "seal_monitor" / "params" / f"{preset}.yaml"
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        try:
            node = SealMonitorNode(context=ctx, cli_args=["--ros-args", "--params-file",
                                                          str(path)])
            try:
                def gv(name: str, node=node):
                    return node.get_parameter(name).value

                assert gv("preset") == preset and gv("seal_id") == preset
                assert gv("use_angle") == (not preset.startswith("contact"))
                assert gv("state_file") == ""
                for p in PARAMS:
                    assert node.has_parameter(p.name), p.name
                for aid, sp in setpoints_for(load_spec(preset)).items():
                    for fld in ("on_delay_s", "off_delay_s", "latching", "enabled"):
                        assert gv(f"alarms.{aid}.{fld}") == getattr(sp, fld), (preset, aid)
                    for fld in ("setpoint", "deadband"):
                        if node.has_parameter(f"alarms.{aid}.{fld}"):
                            assert gv(f"alarms.{aid}.{fld}") == pytest.approx(
                                getattr(sp, fld), rel=1e-9, abs=0), (preset, aid, fld)
                assert gv("state_file") == "" and str(tmp_path) in node._state_file
                text = path.read_text()
                assert text.count("\n/**:\n  ros__parameters:\n") == 1
            finally:
                node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)


def test_presets_live_healthy_motion_raises_no_alarm(ros_env, tmp_path, repo_root):
    """Nodes started from the shipped parameter files (each in its own process) stay quiet
    under healthy motion and predict a finite gap throughout."""
    params_dir = repo_root / "seal_monitor" / "params"
    nodes: dict[str, NodeProc] = {}
    cases = {p: scenario(**kw) for p, kw in HEALTHY.items()}
    for name in cases:
        nodes[name] = NodeProc(tmp_path, {"stale_s": 60.0}, ros_env, ns=f"/{name}",
                               params_file=params_dir / f"{name}.yaml", name=name)
    drv = Driver()
    try:
        pubs = {}
        for name in cases:
            drv.watch(f"/{name}", state=False)
            pubs[name] = (drv.waveform_pub(f"/{name}", "axial"),
                          drv.waveform_pub(f"/{name}", "angle"))
        drv.wait_matched([p[0] for p in pubs.values()])
        for name in cases:
            drv.wait_node_outputs(f"/{name}")
        nblocks = {}
        for name, (t0, z, a) in cases.items():
            angle = not name.startswith("contact")
            if angle:
                assert drv.spin_until(lambda p=pubs[name][1]: p.get_subscription_count() >= 1,
                                      30.0)
            nblocks[name] = 0
            for i in range(0, z.size, 400):
                if angle:
                    drv.send(pubs[name][1], t0 + i / FS, FS, a[i:i + 400])
                drv.send(pubs[name][0], t0 + i / FS, FS, z[i:i + 400])
                nblocks[name] += 1
        assert drv.spin_until(lambda: all(len(drv.gaps[f"/{n}"]) >= nblocks[n]
                                          for n in cases), 120.0), {
            n: len(drv.gaps[f"/{n}"]) for n in cases}
        drv.spin_for(0.5)
        for name in cases:
            assert drv.alarms[f"/{name}"] == [], (name, [(a.alarm_id, a.text)
                                                         for a in drv.alarms[f"/{name}"]])
            g = np.concatenate([np.frombuffer(m.gap_m, np.float64)
                                for m in drv.gaps[f"/{name}"]])
            assert g.size == cases[name][1].size and np.isfinite(g).all(), name
            assert all(m.seal_id == name for m in drv.gaps[f"/{name}"])
    finally:
        drv.close()
        rcs = {name: n.stop() for name, n in nodes.items()}
    assert all(rc == 0 for rc in rcs.values()), {n: nodes[n].output()[-2000:] for n in rcs
                                                  if rcs[n]}
