"""The analytic Jacobian of the compiled right-hand side against central finite differences."""

from __future__ import annotations

import numpy as np

from seal_monitor.physics.equilibrium import eval_rhs


def jacobian_mismatch(cc, y: np.ndarray, modes: np.ndarray, z0: float, a0: float,
                      seed: int) -> float:
    """Largest relative difference between :func:`eval_rhs`'s analytic Jacobian and central
    differences, at ``y`` moved by random offsets of ~100 atol (``seed``) off the equilibrium,
    in the given contact/friction ``modes`` and rotor face position ``z0`` [m], ``a0`` [rad].
    Relative to each entry, floored at 1e-3 of the row's largest entry."""
    rng = np.random.default_rng(seed)
    y = y + rng.normal(size=y.size) * cc.atol() * 100
    _, jac = eval_rhs(cc, y, modes, z0, a0)
    jn = np.zeros_like(jac)
    for j in range(y.size):
        h = max(abs(y[j]) * 1e-6, cc.atol()[j] * 1e-2)
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        jn[:, j] = (eval_rhs(cc, yp, modes, z0, a0)[0]
                    - eval_rhs(cc, ym, modes, z0, a0)[0]) / (2 * h)
    scale = np.abs(jn) + 1e-3 * np.max(np.abs(jn), axis=1, keepdims=True) + 1e-30
    return float(np.max(np.abs(jac - jn) / scale))
