"""Overlap-controlled contact stiffness: ``[contact] kn = "auto"`` / ``kt = "auto"`` (issue 13,
docs/physics.md "Overlap-controlled stiffness").

The spring stiffness rises during the run until the largest overlap m = −h/min(a_i, a_j)
(for k_t: the largest tangential stretch |ξ_t|/min(a_i, a_j) of the frictional contacts) no
longer exceeds its target m*. After every time step of strain Δγ = |γ̇| Δt that ended with the
largest value m (m₋ after the step before):

    ln k += min(ln(m/m*), ln 4) · Δγ/γ_up   if m > m* and m ≥ m₋,   k unchanged otherwise;   k ≤ k_max

(γ_up = 0.004: a stiffening rate proportional to the measured excess, at most a factor 4 per
γ_up). The gate m ≥ m₋ is the anti-windup: the overlap answers a stiffer spring only as the
contact relaxes against its lubrication (≈ 0.01–0.1 strain at k = 1e4–1e5 h), and while it is
falling the spring force exceeds the load, so the stiffness already set will do; without the
gate the rule kept stiffening through that delay and overshot 7× (docs/physics.md). While the
load rises the overlap rises and the rule stiffens at the full rate. The rule only stiffens — a ratchet. Within a run k therefore converges to the stiffness
the largest load met so far needs, after which the run is a fixed-k run with stationary
statistics; near DST, where the stress drops back by 10× between bursts, a rule that also
softened would follow the stress down, overshoot at every burst and make k a function of the
state (LF_DEM's later ``adjustContactModelParameters`` does that; its early one was a ratchet
on the largest force, docs/physics.md). The price is a
stiffer k than the calm needs (the overlap is then below the target, the steps shorter), and
a rare huge load keeps its stiffness for the rest of the run (bound it with ``kn_max``).

The controller's state is k (the model's stiffness) and m₋, both in the checkpoint; Δγ is that
of the step just taken, so a resume stays bit-identical.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from ..engine.state import PairList

#: response strain of the stiffening: ln k rises by ln(m/m*) per γ_up of strain
GAMMA_UP = 0.004
#: largest ln(m/m*) acted on (a factor 4 per γ_up), so the displacement-limited dt follows smoothly
MAX_EXCESS = math.log(4.0)


def stiffened(k: float, measured: float, previous: float, target: float, dgamma: float, k_max: float) -> float:
    """The stiffness after a step of strain ``dgamma`` whose largest overlap (stretch) fraction
    was ``measured``, ``previous`` after the step before (module docstring); never below ``k``,
    never above ``k_max``."""
    if not (measured > target and measured >= previous):
        return k
    return min(k * math.exp(min(math.log(measured / target), MAX_EXCESS) * dgamma / GAMMA_UP), max(k, k_max))


def max_stretch_fraction(pairs: "PairList", radius: np.ndarray) -> float:
    """Largest tangential spring stretch |ξ_t| of the frictional contacts (states 2, 3), as a
    fraction of the smaller radius of the pair (0 without frictional contacts)."""
    fr = pairs.state >= 2
    if not fr.any():
        return 0.0
    i, j = pairs.i[fr], pairs.j[fr]
    return float(np.max(np.sqrt((pairs.xt[fr] ** 2).sum(axis=1)) / np.minimum(radius[i], radius[j])))


def target_fraction(name: str, value) -> float:
    """A checked ``overlap_target`` / ``stretch_target``: a fraction of the smaller radius in (0, 1)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < 1):
        raise ConfigError(f"[contact] {name} must be a fraction of the smaller radius in (0, 1), got {value!r}")
    return float(value)
