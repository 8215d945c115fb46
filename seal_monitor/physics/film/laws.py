"""Film laws: what the chain needs of a gas film (``FilmLaw``), and two simple analytic laws
for tests and for seals whose film is given by its coefficients rather than its geometry.

``GasFilm`` (narrow groove theory, ``gasfilm``) is the third ``FilmLaw``. All methods take gaps
h [m] as scalars or arrays and return the same shape; SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["FilmLaw", "PlainFaceFilm", "PowerLawFilm"]


class FilmLaw(Protocol):
    """What a gas film model supplies to the chain (vectorised over the gap h [m])."""

    def force_n(self, h_m: ArrayLike) -> np.ndarray:
        """Opening force [N]."""
        ...

    def stiffness_n_per_m(self, h_m: ArrayLike) -> np.ndarray:
        """Static stiffness -dF/dh [N/m]."""
        ...

    def k_inf_n_per_m(self, h_m: ArrayLike) -> np.ndarray:
        """Locked-gas (high-frequency) stiffness [N/m]."""
        ...

    def squeeze_damping_n_s_per_m(self, h_m: ArrayLike) -> np.ndarray:
        """Low-frequency squeeze damping C0 [N s/m]."""
        ...

    def tilt_stiffness_n_m_per_rad(self, h_m: ArrayLike) -> np.ndarray:
        """Static tilt stiffness [N m/rad]."""
        ...

    def tilt_damping_n_m_s_per_rad(self, h_m: ArrayLike) -> np.ndarray:
        """Tilt squeeze damping [N m s/rad]."""
        ...

    def equilibrium_gap_m(self, closing_force_n: float) -> float:
        """Gap [m] where the opening force equals ``closing_force_n`` [N]."""
        ...



@dataclass(frozen=True)
class PowerLawFilm:
    """Power-law film: F(h) = F_inf + A h^-m ; K_s = m A h^-(m+1) ; K_inf = kinf_factor F/h ;
    C0 = c0_ref (h_ref/h)^3. Tilt coefficients from the axial ones with the face's
    radius of gyration r_g: K_a = K r_g^2, C_a = C r_g^2.

    Construct with :meth:`from_equilibrium` from a closing force, gap and stiffness.
    """

    f_inf_n: float
    a_coef: float
    m_exp: float
    kinf_factor: float
    c0_ref_n_s_per_m: float
    h_ref_m: float
    r_gyration_m: float

    @classmethod
    def from_equilibrium(cls, closing_force_n: float, gap_m: float, stiffness_n_per_m: float,
                         squeeze_damping_n_s_per_m: float, r_gyration_m: float,
                         m_exp: float = 1.5, kinf_factor: float = 1.0) -> PowerLawFilm:
        """A law with F(gap_m) = closing_force_n [N] and K_s(gap_m) = stiffness [N/m]."""
        a_h = stiffness_n_per_m * gap_m / m_exp  # A h^-m at the gap
        f_inf = closing_force_n - a_h
        if f_inf < 0:
            raise ValueError("stiffness too high for this closing force and exponent")
        return cls(f_inf, a_h * gap_m**m_exp, m_exp, kinf_factor,
                   squeeze_damping_n_s_per_m, gap_m, r_gyration_m)

    def force_n(self, h_m: ArrayLike) -> np.ndarray:
        """Opening force [N] at gap h_m [m]."""
        h = np.asarray(h_m, float)
        return self.f_inf_n + self.a_coef * h ** (-self.m_exp)

    def stiffness_n_per_m(self, h_m: ArrayLike) -> np.ndarray:
        """Static stiffness -dF/dh [N/m]."""
        h = np.asarray(h_m, float)
        return self.m_exp * self.a_coef * h ** (-self.m_exp - 1)

    def k_inf_n_per_m(self, h_m: ArrayLike) -> np.ndarray:
        """Locked-gas (high-frequency) stiffness [N/m]; always above K_s."""
        h = np.asarray(h_m, float)
        return np.maximum(self.kinf_factor * self.force_n(h) / h,
                          1.5 * self.stiffness_n_per_m(h))

    def squeeze_damping_n_s_per_m(self, h_m: ArrayLike) -> np.ndarray:
        """Low-frequency squeeze damping [N s/m]."""
        h = np.asarray(h_m, float)
        return self.c0_ref_n_s_per_m * (self.h_ref_m / h) ** 3

    def tilt_stiffness_n_m_per_rad(self, h_m: ArrayLike) -> np.ndarray:
        """Static tilt stiffness [N m/rad]."""
        return self.stiffness_n_per_m(h_m) * self.r_gyration_m**2

    def tilt_damping_n_m_s_per_rad(self, h_m: ArrayLike) -> np.ndarray:
        """Tilt squeeze damping [N m s/rad]."""
        return self.squeeze_damping_n_s_per_m(h_m) * self.r_gyration_m**2

    def equilibrium_gap_m(self, closing_force_n: float) -> float:
        """Gap [m] where F(h) equals closing_force_n [N]."""
        if closing_force_n <= self.f_inf_n:
            raise ValueError("closing force below the film's asymptotic force: no equilibrium")
        from scipy.optimize import brentq  # here: importing the film laws stays light

        return float(brentq(lambda h: float(self.force_n(h)) - closing_force_n, 1e-9, 1e-3,
                            xtol=1e-16, rtol=1e-14))


@dataclass(frozen=True)
class PlainFaceFilm:
    """Fluid film between plain (ungrooved) parallel annular faces r1..r2: the contact seal's
    film in separation mode (the paper's K0, D0 of Fig. 2b).

    Static force: the hydrostatic share F_h [N] of the sealed pressure (pressure gradient
    factor), independent of the gap for parallel faces; a vanishing static stiffness
    (1e-3 K_inf) keeps the law well posed. Dynamic: the squeeze film of an annulus,
    C0 = 3 pi mu / (2 h^3) [r2^4 - r1^4 - (r2^2 - r1^2)^2 / ln(r2/r1)], stiffening to the
    locked-gas limit K_inf = p_m A / h at high squeeze numbers (Maxwell-Zener).
    """

    r_inner_m: float
    r_outer_m: float
    static_force_n: float
    mean_pressure_pa: float
    viscosity_pa_s: float
    reference_gap_m: float

    @property
    def area_m2(self) -> float:
        """Face area pi (r2^2 - r1^2) [m^2]."""
        return float(np.pi * (self.r_outer_m**2 - self.r_inner_m**2))

    def k_inf_n_per_m(self, h_m: ArrayLike) -> np.ndarray:
        """Locked-gas stiffness p_m A / h [N/m]."""
        return self.mean_pressure_pa * self.area_m2 / np.asarray(h_m, float)

    def stiffness_n_per_m(self, h_m: ArrayLike) -> np.ndarray:
        """Static stiffness [N/m]: 1e-3 of K_inf (parallel faces carry a gap-independent
        hydrostatic force)."""
        return 1e-3 * self.k_inf_n_per_m(h_m)

    def force_n(self, h_m: ArrayLike) -> np.ndarray:
        """Static film force [N]: F_h at the reference gap."""
        h = np.asarray(h_m, float)
        return self.static_force_n + 1e-3 * self.mean_pressure_pa * self.area_m2 * np.log(
            self.reference_gap_m / h)

    def squeeze_damping_n_s_per_m(self, h_m: ArrayLike) -> np.ndarray:
        """Incompressible squeeze damping of the parallel annulus [N s/m]."""
        h = np.asarray(h_m, float)
        r1, r2 = self.r_inner_m, self.r_outer_m
        bracket = r2**4 - r1**4 - (r2**2 - r1**2) ** 2 / np.log(r2 / r1)
        return 3 * np.pi * self.viscosity_pa_s / (2 * h**3) * bracket

    def tilt_stiffness_n_m_per_rad(self, h_m: ArrayLike) -> np.ndarray:
        """Static tilt stiffness K_s r_g^2 [N m/rad], r_g^2 = (r2^2 + r1^2) / 4."""
        rg2 = (self.r_outer_m**2 + self.r_inner_m**2) / 4
        return self.stiffness_n_per_m(h_m) * rg2

    def tilt_damping_n_m_s_per_rad(self, h_m: ArrayLike) -> np.ndarray:
        """Tilt squeeze damping C0 r_g^2 [N m s/rad], r_g^2 = (r2^2 + r1^2) / 4."""
        rg2 = (self.r_outer_m**2 + self.r_inner_m**2) / 4
        return self.squeeze_damping_n_s_per_m(h_m) * rg2

    def equilibrium_gap_m(self, closing_force_n: float) -> float:
        """The reference gap (the film's static force does not depend on the gap)."""
        return self.reference_gap_m
