"""Assembly of the 6N × 6N resistance matrix and the rate-proportional right-hand sides
(spec §4.1, §4.4, §4.5, §4.7).

Storage ("pair-block" format, no scipy in the hot loop): ``diag`` (N, 6, 6) holds Stokes
drag plus every pair's self blocks R^{ii}, R^{jj}; ``offd`` (P, 6, 6) holds, for pair p =
(i, j), the block R^{ji} (rows of j, columns of i); R^{ij} = (R^{ji})ᵀ. Unknowns per
particle are (u_x, u_y, u_z, ω_x, ω_y, ω_z), non-affine.

Pair kinds (``kind`` array): 0 inactive, 1 lubricated (0 < ξ < ξ_max), 2 contact dashpot
(ξ ≤ 0). Lubrication models: 0 none, 1 normal (XA, XG, XM), 2 tangential (all).

Translational reduction: with normal lubrication (or none) and contacts without a tangential
dashpot (c_t = 0, frictionless), every pair block is XA n nᵀ in the force–velocity corner and
zero elsewhere, so R = diag(R_UU, Stokes rotational drag) and, with no torques on the right,
ω = 0 exactly. :func:`assemble` (``translational=True``) and :func:`matvec3_into` build and apply the
3N × 3N system R_UU (3×3 blocks, a quarter of the arithmetic of the 6×6 blocks).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..threads import kernel
from .lubrication import (II, IJ, JI, JJ, XA, XG, XM, YA, YB, YC, YG, YH, YM, prefactor_table, prefactors_cached,
                          prefactors_into, singular_factors)

LUB_NONE, LUB_NORMAL, LUB_TANGENTIAL = 0, 1, 2
KIND_NONE, KIND_LUB, KIND_DASHPOT = 0, 1, 2


@njit(cache=True)
def pair_kinds(xi: np.ndarray, active: np.ndarray, ximax: float, lub_model: int, dashpot: bool) -> np.ndarray:
    """Resistive kind of every pair: lubrication iff 0 < ξ < ξ_max, dashpot iff ξ ≤ 0;
    inactive (just created) pairs are inert."""
    kind = np.zeros(xi.shape[0], dtype=np.int8)
    for p in range(xi.shape[0]):
        if not active[p]:
            continue
        if xi[p] <= 0.0:
            if dashpot:
                kind[p] = KIND_DASHPOT
        elif xi[p] < ximax and lub_model != LUB_NONE:
            kind[p] = KIND_LUB
    return kind


@njit(cache=True)
def pair_scalars(ai, aj, xi, kind, lub_model, delta, cn, ct):
    """(9, 4) resistance scalars of one pair, L-factors (or dashpot constants) applied."""
    t = np.empty((9, 4))
    pair_scalars_into(ai, aj, xi, kind, lub_model, delta, cn, ct, t)
    return t


@njit(cache=True, inline="always")
def pair_scalars_into(ai, aj, xi, kind, lub_model, delta, cn, ct, t):
    """:func:`pair_scalars` written into ``t`` (no allocation per pair in the hot loops)."""
    prefactors_into(ai, aj, t)
    _apply_factors(xi, kind, lub_model, delta, cn, ct, t)


@njit(cache=True, inline="always")
def pair_scalars_cached(ai, aj, xi, kind, lub_model, delta, cn, ct, keys, tabs, used, t):
    """:func:`pair_scalars_into` with the prefactors through a loop's radius-pair table
    (:func:`~shearnet.hydro.lubrication.prefactors_cached`; bit-identical)."""
    prefactors_cached(ai, aj, keys, tabs, used, t)
    _apply_factors(xi, kind, lub_model, delta, cn, ct, t)


@njit(cache=True, inline="always")
def _apply_factors(xi, kind, lub_model, delta, cn, ct, t):
    """The L_X / L_Y factors of a lubricated pair, the dashpot constants of a contact (spec §4.3, §4.7)."""
    if kind == KIND_LUB:
        lx, ly = singular_factors(xi, delta)
        if lub_model != LUB_TANGENTIAL:
            ly = 0.0
    else:  # dashpot: distance independent, no G/H/M terms
        lx, ly = cn, ct
    for e in range(4):
        t[XA, e] *= lx
        t[XG, e] *= lx
        t[XM, e] *= lx
        t[YA, e] *= ly
        t[YB, e] *= ly
        t[YC, e] *= ly
        t[YG, e] *= ly
        t[YH, e] *= ly
        t[YM, e] *= ly
    if kind == KIND_DASHPOT:
        for e in range(4):
            t[XG, e] = 0.0
            t[XM, e] = 0.0
            t[YG, e] = 0.0
            t[YH, e] = 0.0
            t[YM, e] = 0.0


@njit(cache=True, inline="always")
def _add_block(out, n, xa, ya, yb, ybt, yc, sign):
    """out += sign * [[xa P + ya Q, ybt N], [-yb N, yc Q]] (spec §4.4)."""
    for a in range(3):
        for b in range(3):
            p = n[a] * n[b]
            q = (1.0 if a == b else 0.0) - p
            out[a, b] += sign * (xa * p + ya * q)
            out[3 + a, 3 + b] += sign * (yc * q)
    # N = [n]_x
    nx, ny, nz = n[0], n[1], n[2]
    # out[0:3, 3:6] += ybt * N ; out[3:6, 0:3] += -yb * N
    out[0, 4] += sign * (-ybt * nz)
    out[0, 5] += sign * (ybt * ny)
    out[1, 3] += sign * (ybt * nz)
    out[1, 5] += sign * (-ybt * nx)
    out[2, 3] += sign * (-ybt * ny)
    out[2, 4] += sign * (ybt * nx)
    out[3, 1] += sign * (yb * nz)
    out[3, 2] += sign * (-yb * ny)
    out[4, 0] += sign * (-yb * nz)
    out[4, 2] += sign * (yb * nx)
    out[5, 0] += sign * (yb * ny)
    out[5, 1] += sign * (-yb * nx)


#: pairs per chunk of the parallel pair loops (one scratch table per chunk)
CHUNK = 256


def _assemble_pairs(pi, pj, nvec, xi, kind, radius, lub_model, delta, cn, ct, translational, offd, sii, sjj):
    """offd[p] and the self blocks sii[p], sjj[p] of every resistive pair (spec §4.4)."""
    m = pi.shape[0]
    for ch in prange((m + CHUNK - 1) // CHUNK):
        t = np.empty((9, 4))
        keys, tabs, used = prefactor_table()
        for p in range(ch * CHUNK, min(m, (ch + 1) * CHUNK)):
            if kind[p] == KIND_NONE:
                continue
            pair_scalars_cached(radius[pi[p]], radius[pj[p]], xi[p], kind[p], lub_model, delta, cn,
                                0.0 if translational else ct, keys, tabs, used, t)
            n = nvec[p]
            if translational:
                xii, xjj, xji = t[XA, II], t[XA, JJ], t[XA, JI]
                for a in range(3):
                    for b in range(3):
                        q = n[a] * n[b]
                        sii[p, a, b] = xii * q
                        sjj[p, a, b] = xjj * q
                        offd[p, a, b] = xji * q
            else:
                _add_block(sii[p], n, t[XA, II], t[YA, II], t[YB, II], t[YB, II], t[YC, II], 1.0)
                _add_block(sjj[p], n, t[XA, JJ], t[YA, JJ], t[YB, JJ], t[YB, JJ], t[YC, JJ], 1.0)
                _add_block(offd[p], n, t[XA, JI], t[YA, JI], t[YB, JI], t[YB, IJ], t[YC, JI], 1.0)


def _assemble_diag(pi, radius, sd_coeff, rstart, rpair, sii, sjj, diag):
    """diag[k] = Stokes drag + Σ self blocks of k's pairs, in increasing pair order (the order
    of a sequential pair loop, whatever the thread count)."""
    nb = diag.shape[1]
    for k in prange(radius.shape[0]):
        a = radius[k]
        for c in range(nb):
            for d in range(nb):
                diag[k, c, d] = 0.0
        for c in range(3):
            diag[k, c, c] = sd_coeff * a
            if nb == 6:
                diag[k, 3 + c, 3 + c] = sd_coeff * (4.0 / 3.0) * a * a * a
        for e in range(rstart[k], rstart[k + 1]):
            p = rpair[e]
            s = sii[p] if pi[p] == k else sjj[p]
            for c in range(nb):
                for d in range(nb):
                    diag[k, c, d] += s[c, d]


_assemble_pairs_k = kernel(_assemble_pairs)
_assemble_diag_k = kernel(_assemble_diag)


def assemble(pi, pj, nvec, xi, kind, radius, sd_coeff, lub_model, delta, cn, ct, translational=False, rows=None):
    """Resistance matrix in pair-block format: (diag (N,6,6), offd (P,6,6)).

    With ``translational``, R_UU alone with 3×3 blocks (diag (N,3,3), offd (P,3,3)), entry by
    entry the same sums as the translational corner of the full matrix; valid when R decouples
    (module docstring: ``lub_model`` none or normal and no tangential dashpot, ``ct`` unused).
    Pair blocks in parallel, then each diagonal block summed over its pairs in pair order.
    ``rows``: :func:`block_rows` of these pairs and kinds, if the caller has it already.
    """
    nb = 3 if translational else 6
    m = pi.shape[0]
    offd = np.zeros((m, nb, nb))
    sii = np.zeros((m, nb, nb))
    sjj = np.zeros((m, nb, nb))
    _assemble_pairs_k(pi, pj, nvec, xi, kind, radius, lub_model, float(delta), float(cn), float(ct),
                      bool(translational), offd, sii, sjj)
    rstart, _, rpair = block_rows(radius.shape[0], pi, pj, kind) if rows is None else rows
    diag = np.empty((radius.shape[0], nb, nb))
    _assemble_diag_k(pi, radius, float(sd_coeff), rstart, rpair, sii, sjj, diag)
    return diag, offd


@njit(cache=True)
def active_pairs(pi, pj, kind):
    """(i, j, pair index) of the resistive pairs, for the matrix-vector product."""
    m = 0
    for p in range(pi.shape[0]):
        if kind[p] != KIND_NONE:
            m += 1
    ai = np.empty(m, np.int64)
    aj = np.empty(m, np.int64)
    ap = np.empty(m, np.int64)
    m = 0
    for p in range(pi.shape[0]):
        if kind[p] != KIND_NONE:
            ai[m] = pi[p]
            aj[m] = pj[p]
            ap[m] = p
            m += 1
    return ai, aj, ap


@njit(cache=True)
def matvec_into(diag, offd, act_i, act_j, act_p, x, y):
    """y = R x (x, y of shape (N, 6)) over the active pairs, without allocating."""
    n_part = diag.shape[0]
    for k in range(n_part):
        d = diag[k]
        for a in range(6):
            s = 0.0
            for b in range(6):
                s += d[a, b] * x[k, b]
            y[k, a] = s
    for q in range(act_p.shape[0]):
        i = act_i[q]
        j = act_j[q]
        o = offd[act_p[q]]
        for a in range(6):
            sj = 0.0
            si = 0.0
            for b in range(6):
                sj += o[a, b] * x[i, b]
                si += o[b, a] * x[j, b]
            y[j, a] += sj
            y[i, a] += si


@njit(cache=True)
def matvec3_into(diag, offd, act_i, act_j, act_p, x, y):
    """:func:`matvec_into` for the translational system (3×3 blocks, x, y of shape (N, 3)).

    A separate kernel on purpose: one kernel with the block size as a run-time value made the
    6×6 product 50 % slower (numba cannot unroll the inner loops)."""
    n_part = diag.shape[0]
    for k in range(n_part):
        d = diag[k]
        for a in range(3):
            y[k, a] = d[a, 0] * x[k, 0] + d[a, 1] * x[k, 1] + d[a, 2] * x[k, 2]
    for q in range(act_p.shape[0]):
        i = act_i[q]
        j = act_j[q]
        o = offd[act_p[q]]
        for a in range(3):
            y[j, a] += o[a, 0] * x[i, 0] + o[a, 1] * x[i, 1] + o[a, 2] * x[i, 2]
            y[i, a] += o[0, a] * x[j, 0] + o[1, a] * x[j, 1] + o[2, a] * x[j, 2]


@njit(cache=True)
def matvec(diag, offd, pi, pj, kind, x):
    """y = R x for the pair-block matrix; x, y of shape (N, 6) or, for 3×3 blocks, (N, 3)."""
    ai, aj, ap = active_pairs(pi, pj, kind)
    y = np.empty((diag.shape[0], diag.shape[1]))
    if diag.shape[1] == 3:
        matvec3_into(diag, offd, ai, aj, ap, x, y)
    else:
        matvec_into(diag, offd, ai, aj, ap, x, y)
    return y


@njit(cache=True, inline="always")
def _strain_vectors(n, rate):
    """E∞·n and e = n·E∞·n for simple shear with Ê_xz = Ê_zx = rate/2."""
    h = 0.5 * rate
    en0 = h * n[2]
    en1 = 0.0
    en2 = h * n[0]
    e = 2.0 * h * n[0] * n[2]
    return en0, en1, en2, e


def _rhs_strain_pairs(pi, pj, nvec, xi, kind, radius, lub_model, delta, rate, ci, cj):
    """F^E of every lubricated pair on i (ci[p]) and on j (cj[p])."""
    m = pi.shape[0]
    for ch in prange((m + CHUNK - 1) // CHUNK):
        t = np.empty((9, 4))
        keys, tabs, used = prefactor_table()
        for p in range(ch * CHUNK, min(m, (ch + 1) * CHUNK)):
            if kind[p] != KIND_LUB:
                continue
            i, j = pi[p], pj[p]
            pair_scalars_cached(radius[i], radius[j], xi[p], kind[p], lub_model, delta, 0.0, 0.0, keys, tabs, used, t)
            n = nvec[p]
            en0, en1, en2, e = _strain_vectors(n, rate)
            xgi = t[XG, II] + t[XG, JI]
            xgj = t[XG, IJ] + t[XG, JJ]
            ygi = 2.0 * (t[YG, II] + t[YG, JI])
            ygj = 2.0 * (t[YG, IJ] + t[YG, JJ])
            yhi = 2.0 * (t[YH, II] + t[YH, JI])
            yhj = 2.0 * (t[YH, IJ] + t[YH, JJ])
            # n × (E∞·n)
            c0 = n[1] * en2 - n[2] * en1
            c1 = n[2] * en0 - n[0] * en2
            c2 = n[0] * en1 - n[1] * en0
            for a in range(3):
                ena = en0 if a == 0 else (en1 if a == 1 else en2)
                cra = c0 if a == 0 else (c1 if a == 1 else c2)
                tang = ena - e * n[a]
                ci[p, a] = xgi * e * n[a] + ygi * tang
                cj[p, a] = xgj * e * n[a] + ygj * tang
                ci[p, 3 + a] = yhi * cra
                cj[p, 3 + a] = yhj * cra


_rhs_strain_pairs_k = kernel(_rhs_strain_pairs)


def rhs_strain(pi, pj, nvec, xi, kind, radius, lub_model, delta, rate, out, rows=None):
    """Add F^E = R_FE : E∞ of every lubricated pair to ``out`` (N, 6) (spec §4.5); ``rows`` as
    in :func:`assemble`."""
    m = pi.shape[0]
    ci, cj = np.zeros((m, 6)), np.zeros((m, 6))
    _rhs_strain_pairs_k(pi, pj, nvec, xi, kind, radius, lub_model, float(delta), float(rate), ci, cj)
    gather_add(pi, pj, kind, ci, cj, out, rows)


def _gather_rows(pi, rstart, rpair, ci, cj, out):
    for k in prange(out.shape[0]):
        for e in range(rstart[k], rstart[k + 1]):
            p = rpair[e]
            c = ci[p] if pi[p] == k else cj[p]
            for a in range(out.shape[1]):
                out[k, a] += c[a]


_gather_rows_k = kernel(_gather_rows)


def gather_add(pi, pj, kind, ci, cj, out, rows=None):
    """out[i] += ci[p], out[j] += cj[p] for every pair p with kind[p] ≠ 0 (all pairs if
    ``kind`` is None); each particle's terms in pair order, the order of a sequential pair
    loop, whatever the thread count. ``rows``: :func:`block_rows` of these pairs and kinds."""
    rstart, _, rpair = pair_rows(out.shape[0], pi, pj, kind) if rows is None else rows
    _gather_rows_k(pi, rstart, rpair, ci, cj, out)


def pair_rows(n_part, pi, pj, kind=None):
    """:func:`block_rows` of the pairs with kind ≠ 0, of every pair if ``kind`` is None."""
    return block_rows(n_part, pi, pj, np.ones(pi.shape[0], np.int8) if kind is None else kind)


@njit(cache=True)
def rhs_dashpot(pi, pj, nvec, dvec, kind, radius, cn, ct, rate, out, lever_rule=True):
    """Add F^{d,∞}: dashpot response to the imposed flow (spec §4.7).

    Force from the block product on total affine velocities (U∞_i = 0, U∞_j = rate d_z e_x,
    Ω∞ = (0, rate/2, 0)); torques by LF_DEM's contact-point lever rule
    T_i = a_i n × F_i, T_j = a_j n × F_i (``lever_rule``, LF_DEM) or from the same block
    product (``lever_rule=False``, consistent with the matrix).
    """
    if cn == 0.0 and ct == 0.0:
        return  # no dashpot: every term is zero
    w = 0.5 * rate
    t = np.empty((9, 4))
    keys, tabs, used = prefactor_table()
    for p in range(pi.shape[0]):
        if kind[p] != KIND_DASHPOT:
            continue
        i, j = pi[p], pj[p]
        pair_scalars_cached(radius[i], radius[j], 0.0, kind[p], LUB_TANGENTIAL, 1.0, cn, ct, keys, tabs, used, t)
        n = nvec[p]
        # velocities: u_i = 0, u_j = (rate*dz, 0, 0), ω_i = ω_j = (0, w, 0)
        uj0 = rate * dvec[p, 2]
        # A^{ij} u_j (the force in three locals: no array per pair)
        pn = n[0] * uj0  # n·u_j
        xa_ij = t[XA, IJ]
        ya_ij = t[YA, IJ]
        f0 = 0.0 - (xa_ij * pn * n[0] + ya_ij * (uj0 - pn * n[0]))
        f1 = 0.0 - (xa_ij * pn * n[1] + ya_ij * (0.0 - pn * n[1]))
        f2 = 0.0 - (xa_ij * pn * n[2] + ya_ij * (0.0 - pn * n[2]))
        # B̃^{ii} ω_i + B̃^{ij} ω_j = (YB_ii + YB_ji) n × Ω∞
        yb = t[YB, II] + t[YB, JI]
        nxw0 = n[1] * 0.0 - n[2] * w
        nxw1 = n[2] * 0.0 - n[0] * 0.0
        nxw2 = n[0] * w - n[1] * 0.0
        f0 -= yb * nxw0
        f1 -= yb * nxw1
        f2 -= yb * nxw2
        tx = n[1] * f2 - n[2] * f1
        ty = n[2] * f0 - n[0] * f2
        tz = n[0] * f1 - n[1] * f0
        ai, aj = radius[i], radius[j]
        out[i, 0] += f0
        out[i, 1] += f1
        out[i, 2] += f2
        out[j, 0] -= f0
        out[j, 1] -= f1
        out[j, 2] -= f2
        if ct > 0.0 and not lever_rule:
            # T_α = YB_αj n × u_j − (YC_αi + YC_αj) Q Ω∞
            cu = np.array([0.0, n[2] * uj0, -n[1] * uj0])  # n × (uj0 e_x)
            qw = np.array([-n[1] * n[0] * w, w - n[1] * n[1] * w, -n[1] * n[2] * w])
            ci = t[YC, II] + t[YC, IJ]
            cj = t[YC, JI] + t[YC, JJ]
            for a in range(3):
                out[i, 3 + a] += t[YB, IJ] * cu[a] - ci * qw[a]
                out[j, 3 + a] += t[YB, JJ] * cu[a] - cj * qw[a]
        elif ct > 0.0:
            out[i, 3] += ai * tx
            out[i, 4] += ai * ty
            out[i, 5] += ai * tz
            out[j, 3] += aj * tx
            out[j, 4] += aj * ty
            out[j, 5] += aj * tz


@njit(cache=True)
def dashpot_forces(pi, pj, nvec, dvec, kind, radius, cn, ct, rate, vel):
    """Total dashpot force on i of each contact pair, for the contact xF stress.

    ``vel`` (N, 6) are non-affine velocities; the affine part is added with the
    Lees–Edwards image velocity (spec §4.7: dashpots act on total velocities).
    """
    m = pi.shape[0]
    fout = np.zeros((m, 3))
    w = 0.5 * rate
    t = np.empty((9, 4))
    for p in range(m):
        if kind[p] != KIND_DASHPOT:
            continue
        i, j = pi[p], pj[p]
        pair_scalars_into(radius[i], radius[j], 0.0, kind[p], LUB_TANGENTIAL, 1.0, cn, ct, t)
        n = nvec[p]
        ui = vel[i, 0:3].copy()
        uj = vel[j, 0:3].copy()
        uj[0] += rate * dvec[p, 2]
        oi = vel[i, 3:6].copy()
        oj = vel[j, 3:6].copy()
        oi[1] += w
        oj[1] += w
        # F_i = -(A^{ii} u_i + A^{ij} u_j + B̃^{ii} ω_i + B̃^{ij} ω_j)
        ni = n[0] * ui[0] + n[1] * ui[1] + n[2] * ui[2]
        nj = n[0] * uj[0] + n[1] * uj[1] + n[2] * uj[2]
        for a in range(3):
            fout[p, a] = -(
                t[XA, II] * ni * n[a] + t[YA, II] * (ui[a] - ni * n[a])
                + t[XA, IJ] * nj * n[a] + t[YA, IJ] * (uj[a] - nj * n[a])
            )
        c_i = np.array([n[1] * oi[2] - n[2] * oi[1], n[2] * oi[0] - n[0] * oi[2], n[0] * oi[1] - n[1] * oi[0]])
        c_j = np.array([n[1] * oj[2] - n[2] * oj[1], n[2] * oj[0] - n[0] * oj[2], n[0] * oj[1] - n[1] * oj[0]])
        for a in range(3):
            fout[p, a] -= t[YB, II] * c_i[a] + t[YB, JI] * c_j[a]
    return fout


@njit(cache=True)
def block_rows(n_part, pi, pj, kind):
    """Block-row (CSR) view of the resistive pairs: row k's entries ``rstart[k]:rstart[k+1]``
    hold the other particle ``rother`` and the pair ``rpair``, in increasing pair order.

    The block of entry e in row k is R^{k,l} = offd[p] if k = pj[p], else offd[p]ᵀ (module
    docstring). Rows are what the parallel kernels gather over: each row written by one
    thread, its terms summed in a fixed order, whatever the thread count.
    """
    rstart = np.zeros(n_part + 1, np.int64)
    for p in range(pi.shape[0]):
        if kind[p] != KIND_NONE:
            rstart[pi[p] + 1] += 1
            rstart[pj[p] + 1] += 1
    for k in range(n_part):
        rstart[k + 1] += rstart[k]
    fill = rstart[:-1].copy()
    m = rstart[n_part]
    rother = np.empty(m, np.int64)
    rpair = np.empty(m, np.int64)
    for p in range(pi.shape[0]):
        if kind[p] != KIND_NONE:
            i, j = pi[p], pj[p]
            rother[fill[i]] = j
            rpair[fill[i]] = p
            fill[i] += 1
            rother[fill[j]] = i
            rpair[fill[j]] = p
            fill[j] += 1
    return rstart, rother, rpair
