"""The ROS layer's one error type (:class:`RosError`) and its subclasses.

Lower layers' errors (a bad preset, a state file that cannot be trusted) are re-raised as
these where the node reports them, ``from`` the original or with it dropped when the message
already says everything.
"""

from __future__ import annotations

__all__ = ["RosError", "StartupError"]


class RosError(Exception):
    """Base of the errors the ROS layer raises."""


class StartupError(RosError, RuntimeError):
    """The node cannot start with this configuration (the message says why)."""
