"""The one unit system of shearnet: force scales, LF_DEM's unit suffixes, conversions (spec §1).

Used alike by the TOML configuration (:mod:`shearnet.config`), the models (``bind``) and
the LF_DEM readers (:mod:`shearnet.io.lfdem.params`).

Internally shearnet works in LF_DEM's internal units: length a (the small radius) and, under
rate control, force F_H = 6πη0 a² γ̇ and time 1/γ̇ (so time = strain and γ̇ = 1). A run is
stated in the units of one *force scale* X (``"cl"`` critical load, ``"r"`` repulsion,
``"h"`` hydrodynamic); a bare number is in that unit. The imposed rate in those units is
γ̇_tilde = F_H/F_X (``-r 0.1cl``: F_CL = 10 F_H). Under stress control (spec §1.5) the
internal force unit is F_X itself and the ``s`` scale is the imposed stress.

A quantity given with suffix u converts to internal units as (spec §1.2):
force f_u → f_u · F_u ; time t_u (in units of 6πη0a²/F_u) → t_u / F_u, where F_u is the
internal value of one unit of u (:meth:`Units.scale_value`). Outputs follow LF_DEM
(spec §1.4): stress × 6π/F_X, force / F_X, rate × γ̇_tilde.
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping

from .errors import ConfigError, suggest

#: the force scales a TOML run may be stated in ([flow] unit)
FORCE_SCALES = ("h", "cl", "r")

#: every unit suffix and the force scale it names (spec §1.2)
UNIT_SUFFIXES: dict[str, str] = {
    "h": "hydrodynamic force F_H = 6πη0a²γ̇",
    "r": "repulsion amplitude F_R",
    "cl": "critical load F_CL",
    "b": "Brownian force kT/a",
    "c": "cohesion",
    "ft": "maximum tangential force",
    "m": "magnetic force",
    "kn": "normal stiffness kn",
    "kt": "tangential stiffness kt",
    "kr": "rolling stiffness kr",
    "s": "imposed shear stress (stress control only)",
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z]*)\s*$")


def parse_quantity(value: object, what: str = "value", allowed: Mapping[str, str] | None = None,
                   label: str = "the units defined in this run are") -> tuple[float, str | None]:
    """``2000``, ``"2000cl"``, ``"1e-3h"`` → (number, suffix); suffix ``None`` = the run's unit.

    A :class:`ConfigError` starting with ``what`` for a non-number or an unknown suffix. With
    ``allowed`` (suffix → description, e.g. :meth:`Units.defined`) the suffix must be one of
    them and the message lists them after ``label``.
    """
    if isinstance(value, bool):
        raise ConfigError(f"{what}: expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value), None
    m = _QUANTITY.match(value) if isinstance(value, str) else None
    if not m:
        raise ConfigError(f"{what}: expected a number with an optional unit suffix (e.g. 2000 or '2000cl'), "
                          f"got {value!r}")
    unit = m.group(2) or None
    if unit is None:
        pass
    elif allowed is None:
        if unit not in UNIT_SUFFIXES:
            raise ConfigError(f"{what}: unknown unit suffix {unit!r} in {value!r}" + suggest(unit, UNIT_SUFFIXES)
                              + f"; known suffixes: {', '.join(UNIT_SUFFIXES)}")
    elif unit not in allowed:
        reason = (f"unit {unit!r} ({UNIT_SUFFIXES[unit]}) is not defined" if unit in UNIT_SUFFIXES
                  else f"unknown unit {unit!r}{suggest(unit, allowed)}")
        listing = ", ".join(f"{u} ({d})" if d else u for u, d in allowed.items())
        raise ConfigError(f"{what}: {reason}; {label} {listing}")
    return float(m.group(1)), unit


class Units:
    """The force scales of a run (internal value of one unit of each) and the conversions.

    ``Units("cl", 0.1)`` is LF_DEM's ``-r 0.1cl`` (internal unit F_H, F_CL = 10);
    ``Units("r", control="stress", stress=5)`` is ``-s 5r`` (internal unit F_R, the ``s``
    scale 5). ``others`` adds scales given directly in internal units, e.g. ``(("r", 2.0),)``;
    :meth:`define` adds one stated in another unit (``kt = 0.5kn``).
    """

    def __init__(self, scale: str = "h", rate: float = 1.0, others: tuple[tuple[str, float], ...] = (),
                 control: str = "rate", stress: float = 0.0) -> None:
        if control not in ("rate", "stress"):
            raise ConfigError(f"flow control must be 'rate' or 'stress', got {control!r}")
        if scale not in UNIT_SUFFIXES or scale == "s":
            shown = ", ".join(u for u in UNIT_SUFFIXES if u != "s")
            raise ConfigError(f"unknown force scale {scale!r}{suggest(str(scale), UNIT_SUFFIXES)}; use one of {shown}")
        value = stress if control == "stress" else rate
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigError(f"the imposed {control} must be a positive finite number, not {value!r}")
        #: the run's force unit X: a bare number is in units of F_X
        self.scale = scale
        self.control = control
        #: γ̇_tilde = F_H/F_X under rate control; 1 under stress control (the rate is solved for)
        self.rate = float(rate) if control == "rate" else 1.0
        #: imposed σ_xz in F_X/(6π a²) under stress control
        self.stress = float(stress)
        #: suffix → internal value of one unit of that force scale
        self.scales: dict[str, float] = {}
        if control == "rate":
            self.scales["h"] = 1.0
            if scale == "h" and self.rate != 1.0:
                raise ConfigError(f"a rate in hydrodynamic units ('h') is always 1 (F_H = 6πη0a²γ̇), got {rate:g}: "
                                  "state it in another force scale, e.g. 0.1cl")
            self.scales[scale] = 1.0 / self.rate
        else:
            if scale == "h":
                raise ConfigError("stress control cannot use hydrodynamic units ('h'); use e.g. 'r' or 'cl' (spec §1.5)")
            self.scales[scale] = 1.0
            self.scales["s"] = self.stress
        for name, amp in others:
            self.scales[name] = float(amp)

    @classmethod
    def from_argument(cls, control: str, text: str) -> "Units":
        """From a command-line value such as ``"0.1cl"`` (``-r``) or ``"5r"`` (``-s``)."""
        value, unit = parse_quantity(text, f"bad {control} {text!r}")
        if unit is None:
            raise ConfigError(f"the {control} {text!r} needs a unit suffix naming its force scale, e.g. 0.1cl or 1h")
        return cls(unit, control="stress", stress=value) if control == "stress" else cls(unit, value)

    @property
    def stress_control(self) -> bool:
        return self.control == "stress"

    @property
    def internal_unit(self) -> str:
        """``h`` under rate control, the run's own scale under stress control."""
        return self.scale if self.stress_control else "h"

    @property
    def imposed(self) -> float:
        """The imposed rate (γ̇_tilde) or stress, in the run's unit."""
        return self.stress if self.stress_control else self.rate

    @property
    def rate_in_force_units(self) -> float | None:
        """γ̇_tilde = F_H/F_X of a rate-controlled run (``None`` under stress control)."""
        return None if self.stress_control else self.rate

    def defined(self) -> dict[str, str]:
        """The units defined in this run: suffix → ``"critical load F_CL = 10 h"``."""
        iu = self.internal_unit
        return {u: f"{UNIT_SUFFIXES.get(u, 'force scale')}" + ("; the internal unit" if u == iu else f" = {x:g} {iu}")
                for u, x in self.scales.items()}

    def describe(self) -> str:
        """:meth:`defined` as one line: ``h (…; the internal unit), cl (critical load F_CL = 10 h)``."""
        return ", ".join(f"{u} ({d})" for u, d in self.defined().items())

    def scale_value(self, suffix: str | None = None) -> float:
        """F_u / F_internal for suffix u (``None`` or ``""``: the run's unit)."""
        u = self.scale if suffix in (None, "") else suffix
        if u in self.scales:
            return self.scales[u]
        if u == "h":
            raise ConfigError("a value in hydrodynamic units ('h') is undefined under stress control")
        if u == "s":
            raise ConfigError("the unit 's' (imposed stress) exists only under stress control")
        raise ConfigError(f"unit {u!r} ({UNIT_SUFFIXES.get(u, '?')}) is not defined in this run; "
                          f"the units defined are {self.describe()}")

    def define(self, unit: str, value: float, value_unit: str | None) -> float:
        """Define the scale ``unit`` as ``value`` in ``value_unit``; returns it internally."""
        x = self.force(value, value_unit)
        if unit in self.scales and not math.isclose(self.scales[unit], x, rel_tol=1e-12):
            raise ConfigError(f"force scale {unit!r} is given twice with different values "
                              f"({self.scales[unit]:g} and {x:g} internal units)")
        self.scales[unit] = x
        return x

    def force(self, value: float, suffix: str | None = None) -> float:
        """A force ``value`` in ``suffix`` units → internal units (zero is zero in every unit)."""
        if value == 0:
            return 0.0
        return float(value) * self.scale_value(suffix)

    def time(self, value: float, suffix: str | None = None) -> float:
        """A time in units of 6πη0a²/F_u → internal time (strain under rate control). Under
        stress control ``h`` is refused (see :meth:`time_or_strain`)."""
        if value == 0:
            return 0.0
        if self.stress_control and suffix == "h":
            raise ConfigError("a time in 'h' units is a strain: not allowed for this parameter under stress control")
        return float(value) / self.scale_value(suffix)

    def time_or_strain(self, value: float, suffix: str | None) -> tuple[float, bool]:
        """``(x, is_strain)``: an ``h`` time is the strain ``x``; other units give a time."""
        if suffix == "h":
            return float(value), True
        return self.time(value, suffix), not self.stress_control  # rate control: time == strain

    # -- output conversions (spec §1.4) -------------------------------------------------
    @property
    def stress_factor(self) -> float:
        """internal stress → output stress (F_X/(6π a²))."""
        return 6.0 * math.pi / self.scale_value(self.scale)

    @property
    def force_factor(self) -> float:
        return 1.0 / self.scale_value(self.scale)

    def __repr__(self) -> str:
        return (f"Units({self.scale!r}, control={self.control!r}, imposed={self.imposed!r}, "
                f"scales={self.scales})")
