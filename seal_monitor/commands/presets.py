"""``seal-monitor presets``: list the shipped seal presets, show one, or check a seal file."""

from __future__ import annotations

import argparse
import sys

HELP = """List the shipped seal presets (name, model type, rings, equilibrium gap), show one
preset's file (--show NAME), or validate a seal file in the preset format (--check FILE).
A preset file is the starting point for a seal of your own: copy it, edit it, and run it with
`seal-monitor analyze --seal-file F` or `seal-monitor node --ros-args -p seal_file:=F`."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--show NAME, --check FILE."""
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--show", metavar="NAME", help="print a preset's data file")
    g.add_argument("--check", metavar="FILE", help="validate a seal file and describe it")


def run(args: argparse.Namespace) -> int:
    """0 on success, 1 for an unknown preset or an invalid seal file."""
    from ..physics.errors import ModelError
    from ..physics.presets import (
        PresetError,
        describe,
        list_presets,
        load_preset,
        load_seal_file,
        preset_path,
    )

    try:
        if args.show:
            sys.stdout.write(preset_path(args.show).read_text())
            return 0
        if args.check:
            spec = load_seal_file(args.check)
            print(describe(spec))
            print(f"equilibrium gap {_gap(spec) * 1e6:.3f} um")
            return 0
    except PresetError as exc:
        print(f"seal-monitor presets: {exc}", file=sys.stderr)
        return 1
    except ModelError as exc:  # a chain the engine refuses: one line, the file named
        print(f"seal-monitor presets: {args.check or args.show}: {exc}", file=sys.stderr)
        return 1
    for name in list_presets():
        spec = load_preset(name)
        print(f"{describe(spec)}; equilibrium gap {_gap(spec) * 1e6:.3f} um")
    return 0


def _gap(spec) -> float:
    from ..physics.presets import build_model
    from ..twin.stream import StreamingTwin

    return StreamingTwin(build_model(spec), use_angle=False).equilibrium_gap_m
