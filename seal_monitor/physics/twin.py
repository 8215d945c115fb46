"""Streaming digital twin: measured rotor-face samples in, predicted gap and ring states out.

The same object drives the live ROS node and the offline bag analysis, so both give the same
numbers. The result does not depend on how the samples are split into blocks: the state
(ring positions, velocities, film relaxation forces, contact and stick/slip modes, the step
size suggestion and the last rotor sample) carries across blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import engine as E
from .chain import ChainModel, CompiledChain, compile_chain


@dataclass
class BlockResult:
    """Per-sample outputs of one advanced block (SI units)."""

    t_s: np.ndarray  # measurement time of each sample [s]
    gap_m: np.ndarray  # minimum face gap over the face [m]
    gap_axial_m: np.ndarray  # axial (mean) gap [m]
    rotor_ring_liftoff_m: np.ndarray  # rotor ring lift-off from its seat [m] (0 if none)
    stator_separation_m: np.ndarray  # contact seals: stator-rotor face separation [m]
    contact_force_n: np.ndarray  # asperity face contact force [N]
    face_contact: np.ndarray  # bool, asperity contact of the faces
    ring_z_m: np.ndarray  # (n, rings) axial displacement from equilibrium [m]
    interface_contact: np.ndarray  # (n, interfaces) bool, contact closed
    ok: bool  # False: the engine could not advance (see status)
    status: int
    samples_done: int
    steps: int
    rejected_steps: int
    events: int


def _call_advance(cc: CompiledChain, y, modes, hstate, dt, z, a, atol, rtol, stats, use_tilt,
                  outs):
    return E.advance_samples(
        y, modes, hstate, dt, z, a, atol, rtol, 200000, stats,
        cc.n_rings, cc.mass, cc.inertia, cc.p_force, cc.p_moment, cc.etype, cc.eiface,
        cc.epar, cc.eq0, cc.etab, cc.tab_y, cc.tab_dy, cc.tab_x0, cc.tab_dx, cc.tab_n,
        use_tilt, cc.gap_elem, cc.gap_kind, cc.seat_elem, len(cc.interface_names), *outs,
    )


def eval_rhs(cc: CompiledChain, y: np.ndarray, modes: np.ndarray, slope_z: float = 0.0,
             slope_a: float = 0.0, use_tilt: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Right-hand side dy/dt and Jacobian of the chain at state y (SI), for reference solvers
    and the linearisation. The same compiled function the integrator uses."""
    n = cc.n_state
    dy = np.zeros(n)
    jac = np.zeros((n, n))
    ne = len(cc.etype)
    E.eval_model(y, slope_z, slope_a, modes, True, dy, jac, cc.n_rings, cc.mass, cc.inertia,
                 cc.p_force, cc.p_moment, cc.etype, cc.eiface, cc.epar, cc.eq0, cc.etab,
                 cc.tab_y, cc.tab_dy, cc.tab_x0, cc.tab_dx, cc.tab_n, use_tilt,
                 np.zeros(ne), np.zeros(ne))
    return dy, jac


def static_equilibrium(cc: CompiledChain, z0_m: float, a0_rad: float = 0.0,
                       use_tilt: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """State at rest with the rotor face held at z0_m [m], a0_rad [rad]: rings where all
    forces balance, film relaxed, friction carrying no force. Returns (y, modes)."""
    nr = cc.n_rings
    y = np.zeros(cc.n_state)
    y[0] = z0_m
    y[1] = a0_rad if use_tilt else 0.0
    y[2 : 2 + nr] = z0_m  # first guess: the chain shifted rigidly
    y[2 + 2 * nr : 2 + 3 * nr] = y[1]
    fric = np.where(cc.etype == E.FRICTION)[0]
    epar = cc.epar.copy()
    epar[fric, E.P_R] = 0.0
    modes = np.zeros(len(cc.etype), dtype=np.int64)
    ne = len(cc.etype)
    zi = np.arange(2, 2 + nr)
    vi = np.arange(2 + nr, 2 + 2 * nr)
    ai = np.arange(2 + 2 * nr, 2 + 3 * nr)
    wi = np.arange(2 + 3 * nr, 2 + 4 * nr)
    dy = np.zeros(cc.n_state)
    jac = np.zeros((cc.n_state, cc.n_state))
    for _ in range(200):
        E.init_modes(y, 0.0, modes, nr, cc.etype, cc.eiface, cc.epar, cc.eq0)
        modes[fric] = 1
        E.eval_model(y, 0.0, 0.0, modes, True, dy, jac, nr, cc.mass, cc.inertia, cc.p_force,
                     cc.p_moment, cc.etype, cc.eiface, epar, cc.eq0, cc.etab, cc.tab_y,
                     cc.tab_dy, cc.tab_x0, cc.tab_dx, cc.tab_n, use_tilt, np.zeros(ne),
                     np.zeros(ne))
        res = dy[vi] * cc.mass
        step = np.linalg.solve(jac[np.ix_(vi, zi)] * cc.mass[:, None], -res)
        # damp large Newton steps (film law is strongly nonlinear)
        lim = 0.2 * max(cc.equilibrium_gap_m, 1e-6)
        mx = np.max(np.abs(step)) if step.size else 0.0
        if mx > lim:
            step *= lim / mx
        y[zi] += step
        if use_tilt:
            rest = dy[wi] * cc.inertia
            ja = jac[np.ix_(wi, ai)] * cc.inertia[:, None]
            if np.all(np.isfinite(ja)) and abs(np.linalg.det(ja)) > 0:
                y[ai] += np.linalg.solve(ja, -rest)
        # film relaxation states zero, friction sliders relaxed (zero force)
        for e in range(ne):
            q = cc.eq0[e]
            if q >= 0 and cc.etype[e] == E.GAS_FILM:
                y[q] = 0.0
                y[q + 1] = 0.0
        if mx < 1e-16 + 1e-9 * lim:
            break
    _relax_friction(cc, y)
    E.init_modes(y, 0.0, modes, nr, cc.etype, cc.eiface, cc.epar, cc.eq0)
    return y, modes


def _relax_friction(cc: CompiledChain, y: np.ndarray) -> None:
    nr = cc.n_rings
    for e in np.where(cc.etype == E.FRICTION)[0]:
        k = cc.eiface[e]
        za = y[0] if k == 0 else (y[2 + k - 1] if k <= nr else 0.0)
        zb = 0.0 if k + 1 == nr + 1 else y[2 + k]
        y[cc.eq0[e]] = za - zb


class StreamingTwin:
    """One seal's twin, advanced block by block in measurement time.

    The first sample initialises the chain at static equilibrium at that rotor position
    (no start-up transient, whatever the static offset). ``advance`` then integrates each
    sample interval with the rotor face moving linearly between samples.
    """

    def __init__(self, model: ChainModel | CompiledChain, *, use_angle: bool = True,
                 gap_tol_m: float = 1e-10, rtol: float = 1e-6) -> None:
        self.cc = model if isinstance(model, CompiledChain) else compile_chain(model)
        self.use_angle = use_angle
        self.atol = self.cc.atol(gap_tol_m)
        self.rtol = rtol
        self.y: np.ndarray | None = None
        self.modes = np.zeros(len(self.cc.etype), dtype=np.int64)
        self.hstate = np.zeros(1)
        self.stats = np.zeros(4, dtype=np.int64)
        self.reinitialisations = 0

    @property
    def equilibrium_gap_m(self) -> float:
        """Static equilibrium gap [m] (for contact seals: 0)."""
        return self.cc.equilibrium_gap_m

    @property
    def initialised(self) -> bool:
        return self.y is not None

    def reset(self, z0_m: float = 0.0, a0_rad: float = 0.0) -> None:
        """Re-initialise at static equilibrium with the rotor face at z0_m [m], a0_rad [rad]."""
        self.y, self.modes = static_equilibrium(self.cc, z0_m, a0_rad, self.use_angle)
        self.hstate[0] = 0.0
        self.reinitialisations += 1

    def state(self) -> dict:
        """A copy of the full twin state (for checkpoints and tests)."""
        return {
            "y": None if self.y is None else self.y.copy(),
            "modes": self.modes.copy(),
            "h": float(self.hstate[0]),
        }

    def advance(self, t0_s: float, sample_rate_hz: float, z0_m: np.ndarray,
                a0_rad: np.ndarray | None = None) -> BlockResult:
        """Advance over a block of equally spaced samples starting at t0_s [s].

        z0_m: rotor face axial displacement [m]; a0_rad: rotor face tilt [rad] or None
        (axial-only). Values must be finite (the caller rejects and counts bad samples).
        """
        z = np.ascontiguousarray(z0_m, dtype=float)
        n = z.shape[0]
        if a0_rad is None or not self.use_angle:
            a = np.zeros(n)
        else:
            a = np.ascontiguousarray(a0_rad, dtype=float)
            if a.shape != z.shape:
                raise ValueError(f"angle block has {a.shape[0]} samples, axial {n}")
        if not (np.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise ValueError(f"sample rate must be finite and > 0 Hz, got {sample_rate_hz}")
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(a))):
            raise ValueError("samples must be finite (reject NaN/inf before the twin)")
        dt = 1.0 / sample_rate_hz
        nr = self.cc.n_rings
        ni = len(self.cc.interface_names)
        gap_ax = np.zeros(n)
        gap_min = np.zeros(n)
        lift = np.zeros(n)
        cf = np.zeros(n)
        rz = np.zeros((n, nr))
        ic = np.zeros((n, ni), dtype=np.bool_)
        start = 0
        if self.y is None and n > 0:
            self.y, self.modes = static_equilibrium(self.cc, z[0], a[0], self.use_angle)
            self.hstate[0] = 0.0
            # the first sample is the equilibrium itself: run a zero-motion interval for outputs
        st0 = self.stats.copy()
        status, done = E.STATUS_OK, 0
        if n > start:
            status, done = _call_advance(
                self.cc, self.y, self.modes, self.hstate, dt, z, a, self.atol, self.rtol,
                self.stats, self.use_angle, (gap_ax, gap_min, lift, cf, rz, ic),
            )
        ok = status == E.STATUS_OK
        t = t0_s + np.arange(n) * dt
        if self.cc.gap_kind == 1:
            sep = gap_ax.copy()
        else:
            sep = np.zeros(n)
        d = self.stats - st0
        return BlockResult(
            t_s=t, gap_m=gap_min, gap_axial_m=gap_ax, rotor_ring_liftoff_m=lift,
            stator_separation_m=sep, contact_force_n=cf, face_contact=cf > 0.0,
            ring_z_m=rz, interface_contact=ic, ok=ok, status=int(status),
            samples_done=int(done), steps=int(d[0]), rejected_steps=int(d[1]),
            events=int(d[2]),
        )
