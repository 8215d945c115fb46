"""``seal-monitor node``: the live digital-twin ROS 2 node (also ``ros2 run seal_monitor
seal_monitor_node``)."""

from __future__ import annotations

import argparse

HELP = """Run the live digital-twin ROS 2 node for one seal.

Subscribes rotor/axial_displacement and rotor/angle (seal_monitor_msgs/Waveform blocks),
publishes seal/gap, seal/alarms, seal/alarm_state (latched) and /diagnostics, and offers the
services seal/alarm/acknowledge, seal/alarm/reset and seal/alarm/shelve. Parameters go after
--ros-args, e.g.
  seal-monitor node --ros-args -p preset:=n370 -p seal_id:=k1_de -r __ns:=/train_a/k1_de
  seal-monitor node --ros-args --params-file seal_monitor/params/n370.yaml
Stops cleanly (alarm state written, exit 0) on SIGINT or SIGTERM."""

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options of its own: ROS arguments go after ``--ros-args``."""


def run(args: argparse.Namespace) -> int:
    """Run the node until SIGINT/SIGTERM."""
    from ..ros.node import main

    return main(list(getattr(args, "ros_args", []) or []))
