"""Linear solvers for the resistance system R u = F (spec §4.8).

The default, ``cg``, is a preconditioned conjugate gradient on the pair-block matrix
(6×6 block-Jacobi, warm-started, capped iterations) written in numba: no conversion to a
sparse format, no symbolic analysis when pairs appear or vanish (which LF_DEM pays almost
every step). It works on block rows (each pair's block stored once per row, oriented, in row
order): every loop writes one row and sums in a fixed order, so it runs on several threads
(:mod:`shearnet.threads`) with results independent of the thread count. If it does not reach the tolerance within the cap it
falls back to a direct sparse solve; if that residual check also fails, ``SolverError``.
Direct solvers: ``splu`` (SciPy SuperLU, always available) and ``pardiso`` (MKL PARDISO via
pypardiso, optional extra). ``dense`` (LAPACK Cholesky) is for tests on small systems.
Measured comparison: docs/benchmarks.md.
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit, prange

from ..errors import ConfigError, SolverError
from ..interfaces import LinearSolver
from ..threads import kernel
from .resistance import KIND_NONE, block_rows


def _row_blocks(diag, offd, pi, rstart, rother, rpair, proto):
    """The full matrix by block rows, blocks oriented and in row order: row k's entries are
    ``start[k]:start[k+1]`` (``start[k] = rstart[k] + k``), the first its diagonal block, then
    its pairs (:func:`~shearnet.hydro.resistance.block_rows`), ``blk[e]`` = R^{k,l} (offd[p]
    or its transpose), ``other[e]`` = l. A row product then reads the blocks in memory order
    and sums in local registers (≈ 1.7× faster than the pair-by-pair scatter product).
    ``blk`` has the dtype of ``proto`` (float64, or float32 for large systems: CGSolver)."""
    n = rstart.shape[0] - 1
    nb = offd.shape[1]
    start = np.empty(n + 1, np.int64)
    for k in range(n + 1):
        start[k] = rstart[k] + k
    other = np.empty(rother.shape[0] + n, np.int64)
    blk = np.empty((rother.shape[0] + n, nb, nb), proto.dtype)
    for k in prange(n):
        w = start[k]
        other[w] = k
        for a in range(nb):
            for c in range(nb):
                blk[w, a, c] = diag[k, a, c]
        for e in range(rstart[k], rstart[k + 1]):
            w += 1
            o = offd[rpair[e]]
            other[w] = rother[e]
            if pi[rpair[e]] == k:  # row i of pair (i, j): R^{ij} = offd[p]ᵀ
                for a in range(nb):
                    for c in range(nb):
                        blk[w, a, c] = o[c, a]
            else:
                for a in range(nb):
                    for c in range(nb):
                        blk[w, a, c] = o[a, c]
    return start, other, blk


row_blocks = kernel(_row_blocks)


@njit(cache=True)
def spd_inverse(diag):
    """Inverse of every SPD diagonal block by Cholesky (LLᵀ, then L⁻ᵀL⁻¹), no LAPACK call per block."""
    n, nb = diag.shape[0], diag.shape[1]
    inv = np.empty_like(diag)
    L = np.zeros((nb, nb))
    Li = np.zeros((nb, nb))
    for k in range(n):
        a = diag[k]
        for j in range(nb):
            s = a[j, j]
            for c in range(j):
                s -= L[j, c] * L[j, c]
            if not s > 0.0:
                raise ValueError("diagonal block not positive definite")
            L[j, j] = np.sqrt(s)
            for i in range(j + 1, nb):
                s = a[i, j]
                for c in range(j):
                    s -= L[i, c] * L[j, c]
                L[i, j] = s / L[j, j]
        for j in range(nb):  # Li = L⁻¹ (lower)
            Li[j, j] = 1.0 / L[j, j]
            for i in range(j + 1, nb):
                s = 0.0
                for c in range(j, i):
                    s -= L[i, c] * Li[c, j]
                Li[i, j] = s / L[i, i]
        for i in range(nb):
            for j in range(i, nb):
                s = 0.0
                for c in range(j, nb):
                    s += Li[c, i] * Li[c, j]
                inv[k, i, j] = s
                inv[k, j, i] = s
    return inv


@njit(cache=True, inline="always")
def _row_product(k, start, other, blk, v, out):
    """out[k] = (R v)[k] = Σ_e blk[e] v[other[e]] over row k. Literal block sizes 6 and 3 and
    the row summed in locals, written once (1.3× faster than a run-time block size and a
    row updated in memory per entry)."""
    if out.shape[1] == 6:
        s0 = s1 = s2 = s3 = s4 = s5 = 0.0
        for e in range(start[k], start[k + 1]):
            l = other[e]
            for c in range(6):
                vc = v[l, c]
                s0 += blk[e, 0, c] * vc
                s1 += blk[e, 1, c] * vc
                s2 += blk[e, 2, c] * vc
                s3 += blk[e, 3, c] * vc
                s4 += blk[e, 4, c] * vc
                s5 += blk[e, 5, c] * vc
        out[k, 0] = s0
        out[k, 1] = s1
        out[k, 2] = s2
        out[k, 3] = s3
        out[k, 4] = s4
        out[k, 5] = s5
    else:
        s0 = s1 = s2 = 0.0
        for e in range(start[k], start[k + 1]):
            l = other[e]
            for c in range(3):
                vc = v[l, c]
                s0 += blk[e, 0, c] * vc
                s1 += blk[e, 1, c] * vc
                s2 += blk[e, 2, c] * vc
        out[k, 0] = s0
        out[k, 1] = s1
        out[k, 2] = s2


@njit(cache=True, inline="always")
def _block_mul(m, k, v, out):
    """out[k] = m[k] v[k]; returns v[k]·out[k]."""
    dot = 0.0
    if v.shape[1] == 6:
        for a in range(6):
            acc = 0.0
            for c in range(6):
                acc += m[k, a, c] * v[k, c]
            out[k, a] = acc
            dot += acc * v[k, a]
    else:
        for a in range(3):
            acc = m[k, a, 0] * v[k, 0] + m[k, a, 1] * v[k, 1] + m[k, a, 2] * v[k, 2]
            out[k, a] = acc
            dot += acc * v[k, a]
    return dot


@njit(cache=True, inline="always")
def _fixed_sum(part):
    """Σ part in index order (the deterministic reduction of the parallel kernels)."""
    s = 0.0
    for k in range(part.shape[0]):
        s += part[k]
    return s


@njit(cache=True, inline="always")
def _residual_row(k, start, other, blk, b, x, r):
    """r[k] = b[k] − (R x)[k]; returns |r[k]|²."""
    _row_product(k, start, other, blk, x, r)
    s = 0.0
    for a in range(b.shape[1]):
        r[k, a] = b[k, a] - r[k, a]
        s += r[k, a] * r[k, a]
    return s


def _pcg(dinv, start, other, blk, b, x0, rtol, maxiter):
    """Block-Jacobi PCG over block rows; returns (x, iterations, relative residual ‖b − R x‖/‖b‖).

    Blocks of 6×6 (the full system, b of shape (N, 6)) or 3×3 (the translational system,
    (N, 3)); the matrix as :func:`row_blocks` gives it. Every loop writes one row; the dot
    products are per-row partial sums added in row order, so the iterates do not depend on
    the number of threads. Three parallel loops per iteration: q = R p with p·q, the x/r/z
    updates with r·r and r·z, the p update.
    """
    n, nb = b.shape
    part = np.empty(n)
    part2 = np.empty(n)
    for k in prange(n):
        s = 0.0
        for a in range(nb):
            s += b[k, a] * b[k, a]
        part[k] = s
    bnorm = np.sqrt(_fixed_sum(part))
    if bnorm == 0.0:
        return np.zeros_like(b), 0, 0.0
    x = x0.copy()
    r = np.empty((n, nb))
    q = np.empty((n, nb))
    z = np.empty((n, nb))
    p = np.empty((n, nb))
    for k in prange(n):
        part2[k] = _residual_row(k, start, other, blk, b, x, r)
        part[k] = _block_mul(dinv, k, r, z)
        for a in range(nb):
            p[k, a] = z[k, a]
    rr = _fixed_sum(part2)
    rz = _fixed_sum(part)
    it = 0
    tol2 = (rtol * bnorm) ** 2
    while rr > tol2 and it < maxiter:
        for k in prange(n):
            _row_product(k, start, other, blk, p, q)
            s = 0.0
            for a in range(nb):
                s += p[k, a] * q[k, a]
            part[k] = s
        alpha = rz / _fixed_sum(part)
        for k in prange(n):
            s = 0.0
            for a in range(nb):
                x[k, a] += alpha * p[k, a]
                r[k, a] -= alpha * q[k, a]
                s += r[k, a] * r[k, a]
            part2[k] = s
            part[k] = _block_mul(dinv, k, r, z)
        rr = _fixed_sum(part2)
        it += 1
        if rr <= tol2:
            break
        rz_new = _fixed_sum(part)
        beta = rz_new / rz
        rz = rz_new
        for k in prange(n):
            for a in range(nb):
                p[k, a] = z[k, a] + beta * p[k, a]
    # true residual (guards against drift of the recurrence)
    for k in prange(n):
        part[k] = _residual_row(k, start, other, blk, b, x, q)
    return x, it, np.sqrt(_fixed_sum(part)) / bnorm


pcg = kernel(_pcg)


def to_csr(diag: np.ndarray, offd: np.ndarray, pi: np.ndarray, pj: np.ndarray, kind: np.ndarray) -> sp.csr_matrix:
    """The full symmetric matrix in CSR (for direct solvers and tests); 6×6 or 3×3 blocks."""
    n, nb = diag.shape[0], diag.shape[1]
    act = kind != KIND_NONE
    bi = np.concatenate([np.arange(n), pj[act], pi[act]])
    bj = np.concatenate([np.arange(n), pi[act], pj[act]])
    blocks = np.concatenate([diag, offd[act], np.transpose(offd[act], (0, 2, 1))])
    ab = np.arange(nb)
    rows = (nb * bi[:, None, None] + ab[None, :, None]) + 0 * ab[None, None, :]
    cols = (nb * bj[:, None, None] + ab[None, None, :]) + 0 * ab[None, :, None]
    return sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(nb * n, nb * n))


class _Base(LinearSolver):
    param_names: ClassVar[tuple[str, ...]] = ("rtol",)
    param_docs: ClassVar[dict[str, str]] = {
        "rtol": "a solve whose relative residual exceeds max(1000 rtol, 1e-8) is an error"}
    block_sizes: ClassVar[tuple[int, ...]] = (6, 3)

    def __init__(self, rtol: float = 1e-10) -> None:
        if not rtol > 0:
            raise ConfigError(f"solver rtol must be > 0, got {rtol!r}")
        self.rtol = float(rtol)
        self.last_iterations = 0
        self.last_residual = 0.0
        self.fallbacks = 0

    def _check(self, a, x, b) -> None:
        bn = np.linalg.norm(b)
        res = np.linalg.norm(a @ x - b) / bn if bn > 0 else 0.0
        self.last_residual = float(res)
        if not np.isfinite(res) or res > max(1e3 * self.rtol, 1e-8):
            raise SolverError(
                f"linear solve failed: relative residual {res:.3e} exceeds the tolerance "
                f"{max(1e3 * self.rtol, 1e-8):.1e} (ill-conditioned resistance matrix; "
                "check sd_coeff > 0 and the overlaps)"
            )


class DirectSolver(_Base):
    """Direct sparse solve with residual check (SuperLU, or PARDISO when installed)."""

    name = "splu"

    def _factor_solve(self, a: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        lu = spla.splu(a.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        return lu.solve(b)

    def solve_blocks(self, diag, offd, pi, pj, kind, rhs, x0=None):
        a = to_csr(diag, offd, pi, pj, kind)
        size = diag.shape[0] * diag.shape[1]
        b = rhs.reshape(-1, size).T
        x = self._factor_solve(a, np.ascontiguousarray(b))
        x = x.reshape(size, -1)
        for k in range(x.shape[1]):
            self._check(a, x[:, k], b[:, k])
        return x.T.reshape(rhs.shape)


class PardisoSolver(DirectSolver):
    name = "pardiso"

    def _factor_solve(self, a, b):
        try:
            import pypardiso
        except ImportError as exc:
            raise SolverError("solver 'pardiso' needs the optional package pypardiso: pip install 'shearnet[pardiso]'") from exc
        return pypardiso.spsolve(a.tocsr(), b)


class DenseSolver(DirectSolver):
    name = "dense"

    def _factor_solve(self, a, b):
        import scipy.linalg as sla

        return sla.cho_solve(sla.cho_factor(a.toarray()), b)


#: From this many particles on, ``precision = "auto"`` stores the matrix blocks of the CG in
#: single precision: there the product streams the blocks from memory, and half the bytes make
#: it 1.47× faster (N = 4000 and 16 000), where at N = 500 (in cache) the conversion makes it
#: 0.72× (docs/benchmarks.md §2).
SINGLE_MIN_N = 2000
PRECISIONS = ("auto", "double", "single")


class CGSolver(_Base):
    """Block-Jacobi PCG with warm start and a direct fallback (the default).

    ``precision``: the matrix blocks of the iteration in ``"double"`` or ``"single"`` precision
    (vectors, products and sums stay double); ``"auto"``: single from :data:`SINGLE_MIN_N`
    particles on. Single precision is a backward error of ≈ 3e-8 relative in the resistance
    matrix (symmetric, as both orientations of a block round alike), far below the lubrication
    model's own; the CG then solves that matrix to ``rtol``."""

    name = "cg"
    param_names = ("rtol", "maxiter", "fallback", "precision")
    param_docs = {"rtol": "relative residual at which the CG stops",
                  "maxiter": "CG iterations before the fallback solver takes the system",
                  "fallback": "direct solver for a system the CG does not solve in maxiter",
                  "precision": 'matrix blocks of the iteration in "double" or "single" precision; "auto": single '
                               f'from {SINGLE_MIN_N} particles on; one of `"auto"`, `"double"`, `"single"`'}

    def __init__(self, rtol: float = 1e-6, maxiter: int = 2000, fallback: str = "splu",
                 precision: str = "auto") -> None:
        super().__init__(rtol)
        if precision not in PRECISIONS:
            raise ConfigError(f"[solver] precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
        self.maxiter = int(maxiter)
        self.fallback = fallback
        self.precision = precision
        self._fallback_solver: DirectSolver | None = None

    def block_dtype(self, n: int):
        """dtype of the CG's matrix blocks for a system of ``n`` particles."""
        single = self.precision == "single" or (self.precision == "auto" and n >= SINGLE_MIN_N)
        return np.float32 if single else np.float64

    def solve_blocks(self, diag, offd, pi, pj, kind, rhs, x0=None):
        try:
            dinv = spd_inverse(diag)
        except ValueError as exc:
            raise SolverError(f"linear solve failed: {exc} (check sd_coeff > 0)") from exc
        proto = np.zeros(1, self.block_dtype(diag.shape[0]))
        rows = row_blocks(diag, offd, pi, *block_rows(diag.shape[0], pi, pj, kind), proto)
        single = rhs.ndim == 2
        bs = rhs[None] if single else rhs
        out = np.empty_like(bs)
        for k in range(bs.shape[0]):
            guess = np.zeros_like(bs[k]) if x0 is None else (x0 if x0.ndim == 2 else x0[k])
            x, it, res = pcg(dinv, *rows, bs[k], guess, self.rtol, self.maxiter)
            self.last_iterations = it
            self.last_residual = res
            if not (res <= self.rtol * 10) or not np.isfinite(res):
                self.fallbacks += 1
                if self._fallback_solver is None:
                    self._fallback_solver = {"splu": DirectSolver, "pardiso": PardisoSolver,
                                             "dense": DenseSolver}[self.fallback](self.rtol)
                x = self._fallback_solver.solve_blocks(diag, offd, pi, pj, kind, bs[k])
            out[k] = x
        return out[0] if single else out


SOLVERS = (CGSolver, DirectSolver, PardisoSolver, DenseSolver)
