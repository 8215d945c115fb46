"""Seal face geometry and operating point of the gas film (and the paper's three seals).

SI units (m, Pa absolute, K, rad/s, N). Sign conventions: ``physics/film/__init__.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from seal_monitor.physics import gas as _gas

__all__ = [
    "TWO_PI",
    "FaceGeometry",
    "GrooveBand",
    "OperatingPoint",
    "PaperSeal",
    "closing_force_n",
    "finite_positive",
    "paper_seal",
    "rpm_to_rad_s",
]

#: 2 pi [rad], the full turn.
TWO_PI = 2.0 * math.pi


def rpm_to_rad_s(rpm: float) -> float:
    """Convert a rotational speed in revolutions per minute to rad/s."""
    return float(rpm) * TWO_PI / 60.0


def finite_positive(name: str, value: float) -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is finite and > 0."""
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
        r_in = finite_positive("r_inner_m", self.r_inner_m)
        r_out = finite_positive("r_outer_m", self.r_outer_m)
        if not r_out > r_in:
            raise ValueError(f"groove band needs r_outer_m > r_inner_m, got {r_in} .. {r_out}")
        b = float(self.angle_rad)
        if not (math.isfinite(b) and 0.0 < b < 0.5 * math.pi):
            raise ValueError(f"angle_rad must lie in (0, pi/2), got {self.angle_rad!r}")
        finite_positive("depth_m", self.depth_m)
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
        r1 = finite_positive("r_inner_m", self.r_inner_m)
        r2 = finite_positive("r_outer_m", self.r_outer_m)
        finite_positive("r_balance_m", self.r_balance_m)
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
        finite_positive("p_outer_pa", self.p_outer_pa)
        finite_positive("p_inner_pa", self.p_inner_pa)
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
