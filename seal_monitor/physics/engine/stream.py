"""The sample loop (compiled): :func:`advance_samples` advances the chain sample by sample,
each interval on the exact linear fast path (:mod:`.fastpath`) where that is valid and
otherwise with the Rosenbrock stepper (:mod:`.rosenbrock`), and writes the per-sample
outputs. Called by :class:`seal_monitor.twin.stream.StreamingTwin`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .carve import carve_model, carve_path, carve_tableau, carve_workspace
from .codes import (
    CONTACT,
    GAS_FILM,
    P_H0,
    P_KE,
    P_OFF,
    P_RI,
    P_RO,
    P_SIDE,
    P_SIG,
    STATUS_BAD_INPUT,
    STATUS_NONFINITE,
    STATUS_OK,
)
from .fastpath import _find_path, _lin_sample
from .rhs import _asperity, _kin
from .rosenbrock import integrate_interval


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



@njit(cache=True, _nrt=False, error_model="numpy")
def advance_samples(y, modes, hstate, dt, z_in, a_in, atol, rtol, max_steps, stats, mf, mi,
                    mdims, use_tilt, ocfg, lf, li, ldims, ltab, lsf, lsi, tf, wf, wi, outs):
    """Advance the chain sample by sample: for each k the rotor face moves linearly from
    its current position y[0], y[1] to (z_in[k], a_in[k]) over dt [s]; outputs are written
    at the end of each interval. Returns (status, samples done).

    Each interval goes on the exact linear fast path where that is valid (_lin_sample),
    otherwise through the Rosenbrock integrator over the states in use (the tilt states only
    where the tilt is in use, see _tilt_in_use).

    The arrays come packed into a few flat buffers, laid out by
    :mod:`seal_monitor.physics.layout` (the one definition of their order) and cut by
    :mod:`.carve`: mf, mi the model (and the integrated state sets), mdims its sizes and the
    tableau's stages (layout.pack_model); lf, li, ldims the fast paths (layout.pack_paths:
    one per combination of friction modes), ltab their table (offsets and modes; the path of
    the current modes is used); lsf, lsi the fast path's state (error estimate and last
    residual; flag [on path, states in use, ...]); tf the Rosenbrock tableau
    (layout.pack_tableau); wf, wi work arrays (layout.workspace; no state: every entry is
    written before it is read within a sample); ocfg: (gap element, gap kind, seat
    element, interfaces); outs: the output arrays. Compiled without the reference-counting
    runtime (engine package docstring): nothing in the loops counts references.
    """
    nr, ne, nt, nx, nax, nall, nsm = mdims
    mdl, act_ax, act_all = carve_model(mf, mi, mdims)
    et = mdl[5]
    ei = mdl[6]
    ep = mdl[7]
    eq = mdl[8]
    gap_elem, gap_kind, seat_elem, n_iface = ocfg
    o0, o1, o2, o3, o4, o5 = outs
    l_on, l_na, l_nax, l_dec, l_nnl, l_nout, n, nec, l_etilt, l_k = ldims
    npath = ltab.shape[0]
    cur = _find_path(modes, ltab, ne)
    if cur < 0:
        cur = 0
    lin = carve_path(lf, li, ldims, ne, ltab[cur, 0], ltab[cur, 1])
    e_est = lsf[0:n]
    r_prev = lsf[n:2 * n]
    linst = (lsi, e_est, r_prev)
    tb = carve_tableau(tf, nsm)
    wsv, lws, asp2 = carve_workspace(wf, wi, n, ne, nsm)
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
                lin = carve_path(lf, li, ldims, ne, ltab[cur, 0], ltab[cur, 1])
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
