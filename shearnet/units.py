"""Units and LF_DEM's force-scale suffix system (spec §1).

Internally shearnet works in LF_DEM's hydro units for rate control: length a (small
radius), force F_H = 6πη0 a² γ̇, time 1/γ̇ (so time = strain and γ̇ = 1). A run is
described in the units of one *force scale* X (``"cl"`` critical load, ``"r"``
repulsion, ``"h"`` hydro); the imposed rate in those units is γ̇_tilde = F_H/F_X.

A quantity given with suffix X converts to internal units as (spec §1.2):
force f_X → f_X / γ̇_tilde_X ; time t_X → t_X · γ̇_tilde_X (strain units).
Outputs follow LF_DEM (spec §1.4): stress × 6π γ̇_tilde, viscosity × 6π, rate × γ̇_tilde.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .errors import ConfigError

FORCE_SCALES = ("h", "cl", "r")
_NUM = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-z]*)\s*$")


@dataclass(frozen=True)
class Units:
    """Force scale of a run and its dimensionless rate γ̇_tilde = F_H / F_X.

    Rate control (default): internal force unit F_H, ``rate`` = γ̇_tilde. Stress control
    (``control="stress"``, spec §1.5): internal force unit F_X itself, ``stress`` the imposed
    shear stress in F_X/(6π a²); hydro units do not exist (the rate is an unknown).
    """

    scale: str = "h"
    rate: float = 1.0  # γ̇_tilde in units of `scale` (rate control)
    #: amplitudes (internal units) of the other force scales present, e.g. {"cl": 10.0}
    others: tuple[tuple[str, float], ...] = ()
    control: str = "rate"
    stress: float = 0.0  # imposed σ_xz in F_X/(6π a²) (stress control)

    def __post_init__(self) -> None:
        if self.scale not in FORCE_SCALES:
            raise ConfigError(f"unknown force scale {self.scale!r}; use one of {', '.join(FORCE_SCALES)}")
        if self.control not in ("rate", "stress"):
            raise ConfigError(f"flow control must be 'rate' or 'stress', got {self.control!r}")
        if self.control == "stress":
            if self.scale == "h":
                raise ConfigError("stress control cannot use hydrodynamic units ('h'); use e.g. 'r' or 'cl'")
            if not (math.isfinite(self.stress) and self.stress > 0):
                raise ConfigError(f"imposed stress must be a positive finite number, got {self.stress!r}")
            object.__setattr__(self, "rate", 1.0)
        elif not (math.isfinite(self.rate) and self.rate > 0):
            raise ConfigError(f"shear rate must be a positive finite number, got {self.rate!r}")

    @property
    def stress_control(self) -> bool:
        return self.control == "stress"

    def scale_value(self, suffix: str) -> float:
        """F_X / F_(internal) for suffix X (the internal value of one unit of force X)."""
        if suffix in ("", None):
            suffix = self.scale
        if self.stress_control and suffix == "h":  # (the rate is 1: the run's own scale is the unit)
            raise ConfigError("a value in hydrodynamic units ('h') is undefined under stress control")
        if suffix == "h":
            return 1.0
        if suffix == self.scale:
            return 1.0 / self.rate
        for name, value in self.others:
            if name == suffix:
                return value
        raise ConfigError(
            f"a value is given in {suffix!r} units, but this run has no {suffix!r} force scale "
            f"(its scale is {self.scale!r})"
        )

    def force(self, value: float, suffix: str = "") -> float:
        return float(value) * self.scale_value(suffix)

    def time(self, value: float, suffix: str = "") -> float:
        """Time in units of 6πη0a²/F_X → strain units."""
        return float(value) / self.scale_value(suffix)

    # -- output conversions (spec §1.4) -------------------------------------------------
    @property
    def stress_factor(self) -> float:
        """internal stress → output stress (F_X/(6π a²))."""
        return 6.0 * math.pi / self.scale_value(self.scale)

    @property
    def force_factor(self) -> float:
        return 1.0 / self.scale_value(self.scale)


def parse_quantity(value: object, what: str) -> tuple[float, str]:
    """``2000``, ``"2000cl"``, ``"1e-3h"`` → (number, suffix). Suffix '' = the run's scale."""
    if isinstance(value, bool):
        raise ConfigError(f"{what}: expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value), ""
    if isinstance(value, str):
        m = _NUM.match(value)
        if m:
            return float(m.group(1)), m.group(2)
    raise ConfigError(f"{what}: expected a number with an optional unit suffix (e.g. 2000 or '2000cl'), got {value!r}")
