"""The Lees–Edwards sheared periodic cell as a :class:`~shearnet.interfaces.Boundary`."""
from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..interfaces import Boundary
from ..boundary.lees_edwards import wrap_positions


class LeesEdwards(Boundary):
    """Simple shear at the rate set by the flow control; dδ_LE/dt = γ̇ L_z (spec §2.3).

    Subclasses (e.g. oscillatory shear) override :meth:`shear_rate`.
    """

    name = "lees_edwards"
    param_names: ClassVar[tuple[str, ...]] = ()

    def __init__(self) -> None:
        self.box = np.ones(3)
        self.strain = 0.0
        self.offset = 0.0

    def setup(self, box: np.ndarray, strain: float = 0.0, offset: float = 0.0) -> None:
        self.box = np.asarray(box, dtype=float).copy()
        self.strain = float(strain)
        self.offset = float(offset) % self.box[0]

    def shear_rate(self, time: float) -> float:
        return 1.0

    def advance(self, time: float, dt: float, rate: float) -> None:
        self.strain += rate * dt
        self.offset = (self.offset + rate * self.box[2] * dt) % self.box[0]

    def wrap(self, pos: np.ndarray, vel: np.ndarray | None = None, rate: float = 0.0) -> None:
        wrap_positions(pos, self.box, self.offset, vel if vel is not None else np.zeros((0, 3)), rate)
