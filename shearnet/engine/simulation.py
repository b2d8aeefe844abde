"""The central :class:`Simulation`: owns the state and runs its operations.

Loop order of :meth:`Simulation.run` (HOOMD-blue style: state + operations on triggers)::

    first call:  search pairs; update interactions with dt = 0  (spec §7.1 preliminaries)
                 sample at the start strain if it is on the sample clock
    repeat until the end strain:
        integrator.step(sim, strain_cap)  # the step lands exactly on the next event
        health checks (.health)
        if a sample is due:  stress (component solve, stresslets) → writers
        if a frame is due:   network + per-particle stresslets → writers, analysers
        if a checkpoint is due: checkpoint callbacks

Physics of one step: :mod:`shearnet.models.integrators`; the primitives it calls
(``velocities``, ``advance_cell``, ``displace``, ``update_interactions``, ``search_pairs``)
are methods here. The parts: :mod:`.hydrosystem` (R u = F), :mod:`.stress_control`,
:mod:`.sampling` (stresslets, bulk stress), :mod:`.health`, :mod:`.triggers` and
:mod:`.operations`. Work is skipped when the scene does not need it: no slip/stretch kernels
for frictionless contacts, no stresslets between samples, no graph work unless an analyser
is attached.
"""
from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..boundary.neighbours import VerletList
from ..contact import kernels as CK
from ..errors import ConfigError
from ..hydro import resistance as HR
from ..hydro.solver import CGSolver
from ..interfaces import Boundary, ContactModel, ForceModel, Integrator, LinearSolver
from ..models.boundaries import LeesEdwards
from ..models.integrators import PredictorCorrector
from ..schema import HydroParams, RunParams
from ..units import Units
from . import health
from .hydrosystem import HydroSystem
from .operations import Operation, Operations
from .protocols import Protocol
from .sampling import GROUPS, Sample, measure
from .state import PAIR_ARRAYS, PairList, State
from .triggers import Trigger, as_trigger


class Simulation:
    """State + operations. Build it from arrays (subclassing / scripting) or a config."""

    def __init__(
        self,
        positions: np.ndarray,
        radius: np.ndarray,
        box: Sequence[float],
        *,
        contact: ContactModel,
        forces: Sequence[ForceModel] = (),
        integrator: Integrator | None = None,
        solver: LinearSolver | None = None,
        boundary: Boundary | None = None,
        hydro: HydroParams | None = None,
        units: Units | None = None,
        run: RunParams | None = None,
        strain: float = 0.0,
        le_offset: float = 0.0,
        protocol: Protocol | None = None,
    ) -> None:
        pos = np.array(positions, dtype=float, copy=True)
        rad = np.array(radius, dtype=float, copy=True)
        boxa = np.array(box, dtype=float)
        if pos.ndim != 2 or pos.shape[1] != 3 or rad.shape != (pos.shape[0],):
            raise ConfigError(f"positions must be (N, 3) and radius (N,), got {pos.shape} and {rad.shape}")
        if pos.shape[0] < 2:
            raise ConfigError(f"need at least N = 2 particles, got {pos.shape[0]}")
        if not np.isfinite(pos).all() or not np.isfinite(rad).all() or (rad <= 0).any():
            raise ConfigError("positions must be finite and radii positive")
        if not isinstance(contact, ContactModel):
            raise ConfigError(f"the contact model must be a ContactModel (springs, dashpot, friction bound), got "
                              f"{type(contact).__name__}; pass other force models in forces=[...]")
        self.units = units or Units()
        self.hydro = hydro or HydroParams()
        run = run or RunParams()
        #: the one owner of positions, box, strain, Lees–Edwards offset, time, rate and dt
        self.state = State(pos=pos, radius=rad, box=boxa, strain=float(strain), offset=float(le_offset),
                           shear_strain=float(strain))
        #: the imposed flow in time and the run clock (engine/protocols.py; steady by default)
        self.protocol = protocol or Protocol()
        self.protocol.update(self.state.strain)
        self.boundary = boundary or LeesEdwards()
        self.boundary.setup(self.state)
        self.boundary.wrap(self.state, self.state.pos)
        self.contact = contact
        self.forces = list(forces)
        self.integrator = integrator or PredictorCorrector()
        self.solver = solver or CGSolver()
        self.pairs = PairList()
        #: the resistance system R u = F and the cached velocities (spec §4, §7.5)
        self.hydrosystem = HydroSystem(self)
        for m in self.models:
            m.bind(self)
        #: each model's own state as configured (its checkpoint_scalars right after bind): a resume
        #: whose configuration changed one of them (e.g. kn) takes the new value, otherwise the
        #: value the run had reached (e.g. a kn changed with set_stiffness) continues
        self._configured = {role: m.checkpoint_scalars() for role, m in self._stateful_models()}
        self.needs = set(self.contact.needs).union(*(m.needs for m in self.forces))
        self.tangential = "tangential" in self.needs and self.contact.frictional
        self.rolling = "rolling" in self.needs
        #: rotations decouple from translations (hydro/resistance.py): no tangential lubrication,
        #: no tangential dashpot, no friction; the 3N system is solved whenever no torque acts
        self.translational = (self.hydrosystem.lub != HR.LUB_TANGENTIAL and self.contact.ct == 0.0
                              and not self.tangential and not self.rolling
                              and 3 in self.solver.block_sizes)
        #: largest slip speed of the last interaction update, over every active contact (LF_DEM's
        #: step rule)
        self.max_slip = 0.0
        #: the rate of this step's affine flow (LE offset, positions, slip), fixed by the predictor
        self.step_rate = self.state.rate
        #: candidate pairs within r_c + skin, refreshed only when the skin may have been crossed
        self.neighbours = VerletList(run.neighbour_skin)
        self._last_move: np.ndarray | None = None
        #: writers, analysers and checkpoint callbacks, each on its trigger
        self.operations = Operations()
        self.steps = 0
        self.timers: dict[str, float] = {k: 0.0 for k in ("search", "geometry", "contacts", "assembly", "solve", "stress", "output")}
        #: largest overlap |h| / min(a_i, a_j) tolerated before the run stops (spec §3.4)
        self.max_overlap = float(run.max_overlap)
        #: "lfdem": every sample instant first takes an interaction update of length 0, as LF_DEM
        #: (HEAD) does; "none": samples leave the state alone (docs/physics.md)
        self.sample_step = run.sample_step
        #: snapshot (checkpoint_state) of the last sample instant, saved if the run goes unstable
        self.last_good: tuple[dict[str, np.ndarray], dict[str, Any]] | None = None
        self._initialized = False
        self._fired_upto = -math.inf
        self._dt_sum = 0.0
        self._dt_count = 0
        #: the largest Integrator.step_error since the last sample (/rheology/step_error)
        self._step_error_max = 0.0

    @property
    def models(self) -> list[ForceModel]:
        """The contact model followed by the other force models, in the order they act."""
        return [self.contact, *self.forces]

    @property
    def stress_groups(self) -> tuple[str, ...]:
        """The stress groups of samples and run files: LF_DEM's four (hydro, contact, dashpot,
        repulsion), then the group of every other force model, in model order."""
        out = list(GROUPS)
        for m in self.models:
            if m.group not in out:
                out.append(m.group)
        return tuple(out)

    # ------------------------------------------------------------------ operations ---
    def add_writer(self, writer: Any, period: float | Trigger, phase: float = 0.0) -> None:
        """Attach an object with ``write(sim, sample)``, called every ``period`` strain (or on a
        :class:`~shearnet.engine.triggers.Trigger`)."""
        self.operations.writers.append(Operation(as_trigger(period, phase), writer))

    def add_checkpoint(self, callback: Callable[["Simulation"], None], period: float | Trigger) -> None:
        """Call ``callback(sim)`` every ``period`` strain (after the samples of that instant)."""
        self.operations.checkpointers.append(Operation(as_trigger(period), callback))

    def add_analyzer(self, analyzer: Any, period: float | Trigger, phase: float = 0.0) -> None:
        """Attach an object with ``on_frame(sim, sample)``; nothing graph-related is computed
        unless an analyser is attached."""
        self.operations.analyzers.append(Operation(as_trigger(period, phase), analyzer))

    # ------------------------------------------------------------------ primitives ---
    def search_pairs(self) -> None:
        """Find pairs within the interaction range; new pairs start with no history (spec §3.2)."""
        t0 = _time.perf_counter()
        st = self.state
        if self._last_move is not None:
            self.neighbours.moved(self._last_move)
            self._last_move = None
        ni, nj = self.neighbours.pairs(st.pos, st.radius, st.box, st.offset, st.shear_strain, self.hydro.lub_max_gap,
                                       self.hydro.interaction_range)
        new = self.pairs.merge(ni, nj, st.n)
        self.timers["search"] += _time.perf_counter() - t0
        if len(new):
            # geometry only: new interactions stay inert until their first update (LF_DEM)
            sub = self.pairs.select(new)
            sub.update_geometry(st)
            for name in ("d", "sz", "r", "n", "xi"):
                getattr(self.pairs, name)[new] = getattr(sub, name)
        self.hydrosystem.invalidate()

    def update_interactions(self, vel: np.ndarray, dt: float, save_old: bool) -> None:
        """Stretch increment with the pre-move geometry, new geometry, contact law (spec §7.1 step 4/7)."""
        st, pl = self.state, self.pairs
        t0 = _time.perf_counter()
        if self.tangential and len(pl):
            if save_old:
                pl.xt_old[:] = pl.xt
            self.max_slip = CK.increment_stretch(
                pl.i, pl.j, pl.n, pl.d, pl.state, st.radius, vel, self.step_rate, dt, pl.xt_old, pl.xt, pl.vslip)
            if self.rolling:
                if save_old:
                    pl.xr_old[:] = pl.xr
                CK.increment_rolling(pl.i, pl.j, pl.n, pl.state, st.radius, vel, dt, pl.xr_old, pl.xr)
        t1 = _time.perf_counter()
        n_old = pl.n
        pl.update_geometry(st)
        pl.active[:] = True
        if self.tangential and self.contact.stretch_transport == "rotate":
            CK.rotate_stretch(n_old, pl.n, pl.state, pl.xt)
        t2 = _time.perf_counter()
        for m in self.models:
            m.update(st, pl, dt)
        self.timers["geometry"] += t2 - t1
        self.timers["contacts"] += (t1 - t0) + (_time.perf_counter() - t2)
        self.hydrosystem.invalidate()

    def extrapolate_guess(self, vel: np.ndarray, dt: float) -> None:
        """The next solve starts from ``vel`` extrapolated over ``dt`` (the corrector's guess from
        the predictor's velocities, :meth:`HydroSystem.extrapolate_guess`)."""
        self.hydrosystem.extrapolate_guess(vel, dt)

    def advance_cell(self, dt: float) -> None:
        """Advance time, the clock, the strain and the Lees–Edwards offset over a step ``dt``
        (spec §2.3) at the step's affine rate (:meth:`Protocol.step_rate
        <shearnet.engine.protocols.Protocol.step_rate>`)."""
        st = self.state
        self.step_rate = rate = self.protocol.step_rate(st, dt)
        clock = st.strain
        self.boundary.advance(st, dt, rate)
        st.time += dt
        self.protocol.advance(st, clock, rate, dt)
        st.dt = dt
        self._dt_sum += dt
        self._dt_count += 1

    def time_step_cap(self, strain_cap: float) -> float:
        """The longest time step that advances the run clock (``state.strain``) by at most
        ``strain_cap`` (∞ when the clock does not advance, e.g. γ̇ ≤ 0 under steady stress
        control); integrators land on output instants with it."""
        return self.protocol.time_cap(self.state, strain_cap)

    def displace(self, x0: np.ndarray, vel: np.ndarray, dt: float, predictor_vel: np.ndarray | None = None) -> None:
        """x = x0 + (u + U∞) dt, wrapped (spec §2.3). With ``predictor_vel`` the affine part is
        the average of U∞ at x0 and at the predicted position (Heun on U∞ = γ̇ z e_x)."""
        st = self.state
        rate = self.step_rate
        pos = x0 + vel[:, :3] * dt
        zmid = x0[:, 2] if predictor_vel is None else x0[:, 2] + 0.5 * predictor_vel[:, 2] * dt
        pos[:, 0] += rate * zmid * dt
        # the non-affine part of this move (for the Verlet-list bound); the last call of a step wins
        self._last_move = pos - x0
        self._last_move[:, 0] -= rate * x0[:, 2] * dt
        self.boundary.wrap(st, pos)
        st.pos = pos
        self.hydrosystem.invalidate()

    def velocities(self, components: bool = False):
        """Non-affine velocities (N, 6) at the current state; with ``components`` a dict by
        group (:meth:`HydroSystem.velocities <shearnet.engine.hydrosystem.HydroSystem.velocities>`)."""
        return self.hydrosystem.velocities(components)

    def sample(self, per_particle: bool = True) -> Sample:
        """Stress by group at the current configuration (spec §8), internal units."""
        return measure(self, per_particle)

    # ------------------------------------------------------------------ diagnostics ---
    def diagnostics(self) -> dict[str, float]:
        pl, st = self.pairs, self.state
        nc = int(np.count_nonzero(pl.state > 0))
        nf = int(np.count_nonzero(pl.state >= 2))
        return {
            "min_gap": float(pl.xi.min()) if len(pl) else math.inf,
            "max_tangential_stretch": float(np.sqrt((pl.xt**2).sum(1)).max()) if len(pl) else 0.0,
            "contacts_per_particle": 2.0 * nc / st.n,
            "frictional_contacts_per_particle": 2.0 * nf / st.n,
            "n_interactions": float(len(pl)),
            "dt_mean": self._dt_sum / self._dt_count if self._dt_count else st.dt,
            "step_error": math.nan if math.isnan(self.integrator.step_error) else self._step_error_max,
        }

    def max_overlap_fraction(self) -> float:
        """Largest overlap as a fraction of the smaller radius of the pair."""
        return health.max_overlap_fraction(self.pairs, self.state.radius)

    # ------------------------------------------------------------------ checkpoints ---
    def checkpoint_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Everything needed to continue bit-identically (taken between steps)."""
        st, hs = self.state, self.hydrosystem
        # copies: kernels update several of these arrays in place
        arrays = {f"pairs_{k}": v.copy() for k, v in self.pairs.arrays().items()}
        arrays["positions"] = st.pos.copy()
        arrays["radius"] = st.radius.copy()
        arrays["box"] = st.box.copy()
        if hs.velocity_guess is not None:
            arrays["velocity_guess"] = hs.velocity_guess.copy()
        if hs.velocity is not None:
            arrays["velocity"] = hs.velocity.copy()
        if hs.extrapolation is not None:
            arrays["velocity_extrapolation"] = hs.extrapolation[0].copy()
        for k, v in enumerate(hs.history):  # the warm starts' candidates (HydroSystem.warm_start)
            arrays[f"velocity_history{k}"] = v.copy()
        for k, v in (hs.last_components or {}).items():  # warm start of the next component solve
            arrays[f"components_{k}"] = v.copy()
        scalars = {
            "strain": st.strain, "time": st.time, "offset": st.offset, "rate": st.rate, "dt": st.dt,
            "shear_strain": st.shear_strain, "step_rate": self.step_rate,
            # the last output instant fired: under steady stress control the strain may have run
            # back below it since, and a resume must not fire it again
            "fired_upto": self._fired_upto,
            "steps": self.steps, "max_slip": self.max_slip,
            "extrapolation_dt": hs.extrapolation[1] if hs.extrapolation is not None else 0.0,
            "guess_same_phase": hs.same_phase,
            "dt_sum": self._dt_sum, "dt_count": self._dt_count, "initialized": self._initialized,
            "step_error_max": self._step_error_max,
        }
        for role, m in self._stateful_models():
            for k, v in m.checkpoint_scalars().items():
                scalars[f"{role}.{k}"] = v
                scalars[f"{role}.{k}@configured"] = self._configured[role].get(k, v)
        return arrays, scalars

    def _stateful_models(self) -> list[tuple[str, Any]]:
        """(checkpoint prefix, model) of every model that may keep state of its own."""
        return [("contact", self.contact), *((f"forces{k}", m) for k, m in enumerate(self.forces)),
                ("integrator", self.integrator), ("boundary", self.boundary), ("solver", self.solver)]

    def restore_state(self, arrays: dict[str, np.ndarray], scalars: dict[str, Any]) -> None:
        """Inverse of :meth:`checkpoint_state`."""
        st, hs = self.state, self.hydrosystem
        st.pos = np.array(arrays["positions"], dtype=float)
        st.strain, st.time, st.offset = scalars["strain"], scalars["time"], scalars["offset"]
        st.rate, st.dt = scalars["rate"], scalars["dt"]
        st.shear_strain = scalars.get("shear_strain", st.strain)  # files of steady runs before protocols
        self.step_rate = scalars.get("step_rate", st.rate)
        self.protocol.update(st.strain)
        self.steps, self.max_slip = int(scalars["steps"]), scalars["max_slip"]
        self._dt_sum, self._dt_count = scalars["dt_sum"], int(scalars["dt_count"])
        self._step_error_max = float(scalars.get("step_error_max", 0.0))
        stored = {k[6:]: np.array(v) for k, v in arrays.items() if k.startswith("pairs_")}
        m = len(stored["i"])
        template = PairList()
        for name in PAIR_ARRAYS:  # arrays added in later versions (e.g. rolling stretch) start empty
            if name not in stored:
                proto = getattr(template, name)
                stored[name] = np.zeros((m,) + proto.shape[1:], dtype=proto.dtype)
        self.pairs = PairList(**stored)
        hs.velocity_guess = np.array(arrays["velocity_guess"]) if "velocity_guess" in arrays else None
        hs.velocity = np.array(arrays["velocity"]) if "velocity" in arrays else None
        hs.extrapolation = ((np.array(arrays["velocity_extrapolation"]), float(scalars["extrapolation_dt"]))
                            if "velocity_extrapolation" in arrays else None)
        hs.history = [np.array(arrays[f"velocity_history{k}"]) for k in range(2) if f"velocity_history{k}" in arrays]
        hs.same_phase = bool(scalars.get("guess_same_phase", False))
        self.neighbours.invalidate()
        self._last_move = None
        comps = {k[11:]: np.array(v) for k, v in arrays.items() if k.startswith("components_")}
        hs.last_components = comps or None
        hs.components = None
        self._initialized = bool(scalars["initialized"])
        self._fired_upto = scalars.get("fired_upto", st.strain)
        for role, model in self._stateful_models():
            now = self._configured[role]
            own = {}
            for key, v in scalars.items():
                if key.startswith(role + ".") and not key.endswith("@configured"):
                    k = key[len(role) + 1:]
                    if scalars.get(key + "@configured", now.get(k)) == now.get(k):
                        own[k] = v  # else the configuration of the resume changed it: keep that
            if own:
                model.restore_scalars(own)

    # ------------------------------------------------------------------ run loop ------
    def initialize(self) -> None:
        """Pair search, geometry and the contact states of the start (spec §7.1 preliminaries)."""
        if self._initialized:
            return
        self.search_pairs()
        self.pairs.update_geometry(self.state)
        self.pairs.active[:] = True
        health.check_initial(self)
        self.contact.update(self.state, self.pairs, 0.0)
        self._initialized = True

    def run(self, strain: float | None = None, *, until: float | None = None,
            progress: Callable[["Simulation"], None] | None = None) -> None:
        """Advance the run by ``strain`` (a second ``run(0.1)`` shears 0.1 more, as HOOMD-blue's
        ``run(steps)`` runs more steps), or up to the total strain ``until`` (nothing to do if
        the run is there already). ``progress(sim)`` is called after every step. The order of
        the work is in the module docstring."""
        if (strain is None) == (until is None):
            raise ConfigError("Simulation.run takes the strain to advance by, or until= the total strain, "
                              f"exactly one of them (got strain={strain!r}, until={until!r})")
        if strain is not None and not (isinstance(strain, (int, float)) and math.isfinite(strain) and strain >= 0):
            raise ConfigError(f"the strain to run must be a finite number >= 0, got {strain!r}")
        if until is not None and not (isinstance(until, (int, float)) and math.isfinite(until)):
            raise ConfigError(f"the end strain (until=) must be a finite number, got {until!r}")
        end = self.state.strain + strain if until is None else float(until)
        if self.last_good is None:  # the starting state, until a sample instant replaces it
            self.last_good = self.checkpoint_state()
        self.initialize()
        st = self.state
        if not self.steps:
            self._fire(st.strain)
            self._fired_upto = st.strain
        ops, protocol = self.operations, self.protocol
        while st.strain < end - 1e-10:
            # the next output instant, or a jump of the imposed flow (reversal, schedule step)
            nxt = min(ops.next_instant(st.strain, end), protocol.next_change(st.strain))
            self.integrator.step(self, nxt - st.strain)
            self.steps += 1
            err = self.integrator.step_error
            if err > self._step_error_max:  # False for NaN (no estimate)
                self._step_error_max = err
            # outputs fire once per instant, even if the strain (steady stress control) runs back and forth
            due = abs(st.strain - nxt) < 1e-8 and nxt > self._fired_upto + 1e-10
            if due:
                # snap the clock to the output instant (LF_DEM hits it within 1e-8)
                protocol.land(st, nxt)
                protocol.update(nxt)
            health.check_step(self)
            self.contact.after_step(self)
            if due:
                self._fired_upto = nxt
                self._fire(st.strain)
                for cb in ops.checkpoints_due(st.strain):
                    cb(self)
            if progress is not None:
                progress(self)

    def _fire(self, strain: float) -> None:
        due_w = Operations.due(self.operations.writers, strain)
        due_a = Operations.due(self.operations.analyzers, strain)
        if not (due_w or due_a):
            return
        if self.sample_step == "lfdem" and self.steps:
            # LF_DEM (HEAD) samples in an extra step of length 0 once the output strain is reached
            # (System::timeEvolution): its interaction update activates the pairs found by the
            # last search and re-evaluates the slip speeds that set the next dt. Checked on the
            # -s 5r regression (without it two of eleven lines differ by 1.4e-3 and 5.4e-4) and
            # on the 0.1 cl N = 500 run (pre-contact sample at γ = 0.03: 1.5e-4 → 3e-6), docs/physics.md
            self.update_interactions(self.velocities(), 0.0, save_old=True)
        smp = self.sample(per_particle=True)
        self.last_good = self.checkpoint_state()
        t0 = _time.perf_counter()
        for w in due_w:
            w.write(self, smp)
        if due_w:
            self._step_error_max = 0.0  # a maximum between samples
        for a in due_a:
            a.on_frame(self, smp)
        self.timers["output"] += _time.perf_counter() - t0
