"""Bags: reading and writing rosbag2 (and ROS 1) recordings of the monitor's topics, the
offline analysis (``analyze``), its report, replay planning and synthetic scenarios.

Layer: bags -> twin -> physics. Nothing here imports rclpy.
"""

from .io import *  # noqa: F403
from .io import __all__ as _io_all

__all__ = list(_io_all)
