"""The Rosenbrock stepper (compiled): stiff integration of the ring chain over one sample
interval, with step-size control and event location.

Methods in the KPP form (Sandu et al. 1997): with G = I/(h gamma_1) - J,

    G K_i = f(t + alpha_i h, y + sum_j A_ij K_j) + sum_j C_ij / h K_j + h gamma_i df/dt,
    y_new = y + sum_i M_i K_i,  error estimate sum_i E_i K_i.

A method is a :class:`Tableau` record (RODAS3, ROS4, RODAS4; ``METHODS`` by name).

The solver's contract (:func:`integrate_interval`):

1. One call advances y over one sample interval [0, dt] [s]. The rotor face coordinates
   y[0], y[1] are driven: they move exactly linearly at the rates sz [m/s], sa [rad/s] and
   are not integrated (df/dt is the Jacobian's driven columns times those rates).
2. Only the states act[:na] are integrated; every other state keeps its value over the
   interval (tilt states at rest, unused element states).
3. The modes (contact open / closed, friction stick / slip) are fixed within a step; the
   model is smooth between mode switches.
4. Every pass of the loop takes exactly one Rosenbrock step from y: either the next step of
   the integration or a trial step while an event is bracketed. Trial steps and retries
   after a rejection start from the same y and reuse f(y) and its Jacobian.
5. A step is accepted when the rms of its embedded error estimate scaled by
   atol + rtol |y| is at most 1; otherwise it is retried shorter (factor 0.9 err^(-1/order),
   at least 0.2), a quarter as long after a singular system or a non-finite error.
6. An accepted step whose switching functions (:mod:`.events`) cross is not taken: the
   earliest crossing is bracketed by regula falsi (Illinois) on the step length to within
   1e-10 s, the state continues from just past it, the element switches mode and the step
   size restarts cautiously (the controller's history is forgotten).
7. The step size follows Gustafsson's predictive controller (ctl[0] > 0) or the plain
   error-per-step rule, grows at most 4-fold a step and not after a rejection; the
   suggestion for the next interval is carried in hstate[0] [s], the controller's history
   (last accepted step and its error) in hstate[1:3].
8. The call returns a STATUS_* code: STATUS_OK, or why it stopped (step under 1e-13 s,
   non-finite error, more than max_steps steps); y is then undefined.
9. Nothing is allocated: every array is the caller's (the work arrays wsv, laid out by
   :func:`seal_monitor.physics.layout.workspace`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .codes import STATUS_NONFINITE, STATUS_OK, STATUS_STEP_UNDERFLOW, STATUS_TOO_MANY_STEPS
from .events import bracket_update, first_crossing, switch_mode, switching
from .linsolve import _lu_factor, _red_build, _red_solve, _red_split
from .rhs import _eval_inl


class Tableau(NamedTuple):
    """A Rosenbrock method in the KPP form (see the module docstring), as the compiled
    stepper reads it (:func:`seal_monitor.physics.layout.pack_tableau` packs it)."""

    stages: int  # s
    a: np.ndarray  # (s, s) A_ij, strictly lower triangular
    c: np.ndarray  # (s, s) C_ij, strictly lower triangular
    m: np.ndarray  # (s,) M_i: weights of the new state
    e: np.ndarray  # (s,) E_i: weights of the embedded error estimate
    gamma: np.ndarray  # (s,) gamma_i
    new_f: np.ndarray  # (s,) bool: stage i evaluates f anew (else it reuses the last one)
    order: float  # order of the error estimate's step-size rule (err^(-1/order))


def _tableau(s: int, a: list[float], c: list[float], m: list[float], e: list[float],
             gam: list[float], newf: list[bool], elo: float) -> Tableau:
    """A Tableau from the strictly lower triangles of A and C listed row by row."""
    aa = np.zeros((s, s))
    cc = np.zeros((s, s))
    k = 0
    for i in range(1, s):
        for j in range(i):
            aa[i, j] = a[k]
            cc[i, j] = c[k]
            k += 1
    return Tableau(s, aa, cc, np.array(m, float), np.array(e, float), np.array(gam, float),
                   np.array(newf, np.bool_), float(elo))


# Rodas3 (Sandu et al. 1997): 4 stages, order 3, embedded order 2, stiffly accurate.
RODAS3 = _tableau(4, [0.0, 2.0, 0.0, 2.0, 0.0, 1.0],
                  [4.0, 1.0, -1.0, 1.0, -1.0, -8.0 / 3.0],
                  [2.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.0, 1.0], [0.5, 1.5, 0.0, 0.0],
                  [True, False, True, True], 3.0)
# ROS4 (Hairer & Wanner, L-stable variant): 4 stages, 3 function evaluations, order 4,
# embedded order 3.
ROS4 = _tableau(4, [2.0, 1.867943637803922, 0.2344449711399156, 1.867943637803922,
                    0.2344449711399156, 0.0],
                [-7.137615036412310, 2.580708087951457, 0.6515950076447975,
                 -2.137148994382534, -0.3214669691237626, -0.6949742501781779],
                [2.255570073418735, 0.2870493262186792, 0.4353179431840180,
                 1.093502252409163],
                [-0.2815431932141155, -0.07276199124938920, -0.1082196201495311,
                 -1.093502252409163],
                [0.57282, -1.769193891319233, 0.7592633437920482, -0.1049021087100450],
                [True, True, True, False], 4.0)
# Rodas4 (Hairer & Wanner): 6 stages, order 4, embedded order 3, stiffly accurate.
_R4A = [1.544, 0.9466785280815826, 0.2557011698983284, 3.314825187068521,
        2.896124015972201, 0.9986419139977817, 1.221224509226641, 6.019134481288629,
        12.53708332932087, -0.6878860361058950, 1.221224509226641, 6.019134481288629,
        12.53708332932087, -0.6878860361058950, 1.0]
_R4C = [-5.6688, -2.430093356833875, -0.2063599157091915, -0.1073529058151375,
        -9.594562251023355, -20.47028614809616, 7.496443313967647, -10.24680431464352,
        -33.99990352819905, 11.70890893206160, 8.083246795921522, -7.981132988064893,
        -31.52159432874371, 16.31930543123136, -6.058818238834054]
RODAS4 = _tableau(6, _R4A, _R4C, _R4A[6:10] + [1.0, 1.0], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                  [0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0], [True] * 6, 4.0)
METHODS = {"rodas3": RODAS3, "ros4": ROS4, "rodas4": RODAS4}
S_MAX = 6


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _root(x, elo):
    """x ** (1 / elo) (two square roots for the 4th-order methods, not a pow)."""
    if elo == 4.0:
        return np.sqrt(np.sqrt(x))
    return x ** (1.0 / elo)


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _err_norm(y, ynew, err, atol, rtol, act, na):
    """Root mean square of the scaled error over the integrated states."""
    acc = 0.0
    for i in range(na):
        j = act[i]
        sc = atol[j] + rtol * max(abs(y[j]), abs(ynew[j]))
        v = err[i] / sc
        acc += v * v
    return np.sqrt(acc / na)


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _ros_step(y, sz, sa, modes, t, hc, u0z, u0a, mdl, tilt, act, na, nrr, s2, nred, wsv, tb,
              yout):
    """One Rosenbrock step of length hc [s] from y at time t [s] of the interval into yout
    (the states act[:na] and the driven coordinates), the embedded error estimate into
    err[:na] (of wsv). f0 and jac (of wsv) hold f(y) and its Jacobian. Returns False if the
    reduced linear system is singular (then yout and err are not written)."""
    nr, mass, inertia, pfo, pmo, et, ei, ep, eq, etb, ty, tdy, tx0, tdx, tn = mdl
    f0, fcn, work, kst, jac, lu, piv, dfdt, ynew, ytry, ycross, err, g0, g1, gt, elem_f, \
        elem_m, asp = wsv
    ns, ra, rc, rm, re, rg, rnf, elo, ctl = tb
    # the reduced linear system (see linsolve._red_split) and its LU
    ig = hc * rg[0]
    gi = 1.0 / ig
    _red_build(jac, act, nrr, s2, nred, gi, ig, lu)
    for i in range(na):
        ai = act[i]
        dfdt[i] = jac[ai, 0] * sz + jac[ai, 1] * sa
    ok = _lu_factor(lu, piv, nred)
    if ok:
        ihc = 1.0 / hc
        from_f0 = True
        for s in range(ns):
            if s > 0 and rnf[s] != 0.0:
                al = 0.0
                for l_ in range(s):
                    al += ra[s, l_] * rg[l_]
                for i in range(na):
                    acc = y[act[i]]
                    for l_ in range(s):
                        acc += ra[s, l_] * kst[l_, i]
                    work[act[i]] = acc
                ts = t + al * hc
                work[0] = u0z + sz * ts
                work[1] = u0a + sa * ts
                _eval_inl(work, sz, sa, modes, False, fcn, jac, nr, mass, inertia, pfo, pmo,
                          et, ei, ep, eq, etb, ty, tdy, tx0, tdx, tn, tilt, elem_f, elem_m,
                          asp)
                from_f0 = False
            hg = hc * rg[s]
            for i in range(na):
                acc = f0[act[i]] if from_f0 else fcn[act[i]]
                for l_ in range(s):
                    acc += rc[s, l_] * ihc * kst[l_, i]
                kst[s, i] = acc + hg * dfdt[i]
            _red_solve(lu, piv, kst, s, nrr, s2, nred, ig, err)
        for i in range(na):
            acc = y[act[i]]
            ea = 0.0
            for s in range(ns):
                acc += rm[s] * kst[s, i]
                ea += re[s] * kst[s, i]
            yout[act[i]] = acc
            err[i] = ea
        yout[0] = u0z + sz * (t + hc)
        yout[1] = u0a + sa * (t + hc)
    return ok


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _accept_factor(en, elo, h, hacc, erracc, use_pi, rejected_last):
    """The factor on the step size after an accepted step of length h [s] with error norm
    en: 0.9 en^(-1/order), or with the predictive controller (use_pi; hacc, erracc: the
    last accepted step and its error) the smaller of that and Gustafsson's proposal, at
    least 0.2; at most 4, and at most 1 right after a rejection."""
    enc = en if en > 1e-10 else 1e-10
    fac = 0.9 / _root(enc, elo)
    if use_pi and hacc > 0.0:
        # predictive controller: the smaller of the two proposals
        fg = 0.9 * (h / hacc) * _root(erracc / (enc * enc), elo)
        if fg < fac:
            fac = fg
        if fac < 0.2:
            fac = 0.2
    if fac > 4.0:
        fac = 4.0
    if rejected_last and fac > 1.0:
        fac = 1.0
    return fac


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _next_interval_step(h, fac, h_prop, h_prev, dt, carry_prop):
    """The step-size suggestion [s] for the next interval after the last step h [s] of this
    one (fac: its controller factor, h_prop: the step wanted before it was cut to the
    interval's end, h_prev: the last suggestion), at most dt [s]."""
    if carry_prop:
        # the next interval starts from what the controller wanted before the step
        # was cut to the interval's end (or what the cut step itself suggests)
        hs = h * fac
        if h_prop > hs:
            hs = h_prop
        return hs if hs < dt else dt
    # keep the suggestion for the next interval independent of how this one ended
    hs = h * fac
    if hs > h_prev * 4.0 and h_prev > 0.0:
        hs = h_prev * 4.0
    return hs if hs < dt else dt


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _restart_step(restart_fac, h, hi, dt):
    """The step size [s] to restart with after an event located hi [s] into a step of
    length h [s]: restart_fac h or hi, whichever is longer, at least 1e-9 s and at most
    dt / 4."""
    hr = restart_fac * h
    if hi > hr:
        hr = hi
    h = hr if hr > 1e-9 else 1e-9
    if h > dt * 0.25:
        h = dt * 0.25
    return h


@njit(cache=True, _nrt=False, error_model="numpy")
def integrate_interval(y, modes, hstate, dt, sz, sa, atol, rtol, max_steps, stats, mdl, tilt,
                       act, na, wsv, tb):
    """Advance y over one sample interval of length dt [s] with the rotor face moving at
    constant rates sz [m/s], sa [rad/s]; only the states act[:na] are integrated (the
    contract: the module docstring). Mode switches (contact, stick/slip) are located to
    within 1e-10 s. hstate: [step-size suggestion [s], last accepted step [s], its error].

    mdl: model arrays (carve.carve_model); wsv: work arrays (carve.carve_workspace); tb:
    the Rosenbrock tableau (carve.carve_tableau). stats: [steps, rejected, events,
    jacobians, fast-path samples, event-location steps, fast-path hand-overs, nonlinear
    samples]. Returns a STATUS_* code.
    """
    nr, mass, inertia, pfo, pmo, et, ei, ep, eq, etb, ty, tdy, tx0, tdx, tn = mdl
    f0, fcn, work, kst, jac, lu, piv, dfdt, ynew, ytry, ycross, err, g0, g1, gt, elem_f, \
        elem_m, asp = wsv
    ns, ra, rc, rm, re, rg, rnf, elo, ctl = tb
    use_pi = ctl[0] > 0.0
    restart_fac = ctl[1]
    carry_prop = ctl[2] > 0.0
    n = y.shape[0]
    ne = et.shape[0]
    nrr, s2, nred = _red_split(act, na, nr)
    # the states not integrated stay as they are over the interval: the stage, trial and
    # end states are written at act[:na] and the driven coordinates only
    for j in range(n):
        work[j] = y[j]
        ynew[j] = y[j]
        ytry[j] = y[j]
    g0_ok = False  # g0 holds the switching functions at y
    t = 0.0
    u0z = y[0]
    u0a = y[1]
    h = hstate[0]
    if not (h > 0.0) or h > dt:
        h = dt
    # step-size controller history (Gustafsson's predictive controller): last accepted step
    # and its error norm, carried across intervals in hstate[1:3]
    hacc = hstate[1]
    erracc = hstate[2]
    rejected_last = False
    h_prop = h
    hmin = 1e-13
    t_event_tol = 1e-10
    nsteps = 0
    have = False  # f0 and jac hold f(y) and its Jacobian
    locating = False
    last = False
    # event bracketing state
    first = -1
    lo = 0.0
    hi = 0.0
    glo = 0.0
    ghi = 0.0
    hev = 0.0
    side = 0
    n_it = 0
    have_cross = False
    en = 0.0
    while True:
        if not locating:
            if not (t < dt * (1.0 - 1e-12)):
                break
            if nsteps > max_steps:
                return STATUS_TOO_MANY_STEPS
            remaining = dt - t
            last = False
            h_prop = h
            if h >= remaining * (1.0 - 1e-9):
                h = remaining
                last = True
            hc = h
        else:
            hc = hev
        # ---- one Rosenbrock step of length hc from y into ytry (locating) or ynew ----
        if not have:
            _eval_inl(y, sz, sa, modes, True, f0, jac, nr, mass, inertia, pfo, pmo, et, ei, ep,
                      eq, etb, ty, tdy, tx0, tdx, tn, tilt, elem_f, elem_m, asp)
            stats[3] += 1
            have = True
        ok = _ros_step(y, sz, sa, modes, t, hc, u0z, u0a, mdl, tilt, act, na, nrr, s2, nred,
                       wsv, tb, ytry if locating else ynew)
        nsteps += 1
        stats[0] += 1
        if locating:
            # ---- bracketing the earliest event of the step [0, h] ----
            stats[5] += 1
            n_it += 1
            if not ok:
                return STATUS_STEP_UNDERFLOW
            done, first, lo, hi, glo, ghi, hev, side, have_cross = bracket_update(
                ytry, ycross, sz, modes, nr, et, ei, ep, eq, g0, gt, first, lo, hi, glo, ghi,
                hev, side, have_cross, n_it, t_event_tol)
            if done:
                # continue from just past the event (hi), where the switching function has
                # crossed
                if hi < h and have_cross:
                    for j in range(n):
                        y[j] = ycross[j]
                else:
                    for j in range(n):
                        y[j] = ynew[j]
                have = False
                g0_ok = False
                locating = False
                t += hi
                stats[2] += 1
                switch_mode(first, y, sz, modes, nr, et, ei, ep, eq)
                # restart cautiously after the discontinuity (and forget the controller history)
                h = _restart_step(restart_fac, h, hi, dt)
                hacc = 0.0
                rejected_last = False
            continue
        # ---- error control ----
        if not ok:
            h *= 0.25
            stats[1] += 1
            if h < hmin:
                return STATUS_STEP_UNDERFLOW
            continue
        en = _err_norm(y, ynew, err, atol, rtol, act, na)
        if not np.isfinite(en):
            h *= 0.25
            stats[1] += 1
            if h < hmin:
                return STATUS_NONFINITE
            continue
        if en > 1.0:
            fac = 0.9 / _root(en, elo)
            if fac < 0.2:
                fac = 0.2
            h *= fac
            stats[1] += 1
            rejected_last = True
            if h < hmin:
                return STATUS_STEP_UNDERFLOW
            continue
        # accepted: look for mode switches inside the step
        if not g0_ok:
            switching(y, sz, modes, nr, et, ei, ep, eq, g0)
            g0_ok = True
        switching(ynew, sz, modes, nr, et, ei, ep, eq, g1)
        first, thmin = first_crossing(et, modes, g0, g1, ne)
        if first < 0:
            for i in range(na):
                y[act[i]] = ynew[act[i]]
            y[0] = ynew[0]
            y[1] = ynew[1]
            for e in range(ne):
                g0[e] = g1[e]
            have = False
            t += h
            fac = _accept_factor(en, elo, h, hacc, erracc, use_pi, rejected_last)
            rejected_last = False
            if use_pi:
                hacc = h
                erracc = en if en > 1e-2 else 1e-2
            if not last:
                h *= fac
            else:
                hstate[0] = _next_interval_step(h, fac, h_prop, hstate[0], dt, carry_prop)
            continue
        locating = True
        lo = 0.0
        hi = h
        glo = g0[first]
        ghi = g1[first]
        hev = h * thmin
        side = 0
        n_it = 0
        have_cross = False
    hstate[1] = hacc
    hstate[2] = erracc
    return STATUS_OK
