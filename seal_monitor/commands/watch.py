"""``seal-monitor watch``: a live console for one or more running seal_monitor nodes."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from typing import Any

HELP = """Print what running seal_monitor nodes say, as it arrives: first the standing alarms
of each seal (from the latched seal/alarm_state topic), then each alarm event on seal/alarms,
and once a second a line of gap statistics per seal from seal/gap (min, mean and max of the
predicted gap over that second, blocks and samples, rejected samples, standing alarms).

  seal-monitor watch                                   the node in the root namespace
  seal-monitor watch --ns /train_a/k1_de --ns /train_a/k1_nde

Waits up to --timeout for every seal's node to appear (exit 1 if one does not), then runs
until Ctrl-C / SIGTERM (exit 0) or for --duration seconds. Never reads standard input."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--ns (repeatable), --duration, --timeout, --period."""
    parser.add_argument("--ns", action="append", default=None, metavar="NS",
                        help="namespace of a seal's node (repeat for several; default /)")
    parser.add_argument("--duration", type=float, default=0.0, metavar="S",
                        help="stop after S seconds (default 0: until Ctrl-C)")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="S",
                        help="wait this long for the nodes to appear (default 10 s)")
    parser.add_argument("--period", type=float, default=1.0, metavar="S",
                        help="seconds between gap statistics lines (default 1)")


def run(args: argparse.Namespace) -> int:
    """Watch until stopped; 1 when a seal's node could not be found."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..ros.watch import Watcher

    namespaces = args.ns or ["/"]
    stop: list[int] = []

    def on_signal(signum: int, _frame: Any) -> None:
        stop.append(signum)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=["seal_monitor_watch", *(getattr(args, "ros_args", None) or [])],
               signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = Watcher(namespaces, period_s=max(args.period, 0.05),
                       name=f"seal_monitor_watch_{os.getpid()}")
        deadline = time.monotonic() + args.timeout
        while not stop and not node.ready() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        missing = [ns for ns in namespaces if ns not in node.found()]
        if missing and not stop:
            print(f"seal-monitor watch: no seal_monitor node found in {', '.join(missing)} "
                  f"within {args.timeout:g} s (namespace, ROS_DOMAIN_ID?)", file=sys.stderr)
            return 1
        for view in node.views.values():
            if view.state is None:
                node.say(f"[{node.label(view)}] standing alarms not received yet")
        node.start()
        end = time.monotonic() + args.duration if args.duration > 0 else float("inf")
        while not stop and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
