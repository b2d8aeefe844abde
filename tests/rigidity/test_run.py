"""Rigidity as measures of the one analysis pipeline (shearnet.analysis.measures): equal to the
dense-SVD oracle on small frames, opt-in, only what is asked computed; the run-level analyser,
the /analysis layout, the on-the-fly writer and the lifetimes."""
from __future__ import annotations

import h5py
import numpy as np
import pytest

from shearnet.analysis import Frames, NetworkAnalysis, NetworkAnalysisWriter, NetworkResult, RunStatistics, analyze
from shearnet.analysis.measures import RIGIDITY_MEASURES, default_measures
from shearnet.analysis.rigidity import frame_rigidity
from shearnet.analysis.rigidity.cores import constraint_cores_pruning, constraint_weights
from shearnet.analysis.rigidity.frame import RigidityOptions
from shearnet.analysis.rigidity.matrix import Factorization
from shearnet.analysis.rigidity.run import RigidityAnalysis, read_lifetimes, run_lifetimes, write_lifetimes
from shearnet.errors import ConfigError, NotComputedError, OutputError
from tests.rigidity.conftest import random_frame
from tests.rigidity.oracle import dense_matrix, oracle_clusters, svd_counts


@pytest.fixture(scope="module")
def analysed(lfdem_frames):
    return RigidityAnalysis().compute(lfdem_frames)


def _small_frames(dim=3):
    if dim == 3:
        # sticking-rich: rigid clusters and redundant constraints among floppy regions
        fr = [random_frame(300 + s, n=34, reach=1.5, p_state=(0.05, 0.9, 0.05)) for s in range(4)]
    else:
        fr = [random_frame(400 + s, n=40, box=(9.0, 1.0, 9.0), reach=1.2 + 0.1 * s, dim=2,
                           p_state=(0.1, 0.8, 0.1)) for s in range(3)]
    for k, f in enumerate(fr):
        f.strain = 0.1 * k
    return Frames.from_frames(fr), fr


@pytest.mark.parametrize("dim,states", [(3, (1, 2, 3)), (3, (2, 3)), (2, (1, 2, 3))])
def test_measures_equal_the_dense_svd_oracle(dim, states):
    frames, fr = _small_frames(dim)
    res = analyze(frames, measures=list(RIGIDITY_MEASURES), rigidity=RigidityOptions(states=states, dim=dim))
    d, ntrans = (6, 3) if dim == 3 else (3, 2)
    for t, f in enumerate(fr):
        A, seps = dense_matrix(f, states=states, dim=dim)
        rank, nullity, gap = svd_counts(A, d * f.n)
        assert gap > 1e6  # the oracle's own decision is unambiguous
        assert (res.n_constraints[t], res.rigidity_rank[t]) == (A.shape[0], rank)
        assert res.floppy_modes[t] == nullity - ntrans
        assert res.redundant[t] == A.shape[0] - rank
        lab = oracle_clusters(f, A, seps, dim=dim)
        np.testing.assert_array_equal(res.rigid_cluster[t], lab)
        sizes = np.bincount(lab[lab >= 0]) if (lab >= 0).any() else np.zeros(0, int)
        assert res.n_rigid_clusters[t] == len(sizes)
        assert res.largest_rigid_size[t] == (sizes.max() if len(sizes) else 0)
        assert res.largest_rigid_fraction[t] == pytest.approx(res.largest_rigid_size[t] / f.n, abs=1e-15)
        np.testing.assert_array_equal(res.rigid_cluster_size[res.rigid_cluster_frame == t], sizes)
        # constraint cores: the literal level-by-level pruning (networkx) on the counted contacts
        sel = np.isin(f.state, states)
        ref = constraint_cores_pruning(f.n, f.pairs[sel, 0], f.pairs[sel, 1], constraint_weights(f.state[sel], dim))
        np.testing.assert_array_equal(res.constraint_coreness[t], ref)
        assert res.max_constraint_coreness[t] == ref.max()
        cs = res.constraint_core_size[t]
        assert [cs[k] for k in range(len(cs))] == [int((ref >= k).sum()) for k in range(len(cs))]
    # some frames must actually hold rigid clusters and redundancy, or the test says little
    assert res.n_rigid_clusters.sum() >= 2 and res.redundant.sum() > 0


def test_rigidity_is_opt_in_and_only_what_is_asked_is_computed(lfdem_frames, monkeypatch):
    res = analyze(Frames.from_frames([lfdem_frames[0], lfdem_frames[1]]))
    assert not set(res.data) & {"floppy_modes", "rigid_cluster", "constraint_coreness"}
    assert not set(RIGIDITY_MEASURES) & set(default_measures())
    with pytest.raises(NotComputedError, match="floppy_modes was not computed"):
        res.floppy_modes

    def no_samples(*a, **k):
        raise AssertionError("null vectors sampled for the counts only")

    monkeypatch.setattr(Factorization, "null_vectors", no_samples)
    counts = analyze(Frames.from_frames([lfdem_frames[0], lfdem_frames[1]]), measures=["rigidity"])
    np.testing.assert_array_equal(counts.floppy_modes, [2997, 984])
    assert "rigid_cluster" not in counts.data and "coreness" not in counts.data
    # the constraint cores need no factorization at all
    monkeypatch.setattr("shearnet.analysis.rigidity.frame.factorize", no_samples)
    cc = analyze(Frames.from_frames([lfdem_frames[0], lfdem_frames[1]]), measures=["constraint_cores"])
    assert cc.max_constraint_coreness[1] == 6


def test_analyser_equals_frame_rigidity(lfdem_frames, analysed):
    for t in (1, 4):
        r = frame_rigidity(lfdem_frames[t])
        assert analysed.floppy_modes[t] == r.floppy_modes and analysed.redundant[t] == r.redundant
        np.testing.assert_array_equal(analysed.rigid_cluster[t], r.rigid_cluster)
    one = RigidityAnalysis().compute(lfdem_frames[4])
    assert one.floppy_modes == analysed.floppy_modes[4]
    assert one.constraint_coreness.shape == (500,)
    with pytest.raises(NotComputedError):
        RigidityAnalysis().floppy_modes
    with pytest.raises(ConfigError, match="states"):
        RigidityAnalysis(states=(0, 2))


def test_rigid_cluster_and_three_core(lfdem_frames, analysed):
    # γ = 0.5, 0.75, 1: one percolating rigid cluster holding 377/381, 363/363, 391/393 of the 3-core
    core3 = analyze(lfdem_frames).coreness >= 3
    big = analysed.largest_member()
    inside = [(core3[t] & big[t]).sum() for t in (2, 3, 4)]
    assert inside == [377, 363, 391] and [core3[t].sum() for t in (2, 3, 4)] == [381, 363, 393]
    assert analysed.rigid_percolating[2:].all()
    assert not big[1].any()  # γ = 0.25: no 3-core and no rigid cluster


def test_network_analysis_with_rigidity_writes_one_analysis_group(lfdem_frames, tmp_path):
    nw = NetworkAnalysis(rigidity=RigidityOptions()).compute(lfdem_frames)
    res = nw.result
    assert set(res.meta["measures"].split(",")) >= set(RIGIDITY_MEASURES) | {"kcore"}
    st = RunStatistics().compute(res)  # the averaging rule: frames with γ >= 0.5
    assert st.mean["largest_rigid_fraction"] == pytest.approx((0.8 + 0.766 + 0.808) / 3)
    assert st.mean["floppy_modes"] == pytest.approx((249 + 302 + 248) / 3)
    lt = run_lifetimes(res)
    assert set(lt) == {"rigid", "lcc", "core3"}
    p = tmp_path / "r.h5"
    with h5py.File(p, "w") as h:
        res.write(h)
        st.write(h["analysis"])
        write_lifetimes(h, lt)
        with pytest.raises(OutputError, match="already exists"):
            write_lifetimes(h, lt)
    with h5py.File(p, "r") as h:
        back = NetworkResult.read(h)
        lts = read_lifetimes(h)
        assert h["analysis/stats"].attrs["mean_largest_rigid_fraction"] == pytest.approx(st.mean["largest_rigid_fraction"])
        assert list(h["analysis"].attrs["rigidity_states"]) == [1, 2, 3]
    back.assert_equal(res)
    assert lts["core3"]["mean_lifetime"] == pytest.approx(lt["core3"].mean_lifetime)
    np.testing.assert_array_equal(lts["rigid"]["persistence"], lt["rigid"].persistence)


def test_on_the_fly_writer_equals_the_batch(lfdem_frames, tmp_path):
    batch = NetworkAnalysis(rigidity=RigidityOptions()).compute(lfdem_frames).result
    w = NetworkAnalysisWriter(chunk=2, rigidity=RigidityOptions())  # 3 chunks: record frames shifted
    for f in lfdem_frames:
        w(f)
    with h5py.File(tmp_path / "w.h5", "w") as h:
        res = w.finalize(h)
        assert set(h["analysis/lifetimes"]) == {"rigid", "lcc", "core3"}
    res.assert_equal(batch)


def test_run_figure(lfdem_frames, analysed, tmp_path):
    from shearnet.analysis.rigidity.figures import run_figure

    nw = analyze(lfdem_frames)
    fig = run_figure(analysed, nw.coreness, nw.Z, tmp_path / "rig.png")
    assert (tmp_path / "rig.png").stat().st_size > 10_000
    assert len(fig.axes) == 4


def test_rigid_core_against_the_oracle_and_networkx():
    """rigid_stress, rigid_in_3core, core3_in_rigid from the dense-SVD rigid clusters (oracle),
    networkx's k-core of the frictional contacts (states 2, 3) and stresslets drawn at random,
    summed here by hand: σ̄^R = (N/N_R) Σ_{i∈R} σ_i^xz over the largest rigid cluster R."""
    import networkx as nx

    rng = np.random.default_rng(7)
    fr = [random_frame(300 + s, n=34, reach=1.5, p_state=(0.05, 0.9, 0.05)) for s in range(4)]
    for k, f in enumerate(fr):
        f.strain = 0.1 * k
        f.stress = rng.normal(size=(f.n, 6))
    frames = Frames.from_frames(fr)
    res = analyze(frames, measures=list(RIGIDITY_MEASURES) + ["kcore"], rigidity=RigidityOptions())
    seen_cluster = seen_core = 0
    for t, f in enumerate(fr):
        A, seps = dense_matrix(f)
        lab = oracle_clusters(f, A, seps)
        g = nx.Graph()
        g.add_edges_from(map(tuple, f.pairs[np.isin(f.state, (2, 3))]))
        lcc = max(nx.connected_components(g), key=len) if g.number_of_edges() else set()
        core = nx.core_number(g.subgraph(lcc)) if lcc else {}
        core3 = np.array([core.get(i, 0) >= 3 for i in range(f.n)])
        if (lab >= 0).any():
            seen_cluster += 1
            sizes = np.bincount(lab[lab >= 0])
            big = lab == np.flatnonzero(sizes == sizes.max())[0]
            assert res.rigid_stress[t] == pytest.approx(f.n / big.sum() * f.stress[big, 2].sum(), rel=1e-12)
            assert res.rigid_in_3core[t] == pytest.approx(core3[big].mean(), abs=1e-15)
        else:
            assert np.isnan(res.rigid_stress[t]) and np.isnan(res.rigid_in_3core[t])
        if core3.any():
            seen_core += 1
            assert res.core3_in_rigid[t] == pytest.approx((lab[core3] >= 0).mean(), abs=1e-15)
        else:
            assert np.isnan(res.core3_in_rigid[t])
    assert seen_cluster >= 2 and seen_core >= 1  # or the test says little
