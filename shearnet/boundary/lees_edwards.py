"""Lees–Edwards geometry kernels (spec §2.3–§2.4).

Conventions: flow ``x``, gradient ``z``, vorticity ``y``; primary cell
``[0, Lx) × [0, Ly) × [0, Lz)``; the image cell above is shifted by ``+offset`` in ``x``.
All kernels take ``box`` as a length-3 float array and ``offset`` (δ_LE) as a float.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def fold(v: float, length: float) -> float:
    """Fold ``v`` into ``[-length/2, length/2]``."""
    return v - length * np.floor(v / length + 0.5)


@njit(cache=True)
def minimum_image(d: np.ndarray, box: np.ndarray, offset: float) -> int:
    """Minimum image of the separation ``d = x_j - x_i`` in place; returns the z image flag.

    Spec §2.4: z first (shifting x by ∓offset when crossing), then x and y folded.
    The returned flag ``s_z`` is such that the relative *total* velocity of the image of
    j used is ``U_j - U_i + s_z * rate * Lz * e_x``.
    """
    sz = 0
    if d[2] > 0.5 * box[2]:
        d[2] -= box[2]
        d[0] -= offset
        sz = -1
    elif d[2] < -0.5 * box[2]:
        d[2] += box[2]
        d[0] += offset
        sz = 1
    d[0] = fold(d[0], box[0])
    d[1] = fold(d[1], box[1])
    return sz


@njit(cache=True)
def wrap_positions(pos: np.ndarray, box: np.ndarray, offset: float, vel: np.ndarray, rate: float) -> None:
    """Fold positions into the primary cell in place (spec §2.3).

    Crossing the top (bottom) face shifts ``x`` by ``-offset`` (``+offset``) and the total
    velocity ``U_x`` by ``-rate*Lz`` (``+rate*Lz``); pass an empty ``vel`` to skip that.
    """
    lx, ly, lz = box[0], box[1], box[2]
    has_vel = vel.shape[0] == pos.shape[0]
    for i in range(pos.shape[0]):
        while pos[i, 2] >= lz:
            pos[i, 2] -= lz
            pos[i, 0] -= offset
            if has_vel:
                vel[i, 0] -= rate * lz
        while pos[i, 2] < 0.0:
            pos[i, 2] += lz
            pos[i, 0] += offset
            if has_vel:
                vel[i, 0] += rate * lz
            if pos[i, 2] >= lz:  # z = -tiny rounds to exactly Lz: fold once more
                pos[i, 2] -= lz
                pos[i, 0] -= offset
                if has_vel:
                    vel[i, 0] -= rate * lz
        pos[i, 0] -= lx * np.floor(pos[i, 0] / lx)
        pos[i, 1] -= ly * np.floor(pos[i, 1] / ly)
        # floor can return exactly L for tiny negative values
        if pos[i, 0] >= lx:
            pos[i, 0] -= lx
        if pos[i, 1] >= ly:
            pos[i, 1] -= ly


@njit(cache=True)
def pair_separations(pos: np.ndarray, pi: np.ndarray, pj: np.ndarray, box: np.ndarray, offset: float):
    """Minimum-image separations ``x_j - x_i`` and z image flags for a list of pairs."""
    m = pi.shape[0]
    d = np.empty((m, 3))
    sz = np.empty(m, dtype=np.int8)
    tmp = np.empty(3)
    for k in range(m):
        for c in range(3):
            tmp[c] = pos[pj[k], c] - pos[pi[k], c]
        sz[k] = minimum_image(tmp, box, offset)
        for c in range(3):
            d[k, c] = tmp[c]
    return d, sz
