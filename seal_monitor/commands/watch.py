"""``seal-monitor watch``: a live console for one or more running seal_monitor nodes."""

from __future__ import annotations

import argparse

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
    from ..ros.watch import run_watch

    return run_watch(args.ns or ["/"], timeout_s=args.timeout, duration_s=args.duration,
                     period_s=max(args.period, 0.05),
                     ros_args=getattr(args, "ros_args", None) or [])
