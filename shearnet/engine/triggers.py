"""Triggers: when an operation acts, on the strain clock (HOOMD-blue's ``hoomd.trigger``,
with strain in place of the time-step counter, as LF_DEM's output clocks)."""
from __future__ import annotations

import math
from abc import ABC, abstractmethod

from ..errors import ConfigError


class Trigger(ABC):
    """Decides the strain instants at which an operation acts.

    The run loop shortens the step that would overshoot :meth:`next_after` so the state
    lands on the instant, then asks :meth:`fires_at` of every operation.
    """

    @abstractmethod
    def next_after(self, strain: float) -> float:
        """The first instant strictly after ``strain`` (``math.inf``: never again)."""

    @abstractmethod
    def fires_at(self, strain: float) -> bool:
        """Whether ``strain`` is one of the instants (within 1e-8, LF_DEM's tolerance)."""


class Periodic(Trigger):
    """Fires every ``period`` strain starting at ``phase``: γ = phase + k·period."""

    def __init__(self, period: float, phase: float = 0.0) -> None:
        if not (period > 0 and math.isfinite(period)):
            raise ConfigError(f"trigger period must be positive, got {period!r}")
        self.period = float(period)
        self.phase = float(phase)

    def next_after(self, strain: float) -> float:
        k = math.floor((strain - self.phase) / self.period + 1e-9) + 1
        return self.phase + k * self.period

    def fires_at(self, strain: float) -> bool:
        k = round((strain - self.phase) / self.period)
        return abs(self.phase + k * self.period - strain) < 1e-8

    def __repr__(self) -> str:
        return f"Periodic(period={self.period!r}, phase={self.phase!r})"


def as_trigger(period: "float | Trigger", phase: float = 0.0) -> Trigger:
    """A :class:`Trigger` as given, or a :class:`Periodic` one from a strain period."""
    return period if isinstance(period, Trigger) else Periodic(period, phase)
