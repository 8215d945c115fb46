"""Reference solutions with SciPy's solve_ivp on the same equations (for tests and benchmarks).

Same right-hand side and Jacobian as the engine (compiled function, called per evaluation),
with the mode switches (contact open/close, stick/slip) located by solve_ivp's terminal
events and the integration restarted in the new mode, from just past the event where the
switching function has crossed (as the engine does; restarting at the root estimate itself,
where it is +-1e-20 on either side by round-off, can close a grazing contact and re-open it at
once). Slow, but independent of the engine's integrator, step-size control and event location.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from . import engine as E
from .chain import CompiledChain
from .equilibrium import eval_rhs, static_equilibrium

#: First offset past an event's root estimate [s]: about the precision of solve_ivp's root
#: finding (brentq with xtol 4 eps) on sample intervals of well under a second.
_PAST_EVENT_S = 4 * np.finfo(float).eps


def _past_event(sol, t_event: float, t_stop: float, crossed) -> tuple[float, np.ndarray]:
    """The time and state a hair past the event solve_ivp stopped at: the first of
    ``t_event + d, 2d, 4d, ...`` (``d`` :data:`_PAST_EVENT_S`, within the step the event was
    found in and not past ``t_stop``) where ``crossed(y)`` holds, from the step's dense output;
    the root estimate itself when none does."""
    dense = sol.sol
    t_max = min(float(dense.interpolants[-1].t_max), t_stop)
    offset = _PAST_EVENT_S
    while True:
        t_try = min(t_event + offset, t_max)
        if t_try <= t_event:
            break
        y_try = dense(t_try)
        if crossed(y_try):
            return t_try, y_try
        if t_try >= t_max:
            break
        offset *= 2.0
    return t_event, sol.y[:, -1].copy()


def reference_run(cc: CompiledChain, sample_rate_hz: float, z0_m: np.ndarray,
                  a0_rad: np.ndarray | None = None, *, method: str = "Radau",
                  rtol: float = 1e-10, atol_scale: float = 1e-3, use_tilt: bool = True,
                  gap_tol_m: float = 1e-10) -> dict[str, np.ndarray]:
    """Integrate the chain over the samples with solve_ivp (rotor face linear between
    samples, as the engine). Returns per-sample 'gap_axial_m', 'gap_m', 'liftoff_m',
    'ring_z_m' and the number of right-hand-side evaluations 'nfev'."""
    z = np.asarray(z0_m, float)
    a = np.zeros_like(z) if (a0_rad is None or not use_tilt) else np.asarray(a0_rad, float)
    dt = 1.0 / sample_rate_hz
    y, modes = static_equilibrium(cc, z[0], a[0], use_tilt)
    atol = cc.atol(gap_tol_m) * atol_scale
    ne = len(cc.etype)
    nr = cc.n_rings
    out_ax = np.zeros(z.size)
    out_min = np.zeros(z.size)
    out_lift = np.zeros(z.size)
    out_rz = np.zeros((z.size, nr))
    nfev = 0
    g = np.empty(ne)

    def outputs(k: int, yk: np.ndarray) -> None:
        e = cc.gap_elem
        kf = int(cc.eiface[e])
        za = yk[0] if kf == 0 else yk[2 + kf - 1]
        zb = 0.0 if kf + 1 == nr + 1 else yk[2 + kf]
        aa = yk[1] if kf == 0 else yk[2 + 2 * nr + kf - 1]
        ab = 0.0 if kf + 1 == nr + 1 else yk[2 + 2 * nr + kf]
        c = za - zb
        b = (aa - ab) if use_tilt else 0.0
        p = cc.epar[e]
        if cc.gap_kind == 0:
            h = p[E.P_H0] - c
            hm = h - p[E.P_RO] * abs(b)
        else:
            pen = p[E.P_SIDE] * c + p[E.P_OFF]
            h = max(-pen, 0.0)
            hm = h
        out_ax[k], out_min[k] = h, hm
        if cc.seat_elem >= 0:
            s = cc.epar[cc.seat_elem]
            ks = int(cc.eiface[cc.seat_elem])
            za = yk[0] if ks == 0 else yk[2 + ks - 1]
            zb = 0.0 if ks + 1 == nr + 1 else yk[2 + ks]
            pen = s[E.P_SIDE] * (za - zb) + s[E.P_OFF]
            out_lift[k] = max(-pen, 0.0)
        out_rz[k] = yk[2 : 2 + nr]

    outputs(0, y)
    for k in range(1, z.size):
        sz = (z[k] - y[0]) / dt
        sa = (a[k] - y[1]) / dt if use_tilt else 0.0
        t = 0.0
        while t < dt * (1 - 1e-12):
            E.switching(y, sz, modes, nr, cc.etype, cc.eiface, cc.epar, cc.eq0, g)
            g_start = g.copy()

            def make_event(e: int, sz: float = sz):
                def ev(_t, yy):
                    gg = np.empty(ne)
                    E.switching(yy, sz, modes, nr, cc.etype, cc.eiface, cc.epar, cc.eq0, gg)
                    return gg[e]
                ev.terminal = True
                # contact: crossing in the direction away from the current side
                if cc.etype[e] == E.CONTACT:
                    ev.direction = -1.0 if modes[e] == 1 else 1.0
                else:
                    ev.direction = -1.0
                return ev

            ev_idx = [e for e in range(ne)
                      if cc.etype[e] in (E.CONTACT, E.FRICTION) and np.isfinite(g_start[e])
                      and abs(g_start[e]) > 0.0]
            events = [make_event(e) for e in ev_idx]

            def fun(_t, yy, sz=sz, sa=sa):
                return eval_rhs(cc, yy, modes, sz, sa, use_tilt)[0]

            def jac(_t, yy, sz=sz, sa=sa):
                return eval_rhs(cc, yy, modes, sz, sa, use_tilt)[1]

            sol = solve_ivp(fun, (t, dt), y, method=method, rtol=rtol, atol=atol,
                            jac=jac if method in ("Radau", "BDF", "LSODA") else None,
                            events=events or None, dense_output=bool(events))
            nfev += int(sol.nfev)
            if not sol.success:
                raise RuntimeError(f"solve_ivp failed at sample {k}: {sol.message}")
            y = sol.y[:, -1].copy()
            t = float(sol.t[-1])
            if sol.status == 1:  # an event: switch that element's mode, just past it
                for j, e in enumerate(ev_idx):
                    if len(sol.t_events[j]):
                        direction = events[j].direction

                        def crossed(yy, e=e, direction=direction, sz=sz) -> bool:
                            E.switching(yy, sz, modes, nr, cc.etype, cc.eiface, cc.epar,
                                        cc.eq0, g)
                            return bool(g[e] * direction > 0.0)

                        t, y = _past_event(sol, t, dt, crossed)
                        E.switch_mode(e, y, sz, modes, nr, cc.etype, cc.eiface, cc.epar,
                                       cc.eq0)
                        break
        y[0] = z[k]
        y[1] = a[k] if use_tilt else 0.0
        outputs(k, y)
    return {"gap_axial_m": out_ax, "gap_m": out_min, "liftoff_m": out_lift,
            "ring_z_m": out_rz, "nfev": np.array(nfev)}
