"""Subcommands of ``seal-monitor``: one module per command.

Each module exposes ``HELP: str`` (its description in ``--help``),
``add_arguments(parser: argparse.ArgumentParser) -> None`` and
``run(args: argparse.Namespace) -> int`` (the exit status). ``args.ros_args`` holds any
``--ros-args ...`` given on the command line. Import heavy dependencies (rclpy, numpy, scipy)
inside ``run``, not at module level, so ``--help`` stays fast.
"""
