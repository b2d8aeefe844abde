"""The engine: :class:`Simulation` (state + operations on triggers, HOOMD-blue style) and
its parts — the state, the hydrodynamic system, stress control, sampling, health checks."""
from ..schema import HydroParams, RunParams
from .hydrosystem import HydroSystem
from .sampling import Sample
from .simulation import Simulation
from .state import PairList, State
from .triggers import Periodic, Trigger

__all__ = ["HydroParams", "HydroSystem", "PairList", "Periodic", "RunParams", "Sample", "Simulation", "State", "Trigger"]
