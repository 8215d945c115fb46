"""``seal-monitor alarm``: acknowledge, reset or shelve alarms of a running node."""

from __future__ import annotations

import argparse
import getpass
import sys

HELP = """Acknowledge, reset or shelve alarms of a running seal_monitor node (its services
seal/alarm/acknowledge, seal/alarm/reset, seal/alarm/shelve), print the answer and exit 0 when
the node did it, 1 when it refused or could not be reached.

  seal-monitor alarm ack --ns /train_a/k1_de all --operator jo
  seal-monitor alarm reset --ns /train_a/k1_de LOW_GAP.DANGER
  seal-monitor alarm shelve --ns /train_a/k1_de SENSOR_FAULT.ALERT.angle --duration 600
  seal-monitor alarm shelve --ns /train_a/k1_de SENSOR_FAULT.ALERT.angle --duration 0  # unshelve

Alarm ids are <KIND>.<LEVEL>[.<channel>] as in seal/alarm_state (seal-monitor watch shows
them); ack and reset take "all" too. Shelving times are in the node's clock (sim time when it
runs with use_sim_time)."""


def _default_operator() -> str:
    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return ""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """action, alarm id, --ns, --duration, --operator, --timeout."""
    parser.add_argument("action", choices=("ack", "reset", "shelve"),
                        help="ack(nowledge), reset (latched alarms) or shelve")
    parser.add_argument("alarm_id", help='alarm id, e.g. LOW_GAP.DANGER, or "all" (ack, reset)')
    parser.add_argument("--ns", default="/", help="the seal node's namespace (default /)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="shelve: for S seconds (0 < S <= 86400; 0 unshelves)")
    parser.add_argument("--operator", default=_default_operator(),
                        help="operator name kept with the alarm (default: login name)")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="S",
                        help="wait this long for the node and its answer (default 10 s)")


def run(args: argparse.Namespace) -> int:
    """Call the service; 0 when the node succeeded, 1 otherwise."""
    if args.action == "shelve" and args.duration is None:
        print("seal-monitor alarm shelve: --duration S is required (0 unshelves)",
              file=sys.stderr)
        return 1
    if args.action != "shelve" and args.duration is not None:
        print(f"seal-monitor alarm {args.action}: --duration applies to shelve only",
              file=sys.stderr)
        return 1
    from ..ros.alarm_client import call

    res = call(args.action, args.ns, args.alarm_id, duration_s=args.duration,
               operator=args.operator, timeout_s=args.timeout,
               ros_args=getattr(args, "ros_args", None))
    if res.error:
        print(f"seal-monitor alarm {args.action}: {res.error}", file=sys.stderr)
        return 1
    status = "done" if res.success else "refused"
    print(f"{args.action} {args.alarm_id}: {status}: {res.message}")
    if res.alarm_ids:
        print(f"alarms changed: {', '.join(res.alarm_ids)}")
    return 0 if res.success else 1
