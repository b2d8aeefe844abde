"""Benchmarks of the network analysis, per backend (issue 3).

* the paper's run: N = 500, T = 2000 frames (the five LF_DEM reference networks tiled, with
  per-particle stresslets), every measure + run statistics;
* one N = 10^5 frame (random packing-like geometric network, mean frictional Z ≈ 4);
* the cached-JIT start of a fresh process.

Run: ``make bench`` or ``python -m pytest benchmarks/test_bench_analysis.py --benchmark-enable -m ""``.
"""
from __future__ import annotations

import glob
import subprocess
import sys
import time

import numpy as np
import pytest

from shearnet.analysis import Frame, Frames, NumbaBackend, RunStatistics, analyze, get_backend

from _scenes import LFDEM_REFERENCE

REF = str(LFDEM_REFERENCE / "lfdem-clm-N500")
BACKENDS = ["numba", "igraph", "networkx"]


def _backend(name):
    if name == "igraph":
        pytest.importorskip("shearnet_igraph")
    return get_backend(name)


@pytest.fixture(scope="module")
def paper_run() -> Frames:
    fr = Frames.from_lfdem(glob.glob(f"{REF}/par_*")[0], glob.glob(f"{REF}/int_*")[0])
    run = Frames.from_frames([fr[i] for i in range(5)] * 400)
    rng = np.random.default_rng(0)
    s = rng.normal(size=(len(run), run.n, 6))
    run.stress = {"total": s, "hydro": 0.4 * s, "contact": 0.6 * s}
    return run


@pytest.fixture(scope="module")
def big_frame() -> Frame:
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(1)
    n = 100_000
    L = (n / 0.7) ** (1 / 3)  # number density 0.7: about 4 neighbours within 1.1
    pos = rng.uniform(0, L, (n, 3))
    pairs = cKDTree(pos, boxsize=L).query_pairs(1.1, output_type="ndarray")
    state = rng.choice([1, 2, 3], size=len(pairs), p=[0.1, 0.6, 0.3])
    return Frame(positions=pos, radii=np.full(n, 0.5), box=(L, L, L), pairs=np.sort(pairs, axis=1),
                 state=state, le_offset=0.3 * L)


def _full_run(backend, frames):
    res = analyze(frames, backend)
    st = RunStatistics().compute(res)
    st.mean, st.sem, st.degree_distribution
    for k in range(res.kmax + 1):
        st.distribution("f_k", k=k)
        st.distribution("core_stress", k=k)
    return res


@pytest.mark.parametrize("name", BACKENDS)
def test_bench_paper_run(benchmark, paper_run, name):
    be = _backend(name)
    benchmark.group = "run N=500 T=2000"
    if name == "numba":
        analyze(paper_run, be)  # JIT
        res = benchmark.pedantic(_full_run, args=(be, paper_run), rounds=10, warmup_rounds=1)
    else:
        res = benchmark.pedantic(_full_run, args=(be, paper_run), rounds=1)
    assert res.T == 2000 and res.kmax == 3


@pytest.mark.parametrize("name", ["numba-1thread"])
def test_bench_paper_run_serial(benchmark, paper_run, name):
    be = NumbaBackend(threads=1)
    benchmark.group = "run N=500 T=2000"
    analyze(paper_run, be)
    res = benchmark.pedantic(_full_run, args=(be, paper_run), rounds=10, warmup_rounds=1)
    assert res.T == 2000


@pytest.mark.parametrize("name", BACKENDS)
def test_bench_frame_1e5(benchmark, big_frame, name):
    be = _backend(name)
    benchmark.group = "one frame N=1e5"
    rounds = 10 if name == "numba" else 2
    if name == "numba":
        analyze(big_frame, be)
    res = benchmark.pedantic(analyze, args=(big_frame, be), rounds=rounds)
    assert res.lcc_size[0] > 0


def test_bench_cached_jit_start(benchmark, tmp_path):
    """A fresh process: import, load the cached kernels, analyse the 5 LF_DEM frames."""
    code = ("import glob; from shearnet.analysis import Frames, analyze; "
            f"f = Frames.from_lfdem(glob.glob('{REF}/par_*')[0], glob.glob('{REF}/int_*')[0]); "
            "analyze(f)")
    subprocess.run([sys.executable, "-c", code], check=True)  # make sure the cache is warm

    def start():
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        return time.perf_counter() - t

    benchmark.group = "cached JIT start"
    benchmark.pedantic(start, rounds=3)
