"""Compiled kernels of the ring-chain model: right-hand side, analytic Jacobian, a stiff
Rosenbrock integrator with event location, and the per-sample streaming loop.

This is the one implementation of the equations of motion (see docs/physics.md). Everything
here works on flat numpy arrays prepared by :mod:`seal_monitor.physics.chain`; SI units.

State vector ``y`` (length ``n_state``)::

    y[0]            u_z   rotor face axial displacement [m] (driven, du_z/dt = slope_z)
    y[1]            u_a   rotor face tilt [rad]            (driven, du_a/dt = slope_a)
    y[2 + i]        z_i   axial displacement of ring i from static equilibrium [m]
    y[2 + N + i]    v_i   axial velocity of ring i [m/s]
    y[2 + 2N + i]   a_i   tilt of ring i [rad]
    y[2 + 3N + i]   w_i   tilt rate of ring i [rad/s]
    y[2 + 4N + ...] internal element states (gas film relaxation forces [N], [N m];
                    friction slider positions [m])

Bodies: 0 = rotor face (kinematic), 1..N = rings, N+1 = housing (fixed). Interface k joins
body k and body k+1. An element's relative coordinates are the compression
c = z_k - z_{k+1} [m] and the relative tilt b = a_k - a_{k+1} [rad]; its force f [N] is
positive when it pushes the two bodies apart (compressive), its moment m [N m] likewise.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Element types.
LINEAR = 0  # spring + viscous damper, axial and tilt (springs, O-ring elasticity)
FRICTION = 1  # Coulomb friction with sticking: pre-slip stiffness in series with a slider
CONTACT = 2  # unilateral seat or stop, Hunt-Crossley contact law
GAS_FILM = 3  # Maxwell-Zener gas film with gap-dependent coefficients + asperity contact
LIQUID_FILM = 4  # Kelvin-Voigt liquid film with gap-dependent stiffness and damping

NPAR = 16

# LINEAR parameters
P_K = 0  # axial stiffness [N/m]
P_D = 1  # axial damping [N s/m]
P_KA = 2  # tilt stiffness [N m/rad]
P_DA = 3  # tilt damping [N m s/rad]
P_S = 15  # static (preload) force carried by the element at equilibrium [N], every type

# FRICTION parameters
P_KB = 0  # pre-slip (bristle) stiffness [N/m]
P_R = 1  # slip force [N]

# CONTACT parameters: penetration p = side * c + offset [m]
P_KC = 0  # contact stiffness [N/m]
P_CHI = 1  # Hunt-Crossley damping [N s/m^2] (force = k p + chi p dp/dt)
P_SIDE = 2  # +1 closes under compression (a seat), -1 closes under extension (a stop)
P_OFF = 3  # penetration at c = 0 [m]

# GAS_FILM parameters
P_H0 = 0  # equilibrium gap [m]
P_RO = 1  # outer face radius [m]
P_RI = 2  # inner face radius [m]
P_SIG = 3  # combined rms roughness sigma [m]
P_KE = 4  # asperity contact coefficient K'E' [Pa] (Greenwood-Tripp)
P_KAS = 5  # static tilt stiffness [N m/rad]
P_DKA = 6  # tilt stiffness increase to the locked-gas limit [N m/rad]
P_TAUA = 7  # tilt relaxation time [s]
P_HFLOOR = 8  # smallest gap used in the film laws [m]

# LIQUID_FILM parameters: h = h_ref - c; F = S (h_ref/h)^n_k ; D = d_ref (h_ref/h)^n_d
P_LHREF = 0
P_LNK = 1
P_LDREF = 2
P_LND = 3
P_LHMIN = 4

# Greenwood-Tripp F_5/2 fit (Arnell): F(x) = GT_A (4 - x)^GT_B for x < 4.
GT_A = 4.4086e-5
GT_B = 6.804
GT_X = 4.0

# Quadrature over the face for asperity contact.
N_RQ = 3
N_TQ = 16

STATUS_OK = 0
STATUS_STEP_UNDERFLOW = 1
STATUS_NONFINITE = 2
STATUS_TOO_MANY_STEPS = 3


@njit(cache=True)
def _table_eval(tab_y, tab_dy, x0, dx, n, q, x):
    """Cubic Hermite in x = ln h of quantity q; returns (y, dy/dx). Linear beyond the ends."""
    u = (x - x0) / dx
    if u <= 0.0:
        return tab_y[q, 0] + tab_dy[q, 0] * (x - x0), tab_dy[q, 0]
    if u >= n - 1:
        xe = x0 + (n - 1) * dx
        return tab_y[q, n - 1] + tab_dy[q, n - 1] * (x - xe), tab_dy[q, n - 1]
    i = int(u)
    if i > n - 2:
        i = n - 2
    t = u - i
    y0 = tab_y[q, i]
    y1 = tab_y[q, i + 1]
    m0 = tab_dy[q, i] * dx
    m1 = tab_dy[q, i + 1] * dx
    t2 = t * t
    t3 = t2 * t
    h00 = 2 * t3 - 3 * t2 + 1
    h10 = t3 - 2 * t2 + t
    h01 = -2 * t3 + 3 * t2
    h11 = t3 - t2
    val = h00 * y0 + h10 * m0 + h01 * y1 + h11 * m1
    d00 = 6 * t2 - 6 * t
    d10 = 3 * t2 - 4 * t + 1
    d01 = -6 * t2 + 6 * t
    d11 = 3 * t2 - 2 * t
    der = (d00 * y0 + d10 * m0 + d01 * y1 + d11 * m1) / dx
    return val, der


@njit(cache=True)
def _film_coeff(tab_y, tab_dy, x0, dx, n, q, h):
    """exp of tabulated ln-quantity q at gap h, and its derivative with respect to h."""
    x = np.log(h)
    lv, ld = _table_eval(tab_y, tab_dy, x0, dx, n, q, x)
    v = np.exp(lv)
    return v, v * ld / h


@njit(cache=True)
def _asperity(h, b, ro, ri, sig, ke, out):
    """Greenwood-Tripp asperity contact integrated over the face.

    Local gap h - r b cos(theta). Writes out[0] = force [N], out[1] = moment [N m],
    out[2] = dF/dh, out[3] = dF/db, out[4] = dM/dh, out[5] = dM/db. Returns True if any
    contact.
    """
    for j in range(6):
        out[j] = 0.0
    hmin = h - ro * abs(b)
    if hmin >= GT_X * sig:
        return False
    # Gauss-Legendre 3 points on [ri, ro]
    gx0 = -0.7745966692414834
    gw0 = 0.5555555555555556
    gw1 = 0.8888888888888888
    half = 0.5 * (ro - ri)
    mid = 0.5 * (ro + ri)
    dth = np.pi / N_TQ
    any_c = False
    for ir in range(N_RQ):
        if ir == 0:
            r = mid + half * gx0
            wr = gw0
        elif ir == 1:
            r = mid
            wr = gw1
        else:
            r = mid - half * gx0
            wr = gw0
        wr = wr * half * r
        for it in range(N_TQ):
            th = (it + 0.5) * dth
            cth = np.cos(th)
            # symmetric in theta: integrate over [0, pi] and double
            w = 2.0 * wr * dth
            hl = h - r * b * cth
            x = hl / sig
            if x < GT_X:
                any_c = True
                base = GT_X - x
                pc = ke * GT_A * base**GT_B
                dpc = -ke * GT_A * GT_B * base ** (GT_B - 1.0) / sig  # dp/dhl
                out[0] += w * pc
                out[1] += w * pc * r * cth
                out[2] += w * dpc
                out[3] += w * dpc * (-r * cth)
                out[4] += w * dpc * r * cth
                out[5] += w * dpc * (-r * cth) * r * cth
    return any_c


@njit(cache=True)
def _body_index(nr, b):
    """State indices (z, v, a, w) of body b; -1 where the body is kinematic or fixed."""
    if b == 0:
        return 0, -1, 1, -1
    if b == nr + 1:
        return -1, -1, -1, -1
    i = b - 1
    return 2 + i, 2 + nr + i, 2 + 2 * nr + i, 2 + 3 * nr + i


@njit(cache=True)
def _kin(y, nr, b, slope_z, slope_a):
    """Position, velocity, tilt and tilt rate of body b."""
    if b == 0:
        return y[0], slope_z, y[1], slope_a
    if b == nr + 1:
        return 0.0, 0.0, 0.0, 0.0
    i = b - 1
    return y[2 + i], y[2 + nr + i], y[2 + 2 * nr + i], y[2 + 3 * nr + i]


@njit(cache=True)
def eval_model(
    y, slope_z, slope_a, modes, want_jac, dy, jac,
    nr, mass, inertia, p_force, p_moment,
    etype, eiface, epar, eq0, etab,
    tab_y, tab_dy, tab_x0, tab_dx, tab_n,
    use_tilt, elem_f, elem_m,
):
    """Right-hand side dy = f(y) and, if want_jac, its Jacobian (n x n) for fixed modes.

    elem_f / elem_m receive each element's force [N] and moment [N m].
    """
    n = y.shape[0]
    for j in range(n):
        dy[j] = 0.0
    if want_jac:
        for i in range(n):
            for j in range(n):
                jac[i, j] = 0.0
    dy[0] = slope_z
    dy[1] = slope_a if use_tilt else 0.0
    for i in range(nr):
        dy[2 + i] = y[2 + nr + i]
        dy[2 + nr + i] = p_force[i] / mass[i]
        if use_tilt:
            dy[2 + 2 * nr + i] = y[2 + 3 * nr + i]
            dy[2 + 3 * nr + i] = p_moment[i] / inertia[i]
        if want_jac:
            jac[2 + i, 2 + nr + i] = 1.0
            if use_tilt:
                jac[2 + 2 * nr + i, 2 + 3 * nr + i] = 1.0
    # local partials of (f, m, q0dot, q1dot) w.r.t. (c, cd, b, bd, q0, q1)
    lp = np.zeros((4, 6))
    asp = np.zeros(6)
    ne = etype.shape[0]
    for e in range(ne):
        k = eiface[e]
        za, va, aa, wa = _kin(y, nr, k, slope_z, slope_a)
        zb, vb, ab, wb = _kin(y, nr, k + 1, slope_z, slope_a)
        c = za - zb
        cd = va - vb
        b = aa - ab
        bd = wa - wb
        f = 0.0
        m = 0.0
        qd0 = 0.0
        qd1 = 0.0
        if want_jac:
            for r_ in range(4):
                for s_ in range(6):
                    lp[r_, s_] = 0.0
        t = etype[e]
        par = epar[e]
        q = eq0[e]
        if t == LINEAR:
            f = par[P_S] + par[P_K] * c + par[P_D] * cd
            m = par[P_KA] * b + par[P_DA] * bd
            if want_jac:
                lp[0, 0] = par[P_K]
                lp[0, 1] = par[P_D]
                lp[1, 2] = par[P_KA]
                lp[1, 3] = par[P_DA]
        elif t == FRICTION:
            s = y[q]
            md = modes[e]
            if md == 0:
                f = par[P_KB] * (c - s)
                if want_jac:
                    lp[0, 0] = par[P_KB]
                    lp[0, 4] = -par[P_KB]
            else:
                f = md * par[P_R]
                qd0 = cd
                if want_jac:
                    lp[2, 1] = 1.0
        elif t == CONTACT:
            if modes[e] == 1:
                side = par[P_SIDE]
                p = side * c + par[P_OFF]
                pd = side * cd
                f = side * p * (par[P_KC] + par[P_CHI] * pd)
                if want_jac:
                    lp[0, 0] = par[P_KC] + par[P_CHI] * pd
                    lp[0, 1] = par[P_CHI] * p
        elif t == GAS_FILM:
            it = etab[e]
            nt = tab_n[it]
            h = par[P_H0] - c
            hf = par[P_HFLOOR]
            hc = h if h > hf else hf
            dh_dc = -1.0 if h > hf else 0.0
            fs, dfs = _film_coeff(tab_y[it], tab_dy[it], tab_x0[it], tab_dx[it], nt, 0, hc)
            dk, ddk = _film_coeff(tab_y[it], tab_dy[it], tab_x0[it], tab_dx[it], nt, 1, hc)
            tau, dtau = _film_coeff(tab_y[it], tab_dy[it], tab_x0[it], tab_dx[it], nt, 2, hc)
            g = y[q]
            f = fs + g
            qd0 = dk * cd - g / tau
            if want_jac:
                lp[0, 0] = dfs * dh_dc
                lp[0, 4] = 1.0
                lp[2, 0] = (ddk * cd + g / (tau * tau) * dtau) * dh_dc
                lp[2, 1] = dk
                lp[2, 4] = -1.0 / tau
            if use_tilt:
                ga = y[q + 1]
                m = par[P_KAS] * b + ga
                qd1 = par[P_DKA] * bd - ga / par[P_TAUA]
                if want_jac:
                    lp[1, 2] = par[P_KAS]
                    lp[1, 5] = 1.0
                    lp[3, 3] = par[P_DKA]
                    lp[3, 5] = -1.0 / par[P_TAUA]
            bt = b if use_tilt else 0.0
            if _asperity(h, bt, par[P_RO], par[P_RI], par[P_SIG], par[P_KE], asp):
                f += asp[0]
                if want_jac:
                    lp[0, 0] += -asp[2]
                    if use_tilt:
                        lp[0, 2] += asp[3]
                if use_tilt:
                    m += asp[1]
                    if want_jac:
                        lp[1, 0] += -asp[4]
                        lp[1, 2] += asp[5]
        elif t == LIQUID_FILM:
            href = par[P_LHREF]
            h = href - c
            hmin = par[P_LHMIN]
            hc = h if h > hmin else hmin
            dh_dc = -1.0 if h > hmin else 0.0
            rk = (href / hc) ** par[P_LNK]
            rd = (href / hc) ** par[P_LND]
            fl = par[P_S] * rk
            dl = par[P_LDREF] * rd
            f = fl + dl * cd
            if want_jac:
                dfl_dh = -par[P_LNK] * fl / hc
                ddl_dh = -par[P_LND] * dl / hc
                lp[0, 0] = (dfl_dh + ddl_dh * cd) * dh_dc
                lp[0, 1] = dl
        elem_f[e] = f
        elem_m[e] = m
        # assemble forces: body k gets -f, body k+1 gets +f
        iza, iva, iaa, iwa = _body_index(nr, k)
        izb, ivb, iab, iwb = _body_index(nr, k + 1)
        if k >= 1:
            dy[iva] -= f / mass[k - 1]
            if use_tilt:
                dy[iwa] -= m / inertia[k - 1]
        if k + 1 <= nr:
            dy[ivb] += f / mass[k]
            if use_tilt:
                dy[iwb] += m / inertia[k]
        if q >= 0:
            dy[q] = qd0
            if t == GAS_FILM and use_tilt:
                dy[q + 1] = qd1
        if want_jac:
            # local variable -> global state index and sign
            # c = z_a - z_b ; cd = v_a - v_b ; b = a_a - a_b ; bd = w_a - w_b
            for r_ in range(4):
                # row target
                if r_ == 0:
                    tgt_a = iva if k >= 1 else -1
                    tgt_b = ivb if k + 1 <= nr else -1
                    sc_a = -1.0 / mass[k - 1] if k >= 1 else 0.0
                    sc_b = 1.0 / mass[k] if k + 1 <= nr else 0.0
                elif r_ == 1:
                    if not use_tilt:
                        continue
                    tgt_a = iwa if k >= 1 else -1
                    tgt_b = iwb if k + 1 <= nr else -1
                    sc_a = -1.0 / inertia[k - 1] if k >= 1 else 0.0
                    sc_b = 1.0 / inertia[k] if k + 1 <= nr else 0.0
                elif r_ == 2:
                    if q < 0:
                        continue
                    tgt_a = q
                    tgt_b = -1
                    sc_a = 1.0
                    sc_b = 0.0
                else:
                    if q < 0 or t != GAS_FILM or not use_tilt:
                        continue
                    tgt_a = q + 1
                    tgt_b = -1
                    sc_a = 1.0
                    sc_b = 0.0
                for s_ in range(6):
                    d = lp[r_, s_]
                    if d == 0.0:
                        continue
                    # column(s) for this local variable
                    if s_ == 0:
                        ca, cb = iza, izb
                    elif s_ == 1:
                        ca, cb = iva, ivb
                    elif s_ == 2:
                        ca, cb = iaa, iab
                    elif s_ == 3:
                        ca, cb = iwa, iwb
                    elif s_ == 4:
                        ca, cb = q, -1
                    else:
                        ca, cb = q + 1, -1
                    if s_ >= 4:
                        sgn_b = 0.0
                    else:
                        sgn_b = -1.0
                    for tgt, sc in ((tgt_a, sc_a), (tgt_b, sc_b)):
                        if tgt < 0:
                            continue
                        if ca >= 0:
                            jac[tgt, ca] += sc * d
                        if cb >= 0 and sgn_b != 0.0:
                            jac[tgt, cb] += sc * d * sgn_b


@njit(cache=True)
def switching(y, slope_z, modes, nr, etype, eiface, epar, eq0, gout):
    """Switching function of each element in its current mode (NaN: none).

    CONTACT: penetration p [m] (the law changes where p = 0).
    FRICTION stick: R - |f| [N]; slip: relative velocity in the slip direction [m/s].
    """
    ne = etype.shape[0]
    for e in range(ne):
        t = etype[e]
        gout[e] = np.nan
        if t != CONTACT and t != FRICTION:
            continue
        k = eiface[e]
        za, va, _, _ = _kin(y, nr, k, slope_z, 0.0)
        zb, vb, _, _ = _kin(y, nr, k + 1, slope_z, 0.0)
        c = za - zb
        cd = va - vb
        par = epar[e]
        if t == CONTACT:
            gout[e] = par[P_SIDE] * c + par[P_OFF]
        else:
            if modes[e] == 0:
                gout[e] = par[P_R] - abs(par[P_KB] * (c - y[eq0[e]]))
            else:
                gout[e] = modes[e] * cd


@njit(cache=True)
def _crossed(t, mode, g0, g1):
    """Did switching function go from its admissible side to the other over a step?"""
    if np.isnan(g0) or np.isnan(g1):
        return False
    if t == CONTACT:
        if mode == 1:
            return g1 < 0.0 and g0 >= 0.0
        return g1 > 0.0 and g0 <= 0.0
    # FRICTION: stick while R - |f| >= 0; slip while relative velocity * dir >= 0
    return g1 < 0.0 and g0 >= 0.0


@njit(cache=True)
def _lu_factor(a, piv):
    n = a.shape[0]
    for k in range(n):
        p = k
        mx = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > mx:
                mx = v
                p = i
        piv[k] = p
        if mx == 0.0:
            return False
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            a[i, k] *= inv
            lik = a[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= lik * a[k, j]
    return True


@njit(cache=True)
def _lu_solve(a, piv, b):
    n = a.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]


# Rodas3 (Sandu et al. 1997, as in KPP): 4 stages, order 3, embedded order 2, L-stable,
# stiffly accurate. KPP form: (I/(h gamma) - J) K_i = f(y + sum a_ij K_j) + sum c_ij/h K_j.
RODAS3_GAMMA = 0.5
RODAS3_A = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 0.0, 1.0]])
RODAS3_C = np.array([[4.0, 0.0, 0.0], [1.0, -1.0, 0.0], [1.0, -1.0, -8.0 / 3.0]])
RODAS3_NEWF = np.array([True, False, True, True])
RODAS3_M = np.array([2.0, 0.0, 1.0, 1.0])
RODAS3_E = np.array([0.0, 0.0, 0.0, 1.0])
RODAS3_ELO = 3.0


@njit(cache=True)
def _ros_step(
    y, h, slope_z, slope_a, modes, ynew, err, work, kst, jac, piv, fcn,
    nr, mass, inertia, p_force, p_moment, etype, eiface, epar, eq0, etab,
    tab_y, tab_dy, tab_x0, tab_dx, tab_n, use_tilt, elem_f, elem_m,
):
    """One Rodas3 step of length h from y (modes fixed). Returns False on a singular matrix."""
    n = y.shape[0]
    eval_model(y, slope_z, slope_a, modes, True, fcn, jac, nr, mass, inertia, p_force,
               p_moment, etype, eiface, epar, eq0, etab, tab_y, tab_dy, tab_x0, tab_dx,
               tab_n, use_tilt, elem_f, elem_m)
    gi = 1.0 / (h * RODAS3_GAMMA)
    for i in range(n):
        for j in range(n):
            jac[i, j] = -jac[i, j]
        jac[i, i] += gi
    if not _lu_factor(jac, piv):
        return False
    dummy = np.empty((1, 1))
    for s in range(4):
        if s > 0 and RODAS3_NEWF[s]:
            for j in range(n):
                acc = y[j]
                for l_ in range(s):
                    acc += RODAS3_A[s - 1, l_] * kst[l_, j]
                work[j] = acc
            eval_model(work, slope_z, slope_a, modes, False, fcn, dummy, nr, mass, inertia,
                       p_force, p_moment, etype, eiface, epar, eq0, etab, tab_y, tab_dy,
                       tab_x0, tab_dx, tab_n, use_tilt, elem_f, elem_m)
        for j in range(n):
            acc = fcn[j]
            for l_ in range(s):
                acc += RODAS3_C[s - 1, l_] / h * kst[l_, j]
            kst[s, j] = acc
        _lu_solve(jac, piv, kst[s])
    for j in range(n):
        acc = y[j]
        ea = 0.0
        for s in range(4):
            acc += RODAS3_M[s] * kst[s, j]
            ea += RODAS3_E[s] * kst[s, j]
        ynew[j] = acc
        err[j] = ea
    return True


@njit(cache=True)
def _err_norm(y, ynew, err, atol, rtol):
    n = y.shape[0]
    acc = 0.0
    for j in range(n):
        sc = atol[j] + rtol * max(abs(y[j]), abs(ynew[j]))
        v = err[j] / sc
        acc += v * v
    return np.sqrt(acc / n)


@njit(cache=True)
def integrate_interval(
    y, modes, hstate, dt, slope_z, slope_a, atol, rtol, max_steps, stats,
    nr, mass, inertia, p_force, p_moment, etype, eiface, epar, eq0, etab,
    tab_y, tab_dy, tab_x0, tab_dx, tab_n, use_tilt, elem_f, elem_m,
):
    """Advance y over one sample interval of length dt [s] with the rotor face moving at
    constant rates slope_z [m/s], slope_a [rad/s]. Mode switches (contact, stick/slip)
    are located to within 1e-10 s. hstate[0] carries the step-size suggestion [s].

    stats: [steps, rejected, events, jacobians]. Returns a STATUS_* code.
    """
    n = y.shape[0]
    ne = etype.shape[0]
    ynew = np.empty(n)
    ytry = np.empty(n)
    err = np.empty(n)
    work = np.empty(n)
    fcn = np.empty(n)
    kst = np.empty((4, n))
    jac = np.empty((n, n))
    piv = np.empty(n, dtype=np.int64)
    g0 = np.empty(ne)
    g1 = np.empty(ne)
    gt = np.empty(ne)
    t = 0.0
    h = hstate[0]
    if not (h > 0.0) or h > dt:
        h = dt
    hmin = 1e-13
    t_event_tol = 1e-10
    nsteps = 0
    while t < dt * (1.0 - 1e-12):
        if nsteps > max_steps:
            return STATUS_TOO_MANY_STEPS
        remaining = dt - t
        last = False
        if h >= remaining * (1.0 - 1e-9):
            h = remaining
            last = True
        ok = _ros_step(y, h, slope_z, slope_a, modes, ynew, err, work, kst, jac, piv, fcn,
                       nr, mass, inertia, p_force, p_moment, etype, eiface, epar, eq0, etab,
                       tab_y, tab_dy, tab_x0, tab_dx, tab_n, use_tilt, elem_f, elem_m)
        nsteps += 1
        stats[0] += 1
        stats[3] += 1
        if not ok:
            h *= 0.25
            stats[1] += 1
            if h < hmin:
                return STATUS_STEP_UNDERFLOW
            continue
        en = _err_norm(y, ynew, err, atol, rtol)
        if not np.isfinite(en):
            h *= 0.25
            stats[1] += 1
            if h < hmin:
                return STATUS_NONFINITE
            continue
        if en > 1.0:
            fac = 0.9 * en ** (-1.0 / RODAS3_ELO)
            if fac < 0.2:
                fac = 0.2
            h *= fac
            stats[1] += 1
            if h < hmin:
                return STATUS_STEP_UNDERFLOW
            continue
        # accepted: look for mode switches inside the step
        switching(y, slope_z, modes, nr, etype, eiface, epar, eq0, g0)
        switching(ynew, slope_z, modes, nr, etype, eiface, epar, eq0, g1)
        first = -1
        thmin = 2.0
        for e in range(ne):
            if _crossed(etype[e], modes[e], g0[e], g1[e]):
                th = g0[e] / (g0[e] - g1[e])
                if th < thmin:
                    thmin = th
                    first = e
        if first < 0:
            for j in range(n):
                y[j] = ynew[j]
            t += h
            fac = 0.9 * (en if en > 1e-10 else 1e-10) ** (-1.0 / RODAS3_ELO)
            if fac > 4.0:
                fac = 4.0
            if not last:
                h *= fac
            else:
                # keep the suggestion for the next interval independent of how this one ended
                hs = h * fac
                if hs > hstate[0] * 4.0 and hstate[0] > 0.0:
                    hs = hstate[0] * 4.0
                hstate[0] = hs if hs < dt else dt
            continue
        # locate the earliest event by regula falsi (Illinois) on the step length
        lo = 0.0
        hi = h
        glo = g0[first]
        ghi = g1[first]
        hev = h * thmin
        side = 0
        for _it in range(60):
            ok = _ros_step(y, hev, slope_z, slope_a, modes, ytry, err, work, kst, jac, piv,
                           fcn, nr, mass, inertia, p_force, p_moment, etype, eiface, epar, eq0,
                           etab, tab_y, tab_dy, tab_x0, tab_dx, tab_n, use_tilt, elem_f,
                           elem_m)
            stats[0] += 1
            if not ok:
                return STATUS_STEP_UNDERFLOW
            switching(ytry, slope_z, modes, nr, etype, eiface, epar, eq0, gt)
            # is any other element crossing before hev? then it becomes the target
            earlier = -1
            for e in range(ne):
                if e != first and _crossed(etype[e], modes[e], g0[e], gt[e]):
                    earlier = e
            if earlier >= 0:
                first = earlier
                hi = hev
                glo = g0[first]
                ghi = gt[first]
                lo = 0.0
                hev = hi * glo / (glo - ghi)
                side = 0
                continue
            gm = gt[first]
            crossed_here = _crossed(etype[first], modes[first], g0[first], gm)
            if crossed_here:
                hi = hev
                ghi = gm
                if side == -1:
                    glo *= 0.5
                side = -1
            else:
                lo = hev
                glo = gm
                if side == 1:
                    ghi *= 0.5
                side = 1
            if hi - lo < t_event_tol:
                break
            hev = lo + (hi - lo) * glo / (glo - ghi)
            if not (hev > lo and hev < hi):
                hev = 0.5 * (lo + hi)
        # take the step to just past the event (hi), where the switching function has crossed
        if hi < h:
            ok = _ros_step(y, hi, slope_z, slope_a, modes, ytry, err, work, kst, jac, piv,
                           fcn, nr, mass, inertia, p_force, p_moment, etype, eiface, epar,
                           eq0, etab, tab_y, tab_dy, tab_x0, tab_dx, tab_n, use_tilt, elem_f,
                           elem_m)
            stats[0] += 1
            for j in range(n):
                y[j] = ytry[j]
        else:
            for j in range(n):
                y[j] = ynew[j]
        t += hi
        stats[2] += 1
        _switch_mode(first, y, slope_z, modes, nr, etype, eiface, epar, eq0)
        # restart cautiously after the discontinuity
        h = hi if hi > 1e-9 else 1e-9
        if h > dt * 0.25:
            h = dt * 0.25
    return STATUS_OK


@njit(cache=True)
def _switch_mode(e, y, slope_z, modes, nr, etype, eiface, epar, eq0):
    """Switch element e to its next mode at an event."""
    t = etype[e]
    if t == CONTACT:
        modes[e] = 0 if modes[e] == 1 else 1
        return
    # FRICTION
    par = epar[e]
    k = eiface[e]
    za, va, _, _ = _kin(y, nr, k, slope_z, 0.0)
    zb, vb, _, _ = _kin(y, nr, k + 1, slope_z, 0.0)
    c = za - zb
    q = eq0[e]
    if modes[e] == 0:
        f = par[P_KB] * (c - y[q])
        modes[e] = 1 if f > 0 else -1
        # sit exactly on the slip surface
        y[q] = c - modes[e] * par[P_R] / par[P_KB]
    else:
        modes[e] = 0


@njit(cache=True)
def init_modes(y, slope_z, modes, nr, etype, eiface, epar, eq0):
    """Set contact modes from the current penetrations (friction starts stuck)."""
    ne = etype.shape[0]
    g = np.empty(ne)
    switching(y, slope_z, modes, nr, etype, eiface, epar, eq0, g)
    for e in range(ne):
        if etype[e] == CONTACT:
            modes[e] = 1 if g[e] > 0.0 else 0
        elif etype[e] == FRICTION:
            modes[e] = 0


@njit(cache=True)
def advance_samples(
    y, modes, hstate, dt, z_in, a_in, atol, rtol, max_steps, stats,
    nr, mass, inertia, p_force, p_moment, etype, eiface, epar, eq0, etab,
    tab_y, tab_dy, tab_x0, tab_dx, tab_n, use_tilt,
    gap_elem, gap_kind, seat_elem, n_iface,
    out_gap_axial, out_gap_min, out_liftoff, out_contact_f, out_ring_z, out_iface,
):
    """Advance the chain sample by sample: for each k the rotor face moves linearly from
    its current position y[0], y[1] to (z_in[k], a_in[k]) over dt [s]; outputs are written
    at the end of each interval. Returns (status, samples done)."""
    ne = etype.shape[0]
    elem_f = np.empty(ne)
    elem_m = np.empty(ne)
    asp = np.zeros(6)
    ns = z_in.shape[0]
    for k in range(ns):
        slope_z = (z_in[k] - y[0]) / dt
        slope_a = (a_in[k] - y[1]) / dt if use_tilt else 0.0
        st = integrate_interval(y, modes, hstate, dt, slope_z, slope_a, atol, rtol, max_steps,
                                stats, nr, mass, inertia, p_force, p_moment, etype, eiface,
                                epar, eq0, etab, tab_y, tab_dy, tab_x0, tab_dx, tab_n,
                                use_tilt, elem_f, elem_m)
        if st != STATUS_OK:
            return st, k
        # pin the driven coordinates exactly on the samples (no round-off drift)
        y[0] = z_in[k]
        y[1] = a_in[k] if use_tilt else 0.0
        for j in range(y.shape[0]):
            if not np.isfinite(y[j]):
                return STATUS_NONFINITE, k
        # outputs
        ge = gap_elem
        kf = eiface[ge]
        za, _, aa, _ = _kin(y, nr, kf, 0.0, 0.0)
        zb, _, ab, _ = _kin(y, nr, kf + 1, 0.0, 0.0)
        c = za - zb
        b = (aa - ab) if use_tilt else 0.0
        par = epar[ge]
        cf = 0.0
        if gap_kind == 0:
            h = par[P_H0] - c
            hm = h - par[P_RO] * abs(b)
            if _asperity(h, b, par[P_RO], par[P_RI], par[P_SIG], par[P_KE], asp):
                cf = asp[0]
        else:
            p = par[P_SIDE] * c + par[P_OFF]
            h = -p if p < 0.0 else 0.0
            hm = h
        out_gap_axial[k] = h
        out_gap_min[k] = hm
        out_contact_f[k] = cf
        if seat_elem >= 0:
            ps = epar[seat_elem]
            ks = eiface[seat_elem]
            za, _, _, _ = _kin(y, nr, ks, 0.0, 0.0)
            zb, _, _, _ = _kin(y, nr, ks + 1, 0.0, 0.0)
            p = ps[P_SIDE] * (za - zb) + ps[P_OFF]
            out_liftoff[k] = -p if p < 0.0 else 0.0
        else:
            out_liftoff[k] = 0.0
        for i in range(nr):
            out_ring_z[k, i] = y[2 + i]
        for i in range(n_iface):
            out_iface[k, i] = False
        for e in range(ne):
            if etype[e] == CONTACT and modes[e] == 1:
                out_iface[k, eiface[e]] = True
        if gap_kind == 0 and cf > 0.0:
            out_iface[k, kf] = True
    return STATUS_OK, ns
