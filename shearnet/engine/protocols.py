"""Shear protocols (``[flow] protocol``, docs/protocols.md): what the flow imposes at each
instant and the clock the triggers run on.

A protocol gives, in internal units,

* the imposed rate factor ``rate(time)`` (rate control: the shear rate is this times the rate
  of ``[flow] rate``) or stress factor ``stress(time)`` (stress control: the target is this
  times ``[flow] stress``);
* the *clock*, ``state.strain``: the strain every trigger, the run length and the checkpoints
  are measured on. Steady shear: the strain itself (as before protocols existed). Reversal and
  schedule: the accumulated strain ∫|γ̇| dt, which keeps counting when the rate changes sign.
  Oscillatory shear: the number of cycles ωt/2π (samples uniform in phase);
* ``state.shear_strain``, the signed Lees–Edwards strain γ = ∫γ̇ dt (it goes back after a
  reversal, oscillates as γ₀ sin ωt);
* the instants on the clock where the imposed value jumps (a reversal, a schedule step), which
  the run loop lands on exactly, as on a trigger instant.

Everything a protocol needs is a function of the clock and the time, both in the checkpoint,
so a resume is bit-identical without protocol state of its own.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ..errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from .state import State

class Protocol:
    """Steady shear: a constant imposed rate or stress; the clock is the strain."""

    name = "steady"
    #: the clock counts cycles (oscillatory shear), else a strain
    cyclic = False

    def update(self, clock: float) -> None:
        """Called between steps with the clock reached (piecewise protocols pick their step)."""

    def rate(self, time: float) -> float:
        """Imposed shear rate at ``time`` relative to ``[flow] rate`` (rate control)."""
        return 1.0

    def stress(self, time: float) -> float:
        """Imposed shear stress at ``time`` relative to ``[flow] stress`` (stress control)."""
        return 1.0

    def step_rate(self, state: "State", dt: float) -> float:
        """The rate of the affine flow over the step [t, t + dt] (Lees–Edwards offset,
        positions, slip): the one of the step's start, ``state.rate``."""
        return state.rate

    def advance(self, state: "State", clock: float, rate: float, dt: float) -> None:
        """The step is done (the boundary advanced ``state.strain`` from ``clock`` by
        ``rate·dt``, the time is advanced): set the clock and the shear strain."""
        state.shear_strain = state.strain

    def land(self, state: "State", clock: float) -> None:
        """Snap the clock to the instant ``clock`` it reached within 1e-8."""
        state.strain = clock
        state.shear_strain = clock

    def time_cap(self, state: "State", clock_cap: float) -> float:
        """The longest time step that advances the clock by at most ``clock_cap`` (∞ if the
        clock is not advancing: the rate ≤ 0 under steady stress control)."""
        rate = state.rate
        return clock_cap / rate if rate > 0 else math.inf

    def next_change(self, clock: float) -> float:
        """The first instant after ``clock`` where the imposed value jumps (∞: none)."""
        return math.inf

    def describe(self) -> str:
        return self.name


class _Accumulated(Protocol):
    """Piecewise-constant protocols on the accumulated-strain clock ∫|γ̇| dt."""

    def __init__(self, bounds: list[float], values: list[float]) -> None:
        #: clock instants where step k + 1 starts; ``values[k]`` is imposed in step k
        self.bounds = [float(b) for b in bounds]
        self.values = [float(v) for v in values]
        self.k = 0

    def update(self, clock: float) -> None:
        # an instant reached (snapped) belongs to the step it starts
        self.k = sum(1 for b in self.bounds if clock >= b - 1e-10)

    def rate(self, time: float) -> float:
        return self.values[self.k]

    def stress(self, time: float) -> float:
        return self.values[self.k]

    def advance(self, state: "State", clock: float, rate: float, dt: float) -> None:
        state.shear_strain += rate * dt
        state.strain = clock + abs(rate) * dt

    def land(self, state: "State", clock: float) -> None:
        state.strain = clock

    def time_cap(self, state: "State", clock_cap: float) -> float:
        rate = abs(state.rate)
        return clock_cap / rate if rate > 0 else math.inf

    def next_change(self, clock: float) -> float:
        return next((b for b in self.bounds if b > clock + 1e-10), math.inf)


class Reversal(_Accumulated):
    """The rate (or stress) changes sign at each accumulated strain of ``reverse_at``."""

    name = "reversal"

    def __init__(self, reverse_at: list[float]) -> None:
        super().__init__(reverse_at, [(-1.0) ** k for k in range(len(reverse_at) + 1)])

    def describe(self) -> str:
        return f"reversal at accumulated strain {', '.join(f'{b:g}' for b in self.bounds)}"


class Schedule(_Accumulated):
    """Steps of given accumulated-strain length, each with its rate (or stress) relative to
    ``[flow] rate`` (``stress``); the last step holds to the end of the run."""

    name = "schedule"

    def __init__(self, lengths: list[float], values: list[float]) -> None:
        ends = []
        total = 0.0
        for s in lengths[:-1]:
            total += s
            ends.append(total)
        super().__init__(ends, values)

    def describe(self) -> str:
        return f"schedule of {len(self.values)} steps"


class Oscillatory(Protocol):
    """γ(t) = γ₀ sin ωt, γ̇(t) = γ̇₀ cos ωt (rate control; internal time in 1/γ̇₀, so ω = 1/γ₀),
    or σ(t) = σ₀ sin ωt (stress control, ω in the internal 1/time). The clock counts cycles
    ωt/2π. Under rate control the affine flow of a step is the exact mean rate
    (γ(t + dt) − γ(t))/dt, so the shear strain stays γ₀ sin ωt."""

    name = "oscillatory"
    cyclic = True

    def __init__(self, omega: float, amplitude: float | None, stress_control: bool) -> None:
        if not (omega > 0 and math.isfinite(omega)):
            raise ConfigError(f"oscillatory shear needs a positive angular frequency, got {omega!r}")
        self.omega = float(omega)
        self.amplitude = amplitude  # γ₀ (rate control) or None
        self.stress_control = stress_control
        #: cycles per unit internal time
        self.frequency = self.omega / (2.0 * math.pi)

    def rate(self, time: float) -> float:
        return math.cos(self.omega * time)

    def stress(self, time: float) -> float:
        return math.sin(self.omega * time)

    def step_rate(self, state: "State", dt: float) -> float:
        if self.stress_control or dt <= 0:
            return state.rate
        t, w = state.time, self.omega
        return self.amplitude * (math.sin(w * (t + dt)) - math.sin(w * t)) / dt

    def advance(self, state: "State", clock: float, rate: float, dt: float) -> None:
        state.shear_strain += rate * dt
        state.strain = state.time * self.frequency

    def land(self, state: "State", clock: float) -> None:
        state.strain = clock

    def time_cap(self, state: "State", clock_cap: float) -> float:
        return clock_cap / self.frequency

    def next_change(self, clock: float) -> float:
        # at most 1/100 of a cycle per step, whatever the sample clock (spec §7.2 accuracy)
        return clock + 0.01

    def describe(self) -> str:
        return (f"oscillatory, ω = {self.omega:g}" + ("" if self.amplitude is None else f", γ₀ = {self.amplitude:g}"))


def make_protocol(flow: Any) -> Protocol:
    """The protocol of a checked :class:`~shearnet.schema.FlowParams`, in internal units."""
    stress_control = flow.control == "stress"
    base = float(flow.stress if stress_control else flow.rate)
    if flow.protocol == "steady":
        return Protocol()
    if flow.protocol == "reversal":
        return Reversal(list(flow.reverse_at))
    if flow.protocol == "schedule":
        key = "stress" if stress_control else "rate"
        return Schedule([s["strain"] for s in flow.schedule], [s[key] / base for s in flow.schedule])
    # oscillatory: rate control, internal time 1/γ̇₀ → ω = γ̇₀/γ₀ = 1/γ₀; stress control, the
    # internal time is 6πη0a²/F_X, the unit of [flow] frequency
    if stress_control:
        return Oscillatory(float(flow.frequency), None, True)
    return Oscillatory(1.0 / float(flow.amplitude), float(flow.amplitude), False)


def run_length(flow: Any, run: Any) -> float:
    """The end of the run on the protocol's clock: ``[run] strain``, or under oscillatory shear
    ``[run] cycles`` (without it, the cycles whose accumulated strain 4γ₀ per cycle is
    ``[run] strain``, rate control)."""
    if flow.protocol != "oscillatory":
        return float(run.strain)
    if run.cycles is not None:
        return float(run.cycles)
    return float(run.strain) / (4.0 * float(flow.amplitude))


def sample_interval(flow: Any, run: Any) -> float:
    """The sample clock: ``[run] sample_interval``, or 1/``samples_per_cycle`` cycles."""
    return 1.0 / run.samples_per_cycle if flow.protocol == "oscillatory" else float(run.sample_interval)
