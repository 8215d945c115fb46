"""Model evaluation: the element kernels, the right-hand side of the ring chain and its
analytic Jacobian (compiled, SI units). The one implementation of the equations of motion
(docs/physics.md); everything works on the flat arrays of
:class:`seal_monitor.physics.chain.CompiledChain`.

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

from .codes import (
    CONTACT,
    FRICTION,
    GAS_FILM,
    GT_A,
    GT_B,
    GT_X,
    LINEAR,
    LIQUID_FILM,
    N_RQ,
    N_TQ,
    P_CHI,
    P_D,
    P_DA,
    P_DKA,
    P_H0,
    P_HFLOOR,
    P_K,
    P_KA,
    P_KAS,
    P_KB,
    P_KC,
    P_KE,
    P_LDREF,
    P_LHMIN,
    P_LHREF,
    P_LND,
    P_LNK,
    P_OFF,
    P_R,
    P_RI,
    P_RO,
    P_S,
    P_SIDE,
    P_SIG,
    P_TAUA,
)


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _film3(tab_y, tab_dy, it, x0, dx, n, h, want_d):
    """F_s, dF_s/dh, K_inf - K_s, its derivative, 1/tau and d(1/tau)/dh at gap h from film
    table it (the derivatives only if want_d, else 0).

    Rows 0-2 of the table hold the three quantities' values and x = ln h derivatives at the
    nodes x0 + i dx, i < n (chain.engine_film_rows); tab_y[it, 0, n] is the mask of the rows
    that hold logarithms instead (bit r). Between the nodes: the cubic Hermite interpolant
    in x, one basis for the three rows (and the exponential of it for a logarithmic row);
    beyond the end nodes the power law through the end node with its slope."""
    x = np.log(h)
    u = (x - x0) / dx
    lg = int(tab_y[it, 0, n])
    if u <= 0.0 or u >= n - 1:
        j = 0 if u <= 0.0 else n - 1
        xe = x0 + j * dx
        r0 = 0.0
        r1 = 0.0
        r2 = 0.0
        v0 = 0.0
        v1 = 0.0
        v2 = 0.0
        for r in range(3):
            if lg & (1 << r):
                sl = tab_dy[it, r, j]
                v = np.exp(tab_y[it, r, j] + sl * (x - xe))
            else:
                sl = tab_dy[it, r, j] / tab_y[it, r, j]
                v = tab_y[it, r, j] * np.exp(sl * (x - xe))
            if r == 0:
                v0 = v
                r0 = sl
            elif r == 1:
                v1 = v
                r1 = sl
            else:
                v2 = v
                r2 = sl
        if not want_d:
            return v0, 0.0, v1, 0.0, v2, 0.0
        return v0, v0 * r0 / h, v1, v1 * r1 / h, v2, v2 * r2 / h
    i = int(u)
    if i > n - 2:
        i = n - 2
    t = u - i
    t2 = t * t
    t3 = t2 * t
    h01 = 3.0 * t2 - 2.0 * t3  # h00 = 1 - h01
    h10 = (t3 - 2.0 * t2 + t) * dx
    h11 = (t3 - t2) * dx
    a0 = tab_y[it, 0, i]
    a1 = tab_y[it, 1, i]
    a2 = tab_y[it, 2, i]
    b0 = tab_y[it, 0, i + 1]
    b1 = tab_y[it, 1, i + 1]
    b2 = tab_y[it, 2, i + 1]
    m00 = tab_dy[it, 0, i]
    m01 = tab_dy[it, 0, i + 1]
    m10 = tab_dy[it, 1, i]
    m11 = tab_dy[it, 1, i + 1]
    m20 = tab_dy[it, 2, i]
    m21 = tab_dy[it, 2, i + 1]
    v0 = a0 + h01 * (b0 - a0) + h10 * m00 + h11 * m01
    v1 = a1 + h01 * (b1 - a1) + h10 * m10 + h11 * m11
    v2 = a2 + h01 * (b2 - a2) + h10 * m20 + h11 * m21
    if lg != 0:
        if lg & 1:
            v0 = np.exp(v0)
        if lg & 2:
            v1 = np.exp(v1)
        if lg & 4:
            v2 = np.exp(v2)
    if not want_d:
        return v0, 0.0, v1, 0.0, v2, 0.0
    # d/dh = (d/dx) / h
    ih = 1.0 / h
    d01 = (6.0 * t - 6.0 * t2) * ih / dx
    d10 = (3.0 * t2 - 4.0 * t + 1.0) * ih
    d11 = (3.0 * t2 - 2.0 * t) * ih
    g0 = d01 * (b0 - a0) + d10 * m00 + d11 * m01
    g1 = d01 * (b1 - a1) + d10 * m10 + d11 * m11
    g2 = d01 * (b2 - a2) + d10 * m20 + d11 * m21
    if lg != 0:
        if lg & 1:
            g0 *= v0
        if lg & 2:
            g1 *= v1
        if lg & 4:
            g2 *= v2
    return v0, g0, v1, g1, v2, g2


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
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


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _body_index(nr, b):
    """State indices (z, v, a, w) of body b; -1 where the body is kinematic or fixed."""
    if b == 0:
        return 0, -1, 1, -1
    if b == nr + 1:
        return -1, -1, -1, -1
    i = b - 1
    return 2 + i, 2 + nr + i, 2 + 2 * nr + i, 2 + 3 * nr + i


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _kin(y, nr, b, slope_z, slope_a):
    """Position, velocity, tilt and tilt rate of body b."""
    if b == 0:
        return y[0], slope_z, y[1], slope_a
    if b == nr + 1:
        return 0.0, 0.0, 0.0, 0.0
    i = b - 1
    return y[2 + i], y[2 + nr + i], y[2 + 2 * nr + i], y[2 + 3 * nr + i]


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _jadd(jac, ra, sa, rb, sb, ca, cb, d):
    """An element's force (moment, state) partial d w.r.t. a relative coordinate whose
    columns are ca (+1) and cb (-1) into rows ra, rb of the Jacobian, scaled by sa, sb
    (a row or column < 0: none, the body is kinematic or fixed)."""
    if ra >= 0:
        v = sa * d
        if ca >= 0:
            jac[ra, ca] += v
        if cb >= 0:
            jac[ra, cb] -= v
    if rb >= 0:
        v = sb * d
        if ca >= 0:
            jac[rb, ca] += v
        if cb >= 0:
            jac[rb, cb] -= v


@njit(cache=True, _nrt=False, error_model="numpy")
def _eval(
    y, slope_z, slope_a, modes, want_jac, dy, jac,
    nr, mass, inertia, p_force, p_moment,
    etype, eiface, epar, eq0, etab,
    tab_y, tab_dy, tab_x0, tab_dx, tab_n,
    use_tilt, elem_f, elem_m, asp,
):
    """eval_model with caller-supplied scratch asp (6): no allocation.

    The Jacobian is assembled element by element from its partials in the relative
    coordinates (c, dc/dt, b, db/dt and the element's states). Without tilt only the rows
    of the axial states (and of the element states) of jac are written (zeroed first); the
    tilt rows keep what they held (eval_model zeroes the whole of jac)."""
    n = y.shape[0]
    for j in range(n):
        dy[j] = 0.0
    if want_jac:
        r_hi = n if use_tilt else 2 + 2 * nr
        for i in range(r_hi):
            for j in range(n):
                jac[i, j] = 0.0
        for i in range(2 + 4 * nr, n):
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
    ne = etype.shape[0]
    for e in range(ne):
        k = eiface[e]
        za, va, aa, wa = _kin(y, nr, k, slope_z, slope_a)
        zb, vb, ab, wb = _kin(y, nr, k + 1, slope_z, slope_a)
        c = za - zb
        cd = va - vb
        b = aa - ab
        bd = wa - wb
        # state indices of the two bodies (-1: kinematic or fixed) and the force / moment
        # rows' scales (body k gets -f, body k + 1 gets +f)
        iza, iva, iaa, iwa = _body_index(nr, k)
        izb, ivb, iab, iwb = _body_index(nr, k + 1)
        sfa = -1.0 / mass[k - 1] if k >= 1 else 0.0
        sfb = 1.0 / mass[k] if k + 1 <= nr else 0.0
        sma = 0.0
        smb = 0.0
        if use_tilt:
            sma = -1.0 / inertia[k - 1] if k >= 1 else 0.0
            smb = 1.0 / inertia[k] if k + 1 <= nr else 0.0
        f = 0.0
        m = 0.0
        qd0 = 0.0
        qd1 = 0.0
        t = etype[e]
        q = eq0[e]
        if t == LINEAR:
            f = epar[e, P_S] + epar[e, P_K] * c + epar[e, P_D] * cd
            m = epar[e, P_KA] * b + epar[e, P_DA] * bd
            if want_jac:
                _jadd(jac, iva, sfa, ivb, sfb, iza, izb, epar[e, P_K])
                _jadd(jac, iva, sfa, ivb, sfb, iva, ivb, epar[e, P_D])
                if use_tilt:
                    _jadd(jac, iwa, sma, iwb, smb, iaa, iab, epar[e, P_KA])
                    _jadd(jac, iwa, sma, iwb, smb, iwa, iwb, epar[e, P_DA])
        elif t == FRICTION:
            s = y[q]
            md = modes[e]
            if md == 0:
                f = epar[e, P_KB] * (c - s)
                if want_jac:
                    _jadd(jac, iva, sfa, ivb, sfb, iza, izb, epar[e, P_KB])
                    _jadd(jac, iva, sfa, ivb, sfb, q, -1, -epar[e, P_KB])
            else:
                f = md * epar[e, P_R]
                qd0 = cd
                if want_jac:
                    _jadd(jac, q, 1.0, -1, 0.0, iva, ivb, 1.0)
        elif t == CONTACT:
            if modes[e] == 1:
                side = epar[e, P_SIDE]
                p = side * c + epar[e, P_OFF]
                pd = side * cd
                f = side * p * (epar[e, P_KC] + epar[e, P_CHI] * pd)
                if want_jac:
                    _jadd(jac, iva, sfa, ivb, sfb, iza, izb, epar[e, P_KC] + epar[e, P_CHI] * pd)
                    _jadd(jac, iva, sfa, ivb, sfb, iva, ivb, epar[e, P_CHI] * p)
        elif t == GAS_FILM:
            it = etab[e]
            h = epar[e, P_H0] - c
            hf = epar[e, P_HFLOOR]
            hc = h if h > hf else hf
            fs, dfs, dk, ddk, rt, drt = _film3(tab_y, tab_dy, it, tab_x0[it], tab_dx[it],
                                               tab_n[it], hc, want_jac)
            g = y[q]
            f = fs + g
            qd0 = dk * cd - g * rt
            if use_tilt:
                ga = y[q + 1]
                m = epar[e, P_KAS] * b + ga
                qd1 = epar[e, P_DKA] * bd - ga / epar[e, P_TAUA]
            bt = b if use_tilt else 0.0
            # partials: force and moment w.r.t. c and b (film and asperity contact)
            f_c = -dfs if h > hf else 0.0
            g_c = -(ddk * cd - g * drt) if h > hf else 0.0
            f_b = 0.0
            m_c = 0.0
            m_b = epar[e, P_KAS]
            if _asperity(h, bt, epar[e, P_RO], epar[e, P_RI], epar[e, P_SIG], epar[e, P_KE], asp):
                f += asp[0]
                f_c -= asp[2]
                if use_tilt:
                    f_b = asp[3]
                    m += asp[1]
                    m_c = -asp[4]
                    m_b += asp[5]
            if want_jac:
                _jadd(jac, iva, sfa, ivb, sfb, iza, izb, f_c)
                _jadd(jac, iva, sfa, ivb, sfb, q, -1, 1.0)
                _jadd(jac, q, 1.0, -1, 0.0, iza, izb, g_c)
                _jadd(jac, q, 1.0, -1, 0.0, iva, ivb, dk)
                jac[q, q] -= rt
                if use_tilt:
                    if f_b != 0.0:
                        _jadd(jac, iva, sfa, ivb, sfb, iaa, iab, f_b)
                    if m_c != 0.0:
                        _jadd(jac, iwa, sma, iwb, smb, iza, izb, m_c)
                    _jadd(jac, iwa, sma, iwb, smb, iaa, iab, m_b)
                    _jadd(jac, iwa, sma, iwb, smb, q + 1, -1, 1.0)
                    _jadd(jac, q + 1, 1.0, -1, 0.0, iwa, iwb, epar[e, P_DKA])
                    jac[q + 1, q + 1] -= 1.0 / epar[e, P_TAUA]
        elif t == LIQUID_FILM:
            href = epar[e, P_LHREF]
            h = href - c
            hmin = epar[e, P_LHMIN]
            hc = h if h > hmin else hmin
            rk = (href / hc) ** epar[e, P_LNK]
            rd = (href / hc) ** epar[e, P_LND]
            fl = epar[e, P_S] * rk
            dl = epar[e, P_LDREF] * rd
            f = fl + dl * cd
            if want_jac:
                f_c = 0.0
                if h > hmin:
                    f_c = (epar[e, P_LNK] * fl + epar[e, P_LND] * dl * cd) / hc
                _jadd(jac, iva, sfa, ivb, sfb, iza, izb, f_c)
                _jadd(jac, iva, sfa, ivb, sfb, iva, ivb, dl)
        elem_f[e] = f
        elem_m[e] = m
        if iva >= 0:
            dy[iva] += sfa * f
            if use_tilt:
                dy[iwa] += sma * m
        if ivb >= 0:
            dy[ivb] += sfb * f
            if use_tilt:
                dy[iwb] += smb * m
        if q >= 0:
            dy[q] = qd0
            if t == GAS_FILM and use_tilt:
                dy[q + 1] = qd1


# The same right-hand side, inlined where it is called (integrate_interval, _lin_sample): those
# become leaf functions.
_eval_inl = njit(cache=True, _nrt=False, error_model="numpy", inline="always")(_eval.py_func)


@njit(cache=True, error_model="numpy")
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
    asp = np.zeros(6)
    if want_jac:
        n = y.shape[0]
        for i in range(n):
            for j in range(n):
                jac[i, j] = 0.0
    _eval(y, slope_z, slope_a, modes, want_jac, dy, jac, nr, mass, inertia, p_force, p_moment,
          etype, eiface, epar, eq0, etab, tab_y, tab_dy, tab_x0, tab_dx, tab_n, use_tilt,
          elem_f, elem_m, asp)
