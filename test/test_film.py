"""Tests of the gas film model (seal_monitor.physics.gas / film), see docs/film.md."""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from seal_monitor.physics import film, gas
from seal_monitor.physics.film import (
    FaceGeometry,
    GasFilm,
    GrooveBand,
    OperatingPoint,
    closing_force_n,
    eval_row,
    eval_table,
    film_coefficients,
    hydrostatic_force_n,
    linearised_dynamic_stiffness,
    narrow_groove_coefficients,
    paper_seal,
    solve_film,
    solve_reynolds_2d,
)
from seal_monitor.physics.film.ngt import FaceModel

SEALS = ("n370", "type28sc", "nc63")
UM = 1e-6


@pytest.fixture(scope="module")
def films() -> dict[str, GasFilm]:
    out = {}
    for name in SEALS:
        ps = paper_seal(name)
        out[name] = GasFilm(ps.geometry, ps.operating_point)
    return out


def _closing(name: str) -> float:
    """Closing force used for the equilibrium: the formula (Table 2 has none for NC-6.3)."""
    ps = paper_seal(name)
    return closing_force_n(ps.geometry, ps.operating_point)


# --------------------------------------------------------------------------------------------
# Independent reference: solve_ivp (DOP853) in r on u = p^2, brentq on the mass flow, quad for
# the force. Accepts any gap function h(r) (used for the tilt check).
# --------------------------------------------------------------------------------------------


def _ref_film(geom: FaceGeometry, op: OperatingPoint, hfun, rtol: float = 1e-11):
    mu = op.viscosity_pa_s
    rt = op.gas_constant_j_per_kg_k * op.temperature_k
    w = op.speed_rad_s
    u2, u1 = op.p_outer_pa**2, op.p_inner_pa**2
    segs = geom.segments()

    def coef(r, band):
        h = hfun(r)
        if band is None:
            return h**3 / (12.0 * mu), 0.0
        a, b, _, _ = narrow_groove_coefficients(
            h, band.depth_m, band.angle_rad, band.groove_fraction, mu
        )
        return float(a), float(b) * (1.0 if band.pumps_inward else -1.0)

    def march(m, dense=False):
        u = u2
        sols = []
        for r_in, r_out, band in segs:

            def f(r, y, band=band):
                a, b = coef(r, band)
                sq = math.sqrt(max(y[0], 1.0))
                return [(rt * m / math.pi - 2.0 * w * b * r * r * sq) / (a * r)]

            sol = solve_ivp(
                f,
                (r_out, r_in),
                [u],
                method="DOP853",
                rtol=rtol,
                atol=1e-14 * u2,
                dense_output=dense,
            )
            u = float(sol.y[0, -1])
            sols.append((r_in, r_out, sol))
        return u, sols

    hi = 1e-9
    while march(hi)[0] > u1:
        hi *= 4.0
    m = brentq(lambda mm: march(mm)[0] - u1, 0.0, hi, xtol=1e-16, rtol=1e-14)
    _, sols = march(m, dense=True)

    def p_of_r(r):
        for r_in, r_out, sol in sols:
            if r_in <= r <= r_out:
                return math.sqrt(max(float(sol.sol(r)[0]), 0.0))
        raise ValueError(r)

    return m, p_of_r, sols


def _ref_integral(sols, weight):
    total = 0.0
    for r_in, r_out, sol in sols:
        total += quad(
            lambda r, s=sol: weight(r) * math.sqrt(max(float(s.sol(r)[0]), 0.0)),
            r_in,
            r_out,
            epsabs=0.0,
            epsrel=1e-12,
            limit=400,
        )[0]
    return total


# --------------------------------------------------------------------------------------------
# gas.py
# --------------------------------------------------------------------------------------------


def test_gas_viscosity_against_crc_table():
    # CRC Handbook "Viscosity of Gases" (Huber & Harvey), uPa s
    assert gas.viscosity_pa_s("air", 300.0) == pytest.approx(18.5e-6, rel=0.01)
    assert gas.viscosity_pa_s("air", 200.0) == pytest.approx(13.3e-6, rel=0.01)
    assert gas.viscosity_pa_s("natural_gas", 300.0) == pytest.approx(11.1e-6, rel=0.01)
    assert gas.viscosity_pa_s("natural_gas", 400.0) == pytest.approx(14.2e-6, rel=0.01)
    assert gas.viscosity_pa_s("natural_gas", 500.0) == pytest.approx(17.0e-6, rel=0.01)
    t = np.array([250.0, 300.0, 400.0])
    mu = gas.viscosity_pa_s("air", t)
    assert mu.shape == t.shape and np.all(np.diff(mu) > 0)


def test_gas_constants():
    assert gas.specific_gas_constant("air") == pytest.approx(287.05, abs=0.01)
    assert gas.specific_gas_constant("natural_gas") == pytest.approx(518.27, abs=0.01)
    lam = gas.mean_free_path_m("air", 298.0, 101325.0)
    assert 60e-9 < lam < 75e-9  # textbook ~68 nm


@pytest.mark.parametrize("t", [0.0, -5.0, float("nan"), float("inf"), 20.0, 5000.0])
def test_gas_rejects_nonphysical_temperature(t):
    with pytest.raises(ValueError):
        gas.viscosity_pa_s("air", t)


def test_gas_rejects_unknown_gas():
    with pytest.raises(ValueError, match="unknown gas"):
        gas.viscosity_pa_s("helium", 300.0)
    with pytest.raises(ValueError, match="unknown gas"):
        gas.specific_gas_constant("steam")
    with pytest.raises(ValueError):
        OperatingPoint(1e6, 1e5, 300.0, 100.0, "argon")


# --------------------------------------------------------------------------------------------
# geometry, coefficients, closing force
# --------------------------------------------------------------------------------------------


def test_geometry_segments_and_validation():
    g = paper_seal("type28sc").geometry
    segs = g.segments()
    assert [s[2] is None for s in segs] == [False, False, True]
    assert segs[0][0] == pytest.approx(50.15e-3) and segs[0][1] == pytest.approx(54.18e-3)
    assert segs[0][2].angle_rad == pytest.approx(math.radians(21.0))
    assert segs[1][2].depth_m == pytest.approx(12.5e-6)
    assert segs[2][0] == pytest.approx(41.35e-3) and segs[2][1] == pytest.approx(46.4e-3)
    n370 = paper_seal("n370").geometry.segments()
    assert len(n370) == 2 and n370[1][2] is None and n370[1][1] == pytest.approx(0.101)
    band = GrooveBand(0.09, 0.1, 0.3, 5e-6, 0.5)
    with pytest.raises(ValueError, match="overlap"):
        FaceGeometry(0.08, 0.1, 0.085, (band, GrooveBand(0.085, 0.095, 0.3, 5e-6, 0.5)))
    with pytest.raises(ValueError, match="outside"):
        FaceGeometry(0.08, 0.095, 0.085, (band,))
    with pytest.raises(ValueError):
        GrooveBand(0.09, 0.1, 0.3, 5e-6, 1.2)
    with pytest.raises(ValueError):
        GrooveBand(0.09, 0.1, 2.0, 5e-6, 0.5)
    with pytest.raises(ValueError):
        OperatingPoint(-1.0, 1e5, 300.0, 10.0)


def test_narrow_groove_coefficient_limits():
    mu = 1.8e-5
    h = np.array([0.5e-6, 2e-6, 10e-6])
    a, b, _, _ = narrow_groove_coefficients(h, 0.0, 0.3, 0.5, mu)
    assert np.allclose(a, h**3 / (12 * mu), rtol=1e-12) and np.allclose(b, 0.0, atol=1e-20)
    d, frac = 5e-6, 0.3
    hg = h + d
    s1 = (frac * hg**3 + (1 - frac) * h**3) / (12 * mu)  # along the grooves: parallel
    s2 = 1.0 / (12 * mu * (frac / hg**3 + (1 - frac) / h**3))  # across: series
    a90, b90, _, _ = narrow_groove_coefficients(h, d, math.pi / 2 - 1e-9, frac, mu)
    a0, b0, _, _ = narrow_groove_coefficients(h, d, 1e-9, frac, mu)
    assert np.allclose(a90, s1, rtol=1e-8) and np.allclose(a0, s2, rtol=1e-8)
    assert np.all(np.abs(b90) < 1e-14) and np.all(np.abs(b0) < 1e-14)
    a15, b15, ah, bh = narrow_groove_coefficients(h, d, math.radians(15), frac, mu)
    assert np.all(b15 > 0.0) and np.all((a15 > s2) & (a15 < s1))
    eps = 1e-6 * h
    ap, bp, _, _ = narrow_groove_coefficients(h + eps, d, math.radians(15), frac, mu)
    am, bm, _, _ = narrow_groove_coefficients(h - eps, d, math.radians(15), frac, mu)
    assert np.allclose(ah, (ap - am) / (2 * eps), rtol=1e-6)
    assert np.allclose(bh, (bp - bm) / (2 * eps), rtol=1e-5)


def test_closing_force_type28sc_within_1pct():
    ps = paper_seal("type28sc")
    f = closing_force_n(ps.geometry, ps.operating_point)
    assert f == pytest.approx(450.9, abs=0.1)  # 417.6 N + 33.3 N (notes)
    assert abs(f / ps.closing_force_table_n - 1.0) < 0.01


def test_closing_force_n370_documented_difference():
    ps = paper_seal("n370")
    g, op = ps.geometry, ps.operating_point
    f = closing_force_n(g, op)
    # by hand: 6.18e6 pi (0.1125^2 - 0.0945^2) + 0.101e6 pi (0.0945^2 - 0.08985^2)
    by_hand = 6.18e6 * math.pi * (0.1125**2 - 0.0945**2) + 0.101e6 * math.pi * (
        0.0945**2 - 0.08985**2
    )
    assert f == pytest.approx(by_hand, rel=1e-12)
    assert f == pytest.approx(72612.4, abs=0.5)
    # the table's 74.843 kN is 2.98 % (2.23 kN) more: not reproducible from the table's radii
    # and pressures (docs/film.md); it corresponds to a balance radius of 93.88 mm.
    assert ps.closing_force_table_n - f == pytest.approx(2230.6, abs=1.0)
    p2, p1 = op.p_outer_pa, op.p_inner_pa
    rb = math.sqrt(
        (p2 * g.r_outer_m**2 - p1 * g.r_inner_m**2 - ps.closing_force_table_n / math.pi) / (p2 - p1)
    )
    assert rb == pytest.approx(93.88e-3, abs=0.01e-3)
    assert closing_force_n(g, op, spring_force_n=100.0) == pytest.approx(f + 100.0)


def test_closing_force_nc63():
    ps = paper_seal("nc63")
    f = closing_force_n(ps.geometry, ps.operating_point)
    assert f == pytest.approx(
        5.2e6 * math.pi * (0.094**2 - 0.07885**2) + 0.1e6 * math.pi * (0.07885**2 - 0.075**2),
        rel=1e-12,
    )


# --------------------------------------------------------------------------------------------
# steady solution
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SEALS)
def test_boundary_pressures_and_pumping(name):
    ps = paper_seal(name)
    g, op = ps.geometry, ps.operating_point
    # at 0.8 x the table gap (at 10.3 um the 28SC grooves no longer out-pump the pressure flow:
    # the profile falls monotonically there, docs/film.md)
    sol = solve_film(g, op, 0.8 * ps.equilibrium_gap_table_m)
    assert sol.r_m[0] == pytest.approx(g.r_inner_m) and sol.r_m[-1] == pytest.approx(g.r_outer_m)
    assert sol.p_pa[0] == pytest.approx(op.p_inner_pa, rel=1e-9)
    assert sol.p_pa[-1] == pytest.approx(op.p_outer_pa, rel=1e-12)
    assert np.all(np.diff(sol.r_m) > 0.0)
    assert sol.leakage_kg_s > 0.0
    # inward pumping raises the pressure at the groove root above the outer pressure
    r_root = min(b.r_inner_m for b in g.bands)
    p_root = float(np.interp(r_root, sol.r_m, sol.p_pa))
    assert p_root > op.p_outer_pa
    assert sol.peak_pressure_pa == pytest.approx(p_root, rel=1e-9)
    # on the dam p^2 is linear in ln r
    dam = sol.r_m <= r_root * (1 + 1e-12)
    c = np.polyfit(np.log(sol.r_m[dam]), sol.p_pa[dam] ** 2, 1)
    fit = np.polyval(c, np.log(sol.r_m[dam]))
    assert np.max(np.abs(fit - sol.p_pa[dam] ** 2)) < 1e-9 * np.max(sol.p_pa**2)
    # the opening force is the integral of the profile
    f_trap = np.trapezoid(2 * np.pi * sol.r_m * sol.p_pa, sol.r_m)
    assert f_trap == pytest.approx(sol.opening_force_n, rel=1e-5)


@pytest.mark.parametrize(
    "name,gap",
    [("n370", 2.2 * UM), ("type28sc", 9 * UM), ("type28sc", 0.5 * UM), ("nc63", 30 * UM)],
)
def test_mass_conservation_along_radius(name, gap):
    ps = paper_seal(name)
    g, op = ps.geometry, ps.operating_point
    # fine steps: the check differentiates the profile numerically (second order)
    sol = solve_film(g, op, gap, steps_per_unit_log_r=6000.0)
    mu = op.viscosity_pa_s
    rt = op.gas_constant_j_per_kg_k * op.temperature_k
    bounds = sol.segment_bounds_m
    assert bounds[0] == pytest.approx(g.r_inner_m) and bounds[-1] == pytest.approx(g.r_outer_m)
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        sel = (sol.r_m >= lo * (1 - 1e-12)) & (sol.r_m <= hi * (1 + 1e-12))
        r, p = sol.r_m[sel], sol.p_pa[sel]
        assert r.size > 20
        band = next((b for b in g.bands if b.r_inner_m <= 0.5 * (lo + hi) <= b.r_outer_m), None)
        if band is None:
            a, b = gap**3 / (12 * mu), 0.0
        else:
            a, b, _, _ = narrow_groove_coefficients(
                gap, band.depth_m, band.angle_rad, band.groove_fraction, mu
            )
        # m' = 2 pi r p/(R T) (A dp/dr + B w r) = pi/(R T) (A d(p^2)/d ln r + 2 B w r^2 p)
        duds = np.gradient(p**2, np.log(r), edge_order=2)
        m_local = np.pi / rt * (a * duds + 2.0 * b * op.speed_rad_s * r**2 * p)
        assert np.allclose(m_local, sol.leakage_kg_s, rtol=1e-4), (lo, hi)


def test_brentq_and_vectorised_shooting_agree():
    for name in SEALS:
        ps = paper_seal(name)
        gaps = np.array([0.1, 1.0, 2.5, 10.0, 50.0]) * UM
        coef = film_coefficients(ps.geometry, ps.operating_point, gaps)
        for h, f, m in zip(gaps, coef.force_n, coef.leakage_kg_s, strict=True):
            sol = solve_film(ps.geometry, ps.operating_point, h)
            assert sol.opening_force_n == pytest.approx(f, rel=1e-11)
            assert sol.leakage_kg_s == pytest.approx(m, rel=1e-9)


@pytest.mark.parametrize("name", SEALS)
def test_grid_refinement(name):
    ps = paper_seal(name)
    gaps = np.array([0.1, 2.5, 10.0, 50.0]) * UM
    res = [
        film_coefficients(ps.geometry, ps.operating_point, gaps, steps_per_unit_log_r=s)
        for s in (600.0, 1200.0, 2400.0, 9600.0)
    ]
    ref = res[-1]
    for key in ("force_n", "stiffness_n_per_m", "leakage_kg_s", "damping_n_s_per_m"):
        e = [np.max(np.abs(getattr(r, key) / getattr(ref, key) - 1.0)) for r in res[:3]]
        assert e[1] < 2e-4, key  # default resolution
        assert e[1] < 0.2 * e[0] and e[2] < 0.2 * e[1], (key, e)  # converges (RK4: ~1/16)


def test_no_warnings_from_0p1_to_50_um():
    gaps = np.exp(np.linspace(np.log(0.1 * UM), np.log(50 * UM), 7))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in SEALS:
            ps = paper_seal(name)
            for h in gaps:
                sol = solve_film(ps.geometry, ps.operating_point, float(h))
                assert np.all(np.isfinite(sol.p_pa)) and sol.leakage_kg_s > 0.0
            c = film_coefficients(ps.geometry, ps.operating_point, gaps)
            for v in c.__dict__.values():
                assert np.all(np.isfinite(v))


def test_against_independent_reference_solver():
    for name, gap in (("n370", 2.2 * UM), ("type28sc", 8.0 * UM), ("type28sc", 0.6 * UM)):
        ps = paper_seal(name)
        g, op = ps.geometry, ps.operating_point
        m, _, sols = _ref_film(g, op, lambda r, gap=gap: gap)
        f_ref = _ref_integral(sols, lambda r: 2 * np.pi * r)
        sol = solve_film(g, op, gap)
        assert sol.leakage_kg_s == pytest.approx(m, rel=1e-6)
        assert sol.opening_force_n == pytest.approx(f_ref, rel=2e-6)


def test_stiffness_and_tilt_against_finite_differences():
    ps = paper_seal("n370")
    g, op = ps.geometry, ps.operating_point
    h = 2.5 * UM
    c = film_coefficients(g, op, [h])
    dh = 1e-3 * h
    plus = _ref_film(g, op, lambda r: h + dh)
    minus = _ref_film(g, op, lambda r: h - dh)
    f = [_ref_integral(s[2], lambda r: 2 * np.pi * r) for s in (plus, minus)]
    k_fd = -(f[0] - f[1]) / (2 * dh)
    assert c.stiffness_n_per_m[0] == pytest.approx(k_fd, rel=1e-5)
    # local tilt: -pi int (dp/dh) r^3 dr
    m_loc = [_ref_integral(s[2], lambda r: np.pi * r**3) for s in (plus, minus)]
    k_loc = -(m_loc[0] - m_loc[1]) / (2 * dh)
    assert c.tilt_stiffness_n_m_per_rad[0] == pytest.approx(k_loc, rel=1e-5)
    # sector tilt: gap h +- eps r in each sector
    eps = 1e-3 * h / g.r_outer_m
    tp = _ref_film(g, op, lambda r: h + eps * r)
    tm = _ref_film(g, op, lambda r: h - eps * r)
    mt = [_ref_integral(s[2], lambda r: np.pi * r**2) for s in (tp, tm)]
    k_sector = -(mt[0] - mt[1]) / (2 * eps)
    assert c.tilt_stiffness_sector_n_m_per_rad[0] == pytest.approx(k_sector, rel=1e-4)


def test_squeeze_damping_incompressible_limit():
    """No rotation, p_outer = p_inner: C0 and the tilt damping are the incompressible squeeze
    film of a parallel annulus (notes' formula; sector-wise tilt solution)."""
    r1, r2, h, mu = 0.08, 0.1, 3 * UM, gas.viscosity_pa_s("air", 300.0)
    band = GrooveBand(0.09, 0.1, math.radians(15), 5 * UM, 0.5)
    op = OperatingPoint(1e6, 1e6, 300.0, 0.0, "air")
    g_plain = FaceGeometry(r1, r2, 0.085)
    c = film_coefficients(g_plain, op, [h])
    c0 = 3 * np.pi * mu / (2 * h**3) * (r2**4 - r1**4 - (r2**2 - r1**2) ** 2 / math.log(r2 / r1))
    assert c.damping_n_s_per_m[0] == pytest.approx(c0, rel=1e-8)
    assert c.stiffness_n_per_m[0] == pytest.approx(0.0, abs=1e-6 * c.k_inf_n_per_m[0])
    assert c.k_inf_n_per_m[0] == pytest.approx(1e6 * np.pi * (r2**2 - r1**2) / h, rel=1e-9)
    # tilt: P'' + P'/r = k r, P(r1) = P(r2) = 0, k = 12 mu / h^3; C = -pi int P r^2 dr
    k = 12 * mu / h**3
    mat = np.array([[math.log(r1), 1.0], [math.log(r2), 1.0]])
    c1, c2 = np.linalg.solve(mat, [-k * r1**3 / 9, -k * r2**3 / 9])
    ct = -np.pi * quad(lambda r: (k * r**3 / 9 + c1 * math.log(r) + c2) * r**2, r1, r2)[0]
    assert c.tilt_damping_n_m_s_per_rad[0] == pytest.approx(ct, rel=1e-8)
    # with grooves but no rotation and no pressure drop: no pumping, still no static stiffness
    cg = film_coefficients(FaceGeometry(r1, r2, 0.085, (band,)), op, [h])
    assert abs(cg.stiffness_n_per_m[0]) < 1e-6 * cg.k_inf_n_per_m[0]
    assert cg.damping_n_s_per_m[0] > 0.0


def test_linearised_frequency_response_limits():
    ps = paper_seal("n370")
    g, op = ps.geometry, ps.operating_point
    h = 2.2 * UM
    c = film_coefficients(g, op, [h])
    k = linearised_dynamic_stiffness(g, op, h, np.array([1e-3, 1e4]))
    assert k[0].real == pytest.approx(c.stiffness_n_per_m[0], rel=1e-6)
    assert k[0].imag / (2 * np.pi * 1e-3) == pytest.approx(c.damping_n_s_per_m[0], rel=1e-5)
    # locked-gas limit approached from below at high frequency
    assert 0.85 * c.k_inf_n_per_m[0] < k[1].real < c.k_inf_n_per_m[0]


# --------------------------------------------------------------------------------------------
# GasFilm and its table
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SEALS)
def test_build_time(name):
    ps = paper_seal(name)
    t0 = time.perf_counter()
    GasFilm(ps.geometry, ps.operating_point)
    assert time.perf_counter() - t0 < 2.0


@pytest.mark.parametrize("name", SEALS)
def test_force_monotone_smooth_positive(films, name):
    gf = films[name]
    tab = gf.table()
    hh = np.exp(np.linspace(math.log(tab.h_min_m), math.log(tab.h_max_m), 4001))
    f = gf.force_n(hh)
    k = gf.stiffness_n_per_m(hh)
    assert np.all(np.diff(f) < 0.0)
    assert np.all(k > 0.0)
    assert np.all(f > gf.force_inf_n)
    assert np.all(gf.leakage_kg_s(hh) > 0.0)
    # smooth: the interpolants between nodes match fresh solutions at the mid-points
    x = tab.x0 + (np.arange(0, tab.n - 1, 7) + 0.5) * tab.dx
    hm = np.exp(x)
    ref = film_coefficients(gf.geometry, gf.operating_point, hm)
    assert np.allclose(gf.force_n(hm), ref.force_n, rtol=5e-6)
    assert np.allclose(gf.stiffness_n_per_m(hm), ref.stiffness_n_per_m, rtol=1e-4)
    assert np.allclose(gf.leakage_kg_s(hm), ref.leakage_kg_s, rtol=1e-5)
    assert np.allclose(
        gf.squeeze_damping_n_s_per_m(hm),
        ref.damping_n_s_per_m,
        rtol=1e-3,
        atol=1e-4 * np.max(np.abs(ref.damping_n_s_per_m)),
    )
    assert np.allclose(gf.k_inf_n_per_m(hm), ref.k_inf_n_per_m, rtol=1e-5)
    assert np.allclose(gf.tilt_stiffness_n_m_per_rad(hm), ref.tilt_stiffness_n_m_per_rad, rtol=1e-3)


@pytest.mark.parametrize("name", SEALS)
def test_table_reproduces_film(films, name):
    gf = films[name]
    tab = gf.table()
    h_nodes = gf.coefficients.gap_m
    assert np.allclose(np.log(h_nodes), tab.x0 + np.arange(tab.n) * tab.dx, rtol=0, atol=1e-12)
    f, dfdh = eval_table(tab, "force", h_nodes)
    assert np.allclose(f, gf.coefficients.force_n, rtol=1e-12)
    assert np.allclose(-dfdh, gf.coefficients.stiffness_n_per_m, rtol=1e-10)
    ks, _ = eval_table(tab, "stiffness", h_nodes)
    assert np.allclose(ks, gf.coefficients.stiffness_n_per_m, rtol=1e-10)
    hh = np.exp(np.linspace(math.log(0.02 * UM), math.log(300 * UM), 157))
    for nm, fun in (
        ("force", gf.force_n),
        ("damping", gf.squeeze_damping_n_s_per_m),
        ("delta_k", gf.relaxation_stiffness_n_per_m),
        ("k_inf", gf.k_inf_n_per_m),
        ("leakage", gf.leakage_kg_s),
        ("tilt_stiffness", gf.tilt_stiffness_n_m_per_rad),
        ("tilt_damping", gf.tilt_damping_n_m_s_per_rad),
    ):
        q, dq = eval_table(tab, nm, hh)
        assert np.allclose(q, fun(hh), rtol=1e-12), nm
        k = tab.row(nm)
        for h, qv, dqv in zip(hh[::13], q[::13], dq[::13], strict=True):
            qs, dqs = eval_row(
                tab.x0,
                tab.dx,
                tab.values[k],
                tab.slopes[k],
                int(tab.kinds[k]),
                float(tab.powers[k]),
                float(h),
            )
            if nm == "force":
                qs += tab.force_inf_n
            assert qs == pytest.approx(qv, rel=1e-12) and dqs == pytest.approx(dqv, rel=1e-9)
        # derivative consistent with the value (C1 interpolant): central differences
        e = 1e-6
        qp, _ = eval_table(tab, nm, hh * (1 + e))
        qm, _ = eval_table(tab, nm, hh * (1 - e))
        fd = (qp - qm) / (2 * e * hh)
        assert np.allclose(dq, fd, rtol=1e-4, atol=1e-6 * np.max(np.abs(dq))), nm
    assert gf.stiffness_n_per_m(gf.coefficients.gap_m[10]) == pytest.approx(
        gf.coefficients.stiffness_n_per_m[10], rel=1e-10
    )


def test_table_extrapolation(films):
    gf = films["n370"]
    tab = gf.table()
    big = tab.h_max_m * np.array([1.0, 2.0, 10.0, 1e3])
    f = gf.force_n(big)
    assert np.all(np.diff(f) < 0.0) and np.all(f > tab.force_inf_n)
    assert f[-1] - tab.force_inf_n < 0.01 * (f[0] - tab.force_inf_n)
    small = tab.h_min_m * np.array([1.0, 0.5, 0.1])
    fs = gf.force_n(small)
    assert np.all(np.diff(fs) > 0.0) and np.all(np.isfinite(fs))
    # continuity at the ends
    for h0 in (tab.h_min_m, tab.h_max_m):
        for nm in film.TABLE_NAMES:
            a = eval_table(tab, nm, h0 * (1 - 1e-9))
            b = eval_table(tab, nm, h0 * (1 + 1e-9))
            assert a[0] == pytest.approx(b[0], rel=1e-6) and a[1] == pytest.approx(b[1], rel=1e-5)


def test_table_numba_compiles():
    numba = pytest.importorskip("numba")
    gf_tab = GasFilm(*_seal_args("nc63"), n_nodes=64).table()
    fast = numba.njit(cache=False)(film.hermite_eval)
    k = gf_tab.row("force")
    x = math.log(3e-6)
    assert fast(gf_tab.x0, gf_tab.dx, gf_tab.values[k], gf_tab.slopes[k], x) == pytest.approx(
        film.hermite_eval(gf_tab.x0, gf_tab.dx, gf_tab.values[k], gf_tab.slopes[k], x)
    )


def _seal_args(name):
    ps = paper_seal(name)
    return ps.geometry, ps.operating_point


# --------------------------------------------------------------------------------------------
# The paper's seals
# --------------------------------------------------------------------------------------------


def test_equilibrium_gap_type28sc_within_25pct(films):
    ps = paper_seal("type28sc")
    for fc in (_closing("type28sc"), ps.closing_force_table_n):
        h = films["type28sc"].equilibrium_gap_m(fc)
        assert abs(h / ps.equilibrium_gap_table_m - 1.0) < 0.25, h
        assert films["type28sc"].stiffness_n_per_m(h) > 0.0
        assert films["type28sc"].force_n(h) == pytest.approx(fc, rel=1e-10)


@pytest.mark.parametrize("name", ["n370", "nc63"])
def test_equilibrium_gap_documented_miss(films, name):
    """NGT puts the N370 and NC-6.3 equilibria 38-60 % above the tables' gaps (docs/film.md:
    the film carries more opening force at 2.2 / 2.5 um than the closing force; the 2-D
    Reynolds check with the actual grooves agrees with NGT near these gaps)."""
    ps = paper_seal(name)
    gf = films[name]
    h = gf.equilibrium_gap_m(_closing(name))
    assert 1.3 < h / ps.equilibrium_gap_table_m < 1.7, h
    assert gf.stiffness_n_per_m(h) > 0.0 and gf.leakage_kg_s(h) > 0.0
    # the miss is a film that is too strong at the table gap, not a sign or unit slip
    assert gf.force_n(ps.equilibrium_gap_table_m) > _closing(name)
    if name == "n370":
        h_tab = gf.equilibrium_gap_m(ps.closing_force_table_n)
        assert 1.25 < h_tab / ps.equilibrium_gap_table_m < 1.5, h_tab


@pytest.mark.xfail(
    strict=True,
    reason="documented miss of the issue's 25 % criterion: docs/film.md, 'Equilibrium gaps'",
)
@pytest.mark.parametrize("name", ["n370", "nc63"])
def test_equilibrium_gap_within_25pct_of_table(films, name):
    ps = paper_seal(name)
    h = films[name].equilibrium_gap_m(_closing(name))
    assert abs(h / ps.equilibrium_gap_table_m - 1.0) < 0.25


def test_n370_stiffness_and_squeeze_number_orders_of_magnitude(films):
    gf = films["n370"]
    h = 2.2 * UM
    k = gf.stiffness_n_per_m(h)
    assert 0.5 < k / 7.6e9 < 2.0  # notes: about 7.6e9 N/m near 2.2 um
    slope = math.log(gf.stiffness_n_per_m(1.1 * h) / gf.stiffness_n_per_m(h / 1.1)) / math.log(1.21)
    assert -3.5 < slope < -1.5  # notes: falling roughly as h^-2.5
    assert 12.0 < gf.squeeze_number(h, 800.0) < 27.0  # notes: about 18


@pytest.mark.parametrize("name", SEALS)
def test_maxwell_zener_at_equilibrium(films, name):
    gf = films[name]
    h = gf.equilibrium_gap_m(_closing(name))
    assert gf.maxwell_zener_valid(h)
    assert gf.k_inf_n_per_m(h) > gf.stiffness_n_per_m(h) > 0.0
    assert gf.squeeze_damping_n_s_per_m(h) > 0.0 and gf.tau_s(h) > 0.0
    f = np.array([1e-3, 100.0, 200.0, 500.0, 800.0, 1e7])
    kd = gf.dynamic_stiffness(h, f)
    assert kd[0].real == pytest.approx(gf.stiffness_n_per_m(h), rel=1e-6)
    assert kd[0].imag / (2e-3 * np.pi) == pytest.approx(gf.squeeze_damping_n_s_per_m(h), rel=1e-6)
    assert kd[-1].real == pytest.approx(gf.k_inf_n_per_m(h), rel=1e-3)
    assert np.all(np.diff(kd.real) > 0.0)
    # against the linearised NGT-Reynolds frequency response over the paper's band
    ex = linearised_dynamic_stiffness(gf.geometry, gf.operating_point, h, f[1:5])
    assert np.allclose(kd[1:5].real, ex.real, rtol=0.1)
    assert np.all(gf.tilt_stiffness_n_m_per_rad(h) > 0.0)
    assert gf.tilt_damping_n_m_s_per_rad(h) > 0.0 and gf.tilt_tau_s(h) > 0.0
    kt = gf.tilt_dynamic_stiffness(h, np.array([1e-3, 1e7]))
    assert kt[0].real == pytest.approx(gf.tilt_stiffness_n_m_per_rad(h), rel=1e-6)
    assert kt[1].real == pytest.approx(gf.tilt_k_inf_n_m_per_rad(h), rel=1e-3)


def test_type28sc_strongly_pumped_range(films):
    """Below about 5 um the 28SC film is pumped so hard that its gas content falls as the gap
    opens: C0 < 0 there, and K_inf < K_s in part of it (docs/film.md). Confirmed by the
    frequency-domain solution, which shows negative damping at low frequency."""
    gf = films["type28sc"]
    h = 0.75 * UM
    assert gf.squeeze_damping_n_s_per_m(h) < 0.0
    assert gf.relaxation_stiffness_n_per_m(h) < 0.0
    ex = linearised_dynamic_stiffness(gf.geometry, gf.operating_point, h, np.array([1.0]))
    assert ex[0].imag < 0.0
    assert ex[0].imag / (2 * np.pi) == pytest.approx(gf.squeeze_damping_n_s_per_m(h), rel=1e-2)
    kinds = dict(zip(gf.table().names, gf.table().kinds, strict=True))
    assert kinds["damping"] == film.KIND_SCALED and kinds["force"] == film.KIND_LOG


def test_equilibrium_gap_errors(films):
    gf = films["n370"]
    with pytest.raises(ValueError):
        gf.equilibrium_gap_m(gf.force_inf_n * 0.99)
    with pytest.raises(ValueError):
        gf.equilibrium_gap_m(1e9)
    hs = gf.equilibrium_gap_m(np.array([70e3, 75e3]))
    assert hs.shape == (2,) and hs[0] > hs[1]


# --------------------------------------------------------------------------------------------
# 2-D Reynolds cross-check of narrow groove theory
# --------------------------------------------------------------------------------------------


def test_reynolds_2d_cross_check_n370():
    ps = paper_seal("n370")
    g, op = ps.geometry, ps.operating_point
    h = 2.2 * UM
    ngt = solve_film(g, op, h)
    r12 = solve_reynolds_2d(g, op, h, n_r=60, n_theta=60)
    assert r12.n_grooves == 12
    assert r12.leakage_kg_s == pytest.approx(r12.leakage_outer_kg_s, rel=1e-8)
    assert r12.p_pa.max() > op.p_outer_pa  # the spiral grooves pump inwards
    d12 = r12.opening_force_n / ngt.opening_force_n - 1.0
    assert -0.05 < d12 < 0.0  # 12 grooves: 2.7 % below NGT (docs/film.md)
    assert r12.leakage_kg_s == pytest.approx(ngt.leakage_kg_s, rel=0.15)
    # NGT is the many-groove limit: the difference shrinks with more grooves
    r48 = solve_reynolds_2d(g, op, h, n_grooves=48, n_r=240, n_theta=40)
    d48 = r48.opening_force_n / ngt.opening_force_n - 1.0
    assert abs(d48) < 0.5 * abs(d12) and abs(d48) < 0.02
    # handedness: grooves spiralling the other way pump outwards and the film collapses
    rev = FaceGeometry(
        g.r_inner_m,
        g.r_outer_m,
        g.r_balance_m,
        (GrooveBand(0.101, 0.1125, math.radians(15), 7 * UM, 0.5, False),),
        12,
    )
    r_rev = solve_reynolds_2d(rev, op, h, n_r=60, n_theta=60)
    assert r_rev.opening_force_n < r12.opening_force_n
    i_root = int(np.searchsorted(r12.r_m, 0.101))
    assert r12.p_pa[i_root].mean() > op.p_outer_pa > r_rev.p_pa[i_root].mean()
    # NGT with pumps_inward=False describes the same reversed spiral: 12 grooves 7.5 % above,
    # 48 grooves within 3 % (finite groove counts weaken the pumping in either direction)
    f_rev = solve_film(rev, op, h).opening_force_n
    r_rev48 = solve_reynolds_2d(rev, op, h, n_grooves=48, n_r=240, n_theta=40)
    assert f_rev < r_rev48.opening_force_n < r_rev.opening_force_n < 1.1 * f_rev
    assert r_rev48.opening_force_n < 1.03 * f_rev


# --------------------------------------------------------------------------------------------
# robustness over random single-band seals
# --------------------------------------------------------------------------------------------


def _single_band_seal(r1, width, groove_share, angle_deg, depth_um, frac, p2_mpa, rpm):
    r2 = r1 * (1 + width)
    rg = r2 - groove_share * (r2 - r1)
    band = GrooveBand(rg, r2, math.radians(angle_deg), depth_um * UM, frac)
    g = FaceGeometry(r1, r2, 0.5 * (r1 + r2), (band,), 12)
    op = OperatingPoint(p2_mpa * 1e6, 0.1e6, 300.0, film.rpm_to_rad_s(rpm), "air")
    return g, op


# low pressure ratio, pumping-dominated films that broke the inward shooting (CI), and the
# stiffest corner of the strategy (SDIRK4 on the band): docs/film.md, "Shooting"
_KW = dict(r1=0.125, width=0.25, groove_share=0.5, depth_um=2.0, frac=0.5)


@settings(max_examples=25, deadline=None)
@given(
    r1=st.floats(0.02, 0.15),
    width=st.floats(0.1, 0.3),
    groove_share=st.floats(0.2, 0.8),
    angle_deg=st.floats(5.0, 40.0),
    depth_um=st.floats(2.0, 20.0),
    frac=st.floats(0.1, 0.9),
    p2_mpa=st.floats(0.11, 12.0),
    rpm=st.floats(0.0, 40000.0),
    gap_um=st.floats(0.1, 50.0),
)
@example(**_KW, angle_deg=11.0, p2_mpa=0.111328125, rpm=3076.0, gap_um=1.0)
@example(**_KW, angle_deg=5.0, p2_mpa=0.111328125, rpm=1006.0, gap_um=0.5)
@example(**_KW, angle_deg=5.0, p2_mpa=0.25, rpm=1002.0, gap_um=0.5)
@example(
    r1=0.15, width=0.3, groove_share=0.8, angle_deg=5.0, depth_um=2.0, frac=0.5,
    p2_mpa=0.11, rpm=40000.0, gap_um=0.1,
)
@example(
    r1=0.046875, width=0.1875, groove_share=0.625, angle_deg=11.0, depth_um=2.0, frac=0.5,
    p2_mpa=0.5, rpm=22665.0, gap_um=0.1015625,
)
def test_random_seals_solve(
    r1, width, groove_share, angle_deg, depth_um, frac, p2_mpa, rpm, gap_um
):
    g, op = _single_band_seal(r1, width, groove_share, angle_deg, depth_um, frac, p2_mpa, rpm)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = solve_film(g, op, gap_um * UM)
    # inward-pumping grooves: marched from r1 (exact there), the mass flow shot at p(r2). Where
    # the grooves pump far above p2 the end pressure is a small difference of large ones and
    # carries their rounding (2e-12 at 0.5 MPa under an 82 MPa peak), hence 1e-9 at r2
    assert sol.p_pa[0] == pytest.approx(0.1e6, rel=1e-12)
    assert sol.p_pa[-1] == pytest.approx(p2_mpa * 1e6, rel=1e-9)
    assert sol.leakage_kg_s > 0.0
    assert sol.opening_force_n > hydrostatic_force_n(g, op) * (1 - 1e-9)
    assert sol.opening_force_n < sol.peak_pressure_pa * g.face_area_m2


def test_pumping_dominated_low_pressure_film():
    """Grooves that pump 0.11 MPa up to several MPa: the inward shooting lost the solution
    (docs/film.md, "Shooting"). Marched outwards it is well conditioned; at 10000 rpm the band
    is stiff for RK4 at the default steps and is stepped with SDIRK4. Checked against RK4 with
    fine steps, the vectorised solver, finite differences and the frequency-domain limit."""
    for rpm, stiff in ((3076.0, False), (10000.0, True)):
        g, op = _single_band_seal(**_KW, angle_deg=5.0, p2_mpa=0.111328125, rpm=rpm)
        h = 0.5 * UM
        model = FaceModel(g, op, None)
        assert model.outward
        assert bool(model.stiff(model.coeffs(np.array([h])))[0][0]) is stiff
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            sol = solve_film(g, op, h)
            fine = solve_film(g, op, h, steps_per_unit_log_r=8000.0)  # RK4 throughout
            c = film_coefficients(g, op, [h * (1 - 1e-4), h, h * (1 + 1e-4)])
            k = linearised_dynamic_stiffness(g, op, h, np.array([1e-3]))
        assert sol.p_pa[0] == op.p_inner_pa
        assert sol.p_pa[-1] == pytest.approx(op.p_outer_pa, rel=1e-12)
        assert sol.peak_pressure_pa > 10 * op.p_outer_pa
        assert sol.opening_force_n == pytest.approx(fine.opening_force_n, rel=1e-7)
        assert sol.leakage_kg_s == pytest.approx(fine.leakage_kg_s, rel=1e-7)
        assert c.force_n[1] == pytest.approx(sol.opening_force_n, rel=1e-11)
        assert c.leakage_kg_s[1] == pytest.approx(sol.leakage_kg_s, rel=1e-9)
        k_fd = -(c.force_n[2] - c.force_n[0]) / (2e-4 * h)
        assert c.stiffness_n_per_m[1] == pytest.approx(k_fd, rel=1e-5)
        assert k[0].real == pytest.approx(c.stiffness_n_per_m[1], rel=1e-6)
        assert k[0].imag / (2 * np.pi * 1e-3) == pytest.approx(c.damping_n_s_per_m[1], rel=1e-5)


def test_bidirectional_face_solves():
    """Bands pumping both ways (towards a central dam): marched inwards, against the outer
    band's pumping; fine at these conditions (docs/film.md, "Shooting")."""
    outer = GrooveBand(0.105, 0.1125, math.radians(15), 7 * UM, 0.5, True)
    inner = GrooveBand(0.09, 0.097, math.radians(15), 7 * UM, 0.5, False)
    g = FaceGeometry(0.09, 0.1125, 0.095, (outer, inner), 12)
    op = OperatingPoint(0.12e6, 0.1e6, 298.0, film.rpm_to_rad_s(30000.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = solve_film(g, op, 1.0 * UM)
        c = film_coefficients(g, op, [1.0 * UM])
    assert sol.p_pa[0] == pytest.approx(op.p_inner_pa, rel=1e-9)
    assert sol.p_pa[-1] == op.p_outer_pa
    assert sol.peak_pressure_pa > 10 * op.p_outer_pa  # both bands pump towards the dam
    assert c.force_n[0] == pytest.approx(sol.opening_force_n, rel=1e-11)
