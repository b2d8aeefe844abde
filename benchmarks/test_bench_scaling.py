"""Cost growth with N in the thickened state (issue 11: goal ≤ N^1.1 from 500 to 16 000), memory
per particle, and an N ≈ 10⁵ run that starts, steps and writes a frame.

States: the thickened N = 500 checkpoint (γ = 0.6 at 0.1 cl, η_r ≈ 10³) tiled nx × ny × nz
times (``_scenes.tiled_sim``: an exact Lees–Edwards state of the large cell, every particle
with its contacts and history), so every N has the same per-particle environment. One thread;
after WARM steps, STEPS predictor–corrector steps are timed (no outputs). summarize.py fits
cost ∝ N^α on the per-step CPU time.

Memory: each size runs in its own process (the script ``_CHILD``), whose peak resident set
(``ru_maxrss``) after building and stepping is recorded; the memory per particle is the slope
of the peak between the smallest and the largest N.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

import _scenes as S

TILES = {500: (1, 1, 1), 1000: (2, 1, 1), 2000: (2, 2, 1), 4000: (2, 2, 2), 8000: (4, 2, 2), 16000: (4, 4, 2)}
SIZES = [500, 2000, 4000] if S.QUICK else list(TILES)
LARGE = (4, 4, 4) if S.QUICK else (6, 6, 6)  # N = 32 000 / 108 000
WARM, STEPS = 2, 5

_CHILD = textwrap.dedent("""
    import json, resource, sys, time
    sys.path.insert(0, {here!r})
    import _scenes as S
    reps, steps, threads, frame = json.loads(sys.argv[1])
    t0 = time.perf_counter()
    sim, meta = S.tiled_sim(tuple(reps), run={{"threads": threads}})
    counter = S.use_counting_solver(sim)
    build = time.perf_counter() - t0
    S.measure_window(sim, 0.0, steps=1)
    it0, c0 = counter.iterations, counter.calls
    res = S.measure_window(sim, 0.0, steps=steps)
    res.update(n=sim.state.n, reps=reps, build_s=build, threads=threads,
               cg_iterations_per_solve=(counter.iterations - it0) / max(counter.calls - c0, 1),
               pairs_per_particle=len(sim.pairs) / sim.state.n)
    if frame:  # run on to an output instant 1e-4 strain ahead: one rheology row and one frame
        from shearnet.io.output import HDF5Output
        target = sim.state.strain + 1e-4
        out = HDF5Output(frame, sim, S.paper_config("0.1cl"), overwrite=True, frames=True)
        out.attach(1.0, 1.0, sample_phase=target, frame_phase=target)
        rec = S.ViscosityRecorder()
        sim.add_writer(rec, 1.0, target)
        t1 = time.perf_counter()
        s1 = sim.steps
        sim.run(target)
        out.close()
        res.update(frame_window_s=time.perf_counter() - t1, frame_window_steps=sim.steps - s1,
                   frame_bytes=__import__("os").path.getsize(frame), viscosity=rec.rows[-1][1])
    res["maxrss_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print("RESULT " + json.dumps(res, default=float))
""").format(here=str(S.HERE))


def _child(reps, steps, threads=1, frame=""):
    env = dict(os.environ)
    out = subprocess.run([sys.executable, "-c", _CHILD, json.dumps([list(reps), steps, threads, frame])],
                         capture_output=True, text=True, env=env, cwd=str(S.HERE.parent))
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")]
    if out.returncode or not line:
        raise RuntimeError(f"benchmark child failed ({out.returncode}): {out.stderr[-2000:]}")
    return json.loads(line[0][7:])


@pytest.mark.parametrize("n", SIZES)
def test_cost_per_step_vs_n(benchmark, n):
    res: dict = {}
    benchmark.pedantic(lambda: res.update(_child(TILES[n], STEPS)), rounds=1, iterations=1)
    res.update(state="thickened, tiled", warm_steps=1, loadavg=S.provenance()["loadavg_1min"])
    benchmark.extra_info.update(res)
    assert res["steps"] == STEPS


def test_large_run(benchmark, tmp_path):
    """N = 108 000 (quick: 32 000): build, 2 steps, one stress sample and one frame written."""
    res: dict = {}
    frame = str(tmp_path / "large.h5")
    threads = S.available_threads()
    benchmark.pedantic(lambda: res.update(_child(LARGE, 2, threads, frame)), rounds=1, iterations=1)
    res.update(state="thickened, tiled", loadavg=S.provenance()["loadavg_1min"])
    benchmark.extra_info.update(res)
    assert res["steps"] == 2 and res["frame_bytes"] > 0
