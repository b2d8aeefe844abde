"""Shared builders for the network-analysis tests."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from shearnet.analysis import kernels as K
from shearnet.analysis.frames import Frame, Frames
from shearnet.boundary.lees_edwards import pair_separations, wrap_positions

from data import reference_dir

REF = reference_dir() / "lfdem-clm-N500"
CHECK = reference_dir() / "lfdem-check"


def graph_frame(n, edges, states=None, **kw) -> Frame:
    """A frame with only a graph (no positions): all edges frictional unless ``states``."""
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if states is None:
        states = np.full(len(edges), 2)
    return Frame(positions=kw.pop("positions", None), radii=None, box=kw.pop("box", (10.0, 10.0, 10.0)),
                 pairs=edges, state=states, n=n, **kw)


def contact_pairs(pos, box, offset, cut):
    """All pairs closer than ``cut`` (Lees–Edwards minimum image), i < j."""
    n = len(pos)
    ii, jj = np.triu_indices(n, 1)
    d, _ = pair_separations(pos, ii.astype(np.int64), jj.astype(np.int64), np.asarray(box, float), float(offset))
    close = np.einsum("ij,ij->i", d, d) < cut * cut
    return np.column_stack([ii[close], jj[close]])


def random_frames(n=300, T=8, seed=0, L=10.0, cut=1.45, p_fric=0.7, stress=True) -> Frames:
    """Random sheared frames with geometric contacts; states 1 (frictionless), 2, 3, 0."""
    rng = np.random.default_rng(seed)
    box = np.array([L, L, L])
    frames = []
    for t in range(T):
        pos = rng.uniform(0, L, (n, 3))
        off = float(rng.uniform(0, L))
        wrap_positions(pos, box, off, np.empty((0, 3)), 0.0)
        pairs = contact_pairs(pos, box, off, cut)
        st = rng.choice([0, 1, 2, 3], size=len(pairs), p=[0.05, 0.95 - p_fric, p_fric / 2, p_fric / 2])
        kw = {}
        if stress:
            kw = dict(stress=rng.normal(size=(n, 6)), stress_hydro=rng.normal(size=(n, 6)),
                      stress_contact=rng.normal(size=(n, 6)))
        frames.append(Frame(positions=pos, radii=np.ones(n), box=box, pairs=pairs, state=st,
                            le_offset=off, strain=0.01 * t, **kw))
    return Frames.from_frames(frames)


def er_edges(n, c, seed):
    """Erdős–Rényi G(n, m = c n / 2) edge list (no self-loops, no duplicates)."""
    rng = np.random.default_rng(seed)
    m = int(round(c * n / 2))
    e = rng.integers(0, n, size=(int(m * 1.02) + 100, 2))
    e = e[e[:, 0] != e[:, 1]]
    e = np.sort(e, axis=1)
    key = e[:, 0] * n + e[:, 1]
    _, first = np.unique(key, return_index=True)
    e = e[np.sort(first)][:m]
    assert len(e) == m
    return np.ascontiguousarray(e[:, 0]), np.ascontiguousarray(e[:, 1])




def write_run_h5(path, frames: Frames, *, phi=0.56, rate=0.1, rheology=True):
    """A shearnet run file with the layout of docs/format.md (what the engine writes)."""
    import h5py

    T = len(frames)
    with h5py.File(path, "w") as h5:
        h5.attrs.update(format="shearnet-run", format_version=1, box=frames.box, N=frames.n, phi=phi,
                        rate_in_force_units=rate, force_unit="cl", closed_cleanly=1)
        h5.create_dataset("particles/radius", data=frames.radii if frames.radii is not None else np.ones(frames.n))
        g = h5.create_group("frames")
        g["strain"] = frames.strain
        g["time"] = frames.strain / rate
        g["shear_rate"] = np.full(T, rate)
        g["le_offset"] = frames.le_offset
        g["positions"] = frames.positions
        for part, key in (("total", "particle_stress"), ("hydro", "particle_stress_hydro"),
                          ("contact", "particle_stress_contact")):
            if part in frames.stress:
                g[key] = frames.stress[part]
        g["contacts/pairs"] = frames.pairs.astype(np.int32)
        g["contacts/state"] = frames.state.astype(np.int8)
        g["contacts/offsets"] = frames.offsets
        g["contacts/normal_force"] = np.ones(len(frames.pairs))
        g.attrs["n_committed"] = T  # the writer's committed lengths (docs/format.md)
        g["contacts"].attrs["n_committed"] = len(frames.pairs)
        r = h5.create_group("rheology")
        r.attrs["n_committed"] = T if rheology else 0
        if rheology:
            r["strain"] = frames.strain
            r["shear_rate"] = np.full(T, rate)
            st = np.zeros((T, 6))
            st[:, 2] = rate * (1 + np.arange(T))
            r["stress"] = st
            r["viscosity"] = st[:, 2] / rate
            r["frictional_contacts_per_particle"] = np.arange(T, dtype=float)



# -- independent kernels the tests cross-check the analysis against -------------------------
@njit(cache=True)
def connected_components(n, ei, ej):
    """Canonical component label of every node (isolated nodes are their own component)."""
    indptr, nbr, err, bad = K.build_csr(n, ei, ej)
    labels = np.empty(n, dtype=np.int64)
    if err != K.ERR_OK:
        labels[:] = -1
        return labels
    allowed = np.ones(n, dtype=np.bool_)
    queue = np.empty(n, dtype=np.int64)
    K._components_csr(n, indptr, nbr, allowed, labels, queue)
    return labels


@njit(cache=True)
def union_find_components(n, ei, ej):
    """Canonical labels by union–find (path halving, union by size); cross-check of BFS."""
    parent = np.arange(n)
    size = np.ones(n, dtype=np.int64)
    for e in range(ei.shape[0]):
        a = ei[e]
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        b = ej[e]
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        if a == b:
            continue
        if size[a] < size[b]:
            a, b = b, a
        parent[b] = a
        size[a] += size[b]
    roots = np.empty(n, dtype=np.int64)
    for v in range(n):
        r = v
        while parent[r] != r:
            r = parent[r]
        roots[v] = r
    return K.canonical_labels(roots)


# ---------------------------------------------------------------------------------------
# k-core decomposition (peeling level by level, O(k_max n + m))
# ---------------------------------------------------------------------------------------


@njit(cache=True)
def core_numbers_peeling(n, ei, ej):
    """Coreness by the paper's literal pruning procedure (repeatedly remove degree < k).

    O(k_max · m); used only to cross-check :func:`core_numbers` in tests.
    """
    indptr, nbr, err, bad = K.build_csr(n, ei, ej)
    core = np.zeros(n, dtype=np.int64)
    alive = np.ones(n, dtype=np.bool_)
    deg = np.empty(n, dtype=np.int64)
    for v in range(n):
        deg[v] = indptr[v + 1] - indptr[v]
    k = 1
    remaining = n
    while remaining > 0:
        changed = True
        while changed:
            changed = False
            for v in range(n):
                if alive[v] and deg[v] < k:
                    alive[v] = False
                    remaining -= 1
                    core[v] = k - 1
                    changed = True
                    for p in range(indptr[v], indptr[v + 1]):
                        u = nbr[p]
                        if alive[u]:
                            deg[u] -= 1
        k += 1
    return core


# ---------------------------------------------------------------------------------------
# Lees–Edwards unwrapping and percolation
# ---------------------------------------------------------------------------------------
