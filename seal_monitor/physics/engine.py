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

Integration (docs/performance.md): each sample interval goes either through the exact linear
fast path (advance_samples / _lin_sample, with physics/linear.py) or through a Rosenbrock method
in the KPP form (Rodas4 by default; ROS4, Rodas3) over the states in use only, the rotor face
coordinates moving exactly linearly, with event location (integrate_interval). The compiled
loops allocate nothing and are compiled without numba's reference-counting runtime
(``_nrt=False``): every array they see is owned by the caller for the whole call, so no
reference-count operation (a call per array per inlined helper) is left in them. Only
eval_model and init_modes, which allocate and are called from Python, keep it.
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
STATUS_BAD_INPUT = 4  # a non-finite input sample: nothing advanced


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


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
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
        if t == CONTACT:
            gout[e] = epar[e, P_SIDE] * c + epar[e, P_OFF]
        else:
            if modes[e] == 0:
                gout[e] = epar[e, P_R] - abs(epar[e, P_KB] * (c - y[eq0[e]]))
            else:
                gout[e] = modes[e] * cd


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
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


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _lu_factor(a, piv, n):
    """In-place LU with partial pivoting of the leading n x n block of a; the diagonal
    receives the reciprocals of U's pivots (for _lu_solve)."""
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
        a[k, k] = inv
        for i in range(k + 1, n):
            a[i, k] *= inv
            lik = a[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= lik * a[k, j]
    return True


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _lu_solve(a, piv, x, n):
    """Solve with the LU of the leading n x n block of a (from _lu_factor); x[:n] is the
    right-hand side and is overwritten."""
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = x[k]
            x[k] = x[p]
            x[p] = tmp
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= a[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= a[i, j] * x[j]
        x[i] = s * a[i, i]


# The linear systems of a step, G K = b with G = I/(h gamma_1) - J over the integrated states,
# are solved reduced by the positions: a ring's axial position z_i (tilt a_i) has the rate
# v_i (w_i) and nothing else, so its row of G is g e_z - e_v (g = 1/(h gamma_1)) and
# K_z = (b_z + K_v) / g exactly; the other rows R then read
#   (g I - J_RR - J_RP / g) K_R = b_R + J_RP b_P / g
# with J_RP / g added to the columns of the partner velocities: N370 axial 4 unknowns
# instead of 7, with tilt 8 instead of 14. The integrated set act is, as
# linear.active_states builds it, [z (nr), v (nr), element states, (a (nr), w (nr), tilt
# element states)]; _red_split checks that and otherwise nothing is eliminated.
@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _red_split(act, na, nr):
    """(rings eliminated per position block: nr or 0, act index of the tilt positions or -1,
    reduced size)."""
    if nr < 1 or na < 2 * nr:
        return 0, -1, na
    for i in range(nr):
        if act[i] != 2 + i or act[nr + i] != 2 + nr + i:
            return 0, -1, na
    s2 = -1
    for i in range(2 * nr, na - 2 * nr + 1):
        if act[i] == 2 + 2 * nr:
            s2 = i
            break
    if s2 >= 0:
        for j in range(nr):
            if act[s2 + j] != 2 + 2 * nr + j or act[s2 + nr + j] != 2 + 3 * nr + j:
                s2 = -1
                break
    npos = 2 * nr if s2 >= 0 else nr
    return nr, s2, na - npos


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _red_segs(nrr, s2, nred):
    """The reduced unknowns r < r1 are act[r + nrr], the others act[r + 2 nrr]; the
    eliminated positions j < nrr are act[j] with the velocity of unknown j, the others
    act[s2 + j - nrr] with that of unknown s2 - 2 nrr + j. Returns (r1, positions)."""
    if nrr == 0:
        return nred, 0
    if s2 < 0:
        return nred, nrr
    return s2 - nrr, 2 * nrr


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _red_build(jac, act, nrr, s2, nred, g, ig, lu):
    """The reduced matrix g I - J_RR - J_RP / g into lu[:nred, :nred] and J_RP / g into
    lu[:nred, nred:nred + npos] (ig = 1 / g)."""
    r1, npos = _red_segs(nrr, s2, nred)
    for r in range(nred):
        ar = act[r + nrr] if r < r1 else act[r + 2 * nrr]
        for c in range(r1):
            lu[r, c] = -jac[ar, act[c + nrr]]
        for c in range(r1, nred):
            lu[r, c] = -jac[ar, act[c + 2 * nrr]]
        lu[r, r] += g
        for j in range(nrr):
            w = jac[ar, act[j]] * ig
            lu[r, j] -= w
            lu[r, nred + j] = w
        for j in range(nrr, npos):
            w = jac[ar, act[s2 + j - nrr]] * ig
            lu[r, s2 - 2 * nrr + j] -= w
            lu[r, nred + j] = w


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _red_solve(lu, piv, kst, s, nrr, s2, nred, ig, tmp):
    """Solve G K = b for row s of kst (b in, K out; indices into act) with the reduced
    system's LU (tmp: scratch of nred)."""
    r1, npos = _red_segs(nrr, s2, nred)
    for r in range(nred):
        acc = kst[s, r + nrr] if r < r1 else kst[s, r + 2 * nrr]
        for j in range(nrr):
            acc += lu[r, nred + j] * kst[s, j]
        for j in range(nrr, npos):
            acc += lu[r, nred + j] * kst[s, s2 + j - nrr]
        tmp[r] = acc
    _lu_solve(lu, piv, tmp, nred)
    for j in range(nrr):
        kst[s, j] = (kst[s, j] + tmp[j]) * ig
    for j in range(nrr, npos):
        kst[s, s2 + j - nrr] = (kst[s, s2 + j - nrr] + tmp[s2 - 2 * nrr + j]) * ig
    for r in range(r1):
        kst[s, r + nrr] = tmp[r]
    for r in range(r1, nred):
        kst[s, r + 2 * nrr] = tmp[r]


# Rosenbrock methods in the KPP form (Sandu et al. 1997): with G = I/(h gamma_1) - J,
#   G K_i = f(t + alpha_i h, y + sum_j A_ij K_j) + sum_j C_ij / h K_j + h gamma_i df/dt,
#   y_new = y + sum_i M_i K_i,  error estimate sum_i E_i K_i.
# The driven rotor-face coordinates are not integrated: they move exactly linearly in time
# (df/dt is the Jacobian's driven columns times the face rates), so the LU only holds the
# ring and element states that are actually in use.
def _tableau(s, a, c, m, e, gam, newf, elo):
    aa = np.zeros((s, s))
    cc = np.zeros((s, s))
    k = 0
    for i in range(1, s):
        for j in range(i):
            aa[i, j] = a[k]
            cc[i, j] = c[k]
            k += 1
    return (s, aa, cc, np.array(m, float), np.array(e, float), np.array(gam, float),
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


@njit(cache=True, _nrt=False, error_model="numpy")
def integrate_interval(y, modes, hstate, dt, sz, sa, atol, rtol, max_steps, stats, mdl, tilt,
                       act, na, wsv, tb):
    """Advance y over one sample interval of length dt [s] with the rotor face moving at
    constant rates sz [m/s], sa [rad/s]; only the states act[:na] are integrated (the others
    are driven or frozen). Mode switches (contact, stick/slip) are located to within 1e-10 s
    by regula falsi (Illinois) on the step length. hstate[0] carries the step-size
    suggestion [s].

    mdl: model arrays (see twin._model_tuple); wsv: work arrays (see advance_samples);
    tb: Rosenbrock tableau (see _tableau). stats: [steps, rejected, events, jacobians,
    fast-path samples, event-location steps, fast-path hand-overs, nonlinear samples].
    Returns a STATUS_* code.

    Every pass of the loop takes exactly one Rosenbrock step from y (in the KPP form, see
    _tableau), either the next step of the integration or a trial step while an event is
    bracketed; trial steps and retries after a rejection start from the same y and reuse
    f(y) and its Jacobian.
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
        # the reduced linear system (see _red_split) and its LU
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
            yout = ytry if locating else ynew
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
        nsteps += 1
        stats[0] += 1
        if locating:
            # ---- bracketing the earliest event of the step [0, h] ----
            stats[5] += 1
            n_it += 1
            if not ok:
                return STATUS_STEP_UNDERFLOW
            switching(ytry, sz, modes, nr, et, ei, ep, eq, gt)
            done = False
            # is any other element crossing before hev? then it becomes the target
            earlier = -1
            for e in range(ne):
                if e != first and _crossed(et[e], modes[e], g0[e], gt[e]):
                    earlier = e
            if earlier >= 0:
                first = earlier
                hi = hev
                for j in range(n):
                    ycross[j] = ytry[j]
                have_cross = True
                glo = g0[first]
                ghi = gt[first]
                lo = 0.0
                hev = hi * glo / (glo - ghi)
                side = 0
            else:
                gm = gt[first]
                if _crossed(et[first], modes[first], g0[first], gm):
                    hi = hev
                    ghi = gm
                    for j in range(n):
                        ycross[j] = ytry[j]
                    have_cross = True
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
                    done = True
                else:
                    hev = lo + (hi - lo) * glo / (glo - ghi)
                    if not (hev > lo and hev < hi):
                        hev = 0.5 * (lo + hi)
            if n_it >= 60:
                done = True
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
                _switch_mode(first, y, sz, modes, nr, et, ei, ep, eq)
                # restart cautiously after the discontinuity (and forget the controller history)
                hr = restart_fac * h
                if hi > hr:
                    hr = hi
                h = hr if hr > 1e-9 else 1e-9
                if h > dt * 0.25:
                    h = dt * 0.25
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
        first = -1
        thmin = 2.0
        for e in range(ne):
            if _crossed(et[e], modes[e], g0[e], g1[e]):
                th = g0[e] / (g0[e] - g1[e])
                if th < thmin:
                    thmin = th
                    first = e
        if first < 0:
            for i in range(na):
                y[act[i]] = ynew[act[i]]
            y[0] = ynew[0]
            y[1] = ynew[1]
            for e in range(ne):
                g0[e] = g1[e]
            have = False
            t += h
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
            rejected_last = False
            if use_pi:
                hacc = h
                erracc = en if en > 1e-2 else 1e-2
            if not last:
                h *= fac
            elif carry_prop:
                # the next interval starts from what the controller wanted before the step
                # was cut to the interval's end (or what the cut step itself suggests)
                hs = h * fac
                if h_prop > hs:
                    hs = h_prop
                hstate[0] = hs if hs < dt else dt
            else:
                # keep the suggestion for the next interval independent of how this one ended
                hs = h * fac
                if hs > hstate[0] * 4.0 and hstate[0] > 0.0:
                    hs = hstate[0] * 4.0
                hstate[0] = hs if hs < dt else dt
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


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _switch_mode(e, y, slope_z, modes, nr, etype, eiface, epar, eq0):
    """Switch element e to its next mode at an event."""
    t = etype[e]
    if t == CONTACT:
        modes[e] = 0 if modes[e] == 1 else 1
        return
    # FRICTION
    k = eiface[e]
    za, va, _, _ = _kin(y, nr, k, slope_z, 0.0)
    zb, vb, _, _ = _kin(y, nr, k + 1, slope_z, 0.0)
    c = za - zb
    q = eq0[e]
    if modes[e] == 0:
        f = epar[e, P_KB] * (c - y[q])
        modes[e] = 1 if f > 0 else -1
        # sit exactly on the slip surface
        y[q] = c - modes[e] * epar[e, P_R] / epar[e, P_KB]
    else:
        modes[e] = 0


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _outputs(k, y, modes, nr, et, ei, ep, use_tilt, gap_elem, gap_kind, seat_elem, n_iface,
             asp, out_gap_axial, out_gap_min, out_liftoff, out_contact_f, out_ring_z,
             out_iface):
    """Per-sample outputs from the state at the end of sample interval k."""
    ne = et.shape[0]
    ge = gap_elem
    kf = ei[ge]
    za, _, aa, _ = _kin(y, nr, kf, 0.0, 0.0)
    zb, _, ab, _ = _kin(y, nr, kf + 1, 0.0, 0.0)
    c = za - zb
    b = (aa - ab) if use_tilt else 0.0
    cf = 0.0
    if gap_kind == 0:
        h = ep[ge, P_H0] - c
        hm = h - ep[ge, P_RO] * abs(b)
        if _asperity(h, b, ep[ge, P_RO], ep[ge, P_RI], ep[ge, P_SIG], ep[ge, P_KE], asp):
            cf = asp[0]
    else:
        p = ep[ge, P_SIDE] * c + ep[ge, P_OFF]
        h = -p if p < 0.0 else 0.0
        hm = h
    out_gap_axial[k] = h
    out_gap_min[k] = hm
    out_contact_f[k] = cf
    if seat_elem >= 0:
        ks = ei[seat_elem]
        za, _, _, _ = _kin(y, nr, ks, 0.0, 0.0)
        zb, _, _, _ = _kin(y, nr, ks + 1, 0.0, 0.0)
        p = ep[seat_elem, P_SIDE] * (za - zb) + ep[seat_elem, P_OFF]
        out_liftoff[k] = -p if p < 0.0 else 0.0
    else:
        out_liftoff[k] = 0.0
    for i in range(nr):
        out_ring_z[k, i] = y[2 + i]
    for i in range(n_iface):
        out_iface[k, i] = False
    for e in range(ne):
        if et[e] == CONTACT and modes[e] == 1:
            out_iface[k, ei[e]] = True
    if gap_kind == 0 and cf > 0.0:
        out_iface[k, kf] = True


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _tilt_in_use(y, a_next, nr, eq0, etype):
    """True unless the rotor tilt (now and at the end of the interval) and every tilt state
    are exactly zero: then the tilt equations stay at rest and are left out."""
    if a_next != 0.0 or y[1] != 0.0:
        return True
    for i in range(2 * nr, 4 * nr):
        if y[2 + i] != 0.0:
            return True
    for e in range(etype.shape[0]):
        if etype[e] == GAS_FILM and y[eq0[e] + 1] != 0.0:
            return True
    return False


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _lin_margins_ok(y, yprev, sz, sa, dt, use_tilt, nr, et, ei, ep, eq, gap_elem, gap_kind,
                    l_gref, l_nom, ering):
    """The path's contact / friction modes (and no asperity contact) hold with a margin over
    the interval: the switching functions stay at least a quarter of their value at the
    linearisation point plus their rate times dt away from zero. A slipping friction element
    (whose switching function, the relative velocity in the slip direction, is zero there)
    must keep slipping at the start (yprev, the state at the start of the interval; y itself
    before the step) and at the end, with the end value at least its change over the
    interval: the velocity has not halved in one sample, so it did not pass through zero.
    Stuck friction: R - |f| must stay above twice the slider force error of the path's
    current error estimate (ering [m], the largest ring position error; at most a quarter
    of g_ref, the budget's), plus the rate term unless |f| is receding from R at both ends
    of the interval."""
    ne = et.shape[0]
    for e in range(ne):
        t = et[e]
        if t != CONTACT and t != FRICTION:
            continue
        k = ei[e]
        za, va, _, _ = _kin(y, nr, k, sz, 0.0)
        zb, vb, _, _ = _kin(y, nr, k + 1, sz, 0.0)
        c = za - zb
        cd = va - vb
        if t == CONTACT:
            p = ep[e, P_SIDE] * c + ep[e, P_OFF]
            if l_nom[e] == 0:
                p = -p
            if not (p >= 0.25 * abs(l_gref[e]) + abs(cd) * dt):  # (False for NaN)
                return False
        elif l_nom[e] == 0:
            kb = ep[e, P_KB]
            f = kb * (c - y[eq[e]])
            g = ep[e, P_R] - abs(f)
            need = min(0.25 * abs(l_gref[e]), 4.0 * kb * ering)
            zpa, vpa, _, _ = _kin(yprev, nr, k, sz, 0.0)
            zpb, vpb, _, _ = _kin(yprev, nr, k + 1, sz, 0.0)
            fp = kb * (zpa - zpb - yprev[eq[e]])
            if not (f * cd < 0.0 and fp * (vpa - vpb) < 0.0):
                need += kb * abs(cd) * dt  # not receding from the slip surface
            if not (g >= need and g >= 0.0):  # (False for NaN)
                return False
        else:
            _, vpa, _, _ = _kin(yprev, nr, k, sz, 0.0)
            _, vpb, _, _ = _kin(yprev, nr, k + 1, sz, 0.0)
            g = l_nom[e] * cd
            gp = l_nom[e] * (vpa - vpb)
            if not (gp > 0.0 and g > 0.0 and g >= abs(g - gp)):
                return False
    if gap_kind == 0:
        ge = gap_elem
        k = ei[ge]
        za, va, aa, wa = _kin(y, nr, k, sz, sa)
        zb, vb, ab, wb = _kin(y, nr, k + 1, sz, sa)
        h = ep[ge, P_H0] - (za - zb)
        hd = abs(va - vb)
        if use_tilt:
            h -= ep[ge, P_RO] * abs(aa - ab)
            hd += ep[ge, P_RO] * abs(wa - wb)
        clear = h - GT_X * ep[ge, P_SIG]
        if not (clear >= 0.25 * (l_gref[ge] - GT_X * ep[ge, P_SIG]) + hd * dt):
            return False
    return True


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _lin_in_trust(y, sz, nr, ei, gap_elem, tr):
    """Is the gap element's axial compression within tr[1] [m] of its value tr[0] at the
    linearisation point, and its rate within tr[2] [m/s]? (The region in which the fast
    path may evaluate its residual only every few samples; tr[1] = 0: nowhere.)"""
    k = ei[gap_elem]
    za, va, _, _ = _kin(y, nr, k, sz, 0.0)
    zb, vb, _, _ = _kin(y, nr, k + 1, sz, 0.0)
    return abs(za - zb - tr[0]) <= tr[1] and abs(va - vb) <= tr[2]


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _lin_sample(y, modes, dt, zk, ak, sz, sa, use_tilt, tilt, mdl, gap_elem, gap_kind, lin,
                linst, lws, stats):
    """One sample interval on the exact linear fast path, where that is valid (see
    advance_samples). Returns True if taken; otherwise y is unchanged and the caller
    integrates the interval nonlinearly. Inlined into the sample loop."""
    nr, mass, inertia, pfo, pmo, et, ei, ep, eq, etb, ty, tdy, tx0, tdx, tn = mdl
    l_on, l_act, l_na, l_nax, l_dec, l_phi, l_g0, l_g1, l_a, l_b0, l_b1, l_ga, l_gb, \
        l_phik, l_wk, l_tr, l_yref, l_uref, l_fref, l_cout, l_bud, l_wdc, l_gref, l_nom, \
        l_nl, l_nnl, c_et, c_ei, c_ep, c_eq, c_etb, c_nom, l_etilt, l_k, l_cst = lin
    flag, e_est, r_prev = linst
    fcn, jac, elem_f, elem_m, asp, ysave, xk, xn, _rbar, r_new, e_new = lws
    ne = et.shape[0]
    n = y.shape[0]
    nout = l_cout.shape[0]
    # ---------------- exact linear fast path ----------------
    lin_ok = l_on
    if lin_ok:
        for e in range(ne):
            if modes[e] != l_nom[e]:
                lin_ok = False
        if not lin_ok:
            flag[0] = 0
    m = l_nax if (l_dec and not tilt) else l_na
    ev_tilt = use_tilt and m > l_nax
    entering = lin_ok and (flag[0] == 0 or flag[1] != m)
    # on the path with fewer states (the tilt just came into use): keep their error estimate
    keep = flag[1] if (entering and flag[0] == 1 and flag[1] < m) else 0
    # samples on the path since its residual was last evaluated, and the interval to the next
    # evaluation (1, or l_k samples while the error estimate is well inside the budget)
    cnt = 0 if entering else flag[2]
    nxt = 1 if entering else flag[3]
    nxt_new = 1
    chk = False
    if entering:
        flag[0] = 0
        lin_ok = _lin_margins_ok(y, y, sz, sa, dt, ev_tilt, nr, et, ei, ep, eq, gap_elem,
                                 gap_kind, l_gref, l_nom, 0.0)
    stepped = False
    if lin_ok:
        for j in range(n):
            ysave[j] = y[j]
        du0 = y[0] - l_uref[0]
        du1 = y[1] - l_uref[1]
        dn0 = zk - l_uref[0]
        dn1 = ak - l_uref[1]
        for i in range(m):
            ua = np.uint64(l_act[i])
            xk[i] = y[ua] - l_yref[ua]
    # residuals (rows of the nonlinear elements only: the linear ones leave none): at the
    # start when entering (into r_prev), then after the step at its end (into r_new)
    for pss in range(2):
        if not lin_ok or (pss == 0 and not entering):
            continue
        if pss == 1:
            # the linear step (block diagonal when the tilt is decoupled)
            for i in range(m):
                jlo = 0
                jhi = m
                if l_dec:
                    jlo = 0 if i < l_nax else l_nax
                    jhi = l_nax if i < l_nax else m
                acc = (l_cst[i] + l_g0[i, 0] * du0 + l_g0[i, 1] * du1 + l_g1[i, 0] * dn0
                       + l_g1[i, 1] * dn1)
                # unsigned indices: no negative-index wraparound in the hot product
                ui = np.uint64(i)
                for jj in range(jhi - jlo):
                    uj = np.uint64(jlo + jj)
                    acc += l_phi[ui, uj] * xk[uj]
                xn[i] = acc
            for i in range(m):
                ua = np.uint64(l_act[i])
                y[ua] = l_yref[ua] + xn[i]
                xk[i] = xn[i]
            y[0] = zk
            y[1] = ak
            stepped = True
            ering = 0.0  # the error estimate's largest ring position error (act: rings first)
            for i in range(nr):
                ering = max(ering, abs(e_est[i]))
            if not _lin_margins_ok(y, ysave, sz, sa, dt, ev_tilt, nr, et, ei, ep, eq, gap_elem,
                                   gap_kind, l_gref, l_nom, ering):
                lin_ok = False
                continue
            cnt += 1
            chk = cnt >= nxt or not _lin_in_trust(y, sz, nr, ei, gap_elem, l_tr)
            if not chk:
                continue  # no residual evaluation at this sample
        # the residual's model: the chain with only its nonlinear elements (c_*)
        stats[8] += 1
        _eval_inl(y, sz, sa, c_nom, False, fcn, jac, nr, mass, inertia, pfo, pmo, c_et, c_ei,
                  c_ep, c_eq, c_etb, ty, tdy, tx0, tdx, tn, ev_tilt, elem_f, elem_m, asp)
        e0 = y[0] - l_uref[0]
        e1 = y[1] - l_uref[1]
        for ii in range(l_nnl):
            i = l_nl[ii]
            if i >= m:
                continue
            acc = (l_fref[i] + l_b0[i, 0] * e0 + l_b0[i, 1] * e1 + l_b1[i, 0] * sz
                   + l_b1[i, 1] * sa)
            for j in range(m):
                acc += l_a[i, j] * xk[j]
            rv = fcn[l_act[i]] - acc
            if pss == 0:
                r_prev[i] = rv
            else:
                r_new[i] = rv
        if pss == 0:
            # entering: the residual here, carried to its steady-state output error,
            # must be well inside the budget
            for o in range(nout):
                acc = 0.0
                for ii in range(l_nnl):
                    i = l_nl[ii]
                    if i < m:
                        acc += l_wdc[o, i] * r_prev[i]
                if not (abs(acc) <= 0.5 * l_bud[o]):
                    lin_ok = False
            for i in range(keep, m):
                e_est[i] = 0.0
        else:
            # over the c = cnt samples since the last evaluation (residual linear in
            # between): e[k+c] = Phi^c e[k] + Ga_c r[k] + Gb_c r[k+c] (see linear.py)
            # (the tilt block's error stays zero where no residual falls on it)
            c1 = cnt - 1
            me = m if (l_etilt or not l_dec) else (l_nax if l_nax < m else m)
            for i in range(me):
                jlo = 0
                jhi = m
                if l_dec:
                    jlo = 0 if i < l_nax else l_nax
                    jhi = l_nax if i < l_nax else m
                acc = 0.0
                for j in range(jlo, jhi):
                    acc += l_phik[c1, i, j] * e_est[j]
                for ii in range(l_nnl):
                    j = l_nl[ii]
                    if j < m:
                        acc += l_ga[c1, i, j] * r_prev[j] + l_gb[c1, i, j] * r_new[j]
                e_new[i] = acc
            for i in range(me, m):
                e_new[i] = 0.0
            # within the budget; and the next evaluation l_k samples on only inside the trust
            # region and while the error now, plus that of the residual held over them, plus
            # that of its last change repeated (scaled to l_k samples), is within half of it
            long_ok = l_k > 1 and _lin_in_trust(y, sz, nr, ei, gap_elem, l_tr)
            for o in range(nout):
                acc = 0.0
                for i in range(m):
                    acc += l_cout[o, i] * e_new[i]
                if not (abs(acc) <= l_bud[o]):
                    lin_ok = False
                if long_ok:
                    held = 0.0
                    chg = 0.0
                    for ii in range(l_nnl):
                        i = l_nl[ii]
                        if i < m:
                            held += l_wk[o, i] * r_new[i]
                            chg += l_wk[o, i] * (r_new[i] - r_prev[i])
                    if not (abs(acc) + abs(held) + abs(chg) * (l_k / cnt) <= 0.5 * l_bud[o]):
                        long_ok = False
            if long_ok:
                nxt_new = l_k
    if lin_ok:
        if chk:
            for i in range(m):
                e_est[i] = e_new[i]
            for ii in range(l_nnl):
                i = l_nl[ii]
                r_prev[i] = r_new[i]
            cnt = 0
            nxt = nxt_new
        flag[0] = 1
        flag[1] = m
        flag[2] = cnt
        flag[3] = nxt
        stats[4] += 1
    else:
        flag[0] = 0
        if stepped:
            # discard the linear step: the interval is integrated nonlinearly from y[k]
            for j in range(n):
                y[j] = ysave[j]
            stats[6] += 1
    return lin_ok


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _carve(buf, o, n):
    """buf[o:o + n] and the next offset."""
    return buf[o:o + n], o + n


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _carve_path(lf, li, ldims, ne, of, oi):
    """The arrays of the fast path at offsets (of, oi) of the packed buffers, in the order
    linear.LinearPath.pack lays them out (views, no copies)."""
    l_on, l_na, l_nax, l_dec, l_nnl, l_nout, n, nec, l_etilt, l_k = ldims
    lkk = l_k if l_k > 1 else 1
    o = of
    phif, o = _carve(lf, o, l_na * l_na)
    l_g0f, o = _carve(lf, o, l_na * 2)
    l_g1f, o = _carve(lf, o, l_na * 2)
    l_af, o = _carve(lf, o, l_na * l_na)
    l_b0f, o = _carve(lf, o, l_na * 2)
    l_b1f, o = _carve(lf, o, l_na * 2)
    l_gaf, o = _carve(lf, o, lkk * l_na * l_na)
    l_gbf, o = _carve(lf, o, lkk * l_na * l_na)
    l_phikf, o = _carve(lf, o, lkk * l_na * l_na)
    l_wkf, o = _carve(lf, o, l_nout * l_na)
    l_tr, o = _carve(lf, o, 3)
    l_yref, o = _carve(lf, o, n)
    l_uref, o = _carve(lf, o, 2)
    l_fref, o = _carve(lf, o, l_na)
    l_coutf, o = _carve(lf, o, l_nout * l_na)
    l_bud, o = _carve(lf, o, l_nout)
    l_wdcf, o = _carve(lf, o, l_nout * l_na)
    l_gref, o = _carve(lf, o, ne)
    c_epf, o = _carve(lf, o, nec * NPAR)
    l_cst, o = _carve(lf, o, l_na)
    o = oi
    l_act, o = _carve(li, o, l_na)
    l_nom, o = _carve(li, o, ne)
    l_nl, o = _carve(li, o, l_nnl)
    c_et, o = _carve(li, o, nec)
    c_ei, o = _carve(li, o, nec)
    c_eq, o = _carve(li, o, nec)
    c_etb, o = _carve(li, o, nec)
    c_nom, o = _carve(li, o, nec)
    return (l_on, l_act, l_na, l_nax, l_dec, phif.reshape((l_na, l_na)),
            l_g0f.reshape((l_na, 2)), l_g1f.reshape((l_na, 2)), l_af.reshape((l_na, l_na)),
            l_b0f.reshape((l_na, 2)), l_b1f.reshape((l_na, 2)),
            l_gaf.reshape((lkk, l_na, l_na)), l_gbf.reshape((lkk, l_na, l_na)),
            l_phikf.reshape((lkk, l_na, l_na)), l_wkf.reshape((l_nout, l_na)), l_tr,
            l_yref, l_uref, l_fref, l_coutf.reshape((l_nout, l_na)), l_bud,
            l_wdcf.reshape((l_nout, l_na)), l_gref, l_nom, l_nl, l_nnl, c_et, c_ei,
            c_epf.reshape((nec, NPAR)), c_eq, c_etb, c_nom, l_etilt, l_k, l_cst)


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _find_path(modes, ltab, ne):
    """The row of the path table whose modes are the current ones, or -1."""
    for p in range(ltab.shape[0]):
        same = True
        for e in range(ne):
            if ltab[p, 2 + e] != modes[e]:
                same = False
                break
        if same:
            return p
    return -1


@njit(cache=True, _nrt=False, error_model="numpy")
def advance_samples(y, modes, hstate, dt, z_in, a_in, atol, rtol, max_steps, stats, mf, mi,
                    mdims, use_tilt, ocfg, lf, li, ldims, ltab, lsf, lsi, tf, wf, wi, outs):
    """Advance the chain sample by sample: for each k the rotor face moves linearly from
    its current position y[0], y[1] to (z_in[k], a_in[k]) over dt [s]; outputs are written
    at the end of each interval. Returns (status, samples done).

    Each interval goes on the exact linear fast path where that is valid (_lin_sample),
    otherwise through the Rosenbrock integrator over the states in use (the tilt states only
    where the tilt is in use, see _tilt_in_use).

    The arrays come packed into a few flat buffers (twin.pack_model, twin.pack_tableau,
    twin.workspace and linear.LinearPath.pack lay them out in the order they are cut here):
    mf, mi the model (and the integrated state sets), mdims its sizes; lf, li, ldims the
    fast paths (linear.pack_paths: one per combination of friction modes), ltab their table
    (offsets and modes; the path of the current modes is used); lsf, lsi the fast path's
    state (error estimate and last residual; flag [on path, states in use, ...]); tf the
    Rosenbrock tableau; wf, wi work arrays (no state: every entry is written before it is
    read within a sample); ocfg: (gap element, gap kind, seat
    element, interfaces); outs: the output arrays. Compiled without the reference-counting
    runtime (module docstring): nothing in the loops counts references.
    """
    nr, ne, nt, nx, nax, nall, nsm = mdims
    o = 0
    mass, o = _carve(mf, o, nr)
    inertia, o = _carve(mf, o, nr)
    pfo, o = _carve(mf, o, nr)
    pmo, o = _carve(mf, o, nr)
    epf, o = _carve(mf, o, ne * NPAR)
    tyf, o = _carve(mf, o, nt * 3 * nx)
    tdyf, o = _carve(mf, o, nt * 3 * nx)
    tx0, o = _carve(mf, o, nt)
    tdx, o = _carve(mf, o, nt)
    ep = epf.reshape((ne, NPAR))
    ty = tyf.reshape((nt, 3, nx))
    tdy = tdyf.reshape((nt, 3, nx))
    o = 0
    et, o = _carve(mi, o, ne)
    ei, o = _carve(mi, o, ne)
    eq, o = _carve(mi, o, ne)
    etb, o = _carve(mi, o, ne)
    tn, o = _carve(mi, o, nt)
    act_ax, o = _carve(mi, o, nax)
    act_all, o = _carve(mi, o, nall)
    mdl = (nr, mass, inertia, pfo, pmo, et, ei, ep, eq, etb, ty, tdy, tx0, tdx, tn)
    gap_elem, gap_kind, seat_elem, n_iface = ocfg
    o0, o1, o2, o3, o4, o5 = outs
    l_on, l_na, l_nax, l_dec, l_nnl, l_nout, n, nec, l_etilt, l_k = ldims
    npath = ltab.shape[0]
    cur = _find_path(modes, ltab, ne)
    if cur < 0:
        cur = 0
    lin = _carve_path(lf, li, ldims, ne, ltab[cur, 0], ltab[cur, 1])
    e_est = lsf[0:n]
    r_prev = lsf[n:2 * n]
    linst = (lsi, e_est, r_prev)
    ns = nsm
    o = 0
    raf, o = _carve(tf, o, ns * ns)
    rcf, o = _carve(tf, o, ns * ns)
    rm, o = _carve(tf, o, ns)
    re, o = _carve(tf, o, ns)
    rg, o = _carve(tf, o, ns)
    rnf, o = _carve(tf, o, ns)
    ctl, o = _carve(tf, o, 3)
    elo = tf[o]
    tb = (ns, raf.reshape((ns, ns)), rcf.reshape((ns, ns)), rm, re, rg, rnf, elo, ctl)
    o = 0
    f0, o = _carve(wf, o, n)
    fcn, o = _carve(wf, o, n)
    work, o = _carve(wf, o, n)
    kstf, o = _carve(wf, o, ns * n)
    jacf, o = _carve(wf, o, n * n)
    luf, o = _carve(wf, o, n * n)
    dfdt, o = _carve(wf, o, n)
    ynew, o = _carve(wf, o, n)
    ytry, o = _carve(wf, o, n)
    ycross, o = _carve(wf, o, n)
    err, o = _carve(wf, o, n)
    g0, o = _carve(wf, o, ne)
    g1, o = _carve(wf, o, ne)
    gt, o = _carve(wf, o, ne)
    elem_f, o = _carve(wf, o, ne)
    elem_m, o = _carve(wf, o, ne)
    asp, o = _carve(wf, o, 6)
    asp2, o = _carve(wf, o, 6)
    ysave, o = _carve(wf, o, n)
    xk, o = _carve(wf, o, n)
    xn, o = _carve(wf, o, n)
    rbar, o = _carve(wf, o, n)
    r_new, o = _carve(wf, o, n)
    e_new, o = _carve(wf, o, n)
    fcn2, o = _carve(wf, o, n)
    jac2f, o = _carve(wf, o, n * n)
    ef2, o = _carve(wf, o, ne)
    em2, o = _carve(wf, o, ne)
    asp3, o = _carve(wf, o, 6)
    piv = wi
    wsv = (f0, fcn, work, kstf.reshape((ns, n)), jacf.reshape((n, n)), luf.reshape((n, n)),
           piv, dfdt, ynew, ytry, ycross, err, g0, g1, gt, elem_f, elem_m, asp)
    lws = (fcn2, jac2f.reshape((n, n)), ef2, em2, asp3, ysave, xk, xn,
           rbar, r_new, e_new)
    n = y.shape[0]
    nsmp = z_in.shape[0]
    for k in range(nsmp):
        if not np.isfinite(z_in[k]) or (use_tilt and not np.isfinite(a_in[k])):
            return STATUS_BAD_INPUT, 0
    for k in range(nsmp):
        ak = a_in[k] if use_tilt else 0.0
        zk = z_in[k]
        sz = (zk - y[0]) / dt
        sa = (ak - y[1]) / dt
        tilt = use_tilt and _tilt_in_use(y, ak, nr, eq, et)
        lin_ok = False
        if l_on and npath > 1 and _find_path(modes, ltab[cur:cur + 1], ne) < 0:
            # the modes changed (at an event of the last nonlinear sample): their own path
            p = _find_path(modes, ltab, ne)
            if p >= 0:
                cur = p
                lin = _carve_path(lf, li, ldims, ne, ltab[cur, 0], ltab[cur, 1])
                lsi[0] = 0  # entering it
        if l_on:
            lin_ok = _lin_sample(y, modes, dt, zk, ak, sz, sa, use_tilt, tilt, mdl, gap_elem,
                                 gap_kind, lin, linst, lws, stats)
        # ---------------- nonlinear integration ----------------
        if not lin_ok:
            if tilt:
                st = integrate_interval(y, modes, hstate, dt, sz, sa, atol, rtol, max_steps,
                                        stats, mdl, tilt, act_all, nall, wsv, tb)
            else:
                st = integrate_interval(y, modes, hstate, dt, sz, sa, atol, rtol, max_steps,
                                        stats, mdl, tilt, act_ax, nax, wsv, tb)
            stats[7] += 1
            if st != STATUS_OK:
                return st, k
            # pin the driven coordinates exactly on the samples (no round-off drift)
            y[0] = zk
            y[1] = ak
        for j in range(n):
            if not np.isfinite(y[j]):
                return STATUS_NONFINITE, k
        _outputs(k, y, modes, nr, et, ei, ep, use_tilt, gap_elem, gap_kind, seat_elem, n_iface,
                 asp2, o0, o1, o2, o3, o4, o5)
    return STATUS_OK, nsmp
