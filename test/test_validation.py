"""The paper's cases, run through the same monitor as the live node (short runs): the
outcomes docs/validation.md reports must hold."""

from __future__ import annotations

import math

import pytest

from seal_monitor.twin import validation as V
from seal_monitor.twin.envelope import run_point, safe_frequency


def test_n370_three_mass_separates_at_800hz_and_hits_the_stop():
    p = run_point("n370", 800.0, 150e-6, duration_s=0.12)
    assert "ROTOR_RING_SEPARATION.DANGER" in p.alarms
    assert p.liftoff_max_m > 40e-6 and p.impacts > 0
    assert math.isfinite(p.first_liftoff_s)


def test_n370_two_mass_is_normal_at_800hz():
    p = run_point("n370_two_mass", 800.0, 150e-6, duration_s=0.12)
    assert p.safe and p.liftoff_max_m == 0.0


def test_two_mass_safe_frequency_is_more_than_twice_the_three_mass_one():
    f3 = safe_frequency("n370", 150e-6, 100.0, 2500.0, tol_hz=50.0, duration_s=0.1)
    f2 = safe_frequency("n370_two_mass", 150e-6, 100.0, 3000.0, tol_hz=50.0, duration_s=0.1)
    assert f2 > 2 * f3


def test_type28sc_stage2_separates_at_500hz_55um_but_not_at_200hz():
    assert "ROTOR_RING_SEPARATION.DANGER" in run_point("type28sc_stage2", 500.0, 55e-6).alarms
    assert run_point("type28sc_stage2", 200.0, 55e-6).safe


def test_contact_seal_separation_band_and_the_fixed_design():
    c = V.table1(None, duration_s=0.15)
    sep, fixed = c.numbers["separation_m"], c.numbers["fixed_separation_m"]
    assert sep[2025.0] < 0.5e-6  # contact
    assert sep[2325.0] > 0.5e-6  # separates (above the ALERT setpoint)
    assert sep[2625.0] > 2e-6  # by microns
    assert all(v < 0.5e-6 for v in fixed.values())  # the fix works in the whole band


@pytest.mark.parametrize("amp_m", [60e-6, 180e-6])
def test_contact_seal_onset_lies_between_eq4_and_eq3(amp_m):
    c = V.table1_boundary(amps_m=(amp_m,))
    _, w, w3, w4 = c.numbers["rows"][0]
    assert 0.97 * w4 <= w <= 1.03 * w3
