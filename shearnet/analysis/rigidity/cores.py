"""Constraint-counting cores (issue 15 item 3).

The constraint degree of particle i is ``c_i = Σ_{contacts e of i} w_e`` with ``w_e`` the
number of velocity constraints contact e imposes: 3D sticking 3, sliding or frictionless 1;
2D sticking 2, else 1 (docs/rigidity.md). The constraint k-core is the largest subgraph in
which every particle has ``c_i ≥ k``; the constraint coreness of i is the largest such k. It is
computed exactly by peeling (Batagelj–Zaversnik for a monotone vertex function): repeatedly
remove a particle of smallest current constraint degree; its coreness is the largest degree
seen at removal so far. Reference implementations: the literal level-by-level pruning on a
networkx graph and igraph's coreness of the multigraph with w_e parallel edges.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ...errors import InputFileError
from ..frames import Frame
from ..kernels import ERR_OK, build_csr
from .frame import RigidityOptions

STICK = 2


def constraint_weights(state: np.ndarray, dim: int = 3) -> np.ndarray:
    """Constraints per contact: ``dim`` for sticking (state 2) in 3D (3) and 2D (2), else 1."""
    return np.where(np.asarray(state) == STICK, 3 if dim == 3 else 2, 1).astype(np.int64)


@njit(cache=True)
def _constraint_cores(n, indptr, nbr, wadj):
    deg = np.zeros(n, dtype=np.int64)
    for v in range(n):
        s = 0
        for p in range(indptr[v], indptr[v + 1]):
            s += wadj[p]
        deg[v] = s
    dmax = 0
    for v in range(n):
        if deg[v] > dmax:
            dmax = deg[v]
    # bucket queue with lazy entries: a particle is re-filed whenever its degree drops
    cap = n + indptr[n] + 1
    bnext = np.empty(cap, dtype=np.int64)
    bnode = np.empty(cap, dtype=np.int64)
    bhead = np.full(dmax + 1, -1, dtype=np.int64)
    nb = 0
    for v in range(n):
        bnode[nb] = v
        bnext[nb] = bhead[deg[v]]
        bhead[deg[v]] = nb
        nb += 1
    removed = np.zeros(n, dtype=np.bool_)
    core = np.zeros(n, dtype=np.int64)
    k = 0
    level = 0
    done = 0
    while done < n:
        while bhead[level] < 0:
            level += 1
        e = bhead[level]
        bhead[level] = bnext[e]
        v = bnode[e]
        if removed[v] or deg[v] != level:
            continue  # stale entry
        removed[v] = True
        done += 1
        if level > k:
            k = level
        core[v] = k
        for p in range(indptr[v], indptr[v + 1]):
            u = nbr[p]
            if removed[u]:
                continue
            deg[u] -= wadj[p]
            bnode[nb] = u
            bnext[nb] = bhead[deg[u]]
            bhead[deg[u]] = nb
            nb += 1
            if deg[u] < level:
                level = deg[u]
    return core


def frame_constraint_coreness(frame: Frame, options: RigidityOptions, attrs=None) -> np.ndarray:
    """Constraint coreness of every particle of ``frame``, over the contacts whose state
    ``options.states`` counts (the contacts of the rigidity matrix), weighted for its dimension."""
    st = frame.state
    sel = np.isin(st, options.states)
    w = constraint_weights(st[sel], options.dimension(frame, attrs))
    return constraint_core_numbers(frame.n, frame.pairs[sel, 0], frame.pairs[sel, 1], w)


def constraint_core_numbers(n: int, ei: np.ndarray, ej: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Constraint coreness of every particle (numba; module docstring)."""
    ei = np.ascontiguousarray(ei, np.int64)
    ej = np.ascontiguousarray(ej, np.int64)
    indptr, nbr, err, bad = build_csr(n, ei, ej)
    if err != ERR_OK:
        raise InputFileError(f"contact {bad} ({ei[bad]}, {ej[bad]}) is a self-contact, a duplicate "
                             f"or out of range")
    wadj = _adjacency_weights(n, ei, ej, np.ascontiguousarray(w, np.int64), indptr)
    return _constraint_cores(n, indptr, nbr, wadj)


@njit(cache=True)
def _adjacency_weights(n, ei, ej, w, indptr):
    """Weights in the CSR order of :func:`build_csr` (edges listed in order at both ends)."""
    fill = indptr[:n].copy()
    wadj = np.empty(indptr[n], dtype=np.int64)
    for e in range(ei.shape[0]):
        wadj[fill[ei[e]]] = w[e]
        fill[ei[e]] += 1
        wadj[fill[ej[e]]] = w[e]
        fill[ej[e]] += 1
    return wadj


def constraint_cores_pruning(n: int, ei, ej, w) -> np.ndarray:
    """Reference: for k = 1, 2, ... remove every particle with constraint degree < k until none
    is left (networkx graph, edge attribute ``w``); coreness = last k survived."""
    import networkx as nx

    g = nx.Graph()
    g.add_nodes_from(range(n))
    for a, b, c in zip(ei, ej, w):
        g.add_edge(int(a), int(b), w=int(c))
    core = np.zeros(n, np.int64)
    k = 0
    while g.number_of_nodes():
        k += 1
        while True:
            low = [v for v in g if g.degree(v, weight="w") < k]
            if not low:
                break
            g.remove_nodes_from(low)
        for v in g:
            core[v] = k
    return core


def constraint_cores_igraph(n: int, ei, ej, w) -> np.ndarray:
    """Reference: igraph's coreness of the multigraph with ``w_e`` parallel edges per contact."""
    import igraph

    edges = np.repeat(np.stack([ei, ej], 1), np.asarray(w, np.int64), axis=0)
    g = igraph.Graph(n=n, edges=edges.tolist())
    return np.asarray(g.coreness(), np.int64)
