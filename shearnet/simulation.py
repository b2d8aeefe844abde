"""The central :class:`Simulation`: owns the state and runs its operations.

Loop order of :meth:`Simulation.run` (HOOMD-blue style: state + operations on triggers)::

    first call:  search pairs; update interactions with dt = 0  (spec §7.1 preliminaries)
                 sample at the start strain if it is on the sample clock
    repeat until the end strain:
        integrator.step(sim, strain_cap)  # the step lands exactly on the next event
        if a sample is due:  stress (component solve, stresslets) → writers
        if a frame is due:   network + per-particle stresslets → writers, analysers
        if a checkpoint is due: writers.checkpoint(...)

Physics of one step: :mod:`shearnet.integrate.steppers`; the primitives it calls
(``velocities``, ``displace``, ``update_interactions``, ``search_pairs``) are methods here.
Work is skipped when the scene does not need it: no slip/stretch kernels for frictionless
contacts, no stresslets between samples, no graph work unless an analyser is attached.
"""
from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .boundary.neighbours import VerletList
from .boundary.sheared_cube import LeesEdwards
from .contact import kernels as CK
from .contact.models import ContactModel
from .errors import ConfigError, InstabilityError
from .hydro import resistance as HR
from .hydro.solver import CGSolver
from .interfaces import Boundary, ForceModel, Integrator, LinearSolver
from .integrate.steppers import PredictorCorrector
from .state import PAIR_ARRAYS, PairList, State
from .stress import ROT_YH, ROT_YM, bulk, derived, solvent, stresslet_gu, stresslet_me, stresslet_xf
from .schema import HydroParams, RunParams
from .units import Units

LUB_CODES = {"none": HR.LUB_NONE, "normal": HR.LUB_NORMAL, "tangential": HR.LUB_TANGENTIAL}
GROUPS = ("contact", "dashpot", "hydro", "repulsion")
#: velocity components proportional to the shear rate (solved at γ̇ = 1 under stress control)
RATE_PROPORTIONAL = ("hydro", "dashpot")


@dataclass
class Sample:
    """Bulk quantities at one output instant (internal units; see :meth:`Simulation.sample`)."""

    strain: float
    time: float
    rate: float
    stress: dict[str, np.ndarray]  # group → (6,), plus "total"
    particle_stress: dict[str, np.ndarray] | None  # group → (N, 6), plus "total"
    derived: dict[str, float]


class Trigger:
    """Fires every ``period`` strain starting at ``phase`` (strain clock, like LF_DEM)."""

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
        self.units = units or Units()
        self.hydro = hydro or HydroParams()
        run = run or RunParams()
        self.boundary = boundary or LeesEdwards()
        self.boundary.setup(boxa, strain, le_offset)
        self.state = State(pos=pos, radius=rad, box=boxa, strain=float(strain), offset=self.boundary.offset)
        self.boundary.wrap(self.state.pos)
        self.contact = contact
        self.forces = list(forces)
        self.integrator = integrator or PredictorCorrector()
        self.solver = solver or CGSolver()
        self.pairs = PairList()
        self._lub = LUB_CODES[self.hydro.lubrication]
        self._rot = ROT_YM if self.hydro.rotational_stresslet == "YM" else ROT_YH
        for m in [self.contact, *self.forces]:
            m.bind(self)
        self.needs = set(self.contact.needs).union(*(m.needs for m in self.forces))
        self.tangential = "tangential" in self.needs and getattr(self.contact, "frictional", True)
        self.rolling = "rolling" in self.needs
        #: rotations decouple from translations (hydro/resistance.py): no tangential lubrication,
        #: no tangential dashpot, no friction; the 3N system is solved whenever no torque acts
        self.translational = (self._lub != HR.LUB_TANGENTIAL and self.contact.ct == 0.0 and not self.tangential
                              and not self.rolling and 3 in getattr(self.solver, "block_sizes", (6,)))
        #: largest slip speed of the last interaction update: over every active contact (LF_DEM's
        #: step rule) and over frictional contacts only (the ``slip_rule = "frictional"`` option)
        self.max_slip = 0.0
        self.max_slip_frictional = 0.0
        self.step_rate = self.state.rate
        #: candidate pairs within r_c + skin, refreshed only when the skin may have been crossed
        self.neighbours = VerletList(run.neighbour_skin)
        self._last_move: np.ndarray | None = None
        self._vel: np.ndarray | None = None  # cached non-affine velocity at the current state
        self._vel_guess: np.ndarray | None = None
        self._components: dict[str, np.ndarray] | None = None
        self._last_components: dict[str, np.ndarray] | None = None
        self.writers: list[tuple[Trigger, Any]] = []
        self.analyzers: list[tuple[Trigger, Any]] = []
        self.checkpointers: list[tuple[Trigger, Callable[["Simulation"], None]]] = []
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

    # ------------------------------------------------------------------ operations ---
    def add_writer(self, writer: Any, period: float, phase: float = 0.0) -> None:
        """Attach an object with ``write(sim, sample)``, called every ``period`` strain."""
        self.writers.append((Trigger(period, phase), writer))

    def add_checkpoint(self, callback: Callable[["Simulation"], None], period: float) -> None:
        """Call ``callback(sim)`` every ``period`` strain (after the samples of that instant)."""
        self.checkpointers.append((Trigger(period), callback))

    def add_analyzer(self, analyzer: Any, period: float, phase: float = 0.0) -> None:
        """Attach an object with ``on_frame(sim, sample)``; nothing graph-related is computed
        unless an analyser is attached."""
        self.analyzers.append((Trigger(period, phase), analyzer))

    # ------------------------------------------------------------------ primitives ---
    def search_pairs(self) -> None:
        """Find pairs within the interaction range; new pairs start with no history (spec §3.2)."""
        t0 = _time.perf_counter()
        st = self.state
        if self._last_move is not None:
            self.neighbours.moved(self._last_move)
            self._last_move = None
        ni, nj = self.neighbours.pairs(st.pos, st.radius, st.box, st.offset, st.strain, self.hydro.lub_max_gap,
                                       self.hydro.interaction_range)
        new = self.pairs.merge(ni, nj, st.n)
        self.timers["search"] += _time.perf_counter() - t0
        if len(new):
            # geometry only: new interactions stay inert until their first update (LF_DEM)
            sub = self.pairs.select(new)
            sub.update_geometry(st)
            for name in ("d", "sz", "r", "n", "xi"):
                getattr(self.pairs, name)[new] = getattr(sub, name)
        self._invalidate()

    def update_interactions(self, vel: np.ndarray, dt: float, save_old: bool) -> None:
        """Stretch increment with the pre-move geometry, new geometry, contact law (spec §7.1 step 4/7)."""
        st, pl = self.state, self.pairs
        t0 = _time.perf_counter()
        if self.tangential and len(pl):
            if save_old:
                pl.xt_old[:] = pl.xt
            self.max_slip, self.max_slip_frictional = CK.increment_stretch(pl.i, pl.j, pl.n, pl.d, pl.state, st.radius, vel, self.step_rate, dt,
                                                 pl.xt_old, pl.xt, pl.vslip)
            if self.rolling:
                if save_old:
                    pl.xr_old[:] = pl.xr
                CK.increment_rolling(pl.i, pl.j, pl.n, pl.state, st.radius, vel, dt, pl.xr_old, pl.xr)
        t1 = _time.perf_counter()
        n_old = pl.n
        pl.update_geometry(st)
        pl.active[:] = True
        if self.tangential and getattr(self.contact, "stretch_transport", "project") == "rotate":
            CK.rotate_stretch(n_old, pl.n, pl.state, pl.xt)
        t2 = _time.perf_counter()
        self.contact.update(st, pl, dt)
        for m in self.forces:
            m.update(st, pl, dt)
        self.timers["geometry"] += t2 - t1
        self.timers["contacts"] += (t1 - t0) + (_time.perf_counter() - t2)
        self._invalidate()

    def advance_cell(self, dt: float) -> None:
        st = self.state
        #: the rate of this step's affine flow (LE offset, positions, slip), fixed by the predictor
        self.step_rate = st.rate
        self.boundary.advance(st.time, dt, st.rate)
        st.time += dt
        st.strain = self.boundary.strain
        st.offset = self.boundary.offset
        st.dt = dt
        self._dt_sum += dt
        self._dt_count += 1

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
        self.boundary.wrap(pos)
        st.pos = pos
        self._invalidate()

    def _invalidate(self) -> None:
        if self._vel is not None:
            self._vel_guess = self._vel
        self._vel = None
        self._components = None

    # ------------------------------------------------------------------ hydrodynamics -
    def _pair_kinds(self) -> np.ndarray:
        pl = self.pairs
        return HR.pair_kinds(pl.xi, pl.active, self.hydro.lub_max_gap, self._lub, True)

    def _system(self, kind: np.ndarray | None = None, translational: bool = False):
        """(kind, diag, offd) of R; of its translational 3N block R_UU when ``translational``."""
        st, pl = self.state, self.pairs
        kind = self._pair_kinds() if kind is None else kind
        return kind, *HR.assemble(pl.i, pl.j, pl.n, pl.xi, kind, st.radius, self.hydro.sd_coeff, self._lub,
                                  self.hydro.delta, self.contact.cn, self.contact.ct, translational)

    def _solve(self, diag: np.ndarray, offd: np.ndarray, kind: np.ndarray, rhs: np.ndarray,
               x0: np.ndarray | None) -> np.ndarray:
        """Solve R u = rhs (rhs (…, N, 6)); with a 3×3-block system only u is solved and ω = 0."""
        pl = self.pairs
        if diag.shape[1] == 6:
            return self.solver.solve_blocks(diag, offd, pl.i, pl.j, kind, rhs, x0)
        u = self.solver.solve_blocks(diag, offd, pl.i, pl.j, kind, np.ascontiguousarray(rhs[..., :3]),
                                     None if x0 is None else np.ascontiguousarray(x0[..., :3]))
        out = np.zeros(rhs.shape)
        out[..., :3] = u
        return out

    def _rhs(self, kind: np.ndarray) -> dict[str, np.ndarray]:
        """Right-hand side by force component (spec §4.9)."""
        st, pl = self.state, self.pairs
        N = st.n
        comps: dict[str, np.ndarray] = {}
        h = np.zeros((N, 6))
        HR.rhs_strain(pl.i, pl.j, pl.n, pl.xi, kind, st.radius, self._lub, self.hydro.delta, st.rate, h)
        comps["hydro"] = h
        dsh = np.zeros((N, 6))
        HR.rhs_dashpot(pl.i, pl.j, pl.n, pl.d, kind, st.radius, self.contact.cn, self.contact.ct, st.rate, dsh,
                       self.hydro.dashpot_torque == "lever")
        comps["dashpot"] = dsh
        self._pair_forces = {}
        for m in [self.contact, *self.forces]:
            pf = m.forces(st, pl)
            self._pair_forces[id(m)] = pf
            out = comps.setdefault(m.group, np.zeros((N, 6)))
            CK.scatter(pl.i, pl.j, pf.force, pf.torque_i, pf.torque_j, out)
        return comps

    def velocities(self, components: bool = False):
        """Non-affine velocities (N, 6) at the current state; with ``components`` a dict by group.

        Rate control: one solve of the summed RHS (components only when asked, at samples).
        Stress control (spec §7.5): the rate-independent (contact, repulsion, ...) and
        rate-proportional (hydro, dashpot at γ̇ = 1) parts are solved separately, the shear
        rate follows from σ_xz = σ0_xz + γ̇ σ1_xz = target, and u = u0 + γ̇ u1.
        """
        if components and self._components is not None:
            return self._components
        if not components and self._vel is not None:
            return self._vel
        st = self.state
        stress_control = self.units.stress_control
        st.rate = 1.0 if stress_control else self.boundary.shear_rate(st.time)
        t0 = _time.perf_counter()
        kind = self._pair_kinds()
        rhs = self._rhs(kind)
        # the 3N system is exact only without torques on the right (R is block diagonal, so ω = 0)
        reduce = self.translational and not any(v[:, 3:].any() for v in rhs.values())
        _, diag, offd = self._system(kind, reduce)
        self._kind = kind
        t1 = _time.perf_counter()
        self.timers["assembly"] += t1 - t0
        if components or stress_control:
            names = [k for k in rhs if np.any(rhs[k])]
            comp = {k: np.zeros_like(v) for k, v in rhs.items()}
            if names:
                # warm start from the previous component solve (the last sample, or the last step
                # under stress control)
                prev = self._last_components
                x0 = None
                if prev is not None and all(k in prev and prev[k].shape == rhs[k].shape for k in names):
                    x0 = np.stack([prev[k] for k in names])
                sols = self._solve(diag, offd, kind, np.stack([rhs[k] for k in names]), x0)
                for k, x in zip(names, sols):
                    comp[k] = x
            self.timers["solve"] += _time.perf_counter() - t1
            raw = comp  # solutions of this RHS (rate-proportional parts at γ̇ = 1 under stress control)
            if stress_control:
                raw = dict(comp)
                st.rate = self._controlled_rate(comp)
                for g in RATE_PROPORTIONAL:
                    comp[g] = comp[g] * st.rate
            self._components = comp
            self._last_components = {k: v.copy() for k, v in raw.items()}
            vel = sum(comp.values())
        else:
            total = sum(rhs.values())
            guess = self._vel_guess if self._vel_guess is not None and self._vel_guess.shape == total.shape else None
            vel = self._solve(diag, offd, kind, total, guess)
            self.timers["solve"] += _time.perf_counter() - t1
        if not np.isfinite(vel).all():
            raise InstabilityError(f"non-finite velocities at strain {self.state.strain:.6g}")
        self._vel = vel
        return self._components if components else vel

    def _controlled_rate(self, comp: dict[str, np.ndarray]) -> float:
        """γ̇ = (σ_target − σ0_xz)/σ1_xz from the split velocities (spec §7.5)."""
        t0 = _time.perf_counter()
        V = self.state.volume
        c0 = {g: v for g, v in comp.items() if g not in RATE_PROPORTIONAL}
        c1 = {g: v for g, v in comp.items() if g in RATE_PROPORTIONAL}
        s0 = self._stresslets(c0, sum(c0.values()), 0.0, conservative=True)
        s1 = self._stresslets(c1, sum(c1.values()), 1.0, conservative=False)
        sig0 = sum(v[:, 2].sum() for v in s0.values()) / V
        sig1 = sum(v[:, 2].sum() for v in s1.values()) / V + solvent(1.0)[2]
        self.timers["stress"] += _time.perf_counter() - t0
        target = self.units.stress / (6.0 * math.pi)
        rate = (target - sig0) / sig1
        # the rate may turn negative for a while (the contact network carries more than the
        # imposed stress and unloads); only a non-finite value is an error
        if not math.isfinite(rate):
            raise InstabilityError(f"stress control: the shear rate is not finite at strain {self.state.strain:.4g} "
                                   "(rate-proportional stress vanished)")
        return float(rate)

    # ------------------------------------------------------------------ stress --------
    def _stresslets(self, comps: dict[str, np.ndarray], vel: np.ndarray, rate: float,
                    conservative: bool = True) -> dict[str, np.ndarray]:
        """Per-particle stresslets by group (spec §8.1) for velocity components ``comps``.

        ``conservative`` includes the xF of springs and other force models; the contact
        dashpot xF always uses the total velocity ``vel`` and the flow at ``rate``.
        """
        st, pl = self.state, self.pairs
        kind = self._kind
        N = st.n
        S = {g: np.zeros((N, 6)) for g in sorted(set(GROUPS) | set(comps))}  # fixed order: bit-identical sums
        for g, v in comps.items():
            stresslet_gu(pl.i, pl.j, pl.n, pl.xi, kind, st.radius, self._lub, self.hydro.delta, v, self._rot, S[g])
        if rate != 0.0:
            stresslet_me(pl.i, pl.j, pl.n, pl.xi, kind, st.radius, self._lub, self.hydro.delta, rate, S["hydro"])
            if self.hydro.einstein_stresslet:
                S["hydro"][:, 2] += (10.0 / 9.0) * st.radius**3 * 0.5 * rate
        if self.hydro.traceless_stresslet:
            for v in S.values():
                tr = (v[:, 0] + v[:, 4] + v[:, 5]) / 3.0
                v[:, 0] -= tr
                v[:, 4] -= tr
                v[:, 5] -= tr
        in_contact = pl.state > 0
        fd = HR.dashpot_forces(pl.i, pl.j, pl.n, pl.d, kind, st.radius, self.contact.cn, self.contact.ct, rate, vel)
        for m in [self.contact, *self.forces]:
            pf = self._pair_forces[id(m)]
            if m is self.contact:
                f = pf.force + fd if conservative else fd
            elif conservative:
                f = pf.force
            else:
                continue
            w = pf.stress_weight_i if pf.stress_weight_i is not None else np.full(len(pl), 0.5)
            active = in_contact if m is self.contact else np.ones(len(pl), bool)
            stresslet_xf(pl.i, pl.j, pl.d, f, w, active, S[m.group])
        return S

    def sample(self, per_particle: bool = True) -> Sample:
        """Stress by group at the current configuration (spec §8), internal units."""
        comps = self.velocities(components=True)
        t0 = _time.perf_counter()
        st = self.state
        S = self._stresslets(comps, self._vel, st.rate)
        S["total"] = sum(S[g] for g in list(S))
        V = st.volume
        bulk_s = {g: bulk(S[g], V) for g in S}
        sol = solvent(st.rate)
        bulk_s["hydro"] = bulk_s["hydro"] + sol
        bulk_s["total"] = bulk_s["total"] + sol
        d = derived(bulk_s["total"], st.rate)
        d["pressure_contact"] = -(bulk_s["contact"][0] + bulk_s["contact"][4] + bulk_s["contact"][5]) / 3.0
        for g in GROUPS:
            d[f"viscosity_{g}"] = 6.0 * math.pi * bulk_s[g][2] / st.rate
        self.timers["stress"] += _time.perf_counter() - t0
        return Sample(st.strain, st.time, st.rate, bulk_s, S if per_particle else None, d)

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
        }

    # ------------------------------------------------------------------ checkpoints ---
    def checkpoint_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Everything needed to continue bit-identically (taken between steps)."""
        st = self.state
        # copies: kernels update several of these arrays in place
        arrays = {f"pairs_{k}": v.copy() for k, v in self.pairs.arrays().items()}
        arrays["positions"] = st.pos.copy()
        arrays["radius"] = st.radius.copy()
        arrays["box"] = st.box.copy()
        if self._vel_guess is not None:
            arrays["velocity_guess"] = self._vel_guess.copy()
        if self._vel is not None:
            arrays["velocity"] = self._vel.copy()
        for k, v in (self._last_components or {}).items():  # warm start of the next component solve
            arrays[f"components_{k}"] = v.copy()
        scalars = {
            "strain": st.strain, "time": st.time, "offset": st.offset, "rate": st.rate, "dt": st.dt,
            "boundary_strain": self.boundary.strain, "steps": self.steps, "max_slip": self.max_slip,
            "max_slip_frictional": self.max_slip_frictional,
            "dt_sum": self._dt_sum, "dt_count": self._dt_count, "initialized": self._initialized,
        }
        return arrays, scalars

    def restore_state(self, arrays: dict[str, np.ndarray], scalars: dict[str, Any]) -> None:
        """Inverse of :meth:`checkpoint_state`."""
        st = self.state
        st.pos = np.array(arrays["positions"], dtype=float)
        st.strain, st.time, st.offset = scalars["strain"], scalars["time"], scalars["offset"]
        st.rate, st.dt = scalars["rate"], scalars["dt"]
        self.boundary.strain, self.boundary.offset = scalars["boundary_strain"], scalars["offset"]
        self.steps, self.max_slip = int(scalars["steps"]), scalars["max_slip"]
        self.max_slip_frictional = scalars.get("max_slip_frictional", self.max_slip)
        self._dt_sum, self._dt_count = scalars["dt_sum"], int(scalars["dt_count"])
        stored = {k[6:]: np.array(v) for k, v in arrays.items() if k.startswith("pairs_")}
        m = len(stored["i"])
        template = PairList()
        for name in PAIR_ARRAYS:  # arrays added in later versions (e.g. rolling stretch) start empty
            if name not in stored:
                proto = getattr(template, name)
                stored[name] = np.zeros((m,) + proto.shape[1:], dtype=proto.dtype)
        self.pairs = PairList(**stored)
        self._vel_guess = np.array(arrays["velocity_guess"]) if "velocity_guess" in arrays else None
        self._vel = np.array(arrays["velocity"]) if "velocity" in arrays else None
        self.neighbours.invalidate()
        self._last_move = None
        comps = {k[11:]: np.array(v) for k, v in arrays.items() if k.startswith("components_")}
        self._last_components = comps or None
        self._components = None
        self._initialized = bool(scalars["initialized"])
        self._fired_upto = st.strain

    # ------------------------------------------------------------------ run loop ------
    def initialize(self) -> None:
        if self._initialized:
            return
        self.search_pairs()
        self.pairs.update_geometry(self.state)
        self.pairs.active[:] = True
        ov = self.max_overlap_fraction()
        if ov > self.max_overlap:
            pl = self.pairs
            k = int(np.argmax(self._overlap_fractions()))
            raise ConfigError(
                f"the initial configuration overlaps: particles {pl.i[k]} and {pl.j[k]} overlap by {100 * ov:.1f} % "
                f"of a radius (limit {100 * self.max_overlap:.0f} %, [run] max_overlap); relax the configuration "
                "first (e.g. generate it with shearnet's packer) or raise max_overlap"
            )
        self.contact.update(self.state, self.pairs, 0.0)
        self._initialized = True

    def run(self, strain: float, progress: Callable[["Simulation"], None] | None = None) -> None:
        """Integrate to cumulative strain ``strain`` (see the module docstring for the order)."""
        if not (math.isfinite(strain)):
            raise ConfigError(f"end strain must be finite, got {strain!r}")
        if self.last_good is None:  # the starting state, until a sample instant replaces it
            self.last_good = self.checkpoint_state()
        self.initialize()
        st = self.state
        if not self.steps:
            self._fire(st.strain)
            self._fired_upto = st.strain
        ops = [t for t, _ in self.writers] + [t for t, _ in self.analyzers] + [t for t, _ in self.checkpointers]
        while st.strain < strain - 1e-10:
            nxt = min([strain] + [t.next_after(st.strain) for t in ops])
            self.integrator.step(self, nxt - st.strain)
            self.steps += 1
            # outputs fire once per instant, even if the strain (stress control) runs back and forth
            due = abs(st.strain - nxt) < 1e-8 and nxt > self._fired_upto + 1e-10
            if due:
                # snap the strain to the output instant (LF_DEM hits it within 1e-8)
                st.strain = self.boundary.strain = nxt
            self._check_health()
            if due:
                self._fired_upto = nxt
                self._fire(st.strain)
                for t, cb in self.checkpointers:
                    if t.fires_at(st.strain):
                        cb(self)
            if progress is not None:
                progress(self)

    def _overlap_fractions(self) -> np.ndarray:
        """Overlap of every pair as a fraction of its smaller radius (negative: a gap)."""
        pl, rad = self.pairs, self.state.radius
        h = pl.r - rad[pl.i] - rad[pl.j]
        return -h / np.minimum(rad[pl.i], rad[pl.j])

    def max_overlap_fraction(self) -> float:
        """Largest overlap as a fraction of the smaller radius of the pair."""
        if not len(self.pairs):
            return 0.0
        return float(max(0.0, np.max(self._overlap_fractions())))

    def _check_health(self) -> None:
        st = self.state
        if not np.isfinite(st.pos).all():
            raise InstabilityError(f"non-finite positions at strain {st.strain:.6g}: the time step is too large "
                                   "for the contact stiffness; decrease disp_max (or dt with fixed_dt)")
        ov = self.max_overlap_fraction()
        if ov > self.max_overlap:
            raise InstabilityError(
                f"overlap {100 * ov:.1f} % of a radius exceeds the {100 * self.max_overlap:.0f} % limit at strain "
                f"{st.strain:.4g}: increase kn or decrease disp_max"
            )

    def _fire(self, strain: float) -> None:
        due_w = [w for t, w in self.writers if t.fires_at(strain)]
        due_a = [a for t, a in self.analyzers if t.fires_at(strain)]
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
        for a in due_a:
            a.on_frame(self, smp)
        self.timers["output"] += _time.perf_counter() - t0
