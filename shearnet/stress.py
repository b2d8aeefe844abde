"""Stress: per-particle stresslets and the bulk stress tensor (spec §8).

Symmetric tensors are stored as 6-vectors in LF_DEM order (xx, xy, xz, yz, yy, zz).
All kernels work in internal units; conversion to output units is in :mod:`shearnet.units`.
Stresslets are computed only at sample times (the engine never calls these between samples).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .hydro.lubrication import II, IJ, JI, JJ, XG, XM, YG, YH, YM
from .hydro.resistance import KIND_LUB, pair_scalars_into

# (row, col) of each stored component
_IDX = ((0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (2, 2))
ROT_YM, ROT_YH = 0, 1


@njit(cache=True, inline="always")
def _add_sym(s, k, a, b, w):
    """s[k] += w * sym(a ⊗ b) in LF_DEM order."""
    s[k, 0] += w * a[0] * b[0]
    s[k, 1] += w * 0.5 * (a[0] * b[1] + a[1] * b[0])
    s[k, 2] += w * 0.5 * (a[0] * b[2] + a[2] * b[0])
    s[k, 3] += w * 0.5 * (a[1] * b[2] + a[2] * b[1])
    s[k, 4] += w * a[1] * b[1]
    s[k, 5] += w * a[2] * b[2]


@njit(cache=True)
def stresslet_gu(pi, pj, nvec, xi, kind, radius, lub_model, delta, vel, rot_model, out):
    """Add the lubrication stresslets driven by non-affine velocities ``vel`` (N, 6) (spec §4.6)."""
    ystar = YM if rot_model == ROT_YM else YH
    tmp = np.zeros((2, 6))
    t = np.empty((9, 4))
    for p in range(pi.shape[0]):
        if kind[p] != KIND_LUB:
            continue
        i, j = pi[p], pj[p]
        pair_scalars_into(radius[i], radius[j], xi[p], kind[p], lub_model, delta, 0.0, 0.0, t)
        n = nvec[p]
        ui = vel[i, 0:3]
        uj = vel[j, 0:3]
        oi = vel[i, 3:6]
        oj = vel[j, 3:6]
        nui = n[0] * ui[0] + n[1] * ui[1] + n[2] * ui[2]
        nuj = n[0] * uj[0] + n[1] * uj[1] + n[2] * uj[2]
        # ω × n
        wi = np.array([oi[1] * n[2] - oi[2] * n[1], oi[2] * n[0] - oi[0] * n[2], oi[0] * n[1] - oi[1] * n[0]])
        wj = np.array([oj[1] * n[2] - oj[2] * n[1], oj[2] * n[0] - oj[0] * n[2], oj[0] * n[1] - oj[1] * n[0]])
        for q in range(2):
            for c in range(6):
                tmp[q, c] = 0.0
        # rows: q = 0 → particle i (entries ii, ij), q = 1 → particle j (ji, jj)
        for q in range(2):
            e_self = II if q == 0 else JI
            e_other = IJ if q == 0 else JJ
            xg_i, xg_j = t[XG, e_self], t[XG, e_other]
            yg_i, yg_j = t[YG, e_self], t[YG, e_other]
            ys_i, ys_j = t[ystar, e_self], t[ystar, e_other]
            # -[XG (n·u)] P
            _add_sym(tmp, q, n, n, -(xg_i * nui + xg_j * nuj))
            # -2 YG τ(u), τ(u) = sym(n⊗u) - (n·u) P
            _add_sym(tmp, q, n, ui, -2.0 * yg_i)
            _add_sym(tmp, q, n, n, 2.0 * yg_i * nui)
            _add_sym(tmp, q, n, uj, -2.0 * yg_j)
            _add_sym(tmp, q, n, n, 2.0 * yg_j * nuj)
            # -2 Y* ρ(ω), ρ(ω) = sym(n ⊗ (ω × n))
            _add_sym(tmp, q, n, wi, -2.0 * ys_i)
            _add_sym(tmp, q, n, wj, -2.0 * ys_j)
        for c in range(6):
            out[i, c] += tmp[0, c]
            out[j, c] += tmp[1, c]


@njit(cache=True)
def stresslet_me(pi, pj, nvec, xi, kind, radius, lub_model, delta, rate, out):
    """Add the strain stresslets R_SE : E∞ of lubricated pairs (spec §4.6), group hydro."""
    h = 0.5 * rate
    t = np.empty((9, 4))
    for p in range(pi.shape[0]):
        if kind[p] != KIND_LUB:
            continue
        i, j = pi[p], pj[p]
        pair_scalars_into(radius[i], radius[j], xi[p], kind[p], lub_model, delta, 0.0, 0.0, t)
        n = nvec[p]
        en = np.array([h * n[2], 0.0, h * n[0]])
        e = 2.0 * h * n[0] * n[2]
        for q in range(2):
            k = i if q == 0 else j
            xm = t[XM, II] + t[XM, IJ] if q == 0 else t[XM, JI] + t[XM, JJ]
            ym = t[YM, II] + t[YM, IJ] if q == 0 else t[YM, JI] + t[YM, JJ]
            _add_sym(out, k, n, n, 1.5 * xm * e - 2.0 * ym * e)
            _add_sym(out, k, n, en, 2.0 * ym)


@njit(cache=True)
def stresslet_xf(pi, pj, dvec, force_i, weight_i, active, out):
    """Add ``w_i sym(d ⊗ F_i)`` to i and ``(1 - w_i) sym(d ⊗ F_i)`` to j (spec §8.1)."""
    for p in range(pi.shape[0]):
        if not active[p]:
            continue
        w = weight_i[p]
        _add_sym(out, pi[p], dvec[p], force_i[p], w)
        _add_sym(out, pj[p], dvec[p], force_i[p], 1.0 - w)


def bulk(per_particle: np.ndarray, volume: float) -> np.ndarray:
    """(1/V) Σ_i S_i as a 6-vector."""
    return per_particle.sum(axis=0) / volume


def solvent(rate: float) -> np.ndarray:
    """Solvent stress 2Ê/(6π) in internal units (Ê_xz = rate/2)."""
    s = np.zeros(6)
    s[2] = rate / (6.0 * np.pi)
    return s


def derived(sigma: np.ndarray, rate: float) -> dict[str, float]:
    """η_r, N1, N2 (viscosity units) and Π (internal stress units) from a total stress (spec §8.2)."""
    six_pi = 6.0 * np.pi
    return {
        "viscosity": six_pi * sigma[2] / rate,
        "N1": six_pi * (sigma[0] - sigma[5]) / rate,
        "N2": six_pi * (sigma[5] - sigma[4]) / rate,
        "pressure": -(sigma[0] + sigma[4] + sigma[5]) / 3.0,
    }
