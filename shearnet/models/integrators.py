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
    param_docs: ClassVar[dict[str, str]] = {
        "disp_max": "largest displacement or contact slip per step (LF_DEM's step rule, spec §7.2)",
        "fixed_dt": "use dt as given instead of the displacement rule",
        "dt": "the step with fixed_dt (and the step when no particle moves)",
        "dt_min": "the rule's step is never shorter (≤ 0: no bound)",
        "dt_max": "the rule's step is never longer (≤ 0: no bound)",
    }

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
        #: factor on the rule's step, set by a stability control (PredictorCorrector's
        #: ``error_tol``); 1 is LF_DEM's rule
        self.dt_factor = 1.0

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
            dt *= self.dt_factor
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


#: stability control of PredictorCorrector: the step factor grows by this much per step
#: while the discrepancy is within tolerance — slowly, because each return above the stability
#: limit costs a burst of chatter and CG iterations (lubricated production state, CPU per unit
#: strain: 284 s at 1 % per step, 236 s at 0.3 %, 197 s at 0.1 %, the same η_r and sticking
#: contacts; from 0.2 back to 1 takes 1 600 steps, ≈ 0.05 of strain there) ...
DT_FACTOR_GROWTH = 1.001
#: ... is cut by DT_FACTOR_CUT/√(e/tol), but to no less than DT_FACTOR_DEEPEST of itself, when it is
#: not, and stays above DT_FACTOR_MIN
DT_FACTOR_CUT, DT_FACTOR_DEEPEST, DT_FACTOR_MIN = 0.9, 0.2, 1e-3


class PredictorCorrector(_Stepper):
    """Heun's method on positions; stretches re-integrated from ξ_t^old in the corrector.

    ``error_tol`` > 0 adds a stability control to LF_DEM's rule (0, the default: the rule
    alone). The discrepancy of the step, e = (dt/2) max_i (|u_p − u_m|_i + a_i |ω_p − ω_m|_i)
    between the corrector's and the predictor's velocities (Heun's local error estimate
    against the embedded Euler step), is kept below ``error_tol`` × disp_max by a factor on
    the rule's step: cut by 0.9/√(e/tol) (at most 5×) when above, grown by 0.1 % per step
    back toward 1 otherwise. What it catches: stiff tangential springs whose sliding contacts
    chatter between the predictor and the corrector — a period-2 cycle bounded by the Coulomb
    limit that the rule's slip bound allows when the Coulomb stretch μF_n/kt is below disp_max
    (docs/physics.md, "Time-step convergence"). Where nothing chatters (e ≪ tol) the step
    is the rule's, bit for bit.
    """

    name = "predictor_corrector"
    param_names = (*_Stepper.param_names, "error_tol")
    param_docs = {**_Stepper.param_docs,
                  "error_tol": "stability control: the step's predictor–corrector discrepancy kept below "
                               "error_tol × disp_max (0: LF_DEM's rule alone; docs/physics.md \"Time-step convergence\")"}

    def __init__(self, disp_max: float = 1e-3, fixed_dt: bool = False, dt: float = 1e-4,
                 dt_min: float = -1.0, dt_max: float = -1.0, error_tol: float = 0.0) -> None:
        super().__init__(disp_max, fixed_dt, dt, dt_min, dt_max)
        if not (isinstance(error_tol, (int, float)) and math.isfinite(error_tol) and error_tol >= 0):
            raise ConfigError(f"integrator parameter error_tol must be a number >= 0 (0: off), got {error_tol!r}")
        self.error_tol = float(error_tol)
        #: e / disp_max of the last step (the discrepancy above; Integrator.step_error)
        self.step_error = 0.0

    def step(self, sim: "Simulation", strain_cap: float) -> float:
        vel_m, dt, x0 = self.euler_move(sim, strain_cap)
        sim.extrapolate_guess(vel_m, dt)
        vel_p = sim.velocities()
        vel = 0.5 * (vel_m + vel_p)
        sim.displace(x0, vel, dt, predictor_vel=vel_m)
        sim.update_interactions(vel, dt, save_old=False)
        sim.search_pairs()
        self.control(vel_p - vel_m, sim.state.radius, dt)
        return dt

    def control(self, dvel: np.ndarray, radius: np.ndarray, dt: float) -> None:
        """Measure this step's discrepancy from the velocity difference ``dvel`` (N, 6) and, with
        the control on, set the next step's factor (the rule alone still records the
        discrepancy: /rheology/step_error shows where it chatters)."""
        du = np.sqrt((dvel[:, :3] ** 2).sum(axis=1)) + radius * np.sqrt((dvel[:, 3:] ** 2).sum(axis=1))
        self.step_error = 0.5 * dt * float(du.max(initial=0.0)) / self.disp_max
        if not self.error_tol > 0 or self.fixed_dt:
            return
        q = self.step_error / self.error_tol
        if q > 1.0:
            self.dt_factor = max(DT_FACTOR_MIN, self.dt_factor * max(DT_FACTOR_DEEPEST, DT_FACTOR_CUT / math.sqrt(q)))
        else:
            self.dt_factor = min(1.0, self.dt_factor * DT_FACTOR_GROWTH)

    def checkpoint_scalars(self) -> dict[str, float]:
        return {"dt_factor": self.dt_factor} if self.error_tol > 0 else {}

    def restore_scalars(self, scalars) -> None:
        self.dt_factor = float(scalars.get("dt_factor", 1.0))
