"""The shipped parameter files (seal_monitor/params/<preset>.yaml) are generated from one source:
the node's parameter table, each preset's alarm setpoints and a few per-preset values
(``python -m seal_monitor.ros.params_files`` rewrites them)."""

from __future__ import annotations

import pytest

from seal_monitor.ros.params_files import (
    PARAMS_DIR,
    SHIPPED_PRESETS,
    params_file_text,
    preset_overrides,
)


@pytest.mark.parametrize("preset", SHIPPED_PRESETS)
def test_shipped_parameter_file_is_the_generated_one(preset: str) -> None:
    path = PARAMS_DIR / f"{preset}.yaml"
    assert path.read_text(encoding="utf-8") == params_file_text(preset), (
        f"{path} differs from its source: run `python -m seal_monitor.ros.params_files`")


def test_every_preset_file_ships_and_differs_only_where_it_must() -> None:
    shipped = {p.stem for p in PARAMS_DIR.glob("*.yaml")}
    assert set(SHIPPED_PRESETS) <= shipped
    for preset in SHIPPED_PRESETS:
        over = preset_overrides(preset)
        assert set(over) <= {"preset", "seal_id", "use_angle", "axial.nominal_rate_hz",
                             "axial.nominal_block_rate_hz", "angle.nominal_rate_hz",
                             "angle.nominal_block_rate_hz"}
        assert over["use_angle"] == (not preset.startswith("contact"))
