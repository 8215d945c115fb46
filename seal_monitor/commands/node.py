"""``seal-monitor node``: the live digital-twin ROS 2 node (also ``ros2 run seal_monitor
seal_monitor_node``); with ``--seals plant.yaml``, one node per seal of the plant file, all in
this one process."""

from __future__ import annotations

import argparse

HELP = """Run the live digital-twin ROS 2 node for one seal (or, with --seals, for each seal
of a plant file, all in this one process).

Subscribes rotor/axial_displacement and rotor/angle (seal_monitor_msgs/Waveform blocks),
publishes seal/gap, seal/alarms, seal/alarm_state (latched) and /diagnostics, and offers the
services seal/alarm/acknowledge, seal/alarm/reset and seal/alarm/shelve. Parameters go after
--ros-args, e.g.
  seal-monitor node --ros-args -p preset:=n370 -p seal_id:=k1_de -r __ns:=/train_a/k1_de
  seal-monitor node --ros-args --params-file seal_monitor/params/n370.yaml
  seal-monitor node --seals seal_monitor/params/tandem_example.yaml
Stops cleanly (alarm state written, exit 0) on SIGINT or SIGTERM; a bad configuration is
refused in one line (exit 2)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--seals PLANT.yaml``; ROS arguments go after ``--ros-args``."""
    parser.add_argument(
        "--seals", metavar="PLANT.yaml",
        help="run one seal monitor per entry of this plant file (namespace and parameters "
             "per seal; docs/node.md, 'Many seals in one process'); --ros-args then apply "
             "to every seal")


def run(args: argparse.Namespace) -> int:
    """Run the node (or the plant's nodes) until SIGINT/SIGTERM."""
    ros_args = list(getattr(args, "ros_args", []) or [])
    seals = getattr(args, "seals", None)
    if seals:
        from ..ros.plant import main as plant_main

        return plant_main(seals, ros_args)
    from ..ros.node import main

    return main(ros_args)
