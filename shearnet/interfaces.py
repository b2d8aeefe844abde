"""The abstract interfaces every pluggable part of shearnet implements.

Everything the engine (:mod:`shearnet.engine`) calls or reads on a model is declared here,
with a default where one makes sense, so a subclass that implements only the abstract
methods runs:

* :class:`ForceModel`    – pair forces that are not hydrodynamic (repulsion, cohesion, ...),
  spec §5–§6;
* :class:`ContactModel`  – the contact model of a simulation: contact detection, a normal
  force law, a tangential law and a friction bound as overridable parts, and the contact
  dashpot (spec §5, §4.7);
* :class:`Integrator`    – advances the simulation by one step of at most a given strain
  (spec §7);
* :class:`Boundary`      – the imposed deformation of the periodic cell, acting on the
  box/strain/offset that :class:`~shearnet.engine.state.State` owns (spec §2);
* :class:`LinearSolver`  – solves the resistance system ``R u = F`` (spec §4.8);
* :class:`GraphAnalyzer` – measures on the frictional contact network of a frame
  (paper §III–IV).

Implementations register themselves through the pluggy hooks of :mod:`shearnet.plugins`
and are chosen by name from the configuration, or passed as instances to
:class:`shearnet.engine.Simulation` directly (subclassing in user code). A model that keeps
state of its own across steps returns it from :meth:`Configurable.checkpoint_scalars`, and
the simulation's checkpoint carries it.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .contact import kernels as CK
from .errors import ConfigError, suggest

if TYPE_CHECKING:  # pragma: no cover
    from .engine.simulation import Simulation
    from .engine.state import PairList, State


class Configurable:
    """Mixin: construction from a parameter mapping and a round trip back to it.

    Subclasses declare their parameters as keyword arguments of ``__init__`` and store
    them under the same attribute names; ``params()`` returns them, ``from_params``
    builds an instance. Instances must be picklable (Dask sweeps ship them to workers).
    """

    #: registry name, e.g. ``"critical_load"``
    name: ClassVar[str] = ""
    #: names of the constructor parameters (for the round trip and config validation)
    param_names: ClassVar[tuple[str, ...]] = ()
    #: one line per parameter, what it means: the "meaning" column of docs/config.md and
    #: ``shearnet config --defaults`` (optional; a parameter without one shows "–")
    param_docs: ClassVar[dict[str, str]] = {}

    def params(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.param_names}

    @classmethod
    def from_params(cls, params: dict[str, Any]):
        unknown = set(params) - set(cls.param_names)
        if unknown:
            key = sorted(unknown)[0]
            raise ConfigError(
                f"unknown parameter {key!r} for {cls.kind_label()} {cls.name!r}"
                + suggest(key, cls.param_names)
            )
        return cls(**params)

    @classmethod
    def kind_label(cls) -> str:
        """The interface the class implements (``ContactModel``, ``Integrator``, ...), for messages."""
        for klass in cls.__mro__[1:]:
            if klass.__module__ == __name__ and klass is not Configurable:
                return klass.__name__
        return cls.__mro__[1].__name__ if len(cls.__mro__) > 1 else cls.__name__

    def checkpoint_scalars(self) -> dict[str, float | int | bool | str]:
        """State of the model's own that a bit-identical resume needs (plain values), e.g.
        the step size an adaptive integrator proposes next; empty for a stateless model."""
        return {}

    def restore_scalars(self, scalars: dict[str, Any]) -> None:  # noqa: B027 - optional hook
        """Inverse of :meth:`checkpoint_scalars` (called with what it returned)."""

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params().items())
        return f"{type(self).__name__}({args})"

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self.params() == other.params()  # type: ignore[attr-defined]

    __hash__ = None  # type: ignore[assignment]


@dataclass
class PairForces:
    """Forces of one force model on the active pair list (all arrays length = pairs).

    ``force`` is the force on particle ``i`` of each pair (the one on ``j`` is its
    negative); ``torque_i``/``torque_j`` the torques. ``stress_weight_i`` is the share of
    the pair's ``x F`` stresslet attributed to ``i`` (spec §8.1: ``a_i/(a_i+a_j)`` for
    contacts, ``1/2`` for repulsion); ``None`` means 1/2.
    """

    force: np.ndarray
    torque_i: np.ndarray
    torque_j: np.ndarray
    stress_weight_i: np.ndarray | None = None


#: what a model may ask the engine to compute (``ForceModel.needs``)
NEEDS = frozenset({"contacts", "tangential", "rolling", "dashpot"})


class ForceModel(Configurable, ABC):
    """A non-hydrodynamic pair interaction (spec §5–§6).

    The engine calls :meth:`bind` once, :meth:`update` after every move with the current
    pair geometry, and :meth:`forces` whenever it builds the right-hand side. ``group``
    names the stress group the model's forces and their velocity response are booked
    under: it appears in ``sample.stress``, in ``/rheology/stress_<group>`` and
    ``/frames/particle_stress_<group>`` of the run file and in its ``stress_groups``.
    """

    #: stress group of the model's forces (LF_DEM's ``contact`` / ``repulsion``, or a new one)
    group: ClassVar[str] = "contact"
    #: quantities this model needs the engine to compute; the engine skips the rest. Known
    #: (:data:`NEEDS`): "contacts" (ξ ≤ 0 detection), "tangential" (slip velocities and ξ_t
    #: history), "rolling" (rolling stretch), "dashpot" (contact dashpots in R).
    needs: ClassVar[frozenset[str]] = frozenset()

    def bind(self, sim: "Simulation") -> None:  # noqa: B027 - optional hook
        """Called once when attached: convert inputs to internal units, check compatibility."""

    @abstractmethod
    def forces(self, state: "State", pairs: "PairList") -> PairForces:
        """Forces and torques on the pairs for the current state."""

    def update(self, state: "State", pairs: "PairList", dt: float = 0.0,  # noqa: B027
               subset: np.ndarray | None = None) -> None:
        """Advance the model's own history after a move; ``subset`` (pair indices) restricts
        the update to the pairs activated at a stress-controlled sample instant."""


class ContactModel(ForceModel):
    """The contact model (spec §5): detection, normal force law, tangential law, friction
    bound and the contact dashpot.

    :meth:`update` runs, on the pairs at the current geometry: contact on/off (ξ ≤ 0),
    projection of the stretch ξ_t on the tangent plane, the normal force
    f_n = :meth:`normal_force`, and the stick/slide rule with the bound of
    :meth:`friction_bound` (sliding rescales ξ_t so |F_t| equals the bound). The tangential
    spring is F_t = k_t ξ_t with k_t = :meth:`tangential_stiffness`. :meth:`forces` returns
    F = −f_n n + F_t on i and the torques of F_t. A subclass implements the normal law and
    may override the other two parts (defaults: k_t = k_t ā, no friction). The built-in
    models (:mod:`shearnet.models.contact`) are LF_DEM's linear springs, their normal law a
    numba kernel; a Hertzian contact with Coulomb friction is::

        class Hertz(CoulombContact):
            name = "hertz"
            def normal_force(self, state, pairs):
                abar = 0.5 * (state.radius[pairs.i] + state.radius[pairs.j])
                return self.kn_i * abar**2 * np.maximum(-pairs.xi, 0.0) ** 1.5

    The dashpot coefficients ``cn`` and ``ct`` (internal units) enter R at contacts
    (spec §4.7); ``kn_i``/``kt_i`` are the stiffnesses in internal units, changeable during a
    run with :meth:`set_stiffness` (the checkpoint carries their current values).
    """

    group: ClassVar[str] = "contact"
    needs: ClassVar[frozenset[str]] = frozenset({"contacts", "dashpot"})
    #: how ξ_t follows a turning contact normal: "project" (LF_DEM) or "rotate" (length kept)
    stretch_transport: str = "project"
    #: normal and tangential dashpot resistances at contact (internal units; 0 = none)
    cn: float = 0.0
    ct: float = 0.0
    #: normal and tangential spring stiffness (internal units), set by ``bind``
    kn_i: float = 0.0
    kt_i: float = 0.0

    @property
    def frictional(self) -> bool:
        """False when the model can never produce a tangential force: the engine then skips
        slip velocities, stretch history and tangential springs altogether."""
        return "tangential" in self.needs

    # ---- the overridable parts -------------------------------------------------------
    @abstractmethod
    def normal_force(self, state: "State", pairs: "PairList") -> np.ndarray:
        """Magnitude f_n ≥ 0 of the elastic normal force of every pair (0 where ξ > 0), e.g.
        the linear spring f_n = k_n ā² |ξ| (spec §5.1) of the built-in models."""

    def tangential_stiffness(self, state: "State", pairs: "PairList") -> np.ndarray | None:
        """k_t of every pair in F_t = k_t ξ_t, or None for the linear spring k_t = k_t ā
        (spec §5.2)."""
        return None

    def friction_bound(self, state: "State", pairs: "PairList", fn: np.ndarray) -> "FrictionBound":
        """The friction law of the contacts, given their normal force (spec §5.3–§5.4);
        default none (every contact frictionless, state 1)."""
        return FrictionBound.none()

    # ---- what the engine calls --------------------------------------------------------
    def set_stiffness(self, kn: float | None = None, kt: float | None = None) -> None:
        """Change the spring stiffnesses k_n, k_t during a run (internal force units; the
        engine reads them at the next interaction update). The checkpoint carries the current
        values. Subclasses whose dashpot follows the stiffness update it in
        :meth:`stiffness_changed`."""
        for label, v in (("kn", kn), ("kt", kt)):
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"contact stiffness {label} must be a positive finite number, got {v!r}")
        if kn is not None:
            self.kn_i = float(kn)
        if kt is not None:
            self.kt_i = float(kt)
        self.stiffness_changed()

    def stiffness_changed(self) -> None:  # noqa: B027 - optional hook
        """Called after ``kn_i``/``kt_i`` changed (by :meth:`set_stiffness` or a restore)."""

    def after_step(self, sim: "Simulation") -> None:  # noqa: B027 - optional hook
        """Called by the run loop once after every time step (after the health check); a model
        that adapts its parameters during a run (``kn = "auto"``) does it here."""

    def checkpoint_scalars(self) -> dict[str, float]:
        return {"kn": self.kn_i, "kt": self.kt_i}

    def restore_scalars(self, scalars: dict[str, Any]) -> None:
        self.kn_i = float(scalars.get("kn", self.kn_i))
        self.kt_i = float(scalars.get("kt", self.kt_i))
        self.stiffness_changed()

    def update(self, state: "State", pairs: "PairList", dt: float = 0.0,
               subset: np.ndarray | None = None) -> None:
        """Contact on/off, projection, normal force and friction law on the current geometry
        (spec §5.1–§5.4), in place on ``pairs`` (only on ``subset`` when given)."""
        sub = pairs if subset is None else pairs.select(subset)
        fn = self.normal_force(state, sub)
        kt = self.tangential_stiffness(state, sub)
        b = self.friction_bound(state, sub, fn)
        CK.friction_law(sub.i, sub.j, sub.n, sub.xi, sub.state, state.radius, sub.xt, fn, sub.fn, self.kt_i,
                        _EMPTY if kt is None else kt, b.law, b.mu_s, b.mu_d, b.fcl, b.shifted,
                        _EMPTY if b.limit is None else b.limit)
        if subset is not None:
            pairs.state[subset], pairs.xt[subset], pairs.fn[subset] = sub.state, sub.xt, sub.fn

    def forces(self, state: "State", pairs: "PairList") -> PairForces:
        kt = self.tangential_stiffness(state, pairs)
        f, ti, tj = CK.spring_forces(pairs.i, pairs.j, pairs.n, pairs.state, state.radius, pairs.fn,
                                     pairs.xt, self.kt_i, _EMPTY if kt is None else kt)
        ai, aj = state.radius[pairs.i], state.radius[pairs.j]
        return PairForces(f, ti, tj, ai / (ai + aj))


_EMPTY = np.zeros(0)


@dataclass(frozen=True)
class FrictionBound:
    """The friction law of a contact model (spec §5.3–§5.4), evaluated by one numba kernel.

    ``law``: ``CK.LAW_NONE`` (frictionless, state 1), ``CK.LAW_COULOMB`` (|F_t| ≤ μ_s f_n
    sticking, slides back to μ_d f_n and stays bounded by μ_d f_n while sliding),
    ``CK.LAW_CRITICAL_LOAD`` (frictionless below F_CL, bound μ(f_n − F_CL) if ``shifted``
    else μ f_n), ``CK.LAW_CRITICAL_LOAD_INF`` (μ = ∞ above F_CL) or ``CK.LAW_LIMIT``: the
    bound is the per-pair array ``limit`` (a negative entry: frictionless contact), for a
    law of your own.
    """

    law: int
    mu_s: float = 0.0
    mu_d: float = 0.0
    fcl: float = 0.0
    shifted: bool = True
    limit: np.ndarray | None = None

    @classmethod
    def none(cls) -> "FrictionBound":
        return cls(CK.LAW_NONE)

    @classmethod
    def coulomb(cls, mu_s: float, mu_d: float | None = None) -> "FrictionBound":
        return cls(CK.LAW_COULOMB, mu_s, mu_s if mu_d is None else mu_d)

    @classmethod
    def critical_load(cls, mu: float, fcl: float, shifted: bool = True) -> "FrictionBound":
        if mu == 0:
            return cls.none()
        return cls(CK.LAW_CRITICAL_LOAD_INF if math.isinf(mu) else CK.LAW_CRITICAL_LOAD, mu, mu, fcl, shifted)

    @classmethod
    def from_limit(cls, limit: np.ndarray) -> "FrictionBound":
        return cls(CK.LAW_LIMIT, limit=np.ascontiguousarray(limit, dtype=float))


class Boundary(Configurable, ABC):
    """The imposed deformation of the periodic cell (spec §2).

    The cell itself — box, cumulative strain, Lees–Edwards offset — lives in the
    :class:`~shearnet.engine.state.State`; a boundary reads and advances it. Kernels consume
    ``(box, offset)`` as plain arrays, so a boundary plugin changes how they evolve, not how
    pair geometry is computed.
    """

    def setup(self, state: "State") -> None:  # noqa: B027 - optional hook
        """Called once with the simulation's state (box, strain, offset given): check or
        normalise it (the Lees–Edwards offset is kept in [0, Lx))."""

    @abstractmethod
    def shear_rate(self, time: float) -> float:
        """Imposed shear rate (internal units) at ``time``, a factor on the rate of the shear
        protocol (``[flow] protocol``, engine/protocols.py; 1 for simple shear)."""

    @abstractmethod
    def advance(self, state: "State", dt: float, rate: float) -> None:
        """Advance ``state.strain`` and ``state.offset`` over a step ``dt`` at shear rate ``rate``."""

    @abstractmethod
    def wrap(self, state: "State", pos: np.ndarray) -> None:
        """Fold positions ``pos`` (in place) into the primary cell of ``state``."""


class Integrator(Configurable, ABC):
    """Advances a :class:`~shearnet.engine.Simulation` by one time step (spec §7)."""

    #: the last step's error estimate in units of its displacement bound (PredictorCorrector:
    #: the predictor–corrector discrepancy e/disp_max, docs/physics.md "Time-step
    #: convergence"); NaN for an integrator without one. Read after every step: the engine
    #: records its maximum between samples as ``/rheology/step_error``.
    step_error: float = float("nan")

    @abstractmethod
    def step(self, sim: "Simulation", strain_cap: float) -> float:
        """Take one step that advances the strain by at most ``strain_cap`` (a strain, not a
        time: the time step may not exceed ``strain_cap / γ̇`` while γ̇ > 0), landing exactly
        on it when the step would overshoot; return the time step taken. With γ̇ ≤ 0 (it
        happens under stress control) no output lies ahead and the cap does not bind.

        The primitives to use: ``sim.velocities()``, ``sim.advance_cell(dt)``,
        ``sim.displace(x0, vel, dt, predictor_vel=None)``,
        ``sim.update_interactions(vel, dt, save_old)``, ``sim.search_pairs()``; the step size
        ``sim.time_step_cap(strain_cap)`` turns the cap into a time (on the protocol's clock:
        the accumulated strain of a reversal, the cycles of an oscillation, docs/protocols.md)."""


def time_step_cap(strain_cap: float, rate: float) -> float:
    """The longest time step that advances the strain by at most ``strain_cap`` at shear rate
    ``rate`` (∞ when the rate is ≤ 0): the cap of steady shear; under other protocols the
    clock is not the strain, use ``sim.time_step_cap(strain_cap)``."""
    return strain_cap / rate if rate > 0 else math.inf


class LinearSolver(Configurable, ABC):
    """Solves the SPD resistance system ``R u = F`` (spec §4.8) in pair-block format.

    ``diag`` (N, B, B) holds the diagonal blocks, ``offd`` (P, B, B) the block R^{ji} of each
    pair p = (pi[p], pj[p]) with ``kind[p] != 0`` (R^{ij} is its transpose); see
    ``shearnet/hydro/resistance.py``. B = 6 for the full system (u, ω) and 3 for the
    translational system the engine solves when rotations decouple (frictionless contacts
    with normal lubrication). A solver that handles only B = 6 keeps ``block_sizes = (6,)``
    and is always given the full system.
    """

    #: block sizes this solver accepts
    block_sizes: ClassVar[tuple[int, ...]] = (6,)

    @abstractmethod
    def solve_blocks(self, diag: np.ndarray, offd: np.ndarray, pi: np.ndarray, pj: np.ndarray,
                     kind: np.ndarray, rhs: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """Solve for ``rhs`` of shape (N, B) or (k, N, B) (``x0`` a starting guess of the same
        shape, or None); raise SolverError if not converged."""

    def solve(self, matrix: tuple, rhs: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """``solve_blocks`` with ``matrix = (diag, offd, pi, pj, kind)``."""
        return self.solve_blocks(*matrix, rhs, x0)


class GraphAnalyzer(Configurable, ABC):
    """A measure on frictional contact networks, freud style.

    Parameters go in the constructor; :meth:`compute` takes one frame (or a batch) and
    returns ``self``; results are read-only properties that raise
    :class:`~shearnet.errors.NotComputedError` before ``compute`` was called.
    """

    @abstractmethod
    def compute(self, frame: Any) -> "GraphAnalyzer":
        """Analyse ``frame`` and return ``self``."""
