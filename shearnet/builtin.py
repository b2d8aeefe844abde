"""shearnet's own models, registered through the public ``shearnet_register`` hook exactly as
a plugin distribution registers its own (docs/plugins.md)."""
from __future__ import annotations

from .analysis import register as register_analysis
from .hydro.solver import SOLVERS
from .models.boundaries import LeesEdwards
from .models.contact import CoulombContact, CriticalLoadContact, FrictionlessContact
from .models.integrators import Euler, PredictorCorrector
from .models.repulsion import Repulsion
from .plugins import hookimpl


@hookimpl
def shearnet_register(registry) -> None:
    for cls in (FrictionlessContact, CoulombContact, CriticalLoadContact, Repulsion):
        registry.add("force_model", cls)
    for cls in (Euler, PredictorCorrector):
        registry.add("integrator", cls)
    for cls in SOLVERS:
        registry.add("solver", cls)
    registry.add("boundary", LeesEdwards)
    register_analysis(registry)  # graph backends
