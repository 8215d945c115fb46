"""Seal specs for the monitor: a spec from a preset or a seal file, and its alarm setpoints
(the defaults of its seal type with the preset's overrides)."""

from __future__ import annotations

from ..physics.presets import (
    PresetError,
    SealSpec,
    alarm_setpoints,
    load_preset,
    load_seal_file,
)
from .alarms import AlarmKind, AlarmLevel, AlarmSetpoint, default_setpoints, make_alarm_id

__all__ = ["contact_gap_m", "load_spec", "setpoints_for"]


def load_spec(preset: str = "", seal_file: str = "") -> SealSpec:
    """A seal spec from a preset name or a seal file (exactly one of them)."""
    if bool(preset) == bool(seal_file):
        raise ValueError("give exactly one of preset or seal_file")
    return load_preset(preset) if preset else load_seal_file(seal_file)


def contact_gap_m(preset: str = "", seal_file: str = "") -> float:
    """The contact line of a seal [m] from its preset or seal file: the gap at which asperity
    contact of the faces sets in (4 sigma of the combined roughness; 0 for a contact seal).
    For consumers of GapPrediction, which does not carry it (builds the model: 1-3 s)."""
    from ..physics.chain import compile_chain
    from ..physics.presets import build_model

    return float(compile_chain(build_model(load_spec(preset, seal_file))).contact_gap_m)


def setpoints_for(spec: SealSpec) -> dict[str, AlarmSetpoint]:
    """Default alarm setpoints for this seal type with the preset's overrides applied
    (``alarms: {KIND: {LEVEL: setpoint}}``); PresetError naming the key of a bad one."""
    contact = spec.model_type == "contact_single"
    rotor = spec.model_type == "three_mass"
    sps = default_setpoints(contact_seal=contact, rotor_ring=rotor)
    overrides = spec.get("alarms", None)
    overrides = alarm_setpoints(spec) if overrides is None else overrides
    if not isinstance(overrides, dict):
        raise PresetError("alarms", "must be a mapping KIND: {ALERT: x, DANGER: y}",
                          spec.source)
    for kind_name, levels in overrides.items():
        key = f"alarms.{kind_name}"
        if kind_name not in AlarmKind.__members__:
            raise PresetError(key, f"unknown alarm kind (known: "
                              f"{', '.join(AlarmKind.__members__)})", spec.source)
        if not isinstance(levels, dict):
            raise PresetError(key, "must be a mapping {ALERT: x, DANGER: y}", spec.source)
        for level_name, value in levels.items():
            lkey = f"{key}.{level_name}"
            if level_name not in AlarmLevel.__members__:
                raise PresetError(lkey, "unknown level (ALERT or DANGER)", spec.source)
            aid = make_alarm_id(AlarmKind[kind_name], AlarmLevel[level_name])
            if aid not in sps:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise PresetError(lkey, f"must be a number, got {value!r}", spec.source)
            sp = sps[aid]
            d = sp.to_dict()
            d["setpoint"] = float(value)
            if kind_name in ("ROTOR_RING_SEPARATION", "STATOR_RING_SEPARATION"):
                frac = sp.deadband / sp.setpoint if sp.setpoint else 0.0
                d["deadband"] = frac * float(value)
            try:
                sps[aid] = AlarmSetpoint.from_dict(d)
            except ValueError as exc:
                raise PresetError(lkey, str(exc), spec.source) from None
    return sps
