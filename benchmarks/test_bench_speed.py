"""Per-step cost of the thickened N = 500 state (issue 11), thread scaling, and the CG
tolerance's effect on the trajectory.

* ``test_step_rule``: from the thickened checkpoint (γ = 0.6 at 0.1 cl), one thread, a window
  of strain W: ms per step, steps and CPU s per unit strain, CG iterations per solve, breakdown
  (``rule`` names the step rule: LF_DEM's, v_slip over every active contact; the results file
  of the run that removed the frictional-only rule keeps its row too).
* ``test_thread_scaling``: the same state (N = 500) and the state tiled 2×2×2 (N = 4000):
  STEPS steps on 1 and 2 threads, rounds interleaved (1, 2, 1, 2, …), the fastest round per
  thread count kept; the viscosity after the steps is recorded per thread count (it must be
  the same to the last bit: the kernels reduce in a fixed order).
* ``test_cg_tolerance``: a strain window of the thickened state at several CG ``rtol``
  against rtol = 1e-10: RMS position difference (units of a) and η_r relative difference at
  the end, iterations per solve, CPU time.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

import _scenes as S

WINDOW = 0.004 if S.QUICK else 0.02
def test_step_rule(benchmark):
    rule = "active"
    sim, _ = S.thickened_sim("0.1cl")
    counter = S.use_counting_solver(sim)
    S.measure_window(sim, 0.0, steps=2)
    it0, c0 = counter.iterations, counter.calls
    res: dict = {}
    benchmark.pedantic(lambda: res.update(S.measure_window(sim, WINDOW)), rounds=1, iterations=1)
    res.update(rule=rule, n=sim.state.n, threads=1, window=WINDOW,
               cg_iterations_per_solve=(counter.iterations - it0) / max(counter.calls - c0, 1),
               fallbacks=sim.solver.fallbacks, loadavg=S.provenance()["loadavg_1min"])
    benchmark.extra_info.update(res)
    assert res["steps"] > 0 and sim.solver.fallbacks == 0


THREAD_CASES = {500: (1, 1, 1), 4000: (2, 2, 2)}
ROUNDS = 2 if S.QUICK else 3


@pytest.mark.parametrize("n", list(THREAD_CASES))
def test_thread_scaling(benchmark, n):
    counts = sorted({1, S.available_threads()})
    steps = (10 if n <= 500 else 3) if S.QUICK else (40 if n <= 500 else 8)
    best: dict[int, dict] = {}
    eta: dict[int, float] = {}

    def rounds():
        for _ in range(ROUNDS):
            for nt in counts:
                sim, _ = S.tiled_sim(THREAD_CASES[n], run={"threads": nt})
                S.measure_window(sim, 0.0, steps=1)  # warm-up (compilation, caches)
                r = S.measure_window(sim, 0.0, steps=steps)
                eta[nt] = sim.sample(per_particle=False).derived["viscosity"]
                if nt not in best or r["per_step_ms"] < best[nt]["per_step_ms"]:
                    best[nt] = r

    benchmark.pedantic(rounds, rounds=1, iterations=1)
    one = best[1]["per_step_ms"]
    benchmark.extra_info.update(
        n=n, steps=steps, rounds=ROUNDS, threads=counts,
        per_step_ms={str(k): v["per_step_ms"] for k, v in best.items()},
        per_step_cpu_ms={str(k): v["per_step_cpu_ms"] for k, v in best.items()},
        speedup={str(k): one / v["per_step_ms"] for k, v in best.items()},
        timers={str(k): {t: 1e3 * x / v["steps"] for t, x in v["timers"].items()} for k, v in best.items()},
        viscosity={str(k): v for k, v in eta.items()},
        viscosity_max_rel_difference=max(abs(v / eta[1] - 1) for v in eta.values()),
        loadavg=S.provenance()["loadavg_1min"])
    assert len(set(eta.values())) == 1  # the thread count changes nothing, to the last bit


RTOLS = (1e-4, 1e-6) if S.QUICK else (1e-4, 1e-5, 1e-6, 1e-7)
RTOL_WINDOW = 0.002 if S.QUICK else 0.01


def _rtol_run(rtol):
    sim, _ = S.thickened_sim("0.1cl", solver={"rtol": rtol})
    counter = S.use_counting_solver(sim)
    g0, s0 = sim.state.strain, sim.steps
    t0 = time.process_time()
    sim.run(g0 + RTOL_WINDOW)
    cpu = time.process_time() - t0
    smp = sim.sample(per_particle=False)
    return {"pos": sim.state.pos.copy(), "box": sim.state.box.copy(), "offset": sim.state.offset,
            "viscosity": smp.derived["viscosity"], "cpu": cpu, "steps": sim.steps, "start_steps": s0,
            "iterations": counter.iterations / max(counter.calls, 1)}


@pytest.fixture(scope="module")
def rtol_reference():
    return _rtol_run(1e-10)


@pytest.mark.parametrize("rtol", RTOLS)
def test_cg_tolerance(benchmark, rtol_reference, rtol):
    from test_bench_accuracy import _pos_error

    res: dict = {}
    benchmark.pedantic(lambda: res.update(_rtol_run(rtol)), rounds=1, iterations=1)
    ref = rtol_reference
    benchmark.extra_info.update(
        rtol=rtol, window=RTOL_WINDOW, cpu=res["cpu"], steps=res["steps"], start_steps=res["start_steps"],
        cg_iterations_per_solve=res["iterations"],
        pos_error=_pos_error(res, ref), viscosity_error=abs(res["viscosity"] / ref["viscosity"] - 1),
        reference_rtol=1e-10, reference_cpu=ref["cpu"], reference_iterations=ref["iterations"],
        reference_steps=ref["steps"], default=math.isclose(rtol, 1e-6), loadavg=S.provenance()["loadavg_1min"])
    assert np.isfinite(res["viscosity"])


def test_system_build(benchmark):
    """Right-hand side and resistance matrix of the thickened N = 500 state, one call (two per
    step; docs/benchmarks.md §7 note 9): the part of a step that does not depend on the CG
    tolerance."""
    from shearnet.hydro import resistance as HR

    sim, _ = S.thickened_sim("0.1cl", solver={"name": "cg", "rtol": 1e-5})
    sim.run(0.001)
    hs, st = sim.hydrosystem, sim.state

    def build():
        kind = hs.pair_kinds()
        rows = HR.block_rows(st.n, sim.pairs.i, sim.pairs.j, kind)
        return hs.rhs(kind, rows), hs.assemble(kind, False, rows)

    rhs, (_, diag, _) = benchmark.pedantic(build, rounds=200 if not S.QUICK else 20, iterations=1, warmup_rounds=5)
    benchmark.extra_info.update(pairs=len(sim.pairs.i), loadavg=S.provenance()["loadavg_1min"])
    assert np.isfinite(diag).all() and np.abs(sum(rhs.values())).max() > 0


@pytest.mark.parametrize("state", ["thickened", "lubricated"])
def test_cg_iterations_by_state(benchmark, state):
    """Per step of the two states (one thread): CPU ms, CG iterations per solve and the solve's
    share. ``lubricated`` is the production study's unthickened point (§7 note 10), where the
    block-Jacobi CG needs several times the thickened state's iterations."""
    if state == "thickened":
        sim, _ = S.thickened_sim("0.1cl", solver={"name": "cg", "rtol": 1e-5})
    else:
        sim, _ = S.lubricated_sim()
    counter = S.use_counting_solver(sim)
    S.measure_window(sim, 0.0, steps=2)
    it0, c0 = counter.iterations, counter.calls
    res: dict = {}
    benchmark.pedantic(lambda: res.update(S.measure_window(sim, 0.0, steps=40 if S.QUICK else 200)),
                       rounds=1, iterations=1)
    res.update(state=state, cg_iterations_per_solve=(counter.iterations - it0) / max(counter.calls - c0, 1),
               solve_share=res["timers"].get("solve", 0.0) / max(res["wall"], 1e-12),
               loadavg=S.provenance()["loadavg_1min"])
    benchmark.extra_info.update(res)
    assert res["steps"] > 0 and sim.solver.fallbacks == 0
