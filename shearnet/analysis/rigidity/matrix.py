"""Rigidity matrix of a frictional contact network and its exact sparse rank (issue 15).

Velocity degrees of freedom per particle: 3D ``(U_x, U_y, U_z, Ω_x, Ω_y, Ω_z)`` (d = 6);
2D (LF_DEM monolayer, flow x, gradient z, rotation about y) ``(U_x, U_z, Ω_y)`` (d = 3).
Contact (i, j) with ``s = x_j − x_i`` its Lees–Edwards minimum image, ``r = |s|``,
``n = s / r`` and lever arms ``ℓ_i, ℓ_j`` to the contact point:

* every counted contact: ``n·(U_j − U_i) = 0`` (one row);
* sticking (state 2): ``U_j − U_i − (ℓ_i Ω_i + ℓ_j Ω_j) × n = 0`` (3 Cartesian rows in 3D, the
  normal one among them; 2 in 2D) instead;
* with ``rolling=True`` sticking contacts also get ``t_k·(Ω_j − Ω_i) = 0`` for the two tangents
  (3D only).

``lever="contact"`` (default) puts the contact point on the line of centres with
``ℓ_i = a_i r/(a_i + a_j)``, ``ℓ_j = a_j r/(a_i + a_j)`` so that ``ℓ_i + ℓ_j = r``: then a
rigid-body motion of any set of particles is an exact null vector (needed to define rigid
clusters). ``lever="radius"`` uses ``ℓ = a`` (LF_DEM's relative surface velocity); the two agree
for touching spheres and differ by the overlap otherwise. See docs/rigidity.md.

The rank is computed by a multifrontal sparse QR with particle blocks: particles are eliminated
one by one in a dynamic minimum-front order; the rows touching particle p are stacked into a
dense front, Householder QR with column pivoting is run on p's d columns only (Heath's rule: a
column whose remaining norm is ≤ ``tol`` is dependent), the pivot rows are kept as R and the
rest, zero in p's columns, is compressed (QR) and passed on as one contribution block. Row
operations are orthogonal, so the rank, the null space and the rank-decision margins (largest
dropped column norm, smallest accepted pivot) are those of the matrix itself.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from numba.typed import List
from scipy.linalg import solve_triangular
from scipy.linalg.lapack import dgeqp3

from ..kernels import edge_separations

STICK = 2


@njit(cache=True)
def _n_rows(s, counted, d, rolling):
    """Constraint rows of a contact in state ``s``: 0 if its state does not count; sticking 3
    (+2 rolling) in 3D, 2 in 2D; every other counted contact 1."""
    if s < 0 or s > 3 or not counted[s]:
        return 0
    if s == STICK:
        return (3 + (2 if rolling else 0)) if d == 6 else 2
    return 1


@njit(cache=True)
def contact_rows(d, n_c, ei, ej, state, sep, radii, counted, lever_contact, rolling):
    """Rows of the rigidity matrix, contact by contact.

    Returns ``(ci, cj, rptr, rows)``: counted contact k joins ``ci[k] < cj[k]`` (as listed) and
    owns rows ``rptr[k]:rptr[k+1]`` of ``rows`` (R × 2d; columns: d of i, then d of j).
    ``counted[s]`` tells whether contacts of state s (0..3) enter.
    """
    m = 0
    nrow = 0
    for e in range(n_c):
        nr = _n_rows(state[e], counted, d, rolling)
        if nr:
            m += 1
            nrow += nr
    ci = np.empty(m, dtype=np.int64)
    cj = np.empty(m, dtype=np.int64)
    rptr = np.zeros(m + 1, dtype=np.int64)
    rows = np.zeros((nrow, 2 * d))
    k = 0
    r0 = 0
    for e in range(n_c):
        s = state[e]
        nr = _n_rows(s, counted, d, rolling)
        if not nr:
            continue
        i = ei[e]
        j = ej[e]
        sx = sep[e, 0]
        sy = sep[e, 1]
        sz = sep[e, 2]
        r = np.sqrt(sx * sx + sy * sy + sz * sz)
        nx = sx / r
        ny = sy / r
        nz = sz / r
        if lever_contact:
            li = radii[i] * r / (radii[i] + radii[j])
            lj = r - li
        else:
            li = radii[i]
            lj = radii[j]
        ci[k] = i
        cj[k] = j
        if d == 6:
            if s == STICK:
                # row c: e_c·(U_j − U_i) − (ℓ_i Ω_i + ℓ_j Ω_j)·(n × e_c)
                nv = (nx, ny, nz)
                for c in range(3):
                    ec = [0.0, 0.0, 0.0]
                    ec[c] = 1.0
                    cx = nv[1] * ec[2] - nv[2] * ec[1]
                    cy = nv[2] * ec[0] - nv[0] * ec[2]
                    cz = nv[0] * ec[1] - nv[1] * ec[0]
                    rw = r0 + c
                    rows[rw, c] = -1.0
                    rows[rw, 6 + c] = 1.0
                    rows[rw, 3] = -li * cx
                    rows[rw, 4] = -li * cy
                    rows[rw, 5] = -li * cz
                    rows[rw, 9] = -lj * cx
                    rows[rw, 10] = -lj * cy
                    rows[rw, 11] = -lj * cz
                if rolling:
                    # tangents: t1 ⊥ n from the smallest |n| component, t2 = n × t1
                    if abs(nx) <= abs(ny) and abs(nx) <= abs(nz):
                        ax, ay, az = 0.0, nz, -ny
                    elif abs(ny) <= abs(nz):
                        ax, ay, az = -nz, 0.0, nx
                    else:
                        ax, ay, az = ny, -nx, 0.0
                    an = np.sqrt(ax * ax + ay * ay + az * az)
                    ax /= an
                    ay /= an
                    az /= an
                    bx = ny * az - nz * ay
                    by = nz * ax - nx * az
                    bz = nx * ay - ny * ax
                    t = ((ax, ay, az), (bx, by, bz))
                    for q in range(2):
                        rw = r0 + 3 + q
                        for c in range(3):
                            rows[rw, 3 + c] = -t[q][c]
                            rows[rw, 9 + c] = t[q][c]
            else:
                rows[r0, 0] = -nx
                rows[r0, 1] = -ny
                rows[r0, 2] = -nz
                rows[r0, 6] = nx
                rows[r0, 7] = ny
                rows[r0, 8] = nz
        else:
            # 2D: dof (U_x, U_z, Ω_y); e_y × n = (n_z, 0, −n_x)
            if s == STICK:
                rows[r0, 0] = -1.0
                rows[r0, 3] = 1.0
                rows[r0, 2] = -li * nz
                rows[r0, 5] = -lj * nz
                rows[r0 + 1, 1] = -1.0
                rows[r0 + 1, 4] = 1.0
                rows[r0 + 1, 2] = li * nx
                rows[r0 + 1, 5] = lj * nx
            else:
                rows[r0, 0] = -nx
                rows[r0, 1] = -nz
                rows[r0, 3] = nx
                rows[r0, 4] = nz
        r0 += nr
        rptr[k + 1] = r0
        k += 1
    return ci, cj, rptr, rows


@njit(cache=True)
def _front_size(p, head, nxt, nfac, fac_alive, fac_parts, stamp, tick):
    """Number of distinct particles in the alive factors containing p (p included)."""
    cnt = 1
    stamp[p] = tick
    node = head[p]
    while node >= 0:
        f = nfac[node]
        if fac_alive[f]:
            parts = fac_parts[f]
            for q in parts:
                if stamp[q] != tick:
                    stamp[q] = tick
                    cnt += 1
        node = nxt[node]
    return cnt


@njit(cache=True)
def _house_qr(M, nr, ncol, c_lo, c_hi, tol, perm, pivot, r_lo=0):
    """Householder QR of the front stored **transposed** (``M[col, row]``, rows ``:nr``, columns
    ``:ncol``) on the columns ``c_lo..c_hi-1`` in order, with column pivoting among them when
    ``pivot``, on the rows from ``r_lo`` on. With pivoting it stops at the first column whose
    remaining norm is ≤ ``tol``; without, it skips columns whose remaining norm is ≤ ``tol``.

    Returns ``(k, dropped, accepted)``: pivots made, largest remaining column norm dropped (0 if
    none), smallest accepted pivot norm (inf if none). ``perm`` records the column swaps.
    """
    k = r_lo
    dropped = 0.0
    accepted = np.inf
    for kk in range(c_hi - c_lo):
        if k >= nr:
            break
        c = c_lo + kk
        best = c
        bestn = 0.0
        if pivot:
            bestn = -1.0
            for cc in range(c, c_hi):
                s = 0.0
                for rr in range(k, nr):
                    s += M[cc, rr] * M[cc, rr]
                if s > bestn:
                    bestn = s
                    best = cc
        else:
            for rr in range(k, nr):
                bestn += M[c, rr] * M[c, rr]
        nrm = np.sqrt(bestn)
        if nrm <= tol:
            if nrm > dropped:
                dropped = nrm
            if pivot:
                break
            continue
        if best != c:
            for rr in range(nr):
                tmp = M[c, rr]
                M[c, rr] = M[best, rr]
                M[best, rr] = tmp
            t = perm[kk]
            perm[kk] = perm[best - c_lo]
            perm[best - c_lo] = t
        if nrm < accepted:
            accepted = nrm
        # reflector v = x − α e_k, α = −sign(x_k)|x|, on rows k..nr-1 of column c
        x0 = M[c, k]
        alpha = -nrm if x0 >= 0 else nrm
        v0 = x0 - alpha
        vn2 = v0 * v0 + (bestn - x0 * x0)
        if vn2 > 0.0:
            M[c, k] = v0
            vc = M[c]
            for cc in range(c + 1, ncol):
                w = M[cc]
                dot = 0.0
                for rr in range(k, nr):
                    dot += vc[rr] * w[rr]
                f = 2.0 * dot / vn2
                if f != 0.0:
                    for rr in range(k, nr):
                        w[rr] -= f * vc[rr]
        M[c, k] = alpha
        for rr in range(k + 1, nr):
            M[c, rr] = 0.0
        k += 1
    return k - r_lo, dropped, accepted


@njit(cache=True)
def _link(parts, f, head, nxt, nfac, nnode):
    """Push factor ``f`` on the factor lists of its particles (node arrays grown when full)."""
    if nnode + parts.shape[0] > nxt.shape[0]:
        cap = 2 * (nnode + parts.shape[0])
        nxt2 = np.empty(cap, dtype=np.int64)
        nf2 = np.empty(cap, dtype=np.int64)
        nxt2[:nnode] = nxt[:nnode]
        nf2[:nnode] = nfac[:nnode]
        nxt, nfac = nxt2, nf2
    for q in parts:
        nxt[nnode] = head[q]
        nfac[nnode] = f
        head[q] = nnode
        nnode += 1
    return nxt, nfac, nnode


@njit(cache=True)
def _heap_push(hkey, hval, hn, k, v):
    """Push (k, v) on the binary min-heap (arrays grown when full); returns the arrays and size."""
    if hn >= hkey.shape[0]:
        k2 = np.empty(2 * hkey.shape[0], dtype=np.int64)
        v2 = np.empty(2 * hkey.shape[0], dtype=np.int64)
        k2[:hn] = hkey[:hn]
        v2[:hn] = hval[:hn]
        hkey = k2
        hval = v2
    i = hn
    hkey[i] = k
    hval[i] = v
    while i > 0:
        par = (i - 1) // 2
        if hkey[par] < hkey[i] or (hkey[par] == hkey[i] and hval[par] <= hval[i]):
            break
        hkey[par], hkey[i] = hkey[i], hkey[par]
        hval[par], hval[i] = hval[i], hval[par]
        i = par
    return hkey, hval, hn + 1


@njit(cache=True)
def _heap_pop(hkey, hval, hn):
    """Pop the smallest (key, value) (ties: smallest value); returns it and the new size."""
    k = hkey[0]
    v = hval[0]
    hn -= 1
    hkey[0] = hkey[hn]
    hval[0] = hval[hn]
    i = 0
    while True:
        a = 2 * i + 1
        b = a + 1
        s = i
        if a < hn and (hkey[a] < hkey[s] or (hkey[a] == hkey[s] and hval[a] < hval[s])):
            s = a
        if b < hn and (hkey[b] < hkey[s] or (hkey[b] == hkey[s] and hval[b] < hval[s])):
            s = b
        if s == i:
            break
        hkey[s], hkey[i] = hkey[i], hkey[s]
        hval[s], hval[i] = hval[i], hval[s]
        i = s
    return k, v, hn


@njit(cache=True)
def eliminate(n, d, ci, cj, rptr, rows, tol, dense_min, dense_frac):
    """Multifrontal particle-block sparse QR of the rigidity matrix (module docstring).

    Elimination stops once the smallest front holds ``≥ max(dense_min, dense_frac × remaining)``
    particles: the rest is dense and is left to LAPACK (:func:`factorize`).

    Returns ``(rank, n_elim, order, prank, perms, Rparts, Rmats, dropped, accepted, fac_parts,
    fac_mats, fac_alive)``: the rank of the eliminated part; the number of particles eliminated and
    the elimination order (first ``n_elim`` entries); per particle the rank of its pivot block, its
    column permutation (d), the particles of its front (itself first) and its R rows
    (prank × d·|front|); the largest column norm dropped as dependent and the smallest pivot
    accepted; the remaining factors (particles, transposed rows, alive flags).
    """
    m = ci.shape[0]
    fac_parts = List()
    fac_mats = List()
    cap = 2 * m + n + 16
    fac_alive = np.zeros(cap, dtype=np.bool_)
    # linked lists particle -> factors
    ncap = 4 * m + 16
    head = np.full(n, -1, dtype=np.int64)
    nxt = np.empty(ncap, dtype=np.int64)
    nfac = np.empty(ncap, dtype=np.int64)
    nnode = 0
    nf = 0
    for k in range(m):
        parts = np.empty(2, dtype=np.int64)
        parts[0] = ci[k]
        parts[1] = cj[k]
        fac_parts.append(parts)
        fac_mats.append(rows[rptr[k]:rptr[k + 1]].T.copy())
        fac_alive[nf] = True
        nxt, nfac, nnode = _link(parts, nf, head, nxt, nfac, nnode)
        nf += 1
    stamp = np.full(n, -1, dtype=np.int64)
    tick = 0
    done = np.zeros(n, dtype=np.bool_)
    # lazy min-heap of (front size, particle): stale entries are skipped when popped
    key = np.empty(n, dtype=np.int64)
    hkey = np.empty(4 * n + 16, dtype=np.int64)
    hval = np.empty(4 * n + 16, dtype=np.int64)
    hn = 0
    for p in range(n):
        key[p] = _front_size(p, head, nxt, nfac, fac_alive, fac_parts, stamp, tick)
        tick += 1
        hkey, hval, hn = _heap_push(hkey, hval, hn, key[p], p)
    order = np.empty(n, dtype=np.int64)
    prank = np.zeros(n, dtype=np.int64)
    perms = np.empty((n, d), dtype=np.int64)
    Rparts = List()
    Rmats = List()
    for p in range(n):
        Rparts.append(np.empty(0, dtype=np.int64))
        Rmats.append(np.empty((0, 0)))
    rank = 0
    dropped = 0.0
    accepted = np.inf
    pos = np.full(n, -1, dtype=np.int64)
    n_elim = 0
    while n_elim < n:
        while True:
            kk, p, hn = _heap_pop(hkey, hval, hn)
            if not done[p] and kk == key[p]:
                break
        if kk >= dense_min and kk >= dense_frac * (n - n_elim):
            break
        # gather alive factors of p and the front
        nfront = 1
        pos[p] = 0
        fl = List()
        nrows = 0
        node = head[p]
        while node >= 0:
            f = nfac[node]
            if fac_alive[f]:
                fac_alive[f] = False
                fl.append(f)
                nrows += fac_mats[f].shape[1]
                for q in fac_parts[f]:
                    if pos[q] < 0:
                        pos[q] = nfront
                        nfront += 1
            node = nxt[node]
        head[p] = -1
        front = np.empty(nfront, dtype=np.int64)
        front[0] = p
        for f in fl:
            for q in fac_parts[f]:
                front[pos[q]] = q
        # supernode: front particles whose every row is in this front are eliminated with p
        ng = 1
        for a in range(1, nfront):
            q = front[a]
            full = True
            node = head[q]
            while node >= 0:
                if fac_alive[nfac[node]]:
                    full = False
                    break
                node = nxt[node]
            if full:
                front[a] = front[ng]
                front[ng] = q
                ng += 1
        for a in range(nfront):
            pos[front[a]] = a
        ncol = d * nfront
        if nrows == 0:
            for a in range(nfront):
                pos[front[a]] = -1
            for a in range(ng):
                q = front[a]
                done[q] = True
                order[n_elim] = q
                n_elim += 1
                for c in range(d):
                    perms[q, c] = c
                Rparts[q] = front[a:].copy()
                Rmats[q] = np.zeros((0, d * (nfront - a)))
            continue
        M = np.zeros((ncol, nrows))  # transposed front: M[column, row]
        r0 = 0
        for f in fl:
            parts = fac_parts[f]
            A = fac_mats[f]  # factors are stored transposed too: (columns, rows)
            for a in range(parts.shape[0]):
                c0 = d * pos[parts[a]]
                for c in range(d):
                    for rr in range(A.shape[1]):
                        M[c0 + c, r0 + rr] = A[d * a + c, rr]
            r0 += A.shape[1]
            fac_mats[f] = np.empty((0, 0))
        for q in front:
            pos[q] = -1
        kp = 0
        for a in range(ng):
            q = front[a]
            done[q] = True
            order[n_elim] = q
            n_elim += 1
            head[q] = -1
            pr = np.arange(d)
            kq, dr, ac = _house_qr(M, nrows, ncol, d * a, d * a + d, tol, pr, True, kp)
            for c in range(d):
                perms[q, c] = pr[c]
            if dr > dropped:
                dropped = dr
            if ac < accepted:
                accepted = ac
            prank[q] = kq
            rank += kq
            Rparts[q] = front[a:].copy()
            Rmats[q] = M[d * a:, kp:kp + kq].T.copy()
            kp += kq
        # contribution block: rows kp.., columns of the other front particles
        nr2 = nrows - kp
        nc2 = ncol - d * ng
        if nr2 <= 0 or nc2 <= 0:
            continue
        C = M[d * ng:, kp:].copy()
        if nr2 > nc2:
            perm2 = np.arange(nc2)
            k2, _, _ = _house_qr(C, nr2, nc2, 0, nc2, 0.0, perm2, False)
            C = C[:, :k2].copy()  # rows k2.. are exactly zero (tol 0: only zero columns skipped)
            nr2 = k2
        parts2 = front[ng:].copy()
        if nf >= cap:
            cap *= 2
            al2 = np.zeros(cap, dtype=np.bool_)
            al2[:nf] = fac_alive[:nf]
            fac_alive = al2
        fac_parts.append(parts2)
        fac_mats.append(C)
        fac_alive[nf] = True
        nxt, nfac, nnode = _link(parts2, nf, head, nxt, nfac, nnode)
        nf += 1
        for q in parts2:
            key[q] = _front_size(q, head, nxt, nfac, fac_alive, fac_parts, stamp, tick)
            tick += 1
            hkey, hval, hn = _heap_push(hkey, hval, hn, key[q], q)
    return (rank, n_elim, order, prank, perms, Rparts, Rmats, dropped, accepted,
            fac_parts, fac_mats, fac_alive[:nf].copy())


@njit(cache=True)
def back_substitute(d, n_elim, order, prank, perms, Rparts, Rmats, g, X):
    """Complete the null vectors ``X`` (n·d × q; rows of the dense tail already set) through the
    R rows of the eliminated particles, in reverse elimination order; ``g`` holds the values of
    their free variables (one row per dependent column, consumed in that order)."""
    q = g.shape[1]
    gi = 0
    xp = np.empty((d, q))
    for step in range(n_elim - 1, -1, -1):
        p = order[step]
        kp = prank[p]
        front = Rparts[p]
        R = Rmats[p]
        for c in range(kp, d):
            for t in range(q):
                xp[c, t] = g[gi, t]
            gi += 1
        for rr in range(kp - 1, -1, -1):
            for t in range(q):
                s = 0.0
                for c in range(rr + 1, d):
                    s += R[rr, c] * xp[c, t]
                for a in range(1, front.shape[0]):
                    b = d * front[a]
                    for c in range(d):
                        s += R[rr, d * a + c] * X[b + c, t]
                xp[rr, t] = -s / R[rr, rr]
        for c in range(d):
            for t in range(q):
                X[d * p + perms[p, c], t] = xp[c, t]


def default_tol(d: int, n_rows: int, n: int) -> float:
    """Heath / SPQR-style tolerance 20 (m + n) ε max‖column‖ (entries and column norms are O(1):
    unit normals and lever arms ≤ the largest radius; see docs/rigidity.md for the margins)."""
    return 20.0 * (n_rows + d * n) * np.finfo(float).eps * 4.0


@njit(cache=True)
def _tail_matrix(n, d, fac_parts, fac_mats, alive, tail_parts):
    """The remaining (alive) factors as one dense matrix over the tail particles' columns,
    Fortran-ordered for LAPACK (rows × d·len(tail_parts))."""
    where = np.full(n, -1, dtype=np.int64)
    for a in range(tail_parts.shape[0]):
        where[tail_parts[a]] = a
    nr = 0
    for f in range(alive.shape[0]):
        if alive[f]:
            nr += fac_mats[f].shape[1]
    At = np.zeros((d * tail_parts.shape[0], nr))  # transposed: its C order is A's Fortran order
    r0 = 0
    for f in range(alive.shape[0]):
        if not alive[f]:
            continue
        parts = fac_parts[f]
        B = fac_mats[f]
        for a in range(parts.shape[0]):
            c0 = d * where[parts[a]]
            for c in range(d):
                for rr in range(B.shape[1]):
                    At[c0 + c, r0 + rr] = B[d * a + c, rr]
        r0 += B.shape[1]
    return At


class Factorization:
    """Rank and null space of a rigidity matrix (``n`` particles, ``d`` dof each).

    Built by :func:`factorize`. ``rank``; ``n_rows``; ``nullity = n d − rank``; ``dropped`` the
    largest column norm judged dependent and ``accepted`` the smallest pivot judged independent
    (their ratio is the margin of every rank decision, docs/rigidity.md); ``null_vectors(q, rng)``
    ``q`` random vectors of the null space (n d × q).
    """

    def __init__(self, n, d, n_rows, tol, elim, tail):
        self.n, self.d, self.n_rows, self.tol = n, d, n_rows, tol
        (r_e, self._n_elim, self._order, self._prank, self._perms, self._Rparts, self._Rmats,
         dr, ac) = elim[:9]
        self._tail_parts, R, piv, k = tail
        self._tail = (R, piv, k)
        self.rank = int(r_e + k)
        self.nullity = n * d - self.rank
        if k < len(piv) and R.shape[0] > k:
            dr = max(dr, abs(R[k, k]))
        if k:
            ac = min(ac, abs(R[k - 1, k - 1]))
        self.dropped, self.accepted = float(dr), float(ac)

    def null_vectors(self, q: int, rng) -> np.ndarray:
        n, d = self.n, self.d
        X = np.zeros((n * d, q))
        R, piv, k = self._tail
        nt = len(piv)
        if nt:
            gt = rng.standard_normal((nt - k, q))
            xt = np.empty((nt, q))
            xt[piv[k:]] = gt
            if k:
                xt[piv[:k]] = (-solve_triangular(R[:k, :k], R[:k, k:nt] @ gt, check_finite=False)
                               if nt > k else 0.0)
            cols = (d * self._tail_parts[:, None] + np.arange(d)).ravel()
            X[cols] = xt
        nfree = d * self._n_elim - int(self._prank[self._order[:self._n_elim]].sum())
        g = rng.standard_normal((nfree, q))
        back_substitute(d, self._n_elim, self._order, self._prank, self._perms, self._Rparts,
                        self._Rmats, g, X)
        return X


#: the sparse elimination hands the rest to LAPACK once the smallest front holds this fraction of
#: the remaining particles (and ≥ DENSE_MIN): measured CPU time per frame (docs/rigidity.md,
#: "Speed") 0.5 → 0.7: N = 10⁴ 101.7 → 71.3 s (tail 806 → 638 particles), N = 500 thickened
#: 3–5 % less; 0.9 gains 6 % more at N = 10⁴ but costs 4 % at N = 500; never (all sparse) is
#: 1.8× slower at N = 2000: the hand-written fronts are slower per flop than LAPACK
DENSE_FRAC = 0.7
DENSE_MIN = 48


def factorize(n, d, ci, cj, rptr, rows, tol=None, dense_min=DENSE_MIN, dense_frac=DENSE_FRAC) -> Factorization:
    """Factorise the rigidity matrix given by :func:`contact_rows` (multifrontal sparse QR, the
    dense remainder by LAPACK's column-pivoted QR with the same dependence rule)."""
    if tol is None:
        tol = default_tol(d, rows.shape[0], n)
    elim = eliminate(n, d, ci, cj, rptr, rows, tol, dense_min, dense_frac)
    n_elim, order = elim[1], elim[2]
    fac_parts, fac_mats, alive = elim[9], elim[10], elim[11]
    done = np.zeros(n, bool)
    done[order[:n_elim]] = True
    tail_parts = np.flatnonzero(~done)
    nt = d * len(tail_parts)
    if nt and alive.any():
        A = _tail_matrix(n, d, fac_parts, fac_mats, alive, tail_parts)
        A = A.T  # a Fortran-ordered view: no copy for LAPACK
        # column-pivoted QR; R is the upper triangle of the result (the Householder vectors below
        # it are never read: solve_triangular uses the upper part only)
        R, jpvt, _, _, info = dgeqp3(A, overwrite_a=True)
        if info != 0:
            raise RuntimeError(f"LAPACK dgeqp3 failed (info {info})")
        piv = jpvt - 1
        diag = np.abs(np.diag(R)[:min(R.shape)])
        small = np.flatnonzero(diag <= tol)
        k = int(small[0]) if len(small) else len(diag)
    else:
        R, piv, k = np.zeros((0, nt)), np.arange(nt), 0
    return Factorization(n, d, rows.shape[0], tol, elim, (tail_parts, R, piv, k))
