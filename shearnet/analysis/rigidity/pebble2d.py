"""The (3,3) pebble game for 2D frictional disk packings (issue 15 item 2, docs/rigidity.md).

Each disk is a body with 3 degrees of freedom (U_x, U_z, Ω_y) and holds ``cap`` pebbles; each
contact is one multigraph edge per constraint: a sticking contact (state 2) two edges (a pin at
the contact point), a sliding or frictionless one a single edge (a bar through both centres).
An edge is independent when ``l + 1 = 4`` pebbles can be gathered on its two ends (Jacobs &
Hendrickson 1997; Lee & Streinu 2008); it is then covered by a pebble of one end. The number of
independent edges is the generic rank of the multigraph; rigid clusters are its
(3,3)-components (vertex-disjoint since l = k), found with 3 pebbles pinned on an edge's ends:
a disk belongs to that component when no free pebble can be reached from it.

``variant="joints"`` gives disks without a sticking contact 2 pebbles instead of 3: a bar through
a disk's centre cannot stop it spinning, which the plain game (generic bars) assumes it can; the
spin of such a disk is a floppy mode outside the game.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ...errors import ConfigError

STICK = 2


@njit(cache=True)
def _find_pebble(start, block, tail, head, pebbles, out, nout, visited, stamp, parent, stack):
    """DFS from ``start`` along out-edges (tail → head) for a node not in ``block`` holding a
    free pebble; on success the path is reversed so that ``start`` gains the pebble."""
    for b in block:
        visited[b] = stamp
    visited[start] = stamp
    top = 0
    stack[0] = start
    found = -1
    while top >= 0 and found < 0:
        v = stack[top]
        top -= 1
        for s in range(nout[v]):
            e = out[v, s]
            w = head[e]
            if visited[w] == stamp:
                continue
            visited[w] = stamp
            parent[w] = e
            if pebbles[w] > 0:
                found = w
                break
            top += 1
            stack[top] = w
    if found < 0:
        return False
    w = found
    pebbles[w] -= 1
    while w != start:
        e = parent[w]
        v = tail[e]
        # e was v -> w; it becomes w -> v (w's pebble now covers it, v's is freed up the path)
        for s in range(nout[v]):
            if out[v, s] == e:
                out[v, s] = out[v, nout[v] - 1]
                nout[v] -= 1
                break
        out[w, nout[w]] = e
        nout[w] += 1
        tail[e] = w
        head[e] = v
        w = v
    pebbles[start] += 1
    return True


@njit(cache=True)
def _gather(u, v, want, tail, head, pebbles, out, nout, visited, stamp, parent, stack):
    """Move free pebbles onto u and v until they hold ``want``; returns the stamp counter."""
    blk = np.empty(2, dtype=np.int64)
    while pebbles[u] + pebbles[v] < want:
        stamp += 1
        blk[0] = u
        blk[1] = v
        if _find_pebble(u, blk[1:], tail, head, pebbles, out, nout, visited, stamp, parent, stack):
            continue
        stamp += 1
        if _find_pebble(v, blk[:1], tail, head, pebbles, out, nout, visited, stamp, parent, stack):
            continue
        break
    return stamp


@njit(cache=True)
def pebble_game(n, ei, ej, mult, cap, l):
    """(k, l) pebble game with node capacities ``cap`` on the multigraph with ``mult[e]`` copies
    of edge e. Returns ``(independent, redundant_per_contact, component)``: the number of
    independent edge copies, per contact the number of its copies found redundant, and the
    canonical component label of every node (−1 for nodes in no component of ≥ 2 nodes)."""
    m = ei.shape[0]
    kmax = 0
    for v in range(n):
        if cap[v] > kmax:
            kmax = cap[v]
    total = 0
    for e in range(m):
        total += mult[e]
    tail = np.empty(total, dtype=np.int64)
    head = np.empty(total, dtype=np.int64)
    pebbles = cap.copy()
    out = np.empty((n, kmax), dtype=np.int64)
    nout = np.zeros(n, dtype=np.int64)
    visited = np.zeros(n, dtype=np.int64)
    parent = np.empty(n, dtype=np.int64)
    stack = np.empty(n + 1, dtype=np.int64)
    stamp = 0
    red = np.zeros(m, dtype=np.int64)
    acc_u = np.empty(total, dtype=np.int64)
    acc_v = np.empty(total, dtype=np.int64)
    ne = 0
    for e in range(m):
        u = ei[e]
        v = ej[e]
        for c in range(mult[e]):
            stamp = _gather(u, v, l + 1, tail, head, pebbles, out, nout, visited, stamp, parent, stack)
            if pebbles[u] + pebbles[v] < l + 1:
                red[e] += 1
                continue
            w = u if pebbles[u] > 0 else v
            x = v if w == u else u
            pebbles[w] -= 1
            tail[ne] = w
            head[ne] = x
            out[w, nout[w]] = ne
            nout[w] += 1
            acc_u[ne] = u
            acc_v[ne] = v
            ne += 1
    # components: pin l pebbles on an independent edge's ends; nodes that reach no free pebble
    comp = np.full(n, -1, dtype=np.int64)
    nc = 0
    blk = np.empty(0, dtype=np.int64)
    for f in range(ne):
        u = acc_u[f]
        v = acc_v[f]
        if comp[u] >= 0 and comp[u] == comp[v]:
            continue
        stamp = _gather(u, v, l + 1, tail, head, pebbles, out, nout, visited, stamp, parent, stack)
        if pebbles[u] + pebbles[v] > l:
            continue  # another edge (u, v) would be independent: u, v are not mutually rigid
        # l pebbles are now pinned on u, v; candidates: nodes connected to u through independent edges (undirected BFS)
        stamp += 1
        mark = stamp
        visited[u] = mark
        q = np.empty(n, dtype=np.int64)
        q[0] = u
        qh = 0
        qt = 1
        while qh < qt:
            a = q[qh]
            qh += 1
            for g in range(ne):
                if acc_u[g] == a and visited[acc_v[g]] != mark:
                    visited[acc_v[g]] = mark
                    q[qt] = acc_v[g]
                    qt += 1
                elif acc_v[g] == a and visited[acc_u[g]] != mark:
                    visited[acc_u[g]] = mark
                    q[qt] = acc_u[g]
                    qt += 1
        members = np.zeros(n, dtype=np.bool_)
        members[u] = True
        members[v] = True
        for idx in range(qt):
            w = q[idx]
            if w == u or w == v:
                continue
            # reach of w along out-edges: rigid with (u, v) when it holds no free pebble
            stamp += 1
            free = pebbles[w] > 0
            if not free:
                visited[w] = stamp
                visited[u] = stamp
                visited[v] = stamp
                top = 0
                stack[0] = w
                while top >= 0 and not free:
                    a = stack[top]
                    top -= 1
                    for s in range(nout[a]):
                        b = head[out[a, s]]
                        if visited[b] == stamp:
                            continue
                        visited[b] = stamp
                        if pebbles[b] > 0:
                            free = True
                            break
                        top += 1
                        stack[top] = b
            if not free:
                members[w] = True
        lab = comp[u] if comp[u] >= 0 else nc
        if lab == nc:
            nc += 1
        for w in range(n):
            if members[w]:
                comp[w] = lab
    # canonical labels: ordered by smallest node
    newlab = np.full(nc, -1, dtype=np.int64)
    k = 0
    for w in range(n):
        c = comp[w]
        if c >= 0 and newlab[c] < 0:
            newlab[c] = k
            k += 1
    for w in range(n):
        if comp[w] >= 0:
            comp[w] = newlab[comp[w]]
    return ne, red, comp


def relabel(lab: np.ndarray, min_size: int = 2) -> np.ndarray:
    """Labels of the groups of ``lab`` (−1 = none) with ≥ ``min_size`` members, numbered by
    smallest member; the others −1."""
    out = np.full(len(lab), -1, np.int64)
    k = 0
    seen: dict[int, int] = {}
    sizes = np.bincount(lab[lab >= 0]) if (lab >= 0).any() else np.zeros(0, np.int64)
    for v, c in enumerate(lab):
        if c < 0 or sizes[c] < min_size:
            continue
        if c not in seen:
            seen[c] = k
            k += 1
        out[v] = seen[c]
    return out


@dataclass
class PebbleResult:
    """Outcome of :func:`pebble_rigidity` for one 2D frame."""

    rank: int  # independent constraints (generic)
    n_constraints: int
    redundant: int  # constraints − rank: the overconstrained count
    floppy_modes: int  # 3 N − rank − 2 (as the matrix count: nullity − two translations)
    rigid_cluster: np.ndarray  # (N,) label or −1
    overconstrained: np.ndarray  # (N,) bool: particle touches a redundant constraint's cluster
    largest_rigid_fraction: float


def pebble_rigidity(n: int, pairs: np.ndarray, state: np.ndarray, *, states=(1, 2, 3),
                    variant: str = "bodies") -> PebbleResult:
    """(3,3) pebble game of a 2D frame's contacts (module docstring)."""
    if variant not in ("bodies", "joints"):
        raise ConfigError(f"pebble game variant must be 'bodies' or 'joints', got {variant!r}")
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    state = np.asarray(state)
    sel = np.isin(state, np.asarray(states)) & (state > 0)
    ei = np.ascontiguousarray(pairs[sel, 0])
    ej = np.ascontiguousarray(pairs[sel, 1])
    mult = np.where(state[sel] == STICK, 2, 1).astype(np.int64)
    cap = np.full(n, 3, np.int64)
    spins = 0
    if variant == "joints":
        has_stick = np.zeros(n, bool)
        has_stick[ei[mult == 2]] = True
        has_stick[ej[mult == 2]] = True
        cap[~has_stick] = 2
        spins = int((~has_stick).sum())
    ind, red, comp = pebble_game(n, ei, ej, mult, cap, 3)
    total = int(mult.sum())
    lab = comp  # components of >= 2 nodes, canonical
    if variant == "joints" and spins:
        lab = relabel(np.where(cap == 2, -1, lab))  # a spinning disk moves with no cluster
    over = np.zeros(n, bool)
    bad = red > 0
    over[ei[bad]] = True
    over[ej[bad]] = True
    over_cl = np.unique(lab[over & (lab >= 0)])
    over |= np.isin(lab, over_cl) & (lab >= 0)
    big = np.bincount(lab[lab >= 0]).max() if (lab >= 0).any() else 0
    return PebbleResult(rank=int(ind), n_constraints=total, redundant=total - int(ind),
                        floppy_modes=int(3 * n - ind - 2), rigid_cluster=lab,
                        overconstrained=over, largest_rigid_fraction=big / n if n else 0.0)
