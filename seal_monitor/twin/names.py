"""The names and periods the live node, the bag tools and the consoles share: one place.

Topic names are relative (a namespace per seal works); a bag records them fully qualified.
Periods are seconds, on the node's clock live and in measurement time offline.
"""

from __future__ import annotations

__all__ = [
    "NODE_NAME", "REPLAY_NODE_NAME", "EXECUTABLE", "DEFAULT_PRESET",
    "AXIAL_TOPIC", "ANGLE_TOPIC", "GAP_TOPIC", "ALARMS_TOPIC", "STATE_TOPIC", "DIAG_TOPIC",
    "ACK_SERVICE", "RESET_SERVICE", "SHELVE_SERVICE",
    "TICK_PERIOD_S", "DIAG_PERIOD_S", "DEFAULT_FRAME_IDS",
]

#: The live node's name (its /diagnostics carry it; a result bag reproduces them).
NODE_NAME = "seal_monitor"
#: The bag publisher's node name (``seal-monitor replay``).
REPLAY_NODE_NAME = "seal_monitor_replay"
#: The ROS executable of the node (``ros2 run seal_monitor seal_monitor_node``).
EXECUTABLE = "seal_monitor_node"
#: The preset used when neither a preset nor a seal file is given.
DEFAULT_PRESET = "n370"

#: Inputs (``seal_monitor_msgs/Waveform`` blocks).
AXIAL_TOPIC = "rotor/axial_displacement"
ANGLE_TOPIC = "rotor/angle"
#: Outputs.
GAP_TOPIC = "seal/gap"
ALARMS_TOPIC = "seal/alarms"
STATE_TOPIC = "seal/alarm_state"
DIAG_TOPIC = "/diagnostics"
#: Alarm management services.
ACK_SERVICE = "seal/alarm/acknowledge"
RESET_SERVICE = "seal/alarm/reset"
SHELVE_SERVICE = "seal/alarm/shelve"

#: The node's timers [s]: staleness, shelving expiry and blocks waiting for angle every tick;
#: /diagnostics every DIAG_PERIOD_S.
TICK_PERIOD_S = 0.1
DIAG_PERIOD_S = 1.0

#: frame_id a synthetic recording gives each channel.
DEFAULT_FRAME_IDS = {"axial": "axial_probe", "angle": "angle_probe"}
