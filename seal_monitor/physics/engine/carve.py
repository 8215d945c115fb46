"""The cutters (compiled): views of the flat buffers the compiled loop receives. The order
and sizes of every buffer are defined in :mod:`seal_monitor.physics.layout` (MODEL_FLOAT,
MODEL_INT, TABLEAU, WORKSPACE, PATH_FLOAT, PATH_INT), which packs them; each cutter here cuts
in exactly that order (the packers check the sizes; the engine tests check the result).
"""

from __future__ import annotations

from numba import njit

from .codes import NPAR


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _carve(buf, o, n):
    """buf[o:o + n] and the next offset."""
    return buf[o:o + n], o + n


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def carve_path(lf, li, ldims, ne, of, oi):
    """The arrays of the fast path at offsets (of, oi) of the packed buffers, in the order of
    layout.PATH_FLOAT and layout.PATH_INT (views, no copies)."""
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
def carve_model(mf, mi, mdims):
    """The model arrays (views of mf, mi in the order of layout.MODEL_FLOAT and
    layout.MODEL_INT; mdims = layout.pack_model's sizes and the tableau's stages):
    (mdl, act_ax, act_all) with mdl = (nr, mass, inertia, p_force, p_moment, etype, eiface,
    epar, eq0, etab, tab_y, tab_dy, tab_x0, tab_dx, tab_n)."""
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
    return mdl, act_ax, act_all


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def carve_tableau(tf, ns):
    """The Rosenbrock tableau of ns stages and the controller settings (views of tf in the
    order of layout.TABLEAU): (ns, A, C, M, E, gamma, new_f, order, ctl)."""
    o = 0
    raf, o = _carve(tf, o, ns * ns)
    rcf, o = _carve(tf, o, ns * ns)
    rm, o = _carve(tf, o, ns)
    re, o = _carve(tf, o, ns)
    rg, o = _carve(tf, o, ns)
    rnf, o = _carve(tf, o, ns)
    ctl, o = _carve(tf, o, 3)
    elo = tf[o]
    return (ns, raf.reshape((ns, ns)), rcf.reshape((ns, ns)), rm, re, rg, rnf, elo, ctl)


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def carve_workspace(wf, wi, n, ne, ns):
    """The work arrays (views of wf, wi in the order of layout.WORKSPACE) for n states, ne
    elements and ns stages: (wsv, the stepper's; lws, the fast path's; asp2, the outputs'
    asperity scratch)."""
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
    return wsv, lws, asp2
