"""How the compiled loop's flat buffers are laid out: the one definition of every packing
order. The packers here (pack_model, pack_tableau, workspace, pack_path / pack_paths) build
the buffers from the tables below; the engine's cutters
(:mod:`seal_monitor.physics.engine.carve`) cut them in the same order. Change an order here
and in the cutter together (the packers check each part's size against its table entry).

Each table lists (part, size) in buffer order; a size is a function of the buffer's
dimensions (a dict: for the model nr rings, ne elements, nt film tables of nx columns, nax /
nall integrated states without / with tilt; for the tableau ns stages; for the workspace n
states, ne elements, ns stages; for a fast path na states in use, lkk recursion depth,
nout outputs, n states, ne elements, nec nonlinear elements, nnl residual rows).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from . import engine as E
from .chain import CompiledChain

if TYPE_CHECKING:
    from .linear import LinearPath


class Part(NamedTuple):
    """One part of a flat buffer: its name and its length as a function of the dims."""

    name: str
    size: Callable[[Mapping[str, int]], int]


#: The model's float buffer (CompiledChain fields; epar (ne, NPAR), tab_y / tab_dy
#: (nt, 3, nx) flattened in C order).
MODEL_FLOAT = (
    Part("mass", lambda d: d["nr"]),
    Part("inertia", lambda d: d["nr"]),
    Part("p_force", lambda d: d["nr"]),
    Part("p_moment", lambda d: d["nr"]),
    Part("epar", lambda d: d["ne"] * E.NPAR),
    Part("tab_y", lambda d: d["nt"] * 3 * d["nx"]),
    Part("tab_dy", lambda d: d["nt"] * 3 * d["nx"]),
    Part("tab_x0", lambda d: d["nt"]),
    Part("tab_dx", lambda d: d["nt"]),
)
#: The model's int buffer (CompiledChain fields, then the integrated state sets).
MODEL_INT = (
    Part("etype", lambda d: d["ne"]),
    Part("eiface", lambda d: d["ne"]),
    Part("eq0", lambda d: d["ne"]),
    Part("etab", lambda d: d["ne"]),
    Part("tab_n", lambda d: d["nt"]),
    Part("act_ax", lambda d: d["nax"]),
    Part("act_all", lambda d: d["nall"]),
)
#: The Rosenbrock tableau (engine.rosenbrock.Tableau fields) and the controller settings.
TABLEAU = (
    Part("a", lambda d: d["ns"] * d["ns"]),
    Part("c", lambda d: d["ns"] * d["ns"]),
    Part("m", lambda d: d["ns"]),
    Part("e", lambda d: d["ns"]),
    Part("gamma", lambda d: d["ns"]),
    Part("new_f", lambda d: d["ns"]),
    Part("ctl", lambda d: 3),
    Part("order", lambda d: 1),
)


def _n(d: Mapping[str, int]) -> int:
    return d["n"]


def _ne(d: Mapping[str, int]) -> int:
    return d["ne"]


def _n_n(d: Mapping[str, int]) -> int:
    return d["n"] * d["n"]


def _six(d: Mapping[str, int]) -> int:
    return 6


#: The float work buffer: the stepper's arrays, the outputs' scratch, the fast path's.
WORKSPACE = (
    Part("f0", _n), Part("fcn", _n), Part("work", _n), Part("kst", lambda d: d["ns"] * d["n"]),
    Part("jac", _n_n), Part("lu", _n_n), Part("dfdt", _n), Part("ynew", _n), Part("ytry", _n),
    Part("ycross", _n), Part("err", _n), Part("g0", _ne), Part("g1", _ne), Part("gt", _ne),
    Part("elem_f", _ne), Part("elem_m", _ne), Part("asp", _six), Part("asp2", _six),
    Part("ysave", _n), Part("xk", _n), Part("xn", _n), Part("rbar", _n), Part("r_new", _n),
    Part("e_new", _n), Part("fcn2", _n), Part("jac2", _n_n), Part("ef2", _ne),
    Part("em2", _ne), Part("asp3", _six),
)
#: The int work buffer: the LU's pivots.
WORKSPACE_INT = (Part("piv", _n),)


def _na(d: Mapping[str, int]) -> int:
    return d["na"]


def _na2(d: Mapping[str, int]) -> int:
    return d["na"] * 2


def _na_na(d: Mapping[str, int]) -> int:
    return d["na"] * d["na"]


def _k_na_na(d: Mapping[str, int]) -> int:
    return d["lkk"] * d["na"] * d["na"]


def _out_na(d: Mapping[str, int]) -> int:
    return d["nout"] * d["na"]


def _nec(d: Mapping[str, int]) -> int:
    return d["nec"]


#: A fast path's float buffer (linear.LinearPath fields; c_epar: the rows of the residual
#: model's nonlinear elements).
PATH_FLOAT = (
    Part("phi", _na_na), Part("g0", _na2), Part("g1", _na2), Part("a", _na_na),
    Part("b0", _na2), Part("b1", _na2), Part("gam_a", _k_na_na), Part("gam_b", _k_na_na),
    Part("phi_k", _k_na_na), Part("w_k", _out_na), Part("trust", lambda d: 3),
    Part("y_ref", lambda d: d["n"]), Part("u_ref", lambda d: 2), Part("f_ref", _na),
    Part("c_out", _out_na), Part("budget", lambda d: d["nout"]), Part("w_dc", _out_na),
    Part("g_ref", lambda d: d["ne"]), Part("c_epar", lambda d: d["nec"] * E.NPAR),
    Part("cst", _na),
)
#: A fast path's int buffer (c_*: the residual model's nonlinear elements).
PATH_INT = (
    Part("act", _na), Part("modes_ref", lambda d: d["ne"]),
    Part("nl_rows", lambda d: d["nnl"]), Part("c_etype", _nec), Part("c_eiface", _nec),
    Part("c_eq0", _nec), Part("c_etab", _nec), Part("c_modes", _nec),
)


def _pack(parts: tuple[Part, ...], src: Mapping[str, np.ndarray], dims: Mapping[str, int]
          ) -> np.ndarray:
    """The parts of src, flattened, one after the other in the table's order (each checked
    against its size)."""
    arrays = []
    for p in parts:
        a = np.ravel(src[p.name])
        if a.size != p.size(dims):
            raise ValueError(f"layout: {p.name} has {a.size} entries, expected {p.size(dims)}")
        arrays.append(a)
    return np.concatenate(arrays)


def size_of(parts: tuple[Part, ...], dims: Mapping[str, int]) -> int:
    """Length of a buffer laid out by `parts` for the given dims."""
    return sum(p.size(dims) for p in parts)


def pack_model(cc: CompiledChain, act_ax: np.ndarray, act_all: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, tuple]:
    """The model arrays in two flat buffers (float: MODEL_FLOAT, int: MODEL_INT) and their
    sizes (nr, ne, nt, nx, nax, nall), as engine.advance_samples cuts them (fewer arrays
    make the compiled call cheaper)."""
    nt, _, nx = cc.tab_y.shape
    dims = {"nr": cc.n_rings, "ne": len(cc.etype), "nt": nt, "nx": nx, "nax": act_ax.size,
            "nall": act_all.size}
    src = {p.name: getattr(cc, p.name) for p in MODEL_FLOAT + MODEL_INT[:5]}
    src.update(act_ax=act_ax, act_all=act_all)
    mf = _pack(MODEL_FLOAT, src, dims)
    mi = _pack(MODEL_INT, src, dims).astype(np.int64)
    return mf, mi, (cc.n_rings, len(cc.etype), nt, nx, act_ax.size, act_all.size)


def pack_tableau(method: str, ctl: np.ndarray) -> tuple[np.ndarray, int]:
    """A Rosenbrock tableau (engine.METHODS[method]) and the controller settings ctl (3) as
    one buffer (TABLEAU); returns (buffer, stages)."""
    tb = E.METHODS[method]
    ns, ra, rc, rm, re, rg, rnf, elo = tb
    src = {"a": ra, "c": rc, "m": rm, "e": re, "gamma": rg, "new_f": rnf.astype(float),
           "ctl": np.asarray(ctl, float)[:3], "order": np.array([elo])}
    return _pack(TABLEAU, src, {"ns": ns}), ns


def workspace(n: int, ne: int) -> tuple[np.ndarray, np.ndarray]:
    """Work buffers of the compiled loop for n states and ne elements (WORKSPACE,
    WORKSPACE_INT; sized for the longest tableau, engine.S_MAX stages). Allocated once per
    twin; they carry no state: every entry is written before it is read within a sample."""
    dims = {"n": n, "ne": ne, "ns": E.S_MAX}
    return (np.zeros(size_of(WORKSPACE, dims)),
            np.zeros(size_of(WORKSPACE_INT, dims), dtype=np.int64))


def pack_path(p: LinearPath) -> tuple[np.ndarray, np.ndarray, tuple]:
    """A fast path's (float buffer PATH_FLOAT, int buffer PATH_INT, sizes) as
    engine.advance_samples cuts them; sizes = (on, na, n_axial, decoupled, residual rows,
    outputs, states, nonlinear elements, error estimate needs the tilt, check_every)."""
    na = int(p.act.size)
    # the residual's model: the chain with only its nonlinear elements, compacted
    nle = np.nonzero(p.et_nl >= 0)[0]
    cc = p.cc
    src = {name: getattr(p, name) for name in (
        "phi", "g0", "g1", "a", "b0", "b1", "gam_a", "gam_b", "phi_k", "w_k", "trust",
        "y_ref", "u_ref", "f_ref", "c_out", "budget", "w_dc", "g_ref", "cst", "act",
        "modes_ref", "nl_rows")}
    src.update(c_epar=cc.epar[nle], c_etype=cc.etype[nle], c_eiface=cc.eiface[nle],
               c_eq0=cc.eq0[nle], c_etab=cc.etab[nle], c_modes=p.modes_ref[nle])
    dims = {"na": na, "lkk": max(int(p.check_every), 1), "nout": int(p.c_out.shape[0]),
            "n": int(p.y_ref.size), "ne": len(p.modes_ref), "nec": int(nle.size),
            "nnl": int(p.nl_rows.size)}
    lf = _pack(PATH_FLOAT, src, dims)
    li = _pack(PATH_INT, src, dims).astype(np.int64)
    # the error estimate needs the tilt states only where residual rows fall there
    e_tilt = bool(np.any(p.nl_rows >= p.n_axial)) or not p.decoupled
    sizes = (bool(p.on), na, int(p.n_axial), bool(p.decoupled), int(p.nl_rows.size),
             int(p.c_out.shape[0]), int(p.y_ref.size), int(nle.size), e_tilt,
             int(p.check_every))
    return lf, li, sizes


def pack_paths(paths: list[LinearPath]) -> tuple[np.ndarray, np.ndarray, tuple, np.ndarray]:
    """Several paths for the compiled loop: their float and int buffers (pack_path) one after
    the other, the sizes (the same for all: only paths with the first one's sizes are kept),
    and a table with a row per path: its float offset, its int offset, its modes."""
    packed = [(p, pack_path(p)) for p in paths]
    dims = packed[0][1][2]
    kept = [p for p, pt in packed if pt[2] == dims]
    parts = [pt for _, pt in packed if pt[2] == dims]
    ne = len(paths[0].modes_ref)
    table = np.zeros((len(parts), 2 + ne), dtype=np.int64)
    of = oi = 0
    for r, (pt, p) in enumerate(zip(parts, kept, strict=True)):
        table[r, 0], table[r, 1] = of, oi
        table[r, 2:] = p.modes_ref
        of += pt[0].size
        oi += pt[1].size
    return (np.concatenate([pt[0] for pt in parts]), np.concatenate([pt[1] for pt in parts]),
            dims, table)
