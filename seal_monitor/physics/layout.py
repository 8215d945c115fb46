"""How the compiled chain and the Rosenbrock tableau are laid out in the flat buffers the
compiled loop cuts (one place for the packing order)."""

from __future__ import annotations

import numpy as np

from . import engine as E
from .chain import CompiledChain


def pack_model(cc: CompiledChain, act_ax: np.ndarray, act_all: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, tuple]:
    """The model arrays in two flat buffers (float, int) and their sizes, in the order
    engine.advance_samples cuts them (fewer arrays make the compiled call cheaper)."""
    nt, _, nx = cc.tab_y.shape
    mf = np.concatenate([cc.mass, cc.inertia, cc.p_force, cc.p_moment, cc.epar.ravel(),
                         cc.tab_y.ravel(), cc.tab_dy.ravel(), cc.tab_x0, cc.tab_dx])
    mi = np.concatenate([cc.etype, cc.eiface, cc.eq0, cc.etab, cc.tab_n, act_ax,
                         act_all]).astype(np.int64)
    return mf, mi, (cc.n_rings, len(cc.etype), nt, nx, act_ax.size, act_all.size)


def pack_tableau(method: str, ctl: np.ndarray) -> tuple[np.ndarray, int]:
    """A Rosenbrock tableau (engine.METHODS) and the controller settings as one buffer."""
    ns, ra, rc, rm, re, rg, rnf, elo = E.METHODS[method]
    tf = np.concatenate([ra.ravel(), rc.ravel(), rm, re, rg, rnf.astype(float),
                         np.asarray(ctl, float)[:3], [elo]])
    return tf, ns


def workspace(n: int, ne: int) -> tuple[np.ndarray, np.ndarray]:
    """Work buffers of the compiled loop (allocated once per twin; they carry no state:
    every entry is written before it is read within a sample)."""
    nf = (3 * n + E.S_MAX * n + 2 * n * n + 5 * n + 5 * ne + 12 + 7 * n + n * n + 2 * ne
          + 6)
    return np.zeros(nf), np.zeros(n, dtype=np.int64)
