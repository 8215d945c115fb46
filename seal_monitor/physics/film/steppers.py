"""Steppers of the radial film march: classical RK4, the L-stable SDIRK4 and its implicit
stage in p = sqrt(u) (u = p^2 [Pa^2], s = ln r [-])."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["SDIRK4", "SdirkTableau", "implicit_p", "rk4_step", "sdirk4_step"]


@dataclass(frozen=True)
class SdirkTableau:
    """Butcher tableau of a singly diagonally implicit Runge-Kutta method: diagonal
    ``gamma``, nodes ``c`` and the strictly lower rows ``a`` (stiffly accurate: the last stage
    is the step's result)."""

    gamma: float
    c: tuple[float, ...]
    a: tuple[tuple[float, ...], ...]


#: L-stable, stiffly accurate SDIRK method of order 4 (Hairer & Wanner, Solving ODEs II,
#: Sec. IV.6, "SDIRK4", gamma = 1/4).
SDIRK4 = SdirkTableau(
    gamma=0.25,
    c=(0.25, 0.75, 11.0 / 20.0, 0.5, 1.0),
    a=(
        (),
        (0.5,),
        (17.0 / 50.0, -1.0 / 25.0),
        (371.0 / 1360.0, -137.0 / 2720.0, 15.0 / 544.0),
        (25.0 / 24.0, -49.0 / 48.0, 125.0 / 16.0, -85.0 / 12.0),
    ),
)


def rk4_step(rhs: Callable, s0: float, ds: float, y: np.ndarray) -> np.ndarray:
    """One classical RK4 step of ``dy/ds = rhs(s, y)`` from s0 over ds."""
    k1 = rhs(s0, y)
    k2 = rhs(s0 + 0.5 * ds, y + (0.5 * ds) * k1)
    k3 = rhs(s0 + 0.5 * ds, y + (0.5 * ds) * k2)
    k4 = rhs(s0 + ds, y + ds * k3)
    return y + (ds / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def sdirk4_step(stage: Callable, s0: float, ds: float, y: np.ndarray) -> np.ndarray:
    """One SDIRK4 step; ``stage(s, base, hg) -> (Y, F)`` solves Y = base + hg f(s, Y)."""
    hg = SDIRK4.gamma * ds
    fs: list = []
    yi = y
    for ci, ai in zip(SDIRK4.c, SDIRK4.a, strict=True):
        base = y
        for aij, fj in zip(ai, fs, strict=False):
            base = base + (aij * ds) * fj
        yi, fi = stage(s0 + ci * ds, base, hg)
        fs.append(fi)
    return yi  # stiffly accurate: the last stage is the step's result


def implicit_p(
    base: np.ndarray, hg: float, km_a: np.ndarray, cbe_a: np.ndarray, floor: float
) -> tuple[np.ndarray, np.ndarray]:
    """Stage of the implicit band march in p = sqrt(u): solve ``P = base + hg f(P)`` with
    ``f = (km_a / P - cbe_a) / 2`` (= (du/ds) / (2p); km_a = K m / A, cbe_a = c / A).

    P^2 - b P - q = 0 with b = base - hg cbe_a / 2, q = hg km_a / 2. Marching in the pumping's
    stable direction with the flow going that way (q > 0), f grows without bound as P -> 0,
    so there is always one positive root: p stays positive, whatever the stage's base
    (u = p^2 in the same stage can be driven through zero by the method's negative
    coefficients, where sqrt(u) has no derivative). Otherwise (a trial flow the wrong way)
    the larger root, or, where there is none (the film would collapse), the double root's
    position b / 2, at least ``floor`` (the stages take their derivative as (P - base) / hg,
    which stays finite there). Returns ``(P, du/ds at P)``.
    """
    b = base - (0.5 * hg) * cbe_a
    q = (0.5 * hg) * km_a
    disc = b * b + 4.0 * q
    r = np.sqrt(np.maximum(disc, 0.0))
    # cancellation-free: (b + r)/2 for b >= 0, 2q/(r - b) for b < 0 (q > 0 there)
    neg = b < 0.0
    den = np.where(neg, r - b, 1.0)
    p = np.where(neg, 2.0 * q / np.where(den > 0.0, den, 1.0), 0.5 * (b + r))
    p = np.where(disc >= 0.0, p, 0.5 * b)
    p = np.maximum(p, floor)
    return p, km_a - cbe_a * p
