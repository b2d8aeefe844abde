"""igraph backend for shearnet's frictional contact network analysis (plugin)."""
from __future__ import annotations

import igraph
import numpy as np

from shearnet.analysis.backends import GraphBackend
from shearnet.analysis.kernels import canonical_labels
from shearnet.plugins import hookimpl

__version__ = "0.1.0"


class IgraphBackend(GraphBackend):
    """Graph algorithms by igraph (C core): components, coreness, BFS."""

    name = "igraph"

    def build(self, n, ei, ej):
        edges = np.column_stack([np.asarray(ei, np.int64), np.asarray(ej, np.int64)])
        return igraph.Graph(n=int(n), edges=edges.tolist())

    def components(self, g, mask=None):
        n = g.vcount()
        labels = np.full(n, -1, np.int64)
        # GraphBase.connected_components returns the membership list directly (the
        # Graph method wraps it in a VertexClustering, which costs more than the search)
        if mask is None:
            labels[:] = igraph.GraphBase.connected_components(g)
        else:
            vids = np.flatnonzero(mask)
            if len(vids):
                h = g.induced_subgraph(vids.tolist())  # keeps the order of vids (sorted)
                labels[vids] = igraph.GraphBase.connected_components(h)
        return canonical_labels(labels)

    def core_numbers(self, g):
        return np.asarray(g.coreness(), dtype=np.int64)

    def bfs_tree(self, g, root):
        order, _layers, parents = g.bfs(int(root))
        parent = np.asarray(parents, dtype=np.int64)
        parent[int(root)] = -1
        return np.asarray(order, dtype=np.int64), parent


@hookimpl
def shearnet_register(registry):
    registry.add("graph_backend", IgraphBackend)
