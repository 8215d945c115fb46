"""The cheaper nonlinear step (engine film tables, Jacobian assembly, reduced linear solves).

The engine's film tables (chain.engine_film_rows, evaluated by engine._film3) hold F_s,
K_inf - K_s and 1/tau themselves on a finer grid, logarithms only where the direct form would
err; they must stay the function the film's logarithmic table (chain.build_film_table) defines.
The Jacobian is assembled element by element (eval_model still zeroes the whole matrix), and
the Rosenbrock linear systems are reduced by the ring positions (engine._red_*), with a
fallback for state sets not laid out as linear.active_states builds them. Last, the engine on
the N370 preset in its failure case against the tight-tolerance Radau reference.
"""

from __future__ import annotations

import numpy as np
import pytest

import jacobian_check
from jacobian_check import jacobian_mismatch
from seal_monitor.physics import engine as E
from seal_monitor.physics.chain import GasFilmElement, build_film_table, compile_chain
from seal_monitor.physics.equilibrium import eval_rhs, static_equilibrium
from seal_monitor.physics.linear import active_states
from seal_monitor.physics.presets import build_model, load_preset
from seal_monitor.physics.reference import reference_run
from seal_monitor.twin.stream import StreamingTwin

FS = 20000.0
FILM_PRESETS = ("n370", "nc63", "type28sc_stage2", "n370_two_mass")
#: The engine's film quantities against the logarithmic table (documented: 1e-7 relative).
TABLE_RTOL = 1e-7

_cache: dict[str, tuple] = {}


def _preset(name: str):
    """(model, compiled chain) of a preset, built once per session."""
    if name not in _cache:
        model = build_model(load_preset(name))
        _cache[name] = (model, compile_chain(model))
    return _cache[name]


def _films(name: str):
    """[(element index, film law)] of the preset's gas films, in the compiled order."""
    model, cc = _preset(name)
    laws = [el.film for iface in model.interfaces for el in iface.elements
            if isinstance(el, GasFilmElement)]
    elems = [int(e) for e in np.where(cc.etype == E.GAS_FILM)[0]]
    assert len(laws) == len(elems) >= 1
    return list(zip(elems, laws, strict=True))


# ---- film tables ------------------------------------------------------------------------


def _log_table_reference(tb, x: np.ndarray) -> np.ndarray:
    """F_s, K_inf - K_s, 1/tau at x = ln h from the film's logarithmic table as the engine
    used to evaluate it: cubic Hermite in x of ln F_s, ln dK, ln tau, linear in x beyond the
    end nodes (written out here, independently of chain._hermite_in)."""
    y, dy, x0, dx = tb.y, tb.dy, tb.x0, tb.dx
    n = y.shape[1]
    u = (x - x0) / dx
    i = np.clip(np.floor(u).astype(np.int64), 0, n - 2)
    t = u - i
    h00 = 2 * t**3 - 3 * t**2 + 1
    h10 = t**3 - 2 * t**2 + t
    h01 = -2 * t**3 + 3 * t**2
    h11 = t**3 - t**2
    val = h00 * y[:, i] + h10 * dx * dy[:, i] + h01 * y[:, i + 1] + h11 * dx * dy[:, i + 1]
    lo = u <= 0.0
    hi = u >= n - 1
    val[:, lo] = y[:, :1] + dy[:, :1] * (x[lo] - x0)
    val[:, hi] = y[:, -1:] + dy[:, -1:] * (x[hi] - (x0 + (n - 1) * dx))
    out = np.exp(val)
    out[2] = 1.0 / out[2]  # tau -> 1/tau
    return out


def _film_functions(film, h: np.ndarray) -> np.ndarray:
    """F_s, K_inf - K_s, 1/tau straight from the film law, with the engine's passivity floor
    (K_inf - K_s >= 0.05 K_s, C0 >= 1e-6 s x K_s)."""
    f = np.asarray(film.force_n(h), float)
    ks = np.asarray(film.stiffness_n_per_m(h), float)
    dk = np.maximum(np.asarray(film.k_inf_n_per_m(h), float) - ks, 0.05 * ks)
    c0 = np.maximum(np.asarray(film.squeeze_damping_n_s_per_m(h), float), 1e-6 * ks)
    return np.vstack([f, dk, dk / c0])


def _engine_film(cc, it: int, h: np.ndarray, want_d: bool = True, tab_y=None) -> np.ndarray:
    """engine._film3 at each gap: rows F_s, dF_s/dh, dK, ddK/dh, 1/tau, d(1/tau)/dh."""
    ty = cc.tab_y if tab_y is None else tab_y
    x0, dx, n = float(cc.tab_x0[it]), float(cc.tab_dx[it]), int(cc.tab_n[it])
    return np.array([E._film3(ty, cc.tab_dy, it, x0, dx, n, float(hh), want_d)
                     for hh in h]).T


def _probe_gaps(tb, film, cc, it: int) -> np.ndarray:
    """ln h points over the table and half a unit of ln h beyond either end: a dense uniform
    grid, every node of the engine's (finer) grid at and next to it, and dense points around
    the kinks of the passivity floor (where it switches on or off)."""
    n = tb.y.shape[1]
    x_end = tb.x0 + (n - 1) * tb.dx
    parts = [np.linspace(tb.x0 - 0.5, x_end + 0.5, 4001)]
    dxe = float(cc.tab_dx[it])
    nodes = float(cc.tab_x0[it]) + dxe * np.arange(int(cc.tab_n[it]))
    parts += [nodes, nodes + 1e-7 * dxe, nodes - 1e-7 * dxe]
    xf = np.linspace(tb.x0, x_end, 20001)
    hf = np.exp(xf)
    ks = film.stiffness_n_per_m(hf)
    for d in (film.k_inf_n_per_m(hf) - 1.05 * ks, film.squeeze_damping_n_s_per_m(hf) - 1e-6 * ks):
        for j in np.where(np.diff(np.sign(d)) != 0)[0]:
            parts.append(xf[j] + np.linspace(-2 * tb.dx, 2 * tb.dx, 201))
    x = np.concatenate(parts)
    return np.sort(x)


@pytest.mark.parametrize("preset", FILM_PRESETS)
def test_engine_film_tables_reproduce_the_logarithmic_film_table(preset):
    """Values of _film3 within 1e-7 (relative) of the logarithmic film table on a dense set
    of gaps (between the nodes, at and next to them, near the passivity floor's kinks, and
    in the power-law continuation beyond the ends); equal to the film law itself at the film
    table's nodes; derivatives equal to central differences of the values; want_d=False
    gives the same values and no derivatives."""
    _, cc = _preset(preset)
    for e, film in _films(preset):
        it = int(cc.etab[e])
        tb = build_film_table(film)
        x = _probe_gaps(tb, film, cc, it)
        h = np.exp(x)
        eng = _engine_film(cc, it, h)
        vals = eng[0::2]
        ref = _log_table_reference(tb, x)
        rel = np.max(np.abs(vals / ref - 1.0), axis=1)
        assert np.all(rel < TABLE_RTOL), f"{preset}: F_s, dK, 1/tau off the table by {rel}"

        # at the film table's nodes: the film law itself (the table holds its values there)
        hn = np.exp(tb.x0 + tb.dx * np.arange(tb.y.shape[1]))
        at_nodes = _engine_film(cc, it, hn, want_d=False)[0::2]
        np.testing.assert_allclose(at_nodes, _film_functions(film, hn), rtol=1e-10, atol=0)

        # the derivatives (d/dh) against central differences of the values (in ln h, step
        # d), measured as d ln q / d ln h (relative where that is steep: ~200 next to Type
        # 28SC's kinks). Where the stencil would straddle a node (the interpolant is only C1
        # there; its curvature jumps, steeply near the kinks) against second-order one-sided
        # differences instead
        d = 1e-6
        x0, dxe = float(cc.tab_x0[it]), float(cc.tab_dx[it])

        def ln_q(xx, it=it):
            return np.log(np.abs(_engine_film(cc, it, np.exp(xx), want_d=False)[0::2]))

        dln_q = eng[1::2] * h / vals
        central = np.floor((x - d - x0) / dxe) == np.floor((x + d - x0) / dxe)
        fd = (ln_q(x[central] + d) - ln_q(x[central] - d)) / (2 * d)
        err_c = np.max(np.abs(dln_q[:, central] - fd) / (1 + np.abs(fd)), axis=1)
        assert np.all(err_c < 1e-6), f"{preset}: d ln q/d ln h off central differences {err_c}"
        # next to a node: from its own side; at a node: from both (the slope is continuous)
        xs = x[~central]
        node = x0 + dxe * np.round((xs - x0) / dxe)
        at_node = np.abs(xs - node) < 1e-9 * dxe
        q0 = ln_q(xs)
        for sd in (1.0, -1.0):
            sel = at_node | ((xs > node) if sd > 0 else (xs < node))
            fd1 = sd * (-3 * q0 + 4 * ln_q(xs + sd * d) - ln_q(xs + 2 * sd * d)) / (2 * d)
            err_1 = np.max((np.abs(dln_q[:, ~central] - fd1) / (1 + np.abs(fd1)))[:, sel],
                           axis=1)
            assert np.all(err_1 < 1e-6), f"{preset}: next to nodes ({sd:+.0f}) off by {err_1}"
        assert np.count_nonzero(at_node) >= int(cc.tab_n[it]) - 2
        # the derivative is not trivially small: the check means something
        assert np.all(np.max(np.abs(dln_q), axis=1) > 0.1)

        no_d = _engine_film(cc, it, h, want_d=False)
        np.testing.assert_array_equal(no_d[0::2], vals)
        assert not np.any(no_d[1::2])


def _direct_form_error(cc, it: int, tb) -> np.ndarray:
    """Per row: the largest relative error the direct form (cubic Hermite of the quantity
    itself, node values and slopes of the engine's grid) would make against the logarithmic
    table, between the engine's nodes."""
    n = int(cc.tab_n[it])
    mask = int(cc.tab_y[it, 0, n])
    x0, dx = float(cc.tab_x0[it]), float(cc.tab_dx[it])
    v = cc.tab_y[it, :, :n].copy()
    dv = cc.tab_dy[it, :, :n].copy()
    for r in range(3):
        if mask & (1 << r):  # ln q and d ln q/dx -> q and dq/dx
            v[r] = np.exp(v[r])
            dv[r] = v[r] * dv[r]
    t = np.linspace(0.0, 1.0, 13)[1:-1]
    xs = (x0 + dx * np.arange(n - 1)[:, None] + dx * t[None, :]).ravel()
    i = np.clip(np.floor((xs - x0) / dx).astype(np.int64), 0, n - 2)
    s = (xs - x0) / dx - i
    val = (v[:, i] * (2 * s**3 - 3 * s**2 + 1) + dx * dv[:, i] * (s**3 - 2 * s**2 + s)
           + v[:, i + 1] * (3 * s**2 - 2 * s**3) + dx * dv[:, i + 1] * (s**3 - s**2))
    return np.max(np.abs(val / _log_table_reference(tb, xs) - 1.0), axis=1)


@pytest.mark.parametrize("preset", FILM_PRESETS)
def test_a_row_is_logarithmic_exactly_where_the_direct_form_would_err(preset):
    _, cc = _preset(preset)
    for e, film in _films(preset):
        it = int(cc.etab[e])
        mask = int(cc.tab_y[it, 0, int(cc.tab_n[it])])
        err = _direct_form_error(cc, it, build_film_table(film))
        for r in range(3):
            if mask & (1 << r):
                assert err[r] > 10 * TABLE_RTOL, f"{preset}: row {r} logarithmic needlessly"
            else:
                assert err[r] < TABLE_RTOL, f"{preset}: row {r} direct but errs {err[r]:.3g}"


def test_type28sc_uses_logarithmic_rows():
    """Type 28SC's passivity floor (0.35-4.87 um) puts kinks into dK and 1/tau that the
    direct form cannot follow: those rows stay logarithms (the mask of _film3 is in use), and
    evaluating them as direct rows would be far off the film table."""
    _, cc = _preset("type28sc_stage2")
    ((e, film),) = _films("type28sc_stage2")
    it = int(cc.etab[e])
    n = int(cc.tab_n[it])
    mask = int(cc.tab_y[it, 0, n])
    assert mask != 0
    tb = build_film_table(film)
    x = np.linspace(tb.x0, tb.x0 + tb.dx * (tb.y.shape[1] - 1), 3001)
    ref = _log_table_reference(tb, x)
    ignored = cc.tab_y.copy()
    ignored[it, 0, n] = 0.0  # the mask ignored: logarithms taken for the quantities
    wrong = _engine_film(cc, it, np.exp(x), want_d=False, tab_y=ignored)[0::2]
    for r in range(3):
        if mask & (1 << r):
            assert np.max(np.abs(wrong[r] / ref[r] - 1.0)) > 0.5


# ---- the Jacobian -----------------------------------------------------------------------


def _film_gap(cc, y: np.ndarray, e: int) -> float:
    k = int(cc.eiface[e])
    za = y[0] if k == 0 else y[2 + k - 1]
    zb = 0.0 if k == cc.n_rings else y[2 + k]
    return float(cc.epar[e, E.P_H0] - (za - zb))


def _with_gap(cc, y: np.ndarray, e: int, h: float) -> np.ndarray:
    """y with the rings beyond film element e shifted so that its gap is h."""
    y = y.copy()
    d = h - _film_gap(cc, y, e)
    for b in range(int(cc.eiface[e]) + 1, cc.n_rings + 1):
        y[2 + b - 1] += d
    assert _film_gap(cc, y, e) == pytest.approx(h, rel=1e-9, abs=1e-15)
    return y


def _stir(cc, y: np.ndarray, rng) -> np.ndarray:
    """Ring velocities, tilts, tilt rates and element states off their rest values."""
    y = y.copy()
    nr = cc.n_rings
    y[2 + nr:2 + 2 * nr] = rng.normal(size=nr) * 1e-3
    y[2 + 2 * nr:2 + 3 * nr] += rng.normal(size=nr) * 1e-5
    y[2 + 3 * nr:2 + 4 * nr] = rng.normal(size=nr) * 1e-2
    for e, t in enumerate(cc.etype):
        q = int(cc.eq0[e])
        if t == E.GAS_FILM:
            y[q] = rng.normal() * 10.0
            y[q + 1] = rng.normal() * 0.1
        elif t == E.FRICTION:
            y[q] = y[2] + rng.normal() * 1e-6
    return y


def _mode_sets(cc, base: np.ndarray) -> list[np.ndarray]:
    """Every combination of open/closed contacts (and stuck / slipping either way for
    friction) on top of the equilibrium modes."""
    sets = [base.copy()]
    for e, t in enumerate(cc.etype):
        choices = (0, 1) if t == E.CONTACT else (0, 1, -1) if t == E.FRICTION else None
        if choices is None:
            continue
        new = []
        for m in sets:
            for c in choices:
                mm = m.copy()
                mm[e] = c
                new.append(mm)
        sets = new
    return sets


@pytest.fixture(params=[True, False], ids=["tilt", "axial"])
def use_tilt(request, monkeypatch):
    """jacobian_mismatch with eval_rhs at the given use_tilt (the helper itself uses the
    default, True)."""
    calls = []

    def rhs(*args):
        calls.append(1)
        return eval_rhs(*args, use_tilt=request.param)

    monkeypatch.setattr(jacobian_check, "eval_rhs", rhs)
    yield request.param
    assert calls  # the helper went through the patched right-hand side


@pytest.mark.parametrize("preset", FILM_PRESETS)
def test_jacobian_of_film_presets_matches_finite_differences(preset, use_tilt):
    """Analytic Jacobian against central differences at gaps across the film table (asperity
    contact at the smallest, the logarithmic rows of Type 28SC inside its passivity floor,
    the power-law continuation beyond the table) with the rings moving and tilted, in every
    combination of contact modes."""
    _, cc = _preset(preset)
    y0, modes0 = static_equilibrium(cc, 1e-5, 1e-4)
    e = _films(preset)[0][0]
    h0 = float(cc.epar[e, E.P_H0])
    rng = np.random.default_rng(11)
    mode_sets = _mode_sets(cc, modes0)
    worst = 0.0
    for i, h in enumerate((0.03e-6, 0.1e-6, 0.5e-6, 1e-6, 2e-6, 0.5 * h0, h0, 2 * h0, 20e-6,
                           70e-6)):
        y = _stir(cc, _with_gap(cc, y0, e, h), rng)
        for j, modes in enumerate(mode_sets):
            mm = jacobian_mismatch(cc, y, modes, 0.02, 0.001, seed=10 * i + j)
            worst = max(worst, mm)
    assert worst < 1e-5


def test_jacobian_of_the_contact_compressor_matches_finite_differences(use_tilt):
    """Contact seal preset (seat contact, O-ring friction): every contact and friction mode,
    at and off the equilibrium."""
    _, cc = _preset("contact_compressor")
    y0, modes0 = static_equilibrium(cc, 1e-5, 1e-4)
    rng = np.random.default_rng(5)
    for i in range(3):
        y = y0 if i == 0 else _stir(cc, y0, rng)
        for j, modes in enumerate(_mode_sets(cc, modes0)):
            assert jacobian_mismatch(cc, y, modes, 0.02, 0.001, seed=10 * i + j) < 1e-5


def _model_args(cc):
    return (cc.n_rings, cc.mass, cc.inertia, cc.p_force, cc.p_moment, cc.etype, cc.eiface,
            cc.epar, cc.eq0, cc.etab, cc.tab_y, cc.tab_dy, cc.tab_x0, cc.tab_dx, cc.tab_n)


@pytest.mark.parametrize("preset", ["n370", "type28sc_stage2", "nc63", "contact_compressor"])
@pytest.mark.parametrize("tilt", [True, False])
def test_eval_model_zeroes_the_jacobian_and_eval_keeps_the_rows_the_integrator_reads(
        preset, tilt):
    """eval_model gives the same Jacobian (and rates) whatever jac held before; the
    allocation-free _eval the integrator calls gives the same rows of the integrated set
    (linear.active_states) from a garbage-filled jac, and with tilt the whole matrix."""
    _, cc = _preset(preset)
    n = cc.n_state
    ne = len(cc.etype)
    y, modes = static_equilibrium(cc, 1e-5, 1e-4)
    y = _stir(cc, y, np.random.default_rng(2))
    modes[cc.etype == E.CONTACT] = 1
    out = {}
    for fill in (0.0, 1e30, np.nan):
        dy = np.full(n, fill)
        jac = np.full((n, n), fill)
        E.eval_model(y, 0.02, 0.001, modes, True, dy, jac, *_model_args(cc), tilt,
                     np.zeros(ne), np.zeros(ne))
        out[fill] = (dy, jac)
    dy0, jac0 = out[0.0]
    _, act = active_states(cc, tilt)
    assert np.count_nonzero(jac0[act]) >= act.size  # a real Jacobian
    for fill in (1e30, np.nan):
        np.testing.assert_array_equal(out[fill][0], dy0)
        np.testing.assert_array_equal(out[fill][1], jac0)

    dy = np.full(n, 1e30)
    jac = np.full((n, n), 1e30)
    E._eval(y, 0.02, 0.001, modes, True, dy, jac, *_model_args(cc), tilt, np.zeros(ne),
            np.zeros(ne), np.zeros(6))
    np.testing.assert_array_equal(dy, dy0)
    np.testing.assert_array_equal(jac[act], jac0[act])
    if tilt:
        np.testing.assert_array_equal(jac, jac0)


# ---- the reduced linear solve -----------------------------------------------------------


def _reduced_solve(jac: np.ndarray, act: np.ndarray, nr: int, hg: float, b: np.ndarray):
    """Solve (I/(h gamma) - J[act, act]) K = b for each row of b as integrate_interval
    does (_red_split, _red_build, _lu_factor, _red_solve). Returns (split, K)."""
    na = act.size
    nrr, s2, nred = E._red_split(act, na, nr)
    lu = np.zeros((na, na + 2 * nr))
    piv = np.zeros(na, dtype=np.int64)
    E._red_build(jac, act, nrr, s2, nred, 1.0 / hg, hg, lu)
    assert E._lu_factor(lu, piv, nred)
    kst = np.array(b, float, copy=True)
    tmp = np.zeros(na)
    for s in range(kst.shape[0]):
        E._red_solve(lu, piv, kst, s, nrr, s2, nred, hg, tmp)
    return (int(nrr), int(s2), int(nred)), kst


def _dense_solve(jac, act, hg, b):
    g = np.eye(act.size) / hg - jac[np.ix_(act, act)]
    return np.linalg.solve(g, b.T).T


def _solve_case(preset: str, tilt: bool, seed: int):
    """A real Jacobian (off the equilibrium, contacts closed), the integrated set and
    right-hand sides of the size of stage increments."""
    _, cc = _preset(preset)
    rng = np.random.default_rng(seed)
    y, modes = static_equilibrium(cc, 1e-5, 1e-4, tilt)
    y = _stir(cc, y, rng)
    modes[cc.etype == E.CONTACT] = 1
    _, jac = eval_rhs(cc, y, modes, 0.02, 0.001, use_tilt=tilt)
    _, act = active_states(cc, tilt)
    b = rng.normal(size=(3, act.size)) * cc.atol()[act] * 1e4
    return cc, jac, act, b


def _assert_same_solution(k, x):
    rel = np.max(np.abs(k - x) / np.abs(x))
    assert rel < 1e-7, f"reduced solve off the dense solve by {rel:.3g} (relative)"


@pytest.mark.parametrize("preset", ["n370", "type28sc_stage2", "nc63", "contact_compressor"])
@pytest.mark.parametrize("tilt", [False, True], ids=["axial", "tilt"])
@pytest.mark.parametrize("hg", [1e-7, 1e-5, 1e-3])
def test_reduced_solve_matches_a_dense_solve(preset, tilt, hg):
    cc, jac, act, b = _solve_case(preset, tilt, 1)
    nr = cc.n_rings
    (nrr, s2, nred), k = _reduced_solve(jac, act, nr, hg, b)
    # the positions are eliminated (N370: 4 unknowns of 7 axially, 8 of 14 with tilt)
    assert nrr == nr
    assert (s2 >= 0) == tilt
    assert nred == act.size - (2 * nr if tilt else nr)
    _assert_same_solution(k, _dense_solve(jac, act, hg, b))


@pytest.mark.parametrize("preset", ["n370", "nc63", "contact_compressor"])
@pytest.mark.parametrize("tilt", [False, True], ids=["axial", "tilt"])
def test_reduced_solve_falls_back_for_other_layouts(preset, tilt):
    """A state set laid out otherwise (permuted; velocities swapped; with tilt, only the
    tilt block out of order) is solved right: nothing (or only the axial positions)
    eliminated."""
    cc, jac, act, b = _solve_case(preset, tilt, 3)
    nr = cc.n_rings
    rng = np.random.default_rng(4)
    perms = [rng.permutation(act.size) for _ in range(3)]
    if nr >= 2:
        p = np.arange(act.size)
        p[[nr, nr + 1]] = p[[nr + 1, nr]]  # two ring velocities swapped
        perms.append(p)
    for p in perms:
        if np.array_equal(act[p], act):
            continue
        (nrr, s2, nred), k = _reduced_solve(jac, act[p], nr, 1e-5, b[:, p])
        # the axial positions are eliminated only where they and their velocities are still
        # in place; a permutation moves the tilt block away
        axial_kept = np.array_equal(act[p][:2 * nr], act[:2 * nr])
        assert (nrr, s2, nred) == ((nr, -1, act.size - nr) if axial_kept else (0, -1, act.size))
        _assert_same_solution(k, _dense_solve(jac, act[p], 1e-5, b[:, p]))
    if tilt and nr >= 2:
        # the axial block as active_states lays it out, the tilt positions out of order
        s2_ok = int(np.where(act == 2 + 2 * nr)[0][0])
        p = np.arange(act.size)
        p[[s2_ok, s2_ok + 1]] = p[[s2_ok + 1, s2_ok]]
        (nrr, s2, nred), k = _reduced_solve(jac, act[p], nr, 1e-5, b[:, p])
        assert (nrr, s2, nred) == (nr, -1, act.size - nr)
        _assert_same_solution(k, _dense_solve(jac, act[p], 1e-5, b[:, p]))


# ---- the engine's results ---------------------------------------------------------------


def test_n370_failure_case_matches_the_tight_tolerance_radau_reference():
    """N370 at 800 Hz / 150 um (the paper's rotor ring separation; bench FAILURE case),
    faded in over two periods so that 10 ms reach lift-off and the stop: the engine at its
    default tolerances within 2 nm (gap) and 5 nm (lift-off) of solve_ivp Radau at rtol 1e-12
    (gap atol 1e-14 m)."""
    _, cc = _preset("n370")
    f_hz, amp, ramp = 800.0, 150e-6, 2.5e-3
    t = np.arange(int(round(0.01 * FS))) / FS
    env = np.where(t < ramp, 0.5 * (1 - np.cos(np.pi * t / ramp)), 1.0)
    z = amp * env * np.sin(2 * np.pi * f_hz * t)
    r = StreamingTwin(cc, use_angle=False).advance(0.0, FS, z)
    assert r.ok and r.events >= 10 and r.rotor_ring_liftoff_m.max() > 40e-6
    ref = reference_run(cc, FS, z, None, use_tilt=False, rtol=1e-12, atol_scale=1e-4)
    gap_err = np.max(np.abs(ref["gap_axial_m"] - r.gap_axial_m))
    lift_err = np.max(np.abs(ref["liftoff_m"] - r.rotor_ring_liftoff_m))
    assert gap_err < 2e-9, f"gap {gap_err * 1e9:.3g} nm off the reference"
    assert lift_err < 5e-9, f"lift-off {lift_err * 1e9:.3g} nm off the reference"
