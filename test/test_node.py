"""The live node in its own process, fed over DDS; compared with the offline monitor."""

from __future__ import annotations

import array
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros

FS = 20000.0
VENV_BIN = Path(sys.executable).parent


def _signal(f_hz: float, amp: float, n: int) -> np.ndarray:
    t = np.arange(n) / FS
    env = np.minimum(t / 0.02, 1.0)
    return amp * env * np.sin(2 * np.pi * f_hz * t)


def _start_node(params: list[str], ros_env: dict[str, str]) -> subprocess.Popen:
    exe = VENV_BIN / "seal-monitor"
    return subprocess.Popen([str(exe), "node", "--ros-args", *params], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _stop(proc: subprocess.Popen) -> tuple[int, str]:
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return proc.returncode, err


def _spin_until(node, cond, timeout_s: float) -> bool:
    import rclpy

    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            return False
        rclpy.spin_once(node, timeout_sec=0.05)
    return True


def test_node_gap_matches_offline_engine_and_state_is_latched(ros_env):
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from seal_monitor_msgs.msg import AlarmState, GapPrediction, SealAlarm, Waveform

    from seal_monitor.monitor import MonitorConfig, SealMonitor, load_spec

    z = _signal(2450.0 / (2 * np.pi), 120e-6, 8000)  # contact seal in its separation band
    block = 400
    proc = _start_node(["-p", "preset:=contact_compressor", "-p", "seal_id:=test_seal",
                        "-p", "use_angle:=false"], ros_env)
    os.environ.update(ros_env)
    rclpy.init()
    node = rclpy.create_node("test_driver")
    try:
        qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_ALL,
                         reliability=ReliabilityPolicy.RELIABLE)
        pub = node.create_publisher(Waveform, "rotor/axial_displacement", qos)
        gaps: list = []
        alarms: list = []
        node.create_subscription(GapPrediction, "seal/gap", gaps.append, qos)
        node.create_subscription(SealAlarm, "seal/alarms", alarms.append, qos)
        assert _spin_until(node, lambda: pub.get_subscription_count() >= 1
                           and node.count_publishers("seal/gap") >= 1, 60.0), \
            "node did not come up"
        nblocks = z.size // block
        for i in range(nblocks):
            msg = Waveform()
            t0 = 100.0 + i * block / FS
            msg.header.stamp.sec = int(t0)
            msg.header.stamp.nanosec = int(round((t0 - int(t0)) * 1e9))
            msg.header.frame_id = "probe"
            msg.sample_rate_hz = FS
            msg.samples = array.array("d", z[i * block:(i + 1) * block].tobytes())
            pub.publish(msg)
        assert _spin_until(node, lambda: len(gaps) >= nblocks, 120.0), f"got {len(gaps)}"
        assert len(gaps) == nblocks
        live = np.concatenate([np.frombuffer(g.gap_m, np.float64) for g in gaps])
        stamps = [g.header.stamp.sec + g.header.stamp.nanosec * 1e-9 for g in gaps]
        assert stamps == pytest.approx([100.0 + i * block / FS for i in range(nblocks)],
                                       abs=1e-9)
        # offline: same samples, other block size
        mon = SealMonitor(load_spec("contact_compressor"),
                          MonitorConfig(seal_id="test_seal", use_angle=False))
        off, off_alarms = [], []
        for i in range(0, z.size, 1000):
            for o in mon.push_axial(100.0 + i / FS, FS, z[i:i + 1000]):
                off.append(o.gap_m)
                off_alarms += [(e.alarm_id, e.event.value, round(e.t_s, 9)) for e in o.events]
        np.testing.assert_allclose(live, np.concatenate(off), rtol=0, atol=1e-15)
        assert _spin_until(node, lambda: len(alarms) >= 1, 10.0)
        kinds = {a.alarm_id for a in alarms if a.active}
        assert "STATOR_RING_SEPARATION.DANGER" in kinds
        sep = [a for a in alarms if a.alarm_id == "STATOR_RING_SEPARATION.ALERT" and a.active]
        onset = sep[0].header.stamp.sec + sep[0].header.stamp.nanosec * 1e-9
        off_onset = [t for a, ev, t in off_alarms
                     if a == "STATOR_RING_SEPARATION.ALERT" and ev == "RAISED"][0]
        assert onset == pytest.approx(off_onset, abs=1e-6)  # measurement time, not wall time
        # a late joiner gets the standing alarms at once (transient local)
        states: list = []
        late = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(AlarmState, "seal/alarm_state", states.append, late)
        assert _spin_until(node, lambda: len(states) >= 1, 20.0)
        assert any(a.alarm_id == "STATOR_RING_SEPARATION.DANGER" for a in states[-1].alarms)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        rc, err = _stop(proc)
    assert rc == 0, err
