"""Varying μ (issue 4, "What it must show" item 2).

Scene: N = 100 bidisperse spheres (a, 1.4a), φ = 0.56, seed 1, critical-load model with
kn = 10⁴ F_CL, kt = kn/2 (a fixed stiffness in critical-load units, so the stiffness
relative to the hydrodynamic force changes with the rate, as for real particles), dashpots
from the lubrication at contact. μ = 0 is the frictionless model (the critical load only
switches friction on, so CLM with μ = 0 is the frictionless law). Viscosity: mean of the
samples (every 0.01 strain) in the window [0.2, 0.3] of strain from rest.

Default (two rates, 0.01 and 0.2 F_CL/(6πηa²), strain 0.3): ~1 min. The full sweep over
five rates to strain 0.5 is marked slow.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from shearnet.models.contact import CoulombContact, CriticalLoadContact, FrictionlessContact
from shearnet.units import Units

KN, KT = "10000cl", "5000cl"


def contact(mu: float):
    if mu == 0:
        return FrictionlessContact(kn=KN, contact_relaxation_time=-1)
    return CriticalLoadContact(mu=mu, kn=KN, kt=KT, contact_relaxation_time=-1)


def viscosity(make, mu: float, rate: float, strain: float = 0.3, window: tuple[float, float] = (0.2, 0.3),
              n: int = 100, check=None) -> float:
    sim = make(n=n, phi=0.56, seed=1, contact=contact(mu), units=Units("cl", rate))
    eta: list[tuple[float, float]] = []

    class Recorder:
        def write(self, sim, smp):
            eta.append((smp.strain, smp.derived["viscosity"]))

    sim.add_writer(Recorder(), 0.01)
    sim.run(strain, progress=check)
    e = np.array(eta)
    sel = (e[:, 0] >= window[0] - 1e-9) & (e[:, 0] <= window[1] + 1e-9)
    return float(e[sel, 1].mean())


@pytest.fixture(scope="module")
def two_rates(simulation_factory):
    return {(mu, r): viscosity(simulation_factory, mu, r) for mu in (0.0, 1.0) for r in (0.01, 0.2)}


def test_frictionless_shows_no_discontinuous_thickening(two_rates):
    lo, hi = two_rates[(0.0, 0.01)], two_rates[(0.0, 0.2)]
    print(f"mu=0: eta(0.01cl) = {lo:.1f}, eta(0.2cl) = {hi:.1f}")
    assert max(lo, hi) / min(lo, hi) < 2.0


def test_frictional_critical_load_thickens_by_more_than_five(two_rates):
    lo, hi = two_rates[(1.0, 0.01)], two_rates[(1.0, 0.2)]
    print(f"mu=1: eta(0.01cl) = {lo:.1f}, eta(0.2cl) = {hi:.1f}")
    assert hi / lo > 5.0
    # below the critical load the frictional model is the frictionless one
    assert lo == pytest.approx(two_rates[(0.0, 0.01)], rel=0.2)


@pytest.mark.slow
def test_rate_sweep_mu0_flat_mu1_jumps(simulation_factory):
    rates = (0.01, 0.02, 0.05, 0.1, 0.2)
    eta0 = [viscosity(simulation_factory, 0.0, r, strain=0.5, window=(0.3, 0.5)) for r in rates]
    eta1 = [viscosity(simulation_factory, 1.0, r, strain=0.5, window=(0.3, 0.5)) for r in rates]
    print("rates", rates, "\nmu=0", np.round(eta0, 1), "\nmu=1", np.round(eta1, 1))
    assert max(eta0) / min(eta0) < 2.0
    assert max(eta1) / min(eta1) > 5.0
    assert eta1[-1] > 5.0 * eta1[0]


@pytest.mark.parametrize("model", ["critical_load", "coulomb"])
def test_mu_infinity_gives_no_sliding_contacts(model, simulation_factory):
    """μ = ∞ (CLM and Coulomb): contacts stick (state 2) or are below F_CL, never slide (state 3)."""
    c = (CriticalLoadContact(mu=math.inf, kn=KN, kt=KT, contact_relaxation_time=-1) if model == "critical_load"
         else CoulombContact(mu=math.inf, kn=KN, kt=KT, contact_relaxation_time=-1))
    sim = simulation_factory(n=60, phi=0.56, seed=1, contact=c, units=Units("cl", 0.2))
    seen = {"sticking": 0, "sliding": 0}

    def check(sim):
        st = sim.pairs.state
        seen["sticking"] += int(np.count_nonzero(st == 2))
        seen["sliding"] += int(np.count_nonzero(st == 3))

    sim.run(0.15, progress=check)
    assert seen["sliding"] == 0 and seen["sticking"] > 0, seen


def test_rolling_friction_is_declared_only_when_on():
    """Rolling friction (spec §5.5) is the engine's (``mu_rolling`` of the Coulomb model; its
    physics check, fewer free rotations, is tests/physics/test_engine.py); here: the model
    asks the engine for the rolling stretch only when μ_r > 0."""
    if "mu_rolling" not in CoulombContact.param_names:
        pytest.skip("rolling friction (spec §5.5) is not implemented in the engine")
    assert "rolling" not in CoulombContact(mu=1.0).needs
    assert "rolling" in CoulombContact(mu=1.0, mu_rolling=0.1).needs
