"""The shipped parameter files ``seal_monitor/params/<preset>.yaml``, generated from one source.

ROS parameter files cannot include one another, and each shipped file is meant to be complete
(every parameter the node declares, with its description as a comment: a template to copy for
a seal), so there is one per preset. They are not edited by hand: :func:`params_file_text`
writes each from the node's parameter table (:data:`~seal_monitor.ros.params.PARAMS`), the
preset's alarm setpoints and the few values that differ per preset (:func:`preset_overrides`),
and a test checks the shipped files against it. After a parameter or setpoint change run

    python -m seal_monitor.ros.params_files        # rewrites seal_monitor/params/<preset>.yaml
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path
from typing import Any

import yaml

from ..physics.presets import list_presets
from ..twin.alarms import AlarmKind
from ..twin.monitor import load_spec, setpoints_for
from .params import ALARM_FIELDS, ALARM_FLAGS, PARAMS

__all__ = ["PARAMS_DIR", "SHIPPED_PRESETS", "preset_overrides", "params_file_text", "main"]

#: Where the shipped files live (package data).
PARAMS_DIR = Path(__file__).resolve().parents[1] / "params"
#: The presets a parameter file ships for.
SHIPPED_PRESETS = ("n370", "n370_two_mass", "type28sc_stage2", "nc63", "contact_compressor",
                   "contact_compressor_fixed")
#: Nominal rates of the shipped bags: 20 kHz in 20 ms blocks [Hz].
NOMINAL_RATE_HZ = 20000.0
NOMINAL_BLOCK_RATE_HZ = 50.0
_WIDTH = 96  # comment lines, indent included

_HEADER = """\
# seal_monitor node parameters for the {preset} preset ({name}, {model} model).
# Run: seal-monitor node --ros-args --params-file seal_monitor/params/{preset}.yaml \
-r __ns:=/train_a/k1_de
# Every value is the node's default for this preset, except seal_id (set it to the seal's
# tag: it names the state file), use_angle (false for contact seals watched by one probe)
# and the nominal rates (20 kHz in 20 ms blocks, as the shipped bags). Alarm setpoints
# (alarms.*) can be changed at run time; everything else needs a restart. docs/node.md.
/**:
  ros__parameters:
"""
_ALARMS_COMMENT = ("Alarm setpoints (docs/alarms.md): ratio = fraction of the equilibrium gap "
                   "or of the closing force, m for separations; delays in seconds of "
                   "measurement time.")


def preset_overrides(preset: str) -> dict[str, Any]:
    """The values of ``preset``'s file that are not the node's defaults: ``seal_id`` (the
    preset's name), ``use_angle`` (false for the contact seals, watched by one probe) and
    the nominal rates of the channels in use."""
    use_angle = not load_spec(preset).model_type.startswith("contact")
    out: dict[str, Any] = {"preset": preset, "seal_id": preset, "use_angle": use_angle}
    for ch in ("axial", "angle") if use_angle else ("axial",):
        out[f"{ch}.nominal_rate_hz"] = NOMINAL_RATE_HZ
        out[f"{ch}.nominal_block_rate_hz"] = NOMINAL_BLOCK_RATE_HZ
    return out


def _scalar(v: Any) -> str:
    if isinstance(v, str) and not v:
        return '""'
    return yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip()


def _comment(text: str, indent: str) -> list[str]:
    return textwrap.wrap(text, width=_WIDTH, initial_indent=f"{indent}# ",
                         subsequent_indent=f"{indent}# ")


def params_file_text(preset: str) -> str:
    """The text of ``seal_monitor/params/<preset>.yaml``."""
    spec = load_spec(preset)
    over = preset_overrides(preset)
    lines = [_HEADER.format(preset=preset, name=spec.name,
                            model=spec.model_type.replace("_", "-")).rstrip("\n")]
    groups: dict[str, list[str]] = {}
    for prm in PARAMS:
        value = over.get(prm.name, prm.default)
        if "." in prm.name:
            group, key = prm.name.split(".", 1)
            indent = " " * 6
            block = groups.setdefault(group, [])
        else:
            key, indent, block = prm.name, " " * 4, lines
        block += _comment(prm.description, indent)
        block.append(f"{indent}{key}: {_scalar(value)}")
    for group, block in groups.items():
        lines.append(f"    {group}:")
        lines += block
    lines += _comment(_ALARMS_COMMENT, " " * 4)
    lines.append("    alarms:")
    kinds: dict[str, list[str]] = {}
    for aid, sp in setpoints_for(spec).items():
        kind, level = aid.split(".")
        block = kinds.setdefault(kind, [])
        block.append(f"        {level}:")
        state = sp.kind in (AlarmKind.SENSOR_FAULT, AlarmKind.MODEL_FAULT)
        fields = [f for f, _, _ in ALARM_FIELDS if not (state and f in ("setpoint", "deadband"))]
        for fld in (*fields, *ALARM_FLAGS):
            v = getattr(sp, fld)  # setpoints to 15 digits: 2e-06, not 2.0000000000000003e-06
            v = bool(v) if fld in ALARM_FLAGS else float(f"{float(v):.15g}")
            block.append(f"          {fld}: {_scalar(v)}")
    for kind, block in kinds.items():
        lines.append(f"      {kind}:")
        lines += block
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Rewrite the shipped files (``--check``: only say which differ, exit 1 if any)."""
    args = sys.argv[1:] if argv is None else argv
    check = "--check" in args
    stale = []
    for preset in SHIPPED_PRESETS:
        if preset not in list_presets():
            raise SystemExit(f"no preset {preset!r}")
        path = PARAMS_DIR / f"{preset}.yaml"
        text = params_file_text(preset)
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            stale.append(path)
            if not check:
                path.write_text(text, encoding="utf-8")
    for path in stale:
        print(f"{'differs' if check else 'written'}: {path}")
    return 1 if check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
