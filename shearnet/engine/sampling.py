"""Stress at a sample instant (spec §8): per-particle stresslets by group and the bulk
stress, viscosity, normal-stress differences and pressure derived from them."""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..hydro import resistance as HR
from ..stress import bulk, derived, solvent, stresslet_gu, stresslet_me, stresslet_xf

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import Simulation

GROUPS = ("contact", "dashpot", "hydro", "repulsion")


@dataclass
class Sample:
    """Bulk quantities at one output instant (internal units; see :func:`measure`)."""

    strain: float
    time: float
    rate: float
    stress: dict[str, np.ndarray]  # group → (6,), plus "total"
    particle_stress: dict[str, np.ndarray] | None  # group → (N, 6), plus "total"
    derived: dict[str, float]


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
    S = {g: np.zeros((N, 6)) for g in sorted(set(GROUPS) | set(comps))}  # fixed order: bit-identical sums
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
    d = derived(bulk_s["total"], st.rate)
    d["pressure_contact"] = -(bulk_s["contact"][0] + bulk_s["contact"][4] + bulk_s["contact"][5]) / 3.0
    for g in GROUPS:
        d[f"viscosity_{g}"] = 6.0 * math.pi * bulk_s[g][2] / st.rate
    sim.timers["stress"] += _time.perf_counter() - t0
    return Sample(st.strain, st.time, st.rate, bulk_s, S if per_particle else None, d)
