"""Building R and F once per step (docs/benchmarks.md §7 note 9): the shortcuts — the block rows
computed once and shared, the prefactors of each radius pair computed once per pair loop, the
pair forces scattered without (P, 6) copies — give bit-identical results to the direct forms."""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.contact import kernels as CK
from shearnet.hydro import resistance as HR
from shearnet.hydro.lubrication import PREFACTOR_SLOTS, prefactor_table, prefactors, prefactors_cached


@pytest.mark.parametrize("radii", [np.array([1.0, 1.4]), np.linspace(1.0, 1.4, 7)])
def test_prefactor_table_is_bit_identical(radii):
    """Bidisperse: four ordered pairs, all from the table after their first use; polydisperse:
    more pairs than the table's slots, the rest computed directly. Every table equals
    ``prefactors`` exactly."""
    rng = np.random.default_rng(3)
    keys, tabs, used = prefactor_table()
    t = np.empty((9, 4))
    for _ in range(200):
        ai, aj = rng.choice(radii, 2)
        prefactors_cached(ai, aj, keys, tabs, used, t)
        assert np.array_equal(t, prefactors(ai, aj))
    assert used[0] == min(PREFACTOR_SLOTS, len(radii) ** 2)


def _pairs(n=60, m=400, seed=5):
    rng = np.random.default_rng(seed)
    pi = rng.integers(0, n, m)
    pj = (pi + rng.integers(1, n, m)) % n
    nv = rng.normal(size=(m, 3))
    nv /= np.linalg.norm(nv, axis=1)[:, None]
    xi = rng.uniform(-0.02, 0.08, m)
    radius = rng.choice([1.0, 1.4], n)
    kind = HR.pair_kinds(xi, np.ones(m, np.bool_), 0.05, HR.LUB_TANGENTIAL, True)
    return rng, n, pi, pj, nv, xi, radius, kind


def test_scatter_equals_a_sequential_pair_loop():
    """F_i += f, F_j −= f, torques to their own particle, each particle's terms in pair order:
    ``np.add.at`` adds in index order, so the sums agree bit for bit."""
    rng, n, pi, pj, *_ = _pairs()
    f, ti, tj = (rng.normal(size=(len(pi), 3)) for _ in range(3))
    ref = np.zeros((n, 6))
    for p in range(len(pi)):  # the direct loop: one pair at a time
        ref[pi[p], :3] += f[p]
        ref[pi[p], 3:] += ti[p]
        ref[pj[p], :3] += -f[p]
        ref[pj[p], 3:] += tj[p]
    out = np.zeros((n, 6))
    CK.scatter(pi, pj, f, ti, tj, out)
    assert np.array_equal(out, ref)
    shared = np.zeros((n, 6))
    CK.scatter(pi, pj, f, ti, tj, shared, HR.pair_rows(n, pi, pj))
    assert np.array_equal(shared, ref)


@pytest.mark.parametrize("translational", [False, True])
def test_shared_block_rows_change_nothing(translational):
    _, n, pi, pj, nv, xi, radius, kind = _pairs()
    rows = HR.block_rows(n, pi, pj, kind)
    ct = 0.0 if translational else 0.3
    own = HR.assemble(pi, pj, nv, xi, kind, radius, 1.0, HR.LUB_TANGENTIAL, 1e-3, 0.5, ct, translational)
    shared = HR.assemble(pi, pj, nv, xi, kind, radius, 1.0, HR.LUB_TANGENTIAL, 1e-3, 0.5, ct, translational, rows)
    for a, b in zip(own, shared):
        assert np.array_equal(a, b)
    h1, h2 = np.zeros((n, 6)), np.zeros((n, 6))
    HR.rhs_strain(pi, pj, nv, xi, kind, radius, HR.LUB_TANGENTIAL, 1e-3, 0.7, h1)
    HR.rhs_strain(pi, pj, nv, xi, kind, radius, HR.LUB_TANGENTIAL, 1e-3, 0.7, h2, rows)
    assert np.array_equal(h1, h2) and np.abs(h1).max() > 0


def test_assembled_blocks_equal_the_pairwise_scalars():
    """Each pair's off-diagonal block from the table path equals the block built from
    ``pair_scalars`` (the direct prefactors) for that pair: XA n nᵀ + YA (1 − n nᵀ) in the
    force–velocity corner."""
    _, n, pi, pj, nv, xi, radius, kind = _pairs()
    _, offd = HR.assemble(pi, pj, nv, xi, kind, radius, 1.0, HR.LUB_TANGENTIAL, 1e-3, 0.5, 0.3)
    from shearnet.hydro.lubrication import JI, XA, YA

    for p in np.flatnonzero(kind != HR.KIND_NONE)[:50]:
        t = HR.pair_scalars(radius[pi[p]], radius[pj[p]], xi[p], kind[p], HR.LUB_TANGENTIAL, 1e-3, 0.5, 0.3)
        q = np.outer(nv[p], nv[p])
        np.testing.assert_allclose(offd[p, :3, :3], t[XA, JI] * q + t[YA, JI] * (np.eye(3) - q), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("lever", [True, False])
def test_dashpot_rhs_is_the_dashpot_force_of_the_affine_flow(lever):
    """F^{d,∞} of ``rhs_dashpot`` (spec §4.7) against ``dashpot_forces`` with zero non-affine
    velocities, an independent loop over the same blocks: F_i = f, F_j = −f for every contact,
    and with the lever rule T = a n × f on both particles."""
    rng, n, pi, pj, nv, xi, radius, kind = _pairs()
    dvec = rng.normal(size=(len(pi), 3))
    cn, ct, rate = 1000.0, 6.9, 0.37
    out = np.zeros((n, 6))
    HR.rhs_dashpot(pi, pj, nv, dvec, kind, radius, cn, ct, rate, out, lever)
    f = HR.dashpot_forces(pi, pj, nv, dvec, kind, radius, cn, ct, rate, np.zeros((n, 6)))
    ref = np.zeros((n, 6))
    np.add.at(ref[:, :3], pi, f)
    np.add.at(ref[:, :3], pj, -f)
    assert (kind == HR.KIND_DASHPOT).sum() > 50
    np.testing.assert_allclose(out[:, :3], ref[:, :3], rtol=1e-12, atol=1e-9)
    if lever:
        tq = np.cross(nv, f)
        np.add.at(ref[:, 3:], pi, radius[pi][:, None] * tq)
        np.add.at(ref[:, 3:], pj, radius[pj][:, None] * tq)
        np.testing.assert_allclose(out[:, 3:], ref[:, 3:], rtol=1e-12, atol=1e-9)
