"""``seal-monitor demo``: placeholder until its issue lands."""

from __future__ import annotations

import argparse

from seal_monitor.commands._placeholder import not_implemented

HELP = """Replay a shipped bag into the live node and print predicted gap and alarms.

Not implemented in this build yet."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options yet."""


def run(args: argparse.Namespace) -> int:
    """Not implemented yet: says so and returns 2."""
    return not_implemented("demo")
