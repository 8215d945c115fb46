"""``seal-monitor simulate OUT_BAG``: write a rosbag2 of synthetic measured rotor motion."""

from __future__ import annotations

import argparse
import math
import re
import sys
from typing import Any

HELP = """Write a rosbag2 of synthetic measured rotor motion for a scenario, reproducibly.

The bag holds two seal_monitor_msgs/msg/Waveform topics, <namespace>/rotor/axial_displacement
(z0 [m], positive closing the faces) and <namespace>/rotor/angle (a0 [rad]), in blocks of
--block seconds; the scenario itself is stored in the bag's metadata (custom_data
"seal_monitor.scenario"). Same options and seed: same samples, whatever the block length.

Values are SI (m, rad, Hz, s). Amplitudes also take a unit suffix: 150um, 0.15mm, 2nm for
metres; 1mrad, 50urad, 0.1deg for radians; frequencies 1.2kHz. Phases are in rad (or deg).

examples:
  seal-monitor simulate out/healthy --axial 120:20um --speed-rpm 9000 --runout 1:5um
  seal-monitor simulate out/fail --axial 350:150um --angle 350:0.2mrad --ramp-s 0.5 --duration 5
  seal-monitor simulate out/again --scenario out/fail.yaml --seed 7 --storage sqlite3 --force

exit status: 0 written, 2 usage error (bad option or scenario, output exists), 1 other failure."""

_LENGTH = {"": 1.0, "m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "nm": 1e-9}
_ANGLE = {"": 1.0, "rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "µrad": 1e-6, "deg": math.pi / 180}
_FREQ = {"": 1.0, "hz": 1.0, "khz": 1e3}
_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-zµ]*)\s*$")


#: The repeatable A:B[:PHASE] options: scenario key, option, names of A and B, units of A and B.
_COMPONENTS: tuple[tuple[str, str, tuple[str, str], dict[str, float], dict[str, float]], ...] = (
    ("axial", "--axial", ("freq_hz", "amplitude_m"), _FREQ, _LENGTH),
    ("angular", "--angle", ("freq_hz", "amplitude_rad"), _FREQ, _ANGLE),
    ("runout_axial", "--runout", ("order", "amplitude_m"), {"": 1.0}, _LENGTH),
    ("runout_angular", "--runout-angle", ("order", "amplitude_rad"), {"": 1.0}, _ANGLE),
)


class UsageError(Exception):
    """A bad option value: exit status 2 with this message."""


def parse_quantity(text: str, units: dict[str, float], what: str) -> float:
    """``"150um"`` -> 1.5e-4 with the unit table ``units`` (plain numbers are SI)."""
    match = _NUMBER.match(str(text))
    if not match:
        msg = f"{what}: cannot read {text!r} as a number"
        raise UsageError(msg)
    value, unit = float(match.group(1)), match.group(2)
    key = unit if unit in units else unit.lower()
    if key not in units:
        known = ", ".join(u for u in units if u)
        msg = f"{what}: unknown unit {unit!r} in {text!r} (use {known}, or plain SI)"
        raise UsageError(msg)
    return value * units[key]


def _pair(text: str, first: dict[str, float], amp: dict[str, float], what: str) -> list[float]:
    parts = text.split(":")
    if len(parts) not in (2, 3):
        msg = f"{what}: expected A:B[:PHASE], got {text!r}"
        raise UsageError(msg)
    out = [parse_quantity(parts[0], first, what), parse_quantity(parts[1], amp, what)]
    out.append(parse_quantity(parts[2], _ANGLE, what) if len(parts) == 3 else 0.0)
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``seal-monitor simulate``."""
    parser.add_argument("out_bag", metavar="OUT_BAG", help="output rosbag2 directory")
    sc = parser.add_argument_group("scenario (defaults: from --scenario, else as shown)")
    sc.add_argument("--scenario", metavar="FILE", help="load a scenario YAML/JSON file first")
    sc.add_argument("--duration", metavar="S", help="duration [s] (default 10)")
    sc.add_argument("--rate", metavar="HZ", help="probe sample rate [Hz] (default 20000)")
    sc.add_argument("--block", metavar="S", help="block length [s] (default 0.02)")
    sc.add_argument("--seed", metavar="N", help="noise seed (default 0)")
    sc.add_argument(
        "--axial",
        action="append",
        metavar="FREQ_HZ:AMP_M[:PHASE]",
        help="axial vibration component (repeatable), e.g. 120:50um",
    )
    sc.add_argument(
        "--angle",
        action="append",
        metavar="FREQ_HZ:AMP_RAD[:PHASE]",
        help="angular (tilt) vibration component (repeatable), e.g. 120:0.1mrad",
    )
    sc.add_argument("--speed-rpm", metavar="RPM", help="shaft speed for runout [rpm]")
    sc.add_argument(
        "--runout",
        action="append",
        metavar="ORDER:AMP_M[:PHASE]",
        help="axial runout harmonic of the shaft speed (repeatable), e.g. 1:5um",
    )
    sc.add_argument(
        "--runout-angle",
        action="append",
        metavar="ORDER:AMP_RAD[:PHASE]",
        help="angular runout (wobble) harmonic (repeatable), e.g. 1:20urad",
    )
    sc.add_argument("--noise-m", metavar="M", help="axial probe noise rms [m]")
    sc.add_argument("--noise-rad", metavar="RAD", help="angle probe noise rms [rad]")
    sc.add_argument("--drift-m-s", metavar="M_S", help="slow axial drift [m/s]")
    sc.add_argument("--drift-rad-s", metavar="RAD_S", help="slow angle drift [rad/s]")
    sc.add_argument("--offset-m", metavar="M", help="axial DC offset [m]")
    sc.add_argument("--offset-rad", metavar="RAD", help="angle DC offset [rad]")
    sc.add_argument("--ramp-s", metavar="S", help="ramp the vibration in over this time [s]")
    sc.add_argument("--t0", metavar="EPOCH_S", help="absolute time of the first sample [s]")
    sc.add_argument("--description", metavar="TEXT", help="free text stored with the scenario")
    sc.add_argument("--save-scenario", metavar="FILE", help="also write the scenario as YAML")
    out = parser.add_argument_group("bag")
    out.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    out.add_argument(
        "--no-compression", action="store_true", help="no zstd compression (default: zstd)"
    )
    out.add_argument("--namespace", default="", help="namespace of the topics, e.g. pump1")
    out.add_argument("--force", action="store_true", help="overwrite OUT_BAG if it is a bag")


def _number(text: str | None, units: dict[str, float], what: str) -> float | None:
    return None if text is None else parse_quantity(text, units, what)


def _scenario_from_args(args: argparse.Namespace) -> Any:
    from seal_monitor.bags.scenario import Scenario, load_scenario

    base: dict[str, Any] = {"duration_s": 10.0}
    if args.scenario:
        try:
            base = load_scenario(args.scenario).to_dict()
        except ValueError as err:
            raise UsageError(str(err)) from None
    seconds = {"": 1.0, "s": 1.0, "ms": 1e-3}
    changes: dict[str, Any] = {
        "duration_s": _number(args.duration, seconds, "--duration"),
        "sample_rate_hz": _number(args.rate, _FREQ, "--rate"),
        "block_s": _number(args.block, seconds, "--block"),
        "speed_rpm": _number(args.speed_rpm, {"": 1.0, "rpm": 1.0}, "--speed-rpm"),
        "noise_axial_m": _number(args.noise_m, _LENGTH, "--noise-m"),
        "noise_angle_rad": _number(args.noise_rad, _ANGLE, "--noise-rad"),
        "drift_axial_m_s": _number(args.drift_m_s, {"": 1.0}, "--drift-m-s"),
        "drift_angle_rad_s": _number(args.drift_rad_s, {"": 1.0}, "--drift-rad-s"),
        "offset_axial_m": _number(args.offset_m, _LENGTH, "--offset-m"),
        "offset_angle_rad": _number(args.offset_rad, _ANGLE, "--offset-rad"),
        "ramp_s": _number(args.ramp_s, seconds, "--ramp-s"),
        "t0_s": _number(args.t0, {"": 1.0}, "--t0"),
        "description": args.description,
    }
    if args.seed is not None:
        try:
            changes["seed"] = int(args.seed)
        except ValueError:
            msg = f"--seed: expected a whole number, got {args.seed!r}"
            raise UsageError(msg) from None
    for key, option, names, first, amp in _COMPONENTS:
        texts = getattr(args, option[2:].replace("-", "_"))
        if texts:
            changes[key] = [
                dict(zip((*names, "phase_rad"), _pair(x, first, amp, option), strict=True))
                for x in texts
            ]
    base.update({k: v for k, v in changes.items() if v is not None})
    try:
        return Scenario.from_dict(base)
    except ValueError as err:
        msg = f"invalid scenario: {err}"
        raise UsageError(msg) from None


def _error(text: str) -> None:
    print(f"seal-monitor simulate: error: {text}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Build the scenario, write the bag, print a one-line summary; returns the exit status."""
    try:
        scenario = _scenario_from_args(args)
    except UsageError as err:
        _error(str(err))
        return 2
    try:
        from seal_monitor import bags
        from seal_monitor.bags.scenario import save_scenario
    except Exception as err:  # a broken install is reported, not traced
        _error(f"cannot load the bag tools: {type(err).__name__}: {err}")
        return 1
    try:
        result = bags.write_scenario_bag(
            args.out_bag,
            scenario,
            storage=args.storage,
            compression=None if args.no_compression else "zstd",
            namespace=args.namespace,
            overwrite=args.force,
        )
    except (bags.BagExists, ValueError) as err:
        _error(str(err))
        return 2
    except bags.BagError as err:
        _error(str(err))
        return 1
    except OSError as err:
        _error(f"cannot write {args.out_bag}: {err.strerror or err}")
        return 1
    except Exception as err:  # never a traceback for the user
        _error(f"writing {args.out_bag} failed: {type(err).__name__}: {err}")
        return 1
    if args.save_scenario:
        try:
            save_scenario(scenario, args.save_scenario)
        except OSError as err:
            _error(f"bag written, but cannot write {args.save_scenario}: {err.strerror or err}")
            return 1
    print(f"{result.summary()}; {scenario.summary()}")
    return 0
