"""Shared body of the subcommands that are not implemented in this build yet."""

from __future__ import annotations

import sys


def not_implemented(name: str) -> int:
    """Say that ``seal-monitor <name>`` is not implemented yet; returns exit status 2."""
    print(f"seal-monitor {name}: not implemented in this build yet", file=sys.stderr)
    return 2
