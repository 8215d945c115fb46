"""Frequency response of the linearised ring chain (the paper's eq. 8-17, generalised).

The chain is linearised about static equilibrium with every contact in its nominal mode
(seats closed, friction stuck) from the same compiled right-hand side the time integrator
uses, so the two cannot disagree about the equations. With the rotor face motion
z0(t) = Re(Z0 e^{i w t}) the state answers X(iw) = (iw I - A)^-1 (B0 + iw B1) Z0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import engine as E
from .chain import CompiledChain
from .equilibrium import eval_rhs, static_equilibrium


@dataclass(frozen=True)
class LinearChain:
    """x' = A x + B0 z0 + B1 dz0/dt for the axial states x = y[2:] (SI units)."""

    a: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    gap_row: np.ndarray  # gap deviation = gap_row . x + gap_u * z0 [m]
    gap_u: float
    ring_names: tuple[str, ...]
    n_rings: int
    liftoff_row: np.ndarray | None = None


def linearise(cc: CompiledChain) -> LinearChain:
    """Linearise the chain about equilibrium at z0 = 0 (axial only, tilt frozen)."""
    y, modes = static_equilibrium(cc, 0.0, 0.0, use_tilt=False)
    for e in range(len(cc.etype)):
        if cc.etype[e] == E.FRICTION:
            modes[e] = 0
    _, jac = eval_rhs(cc, y, modes, 0.0, 0.0, use_tilt=False)
    eps = 1e-6
    dp, _ = eval_rhs(cc, y, modes, eps, 0.0, use_tilt=False)
    dm, _ = eval_rhs(cc, y, modes, -eps, 0.0, use_tilt=False)
    b1 = (dp - dm)[2:] / (2 * eps)
    a = jac[2:, 2:].copy()
    b0 = jac[2:, 0].copy()
    n = cc.n_state - 2
    nr = cc.n_rings
    # gap = h0 - c, c = z_k - z_{k+1} of the gap element
    k = int(cc.eiface[cc.gap_elem])
    row = np.zeros(n)
    gu = 0.0
    sign = 1.0 if cc.gap_kind == 0 else -1.0
    if k == 0:
        gu = -1.0 * sign
    else:
        row[k - 1] = -1.0 * sign
    if k + 1 <= nr:
        row[k] = 1.0 * sign
    lift = None
    if cc.seat_elem >= 0:
        lift = np.zeros(n)
        lift[0] = 1.0  # lift-off = z_1 - z0 (linear, ignores the seat's unilaterality)
    return LinearChain(a, b0, b1, row, gu, tuple(cc.ring_names), nr, lift)


@dataclass(frozen=True)
class FrequencyResponse:
    """Complex responses per unit rotor face amplitude at freq_hz.

    rings[i]: ring i axial displacement / z0 [-]; gap: gap deviation / z0 [-].
    amplitude and phase helpers follow eq. 16-17 (phase in rad, response lagging < 0).
    """

    freq_hz: np.ndarray
    rings: np.ndarray  # (n_rings, n_freq) complex
    gap: np.ndarray  # (n_freq,) complex

    @staticmethod
    def amplitude(h: np.ndarray) -> np.ndarray:
        """|H| (eq. 16)."""
        return np.abs(h)

    @staticmethod
    def phase_rad(h: np.ndarray) -> np.ndarray:
        """arg H [rad] (eq. 17, four-quadrant)."""
        return np.angle(h)

    def transfer(self, i_from: int, i_to: int) -> np.ndarray:
        """Ring-to-ring transfer H_{z_from z_to} = z_to / z_from (eq. 11, 13, 15); index -1 is
        the rotor face."""
        num = self.rings[i_to] if i_to >= 0 else np.ones_like(self.gap)
        den = self.rings[i_from] if i_from >= 0 else np.ones_like(self.gap)
        return num / den


def frequency_response(cc: CompiledChain, freq_hz: np.ndarray) -> FrequencyResponse:
    """Linear frequency response of every ring and of the gap to rotor face motion."""
    lin = linearise(cc)
    f = np.atleast_1d(np.asarray(freq_hz, float))
    n = lin.a.shape[0]
    rings = np.zeros((lin.n_rings, f.size), complex)
    gap = np.zeros(f.size, complex)
    eye = np.eye(n)
    for j, fj in enumerate(f):
        s = 2j * np.pi * fj
        x = np.linalg.solve(s * eye - lin.a, lin.b0 + s * lin.b1)
        rings[:, j] = x[: lin.n_rings]
        gap[j] = lin.gap_row @ x + lin.gap_u
    return FrequencyResponse(f, rings, gap)


def discretise(lin: LinearChain, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation for a rotor face moving linearly between samples (first-order
    hold, as the engine assumes): x[k+1] = Phi x[k] + G0 z0[k] + G1 z0[k+1]."""
    from scipy.linalg import expm

    n = lin.a.shape[0]
    m = np.zeros((n + 2, n + 2))
    m[:n, :n] = lin.a
    m[:n, n] = lin.b0
    m[:n, n + 1] = lin.b1
    m[n, n + 1] = 1.0
    em = expm(m * dt_s)
    phi = em[:n, :n]
    ga = em[:n, n]
    gb = em[:n, n + 1]
    return phi, ga - gb / dt_s, gb / dt_s


def sampled_frequency_response(cc: CompiledChain, freq_hz: np.ndarray,
                               sample_rate_hz: float) -> FrequencyResponse:
    """Steady-state response at the samples of the linearised chain driven by samples of
    z0 joined by straight lines (what the engine sees at this sample rate). It differs from
    the continuous response by the interpolation images folded back at the sample rate."""
    lin = linearise(cc)
    phi, g0, g1 = discretise(lin, 1.0 / sample_rate_hz)
    f = np.atleast_1d(np.asarray(freq_hz, float))
    n = phi.shape[0]
    rings = np.zeros((lin.n_rings, f.size), complex)
    gap = np.zeros(f.size, complex)
    eye = np.eye(n)
    for j, fj in enumerate(f):
        zq = np.exp(2j * np.pi * fj / sample_rate_hz)
        x = np.linalg.solve(zq * eye - phi, g0 + zq * g1)
        rings[:, j] = x[: lin.n_rings]
        gap[j] = lin.gap_row @ x + lin.gap_u
    return FrequencyResponse(f, rings, gap)
