"""Static equilibrium of the ring chain and its right-hand side at a state (SI units)."""

from __future__ import annotations

import numpy as np

from . import engine as E
from .chain import CompiledChain


def eval_rhs(cc: CompiledChain, y: np.ndarray, modes: np.ndarray, slope_z: float = 0.0,
             slope_a: float = 0.0, use_tilt: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Right-hand side dy/dt and Jacobian of the chain at state y (SI), for reference solvers
    and the linearisation. The same compiled function the integrator uses."""
    n = cc.n_state
    dy = np.zeros(n)
    jac = np.zeros((n, n))
    ne = len(cc.etype)
    E.eval_model(y, slope_z, slope_a, modes, True, dy, jac, cc.n_rings, cc.mass, cc.inertia,
                 cc.p_force, cc.p_moment, cc.etype, cc.eiface, cc.epar, cc.eq0, cc.etab,
                 cc.tab_y, cc.tab_dy, cc.tab_x0, cc.tab_dx, cc.tab_n, use_tilt,
                 np.zeros(ne), np.zeros(ne))
    return dy, jac


def static_equilibrium(cc: CompiledChain, z0_m: float, a0_rad: float = 0.0,
                       use_tilt: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """State at rest with the rotor face held at z0_m [m], a0_rad [rad]: rings where all
    forces balance, film relaxed, friction carrying no force. Returns (y, modes)."""
    nr = cc.n_rings
    y = np.zeros(cc.n_state)
    y[0] = z0_m
    y[1] = a0_rad if use_tilt else 0.0
    y[2 : 2 + nr] = z0_m  # first guess: the chain shifted rigidly
    y[2 + 2 * nr : 2 + 3 * nr] = y[1]
    fric = np.where(cc.etype == E.FRICTION)[0]
    epar = cc.epar.copy()
    epar[fric, E.P_R] = 0.0
    modes = np.zeros(len(cc.etype), dtype=np.int64)
    ne = len(cc.etype)
    zi = np.arange(2, 2 + nr)
    vi = np.arange(2 + nr, 2 + 2 * nr)
    ai = np.arange(2 + 2 * nr, 2 + 3 * nr)
    wi = np.arange(2 + 3 * nr, 2 + 4 * nr)
    dy = np.zeros(cc.n_state)
    jac = np.zeros((cc.n_state, cc.n_state))
    for _ in range(200):
        E.init_modes(y, 0.0, modes, nr, cc.etype, cc.eiface, cc.epar, cc.eq0)
        modes[fric] = 1
        E.eval_model(y, 0.0, 0.0, modes, True, dy, jac, nr, cc.mass, cc.inertia, cc.p_force,
                     cc.p_moment, cc.etype, cc.eiface, epar, cc.eq0, cc.etab, cc.tab_y,
                     cc.tab_dy, cc.tab_x0, cc.tab_dx, cc.tab_n, use_tilt, np.zeros(ne),
                     np.zeros(ne))
        res = dy[vi] * cc.mass
        step = np.linalg.solve(jac[np.ix_(vi, zi)] * cc.mass[:, None], -res)
        # damp large Newton steps (film law is strongly nonlinear)
        lim = 0.2 * max(cc.equilibrium_gap_m, 1e-6)
        mx = np.max(np.abs(step)) if step.size else 0.0
        if mx > lim:
            step *= lim / mx
        y[zi] += step
        if use_tilt:
            rest = dy[wi] * cc.inertia
            ja = jac[np.ix_(wi, ai)] * cc.inertia[:, None]
            if np.all(np.isfinite(ja)) and abs(np.linalg.det(ja)) > 0:
                y[ai] += np.linalg.solve(ja, -rest)
        # film relaxation states zero, friction sliders relaxed (zero force)
        for e in range(ne):
            q = cc.eq0[e]
            if q >= 0 and cc.etype[e] == E.GAS_FILM:
                y[q] = 0.0
                y[q + 1] = 0.0
        if mx < 1e-16 + 1e-9 * lim:
            break
    _relax_friction(cc, y)
    E.init_modes(y, 0.0, modes, nr, cc.etype, cc.eiface, cc.epar, cc.eq0)
    return y, modes


def _relax_friction(cc: CompiledChain, y: np.ndarray) -> None:
    nr = cc.n_rings
    for e in np.where(cc.etype == E.FRICTION)[0]:
        k = cc.eiface[e]
        za = y[0] if k == 0 else (y[2 + k - 1] if k <= nr else 0.0)
        zb = 0.0 if k + 1 == nr + 1 else y[2 + k]
        y[cc.eq0[e]] = za - zb
