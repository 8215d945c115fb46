"""``seal-monitor replay`` into the live node (each in its own process, DDS isolated by
conftest): the node gives the same alarms and the same gap as ``analyze`` for every shipped
bag, follows the replayed /clock, and the replay reports its timing error."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from test_analyze import BAGS, EXPECTED, analysed

pytestmark = pytest.mark.ros

VENV_BIN = Path(sys.executable).parent
EXE = str(VENV_BIN / "seal-monitor")
TIMING = re.compile(r"timing error \(lateness\) mean (-?[\d.]+) ms, p99 (-?[\d.]+) ms, "
                    r"max (-?[\d.]+) ms")
#: node parameters of every test run: sim time, a deep queue, no state file carried from one
#: test to the next, no load shedding (the slow cases are processed slower than real time)
NODE_PARAMS = ["-p", "use_sim_time:=true", "-p", "qos.depth:=2000", "-p", "state_file:=none",
               "-p", "max_latency_s:=3600.0", "-p", "channel_skew_s:=10.0",
               "-p", "seal_id:=replay_test"]


def start_node(preset: str, env: dict[str, str], use_angle: bool = True
               ) -> subprocess.Popen:
    """The node as a plant runs it (axial-only when the bag has no angle topic)."""
    return subprocess.Popen([EXE, "node", "--ros-args", "-p", f"preset:={preset}",
                             "-p", f"use_angle:={'true' if use_angle else 'false'}",
                             *NODE_PARAMS], env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(proc: subprocess.Popen) -> tuple[int, str]:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return proc.returncode, out or ""


class Peer:
    """The test's own ROS node: collects what the seal node and the replay publish."""

    def __init__(self, name: str = "replay_test_peer") -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from seal_monitor_msgs.msg import GapPrediction, SealAlarm, Waveform

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        deep = QoSProfile(depth=5000, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE)
        self.gaps: list = []
        self.alarms: list = []
        self.clock: list = []
        self.diag: list = []
        self.waves: list = []
        n = self.node
        self.sub_gap = n.create_subscription(GapPrediction, "/seal/gap", self.gaps.append, deep)
        n.create_subscription(SealAlarm, "/seal/alarms", self.alarms.append, deep)
        n.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, deep)
        n.create_subscription(Clock, "/clock", self.clock.append, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.Waveform = Waveform
        self.deep = deep

    def listen_waveforms(self, topic: str) -> None:
        self.node.create_subscription(self.Waveform, topic, self.waves.append, self.deep)

    def spin_until(self, cond, timeout_s: float, alive=None) -> bool:
        deadline = time.monotonic() + timeout_s
        while not cond():
            if time.monotonic() > deadline or (alive is not None and not alive()):
                return False
            self.ex.spin_once(timeout_sec=0.05)
        return True

    def close(self) -> None:
        import rclpy

        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


@pytest.fixture
def peer(ros_env):
    os.environ.update(ros_env)
    p = Peer()
    yield p
    p.close()


def t_of(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_replay_into_live_node_gives_the_analysis_alarms_and_gap(name, peer, ros_env):
    res, gaps = analysed(name)
    proc = start_node(EXPECTED[name]["preset"], ros_env, use_angle=res.topics["angle"] is not None)
    replay = None
    try:
        assert peer.spin_until(lambda: peer.node.count_subscribers("/rotor/axial_displacement")
                               >= 1 and peer.sub_gap.get_publisher_count() >= 1, 60.0,
                               alive=lambda: proc.poll() is None), "node did not come up"
        replay = subprocess.Popen([EXE, "replay", str(BAGS / name), "--clock",
                                   "--wait-subscribers", "1", "--wait-timeout", "30"],
                                  env=ros_env, stdin=subprocess.DEVNULL,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        n = res.blocks
        assert peer.spin_until(lambda: len(peer.gaps) >= n, 60.0 + 3 * res.wall_s,
                               alive=lambda: proc.poll() is None), f"{len(peer.gaps)} of {n}"
        out, err = replay.communicate(timeout=60)
        assert replay.returncode == 0, err
        peer.spin_until(lambda: False, 0.5)  # events published after the last gap
    finally:
        if replay is not None and replay.poll() is None:
            replay.kill()
        rc, log = stop(proc)
    assert rc == 0, log
    # the same gap, sample by sample (the same engine on the same samples)
    assert len(peer.gaps) == n
    live = np.concatenate([np.frombuffer(g.gap_m, np.float64) for g in peer.gaps])
    np.testing.assert_allclose(live, np.concatenate(gaps), rtol=0, atol=1e-12)
    assert [t_of(g.header.stamp) for g in peer.gaps] == pytest.approx(
        [res.start_time_s + b for b in res.block_table["t_s"]], abs=1e-6)
    # the same alarms, with the same onsets in measurement time
    from seal_monitor.twin.alarms import AlarmKind, AlarmLevel

    raised = [a for a in peer.alarms if a.active]
    live_kinds = {AlarmKind(a.kind).name for a in raised}
    assert live_kinds == {a.kind for a in res.alarms}, [a.text for a in raised]
    live_onsets = sorted((a.alarm_id, round(t_of(a.onset) - res.start_time_s, 6))
                         for a in raised)
    assert live_onsets == sorted((a.alarm_id, round(a.onset_s, 6)) for a in res.alarms)
    for a in raised:
        assert AlarmLevel(a.level).name in ("ALERT", "DANGER")
    assert set(EXPECTED[name]["expect"]) <= live_kinds
    # /clock was published and the node's clock followed it (diagnostics in bag time)
    assert peer.clock, "no /clock received"
    clock_t = [t_of(c.clock) for c in peer.clock]
    assert res.start_time_s - 1 < min(clock_t) and max(clock_t) < res.start_time_s + 10
    diag_t = [t_of(d.header.stamp) for d in peer.diag if d.status]
    assert any(res.start_time_s <= t <= res.start_time_s + res.duration_s + 1
               for t in diag_t), diag_t
    # the replay reported its achieved timing error
    m = TIMING.search(out)
    assert m, out
    mean_ms, p99_ms, max_ms = map(float, m.groups())
    assert -1.0 < mean_ms <= max_ms and p99_ms <= max_ms < 2000.0


def test_replay_topics_remap_namespace_offset_rate_and_sigint(peer, ros_env):
    bag = BAGS / "contact_compressor_separation_390hz"  # one axial topic, 100 blocks, 2 s
    peer.listen_waveforms("/pump1/probe/z")
    p = subprocess.Popen([EXE, "replay", str(bag), "--remap", "rotor/axial_displacement:=probe/z",
                          "--namespace", "pump1", "--start-offset", "1.0", "--rate", "2",
                          "--wait-subscribers", "1", "--topics", "rotor/axial_displacement"],
                         env=ros_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert peer.spin_until(lambda: p.poll() is not None, 60.0)
    out, err = p.communicate()
    assert p.returncode == 0, err
    assert "/rotor/axial_displacement -> /pump1/probe/z" in out
    peer.spin_until(lambda: len(peer.waves) >= 50, 10.0)
    stamps = [t_of(w.header.stamp) for w in peer.waves]
    assert len(stamps) == 50  # the second half (receive time >= 1 s after the start)
    assert stamps == sorted(stamps) and stamps[0] == pytest.approx(1.7e9 + 1.0, abs=1e-6)
    assert re.search(r"in (0\.\d+|1\.0\d) s wall", out), out  # 1 s of bag at rate 2
    # loop until SIGINT: stops cleanly, exit 0, summary printed
    p = subprocess.Popen([EXE, "replay", str(bag), "--loop", "--clock", "100", "--quiet"],
                         env=ros_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert peer.spin_until(lambda: len(peer.clock) >= 20, 30.0, alive=lambda: p.poll() is None)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    assert "replay interrupted" in out and TIMING.search(out) and "Traceback" not in err


def test_replay_refuses_bags_it_cannot_play_and_waits_for_subscribers(tmp_path, ros_env):
    real = Path("/work/shared/real-bags/sqlite3-talker")
    if real.is_dir():
        p = subprocess.run([EXE, "replay", str(real)], env=ros_env, capture_output=True,
                           text=True, timeout=60, stdin=subprocess.DEVNULL)
        assert p.returncode == 1 and "holds no seal_monitor_msgs/msg/Waveform" in p.stderr
        assert "/topic (std_msgs/msg/String" in p.stderr and "Traceback" not in p.stderr
    p = subprocess.run([EXE, "replay", str(BAGS / "contact_compressor_healthy"),
                        "--namespace", "nobody_listens", "--wait-subscribers", "1",
                        "--wait-timeout", "1"], env=ros_env, capture_output=True, text=True,
                       timeout=60, stdin=subprocess.DEVNULL)
    assert p.returncode == 4, p.stderr
    assert "nothing was published" in p.stderr and "Traceback" not in p.stderr
    p = subprocess.run([EXE, "replay", str(BAGS / "contact_compressor_healthy"), "--rate", "0"],
                       env=ros_env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "rate must be > 0" in p.stderr


def test_demo_runs_without_stdin_and_with_home_unwritable(tmp_path, ros_env):
    """The README's main job, on short cuts of the two N370 bags (same scenarios, 0.6 s)."""
    import importlib.util

    from seal_monitor.bags import write_scenario_bag

    spec = importlib.util.spec_from_file_location("make_bags", BAGS.parent / "scripts"
                                                  / "make_bags.py")
    mk = importlib.util.module_from_spec(spec)
    sys.modules["make_bags"] = mk  # dataclasses look their module up
    spec.loader.exec_module(mk)
    for b in mk.BAGS:
        if b.name in ("n370_healthy", "n370_separation_800hz"):
            write_scenario_bag(tmp_path / "bags" / b.name, b.scenario.replace(duration_s=0.6),
                               storage=b.storage)
    env = {k: v for k, v in ros_env.items() if not k.startswith(("ROS_", "FASTRTPS_"))}
    env["HOME"] = str(tmp_path / "no" / "such" / "home")  # HOME unusable
    p = subprocess.run([EXE, "demo", "--bags-dir", str(tmp_path / "bags")], env=env,
                       stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    out = p.stdout
    assert "== n370_healthy" in out and "== n370_separation_800hz" in out
    assert re.search(r"t=  0-1  s  gap min \d\.\d+ um", out), out
    assert "ALARM RAISED  t=0.09" in out and "ROTOR_RING_SEPARATION DANGER" in out
    assert TIMING.search(out) and "== summary" in out
    healthy = [ln for ln in out.splitlines() if ln.strip().startswith("n370_healthy ")]
    assert healthy and "30 blocks" in healthy[0] and "alarms: none" in healthy[0]
    sep = [ln for ln in out.splitlines() if ln.strip().startswith("n370_separation_800hz ")]
    assert sep and "ROTOR_RING_SEPARATION DANGER x1" in sep[0]
    assert not (tmp_path / "no").exists()
