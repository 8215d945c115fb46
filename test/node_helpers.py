"""Helpers for the tests that start the seal_monitor node as a process of its own."""

from __future__ import annotations

import signal
import subprocess
import sys
from collections.abc import Mapping, Sequence

import pytest

import ros_peers

#: How long the node may take to exit after the signal [s].
STOP_TIMEOUT_S = 20


def check_node_starts_and_stops(
    command: Sequence[str], env: Mapping[str, str], ros_env: Mapping[str, str], sig: signal.Signals
) -> None:
    """Start the node with ``command`` (in ``env``); once ``/seal_monitor`` is in the ROS graph
    (asked by a :mod:`ros_peers` process in ``ros_env``), send ``sig``: the node must exit 0
    within :data:`STOP_TIMEOUT_S` with no traceback on stderr. The node never outlives this."""
    node = subprocess.Popen(
        list(command),
        env=dict(env),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        probe = subprocess.run(
            [sys.executable, ros_peers.__file__, "wait-node", "seal_monitor"],
            env=dict(ros_env),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert probe.returncode == 0, f"node not in the graph:\n{probe.stderr}"
        node.send_signal(sig)
        _, err = node.communicate(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        node.kill()
        _, err = node.communicate()
        pytest.fail(f"node did not stop within {STOP_TIMEOUT_S} s of {sig.name}:\n{err}")
    finally:
        if node.poll() is None:
            node.kill()
            node.communicate()
    assert node.returncode == 0, f"exit {node.returncode} after {sig.name}:\n{err}"
    assert "Traceback" not in err, err
