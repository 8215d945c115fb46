"""Gas film of a spiral-groove face seal from its geometry: narrow groove theory (NGT).

SI units throughout (m, Pa absolute, K, rad/s, kg/s, N, N/m, N s/m, N m/rad). The formulation,
the sign conventions and the numbers obtained for the paper's seals are in ``docs/film.md``.

Sign conventions
----------------
* Radius r from the seal axis; the face spans ``r_inner_m <= r <= r_outer_m``. The outer radius
  is the high-pressure side in the paper's seals (``p_outer_pa`` > ``p_inner_pa``), but any
  pressures are accepted.
* The gap h is the land (ridge) gap: the axial distance between the flat face and the ungrooved
  land of the grooved face. A groove of depth d has the local gap h + d.
* ``OperatingPoint.speed_rad_s`` is the magnitude of the relative rotation speed of the faces.
  Each ``GrooveBand`` pumps in the direction of its ``pumps_inward`` flag (towards the dam: inwards
  for grooves at the outer radius), i.e. the spiral is assumed to be handed for the sense of
  rotation; the pumping raises the pressure at the groove root above the pressure of the edge
  the band starts from.
* Leakage mass flow is positive from the outer to the inner radius.
* The opening force is the integral of the absolute film pressure over the face,
  ``F = int 2 pi r p dr`` from r1 to r2; it balances the closing force of ``closing_force_n``,
  which is written in absolute pressures as well.
* Stiffness is ``K = -dF/dh`` (positive for a stable film); damping ``C`` is defined by
  ``F = F_s(h) - C dh/dt`` at low frequency (positive).
* Tilt: local gap ``h - alpha r cos(theta)``; the tilt stiffness and damping are the restoring
  moment per unit tilt angle and per unit tilt rate (positive when restoring).

Model
-----
Narrow groove theory (Muijderman; Vohr & Chow; Gabriel 1994): the grooved band is replaced by a
smooth band with pitch-averaged flow coefficients A (pressure flow) and B (groove pumping) for an
isothermal ideal gas without slip. On a band ``m' = 2 pi r p / (R T) (A dp/dr + B w r)`` is the
constant inward mass flow; on an ungrooved dam B = 0 and p^2 is linear in ln r. The mass flow
is found by shooting from one edge to the other, in the direction in which the band equation
is stable (outwards for inward-pumping grooves; RK4, or SDIRK4 where that is stiff; see
``docs/film.md``, "Shooting"). Stiffness, squeeze damping and the tilt
coefficients come from the linearised compressible (NGT-averaged) Reynolds equation, integrated
alongside the steady solution (forward sensitivities), not from differences of noisy solves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from seal_monitor.physics import gas as _gas

__all__ = [
    "TABLE_NAMES",
    "FaceGeometry",
    "FilmCoefficients",
    "FilmSolution",
    "FilmTable",
    "GasFilm",
    "GrooveBand",
    "OperatingPoint",
    "PaperSeal",
    "Reynolds2DSolution",
    "closing_force_n",
    "eval_table",
    "film_coefficients",
    "KIND_LOG",
    "KIND_SCALED",
    "eval_row",
    "hermite_eval",
    "hydrostatic_force_n",
    "linearised_dynamic_stiffness",
    "narrow_groove_coefficients",
    "paper_seal",
    "rpm_to_rad_s",
    "solve_film",
    "solve_reynolds_2d",
]

_TWO_PI = 2.0 * math.pi

#: Default resolution: steps per unit of ln(r) on a dam, ``_BAND_STEP_FACTOR`` times that on a
#: groove band (at least ``_MIN_STEPS`` per segment; a dam of 0.1 in ln r gets 120 steps). The
#: band that ends at the far edge of the march ends in a finer geometric tail
#: (``_band_steps_of``).
DEFAULT_STEPS_PER_UNIT_LOG_R = 1200.0
_MIN_STEPS = 24


def rpm_to_rad_s(rpm: float) -> float:
    """Convert a rotational speed in revolutions per minute to rad/s."""
    return float(rpm) * _TWO_PI / 60.0


def _finite_positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


# --------------------------------------------------------------------------------------------
# Geometry and operating point
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GrooveBand:
    """A radial band of spiral grooves.

    Attributes
    ----------
    r_inner_m, r_outer_m:
        Radial extent of the band [m].
    angle_rad:
        Spiral (groove) angle measured from the circumferential direction [rad], in (0, pi/2).
    depth_m:
        Groove depth below the land [m].
    groove_fraction:
        a = groove width / (groove width + ridge width), in (0, 1). Ridge/groove width ratio
        b1/b2 gives a = 1 / (1 + b1/b2): b1/b2 = 1 gives 0.5, b1/b2 = 5.85 gives 1/6.85.
    pumps_inward:
        Direction of the groove pumping (towards the dam): True for grooves at the outer radius.
    """

    r_inner_m: float
    r_outer_m: float
    angle_rad: float
    depth_m: float
    groove_fraction: float
    pumps_inward: bool = True

    def __post_init__(self) -> None:
        r_in = _finite_positive("r_inner_m", self.r_inner_m)
        r_out = _finite_positive("r_outer_m", self.r_outer_m)
        if not r_out > r_in:
            raise ValueError(f"groove band needs r_outer_m > r_inner_m, got {r_in} .. {r_out}")
        b = float(self.angle_rad)
        if not (math.isfinite(b) and 0.0 < b < 0.5 * math.pi):
            raise ValueError(f"angle_rad must lie in (0, pi/2), got {self.angle_rad!r}")
        _finite_positive("depth_m", self.depth_m)
        a = float(self.groove_fraction)
        if not (math.isfinite(a) and 0.0 < a < 1.0):
            raise ValueError(f"groove_fraction must lie in (0, 1), got {self.groove_fraction!r}")


@dataclass(frozen=True)
class FaceGeometry:
    """Seal face: an annulus r1..r2 with groove bands; radii not covered by a band are dam.

    Attributes
    ----------
    r_inner_m, r_outer_m:
        Inner radius r1 and outer radius r2 of the sealing face [m].
    r_balance_m:
        Balance radius rB (secondary seal / O-ring diameter) [m], used by ``closing_force_n``.
    bands:
        Groove bands (any order, non-overlapping, inside r1..r2).
    n_grooves:
        Number of grooves (narrow groove theory is the limit of many grooves and does not use
        it; kept for reports and for finite-groove checks).
    """

    r_inner_m: float
    r_outer_m: float
    r_balance_m: float
    bands: tuple[GrooveBand, ...] = ()
    n_grooves: int = 0

    def __post_init__(self) -> None:
        r1 = _finite_positive("r_inner_m", self.r_inner_m)
        r2 = _finite_positive("r_outer_m", self.r_outer_m)
        _finite_positive("r_balance_m", self.r_balance_m)
        if not r2 > r1:
            raise ValueError(f"need r_outer_m > r_inner_m, got {r1} .. {r2}")
        bands = tuple(self.bands)
        object.__setattr__(self, "bands", bands)
        for b in bands:
            if not isinstance(b, GrooveBand):
                raise TypeError(f"bands must be GrooveBand instances, got {type(b).__name__}")
            tol = 1e-12 * r2
            if b.r_inner_m < r1 - tol or b.r_outer_m > r2 + tol:
                raise ValueError(
                    f"groove band {b.r_inner_m}..{b.r_outer_m} m outside the face {r1}..{r2} m"
                )
        srt = sorted(bands, key=lambda b: b.r_inner_m)
        for lo, hi in zip(srt[:-1], srt[1:], strict=True):
            if hi.r_inner_m < lo.r_outer_m - 1e-12 * r2:
                raise ValueError("groove bands overlap")
        if int(self.n_grooves) < 0:
            raise ValueError("n_grooves must be >= 0")

    @property
    def face_area_m2(self) -> float:
        """Area of the sealing face pi (r2^2 - r1^2) [m^2]."""
        return math.pi * (self.r_outer_m**2 - self.r_inner_m**2)

    def segments(self) -> tuple[tuple[float, float, GrooveBand | None], ...]:
        """Radial segments ``(r_in, r_out, band or None for dam)`` from the outer edge inwards."""
        r1, r2 = float(self.r_inner_m), float(self.r_outer_m)
        tol = 1e-12 * r2
        segs: list[tuple[float, float, GrooveBand | None]] = []
        r = r2
        for b in sorted(self.bands, key=lambda b: -b.r_outer_m):
            r_top = min(float(b.r_outer_m), r2)
            if r - r_top > tol:
                segs.append((r_top, r, None))
            r_bot = max(float(b.r_inner_m), r1)
            segs.append((r_bot, r_top, b))
            r = r_bot
        if r - r1 > tol:
            segs.append((r1, r, None))
        return tuple(segs)


@dataclass(frozen=True)
class OperatingPoint:
    """Operating point of the seal.

    Attributes
    ----------
    p_outer_pa, p_inner_pa:
        Absolute pressures at the outer (r2) and inner (r1) radius [Pa].
    temperature_k:
        Film temperature [K] (isothermal film).
    speed_rad_s:
        Relative rotational speed of the faces [rad/s] (>= 0; see ``rpm_to_rad_s``).
    gas:
        ``"air"`` or ``"natural_gas"`` (see ``seal_monitor.physics.gas``).
    """

    p_outer_pa: float
    p_inner_pa: float
    temperature_k: float
    speed_rad_s: float
    gas: str = "air"

    def __post_init__(self) -> None:
        _finite_positive("p_outer_pa", self.p_outer_pa)
        _finite_positive("p_inner_pa", self.p_inner_pa)
        w = float(self.speed_rad_s)
        if not (math.isfinite(w) and w >= 0.0):
            raise ValueError(f"speed_rad_s must be finite and >= 0, got {self.speed_rad_s!r}")
        _gas.viscosity_pa_s(self.gas, self.temperature_k)  # validates gas and temperature

    @property
    def viscosity_pa_s(self) -> float:
        """Dynamic viscosity of the gas at the film temperature [Pa s]."""
        return float(_gas.viscosity_pa_s(self.gas, self.temperature_k))

    @property
    def gas_constant_j_per_kg_k(self) -> float:
        """Specific gas constant [J/(kg K)]."""
        return _gas.specific_gas_constant(self.gas)


def closing_force_n(geom: FaceGeometry, op: OperatingPoint, spring_force_n: float = 0.0) -> float:
    """Hydraulic closing force on the floating ring plus springs [N].

    ``F = p2 pi (r2^2 - rB^2) + p1 pi (rB^2 - r1^2) + F_spring`` with absolute pressures: the
    outer pressure acts on the back of the ring from rB to r2, the inner pressure from r1 to rB.
    """
    r1, r2, rb = geom.r_inner_m, geom.r_outer_m, geom.r_balance_m
    p2, p1 = op.p_outer_pa, op.p_inner_pa
    return float(
        p2 * math.pi * (r2**2 - rb**2) + p1 * math.pi * (rb**2 - r1**2) + float(spring_force_n)
    )


# --------------------------------------------------------------------------------------------
# The paper's seals
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PaperSeal:
    """A seal of the paper (Tables 2 and 3): geometry, operating point and the table's values."""

    name: str
    geometry: FaceGeometry
    operating_point: OperatingPoint
    closing_force_table_n: float | None
    equilibrium_gap_table_m: float


def paper_seal(name: str) -> PaperSeal:
    """Geometry and operating point of ``"n370"``, ``"type28sc"`` (Table 3) or ``"nc63"``.

    Type 28SC has two consecutive groove bands; the table lists "groove radius 50.15 / 46.4 mm,
    angle 21 / 6.5 deg, depth 5 / 12.5 um", read column-wise: the outer band 50.15..54.18 mm has
    21 deg and 5 um, the inner band 46.4..50.15 mm 6.5 deg and 12.5 um; b1/b2 = 5.85 applies to
    both (a = 1/6.85). NC-6.3 (Table 2) has no closing force in the table.
    """
    deg = math.pi / 180.0
    mm, um, mpa = 1e-3, 1e-6, 1e6
    if name == "n370":
        band = GrooveBand(101.0 * mm, 112.5 * mm, 15.0 * deg, 7.0 * um, 0.5)
        geom = FaceGeometry(89.85 * mm, 112.5 * mm, 94.5 * mm, (band,), 12)
        op = OperatingPoint(6.180 * mpa, 0.101 * mpa, 298.0, rpm_to_rad_s(5500.0), "air")
        return PaperSeal(name, geom, op, 74.843e3, 2.2 * um)
    if name == "type28sc":
        a = 1.0 / 6.85
        outer = GrooveBand(50.15 * mm, 54.18 * mm, 21.0 * deg, 5.0 * um, a)
        inner = GrooveBand(46.4 * mm, 50.15 * mm, 6.5 * deg, 12.5 * um, a)
        geom = FaceGeometry(41.35 * mm, 54.18 * mm, 42.6 * mm, (outer, inner), 8)
        op = OperatingPoint(0.1186 * mpa, 0.101 * mpa, 394.0, rpm_to_rad_s(30000.0), "natural_gas")
        return PaperSeal(name, geom, op, 0.454e3, 10.3 * um)
    if name == "nc63":
        band = GrooveBand(85.0 * mm, 94.0 * mm, 15.0 * deg, 7.0 * um, 0.5)
        geom = FaceGeometry(75.0 * mm, 94.0 * mm, 78.85 * mm, (band,), 12)
        op = OperatingPoint(5.2 * mpa, 0.1 * mpa, 298.0, rpm_to_rad_s(7300.0), "air")
        return PaperSeal(name, geom, op, None, 2.5 * um)
    raise ValueError(f"unknown paper seal {name!r}: expected 'n370', 'type28sc' or 'nc63'")


# --------------------------------------------------------------------------------------------
# Narrow groove theory coefficients
# --------------------------------------------------------------------------------------------


def narrow_groove_coefficients(
    h_m, depth_m: float, angle_rad: float, groove_fraction: float, viscosity_pa_s: float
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
# The radial model: segments, RK4 / SDIRK4 marching, shooting
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Segment:
    s_hi: float  # ln r at the outer end
    s_lo: float  # ln r at the inner end
    n: int  # steps
    band: GrooveBand | None


# Rows of the full (sensitivity) state, see _Model.march_full.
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

# L-stable, stiffly accurate singly diagonally implicit Runge-Kutta method of order 4
# (Hairer & Wanner, Solving ODEs II, Sec. IV.6, "SDIRK4", gamma = 1/4).
_SDIRK_GAMMA = 0.25
_SDIRK_C = (0.25, 0.75, 11.0 / 20.0, 0.5, 1.0)
_SDIRK_A = (
    (),
    (0.5,),
    (17.0 / 50.0, -1.0 / 25.0),
    (371.0 / 1360.0, -137.0 / 2720.0, 15.0 / 544.0),
    (25.0 / 24.0, -49.0 / 48.0, 125.0 / 16.0, -85.0 / 12.0),
)


def _rk4_step(rhs, s0: float, ds: float, y):
    k1 = rhs(s0, y)
    k2 = rhs(s0 + 0.5 * ds, y + (0.5 * ds) * k1)
    k3 = rhs(s0 + 0.5 * ds, y + (0.5 * ds) * k2)
    k4 = rhs(s0 + ds, y + ds * k3)
    return y + (ds / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _sdirk4_step(stage, s0: float, ds: float, y):
    """One SDIRK4 step; ``stage(s, base, hg) -> (Y, F)`` solves Y = base + hg f(s, Y)."""
    hg = _SDIRK_GAMMA * ds
    fs: list = []
    yi = y
    for ci, ai in zip(_SDIRK_C, _SDIRK_A, strict=True):
        base = y
        for aij, fj in zip(ai, fs, strict=False):
            base = base + (aij * ds) * fj
        yi, fi = stage(s0 + ci * ds, base, hg)
        fs.append(fi)
    return yi  # stiffly accurate: the last stage is the step's result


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


def _implicit_p(base, hg, km_a, cbe_a, floor: float):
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


class _Model:
    """Radial NGT model of one (geometry, operating point); vectorised over the gap.

    The shooting marches from one edge to the other in the direction in which the band
    equation is stable: on a band ``du/ds = (K m - c(s) sqrt(u))/A`` with c = 2 w B r^2 > 0
    for inward pumping, and ``d(du)/ds = -c/(2 A sqrt(u)) du``: perturbations decay as s grows.
    Marching inwards (against that) they grow like exp(int c/(2 A p) ds), which for strongly
    pumped, low-pressure films (pumped pressure rise >> p) exceeds 1/eps: the end pressure then
    jumps from far above to below zero between neighbouring floating-point mass flows. Faces
    whose bands pump inwards are therefore marched outwards, from p(r1) = p_inner to r2, and
    faces with outward-pumping bands inwards (mixed faces by the majority of their bands).
    """

    def __init__(
        self, geom: FaceGeometry, op: OperatingPoint, steps_per_unit_log_r: float | None
    ) -> None:
        spu = DEFAULT_STEPS_PER_UNIT_LOG_R if steps_per_unit_log_r is None else steps_per_unit_log_r
        spu = _finite_positive("steps_per_unit_log_r", spu)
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
        #: Smallest p^2 met by the last ``integrate``, and the largest at its segment ends.
        self.last_u_min: np.ndarray | None = None
        self.last_u_max: np.ndarray | None = None

    # -- coefficients -----------------------------------------------------------------------
    def coeffs(self, h: np.ndarray) -> list[tuple[np.ndarray, ...]]:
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

    def stiff(self, co) -> list[np.ndarray | None]:
        """Per segment: per gap, True where the band is stepped with SDIRK4 (None: never).

        The contraction rate of the band equation is lambda = c(s) / (2 A p); at the solution
        p >= min(p_inner, p_outer) on a band marched in its stable direction (u has no interior
        minimum there), so ``c(r_out) / (2 A p_min) |ds|`` bounds lambda |ds|. The choice
        depends on the gap only (not on the trial mass flow), so the residual stays smooth.
        """
        out: list[np.ndarray | None] = []
        for seg, (inv_a, _aha, cb, _cbh, _heff) in zip(self.segs, co, strict=True):
            if seg.band is None or self.omega == 0.0:
                out.append(None)
                continue
            ds = (seg.s_hi - seg.s_lo) / seg.n
            bound = cb * self.sign * math.exp(2.0 * seg.s_hi) * inv_a * ds / (2.0 * self.p_min)
            out.append(bound > _STIFF_LAMBDA_DS)  # > 0 only in the stable direction
        return out

    # -- steady state: u = p^2 -----------------------------------------------------------------
    def _band_u(self, u, km, inv_a, cb, steps, implicit: bool, rec):
        """March u over one band (``steps``: (s0, ds) pairs, see ``_band_steps_of``): RK4 or
        SDIRK4. Returns u at the band's end; appends the nodes to ``rec`` = (s list, u list)
        if given."""
        floor = self.floor
        if implicit:  # in p, see _implicit_p
            km_a = km * inv_a
            cb_a = cb * inv_a

            def stage(s, base, hg):
                cbe_a = cb_a * math.exp(2.0 * s)
                p, _fu = _implicit_p(base, hg, km_a, cbe_a, floor)
                return p, (p - base) / hg

            p = np.sqrt(np.maximum(u, 0.0))
            for s0, ds in steps:
                p = _sdirk4_step(stage, s0, ds, p)
                if rec is not None:
                    rec[0].append(s0 + ds)
                    rec[1].append(p * p)
            return p * p

        def f(s, uu):
            sq = np.sqrt(np.maximum(uu, floor * floor))
            return (km - cb * math.exp(2.0 * s) * sq) * inv_a

        for s0, ds in steps:
            u = _rk4_step(f, s0, ds, u)
            if rec is not None:
                rec[0].append(s0 + ds)
                rec[1].append(u.copy())
        return u

    def march_base(self, co, m: np.ndarray, record: bool = False, stiff=None):
        """Integrate u = p^2 across the face at inward mass flow m [kg/s] (array over gaps).

        From the starting edge (``self.path``) to the other one. Returns
        ``(u_end, (s_nodes, u_nodes))``; the nodes are recorded only when
        ``record`` (single gap). Below a pressure floor the pumping term is frozen, so trial
        mass flows far off the solution stay finite (their residual simply has a definite sign).
        """
        if stiff is None:
            stiff = self.stiff(co)
        k = self.k
        u = np.full(m.shape, self.u_start)
        rec = ([self.s_start], [u.copy()]) if record else None
        for j, s_a, s_b in self.path:
            seg = self.segs[j]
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
            steps = self.steps[j]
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
        return self.sign * (math.sqrt(self.u_target) - p_end)

    def residual(self, co, m: np.ndarray, stiff=None) -> np.ndarray:
        """Shooting residual [Pa], strictly decreasing in m: p(r1) - p_inner marching
        inwards, p_outer - p(r2) marching outwards (p = sign(u) sqrt(|u|))."""
        return self._end_residual(self.march_base(co, m, stiff=stiff)[0])

    def _flow_scale(self, co, du: np.ndarray) -> np.ndarray:
        """Mass flow that drops u by ``du`` through the whole face as pure pressure flow."""
        res = np.zeros_like(du)
        for seg, (inv_a, *_rest) in zip(self.segs, co, strict=True):
            res = res + (seg.s_hi - seg.s_lo) * inv_a
        return du / (self.k * res)

    def _pump_scale(self, co, nh: int) -> np.ndarray:
        """|Mass flow| the grooves pump at the far edge pressure (K m = c p, no gradient), over
        the bands pumping along the march."""
        p_t = math.sqrt(self.u_target)
        out = np.zeros(nh)
        for seg, (_inv_a, _aha, cb, *_rest) in zip(self.segs, co, strict=True):
            if seg.band is not None:
                e2 = math.exp(2.0 * (seg.s_hi if self.outward else seg.s_lo))
                out = np.maximum(out, np.maximum(self.sign * cb, 0.0) * e2 * p_t / self.k)
        return out

    def _dam_scale(self, co, nh: int) -> np.ndarray:
        """Mass flow (times ``sign``) through the dams when the bands pumping along the march
        build their zero-flow pressure rise (dp/ds = -c/(2A), exact at m = 0) on top of the far
        edge's pressure."""
        p_g = np.full(nh, math.sqrt(self.u_target))
        res = np.zeros(nh)
        for seg, (inv_a, _aha, cb, *_rest) in zip(self.segs, co, strict=True):
            if seg.band is None:
                res = res + (seg.s_hi - seg.s_lo) * inv_a
            else:
                de2 = math.exp(2.0 * seg.s_hi) - math.exp(2.0 * seg.s_lo)
                p_g = p_g + np.maximum(0.25 * self.sign * cb * inv_a * de2, 0.0)
        with np.errstate(divide="ignore"):
            return np.where(res > 0.0, (p_g * p_g - self.u_start) / (self.k * res), np.inf)

    def start_flow(self, co, nh: int) -> np.ndarray:
        """First guess of the mass flow [kg/s]. With sign = +1 marching outwards, -1 inwards,
        sign * m0 is the larger of sign * (pure pressure flow) and the smaller of two pumped
        estimates: the flow the grooves pump at the far edge's pressure (the root where the
        pumped film relaxes to K m = c p) and the flow through the dams under the grooves'
        zero-flow pressure rise (the root where the pumping dominates without relaxing).
        Trial flows too far towards the marching direction's "too small" side let the pumped
        film collapse to the pressure floor, where the residual is flat."""
        flow = self.sign * self._flow_scale(co, np.full(nh, self.u_out - self.u_in))
        pumped = np.minimum(self._pump_scale(co, nh), self._dam_scale(co, nh))
        return self.sign * np.maximum(flow, pumped)

    def bracket(self, co, nh: int, stiff=None):
        """Mass flow brackets: ``(lo, hi, g_lo, g_hi)`` with g_lo >= 0 >= g_hi.

        From ``start_flow`` m0, stepping away from it by 1/4, 1, 4, ... times |m0| (below a
        positive m0 geometrically, m0 / (1 + step / m0), at first) until the residual changes
        sign; each step marches only the gaps still searching."""
        if stiff is None:
            stiff = self.stiff(co)
        m0 = self.start_flow(co, nh)
        g0 = self.residual(co, m0, stiff)
        flow = self._flow_scale(co, np.full(nh, max(self.u_in, self.u_out)))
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
    def _subset(co, stiff, idx):
        """Coefficients and stiffness flags of the gaps ``idx``."""
        co_s = [tuple(v[idx] for v in c) for c in co]
        st_s = [None if f is None else f[idx] for f in stiff]
        return co_s, st_s

    def solve_vector(self, h: np.ndarray, co=None) -> np.ndarray:
        """Inward mass flow [kg/s] for every gap in ``h`` at once.

        Anderson-Bjoerck (bracketing regula falsi) on the shooting residual, element-wise,
        from the brackets of ``bracket``; it converges superlinearly and never leaves the
        bracket. Each iteration marches only the gaps not yet converged.
        """
        if co is None:
            co = self.coeffs(h)
        stiff = self.stiff(co)
        a, b, fa, fb = self.bracket(co, h.shape[0], stiff)
        width0 = np.maximum(b - a, 1e-300)
        tol_g = 1e-13 * math.sqrt(self.u_target)  # [Pa] (the test asks 1e-12)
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
        co = self.coeffs(hv)
        stiff = self.stiff(co)
        lo, hi, g_lo, g_hi = self.bracket(co, 1, stiff)
        if g_lo[0] == 0.0:
            return float(lo[0])
        if g_hi[0] == 0.0:
            return float(hi[0])

        def resid(mm: float) -> float:
            return float(self.residual(co, np.array([mm]), stiff)[0])

        width = float(hi[0] - lo[0])
        return float(
            brentq(resid, float(lo[0]), float(hi[0]), xtol=1e-15 * width, rtol=1e-15, maxiter=300)
        )

    def check_solution(self, h: np.ndarray, u_end: np.ndarray) -> None:
        """Raise ValueError where the march at the solved mass flow (the last ``integrate``,
        ending at ``u_end``) reached the pressure floor or misses the far edge's pressure by
        more than 1e-9 (plus 1e-12 of the peak pressure): the shooting lost the solution (only
        possible marching against a band's pumping, on a face with bands pumping both ways;
        see docs/film.md)."""
        umin = self.last_u_min
        if umin is None:
            return
        p_t = math.sqrt(self.u_target)
        # the end pressure carries the rounding of the pressures marched through (it can be
        # the small difference of a large pumped pressure and its drop): allow for that
        tol = 1e-9 * p_t + 1e-12 * np.sqrt(np.maximum(self.last_u_max, 0.0))
        miss = np.abs(np.sqrt(np.maximum(u_end, 0.0)) - p_t) > tol
        bad = ~(umin > self.floor * self.floor) | miss
        if np.any(bad):
            hb = np.atleast_1d(h)[bad]
            raise ValueError(
                f"no steady film found at gap(s) {hb[:5]} m: shooting on the mass flow "
                f"{'inwards' if not self.outward else 'outwards'} against a groove band's "
                "pumping lost the solution (p^2 at the pressure floor or the far edge "
                "pressure missed); see docs/film.md, 'Shooting'"
            )

    # -- generic marching ------------------------------------------------------------------
    def integrate(self, co, m: np.ndarray, state: np.ndarray, make_rhs, make_stage) -> np.ndarray:
        """March ``state`` (row 0 must be u = p^2) across the face at mass flow ``m``.

        ``make_rhs(seg_coeffs, m)`` returns ``rhs(s, y) -> dy/ds`` (s scalar or per-gap array);
        ``make_stage(seg_coeffs, m)`` returns ``stage(s, base, hg) -> (Y, F)``, the solution of
        Y = base + hg f(s, Y) (for SDIRK4 on stiff bands, see ``stiff``). The coefficient
        arrays and m may be subsets of the gaps. Groove bands are stepped uniformly in
        s = ln r. On a dam u is linear in s and p falls steeply where p^2 nears the exit
        pressure^2, so the dam is stepped uniformly in pressure: p = p_a + (p_b - p_a) xi,
        s(xi) = s_a + (s_b - s_a) xi (p_a + p)/(p_a + p_b), ds/dxi = 2 p (s_b - s_a)/(p_a + p_b)
        (u is then exactly quadratic in xi).
        """
        stiff = self.stiff(co)
        umin = state[0].real.copy()
        umax = umin.copy()
        for j, s_a, s_b in self.path:
            seg = self.segs[j]
            c = co[j]
            n = seg.n
            span = s_b - s_a
            if seg.band is None:
                rhs = make_rhs(c, m)
                u_a = state[0].real
                u_b = u_a + self.k * m * c[0] * span
                p_a = np.sqrt(np.maximum(u_a, 0.0))
                p_b = np.sqrt(np.maximum(u_b, 0.0))
                inv_sum = 1.0 / np.maximum(p_a + p_b, 1e-300)

                def frhs(xi, y, rhs=rhs, p_a=p_a, p_b=p_b, inv_sum=inv_sum, span=span, s_a=s_a):
                    p = p_a + (p_b - p_a) * xi
                    sv = s_a + span * xi * (p_a + p) * inv_sum
                    return rhs(sv, y) * (2.0 * span * p * inv_sum)

                dxi = 1.0 / n
                for i in range(n):
                    state = _rk4_step(frhs, i * dxi, dxi, state)
                umin = np.minimum(umin, np.minimum(u_a, u_b))
                umax = np.maximum(umax, np.maximum(u_a, u_b))
                continue
            steps = self.steps[j]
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
    def _band_steps(state, c, m, steps, implicit, make_rhs, make_stage):
        umin = state[0].real.copy()
        if implicit:  # row 0 holds p instead of u on the way (see _implicit_p)
            stage = make_stage(c, m)
            state = state.copy()
            state[0] = np.sqrt(np.maximum(state[0].real, 0.0))
            for s0, ds in steps:
                state = _sdirk4_step(stage, s0, ds, state)
                umin = np.minimum(umin, state[0].real ** 2)
            state[0] = state[0].real ** 2
        else:
            rhs = make_rhs(c, m)
            for s0, ds in steps:
                state = _rk4_step(rhs, s0, ds, state)
                umin = np.minimum(umin, state[0].real)
        return state, umin

    # -- full state: steady solution plus linearised responses -------------------------------
    def march_full(self, co, m: np.ndarray) -> np.ndarray:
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
        k = self.k
        floor2 = self.floor * self.floor
        y_state = np.zeros((_NROW, nh))
        y_state[0] = self.u_start
        two_pi, pi = _TWO_PI, math.pi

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
            floor = self.floor

            def stage(s, base, hg):
                e1, e2, w_ax, w_tl, w_lo = weights(s)
                yy = np.empty_like(base)
                ff = np.empty_like(base)
                cbe = cb * e2
                cbhe = cbh * e2
                sq, fu = _implicit_p(base[0], hg, km_a, cbe * inv_a, floor)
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


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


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


def _validate_gaps(gaps_m) -> np.ndarray:
    h = np.atleast_1d(np.asarray(gaps_m, dtype=float))
    if h.ndim != 1:
        raise ValueError("gaps must be a scalar or a 1-D array")
    if not (np.all(np.isfinite(h)) and np.all(h > 0.0)):
        raise ValueError("gaps must be finite and > 0 m")
    return h


def film_coefficients(
    geom: FaceGeometry,
    op: OperatingPoint,
    gaps_m,
    *,
    steps_per_unit_log_r: float | None = None,
) -> FilmCoefficients:
    """Film force, leakage, stiffness, damping and tilt coefficients at each gap [SI].

    Vectorised over ``gaps_m`` (1-D array [m]): the shooting runs on all gaps at once
    (Anderson-Bjoerck regula falsi on the same residual that ``solve_film`` solves with
    brentq), then the steady solution and its linear responses are integrated together.
    """
    h = _validate_gaps(gaps_m)
    model = _Model(geom, op, steps_per_unit_log_r)
    co = model.coeffs(h)
    m = model.solve_vector(h, co)
    ys = model.march_full(co, m)
    model.check_solution(h, ys[0])
    integ = model.sign * ys  # int_{s1}^{s2} of each integral row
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
    model = _Model(geom, op, steps_per_unit_log_r)
    m = model.solve_brentq(h)
    hv = np.array([h])
    co = model.coeffs(hv)
    _, (rec_s, rec_u) = model.march_base(co, np.array([m]), record=True)
    s = np.array(rec_s)
    u = np.array([v[0] for v in rec_u])
    order = np.argsort(s, kind="stable")
    r = np.exp(s[order])
    p = np.sqrt(np.maximum(u[order], 0.0))
    ys = model.march_full(co, np.array([m]))
    model.check_solution(hv, ys[0])
    force = float(ys[2][0] * model.sign)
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
    integrand = _TWO_PI * np.exp(2.0 * s) * p * dsdp
    return float(0.5 * (p2 - p1) * np.sum(wg * integrand))


def linearised_dynamic_stiffness(
    geom: FaceGeometry,
    op: OperatingPoint,
    gap_m: float,
    freq_hz,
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
    model = _Model(geom, op, steps_per_unit_log_r)
    hv = np.array([h])
    co = model.coeffs(hv)
    m = model.solve_brentq(h)
    lam = 1j * _TWO_PI * f  # shape (nf,)
    nf = lam.shape[0]
    # rows: 0 u (real, broadcast), 1 du particular, 2 dM*RT particular, 3 du homogeneous,
    # 4 dM*RT homogeneous, 5/6 force integrals of particular/homogeneous.
    st = np.zeros((7, nf), dtype=complex)
    st[0] = model.u_start
    st[4] = model.rt  # unit dM (kg/s) in the homogeneous solution
    k = model.k
    pi = math.pi
    floor = model.floor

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
            d[2] = _TWO_PI * e2 * lam * (heff * y[1] * i2sq + sq)
            d[3] = (y[4] / pi - cbe * y[3] * i2sq) * inv_a
            d[4] = _TWO_PI * e2 * lam * heff * y[3] * i2sq
            d[5] = _TWO_PI * e2 * y[1] * i2sq
            d[6] = _TWO_PI * e2 * y[3] * i2sq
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
            sq, fu = _implicit_p(base[0].real, hg, km * inv_a, cbe * inv_a, floor)
            yy[0] = sq  # row 0 is p here
            i2sq = 0.5 / sq
            ff[0] = (sq - base[0].real) / hg
            lam_u = -cbe * i2sq * inv_a
            alpha = _TWO_PI * e2 * lam * heff * i2sq
            det = 1.0 - hg * lam_u - hg * hg * inv_a * alpha / pi
            src1 = -cbh * e2 * sq * inv_a - aha * fu
            beta = _TWO_PI * e2 * lam * sq
            yy[1] = (base[1] + hg * src1 + hg * inv_a / pi * (base[2] + hg * beta)) / det
            ff[2] = alpha * yy[1] + beta
            yy[2] = base[2] + hg * ff[2]
            ff[1] = yy[2] * inv_a / pi + src1 + lam_u * yy[1]
            yy[3] = (base[3] + hg * inv_a / pi * base[4]) / det
            ff[4] = alpha * yy[3]
            yy[4] = base[4] + hg * ff[4]
            ff[3] = yy[4] * inv_a / pi + lam_u * yy[3]
            ff[5] = _TWO_PI * e2 * yy[1] * i2sq
            ff[6] = _TWO_PI * e2 * yy[3] * i2sq
            yy[5] = base[5] + hg * ff[5]
            yy[6] = base[6] + hg * ff[6]
            return yy, ff

        return stage

    st = model.integrate(co, np.array([float(m)]), st, make_rhs, make_stage)
    with np.errstate(all="ignore"):
        kappa = -st[1] / st[3]
        dfdh = model.sign * (st[5] + kappa * st[6])  # int_{s1}^{s2}
        # the homogeneous solution grows like exp(sqrt(squeeze number)); where the two terms
        # cancel to less than ~1e-6 of their size the shooting has lost its accuracy
        size = np.abs(st[5]) + np.abs(kappa * st[6])
        lost = ~np.isfinite(size) | ~(np.abs(dfdh) > 1e-6 * size)
    out = np.where(lost, np.nan, -dfdh)
    return out.reshape(np.shape(freq_hz)) if np.ndim(freq_hz) else out[0]


# --------------------------------------------------------------------------------------------
# Tabulated film for the time integrator
# --------------------------------------------------------------------------------------------

#: Quantities of ``FilmTable`` (row order of ``values`` / ``slopes``) with their units and the
#: power p of the gap used by the "scaled" row kind (q h^p varies slowly with h).
TABLE_NAMES: tuple[str, ...] = (
    "force",  # F - F_inf [N] (the excess over the large-gap limit FilmTable.force_inf_n)
    "stiffness",  # K_s = -dF/dh [N/m]
    "damping",  # C0 [N s/m]
    "delta_k",  # K_inf - K_s [N/m]
    "k_inf",  # K_inf [N/m]
    "leakage",  # mass flow [kg/s]
    "tilt_stiffness",  # [N m/rad]
    "tilt_damping",  # [N m s/rad]
    "tilt_delta_k",  # tilt K_inf - K_s [N m/rad]
)
_TABLE_POWERS = (0.0, 1.0, 3.0, 1.0, 1.0, -3.0, 1.0, 3.0, 1.0)

#: Row kinds: ``KIND_LOG`` stores v = ln q (q > 0 on the whole grid), ``KIND_SCALED`` stores
#: v = q h^p (used when q changes sign or vanishes somewhere on the grid).
KIND_LOG = 0
KIND_SCALED = 1


@dataclass(frozen=True)
class FilmTable:
    """Cubic-Hermite tables in x = ln(h) on a uniform grid, for compiled evaluators.

    ``values[k, i]`` = v_k(x_i) and ``slopes[k, i]`` = dv_k/dx at x_i = x0 + i dx,
    i = 0 .. n-1, for the quantity q_k named ``names[k]`` (see ``TABLE_NAMES``), with
    ``kinds[k]`` = ``KIND_LOG``: v = ln q, or ``KIND_SCALED``: v = q h^p, p = ``powers[k]``.
    Row 0 holds q = F - F_inf, so F = ``force_inf_n`` + q. Between nodes v is the C1 cubic
    Hermite interpolant; outside [x0, x_{n-1}] v is extended linearly in x with the end slope
    (so log rows extrapolate as power laws: the force decays towards ``force_inf_n`` above
    ``h_max_m`` and grows as a power law below ``h_min_m``, where the asperity contact law is
    expected to take over). ``eval_row`` evaluates one row (numba-compilable).
    """

    x0: float
    dx: float
    n: int
    h_min_m: float
    h_max_m: float
    force_inf_n: float
    values: np.ndarray = field(repr=False)
    slopes: np.ndarray = field(repr=False)
    kinds: np.ndarray = field(repr=False)
    powers: np.ndarray = field(repr=False)
    names: tuple[str, ...] = TABLE_NAMES

    def row(self, name: str) -> int:
        """Row index of quantity ``name`` in ``values`` / ``slopes``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f"unknown table quantity {name!r}: one of {self.names}") from None


def hermite_eval(x0: float, dx: float, values, slopes, x: float) -> tuple[float, float]:
    """Cubic Hermite value v and dv/dx at scalar x of one table row (numba-compilable).

    Plain Python on scalars and 1-D arrays only (``numba.njit(hermite_eval)`` works as is).
    Linear extrapolation outside the grid.
    """
    n = values.shape[0]
    xe = x0 + (n - 1) * dx
    if x <= x0:
        return values[0] + slopes[0] * (x - x0), slopes[0]
    if x >= xe:
        return values[n - 1] + slopes[n - 1] * (x - xe), slopes[n - 1]
    t = (x - x0) / dx
    i = int(math.floor(t))
    if i > n - 2:
        i = n - 2
    t = t - i
    v0 = values[i]
    v1 = values[i + 1]
    d0 = slopes[i] * dx
    d1 = slopes[i + 1] * dx
    t2 = t * t
    t3 = t2 * t
    v = (2.0 * t3 - 3.0 * t2 + 1.0) * v0 + (t3 - 2.0 * t2 + t) * d0
    v += (3.0 * t2 - 2.0 * t3) * v1 + (t3 - t2) * d1
    dv = (6.0 * t2 - 6.0 * t) * (v0 - v1) + (3.0 * t2 - 4.0 * t + 1.0) * d0
    dv += (3.0 * t2 - 2.0 * t) * d1
    return v, dv / dx


def eval_row(
    x0: float, dx: float, values, slopes, kind: int, power: float, h: float
) -> tuple[float, float]:
    """Quantity q and dq/dh at scalar gap h [m] of one table row (numba-compilable).

    ``values``/``slopes`` are the row's 1-D arrays, ``kind``/``power`` its entries of
    ``FilmTable.kinds``/``powers``. For row 0 ("force") add ``force_inf_n`` to q.
    """
    x = math.log(h)
    v, dv = hermite_eval(x0, dx, values, slopes, x)
    if kind == KIND_LOG:
        q = math.exp(v)
        return q, q * dv / h
    sc = math.exp(-power * x)
    return v * sc, (dv - power * v) * sc / h


def _hermite_vec(x0: float, dx: float, values: np.ndarray, slopes: np.ndarray, x: np.ndarray):
    n = values.shape[0]
    xe = x0 + (n - 1) * dx
    t_all = (x - x0) / dx
    i = np.clip(np.floor(t_all).astype(np.int64), 0, n - 2)
    t = np.clip(t_all - i, 0.0, 1.0)
    v0, v1 = values[i], values[i + 1]
    d0, d1 = slopes[i] * dx, slopes[i + 1] * dx
    t2 = t * t
    t3 = t2 * t
    v = (2.0 * t3 - 3.0 * t2 + 1.0) * v0 + (t3 - 2.0 * t2 + t) * d0
    v = v + (3.0 * t2 - 2.0 * t3) * v1 + (t3 - t2) * d1
    dv = (6.0 * t2 - 6.0 * t) * (v0 - v1) + (3.0 * t2 - 4.0 * t + 1.0) * d0
    dv = (dv + (3.0 * t2 - 2.0 * t) * d1) / dx
    below = x < x0
    above = x > xe
    v = np.where(below, values[0] + slopes[0] * (x - x0), v)
    dv = np.where(below, slopes[0], dv)
    v = np.where(above, values[n - 1] + slopes[n - 1] * (x - xe), v)
    dv = np.where(above, slopes[n - 1], dv)
    return v, dv


def eval_table(table: FilmTable, name: str, h_m):
    """Reference (numpy) evaluator: ``(q(h), dq/dh)`` of table quantity ``name`` at gaps ``h_m``.

    For ``"force"`` it returns the opening force itself, ``F = force_inf_n + q``, and dF/dh
    (negative where the film is stiff: K_s = -dF/dh). Other names return q in the units of
    ``TABLE_NAMES`` and dq/dh [unit/m]. Scalars in, floats out; arrays in, arrays out.
    """
    k = table.row(name)
    h = np.asarray(h_m, dtype=float)
    if not (np.all(np.isfinite(h)) and np.all(h > 0.0)):
        raise ValueError("gaps must be finite and > 0 m")
    x = np.log(np.atleast_1d(h))
    v, dv = _hermite_vec(table.x0, table.dx, table.values[k], table.slopes[k], x)
    hh = np.exp(x)
    if int(table.kinds[k]) == KIND_LOG:
        q = np.exp(v)
        dq = q * dv / hh
    else:
        p = float(table.powers[k])
        sc = np.exp(-p * x)
        q = v * sc
        dq = (dv - p * v) * sc / hh
    if name == "force":
        q = table.force_inf_n + q
    if h.ndim == 0:
        return float(q[0]), float(dq[0])
    return q.reshape(h.shape), dq.reshape(h.shape)


class GasFilm:
    """Gas film of one seal at one operating point, as smooth functions of the gap.

    Built once: narrow groove theory and its linearisation are solved on a log-spaced gap grid
    (``n_nodes`` points from ``h_min_m`` to ``h_max_m``) and every quantity is represented by a
    cubic Hermite interpolant in x = ln(h) (``FilmTable``), of ln(q) where q > 0 on the whole
    grid, else of q h^p. All methods take gaps [m] as scalars or arrays and return the same
    shape (``freq_hz`` broadcasts against h). Outside the grid see ``FilmTable``.
    """

    def __init__(
        self,
        geom: FaceGeometry,
        op: OperatingPoint,
        *,
        h_min_m: float = 0.05e-6,
        h_max_m: float = 100e-6,
        n_nodes: int = 321,
        steps_per_unit_log_r: float | None = None,
    ) -> None:
        h_min_m = _finite_positive("h_min_m", h_min_m)
        h_max_m = _finite_positive("h_max_m", h_max_m)
        if not h_max_m > h_min_m or int(n_nodes) < 8:
            raise ValueError("need h_max_m > h_min_m and n_nodes >= 8")
        self.geometry = geom
        self.operating_point = op
        n = int(n_nodes)
        x = np.linspace(math.log(h_min_m), math.log(h_max_m), n)
        h = np.exp(x)
        coef = film_coefficients(geom, op, h, steps_per_unit_log_r=steps_per_unit_log_r)
        #: Node values of the film on the table grid (``FilmCoefficients``).
        self.coefficients = coef
        f_inf = hydrostatic_force_n(geom, op)
        k_s = coef.stiffness_n_per_m
        rows = (
            coef.force_n - f_inf,
            k_s,
            coef.damping_n_s_per_m,
            coef.k_inf_n_per_m - k_s,
            coef.k_inf_n_per_m,
            coef.leakage_kg_s,
            coef.tilt_stiffness_n_m_per_rad,
            coef.tilt_damping_n_m_s_per_rad,
            coef.tilt_k_inf_n_m_per_rad - coef.tilt_stiffness_n_m_per_rad,
        )
        nr = len(TABLE_NAMES)
        vals = np.empty((nr, n))
        slopes = np.empty_like(vals)
        kinds = np.empty(nr, dtype=np.int64)
        powers = np.array(_TABLE_POWERS, dtype=float)
        for k, q in enumerate(rows):
            if not np.all(np.isfinite(q)):
                raise RuntimeError(f"film model gives non-finite {TABLE_NAMES[k]} on the grid")
            if np.all(q > 0.0):
                kinds[k] = KIND_LOG
                vals[k] = np.log(q)
                if k == 0:  # exact: d ln(F - F_inf)/d ln h = -K_s h / (F - F_inf)
                    slopes[k] = -k_s * h / q
                else:
                    slopes[k] = CubicSpline(x, vals[k]).derivative()(x)
            else:
                kinds[k] = KIND_SCALED
                vals[k] = q * h ** powers[k]
                if k == 0:
                    slopes[k] = -k_s * h  # exact d(F - F_inf)/d ln h (power 0)
                else:
                    slopes[k] = CubicSpline(x, vals[k]).derivative()(x)
        self._table = FilmTable(
            x0=float(x[0]),
            dx=float((x[-1] - x[0]) / (n - 1)),
            n=n,
            h_min_m=float(h[0]),
            h_max_m=float(h[-1]),
            force_inf_n=float(f_inf),
            values=vals,
            slopes=slopes,
            kinds=kinds,
            powers=powers,
        )
        self.mu = op.viscosity_pa_s

    # -- export --------------------------------------------------------------------------
    def table(self) -> FilmTable:
        """The cubic-Hermite tables behind every method (for the compiled time integrator)."""
        return self._table

    def _q(self, name: str, h):
        return eval_table(self._table, name, h)

    @property
    def force_inf_n(self) -> float:
        """Large-gap (hydrostatic) limit of the opening force [N]."""
        return self._table.force_inf_n

    # -- static ----------------------------------------------------------------------------
    def force_n(self, h):
        """Opening force F(h) [N] (absolute pressure over the face)."""
        return self._q("force", h)[0]

    def stiffness_n_per_m(self, h):
        """Static stiffness K_s = -dF/dh [N/m], the derivative of the force interpolant."""
        f, dfdh = self._q("force", h)
        return -dfdh if np.ndim(dfdh) else -float(dfdh)

    def leakage_kg_s(self, h):
        """Leakage mass flow from the outer to the inner radius [kg/s]."""
        return self._q("leakage", h)[0]

    def mean_pressure_pa(self, h):
        """Area-averaged film pressure F(h) / (pi (r2^2 - r1^2)) [Pa]."""
        return self.force_n(h) / self.geometry.face_area_m2

    def equilibrium_gap_m(self, closing_force_n):
        """Gap [m] where F(h) equals ``closing_force_n`` [N] (scalar or array).

        Raises ValueError when the closing force is outside F(h_max)..F(h_min) of the table
        (no film equilibrium in the tabulated range: face contact or a blown-open seal).
        """
        fc = np.asarray(closing_force_n, dtype=float)
        f_lo = self.force_n(self._table.h_max_m)
        f_hi = self.force_n(self._table.h_min_m)
        out = np.empty(fc.shape).ravel()
        for j, val in enumerate(fc.ravel()):
            if not (f_lo < val < f_hi):
                raise ValueError(
                    f"closing force {val:.6g} N outside the film's range {f_lo:.6g} .. "
                    f"{f_hi:.6g} N over {self._table.h_min_m:.3g} .. {self._table.h_max_m:.3g} m"
                )
            xr = brentq(
                lambda xx, val=val: self.force_n(math.exp(xx)) - val,
                math.log(self._table.h_min_m),
                math.log(self._table.h_max_m),
                xtol=1e-13,
                rtol=1e-15,
            )
            out[j] = math.exp(xr)
        return float(out[0]) if fc.ndim == 0 else out.reshape(fc.shape)

    # -- dynamic ---------------------------------------------------------------------------
    def k_inf_n_per_m(self, h):
        """Locked-gas (high-frequency) stiffness int p / h_eff dA [N/m]."""
        return self._q("k_inf", h)[0]

    def relaxation_stiffness_n_per_m(self, h):
        """K_inf - K_s [N/m]: the spring of the Maxwell-Zener branch.

        Negative where the pumped film softens with frequency (K_s > K_inf: strongly pumped
        films whose pressure falls faster than 1/h, see ``docs/film.md``)."""
        return self._q("delta_k", h)[0]

    def squeeze_damping_n_s_per_m(self, h):
        """Low-frequency squeeze damping C0 [N s/m] (linearised compressible NGT-Reynolds).

        Negative where the gas content p h_eff of the film decreases as the gap opens
        (strong groove pumping), see ``docs/film.md``."""
        return self._q("damping", h)[0]

    def tau_s(self, h):
        """Relaxation time tau = C0 / (K_inf - K_s) [s] (signed).

        The one-branch Maxwell-Zener form is a stable model only where tau > 0
        (``maxwell_zener_valid``); C0 and K_inf - K_s change sign at slightly different gaps
        in strongly pumped films, leaving narrow gap windows with tau < 0."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.squeeze_damping_n_s_per_m(h) / self.relaxation_stiffness_n_per_m(h)

    def maxwell_zener_valid(self, h):
        """True where the axial Maxwell-Zener branch is stable (0 < tau < inf)."""
        tau = self.tau_s(h)
        return np.isfinite(tau) & (tau > 0.0)

    def squeeze_number(self, h, freq_hz):
        """Squeeze number 12 mu w (r2 - r1)^2 / (p_m h^2) with w = 2 pi f and p_m the mean
        film pressure at h [-] (broadcasts h against freq_hz)."""
        g = self.geometry
        hh = np.asarray(h, dtype=float)
        w = _TWO_PI * np.asarray(freq_hz, dtype=float)
        pm = self.mean_pressure_pa(hh)
        return 12.0 * self.mu * w * (g.r_outer_m - g.r_inner_m) ** 2 / (pm * hh**2)

    def dynamic_stiffness(self, h, freq_hz):
        """Complex Maxwell-Zener stiffness K(s) = K_s + (K_inf - K_s) s tau / (1 + s tau),
        s = i 2 pi f [N/m]; the imaginary part over 2 pi f is the damping [N s/m]."""
        hh = np.asarray(h, dtype=float)
        s = 1j * _TWO_PI * np.asarray(freq_hz, dtype=float)
        k_s = self.stiffness_n_per_m(hh)
        tau = self.tau_s(hh)
        dk = self.relaxation_stiffness_n_per_m(hh)
        return k_s + dk * s * tau / (1.0 + s * tau)

    # -- tilt ------------------------------------------------------------------------------
    def tilt_stiffness_n_m_per_rad(self, h):
        """Quasi-static tilt stiffness [N m/rad] (sector-wise radial film, gap h - alpha r cos)."""
        return self._q("tilt_stiffness", h)[0]

    def tilt_damping_n_m_s_per_rad(self, h):
        """Low-frequency tilt squeeze damping [N m s/rad] (sector-wise radial film)."""
        return self._q("tilt_damping", h)[0]

    def tilt_k_inf_n_m_per_rad(self, h):
        """Locked-gas tilt stiffness pi int p r^3 / h_eff dr [N m/rad]."""
        return self.tilt_stiffness_n_m_per_rad(h) + self._q("tilt_delta_k", h)[0]

    def tilt_tau_s(self, h):
        """Tilt relaxation time C_tilt / (K_tilt_inf - K_tilt) [s] (signed, as ``tau_s``)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.tilt_damping_n_m_s_per_rad(h) / self._q("tilt_delta_k", h)[0]

    def tilt_dynamic_stiffness(self, h, freq_hz):
        """Complex Maxwell-Zener tilt stiffness [N m/rad], as ``dynamic_stiffness``."""
        hh = np.asarray(h, dtype=float)
        s = 1j * _TWO_PI * np.asarray(freq_hz, dtype=float)
        return self.tilt_stiffness_n_m_per_rad(hh) + self.tilt_damping_n_m_s_per_rad(hh) * s / (
            1.0 + s * self.tilt_tau_s(hh)
        )

    # -- convenience -----------------------------------------------------------------------
    def solution(self, h: float) -> FilmSolution:
        """Full steady solution (pressure profile) at one gap (``solve_film``)."""
        return solve_film(self.geometry, self.operating_point, h)


# --------------------------------------------------------------------------------------------
# 2-D Reynolds cross-check
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Reynolds2DSolution:
    """Steady 2-D compressible Reynolds solution on one groove pitch (see ``solve_reynolds_2d``).

    ``p_pa`` has shape (n_r, n_theta) on cell centres ``r_m`` x ``theta_rad``; force and leakage
    are for the whole face (all grooves). ``leakage_outer_kg_s`` is the mass flow entering at r2
    (equal to ``leakage_kg_s`` leaving at r1 for a converged, conservative solution).
    """

    gap_m: float
    n_grooves: int
    r_m: np.ndarray
    theta_rad: np.ndarray
    h_m: np.ndarray
    p_pa: np.ndarray
    opening_force_n: float
    leakage_kg_s: float
    leakage_outer_kg_s: float
    newton_iterations: int


def _spiral_gap(
    geom: FaceGeometry, gap_m: float, n_g: int, r: np.ndarray, th: np.ndarray, sub: int
) -> np.ndarray:
    """Cell gaps with groove coverage sampled on sub x sub points per cell (area-weighted
    arithmetic mixture of groove and land gap inside a partly covered cell)."""
    dr = r[1] - r[0]
    dth = th[1] - th[0]
    pitch = _TWO_PI / n_g
    offs = (np.arange(sub) + 0.5) / sub - 0.5
    rr = r[:, None, None, None] + dr * offs[None, None, :, None]
    tt = th[None, :, None, None] + dth * offs[None, None, None, :]
    depth = np.zeros(rr.shape)
    for b in geom.bands:
        inside = (rr >= b.r_inner_m) & (rr < b.r_outer_m)
        # logarithmic spiral at angle b from the circumferential direction; for inward pumping
        # (flat face moving in +theta relative to the grooves) theta decreases along r
        sgn = -1.0 if b.pumps_inward else 1.0
        phase = np.mod(tt - sgn * np.log(rr / b.r_outer_m) / math.tan(b.angle_rad), pitch)
        groove = inside & (phase < b.groove_fraction * pitch)
        depth = np.where(groove, b.depth_m, depth)
    return gap_m + depth.mean(axis=(2, 3))


def solve_reynolds_2d(
    geom: FaceGeometry,
    op: OperatingPoint,
    gap_m: float,
    *,
    n_grooves: int | None = None,
    n_r: int = 120,
    n_theta: int = 120,
    subsample: int = 4,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> Reynolds2DSolution:
    """Steady isothermal compressible Reynolds equation on one groove pitch (cross-check of NGT).

    ``div(-p h^3/(12 mu) grad p + p h U/2) = 0`` in the frame of the grooved face, U = w r in
    +theta, actual logarithmic-spiral grooves (``n_grooves``, default the geometry's), periodic
    in theta over one pitch 2 pi / n_grooves, p = p_outer at r2 and p_inner at r1. Finite
    volumes on a uniform (r, theta) grid; each face flux treats the two half cells as a series
    pair (the discrete analogue of NGT's across-groove averages), solved by Newton's method on p
    with a sparse Jacobian, started from the NGT profile. Not used by the film tables.
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    n_g = int(geom.n_grooves if n_grooves is None else n_grooves)
    if n_g < 1:
        raise ValueError("the 2-D solver needs n_grooves >= 1")
    mu = op.viscosity_pa_s
    r1, r2 = geom.r_inner_m, geom.r_outer_m
    p1, p2 = float(op.p_inner_pa), float(op.p_outer_pa)
    dr = (r2 - r1) / n_r
    r = r1 + (np.arange(n_r) + 0.5) * dr
    pitch = _TWO_PI / n_g
    dth = pitch / n_theta
    th = (np.arange(n_theta) + 0.5) * dth
    h = _spiral_gap(geom, float(gap_m), n_g, r, th, int(subsample))
    w = float(op.speed_rad_s)
    idx = np.arange(n_r * n_theta).reshape(n_r, n_theta)

    # radial interior faces between row i and i+1 (i = 0..n_r-2)
    c_in = h[:-1] ** 3 / (12.0 * mu * 0.5 * dr)
    c_out = h[1:] ** 3 / (12.0 * mu * 0.5 * dr)
    cs_r = c_in * c_out / (c_in + c_out)
    rf = (r[:-1] + 0.5 * dr)[:, None] * dth  # face length
    # boundary faces
    cb_in = h[0] ** 3 / (12.0 * mu * 0.5 * dr)
    cb_out = h[-1] ** 3 / (12.0 * mu * 0.5 * dr)
    lf_in = r1 * dth
    lf_out = r2 * dth
    # circumferential faces between column j and j+1 (periodic)
    hl = h
    hr_ = np.roll(h, -1, axis=1)
    arc = r[:, None] * 0.5 * dth
    cl = hl**3 / (12.0 * mu * arc)
    cr = hr_**3 / (12.0 * mu * arc)
    cs_t = cl * cr / (cl + cr)
    hbar = (cr * hl + cl * hr_) / (cl + cr)
    wl = cl / (cl + cr)
    wr = cr / (cl + cr)
    u_face = w * r[:, None]
    poff = u_face * (hl - hr_) / (2.0 * (cl + cr))

    # initial guess: NGT profile
    sol = solve_film(geom, op, float(gap_m))
    p = np.repeat(np.interp(r, sol.r_m, sol.p_pa)[:, None], n_theta, axis=1)

    def residual_and_jacobian(p):
        res = np.zeros((n_r, n_theta))
        rows, cols, vals = [], [], []

        def add(rw, cl_, v):
            rows.append(rw.ravel())
            cols.append(cl_.ravel())
            vals.append(np.broadcast_to(v, rw.shape).ravel())

        # radial interior: outward mass flux G (x R T) through face, length rf
        gr = -cs_r * 0.5 * (p[1:] ** 2 - p[:-1] ** 2) * rf
        res[:-1] += gr  # leaves the inner cell outwards
        res[1:] -= gr
        dg_dpo = -cs_r * p[1:] * rf
        dg_dpi = cs_r * p[:-1] * rf
        ii, oo = idx[:-1], idx[1:]
        add(ii, oo, dg_dpo)
        add(ii, ii, dg_dpi)
        add(oo, oo, -dg_dpo)
        add(oo, ii, -dg_dpi)
        # boundary r1: outward flux from the boundary into cell 0 counted as leaving via r1
        g1 = -cb_in * 0.5 * (p[0] ** 2 - p1**2) * lf_in  # outward at r1 (into domain)
        res[0] -= g1
        add(idx[0], idx[0], cb_in * p[0] * lf_in)
        g2 = -cb_out * 0.5 * (p2**2 - p[-1] ** 2) * lf_out  # outward at r2
        res[-1] += g2
        add(idx[-1], idx[-1], cb_out * p[-1] * lf_out)
        # circumferential faces
        pr = np.roll(p, -1, axis=1)
        pf = wl * p + wr * pr + poff
        gt = (pf * u_face * hbar * 0.5 - cs_t * 0.5 * (pr**2 - p**2)) * dr
        res += gt
        res -= np.roll(gt, 1, axis=1)
        dgl = (wl * u_face * hbar * 0.5 + cs_t * p) * dr
        dgr = (wr * u_face * hbar * 0.5 - cs_t * pr) * dr
        jl, jr = idx, np.roll(idx, -1, axis=1)
        add(jl, jl, dgl)
        add(jl, jr, dgr)
        add(jr, jl, -dgl)
        add(jr, jr, -dgr)
        jac = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(n_r * n_theta, n_r * n_theta),
        )
        return res, jac, g1, g2

    scale = None
    n_iter = 0
    err_prev = math.inf
    for n_iter in range(1, max_iter + 1):  # noqa: B007 - reported below
        res, jac, g1, g2 = residual_and_jacobian(p)
        if scale is None:
            scale = float(np.max(np.abs(g2))) + 1e-300
        err = float(np.max(np.abs(res))) / scale
        # converged, or stalled at the rounding floor of the sparse solve
        if err < tol or (err < 1e3 * tol and err > 0.3 * err_prev):
            break
        err_prev = err
        dp = spla.spsolve(jac.tocsc(), -res.ravel()).reshape(p.shape)
        lam = 1.0
        while np.any(p + lam * dp <= 0.0) and lam > 1e-6:
            lam *= 0.5
        p = p + lam * dp
    else:
        raise RuntimeError(f"2-D Reynolds Newton did not converge (residual {err:.3g})")
    rt = op.gas_constant_j_per_kg_k * float(op.temperature_k)
    force = float(n_g * np.sum(p * r[:, None]) * dr * dth)
    leak_in = float(-n_g * np.sum(g1) / rt)  # flow leaving the face at r1 (inwards)
    leak_out = float(-n_g * np.sum(g2) / rt)  # flow entering at r2
    return Reynolds2DSolution(
        gap_m=float(gap_m),
        n_grooves=n_g,
        r_m=r,
        theta_rad=th,
        h_m=h,
        p_pa=p,
        opening_force_n=force,
        leakage_kg_s=leak_in,
        leakage_outer_kg_s=leak_out,
        newton_iterations=n_iter,
    )
