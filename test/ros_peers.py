"""ROS 2 peer processes for the tests: run as ``python test/ros_peers.py COMMAND ...``.

Each command runs in its own process with the isolated DDS environment the test hands it.
Discovery is always waited for (with a timeout), never slept through.

- ``publish N``: publish N Waveform blocks (:func:`make_block`) on rotor/axial_displacement
  once a subscriber is matched, then wait until every block is acknowledged.
- ``receive N OUT``: receive N Waveform blocks as raw CDR bytes (exactly what crossed the wire)
  and write them to OUT (each as a 4-byte little-endian length, then the bytes).
- ``wait-node NAME``: wait until a node of that name is in the ROS graph.
"""

from __future__ import annotations

import argparse
import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

TOPIC = "rotor/axial_displacement"
FRAME_ID = "axial_probe_de"
SAMPLE_RATE_HZ = 20_000.0
BLOCK_SAMPLES = 1000  # 50 ms at 20 kHz
DISCOVERY_TIMEOUT_S = 20.0
EXIT_NO_PEER = 3


def block_length(index: int) -> int:
    """Samples in block ``index``: mostly full blocks, some empty and some of one sample."""
    if index % 17 == 5:
        return 0
    if index % 13 == 7:
        return 1
    return BLOCK_SAMPLES


def block_stamp(index: int) -> tuple[int, int]:
    """Measurement time of samples[0] of block ``index`` as (sec, nanosec)."""
    t_ns = index * BLOCK_SAMPLES * 1_000_000_000 // int(SAMPLE_RATE_HZ)
    return t_ns // 1_000_000_000, t_ns % 1_000_000_000


def block_samples(index: int) -> np.ndarray:
    """Rotor axial displacement samples of block ``index`` [m], deterministic in ``index``."""
    rng = np.random.default_rng(index)
    return rng.normal(0.0, 5e-6, size=block_length(index))


def make_block(index: int):  # -> seal_monitor_msgs.msg.Waveform
    """Waveform block ``index`` as the publisher sends it."""
    import array

    from seal_monitor_msgs.msg import Waveform

    msg = Waveform()
    msg.header.stamp.sec, msg.header.stamp.nanosec = block_stamp(index)
    msg.header.frame_id = FRAME_ID
    msg.sample_rate_hz = SAMPLE_RATE_HZ
    msg.samples = array.array("d", block_samples(index).tobytes())
    return msg


def read_raw_file(path: Path) -> list[bytes]:
    """The raw messages written by ``receive``."""
    data = path.read_bytes()
    out: list[bytes] = []
    pos = 0
    while pos < len(data):
        (n,) = struct.unpack_from("<I", data, pos)
        out.append(data[pos + 4 : pos + 4 + n])
        pos += 4 + n
    return out


def _qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        depth=1000,
    )


def _wait_for(node, condition: Callable[[], bool], timeout_s: float) -> bool:
    """Spin ``node`` until ``condition()`` holds or ``timeout_s`` [s] passes."""
    import rclpy

    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        rclpy.spin_once(node, timeout_sec=0.05)
    return True


def publish(n: int) -> int:
    """Publish ``n`` blocks once a subscriber is matched; 0 when all were acknowledged."""
    import rclpy
    from rclpy.duration import Duration
    from seal_monitor_msgs.msg import Waveform

    rclpy.init()
    try:
        node = rclpy.create_node("test_waveform_publisher")
        pub = node.create_publisher(Waveform, TOPIC, _qos())
        if not _wait_for(node, lambda: pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT_S):
            print("publisher: no subscriber matched", file=sys.stderr)
            return EXIT_NO_PEER
        for i in range(n):
            pub.publish(make_block(i))
        if not pub.wait_for_all_acked(Duration(seconds=30)):
            print("publisher: not every block was acknowledged", file=sys.stderr)
            return 1
        print(f"publisher: {n} blocks sent and acknowledged", file=sys.stderr)
        node.destroy_node()
        return 0
    finally:
        rclpy.try_shutdown()


def receive(n: int, out: Path, timeout_s: float = 60.0) -> int:
    """Receive ``n`` raw blocks and write them to ``out``; 0 when all ``n`` arrived."""
    import rclpy
    from seal_monitor_msgs.msg import Waveform

    received: list[bytes] = []
    rclpy.init()
    try:
        node = rclpy.create_node("test_waveform_receiver")
        node.create_subscription(Waveform, TOPIC, received.append, _qos(), raw=True)
        if not _wait_for(node, lambda: node.count_publishers(TOPIC) >= 1, DISCOVERY_TIMEOUT_S):
            print("receiver: no publisher appeared", file=sys.stderr)
            return EXIT_NO_PEER
        ok = _wait_for(node, lambda: len(received) >= n, timeout_s)
        with out.open("wb") as f:
            for raw in received:
                f.write(struct.pack("<I", len(raw)))
                f.write(raw)
        print(f"receiver: {len(received)} of {n} blocks", file=sys.stderr)
        node.destroy_node()
        return 0 if ok and len(received) == n else 1
    finally:
        rclpy.try_shutdown()


def wait_node(name: str, timeout_s: float = DISCOVERY_TIMEOUT_S) -> int:
    """0 when a node called ``name`` shows in the graph within ``timeout_s`` [s]."""
    import rclpy

    rclpy.init()
    try:
        node = rclpy.create_node("test_graph_probe")
        found = _wait_for(node, lambda: name in node.get_node_names(), timeout_s)
        print(f"probe: node {name!r} {'found' if found else 'not found'}", file=sys.stderr)
        node.destroy_node()
        return 0 if found else EXIT_NO_PEER
    finally:
        rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    """Command-line entry of the peer processes."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("publish")
    p.add_argument("n", type=int)
    p = sub.add_parser("receive")
    p.add_argument("n", type=int)
    p.add_argument("out", type=Path)
    p = sub.add_parser("wait-node")
    p.add_argument("name")
    args = parser.parse_args(argv)
    if args.command == "publish":
        return publish(args.n)
    if args.command == "receive":
        return receive(args.n, args.out)
    return wait_node(args.name)


if __name__ == "__main__":
    sys.exit(main())
