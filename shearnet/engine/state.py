"""Dynamical state: particles, cell and the interacting pairs with their history (spec §2.1)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..boundary.lees_edwards import pair_separations
from ..errors import InstabilityError

PAIR_ARRAYS = ("i", "j", "d", "sz", "r", "n", "xi", "state", "xt", "xt_old", "xr", "xr_old", "fn", "vslip", "active")


@dataclass
class State:
    """Particle state. Positions live in the primary cell ``[0, L)³``."""

    pos: np.ndarray  # (N, 3)
    radius: np.ndarray  # (N,)
    box: np.ndarray  # (3,)
    #: the run clock: the strain (steady), the accumulated strain (reversal, schedule) or the
    #: cycles (oscillatory) that triggers and the run length are measured on (engine/protocols.py)
    strain: float = 0.0
    time: float = 0.0
    offset: float = 0.0  # Lees–Edwards offset δ_LE in [0, Lx)
    rate: float = 1.0  # internal shear rate
    dt: float = 1e-4
    #: the signed Lees–Edwards strain γ = ∫γ̇ dt (equal to ``strain`` under steady shear)
    shear_strain: float = 0.0

    @property
    def n(self) -> int:
        return self.pos.shape[0]

    @property
    def volume(self) -> float:
        return float(np.prod(self.box))

    @property
    def phi(self) -> float:
        return float((4.0 / 3.0) * np.pi * np.sum(self.radius**3) / self.volume)


@dataclass
class PairList:
    """Interaction objects (spec §3.2): every pair with r < r_c, sorted by (i, j), i < j.

    ``d`` is the minimum-image separation x_j − x_i, ``sz`` its z image flag, ``n = d/r``,
    ``xi`` the reduced gap; ``state`` the contact state (0–3), ``xt`` the tangential
    stretch (and ``xt_old`` its value at the start of the step), ``fn`` the spring normal
    force, ``vslip`` the last slip speed, ``active`` whether the pair has been updated
    since it was created.
    """

    i: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    j: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    d: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    sz: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    r: np.ndarray = field(default_factory=lambda: np.zeros(0))
    n: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    xi: np.ndarray = field(default_factory=lambda: np.zeros(0))
    state: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    xt: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    xt_old: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    xr: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # rolling stretch (spec §5.5)
    xr_old: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    fn: np.ndarray = field(default_factory=lambda: np.zeros(0))
    vslip: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: False for pairs found by the last search and not yet updated: LF_DEM creates an
    #: interaction inert (no lubrication, no contact) until its first update (checked
    #: against the LF_DEM regression run, see docs/physics.md)
    active: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    def __len__(self) -> int:
        return int(self.i.shape[0])

    def update_geometry(self, st: State) -> None:
        """Recompute d, s_z, r, n, ξ of the existing pairs at the current positions."""
        self.d, self.sz = pair_separations(st.pos, self.i, self.j, st.box, st.offset)
        self.r = np.sqrt(np.einsum("ij,ij->i", self.d, self.d))
        if len(self.r) and not self.r.min() > 0.0:
            k = int(np.argmin(np.where(np.isfinite(self.r), self.r, -1.0)))
            raise InstabilityError(
                f"particles {self.i[k]} and {self.j[k]} coincide (centre distance {self.r[k]:.3g}) at strain "
                f"{st.strain:.4g}: the contact normal is undefined; separate them in the configuration "
                "(or increase kn if they were pushed together)"
            )
        self.n = self.d / self.r[:, None]
        self.xi = self.r / (0.5 * (st.radius[self.i] + st.radius[self.j])) - 2.0

    def merge(self, new_i: np.ndarray, new_j: np.ndarray, n_particles: int) -> np.ndarray:
        """Replace the pair set by (new_i, new_j), carrying the history of pairs kept.

        Returns the indices (into the new list) of the pairs that are new.
        """
        if len(new_i) == len(self.i) and np.array_equal(new_i, self.i) and np.array_equal(new_j, self.j):
            return np.zeros(0, dtype=np.int64)  # the usual case: nothing appeared or vanished
        old_key = self.i.astype(np.int64) * n_particles + self.j
        new_key = new_i.astype(np.int64) * n_particles + new_j
        pos = np.searchsorted(old_key, new_key)
        pos_c = np.minimum(pos, max(len(old_key) - 1, 0))
        found = (len(old_key) > 0) & (old_key[pos_c] == new_key) if len(old_key) else np.zeros(len(new_key), bool)
        src = pos_c[found]
        m = len(new_key)
        out = PairList(i=new_i.astype(np.int32), j=new_j.astype(np.int32))
        for name in PAIR_ARRAYS[2:]:
            old = getattr(self, name)
            arr = np.zeros((m,) + old.shape[1:], dtype=old.dtype)
            arr[found] = old[src]
            setattr(out, name, arr)
        self.__dict__.update(out.__dict__)
        return np.flatnonzero(~found)

    def select(self, mask: np.ndarray) -> "PairList":
        return PairList(**{k: getattr(self, k)[mask] for k in PAIR_ARRAYS})

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in PAIR_ARRAYS}
