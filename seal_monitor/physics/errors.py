"""The physics layer's errors: one base, :class:`ModelError`, for everything the physics
package raises about a seal model (an invalid preset or seal file, an inconsistent chain).
Each also keeps ValueError as a base, so older ``except ValueError`` clauses still catch it.
"""

from __future__ import annotations

__all__ = ["ChainError", "ModelError", "PresetError"]


class ModelError(Exception):
    """Base of the physics layer's errors: the seal model cannot be built or used."""


class ChainError(ModelError, ValueError):
    """An inconsistent ring chain or element (raised by the elements and compile_chain)."""


class PresetError(ModelError, ValueError):
    """A seal file or preset is invalid; ``key`` names the offending entry."""

    def __init__(self, key: str, message: str, source: str = "") -> None:
        self.key = key
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{key}: {message}")
