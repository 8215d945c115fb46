"""The film table: cubic Hermite rows in x = ln h, the one record both the film model
(``GasFilm.table()``) and the chain's engine tables (``chain.build_film_table``) use.

Light on purpose (numpy only): the chain imports it without loading the film solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .hermite import hermite_eval, hermite_eval_vec

__all__ = [
    "ENGINE_TABLE_NAMES",
    "KIND_LOG",
    "KIND_SCALED",
    "TABLE_NAMES",
    "FilmTable",
    "eval_row",
    "eval_table",
]

#: Quantities of ``GasFilm.table()`` (row order of ``values`` / ``slopes``) with their units;
#: ``TABLE_POWERS`` holds the power p of the gap used by the "scaled" row kind (q h^p varies
#: slowly with h).
TABLE_NAMES: tuple[str, ...] = (
    "force",  # F - F_inf [N] (the excess over the large-gap limit FilmTable.force_inf_n)
    "stiffness",  # K_s = -dF/dh [N/m]
    "damping",  # C0 [N s/m]
    "delta_k",  # K_inf - K_s [N/m]
    "k_inf",  # K_inf [N/m]
    "leakage",  # mass flow [kg/s]
    "tilt_stiffness",  # [N m/rad]
    "tilt_damping",  # [N m s/rad]
    "tilt_delta_k",  # tilt K_inf - K_s [N m/rad]
)
TABLE_POWERS: tuple[float, ...] = (0.0, 1.0, 3.0, 1.0, 1.0, -3.0, 1.0, 3.0, 1.0)

#: Quantities of the chain's engine table (``chain.build_film_table``), all ``KIND_LOG`` with
#: ``force_inf_n`` = 0: the opening force F_s [N], K_inf - K_s [N/m] and the Maxwell-Zener
#: relaxation time tau = C0 / (K_inf - K_s) [s], after the engine's passivity floor.
ENGINE_TABLE_NAMES: tuple[str, ...] = ("force", "delta_k", "tau")

#: Row kinds: ``KIND_LOG`` stores v = ln q (q > 0 on the whole grid), ``KIND_SCALED`` stores
#: v = q h^p (used when q changes sign or vanishes somewhere on the grid).
KIND_LOG = 0
KIND_SCALED = 1


@dataclass(frozen=True)
class FilmTable:
    """Cubic-Hermite tables in x = ln(h) on a uniform grid, for compiled evaluators.

    ``values[k, i]`` = v_k(x_i) and ``slopes[k, i]`` = dv_k/dx at x_i = x0 + i dx,
    i = 0 .. n-1 (x in ln m, h_min_m = e^x0 and h_max_m = e^x_{n-1} [m]), for the quantity
    q_k named ``names[k]``, with ``kinds[k]`` = ``KIND_LOG``: v = ln q, or ``KIND_SCALED``:
    v = q h^p, p = ``powers[k]``. The row named "force" holds q = F - F_inf, so
    F = ``force_inf_n`` + q [N]. Between nodes v is the C1 cubic Hermite interpolant
    (``hermite``); outside [x0, x_{n-1}] v is extended linearly in x with the end slope (so
    log rows extrapolate as power laws: the film force decays towards ``force_inf_n`` above
    ``h_max_m`` and grows as a power law below ``h_min_m``, where the asperity contact law is
    expected to take over). ``eval_row`` evaluates one row (numba-compilable), ``eval_table``
    a named quantity on arrays.

    Two tables are made of it: the film's (``GasFilm.table()``, rows ``TABLE_NAMES``) and the
    chain's engine table (``chain.build_film_table``, rows ``ENGINE_TABLE_NAMES``; the engine
    reads ``y``/``dy``, its names for ``values``/``slopes``). ``notes`` says where the table
    departs from the film law (the engine's passivity floor).
    """

    x0: float
    dx: float
    n: int
    h_min_m: float
    h_max_m: float
    force_inf_n: float
    values: np.ndarray = field(repr=False)
    slopes: np.ndarray = field(repr=False)
    kinds: np.ndarray = field(repr=False)
    powers: np.ndarray = field(repr=False)
    names: tuple[str, ...] = TABLE_NAMES
    notes: tuple[str, ...] = ()

    @property
    def y(self) -> np.ndarray:
        """``values`` (rows x nodes), by the engine's name."""
        return self.values

    @property
    def dy(self) -> np.ndarray:
        """``slopes`` (rows x nodes, d/d ln h), by the engine's name."""
        return self.slopes

    def row(self, name: str) -> int:
        """Row index of quantity ``name`` in ``values`` / ``slopes``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f"unknown table quantity {name!r}: one of {self.names}") from None


def eval_row(
    x0: float, dx: float, values, slopes, kind: int, power: float, h: float
) -> tuple[float, float]:
    """Quantity q and dq/dh at scalar gap h [m] of one table row (numba-compilable).

    ``values``/``slopes`` are the row's 1-D arrays, ``kind``/``power`` its entries of
    ``FilmTable.kinds``/``powers``. For the "force" row add ``force_inf_n`` to q.
    """
    x = math.log(h)
    v, dv = hermite_eval(x0, dx, values, slopes, x)
    if kind == KIND_LOG:
        q = math.exp(v)
        return q, q * dv / h
    sc = math.exp(-power * x)
    return v * sc, (dv - power * v) * sc / h


def eval_table(table: FilmTable, name: str, h_m):
    """Reference (numpy) evaluator: ``(q(h), dq/dh)`` of table quantity ``name`` at gaps ``h_m``.

    For ``"force"`` it returns the opening force itself, ``F = force_inf_n + q``, and dF/dh
    (negative where the film is stiff: K_s = -dF/dh). Other names return q in the units of
    the table's names (``TABLE_NAMES``, ``ENGINE_TABLE_NAMES``) and dq/dh [unit/m]. Scalars
    in, floats out; arrays in, arrays out.
    """
    k = table.row(name)
    h = np.asarray(h_m, dtype=float)
    if not (np.all(np.isfinite(h)) and np.all(h > 0.0)):
        raise ValueError("gaps must be finite and > 0 m")
    x = np.log(np.atleast_1d(h))
    v, dv = hermite_eval_vec(table.x0, table.dx, table.values[k], table.slopes[k], x)
    hh = np.exp(x)
    if int(table.kinds[k]) == KIND_LOG:
        q = np.exp(v)
        dq = q * dv / hh
    else:
        p = float(table.powers[k])
        sc = np.exp(-p * x)
        q = v * sc
        dq = (dv - p * v) * sc / hh
    if name == "force":
        q = table.force_inf_n + q
    if h.ndim == 0:
        return float(q[0]), float(dq[0])
    return q.reshape(h.shape), dq.reshape(h.shape)
