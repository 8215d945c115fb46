"""Steady film by shooting on the leakage mass flow: ``MassFlowShooter``.

The face is marched in u = p^2 [Pa^2] over s = ln r from one edge pressure at a trial inward
mass flow m [kg/s] (``march_base``), and m is adjusted until the march meets the other edge's
pressure: the residual [Pa] is bracketed (``bracket``) and solved, for many gaps at once
(``solve_vector``, Anderson-Bjoerck regula falsi) or for one (``solve_brentq``). The march
direction, steps and coefficients are the ``ngt.FaceModel``'s; docs/film.md, "Shooting".
"""

from __future__ import annotations

import math

import numpy as np

from .ngt import FaceModel, SegmentCoeffs, StiffFlags
from .steppers import implicit_p, rk4_step, sdirk4_step

__all__ = ["MassFlowShooter"]


class MassFlowShooter:
    """Mass-flow shooting on one ``FaceModel``, vectorised over the gap (see the module)."""

    def __init__(self, face: FaceModel) -> None:
        self.face = face

    def _band_u(
        self, u: np.ndarray, km: np.ndarray, inv_a: np.ndarray, cb: np.ndarray,
        steps: tuple[tuple[float, float], ...], implicit: bool, rec: tuple[list, list] | None,
    ) -> np.ndarray:
        """March u over one band (``steps``: (s0, ds) pairs, see ``_band_steps_of``): RK4 or
        SDIRK4. Returns u at the band's end; appends the nodes to ``rec`` = (s list, u list)
        if given."""
        floor = self.face.floor
        if implicit:  # in p, see implicit_p
            km_a = km * inv_a
            cb_a = cb * inv_a

            def stage(s, base, hg):
                cbe_a = cb_a * math.exp(2.0 * s)
                p, _fu = implicit_p(base, hg, km_a, cbe_a, floor)
                return p, (p - base) / hg

            p = np.sqrt(np.maximum(u, 0.0))
            for s0, ds in steps:
                p = sdirk4_step(stage, s0, ds, p)
                if rec is not None:
                    rec[0].append(s0 + ds)
                    rec[1].append(p * p)
            return p * p

        def f(s, uu):
            sq = np.sqrt(np.maximum(uu, floor * floor))
            return (km - cb * math.exp(2.0 * s) * sq) * inv_a

        for s0, ds in steps:
            u = rk4_step(f, s0, ds, u)
            if rec is not None:
                rec[0].append(s0 + ds)
                rec[1].append(u.copy())
        return u

    def march_base(
        self, co: SegmentCoeffs, m: np.ndarray, record: bool = False,
        stiff: StiffFlags | None = None,
    ) -> tuple[np.ndarray, tuple[list, list]]:
        """Integrate u = p^2 across the face at inward mass flow m [kg/s] (array over gaps).

        From the starting edge (``self.face.path``) to the other one. Returns
        ``(u_end, (s_nodes, u_nodes))``; the nodes are recorded only when
        ``record`` (single gap). Below a pressure floor the pumping term is frozen, so trial
        mass flows far off the solution stay finite (their residual simply has a definite sign).
        """
        if stiff is None:
            stiff = self.face.stiff(co)
        k = self.face.k
        u = np.full(m.shape, self.face.u_start)
        rec = ([self.face.s_start], [u.copy()]) if record else None
        for j, s_a, s_b in self.face.path:
            seg = self.face.segs[j]
            inv_a, _aha, cb, _cbh, _heff = co[j]
            span = s_b - s_a
            if seg.band is None:
                # dam: u' = K m / A, u linear in s
                slope = k * m * inv_a
                u_b = u + slope * span
                if rec is not None:  # nodes uniform in pressure, see ``integrate``
                    p_a = math.sqrt(max(float(u[0]), 0.0))
                    p_b = math.sqrt(max(float(u_b[0]), 0.0))
                    inv_sum = 1.0 / (p_a + p_b) if p_a + p_b > 0.0 else 0.0
                    for i in range(1, seg.n + 1):
                        xi = i / seg.n
                        p_i = p_a + (p_b - p_a) * xi
                        rec[0].append(s_a + span * xi * (p_a + p_i) * inv_sum)
                        rec[1].append(np.array([p_i * p_i]))
                u = u_b
                continue
            steps = self.face.steps[j]
            km = k * m
            mask = stiff[j]
            if mask is None or not mask.any() or mask.all():
                imp = mask is not None and bool(mask.all())
                u = self._band_u(u, km, inv_a, cb, steps, imp, rec)
            else:
                u = u.copy()
                for imp, sel in ((False, ~mask), (True, mask)):
                    u[sel] = self._band_u(u[sel], km[sel], inv_a[sel], cb[sel], steps, imp, None)
        return u, rec if rec is not None else ([], [])

    def _end_residual(self, u_end: np.ndarray) -> np.ndarray:
        # in pressure, not p^2: where the pumping dominates the end pressure is about linear in
        # m (p ~ K m / c), p^2 quadratic. Signed root below zero (trial flows whose p^2 falls
        # through zero keep a residual that is continuous and monotone in m).
        p_end = np.sign(u_end) * np.sqrt(np.abs(u_end))
        return self.face.sign * (math.sqrt(self.face.u_target) - p_end)

    def residual(
        self, co: SegmentCoeffs, m: np.ndarray, stiff: StiffFlags | None = None
    ) -> np.ndarray:
        """Shooting residual [Pa], strictly decreasing in m: p(r1) - p_inner marching
        inwards, p_outer - p(r2) marching outwards (p = sign(u) sqrt(|u|))."""
        return self._end_residual(self.march_base(co, m, stiff=stiff)[0])

    def _flow_scale(self, co: SegmentCoeffs, du: np.ndarray) -> np.ndarray:
        """Mass flow that drops u by ``du`` through the whole face as pure pressure flow."""
        res = np.zeros_like(du)
        for seg, (inv_a, *_rest) in zip(self.face.segs, co, strict=True):
            res = res + (seg.s_hi - seg.s_lo) * inv_a
        return du / (self.face.k * res)

    def _pump_scale(self, co: SegmentCoeffs, nh: int) -> np.ndarray:
        """|Mass flow| the grooves pump at the far edge pressure (K m = c p, no gradient), over
        the bands pumping along the march."""
        p_t = math.sqrt(self.face.u_target)
        out = np.zeros(nh)
        for seg, (_inv_a, _aha, cb, *_rest) in zip(self.face.segs, co, strict=True):
            if seg.band is not None:
                e2 = math.exp(2.0 * (seg.s_hi if self.face.outward else seg.s_lo))
                out = np.maximum(out, np.maximum(self.face.sign * cb, 0.0) * e2 * p_t / self.face.k)
        return out

    def _dam_scale(self, co: SegmentCoeffs, nh: int) -> np.ndarray:
        """Mass flow (times ``sign``) through the dams when the bands pumping along the march
        build their zero-flow pressure rise (dp/ds = -c/(2A), exact at m = 0) on top of the far
        edge's pressure."""
        p_g = np.full(nh, math.sqrt(self.face.u_target))
        res = np.zeros(nh)
        for seg, (inv_a, _aha, cb, *_rest) in zip(self.face.segs, co, strict=True):
            if seg.band is None:
                res = res + (seg.s_hi - seg.s_lo) * inv_a
            else:
                de2 = math.exp(2.0 * seg.s_hi) - math.exp(2.0 * seg.s_lo)
                p_g = p_g + np.maximum(0.25 * self.face.sign * cb * inv_a * de2, 0.0)
        with np.errstate(divide="ignore"):
            flow = (p_g * p_g - self.face.u_start) / (self.face.k * res)
            return np.where(res > 0.0, flow, np.inf)

    def start_flow(self, co: SegmentCoeffs, nh: int) -> np.ndarray:
        """First guess of the mass flow [kg/s]. With sign = +1 marching outwards, -1 inwards,
        sign * m0 is the larger of sign * (pure pressure flow) and the smaller of two pumped
        estimates: the flow the grooves pump at the far edge's pressure (the root where the
        pumped film relaxes to K m = c p) and the flow through the dams under the grooves'
        zero-flow pressure rise (the root where the pumping dominates without relaxing).
        Trial flows too far towards the marching direction's "too small" side let the pumped
        film collapse to the pressure floor, where the residual is flat."""
        flow = self.face.sign * self._flow_scale(co, np.full(nh, self.face.u_out - self.face.u_in))
        pumped = np.minimum(self._pump_scale(co, nh), self._dam_scale(co, nh))
        return self.face.sign * np.maximum(flow, pumped)

    def bracket(
        self, co: SegmentCoeffs, nh: int, stiff: StiffFlags | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Mass flow brackets: ``(lo, hi, g_lo, g_hi)`` with g_lo >= 0 >= g_hi.

        From ``start_flow`` m0, stepping away from it by 1/4, 1, 4, ... times |m0| (below a
        positive m0 geometrically, m0 / (1 + step / m0), at first) until the residual changes
        sign; each step marches only the gaps still searching."""
        if stiff is None:
            stiff = self.face.stiff(co)
        m0 = self.start_flow(co, nh)
        g0 = self.residual(co, m0, stiff)
        flow = self._flow_scale(co, np.full(nh, max(self.face.u_in, self.face.u_out)))
        lo, hi = m0.copy(), m0.copy()
        g_lo, g_hi = g0.copy(), g0.copy()
        up = g0 > 0.0  # root above m0
        search = g0 != 0.0
        step = 0.25 * np.maximum(np.abs(m0), flow)
        down_geo = m0 > 0.0
        for it in range(200):
            act = np.flatnonzero(search)
            if act.size == 0:
                break
            u_a, m0_a, st_a = up[act], m0[act], step[act]
            geo = down_geo[act] & (it < 12)  # then on to zero and negative flows
            m_dn = np.where(geo, m0_a / (1.0 + st_a / np.where(geo, m0_a, 1.0)), m0_a - st_a)
            trial = np.where(u_a, m0_a + st_a, m_dn)
            co_s, sf_s = self._subset(co, stiff, act)
            g = self.residual(co_s, trial, sf_s)
            # a trial on the root's near side becomes the near end of the bracket
            near = np.where(u_a, g > 0.0, g < 0.0)
            lo_a, hi_a, glo_a, ghi_a = lo[act], hi[act], g_lo[act], g_hi[act]
            lo[act] = np.where(u_a, trial, np.where(near, lo_a, trial))
            g_lo[act] = np.where(u_a, g, np.where(near, glo_a, g))
            hi[act] = np.where(u_a, np.where(near, hi_a, trial), trial)
            g_hi[act] = np.where(u_a, np.where(near, ghi_a, g), g)
            # the far end is the last trial, the near end the one before
            lo[act] = np.where(u_a & ~near, lo_a, lo[act])
            g_lo[act] = np.where(u_a & ~near, glo_a, g_lo[act])
            hi[act] = np.where(~u_a & ~near, hi_a, hi[act])
            g_hi[act] = np.where(~u_a & ~near, ghi_a, g_hi[act])
            search[act] = near & (g != 0.0)
            step[act] = 4.0 * st_a
        else:  # pragma: no cover - would mean a broken model
            raise RuntimeError("could not bracket the leakage mass flow")
        return lo, hi, g_lo, g_hi

    @staticmethod
    def _subset(
        co: SegmentCoeffs, stiff: StiffFlags, idx: np.ndarray
    ) -> tuple[SegmentCoeffs, StiffFlags]:
        """Coefficients and stiffness flags of the gaps ``idx``."""
        co_s = [tuple(v[idx] for v in c) for c in co]
        st_s = [None if f is None else f[idx] for f in stiff]
        return co_s, st_s

    def solve_vector(self, h: np.ndarray, co: SegmentCoeffs | None = None) -> np.ndarray:
        """Inward mass flow [kg/s] for every gap in ``h`` at once.

        Anderson-Bjoerck (bracketing regula falsi) on the shooting residual, element-wise,
        from the brackets of ``bracket``; it converges superlinearly and never leaves the
        bracket. Each iteration marches only the gaps not yet converged.
        """
        if co is None:
            co = self.face.coeffs(h)
        stiff = self.face.stiff(co)
        a, b, fa, fb = self.bracket(co, h.shape[0], stiff)
        width0 = np.maximum(b - a, 1e-300)
        tol_g = 1e-13 * math.sqrt(self.face.u_target)  # [Pa] (the test asks 1e-12)
        done = (fa == 0.0) | (fb == 0.0)
        c = np.where(fa == 0.0, a, b)
        for _ in range(300):
            act = np.flatnonzero(~done)
            if act.size == 0:
                break
            aa, bb, ffa, ffb = a[act], b[act], fa[act], fb[act]
            with np.errstate(divide="ignore", invalid="ignore"):
                c_new = (aa * ffb - bb * ffa) / (ffb - ffa)
            c_new = np.where(np.isfinite(c_new), c_new, 0.5 * (aa + bb))
            co_s, st_s = self._subset(co, stiff, act)
            fc = self.residual(co_s, c_new, st_s)
            same = fc * ffb > 0.0  # c on the side of b: keep a, scale fa
            mfac = np.where(ffb != 0.0, 1.0 - fc / np.where(ffb != 0.0, ffb, 1.0), 0.5)
            mfac = np.where(mfac > 0.0, mfac, 0.5)
            fa[act] = np.where(same, ffa * mfac, ffb)
            a[act] = np.where(same, aa, bb)
            b[act] = c_new
            fb[act] = fc
            c_prev = c[act]
            c[act] = c_new
            w0 = width0[act]
            conv = np.abs(fc) <= tol_g
            conv |= np.abs(c_new - c_prev) <= 1e-13 * np.abs(c_new) + 1e-15 * w0
            conv |= np.abs(b[act] - a[act]) <= 1e-15 * w0
            done[act] = conv
        else:  # pragma: no cover
            raise RuntimeError("shooting on the mass flow did not converge")
        return c

    def solve_brentq(self, h: float) -> float:
        """Inward mass flow [kg/s] at one gap: scipy brentq on the shooting residual."""
        hv = np.array([float(h)])
        co = self.face.coeffs(hv)
        stiff = self.face.stiff(co)
        lo, hi, g_lo, g_hi = self.bracket(co, 1, stiff)
        if g_lo[0] == 0.0:
            return float(lo[0])
        if g_hi[0] == 0.0:
            return float(hi[0])

        from scipy.optimize import brentq  # here: importing the film package stays light

        def resid(mm: float) -> float:
            return float(self.residual(co, np.array([mm]), stiff)[0])

        width = float(hi[0] - lo[0])
        return float(
            brentq(resid, float(lo[0]), float(hi[0]), xtol=1e-15 * width, rtol=1e-15, maxiter=300)
        )
