"""The Lees–Edwards sheared periodic cell as a :class:`~shearnet.interfaces.Boundary`."""
from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..boundary.lees_edwards import wrap_positions
from ..interfaces import Boundary

if TYPE_CHECKING:  # pragma: no cover
    from ..engine.state import State

_NO_VELOCITY = np.zeros((0, 3))


class LeesEdwards(Boundary):
    """Simple shear at the rate set by the flow control; dγ/dt = γ̇, dδ_LE/dt = γ̇ L_z with
    δ_LE kept in [0, L_x) (spec §2.3).

    Subclasses (e.g. oscillatory shear) override :meth:`shear_rate`.
    """

    name = "lees_edwards"
    param_names: ClassVar[tuple[str, ...]] = ()

    def setup(self, state: "State") -> None:
        state.offset = float(state.offset) % state.box[0]

    def shear_rate(self, time: float) -> float:
        return 1.0

    def advance(self, state: "State", dt: float, rate: float) -> None:
        state.strain += rate * dt
        state.offset = (state.offset + rate * state.box[2] * dt) % state.box[0]

    def wrap(self, state: "State", pos: np.ndarray) -> None:
        wrap_positions(pos, state.box, state.offset, _NO_VELOCITY, 0.0)
