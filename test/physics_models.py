"""Small seal models with analytic film laws, for engine tests that must not depend on the
narrow-groove film solver."""

from __future__ import annotations

import numpy as np

from seal_monitor.physics.chain import (
    ChainModel,
    Contact,
    Friction,
    GasFilmElement,
    Interface,
    Linear,
    Ring,
)
from seal_monitor.physics.film import PowerLawFilm

RO, RI = 0.1125, 0.08985
RG = float(np.sqrt((RO**2 + RI**2) / 4))


def _ring(name: str, m: float) -> Ring:
    return Ring(name, m, m * (RO**2 + RI**2) / 4)


def film() -> PowerLawFilm:
    """N370-like film: 74.8 kN at 2.2 um, K_s 7.6e9 N/m, C0 1.28e7 N s/m."""
    return PowerLawFilm.from_equilibrium(74843.0, 2.2e-6, 7.6e9, 1.28e7, RG)


def face() -> GasFilmElement:
    return GasFilmElement(film(), 74843.0, RO, RI, 0.0625e-6, 1.2e7)


def three_mass(hold_n: float = 8000.0, stop_k: float = 5e10, clearance_m: float = 50e-6,
               friction_n: float = 0.0) -> ChainModel:
    mount = [Linear(5.84e6, 4180.0, 5.84e6 * RG**2, 4180.0 * RG**2, 0.0, name="mount"),
             Contact("seat", 2e9, 0.5, preload_n=hold_n, name="seat"),
             Contact("stop", stop_k, 0.5, clearance_m=clearance_m, name="stop")]
    if friction_n > 0:
        mount.append(Friction(friction_n, 1e8, name="friction"))
    return ChainModel("test_three_mass", (_ring("rotor_ring", 3.82), _ring("stator_ring", 0.35),
                                          _ring("spring_ring", 0.25)), (
        Interface("rotor_mount", tuple(mount)),
        Interface("face", (face(),)),
        Interface("o_ring", (Linear(5.84e6, 4180.0, 5.84e6 * RG**2, 4180.0 * RG**2, 46.0),)),
        Interface("springs", (Linear(4600.0, 0.0, 4600.0 * RG**2, 0.0, 46.0),)),
    ))


def two_mass() -> ChainModel:
    return ChainModel("test_two_mass", (_ring("stator_ring", 0.35), _ring("spring_ring", 0.25)), (
        Interface("face", (face(),)),
        Interface("o_ring", (Linear(5.84e6, 4180.0, 5.84e6 * RG**2, 4180.0 * RG**2, 46.0),)),
        Interface("springs", (Linear(4600.0, 0.0, 4600.0 * RG**2, 0.0, 46.0),)),
    ))


def contact_seal(friction_n: float = 0.0, mass_kg: float = 1.25, k_spring: float = 30e3,
                 closing_n: float = 718.0, damping: float = 200.0) -> ChainModel:
    els = [Linear(k_spring, damping, 1.0, 1.0, 285.0, name="springs")]
    if friction_n > 0:
        els.append(Friction(friction_n, 5e7, name="friction"))
    return ChainModel("test_contact", (Ring("stator_ring", mass_kg, mass_kg * 0.0075),), (
        Interface("face", (Contact("seat", 5e8, 0.3, preload_n=closing_n, name="face"),)),
        Interface("housing", tuple(els)),
    ))
