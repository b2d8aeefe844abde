"""Error-controlled adaptive time stepping for shearnet (an Integrator plugin).

Embedded Euler/Heun pair: the predictor is an explicit Euler step, the corrector Heun's
(the engine's predictor–corrector). Their difference is a local error estimate on the
positions of each step,

    e = max_i | Δx_i^Heun − Δx_i^Euler | = max_i | ½ dt (u_i(X') − u_i(X_n)) + ½ γ̇ dt² u_z,i e_x |,

which is O(dt²). A step with e > tol is rejected (the simulation is restored from a
snapshot taken before the step) and retried with a smaller dt; after an accepted step the
next dt is dt · clamp(safety · (tol/e)^½, shrink, grow). Step sizes are strains, like the
engine's cap on a step (the strain to the next output instant): under stress control, where
γ̇ follows the imposed stress, the time step is the strain step over γ̇. The proposed next
step is part of the checkpoint, so a resumed run takes the same steps. Written against the
public ``Integrator`` interface and ``Simulation``'s stepping primitives only.
"""
from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from shearnet.errors import ConfigError
from shearnet.interfaces import Integrator
from shearnet.plugins import hookimpl

__version__ = "0.1.0"


class AdaptiveHeun(Integrator):
    """Heun steps with embedded-Euler error control on positions (``tol`` in units of a).

    ``dt_init``, ``dt_min`` and ``dt_max`` are strain increments γ̇ dt (the engine's step unit:
    the time step under stress control is their value over the current γ̇).
    """

    name = "adaptive_heun"
    param_names: ClassVar[tuple[str, ...]] = ("tol", "dt_init", "dt_min", "dt_max", "safety", "grow", "shrink",
                                              "max_rejects")

    def __init__(self, tol: float = 1e-4, dt_init: float = 1e-4, dt_min: float = 1e-8, dt_max: float = 1e-2,
                 safety: float = 0.9, grow: float = 2.0, shrink: float = 0.2, max_rejects: int = 30) -> None:
        for k, v in (("tol", tol), ("dt_init", dt_init), ("dt_min", dt_min), ("dt_max", dt_max)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"adaptive_heun parameter {k} must be a positive number, got {v!r}")
        if not dt_min <= dt_init <= dt_max:
            raise ConfigError(f"adaptive_heun needs dt_min <= dt_init <= dt_max, got {dt_min}, {dt_init}, {dt_max}")
        if not (0 < safety <= 1 and grow >= 1 and 0 < shrink < 1):
            raise ConfigError("adaptive_heun needs 0 < safety <= 1, grow >= 1, 0 < shrink < 1")
        if not (isinstance(max_rejects, int) and max_rejects >= 1):
            raise ConfigError(f"adaptive_heun max_rejects must be an integer >= 1, got {max_rejects!r}")
        self.tol, self.dt_init, self.dt_min, self.dt_max = float(tol), float(dt_init), float(dt_min), float(dt_max)
        self.safety, self.grow, self.shrink, self.max_rejects = float(safety), float(grow), float(shrink), max_rejects
        self.dt_next = self.dt_init
        self.accepted = self.rejected = 0
        self.last_error = 0.0

    def error(self, sim, vel_m: np.ndarray, vel_p: np.ndarray, dt: float) -> float:
        """Largest difference between the Heun and the Euler displacement of a particle."""
        diff = 0.5 * dt * (vel_p[:, :3] - vel_m[:, :3])
        diff[:, 0] += 0.5 * sim.step_rate * dt * dt * vel_m[:, 2]  # Heun on the affine flow γ̇ z e_x
        return float(np.sqrt((diff**2).sum(axis=1)).max()) if len(diff) else 0.0

    def _factor(self, err: float) -> float:
        if err <= 0:
            return self.grow
        return min(self.grow, max(self.shrink, self.safety * math.sqrt(self.tol / err)))

    def checkpoint_scalars(self) -> dict[str, float]:
        return {"dt_next": self.dt_next}

    def restore_scalars(self, scalars) -> None:
        self.dt_next = float(scalars["dt_next"])

    def step(self, sim, strain_cap: float) -> float:
        vel_m = sim.velocities()
        # step sizes are strains; the time step is strain / |γ̇| with γ̇ of this step (set by the
        # solve above under stress control); the cap (a strain) binds only while γ̇ > 0
        rate = sim.state.rate
        time_per_strain = 1.0 / abs(rate) if rate != 0 else 1.0
        cap = strain_cap if rate > 0 else math.inf
        s_try = min(max(self.dt_next, self.dt_min), self.dt_max)
        for _ in range(self.max_rejects + 1):
            capped = s_try >= cap * (1 - 1e-9) or cap - s_try < 1e-3 * s_try
            s = cap if capped else s_try
            dt = s * time_per_strain
            snap = sim.checkpoint_state()
            x0 = sim.state.pos.copy()
            sim.advance_cell(dt)
            sim.displace(x0, vel_m, dt)
            sim.update_interactions(vel_m, dt, save_old=True)
            vel_p = sim.velocities()
            err = self.error(sim, vel_m, vel_p, dt)
            if err <= self.tol or s <= self.dt_min * (1 + 1e-12):
                sim.displace(x0, 0.5 * (vel_m + vel_p), dt, predictor_vel=vel_m)
                sim.update_interactions(0.5 * (vel_m + vel_p), dt, save_old=False)
                sim.search_pairs()
                self.accepted += 1
                self.last_error = err
                if not capped:  # a step shortened to land on an output keeps the proposal
                    self.dt_next = min(self.dt_max, max(self.dt_min, s * self._factor(err)))
                return dt
            self.rejected += 1
            sim.restore_state(*snap)
            s_try = max(self.dt_min, s * self._factor(err))
        raise ConfigError(f"adaptive_heun: {self.max_rejects} rejected steps in a row at strain "
                          f"{sim.state.strain:.6g} (error {err:.3g} > tol {self.tol:g}); lower dt_min")


@hookimpl
def shearnet_register(registry) -> None:
    registry.add("integrator", AdaptiveHeun)
