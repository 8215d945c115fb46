"""seal_monitor: a ROS 2 digital twin of a turbomachinery mechanical seal.

Importing this package is cheap and never imports rclpy: the ROS adapters live in
``seal_monitor.ros`` and are imported only by the commands that need them.
"""

__version__ = "0.1.0"
