"""``seal-monitor watch``: a live console for one or more running seal_monitor nodes."""

from __future__ import annotations

import argparse

HELP = """Show what running seal_monitor nodes say, per seal: the minimum gap, lift-off,
margin to the contact line, standing alarms (kind.level, acknowledged or not, shelved,
latched), the twin's status from /diagnostics and the age of the data.

On a terminal it is a status screen redrawn in place (at most 100 columns, a few redraws a
second), a block per seal and the newest alarm events below. With --plain, or when standard
output is not a terminal (a pipe, a file), it prints scrolling lines instead: the standing
alarms on start (from the latched seal/alarm_state topic), each alarm event on seal/alarms as
it arrives, the twin's status when it changes, and every --period seconds a line of gap
statistics per seal. Times are ISO-8601 UTC (measurement time).

  seal-monitor watch                                   the node in the root namespace
  seal-monitor watch --ns /train_a/k1_de --ns /train_a/k1_nde
  seal-monitor watch --plain | tee watch.log

Waits up to --timeout for every seal's node to appear (exit 1 if one does not), then runs
until Ctrl-C / SIGTERM (exit 0) or for --duration seconds. Never reads standard input."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--ns (repeatable), --plain, --duration, --timeout, --period."""
    parser.add_argument("--ns", action="append", default=None, metavar="NS",
                        help="namespace of a seal's node (repeat for several; default /)")
    parser.add_argument("--plain", action="store_true", default=None,
                        help="scrolling lines, not the status screen (the default when "
                             "standard output is not a terminal)")
    parser.add_argument("--duration", type=float, default=0.0, metavar="S",
                        help="stop after S seconds (default 0: until Ctrl-C)")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="S",
                        help="wait this long for the nodes to appear (default 10 s)")
    parser.add_argument("--period", type=float, default=1.0, metavar="S",
                        help="seconds of each gap statistics window (default 1)")


def run(args: argparse.Namespace) -> int:
    """Watch until stopped; 1 when a seal's node could not be found."""
    from ..ros.watch import run_watch

    return run_watch(args.ns or ["/"], timeout_s=args.timeout, duration_s=args.duration,
                     period_s=max(args.period, 0.05), plain=args.plain,
                     ros_args=getattr(args, "ros_args", None) or [])
