"""The exact linear fast path of the streaming twin.

In healthy operation the chain barely leaves its static equilibrium: contacts stay in their
nominal modes (seats closed, stops open, friction stuck), the faces stay clear of asperity
contact and the film's nonlinearity contributes far less than the integrator's tolerance. The
twin then steps the chain's linearisation about that equilibrium exactly, one matrix product
per sample, with the rotor face moving linearly between samples (first-order hold, as the
nonlinear integrator assumes):

    x[k+1] = Phi x[k] + G0 u[k] + G1 u[k+1]      (x = y - y_ref, u = rotor face - u_ref)

The linearisation comes from the same compiled right-hand side and Jacobian as the nonlinear
integrator (``eval_rhs``), as in :mod:`.freq`; nothing here restates the equations.

Friction: an O-ring's Coulomb friction is exactly linear in each of its modes (stuck: the
pre-slip spring; slipping either way: the constant force +-R, the slider following the ring).
``build_linear_paths`` therefore builds one path per combination of the friction elements'
modes, all about the same point (a slipping mode adds the constant term Gam f(y_ref), the
friction force), and the compiled loop steps the path of the current modes: a contact seal's
O-ring that slips twice a vibration cycle runs on the fast path between its switches, and
only the samples where it switches (sticks at a velocity reversal, breaks loose where |f|
reaches R) are integrated nonlinearly, with event location.

Validity is checked every sample, in the compiled loop (``engine.fastpath._lin_sample``):

- the contact and friction elements must stay in the path's modes, with their switching
  functions at least a quarter of their equilibrium value plus their rate times a sample
  period away from zero (stuck friction: R - |f| at least twice the slider force error of
  the path's current error estimate, never more than the budget allows, plus its rate times
  a period unless |f| is receding from R; slipping friction: the relative velocity must keep
  its sign and not halve within a sample), and the faces must stay clear of asperity
  contact the same way;
- the running first-order estimate of the linear path's own error, driven by the residual the
  linearisation leaves out (``r = f(y) - f_lin(y)``, evaluated with the compiled right-hand
  side at the end of every K-th sample on the path, K = ``check_every``), must keep the gap
  (axial and minimum, with tilt) within ``budget_m`` and each ring's displacement within four
  times that. The residual is evaluated every sample, and only every K-th while the faces
  stay inside a trust region taken from the model (``_trust_region``: the gap element's
  compression and rate close to the linearisation point, checked every sample; leaving it
  forces an evaluation there) and the error estimate, plus what the residual held over the
  next K samples would add, plus what its last change repeated over them would add, is
  within half the budget (so in healthy operation; near the budget every sample, as with
  K = 1). Between two evaluations c <= K samples apart the residual is taken to vary
  linearly, so over them (written for c = K)

      e[k+K] = Phi^K e[k] + Ga r[k] + Gb r[k+K],
      Ga = sum_j Phi^(K-1-j) Gam (1 - (j + 1/2) / K),  Gb = sum_j Phi^(K-1-j) Gam (j + 1/2) / K,

  the per-sample trapezoidal recursion ``e[k+1] = Phi e[k] + Gam (r[k] + r[k+1]) / 2``
  summed over the interval (K = 1 is that recursion). The residual costs a film evaluation
  (a logarithm and three exponentials); the margins below are cheap and checked every sample.

A sample that fails is integrated by the nonlinear Rosenbrock integrator from the same state
(the linear step is discarded); the path is entered again only where the residual, carried to
its steady-state output error, is below half the budget. All decisions depend on the twin's
state and the input samples only, so block-split invariance holds.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from . import engine as E
from .chain import CompiledChain
from .layout import pack_path, pack_paths

__all__ = ["LinearPath", "active_states", "build_linear_path", "build_linear_paths",
           "disabled_path", "pack_paths"]

SLOPE_EPS = 1e-3  # rotor face rate step for the (exact, linear) rate derivative [m/s, rad/s]
HORIZON_DOUBLINGS = 12  # 2^12 samples summed for the steady-state residual-to-error gain
MAX_FRICTION_PATHS = 2  # friction elements given slip-mode paths (3^n paths in all)


def active_states(cc: CompiledChain, use_tilt: bool) -> tuple[np.ndarray, np.ndarray]:
    """State indices the integrator works on: (axial set, axial set + tilt set if use_tilt).

    Axial: ring z and v, gas film force relaxation, friction sliders. Tilt: ring a and w, gas
    film moment relaxation. The rotor face coordinates y[0], y[1] are driven, never
    integrated. Axial states come first in both sets."""
    nr = cc.n_rings
    ax = list(range(2, 2 + 2 * nr))
    tl = list(range(2 + 2 * nr, 2 + 4 * nr))
    for e, t in enumerate(cc.etype):
        q = int(cc.eq0[e])
        if q < 0:
            continue
        if t == E.GAS_FILM:
            ax.append(q)
            tl.append(q + 1)
        elif t == E.FRICTION:
            ax.append(q)
    ax_a = np.array(ax, dtype=np.int64)
    all_a = np.array(ax + tl, dtype=np.int64) if use_tilt else ax_a.copy()
    return ax_a, all_a


@dataclass
class LinearPath:
    """Arrays of the linear fast path for the compiled loop (packed by layout.pack_path).

    a, b0, b1, f_ref: the linearisation of the nonlinear elements alone (rows nl_rows), for
    the residual; phi, g0, g1, gam: the exact discretisation of the whole linearised chain;
    cst = Gam f(y_ref): its constant term (zero to round-off at the equilibrium; a slipping
    friction element's constant force otherwise);
    phi_k, gam_a, gam_b: the error estimate's recursion over 1 .. check_every samples
    (stacked; see the module docstring); w_k: the budgeted outputs' error from a residual
    held over check_every samples; trust: where the residual may go unevaluated between
    (see ``_trust_region``).
    """

    act: np.ndarray
    n_axial: int
    decoupled: bool
    phi: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    cst: np.ndarray
    a: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    gam: np.ndarray
    phi_k: np.ndarray
    gam_a: np.ndarray
    gam_b: np.ndarray
    w_k: np.ndarray
    check_every: int
    trust: np.ndarray
    y_ref: np.ndarray
    u_ref: np.ndarray
    f_ref: np.ndarray
    c_out: np.ndarray
    budget: np.ndarray
    w_dc: np.ndarray
    g_ref: np.ndarray
    modes_ref: np.ndarray
    et_nl: np.ndarray
    nl_rows: np.ndarray
    budget_m: float
    dt_s: float
    cc: CompiledChain | None = None
    on: bool = True

    def pack(self) -> tuple[np.ndarray, np.ndarray, tuple]:
        """(float buffer, int buffer, sizes) as engine.advance_samples cuts them (the order:
        layout.PATH_FLOAT, layout.PATH_INT; see layout.pack_path)."""
        return pack_path(self)


def _rhs(cc: CompiledChain, y: np.ndarray, modes: np.ndarray, sz: float, sa: float,
         use_tilt: bool, etype: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Right-hand side and Jacobian from the compiled model (``etype`` may mask elements)."""
    n = cc.n_state
    dy = np.zeros(n)
    jac = np.zeros((n, n))
    ne = len(cc.etype)
    E.eval_model(y, sz, sa, modes, True, dy, jac, cc.n_rings, cc.mass, cc.inertia, cc.p_force,
                 cc.p_moment, cc.etype if etype is None else etype, cc.eiface, cc.epar, cc.eq0,
                 cc.etab, cc.tab_y, cc.tab_dy, cc.tab_x0, cc.tab_dx, cc.tab_n, use_tilt,
                 np.zeros(ne), np.zeros(ne))
    return dy, jac


def _nonlinear_elements(cc: CompiledChain, modes_ref: np.ndarray) -> np.ndarray:
    """etype with every element that is exactly linear in the nominal modes masked out (-1):
    springs and dampers, stuck friction, open contacts. What remains (films, closed
    contacts) is all the residual of the linearisation can come from."""
    et = cc.etype.copy()
    for e, t in enumerate(cc.etype):
        nonlinear = t in (E.GAS_FILM, E.LIQUID_FILM) or (t == E.CONTACT and modes_ref[e] == 1)
        if not nonlinear:
            et[e] = -1
    return et


def _tilt_is_linear(cc: CompiledChain, y_ref: np.ndarray, modes_ref: np.ndarray,
                    et_nl: np.ndarray, act: np.ndarray, nax: int) -> bool:
    """Do the nonlinear elements act on the tilt states linearly (clear of asperity
    contact, which the fast path's margins exclude)? Checked on the compiled right-hand side:
    its tilt rows at states displaced by 1 % of the gap in axial position and tilt (and
    matching rates) must equal the linearisation to round-off. Then the tilt rows carry no
    residual and their error estimate stays zero."""
    nr = cc.n_rings
    f0, j0 = _rhs(cc, y_ref, modes_ref, 0.0, 0.0, True, et_nl)
    tl = act[nax:]
    h = max(float(cc.equilibrium_gap_m), 1e-6)
    ro = float(cc.film_r_outer_m) if cc.film_r_outer_m > 0 else 0.1
    w = 2 * np.pi * 1000.0
    rng = np.random.default_rng(0)
    for _ in range(4):
        dy = np.zeros_like(y_ref)
        dy[2:2 + nr] = rng.uniform(-1, 1, nr) * 0.01 * h
        dy[2 + nr:2 + 2 * nr] = rng.uniform(-1, 1, nr) * 0.01 * h * w
        dy[2 + 2 * nr:2 + 3 * nr] = rng.uniform(-1, 1, nr) * 0.01 * h / ro
        dy[2 + 3 * nr:2 + 4 * nr] = rng.uniform(-1, 1, nr) * 0.01 * h / ro * w
        f1, _ = _rhs(cc, y_ref + dy, modes_ref, 0.0, 0.0, True, et_nl)
        change = j0[np.ix_(tl, act)] @ dy[act]
        rest = f1[tl] - f0[tl] - change
        tiny = 1e-8 * np.max(np.abs(change)) + 1e-13 * np.max(np.abs(f0[tl])) + 1e-300
        if np.max(np.abs(rest)) > tiny:
            return False
    return True


def _interval_recursions(phi: np.ndarray, gam: np.ndarray, kk: int
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Phi^c, Ga_c, Gb_c) for c = 1 .. kk, stacked: the trapezoidal error recursion
    e[j+1] = Phi e[j] + Gam (r[j] + r[j+1]) / 2 summed over c samples with the residual
    linear from r[0] to r[c]: e[c] = Phi^c e[0] + Ga_c r[0] + Gb_c r[c]."""
    na = phi.shape[0]
    pk = np.zeros((kk, na, na))
    ga = np.zeros((kk, na, na))
    gb = np.zeros((kk, na, na))
    pw = [np.eye(na)]
    for _ in range(kk):
        pw.append(phi @ pw[-1])
    for c in range(1, kk + 1):
        pk[c - 1] = pw[c]
        for j in range(c):
            pg = pw[c - 1 - j] @ gam
            # (r[j] + r[j+1]) / 2 = r[0] (1 - w) + r[c] w, w = (j + 1/2) / c
            w = (j + 0.5) / c
            ga[c - 1] += (1.0 - w) * pg
            gb[c - 1] += w * pg
    return pk, ga, gb


def _trust_region(cc: CompiledChain, y_ref: np.ndarray, modes_ref: np.ndarray, act: np.ndarray,
                  nl: np.ndarray, a_p: np.ndarray, f_p: np.ndarray, w_dc: np.ndarray,
                  budget: np.ndarray, use_tilt: bool, et_nl: np.ndarray) -> np.ndarray:
    """[c_ref, dc, dv]: the gap element's compression at the linearisation point [m] and how
    far from it [m] (and at what rate [m/s]) the linearisation's residual, carried to its
    steady-state output error, stays within 1/4 of the budget: probed with the compiled
    right-hand side by moving the ring(s) either side of the gap by +-dc at +-dv = 2 pi
    1 kHz dc. Only for a gas-film gap ([.., -1, -1]: nowhere otherwise)."""
    ge = int(cc.gap_elem)
    nr = cc.n_rings
    k = int(cc.eiface[ge])
    za = y_ref[0] if k == 0 else y_ref[2 + k - 1]
    zb = 0.0 if k + 1 == nr + 1 else y_ref[2 + k]
    c_ref = float(za - zb)
    if cc.gap_kind != 0 or cc.etype[ge] != E.GAS_FILM:
        return np.array([c_ref, -1.0, -1.0])
    w = 2 * np.pi * 1000.0

    def worst(dc: float) -> float:
        out = 0.0
        for body, sgn in ((k, 1.0), (k + 1, -1.0)):
            if not 1 <= body <= nr:
                continue
            for sc, sv in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                y = y_ref.copy()
                y[2 + body - 1] += sgn * sc * dc
                y[2 + nr + body - 1] += sgn * sv * w * dc
                f1, _ = _rhs(cc, y, modes_ref, 0.0, 0.0, use_tilt, et_nl)
                x = (y - y_ref)[act]
                r = np.zeros(act.size)
                r[nl] = f1[act[nl]] - (f_p[nl] + a_p[nl] @ x)
                out = max(out, float(np.max(np.abs(w_dc @ r) / budget)))
        return out

    hi = 0.1 * max(float(cc.equilibrium_gap_m), 1e-7)
    lo = hi * 1e-6
    if worst(hi) <= 0.25:
        lo = hi
    elif worst(lo) > 0.25:
        return np.array([c_ref, -1.0, -1.0])
    else:
        while hi / lo > 1.05:  # bisection in the logarithm
            mid = np.sqrt(lo * hi)
            if worst(mid) <= 0.25:
                lo = mid
            else:
                hi = mid
    return np.array([c_ref, lo, w * lo])


def build_linear_path(cc: CompiledChain, y_ref: np.ndarray, modes_ref: np.ndarray,
                      use_tilt: bool, dt_s: float, budget_m: float,
                      check_every: int = 1) -> LinearPath:
    """Linearise the chain about the equilibrium state y_ref (modes modes_ref, rotor face at
    rest) and discretise it exactly for the sample period dt_s [s]; budget_m [m] is the gap
    error the fast path may accumulate before it hands over to the nonlinear integrator;
    check_every (>= 1) the samples per evaluation of the linearisation's residual."""
    if check_every < 1:
        raise ValueError(f"check_every must be >= 1, got {check_every}")
    ax, act = active_states(cc, use_tilt)
    na, nax = act.size, ax.size
    modes_ref = np.asarray(modes_ref, dtype=np.int64).copy()
    f_full, jac = _rhs(cc, y_ref, modes_ref, 0.0, 0.0, use_tilt)
    fpz, _ = _rhs(cc, y_ref, modes_ref, SLOPE_EPS, 0.0, use_tilt)
    fmz, _ = _rhs(cc, y_ref, modes_ref, -SLOPE_EPS, 0.0, use_tilt)
    b1 = np.zeros((na, 2))
    b1[:, 0] = (fpz - fmz)[act] / (2 * SLOPE_EPS)
    if use_tilt:
        fpa, _ = _rhs(cc, y_ref, modes_ref, 0.0, SLOPE_EPS, use_tilt)
        fma, _ = _rhs(cc, y_ref, modes_ref, 0.0, -SLOPE_EPS, use_tilt)
        b1[:, 1] = (fpa - fma)[act] / (2 * SLOPE_EPS)
    a = jac[np.ix_(act, act)].copy()
    b0 = np.zeros((na, 2))
    b0[:, 0] = jac[act, 0]
    if use_tilt:
        b0[:, 1] = jac[act, 1]
    decoupled = bool(
        na == nax or (not np.any(a[:nax, nax:]) and not np.any(a[nax:, :nax])
                      and not np.any(b0[:nax, 1]) and not np.any(b0[nax:, 0])
                      and not np.any(b1[:nax, 1]) and not np.any(b1[nax:, 0])))
    # first-order hold: augmented state (x, u, du/dt) with du/dt constant over the interval
    m = np.zeros((na + 4, na + 4))
    m[:na, :na] = a
    m[:na, na:na + 2] = b0
    m[:na, na + 2:na + 4] = b1
    m[na:na + 2, na + 2:na + 4] = np.eye(2)
    em = expm(m * dt_s)
    phi = em[:na, :na].copy()
    eu = em[:na, na:na + 2]
    eud = em[:na, na + 2:na + 4]
    g0 = eu - eud / dt_s
    g1 = eud / dt_s
    # residual held over the interval: Gam = int_0^dt exp(A s) ds
    m2 = np.zeros((2 * na, 2 * na))
    m2[:na, :na] = a
    m2[:na, na:] = np.eye(na)
    gam = expm(m2 * dt_s)[:na, na:].copy()
    if decoupled and na > nax:
        for mat in (phi, gam):
            mat[:nax, nax:] = 0.0
            mat[nax:, :nax] = 0.0
        for mat in (g0, g1):
            mat[:nax, 1] = 0.0
            mat[nax:, 0] = 0.0
    # the constant term: the right-hand side at the linearisation point (zero to round-off in
    # the equilibrium's own modes; a slipping friction element's force +-R in a slip mode)
    cst = gam @ f_full[act]
    # outputs whose error is budgeted: axial gap, minimum gap (axial +- r_o tilt), rings
    pos = {int(s): i for i, s in enumerate(act)}
    nr = cc.n_rings
    ge = int(cc.gap_elem)
    kf = int(cc.eiface[ge])
    row_c = np.zeros(na)  # compression c = z_k - z_{k+1} of the gap element
    if kf >= 1:
        row_c[pos[2 + kf - 1]] += 1.0
    if kf + 1 <= nr:
        row_c[pos[2 + kf]] -= 1.0
    rows = [-row_c]
    buds = [budget_m]
    if use_tilt and cc.gap_kind == 0:
        row_b = np.zeros(na)
        if kf >= 1:
            row_b[pos[2 + 2 * nr + kf - 1]] += 1.0
        if kf + 1 <= nr:
            row_b[pos[2 + 2 * nr + kf]] -= 1.0
        ro = float(cc.epar[ge, E.P_RO])
        rows += [-row_c + ro * row_b, -row_c - ro * row_b]
        buds += [budget_m, budget_m]
    for i in range(nr):
        r = np.zeros(na)
        r[pos[2 + i]] = 1.0
        rows.append(r)
        buds.append(4.0 * budget_m)
    c_out = np.array(rows)
    # steady-state gain from a residual held constant to the budgeted outputs:
    # sum_{m < 2^12} Phi^m Gam by doubling (a stuck friction slider never forgets, so no
    # (I - Phi)^-1)
    acc = gam.copy()
    p = phi.copy()
    for _ in range(HORIZON_DOUBLINGS):
        acc = acc + p @ acc
        p = p @ p
    w_dc = c_out @ acc
    # the error estimate over c = 1 .. check_every samples (residual linear in between)
    kk = int(check_every)
    phi_k, gam_a, gam_b = _interval_recursions(phi, gam, kk)
    held = gam.copy()
    pw = np.eye(na)
    for _ in range(kk - 1):
        pw = phi @ pw
        held += pw @ gam
    w_k = c_out @ held
    # switching functions at the linearisation point
    g_ref = np.zeros(len(cc.etype))
    E.switching(y_ref, 0.0, modes_ref, nr, cc.etype, cc.eiface, cc.epar, cc.eq0, g_ref)
    for e, t in enumerate(cc.etype):
        if t == E.FRICTION:
            # stuck: the margin (a quarter of g_ref) on R - |f| is twice the largest slider
            # force error the budget allows (rings within 4 budgets, the stuck slider exact);
            # slipping: g_ref is not used (engine.fastpath._lin_margins_ok)
            kb = float(cc.epar[e, E.P_KB])
            g_ref[e] = min(float(cc.epar[e, E.P_R]), 4.0 * 2.0 * kb * 4.0 * budget_m)
        elif t == E.GAS_FILM:
            k = int(cc.eiface[e])
            za = y_ref[0] if k == 0 else y_ref[2 + k - 1]
            zb = 0.0 if k + 1 == nr + 1 else y_ref[2 + k]
            aa = y_ref[1] if k == 0 else y_ref[2 + 2 * nr + k - 1]
            ab = 0.0 if k + 1 == nr + 1 else y_ref[2 + 2 * nr + k]
            h = cc.epar[e, E.P_H0] - (za - zb)
            if use_tilt:
                h -= cc.epar[e, E.P_RO] * abs(aa - ab)
            g_ref[e] = h
        elif t != E.CONTACT:
            g_ref[e] = 0.0
    u_ref = np.array([y_ref[0], y_ref[1] if use_tilt else 0.0])
    # the residual's model: the nonlinear elements alone, linearised the same way; only the
    # rows they act on (ring velocities either side, their own internal states) carry any
    et_nl = _nonlinear_elements(cc, modes_ref)
    fp, jp = _rhs(cc, y_ref, modes_ref, 0.0, 0.0, use_tilt, et_nl)
    fpz, _ = _rhs(cc, y_ref, modes_ref, SLOPE_EPS, 0.0, use_tilt, et_nl)
    fmz, _ = _rhs(cc, y_ref, modes_ref, -SLOPE_EPS, 0.0, use_tilt, et_nl)
    b1p = np.zeros((na, 2))
    b1p[:, 0] = (fpz - fmz)[act] / (2 * SLOPE_EPS)
    if use_tilt:
        fpa, _ = _rhs(cc, y_ref, modes_ref, 0.0, SLOPE_EPS, use_tilt, et_nl)
        fma, _ = _rhs(cc, y_ref, modes_ref, 0.0, -SLOPE_EPS, use_tilt, et_nl)
        b1p[:, 1] = (fpa - fma)[act] / (2 * SLOPE_EPS)
    tilt_rows = use_tilt and not _tilt_is_linear(cc, y_ref, modes_ref, et_nl, act, nax)
    rows: set[int] = set()
    for e, t in enumerate(et_nl):
        if t < 0:
            continue
        k = int(cc.eiface[e])
        for body in (k, k + 1):
            if 1 <= body <= nr:
                i = body - 1
                rows.add(2 + nr + i)
                if tilt_rows:
                    rows.add(2 + 3 * nr + i)
        q = int(cc.eq0[e])
        if q >= 0:
            rows.add(q)
            if tilt_rows and t == E.GAS_FILM:
                rows.add(q + 1)
    nl = np.array(sorted(pos[r] for r in rows if r in pos), dtype=np.int64)
    a_p = np.zeros((na, na))
    b0p = np.zeros((na, 2))
    f_p = np.zeros(na)
    a_p[nl] = jp[np.ix_(act[nl], act)]
    b0p[nl, 0] = jp[act[nl], 0]
    if use_tilt:
        b0p[nl, 1] = jp[act[nl], 1]
    f_p[nl] = fp[act[nl]]
    b1p_nl = np.zeros((na, 2))
    b1p_nl[nl] = b1p[nl]
    ok = bool(np.all(np.isfinite(phi)) and np.all(np.isfinite(gam))
              and np.max(np.abs(np.linalg.eigvals(phi))) < 1.0 + 1e-9)
    return LinearPath(
        act=act, n_axial=nax, decoupled=decoupled, phi=np.ascontiguousarray(phi),
        g0=np.ascontiguousarray(g0), g1=np.ascontiguousarray(g1), cst=cst, a=a_p, b0=b0p,
        b1=b1p_nl,
        gam=np.ascontiguousarray(gam), phi_k=np.ascontiguousarray(phi_k),
        gam_a=np.ascontiguousarray(gam_a), gam_b=np.ascontiguousarray(gam_b),
        w_k=np.ascontiguousarray(w_k), check_every=kk,
        trust=_trust_region(cc, y_ref, modes_ref, act, nl, a_p, f_p, w_dc, np.array(buds),
                            use_tilt, et_nl) if kk > 1 else np.array([0.0, -1.0, -1.0]),
        y_ref=y_ref.copy(), u_ref=u_ref, f_ref=f_p,
        c_out=np.ascontiguousarray(c_out), budget=np.array(buds),
        w_dc=np.ascontiguousarray(w_dc), g_ref=g_ref, modes_ref=modes_ref, et_nl=et_nl,
        nl_rows=nl, budget_m=float(budget_m), dt_s=float(dt_s), cc=cc, on=ok,
    )


def build_linear_paths(cc: CompiledChain, y_ref: np.ndarray, modes_ref: np.ndarray,
                       use_tilt: bool, dt_s: float, budget_m: float,
                       check_every: int = 1) -> list[LinearPath]:
    """The fast path in the equilibrium's own modes (first), and the same chain linearised
    about the same point y_ref in every other combination of its friction elements' modes
    (stuck, slipping either way; up to MAX_FRICTION_PATHS elements, 3^n paths in all).

    A slipping friction element is exactly linear too (a constant force +-R, its slider
    following the ring), so between two mode switches of an O-ring's friction the chain
    needs no nonlinear integration: the compiled loop picks the path of the current modes
    (``engine.fastpath._find_path``). Arguments as ``build_linear_path``; paths that do not
    discretise are left out."""
    paths = [build_linear_path(cc, y_ref, modes_ref, use_tilt, dt_s, budget_m, check_every)]
    fric = [e for e, t in enumerate(cc.etype) if t == E.FRICTION]
    if not paths[0].on or not fric or len(fric) > MAX_FRICTION_PATHS:
        return paths
    for combo in itertools.product((0, 1, -1), repeat=len(fric)):
        md = np.asarray(modes_ref, dtype=np.int64).copy()
        md[fric] = combo
        if np.array_equal(md, modes_ref):
            continue
        lp = build_linear_path(cc, y_ref, md, use_tilt, dt_s, budget_m, check_every)
        if lp.on:
            paths.append(lp)
    return paths


def disabled_path(cc: CompiledChain, use_tilt: bool) -> LinearPath:
    """A LinearPath that never applies (same array types, for the compiled loop)."""
    _, act = active_states(cc, use_tilt)
    na = act.size
    z2 = np.zeros((na, 2))
    zn = np.zeros((na, na))
    ne = len(cc.etype)
    return LinearPath(act=act, n_axial=na, decoupled=True, phi=zn, g0=z2, g1=z2.copy(),
                      cst=np.zeros(na), a=zn,
                      b0=z2.copy(), b1=z2.copy(), gam=zn, phi_k=zn[None], gam_a=zn[None],
                      gam_b=zn[None], w_k=np.zeros((1, na)), check_every=1,
                      trust=np.array([0.0, -1.0, -1.0]), y_ref=np.zeros(cc.n_state),
                      u_ref=np.zeros(2), f_ref=np.zeros(na), c_out=np.zeros((1, na)),
                      budget=np.zeros(1), w_dc=np.zeros((1, na)), g_ref=np.zeros(ne),
                      modes_ref=np.zeros(ne, dtype=np.int64), et_nl=cc.etype.copy(),
                      nl_rows=np.zeros(0, dtype=np.int64), budget_m=0.0, dt_s=0.0, cc=cc,
                      on=False)
