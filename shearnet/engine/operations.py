"""Operations attached to a :class:`~shearnet.engine.simulation.Simulation`, each on a trigger
(HOOMD-blue's ``sim.operations``): writers, analysers and checkpoint callbacks.

* writer:      an object with ``write(sim, sample)``;
* analyser:    an object with ``on_frame(sim, sample)``; nothing graph-related is computed
  unless one is attached;
* checkpoint:  a callable ``callback(sim)``, called after the writers of that instant.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .triggers import Trigger


@dataclass(frozen=True)
class Operation:
    """One attached object and the trigger it acts on."""

    trigger: Trigger
    action: Any


class Operations:
    """The operations of one simulation, grouped by what the run loop calls on them."""

    def __init__(self) -> None:
        self.writers: list[Operation] = []
        self.analyzers: list[Operation] = []
        self.checkpointers: list[Operation] = []

    def all(self) -> list[Operation]:
        return [*self.writers, *self.analyzers, *self.checkpointers]

    def next_instant(self, strain: float, end: float) -> float:
        """The next instant any operation acts at, or ``end`` if that comes first."""
        return min([end] + [op.trigger.next_after(strain) for op in self.all()])

    @staticmethod
    def due(ops: list[Operation], strain: float) -> list[Any]:
        return [op.action for op in ops if op.trigger.fires_at(strain)]

    def checkpoints_due(self, strain: float) -> list[Callable[..., None]]:
        return self.due(self.checkpointers, strain)
