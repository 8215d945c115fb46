"""The film's linear responses: ``FaceMarch`` marches a state (u = p^2 [Pa^2] and what is
integrated with it) across the face at a solved mass flow [kg/s].

``integrate`` is the generic march (RK4 on dams, stepped uniformly in pressure; RK4 or SDIRK4
on groove bands, see ``ngt.FaceModel.stiff``), given the right-hand side and the implicit stage
of the state; ``march_full`` integrates the steady solution with its forward sensitivities
(force, stiffness, squeeze damping, locked-gas and tilt coefficients) in 23 rows, and
``check_solution`` tells whether the last march lost the steady solution.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .geometry import TWO_PI
from .ngt import FaceModel, SegmentCoeffs
from .steppers import implicit_p, rk4_step, sdirk4_step

__all__ = ["FaceMarch"]

# Rows of the full (sensitivity) state, see FaceMarch.march_full.
_NROW = 23
# Row blocks of its right-hand side: the du rows (a unit mass flow change, the uniform-gap
# response, the two squeeze responses, the tilt response and its squeeze), the squeeze-flow
# rows 11, 14, 19 (whose values are the sources of the du rows 12, 15, 20) with the du rows
# they integrate (8, 1, 17), and the pressure-perturbation integrals with their du rows.
_ROWS_DU = np.array([1, 8, 12, 15, 17, 20])
_ROWS_FLOW = np.array([11, 14, 19])
_SRC_FLOW = np.array([2, 3, 5])  # positions in _ROWS_DU of rows 12, 15, 20
_FLOW_SRC = np.array([1, 0, 4])  # positions in _ROWS_DU of rows 8, 1, 17
_ROWS_INT = np.array([5, 6, 7, 9, 10, 13, 16, 18, 21, 22])
_INT_SRC = np.array([0, 0, 0, 1, 1, 2, 3, 4, 5, 3])


class FaceMarch:
    """Marches on one ``FaceModel`` (see the module); vectorised over the gap."""

    def __init__(self, face: FaceModel) -> None:
        self.face = face
        #: Smallest p^2 met by the last ``integrate``, and the largest at its segment ends.
        self.last_u_min: np.ndarray | None = None
        self.last_u_max: np.ndarray | None = None

    def integrate(
        self, co: SegmentCoeffs, m: np.ndarray, state: np.ndarray, make_rhs: Callable,
        make_stage: Callable,
    ) -> np.ndarray:
        """March ``state`` (row 0 must be u = p^2) across the face at mass flow ``m``.

        ``make_rhs(seg_coeffs, m)`` returns ``rhs(s, y) -> dy/ds`` (s scalar or per-gap array);
        ``make_stage(seg_coeffs, m)`` returns ``stage(s, base, hg) -> (Y, F)``, the solution of
        Y = base + hg f(s, Y) (for SDIRK4 on stiff bands, see ``FaceModel.stiff``). The coefficient
        arrays and m may be subsets of the gaps. Groove bands are stepped uniformly in
        s = ln r. On a dam u is linear in s and p falls steeply where p^2 nears the exit
        pressure^2, so the dam is stepped uniformly in pressure: p = p_a + (p_b - p_a) xi,
        s(xi) = s_a + (s_b - s_a) xi (p_a + p)/(p_a + p_b), ds/dxi = 2 p (s_b - s_a)/(p_a + p_b)
        (u is then exactly quadratic in xi).
        """
        stiff = self.face.stiff(co)
        umin = state[0].real.copy()
        umax = umin.copy()
        for j, s_a, s_b in self.face.path:
            seg = self.face.segs[j]
            c = co[j]
            n = seg.n
            span = s_b - s_a
            if seg.band is None:
                rhs = make_rhs(c, m)
                u_a = state[0].real
                u_b = u_a + self.face.k * m * c[0] * span
                p_a = np.sqrt(np.maximum(u_a, 0.0))
                p_b = np.sqrt(np.maximum(u_b, 0.0))
                inv_sum = 1.0 / np.maximum(p_a + p_b, 1e-300)

                def frhs(xi, y, rhs=rhs, p_a=p_a, p_b=p_b, inv_sum=inv_sum, span=span, s_a=s_a):
                    p = p_a + (p_b - p_a) * xi
                    sv = s_a + span * xi * (p_a + p) * inv_sum
                    return rhs(sv, y) * (2.0 * span * p * inv_sum)

                dxi = 1.0 / n
                for i in range(n):
                    state = rk4_step(frhs, i * dxi, dxi, state)
                umin = np.minimum(umin, np.minimum(u_a, u_b))
                umax = np.maximum(umax, np.maximum(u_a, u_b))
                continue
            steps = self.face.steps[j]
            mask = stiff[j]
            if mask is None or not mask.any() or mask.all():
                imp = mask is not None and bool(mask.all())
                state, mn = self._band_steps(state, c, m, steps, imp, make_rhs, make_stage)
            else:
                state = state.copy()
                mn = np.empty_like(umin)
                for imp, sel in ((False, ~mask), (True, mask)):
                    c_sub = tuple(v[sel] for v in c)
                    state[:, sel], mn[sel] = self._band_steps(
                        state[:, sel], c_sub, m[sel], steps, imp, make_rhs, make_stage
                    )
            umin = np.minimum(umin, mn)
            umax = np.maximum(umax, state[0].real)
        self.last_u_min = umin
        self.last_u_max = umax  # at the segment ends
        return state

    @staticmethod
    def _band_steps(
        state: np.ndarray, c: tuple[np.ndarray, ...], m: np.ndarray,
        steps: tuple[tuple[float, float], ...], implicit: bool, make_rhs: Callable,
        make_stage: Callable,
    ) -> tuple[np.ndarray, np.ndarray]:
        """March ``state`` over one band's ``steps``, RK4 or (``implicit``) SDIRK4; returns
        the state at the band's end and the smallest p^2 met per gap."""
        umin = state[0].real.copy()
        if implicit:  # row 0 holds p instead of u on the way (see implicit_p)
            stage = make_stage(c, m)
            state = state.copy()
            state[0] = np.sqrt(np.maximum(state[0].real, 0.0))
            for s0, ds in steps:
                state = sdirk4_step(stage, s0, ds, state)
                umin = np.minimum(umin, state[0].real ** 2)
            state[0] = state[0].real ** 2
        else:
            rhs = make_rhs(c, m)
            for s0, ds in steps:
                state = rk4_step(rhs, s0, ds, state)
                umin = np.minimum(umin, state[0].real)
        return state, umin

    # -- full state: steady solution plus linearised responses -------------------------------
    def march_full(self, co: SegmentCoeffs, m: np.ndarray) -> np.ndarray:
        """Integrate the steady solution with its linear responses; returns the end state.

        Rows (d/ds with s = ln r; integrals I accumulate ``int_{s_start}^{s} ... ds``, so
        ``sign * I`` at the end is the integral from r1 to r2):
         0 u = p^2; 1 y = du/dm (homogeneous: unit change of the constant mass flow);
         2 force; 3 locked-gas K_inf; 4 locked-gas tilt K_inf; 5/6/7 integrals of y/(2p)
         with the axial (2 pi r^2), tilt (pi r^3) and local-tilt (pi r^4) weights;
         uniform gap change (phi = 1): 8 du (particular, dM = 0), 9/10 its axial/local-tilt
         integrals, 11/12/13 first-order squeeze flow (R T dM1), du1, integral (source from the
         particular du), 14/15/16 the same with the source of the homogeneous part;
         tilt gap change (phi = r): 17 du, 18 integral, 19/20/21 squeeze, 22 tilt integral of
         row 15. All responses vanish at the starting edge.
        """
        nh = m.shape[0]
        k = self.face.k
        floor2 = self.face.floor * self.face.floor
        y_state = np.zeros((_NROW, nh))
        y_state[0] = self.face.u_start
        two_pi, pi = TWO_PI, math.pi

        def weights(s):
            e1 = np.exp(s)
            e2 = e1 * e1
            return e1, e2, two_pi * e2, pi * e2 * e1, pi * e2 * e2

        def make_rhs(c, m):
            # The rows in blocks (numpy calls, not rows, are what costs):
            # du rows _ROWS_DU: d = (src - c_B r^2 y / (2p)) / A (+ the -dA/dh/A fu terms);
            # pressure-perturbation integrals _ROWS_INT: weight * y_src / (2p);
            # squeeze-flow rows 11, 14, 19: w_ax (h_eff dp + p phi).
            inv_a, aha, cb, cbh, heff = c
            km = k * m
            inv_heff = 1.0 / heff
            nc = m.shape[0]
            src = np.empty((_ROWS_DU.size, nc))
            src[0] = k

            def rhs(s, y):
                e1, e2, w_ax, w_tl, w_lo = weights(s)
                if np.ndim(e1):
                    wint = np.stack((w_ax, w_tl, w_lo, w_ax, w_lo, w_ax, w_ax, w_tl, w_tl, w_tl))
                else:
                    wint = np.array(
                        (w_ax, w_tl, w_lo, w_ax, w_lo, w_ax, w_ax, w_tl, w_tl, w_tl)
                    )[:, None]
                d = np.empty_like(y)
                sq = np.sqrt(np.maximum(y[0], floor2))
                i2sq = 0.5 / sq
                cbe = cb * e2
                fu = (km - cbe * sq) * inv_a
                d[0] = fu
                sqh = sq * inv_heff
                d[2] = w_ax * sq
                d[3] = w_ax * sqh
                d[4] = w_tl * sqh
                pp = y[_ROWS_DU] * i2sq  # dp of rows 1, 8, 12, 15, 17, 20
                src[1] = (-cbh * e2) * sq
                src[4] = src[1] * e1
                src[_SRC_FLOW] = y[_ROWS_FLOW] * (1.0 / pi)
                dd = (src - cbe * pp) * inv_a
                afu = aha * fu
                dd[1] -= afu
                dd[4] -= afu * e1
                d[_ROWS_DU] = dd
                d[_ROWS_INT] = wint * pp[_INT_SRC]
                fl = heff * pp[_FLOW_SRC]
                fl[0] += sq
                fl[2] += sq * e1
                d[_ROWS_FLOW] = w_ax * fl
                return d

            return rhs

        def make_stage(c, m):
            # The rows are solved in index order: every row depends only on rows before it
            # and (linearly, with the coefficient lam) on itself.
            inv_a, aha, cb, cbh, heff = c
            km = k * m
            km_a = km * inv_a
            inv_heff = 1.0 / heff
            floor = self.face.floor

            def stage(s, base, hg):
                e1, e2, w_ax, w_tl, w_lo = weights(s)
                yy = np.empty_like(base)
                ff = np.empty_like(base)
                cbe = cb * e2
                cbhe = cbh * e2
                sq, fu = implicit_p(base[0], hg, km_a, cbe * inv_a, floor)
                yy[0] = sq  # row 0 is p here
                i2sq = 0.5 / sq
                ff[0] = (sq - base[0]) / hg
                lam = -cbe * i2sq * inv_a
                div = 1.0 / (1.0 - hg * lam)

                def lin(r, src):  # y_r' = src + lam y_r
                    yy[r] = (base[r] + hg * src) * div
                    ff[r] = src + lam * yy[r]

                def quad(r, val):  # y_r' = val
                    ff[r] = val
                    yy[r] = base[r] + hg * val

                lin(1, k * inv_a)
                quad(2, w_ax * sq)
                quad(3, w_ax * sq * inv_heff)
                quad(4, w_tl * sq * inv_heff)
                py = yy[1] * i2sq
                quad(5, w_ax * py)
                quad(6, w_tl * py)
                quad(7, w_lo * py)
                lin(8, -cbhe * sq * inv_a - aha * fu)
                pd = yy[8] * i2sq
                quad(9, w_ax * pd)
                quad(10, w_lo * pd)
                quad(11, w_ax * (heff * pd + sq))
                lin(12, yy[11] / pi * inv_a)
                quad(13, w_ax * yy[12] * i2sq)
                quad(14, w_ax * heff * py)
                lin(15, yy[14] / pi * inv_a)
                quad(16, w_ax * yy[15] * i2sq)
                lin(17, -cbhe * sq * e1 * inv_a - aha * e1 * fu)
                pt = yy[17] * i2sq
                quad(18, w_tl * pt)
                quad(19, w_ax * (heff * pt + sq * e1))
                lin(20, yy[19] / pi * inv_a)
                quad(21, w_tl * yy[20] * i2sq)
                quad(22, w_tl * yy[15] * i2sq)
                return yy, ff

            return stage

        return self.integrate(co, m, y_state, make_rhs, make_stage)

    def check_solution(self, h: np.ndarray, u_end: np.ndarray) -> None:
        """Raise ValueError where the march at the solved mass flow (the last ``integrate``,
        ending at ``u_end``) reached the pressure floor or misses the far edge's pressure by
        more than 1e-9 (plus 1e-12 of the peak pressure): the shooting lost the solution (only
        possible marching against a band's pumping, on a face with bands pumping both ways;
        see docs/film.md)."""
        umin = self.last_u_min
        if umin is None:
            return
        p_t = math.sqrt(self.face.u_target)
        # the end pressure carries the rounding of the pressures marched through (it can be
        # the small difference of a large pumped pressure and its drop): allow for that
        tol = 1e-9 * p_t + 1e-12 * np.sqrt(np.maximum(self.last_u_max, 0.0))
        miss = np.abs(np.sqrt(np.maximum(u_end, 0.0)) - p_t) > tol
        bad = ~(umin > self.face.floor * self.face.floor) | miss
        if np.any(bad):
            hb = np.atleast_1d(h)[bad]
            raise ValueError(
                f"no steady film found at gap(s) {hb[:5]} m: shooting on the mass flow "
                f"{'inwards' if not self.face.outward else 'outwards'} against a groove band's "
                "pumping lost the solution (p^2 at the pressure floor or the far edge "
                "pressure missed); see docs/film.md, 'Shooting'"
            )
