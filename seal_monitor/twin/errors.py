"""The twin layer's one error type.

Every exception the twin layer raises on purpose derives from :class:`TwinError`, so a caller
above (bags, ros, commands) can catch the layer's errors in one clause. Existing exceptions
keep their other bases (``StateFileError`` is still a ``ValueError``), so old ``except``
clauses still work.
"""

from __future__ import annotations

__all__ = ["TwinError"]


class TwinError(Exception):
    """Base of the errors the twin layer (monitor, alarms, specs) raises."""
