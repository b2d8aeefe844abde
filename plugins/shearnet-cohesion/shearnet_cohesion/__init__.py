"""Short-range cohesion between near-contact pairs: the worked example of a shearnet plugin.

    f(h) = F_A a* · min(1, 1 − h/λ)   attractive, for h < λ   (0 beyond λ)

h = r − a_i − a_j is the surface gap, a* = a_i a_j/(a_i + a_j) the reduced radius (in
units of a, as for the repulsion), λ the range (units of a). The force is constant in
contact (h ≤ 0) and decays linearly to zero at h = λ. It uses only the public interfaces
(``ForceModel``, ``PairForces``, ``Configurable`` and the unit parser).
"""
from __future__ import annotations

import math

import numpy as np

from shearnet.errors import ConfigError
from shearnet.interfaces import ForceModel, PairForces
from shearnet.plugins import hookimpl
from shearnet.units import parse_quantity

__version__ = "0.1.0"


class Cohesion(ForceModel):
    """Attraction F_A a* (1 − h/λ)₊ (capped at F_A a* in contact); stress group ``cohesion``."""

    name = "cohesion"
    group = "cohesion"           # booked as its own stress group
    needs = frozenset()          # geometry only: no contact detection, no slip velocities
    param_names = ("amplitude", "range")

    def __init__(self, amplitude: float | str = 0.1, range: float = 0.05) -> None:  # noqa: A002
        parse_quantity(amplitude, "cohesion amplitude")  # rejects junk early
        if not (isinstance(range, (int, float)) and math.isfinite(range) and range > 0):
            raise ConfigError(f"cohesion range must be a positive number (units of a), got {range!r}")
        self.amplitude = amplitude
        self.range = float(range)
        self.amplitude_i = 0.0   # internal units, set by bind()

    def bind(self, sim) -> None:
        v, s = parse_quantity(self.amplitude, "cohesion amplitude")
        self.amplitude_i = sim.units.force(v, s)
        reach = sim.hydro.lub_max_gap * float(sim.state.radius.min())
        if sim.hydro.interaction_range <= 0 and self.range > reach:
            raise ConfigError(f"cohesion range {self.range:g} exceeds the pair-search reach {reach:g} "
                              "(raise [hydro] lub_max_gap or interaction_range)")

    def forces(self, state, pairs) -> PairForces:
        ai, aj = state.radius[pairs.i], state.radius[pairs.j]
        h = pairs.r - ai - aj
        mag = self.amplitude_i * (ai * aj / (ai + aj)) * np.clip(1.0 - h / self.range, 0.0, 1.0)
        mag = np.where(pairs.active, mag, 0.0)   # pairs found by the last search are inert
        zero = np.zeros((len(h), 3))
        return PairForces(mag[:, None] * pairs.n, zero, zero, None)  # on i, towards j


@hookimpl
def shearnet_register(registry) -> None:
    registry.add("force_model", Cohesion)
