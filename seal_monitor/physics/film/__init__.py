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

Modules
-------
* ``geometry``: ``GrooveBand``, ``FaceGeometry``, ``OperatingPoint``, ``closing_force_n`` and
  the paper's seals (``paper_seal``).
* ``ngt``: the NGT flow coefficients and ``FaceModel``, the face in the march's terms.
* ``steppers`` (RK4, SDIRK4), ``shooting`` (``MassFlowShooter``: the steady mass flow) and
  ``march`` (``FaceMarch``: the linear responses): the radial solver.
* ``solve``: ``film_coefficients``, ``solve_film``, ``linearised_dynamic_stiffness``,
  ``hydrostatic_force_n``.
* ``hermite`` (the cubic Hermite interpolator) and ``table`` (``FilmTable``, the one table
  record of the film and of the chain's engine tables; ``eval_table``, ``eval_row``).
* ``gasfilm``: ``GasFilm``, the tabulated film the chain uses.
* ``laws``: the ``FilmLaw`` protocol and the simple laws ``PowerLawFilm``, ``PlainFaceFilm``.
* ``reynolds2d``: the 2-D Reynolds cross-check ``solve_reynolds_2d``.

SciPy is imported inside the functions that use it, so that importing this package (the
chain imports ``table``) does not load scipy.optimize / scipy.interpolate.
"""

from __future__ import annotations

from .gasfilm import GasFilm
from .geometry import (
    FaceGeometry,
    GrooveBand,
    OperatingPoint,
    PaperSeal,
    closing_force_n,
    paper_seal,
    rpm_to_rad_s,
)
from .hermite import hermite_eval
from .laws import FilmLaw, PlainFaceFilm, PowerLawFilm
from .ngt import DEFAULT_STEPS_PER_UNIT_LOG_R, narrow_groove_coefficients
from .reynolds2d import Reynolds2DSolution, solve_reynolds_2d
from .solve import (
    FilmCoefficients,
    FilmSolution,
    film_coefficients,
    hydrostatic_force_n,
    linearised_dynamic_stiffness,
    solve_film,
)
from .table import (
    ENGINE_TABLE_NAMES,
    KIND_LOG,
    KIND_SCALED,
    TABLE_NAMES,
    FilmTable,
    eval_row,
    eval_table,
)

__all__ = [
    "DEFAULT_STEPS_PER_UNIT_LOG_R",
    "ENGINE_TABLE_NAMES",
    "KIND_LOG",
    "KIND_SCALED",
    "TABLE_NAMES",
    "FaceGeometry",
    "FilmCoefficients",
    "FilmLaw",
    "FilmSolution",
    "FilmTable",
    "GasFilm",
    "GrooveBand",
    "OperatingPoint",
    "PaperSeal",
    "PlainFaceFilm",
    "PowerLawFilm",
    "Reynolds2DSolution",
    "closing_force_n",
    "eval_row",
    "eval_table",
    "film_coefficients",
    "hermite_eval",
    "hydrostatic_force_n",
    "linearised_dynamic_stiffness",
    "narrow_groove_coefficients",
    "paper_seal",
    "rpm_to_rad_s",
    "solve_film",
    "solve_reynolds_2d",
]
