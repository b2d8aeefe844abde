"""Numba kernels of the frictional-contact-network analysis (paper §III–IV).

Arrays in, arrays out: the graph primitives of a run (:func:`primitives_range`, called by
:class:`~shearnet.analysis.backends.NumbaBackend`), the graph operations every backend shares
(:func:`canonical_labels`, the Lees–Edwards geometry) and the per-frame reductions of the measure
layer (:mod:`shearnet.analysis.measures`). Conventions:

* a graph is ``n`` nodes and two int arrays ``ei, ej`` of equal length (undirected edges);
* :func:`build_csr` turns it into a compressed adjacency (``indptr``, ``nbr``) and checks it
  (no self-loop, no duplicate edge, indices in range);
* component labels are *canonical*: components are numbered in the order of their smallest
  node, so every backend produces the same labels;
* Lees–Edwards geometry uses :func:`shearnet.boundary.lees_edwards.minimum_image`
  (flow x, gradient z, vorticity y; the image cell above is shifted by ``+offset`` in x).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..boundary.lees_edwards import minimum_image

#: error codes returned by :func:`build_csr` / :func:`primitives_range`
ERR_OK = 0
ERR_RANGE = 1
ERR_SELF = 2
ERR_DUP = 3


# ---------------------------------------------------------------------------------------
# graph construction
# ---------------------------------------------------------------------------------------
@njit(cache=True)
def build_csr(n, ei, ej):
    """Compressed adjacency of an undirected graph.

    Returns ``(indptr, nbr, err, bad)``: ``nbr[indptr[v]:indptr[v+1]]`` are the neighbours of
    ``v`` in the order the edges are listed; ``err`` is one of the ``ERR_*`` codes and ``bad``
    the index of the offending edge (-1 if none; for a duplicate, the later copy).
    """
    m = ei.shape[0]
    indptr = np.zeros(n + 1, dtype=np.int64)
    nbr = np.empty(2 * m, dtype=np.int64)
    slot = np.empty(2 * m, dtype=np.int64)
    err, bad = _build_csr_into(n, m, ei, ej, indptr, nbr, slot, np.empty(n, dtype=np.int64))
    if err == ERR_RANGE or err == ERR_SELF:
        return indptr, nbr[:0], err, bad
    return indptr, nbr, err, bad


# ---------------------------------------------------------------------------------------
# connected components (BFS in node order -> canonical labels)
# ---------------------------------------------------------------------------------------
@njit(cache=True)
def _components_csr(n, indptr, nbr, allowed, labels, queue):
    """Label the components of the subgraph induced by ``allowed`` (bool, n).

    Nodes outside ``allowed`` get label -1. Labels are canonical (order of smallest node).
    Returns the number of components; ``queue`` is scratch of length n.
    """
    none = np.empty(0, dtype=np.int64)
    xyz = np.empty((0, 3))
    return _components_bfs(n, indptr, nbr, allowed, labels, queue, False, none, none, xyz, xyz, xyz)


@njit(cache=True)
def canonical_labels(labels):
    """Renumber arbitrary component labels so that components are ordered by smallest node."""
    n = labels.shape[0]
    mx = 0
    for v in range(n):
        if labels[v] > mx:
            mx = labels[v]
    remap = np.full(mx + 1, -1, dtype=np.int64)
    out = np.empty(n, dtype=np.int64)
    nc = 0
    for v in range(n):
        lab = labels[v]
        if lab < 0:
            out[v] = -1
            continue
        if remap[lab] < 0:
            remap[lab] = nc
            nc += 1
        out[v] = remap[lab]
    return out


@njit(cache=True)
def _core_numbers_csr(n, indptr, nbr, deg, cur, queue):
    """Coreness of every node; ``deg`` (the degrees) is overwritten with it; returns k_max.

    Level k = 1, 2, …: every remaining node with residual degree ≤ k is queued; removing a
    node lowers its neighbours' residual degree, and one that drops to k joins the queue. The
    nodes removed at level k have coreness k (what remains is the (k + 1)-core). Each edge is
    seen twice in all and each level scans the nodes once: cheaper than the bucket sort of
    Batagelj–Zaversnik for the small k_max of contact networks (measured: docs/analysis.md).
    ``cur``, ``queue`` (n) are scratch.
    """
    alive = 0
    for v in range(n):
        if deg[v] > 0:
            cur[v] = deg[v]
            alive += 1
        else:
            cur[v] = -1  # removed
    km = 0
    k = 0
    while alive > 0:
        k += 1
        tail = 0
        for v in range(n):
            c = cur[v]
            if c >= 0 and c <= k:
                queue[tail] = v
                tail += 1
        head = 0
        while head < tail:
            v = queue[head]
            head += 1
            deg[v] = k
            cur[v] = -1
            for p in range(indptr[v], indptr[v + 1]):
                w = nbr[p]
                c = cur[w]
                if c > k:
                    cur[w] = c - 1
                    if c - 1 == k:
                        queue[tail] = w
                        tail += 1
        alive -= tail
        if tail > 0:
            km = k
    return km


@njit(cache=True)
def core_numbers(n, ei, ej):
    """Coreness (largest k such that the node is in the k-core) of every node."""
    indptr, nbr, err, bad = build_csr(n, ei, ej)
    core = np.zeros(n, dtype=np.int64)
    if err != ERR_OK:
        core[:] = -1
        return core
    for v in range(n):
        core[v] = indptr[v + 1] - indptr[v]
    _core_numbers_csr(n, indptr, nbr, core, np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64))
    return core


@njit(cache=True)
def bfs_tree(n, indptr, nbr, root):
    """Breadth-first order and parents of the component of ``root`` (parent[root] = -1)."""
    parent = np.full(n, -2, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    parent[root] = -1
    order[0] = root
    head = 0
    tail = 1
    while head < tail:
        v = order[head]
        head += 1
        for p in range(indptr[v], indptr[v + 1]):
            u = nbr[p]
            if parent[u] == -2:
                parent[u] = v
                order[tail] = u
                tail += 1
    return order[:tail], parent


@njit(cache=True)
def unwrap_tree(order, parent, pos, box, offset):
    """Unwrapped positions along a spanning tree: ``u[child] = u[parent] + d_min``.

    ``order`` lists the tree's nodes with every parent before its children; rows of ``u``
    for nodes not in the tree are NaN.
    """
    n = pos.shape[0]
    u = np.full((n, 3), np.nan)
    d = np.empty(3)
    for idx in range(order.shape[0]):
        v = order[idx]
        w = parent[v]
        if w < 0:
            for c in range(3):
                u[v, c] = pos[v, c]
            continue
        for c in range(3):
            d[c] = pos[v, c] - pos[w, c]
        minimum_image(d, box, offset)
        for c in range(3):
            u[v, c] = u[w, c] + d[c]
    return u


@njit(cache=True)
def _egcd(a, b):
    """(g, x, y) with a x + b y = g = gcd(a, b) >= 0."""
    x0, y0, x1, y1 = 1, 0, 0, 1
    while b != 0:
        q = a // b
        a, b = b, a - q * b
        x0, x1 = x1, x0 - q * x1
        y0, y1 = y1, y0 - q * y1
    if a < 0:
        return -a, -x0, -y0
    return a, x0, y0


@njit(cache=True)
def cluster_geometry(ei, ej, members, u, pos, box, offset):
    """:func:`component_geometry` of the cluster ``members`` (bool, n) unwrapped as ``u``
    (e.g. by :func:`unwrap_tree`); returns (extent (3), percolating (3))."""
    n = members.shape[0]
    labels = np.full(n, -1, dtype=np.int64)
    for v in range(n):
        if members[v]:
            labels[v] = 0
    m = ei.shape[0]
    sep = np.empty((m, 3))
    edge_separations(m, ei, ej, pos, box, offset, sep)
    extent = np.zeros(3)
    perc = np.zeros(3, dtype=np.bool_)
    component_geometry(n, m, ei, ej, labels, 0, u, sep, box, offset, extent, perc)
    return extent, perc


@njit(cache=True)
def _build_csr_into(n, m, ei, ej, indptr, nbr, slot, fill):
    """:func:`build_csr` of the first ``m`` edges into preallocated arrays, plus ``slot``, the
    edge index of every adjacency entry (``indptr``: n + 1, ``nbr``/``slot``: >= 2 m, ``fill``:
    n); returns ``(err, bad)``."""
    for v in range(n + 1):
        indptr[v] = 0
    for e in range(m):
        a = ei[e]
        b = ej[e]
        if a < 0 or b < 0 or a >= n or b >= n:
            return ERR_RANGE, e
        if a == b:
            return ERR_SELF, e
        indptr[a + 1] += 1
        indptr[b + 1] += 1
    for v in range(n):
        indptr[v + 1] += indptr[v]
        fill[v] = indptr[v]
    for e in range(m):
        a = ei[e]
        b = ej[e]
        nbr[fill[a]] = b
        slot[fill[a]] = e
        fill[a] += 1
        nbr[fill[b]] = a
        slot[fill[b]] = e
        fill[b] += 1
    stamp = fill
    for v in range(n):
        stamp[v] = -1
    for v in range(n):
        for p in range(indptr[v], indptr[v + 1]):
            u = nbr[p]
            if stamp[u] == v:
                bad = slot[p]
                for q in range(indptr[v], p):
                    if nbr[q] == u and slot[q] > bad:
                        bad = slot[q]
                return ERR_DUP, bad
            stamp[u] = v
    return ERR_OK, -1


@njit(cache=True)
def edge_separations(m, ei, ej, pos, box, offset, sep):
    """``sep[e]`` = minimum-image ``x_j - x_i`` of the first ``m`` edges (``sep``: (≥ m, 3))."""
    hx = 0.5 * box[0]
    hy = 0.5 * box[1]
    hz = 0.5 * box[2]
    d = np.empty(3)
    for e in range(m):
        a = ei[e]
        b = ej[e]
        sx = pos[b, 0] - pos[a, 0]
        sy = pos[b, 1] - pos[a, 1]
        sz = pos[b, 2] - pos[a, 2]
        # contacts are short: a raw separation strictly within half a box side in every
        # component is its own minimum image, so minimum_image is needed only across a face
        if abs(sx) >= hx or abs(sy) >= hy or abs(sz) >= hz:
            d[0] = sx
            d[1] = sy
            d[2] = sz
            minimum_image(d, box, offset)
            sx = d[0]
            sy = d[1]
            sz = d[2]
        sep[e, 0] = sx
        sep[e, 1] = sy
        sep[e, 2] = sz


@njit(cache=True)
def _components_bfs(n, indptr, nbr, allowed, labels, queue, unwrap, slot, ei, sep, pos, u):
    """:func:`_components_csr`; with ``unwrap`` it also unwraps every component through the
    Lees–Edwards images on its BFS tree: ``u[root] = x_root``, ``u[w] = u[v] + s`` for the tree
    edge (v, w) with ``s`` its minimum-image separation ``sep`` (:func:`edge_separations`; the
    tree and ``u`` are those of :func:`bfs_tree` + :func:`unwrap_tree`: root = smallest node,
    neighbours in CSR order). ``slot`` maps adjacency entries to edges of ``ei``.
    """
    for v in range(n):
        labels[v] = -1
    nc = 0
    for r in range(n):
        if not allowed[r] or labels[r] >= 0:
            continue
        labels[r] = nc
        if unwrap:
            u[r, 0] = pos[r, 0]
            u[r, 1] = pos[r, 1]
            u[r, 2] = pos[r, 2]
        head = 0
        tail = 1
        queue[0] = r
        while head < tail:
            v = queue[head]
            head += 1
            for p in range(indptr[v], indptr[v + 1]):
                w = nbr[p]
                if not allowed[w] or labels[w] >= 0:
                    continue
                labels[w] = nc
                queue[tail] = w
                tail += 1
                if not unwrap:
                    continue
                e = slot[p]
                if ei[e] == v:  # the edge is listed as (v, w)
                    u[w, 0] = u[v, 0] + sep[e, 0]
                    u[w, 1] = u[v, 1] + sep[e, 1]
                    u[w, 2] = u[v, 2] + sep[e, 2]
                else:
                    u[w, 0] = u[v, 0] - sep[e, 0]
                    u[w, 1] = u[v, 1] - sep[e, 1]
                    u[w, 2] = u[v, 2] - sep[e, 2]
        nc += 1
    return nc


@njit(cache=True)
def component_geometry(n, m, ei, ej, labels, c, u, sep, box, offset, extent_t, perc_t):
    """Extent (fraction of box side, x y z) and percolation flags of component ``c``
    (``labels``) of the first ``m`` edges, unwrapped as ``u`` (e.g. by :func:`_components_bfs`).

    Every edge (i, j) of the component is checked: with ``s`` its minimum-image separation
    ``x_j - x_i`` (``sep``, :func:`edge_separations`), ``w = u_i + s - u_j`` must be a
    lattice vector of the sheared cell, ``(n_x L_x + n_z δ, n_y L_y, n_z L_z)``; these
    winding vectors generate the group G of images the cluster is connected to, so what
    follows does not depend on the spanning tree used for unwrapping:

    * z, y: the cluster percolates if some element of G has ``n_z ≠ 0`` (``n_y ≠ 0``);
    * x: if G holds an image in the *same layer of cells* (``n_z = 0``) with ``n_x ≠ 0``.
      (For ``n_z ≠ 0`` the x index depends on whether δ is taken in [0, L_x) or shifted by
      L_x, so it cannot define x percolation.) The layer part of G is found by integer
      elimination of the z index (extended Euclid), which leaves one z pivot ``P``.

    Extent: 1 along a percolating direction, else ``min(1, span/L)`` of the unwrapped
    coordinates; for x in a cluster that percolates along z only, the span is taken of
    ``x - (P_x/P_z) z`` (the frame sheared along the cluster's own winding vector, in which
    the unwrapped cluster is unique). Writes ``extent_t``, ``perc_t`` (3 each).
    """
    qx = 0.25 * box[0]
    qy = 0.25 * box[1]
    qz = 0.25 * box[2]
    ilx = 1.0 / box[0]
    ily = 1.0 / box[1]
    ilz = 1.0 / box[2]
    p0 = False
    p1 = False
    p2 = False
    have_pivot = False
    px = 0
    pz = 0
    cnt = 0
    for e in range(m):
        a = ei[e]
        if labels[a] != c:
            continue
        b = ej[e]
        cnt += 1
        dz = u[a, 2] + sep[e, 2] - u[b, 2]
        dy = u[a, 1] + sep[e, 1] - u[b, 1]
        dx = u[a, 0] + sep[e, 0] - u[b, 0]
        if abs(dz) < qz and abs(dy) < qy and abs(dx) < qx:
            continue  # w = 0 (tree edges, and every loop that closes within the cell)
        gz = np.int64(np.floor(dz * ilz + 0.5))
        gy = np.int64(np.floor(dy * ily + 0.5))
        gx = np.int64(np.floor((dx - gz * offset) * ilx + 0.5))
        if gy != 0:
            p1 = True
        if gz == 0:
            if gx != 0:
                p0 = True
            continue
        p2 = True
        if not have_pivot:
            have_pivot = True
            if gz < 0:
                gx, gz = -gx, -gz
            px, pz = gx, gz
            continue
        g, ca, cb = _egcd(pz, gz)
        kx = (gz // g) * px - (pz // g) * gx
        if kx != 0:
            p0 = True
        px, pz = ca * px + cb * gx, g
    for k in range(3):
        extent_t[k] = 0.0
        perc_t[k] = False
    if cnt == 0:
        return
    perc_t[0] = p0
    perc_t[1] = p1
    perc_t[2] = p2
    slope = 0.0
    if p2 and not p0 and have_pivot:
        slope = (px * box[0] + pz * offset) / (pz * box[2])
    lo0 = lo1 = lo2 = lo3 = np.inf
    hi0 = hi1 = hi2 = hi3 = -np.inf
    for v in range(n):
        if labels[v] != c:
            continue
        x = u[v, 0]
        y = u[v, 1]
        z = u[v, 2]
        xs = x - slope * z
        lo0, hi0 = min(lo0, x), max(hi0, x)
        lo1, hi1 = min(lo1, y), max(hi1, y)
        lo2, hi2 = min(lo2, z), max(hi2, z)
        lo3, hi3 = min(lo3, xs), max(hi3, xs)
    if p0:
        extent_t[0] = 1.0
    else:
        span = ((hi3 - lo3) if p2 else (hi0 - lo0)) / box[0]
        extent_t[0] = span if span < 1.0 else 1.0
    if p1:
        extent_t[1] = 1.0
    else:
        span = (hi1 - lo1) / box[1]
        extent_t[1] = span if span < 1.0 else 1.0
    if p2:
        extent_t[2] = 1.0
    else:
        span = (hi2 - lo2) / box[2]
        extent_t[2] = span if span < 1.0 else 1.0


@njit(cache=True)
def degree_histogram(degree, sel):
    """Counts of every degree value over the frames with ``sel[t]`` (``degree``: (T, N))."""
    md = 0
    for t in range(degree.shape[0]):
        if sel[t]:
            for v in range(degree.shape[1]):
                if degree[t, v] > md:
                    md = degree[t, v]
    h = np.zeros(md + 1, dtype=np.int64)
    for t in range(degree.shape[0]):
        if sel[t]:
            for v in range(degree.shape[1]):
                h[degree[t, v]] += 1
    return h


@njit(cache=True)
def _push_cluster(cl_frame, cl_k, cl_size, ncl, t, k, size):
    """Append one k-core cluster record, growing the arrays when full."""
    if ncl == cl_frame.shape[0]:
        cap = 2 * ncl
        a1 = np.empty(cap, dtype=np.int64)
        a2 = np.empty(cap, dtype=np.int64)
        a3 = np.empty(cap, dtype=np.int64)
        a1[:ncl] = cl_frame[:ncl]
        a2[:ncl] = cl_k[:ncl]
        a3[:ncl] = cl_size[:ncl]
        cl_frame, cl_k, cl_size = a1, a2, a3
    cl_frame[ncl] = t
    cl_k[ncl] = k
    cl_size[ncl] = size
    return cl_frame, cl_k, cl_size, ncl + 1


@njit(cache=True, nogil=True)
def primitives_range(t0, t1, graph, geom, flags, out):
    """The graph primitives of frames ``t0 <= t < t1``, written into ``out``.

    ``graph = (n, pairs, state, offsets, use_state)``: the contacts of all frames ((E, 2)
    ``pairs`` and their ``state``), frame t owning ``offsets[t]:offsets[t+1]``; a contact is an
    edge when ``use_state[state]``. ``geom = (positions (T, N, 3), box, le_offset (T))``.
    ``flags = (components, coreness, core_clusters, geometry, lcc_only, network_coreness)`` say
    what to compute (each implies the ones it is built on: the pipeline passes a closed set).
    ``out = (degree, dsum, labels, n_clusters, lcc, lcc_size, coreness, network_coreness, extent,
    percolating)``:
    Z_i (T, N) and per frame (T, 3) the number of particles with Z_i > 0, Σ Z_i, Σ Z_i²; canonical component labels of the network (particles with Z_i > 0, -1 for
    the others), their number, the LCC's label (-1 if none: ties go to the smallest
    particle) and size; coreness (T, N) within the LCC with ``lcc_only`` (paper §IV), else
    within the whole network, and the whole network's always in ``network_coreness``; LCC
    extent and percolation flags (T, 3)
    (:func:`component_geometry`). Arrays of what is not asked for are not touched.
    Releases the GIL, so disjoint frame ranges can run in parallel threads.

    Returns ``(cl_frame, cl_k, cl_size, err, err_frame, err_edge)``: the k-core clusters of
    the scope (frame, k, size; k = 0, 1 are the scope's components) and the first invalid
    contact list found (``ERR_*`` code, frame, contact row).
    """
    n, pairs, state, offsets, use_state = graph
    positions, box, le_offset = geom
    need_comp, need_core, need_clusters, need_geom, lcc_only, need_core_net = flags
    degree, dsum, labels_out, n_clusters, lcc, lcc_size, coreness, core_net, extent, perc = out
    cl_frame = np.empty(64, dtype=np.int64)
    cl_k = np.empty(64, dtype=np.int64)
    cl_size = np.empty(64, dtype=np.int64)
    ncl = 0
    mmax = 0
    for t in range(t0, t1):
        if offsets[t + 1] - offsets[t] > mmax:
            mmax = offsets[t + 1] - offsets[t]
    ei = np.empty(mmax, dtype=np.int64)
    ej = np.empty(mmax, dtype=np.int64)
    eid = np.empty(mmax, dtype=np.int64)
    indptr = np.empty(n + 1, dtype=np.int64)
    nbr = np.empty(2 * mmax, dtype=np.int64)
    slot = np.empty(2 * mmax, dtype=np.int64)
    fill = np.empty(n, dtype=np.int64)
    labels = np.empty(n, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    allowed = np.empty(n, dtype=np.bool_)
    deg = np.empty(n, dtype=np.int64)
    cur = np.empty(n, dtype=np.int64)
    klabels = np.empty(n, dtype=np.int64)
    csize = np.empty(n + 1, dtype=np.int64)
    lmap = np.empty(n + 1, dtype=np.int64)
    u = np.empty((n, 3))
    pbuf = np.empty((n, 3))
    sep = np.empty((mmax, 3))
    nus = use_state.shape[0]
    err = ERR_OK
    err_frame = -1
    err_edge = -1
    for t in range(t0, t1):
        m = 0
        for e in range(offsets[t], offsets[t + 1]):
            st = state[e]
            if st >= 0 and st < nus and use_state[st]:
                ei[m] = pairs[e, 0]
                ej[m] = pairs[e, 1]
                eid[m] = e
                m += 1
        code, bad = _build_csr_into(n, m, ei, ej, indptr, nbr, slot, fill)
        if code != ERR_OK:
            err = code
            err_frame = t
            err_edge = eid[bad]
            break
        na = 0
        s2 = 0
        for v in range(n):
            dv = indptr[v + 1] - indptr[v]
            degree[t, v] = dv
            deg[v] = dv
            allowed[v] = dv > 0
            if dv > 0:
                na += 1
            s2 += dv * dv
        dsum[t, 0] = na
        dsum[t, 1] = 2 * m
        dsum[t, 2] = s2
        if not need_comp:
            continue
        # components of the network, unwrapped on their BFS trees for the geometry
        if need_geom:
            # a sequential copy streams the frame's positions into cache (the BFS reads them
            # in random order)
            for v in range(n):
                for c in range(3):
                    pbuf[v, c] = positions[t, v, c]
            edge_separations(m, ei, ej, pbuf, box, le_offset[t], sep)
            nc = _components_bfs(n, indptr, nbr, allowed, labels, queue, True, slot, ei, sep, pbuf, u)
        else:
            nc = _components_csr(n, indptr, nbr, allowed, labels, queue)
        for c in range(nc):
            csize[c] = 0
        for v in range(n):
            labels_out[t, v] = labels[v]
            if labels[v] >= 0:
                csize[labels[v]] += 1
        best = -1
        bsize = 0
        for c in range(nc):
            if csize[c] > bsize:
                bsize = csize[c]
                best = c
        n_clusters[t] = nc
        lcc[t] = best
        lcc_size[t] = bsize
        if need_geom:
            component_geometry(n, m, ei, ej, labels, best, u, sep, box, le_offset[t], extent[t], perc[t])
        if not need_core:
            continue
        # coreness (deg is overwritten with it), restricted to the scope
        if m > 0:
            _core_numbers_csr(n, indptr, nbr, deg, cur, queue)
        km = 0
        for v in range(n):
            if need_core_net:
                core_net[t, v] = deg[v]
            if lcc_only and labels[v] != best:
                deg[v] = 0
            coreness[t, v] = deg[v]
            if deg[v] > km:
                km = deg[v]
        if not need_clusters:
            continue
        # k-core clusters: k = 0, 1 are the scope's components themselves
        for k in range((1 if km >= 1 else 0) + 1):
            if lcc_only:
                if best >= 0:
                    cl_frame, cl_k, cl_size, ncl = _push_cluster(cl_frame, cl_k, cl_size, ncl, t, k, bsize)
            else:
                for c in range(nc):
                    cl_frame, cl_k, cl_size, ncl = _push_cluster(cl_frame, cl_k, cl_size, ncl, t, k, csize[c])
        # k = 2: peeling leaves keeps a graph connected, so the 2-core clusters are the scope's
        # components restricted to coreness >= 2 (numbered by their smallest 2-core node)
        if km >= 2:
            for c in range(nc + 1):
                lmap[c] = -1
            n2 = 0
            for v in range(n):
                if deg[v] >= 2:
                    c = labels[v]
                    if lmap[c] < 0:
                        lmap[c] = n2
                        csize[n2] = 0
                        n2 += 1
                    csize[lmap[c]] += 1
            for c in range(n2):
                cl_frame, cl_k, cl_size, ncl = _push_cluster(cl_frame, cl_k, cl_size, ncl, t, 2, csize[c])
        for k in range(3, km + 1):
            for v in range(n):
                allowed[v] = deg[v] >= k
            nk = _components_csr(n, indptr, nbr, allowed, klabels, cur)  # cur: free scratch by now
            for c in range(nk):
                csize[c] = 0
            for v in range(n):
                if klabels[v] >= 0:
                    csize[klabels[v]] += 1
            for c in range(nk):
                cl_frame, cl_k, cl_size, ncl = _push_cluster(cl_frame, cl_k, cl_size, ncl, t, k, csize[c])
    return cl_frame[:ncl], cl_k[:ncl], cl_size[:ncl], err, err_frame, err_edge


# ---------------------------------------------------------------------------------------
# per-frame reductions of the measure layer
# ---------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def shell_counts(coreness, K):
    """N_k: particles with coreness exactly k, per frame ((T, N) -> (T, K))."""
    T, n = coreness.shape
    out = np.zeros((T, K), dtype=np.int64)
    for t in range(T):
        for v in range(n):
            out[t, coreness[t, v]] += 1
    return out


@njit(cache=True, nogil=True)
def core_group_sums(coreness, degree, s, col, K):
    """Σ_{i in group k} s[t, i, col] per frame and group ((T, N), (T, N), (T, N, ·) -> (T, K)),
    the groups of paper eq. (2): k ≥ 1 coreness k, k = 0 the particles without any frictional
    contact (Z_i = 0); a frictional particle of coreness 0 (outside the LCC) is in no group.
    ``s`` is read in place (no copy of the column)."""
    T, n = coreness.shape
    out = np.zeros((T, K))
    for t in range(T):
        for v in range(n):
            k = coreness[t, v]
            if k > 0 or degree[t, v] == 0:
                out[t, k] += s[t, v, col]
    return out


@njit(cache=True)
def cluster_table(cl_frame, cl_k, cl_size, T, K):
    """Per frame and k: the number of k-core clusters and the size of the largest."""
    count = np.zeros((T, K), dtype=np.int64)
    largest = np.zeros((T, K), dtype=np.int64)
    for c in range(cl_frame.shape[0]):
        t = cl_frame[c]
        k = cl_k[c]
        count[t, k] += 1
        if cl_size[c] > largest[t, k]:
            largest[t, k] = cl_size[c]
    return count, largest
