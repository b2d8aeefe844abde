"""freud-style analysers, registry, on-the-fly writer, graph export."""
from __future__ import annotations

import h5py
import networkx as nx
import numpy as np
import pytest

from analysis_helpers import graph_frame, random_frames
from shearnet.analysis import (CoreStress, Degrees, KCore, LargestCluster, MolloyReed, NetworkAnalysis,
                               NetworkAnalysisWriter, NetworkResult, analyze)
from shearnet.errors import ConfigError, NotComputedError, PluginError
from shearnet.plugins import Registry, get_registry


def test_registry_has_backends_and_no_analyzer_kind():
    reg = get_registry()
    assert {"numba", "networkx"} <= set(reg.names("graph_backend"))
    with pytest.raises(PluginError, match="unknown plugin kind 'analyzer'"):  # analysers are built, not looked up
        reg.names("analyzer")
    reg2 = Registry(load_entry_points=False)
    assert "igraph" not in reg2.names("graph_backend")  # igraph comes only from the plugin
    with pytest.raises(PluginError, match="available: networkx, numba"):
        reg2.get("graph_backend", "igrph")


def test_igraph_plugin_registers_through_entry_point():
    import shearnet_igraph  # noqa: F401  (installed by `make`)
    reg = Registry()
    entry = [e for e in reg.entries("graph_backend") if e.name == "igraph"][0]
    assert entry.source == "shearnet-igraph"


@pytest.mark.parametrize("cls", [Degrees, MolloyReed, LargestCluster, KCore, CoreStress, NetworkAnalysis])
def test_results_raise_before_compute(cls):
    a = cls()
    prop = {Degrees: "Z", MolloyReed: "s", LargestCluster: "fraction", KCore: "coreness",
            CoreStress: "total", NetworkAnalysis: "f_k"}[cls]
    with pytest.raises(NotComputedError, match="compute"):
        getattr(a, prop)
    assert a.compute(graph_frame(4, [(0, 1)])) is a
    getattr(a, prop)


def test_params_round_trip_and_validation():
    a = KCore(backend="networkx", coreness_scope="network")
    assert a.params() == {"backend": "networkx", "coreness_scope": "network", "frictional_states": (2, 3)}
    assert KCore.from_params(a.params()) == a
    with pytest.raises(ConfigError, match="unknown parameter"):
        KCore.from_params({"bakend": "numba"})
    with pytest.raises(ConfigError, match="coreness_scope"):
        KCore(coreness_scope="everything")
    assert KCore.from_params({"backend": "numba"}) == KCore()


def test_single_frame_and_batch_shapes():
    fr = random_frames(n=150, T=4, seed=7)
    batch = NetworkAnalysis().compute(fr)
    one = NetworkAnalysis().compute(fr[2])
    assert batch.coreness.shape == (4, 150) and one.coreness.shape == (150,)
    np.testing.assert_array_equal(one.coreness, batch.coreness[2])
    assert one.Z == pytest.approx(batch.Z[2]) and one.extent.shape == (3,)
    np.testing.assert_allclose(one.total, batch.total[2, : len(one.total)], equal_nan=True)
    k = KCore().compute(fr)
    assert k.core_cluster_sizes(1, t=2).sum() == batch.size[2]


def test_degree_distribution_normalised_by_NT():
    fr = random_frames(n=100, T=3, seed=8)
    d = Degrees().compute(fr)
    p = d.degree_distribution
    assert p.sum() == pytest.approx(1.0)
    assert p[0] == pytest.approx(np.mean(d.degree == 0))
    assert (np.arange(len(p)) * p).sum() == pytest.approx(d.Z.mean())


def test_frictional_states_parameter():
    f = graph_frame(3, [(0, 1), (1, 2)], states=[1, 2])
    assert Degrees().compute(f).Z == pytest.approx(2 / 3)
    assert Degrees(frictional_states=(1, 2, 3)).compute(f).Z == pytest.approx(4 / 3)


def test_on_the_fly_writer_equals_batch(tmp_path):
    fr = random_frames(n=120, T=7, seed=9)
    w = NetworkAnalysisWriter(chunk=3)
    for f in fr:
        w.on_frame(f)
    assert w.n_frames == 7
    ref = analyze(fr)
    path = tmp_path / "run.h5"
    with h5py.File(path, "w") as h5:
        h5.create_group("frames").create_dataset("keep", data=[1, 2, 3])
        res = w.finalize(h5)
        with pytest.raises(Exception, match="already exists"):
            w.finalize(h5)
    res.assert_equal(ref)
    with h5py.File(path) as h5:
        NetworkResult.read(h5).assert_equal(ref)
        assert h5["frames/keep"][()].tolist() == [1, 2, 3]
        # the averaging rule: strain >= min(1, end/2); frames at strain 0.00 ... 0.06
        assert h5["analysis/stats"].attrs["averaged_from"] == pytest.approx(0.03)
        assert h5["analysis/stats"].attrs["n_frames"] == 4
        assert h5["analysis/stats"].attrs["mean_Z"] == pytest.approx(ref.Z[3:].mean(), rel=1e-15)
    with pytest.raises(NotComputedError):
        NetworkAnalysisWriter().result


@pytest.mark.entry_points
def test_export_networkx_and_igraph():
    f = graph_frame(5, [(0, 1), (1, 2), (2, 0), (2, 3), (3, 4)], states=[2, 3, 2, 2, 1],
                    positions=np.arange(15, dtype=float).reshape(5, 3))
    g = f.to_networkx()
    assert g.number_of_nodes() == 5 and g.number_of_edges() == 4
    assert nx.core_number(g) == {0: 2, 1: 2, 2: 2, 3: 1, 4: 0}
    assert g.nodes[1]["pos"] == (3.0, 4.0, 5.0) and g.edges[0, 1]["state"] == 2
    import shearnet_igraph  # noqa: F401  (installed by `make`)
    ig = f.to_igraph()
    assert ig.vcount() == 5 and ig.ecount() == 4 and ig.coreness() == [2, 2, 2, 1, 0]
