"""Engine speed on the paper's scene (issue 2 item 3, issue 6): wall and CPU time per unit
strain with the breakdown of ``sim.timers``, side by side with the C++ LF_DEM.

Scene: LF_DEM's own N = 500, φ = 0.56 configuration and parameter file (critical load, μ = 1,
δ = 1e-3, kn = 5·10⁴ h, predictor–corrector, disp_max = 1e-3), run through ``lfdem_to_config``
exactly as ``shearnet lfdem`` does, with LF_DEM's output clock (rheology every 0.01, frames every
0.25) written to a real HDF5 run file.

Two states per rate, since the cost per unit strain depends on the state:
* ``early``: from γ = 0, pre-shear 0.01 (numba warm-up), then the window 0.01 → 0.01 + W;
* ``thickened``: from the checkpoint at γ = 0.6 sheared at 0.1 cl (benchmarks/data, created once
  by ``_scenes.make_thickened`` if missing; LF_DEM's η_r ≈ 950 there), pre-shear 0.002, window W.
Per unit strain = window cost / W (an extrapolation from the window; stated in the results).
"""
from __future__ import annotations

import pytest

import _scenes as S
from shearnet.io.output import HDF5Output

WINDOW = {"early": 0.01 if S.QUICK else 0.03, "thickened": 0.005 if S.QUICK else 0.02}
CASES = [("0.02cl", "early"), ("0.1cl", "early"), ("0.1cl", "thickened"), ("0.02cl", "thickened")]


def _scene(rate: str, state: str, tmp_path):
    if state == "early":
        sim, pre = S.build_simulation(S.paper_config(rate)), 0.01
    else:
        (sim, _), pre = S.thickened_sim(rate), 0.002
    cfg = S.paper_config(rate)
    out = HDF5Output(str(tmp_path / f"bench_{rate}_{state}.h5"), sim, cfg, overwrite=True, frames=True)
    out.attach(cfg["run"]["sample_interval"], cfg["run"]["frame_interval"])
    counter = S.use_counting_solver(sim)
    sim.run(pre)
    return sim, out, counter


@pytest.mark.parametrize("rate,state", CASES, ids=[f"{r}-{s}" for r, s in CASES])
def test_paper_scene_per_unit_strain(benchmark, rate, state, tmp_path):
    sim, out, counter = _scene(rate, state, tmp_path)
    res: dict = {}
    it0, calls0 = counter.iterations, counter.calls

    def window():
        res.update(S.measure_window(sim, WINDOW[state]))

    try:
        benchmark.pedantic(window, rounds=1, iterations=1)
    finally:
        out.close()
    calls = counter.calls - calls0
    res.update(rate=rate, state=state, n=sim.state.n, window=WINDOW[state],
               cg_iterations_per_solve=(counter.iterations - it0) / max(calls, 1),
               cg_max_iterations=counter.max_iterations, cg_max_residual=counter.max_residual,
               fallbacks=sim.solver.fallbacks, solves=calls, loadavg=S.provenance()["loadavg_1min"])
    r = float(rate[:-2])
    if r in S.LFDEM_S_PER_STRAIN or r == 0.02:
        ref = S.LFDEM_S_PER_STRAIN.get(r)
        res["lfdem_s_per_strain"] = ref
    benchmark.extra_info.update(res)
    assert res["steps"] > 0 and sim.solver.fallbacks == 0
