"""Streaming digital twin: measured rotor-face samples in, predicted gap and ring states out.

The same object drives the live ROS node and the offline bag analysis, so both give the same
numbers. The result does not depend on how the samples are split into blocks: the state
(ring positions, velocities, film relaxation forces, contact and stick/slip modes, the step
size suggestion and the last rotor sample) carries across blocks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics import engine as E
from ..physics.chain import ChainModel, CompiledChain, compile_chain
from ..physics.equilibrium import static_equilibrium
from ..physics.layout import pack_model, pack_paths, pack_tableau, workspace
from ..physics.linear import active_states, build_linear_paths, disabled_path

DEFAULT_METHOD = "rodas4"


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


_NONFINITE = "samples must be finite (reject NaN/inf before the twin)"


class StreamingTwin:
    """One seal's twin, advanced block by block in measurement time.

    The first sample initialises the chain at static equilibrium at that rotor position
    (no start-up transient, whatever the static offset). ``advance`` then integrates each
    sample interval with the rotor face moving linearly between samples.

    Each interval goes through the exact linear fast path where that is valid (healthy
    operation: see :mod:`.linear`; ``linear_fast_path=False`` turns it off) and otherwise
    through the compiled Rosenbrock integrator (``method``: "ros4", "rodas3" or "rodas4")
    with event location. ``fast_path_tol_m`` is the gap error the fast path may accumulate
    against the nonlinear model before it hands over (default 10 x gap_tol_m = 1 nm; with
    50 nm rms of probe noise a budget of 0.25 nm made it hand over ~200 times a second);
    ``fast_path_check_s`` [s] how often the fast path evaluates its linearisation's residual
    (every round(fast_path_check_s / dt) samples, 1 to 16; 0: every sample). ``ctl``
    (for experiments): step-size control [predictive controller on (1) / off (0), restart
    after an event at this fraction of the step that held it (0: the step to the event),
    start each interval from the step wanted before the last one was cut to the interval's
    end (1) or not (0)]; default [1, 0, 1].

    ``stats``: [steps, rejected steps, events, Jacobians, fast-path samples, event-location
    steps, fast-path hand-overs, nonlinear samples, fast-path residual evaluations] since
    construction.
    """

    def __init__(self, model: ChainModel | CompiledChain, *, use_angle: bool = True,
                 gap_tol_m: float = 1e-10, rtol: float = 1e-6,
                 linear_fast_path: bool = True, fast_path_tol_m: float | None = None,
                 fast_path_check_s: float = 2e-4,
                 method: str = DEFAULT_METHOD,
                 ctl: np.ndarray | list[float] | None = None) -> None:
        self.cc = model if isinstance(model, CompiledChain) else compile_chain(model)
        self.use_angle = use_angle
        self.gap_tol_m = gap_tol_m
        self.atol = self.cc.atol(gap_tol_m)
        self.rtol = rtol
        self.method = method
        self._ctl = np.array([1.0, 0.0, 1.0]) if ctl is None else np.asarray(ctl, float)
        self._tf, ns = pack_tableau(method, self._ctl)
        self.linear_fast_path = linear_fast_path
        self.fast_path_tol_m = 10.0 * gap_tol_m if fast_path_tol_m is None else fast_path_tol_m
        if not (np.isfinite(fast_path_check_s) and fast_path_check_s >= 0):
            raise ValueError(f"fast_path_check_s must be finite and >= 0, got {fast_path_check_s}")
        self.fast_path_check_s = float(fast_path_check_s)
        self.y: np.ndarray | None = None
        self.modes = np.zeros(len(self.cc.etype), dtype=np.int64)
        self.hstate = np.zeros(3)
        self.stats = np.zeros(9, dtype=np.int64)
        self.reinitialisations = 0
        ax, act = active_states(self.cc, use_angle)
        self._mf, self._mi, dims = pack_model(self.cc, ax, act)
        self._mdims = (*dims, ns)
        self._ocfg = (int(self.cc.gap_elem), int(self.cc.gap_kind), int(self.cc.seat_elem),
                      len(self.cc.interface_names))
        # fast-path state (carried across blocks): [on the path, states in use, samples since
        # the residual was last evaluated, interval to the next evaluation]; error
        # estimate and last residual (one buffer)
        self._lin_flag = np.zeros(4, dtype=np.int64)
        self._lin_er = np.zeros(2 * self.cc.n_state)
        self._lin_ref: tuple[np.ndarray, np.ndarray] | None = None
        self._lin_paths: dict[float, tuple] = {}
        self._lin_off = pack_paths([disabled_path(self.cc, use_angle)])
        self._wf, self._wi = workspace(self.cc.n_state, len(self.cc.etype))
        self._arange = np.arange(1024, dtype=float)

    @property
    def equilibrium_gap_m(self) -> float:
        """Static equilibrium gap [m] (for contact seals: 0)."""
        return self.cc.equilibrium_gap_m

    @property
    def initialised(self) -> bool:
        """True once the first sample has set the state (static equilibrium there)."""
        return self.y is not None

    def _init_state(self, z0_m: float, a0_rad: float) -> None:
        self.y, self.modes = static_equilibrium(self.cc, z0_m, a0_rad, self.use_angle)
        self.hstate[:] = 0.0
        self._lin_flag[:] = 0
        self._lin_er[:] = 0.0
        ref = (self.y.copy(), self.modes.copy())
        if self._lin_ref is None or not (np.array_equal(ref[0], self._lin_ref[0])
                                         and np.array_equal(ref[1], self._lin_ref[1])):
            self._lin_ref = ref
            self._lin_paths = {}

    def _lin_path(self, dt: float) -> tuple:
        """The fast paths about the last initialisation's equilibrium for this sample period,
        packed (built once per equilibrium and period: a pure function of both): the
        equilibrium's own modes and the friction elements' slip modes (linear.py)."""
        if not self.linear_fast_path or self._lin_ref is None:
            return self._lin_off
        p = self._lin_paths.get(dt)
        if p is None:
            try:
                paths = build_linear_paths(self.cc, self._lin_ref[0], self._lin_ref[1],
                                           self.use_angle, dt, self.fast_path_tol_m,
                                           self.fast_path_check_every(dt))
                p = pack_paths(paths) if paths[0].on else self._lin_off
            except (ValueError, np.linalg.LinAlgError):
                p = self._lin_off
            if len(self._lin_paths) > 8:
                self._lin_paths.clear()
            self._lin_paths[dt] = p
        return p

    def fast_path_check_every(self, dt_s: float) -> int:
        """Samples per evaluation of the fast path's residual at sample period dt_s [s]:
        fast_path_check_s / dt_s, at least 1 and at most 16."""
        return int(min(16, max(1, round(self.fast_path_check_s / dt_s))))

    def reset(self, z0_m: float = 0.0, a0_rad: float = 0.0) -> None:
        """Re-initialise at static equilibrium with the rotor face at z0_m [m], a0_rad [rad]."""
        self._init_state(z0_m, a0_rad)
        self.reinitialisations += 1

    def state(self) -> dict:
        """A copy of the full twin state (for checkpoints and tests)."""
        return {
            "y": None if self.y is None else self.y.copy(),
            "modes": self.modes.copy(),
            "h": float(self.hstate[0]),
            "fast_path": self._lin_flag.copy(),
            "fast_path_error": self._lin_er[:self.cc.n_state].copy(),
            "fast_path_residual": self._lin_er[self.cc.n_state:].copy(),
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
        if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise ValueError(f"sample rate must be finite and > 0 Hz, got {sample_rate_hz}")
        # (the compiled loop checks every sample before it advances anything)
        dt = 1.0 / sample_rate_hz
        nr = self.cc.n_rings
        ni = self._ocfg[3]
        gap_ax = np.empty(n)
        gap_min = np.empty(n)
        lift = np.empty(n)
        cf = np.empty(n)
        rz = np.empty((n, nr))
        ic = np.empty((n, ni), dtype=np.bool_)
        fresh = self.y is None and n > 0
        if fresh:
            if not (math.isfinite(z[0]) and math.isfinite(a[0])):
                raise ValueError(_NONFINITE)
            # the first sample is the equilibrium itself: a zero-motion interval for outputs
            self._init_state(z[0], a[0])
        st0 = self.stats.copy()
        status, done = E.STATUS_OK, 0
        if n > 0:
            lf, li, ldims, ltab = self._lin_path(dt)
            status, done = E.advance_samples(
                self.y, self.modes, self.hstate, dt, z, a, self.atol, self.rtol, 200000,
                self.stats, self._mf, self._mi, self._mdims, self.use_angle, self._ocfg, lf, li,
                ldims, ltab, self._lin_er, self._lin_flag, self._tf, self._wf, self._wi,
                (gap_ax, gap_min, lift, cf, rz, ic),
            )
            if status == E.STATUS_BAD_INPUT:
                if fresh:
                    self.y = None
                    self.modes[:] = 0
                raise ValueError(_NONFINITE)
        ok = status == E.STATUS_OK
        if done < n:  # outputs after a failure are not defined: zero them
            for arr in (gap_ax, gap_min, lift, cf, rz):
                arr[done:] = 0.0
            ic[done:] = False
        if self._arange.size < n:
            self._arange = np.arange(max(n, 2 * self._arange.size), dtype=float)
        t = t0_s + self._arange[:n] * dt
        sep = gap_ax.copy() if self.cc.gap_kind == 1 else np.zeros(n)
        d = self.stats - st0
        return BlockResult(
            t_s=t, gap_m=gap_min, gap_axial_m=gap_ax, rotor_ring_liftoff_m=lift,
            stator_separation_m=sep, contact_force_n=cf, face_contact=cf > 0.0,
            ring_z_m=rz, interface_contact=ic, ok=ok, status=int(status),
            samples_done=int(done), steps=int(d[0]), rejected_steps=int(d[1]),
            events=int(d[2]),
        )
