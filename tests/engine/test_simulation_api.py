"""The Simulation's public API: run semantics (advance by a strain, or until a total strain),
the contact stiffness setter and its checkpoint, the overridable parts of a contact model
(normal law, tangential law, friction bound) and the State as the one owner of the cell."""
from __future__ import annotations

import math

import numpy as np
import pytest

from shearnet.engine import Periodic
from shearnet.errors import ConfigError
from shearnet.interfaces import FrictionBound
from shearnet.models.contact import CoulombContact, CriticalLoadContact
from shearnet.units import Units

#: a scene with a few sticking and sliding contacts by strain 0.04 (N = 60, φ = 0.62, γ̇ = 0.1 cl)
DENSE = {"n": 60, "phi": 0.62, "units": Units("cl", 0.1)}


class Clock:
    def __init__(self) -> None:
        self.strains: list[float] = []

    def write(self, sim, smp) -> None:
        self.strains.append(smp.strain)


def test_run_advances_by_the_strain_and_until_runs_to_a_total(simulation_factory):
    once = simulation_factory()
    once.add_writer(Clock(), 0.01)
    once.run(0.02)
    twice = simulation_factory()
    clock = Clock()
    twice.add_writer(clock, 0.01)
    twice.run(0.01)
    assert twice.state.strain == pytest.approx(0.01, abs=1e-12)
    twice.run(0.01)  # a second call shears 0.01 more (HOOMD-blue's run(steps) runs more steps)
    assert twice.state.strain == pytest.approx(0.02, abs=1e-12)
    assert twice.steps == once.steps and twice.state.pos.tobytes() == once.state.pos.tobytes()
    assert clock.strains == pytest.approx([0.0, 0.01, 0.02], abs=1e-12)
    steps = twice.steps
    twice.run(until=0.02)  # already there: nothing to do
    assert twice.steps == steps
    twice.run(until=0.025)
    assert twice.state.strain == pytest.approx(0.025, abs=1e-12) and twice.steps > steps


@pytest.mark.parametrize("args,kw,words", [((), {}, "exactly one"), ((0.01,), {"until": 0.02}, "exactly one"),
                                           ((-0.01,), {}, ">= 0"), ((math.nan,), {}, ">= 0"),
                                           ((), {"until": math.inf}, "until=")])
def test_run_refuses_bad_arguments_in_one_line(simulation_factory, args, kw, words):
    sim = simulation_factory()
    with pytest.raises(ConfigError, match=words):
        sim.run(*args, **kw)


def test_trigger_objects_and_periods_are_one_thing(simulation_factory):
    a, b = Clock(), Clock()
    sim = simulation_factory()
    sim.add_writer(a, 0.004, phase=0.002)
    sim.add_writer(b, Periodic(0.004, 0.002))
    sim.run(0.01)
    assert a.strains == b.strains == pytest.approx([0.002, 0.006, 0.01], abs=1e-12)


def test_the_state_owns_the_cell(simulation_factory):
    """Box, strain and Lees–Edwards offset live in the State only; at constant rate the offset
    is γ L_z folded into [0, L_x) (spec §2.3)."""
    sim = simulation_factory()
    assert not any(hasattr(sim.boundary, k) for k in ("box", "strain", "offset"))
    sim.run(0.05)
    st = sim.state
    assert st.offset == pytest.approx((st.strain * st.box[2]) % st.box[0], abs=1e-12)


def _contacts(sim):
    return np.flatnonzero(sim.pairs.state > 0)


def test_stiffness_setter_changes_the_force_and_the_dashpot(simulation_factory):
    c = CriticalLoadContact(mu=1.0, kn="2000cl", kt="1000cl", contact_relaxation_time=1e-3)
    sim = simulation_factory(**DENSE, contact=c)
    sim.run(0.04)
    k = _contacts(sim)
    assert len(k) > 3
    fn0, kn0, cn0 = sim.pairs.fn[k].copy(), c.kn_i, c.cn
    c.set_stiffness(kn=3 * kn0)
    c.update(sim.state, sim.pairs, 0.0)  # same geometry: the linear law triples f_n
    np.testing.assert_allclose(sim.pairs.fn[k], 3 * fn0, rtol=1e-14)
    assert c.cn == pytest.approx(3 * cn0, rel=1e-14)  # c_n = 4 k_n τ follows
    with pytest.raises(ConfigError, match="kn must be a positive"):
        c.set_stiffness(kn=-1.0)


def test_checkpoint_carries_the_current_stiffness(simulation_factory):
    def fresh():
        return CriticalLoadContact(mu=1.0, kn="2000cl", kt="1000cl", contact_relaxation_time=1e-3)

    straight = simulation_factory(**DENSE, contact=fresh())
    straight.add_writer(Clock(), 0.01)
    straight.run(0.01)
    straight.contact.set_stiffness(kn=1.5 * straight.contact.kn_i, kt=0.5 * straight.contact.kt_i)
    arrays, scalars = straight.checkpoint_state()
    assert (scalars["contact.kn"], scalars["contact.kt"]) == (straight.contact.kn_i, straight.contact.kt_i)
    resumed = simulation_factory(**DENSE, contact=fresh())
    resumed.add_writer(Clock(), 0.01)
    resumed.restore_state(arrays, scalars)
    assert (resumed.contact.kn_i, resumed.contact.kt_i, resumed.contact.cn) == (
        straight.contact.kn_i, straight.contact.kt_i, straight.contact.cn)
    straight.run(0.01)
    resumed.run(0.01)
    assert resumed.state.pos.tobytes() == straight.state.pos.tobytes()


class Hertz(CoulombContact):
    """Hertzian normal force on Coulomb friction: the documented few-line subclass."""

    name = "hertz"

    def normal_force(self, state, pairs):
        abar = 0.5 * (state.radius[pairs.i] + state.radius[pairs.j])
        return self.kn_i * abar**2 * np.maximum(-pairs.xi, 0.0) ** 1.5


def _tangential(sim, k):
    abar = 0.5 * (sim.state.radius[sim.pairs.i[k]] + sim.state.radius[sim.pairs.j[k]])
    return sim.contact.kt_i * abar * np.linalg.norm(sim.pairs.xt[k], axis=1), abar


def test_a_hertzian_normal_law_reaches_the_coulomb_bound(simulation_factory):
    """The normal law of the subclass is the f_n of the friction bound: sliding contacts carry
    |F_t| = μ_d f_n^Hertz, sticking ones at most μ_s f_n^Hertz (spec §5.3)."""
    c = Hertz(mu=0.1, mu_dynamic=0.05, kn="20000cl", kt="1000cl")
    sim = simulation_factory(**DENSE, contact=c)
    sim.run(0.04)
    pl = sim.pairs
    k = _contacts(sim)
    abar = 0.5 * (sim.state.radius[pl.i[k]] + sim.state.radius[pl.j[k]])
    hertz = c.kn_i * abar**2 * (-pl.xi[k]) ** 1.5
    np.testing.assert_allclose(pl.fn[k], hertz, rtol=1e-14)
    ft, _ = _tangential(sim, k)
    slide, stick = pl.state[k] == 3, pl.state[k] == 2
    assert slide.any() and stick.any(), np.bincount(pl.state[k])
    np.testing.assert_allclose(ft[slide], 0.05 * hertz[slide], rtol=1e-12)
    assert (ft[stick] <= 0.1 * hertz[stick] * (1 + 1e-12)).all()
    # and the force on i is −f_n n + F_t with the Hertzian f_n
    f = c.forces(sim.state, pl).force[k]
    np.testing.assert_allclose(-np.einsum("ij,ij->i", f, pl.n[k]), hertz, rtol=1e-10)


class ConstantBound(CoulombContact):
    """A bound of one's own (not in LF_DEM's set): |F_t| ≤ 0.02 whatever the load."""

    name = "constant_bound"

    def friction_bound(self, state, pairs, fn):
        return FrictionBound.from_limit(np.full(len(pairs), 0.02))


class StiffTangent(CoulombContact):
    """A tangential law of one's own: k_t ∝ ā² instead of ā."""

    name = "stiff_tangent"

    def tangential_stiffness(self, state, pairs):
        abar = 0.5 * (state.radius[pairs.i] + state.radius[pairs.j])
        return self.kt_i * abar**2


def test_own_bound_and_own_tangential_law(simulation_factory):
    c = ConstantBound(mu=0.1, kn="2000cl", kt="1000cl")
    sim = simulation_factory(**DENSE, contact=c)
    sim.run(0.04)
    k = _contacts(sim)
    ft, _ = _tangential(sim, k)
    slide = sim.pairs.state[k] == 3
    assert slide.any()
    np.testing.assert_allclose(ft[slide], 0.02, rtol=1e-12)
    assert (ft <= 0.02 * (1 + 1e-12)).all()

    t = StiffTangent(mu=0.1, mu_dynamic=0.05, kn="2000cl", kt="1000cl")
    sim = simulation_factory(**DENSE, contact=t)
    sim.run(0.04)
    pl = sim.pairs
    k = np.flatnonzero(pl.state >= 2)
    assert len(k)
    abar = 0.5 * (sim.state.radius[pl.i[k]] + sim.state.radius[pl.j[k]])
    ft_vec = t.forces(sim.state, pl).force[k]
    ft_vec = ft_vec - np.einsum("ij,ij->i", ft_vec, pl.n[k])[:, None] * pl.n[k]
    np.testing.assert_allclose(ft_vec, t.kt_i * abar[:, None] ** 2 * pl.xt[k], rtol=1e-10, atol=1e-14)
    slide = pl.state[k] == 3
    assert slide.any()
    np.testing.assert_allclose(np.linalg.norm(ft_vec[slide], axis=1), 0.05 * pl.fn[k][slide], rtol=1e-10)
