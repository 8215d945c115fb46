"""Engine tests on models with analytic film laws (no narrow-groove solver involved)."""

from __future__ import annotations

import numpy as np
import pytest

import physics_models as pm
from jacobian_check import jacobian_mismatch
from seal_monitor.physics.equilibrium import static_equilibrium
from seal_monitor.physics.freq import frequency_response, sampled_frequency_response
from seal_monitor.physics.reference import reference_run
from seal_monitor.twin.stream import StreamingTwin

FS = 20000.0


def _sine(f_hz: float, amp: float, dur_s: float, fs: float = FS, offset: float = 0.0,
          ramp_s: float = 0.0):
    """Sine of f_hz [Hz] and amp [m]; ramp_s [s] fades it in smoothly (no start impulse)."""
    t = np.arange(int(round(dur_s * fs))) / fs
    env = np.ones_like(t) if ramp_s <= 0 else np.where(
        t < ramp_s, 0.5 * (1 - np.cos(np.pi * t / ramp_s)), 1.0)
    return t, offset + amp * env * np.sin(2 * np.pi * f_hz * t)


def _fit_amp(t, g, f_hz):
    n2 = len(t) // 2
    x = np.column_stack([np.sin(2 * np.pi * f_hz * t[n2:]), np.cos(2 * np.pi * f_hz * t[n2:]),
                         np.ones(len(t) - n2)])
    co = np.linalg.lstsq(x, g[n2:], rcond=None)[0]
    return float(np.hypot(co[0], co[1]))


@pytest.mark.parametrize("model", [pm.three_mass, pm.two_mass])
def test_analytic_jacobian_matches_finite_differences(model):
    cc = StreamingTwin(model()).cc
    y, modes = static_equilibrium(cc, 1e-5, 1e-4)
    assert jacobian_mismatch(cc, y, modes, 0.01, 0.001, seed=1) < 1e-5


@pytest.mark.parametrize("offset_m", [0.0, 1e-3, -2.5e-3])
def test_rest_stays_at_equilibrium_whatever_the_static_offset(offset_m):
    tw = StreamingTwin(pm.three_mass())
    z = np.full(4000, offset_m)
    r = tw.advance(0.0, FS, z, np.full(4000, 2e-4))
    assert r.ok
    # no start-up transient and no drift: the gap stays where the static balance puts it
    assert np.ptp(r.gap_axial_m) < 1e-13
    # displacing the rotor compresses the springs (4.6 N/mm): the film carries the extra
    # spring force, so the gap closes by K_sp * offset / K_film (K_film = 7.6e9 N/m)
    expected = 2.2e-6 - 4600.0 * offset_m / 7.6e9
    assert r.gap_axial_m[0] == pytest.approx(expected, abs=2e-12)
    assert np.max(r.rotor_ring_liftoff_m) == 0.0


def test_block_split_does_not_change_the_result():
    t, z = _sine(800.0, 150e-6, 0.02)
    a = 1e-4 * np.sin(2 * np.pi * 130 * t)
    whole = StreamingTwin(pm.three_mass()).advance(0.0, FS, z, a)
    tw = StreamingTwin(pm.three_mass())
    rng = np.random.default_rng(7)
    parts, i = [], 0
    while i < z.size:
        n = int(rng.integers(1, 97))
        parts.append(tw.advance(t[i], FS, z[i:i + n], a[i:i + n]))
        i += n
    gap = np.concatenate([p.gap_m for p in parts])
    lift = np.concatenate([p.rotor_ring_liftoff_m for p in parts])
    assert whole.events > 0  # the case has impacts, so the test means something
    np.testing.assert_array_equal(gap, whole.gap_m)
    np.testing.assert_array_equal(lift, whole.rotor_ring_liftoff_m)


@pytest.mark.parametrize("model", [pm.three_mass, pm.two_mass])
@pytest.mark.parametrize("f_hz", [50.0, 200.0, 800.0, 2000.0])
def test_small_amplitude_matches_frequency_response(model, f_hz):
    """Steady-state gap amplitude of the time-domain engine against the linearised chain,
    sampled with the same straight-line interpolation between samples: within 2 %."""
    m = model()
    amp = 20e-6 if f_hz < 2000 else 2e-6
    t, z = _sine(f_hz, amp, 0.1)
    tw = StreamingTwin(m, use_angle=False, gap_tol_m=1e-12)
    r = tw.advance(0.0, FS, z)
    assert r.rotor_ring_liftoff_m.max() == 0.0
    td = _fit_amp(t, r.gap_axial_m - tw.equilibrium_gap_m, f_hz) / amp
    fr = abs(sampled_frequency_response(tw.cc, [f_hz], FS).gap[0])
    assert td == pytest.approx(fr, rel=0.02)


def test_continuous_frequency_response_is_the_limit_of_fast_sampling():
    fs = 200000.0
    for f_hz in (200.0, 800.0):
        t, z = _sine(f_hz, 20e-6, 0.05, fs)
        tw = StreamingTwin(pm.three_mass(), use_angle=False, gap_tol_m=1e-12)
        r = tw.advance(0.0, fs, z)
        td = _fit_amp(t, r.gap_axial_m - tw.equilibrium_gap_m, f_hz) / 20e-6
        assert td == pytest.approx(abs(frequency_response(tw.cc, [f_hz]).gap[0]), rel=0.02)


def test_impacts_match_a_tight_tolerance_radau_reference():
    """N370-like three-mass seal at 800 Hz / 150 um: lift-off and impacts on the stop. The
    engine (default tolerances) against solve_ivp Radau at rtol 1e-10 with located events."""
    t, z = _sine(800.0, 150e-6, 0.004)
    tw = StreamingTwin(pm.three_mass(), use_angle=False)
    r = tw.advance(0.0, FS, z)
    assert r.events >= 2 and r.rotor_ring_liftoff_m.max() > 40e-6  # reaches the stop
    ref = reference_run(tw.cc, FS, z, None, use_tilt=False)
    err = np.max(np.abs(ref["gap_axial_m"] - r.gap_axial_m))
    assert err < 2e-9  # 2 nm
    assert np.max(np.abs(ref["liftoff_m"] - r.rotor_ring_liftoff_m)) < 5e-9


def test_contact_seal_separation_onset_follows_eq3_without_friction():
    """Frictionless contact seal: the stator ring leaves the rotor face when the rotor
    acceleration exceeds (F_cls + K1 z)/m, i.e. above w_max = sqrt(p0^2 + F/(m A)) (eq. 3)."""
    m = pm.contact_seal(friction_n=0.0)
    mass, k1, f_cls, amp = 1.25, 30e3, 718.0, 100e-6
    w_max = np.sqrt(k1 / mass + f_cls / (mass * amp))
    seps = {}
    for ratio in (0.95, 1.05):
        w = ratio * w_max
        t, z = _sine(w / (2 * np.pi), amp, 0.08, ramp_s=0.03)
        r = StreamingTwin(m).advance(0.0, FS, z)
        seps[ratio] = r.stator_separation_m.max()
    # below the limit only the face contact compliance breathes (sub-micron); above it the
    # ring flies off by microns
    assert seps[0.95] < 0.2e-6
    assert seps[1.05] > 1e-6


def test_rotor_ring_separation_threshold_is_the_hold_force():
    """Three-mass seal: the rotor ring stays seated while the cluster's required force
    (total mass x rotor acceleration) is below the hold force, and lifts off above it."""
    hold = 8000.0
    m_total = 3.82 + 0.35 + 0.25
    amp = 150e-6
    w_lim = np.sqrt(hold / (m_total * amp))
    lift = {}
    for ratio in (0.9, 1.1):
        f = ratio * w_lim / (2 * np.pi)
        t, z = _sine(f, amp, 0.06, ramp_s=0.02)
        lift[ratio] = StreamingTwin(pm.three_mass(hold_n=hold), use_angle=False).advance(
            0.0, FS, z).rotor_ring_liftoff_m.max()
    assert lift[0.9] == 0.0
    assert lift[1.1] > 1e-6


def test_friction_sticks_and_slips():
    """Contact seal with O-ring friction at a moderate vibration: the friction element
    changes mode (events located) and the result still matches the reference."""
    m = pm.contact_seal(friction_n=100.0)
    t = np.arange(int(0.003 * FS)) / FS
    z = 60e-6 * np.sin(2325.0 * t)
    tw = StreamingTwin(m)
    r = tw.advance(0.0, FS, z)
    assert r.events > 0
    ref = reference_run(tw.cc, FS, z, None)
    assert np.max(np.abs(ref["gap_axial_m"] - r.gap_axial_m)) < 5e-9
