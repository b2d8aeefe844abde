"""Solver comparison on real engine matrices (issue 2 'measure on your own', issue 6).

Matrices and right-hand sides are recorded from consecutive predictor–corrector solves of
the engine (``RecordingSolver`` wraps the default solver and keeps what it was asked), in two
states of the paper's scene: the start of shear (N = 500, γ = 0.01) and the thickened state
(γ = 0.6 at 0.1 cl). Each available solver is replayed on the same recorded systems:
seconds per solve (median over the recorded solves), CG iterations (cold start and warm start
from the previous solve's solution, as the engine does), and the relative residual
‖R x − b‖/‖b‖ computed independently on the assembled CSR matrix. A second test runs the
engine itself with each solver for 10 steps on the thickened state (per-step cost).
"""
from __future__ import annotations

import time

import numpy as np
import pytest

import _scenes as S
from shearnet.hydro.solver import CGSolver, DenseSolver, DirectSolver, PardisoSolver, to_csr

try:
    import pypardiso  # noqa: F401

    HAVE_PARDISO = True
except ImportError:  # pragma: no cover
    HAVE_PARDISO = False

SOLVERS = {"cg": CGSolver, "splu": DirectSolver, "pardiso": PardisoSolver, "dense": DenseSolver}
NREC = 4 if S.QUICK else 8


class RecordingSolver(CGSolver):
    def __init__(self, keep: int):
        super().__init__()
        self.keep = keep
        self.systems: list[tuple] = []

    def solve_blocks(self, diag, offd, pi, pj, kind, rhs, x0=None):
        x = super().solve_blocks(diag, offd, pi, pj, kind, rhs, x0)
        if rhs.ndim == 2 and len(self.systems) < self.keep:
            self.systems.append((diag.copy(), offd.copy(), pi.copy(), pj.copy(), kind.copy(), rhs.copy(), x.copy()))
        return x


def _record(state: str):
    if state == "early":
        sim = S.build_simulation(S.paper_config("0.1cl"))
        sim.run(0.01)
    else:
        sim, _ = S.thickened_sim("0.1cl")
    rec = RecordingSolver(NREC)
    sim.solver = rec
    S.measure_window(sim, 0.0, steps=NREC // 2 + 1)
    return sim, rec.systems


@pytest.fixture(scope="module", params=["early", "thickened"])
def recorded(request):
    return request.param, _record(request.param)


def _residual(sysm, x):
    diag, offd, pi, pj, kind, b, _ = sysm
    a = to_csr(diag, offd, pi, pj, kind)
    bf = b.ravel()
    return float(np.linalg.norm(a @ x.ravel() - bf) / np.linalg.norm(bf))


@pytest.mark.parametrize("name", ["cg", "cg_cold", "splu", "pardiso", "dense"])
def test_solver_on_engine_matrices(benchmark, recorded, name):
    state, (sim, systems) = recorded
    if name == "pardiso" and not HAVE_PARDISO:
        pytest.skip("pypardiso not installed")
    solver = SOLVERS[name.split("_")[0]]()
    times, cpus, its, res = [], [], [], []
    prev = None
    for k, sysm in enumerate(systems):
        diag, offd, pi, pj, kind, b, xref = sysm
        # warm start as in the engine: the solution of the previous solve (same step sequence)
        x0 = prev if (name == "cg" and prev is not None and prev.shape == b.shape) else None
        t0, c0 = time.perf_counter(), time.process_time()
        x = solver.solve_blocks(diag, offd, pi, pj, kind, b, x0)
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        its.append(getattr(solver, "last_iterations", 0))
        res.append(_residual(sysm, x))
        prev = xref
    # pytest-benchmark timing on one representative system (the last recorded)
    diag, offd, pi, pj, kind, b, _ = systems[-1]
    x0 = systems[-2][6] if name == "cg" else None
    benchmark.pedantic(lambda: solver.solve_blocks(diag, offd, pi, pj, kind, b, x0), rounds=3, iterations=1)
    benchmark.extra_info.update(
        state=state, solver=name, rtol=solver.rtol, n=sim.state.n, unknowns=6 * sim.state.n, pairs=int(len(pi)),
        active_pairs=int(np.count_nonzero(kind)), solves=len(systems),
        median_solve_ms=1e3 * float(np.median(times)), median_solve_cpu_ms=1e3 * float(np.median(cpus)), max_solve_ms=1e3 * float(np.max(times)),
        iterations_mean=float(np.mean(its)), iterations_max=int(np.max(its)),
        residual_max=float(np.max(res)), fallbacks=getattr(solver, "fallbacks", 0),
        loadavg=S.provenance()["loadavg_1min"])
    assert max(res) <= max(10 * solver.rtol, 1e-8)


@pytest.mark.parametrize("name", ["cg", "splu", "pardiso", "dense"])
def test_engine_step_with_solver(benchmark, name):
    if name == "pardiso" and not HAVE_PARDISO:
        pytest.skip("pypardiso not installed")
    sim, _ = S.thickened_sim("0.1cl", solver={"name": name})
    S.measure_window(sim, 0.0, steps=1)
    res: dict = {}
    steps = 3 if S.QUICK else 10
    benchmark.pedantic(lambda: res.update(S.measure_window(sim, 0.0, steps=steps)), rounds=1, iterations=1)
    res.update(solver=name, n=sim.state.n, state="thickened", last_residual=float(sim.solver.last_residual),
               loadavg=S.provenance()["loadavg_1min"])
    benchmark.extra_info.update(res)
    assert sim.solver.last_residual <= max(10 * sim.solver.rtol, 1e-8)
