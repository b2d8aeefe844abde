"""Identical results across numba / networkx / igraph, on random frames and LF_DEM's networks."""
from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from analysis_helpers import REF, random_frames
from shearnet.analysis import analyze
from shearnet.analysis.backends import GraphBackend, NumbaBackend


@pytest.fixture(scope="module")
def rand():
    return [random_frames(n=300, T=6, seed=s) for s in (0, 1)]


class FrameByFrameNumba(NumbaBackend):
    """numba's graph operations through the generic frame-by-frame :meth:`GraphBackend.primitives`
    (the path every plugin backend takes), not the compiled batch."""

    name = "numba-frame-by-frame"
    primitives = GraphBackend.primitives


@pytest.mark.parametrize("scope", ["lcc", "network"])
def test_backends_identical_on_random_frames(all_backends, rand, scope):
    others = {nm: be for nm, be in all_backends.items() if nm != "numba"}
    assert set(others) == {"networkx", "igraph"}
    for fr in rand:
        ref = analyze(fr, all_backends["numba"], coreness_scope=scope)
        assert ref.max_coreness.max() >= 2 and ref.percolating.any() and not ref.percolating.all()
        # the compiled batch against the generic path on numba's own graph operations
        analyze(fr, FrameByFrameNumba(), coreness_scope=scope).assert_equal(ref)
        for be in others.values():
            analyze(fr, be, coreness_scope=scope).assert_equal(ref)


def test_assert_equal_detects_a_difference(all_backends, rand):
    a = analyze(rand[0], all_backends["numba"])
    b = analyze(rand[0], all_backends["numba"])
    b.coreness[3, 7] += 1
    with pytest.raises(AssertionError, match="coreness"):
        a.assert_equal(b)


def test_backends_identical_on_lfdem_frames(all_backends, lfdem_frames):
    ref = analyze(lfdem_frames, all_backends["numba"])
    ref_net = analyze(lfdem_frames, all_backends["numba"], coreness_scope="network")
    for nm, be in all_backends.items():
        if nm == "numba":
            continue
        analyze(lfdem_frames, be).assert_equal(ref)
        analyze(lfdem_frames, be, coreness_scope="network").assert_equal(ref_net)


def test_lfdem_frames_reproduce_data_contact_numbers(lfdem_frames, lfdem_data):
    r = analyze(lfdem_frames, NumbaBackend())
    rows = [int(np.argmin(np.abs(lfdem_data[:, 1] - g))) for g in r.strain]
    assert np.allclose(lfdem_data[rows, 1], r.strain)
    # column 19: frictional contact number = 2 N_fric / N = Z, exactly (3 printed digits)
    np.testing.assert_allclose(r.Z, lfdem_data[rows, 18], atol=5e-4)
    assert r.Z.tolist() == [0.0, 2.716, 3.888, 3.824, 4.016]
    # column 18: every contact (states 1-3)
    for t, row in enumerate(rows):
        a, b = lfdem_frames.offsets[t], lfdem_frames.offsets[t + 1]
        assert 2 * np.count_nonzero(lfdem_frames.state[a:b] > 0) / 500 == pytest.approx(lfdem_data[row, 17], abs=5e-4)


def _raw_int_networks(path, n):
    """The frictional networks of an LF_DEM int_ file read here without shearnet: one
    networkx graph per frame of the contacts in state 2 or 3 (columns 1-3: i, j, state)."""
    graphs, cur = [], None
    for line in open(path):
        if line.startswith("# cumulated strain"):
            cur = nx.empty_graph(n)
            graphs.append(cur)
        elif line.strip() and not line.startswith("#"):
            i, j, state = line.split()[:3]
            if int(state) in (2, 3):
                cur.add_edge(int(i), int(j))
    return graphs


def test_lfdem_reference_values(lfdem_frames, lfdem_data):
    """Every measure of LF_DEM's five N = 500 networks, from the raw int_ file through networkx
    (not shearnet's reader, not its graph code), and Z against data_'s frictional contact number."""
    r = analyze(lfdem_frames, NumbaBackend())
    graphs = _raw_int_networks(next(REF.glob("int_*")), 500)
    assert len(graphs) == r.T == 5
    rows = [int(np.argmin(np.abs(lfdem_data[:, 1] - g))) for g in r.strain]
    for t, g in enumerate(graphs):
        deg = np.array([d for _, d in g.degree()])
        np.testing.assert_array_equal(r.degree[t], deg)
        assert r.Z[t] == pytest.approx(lfdem_data[rows[t], 18], abs=5e-4)  # data_ column 19, 3 digits
        assert r.n[t] == np.mean(deg > 0)
        comps = sorted((c for c in nx.connected_components(g) if len(c) > 1), key=len, reverse=True)
        assert r.n_clusters[t] == len(comps)
        assert r.lcc_size[t] == (len(comps[0]) if comps else 0)
        core = np.zeros(500, int)
        if comps:
            core[list(comps[0])] = [nx.core_number(g.subgraph(comps[0]))[v] for v in comps[0]]
        np.testing.assert_array_equal(r.coreness[t], core)
        np.testing.assert_array_equal(r.shell_size[t], np.bincount(core, minlength=r.kmax + 1))
        for k in range(2, r.kmax + 1):
            kc = nx.k_core(g.subgraph(comps[0]), k) if comps else nx.Graph()
            sizes = sorted((len(c) for c in nx.connected_components(kc)), reverse=True)
            assert r.n_core_clusters[t, k] == len(sizes)
            assert r.largest_core_cluster[t, k] == (sizes[0] if sizes else 0)
        Z, Z2 = deg.mean(), (deg**2).mean()
        s_paper = 2.0 if Z == 0 else 1 + Z2 / (2 * Z - Z2)
        assert r.molloy_reed[t] == pytest.approx(s_paper, rel=1e-14)
    # the README's numbers: at γ = 1 a 3-core holding 0.786 of the particles, frictional Z = 4.016
    assert r.core_fraction[-1, 3] == np.mean(r.coreness[-1] >= 3) == 0.786 and r.Z[-1] == 4.016


def test_threaded_numba_equals_serial(rand):
    fr = rand[0]
    serial = analyze(fr, NumbaBackend(threads=1))
    be = NumbaBackend(threads=3)
    be.min_frames_per_thread = 2  # split 6 frames into 3 ranges
    assert be._n_threads(len(fr)) == 3
    analyze(fr, be).assert_equal(serial)
    np.testing.assert_array_equal(analyze(fr, be).core_cluster_frame, serial.core_cluster_frame)


def test_invalid_frame_reported_from_any_thread(rand):
    from shearnet.errors import InputFileError

    fr = rand[1]
    t = 4
    a = fr.offsets[t]
    fr2 = type(fr)(n=fr.n, box=fr.box, pairs=np.insert(fr.pairs, a, fr.pairs[a], axis=0),
                   state=np.insert(fr.state, a, 2), offsets=fr.offsets + (np.arange(len(fr.offsets)) > t),
                   strain=fr.strain, le_offset=fr.le_offset, positions=fr.positions)
    fr2.state[a + 1] = 2
    be = NumbaBackend(threads=2)
    be.min_frames_per_thread = 2
    for b in (be, NumbaBackend(threads=1)):
        with pytest.raises(InputFileError, match=f"frame {t} .*listed twice"):
            analyze(fr2, b)
