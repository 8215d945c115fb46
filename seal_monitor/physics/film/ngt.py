"""Narrow groove theory (NGT): the pitch-averaged flow coefficients of a spiral-groove band and
the radial face model the film solvers march on.

SI units: gaps and radii [m], pressures [Pa] (u = p^2 [Pa^2]), s = ln r [-], mass flow [kg/s].
``FaceModel`` holds one (geometry, operating point) in the march's terms: the face's segments
in s, the marching direction and the step plan, and the per-gap coefficients. The steady
solution is found by ``shooting.MassFlowShooter``, the linear responses by ``march.FaceMarch``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .geometry import FaceGeometry, GrooveBand, OperatingPoint, finite_positive

__all__ = [
    "DEFAULT_STEPS_PER_UNIT_LOG_R",
    "FaceModel",
    "SegmentCoeffs",
    "StiffFlags",
    "narrow_groove_coefficients",
]

#: Per segment (outer first), arrays over the gaps: (1/A [Pa s/m^3], dA/dh / A [1/m],
#: 2 w B [m/s] and 2 w dB/dh [1/s] signed by the pumping direction, h_eff [m]); see
#: ``FaceModel.coeffs``.
SegmentCoeffs = list[tuple[np.ndarray, ...]]
#: Per segment, per gap: True where a groove band is stepped with SDIRK4 (None: never).
StiffFlags = list[np.ndarray | None]

#: Default resolution: steps per unit of ln(r) on a dam, ``_BAND_STEP_FACTOR`` times that on a
#: groove band (at least ``_MIN_STEPS`` per segment; a dam of 0.1 in ln r gets 120 steps). The
#: band that ends at the far edge of the march ends in a finer geometric tail
#: (``_band_steps_of``).
DEFAULT_STEPS_PER_UNIT_LOG_R = 1200.0
_MIN_STEPS = 24


def narrow_groove_coefficients(
    h_m: ArrayLike, depth_m: float, angle_rad: float, groove_fraction: float, viscosity_pa_s: float
):
    """Pitch-averaged flow coefficients of a spiral-groove band (narrow groove theory).

    With land gap h_r = h, groove gap h_g = h + d, groove fraction a, angle b from the
    circumferential direction and viscosity mu, the mean radial volume flux per unit
    circumference is ``q = -A dp/dr -+ B w r`` (sign by the pumping direction), with

    ``A = sin^2 b [a h_g^3 + (1-a) h_r^3] / (12 mu)
          + cos^2 b / (12 mu [a/h_g^3 + (1-a)/h_r^3])``,
    ``B = sin b cos b { [a h_g + (1-a) h_r]/2
          - [a/h_g^2 + (1-a)/h_r^2] / (2 [a/h_g^3 + (1-a)/h_r^3]) }``.

    Returns ``(A [m^3/(Pa s)], B [m], dA/dh [m^2/(Pa s)], dB/dh [-])`` as arrays over ``h_m``.
    ``depth_m = 0`` gives the plain gap: A = h^3/(12 mu), B = 0.
    """
    h = np.asarray(h_m, dtype=float)
    a = float(groove_fraction)
    mu = float(viscosity_pa_s)
    sb, cb = math.sin(angle_rad), math.cos(angle_rad)
    hg = h + float(depth_m)
    hr = h
    s1 = (a * hg**3 + (1.0 - a) * hr**3) / (12.0 * mu)
    s1h = (a * hg**2 + (1.0 - a) * hr**2) / (4.0 * mu)
    d3 = a / hg**3 + (1.0 - a) / hr**3
    d3h = -3.0 * (a / hg**4 + (1.0 - a) / hr**4)
    s2 = 1.0 / (12.0 * mu * d3)
    s2h = -d3h / (12.0 * mu * d3**2)
    big_a = sb * sb * s1 + cb * cb * s2
    big_ah = sb * sb * s1h + cb * cb * s2h
    d2 = a / hg**2 + (1.0 - a) / hr**2
    d2h = -2.0 * (a / hg**3 + (1.0 - a) / hr**3)
    m1 = 0.5 * (a * hg + (1.0 - a) * hr)
    m2 = d2 / (2.0 * d3)
    m2h = (d2h * d3 - d2 * d3h) / (2.0 * d3**2)
    big_b = sb * cb * (m1 - m2)
    big_bh = sb * cb * (0.5 - m2h)
    return big_a, big_b, big_ah, big_bh


# --------------------------------------------------------------------------------------------
# The radial face model: segments in s = ln r, marching direction, step plan, coefficients
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Segment:
    """One radial segment of the face: a groove band or (``band`` None) a dam."""

    s_hi: float  # ln r at the outer end
    s_lo: float  # ln r at the inner end
    n: int  # steps
    band: GrooveBand | None


#: Groove bands get this many times the steps per unit of ln r of a dam. Marching outwards,
#: RK4 resolves the fast damping of deviations near a band's low-pressure end less well than
#: the inward march resolved their growth (Type 28SC's outer band at sub-um gaps).
_BAND_STEP_FACTOR = 2.0

#: Geometric tail of the band that ends at the far edge (``_band_steps_of``): it replaces the
#: last _TAIL_STEPS uniform steps by steps shrinking by _TAIL_RATIO to about _TAIL_MIN.
_TAIL_STEPS = 2
_TAIL_RATIO = 2.0 / 3.0
_TAIL_MIN = 1e-3

#: A groove band is stepped with the L-stable SDIRK4 instead of the classical RK4 where the
#: bound ``lambda |ds|`` of its contraction rate per step exceeds this (RK4 is stable to 2.78).
_STIFF_LAMBDA_DS = 2.0


def _band_steps_of(s_a: float, s_b: float, n: int, last: bool) -> tuple[tuple[float, float], ...]:
    """Steps (s0, ds) across a band from s_a to s_b: n uniform ones; on the band that ends at
    the far edge the last ``_TAIL_STEPS`` of them are replaced by a geometric tail that
    shrinks by ``_TAIL_RATIO`` per step down to about ``_TAIL_MIN`` of a step. There the
    solution must meet the far edge pressure, which can be small against the pressure the
    grooves pump away per step; uniform steps then make the end pressure a saw-tooth
    function of the mass flow (spurious roots)."""
    ds = (s_b - s_a) / n
    if not last or n <= _TAIL_STEPS:
        return tuple((s_a + i * ds, ds) for i in range(n))
    nt = int(math.ceil(math.log(_TAIL_MIN) / math.log(_TAIL_RATIO)))
    w = _TAIL_RATIO ** np.arange(1, nt + 1)
    tail = w * (_TAIL_STEPS * ds / w.sum())
    n_u = n - _TAIL_STEPS
    out = [(s_a + i * ds, ds) for i in range(n_u)]
    s0 = s_a + n_u * ds
    for t in tail[:-1]:
        out.append((s0, float(t)))
        s0 += float(t)
    out.append((s0, s_b - s0))  # land exactly on s_b
    return tuple(out)


class FaceModel:
    """Radial NGT model of one (geometry, operating point); vectorised over the gap.

    The shooting marches from one edge to the other in the direction in which the band
    equation is stable: on a band ``du/ds = (K m - c(s) sqrt(u))/A`` with c = 2 w B r^2 > 0
    for inward pumping, and ``d(du)/ds = -c/(2 A sqrt(u)) du``: perturbations decay as s grows.
    Marching inwards (against that) they grow like exp(int c/(2 A p) ds), which for strongly
    pumped, low-pressure films (pumped pressure rise >> p) exceeds 1/eps: the end pressure then
    jumps from far above to below zero between neighbouring floating-point mass flows. Faces
    whose bands pump inwards are therefore marched outwards, from p(r1) = p_inner to r2, and
    faces with outward-pumping bands inwards (mixed faces by the majority of their bands).

    Attributes (SI): ``mu`` viscosity [Pa s]; ``rt`` = R T [J/kg] and ``k`` = R T / pi;
    ``omega`` speed [rad/s]; ``u_out``/``u_in`` = p^2 at r2/r1 [Pa^2]; ``segs`` the segments,
    outer first; ``outward``/``sign`` the marching direction (+1 outwards); ``path`` the
    segments in marching order as (index, s_from, s_to); ``u_start``/``u_target`` p^2 at the
    starting/far edge; ``steps`` each band's (s0, ds) steps; ``floor`` [Pa] the pressure below
    which the pumping term is frozen; ``p_min`` the smaller edge pressure [Pa].
    """

    def __init__(
        self, geom: FaceGeometry, op: OperatingPoint, steps_per_unit_log_r: float | None
    ) -> None:
        spu = DEFAULT_STEPS_PER_UNIT_LOG_R if steps_per_unit_log_r is None else steps_per_unit_log_r
        spu = finite_positive("steps_per_unit_log_r", spu)
        self.geom = geom
        self.op = op
        self.mu = op.viscosity_pa_s
        self.rt = op.gas_constant_j_per_kg_k * float(op.temperature_k)
        self.k = self.rt / math.pi
        self.omega = float(op.speed_rad_s)
        self.u_out = float(op.p_outer_pa) ** 2
        self.u_in = float(op.p_inner_pa) ** 2
        segs = []
        for r_in, r_out, band in geom.segments():
            s_hi, s_lo = math.log(r_out), math.log(r_in)
            fac = 1.0 if band is None else _BAND_STEP_FACTOR
            n = max(_MIN_STEPS, int(math.ceil((s_hi - s_lo) * spu * fac)))
            segs.append(_Segment(s_hi, s_lo, n, band))
        self.segs = tuple(segs)
        self.s_outer = math.log(geom.r_outer_m)
        self.s_inner = math.log(geom.r_inner_m)
        n_in = sum(1 for b in geom.bands if b.pumps_inward)
        #: March from r1 outwards (True) or from r2 inwards (False).
        self.outward = n_in > len(geom.bands) - n_in
        #: +1 marching outwards (ds > 0), -1 inwards.
        self.sign = 1.0 if self.outward else -1.0
        if self.outward:
            self.path = tuple((j, segs[j].s_lo, segs[j].s_hi) for j in reversed(range(len(segs))))
            self.u_start, self.u_target, self.s_start = self.u_in, self.u_out, self.s_inner
        else:
            self.path = tuple((j, segs[j].s_hi, segs[j].s_lo) for j in range(len(segs)))
            self.u_start, self.u_target, self.s_start = self.u_out, self.u_in, self.s_outer
        #: Band steps in marching order, (s0, ds) per step, see ``_band_steps_of``.
        self.steps = {
            j: _band_steps_of(s_a, s_b, segs[j].n, j == self.path[-1][0])
            for j, s_a, s_b in self.path
            if segs[j].band is not None
        }
        #: Below this pressure the pumping term is frozen (trial flows far off the solution).
        self.floor = 1e-6 * math.sqrt(max(self.u_out, self.u_in))
        self.p_min = math.sqrt(min(self.u_out, self.u_in))

    # -- coefficients -----------------------------------------------------------------------
    def coeffs(self, h: np.ndarray) -> SegmentCoeffs:
        """Per segment: (1/A, dA/dh / A, 2 w B_signed, 2 w dB/dh_signed, h_eff)."""
        out = []
        for seg in self.segs:
            b = seg.band
            if b is None:
                big_a = h**3 / (12.0 * self.mu)
                inv_a = 1.0 / big_a
                aha = 3.0 / h
                zero = np.zeros_like(h)
                out.append((inv_a, aha, zero, zero, h))
            else:
                big_a, big_b, big_ah, big_bh = narrow_groove_coefficients(
                    h, b.depth_m, b.angle_rad, b.groove_fraction, self.mu
                )
                sgn = 1.0 if b.pumps_inward else -1.0
                inv_a = 1.0 / big_a
                out.append(
                    (
                        inv_a,
                        big_ah * inv_a,
                        2.0 * self.omega * sgn * big_b,
                        2.0 * self.omega * sgn * big_bh,
                        h + b.groove_fraction * b.depth_m,
                    )
                )
        return out

    def stiff(self, co: SegmentCoeffs) -> StiffFlags:
        """Per segment: per gap, True where the band is stepped with SDIRK4 (None: never).

        The contraction rate of the band equation is lambda = c(s) / (2 A p); at the solution
        p >= min(p_inner, p_outer) on a band marched in its stable direction (u has no interior
        minimum there), so ``c(r_out) / (2 A p_min) |ds|`` bounds lambda |ds|. The choice
        depends on the gap only (not on the trial mass flow), so the residual stays smooth.
        """
        out: StiffFlags = []
        for seg, (inv_a, _aha, cb, _cbh, _heff) in zip(self.segs, co, strict=True):
            if seg.band is None or self.omega == 0.0:
                out.append(None)
                continue
            ds = (seg.s_hi - seg.s_lo) / seg.n
            bound = cb * self.sign * math.exp(2.0 * seg.s_hi) * inv_a * ds / (2.0 * self.p_min)
            out.append(bound > _STIFF_LAMBDA_DS)  # > 0 only in the stable direction
        return out
