"""The twin: the streaming seal twin, the monitor around it (inputs, alignment, faults,
alarms) and the outputs it produces, in measurement time. Layer: twin -> physics; nothing
here imports rclpy or the bag tools.
"""
