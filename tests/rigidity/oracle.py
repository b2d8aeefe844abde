"""Independent dense references for the rigidity tests: the rigidity matrix written directly
from the constraint equations (normal / tangent basis, numpy cross products), its SVD nullity,
and rigid clusters from an orthonormal SVD null basis (union–find with networkx)."""
from __future__ import annotations

import networkx as nx
import numpy as np

from shearnet.analysis import Frame


def min_image(d, box, offset):
    d = d.copy()
    if d[2] > box[2] / 2:
        d[2] -= box[2]
        d[0] -= offset
    elif d[2] < -box[2] / 2:
        d[2] += box[2]
        d[0] += offset
    d[0] -= box[0] * np.round(d[0] / box[0])
    d[1] -= box[1] * np.round(d[1] / box[1])
    return d


def tangents(n):
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def dense_matrix(frame: Frame, states=(1, 2, 3), dim=3, rolling=False):
    """Rows: n·ΔU for every counted contact; for sticking ones t_k·(ΔU − (ℓ_iΩ_i + ℓ_jΩ_j) × n)."""
    N = frame.n
    d = 6 if dim == 3 else 3
    rows, seps = [], []
    for (i, j), s in zip(frame.pairs, frame.state):
        if s not in states:
            continue
        sep = min_image(frame.positions[j] - frame.positions[i], frame.box, frame.le_offset)
        if dim == 2:
            sep[1] = 0.0
        r = np.linalg.norm(sep)
        n = sep / r
        ai, aj = frame.radii[i], frame.radii[j]
        li, lj = ai * r / (ai + aj), aj * r / (ai + aj)
        seps.append((i, j, sep))

        def row(t, with_rot):
            w = np.zeros(6 * N)
            w[6 * i:6 * i + 3] = -t
            w[6 * j:6 * j + 3] = t
            if with_rot:  # t·((ℓ_iΩ_i + ℓ_jΩ_j) × n) = (ℓ_iΩ_i + ℓ_jΩ_j)·(n × t)
                w[6 * i + 3:6 * i + 6] = -li * np.cross(n, t)
                w[6 * j + 3:6 * j + 6] = -lj * np.cross(n, t)
            return w

        rows.append(row(n, False))
        if s == 2:
            if dim == 3:
                for t in tangents(n):
                    rows.append(row(t, True))
                if rolling:
                    for t in tangents(n):
                        w = np.zeros(6 * N)
                        w[6 * i + 3:6 * i + 6] = -t
                        w[6 * j + 3:6 * j + 6] = t
                        rows.append(w)
            else:
                rows.append(row(np.cross([0, 1.0, 0], n), True))
    A = np.array(rows).reshape(-1, 6 * N)
    if dim == 2:  # keep U_x, U_z, Ω_y
        keep = (6 * np.arange(N)[:, None] + np.array([0, 2, 4])).ravel()
        A = A[:, keep]
    return A, seps


def svd_counts(A, ncols, rel=1e-9):
    """(rank, nullity, gap): rank by singular values > rel·σ_max; gap = σ_r / σ_{r+1}."""
    if A.shape[0] == 0:
        return 0, ncols, np.inf
    U, s, Vt = np.linalg.svd(A)
    r = int((s > rel * s[0]).sum())
    full = np.zeros(ncols)
    full[:len(s)] = s
    gap = s[r - 1] / full[r] if r < ncols and full[r] > 0 else np.inf
    return r, ncols - r, gap


def svd_null_basis(A, ncols, rel=1e-9):
    if A.shape[0] == 0:
        return np.eye(ncols)
    U, s, Vt = np.linalg.svd(A)
    r = int((s > rel * s[0]).sum())
    return Vt[r:].T


def oracle_clusters(frame: Frame, A, seps, dim=3, tol=1e-7):
    """Rigid clusters (≥ 2 particles, canonical labels) from contacts whose two particles move
    rigidly in every null vector of an orthonormal basis."""
    N = frame.n
    d = 6 if dim == 3 else 3
    K = svd_null_basis(A, d * N)
    g = nx.Graph()
    g.add_nodes_from(range(N))
    for i, j, s in seps:
        if dim == 3:
            Ui, Oi = K[6 * i:6 * i + 3], K[6 * i + 3:6 * i + 6]
            Uj, Oj = K[6 * j:6 * j + 3], K[6 * j + 3:6 * j + 6]
            du = Uj - Ui - np.cross(Oi, s, axisa=0, axisc=0)
            dev = max(np.abs(Oj - Oi).max(), np.abs(du).max())
        else:
            Ui, oi = K[3 * i:3 * i + 2], K[3 * i + 2]
            Uj, oj = K[3 * j:3 * j + 2], K[3 * j + 2]
            du = Uj - Ui - np.outer([s[2], -s[0]], oi)
            dev = max(np.abs(oj - oi).max(), np.abs(du).max())
        if dev < tol:
            g.add_edge(i, j)
    lab = np.full(N, -1)
    comps = sorted((c for c in nx.connected_components(g) if len(c) >= 2), key=min)
    for k, c in enumerate(comps):
        lab[list(c)] = k
    return lab
