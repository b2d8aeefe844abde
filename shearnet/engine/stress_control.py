"""Stress control (spec §7.5): the shear rate that makes σ_xz equal the imposed stress.

The velocities split into a rate-independent part u0 (contact springs, repulsion, every
other force model) and a part u1 proportional to γ̇ (hydrodynamic and dashpot forcing,
solved at γ̇ = 1); so does the shear stress, σ_xz = σ0_xz + γ̇ σ1_xz, and
γ̇ = (σ_target − σ0_xz) / σ1_xz.
"""
from __future__ import annotations

import math
import time as _time
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InstabilityError
from ..stress import solvent
from .sampling import stresslets

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import Simulation

#: velocity components proportional to the shear rate (solved at γ̇ = 1 under stress control)
RATE_PROPORTIONAL = ("hydro", "dashpot")


def controlled_rate(sim: "Simulation", comp: dict[str, np.ndarray]) -> float:
    """γ̇ = (σ_target − σ0_xz)/σ1_xz from the split velocities ``comp`` (spec §7.5)."""
    t0 = _time.perf_counter()
    V = sim.state.volume
    c0 = {g: v for g, v in comp.items() if g not in RATE_PROPORTIONAL}
    c1 = {g: v for g, v in comp.items() if g in RATE_PROPORTIONAL}
    s0 = stresslets(sim, c0, sum(c0.values()), 0.0, conservative=True)
    s1 = stresslets(sim, c1, sum(c1.values()), 1.0, conservative=False)
    sig0 = sum(v[:, 2].sum() for v in s0.values()) / V
    sig1 = sum(v[:, 2].sum() for v in s1.values()) / V + solvent(1.0)[2]
    sim.timers["stress"] += _time.perf_counter() - t0
    target = sim.units.stress / (6.0 * math.pi) * sim.protocol.stress(sim.state.time)
    rate = (target - sig0) / sig1
    # the rate may turn negative for a while (the contact network carries more than the
    # imposed stress and unloads); only a non-finite value is an error
    if not math.isfinite(rate):
        raise InstabilityError(f"stress control: the shear rate is not finite at strain {sim.state.strain:.4g} "
                               "(rate-proportional stress vanished)")
    return float(rate)
