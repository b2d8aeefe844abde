"""Threads of the numba kernels (shearnet.threads, issue 11): results independent of the thread
count to the last bit, resume bit-identical on several threads, and the thread setting checked.

The kernels write one row or pair per loop iteration and sum per-particle terms in pair order,
so 1 and 2 threads give identical trajectories, not only close ones.
"""
from __future__ import annotations

import numba
import numpy as np
import pytest

from shearnet.config import build_simulation, default_config, merge
from shearnet.errors import ConfigError
from shearnet.hydro import resistance as HR
from shearnet.hydro.solver import CGSolver, DenseSolver, pcg, row_blocks, spd_inverse
from shearnet.threads import available_threads, get_threads, set_threads

two = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads (a 1-core machine)")


def _sim(threads: int, n: int = 120):
    cfg = merge(default_config(), {"system": {"N": n, "phi": 0.56, "seed": 3}, "flow": {"rate": 0.1},
                                   "run": {"threads": threads}}, source="test")
    return build_simulation(cfg)


def _steps(sim, k):
    sim.initialize()
    for _ in range(k):
        sim.integrator.step(sim, np.inf)
        sim.steps += 1


@pytest.fixture(autouse=True)
def _restore_threads():
    before = get_threads()
    yield
    set_threads(before)


@two
def test_trajectory_does_not_depend_on_the_thread_count():
    out = {}
    for nt in (1, 2):
        sim = _sim(nt)
        assert get_threads() == nt
        _steps(sim, 12)
        smp = sim.sample(per_particle=True)
        out[nt] = (sim.state.pos.copy(), sim.pairs.xt.copy(), smp.derived["viscosity"], smp.particle_stress["total"])
    assert np.array_equal(out[1][0], out[2][0])
    assert np.array_equal(out[1][1], out[2][1])
    assert out[1][2] == out[2][2]
    assert np.array_equal(out[1][3], out[2][3])


@two
def test_resume_is_bit_identical_on_two_threads():
    ref = _sim(2)
    _steps(ref, 10)
    a = _sim(2)
    _steps(a, 4)
    arrays, scalars = a.checkpoint_state()
    b = _sim(2)
    b.restore_state(arrays, scalars)
    _steps(b, 6)
    assert np.array_equal(ref.state.pos, b.state.pos)
    assert ref.sample(per_particle=False).derived["viscosity"] == b.sample(per_particle=False).derived["viscosity"]


@two
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_parallel_and_serial_kernels_agree_bitwise(dtype):
    """Serial and parallel PCG agree to the last bit, with double- or single-precision blocks;
    the solution is the dense Cholesky solution of the double-precision matrix, to 1e-6 (double
    blocks; measured 3.6e-9) and 1e-6 too with single blocks (a backward error of ≈ 3e-8 in the
    matrix, amplified by its condition number; measured 5.5e-8)."""
    sim = _sim(1)
    _steps(sim, 3)
    pl, st = sim.pairs, sim.state
    kind, diag, offd = sim.hydrosystem.assemble()
    rows = row_blocks(diag, offd, pl.i, *HR.block_rows(st.n, pl.i, pl.j, kind), np.zeros(1, dtype))
    assert rows[2].dtype == dtype
    b = np.random.default_rng(0).normal(size=(st.n, 6))
    x0 = np.zeros_like(b)
    set_threads(2)
    xs = pcg.serial(spd_inverse(diag), *rows, b, x0, 1e-8, 500)
    xp = pcg.parallel(spd_inverse(diag), *rows, b, x0, 1e-8, 500)
    assert xs[1] == xp[1] and np.array_equal(xs[0], xp[0])
    xd = DenseSolver(1e-12).solve_blocks(diag, offd, pl.i, pl.j, kind, b)
    err = np.max(np.abs(xs[0] - xd)) / np.max(np.abs(xd))
    assert err <= 1e-6


def test_cg_precision_choice():
    """precision = "auto": double blocks below SINGLE_MIN_N particles, single from there on."""
    from shearnet.errors import ConfigError
    from shearnet.hydro.solver import SINGLE_MIN_N

    cg = CGSolver()
    assert cg.block_dtype(SINGLE_MIN_N - 1) == np.float64 and cg.block_dtype(SINGLE_MIN_N) == np.float32
    assert CGSolver(precision="double").block_dtype(10 ** 6) == np.float64
    assert CGSolver(precision="single").block_dtype(10) == np.float32
    with pytest.raises(ConfigError, match="precision"):
        CGSolver(precision="half")


def test_cholesky_block_inverse():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(40, 6, 6))
    spd = np.einsum("kab,kcb->kac", a, a) + 0.1 * np.eye(6)
    assert np.allclose(spd_inverse(spd), np.linalg.inv(spd), rtol=1e-10, atol=1e-12)
    bad = spd.copy()
    bad[3] = -np.eye(6)
    with pytest.raises(Exception, match="not positive definite"):
        CGSolver().solve_blocks(bad, np.zeros((0, 6, 6)), np.zeros(0, np.int32), np.zeros(0, np.int32),
                                np.zeros(0, np.int8), np.ones((40, 6)))


def test_thread_setting_is_checked():
    assert set_threads(None) == available_threads()
    for bad in (0, -1, 1.5, "2", True):
        with pytest.raises(ConfigError, match="threads"):
            set_threads(bad)
    with pytest.raises(ConfigError, match="NUMBA_NUM_THREADS"):
        set_threads(numba.config.NUMBA_NUM_THREADS + 1)
    for bad in (0, "2", 1.5):
        with pytest.raises(ConfigError, match=r"\[run\] threads"):
            _sim(bad)


def test_unset_threads_follow_the_system_size():
    """[run] threads unset: one thread below PARALLEL_MIN_N particles (a second costs more than it
    saves there, docs/benchmarks.md §1b), every available core from it on; set: as asked."""
    from shearnet.threads import PARALLEL_MIN_N, auto_threads

    assert auto_threads(PARALLEL_MIN_N - 1) == 1
    assert auto_threads(PARALLEL_MIN_N) == available_threads()
    cfg = merge(default_config(), {"system": {"N": 60, "phi": 0.4, "seed": 1}}, source="test")
    set_threads(available_threads())
    build_simulation(cfg)
    assert get_threads() == 1
    if available_threads() > 1:
        cfg["run"]["threads"] = 2
        build_simulation(cfg)
        assert get_threads() == 2
