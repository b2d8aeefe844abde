"""Hand-built graphs with known answers, on every backend."""
from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shearnet.analysis import kernels as K
from shearnet.analysis import Frames, RunStatistics, analyze
from shearnet.errors import InputFileError

from analysis_helpers import connected_components, core_numbers_peeling, graph_frame, union_find_components


def test_triangle_with_tail(backend):
    # 0-1-2 triangle, 3 hangs off 2, 4 isolated
    r = analyze(graph_frame(5, [(0, 1), (1, 2), (2, 0), (2, 3)]), backend)
    assert r.degree[0].tolist() == [2, 2, 3, 1, 0]
    assert r.n[0] == pytest.approx(0.8)
    assert r.Z[0] == pytest.approx(8 / 5)
    assert r.Z_net[0] == pytest.approx(2.0)
    assert r.lcc_size[0] == 4 and r.lcc_fraction[0] == pytest.approx(0.8) and r.lcc_fraction_net[0] == 1.0
    assert r.n_clusters[0] == 1
    assert r.coreness[0].tolist() == [2, 2, 2, 1, 0]
    assert r.kmax == 2
    np.testing.assert_allclose(r.f_k[0], [0.2, 0.2, 0.6])
    np.testing.assert_allclose(r.core_fraction[0], [1.0, 0.8, 0.6])
    # <Z^2> = 18/5, Z = 8/5: printed s = 1 + 3.6/(3.2-3.6) = -8; standard 1 + 2.56/(-0.4) = -5.4
    assert r.molloy_reed[0] == pytest.approx(-8.0)
    assert r.molloy_reed_standard[0] == pytest.approx(-5.4)
    assert r.n_core_clusters[0].tolist() == [1, 1, 1]
    assert r.largest_core_cluster[0].tolist() == [4, 4, 3]


def test_four_clique(backend):
    edges = [(a, b) for a in range(4) for b in range(a + 1, 4)]
    r = analyze(graph_frame(4, edges), backend)
    assert r.coreness[0].tolist() == [3, 3, 3, 3]
    np.testing.assert_allclose(r.f_k[0], [0, 0, 0, 1.0])
    assert r.max_coreness[0] == 3
    assert r.Z_net[0] == 3.0
    # regular graph: <Z^2> = 9, Z = 3: s = 1 + 9/(6-9) = -2, standard 1 + 9/(-3) = -2
    assert r.molloy_reed[0] == pytest.approx(-2.0)
    assert r.molloy_reed_standard[0] == pytest.approx(-2.0)


def _nested():
    k5 = [(a, b) for a in range(5) for b in range(a + 1, 5)]
    return k5 + [(0, 5), (1, 5), (2, 5), (5, 6), (4, 6), (6, 7), (8, 9), (9, 10), (8, 10)]


def test_nested_cores_within_lcc(backend):
    # K5 (core 4) + node 5 on three of its nodes (core 3) + 6 on 5 and 4 (core 2) + tail 7 (core 1);
    # a separate triangle 8-9-10 (core 2, but not in the LCC) and an isolated particle 11
    r = analyze(graph_frame(12, _nested()), backend)
    assert r.coreness[0].tolist() == [4, 4, 4, 4, 4, 3, 2, 1, 0, 0, 0, 0]
    assert r.shell_size[0].tolist() == [4, 1, 1, 1, 5]
    assert r.lcc_size[0] == 8 and r.n_clusters[0] == 2
    assert r.n_core_clusters[0].tolist() == [1, 1, 1, 1, 1]
    assert r.largest_core_cluster[0].tolist() == [8, 8, 7, 6, 5]


def test_nested_cores_whole_network(backend):
    r = analyze(graph_frame(12, _nested()), backend, coreness_scope="network")
    assert r.coreness[0].tolist() == [4, 4, 4, 4, 4, 3, 2, 1, 2, 2, 2, 0]
    assert r.n_core_clusters[0].tolist() == [2, 2, 2, 1, 1]
    assert sorted(r.core_cluster_sizes(0, 2).tolist()) == [3, 7]


def test_two_core_clusters_numbered_by_their_smallest_member(backend):
    # component A: tail 0-4 onto the 4-cycle 4-5-6-7 (2-core {4..7}); component B: triangle 1-2-3.
    # A holds the smallest node but B the smallest 2-core node, so B's 2-core cluster comes first.
    edges = [(0, 4), (4, 5), (5, 6), (6, 7), (7, 4), (1, 2), (2, 3), (3, 1)]
    r = analyze(graph_frame(8, edges), backend, coreness_scope="network")
    assert r.coreness[0].tolist() == [1, 2, 2, 2, 2, 2, 2, 2]
    assert r.core_cluster_sizes(0, 2).tolist() == [3, 4]
    assert r.core_cluster_sizes(0, 1).tolist() == [5, 3]
    lcc = analyze(graph_frame(8, edges), backend)
    assert lcc.core_cluster_sizes(0, 2).tolist() == [4] and lcc.coreness[0].tolist() == [1, 0, 0, 0, 2, 2, 2, 2]


def test_whole_network_shells_beside_the_lcc_ones(backend):
    """f_k_network counts every component's shells (the triangle's 2-core too), f_k the LCC's
    alone (the triangle in f_0); with the network scope the two are the same series."""
    edges = [(0, 4), (4, 5), (5, 6), (6, 7), (7, 4), (1, 2), (2, 3), (3, 1)]  # + particles 8, 9 alone
    lcc = analyze(graph_frame(10, edges), backend)
    assert lcc.shell_size[0].tolist() == [5, 1, 4]  # the triangle and the two loners: f_0
    assert lcc.shell_size_network[0].tolist() == [2, 1, 7]  # f_0 = 1 - n: the loners only
    np.testing.assert_allclose(lcc.f_k_network[0], [0.2, 0.1, 0.7])
    net = analyze(graph_frame(10, edges), backend, coreness_scope="network")
    assert net.shell_size[0].tolist() == net.shell_size_network[0].tolist() == [2, 1, 7]
    np.testing.assert_allclose(net.f_k_network[0, 0], 1.0 - net.n[0])


def test_two_three_cores_joined_by_a_path(backend):
    k4a = [(a, b) for a in range(4) for b in range(a + 1, 4)]
    k4b = [(a + 6, b + 6) for a, b in k4a]
    r = analyze(graph_frame(10, k4a + k4b + [(3, 4), (4, 5), (5, 6)]), backend)
    assert r.coreness[0].tolist() == [3, 3, 3, 3, 2, 2, 3, 3, 3, 3]
    assert r.n_core_clusters[0, 3] == 2
    assert r.core_cluster_sizes(0, 3).tolist() == [4, 4]
    assert r.core_cluster_sizes(0, 2).tolist() == [10]


def test_lcc_tie_goes_to_the_component_of_the_smallest_particle(backend):
    # two triangles of equal size: LCC = the one holding particle 0 ... listed second
    r = analyze(graph_frame(7, [(4, 5), (5, 6), (4, 6), (0, 1), (1, 2), (0, 2)]), backend)
    assert r.lcc_size[0] == 3
    assert r.coreness[0].tolist() == [2, 2, 2, 0, 0, 0, 0]


def test_only_frictional_states_are_edges(backend):
    # the same triangle with a tail, plus frictionless (1) and no-contact (0) pairs
    edges = [(0, 1), (1, 2), (2, 0), (2, 3), (3, 4), (0, 4)]
    r = analyze(graph_frame(5, edges, states=[2, 3, 2, 3, 1, 0]), backend)
    assert r.degree[0].tolist() == [2, 2, 3, 1, 0]
    assert r.coreness[0].tolist() == [2, 2, 2, 1, 0]


def test_empty_network(backend):
    r = analyze(graph_frame(6, np.zeros((0, 2))), backend)
    assert r.n[0] == 0 and r.Z[0] == 0 and r.Z_net[0] == 0
    assert r.lcc_size[0] == 0 and r.lcc_fraction_net[0] == 0
    assert r.molloy_reed[0] == 2.0 and r.molloy_reed_standard[0] == 1.0
    assert r.coreness[0].tolist() == [0] * 6 and r.f_k[0].tolist() == [1.0]
    assert r.n_core_clusters[0].tolist() == [0]


def test_dimers_molloy_reed_limits(backend):
    # isolated pairs: <Z^2> = <Z>: printed form is 2 exactly, standard 1 + Z
    r = analyze(graph_frame(10, [(0, 1), (2, 3)]), backend)
    assert r.molloy_reed[0] == pytest.approx(2.0)
    assert r.molloy_reed_standard[0] == pytest.approx(1.0 + 0.4)


@pytest.mark.parametrize("bad, msg", [([(0, 1), (1, 0)], "listed twice"), ([(2, 2)], "itself")])
def test_invalid_contact_lists_are_reported(backend, bad, msg):
    with pytest.raises(InputFileError, match=msg) as exc:
        analyze(graph_frame(4, [(0, 3)] + bad), backend)
    assert "frame 0" in str(exc.value)


def test_core_stress_by_shell(backend):
    # triangle with tail: shells k=0 {4}, k=1 {3}, k=2 {0,1,2}; σ̄^k = (N/N_k) Σ σ_i^xz
    n = 5
    s = np.zeros((n, 6))
    s[:, 2] = [1.0, 2.0, 3.0, 10.0, 100.0]
    h = np.zeros((n, 6))
    h[:, 2] = [0.5, 0.5, 0.5, 1.0, 7.0]
    c = s - h
    f = graph_frame(n, [(0, 1), (1, 2), (2, 0), (2, 3)], stress=s, stress_hydro=h, stress_contact=c)
    r = analyze(f, backend)
    np.testing.assert_allclose(r.core_stress[0], [5 * 100.0, 5 * 10.0, 5 / 3 * 6.0])
    np.testing.assert_allclose(r.core_stress_hydro[0], [35.0, 5.0, 5 / 3 * 1.5])
    np.testing.assert_allclose(r.core_stress_contact[0], r.core_stress[0] - r.core_stress_hydro[0])
    assert r.sigma_xz[0] == pytest.approx(116.0 / 1000.0)
    # every f_k-weighted shell stress adds up to the total stress of the box
    assert np.nansum(r.f_k[0] * r.core_stress[0]) == pytest.approx(s[:, 2].sum())


def test_absent_shell_has_nan_stress(backend):
    s = np.ones((4, 6))
    r = analyze(graph_frame(4, [(a, b) for a in range(4) for b in range(a + 1, 4)], stress=s), backend)
    assert np.isnan(r.core_stress[0, :3]).all() and r.core_stress[0, 3] == pytest.approx(4.0)


def _lcc_pair_isolated():
    """N = 10. LCC: K4 {0,1,2,3} (coreness 3), 4 on 0 and 1 (coreness 2), 5 hanging off 4
    (coreness 1); a separate frictional pair {6, 7}; frame 0: 8 and 9 isolated (Z_i = 0),
    frame 1: 8-9 a second pair (no particle without frictional contact)."""
    lcc = [(a, b) for a in range(4) for b in range(a + 1, 4)] + [(0, 4), (1, 4), (4, 5)]
    s = np.zeros((10, 6))
    s[:, 2] = [1.0, 2.0, 3.0, 4.0, 10.0, 20.0, 100.0, 200.0, 5.0, 7.0]
    h = np.zeros((10, 6))
    h[:, 2] = [0.5, 0.5, 0.5, 0.5, 4.0, 8.0, 30.0, 50.0, 5.0, 6.0]
    kw = dict(stress=s, stress_hydro=h, stress_contact=s - h)
    return Frames.from_frames([graph_frame(10, lcc + [(6, 7)], strain=0.0, **kw),
                               graph_frame(10, lcc + [(6, 7), (8, 9)], strain=1.0, **kw)])


def test_core_stress_k0_is_the_purely_hydrodynamic_particles(backend):
    """Paper §IV A, eq. (2): σ̄^k = (1/f_k) Σ_{coreness k} σ_i, k = 0 the particles with purely
    hydrodynamic interactions. The frictional pair outside the LCC is not k = 0. By hand
    (N = 10, σ_i^xz above): σ̄^3 = (10/4)(1+2+3+4) = 25, σ̄^2 = 10·10 = 100, σ̄^1 = 10·20 = 200,
    σ̄^0 = (10/2)(5+7) = 60 (frame 0); frame 1 has no Z_i = 0 particle: σ̄^0 = NaN."""
    r = analyze(_lcc_pair_isolated(), backend)
    assert r.coreness[0].tolist() == [3, 3, 3, 3, 2, 1, 0, 0, 0, 0]
    np.testing.assert_allclose(r.core_stress[0], [60.0, 200.0, 100.0, 25.0])
    # hydro: k=0 (10/2)(5+6) = 55, k=1 10·8, k=2 10·4, k=3 (10/4)·2
    np.testing.assert_allclose(r.core_stress_hydro[0], [55.0, 80.0, 40.0, 5.0])
    np.testing.assert_allclose(r.core_stress_contact[0], [5.0, 120.0, 60.0, 20.0])
    assert np.isnan(r.core_stress[1, 0]) and np.isnan(r.core_stress_hydro[1, 0])
    np.testing.assert_allclose(r.core_stress[1, 1:], [200.0, 100.0, 25.0])
    # the eq. (2) weights: N_0/N = 1 - n for k = 0, f_k for k >= 1; together the grouped
    # particles, i.e. every particle but the pair {6, 7}: 352 - 300 = 52
    w = np.concatenate([[1 - r.n[0]], r.f_k[0, 1:]])
    assert w[0] == pytest.approx(0.2) and np.nansum(w * r.core_stress[0]) == pytest.approx(52.0)
    # P(σ̄^0) integrates to the fraction of frames with a particle of Z_i = 0 (1 of 2)
    stats = RunStatistics(discard_strain=0).compute(r)
    dens, edges = stats.distribution("core_stress", k=0, bins=4)
    assert (dens * np.diff(edges)).sum() == pytest.approx(0.5)
    assert stats.mean["core_stress"][0] == pytest.approx(60.0)
    # whole-network coreness: the pair has coreness 1 and joins k = 1: (10/3)(20+100+200)
    rn = analyze(_lcc_pair_isolated(), backend, coreness_scope="network")
    np.testing.assert_allclose(rn.core_stress[0], [60.0, 3200.0 / 3, 100.0, 25.0])
    np.testing.assert_allclose(rn.core_stress[1], [np.nan, 10.0 / 5 * 332.0, 100.0, 25.0])


# -- kernels against independent implementations -------------------------------------------
edge_lists = st.integers(2, 40).flatmap(
    lambda n: st.tuples(st.just(n), st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=120)))


def _clean(n, raw):
    es = sorted({(min(a, b), max(a, b)) for a, b in raw if a != b})
    e = np.array(es, dtype=np.int64).reshape(-1, 2)
    return np.ascontiguousarray(e[:, 0]), np.ascontiguousarray(e[:, 1])


@settings(max_examples=150, deadline=None)
@given(edge_lists)
def test_core_numbers_match_peeling_and_networkx(g):
    n, raw = g
    ei, ej = _clean(n, raw)
    bz = K.core_numbers(n, ei, ej)
    assert bz.tolist() == core_numbers_peeling(n, ei, ej).tolist()
    G = nx.Graph()
    G.add_nodes_from(range(n))
    G.add_edges_from(zip(ei.tolist(), ej.tolist()))
    ref = nx.core_number(G)
    assert bz.tolist() == [ref[v] for v in range(n)]


@settings(max_examples=150, deadline=None)
@given(edge_lists)
def test_bfs_and_union_find_labels_agree(g):
    n, raw = g
    ei, ej = _clean(n, raw)
    a = connected_components(n, ei, ej)
    b = union_find_components(n, ei, ej)
    assert a.tolist() == b.tolist()
    # canonical: first appearance of labels is 0, 1, 2, ...
    _, first = np.unique(a, return_index=True)
    assert a[np.sort(first)].tolist() == list(range(a.max() + 1))


def test_build_csr_error_codes():
    e = lambda *p: np.array(p, dtype=np.int64)  # noqa: E731
    assert K.build_csr(3, e(0, 1), e(1, 2))[2] == K.ERR_OK
    assert K.build_csr(3, e(0, 1), e(1, 3))[2:] == (K.ERR_RANGE, 1)
    assert K.build_csr(3, e(0, 1), e(1, 1))[2:] == (K.ERR_SELF, 1)
    assert K.build_csr(3, e(0, 1, 0), e(1, 2, 1))[2:] == (K.ERR_DUP, 2)
