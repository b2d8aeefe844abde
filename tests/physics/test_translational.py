"""The translational 3N system (hydro/resistance.py): when rotations decouple — frictionless
contacts, normal lubrication, no torques — the engine solves R_UU u = F_U only and sets ω = 0.
It must be the same physics as the full 6N solve, and it must be used exactly when valid."""
import numpy as np
import pytest

from shearnet.models.contact import CoulombContact, FrictionlessContact
from shearnet.models.repulsion import Repulsion
from shearnet.hydro import resistance as HR
from shearnet.hydro.solver import CGSolver, DenseSolver, DirectSolver, to_csr
from shearnet.engine import HydroParams
from shearnet.units import Units


@pytest.fixture(scope="module")
def scene(simulation_factory):
    """``scene(contact=None, lubrication="normal", **kw)``: an initialised N = 80, φ = 0.58
    scene at 1 cl, frictionless (kn = 1000 cl) with normal lubrication unless told."""
    def make(contact=None, lubrication="normal", **kw):
        sim = simulation_factory(80, 0.58, 2, contact=contact or FrictionlessContact(kn="1000cl"),
                                 hydro=HydroParams(lubrication=lubrication), units=Units("cl", 1.0), **kw)
        sim.initialize()
        return sim

    return make


@pytest.fixture(scope="module")
def sheared(scene):
    """Sheared into contact so that dashpots, springs and lubrication all enter."""
    sim = scene()
    sim.run(0.1)
    assert (sim.pairs.state > 0).sum() > 30 and (sim.hydrosystem.kind == HR.KIND_LUB).sum() > 200
    return sim


def test_translational_block_is_the_uu_corner_of_the_full_matrix(sheared):
    sim = sheared
    kind, d6, o6 = sim.hydrosystem.assemble()
    _, d3, o3 = sim.hydrosystem.assemble(kind, translational=True)
    pl = sim.pairs
    A6 = to_csr(d6, o6, pl.i, pl.j, kind).toarray()
    A3 = to_csr(d3, o3, pl.i, pl.j, kind).toarray()
    n = sim.state.n
    u = np.add.outer(6 * np.arange(n), np.arange(3)).ravel()
    w = np.add.outer(6 * np.arange(n), np.arange(3, 6)).ravel()
    np.testing.assert_array_equal(A6[np.ix_(u, u)], A3)
    # rotations decouple: no U–Ω coupling, Ω–Ω is Stokes drag only (8πa³ / 6πa units: 4a³/3)
    assert not A6[np.ix_(u, w)].any()
    np.testing.assert_array_equal(A6[np.ix_(w, w)], np.diag(np.repeat((4 / 3) * sim.state.radius**3, 3)))
    assert np.linalg.eigvalsh(A3).min() > 0


def test_3x3_solvers_agree_with_dense(sheared):
    sim = sheared
    kind = sim.hydrosystem.pair_kinds()
    _, d3, o3 = sim.hydrosystem.assemble(kind, translational=True)
    rhs = np.ascontiguousarray(sum(sim.hydrosystem.rhs(kind).values())[:, :3])
    pl = sim.pairs
    x_d = DenseSolver().solve_blocks(d3, o3, pl.i, pl.j, kind, rhs)
    A3 = to_csr(d3, o3, pl.i, pl.j, kind).toarray()
    np.testing.assert_allclose(A3 @ x_d.ravel(), rhs.ravel(), atol=1e-10 * np.abs(rhs).max())
    for solver in (CGSolver(rtol=1e-12), DirectSolver()):
        x = solver.solve_blocks(d3, o3, pl.i, pl.j, kind, rhs)
        np.testing.assert_allclose(x, x_d, atol=1e-9 * np.abs(x_d).max())
    np.testing.assert_allclose(HR.matvec(d3, o3, pl.i, pl.j, kind, x_d), rhs, atol=1e-10 * np.abs(rhs).max())


def test_reduced_run_matches_full_run(scene):
    """Same trajectory and stress with the 3N solve as with the 6N solve (CG tolerance)."""
    red = scene()
    full = scene()
    full.translational = False
    assert red.translational
    red.run(0.12)
    full.run(0.12)
    assert (red.pairs.state > 0).sum() > 30
    assert red.steps == full.steps
    np.testing.assert_allclose(red.state.pos, full.state.pos, atol=1e-9)
    s_red, s_full = red.sample(), full.sample()
    for g in ("total", "hydro", "contact"):
        np.testing.assert_allclose(s_red.stress[g], s_full.stress[g], rtol=1e-6, atol=1e-9 * abs(s_full.stress["total"][2]))
    assert not red.velocities()[:, 3:].any()  # ω = 0 exactly
    assert np.abs(full.velocities()[:, 3:]).max() < 1e-12 * np.abs(full.velocities()[:, :3]).max() + 1e-300


@pytest.mark.parametrize("case", ["tangential_lubrication", "friction", "torque"])
def test_full_system_whenever_rotations_couple(scene, case):
    if case == "tangential_lubrication":
        sim = scene(lubrication="tangential")
    elif case == "friction":
        sim = scene(contact=CoulombContact(kn="2000cl", kt="1000cl", mu=1.0))
    else:
        sim = scene()
    if case != "torque":
        assert not sim.translational
        return
    # a force model with torques: the reduction is valid for the matrix, not for this RHS
    assert sim.translational
    sim.run(0.02)
    kind = sim.hydrosystem.pair_kinds()
    rhs = sim.hydrosystem.rhs(kind)
    rhs["contact"][0, 3] = 1.0  # a torque on particle 0
    sim.hydrosystem.rhs = lambda kind, rows=None, _r=rhs: _r
    sim.hydrosystem.invalidate()
    vel = sim.velocities()
    assert abs(vel[0, 3]) > 0  # solved in the full system: the torque turns the particle


def test_repulsion_keeps_the_reduction(scene):
    sim = scene(forces=[Repulsion(amplitude="0.5cl", length=0.05)])
    assert sim.translational
    sim.run(0.02)
    full = scene(forces=[Repulsion(amplitude="0.5cl", length=0.05)])
    full.translational = False
    full.run(0.02)
    np.testing.assert_allclose(sim.state.pos, full.state.pos, atol=1e-9)


def test_solver_without_3x3_support_gets_the_full_system(scene):
    calls = []

    class SixOnly(CGSolver):
        block_sizes = (6,)

        def solve_blocks(self, diag, offd, pi, pj, kind, rhs, x0=None):
            calls.append(diag.shape[1])
            return super().solve_blocks(diag, offd, pi, pj, kind, rhs, x0)

    sim = scene(solver=SixOnly())
    assert not sim.translational
    sim.run(0.01)
    assert calls and set(calls) == {6}
