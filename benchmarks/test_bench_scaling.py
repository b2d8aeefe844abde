"""Cost growth with N at fixed φ = 0.56 (issue 6: goal ≤ N^1.15).

Same model as the paper's scene (critical load μ = 1, δ = 1e-3, kn = 5·10⁴ h,
predictor–corrector, 0.1 cl) on seeded random packings of N = 500 … 8000. After 5 warm-up
steps, 10 predictor–corrector steps are timed (no outputs). The state is the start of shear
(lubrication network, few contacts), so this is the per-step cost of the sheared dense
suspension before it thickens; the thickened state costs more per step at every N.
summarize.py fits cost ∝ N^α on the per-step CPU time.
"""
from __future__ import annotations

import time

import pytest

import _scenes as S

SIZES = [500, 1000, 2000] if S.QUICK else [500, 1000, 2000, 4000, 8000]
WARM, STEPS = 5, 10


@pytest.mark.parametrize("n", SIZES)
def test_cost_per_step_vs_n(benchmark, n):
    t0 = time.perf_counter()
    sim = S.build_simulation(S.packing_config(n, 0.56, rate=0.1, seed=1))
    t_build = time.perf_counter() - t0
    counter = S.use_counting_solver(sim)
    S.measure_window(sim, 0.0, steps=WARM)
    it0, c0 = counter.iterations, counter.calls
    res: dict = {}
    benchmark.pedantic(lambda: res.update(S.measure_window(sim, 0.0, steps=STEPS)), rounds=1, iterations=1)
    res.update(n=n, phi=sim.state.phi, build_s=t_build, warm_steps=WARM,
               cg_iterations_per_solve=(counter.iterations - it0) / max(counter.calls - c0, 1),
               cg_max_residual=counter.max_residual, fallbacks=sim.solver.fallbacks,
               pairs_per_particle=len(sim.pairs) / n, loadavg=S.provenance()["loadavg_1min"])
    benchmark.extra_info.update(res)
    assert res["steps"] == STEPS
