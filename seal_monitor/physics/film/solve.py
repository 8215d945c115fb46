"""The steady film and its coefficients from narrow groove theory (the public solvers).

SI units: gaps [m], pressures [Pa absolute], forces [N], mass flows [kg/s], stiffness [N/m],
damping [N s/m], tilt [N m/rad, N m s/rad], frequencies [Hz]. ``film_coefficients`` solves
many gaps at once, ``solve_film`` one gap with its pressure profile,
``linearised_dynamic_stiffness`` the frequency response at one gap, ``hydrostatic_force_n``
the large-gap limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .geometry import TWO_PI, FaceGeometry, OperatingPoint
from .march import FaceMarch
from .ngt import FaceModel
from .shooting import MassFlowShooter
from .steppers import implicit_p

__all__ = [
    "FilmCoefficients",
    "FilmSolution",
    "film_coefficients",
    "hydrostatic_force_n",
    "linearised_dynamic_stiffness",
    "solve_film",
]


@dataclass(frozen=True)
class FilmSolution:
    """Steady film at one gap.

    Attributes
    ----------
    gap_m:
        Land gap h [m].
    r_m, p_pa:
        Radial pressure profile: radii [m] ascending from r1 to r2 and absolute pressure [Pa].
    opening_force_n:
        ``int 2 pi r p dr`` over r1..r2 [N] (absolute pressure).
    leakage_kg_s:
        Mass flow from the outer to the inner radius [kg/s] (constant along r).
    segment_bounds_m:
        Radii [m] of the segment boundaries (ascending, r1 .. r2) of the piecewise profile.
    """

    gap_m: float
    r_m: np.ndarray
    p_pa: np.ndarray
    opening_force_n: float
    leakage_kg_s: float
    segment_bounds_m: tuple[float, ...]

    @property
    def peak_pressure_pa(self) -> float:
        """Maximum film pressure [Pa] (at the groove root for inward-pumping outer grooves)."""
        return float(np.max(self.p_pa))


@dataclass(frozen=True)
class FilmCoefficients:
    """Film quantities on a set of gaps, all arrays over ``gap_m`` (SI units).

    ``stiffness_n_per_m`` is -dF/dh and ``damping_n_s_per_m`` the low-frequency squeeze damping
    C0, both from the linearised compressible NGT-Reynolds equation; ``k_inf_n_per_m`` is the
    locked-gas stiffness ``int p / h_eff dA`` (h_eff the pitch-averaged local gap).
    Tilt (local gap h - alpha r cos(theta)): ``tilt_stiffness_n_m_per_rad`` is the local
    approximation ``-pi int (dp/dh)(r) r^3 dr`` (dp/dh the response to a uniform gap change);
    ``tilt_stiffness_sector_n_m_per_rad`` solves instead each sector's radial film with the gap
    varying linearly in r (it adds the coning effect of the tilt, destabilising for an
    outside-pressurised seal, and turns negative at very small and at large gaps);
    ``tilt_damping_n_m_s_per_rad`` is the sector-wise squeeze damping of the tilting motion and
    ``tilt_k_inf_n_m_per_rad`` the locked-gas ``pi int p r^3 / h_eff dr``.
    """

    gap_m: np.ndarray
    force_n: np.ndarray
    leakage_kg_s: np.ndarray
    stiffness_n_per_m: np.ndarray
    k_inf_n_per_m: np.ndarray
    damping_n_s_per_m: np.ndarray
    tilt_stiffness_n_m_per_rad: np.ndarray
    tilt_k_inf_n_m_per_rad: np.ndarray
    tilt_damping_n_m_s_per_rad: np.ndarray
    tilt_stiffness_sector_n_m_per_rad: np.ndarray


def _validate_gaps(gaps_m: ArrayLike) -> np.ndarray:
    """``gaps_m`` as a 1-D float array; ValueError unless finite and > 0 [m]."""
    h = np.atleast_1d(np.asarray(gaps_m, dtype=float))
    if h.ndim != 1:
        raise ValueError("gaps must be a scalar or a 1-D array")
    if not (np.all(np.isfinite(h)) and np.all(h > 0.0)):
        raise ValueError("gaps must be finite and > 0 m")
    return h


def film_coefficients(
    geom: FaceGeometry,
    op: OperatingPoint,
    gaps_m: ArrayLike,
    *,
    steps_per_unit_log_r: float | None = None,
) -> FilmCoefficients:
    """Film force, leakage, stiffness, damping and tilt coefficients at each gap [SI].

    Vectorised over ``gaps_m`` (1-D array [m]): the shooting runs on all gaps at once
    (Anderson-Bjoerck regula falsi on the same residual that ``solve_film`` solves with
    brentq), then the steady solution and its linear responses are integrated together.
    """
    h = _validate_gaps(gaps_m)
    face = FaceModel(geom, op, steps_per_unit_log_r)
    co = face.coeffs(h)
    m = MassFlowShooter(face).solve_vector(h, co)
    march = FaceMarch(face)
    ys = march.march_full(co, m)
    march.check_solution(h, ys[0])
    integ = face.sign * ys  # int_{s1}^{s2} of each integral row
    y_end = ys[1]
    force = integ[2]
    kappa_a = -ys[8] / y_end
    k_s = -(integ[9] + kappa_a * integ[5])
    k_tilt_loc = -(integ[10] + kappa_a * integ[7])
    kappa_t = -ys[17] / y_end
    k_tilt = -(integ[18] + kappa_t * integ[6])
    kappa1 = -(ys[12] + kappa_a * ys[15]) / y_end
    c0 = -(integ[13] + kappa_a * integ[16] + kappa1 * integ[5])
    kappa1t = -(ys[20] + kappa_t * ys[15]) / y_end
    c_tilt = -(integ[21] + kappa_t * integ[22] + kappa1t * integ[6])
    return FilmCoefficients(
        gap_m=h,
        force_n=force,
        leakage_kg_s=m,
        stiffness_n_per_m=k_s,
        k_inf_n_per_m=integ[3],
        damping_n_s_per_m=c0,
        tilt_stiffness_n_m_per_rad=k_tilt_loc,
        tilt_k_inf_n_m_per_rad=integ[4],
        tilt_damping_n_m_s_per_rad=c_tilt,
        tilt_stiffness_sector_n_m_per_rad=k_tilt,
    )


def solve_film(
    geom: FaceGeometry,
    op: OperatingPoint,
    gap_m: float,
    *,
    steps_per_unit_log_r: float | None = None,
) -> FilmSolution:
    """Steady narrow-groove film at one land gap ``gap_m`` [m].

    Shoots on the inward mass flow with ``scipy.optimize.brentq``: the profile is integrated
    from one edge pressure and the mass flow adjusted until it meets the other. The march runs
    in the direction in which the groove bands' equation is stable (outwards from
    p(r1) = p_inner for inward-pumping grooves, inwards from p(r2) = p_outer for outward-pumping
    ones; docs/film.md, "Shooting"). On groove bands (RK4, or SDIRK4 where stiff, in s = ln r
    on u = p^2) ``du/ds = (m' R T / pi - 2 B w r^2 p) / A``; on the dam u is linear in ln r.
    For several gaps call it in a loop or use ``film_coefficients`` / ``GasFilm``.
    """
    h = float(_validate_gaps(gap_m)[0]) if np.ndim(gap_m) == 0 else None
    if h is None:
        raise ValueError("solve_film takes one gap; use film_coefficients for arrays")
    face = FaceModel(geom, op, steps_per_unit_log_r)
    shooter = MassFlowShooter(face)
    m = shooter.solve_brentq(h)
    hv = np.array([h])
    co = face.coeffs(hv)
    _, (rec_s, rec_u) = shooter.march_base(co, np.array([m]), record=True)
    s = np.array(rec_s)
    u = np.array([v[0] for v in rec_u])
    order = np.argsort(s, kind="stable")
    r = np.exp(s[order])
    p = np.sqrt(np.maximum(u[order], 0.0))
    march = FaceMarch(face)
    ys = march.march_full(co, np.array([m]))
    march.check_solution(hv, ys[0])
    force = float(ys[2][0] * face.sign)
    bounds = sorted({seg_r for r_in, r_out, _ in geom.segments() for seg_r in (r_in, r_out)})
    return FilmSolution(
        gap_m=h,
        r_m=r,
        p_pa=p,
        opening_force_n=force,
        leakage_kg_s=float(m),
        segment_bounds_m=tuple(bounds),
    )


def hydrostatic_force_n(geom: FaceGeometry, op: OperatingPoint) -> float:
    """Large-gap limit of the opening force [N]: p^2 linear in ln r across the face.

    As h -> infinity the groove pumping and the groove's extra conductance vanish relative to
    the land flow, so F(h) decreases monotonically towards this value (above the average of
    the two pressures times the face area for p_outer > p_inner).
    """
    s2, s1 = math.log(geom.r_outer_m), math.log(geom.r_inner_m)
    p2, p1 = float(op.p_outer_pa), float(op.p_inner_pa)
    # p^2 = p1^2 + (p2^2 - p1^2) (s - s1)/(s2 - s1); integrate in p (smooth, unlike in s near
    # a low exit pressure): s(p) = s1 + (s2 - s1) (p - p1)(p + p1)/(p2^2 - p1^2),
    # ds/dp = 2 p (s2 - s1)/(p2^2 - p1^2). Gauss-Legendre, 48 points: exact to rounding.
    xg, wg = np.polynomial.legendre.leggauss(48)
    if p2 == p1:
        return float(p2 * geom.face_area_m2)
    p = 0.5 * (p2 + p1) + 0.5 * (p2 - p1) * xg
    s = s1 + (s2 - s1) * (p - p1) * (p + p1) / (p2 * p2 - p1 * p1)
    dsdp = 2.0 * p * (s2 - s1) / (p2 * p2 - p1 * p1)
    integrand = TWO_PI * np.exp(2.0 * s) * p * dsdp
    return float(0.5 * (p2 - p1) * np.sum(wg * integrand))


def linearised_dynamic_stiffness(
    geom: FaceGeometry,
    op: OperatingPoint,
    gap_m: float,
    freq_hz: ArrayLike,
    *,
    steps_per_unit_log_r: float | None = None,
) -> np.ndarray:
    """Complex axial film stiffness dF/dh(i 2 pi f) from the linearised NGT-Reynolds equation.

    Frequency-domain solution of the unsteady NGT-averaged compressible Reynolds equation for
    a small harmonic uniform gap change ``dh exp(i w t)`` about the steady film at ``gap_m``:
    ``d(dM)/ds = (2 pi r^2 / R T) i w (h_eff dp + p dh)`` with the linearised flow law, both
    edge pressures fixed. Returns ``K(f) = -dF/dh`` (complex, same shape as ``freq_hz``):
    the real part is the dynamic stiffness [N/m], the imaginary part divided by 2 pi f the
    damping [N s/m]. Used to check the Maxwell-Zener form of ``GasFilm.dynamic_stiffness``.
    Shooting in the frequency domain: at squeeze numbers above a few thousand the result loses
    accuracy and is returned as NaN.
    """
    h = float(gap_m)
    f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    face = FaceModel(geom, op, steps_per_unit_log_r)
    hv = np.array([h])
    co = face.coeffs(hv)
    m = MassFlowShooter(face).solve_brentq(h)
    lam = 1j * TWO_PI * f  # shape (nf,)
    nf = lam.shape[0]
    # rows: 0 u (real, broadcast), 1 du particular, 2 dM*RT particular, 3 du homogeneous,
    # 4 dM*RT homogeneous, 5/6 force integrals of particular/homogeneous.
    st = np.zeros((7, nf), dtype=complex)
    st[0] = face.u_start
    st[4] = face.rt  # unit dM (kg/s) in the homogeneous solution
    k = face.k
    pi = math.pi
    floor = face.floor

    def make_rhs(c, mm):
        inv_a, aha, cb, cbh, heff = (float(v[0]) for v in c)
        km = k * float(mm[0])

        def rhs(s, y):
            e2 = np.exp(2.0 * s)
            d = np.empty_like(y)
            sq = np.sqrt(np.maximum(y[0].real, floor * floor))
            i2sq = 0.5 / sq
            cbe = cb * e2
            fu = (km - cbe * sq) * inv_a
            d[0] = fu
            d[1] = (y[2] / pi - cbe * y[1] * i2sq - cbh * e2 * sq) * inv_a - aha * fu
            d[2] = TWO_PI * e2 * lam * (heff * y[1] * i2sq + sq)
            d[3] = (y[4] / pi - cbe * y[3] * i2sq) * inv_a
            d[4] = TWO_PI * e2 * lam * heff * y[3] * i2sq
            d[5] = TWO_PI * e2 * y[1] * i2sq
            d[6] = TWO_PI * e2 * y[3] * i2sq
            return d

        return rhs

    def make_stage(c, mm):
        # rows (1, 2) and (3, 4) are coupled pairs, solved together (2 x 2, by elimination)
        inv_a, aha, cb, cbh, heff = (float(v[0]) for v in c)
        km = k * float(mm[0])

        def stage(s, base, hg):
            e2 = math.exp(2.0 * s)
            cbe = cb * e2
            yy = np.empty_like(base)
            ff = np.empty_like(base)
            sq, fu = implicit_p(base[0].real, hg, km * inv_a, cbe * inv_a, floor)
            yy[0] = sq  # row 0 is p here
            i2sq = 0.5 / sq
            ff[0] = (sq - base[0].real) / hg
            lam_u = -cbe * i2sq * inv_a
            alpha = TWO_PI * e2 * lam * heff * i2sq
            det = 1.0 - hg * lam_u - hg * hg * inv_a * alpha / pi
            src1 = -cbh * e2 * sq * inv_a - aha * fu
            beta = TWO_PI * e2 * lam * sq
            yy[1] = (base[1] + hg * src1 + hg * inv_a / pi * (base[2] + hg * beta)) / det
            ff[2] = alpha * yy[1] + beta
            yy[2] = base[2] + hg * ff[2]
            ff[1] = yy[2] * inv_a / pi + src1 + lam_u * yy[1]
            yy[3] = (base[3] + hg * inv_a / pi * base[4]) / det
            ff[4] = alpha * yy[3]
            yy[4] = base[4] + hg * ff[4]
            ff[3] = yy[4] * inv_a / pi + lam_u * yy[3]
            ff[5] = TWO_PI * e2 * yy[1] * i2sq
            ff[6] = TWO_PI * e2 * yy[3] * i2sq
            yy[5] = base[5] + hg * ff[5]
            yy[6] = base[6] + hg * ff[6]
            return yy, ff

        return stage

    st = FaceMarch(face).integrate(co, np.array([float(m)]), st, make_rhs, make_stage)
    with np.errstate(all="ignore"):
        kappa = -st[1] / st[3]
        dfdh = face.sign * (st[5] + kappa * st[6])  # int_{s1}^{s2}
        # the homogeneous solution grows like exp(sqrt(squeeze number)); where the two terms
        # cancel to less than ~1e-6 of their size the shooting has lost its accuracy
        size = np.abs(st[5]) + np.abs(kappa * st[6])
        lost = ~np.isfinite(size) | ~(np.abs(dfdh) > 1e-6 * size)
    out = np.where(lost, np.nan, -dfdh)
    return out.reshape(np.shape(freq_hz)) if np.ndim(freq_hz) else out[0]
