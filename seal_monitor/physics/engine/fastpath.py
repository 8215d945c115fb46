"""The exact linear fast path's step (compiled): one sample interval on the exact
discretisation of the linearised chain where that is valid (see :mod:`seal_monitor.physics.linear`
for the paths, :func:`_lin_sample` for the checks made every sample)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .codes import CONTACT, FRICTION, GT_X, P_H0, P_KB, P_OFF, P_R, P_RO, P_SIDE, P_SIG
from .rhs import _eval_inl, _kin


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
