"""Neighbour search in the Lees–Edwards sheared cell (spec §3.3).

A cell list with cells at least as wide as the largest interaction range. Cells in the
layer across the z boundary are looked up at the particle's x shifted by ∓δ_LE, so three
cells in x always suffice (the shift is applied per particle, not per cell). Falls back
to the all-pairs scan when a dimension has fewer than three cells.
Returns pairs sorted by (i, j) with i < j and r < r_c(i, j).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .lees_edwards import minimum_image


@njit(cache=True, inline="always")
def _cutoff(ai, aj, range_factor, ximax):
    if range_factor > 0.0:
        return range_factor * 0.5 * (ai + aj)
    return (2.0 + ximax) * 0.5 * (ai + aj)


@njit(cache=True)
def filter_pairs(pos, radius, box, offset, ci, cj, range_factor, ximax):
    """The candidate pairs (sorted) that lie within their interaction range now."""
    m = ci.shape[0]
    keep = np.zeros(m, dtype=np.bool_)
    d = np.empty(3)
    for k in range(m):
        i, j = ci[k], cj[k]
        for c in range(3):
            d[c] = pos[j, c] - pos[i, c]
        minimum_image(d, box, offset)
        rc = _cutoff(radius[i], radius[j], range_factor, ximax)
        keep[k] = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < rc * rc
    return ci[keep].copy(), cj[keep].copy()


@njit(cache=True, inline="always")
def _push(pi, pj, m, i, j):
    """Append (i, j) at position m, doubling the buffers when full."""
    if m == pi.shape[0]:
        pi2 = np.empty(2 * m, dtype=np.int32)
        pj2 = np.empty(2 * m, dtype=np.int32)
        pi2[:m] = pi[:m]
        pj2[:m] = pj[:m]
        pi, pj = pi2, pj2
    pi[m] = i
    pj[m] = j
    return pi, pj, m + 1


@njit(cache=True)
def _brute(pos, radius, box, offset, range_factor, ximax, skin):
    n = pos.shape[0]
    pi = np.empty(16 * n + 16, dtype=np.int32)
    pj = np.empty(16 * n + 16, dtype=np.int32)
    m = 0
    d = np.empty(3)
    for i in range(n):
        for j in range(i + 1, n):
            for c in range(3):
                d[c] = pos[j, c] - pos[i, c]
            minimum_image(d, box, offset)
            rc = _cutoff(radius[i], radius[j], range_factor, ximax) + skin
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < rc * rc:
                pi, pj, m = _push(pi, pj, m, i, j)
    return pi[:m].copy(), pj[:m].copy()


@njit(cache=True)
def _cells(pos, radius, box, offset, range_factor, ximax, ncell, skin):
    n = pos.shape[0]
    w = box / ncell
    nc = ncell[0] * ncell[1] * ncell[2]
    cell_of = np.empty(n, dtype=np.int64)
    for k in range(n):
        cx = min(int(pos[k, 0] / w[0]), ncell[0] - 1)
        cy = min(int(pos[k, 1] / w[1]), ncell[1] - 1)
        cz = min(int(pos[k, 2] / w[2]), ncell[2] - 1)
        cell_of[k] = (cz * ncell[1] + cy) * ncell[0] + cx
    order = np.argsort(cell_of)
    start = np.zeros(nc + 1, dtype=np.int64)
    for k in range(n):
        start[cell_of[k] + 1] += 1
    for c in range(nc):
        start[c + 1] += start[c]
    pi = np.empty(16 * n + 16, dtype=np.int32)
    pj = np.empty(16 * n + 16, dtype=np.int32)
    m = 0
    d = np.empty(3)
    for i in range(n):
        cz0 = min(int(pos[i, 2] / w[2]), ncell[2] - 1)
        cy0 = min(int(pos[i, 1] / w[1]), ncell[1] - 1)
        for dz in range(-1, 2):
            cz = cz0 + dz
            xs = pos[i, 0]
            if cz >= ncell[2]:
                cz -= ncell[2]
                xs -= offset  # j's image above sits at x_j + offset
            elif cz < 0:
                cz += ncell[2]
                xs += offset
            xs -= box[0] * np.floor(xs / box[0])
            cx0 = min(int(xs / w[0]), ncell[0] - 1)
            for dy in range(-1, 2):
                cy = (cy0 + dy) % ncell[1]
                for dx in range(-1, 2):
                    cx = (cx0 + dx) % ncell[0]
                    c = (cz * ncell[1] + cy) * ncell[0] + cx
                    for s in range(start[c], start[c + 1]):
                        j = order[s]
                        if j <= i:
                            continue
                        for q in range(3):
                            d[q] = pos[j, q] - pos[i, q]
                        minimum_image(d, box, offset)
                        rc = _cutoff(radius[i], radius[j], range_factor, ximax) + skin
                        if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < rc * rc:
                            pi, pj, m = _push(pi, pj, m, i, j)
    pi = pi[:m]
    pj = pj[:m]
    key = pi.astype(np.int64) * n + pj
    o = np.argsort(key)
    return pi[o].copy(), pj[o].copy()


def _rc_max(radius: np.ndarray, ximax: float, range_factor: float) -> float:
    """The largest interaction range r_c over all pairs (that of two largest particles)."""
    rmax = float(radius.max())
    return range_factor * rmax if range_factor > 0 else (2.0 + ximax) * rmax


def find_pairs(pos: np.ndarray, radius: np.ndarray, box: np.ndarray, offset: float,
               ximax: float = 0.5, range_factor: float = -1.0, skin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """All pairs with centre distance below the interaction range r_c (spec §3.2), plus ``skin``."""
    rc_max = _rc_max(radius, ximax, range_factor) + skin
    ncell = np.floor(box / rc_max).astype(np.int64)
    if (ncell < 3).any():
        pi, pj = _brute(pos, radius, box, float(offset), float(range_factor), float(ximax), float(skin))
        key = pi.astype(np.int64) * len(radius) + pj
        o = np.argsort(key)
        return pi[o], pj[o]
    return _cells(pos, radius, box, float(offset), float(range_factor), float(ximax), ncell, float(skin))


class VerletList:
    """Candidate pairs within r_c + skin, rebuilt only when particles may have crossed the skin.

    A pair's separation changes by at most the sum of the two non-affine displacements plus
    the affine part Δγ·|d_z| since the build (the Lees–Edwards offset moves with the flow, so
    pairs across the z boundary obey the same bound). While ``2 max|D_i| + |Δγ| (r_c + skin) < skin``
    no pair outside the candidates can be within r_c, and filtering the candidates gives exactly
    the set a full search would (same order: sorted by (i, j)).
    """

    def __init__(self, skin: float = 0.3) -> None:
        self.skin = float(skin)
        self.ci = self.cj = None
        self.disp = None
        self.strain0 = 0.0
        self.builds = 0
        self.rc_max = 0.0

    def invalidate(self) -> None:
        self.ci = None

    def moved(self, dx: np.ndarray) -> None:
        """Accumulate the non-affine displacement of a completed step."""
        if self.disp is not None:
            self.disp += dx

    def pairs(self, pos, radius, box, offset, strain, ximax, range_factor):
        if self.skin <= 0:
            return find_pairs(pos, radius, box, offset, ximax, range_factor)
        if self.ci is not None:
            dmax = float(np.sqrt((self.disp**2).sum(axis=1)).max()) if len(self.disp) else 0.0
            if 2.0 * dmax + abs(strain - self.strain0) * (self.rc_max + self.skin) >= self.skin:
                self.ci = None
        if self.ci is None:
            self.ci, self.cj = find_pairs(pos, radius, box, offset, ximax, range_factor, self.skin)
            self.disp = np.zeros((len(radius), 3))
            self.strain0 = strain
            self.rc_max = _rc_max(radius, ximax, range_factor)
            self.builds += 1
        return filter_pairs(pos, radius, box, float(offset), self.ci, self.cj, float(range_factor), float(ximax))
