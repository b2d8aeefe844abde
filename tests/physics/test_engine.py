"""Engine-level physics checks: Stokes drag, SPD assembly, solver agreement, momentum,
Lees–Edwards consistency, Coulomb bound and critical-load switching (spec §11)."""
import numpy as np
import pytest

from shearnet.boundary.lees_edwards import pair_separations
from shearnet.models.contact import CoulombContact, CriticalLoadContact, FrictionlessContact
from shearnet.models.repulsion import Repulsion
from shearnet.hydro import resistance as HR
from shearnet.hydro.solver import CGSolver, DenseSolver, DirectSolver, to_csr
from shearnet.packing import random_packing
from shearnet.engine import HydroParams, Simulation
from shearnet.units import Units


def _sim(pos, rad, box, contact=None, **kw):
    return Simulation(pos, rad, box, contact=contact or FrictionlessContact(kn="1000h"), **kw)


def test_isolated_spheres_stokes_drag():
    pos = np.array([[2.0, 2.0, 2.0], [10.0, 10.0, 10.0]])
    rad = np.array([1.0, 1.4])
    sim = _sim(pos, rad, [20.0, 20.0, 20.0], hydro=HydroParams(sd_coeff=1.0))
    sim.initialize()
    assert len(sim.pairs) == 0
    kind, diag, offd = sim.hydrosystem.assemble()
    F = np.zeros((2, 6))
    F[0, :3] = [1.0, -2.0, 0.5]
    F[1, 3:] = [0.3, 0.1, -0.2]
    u = sim.solver.solve_blocks(diag, offd, sim.pairs.i, sim.pairs.j, kind, F)
    np.testing.assert_allclose(u[0, :3], F[0, :3] / 1.0, rtol=1e-12)
    np.testing.assert_allclose(u[1, 3:], F[1, 3:] / ((4 / 3) * 1.4**3), rtol=1e-12)
    # force-free spheres move affinely: the non-affine velocity vanishes
    np.testing.assert_allclose(sim.velocities(), 0.0, atol=1e-15)


@pytest.fixture(scope="module")
def dense_packing():
    pk = random_packing(80, 0.55, seed=4)
    return pk.positions, pk.radii, pk.box


def test_assembled_matrix_spd_and_solvers_agree(dense_packing):
    pos, rad, box = dense_packing
    sim = _sim(pos, rad, box)
    sim.initialize()
    kind, diag, offd = sim.hydrosystem.assemble()
    A = to_csr(diag, offd, sim.pairs.i, sim.pairs.j, kind).toarray()
    assert np.abs(A - A.T).max() <= 1e-12 * np.abs(A).max()
    assert np.linalg.eigvalsh(A).min() > 0
    rhs = sim.hydrosystem.rhs(kind)["hydro"]
    x_cg = CGSolver(rtol=1e-12).solve_blocks(diag, offd, sim.pairs.i, sim.pairs.j, kind, rhs)
    x_lu = DirectSolver().solve_blocks(diag, offd, sim.pairs.i, sim.pairs.j, kind, rhs)
    x_d = DenseSolver().solve_blocks(diag, offd, sim.pairs.i, sim.pairs.j, kind, rhs)
    np.testing.assert_allclose(x_cg, x_d, atol=1e-10 * np.abs(x_d).max())
    np.testing.assert_allclose(x_lu, x_d, atol=1e-10 * np.abs(x_d).max())


def test_pair_forces_sum_to_zero(dense_packing):
    pos, rad, box = dense_packing
    sim = _sim(pos * 0.98, rad, box * 0.98, contact=CoulombContact(kn="1000h", kt="500h"),
               forces=[Repulsion(amplitude="2h", length=0.05)], units=Units("h", 1.0))
    sim.initialize()
    assert np.count_nonzero(sim.pairs.state) > 0  # the compression made contacts
    # give the contacts some tangential stretch
    sim.pairs.xt[:] = 0.01 * np.cross(sim.pairs.n, [0.0, 1.0, 0.0])
    sim.pairs.state[sim.pairs.state > 0] = 2
    kind = HR.pair_kinds(sim.pairs.xi, sim.pairs.active, 0.5, 2, True)
    rhs = sim.hydrosystem.rhs(kind)
    for group, F in rhs.items():
        np.testing.assert_allclose(F[:, :3].sum(axis=0), 0.0, atol=1e-10 * max(1.0, np.abs(F).max()), err_msg=group)


def test_lees_edwards_pair_across_boundary_equals_unwrapped():
    box = np.array([10.0, 10.0, 10.0])
    off = 3.7
    # j sits just above the top face, seen from i near the top: store it wrapped at the bottom
    xi_, xj_unwrapped = np.array([4.0, 5.0, 9.2]), np.array([4.5, 5.3, 11.0])
    xj = xj_unwrapped - np.array([off, 0.0, 10.0])  # image below, shifted by -offset
    d, sz = pair_separations(np.array([xi_, xj]), np.array([0]), np.array([1]), box, off)
    np.testing.assert_allclose(d[0], xj_unwrapped - xi_, atol=1e-12)
    assert sz[0] == 1


def test_lattice_shift_leaves_velocities_and_stress_unchanged(dense_packing):
    pos, rad, box = dense_packing
    off = 0.3
    # a configuration consistent with the offset: shear the periodic packing affinely
    pos = pos.copy()
    pos[:, 0] += off * pos[:, 2] / box[2]

    def stress(p):
        s = _sim(p, rad, box, le_offset=off)
        s.initialize()
        return s.sample(per_particle=False).stress["total"], s.velocities()

    s0, v0 = stress(pos)
    shifted = pos + np.array([1.1, -2.7, 3.3])  # arbitrary origin shift, then wrapped by LE rules
    s1, v1 = stress(shifted)
    np.testing.assert_allclose(s1, s0, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(v1, v0, atol=1e-9 * np.abs(v0).max())


#: the dense scene of the contact tests: N = 60 at φ = 0.58 (seed 2), 0.5 cl
SCENE = dict(n=60, phi=0.58, seed=2)


@pytest.mark.parametrize("bound", ["shifted", "plain"])
def test_coulomb_bound_and_critical_load_switching_every_step(simulation_factory, bound):
    sim = simulation_factory(**SCENE, contact=CriticalLoadContact(mu=1.0, kn="2000cl", kt="1000cl", clm_bound=bound))
    c = sim.contact
    seen = {1: 0, 2: 0, 3: 0}
    sim.initialize()
    for _ in range(300):
        sim.integrator.step(sim, 1.0)
        pl = sim.pairs
        st = pl.state
        fn = -c.kn_i * (0.5 * (sim.state.radius[pl.i] + sim.state.radius[pl.j])) ** 2 * pl.xi
        # contact iff xi <= 0
        assert np.array_equal(st > 0, pl.xi <= 0)
        # critical load: frictionless iff f_n < F_CL
        inc = st > 0
        assert np.array_equal(st[inc] == 1, fn[inc] < c.fcl_i)
        # Coulomb bound on every frictional contact
        abar = 0.5 * (sim.state.radius[pl.i] + sim.state.radius[pl.j])
        ft = c.kt_i * abar * np.linalg.norm(pl.xt, axis=1)
        limit = c.mu * ((fn - c.fcl_i) if bound == "shifted" else fn)
        fr = st >= 2
        assert np.all(ft[fr] <= limit[fr] * (1 + 1e-12) + 1e-12)
        # sliding contacts sit exactly on the bound
        sl = st == 3
        np.testing.assert_allclose(ft[sl], limit[sl], rtol=1e-9)
        assert np.all(np.linalg.norm(pl.xt[st <= 1], axis=1) == 0)
        for k in seen:
            seen[k] += int(np.count_nonzero(st == k))
    assert seen[1] > 0 and seen[2] > 0 and seen[3] > 0, seen


def test_frictionless_scene_skips_tangential_work(simulation_factory):
    sim = simulation_factory(**SCENE, contact=FrictionlessContact(kn="2000cl"))
    assert not sim.tangential
    sim.run(0.05)
    assert np.all(sim.pairs.xt == 0) and np.all(sim.pairs.state <= 1)
    assert sim.max_slip == 0.0 and np.all(sim.pairs.vslip == 0)


def test_mu_infinity_never_slides(simulation_factory):
    sim = simulation_factory(**SCENE, contact=CriticalLoadContact(mu=np.inf, kn="2000cl", kt="1000cl"))
    sim.initialize()
    fr = 0
    for _ in range(150):
        sim.integrator.step(sim, 1.0)
        assert not np.any(sim.pairs.state == 3)
        fr += np.count_nonzero(sim.pairs.state == 2)
    assert fr > 0


def test_wrap_tiny_negative_z_stays_in_cell():
    from shearnet.boundary.lees_edwards import wrap_positions

    box = np.array([10.0, 10.0, 10.0])
    pos = np.array([[1.0, 1.0, -1e-308], [1.0, 1.0, -1e-17], [9.999999999999998, 0.0, 10.0]])
    wrap_positions(pos, box, 2.5, np.zeros((0, 3)), 0.0)
    assert np.all(pos >= 0) and np.all(pos < 10.0)


def test_mu_zero_is_frictionless_and_skips_tangential_work(simulation_factory):
    for contact in (CoulombContact(mu=0.0, kn="2000cl"), CriticalLoadContact(mu=0.0, kn="2000cl")):
        sim = simulation_factory(**SCENE, contact=contact)
        assert not sim.tangential
        seen = []

        def check(s):
            seen.append(np.count_nonzero(s.pairs.state))
            assert np.all(s.pairs.state <= 1) and np.all(s.pairs.vslip == 0) and np.all(s.pairs.xt == 0)

        sim.run(0.05, progress=check)
        assert max(seen) > 0


def _rolling_run(make, mu_r):
    sim = make(**SCENE, contact=CoulombContact(mu=1.0, kn="2000cl", kt="1000cl", kr="1000cl", mu_rolling=mu_r))
    sim.initialize()
    spin = []
    for _ in range(200):
        sim.integrator.step(sim, 1.0)
        pl = sim.pairs
        fr = pl.state >= 2
        if mu_r > 0:
            abar = 0.5 * (sim.state.radius[pl.i] + sim.state.radius[pl.j])
            fr_mag = sim.contact.kr_i * abar * np.linalg.norm(pl.xr, axis=1)
            assert np.all(fr_mag[fr] <= mu_r * pl.fn[fr] * (1 + 1e-12) + 1e-12)  # rolling bound
            assert np.all(pl.xr[~fr] == 0)
        w = sim.velocities()[:, 3:]
        rel = np.cross(w[pl.j[fr]] - w[pl.i[fr]], pl.n[fr])
        spin.append(np.linalg.norm(rel, axis=1).mean() if fr.any() else 0.0)
    return np.mean(spin[50:])


def test_rolling_friction_reduces_relative_rolling(simulation_factory):
    free = _rolling_run(simulation_factory, 0.0)
    held = _rolling_run(simulation_factory, 0.5)
    assert held < 0.7 * free, (free, held)


def test_step_rule_takes_slip_of_every_active_contact(simulation_factory):
    """LF_DEM's dt = disp_max / max(v_max, v_slip,max) with v_slip,max over every active contact
    (frictionless ones of the critical-load model included), not only frictional ones."""
    # soft springs (kn = 100 F_CL/a) so that contacts below the critical load (state 1) exist
    sim = simulation_factory(**SCENE, contact=CriticalLoadContact(mu=1.0, kn="100cl", kt="50cl"), units=Units("cl", 0.3))
    sim.initialize()
    dominated = 0
    disp = sim.integrator.disp_max
    for _ in range(100):
        vel = sim.velocities()
        pl = sim.pairs
        on, fric = pl.state >= 1, pl.state >= 2
        # slip speeds of the last interaction update, per contact
        v_all = pl.vslip[on].max() if on.any() else 0.0
        v_fric = pl.vslip[fric].max() if fric.any() else 0.0
        assert sim.max_slip == pytest.approx(v_all, rel=1e-12)
        vmax = np.sqrt((vel[:, :3] ** 2).sum(1)).max()
        dt = sim.integrator.choose_dt(sim, vel, 1.0)
        assert dt == pytest.approx(min(disp / max(vmax, v_all), disp / sim.state.rate), rel=1e-12)
        # a frictionless contact is the fastest slider: a frictional-only maximum would give a longer step
        dominated += v_all > max(vmax, v_fric) * (1 + 1e-9)
        sim.integrator.step(sim, 1.0)
    # frictionless contacts slide faster than anything else in some steps (10 of 100 here)
    assert dominated >= 5
