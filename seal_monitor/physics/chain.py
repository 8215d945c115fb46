"""The 1-D ring chain: rigid rings joined by interface elements, driven by the rotor face.

A seal is a chain ``rotor face -> interface 0 -> ring 1 -> interface 1 -> ... -> ring N ->
interface N -> housing``. Each interface holds elements acting in parallel (springs, dampers,
Coulomb friction, unilateral seats/stops, gas or liquid film). The paper's one-, two- and
three-mass seals are configurations of this one chain (see :mod:`.presets`). The elements
(:mod:`.elements`) each fill their own row of the engine's arrays; this module compiles a
chain of them (:func:`compile_chain`) into :class:`CompiledChain`.

Units: SI throughout. Axial coordinate positive from the rotor face towards the housing;
displacements are measured from static equilibrium. Element forces are positive when they
push the two bodies they join apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import engine as E
from .elements import (
    ChainModel,
    Contact,
    Element,
    EngineRow,
    FilmLaw,
    Friction,
    GasFilmElement,
    Interface,
    InterfaceContext,
    Linear,
    LiquidFilmElement,
    Ring,
)
from .errors import ChainError
from .film.hermite import hermite_eval_engine as _hermite_in
from .film.table import ENGINE_TABLE_NAMES, KIND_LOG, FilmTable

__all__ = [
    "ChainError", "ChainModel", "CompiledChain", "Contact", "Element", "FilmLaw", "FilmTable",
    "Friction", "GasFilmElement", "Interface", "Linear", "LiquidFilmElement", "Ring",
    "build_film_table", "compile_chain", "engine_film_rows",
]


def build_film_table(
    film: FilmLaw, h_min_m: float = 0.02e-6, h_max_m: float = 60e-6, n: int = 241
) -> FilmTable:
    """Tabulate a film law on a uniform grid in ln h for the compiled engine (on the film's
    own tabulated range where it has one; the engine extrapolates linearly in ln-ln).

    Gaps in m. Rows ``ENGINE_TABLE_NAMES``: ln F_s [ln N], ln (K_inf - K_s) [ln N/m] and
    ln tau [ln s], after the passivity floor (``_passive``; ``notes`` says where it acts),
    with their d/d ln h; the engine reads them as ``y``/``dy`` (see ``engine_film_rows``)."""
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
    return FilmTable(
        x0=float(x[0]), dx=float(x[1] - x[0]), n=int(x.shape[0]), h_min_m=float(h[0]),
        h_max_m=float(h[-1]), force_inf_n=0.0, values=y, slopes=dy,
        kinds=np.full(3, KIND_LOG, dtype=np.int64), powers=np.zeros(3),
        names=ENGINE_TABLE_NAMES, notes=tuple(notes))


#: The engine's film tables are this many times finer than the film tables they come from.
ENGINE_TABLE_REFINE = 4
#: A film quantity is interpolated by the engine directly (not as its logarithm) where that
#: stays within this relative difference of the logarithmic table everywhere on the grid.
ENGINE_TABLE_RTOL = 1e-7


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
    """Flat arrays of a ChainModel for the compiled engine (see the engine package)."""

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
    """Flatten a ChainModel into engine arrays: each element fills its own row
    (Element.engine_row), then the static forces give the external loads and the face
    element its equilibrium gap. Raises ChainError (a ValueError) for inconsistent
    configurations."""
    nr = len(model.rings)
    mass = np.array([r.mass_kg for r in model.rings], float)
    inertia = np.array([r.tilt_inertia_kg_m2 for r in model.rings], float)
    tables: list[FilmTable] = []

    def add_table(film: FilmLaw) -> int:
        tables.append(build_film_table(film))
        return len(tables) - 1

    rows: list[EngineRow] = []
    eiface: list[int] = []
    names: list[str] = []
    for k, iface in enumerate(model.interfaces):
        ctx = InterfaceContext(k, nr, iface.seat_offset_m(), iface.name, add_table)
        for el in iface.elements:
            rows.append(el.engine_row(ctx))
            eiface.append(k)
            names.append(f"{iface.name}/{el.name}")
    # internal states after the ring states, in element order
    n_state = 2 + 4 * nr
    eq0: list[int] = []
    static = np.zeros(nr + 1)
    for row, k in zip(rows, eiface, strict=True):
        eq0.append(n_state if row.n_states else -1)
        n_state += row.n_states
        static[k] += row.par[E.P_S]
    # the face: the first gas film; a contact seal's is its first seat at the rotor face
    faces = [e for e, r in enumerate(rows) if r.face]
    seats = [e for e, r in enumerate(rows) if r.seat]
    eq_gap = closing = film_ro = 0.0
    if faces:
        gap_elem, gap_kind = faces[0], 0
        eq_gap = rows[gap_elem].equilibrium_gap_m
        closing = float(rows[gap_elem].par[E.P_S])
        film_ro = float(rows[gap_elem].par[E.P_RO])
        seat_elem = seats[0] if seats and nr >= 1 else -1
    elif seats:
        gap_elem, gap_kind, seat_elem = seats[0], 1, -1
        closing = float(static[0])
    else:
        raise ChainError(f"{model.name}: the chain has neither a gas film nor a face contact")
    # external forces keep the static state in equilibrium: P_i = S_i - S_{i-1}
    p_force = np.array([static[i + 1] - static[i] for i in range(nr)], float)
    p_moment = np.zeros(nr)
    nt = max(len(tables), 1)
    # the engine's form (engine_film_rows): tab_n[i] nodes, then column tab_n[i] of row 0
    # holds the mask of the rows that are logarithms
    film_rows = [engine_film_rows(tb) for tb in tables]
    nx = max((r[2].shape[1] + 1 for r in film_rows), default=3)
    tab_y = np.zeros((nt, 3, nx))
    tab_dy = np.zeros((nt, 3, nx))
    tab_x0 = np.zeros(nt)
    tab_dx = np.ones(nt)
    tab_n = np.full(nt, 2, dtype=np.int64)
    for i, (x0, dxf, vals, slopes, mask) in enumerate(film_rows):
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
        etype=np.array([r.etype for r in rows], dtype=np.int64),
        eiface=np.array(eiface, dtype=np.int64),
        epar=np.array([r.par for r in rows], float).reshape(len(rows), E.NPAR),
        eq0=np.array(eq0, dtype=np.int64),
        etab=np.array([r.table for r in rows], dtype=np.int64),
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
    cc._film_ks = {e: r.film_ks_n_per_m for e, r in enumerate(rows) if r.face}
    cc.notes = [n for t in tables for n in t.notes]
    return cc
