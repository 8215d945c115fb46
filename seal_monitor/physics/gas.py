"""Gas properties for the seal film: dynamic viscosity and specific gas constant (SI units).

Two gases are known:

``"air"``
    Dry air, molar mass 28.9647 g/mol (US Standard Atmosphere 1976), so
    R = 8.314462618 / 0.0289647 = 287.05 J/(kg K). Viscosity from Sutherland's law with the
    US Standard Atmosphere 1976 constants ``beta = 1.458e-6 kg/(m s K^0.5)``, ``S = 110.4 K``
    (the same law as White, *Viscous Fluid Flow*, Table 1-2: mu0 = 1.716e-5 Pa s at 273.15 K).
    Against the CRC Handbook table (Huber & Harvey, "Viscosity of Gases") it is within 0.3 %
    between 200 and 300 K (18.46 uPa s at 300 K, table 18.5) and reads 1.1 % low at 400 K and
    2 % low at 600 K; at the seals' 298 K it gives 18.37 uPa s.

``"natural_gas"``
    Treated as **pure methane** (CH4, molar mass 16.0428 g/mol, R = 518.27 J/(kg K)). Pipeline
    gas is 90-98 % methane with ethane, nitrogen and CO2; its molar mass is 16.5-18 g/mol (R 3-10 %
    lower) and its viscosity within about 3 % of methane's at the same temperature. The seal film
    quantities depend on R only through the leakage mass flow (proportional to 1/(R T)); forces,
    stiffness and damping are independent of R in the isothermal ideal-gas model.
    Viscosity from Sutherland's law fitted (least squares, this module) to the dilute-gas methane
    values of the CRC Handbook table (Huber & Harvey, "Viscosity of Gases": 7.7, 11.1, 14.2 and
    17.0 uPa s at 200, 300, 400 and 500 K): ``beta = 1.02934e-6 kg/(m s K^0.5)``,
    ``S = 179.28 K``, residuals within 0.6 %. At 394 K (Type 28SC) it gives 14.04 uPa s.

Both are low-pressure (dilute-gas) viscosities. The density dependence is small at seal
conditions: air at 6 MPa and 298 K is about 3 % more viscous than at 0.1 MPa, methane at 0.12 MPa
is at its dilute-gas value. The film model uses the dilute-gas value (see ``docs/film.md``).
"""

from __future__ import annotations

import math

import numpy as np

#: Universal gas constant [J/(mol K)] (CODATA 2018, exact).
R_UNIVERSAL_J_PER_MOL_K = 8.314462618

#: Per gas: molar mass [kg/mol], Sutherland beta [kg/(m s K^0.5)], Sutherland S [K],
#: validity range of the viscosity law [K].
_GASES: dict[str, tuple[float, float, float, float, float]] = {
    "air": (0.0289647, 1.458e-6, 110.4, 100.0, 1500.0),
    "natural_gas": (0.0160428, 1.02934e-6, 179.28, 150.0, 1000.0),
}

#: Names accepted by the functions of this module.
GAS_NAMES: tuple[str, ...] = tuple(_GASES)


def _lookup(gas: str) -> tuple[float, float, float, float, float]:
    try:
        return _GASES[gas]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown gas {gas!r}: expected one of {', '.join(repr(g) for g in GAS_NAMES)}"
        ) from None


def _check_temperature(temperature_k, lo: float, hi: float, gas: str) -> np.ndarray:
    t = np.asarray(temperature_k, dtype=float)
    if not np.all(np.isfinite(t)) or np.any(t <= 0.0):
        raise ValueError(f"temperature must be finite and > 0 K, got {temperature_k!r}")
    if np.any(t < lo) or np.any(t > hi):
        raise ValueError(
            f"temperature {temperature_k!r} K outside the validity range {lo:g}-{hi:g} K of the "
            f"{gas} viscosity law"
        )
    return t


def specific_gas_constant(gas: str) -> float:
    """Specific gas constant R = R_universal / M of ``gas`` [J/(kg K)]."""
    molar_mass = _lookup(gas)[0]
    return R_UNIVERSAL_J_PER_MOL_K / molar_mass


def molar_mass_kg_per_mol(gas: str) -> float:
    """Molar mass of ``gas`` [kg/mol]."""
    return _lookup(gas)[0]


def viscosity_pa_s(gas: str, temperature_k):
    """Dynamic viscosity of ``gas`` at ``temperature_k`` [K] (scalar or array) [Pa s].

    Sutherland's law ``mu = beta T^1.5 / (T + S)`` with the coefficients given in the module
    docstring. Raises ``ValueError`` for an unknown gas or a temperature that is not finite and
    positive or lies outside the law's validity range (air 100-1500 K, natural gas 150-1000 K).
    """
    _, beta, s, lo, hi = _lookup(gas)
    t = _check_temperature(temperature_k, lo, hi, gas)
    mu = beta * t**1.5 / (t + s)
    return float(mu) if mu.ndim == 0 else mu


def mean_free_path_m(gas: str, temperature_k: float, pressure_pa: float) -> float:
    """Molecular mean free path [m] from the viscosity (hard-sphere kinetic theory).

    ``lambda = (mu / p) sqrt(pi R T / 2)``; used to estimate the film's Knudsen number.
    """
    if not (math.isfinite(pressure_pa) and pressure_pa > 0.0):
        raise ValueError(f"pressure must be finite and > 0 Pa, got {pressure_pa!r}")
    mu = viscosity_pa_s(gas, temperature_k)
    r_gas = specific_gas_constant(gas)
    return float(mu / pressure_pa * math.sqrt(math.pi * r_gas * temperature_k / 2.0))
