"""Euler and predictor–corrector steps (spec §7.1) with the displacement-limited step (§7.2)."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..errors import ConfigError
from ..interfaces import Integrator

if TYPE_CHECKING:  # pragma: no cover
    from ..engine.simulation import Simulation


class _Stepper(Integrator):
    """Common step-size control.

    ``dt = disp_max / max(v_max, v_slip,max)``, at most ``disp_max/γ̇`` in strain, clamped to
    ``[dt_min, dt_max]`` when those are > 0, and shortened to land exactly on the next
    output (spec §7.2). ``fixed_dt`` uses ``dt`` as given (in strain units).

    v_slip,max runs over every active contact, frictionless ones included, as LF_DEM does
    (System::updateInteractions loops over ``contact.is_active()``; docs/physics.md).
    """

    param_names: ClassVar[tuple[str, ...]] = ("disp_max", "fixed_dt", "dt", "dt_min", "dt_max")
    param_units: ClassVar[dict[str, str]] = {"disp_max": "a", "dt": "strain", "dt_min": "strain", "dt_max": "strain"}

    def __init__(self, disp_max: float = 1e-3, fixed_dt: bool = False, dt: float = 1e-4,
                 dt_min: float = -1.0, dt_max: float = -1.0) -> None:
        for k, v in (("disp_max", disp_max), ("dt", dt)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"integrator parameter {k} must be a positive number, got {v!r}")
        self.disp_max = float(disp_max)
        self.fixed_dt = bool(fixed_dt)
        self.dt = float(dt)
        self.dt_min = float(dt_min)
        self.dt_max = float(dt_max)

    def choose_dt(self, sim: "Simulation", vel: np.ndarray, strain_cap: float) -> float:
        # the time to the next instant on the run clock (the protocol's: strain, accumulated
        # strain or cycles); under steady stress control with γ̇ ≤ 0 no instant is ahead (∞)
        dt_cap = sim.time_step_cap(strain_cap)
        rate = abs(sim.state.rate)
        if self.fixed_dt:
            dt = self.dt
        else:
            vmax = float(np.sqrt((vel[:, :3] ** 2).sum(axis=1)).max()) if len(vel) else 0.0
            v = max(vmax, sim.max_slip)
            dt = self.disp_max / v if v > 0 else math.inf
            if rate > 0:
                dt = min(dt, self.disp_max / rate)
            if self.dt_max > 0:
                dt = min(dt, self.dt_max)
            if self.dt_min > 0:
                dt = max(dt, self.dt_min)
            if not math.isfinite(dt):
                dt = self.dt
        # land exactly on the next output instant; avoid a sliver step afterwards
        if math.isfinite(dt_cap) and (dt >= dt_cap * (1 - 1e-9) or dt_cap - dt < 1e-3 * dt):
            dt = dt_cap
        return dt

    def euler_move(self, sim: "Simulation", strain_cap: float) -> tuple[np.ndarray, float, np.ndarray]:
        """The explicit Euler move X' = X_n + (u + U∞) dt with interactions updated at X'
        (spec §7.1 steps 1–4); returns (u at X_n, dt, X_n)."""
        vel = sim.velocities()
        dt = self.choose_dt(sim, vel, strain_cap)
        x0 = sim.state.pos.copy()
        sim.advance_cell(dt)
        sim.displace(x0, vel, dt)
        sim.update_interactions(vel, dt, save_old=True)
        return vel, dt, x0


class Euler(_Stepper):
    name = "euler"

    def step(self, sim: "Simulation", strain_cap: float) -> float:
        _, dt, _ = self.euler_move(sim, strain_cap)
        sim.search_pairs()
        return dt


class PredictorCorrector(_Stepper):
    """Heun's method on positions; stretches re-integrated from ξ_t^old in the corrector."""

    name = "predictor_corrector"

    def step(self, sim: "Simulation", strain_cap: float) -> float:
        vel_m, dt, x0 = self.euler_move(sim, strain_cap)
        sim.extrapolate_guess(vel_m, dt)
        vel_p = sim.velocities()
        vel = 0.5 * (vel_m + vel_p)
        sim.displace(x0, vel, dt, predictor_vel=vel_m)
        sim.update_interactions(vel, dt, save_old=False)
        sim.search_pairs()
        return dt
