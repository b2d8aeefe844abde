"""The abstract interfaces every pluggable part of shearnet implements.

One module, four contracts (plus the linear solver):

* :class:`ForceModel`   – pair forces that are not hydrodynamic (contact springs and
  friction, repulsion, cohesion, ...). Physics spec §5–§6.
* :class:`Integrator`   – advances the state by one time step (spec §7).
* :class:`Boundary`     – the periodic cell and its imposed deformation (spec §2).
* :class:`GraphAnalyzer` – measures on the frictional contact network of a frame
  (paper §III–IV).
* :class:`LinearSolver` – solves the resistance system ``R u = F`` (spec §4.8).

Implementations register themselves through the pluggy hooks of
:mod:`shearnet.plugins` and are chosen by name from the configuration, or passed as
instances to :class:`shearnet.engine.Simulation` directly (subclassing in user code).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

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

    def params(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.param_names}

    @classmethod
    def from_params(cls, params: dict[str, Any]):
        unknown = set(params) - set(cls.param_names)
        if unknown:
            from .errors import ConfigError, suggest

            key = sorted(unknown)[0]
            raise ConfigError(
                f"unknown parameter {key!r} for {cls.kind_label()} {cls.name!r}"
                + suggest(key, cls.param_names)
            )
        return cls(**params)

    @classmethod
    def kind_label(cls) -> str:
        return cls.__mro__[1].__name__ if len(cls.__mro__) > 1 else cls.__name__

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


class ForceModel(Configurable, ABC):
    """A non-hydrodynamic pair interaction (spec §5–§6).

    The engine calls :meth:`update` after every move with the current pair geometry
    (and, for history-dependent laws, the slip velocities of the step) and
    :meth:`forces` whenever it builds the right-hand side. ``group`` names the stress
    group the model's forces and their velocity response are booked under
    (LF_DEM's ``contact`` / ``repulsion``).
    """

    group: ClassVar[str] = "contact"
    #: quantities this model needs the engine to compute; the engine skips the rest.
    #: Known: "contacts" (ξ ≤ 0 detection), "tangential" (slip velocities and ξ_t
    #: history), "rolling" (rolling stretch), "dashpot" (contact dashpots in R).
    needs: ClassVar[frozenset[str]] = frozenset()

    def bind(self, sim: "Simulation") -> None:  # noqa: B027 - optional hook
        """Called once when attached: convert inputs to internal units, check compatibility."""

    @abstractmethod
    def forces(self, state: "State", pairs: "PairList") -> PairForces:
        """Forces and torques on the active pairs for the current state."""

    def update(self, state: "State", pairs: "PairList", dt: float) -> None:  # noqa: B027
        """Advance the model's own history (e.g. friction law) after a move."""


class Boundary(Configurable, ABC):
    """The periodic cell and its imposed deformation (spec §2).

    Holds the box, the cumulative strain and the Lees–Edwards offset. Kernels consume
    ``(box, offset)`` as plain arrays, so a boundary plugin changes how they evolve, not
    how pair geometry is computed.
    """

    box: np.ndarray
    strain: float
    offset: float

    @abstractmethod
    def shear_rate(self, time: float) -> float:
        """Imposed shear rate (internal units) at ``time``."""

    @abstractmethod
    def advance(self, time: float, dt: float, rate: float) -> None:
        """Advance strain and offset over a step of length ``dt`` at shear rate ``rate``."""

    @abstractmethod
    def wrap(self, pos: np.ndarray, vel: np.ndarray | None = None) -> None:
        """Fold positions (in place) into the primary cell, adjusting total velocities."""


class Integrator(Configurable, ABC):
    """Advances a :class:`~shearnet.engine.Simulation` by one time step (spec §7)."""

    @abstractmethod
    def step(self, sim: "Simulation", strain_cap: float) -> float:
        """Take one step that advances the strain by at most ``strain_cap`` (landing exactly on
        it when the step would overshoot); return the time step taken."""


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


@dataclass
class Needs:
    """What a configured scene needs computed; the engine skips everything else."""

    tangential: bool = False
    rolling: bool = False
    lubrication: str = "tangential"
    stress_every_step: bool = False
    extra: set[str] = field(default_factory=set)
