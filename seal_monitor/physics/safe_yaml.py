"""Reading untrusted text files and YAML: seal files, a bag's metadata and its ``custom_data``.

What a hostile or broken file could do, and what stops it here:

- **Alias bombs** ("billion laughs": nested anchors and aliases, 1 KB expanding to 10^9 nodes
  once ``str()`` or a walk visits them): YAML aliases (``*name``) are refused. No seal file or
  rosbag2 metadata needs them.
- **Deep nesting** (20,000 ``[``): more than :data:`MAX_DEPTH` levels is refused before the
  composer recurses into it (no RecursionError).
- **Huge or endless files** (``/dev/zero``, a FIFO, a 10 GB file): :func:`read_regular_file`
  opens with ``O_NONBLOCK`` (a FIFO or device does not block), accepts regular files only
  (``fstat``), and reads at most ``max_bytes``.
- **Not UTF-8**: :func:`decode_utf8` names the first bad byte and its offset.
- **Anything else the constructors raise** (an integer of 10,000 digits is a ValueError in
  Python 3.11): refused as :class:`YamlRefused`.

:func:`load_yaml` refuses the whole document at the first problem (seal files).
:func:`load_yaml_tolerant` replaces each offending node by ``null`` and returns where it was,
so a caller can drop just that part (a bag's ``custom_data``) and keep the rest; flow nesting
(``[[[``) past the limit raises in both (the scanner refuses it before it goes deeper).

Errors are :class:`UntrustedFileError` (a :class:`~.errors.ModelError`, the physics layer's
base, and a ValueError); :class:`YamlRefused` is also a ``yaml.YAMLError``, so older
``except yaml.YAMLError`` clauses catch it.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from yaml.events import (
    AliasEvent,
    CollectionEndEvent,
    CollectionStartEvent,
)
from yaml.nodes import ScalarNode

from .errors import ModelError

__all__ = [
    "MAX_DEPTH",
    "Refusal",
    "UntrustedFileError",
    "YamlRefused",
    "decode_utf8",
    "load_yaml",
    "load_yaml_tolerant",
    "read_regular_file",
]

#: Deepest nesting of mappings/sequences accepted [levels]. Seal files use 4, rosbag2
#: metadata 8; PyYAML's composer recurses about 3 Python frames per level.
MAX_DEPTH = 64


class UntrustedFileError(ModelError, ValueError):
    """A file or text was refused: not a regular file, too large, not UTF-8, unsafe YAML."""


class YamlRefused(UntrustedFileError, yaml.YAMLError):
    """YAML refused: an alias, nesting deeper than :data:`MAX_DEPTH`, or a value the safe
    constructors cannot build; ``key`` is the dotted key path where (``""``: not known),
    ``line`` its line (1-based; 0: not known), ``reason`` the message without the line."""

    def __init__(self, reason: str, key: str = "", line: int = 0) -> None:
        super().__init__(f"line {line}: {reason}" if line else reason)
        self.reason = reason
        self.key = key
        self.line = line


@dataclass(frozen=True)
class Refusal:
    """One node :func:`load_yaml_tolerant` replaced by ``null``: its key path from the top
    (mapping keys as text, sequence positions as int), the reason, and its line (1-based)."""

    path: tuple[str | int, ...]
    reason: str
    line: int

    def describe(self) -> str:
        """One line: ``line 3 (a.b.0): YAML alias *x refused ...``."""
        where = ".".join(str(p) for p in self.path) or "(top level)"
        return f"line {self.line} ({where}): {self.reason}"


class _GuardedLoader(yaml.SafeLoader):
    """PyYAML's safe loader with aliases and deep nesting refused at composition."""

    strict = True

    def __init__(self, stream: str, max_depth: int) -> None:
        super().__init__(stream)
        self.max_depth = max_depth
        self.refusals: list[Refusal] = []
        self._depth = 0
        self._path: list[str | int] = []

    def _refuse(self, mark: Any, reason: str, index: Any) -> ScalarNode:
        line = (mark.line + 1) if mark is not None else 0
        path = (*self._path, *self._key(index))
        if self.strict:
            raise YamlRefused(reason, ".".join(str(p) for p in path), line)
        self.refusals.append(Refusal(tuple(path), reason, line))
        return ScalarNode("tag:yaml.org,2002:null", "", mark, mark)

    @staticmethod
    def _key(index: Any) -> tuple[str | int, ...]:
        if index is None:
            return ()
        if isinstance(index, ScalarNode):
            return (str(index.value)[:80],)
        if isinstance(index, int):
            return (index,)
        return ("?",)

    def _skip_node(self) -> None:
        """Consume the events of the collection that starts here (iteratively)."""
        level = 0
        while True:
            event = self.get_event()
            if isinstance(event, CollectionStartEvent):
                level += 1
            elif isinstance(event, CollectionEndEvent):
                level -= 1
            if level <= 0:
                return

    def fetch_flow_collection_start(self, token_class: Any) -> None:
        # Flow nesting (``[[[[...``) is refused in the scanner, before it goes deeper: PyYAML
        # keeps a possible simple key per flow level and checks them all at every token
        # (quadratic: 20,000 levels take minutes). Refused in the tolerant mode too.
        if self.flow_level >= self.max_depth:
            mark = self.get_mark()
            raise YamlRefused(f"nested deeper than {self.max_depth} levels",
                              ".".join(str(p) for p in self._path), mark.line + 1)
        super().fetch_flow_collection_start(token_class)

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(AliasEvent):
            event = self.get_event()
            return self._refuse(
                event.start_mark,
                f"YAML alias *{event.anchor} refused (aliases are not accepted: they can "
                "expand a small file without bound)",
                index,
            )
        if self._depth >= self.max_depth and self.check_event(CollectionStartEvent):
            mark = self.peek_event().start_mark
            self._skip_node()
            return self._refuse(mark, f"nested deeper than {self.max_depth} levels", index)
        self._depth += 1
        self._path.extend(self._key(index))
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1
            if self._key(index):
                self._path.pop()


class _TolerantLoader(_GuardedLoader):
    strict = False


def _load(loader_cls: type[_GuardedLoader], text: str, max_depth: int) -> tuple[Any, list]:
    loader = loader_cls(text, max_depth)
    try:
        try:
            return loader.get_single_data(), loader.refusals
        except yaml.YAMLError:
            raise
        except (ValueError, TypeError, OverflowError, RecursionError, MemoryError) as exc:
            # the safe constructors' own failures (an int of 10,000 digits, ...)
            raise YamlRefused(f"a value cannot be read ({type(exc).__name__}: "
                              f"{str(exc)[:200]})") from None
    finally:
        loader.dispose()


def load_yaml(text: str, *, max_depth: int = MAX_DEPTH) -> Any:
    """Parse YAML safely (no code tags, no aliases, at most ``max_depth`` levels);
    :class:`YamlRefused` or ``yaml.YAMLError`` (a syntax error) at the first problem."""
    return _load(_GuardedLoader, text, max_depth)[0]


def load_yaml_tolerant(text: str, *, max_depth: int = MAX_DEPTH) -> tuple[Any, list[Refusal]]:
    """Parse YAML safely as :func:`load_yaml`, but an alias or a too-deep block node becomes
    ``null`` and is listed in the returned refusals (a syntax error, and too-deep flow
    nesting, still raise)."""
    return _load(_TolerantLoader, text, max_depth)


def read_regular_file(path: str | os.PathLike[str], max_bytes: int, *, what: str = "file"
                      ) -> bytes:
    """At most ``max_bytes`` [bytes] of a regular file, opened without blocking (a FIFO or
    device is refused, never read). :class:`UntrustedFileError` for a file that is not regular
    or is larger; OSError (with ``strerror``) when it cannot be opened or read."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    flags |= getattr(os, "O_NOCTTY", 0)
    fd = os.open(Path(path), flags)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else
                    "a FIFO" if stat.S_ISFIFO(st.st_mode) else
                    "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                    "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
            raise UntrustedFileError(f"the {what} is {kind}, not a regular file")
        if st.st_size > max_bytes:
            raise UntrustedFileError(f"the {what} is {st.st_size} bytes, more than the "
                                     f"{max_bytes} accepted")
        chunks: list[bytes] = []
        total = 0
        while total <= max_bytes:
            part = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not part:
                break
            chunks.append(part)
            total += len(part)
        if total > max_bytes:  # grew while read
            raise UntrustedFileError(f"the {what} is more than the {max_bytes} bytes accepted")
        return b"".join(chunks)
    finally:
        os.close(fd)


def decode_utf8(data: bytes, *, what: str = "file") -> str:
    """``data`` as UTF-8 text; :class:`UntrustedFileError` naming the first bad byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = data[exc.start:exc.start + 1]
        raise UntrustedFileError(f"the {what} is not UTF-8 text (byte 0x{bad.hex()} at offset "
                                 f"{exc.start})") from None


#: Largest configuration file read by :func:`read_yaml_file` by default [bytes].
MAX_CONFIG_BYTES = 1 << 20


def read_yaml_file(path: str | os.PathLike[str], *, max_bytes: int = MAX_CONFIG_BYTES,
                   what: str = "file") -> Any:
    """A configuration file (plant file, seals file, OPC UA config) read as untrusted YAML:
    a regular file of at most ``max_bytes`` [bytes], UTF-8, no aliases, bounded nesting.
    Raises OSError (cannot be opened), :class:`UntrustedFileError` (not a small regular
    UTF-8 file; a ``ValueError``), :class:`YamlRefused` or ``yaml.YAMLError``."""
    return load_yaml(decode_utf8(read_regular_file(path, max_bytes, what=what), what=what))
