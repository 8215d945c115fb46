"""The elements of the ring chain: rings and the interface elements that join them.

Each interface element kind is a class implementing :class:`Element` (the idea of ROSS's
``element.py``): it validates itself, knows the static force it carries at equilibrium and
fills its own row of the engine's parameter table (:meth:`Element.engine_row`, slots named
by the engine's P_* codes), so :func:`seal_monitor.physics.chain.compile_chain` loops over
the elements without asking what they are. Alternative constructors build an element from
the seal's geometry (e.g. :meth:`Linear.from_geometry`).

Units: SI. An element's force is positive when it pushes the two bodies it joins apart.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from . import engine as E
from .errors import ChainError


class FilmLaw(Protocol):
    """What a gas film model supplies (all vectorised over the gap h [m])."""

    def force_n(self, h_m: np.ndarray) -> np.ndarray: ...  # opening force [N]

    def stiffness_n_per_m(self, h_m: np.ndarray) -> np.ndarray: ...  # -dF/dh [N/m]

    def k_inf_n_per_m(self, h_m: np.ndarray) -> np.ndarray: ...  # locked-gas stiffness [N/m]

    def squeeze_damping_n_s_per_m(self, h_m: np.ndarray) -> np.ndarray: ...  # C0 [N s/m]

    def tilt_stiffness_n_m_per_rad(self, h_m: np.ndarray) -> np.ndarray: ...

    def tilt_damping_n_m_s_per_rad(self, h_m: np.ndarray) -> np.ndarray: ...

    def equilibrium_gap_m(self, closing_force_n: float) -> float: ...


@dataclass(frozen=True)
class Ring:
    """A rigid ring: mass [kg] and tilt moment of inertia about a diameter [kg m^2]."""

    name: str
    mass_kg: float
    tilt_inertia_kg_m2: float


@dataclass
class InterfaceContext:
    """What an element needs to know about its interface to fill its engine row.

    index: interface number k (0: rotor face - ring 1); n_rings: rings of the chain;
    seat_offset_m: penetration [m] of the interface's seat at equilibrium (its preload /
    stiffness; 0 without a seat); label: the interface's name (for messages); add_table:
    tabulates a film law for the engine and returns the table's index.
    """

    index: int
    n_rings: int
    seat_offset_m: float
    label: str
    add_table: Callable[[FilmLaw], int]


@dataclass
class EngineRow:
    """An element's entry in the compiled chain: engine type code, parameter row (NPAR
    slots, P_* names; P_S the static force [N]), internal states it adds, its film table
    (-1: none), and its role in the outputs: ``face`` a candidate for the gap element (gas
    film), ``seat`` a candidate for the rotor ring's seat; film_ks_n_per_m: the film's
    static stiffness at the equilibrium gap [N/m] (scale of its state tolerance)."""

    etype: int
    par: np.ndarray
    n_states: int = 0
    table: int = -1
    face: bool = False
    seat: bool = False
    film_ks_n_per_m: float = 0.0
    equilibrium_gap_m: float = 0.0


class Element(ABC):
    """An interface element: acts between the two bodies its interface joins."""

    #: the engine's type code (engine.LINEAR, ...)
    etype: ClassVar[int]
    name: str

    @abstractmethod
    def static_force_n(self) -> float:
        """Force the element carries at static equilibrium [N] (compressive > 0)."""

    @abstractmethod
    def fill_row(self, par: np.ndarray, ctx: InterfaceContext) -> EngineRow:
        """Validate the element and write its slots of the parameter row par (P_S is
        written by engine_row); return its EngineRow."""

    def engine_row(self, ctx: InterfaceContext) -> EngineRow:
        """The element's row of the compiled chain (raises ChainError if inconsistent)."""
        par = np.zeros(E.NPAR)
        row = self.fill_row(par, ctx)
        par[E.P_S] = self.static_force_n()
        return row

    def seat_offset_m(self) -> float | None:
        """Penetration [m] at equilibrium if the element is its interface's seat, else
        None."""
        return None

    def _where(self, ctx: InterfaceContext) -> str:
        return f"{ctx.label}/{self.name}"


@dataclass(frozen=True)
class Linear(Element):
    """Spring and viscous damper, axial and tilt; preload_n is its static force [N]."""

    stiffness_n_per_m: float = 0.0
    damping_n_s_per_m: float = 0.0
    tilt_stiffness_n_m_per_rad: float = 0.0
    tilt_damping_n_m_s_per_rad: float = 0.0
    preload_n: float = 0.0
    name: str = "linear"
    etype: ClassVar[int] = E.LINEAR

    @classmethod
    def from_geometry(cls, stiffness_n_per_m: float, damping_n_s_per_m: float,
                      radius_of_gyration_m: float, preload_n: float = 0.0,
                      name: str = "linear") -> Linear:
        """A spring / damper spread evenly round the face annulus: tilt stiffness and
        damping are the axial ones times the squared radius of gyration [m]."""
        rg2 = radius_of_gyration_m**2
        return cls(stiffness_n_per_m, damping_n_s_per_m, stiffness_n_per_m * rg2,
                   damping_n_s_per_m * rg2, preload_n, name=name)

    def static_force_n(self) -> float:
        return self.preload_n

    def fill_row(self, par: np.ndarray, ctx: InterfaceContext) -> EngineRow:
        par[E.P_K] = self.stiffness_n_per_m
        par[E.P_D] = self.damping_n_s_per_m
        par[E.P_KA] = self.tilt_stiffness_n_m_per_rad
        par[E.P_DA] = self.tilt_damping_n_m_s_per_rad
        return EngineRow(self.etype, par)


@dataclass(frozen=True)
class Friction(Element):
    """Coulomb friction with sticking: a pre-slip stiffness [N/m] in series with a slider
    that slips at slip_force_n [N] (elasto-plastic O-ring friction). Carries no static load."""

    slip_force_n: float
    preslip_stiffness_n_per_m: float
    name: str = "friction"
    etype: ClassVar[int] = E.FRICTION

    def static_force_n(self) -> float:
        return 0.0

    def fill_row(self, par: np.ndarray, ctx: InterfaceContext) -> EngineRow:
        if self.slip_force_n < 0 or self.preslip_stiffness_n_per_m <= 0:
            raise ChainError(f"{self._where(ctx)}: friction needs R >= 0, k_b > 0")
        par[E.P_KB] = self.preslip_stiffness_n_per_m
        par[E.P_R] = self.slip_force_n
        return EngineRow(self.etype, par, n_states=1)  # the slider position [m]


@dataclass(frozen=True)
class Contact(Element):
    """Unilateral contact (Hunt-Crossley law F = k p + chi p dp/dt, p = penetration).

    kind "seat": closed at equilibrium, carrying preload_n [N]; opens under extension.
    kind "stop": open at equilibrium, clearance_m [m] of extension beyond the seat's lift-off
    point (or beyond the equilibrium position if the interface has no seat).
    restitution: coefficient of restitution at reference_velocity_m_s (chi = 1.5 (1 - e) k / v).
    """

    kind: str
    stiffness_n_per_m: float
    restitution: float = 0.5
    reference_velocity_m_s: float = 0.1
    preload_n: float = 0.0
    clearance_m: float = 0.0
    name: str = "contact"
    etype: ClassVar[int] = E.CONTACT

    def static_force_n(self) -> float:
        return self.preload_n if self.kind == "seat" else 0.0

    def seat_offset_m(self) -> float | None:
        if self.kind != "seat":
            return None
        return self.preload_n / self.stiffness_n_per_m

    def fill_row(self, par: np.ndarray, ctx: InterfaceContext) -> EngineRow:
        if self.stiffness_n_per_m <= 0 or not (0.0 <= self.restitution <= 1.0):
            raise ChainError(f"{self._where(ctx)}: contact needs k > 0, 0<=e<=1")
        par[E.P_KC] = self.stiffness_n_per_m
        par[E.P_CHI] = (
            1.5 * (1 - self.restitution) * self.stiffness_n_per_m / self.reference_velocity_m_s
        )
        seat = False
        if self.kind == "seat":
            if self.preload_n <= 0:
                raise ChainError(f"{self._where(ctx)}: a seat needs a preload > 0")
            par[E.P_SIDE] = 1.0
            par[E.P_OFF] = ctx.seat_offset_m
            seat = ctx.index == 0  # a seat at the rotor face
        elif self.kind == "stop":
            par[E.P_SIDE] = -1.0
            par[E.P_OFF] = -(ctx.seat_offset_m + self.clearance_m)
        else:
            raise ChainError(f"{self._where(ctx)}: contact kind must be seat|stop")
        return EngineRow(self.etype, par, seat=seat)


@dataclass(frozen=True)
class GasFilmElement(Element):
    """Maxwell-Zener gas film between two faces, coefficients from a film law at the gap,
    with Greenwood-Tripp asperity contact when the gap closes to the roughness scale.

    closing_force_n: static load the film carries [N]; the equilibrium gap follows from it.
    roughness_rms_m: combined rms roughness of the two faces [m].
    contact_coefficient_pa: K'E' of the Greenwood-Tripp law [Pa].
    """

    film: FilmLaw
    closing_force_n: float
    r_outer_m: float
    r_inner_m: float
    roughness_rms_m: float
    contact_coefficient_pa: float
    name: str = "film"
    etype: ClassVar[int] = E.GAS_FILM
    #: smallest gap used in the film laws [m]
    H_FLOOR_M: ClassVar[float] = 0.02e-6

    def static_force_n(self) -> float:
        # the static force is the film force at h0 (closing force)
        return self.closing_force_n

    def fill_row(self, par: np.ndarray, ctx: InterfaceContext) -> EngineRow:
        h0 = float(self.film.equilibrium_gap_m(self.closing_force_n))
        tab = ctx.add_table(self.film)
        par[E.P_H0] = h0
        par[E.P_RO] = self.r_outer_m
        par[E.P_RI] = self.r_inner_m
        par[E.P_SIG] = self.roughness_rms_m
        par[E.P_KE] = self.contact_coefficient_pa
        h0a = np.array([h0])
        ks = float(self.film.stiffness_n_per_m(h0a)[0])
        kinf = float(self.film.k_inf_n_per_m(h0a)[0])
        kas = float(self.film.tilt_stiffness_n_m_per_rad(h0a)[0])
        cas = float(self.film.tilt_damping_n_m_s_per_rad(h0a)[0])
        tilt_kinf = getattr(self.film, "tilt_k_inf_n_m_per_rad", None)
        if tilt_kinf is not None:  # the film model's own locked-gas tilt stiffness
            dka = float(tilt_kinf(h0a)[0]) - kas
        else:  # same ratio as axially
            dka = kas * (kinf - ks) / ks
        dka = max(dka, 0.05 * kas)
        cas = max(cas, 1e-6 * kas)
        par[E.P_KAS] = kas
        par[E.P_DKA] = dka
        par[E.P_TAUA] = cas / dka
        par[E.P_HFLOOR] = self.H_FLOOR_M
        # states: the axial and tilt relaxation force [N], moment [N m]
        return EngineRow(self.etype, par, n_states=2, table=tab, face=True,
                         film_ks_n_per_m=ks, equilibrium_gap_m=h0)


@dataclass(frozen=True)
class LiquidFilmElement(Element):
    """Kelvin-Voigt liquid film: F = preload (h_ref/h)^n_k + d_ref (h_ref/h)^n_d (-dh/dt),
    h = reference_gap_m - compression [m]."""

    reference_gap_m: float
    preload_n: float
    stiffness_exponent: float
    damping_n_s_per_m: float
    damping_exponent: float = 3.0
    min_gap_m: float = 1e-8
    name: str = "liquid_film"
    etype: ClassVar[int] = E.LIQUID_FILM

    def static_force_n(self) -> float:
        return self.preload_n

    def fill_row(self, par: np.ndarray, ctx: InterfaceContext) -> EngineRow:
        par[E.P_LHREF] = self.reference_gap_m
        par[E.P_LNK] = self.stiffness_exponent
        par[E.P_LDREF] = self.damping_n_s_per_m
        par[E.P_LND] = self.damping_exponent
        par[E.P_LHMIN] = self.min_gap_m
        return EngineRow(self.etype, par)


@dataclass(frozen=True)
class Interface:
    """Elements acting in parallel between two neighbouring bodies of the chain."""

    name: str
    elements: tuple[Element, ...]

    def seat_offset_m(self) -> float:
        """Penetration [m] of the interface's seat at equilibrium (the last seat's; 0
        without one): the reference of its stops' clearances."""
        off = 0.0
        for el in self.elements:
            o = el.seat_offset_m()
            if o is not None:
                off = o
        return off


@dataclass(frozen=True)
class ChainModel:
    """A seal as a chain: rings (rotor side first) and the N+1 interfaces joining
    rotor face, rings and housing."""

    name: str
    rings: tuple[Ring, ...]
    interfaces: tuple[Interface, ...]
    description: str = ""

    def __post_init__(self) -> None:
        if len(self.interfaces) != len(self.rings) + 1:
            raise ChainError(
                f"{self.name}: a chain of {len(self.rings)} rings needs "
                f"{len(self.rings) + 1} interfaces, got {len(self.interfaces)}"
            )
        for r in self.rings:
            if not (r.mass_kg > 0 and np.isfinite(r.mass_kg)):
                raise ChainError(f"{self.name}: ring {r.name}: mass must be > 0 kg")
            if not (r.tilt_inertia_kg_m2 > 0 and np.isfinite(r.tilt_inertia_kg_m2)):
                raise ChainError(f"{self.name}: ring {r.name}: tilt inertia must be > 0")
