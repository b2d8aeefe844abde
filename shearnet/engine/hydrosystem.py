"""The hydrodynamic system R u = F of one configuration (spec §4): pair kinds, assembly of
the resistance matrix, the right-hand side by force group, the solve and the velocities.

Rate control solves the summed right-hand side once (components only at samples); stress
control (spec §7.5, :mod:`.stress_control`) solves the rate-independent and the
rate-proportional parts separately every step. Velocities are cached until the state
changes (:meth:`HydroSystem.invalidate`) and warm-start the next solve.
"""
from __future__ import annotations

import time as _time
from typing import TYPE_CHECKING

import numpy as np

from ..contact import kernels as CK
from ..errors import InstabilityError
from ..hydro import resistance as HR
from ..interfaces import PairForces
from ..stress import ROT_YH, ROT_YM
from .stress_control import RATE_PROPORTIONAL, controlled_rate

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import Simulation

LUB_CODES = {"none": HR.LUB_NONE, "normal": HR.LUB_NORMAL, "tangential": HR.LUB_TANGENTIAL}


class HydroSystem:
    """R, F and u of the simulation's current configuration (spec §4.7–§4.9, §7.5)."""

    def __init__(self, sim: "Simulation") -> None:
        #: the simulation whose state, pairs, models, parameters (``sim.hydro``) and solver
        #: (``sim.solver``) this system reads
        self.sim = sim
        self.lub = LUB_CODES[sim.hydro.lubrication]
        #: the rotational stresslet convention (spec §13)
        self.rot = ROT_YM if sim.hydro.rotational_stresslet == "YM" else ROT_YH
        #: pair kinds of the last assembly (HR.KIND_*), read by the stresslets of that instant
        self.kind = np.zeros(0, np.int8)
        #: forces of every force model at the last right-hand side, by ``id(model)``
        self.pair_forces: dict[int, PairForces] = {}
        #: non-affine velocities (N, 6) at the current state (None: not solved since the last move)
        self.velocity: np.ndarray | None = None
        #: the last solution, a warm start for the next solve
        self.velocity_guess: np.ndarray | None = None
        #: (velocity, dt) of the last :meth:`extrapolate_guess` (the previous predictor)
        self.extrapolation: tuple[np.ndarray, float] | None = None
        #: the last two solutions of the summed system (oldest first): the one two solves back
        #: is the other warm start :meth:`warm_start` may choose
        self.history: list[np.ndarray] = []
        #: whether the next solve starts from the solution two solves back (see :meth:`warm_start`)
        self.same_phase = False
        #: velocities by group at the current state (None: not solved since the last move)
        self.components: dict[str, np.ndarray] | None = None
        #: the last component solve (rate-proportional parts at γ̇ = 1 under stress control)
        self.last_components: dict[str, np.ndarray] | None = None

    def invalidate(self) -> None:
        """The state changed: the cached velocities are stale (kept as the next warm start)."""
        if self.velocity is not None:
            self.velocity_guess = self.velocity
        self.velocity = None
        self.components = None

    def extrapolate_guess(self, vel: np.ndarray, dt: float) -> None:
        """Start the next solve from vel + (vel − vel_prev) dt/dt_prev, vel_prev and dt_prev those
        of the previous call: the corrector's velocities at t + dt extrapolated from the
        predictor's at t − dt_prev and t (thickened N = 500: 51 → 41 CG iterations per solve at
        the same tolerance, docs/benchmarks.md)."""
        prev = self.extrapolation
        if prev is not None and prev[1] > 0 and prev[0].shape == vel.shape:
            self.velocity_guess = vel + (vel - prev[0]) * (dt / prev[1])
        self.extrapolation = (vel.copy(), float(dt))

    def warm_start(self, shape: tuple) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(the start of the next solve of the summed system, the candidate not taken).

        Two candidates: the last solution (or its extrapolation, :meth:`extrapolate_guess`), and
        the solution two solves back — in a predictor–corrector step the same phase of the
        previous step. Where stiff contact springs chatter, the predictor's and the corrector's
        velocities differ by O(1) every step (a period-2 cycle bounded by the Coulomb limit; the
        production's lubricated state at φ = 0.55, γ̇ = 0.025: the extrapolated start has a
        relative residual of 0.28 and the CG takes 104 iterations, from the same phase 75),
        while in smooth flow the extrapolation is far better (thickened: 20 against 38). The
        candidate that was closer to the previous solution is taken (:meth:`record_solution`):
        no extra product with R, and it follows the flow as it changes."""
        first = self.velocity_guess if self.velocity_guess is not None and self.velocity_guess.shape == shape else None
        second = self.history[0] if len(self.history) == 2 and self.history[0].shape == shape else None
        if self.same_phase and second is not None:
            return second, first
        return first, second

    def record_solution(self, vel: np.ndarray, guess: np.ndarray | None, other: np.ndarray | None) -> None:
        """Keep ``vel`` for the next warm starts; choose the next start by which candidate of
        this solve (``guess`` taken, ``other`` not) was closer to ``vel``."""
        # switch only for a clear gain (half the distance): where both are close, one solve's
        # noise would otherwise flip the choice back and forth (thickened: 1.6 % of the solves)
        if guess is not None and other is not None and 4.0 * np.sum((vel - other) ** 2) < np.sum((vel - guess) ** 2):
            self.same_phase = not self.same_phase  # the candidate not taken was closer: take it next time
        self.history = [*self.history[-1:], vel.copy()]

    def pair_kinds(self) -> np.ndarray:
        pl = self.sim.pairs
        return HR.pair_kinds(pl.xi, pl.active, self.sim.hydro.lub_max_gap, self.lub, True)

    def assemble(self, kind: np.ndarray | None = None, translational: bool = False, rows=None):
        """(kind, diag, offd) of R; of its translational 3N block R_UU when ``translational``;
        ``rows``: ``HR.block_rows`` of these kinds, if known."""
        sim = self.sim
        st, pl, hp = sim.state, sim.pairs, sim.hydro
        kind = self.pair_kinds() if kind is None else kind
        return kind, *HR.assemble(pl.i, pl.j, pl.n, pl.xi, kind, st.radius, hp.sd_coeff, self.lub,
                                  hp.delta, sim.contact.cn, sim.contact.ct, translational, rows)

    def solve(self, diag: np.ndarray, offd: np.ndarray, kind: np.ndarray, rhs: np.ndarray,
              x0: np.ndarray | None) -> np.ndarray:
        """Solve R u = rhs (rhs (…, N, 6)); with a 3×3-block system only u is solved and ω = 0."""
        pl = self.sim.pairs
        if diag.shape[1] == 6:
            return self.sim.solver.solve_blocks(diag, offd, pl.i, pl.j, kind, rhs, x0)
        u = self.sim.solver.solve_blocks(diag, offd, pl.i, pl.j, kind, np.ascontiguousarray(rhs[..., :3]),
                                     None if x0 is None else np.ascontiguousarray(x0[..., :3]))
        out = np.zeros(rhs.shape)
        out[..., :3] = u
        return out

    def rhs(self, kind: np.ndarray, rows=None) -> dict[str, np.ndarray]:
        """Right-hand side by force group (spec §4.9); ``rows``: ``HR.block_rows`` of ``kind``."""
        sim = self.sim
        st, pl, hp = sim.state, sim.pairs, sim.hydro
        N = st.n
        comps: dict[str, np.ndarray] = {}
        h = np.zeros((N, 6))
        HR.rhs_strain(pl.i, pl.j, pl.n, pl.xi, kind, st.radius, self.lub, hp.delta, st.rate, h, rows)
        comps["hydro"] = h
        dsh = np.zeros((N, 6))
        HR.rhs_dashpot(pl.i, pl.j, pl.n, pl.d, kind, st.radius, sim.contact.cn, sim.contact.ct, st.rate, dsh,
                       hp.dashpot_torque == "lever")
        comps["dashpot"] = dsh
        self.pair_forces = {}
        every = HR.pair_rows(N, pl.i, pl.j) if sim.models else None  # shared by the models' scatters
        for m in sim.models:
            pf = m.forces(st, pl)
            self.pair_forces[id(m)] = pf
            out = comps.setdefault(m.group, np.zeros((N, 6)))
            CK.scatter(pl.i, pl.j, pf.force, pf.torque_i, pf.torque_j, out, every)
        return comps

    def velocities(self, components: bool = False):
        """Non-affine velocities (N, 6) at the current state; with ``components`` a dict by group.

        Rate control: one solve of the summed RHS (components only when asked, at samples).
        Stress control (spec §7.5): the rate-independent (contact, repulsion, ...) and
        rate-proportional (hydro, dashpot at γ̇ = 1) parts are solved separately, the shear
        rate follows from σ_xz = σ0_xz + γ̇ σ1_xz = target, and u = u0 + γ̇ u1.
        """
        if components and self.components is not None:
            return self.components
        if not components and self.velocity is not None:
            return self.velocity
        sim = self.sim
        st, timers = sim.state, sim.timers
        stress_control = sim.units.stress_control
        st.rate = 1.0 if stress_control else sim.boundary.shear_rate(st.time) * sim.protocol.rate(st.time)
        t0 = _time.perf_counter()
        kind = self.pair_kinds()
        rows = HR.block_rows(st.n, sim.pairs.i, sim.pairs.j, kind)  # once for the RHS and R
        rhs = self.rhs(kind, rows)
        # the 3N system is exact only without torques on the right (R is block diagonal, so ω = 0)
        reduce = sim.translational and not any(v[:, 3:].any() for v in rhs.values())
        _, diag, offd = self.assemble(kind, reduce, rows)
        self.kind = kind
        t1 = _time.perf_counter()
        timers["assembly"] += t1 - t0
        if components or stress_control:
            names = [k for k in rhs if np.any(rhs[k])]
            comp = {k: np.zeros_like(v) for k, v in rhs.items()}
            if names:
                # warm start from the previous component solve (the last sample, or the last step
                # under stress control)
                prev = self.last_components
                x0 = None
                if prev is not None and all(k in prev and prev[k].shape == rhs[k].shape for k in names):
                    x0 = np.stack([prev[k] for k in names])
                sols = self.solve(diag, offd, kind, np.stack([rhs[k] for k in names]), x0)
                for k, x in zip(names, sols):
                    comp[k] = x
            timers["solve"] += _time.perf_counter() - t1
            raw = comp  # solutions of this RHS (rate-proportional parts at γ̇ = 1 under stress control)
            if stress_control:
                raw = dict(comp)
                st.rate = controlled_rate(sim, comp)
                for g in RATE_PROPORTIONAL:
                    comp[g] = comp[g] * st.rate
            self.components = comp
            self.last_components = {k: v.copy() for k, v in raw.items()}
            vel = sum(comp.values())
        else:
            total = sum(rhs.values())
            guess, other = self.warm_start(total.shape)
            vel = self.solve(diag, offd, kind, total, guess)
            timers["solve"] += _time.perf_counter() - t1
            self.record_solution(vel, guess, other)
        if not np.isfinite(vel).all():
            raise InstabilityError(f"non-finite velocities at strain {st.strain:.6g}")
        self.velocity = vel
        return self.components if components else vel
