"""Topic names in bags: qualifying a relative name, matching a requested name to a recorded one.

The node's relative names (``rotor/angle``, ...) are in :mod:`seal_monitor.twin.names`; a bag
records them fully qualified (``/rotor/angle``, ``/pump1/rotor/angle``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

__all__ = ["match_topic", "qualify_topic"]

_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def qualify_topic(name: str, namespace: str = "") -> str:
    """Fully qualified topic name: ``rotor/angle`` in namespace ``pump1`` is ``/pump1/rotor/angle``.

    An absolute name (leading ``/``) is returned as is. Raises :class:`ValueError` on names ROS
    refuses.
    """
    if not name:
        msg = "empty topic name"
        raise ValueError(msg)
    if name.startswith("/"):
        full = name
    else:
        ns = namespace.strip("/")
        full = f"/{ns}/{name}" if ns else f"/{name}"
    tokens = full.strip("/").split("/")
    if full.endswith("/") or any(not _TOKEN.match(tok) for tok in tokens):
        msg = f"invalid topic name {full!r} (tokens of letters, digits and _ separated by /)"
        raise ValueError(msg)
    return full


def match_topic(requested: str, available: Sequence[str]) -> list[str]:
    """The recorded topics ``requested`` may mean: itself, with a leading ``/``, or every
    ``.../requested`` (a relative name under any namespace)."""
    if requested in available:
        return [requested]
    if not requested.startswith("/") and f"/{requested}" in available:
        return [f"/{requested}"]
    if not requested.startswith("/"):
        return sorted(t for t in available if t.endswith(f"/{requested}"))
    return []
