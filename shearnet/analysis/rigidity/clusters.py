"""Rigid clusters from null vectors of the rigidity matrix (issue 15, docs/rigidity.md).

Particles i and j are in one rigid cluster when, in every motion of the null space, they move
as one rigid body: ``Ω_i = Ω_j`` and ``U_j − U_i = Ω_i × (x_j − x_i)``. The test is made on
``q`` random null vectors (a nonzero linear map vanishes on a random vector with probability
zero), in two stages:

1. every counted contact is tested with its own minimum-image separation (so the result does
   not depend on the Lees–Edwards image); union–find over the rigid contacts gives *pieces*;
2. pieces of one connected component with equal rotations in every sample are merged if their
   translations agree for some lattice image of their separation: rigidity can be transmitted
   by particles whose centres are held but which spin freely (a sphere pressed by sliding
   contacts), so a rigid cluster need not be connected through its own contacts.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ...errors import InputFileError
from ..kernels import ERR_OK, _build_csr_into, _components_bfs, _components_csr, build_csr, canonical_labels


@njit(cache=True)
def edge_deviation(d, ci, cj, sep, X, length):
    """Largest deviation from a common rigid motion of the two particles of every contact, over
    the columns of ``X`` (each scaled by its largest entry): ``max(|ΔΩ| ℓ, |U_j − U_i − Ω_i × s|)``
    with ``ℓ = length`` (a particle radius) making rotations velocities."""
    m = ci.shape[0]
    q = X.shape[1]
    scale = np.zeros(q)
    for t in range(q):
        s = 0.0
        for r in range(X.shape[0]):
            a = abs(X[r, t])
            if a > s:
                s = a
        scale[t] = s if s > 0 else 1.0
    dev = np.zeros(m)
    for k in range(m):
        i = ci[k]
        j = cj[k]
        sx = sep[k, 0]
        sy = sep[k, 1]
        sz = sep[k, 2]
        worst = 0.0
        for t in range(q):
            if d == 6:
                oix, oiy, oiz = X[6 * i + 3, t], X[6 * i + 4, t], X[6 * i + 5, t]
                dox = X[6 * j + 3, t] - oix
                doy = X[6 * j + 4, t] - oiy
                doz = X[6 * j + 5, t] - oiz
                ux = X[6 * j, t] - X[6 * i, t] - (oiy * sz - oiz * sy)
                uy = X[6 * j + 1, t] - X[6 * i + 1, t] - (oiz * sx - oix * sz)
                uz = X[6 * j + 2, t] - X[6 * i + 2, t] - (oix * sy - oiy * sx)
                dom = np.sqrt(dox * dox + doy * doy + doz * doz)
                du = np.sqrt(ux * ux + uy * uy + uz * uz)
            else:
                om = X[3 * i + 2, t]
                dom = abs(X[3 * j + 2, t] - om)
                # e_y × s = (s_z, 0, −s_x) in the (x, z) plane
                ux = X[3 * j, t] - X[3 * i, t] - om * sz
                uz = X[3 * j + 1, t] - X[3 * i + 1, t] + om * sx
                du = np.sqrt(ux * ux + uz * uz)
            v = max(dom * length, du) / scale[t]
            if v > worst:
                worst = v
        dev[k] = worst
    return dev


def component_labels(n, ei, ej):
    """Canonical component labels of the graph (ei, ej) (isolated nodes are their own), by the
    BFS kernel of the network analysis."""
    indptr, nbr, err, bad = build_csr(n, np.ascontiguousarray(ei), np.ascontiguousarray(ej))
    if err != ERR_OK:
        raise InputFileError(f"contact {bad} is a self-contact, a duplicate or out of range")
    labels = np.empty(n, np.int64)
    _components_csr(n, indptr, nbr, np.ones(n, np.bool_), labels, np.empty(n, np.int64))
    return labels


def union_pieces(n, ci, cj, rigid):
    """Canonical labels of the components of the rigid contacts (singletons included)."""
    return component_labels(n, ci[rigid], cj[rigid])


def unwrap_components(n, ci, cj, sep, pos):
    """Component labels of the counted contacts and positions unwrapped on their BFS trees
    (the LCC kernels of :mod:`shearnet.analysis.kernels`)."""
    m = len(ci)
    indptr = np.zeros(n + 1, np.int64)
    nbr = np.empty(2 * m, np.int64)
    slot = np.empty(2 * m, np.int64)
    _build_csr_into(n, m, ci, cj, indptr, nbr, slot, np.empty(n, np.int64))
    labels = np.empty(n, np.int64)
    u = np.zeros((n, 3))
    _components_bfs(n, indptr, nbr, np.ones(n, np.bool_), labels, np.empty(n, np.int64), True,
                    slot, ci, sep, pos, u)
    return labels, u


def _lattice(box, offset, span=2):
    r = np.arange(-span, span + 1)
    nx, ny, nz = np.meshgrid(r, r, r, indexing="ij")
    nx, ny, nz = nx.ravel(), ny.ravel(), nz.ravel()
    L = np.stack([nx * box[0] + nz * offset, ny * box[1], nz * box[2]], axis=1)
    return L[np.argsort(np.abs(L).sum(1), kind="stable")]


def merge_pieces(d, pieces, comp, u, X, box, offset, thr, length):
    """Stage 2 of the module docstring: merge pieces of one component that move rigidly together.

    ``pieces`` canonical piece labels, ``comp`` component labels, ``u`` unwrapped positions,
    ``X`` null samples. Returns the merged canonical labels and the smallest deviation seen
    among the pairs that were not merged (inf if none was compared).
    """
    n = len(pieces)
    npc = pieces.max() + 1 if n else 0
    rep = np.full(npc, n, np.int64)
    np.minimum.at(rep, pieces, np.arange(n))
    q = X.shape[1]
    scale = np.abs(X).max(axis=0)
    scale[scale == 0] = 1.0
    Xs = X / scale
    if d == 6:
        U = Xs.reshape(n, 6, q)[:, :3, :]
        Om = Xs.reshape(n, 6, q)[:, 3:, :]
    else:
        U = np.zeros((n, 3, q))
        Om = np.zeros((n, 3, q))
        x3 = Xs.reshape(n, 3, q)
        U[:, 0], U[:, 2] = x3[:, 0], x3[:, 1]
        Om[:, 1] = x3[:, 2]
    merged = np.arange(npc)
    closest = np.inf
    lat = None
    # candidates: pieces of one component whose rotation samples agree (sorted by a projection)
    sig = Om[rep].reshape(npc, -1)
    proj = sig @ np.random.default_rng(12345).standard_normal(sig.shape[1])
    key = np.lexsort((proj, comp[rep]))
    i0 = 0
    while i0 < npc:
        i1 = i0 + 1
        while (i1 < npc and comp[rep[key[i1]]] == comp[rep[key[i0]]]
               and abs(proj[key[i1]] - proj[key[i1 - 1]]) <= thr * length * 10):
            i1 += 1
        group = key[i0:i1]
        i0 = i1
        if len(group) < 2:
            continue
        heads: list[int] = []
        for g in group:
            a = rep[g]
            for h in heads:
                b = rep[h]
                dom = np.abs(Om[a] - Om[b]).max() * length
                if dom > thr:
                    closest = min(closest, dom)
                    continue
                rel = u[b] - u[a]
                best = np.inf
                if lat is None:
                    lat = _lattice(box, offset)
                for m in lat:
                    r = rel + m
                    du = U[b] - U[a] - np.cross(Om[a], r, axisa=0, axisb=0, axisc=0)
                    best = min(best, np.abs(du).max())
                    if best <= thr:
                        break
                if best <= thr:
                    merged[g] = merged[h]
                    break
                closest = min(closest, best)
            else:
                heads.append(g)
    lab = merged[pieces]
    return canonical_labels(lab.astype(np.int64)), closest
