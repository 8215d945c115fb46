"""The fleet layer's errors: one base class, :class:`FleetError`."""

from __future__ import annotations

__all__ = ["FleetError", "SealsFileError", "NoBagsFound"]


class FleetError(Exception):
    """Base class of every error the fleet analysis raises itself."""


class SealsFileError(FleetError, ValueError):
    """The seals YAML cannot be read or does not describe a fleet (names the file and key)."""


class NoBagsFound(FleetError):
    """None of the paths given holds a bag."""
