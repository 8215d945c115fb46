"""Compiled kernels of the ring-chain model (numba, SI units), as a package:

- :mod:`.codes`: element types, the slots of an element's parameter row (P_*), statuses;
- :mod:`.rhs`: model evaluation: element kernels, the right-hand side and its Jacobian;
- :mod:`.linsolve`: the allocation-free LU and the position-reduced stage systems;
- :mod:`.events`: switching functions and event location (outside the stepper);
- :mod:`.rosenbrock`: the Rosenbrock stepper (tableaux, the solver contract);
- :mod:`.fastpath`: the exact linear fast path's step (with physics/linear.py);
- :mod:`.carve`: the cutters of the flat buffers laid out by physics/layout.py;
- :mod:`.stream`: the per-sample loop ``advance_samples``.

This is the one implementation of the equations of motion (see docs/physics.md). Everything
here works on flat numpy arrays prepared by :mod:`seal_monitor.physics.chain`.

Integration (docs/performance.md): each sample interval goes either through the exact linear
fast path (advance_samples / _lin_sample, with physics/linear.py) or through a Rosenbrock method
in the KPP form (Rodas4 by default; ROS4, Rodas3) over the states in use only, the rotor face
coordinates moving exactly linearly, with event location (integrate_interval). The compiled
loops allocate nothing and are compiled without numba's reference-counting runtime
(``_nrt=False``): every array they see is owned by the caller for the whole call, so no
reference-count operation (a call per array per inlined helper) is left in them. Only
eval_model and init_modes, which allocate and are called from Python, keep it.

The helpers are ``inline="always"``: numba inlines them into advance_samples /
integrate_interval whichever module they live in, so the split into modules costs no speed
(measured with bench/bench_engine.py against the single-file engine of d15c402). numba's disk
cache (``cache=True``) is keyed on each function's own file only, so a cached caller would
keep an edited helper of another module in its old form: importing the package therefore
drops the package's cache when any of its sources changed (:func:`_drop_stale_cache`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from .codes import (
    CONTACT,
    FRICTION,
    GAS_FILM,
    GT_A,
    GT_B,
    GT_X,
    LINEAR,
    LIQUID_FILM,
    N_RQ,
    N_TQ,
    NPAR,
    P_CHI,
    P_D,
    P_DA,
    P_DKA,
    P_H0,
    P_HFLOOR,
    P_K,
    P_KA,
    P_KAS,
    P_KB,
    P_KC,
    P_KE,
    P_LDREF,
    P_LHMIN,
    P_LHREF,
    P_LND,
    P_LNK,
    P_OFF,
    P_R,
    P_RI,
    P_RO,
    P_S,
    P_SIDE,
    P_SIG,
    P_TAUA,
    STATUS_BAD_INPUT,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_STEP_UNDERFLOW,
    STATUS_TOO_MANY_STEPS,
)
from .events import init_modes, switch_mode, switching

# Private kernels that the engine's table tests evaluate directly (not part of the API).
from .linsolve import _lu_factor, _red_build, _red_solve, _red_split  # noqa: F401
from .rhs import _eval, _film3, eval_model  # noqa: F401
from .rosenbrock import METHODS, RODAS3, RODAS4, ROS4, S_MAX, Tableau, integrate_interval
from .stream import advance_samples

__all__ = [
    "CONTACT", "FRICTION", "GAS_FILM", "GT_A", "GT_B", "GT_X", "LINEAR", "LIQUID_FILM",
    "METHODS", "NPAR", "N_RQ", "N_TQ", "P_CHI", "P_D", "P_DA", "P_DKA", "P_H0", "P_HFLOOR",
    "P_K", "P_KA", "P_KAS", "P_KB", "P_KC", "P_KE", "P_LDREF", "P_LHMIN", "P_LHREF", "P_LND",
    "P_LNK", "P_OFF", "P_R", "P_RI", "P_RO", "P_S", "P_SIDE", "P_SIG", "P_TAUA", "RODAS3",
    "RODAS4", "ROS4", "STATUS_BAD_INPUT", "STATUS_NONFINITE", "STATUS_OK",
    "STATUS_STEP_UNDERFLOW", "STATUS_TOO_MANY_STEPS", "S_MAX", "Tableau", "advance_samples",
    "eval_model", "init_modes", "integrate_interval", "switch_mode", "switching",
]


def _drop_stale_cache() -> None:
    """Remove numba's cached machine code of this package when any of its sources changed.

    numba keys a cached function on its own file only, but the inlined helpers of the
    compiled loops live in the other modules here: without this, editing rhs.py would leave
    stream.py's cached advance_samples running the old right-hand side. The sources' digest
    is kept next to the cache; a mismatch drops every cache file of the package (recompiled
    on first use). Costs reading the package's sources once per process."""
    here = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for src in sorted(here.glob("*.py")):
        digest.update(src.name.encode())
        digest.update(src.read_bytes())
    cache = here / "__pycache__"
    stamp = cache / "numba-sources.sha256"
    want = digest.hexdigest()
    try:
        if stamp.read_text() == want:
            return
    except OSError:
        pass
    try:
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(want)
    except OSError:  # a read-only install: numba then caches elsewhere (or not at all)
        pass


# numba loads cached code at a function's first call, so this runs before any of it does
_drop_stale_cache()
