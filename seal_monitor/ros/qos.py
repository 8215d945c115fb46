"""The QoS profiles of the live node and of the consoles that listen to it: one place.

The node chooses its profiles once, at construction (:func:`node_profiles`), as the ROS 2
demos choose theirs in ``main``; the consoles (``watch``, ``demo``) subscribe with the
matching ones (:func:`output_profile`, :func:`latched_profile`). docs/node.md lists them.
"""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["OUTPUT_DEPTH", "DIAG_DEPTH", "RELIABILITY_CHOICES", "NodeProfiles", "input_profile",
           "output_profile", "latched_profile", "diagnostics_profile", "node_profiles"]

#: KEEP_LAST depth of seal/gap and seal/alarms (publishers and the consoles' subscriptions).
OUTPUT_DEPTH = 1000
#: KEEP_LAST depth of /diagnostics.
DIAG_DEPTH = 10
#: Values of the ``qos.reliability`` parameter.
RELIABILITY_CHOICES = ("reliable", "best_effort")


def input_profile(depth: int, reliability: str) -> QoSProfile:
    """The inputs' subscriptions: KEEP_LAST ``depth``; ``reliability`` "reliable" or
    "best_effort" (parameter ``qos.reliability``)."""
    return QoSProfile(depth=int(depth), history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort"
                      else ReliabilityPolicy.RELIABLE)


def output_profile() -> QoSProfile:
    """seal/gap and seal/alarms: reliable, KEEP_LAST :data:`OUTPUT_DEPTH`, volatile (the
    publishers and the consoles' subscriptions)."""
    return QoSProfile(depth=OUTPUT_DEPTH, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def latched_profile() -> QoSProfile:
    """seal/alarm_state: reliable, transient local, depth 1 (a late joiner gets the standing
    alarms at once)."""
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def diagnostics_profile() -> int:
    """/diagnostics: rclpy's default profile of depth :data:`DIAG_DEPTH` (reliable)."""
    return DIAG_DEPTH


@dataclass(frozen=True)
class NodeProfiles:
    """Every profile the node uses, chosen once from its parameters."""

    inputs: QoSProfile
    gap: QoSProfile
    alarms: QoSProfile
    state: QoSProfile
    diagnostics: int


def node_profiles(depth: int, reliability: str) -> NodeProfiles:
    """The node's profiles from parameters ``qos.depth`` and ``qos.reliability``."""
    return NodeProfiles(inputs=input_profile(depth, reliability), gap=output_profile(),
                        alarms=output_profile(), state=latched_profile(),
                        diagnostics=diagnostics_profile())
