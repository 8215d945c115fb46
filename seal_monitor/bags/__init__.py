"""Bags: reading and writing rosbag2 (and ROS 1) recordings of the monitor's topics, the
offline analysis (``analyze``), its report, replay planning and synthetic scenarios.

Layer: bags -> twin -> physics. Nothing here imports rclpy.

The bag I/O, by module (the names below are the package's public face):

- :mod:`.errors`: :class:`BagError`, the layer's one error type, and its subclasses.
- :mod:`.types`: message type names, the project typestore, :func:`build_message`.
- :mod:`.qos`, :mod:`.topics`: recorded QoS profiles; topic names.
- :mod:`.storage`: the storage protocol and plugin table, with the backends
  :mod:`.storage_rosbags`, :mod:`.storage_mcap` and :mod:`.storage_sqlite` (on
  :mod:`.storage_base`); :mod:`.bag`: one bag (directory, file).
- :mod:`.read`: :class:`BagSource`; :mod:`.info`: what it reports.
- :mod:`.write`: :func:`write_scenario_bag`, :class:`ResultBagWriter`.
- :mod:`.replay`: replay planning (pacing, remapping, QoS) for ``seal_monitor.ros.replay``.
"""

from ..twin.names import ANGLE_TOPIC, AXIAL_TOPIC
from .errors import (
    BagCorrupt,
    BagError,
    BagExists,
    BagNotFound,
    BagTopicMissing,
    BagTypeMismatch,
    BagUnsupported,
    BagWriteError,
    LostData,
    MessageDefinitionsNotFound,
)
from .info import BagDescription, BagInfo, BagMessage, TopicInfo, read_recorded_qos
from .qos import QosProfile
from .read import BagSource, read_scenario
from .topics import qualify_topic
from .types import (
    ALARM_STATE,
    CLOCK,
    DIAGNOSTIC_ARRAY,
    GAP_PREDICTION,
    SCENARIO_KEY,
    SEAL_ALARM,
    WAVEFORM,
    build_message,
    find_msg_dir,
    make_typestore,
    project_typestore,
    stamp_to_ns,
)
from .write import ResultBagWriter, WriteResult, write_scenario_bag

__all__ = [
    "ALARM_STATE",
    "ANGLE_TOPIC",
    "AXIAL_TOPIC",
    "CLOCK",
    "DIAGNOSTIC_ARRAY",
    "GAP_PREDICTION",
    "SCENARIO_KEY",
    "SEAL_ALARM",
    "WAVEFORM",
    "BagCorrupt",
    "BagDescription",
    "BagError",
    "BagExists",
    "BagInfo",
    "BagMessage",
    "BagNotFound",
    "BagSource",
    "BagTopicMissing",
    "BagTypeMismatch",
    "BagUnsupported",
    "BagWriteError",
    "LostData",
    "MessageDefinitionsNotFound",
    "QosProfile",
    "ResultBagWriter",
    "TopicInfo",
    "WriteResult",
    "build_message",
    "find_msg_dir",
    "make_typestore",
    "project_typestore",
    "qualify_topic",
    "read_recorded_qos",
    "read_scenario",
    "stamp_to_ns",
    "write_scenario_bag",
]
