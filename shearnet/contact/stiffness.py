"""Overlap-controlled contact stiffness: ``[contact] kn = "auto"`` / ``kt = "auto"`` (issue 13).

The spring stiffness adapts during the run so that the largest overlap −h/min(a_i, a_j) (and the
largest tangential stretch |ξ_t|/min(a_i, a_j)) stays at its target. The rule, per time step of
strain Δγ, for k = k_n with the measured largest overlap m and target m* (k_t alike):

* **integral control in log k**: ln k += (Δγ/γ_up) ln(m/m*) while m > m* (stiffen),
  ln k += (Δγ/γ_down) ln(m_hold/m*) while m_hold < m* (soften), with γ_up ≪ γ_down;
* m_hold is the largest overlap held over the last strain window (a peak detector that forgets
  with e^(−Δγ/γ_hold)), so a stiffness that a stress burst needed is kept through the quieter
  stretches between bursts — near DST the stress jumps by 10× and back within a few 0.01 strain;
* k stays within [k_min, k_max] and never changes by more than a factor e^(Δγ/γ_up·ln 4) in one
  step, so the displacement-limited dt cannot collapse.

The measured quantity is the overlap itself, not the force: right after k changes the force
jumps at fixed overlap (the contacts have not relaxed yet), which a force-based rule would read
as more load and answer with more stiffening (LF_DEM's ``adjustContactModelParameters`` works on
⟨k⟩⟨overlap⟩ averaged at output instants only and softens as fast as it stiffens; docs/physics.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError

#: stiffening / softening response strains and the peak-hold window (strain)
GAMMA_UP, GAMMA_DOWN, GAMMA_HOLD = 0.01, 0.05, 0.05
#: largest change of ln k per unit Δγ/γ_up (a factor 4 per response strain)
MAX_RATE = math.log(4.0)


def _fraction(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < 1):
        raise ConfigError(f"[contact] {name} must be a fraction of the smaller radius in (0, 1), got {value!r}")
    return float(value)


@dataclass
class Channel:
    """One adapted stiffness (normal or tangential): target, bounds and the controller state."""

    target: float
    k_min: float
    k_max: float
    hold: float = 0.0  # the peak-held measurement m_hold

    def __post_init__(self) -> None:
        if not (0 < self.k_min < self.k_max and math.isfinite(self.k_max)):
            raise ConfigError(f"[contact] stiffness bounds must satisfy 0 < min < max < inf, got "
                              f"{self.k_min!r}, {self.k_max!r}")

    def advance(self, k: float, measured: float, dgamma: float) -> float:
        """The stiffness after a step of strain ``dgamma`` in which the largest value was ``measured``."""
        self.hold = max(measured, self.hold * math.exp(-dgamma / GAMMA_HOLD))
        if measured > self.target:
            rate = min(math.log(measured / self.target), MAX_RATE) * dgamma / GAMMA_UP
        elif self.hold < self.target:
            # nothing held (no contacts): relax towards k_min at the softening rate
            ratio = self.hold / self.target if self.hold > 0 else self.k_min / k
            rate = max(math.log(ratio), -MAX_RATE) * dgamma / GAMMA_DOWN
        else:
            rate = 0.0
        return min(max(k * math.exp(rate), self.k_min), self.k_max)


class AutoStiffness:
    """The controller of ``kn = "auto"`` and/or ``kt = "auto"`` (module docstring).

    ``normal`` / ``tangential`` are :class:`Channel` s or None (that stiffness fixed). The engine
    calls :meth:`after_step` once per time step with the largest overlap and stretch fractions;
    :meth:`scalars` / :meth:`restore` carry the controller state through a checkpoint.
    """

    def __init__(self, normal: Channel | None, tangential: Channel | None) -> None:
        self.normal = normal
        self.tangential = tangential
        self.strain: float | None = None

    def after_step(self, strain: float, kn: float, kt: float, overlap: float, stretch: float) -> tuple[float, float]:
        """New (kn, kt) after a step that ended at ``strain``."""
        if self.strain is None:
            self.strain = strain
            return kn, kt
        dg = abs(strain - self.strain)
        self.strain = strain
        if self.normal is not None:
            kn = self.normal.advance(kn, overlap, dg)
        if self.tangential is not None:
            kt = self.tangential.advance(kt, stretch, dg)
        return kn, kt

    def scalars(self) -> dict[str, float]:
        out = {"auto_strain": math.nan if self.strain is None else self.strain}
        for label, ch in (("n", self.normal), ("t", self.tangential)):
            if ch is not None:
                out[f"auto_hold_{label}"] = ch.hold
        return out

    def restore(self, scalars: dict) -> None:
        s = float(scalars["auto_strain"])
        self.strain = None if math.isnan(s) else s
        for label, ch in (("n", self.normal), ("t", self.tangential)):
            if ch is not None:
                ch.hold = float(scalars[f"auto_hold_{label}"])


def overlap_target(value) -> float:
    """Checked ``overlap_target`` / ``stretch_target`` (a fraction of the smaller radius)."""
    return _fraction("overlap_target", value)


def stretch_target(value) -> float:
    return _fraction("stretch_target", value)
