"""The exact linear fast path and the reduced nonlinear integration (issue 6).

The fast path steps the chain's exact discretised linearisation in healthy operation and hands
over to the nonlinear Rosenbrock integrator before it would leave its validity region. These
tests hold it to the nonlinear engine and to the solve_ivp reference, check that it keeps
block-split invariance across hand-overs, and that it never steps over a mode switch.
"""

from __future__ import annotations

import numpy as np
import pytest

import physics_models as pm
from jacobian_check import jacobian_mismatch
from seal_monitor.physics import engine as E
from seal_monitor.physics.equilibrium import static_equilibrium
from seal_monitor.physics.freq import discretise, linearise
from seal_monitor.physics.linear import (
    active_states,
    build_linear_path,
    build_linear_paths,
    pack_paths,
)
from seal_monitor.physics.reference import reference_run
from seal_monitor.twin.stream import StreamingTwin

FS = 20000.0
FAST_PATH_TOL_M = 2e-9  # documented bound on the fast path's gap deviation (1 nm budget)


def _sine(f_hz: float, amp: float, dur_s: float, ramp_s: float = 0.0, fs: float = FS):
    t = np.arange(int(round(dur_s * fs))) / fs
    env = np.ones_like(t) if ramp_s <= 0 else np.where(
        t < ramp_s, 0.5 * (1 - np.cos(np.pi * t / ramp_s)), 1.0)
    return t, amp * env * np.sin(2 * np.pi * f_hz * t)


def _split_run(model, z, a=None, seed=3, **kw):
    tw = StreamingTwin(model, **kw)
    rng = np.random.default_rng(seed)
    parts, i = [], 0
    while i < z.size:
        n = int(rng.integers(1, 300))
        parts.append(tw.advance(i / FS, FS, z[i:i + n], None if a is None else a[i:i + n]))
        i += n
    return tw, parts


def test_linearisation_is_the_frequency_response_model():
    """One implementation: the fast path's discretisation about the equilibrium at z0 = 0 is
    freq.discretise(freq.linearise(...)) restricted to the integrated states."""
    cc = StreamingTwin(pm.three_mass()).cc
    y, modes = static_equilibrium(cc, 0.0, 0.0, use_tilt=False)
    lp = build_linear_path(cc, y, modes, False, 1.0 / FS, 1e-10)
    phi, g0, g1 = discretise(linearise(cc), 1.0 / FS)
    idx = lp.act - 2
    np.testing.assert_allclose(lp.phi, phi[np.ix_(idx, idx)], rtol=1e-8, atol=1e-12)
    scale = np.max(np.abs(g0[idx]))
    np.testing.assert_allclose(lp.g0[:, 0], g0[idx], rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(lp.g1[:, 0], g1[idx], rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("model", [pm.three_mass, pm.two_mass])
@pytest.mark.parametrize("use_angle", [False, True])
def test_healthy_operation_runs_on_the_fast_path_and_matches_the_nonlinear_engine(
        model, use_angle):
    t, z = _sine(60.0, 5e-6, 0.2)
    a = 2e-5 * np.sin(2 * np.pi * 60.0 * t + 0.3) if use_angle else None
    fast = StreamingTwin(model(), use_angle=use_angle)
    rf = fast.advance(0.0, FS, z, a)
    slow = StreamingTwin(model(), use_angle=use_angle, linear_fast_path=False)
    rs = slow.advance(0.0, FS, z, a)
    assert rf.ok and rs.ok
    assert fast.stats[4] == z.size  # every sample on the fast path
    assert rf.steps == 0 and rf.events == 0
    assert np.max(np.abs(rf.gap_m - rs.gap_m)) < FAST_PATH_TOL_M
    assert np.max(np.abs(rf.gap_axial_m - rs.gap_axial_m)) < FAST_PATH_TOL_M
    assert np.max(np.abs(rf.ring_z_m - rs.ring_z_m)) < 4 * FAST_PATH_TOL_M
    np.testing.assert_array_equal(rf.interface_contact, rs.interface_contact)


def test_fast_path_matches_a_tight_tolerance_radau_reference():
    t, z = _sine(200.0, 20e-6, 0.01)
    tw = StreamingTwin(pm.three_mass(), use_angle=False)
    r = tw.advance(0.0, FS, z)
    assert tw.stats[4] > 0.9 * z.size
    ref = reference_run(tw.cc, FS, z, None, use_tilt=False)
    assert np.max(np.abs(ref["gap_axial_m"] - r.gap_axial_m)) < FAST_PATH_TOL_M


def test_the_error_estimate_bounds_the_deviation_from_the_nonlinear_engine():
    """Larger vibration (800 Hz, 40 um: the film and seat nonlinearities matter): the fast
    path hands over whenever its error estimate reaches the budget, so the deviation from
    the nonlinear engine stays within it."""
    t, z = _sine(800.0, 40e-6, 0.05)
    fast = StreamingTwin(pm.three_mass(), use_angle=False)
    rf = fast.advance(0.0, FS, z)
    rs = StreamingTwin(pm.three_mass(), use_angle=False, linear_fast_path=False).advance(
        0.0, FS, z)
    assert rf.rotor_ring_liftoff_m.max() == 0.0
    assert np.max(np.abs(rf.gap_axial_m - rs.gap_axial_m)) < FAST_PATH_TOL_M


def test_block_split_invariance_across_fast_path_hand_overs():
    """Healthy, then impacts (the fast path hands over), then healthy again (it takes over
    again): the result is the same however the samples are split into blocks."""
    fs = FS
    t = np.arange(int(0.12 * fs)) / fs
    amp = np.where((t > 0.03) & (t < 0.06), 150e-6, 5e-6)
    f = np.where((t > 0.03) & (t < 0.06), 800.0, 60.0)
    z = amp * np.sin(2 * np.pi * np.cumsum(f) / fs)
    whole_tw = StreamingTwin(pm.three_mass(), use_angle=False)
    whole = whole_tw.advance(0.0, fs, z)
    assert whole.events > 0 and whole_tw.stats[6] > 0  # hand-overs happened
    assert whole_tw.stats[4] > z.size // 3  # and the fast path carried a good part
    for seed in (1, 2):
        _, parts = _split_run(pm.three_mass(), z, use_angle=False, seed=seed)
        np.testing.assert_array_equal(np.concatenate([p.gap_m for p in parts]), whole.gap_m)
        np.testing.assert_array_equal(
            np.concatenate([p.rotor_ring_liftoff_m for p in parts]),
            whole.rotor_ring_liftoff_m)
        np.testing.assert_array_equal(np.concatenate([p.ring_z_m for p in parts]),
                                      whole.ring_z_m)


def test_fast_path_hands_over_before_any_mode_switch():
    """A vibration growing slowly through the rotor ring's lift-off threshold: every event
    (contact or stick/slip switch) happens on a nonlinearly integrated sample, and the result
    follows the nonlinear engine's."""
    t, z = _sine(700.0, 150e-6, 0.05, ramp_s=0.05)
    fast = StreamingTwin(pm.three_mass(), use_angle=False)
    n_events = []
    lin_before = []
    for i in range(z.size):
        ev0, lin0 = fast.stats[2], fast.stats[4]
        fast.advance(t[i], FS, z[i:i + 1])
        n_events.append(fast.stats[2] - ev0)
        lin_before.append(fast.stats[4] - lin0)
    n_events = np.array(n_events)
    on_fast = np.array(lin_before) == 1
    assert n_events.sum() > 0
    assert not np.any(n_events[on_fast])  # no event was handled on the fast path
    # in the nominal modes the fast path kept the seat closed, as the nonlinear engine does
    slow = StreamingTwin(pm.three_mass(), use_angle=False, linear_fast_path=False)
    rs = slow.advance(0.0, FS, z)
    first = int(np.argmax(rs.rotor_ring_liftoff_m > 0))
    assert first > 0
    rf = StreamingTwin(pm.three_mass(), use_angle=False).advance(0.0, FS, z)
    assert int(np.argmax(rf.rotor_ring_liftoff_m > 0)) == first
    assert np.max(np.abs(rf.gap_axial_m[:first] - rs.gap_axial_m[:first])) < FAST_PATH_TOL_M


def test_friction_sticks_on_the_fast_path_and_slips_on_its_slip_paths():
    """Contact seal with O-ring friction: a vibration too small to overcome the friction
    stays on the fast path (stuck is linear); a larger one slips, and the slip phases run on
    the slip-mode paths (linear too: constant force +-R), while every stick/slip switch
    happens on a nonlinearly integrated sample, as in the nonlinear engine."""
    m = pm.contact_seal(friction_n=100.0)
    _, z = _sine(60.0, 0.5e-6, 0.05)
    tw = StreamingTwin(m, use_angle=False)
    r = tw.advance(0.0, FS, z)
    assert tw.stats[4] == z.size and r.events == 0
    rs = StreamingTwin(m, use_angle=False, linear_fast_path=False).advance(0.0, FS, z)
    assert np.max(np.abs(r.ring_z_m - rs.ring_z_m)) < 4 * FAST_PATH_TOL_M
    t, z = _sine(60.0, 20e-6, 0.05)
    tw = StreamingTwin(m, use_angle=False)
    n_events, on_fast, gap = [], [], []
    for i in range(z.size):
        ev0, lin0 = tw.stats[2], tw.stats[4]
        ri = tw.advance(t[i], FS, z[i:i + 1])
        n_events.append(tw.stats[2] - ev0)
        on_fast.append(tw.stats[4] - lin0 == 1)
        gap.append(ri.ring_z_m[0, 0])
    n_events, on_fast = np.array(n_events), np.array(on_fast)
    slow = StreamingTwin(m, use_angle=False, linear_fast_path=False)
    rs = slow.advance(0.0, FS, z)
    assert rs.events > 4  # it slips both ways, and sticks again at each reversal
    assert n_events.sum() == rs.events
    assert not np.any(n_events[on_fast])  # no switch was handled on a fast path
    assert on_fast.mean() > 0.95  # stuck and slipping alike
    assert tw.stats[6] <= 3 * n_events.sum()  # hand-overs near the switches only
    assert np.max(np.abs(np.array(gap) - rs.ring_z_m[:, 0])) < 4 * FAST_PATH_TOL_M


def test_slip_paths_are_the_chain_linearised_in_the_slip_modes():
    """One path per friction mode (stuck, slipping either way), all about the same point:
    the slipping ones carry the friction force as their constant term, the stuck one none;
    the stuck path's margin on R - |f| is far smaller than R (the budget's force error)."""
    m = pm.contact_seal(friction_n=100.0)
    cc = StreamingTwin(m).cc
    y, modes = static_equilibrium(cc, 0.0, 0.0, use_tilt=False)
    paths = build_linear_paths(cc, y, modes, False, 1.0 / FS, 1e-9)
    fe = int(np.nonzero(cc.etype == E.FRICTION)[0][0])
    assert sorted(int(p.modes_ref[fe]) for p in paths) == [-1, 0, 1]
    assert paths[0].modes_ref[fe] == modes[fe] == 0
    v = int(np.nonzero(paths[0].act == 2 + cc.n_rings)[0][0])  # the ring's velocity row
    assert abs(paths[0].cst[v]) < 1e-12
    for p in paths[1:]:
        # after one sample at rest the ring moves as the friction force alone pushes it
        sign = p.modes_ref[fe]
        expect = -sign * cc.epar[fe, E.P_R] / cc.mass[0] * p.gam[v, v]
        assert p.cst[v] == pytest.approx(expect, rel=1e-3)
    assert 0 < paths[0].g_ref[fe] < 0.05 * cc.epar[fe, E.P_R]
    lf, li, dims, table = pack_paths(paths)
    assert table.shape == (3, 2 + len(cc.etype)) and table[0, 0] == 0 and table[0, 1] == 0


def test_block_split_invariance_through_stick_slip():
    """The slip paths are chosen from the twin's modes alone: the contact seal slipping
    both ways gives the same result however its samples are split into blocks."""
    m = pm.contact_seal(friction_n=100.0)
    _, z = _sine(60.0, 20e-6, 0.06)
    whole_tw = StreamingTwin(m, use_angle=False)
    whole = whole_tw.advance(0.0, FS, z)
    assert whole.events > 4 and whole_tw.stats[4] > 0.9 * z.size
    for seed in (1, 2):
        _, parts = _split_run(m, z, use_angle=False, seed=seed)
        np.testing.assert_array_equal(np.concatenate([p.ring_z_m for p in parts]),
                                      whole.ring_z_m)
        np.testing.assert_array_equal(np.concatenate([p.contact_force_n for p in parts]),
                                      whole.contact_force_n)


def test_tilt_states_left_out_while_the_tilt_is_at_rest():
    """With the angle in use but zero (no angle stream), the tilt equations stay at rest:
    integrating only the axial states gives what the axial-only twin gives."""
    t, z = _sine(800.0, 150e-6, 0.01)
    with_angle = StreamingTwin(pm.three_mass(), use_angle=True).advance(0.0, FS, z, None)
    axial = StreamingTwin(pm.three_mass(), use_angle=False).advance(0.0, FS, z)
    assert with_angle.events == axial.events > 0
    np.testing.assert_allclose(with_angle.gap_m, axial.gap_m, rtol=0, atol=1e-13)


@pytest.mark.parametrize("method", ["rodas3", "ros4", "rodas4"])
def test_every_rosenbrock_method_matches_the_radau_reference_with_impacts(method):
    t, z = _sine(800.0, 150e-6, 0.004)
    tw = StreamingTwin(pm.three_mass(), use_angle=False, method=method)
    r = tw.advance(0.0, FS, z)
    assert r.events >= 2
    ref = reference_run(tw.cc, FS, z, None, use_tilt=False)
    assert np.max(np.abs(ref["gap_axial_m"] - r.gap_axial_m)) < 2e-9
    assert np.max(np.abs(ref["liftoff_m"] - r.rotor_ring_liftoff_m)) < 5e-9


@pytest.mark.parametrize("modes_fric", [0, 1, -1])
def test_jacobian_of_contact_seal_with_friction(modes_fric):
    """The analytic Jacobian the Rosenbrock steps and the linearisation use, for the contact
    seal with friction in each mode (stuck, slipping either way)."""
    cc = StreamingTwin(pm.contact_seal(friction_n=100.0)).cc
    y, modes = static_equilibrium(cc, 1e-6, 1e-4)
    modes = modes.copy()
    modes[cc.etype == E.FRICTION] = modes_fric
    assert jacobian_mismatch(cc, y, modes, 0.02, 0.001, seed=2) < 1e-5


def test_active_states_put_the_axial_states_first():
    cc = StreamingTwin(pm.three_mass(friction_n=50.0)).cc
    ax, act = active_states(cc, True)
    nr = cc.n_rings
    assert list(act[:ax.size]) == list(ax)
    assert 0 not in act and 1 not in act  # the rotor face is driven, never integrated
    assert set(range(2, 2 + 2 * nr)) <= set(ax)
    assert set(range(2 + 2 * nr, 2 + 4 * nr)).isdisjoint(ax)
    assert len(set(act)) == act.size == cc.n_state - 2


def test_angle_stream_appearing_midway_keeps_the_fast_path_and_block_split_invariance():
    """use_angle with no angle first (the tilt at rest: axial states only), then an angle
    stream: the fast path takes the tilt block on, the result does not depend on the block
    split, and it stays within the budget of the nonlinear engine."""
    t, z = _sine(60.0, 5e-6, 0.1)
    a = np.where(t >= 0.05, 2e-5 * np.sin(2 * np.pi * 60.0 * (t - 0.05)), 0.0)
    whole_tw = StreamingTwin(pm.three_mass(), use_angle=True)
    whole = whole_tw.advance(0.0, FS, z, a)
    assert whole_tw.stats[4] > 0.95 * z.size
    tw = StreamingTwin(pm.three_mass(), use_angle=True)
    rng = np.random.default_rng(5)
    parts, i = [], 0
    while i < z.size:
        n = int(rng.integers(1, 300))
        ai = None if t[min(i + n, z.size) - 1] < 0.05 else a[i:i + n]
        parts.append(tw.advance(i / FS, FS, z[i:i + n], ai))
        i += n
    np.testing.assert_array_equal(np.concatenate([p.gap_m for p in parts]), whole.gap_m)
    slow = StreamingTwin(pm.three_mass(), use_angle=True, linear_fast_path=False).advance(
        0.0, FS, z, a)
    assert np.max(np.abs(whole.gap_m - slow.gap_m)) < FAST_PATH_TOL_M


def test_interval_recursion_sums_the_per_sample_trapezoidal_recursion():
    """Phi^c, Ga_c, Gb_c reproduce c steps of e[j+1] = Phi e[j] + Gam (r[j] + r[j+1]) / 2 with
    the residual linear from r[0] to r[c], for every c up to K."""
    from seal_monitor.physics.linear import _interval_recursions

    rng = np.random.default_rng(7)
    n = 5
    phi = 0.3 * rng.standard_normal((n, n))
    gam = rng.standard_normal((n, n))
    pk, ga, gb = _interval_recursions(phi, gam, 6)
    for c in range(1, 7):
        e0, r0, rc = rng.standard_normal(n), rng.standard_normal(n), rng.standard_normal(n)
        e = e0.copy()
        for j in range(c):
            rj = r0 + (rc - r0) * j / c
            rj1 = r0 + (rc - r0) * (j + 1) / c
            e = phi @ e + gam @ (rj + rj1) / 2
        np.testing.assert_allclose(pk[c - 1] @ e0 + ga[c - 1] @ r0 + gb[c - 1] @ rc, e,
                                   rtol=1e-12, atol=1e-12)


def test_residual_evaluated_sparsely_in_healthy_operation_without_losing_accuracy():
    """Healthy operation inside the trust region: the residual is evaluated every K-th sample
    only, and the result stays as close to the nonlinear engine as with an evaluation at every
    sample. Outside it (800 Hz / 40 um from rest) every fast-path sample is evaluated."""
    t, z = _sine(60.0, 5e-6, 0.2)
    sparse = StreamingTwin(pm.three_mass(), use_angle=False)
    dense = StreamingTwin(pm.three_mass(), use_angle=False, fast_path_check_s=0.0)
    slow = StreamingTwin(pm.three_mass(), use_angle=False, linear_fast_path=False)
    rs, rd, rn = (tw.advance(0.0, FS, z) for tw in (sparse, dense, slow))
    k = sparse.fast_path_check_every(1.0 / FS)
    assert k == 4 and dense.fast_path_check_every(1.0 / FS) == 1
    assert sparse.stats[4] == dense.stats[4] == z.size
    assert dense.stats[8] >= z.size - 1
    assert sparse.stats[8] <= z.size / k + 10  # (+ the first few, one sample apart)
    assert np.max(np.abs(rs.gap_axial_m - rn.gap_axial_m)) < FAST_PATH_TOL_M
    assert np.max(np.abs(rs.gap_axial_m - rd.gap_axial_m)) < 0.1 * FAST_PATH_TOL_M
    t, z = _sine(800.0, 40e-6, 0.01)
    tw = StreamingTwin(pm.three_mass(), use_angle=False)
    tw.advance(0.0, FS, z)
    assert tw.stats[8] >= tw.stats[4]  # (entering evaluates at the start too)


def test_trust_region_is_where_the_residual_is_small():
    """The trust region comes from the model: a larger budget widens it, and a contact seal
    (no gas film gap) has none."""
    cc = StreamingTwin(pm.three_mass()).cc
    y, modes = static_equilibrium(cc, 0.0, 0.0, use_tilt=False)
    tight = build_linear_path(cc, y, modes, False, 1.0 / FS, 1e-10, 4).trust
    loose = build_linear_path(cc, y, modes, False, 1.0 / FS, 1e-8, 4).trust
    assert 0 < tight[1] < loose[1]
    assert tight[2] == pytest.approx(2 * np.pi * 1000.0 * tight[1])
    cc = StreamingTwin(pm.contact_seal()).cc
    y, modes = static_equilibrium(cc, 0.0, 0.0, use_tilt=False)
    assert build_linear_path(cc, y, modes, False, 1.0 / FS, 1e-10, 4).trust[1] < 0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", [0, 7])
def test_non_finite_samples_are_refused_before_anything_advances(bad, where):
    """A non-finite axial or angle sample anywhere in a block raises ValueError and leaves the
    twin as it was (uninitialised on the first block; the same state later)."""
    t, z = _sine(60.0, 5e-6, 0.001)
    a = 1e-5 * np.sin(2 * np.pi * 60.0 * t)
    for channel in ("axial", "angle"):
        tw = StreamingTwin(pm.three_mass(), use_angle=True)
        zb, ab = z.copy(), a.copy()
        (zb if channel == "axial" else ab)[where] = bad
        with pytest.raises(ValueError, match="finite"):
            tw.advance(0.0, FS, zb, ab)
        assert not tw.initialised
        tw.advance(0.0, FS, z, a)
        before = tw.state()
        with pytest.raises(ValueError, match="finite"):
            tw.advance(t[-1] + 1 / FS, FS, zb, ab)
        after = tw.state()
        for key in before:
            np.testing.assert_array_equal(after[key], before[key])


def test_probe_noise_keeps_healthy_operation_on_the_fast_path():
    """Healthy vibration with 50 nm rms of white probe noise on the axial channel (what a
    displacement probe gives): the fast path stays on (no hand-over) within its budget of the
    nonlinear engine; with session 1's 0.25 nm budget it handed over again and again."""
    t, z = _sine(60.0, 5e-6, 0.1)
    z = z + 50e-9 * np.random.default_rng(5).standard_normal(z.size)
    fast = StreamingTwin(pm.three_mass(), use_angle=False)
    rf = fast.advance(0.0, FS, z)
    rs = StreamingTwin(pm.three_mass(), use_angle=False, linear_fast_path=False).advance(
        0.0, FS, z)
    assert fast.stats[6] == 0 and fast.stats[4] == z.size
    assert np.max(np.abs(rf.gap_axial_m - rs.gap_axial_m)) < FAST_PATH_TOL_M
    tight = StreamingTwin(pm.three_mass(), use_angle=False, fast_path_tol_m=2.5e-10)
    tight.advance(0.0, FS, z)
    assert tight.stats[6] > 0  # (the noise is what the budget is about)
