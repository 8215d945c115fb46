"""Benchmark 6: start-up, the node from launch to its first GapPrediction (warm: the numba
cache on disk and the film tables already built once), plus where the time goes in the
process (imports, seal model, twin, first block).

The node runs as its own process (``seal-monitor node``, preset n370) on an isolated DDS
domain; this process publishes 20 ms axial blocks from the moment it launches the node and
times the first GapPrediction it receives. Needs the ROS 2 wheels (skipped without them).

    .venv/bin/python bench/bench_startup.py [--runs N]
"""

from __future__ import annotations

import argparse
import array
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import common as C
import numpy as np

PIECES = r"""
import time
t0 = time.perf_counter()
import numpy as np
from seal_monitor.physics import engine
t1 = time.perf_counter()
from seal_monitor.twin.monitor import MonitorConfig, SealMonitor
from seal_monitor.physics.presets import load_preset
t2 = time.perf_counter()
spec = load_preset("n370")
t3 = time.perf_counter()
mon = SealMonitor(spec, MonitorConfig(seal_id="bench", use_angle=False))
t4 = time.perf_counter()
mon.push_axial(100.0, 20000.0, np.zeros(400))
t5 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f} {t3 - t2:.3f} {t4 - t3:.3f} {t5 - t4:.3f}")
"""


def pieces() -> list[float]:
    out = subprocess.run([sys.executable, "-c", PIECES], capture_output=True, text=True,
                         check=True, cwd=C.REPO).stdout.split()
    return [float(x) for x in out]


def node_start(env: dict[str, str], tmp: Path) -> float:
    """Seconds from launching the node to receiving its first GapPrediction."""
    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from seal_monitor_msgs.msg import GapPrediction, Waveform

    exe = Path(sys.executable).parent / "seal-monitor"
    node_env = dict(env)
    node_env["ROS_HOME"] = str(tmp / "ros_home")
    log = (tmp / "node.log").open("w")
    t_launch = time.perf_counter()
    proc = subprocess.Popen([str(exe), "node", "--ros-args", "-p", "preset:=n370", "-p",
                             "seal_id:=bench", "-p", "use_angle:=false"], env=node_env,
                            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    node = rclpy.create_node("bench_startup")
    try:
        qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
        pub = node.create_publisher(Waveform, "rotor/axial_displacement", qos)
        got: list[float] = []
        node.create_subscription(GapPrediction, "seal/gap",
                                 lambda _m: got.append(time.perf_counter()), qos)
        k = 0
        next_send = time.perf_counter()
        while not got:
            now = time.perf_counter()
            if now - t_launch > 120 or proc.poll() is not None:
                raise RuntimeError(f"no GapPrediction (node log: {tmp / 'node.log'})")
            if now >= next_send and pub.get_subscription_count() >= 1:
                t0 = 100.0 + k * C.BLOCK / C.FS_HZ
                msg = Waveform()
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(round(t0 * 1e9)),
                                                                        1_000_000_000)
                msg.header.frame_id = "probe"
                msg.sample_rate_hz = C.FS_HZ
                msg.samples = array.array("d", np.zeros(C.BLOCK).tobytes())
                pub.publish(msg)
                k += 1
                next_send = now + C.BLOCK / C.FS_HZ
            rclpy.spin_once(node, timeout_sec=0.002)
        return got[0] - t_launch
    finally:
        node.destroy_node()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="node launches (the first warms up)")
    args = ap.parse_args(argv)
    print("Benchmark 6: start-up")
    p = min((pieces() for _ in range(3)), key=sum)
    print(C.table([[f"{x:.2f}" for x in p] + [f"{sum(p):.2f}"]],
                  ["import numpy + engine [s]", "import monitor [s]", "load preset (film) [s]",
                   "SealMonitor (twin) [s]", "first 20 ms block [s]", "total [s]"]))
    try:
        import rclpy

        from seal_monitor.ros.env import claim_domain_id, isolated_dds_env
    except ImportError as exc:
        print(f"  node start-up: skipped (ROS 2 not importable: {exc})")
        return
    tmp = Path(tempfile.mkdtemp(prefix="seal_monitor-bench-"))
    claim = claim_domain_id()
    env = isolated_dds_env(claim.domain_id, tmp / "ros_log")
    os.environ.update(env)
    rclpy.init()
    try:
        times = [node_start(env, tmp) for _ in range(args.runs)]
    finally:
        rclpy.try_shutdown()
        claim.release()
    warm = times[1:] or times
    print(f"  node launch -> first GapPrediction: first run {times[0]:.2f} s, warm "
          f"{min(warm):.2f} s best / {max(warm):.2f} s worst of {len(warm)}")


if __name__ == "__main__":
    main()
