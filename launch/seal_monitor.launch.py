"""Launch one seal_monitor node (the apt route:
``ros2 launch seal_monitor seal_monitor.launch.py``).

Arguments:
- ``preset``: seal preset name (``seal-monitor presets`` lists them), default ``n370``;
- ``namespace``: the seal's namespace, e.g. ``/train_a/k1_de`` (topics are relative to it);
- ``params_file``: a ROS parameter file; default the preset's file installed under
  ``share/seal_monitor/params/<preset>.yaml``. ``preset`` given on the command line wins
  over the file's.

Example: ``ros2 launch seal_monitor seal_monitor.launch.py preset:=nc63 namespace:=/k2_nde``.
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

from launch import LaunchDescription

PACKAGE = "seal_monitor"
EXECUTABLE = "seal_monitor_node"
DEFAULT_PRESET = "n370"


def generate_launch_description() -> LaunchDescription:
    """The node with its preset, namespace and parameter file from the launch arguments."""
    params_dir = os.path.join(get_package_share_directory(PACKAGE), "params")
    preset = LaunchConfiguration("preset")
    params_file = LaunchConfiguration("params_file")
    default_params = PythonExpression(
        ["'", params_dir, "/' + '", preset, "' + '.yaml'"])
    return LaunchDescription([
        DeclareLaunchArgument("preset", default_value=DEFAULT_PRESET,
                              description="seal preset name (seal-monitor presets)"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="the seal's namespace, e.g. /train_a/k1_de"),
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="ROS parameter file (default: the preset's)"),
        Node(package=PACKAGE, executable=EXECUTABLE, name="seal_monitor",
             namespace=LaunchConfiguration("namespace"), output="screen",
             parameters=[params_file, {"preset": preset}]),
    ])
