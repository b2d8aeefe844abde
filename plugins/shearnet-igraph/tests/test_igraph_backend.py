"""The igraph backend: registration, primitives, identity with the numba backend."""
from __future__ import annotations

import numpy as np
import pytest

igraph = pytest.importorskip("igraph")

from shearnet.analysis import Frame, Frames, NetworkAnalysis, analyze  # noqa: E402
from shearnet.analysis.backends import NumbaBackend, get_backend  # noqa: E402
from shearnet.plugins import Registry  # noqa: E402
from shearnet_igraph import IgraphBackend  # noqa: E402


@pytest.fixture(autouse=True)
def registry_with_plugins():
    """shearnet's own suite builds registries without entry points; these tests opt in."""
    from shearnet import plugins

    reg = Registry(load_entry_points=True)
    if hasattr(plugins, "use_registry"):
        with plugins.use_registry(reg):
            yield reg
    else:  # pragma: no cover - older shearnet
        yield reg


def _frame(n, edges, states=None, **kw):
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    return Frame(positions=None, radii=None, box=(10, 10, 10), pairs=edges,
                 state=np.full(len(edges), 2) if states is None else states, n=n, **kw)


def test_registered_through_the_entry_point():
    reg = Registry()
    assert reg.get("graph_backend", "igraph") is IgraphBackend
    assert isinstance(get_backend("igraph"), IgraphBackend)


def test_primitives():
    be = IgraphBackend()
    g = be.build(6, np.array([4, 0, 1]), np.array([5, 1, 2]))
    assert be.components(g).tolist() == [0, 0, 0, 1, 2, 2]
    assert be.components(g, np.array([0, 1, 1, 1, 1, 1], bool)).tolist() == [-1, 0, 0, 1, 2, 2]
    assert be.core_numbers(g).tolist() == [1, 1, 1, 0, 1, 1]
    order, parent = be.bfs_tree(g, 1)
    assert sorted(order.tolist()) == [0, 1, 2] and parent[1] == -1 and parent[0] == 1 and parent[2] == 1


def test_triangle_with_tail_and_export():
    f = _frame(5, [(0, 1), (1, 2), (2, 0), (2, 3)])
    r = analyze(f, IgraphBackend())
    assert r.coreness[0].tolist() == [2, 2, 2, 1, 0]
    assert r.lcc_size[0] == 4
    g = f.to_igraph()
    assert g.vcount() == 5 and g.coreness() == [2, 2, 2, 1, 0]


def test_identical_to_numba_on_random_geometric_frames():
    rng = np.random.default_rng(3)
    frames = []
    L = 8.0
    for t in range(5):
        n = 250
        pos = rng.uniform(0, L, (n, 3))
        d = pos[:, None, :] - pos[None, :, :]
        d -= L * np.round(d / L)
        close = np.triu((d**2).sum(-1) < 1.4**2, 1)
        pairs = np.argwhere(close)
        frames.append(Frame(positions=pos, radii=np.ones(n), box=(L, L, L), pairs=pairs,
                            state=rng.choice([1, 2, 3], len(pairs)), le_offset=0.0, strain=0.1 * t))
    fr = Frames.from_frames(frames)
    ref = analyze(fr, NumbaBackend())
    assert ref.max_coreness.max() >= 2
    analyze(fr, IgraphBackend()).assert_equal(ref)
    NetworkAnalysis(backend="igraph").compute(fr).result.assert_equal(ref)
