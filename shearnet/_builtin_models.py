"""Table of built-in models, registered through the public ``shearnet_register`` hook."""
from __future__ import annotations


def register(registry) -> None:
    from .models.boundaries import LeesEdwards
    from .models.contact import CoulombContact, CriticalLoadContact, FrictionlessContact
    from .models.repulsion import Repulsion
    from .hydro.solver import SOLVERS
    from .models.integrators import Euler, PredictorCorrector

    for cls in (FrictionlessContact, CoulombContact, CriticalLoadContact, Repulsion):
        registry.add("force_model", cls)
    for cls in (Euler, PredictorCorrector):
        registry.add("integrator", cls)
    for cls in SOLVERS:
        registry.add("solver", cls)
    registry.add("boundary", LeesEdwards)
    try:
        from .analysis import register as register_analysis
    except ImportError:  # analysis subpackage incomplete
        return
    register_analysis(registry)
