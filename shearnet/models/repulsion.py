"""Finite-range screened electrostatic repulsion (spec §6)."""
from __future__ import annotations

import math
from typing import ClassVar

from ..errors import ConfigError
from ..interfaces import ForceModel, PairForces
from ..units import parse_quantity
from ..contact import kernels as K


class Repulsion(ForceModel):
    """f_R = F_R a* exp(−h/λ) for h > 0, F_R a* at contact (LF_DEM convention, a* reduced radius).

    ``amplitude`` F_R in the run's force units (1 when the run is in ``r`` units);
    ``length`` λ in units of a; ``max_length`` > 0 adds LF_DEM's tanh cap.
    Stress attribution 1/2–1/2 (spec §8.1). Not part of the Coulomb normal load.
    """

    name = "repulsion"
    group: ClassVar[str] = "repulsion"
    needs: ClassVar[frozenset[str]] = frozenset()
    param_names: ClassVar[tuple[str, ...]] = ("amplitude", "length", "max_length")
    param_units: ClassVar[dict[str, str]] = {"amplitude": "force", "length": "a", "max_length": "a"}
    param_docs: ClassVar[dict[str, str]] = {"amplitude": "F_R, the force at contact",
                                            "length": "λ, the screening (Debye) length",
                                            "max_length": "> 0: LF_DEM's tanh cap of the range (≤ 0: none)"}

    def __init__(self, amplitude: float | str = "1r", length: float = 0.05, max_length: float = -1.0) -> None:
        parse_quantity(amplitude, "amplitude")
        if not (math.isfinite(length) and length > 0):
            raise ConfigError(f"repulsion length must be > 0, got {length!r}")
        self.amplitude = amplitude
        self.length = float(length)
        self.max_length = float(max_length)
        self.amplitude_i = 0.0

    def bind(self, sim) -> None:
        v, s = parse_quantity(self.amplitude, "amplitude")
        self.amplitude_i = sim.units.force(v, s)  # bare: the run's unit

    def forces(self, state, pairs) -> PairForces:
        f = K.repulsion_forces(pairs.i, pairs.j, pairs.n, pairs.r, state.radius, self.amplitude_i,
                               self.length, self.max_length)
        z = f * 0.0
        return PairForces(f, z, z, None)
