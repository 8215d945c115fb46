"""The 1-D ring chain: rigid rings joined by interface elements, driven by the rotor face.

A seal is a chain ``rotor face -> interface 0 -> ring 1 -> interface 1 -> ... -> ring N ->
interface N -> housing``. Each interface holds elements acting in parallel (springs, dampers,
Coulomb friction, unilateral seats/stops, gas or liquid film). The paper's one-, two- and
three-mass seals are configurations of this one chain (see :mod:`.presets`).

Units: SI throughout. Axial coordinate positive from the rotor face towards the housing;
displacements are measured from static equilibrium. Element forces are positive when they
push the two bodies they join apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from . import engine as E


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


@dataclass(frozen=True)
class Linear:
    """Spring and viscous damper, axial and tilt; preload_n is its static force [N]."""

    stiffness_n_per_m: float = 0.0
    damping_n_s_per_m: float = 0.0
    tilt_stiffness_n_m_per_rad: float = 0.0
    tilt_damping_n_m_s_per_rad: float = 0.0
    preload_n: float = 0.0
    name: str = "linear"


@dataclass(frozen=True)
class Friction:
    """Coulomb friction with sticking: a pre-slip stiffness [N/m] in series with a slider
    that slips at slip_force_n [N] (elasto-plastic O-ring friction). Carries no static load."""

    slip_force_n: float
    preslip_stiffness_n_per_m: float
    name: str = "friction"


@dataclass(frozen=True)
class Contact:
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


@dataclass(frozen=True)
class GasFilmElement:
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


@dataclass(frozen=True)
class LiquidFilmElement:
    """Kelvin-Voigt liquid film: F = preload (h_ref/h)^n_k + d_ref (h_ref/h)^n_d (-dh/dt),
    h = reference_gap_m - compression [m]."""

    reference_gap_m: float
    preload_n: float
    stiffness_exponent: float
    damping_n_s_per_m: float
    damping_exponent: float = 3.0
    min_gap_m: float = 1e-8
    name: str = "liquid_film"


Element = Linear | Friction | Contact | GasFilmElement | LiquidFilmElement


@dataclass(frozen=True)
class Interface:
    """Elements acting in parallel between two neighbouring bodies of the chain."""

    name: str
    elements: tuple[Element, ...]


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
            raise ValueError(
                f"{self.name}: a chain of {len(self.rings)} rings needs "
                f"{len(self.rings) + 1} interfaces, got {len(self.interfaces)}"
            )
        for r in self.rings:
            if not (r.mass_kg > 0 and np.isfinite(r.mass_kg)):
                raise ValueError(f"{self.name}: ring {r.name}: mass must be > 0 kg")
            if not (r.tilt_inertia_kg_m2 > 0 and np.isfinite(r.tilt_inertia_kg_m2)):
                raise ValueError(f"{self.name}: ring {r.name}: tilt inertia must be > 0")


@dataclass
class FilmTable:
    """Cubic Hermite tables in x = ln h of ln F_s, ln (K_inf - K_s), ln tau (the engine
    interpolates the quantities themselves: see engine_film_rows)."""

    x0: float
    dx: float
    y: np.ndarray  # (3, n)
    dy: np.ndarray  # (3, n)
    notes: list[str] = field(default_factory=list)


def build_film_table(
    film: FilmLaw, h_min_m: float = 0.02e-6, h_max_m: float = 60e-6, n: int = 241
) -> FilmTable:
    """Tabulate a film law on a uniform grid in ln h for the compiled engine (on the film's
    own tabulated range where it has one; the engine extrapolates linearly in ln-ln)."""
    tab = getattr(film, "table", None)
    if callable(tab):
        t = tab()
        h_min_m = max(h_min_m, float(getattr(t, "h_min_m", h_min_m)))
        h_max_m = min(h_max_m, float(getattr(t, "h_max_m", h_max_m)))
    x = np.linspace(np.log(h_min_m), np.log(h_max_m), n)
    h = np.exp(x)
    f = np.asarray(film.force_n(h), float)
    ks = np.asarray(film.stiffness_n_per_m(h), float)
    kinf = np.asarray(film.k_inf_n_per_m(h), float)
    c0 = np.asarray(film.squeeze_damping_n_s_per_m(h), float)
    if np.any(f <= 0) or np.any(ks <= 0):
        raise ValueError("film law must give F > 0 and K_s > 0 over the table")
    dk, c0, clamped = _passive(ks, kinf, c0)
    tau = c0 / dk
    y = np.vstack([np.log(f), np.log(dk), np.log(tau)])
    dy = np.empty_like(y)
    dy[0] = -h * ks / f
    # ln dK and ln tau: derivative from a fine central difference of the film functions
    eps = 1e-4
    hp, hm = h * np.exp(eps), h * np.exp(-eps)
    dkp, c0p, _ = _passive(np.asarray(film.stiffness_n_per_m(hp)),
                           np.asarray(film.k_inf_n_per_m(hp)),
                           np.asarray(film.squeeze_damping_n_s_per_m(hp)))
    dkm, c0m, _ = _passive(np.asarray(film.stiffness_n_per_m(hm)),
                           np.asarray(film.k_inf_n_per_m(hm)),
                           np.asarray(film.squeeze_damping_n_s_per_m(hm)))
    dy[1] = (np.log(dkp) - np.log(dkm)) / (2 * eps)
    dy[2] = (np.log(c0p / dkp) - np.log(c0m / dkm)) / (2 * eps)
    notes = []
    if clamped.any():
        notes.append(
            f"film is not passive for gaps {h[clamped].min() * 1e6:.2f}-"
            f"{h[clamped].max() * 1e6:.2f} um (narrow groove theory gives K_inf < 1.05 K_s or "
            "C0 < 0 there: the grooves pump energy in); the engine uses K_inf >= 1.05 K_s and "
            "C0 >= 1e-6 s x K_s there")
    return FilmTable(float(x[0]), float(x[1] - x[0]), y, dy, notes)


#: The engine's film tables are this many times finer than the film tables they come from.
ENGINE_TABLE_REFINE = 4
#: A film quantity is interpolated by the engine directly (not as its logarithm) where that
#: stays within this relative difference of the logarithmic table everywhere on the grid.
ENGINE_TABLE_RTOL = 1e-7


def _hermite_in(x0: float, dx: float, v: np.ndarray, dv: np.ndarray, x: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite value and d/dx of the rows v (dv: d/dx at the nodes) at x within the
    grid (the engine's form: engine._film3)."""
    n = v.shape[-1]
    u = (x - x0) / dx
    i = np.clip(np.floor(u).astype(np.int64), 0, n - 2)
    t = np.clip(u - i, 0.0, 1.0)
    t2 = t * t
    t3 = t2 * t
    a, b, ma, mb = v[..., i], v[..., i + 1], dv[..., i], dv[..., i + 1]
    val = a + (3 * t2 - 2 * t3) * (b - a) + (t3 - 2 * t2 + t) * dx * ma + (t3 - t2) * dx * mb
    der = ((6 * t - 6 * t2) * (b - a) / dx + (3 * t2 - 4 * t + 1) * ma
           + (3 * t2 - 2 * t) * mb)
    return val, der


def engine_film_rows(tb: FilmTable) -> tuple[float, float, np.ndarray, np.ndarray, int]:
    """The engine's form of a film table (engine._film3): (x0, dx, values, slopes, log
    rows) on a grid ENGINE_TABLE_REFINE times finer, with the node values and x = ln h
    derivatives of F_s, K_inf - K_s and 1/tau taken from the logarithmic table.

    Rows are the quantities themselves, interpolated by cubic Hermite in x without an
    exponential per evaluation, where that stays within ENGINE_TABLE_RTOL of the exponential
    of the logarithmic table on the whole grid (checked between the nodes); otherwise (near
    the kinks of the passivity floor, see _passive) the row holds the logarithm (ln F_s,
    ln dK, -ln tau), which on the finer grid is the same function as the logarithmic table
    (cubic Hermite reproduces its cubics). Bit r of the returned mask: row r is logarithmic.
    Beyond the end nodes every row continues as the power law through the end node with
    its slope, as the logarithmic table does."""
    k = ENGINE_TABLE_REFINE
    n = tb.y.shape[1]
    m = k * (n - 1) + 1
    dxf = tb.dx / k
    xf = tb.x0 + dxf * np.arange(m)
    sgn = np.array([1.0, 1.0, -1.0])[:, None]  # row 2: ln(1/tau) = -ln tau
    lv, ldv = _hermite_in(tb.x0, tb.dx, sgn * tb.y, sgn * tb.dy, xf)
    # the nodes: exactly the logarithmic table's values and slopes where they coincide
    lv[:, ::k] = sgn * tb.y
    ldv[:, ::k] = sgn * tb.dy
    q = np.exp(lv)
    dq = q * ldv
    # check between the nodes
    xs = (xf[:-1, None] + dxf * np.linspace(0.0, 1.0, 9)[None, 1:-1]).ravel()
    ref = np.exp(_hermite_in(xf[0], dxf, lv, ldv, xs)[0])
    dirv = _hermite_in(xf[0], dxf, q, dq, xs)[0]
    rel = np.max(np.abs(dirv / ref - 1.0), axis=1)
    mask = 0
    vals = q.copy()
    slopes = dq.copy()
    for r in range(3):
        if not rel[r] <= ENGINE_TABLE_RTOL:
            mask |= 1 << r
            vals[r] = lv[r]
            slopes[r] = ldv[r]
    return float(xf[0]), float(dxf), vals, slopes, mask


def _passive(ks: np.ndarray, kinf: np.ndarray, c0: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Delta K = K_inf - K_s and C0 floored to a passive (energy-absorbing) Maxwell branch:
    Delta K >= 0.05 K_s and C0 >= 1e-6 s x K_s. Returns (dK, C0, clamped mask)."""
    dk = kinf - ks
    dk_min = 0.05 * ks
    c0_min = 1e-6 * ks
    clamped = (dk < dk_min) | (c0 < c0_min)
    return np.maximum(dk, dk_min), np.maximum(c0, c0_min), clamped


@dataclass
class CompiledChain:
    """Flat arrays of a ChainModel for the compiled engine (see engine.py)."""

    model: ChainModel
    n_rings: int
    n_state: int
    mass: np.ndarray
    inertia: np.ndarray
    p_force: np.ndarray
    p_moment: np.ndarray
    etype: np.ndarray
    eiface: np.ndarray
    epar: np.ndarray
    eq0: np.ndarray
    etab: np.ndarray
    tab_y: np.ndarray
    tab_dy: np.ndarray
    tab_x0: np.ndarray
    tab_dx: np.ndarray
    tab_n: np.ndarray
    gap_elem: int
    gap_kind: int  # 0 gas film gap, 1 contact-face separation
    seat_elem: int
    equilibrium_gap_m: float
    closing_force_n: float
    element_names: list[str] = field(default_factory=list)
    interface_names: list[str] = field(default_factory=list)
    ring_names: list[str] = field(default_factory=list)
    film_r_outer_m: float = 0.0
    gap_tol_m: float = 1e-10
    notes: list[str] = field(default_factory=list)

    @property
    def contact_gap_m(self) -> float:
        """Gap at which asperity contact of the faces sets in [m]: 4 sigma (combined rms
        roughness) for a gas-film seal, 0 for a contact seal."""
        if self.gap_kind != 0 or self.gap_elem < 0:
            return 0.0
        return 4.0 * float(self.epar[self.gap_elem][E.P_SIG])

    def atol(self, gap_tol_m: float | None = None) -> np.ndarray:
        """Absolute tolerances per state component for a gap accuracy gap_tol_m [m]."""
        tol = self.gap_tol_m if gap_tol_m is None else gap_tol_m
        nr = self.n_rings
        w_ref = 2 * np.pi * 2000.0
        r = self.film_r_outer_m if self.film_r_outer_m > 0 else 0.1
        a = np.empty(self.n_state)
        a[0] = 1e-9
        a[1] = 1e-9
        a[2 : 2 + nr] = tol
        a[2 + nr : 2 + 2 * nr] = tol * w_ref
        a[2 + 2 * nr : 2 + 3 * nr] = tol / r
        a[2 + 3 * nr : 2 + 4 * nr] = tol / r * w_ref
        for e, t in enumerate(self.etype):
            q = self.eq0[e]
            if q < 0:
                continue
            if t == E.GAS_FILM:
                a[q] = tol * self._film_ks[e]
                a[q + 1] = tol / r * max(self.epar[e, E.P_KAS], 1.0)
            elif t == E.FRICTION:
                a[q] = tol
        return a

    _film_ks: dict[int, float] = field(default_factory=dict)


def compile_chain(model: ChainModel, gap_tol_m: float = 1e-10) -> CompiledChain:
    """Flatten a ChainModel into engine arrays, computing static forces, offsets and the
    equilibrium gap. Raises ValueError for inconsistent configurations."""
    nr = len(model.rings)
    mass = np.array([r.mass_kg for r in model.rings], float)
    inertia = np.array([r.tilt_inertia_kg_m2 for r in model.rings], float)
    etype: list[int] = []
    eiface: list[int] = []
    epar: list[np.ndarray] = []
    eq0: list[int] = []
    etab: list[int] = []
    names: list[str] = []
    tables: list[FilmTable] = []
    n_state = 2 + 4 * nr
    static = np.zeros(nr + 1)
    gap_elem = -1
    gap_kind = 0
    seat_elem = -1
    eq_gap = 0.0
    closing = 0.0
    film_ro = 0.0
    film_ks: dict[int, float] = {}
    for k, iface in enumerate(model.interfaces):
        seat_offset = 0.0
        for el in iface.elements:
            if isinstance(el, Contact) and el.kind == "seat":
                seat_offset = el.preload_n / el.stiffness_n_per_m
        for el in iface.elements:
            p = np.zeros(E.NPAR)
            q = -1
            tab = -1
            e_index = len(etype)
            if isinstance(el, Linear):
                t = E.LINEAR
                p[E.P_K] = el.stiffness_n_per_m
                p[E.P_D] = el.damping_n_s_per_m
                p[E.P_KA] = el.tilt_stiffness_n_m_per_rad
                p[E.P_DA] = el.tilt_damping_n_m_s_per_rad
                p[E.P_S] = el.preload_n
            elif isinstance(el, Friction):
                t = E.FRICTION
                if el.slip_force_n < 0 or el.preslip_stiffness_n_per_m <= 0:
                    raise ValueError(f"{iface.name}/{el.name}: friction needs R >= 0, k_b > 0")
                p[E.P_KB] = el.preslip_stiffness_n_per_m
                p[E.P_R] = el.slip_force_n
                q = n_state
                n_state += 1
            elif isinstance(el, Contact):
                t = E.CONTACT
                if el.stiffness_n_per_m <= 0 or not (0.0 <= el.restitution <= 1.0):
                    raise ValueError(f"{iface.name}/{el.name}: contact needs k > 0, 0<=e<=1")
                p[E.P_KC] = el.stiffness_n_per_m
                p[E.P_CHI] = (
                    1.5 * (1 - el.restitution) * el.stiffness_n_per_m / el.reference_velocity_m_s
                )
                if el.kind == "seat":
                    if el.preload_n <= 0:
                        raise ValueError(f"{iface.name}/{el.name}: a seat needs a preload > 0")
                    p[E.P_SIDE] = 1.0
                    p[E.P_OFF] = seat_offset
                    p[E.P_S] = el.preload_n
                    if seat_elem < 0 and k == 0 and nr >= 1:
                        seat_elem = e_index
                elif el.kind == "stop":
                    p[E.P_SIDE] = -1.0
                    p[E.P_OFF] = -(seat_offset + el.clearance_m)
                else:
                    raise ValueError(f"{iface.name}/{el.name}: contact kind must be seat|stop")
            elif isinstance(el, GasFilmElement):
                t = E.GAS_FILM
                h0 = float(el.film.equilibrium_gap_m(el.closing_force_n))
                tbl = build_film_table(el.film)
                tab = len(tables)
                tables.append(tbl)
                p[E.P_H0] = h0
                p[E.P_RO] = el.r_outer_m
                p[E.P_RI] = el.r_inner_m
                p[E.P_SIG] = el.roughness_rms_m
                p[E.P_KE] = el.contact_coefficient_pa
                h0a = np.array([h0])
                ks = float(el.film.stiffness_n_per_m(h0a)[0])
                kinf = float(el.film.k_inf_n_per_m(h0a)[0])
                kas = float(el.film.tilt_stiffness_n_m_per_rad(h0a)[0])
                cas = float(el.film.tilt_damping_n_m_s_per_rad(h0a)[0])
                tilt_kinf = getattr(el.film, "tilt_k_inf_n_m_per_rad", None)
                if tilt_kinf is not None:  # the film model's own locked-gas tilt stiffness
                    dka = float(tilt_kinf(h0a)[0]) - kas
                else:  # same ratio as axially
                    dka = kas * (kinf - ks) / ks
                dka = max(dka, 0.05 * kas)
                cas = max(cas, 1e-6 * kas)
                p[E.P_KAS] = kas
                p[E.P_DKA] = dka
                p[E.P_TAUA] = cas / dka
                p[E.P_HFLOOR] = 0.02e-6
                # the static force is the film force at h0 (closing force)
                p[E.P_S] = el.closing_force_n
                q = n_state
                n_state += 2
                film_ks[e_index] = ks
                if gap_elem < 0:
                    gap_elem = e_index
                    gap_kind = 0
                    eq_gap = h0
                    closing = el.closing_force_n
                    film_ro = el.r_outer_m
            elif isinstance(el, LiquidFilmElement):
                t = E.LIQUID_FILM
                p[E.P_LHREF] = el.reference_gap_m
                p[E.P_LNK] = el.stiffness_exponent
                p[E.P_LDREF] = el.damping_n_s_per_m
                p[E.P_LND] = el.damping_exponent
                p[E.P_LHMIN] = el.min_gap_m
                p[E.P_S] = el.preload_n
            else:  # pragma: no cover - type guard
                raise TypeError(f"unknown element {el!r}")
            static[k] += p[E.P_S]
            etype.append(t)
            eiface.append(k)
            epar.append(p)
            eq0.append(q)
            etab.append(tab)
            names.append(f"{iface.name}/{el.name}")
    if gap_elem < 0:
        # contact seal: the face is the first seat that joins the rotor face to ring 1
        for e, (t, k) in enumerate(zip(etype, eiface, strict=True)):
            if t == E.CONTACT and k == 0 and epar[e][E.P_SIDE] > 0:
                gap_elem = e
                gap_kind = 1
                closing = float(static[0])
                break
        seat_elem = -1
    if gap_elem < 0:
        raise ValueError(f"{model.name}: the chain has neither a gas film nor a face contact")
    # external forces keep the static state in equilibrium: P_i = S_i - S_{i-1}
    p_force = np.array([static[i + 1] - static[i] for i in range(nr)], float)
    p_moment = np.zeros(nr)
    nt = max(len(tables), 1)
    # the engine's form (engine_film_rows): tab_n[i] nodes, then column tab_n[i] of row 0
    # holds the mask of the rows that are logarithms
    rows = [engine_film_rows(tb) for tb in tables]
    nx = max((r[2].shape[1] + 1 for r in rows), default=3)
    tab_y = np.zeros((nt, 3, nx))
    tab_dy = np.zeros((nt, 3, nx))
    tab_x0 = np.zeros(nt)
    tab_dx = np.ones(nt)
    tab_n = np.full(nt, 2, dtype=np.int64)
    for i, (x0, dxf, vals, slopes, mask) in enumerate(rows):
        m = vals.shape[1]
        tab_y[i, :, :m] = vals
        tab_dy[i, :, :m] = slopes
        tab_y[i, 0, m] = float(mask)
        tab_x0[i] = x0
        tab_dx[i] = dxf
        tab_n[i] = m
    cc = CompiledChain(
        model=model,
        n_rings=nr,
        n_state=n_state,
        mass=mass,
        inertia=inertia,
        p_force=p_force,
        p_moment=p_moment,
        etype=np.array(etype, dtype=np.int64),
        eiface=np.array(eiface, dtype=np.int64),
        epar=np.array(epar, float).reshape(len(epar), E.NPAR),
        eq0=np.array(eq0, dtype=np.int64),
        etab=np.array(etab, dtype=np.int64),
        tab_y=tab_y,
        tab_dy=tab_dy,
        tab_x0=tab_x0,
        tab_dx=tab_dx,
        tab_n=tab_n,
        gap_elem=gap_elem,
        gap_kind=gap_kind,
        seat_elem=seat_elem,
        equilibrium_gap_m=eq_gap,
        closing_force_n=closing,
        element_names=names,
        interface_names=[i.name for i in model.interfaces],
        ring_names=[r.name for r in model.rings],
        film_r_outer_m=film_ro,
        gap_tol_m=gap_tol_m,
    )
    cc._film_ks = film_ks
    cc.notes = [n for t in tables for n in t.notes]
    return cc
