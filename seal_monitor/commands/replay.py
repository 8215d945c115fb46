"""``seal-monitor replay BAG...``: publish recorded Waveform topics live, as ros2 bag play."""

from __future__ import annotations

import argparse
import sys
import threading
from typing import Any

HELP = """Publish the seal_monitor_msgs/Waveform topics of one or several bags (merged in time
order) into the live ROS 2 graph, paced on the bags' receive times, as `ros2 bag play` would.

The serialized messages are published unchanged. QoS: the offered profiles recorded in the
bag, else reliable, volatile, keep-last 100. With --clock, /clock (rosgraph_msgs/Clock) carries
the playback time for nodes run with use_sim_time:=true. At the end (or on SIGINT/SIGTERM) it
prints the achieved timing error: mean, 99th percentile and maximum lateness of the
publications against the bag's timing.

examples:
  seal-monitor replay bags/n370_separation_800hz --clock --wait-subscribers 1
  seal-monitor replay run1 run2 --rate 0.5 --topics /rotor/axial_displacement
  seal-monitor replay bag --remap /rotor/angle:=/probe/tilt --namespace pump1 --loop

exit status: 0 replayed (also when stopped by SIGINT/SIGTERM); 1 the bag cannot be replayed
(not found, not a bag, no Waveform topic: the message lists what it holds; other message
types) or ROS failed; 2 usage error; 3 the bag is damaged: its readable part was replayed;
4 --wait-subscribers not reached within --wait-timeout (nothing published)."""

PROG = "seal-monitor replay"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``seal-monitor replay``."""
    parser.add_argument("bags", nargs="+", metavar="BAG", help="bag(s) to replay, merged")
    parser.add_argument("--rate", type=float, default=1.0, metavar="R",
                        help="playback rate (default 1: real time)")
    parser.add_argument("--loop", action="store_true", help="play again from the start")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the bag")
    parser.add_argument("--topics", nargs="+", metavar="T",
                        help="bag topics to play (default: every Waveform topic)")
    parser.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                        help="publish bag topic FROM as TO (repeatable)")
    parser.add_argument("--clock", nargs="?", type=float, const=40.0, default=None,
                        metavar="HZ", help="publish /clock (default 40 Hz when given)")
    parser.add_argument("--namespace", default="", metavar="NS",
                        help="publish every topic under /NS (not /clock)")
    parser.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                        help="start only once every topic has N subscribers")
    parser.add_argument("--wait-timeout", type=float, default=30.0, metavar="S",
                        help="give up waiting for subscribers after S seconds (default 30)")
    parser.add_argument("--quiet", action="store_true",
                        help="print only errors and the final summary line")


def _error(text: str) -> None:
    print(f"{PROG}: error: {text}", file=sys.stderr)


def replay(opts: Any, *, log: Any = print, stop: threading.Event | None = None) -> Any:
    """Plan the replay from the bags (``seal_monitor.bags.replay``) and publish it
    (``seal_monitor.ros.replay``); returns the ``ReplayReport``.

    Raises ``seal_monitor.bags.BagError`` (bag problems, before anything is published),
    ``NoSubscribers``, ``ValueError`` (bad options). A bag damaged part-way is played as far
    as it can be read; the report's ``damage`` says what was lost.
    """
    from seal_monitor.bags.replay import Lateness, ReplayReport, plan_replay
    from seal_monitor.ros.replay import publish

    rep = ReplayReport()
    plan = plan_replay(opts)
    try:
        publish(plan, opts, rep, Lateness(), log=log, stop=stop)
    finally:
        plan.close()
    return rep


def run(args: argparse.Namespace) -> int:
    """Replay; returns the exit status (see HELP)."""
    try:
        from seal_monitor import bags
        from seal_monitor.bags.replay import ReplayOptions, parse_remap
        from seal_monitor.ros.replay import NoSubscribers
    except Exception as err:  # a broken install is reported, not traced
        _error(f"cannot load the replay tools: {type(err).__name__}: {err}")
        return 1
    try:
        remaps = dict(parse_remap(r) for r in args.remap)
    except ValueError as err:
        _error(str(err))
        return 2
    if args.wait_subscribers < 0 or not args.wait_timeout > 0:
        _error("--wait-subscribers must be >= 0 and --wait-timeout > 0")
        return 2
    opts = ReplayOptions(
        bags=args.bags, rate=args.rate, loop=args.loop, start_offset_s=args.start_offset,
        topics=args.topics, remaps=remaps, clock_hz=args.clock, namespace=args.namespace,
        wait_subscribers=args.wait_subscribers, wait_timeout_s=args.wait_timeout,
        quiet=args.quiet, ros_args=list(getattr(args, "ros_args", []) or []),
    )

    def log(text: str) -> None:
        print(text, flush=True)

    try:
        rep = replay(opts, log=log)
    except (bags.BagTopicMissing, bags.BagTypeMismatch) as err:
        _error(f"{err}. Nothing replayed.")
        return 1
    except bags.BagError as err:
        _error(str(err))
        return 1
    except NoSubscribers as err:
        _error(str(err))
        return 4
    except ValueError as err:
        _error(str(err))
        return 2
    except KeyboardInterrupt:
        return 0
    except Exception as err:  # never a traceback for the user
        _error(f"replay failed: {type(err).__name__}: {err}")
        return 1
    print(rep.summary(), flush=True)
    if rep.unacknowledged:
        _error(f"not every subscriber acknowledged the last messages on "
               f"{', '.join(rep.unacknowledged)}")
    if rep.damage:
        _error(f"the bag is damaged; its readable part was replayed. {rep.damage}")
        return 3
    return 0
