"""Health checks of the run (spec §3.4): overlaps beyond the tolerated fraction of a radius,
non-finite positions. Each failure raises one line naming the cause and what to change."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError, InstabilityError
from ..units import parse_quantity

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import Simulation
    from .state import PairList


def overlap_fractions(pairs: "PairList", radius: np.ndarray) -> np.ndarray:
    """Overlap of every pair as a fraction of its smaller radius (negative: a gap)."""
    h = pairs.r - radius[pairs.i] - radius[pairs.j]
    return -h / np.minimum(radius[pairs.i], radius[pairs.j])


def max_overlap_fraction(pairs: "PairList", radius: np.ndarray) -> float:
    """Largest overlap as a fraction of the smaller radius of the pair (0 without pairs)."""
    if not len(pairs):
        return 0.0
    return float(max(0.0, np.max(overlap_fractions(pairs, radius))))


def check_initial(sim: "Simulation") -> None:
    """The starting configuration must not overlap beyond ``sim.max_overlap``."""
    pl, rad = sim.pairs, sim.state.radius
    ov = max_overlap_fraction(pl, rad)
    if ov > sim.max_overlap:
        k = int(np.argmax(overlap_fractions(pl, rad)))
        raise ConfigError(
            f"the initial configuration overlaps: particles {pl.i[k]} and {pl.j[k]} overlap by {100 * ov:.1f} % "
            f"of a radius (limit {100 * sim.max_overlap:.0f} %, [run] max_overlap); relax the configuration "
            "first (e.g. generate it with shearnet's packer) or raise max_overlap"
        )


def check_step(sim: "Simulation") -> None:
    """After every step: finite positions, overlaps within ``sim.max_overlap``."""
    st = sim.state
    if not np.isfinite(st.pos).all():
        raise InstabilityError(f"non-finite positions at strain {st.strain:.6g}: the time step is too large "
                               "for the contact stiffness; decrease disp_max (or dt with fixed_dt)")
    ov = max_overlap_fraction(sim.pairs, st.radius)
    if ov > sim.max_overlap:
        raise InstabilityError(
            f"overlap {100 * ov:.1f} % of a radius exceeds the {100 * sim.max_overlap:.0f} % limit at strain "
            f"{st.strain:.4g}: increase kn or decrease disp_max — {stiffer_kn(sim, ov)}, or a smaller "
            f"[integrator] disp_max, or accept it with [run] max_overlap = {math.ceil(100 * ov) / 100:g}"
        )


def stiffer_kn(sim: "Simulation", overlap: float) -> str:
    """An estimate of the ``[contact] kn`` that would keep ``overlap`` under the limit if the forces
    stayed the same (δ ∝ 1/kn), with a 50 % margin, in the units the user wrote it in. An
    estimate only: stiffer contacts change the dynamics."""
    kn = getattr(sim.contact, "kn", None)
    factor = 1.5 * overlap / sim.max_overlap
    if kn == "auto":  # the stiffening lagged: start it stiffer
        reached = sim.contact.kn_i * sim.units.force_factor
        return (f"[contact] kn_min ≈ {reached * factor:.3g} (kn = \"auto\" starts at kn_min and had reached "
                f"{reached:.3g} here, run force units)")
    try:
        value, suffix = parse_quantity(kn, "kn")
    except ConfigError:  # a contact model without a plain kn parameter
        return f"stiffer contacts ([contact] kn about {factor:.2g}× larger)"
    return f"[contact] kn ≈ \"{value * factor:.3g}{suffix or ''}\" (now {kn!r}; at equal forces overlaps scale as 1/kn)"
