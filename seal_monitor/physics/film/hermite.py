"""Cubic Hermite interpolation on a uniform grid: the one interpolator of the film tables.

A table row holds values v_i and slopes dv/dx at x_i = x0 + i dx, i = 0 .. n-1. Between two
nodes, with t = (x - x_i) / dx in [0, 1], the interpolant is the C1 cubic

    v(t) = h00(t) v_i + h10(t) dx v'_i + h01(t) v_{i+1} + h11(t) dx v'_{i+1},
    h00 = 2t^3 - 3t^2 + 1, h10 = t^3 - 2t^2 + t, h01 = 3t^2 - 2t^3 = 1 - h00, h11 = t^3 - t^2.

Three forms, one formula:

* ``hermite_eval``: scalar x, plain Python on floats and 1-D arrays, so ``numba.njit`` compiles
  it as is; beyond the end nodes v continues linearly with the end slope.
* ``hermite_eval_vec``: the same formula vectorised over x (numpy), with the same linear
  extrapolation; rows may be stacked on leading axes of ``values``/``slopes``. (Its sum is
  grouped ``(a + b) + c`` where ``hermite_eval`` adds ``a + (b + c)``: the two agree to
  rounding, and each keeps the grouping its callers' numbers were made with.)
* ``hermite_eval_engine``: vectorised, inside the grid only, summed in the order the compiled
  engine sums it (``engine._film3``: ``v_i + h01 (v_{i+1} - v_i) + h10 dx v'_i + ...``).
  Why a second summation order: the engine's film tables are built from the film's tables by
  evaluating them between the nodes (``chain.engine_film_rows``) and checked there against the
  engine's own evaluation; the engine order reproduces ``engine._film3`` bit for bit, and
  summing in the film order changes 26-41 % of the refined table entries in the last bits
  (measured on the N370 and Type 28SC presets). The engine's tables are kept bit for bit
  (issue 12), so both orders stay, here, side by side.

x is whatever the table is uniform in (ln h [ln m] for the film tables); dv/dx is returned in
the row's unit per unit of x.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["hermite_eval", "hermite_eval_engine", "hermite_eval_vec"]


def hermite_eval(x0: float, dx: float, values, slopes, x: float) -> tuple[float, float]:
    """Cubic Hermite value v and dv/dx at scalar x of one table row (numba-compilable).

    ``values``/``slopes``: the row's node values and d/dx at x0 + i dx (1-D arrays). Plain
    Python on scalars and 1-D arrays only (``numba.njit(hermite_eval)`` works as is). Linear
    extrapolation outside the grid.
    """
    n = values.shape[0]
    xe = x0 + (n - 1) * dx
    if x <= x0:
        return values[0] + slopes[0] * (x - x0), slopes[0]
    if x >= xe:
        return values[n - 1] + slopes[n - 1] * (x - xe), slopes[n - 1]
    t = (x - x0) / dx
    i = int(math.floor(t))
    if i > n - 2:
        i = n - 2
    t = t - i
    v0 = values[i]
    v1 = values[i + 1]
    d0 = slopes[i] * dx
    d1 = slopes[i + 1] * dx
    t2 = t * t
    t3 = t2 * t
    v = (2.0 * t3 - 3.0 * t2 + 1.0) * v0 + (t3 - 2.0 * t2 + t) * d0
    v += (3.0 * t2 - 2.0 * t3) * v1 + (t3 - t2) * d1
    dv = (6.0 * t2 - 6.0 * t) * (v0 - v1) + (3.0 * t2 - 4.0 * t + 1.0) * d0
    dv += (3.0 * t2 - 2.0 * t) * d1
    return v, dv / dx


def _locate(x0: float, dx: float, n: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval index i in 0 .. n-2 and local coordinate t in [0, 1] of each x."""
    u = (x - x0) / dx
    i = np.clip(np.floor(u).astype(np.int64), 0, n - 2)
    return i, np.clip(u - i, 0.0, 1.0)


def hermite_eval_vec(
    x0: float, dx: float, values: np.ndarray, slopes: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite value v and dv/dx at the points x (array) of the rows ``values``.

    ``values``/``slopes`` have the nodes on their last axis (one row, or rows stacked on
    leading axes; x 1-D then); the result has the rows' leading shape followed by x's. The
    formula of ``hermite_eval``, linear with the end slope beyond the end nodes.
    """
    n = values.shape[-1]
    i, t = _locate(x0, dx, n, x)
    v0, v1 = values[..., i], values[..., i + 1]
    d0, d1 = slopes[..., i] * dx, slopes[..., i + 1] * dx
    t2 = t * t
    t3 = t2 * t
    v = (2.0 * t3 - 3.0 * t2 + 1.0) * v0 + (t3 - 2.0 * t2 + t) * d0
    v = v + (3.0 * t2 - 2.0 * t3) * v1 + (t3 - t2) * d1
    dv = (6.0 * t2 - 6.0 * t) * (v0 - v1) + (3.0 * t2 - 4.0 * t + 1.0) * d0
    dv = (dv + (3.0 * t2 - 2.0 * t) * d1) / dx
    xe = x0 + (n - 1) * dx
    below = x < x0
    above = x > xe
    v = np.where(below, values[..., :1] + slopes[..., :1] * (x - x0), v)
    dv = np.where(below, slopes[..., :1], dv)
    v = np.where(above, values[..., n - 1 :] + slopes[..., n - 1 :] * (x - xe), v)
    dv = np.where(above, slopes[..., n - 1 :], dv)
    return v, dv


def hermite_eval_engine(
    x0: float, dx: float, values: np.ndarray, slopes: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite value and d/dx of the rows ``values`` at x inside the grid, summed in the
    compiled engine's order (``engine._film3``; see the module docstring for why this order
    is kept). Rows on leading axes, nodes on the last one; x is clamped to the grid."""
    n = values.shape[-1]
    i, t = _locate(x0, dx, n, x)
    t2 = t * t
    t3 = t2 * t
    a, b, ma, mb = values[..., i], values[..., i + 1], slopes[..., i], slopes[..., i + 1]
    val = a + (3 * t2 - 2 * t3) * (b - a) + (t3 - 2 * t2 + t) * dx * ma + (t3 - t2) * dx * mb
    der = ((6 * t - 6 * t2) * (b - a) / dx + (3 * t2 - 4 * t + 1) * ma
           + (3 * t2 - 2 * t) * mb)
    return val, der
