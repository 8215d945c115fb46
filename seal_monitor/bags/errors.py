"""The bag layer's errors: every bag problem is a :class:`BagError`.

``str(err)`` is a complete sentence for a person; a command catches :class:`BagError`, prints it
and exits non-zero. Lower errors (rosbags, the mcap library, SQLite, the file system) are
re-raised as one of these, ``from err`` where the cause helps.

- :class:`BagNotFound`, :class:`BagUnsupported`: opening (no such path; not a bag we read).
- :class:`BagCorrupt`: part of a bag (or all of it) cannot be read; what was lost is a tuple of
  :class:`LostData`.
- :class:`BagTopicMissing`, :class:`BagTypeMismatch`: the topics asked for.
- :class:`BagWriteError`, :class:`BagExists`: writing.
- :class:`MessageDefinitionsNotFound`: the ``seal_monitor_msgs`` .msg files are missing.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

__all__ = [
    "BagCorrupt",
    "BagError",
    "BagExists",
    "BagNotFound",
    "BagTopicMissing",
    "BagTypeMismatch",
    "BagUnsupported",
    "BagWriteError",
    "LostData",
    "MessageDefinitionsNotFound",
]


class BagError(Exception):
    """Base of every bag problem; ``str(err)`` is a complete sentence for a person."""

    def __init__(self, message: str, *, path: str | os.PathLike[str] | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.path = None if path is None else str(path)

    def __str__(self) -> str:
        return self.message


class BagNotFound(BagError):
    """The path does not exist."""


class BagUnsupported(BagError):
    """The path exists but is not a bag in a format this layer reads."""


class MessageDefinitionsNotFound(BagError):
    """The ``seal_monitor_msgs`` .msg files could not be found."""


class BagWriteError(BagError):
    """Writing a bag failed."""


class BagExists(BagWriteError):
    """The output path exists and overwriting was not asked for (or it is not a bag)."""


@dataclass(frozen=True)
class LostData:
    """A part of a bag that could not be read.

    ``start_ns``/``end_ns`` bound the receive times [ns] of what was lost where known (``None``:
    not known, e.g. ``end_ns`` of a truncated file: to its end); ``messages`` is how many were
    lost where known.
    """

    bag: str
    file: str
    reason: str
    start_ns: int | None = None
    end_ns: int | None = None
    messages: int | None = None
    topics: tuple[str, ...] = ()

    def describe(self, t0_ns: int | None = None) -> str:
        """One line for people; times relative to ``t0_ns`` [ns] when given (printed in s)."""

        def fmt(ns: int | None) -> str:
            if ns is None:
                return "?"
            if t0_ns is not None:
                return f"{(ns - t0_ns) / 1e9:.3f} s"
            return f"{ns / 1e9:.6f}"

        span = ""
        if self.start_ns is not None or self.end_ns is not None:
            end = "end of file" if self.end_ns is None else fmt(self.end_ns)
            span = f" from {fmt(self.start_ns)} to {end}"
        count = "" if self.messages is None else f", {self.messages} message(s) lost"
        topics = f" on {', '.join(self.topics)}" if self.topics else ""
        return f"{self.file}: {self.reason}{span}{count}{topics}"


class BagCorrupt(BagError):
    """Part of a bag (or all of it) could not be read.

    Attributes: ``messages_read`` (messages delivered before this was raised), ``last_good_ns``
    (receive time [ns] of the last message delivered, ``None`` when none was), ``lost`` (what was
    lost, :class:`LostData`), ``expected_messages`` (what the bag's metadata announces, if it
    does).
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | os.PathLike[str] | None = None,
        messages_read: int = 0,
        last_good_ns: int | None = None,
        lost: Sequence[LostData] = (),
        expected_messages: int | None = None,
    ) -> None:
        super().__init__(message, path=path)
        self.messages_read = messages_read
        self.last_good_ns = last_good_ns
        self.lost = tuple(lost)
        self.expected_messages = expected_messages

    @property
    def last_good_time_ns(self) -> int | None:
        """Alias of ``last_good_ns``."""
        return self.last_good_ns


class BagTopicMissing(BagError):
    """A topic asked for is not in the bag(s); ``available`` maps what is there to its type."""

    def __init__(
        self,
        message: str,
        *,
        missing: Sequence[str] = (),
        available: Mapping[str, str] | None = None,
        path: str | None = None,
    ) -> None:
        super().__init__(message, path=path)
        self.missing = tuple(missing)
        self.available = dict(available or {})


class BagTypeMismatch(BagError):
    """A topic carries another message type (or another definition of it) than expected."""

    def __init__(
        self, message: str, *, topic: str, expected: str, found: str, path: str | None = None
    ) -> None:
        super().__init__(message, path=path)
        self.topic = topic
        self.expected = expected
        self.found = found
