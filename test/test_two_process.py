"""Two processes over DDS: every Waveform block arrives, in order, with its samples intact.

One process publishes N blocks on ``rotor/axial_displacement`` (reliable, keep-all) once it has
matched the subscriber; the other receives them as raw CDR, exactly as they crossed the wire.
The test decodes them with rclpy and with rosbags and compares with what was sent.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ros_peers

pytestmark = pytest.mark.ros

N_BLOCKS = 200
PEERS = Path(ros_peers.__file__).resolve()


def _finish(proc: subprocess.Popen, name: str, timeout_s: float) -> tuple[int, str]:
    """Wait for ``proc`` [s]; kill it on timeout. Returns (exit status, its stderr)."""
    try:
        _, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"{name} did not finish within {timeout_s} s:\n{err}")
    return proc.returncode, err


def test_waveform_blocks_cross_processes(tmp_path: Path, ros_env: dict[str, str]) -> None:
    out = tmp_path / "received.bin"
    receiver = subprocess.Popen(
        [sys.executable, str(PEERS), "receive", str(N_BLOCKS), str(out)],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    publisher = subprocess.Popen(
        [sys.executable, str(PEERS), "publish", str(N_BLOCKS)],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    rc_pub, err_pub = _finish(publisher, "publisher", 120)
    rc_sub, err_sub = _finish(receiver, "receiver", 120)
    assert rc_pub == 0, f"publisher exit {rc_pub}:\n{err_pub}"
    assert rc_sub == 0, f"receiver exit {rc_sub}:\n{err_sub}"

    from rclpy.serialization import deserialize_message
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from seal_monitor_msgs.msg import Waveform

    store = get_typestore(Stores.ROS2_JAZZY)
    msg_file = Path(__file__).resolve().parent.parent / "msg" / "Waveform.msg"
    store.register(
        get_types_from_msg(msg_file.read_text(encoding="utf-8"), "seal_monitor_msgs/msg/Waveform")
    )

    raws = ros_peers.read_raw_file(out)
    assert len(raws) == N_BLOCKS
    for i, raw in enumerate(raws):
        sec, nanosec = ros_peers.block_stamp(i)
        expected = ros_peers.block_samples(i)
        msg = deserialize_message(raw, Waveform)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (sec, nanosec), (
            f"block {i} out of order"
        )
        assert msg.header.frame_id == ros_peers.FRAME_ID
        assert msg.sample_rate_hz == ros_peers.SAMPLE_RATE_HZ
        assert np.array_equal(np.frombuffer(msg.samples, dtype=np.float64), expected)
        # Wire bytes are exact CDR: rosbags (registered from the .msg text) decodes them as-is.
        rb = store.deserialize_cdr(raw, "seal_monitor_msgs/msg/Waveform")
        assert (rb.header.stamp.sec, rb.header.stamp.nanosec) == (sec, nanosec)
        assert np.array_equal(rb.samples, expected)
    assert re.search(rf"{N_BLOCKS} blocks sent and acknowledged", err_pub)
