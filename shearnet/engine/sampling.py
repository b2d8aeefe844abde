"""Stress at a sample instant (spec §8): per-particle stresslets by group and the bulk
stress, viscosity, normal-stress differences and pressure derived from them."""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ..hydro import resistance as HR
from ..io.sample import DEFAULT_STRESS_GROUPS
from ..stress import bulk, derived, solvent, stresslet_gu, stresslet_me, stresslet_xf
from ..units import Units

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import Simulation

#: LF_DEM's stress groups, in every sample and run file; force models add their own
GROUPS = DEFAULT_STRESS_GROUPS


@dataclass(frozen=True)
class OutputSample:
    """A sample in the run's output units, as the run file stores it (docs/format.md; spec
    §1.4): stresses in F_X/(6π a²) of the run's force scale X, the shear rate in F_H/F_X
    (γ̇_tilde), time in 1/γ̇_tilde, viscosities and N1, N2 relative (η_r units)."""

    strain: float
    time: float
    shear_rate: float
    #: group → (6,) bulk stress, plus "total" (order xx, xy, xz, yz, yy, zz)
    stress: dict[str, np.ndarray]
    #: group → (N, 6) per-particle stresslets, plus "total" (None when not computed)
    particle_stress: dict[str, np.ndarray] | None
    viscosity: float
    N1: float
    N2: float
    pressure: float
    pressure_contact: float


@dataclass
class Sample:
    """Bulk quantities at one output instant, in internal units (LF_DEM's hydro units:
    γ̇ = 1, time = strain, force F_H); :attr:`output` holds the same in output units."""

    strain: float
    time: float
    rate: float
    stress: dict[str, np.ndarray]  # group → (6,), plus "total"
    particle_stress: dict[str, np.ndarray] | None  # group → (N, 6), plus "total"
    derived: dict[str, float]
    units: Units = field(default_factory=Units)

    @cached_property
    def output(self) -> OutputSample:
        """This sample in the run's output units (what the run file stores)."""
        u, d = self.units, self.derived
        sf = u.stress_factor
        ps = None if self.particle_stress is None else {g: v * sf for g, v in self.particle_stress.items()}
        return OutputSample(
            strain=self.strain, time=self.time / u.force_factor, shear_rate=self.rate * u.force_factor,
            stress={g: v * sf for g, v in self.stress.items()}, particle_stress=ps,
            viscosity=d["viscosity"], N1=d["N1"], N2=d["N2"],
            pressure=d["pressure"] * sf, pressure_contact=d["pressure_contact"] * sf,
        )


def stresslets(sim: "Simulation", comps: dict[str, np.ndarray], vel: np.ndarray, rate: float,
               conservative: bool = True) -> dict[str, np.ndarray]:
    """Per-particle stresslets by group (spec §8.1) for velocity components ``comps``.

    ``conservative`` includes the xF of springs and other force models; the contact
    dashpot xF always uses the total velocity ``vel`` and the flow at ``rate``. Reads the
    pair kinds and pair forces of the last solve (``sim.hydrosystem``).
    """
    st, pl, hp, hs = sim.state, sim.pairs, sim.hydro, sim.hydrosystem
    kind, lub = hs.kind, hs.lub
    rot = hs.rot
    N = st.n
    S = {g: np.zeros((N, 6)) for g in sorted(set(sim.stress_groups) | set(comps))}  # fixed order: bit-identical sums
    for g, v in comps.items():
        stresslet_gu(pl.i, pl.j, pl.n, pl.xi, kind, st.radius, lub, hp.delta, v, rot, S[g])
    if rate != 0.0:
        stresslet_me(pl.i, pl.j, pl.n, pl.xi, kind, st.radius, lub, hp.delta, rate, S["hydro"])
        if hp.einstein_stresslet:
            S["hydro"][:, 2] += (10.0 / 9.0) * st.radius**3 * 0.5 * rate
    if hp.traceless_stresslet:
        for v in S.values():
            tr = (v[:, 0] + v[:, 4] + v[:, 5]) / 3.0
            v[:, 0] -= tr
            v[:, 4] -= tr
            v[:, 5] -= tr
    in_contact = pl.state > 0
    fd = HR.dashpot_forces(pl.i, pl.j, pl.n, pl.d, kind, st.radius, sim.contact.cn, sim.contact.ct, rate, vel)
    for m in sim.models:
        pf = hs.pair_forces[id(m)]
        if m is sim.contact:
            f = pf.force + fd if conservative else fd
        elif conservative:
            f = pf.force
        else:
            continue
        w = pf.stress_weight_i if pf.stress_weight_i is not None else np.full(len(pl), 0.5)
        active = in_contact if m is sim.contact else np.ones(len(pl), bool)
        stresslet_xf(pl.i, pl.j, pl.d, f, w, active, S[m.group])
    return S


def measure(sim: "Simulation", per_particle: bool = True) -> Sample:
    """Stress by group at the current configuration (spec §8), internal units."""
    comps = sim.hydrosystem.velocities(components=True)
    t0 = _time.perf_counter()
    st = sim.state
    S = stresslets(sim, comps, sim.hydrosystem.velocity, st.rate)
    S["total"] = sum(S[g] for g in list(S))
    V = st.volume
    bulk_s = {g: bulk(S[g], V) for g in S}
    sol = solvent(st.rate)
    bulk_s["hydro"] = bulk_s["hydro"] + sol
    bulk_s["total"] = bulk_s["total"] + sol
    # γ̇ = 0 happens (a stress-controlled oscillation starts at σ = 0): the ratios are NaN
    with np.errstate(divide="ignore", invalid="ignore"):
        d = derived(bulk_s["total"], st.rate)
        d["pressure_contact"] = -(bulk_s["contact"][0] + bulk_s["contact"][4] + bulk_s["contact"][5]) / 3.0
        for g in sim.stress_groups:
            d[f"viscosity_{g}"] = 6.0 * math.pi * bulk_s[g][2] / st.rate
    sim.timers["stress"] += _time.perf_counter() - t0
    return Sample(st.strain, st.time, st.rate, bulk_s, S if per_particle else None, d, sim.units)
