"""The ``seal-monitor`` console script: argparse front end over ``seal_monitor.commands``.

Each subcommand lives in ``seal_monitor/commands/<name>.py`` and exposes ``HELP: str``,
``add_arguments(parser)`` and ``run(args) -> int``. A command module is imported only when that
command runs (or its ``--help`` is asked for), so ``seal-monitor --help`` is fast and offline
commands never import rclpy.

ROS arguments (``--ros-args ... [--]``, as ``ros2 run`` and launch files pass them) are split off
before argparse sees the command line and handed to the command as ``args.ros_args``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from types import ModuleType

from seal_monitor import __version__

PROG = "seal-monitor"

#: Subcommands and their one-line help, in the order ``--help`` lists them. The module
#: ``seal_monitor.commands.<name>`` implements each.
COMMANDS: dict[str, str] = {
    "node": "run the live digital-twin ROS 2 node (also installed as seal_monitor_node)",
    "simulate": "generate synthetic rotor-motion scenarios and write them to a bag",
    "analyze": "run the twin offline over a recorded bag and report gap and alarms",
    "fleet": "analyse many seals over many bags on Dask: fleet table, trend, risk report",
    "replay": "publish a recorded bag's waveforms over DDS, as the probes would",
    "presets": "list and show the shipped seal presets",
    "validate": ("run the paper's cases through the twin and regenerate docs/validation.md "
                 "(check a seal file with presets --check)"),
    "envelope": "compute the operating envelope (safe rotor motion) of a seal",
    "watch": "print predicted gap and alarms from a running node as they arrive",
    "alarm": "acknowledge, shelve or reset alarms of a running node",
    "opcua": "serve running nodes' gap, status and alarms over OPC UA (Alarms & Conditions)",
    "demo": "replay a shipped bag into the live node and watch the results",
}

DESCRIPTION = (
    "Digital twin of a turbomachinery mechanical seal: predicts the face gap from measured "
    "rotor motion and raises alarms, live over ROS 2 or offline over recorded bags."
)


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Split ``argv`` into (own arguments, ROS arguments).

    The ROS arguments run from ``--ros-args`` up to and including a closing ``--`` (or to the
    end); several ``--ros-args`` blocks are allowed. Arguments after a closing ``--`` are the
    command's own again.
    """
    own: list[str] = []
    ros: list[str] = []
    in_ros = False
    for arg in argv:
        if arg == "--ros-args":
            in_ros = True
            ros.append(arg)
        elif in_ros and arg == "--":
            in_ros = False
            ros.append(arg)
        elif in_ros:
            ros.append(arg)
        else:
            own.append(arg)
    return own, ros


def _find_command(argv: Sequence[str]) -> str | None:
    """The subcommand named on the command line (the first non-option argument), if known."""
    for arg in argv:
        if not arg.startswith("-"):
            return arg if arg in COMMANDS else None
    return None


def load_command(name: str) -> ModuleType | None:
    """Import ``seal_monitor.commands.<name>``; None when that module is not in this build."""
    module_name = f"seal_monitor.commands.{name}"
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            return None
        raise


def _not_available(args: argparse.Namespace) -> int:
    print(f"{PROG} {args.command}: not available in this build", file=sys.stderr)
    return 2


def build_parser(selected: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; only the ``selected`` command's module is imported and configured."""
    parser = argparse.ArgumentParser(prog=PROG, description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for name, one_line in COMMANDS.items():
        if name != selected:
            sub.add_parser(name, help=one_line, add_help=False)
            continue
        module = load_command(name)
        if module is None:
            cmd = sub.add_parser(
                name, help=one_line, description=f"{one_line}. Not available in this build."
            )
            cmd.set_defaults(func=_not_available)
            continue
        cmd = sub.add_parser(
            name,
            help=one_line,
            description=getattr(module, "HELP", one_line),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(cmd)
        cmd.set_defaults(func=module.run, _parser=cmd)
    return parser


def default_ament_prefix_path() -> None:
    """Make this Python's prefix the ament prefix when none is set and it holds an ament index.

    The venv route (scripts/dev.sh) installs seal_monitor_msgs and seal_monitor's share/ files
    into the venv itself, so ``ament_index_python`` finds them without anything sourced. A
    sourced ROS 2 workspace sets ``AMENT_PREFIX_PATH`` itself and is left alone.
    """
    if not os.environ.get("AMENT_PREFIX_PATH") and os.path.isdir(
        os.path.join(sys.prefix, "share", "ament_index")
    ):
        os.environ["AMENT_PREFIX_PATH"] = sys.prefix


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``seal-monitor``; returns the process exit status."""
    default_ament_prefix_path()
    raw = list(sys.argv[1:] if argv is None else argv)
    own, ros_args = split_ros_args(raw)
    parser = build_parser(_find_command(own))
    args, extra = parser.parse_known_args(own)
    if extra:  # the command's own usage, not the top level's
        getattr(args, "_parser", parser).error(f"unrecognized arguments: {' '.join(extra)}")
    if args.command is None:
        parser.print_help()
        return 2
    args.ros_args = ros_args
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130


def node_main() -> int:
    """Entry point of the ROS executable ``seal_monitor_node``: ``seal-monitor node ...``."""
    return main(["node", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
