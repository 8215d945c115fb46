"""The physics layer: the seal as a chain of rigid rings and interface elements, its compiled
engine, and the gas film model. Imports nothing above it (no twin, bags, ros).

Modules: ``elements`` (the element classes, each owning its engine row), ``chain`` (the chain
and its compiled form), ``layout`` (the order of every flat buffer the engine cuts),
``engine/`` (rhs, rosenbrock, events, fastpath, stream), ``equilibrium``, ``linear`` (the
exact linear fast path), ``freq``, ``reference`` (SciPy reference solutions), ``presets``,
``film/``, ``gas``, ``errors`` (ModelError and its subclasses).

The submodules are not imported here (each caller imports the ones it uses).
"""

__all__ = ["chain", "elements", "engine", "equilibrium", "errors", "film", "freq", "gas",
           "layout", "linear", "presets", "reference"]
