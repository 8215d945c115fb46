"""The compiled cutters (engine/carve.py) cut every flat buffer exactly as physics/layout.py
lays it out: each buffer is filled with its own indices, so the first entry of every view the
cutter returns is the offset at which it starts, which must be the offset layout.py's table
gives the part."""

from __future__ import annotations

import numpy as np
from numba import njit

import physics_models as pm
from seal_monitor.physics import layout as L
from seal_monitor.physics.chain import compile_chain
from seal_monitor.physics.engine.carve import (
    carve_model,
    carve_path,
    carve_tableau,
    carve_workspace,
)
from seal_monitor.physics.equilibrium import static_equilibrium
from seal_monitor.physics.linear import active_states, build_linear_paths


def _offsets(parts, dims) -> dict[str, int]:
    out, o = {}, 0
    for p in parts:
        out[p.name] = o
        o += p.size(dims)
    return out


@njit
def _model_starts(mf, mi, mdims):
    mdl, act_ax, act_all = carve_model(mf, mi, mdims)
    fl = (mdl[1].ravel()[0], mdl[2].ravel()[0], mdl[3].ravel()[0], mdl[4].ravel()[0],
          mdl[7].ravel()[0], mdl[10].ravel()[0], mdl[11].ravel()[0], mdl[12].ravel()[0],
          mdl[13].ravel()[0])
    it = (mdl[5][0], mdl[6][0], mdl[8][0], mdl[9][0], mdl[14][0], act_ax[0], act_all[0])
    return fl, it


@njit
def _tableau_starts(tf, ns):
    tb = carve_tableau(tf, ns)
    return (tb[1].ravel()[0], tb[2].ravel()[0], tb[3][0], tb[4][0], tb[5][0], tb[6][0],
            tb[8][0], tb[7])


@njit
def _workspace_starts(wf, wi, n, ne, ns):
    wsv, lws, asp2 = carve_workspace(wf, wi, n, ne, ns)
    return (wsv[0][0], wsv[1][0], wsv[2][0], wsv[3].ravel()[0], wsv[4].ravel()[0],
            wsv[5].ravel()[0], wsv[7][0], wsv[8][0], wsv[9][0], wsv[10][0], wsv[11][0],
            wsv[12][0], wsv[13][0], wsv[14][0], wsv[15][0], wsv[16][0], wsv[17][0], asp2[0],
            lws[5][0], lws[6][0], lws[7][0], lws[8][0], lws[9][0], lws[10][0], lws[0][0],
            lws[1].ravel()[0], lws[2][0], lws[3][0], lws[4][0])


@njit
def _path_starts(lf, li, ldims, ne):
    p = carve_path(lf, li, ldims, ne, 0, 0)
    fl = (p[5].ravel()[0], p[6].ravel()[0], p[7].ravel()[0], p[8].ravel()[0],
          p[9].ravel()[0], p[10].ravel()[0], p[11].ravel()[0], p[12].ravel()[0],
          p[13].ravel()[0], p[14].ravel()[0], p[15][0], p[16][0], p[17][0], p[18][0],
          p[19].ravel()[0], p[20][0], p[21].ravel()[0], p[22][0], p[28].ravel()[0], p[34][0])
    it = (p[1][0], p[23][0], p[24][0] if p[24].size else -1, p[26][0], p[27][0], p[29][0],
          p[30][0], p[31][0])
    return fl, it


def _cc():
    return compile_chain(pm.three_mass())


def test_model_and_tableau_are_cut_in_the_layout_order() -> None:
    cc = _cc()
    ax, al = active_states(cc, True)
    mf, mi, dims = L.pack_model(cc, ax, al)
    nt, _, nx = cc.tab_y.shape
    d = {"nr": dims[0], "ne": dims[1], "nt": nt, "nx": nx, "nax": dims[4], "nall": dims[5]}
    fl, it = _model_starts(np.arange(mf.size, dtype=float), np.arange(mi.size), (*dims, 6))
    assert list(fl) == list(_offsets(L.MODEL_FLOAT, d).values())
    assert list(it) == list(_offsets(L.MODEL_INT, d).values())
    tf, ns = L.pack_tableau("rodas4", np.array([1.0, 0.0, 1.0]))
    got = _tableau_starts(np.arange(tf.size, dtype=float), ns)
    assert list(got) == list(_offsets(L.TABLEAU, {"ns": ns}).values())


def test_workspace_is_cut_in_the_layout_order() -> None:
    cc = _cc()
    n, ne = cc.n_state, len(cc.etype)
    wf, wi = L.workspace(n, ne)
    got = _workspace_starts(np.arange(wf.size, dtype=float), wi, n, ne, 6)
    want = _offsets(L.WORKSPACE, {"n": n, "ne": ne, "ns": 6})
    order = ["f0", "fcn", "work", "kst", "jac", "lu", "dfdt", "ynew", "ytry", "ycross", "err",
             "g0", "g1", "gt", "elem_f", "elem_m", "asp", "asp2", "ysave", "xk", "xn", "rbar",
             "r_new", "e_new", "fcn2", "jac2", "ef2", "em2", "asp3"]
    assert list(got) == [want[k] for k in order]


def test_fast_path_is_cut_in_the_layout_order() -> None:
    cc = _cc()
    y, modes = static_equilibrium(cc, 0.0, 0.0, True)
    paths = build_linear_paths(cc, y, modes, True, 5e-5, 1e-9, 4)
    p = paths[0]
    lf, li, ldims = L.pack_path(p)
    fl, it = _path_starts(np.arange(lf.size, dtype=float), np.arange(li.size), ldims,
                          len(cc.etype))
    nle = int(np.count_nonzero(p.et_nl >= 0))
    d = {"na": p.act.size, "lkk": max(p.check_every, 1), "nout": p.c_out.shape[0],
         "n": p.y_ref.size, "ne": len(cc.etype), "nec": nle, "nnl": p.nl_rows.size}
    assert list(fl) == list(_offsets(L.PATH_FLOAT, d).values())
    want = _offsets(L.PATH_INT, d)
    if p.nl_rows.size == 0:
        want["nl_rows"] = -1
    assert list(it) == list(want.values())
