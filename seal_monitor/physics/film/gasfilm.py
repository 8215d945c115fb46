"""``GasFilm``: the gas film of one seal at one operating point as smooth functions of the gap,
tabulated once from narrow groove theory (``FilmTable``) and evaluated from the table.

SI units: gaps [m], forces [N], stiffness [N/m], damping [N s/m], mass flow [kg/s], tilt
[N m/rad, N m s/rad], times [s], frequencies [Hz].
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .geometry import TWO_PI, FaceGeometry, OperatingPoint, finite_positive
from .solve import (
    FilmCoefficients,
    FilmSolution,
    film_coefficients,
    hydrostatic_force_n,
    solve_film,
)
from .table import KIND_LOG, KIND_SCALED, TABLE_NAMES, TABLE_POWERS, FilmTable, eval_table

__all__ = ["GasFilm", "tabulate_film"]


def tabulate_film(x: np.ndarray, coef: FilmCoefficients, force_inf_n: float) -> FilmTable:
    """The film's ``FilmTable`` (rows ``TABLE_NAMES``) from its values on the grid x = ln h.

    ``coef`` holds the film at h = e^x (uniform x [ln m]), ``force_inf_n`` the large-gap force
    [N]. A quantity positive on the whole grid is tabulated as ln q, else as q h^p; slopes are
    those of the not-a-knot cubic spline through the node values, except for the force row,
    whose slope is exact (from K_s = -dF/dh).
    """
    from scipy.interpolate import CubicSpline  # here: importing the film package stays light

    n = x.shape[0]
    h = np.exp(x)
    f_inf = force_inf_n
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
    powers = np.array(TABLE_POWERS, dtype=float)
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
    return FilmTable(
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
        h_min_m = finite_positive("h_min_m", h_min_m)
        h_max_m = finite_positive("h_max_m", h_max_m)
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
        self._table = tabulate_film(x, coef, hydrostatic_force_n(geom, op))
        self.mu = op.viscosity_pa_s

    # -- export --------------------------------------------------------------------------
    def table(self) -> FilmTable:
        """The cubic-Hermite tables behind every method (for the compiled time integrator)."""
        return self._table

    def _q(self, name: str, h: ArrayLike) -> tuple:
        return eval_table(self._table, name, h)

    @property
    def force_inf_n(self) -> float:
        """Large-gap (hydrostatic) limit of the opening force [N]."""
        return self._table.force_inf_n

    # -- static ----------------------------------------------------------------------------
    def force_n(self, h: ArrayLike) -> float | np.ndarray:
        """Opening force F(h) [N] (absolute pressure over the face)."""
        return self._q("force", h)[0]

    def stiffness_n_per_m(self, h: ArrayLike) -> float | np.ndarray:
        """Static stiffness K_s = -dF/dh [N/m], the derivative of the force interpolant."""
        f, dfdh = self._q("force", h)
        return -dfdh if np.ndim(dfdh) else -float(dfdh)

    def leakage_kg_s(self, h: ArrayLike) -> float | np.ndarray:
        """Leakage mass flow from the outer to the inner radius [kg/s]."""
        return self._q("leakage", h)[0]

    def mean_pressure_pa(self, h: ArrayLike) -> float | np.ndarray:
        """Area-averaged film pressure F(h) / (pi (r2^2 - r1^2)) [Pa]."""
        return self.force_n(h) / self.geometry.face_area_m2

    def equilibrium_gap_m(self, closing_force_n: ArrayLike) -> float | np.ndarray:
        """Gap [m] where F(h) equals ``closing_force_n`` [N] (scalar or array).

        Raises ValueError when the closing force is outside F(h_max)..F(h_min) of the table
        (no film equilibrium in the tabulated range: face contact or a blown-open seal).
        """
        from scipy.optimize import brentq  # here: importing the film package stays light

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
    def k_inf_n_per_m(self, h: ArrayLike) -> float | np.ndarray:
        """Locked-gas (high-frequency) stiffness int p / h_eff dA [N/m]."""
        return self._q("k_inf", h)[0]

    def relaxation_stiffness_n_per_m(self, h: ArrayLike) -> float | np.ndarray:
        """K_inf - K_s [N/m]: the spring of the Maxwell-Zener branch.

        Negative where the pumped film softens with frequency (K_s > K_inf: strongly pumped
        films whose pressure falls faster than 1/h, see ``docs/film.md``)."""
        return self._q("delta_k", h)[0]

    def squeeze_damping_n_s_per_m(self, h: ArrayLike) -> float | np.ndarray:
        """Low-frequency squeeze damping C0 [N s/m] (linearised compressible NGT-Reynolds).

        Negative where the gas content p h_eff of the film decreases as the gap opens
        (strong groove pumping), see ``docs/film.md``."""
        return self._q("damping", h)[0]

    def tau_s(self, h: ArrayLike) -> float | np.ndarray:
        """Relaxation time tau = C0 / (K_inf - K_s) [s] (signed).

        The one-branch Maxwell-Zener form is a stable model only where tau > 0
        (``maxwell_zener_valid``); C0 and K_inf - K_s change sign at slightly different gaps
        in strongly pumped films, leaving narrow gap windows with tau < 0."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.squeeze_damping_n_s_per_m(h) / self.relaxation_stiffness_n_per_m(h)

    def maxwell_zener_valid(self, h: ArrayLike) -> float | np.ndarray:
        """True where the axial Maxwell-Zener branch is stable (0 < tau < inf)."""
        tau = self.tau_s(h)
        return np.isfinite(tau) & (tau > 0.0)

    def squeeze_number(self, h: ArrayLike, freq_hz: ArrayLike) -> float | np.ndarray:
        """Squeeze number 12 mu w (r2 - r1)^2 / (p_m h^2) with w = 2 pi f and p_m the mean
        film pressure at h [-] (broadcasts h against freq_hz)."""
        g = self.geometry
        hh = np.asarray(h, dtype=float)
        w = TWO_PI * np.asarray(freq_hz, dtype=float)
        pm = self.mean_pressure_pa(hh)
        return 12.0 * self.mu * w * (g.r_outer_m - g.r_inner_m) ** 2 / (pm * hh**2)

    def dynamic_stiffness(self, h: ArrayLike, freq_hz: ArrayLike) -> float | np.ndarray:
        """Complex Maxwell-Zener stiffness K(s) = K_s + (K_inf - K_s) s tau / (1 + s tau),
        s = i 2 pi f [N/m]; the imaginary part over 2 pi f is the damping [N s/m]."""
        hh = np.asarray(h, dtype=float)
        s = 1j * TWO_PI * np.asarray(freq_hz, dtype=float)
        k_s = self.stiffness_n_per_m(hh)
        tau = self.tau_s(hh)
        dk = self.relaxation_stiffness_n_per_m(hh)
        return k_s + dk * s * tau / (1.0 + s * tau)

    # -- tilt ------------------------------------------------------------------------------
    def tilt_stiffness_n_m_per_rad(self, h: ArrayLike) -> float | np.ndarray:
        """Quasi-static tilt stiffness [N m/rad] (sector-wise radial film, gap h - alpha r cos)."""
        return self._q("tilt_stiffness", h)[0]

    def tilt_damping_n_m_s_per_rad(self, h: ArrayLike) -> float | np.ndarray:
        """Low-frequency tilt squeeze damping [N m s/rad] (sector-wise radial film)."""
        return self._q("tilt_damping", h)[0]

    def tilt_k_inf_n_m_per_rad(self, h: ArrayLike) -> float | np.ndarray:
        """Locked-gas tilt stiffness pi int p r^3 / h_eff dr [N m/rad]."""
        return self.tilt_stiffness_n_m_per_rad(h) + self._q("tilt_delta_k", h)[0]

    def tilt_tau_s(self, h: ArrayLike) -> float | np.ndarray:
        """Tilt relaxation time C_tilt / (K_tilt_inf - K_tilt) [s] (signed, as ``tau_s``)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.tilt_damping_n_m_s_per_rad(h) / self._q("tilt_delta_k", h)[0]

    def tilt_dynamic_stiffness(self, h: ArrayLike, freq_hz: ArrayLike) -> float | np.ndarray:
        """Complex Maxwell-Zener tilt stiffness [N m/rad], as ``dynamic_stiffness``."""
        hh = np.asarray(h, dtype=float)
        s = 1j * TWO_PI * np.asarray(freq_hz, dtype=float)
        return self.tilt_stiffness_n_m_per_rad(hh) + self.tilt_damping_n_m_s_per_rad(hh) * s / (
            1.0 + s * self.tilt_tau_s(hh)
        )

    # -- convenience -----------------------------------------------------------------------
    def solution(self, h: float) -> FilmSolution:
        """Full steady solution (pressure profile) at one gap (``solve_film``)."""
        return solve_film(self.geometry, self.operating_point, h)
