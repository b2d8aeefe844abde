"""Skip what a scene doesn't need, measured (issue 6; issue 4 item 4: the frictionless scene).

All variants start from the same thickened N = 500 checkpoint (γ = 0.6 at 0.1 cl; frictional
contact network present, so friction and contacts matter) and take the same number of
predictor–corrector steps without outputs; only the named part of the model changes.
Per-step CPU and wall time, CG iterations and the per-component timers are stored.

The per-sample operations (component solves + stresslets, HDF5 rheology row, frame with
contacts, per-particle stresslets, on-the-fly network analysis) are timed one by one on the
same state, so their cost per unit strain at the default clock (0.01) can be set against the
step cost per unit strain.
"""
from __future__ import annotations

import time

import numpy as np

import _scenes as S
from shearnet.io.output import HDF5Output, OnlineNetworkAnalysis, _Frames, _Rheology

STEPS = 4 if S.QUICK else 8
CONTACT = {"kn": "50000h", "kt": "25000h", "contact_relaxation_time": "-1h", "contact_relaxation_time_tan": "-1h"}
VARIANTS = {
    "full": {},
    "frictionless": {"contact": {"model": "frictionless", **CONTACT}},
    # the frictionless scene as LF_DEM runs it (normal lubrication): the engine solves 3N, not 6N
    "frictionless_normal": {"contact": {"model": "frictionless", **CONTACT}, "hydro": {"lubrication": "normal"}},
    "frictionless_normal_6n": {"contact": {"model": "frictionless", **CONTACT}, "hydro": {"lubrication": "normal"}},
    "lubrication_normal": {"hydro": {"lubrication": "normal"}},
    "lubrication_none": {"hydro": {"lubrication": "none"},
                         "contact": {"model": "critical_load", "mu": 1.0, "critical_load": "1cl", "kn": "50000h",
                                     "kt": "25000h", "contact_relaxation_time": "1e-3h",
                                     "contact_relaxation_time_tan": "1e-3h"}},
    "with_repulsion": {"forces": [{"model": "repulsion", "amplitude": "1cl", "length": 0.05}]},
}


ROUNDS = 2 if S.QUICK else 6


def test_step_cost_by_variant(benchmark):
    """Variants interleaved (round robin, ROUNDS × STEPS steps each) so that a slow spell of the
    machine (another job on the sibling hyperthread) hits all of them; per variant the minimum
    and the median over rounds of the per-step time are kept."""
    sims = {}
    for v, sec in VARIANTS.items():
        sim, _ = S.thickened_sim("0.1cl", **sec)
        counter = S.use_counting_solver(sim)
        if v == "frictionless_normal_6n":
            sim.translational = False
        assert sim.translational == (v == "frictionless_normal")
        S.measure_window(sim, 0.0, steps=2)  # warm-up (and first update of the variant's contact law)
        sims[v] = (sim, counter, [])

    def rounds():
        for _ in range(ROUNDS):
            for v, (sim, counter, out) in sims.items():
                it0, c0 = counter.iterations, counter.calls
                r = S.measure_window(sim, 0.0, steps=STEPS)
                r["cg_iterations_per_solve"] = (counter.iterations - it0) / max(counter.calls - c0, 1)
                out.append(r)

    benchmark.pedantic(rounds, rounds=1, iterations=1)
    res = {}
    for v, (sim, counter, out) in sims.items():
        cpu = [r["per_step_cpu_ms"] for r in out]
        wall = [r["per_step_ms"] for r in out]
        per_it = [1e3 * r["timers"]["solve"] / max(r["steps"] * 2 * r["cg_iterations_per_solve"], 1) for r in out]
        res[v] = {"per_step_cpu_ms_min": min(cpu), "per_step_cpu_ms_median": float(np.median(cpu)),
                  "per_step_ms_min": min(wall), "per_step_ms_median": float(np.median(wall)),
                  "solve_ms_per_cg_iteration_min": min(per_it),
                  "cg_iterations_per_solve": float(np.mean([r["cg_iterations_per_solve"] for r in out])),
                  "timers_ms_per_step_min": {k: min(1e3 * r["timers"][k] / r["steps"] for r in out)
                                             for k in out[0]["timers"]},
                  "steps_per_strain": sum(r["steps"] for r in out) / sum(r["strain"] for r in out),
                  "tangential": bool(sim.tangential), "translational": bool(sim.translational)}
    benchmark.extra_info.update(variants=res, rounds=ROUNDS, steps_per_round=STEPS, n=500,
                                loadavg=S.provenance()["loadavg_1min"])


def _time(fn, repeat: int) -> tuple[float, float]:
    w, c = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        w.append(time.perf_counter() - t0)
        c.append(time.process_time() - c0)
    return float(np.median(w)), float(np.median(c))


def test_sample_operations_vs_step(benchmark, tmp_path):
    """Cost of each per-sample operation against the cost of one step (thickened N = 500)."""
    sim, _ = S.thickened_sim("0.1cl")
    cfg = S.paper_config("0.1cl")
    step = S.measure_window(sim, 0.0, steps=STEPS)
    rep = 3 if S.QUICK else 6

    def sample():
        sim.hydrosystem.invalidate()  # force the component solves, as at a real sample instant
        # from a cold start: repeated on one state, the warm start would be the exact answer
        # (a real sample starts from the previous sample's solutions, 0.01 strain earlier)
        sim.hydrosystem.last_components = None
        return sim.sample(per_particle=True)

    out = {}
    out["sample_solve_and_stresslets"] = _time(sample, rep)
    smp = sim.sample(per_particle=True)
    out["last_good_snapshot"] = _time(sim.checkpoint_state, rep)  # taken at every sample instant (_fire)
    h5 = HDF5Output(str(tmp_path / "ops.h5"), sim, cfg, overwrite=True, frames=True, particle_stress=True)
    h5_nops = HDF5Output(str(tmp_path / "ops_nops.h5"), sim, cfg, overwrite=True, frames=True, particle_stress=False)
    try:
        # the writer buffers rows and writes them at flush: time `rep` rows + one flush, per row
        def rows(op, w):
            def f():
                for _ in range(rep):
                    op.write(sim, smp)
                w.writer.flush()
            wl, cl = _time(f, 1)
            return wl / rep, cl / rep

        out["rheology_row"] = rows(_Rheology(h5), h5)
        out["frame_without_particle_stress"] = rows(_Frames(h5_nops), h5_nops)
        out["frame_with_particle_stress"] = rows(_Frames(h5), h5)
    finally:
        h5.close()
        h5_nops.close()
    ana = OnlineNetworkAnalysis()
    nfr = 16 if S.QUICK else 64
    for _ in range(2):  # warm-up: numba compilation / cache load of the analysis kernels
        ana.on_frame(sim, smp)
    ana.acc.flush()

    def analyse():
        for _ in range(nfr):
            ana.on_frame(sim, smp)
        ana.acc.flush()

    w, c = _time(analyse, 1)
    out["network_analysis_per_frame"] = (w / nfr, c / nfr)
    benchmark.pedantic(sample, rounds=1, iterations=1)
    benchmark.extra_info.update(
        step_wall_ms=step["per_step_ms"], step_cpu_ms=step["per_step_cpu_ms"],
        steps_per_strain=step["steps_per_strain"], sample_interval=cfg["run"]["sample_interval"],
        ops_wall_ms={k: 1e3 * v[0] for k, v in out.items()}, ops_cpu_ms={k: 1e3 * v[1] for k, v in out.items()},
        n=sim.state.n, loadavg=S.provenance()["loadavg_1min"])
