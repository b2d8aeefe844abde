"""Linear solvers for the resistance system R u = F (spec §4.8).

The default, ``cg``, is a preconditioned conjugate gradient on the pair-block matrix
(6×6 block-Jacobi, warm-started from the previous solution, capped iterations) written in
numba: no conversion to a sparse format, no symbolic analysis when pairs appear or vanish
(which LF_DEM pays almost every step). If it does not reach the tolerance within the cap it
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
from numba import njit

from ..errors import SolverError
from ..interfaces import LinearSolver
from .resistance import KIND_NONE, active_pairs, matvec3_into, matvec_into


@njit(cache=True)
def block_inverse(diag):
    n = diag.shape[0]
    inv = np.empty_like(diag)
    for k in range(n):
        inv[k] = np.linalg.inv(diag[k])
    return inv


@njit(cache=True)
def _dot(a, b):
    """a·b over flat (contiguous) vectors."""
    s = 0.0
    for k in range(a.shape[0]):
        s += a[k] * b[k]
    return s


@njit(cache=True)
def _precond_into(dinv, r, z):
    """z = D⁻¹ r block by block (6×6); returns r·z."""
    rz = 0.0
    for k in range(r.shape[0]):
        d = dinv[k]
        for a in range(6):
            s = 0.0
            for c in range(6):
                s += d[a, c] * r[k, c]
            z[k, a] = s
            rz += s * r[k, a]
    return rz


@njit(cache=True)
def _precond3_into(dinv, r, z):
    """:func:`_precond_into` for 3×3 blocks (the translational system; separate for the
    reason given at :func:`~shearnet.hydro.resistance.matvec3_into`)."""
    rz = 0.0
    for k in range(r.shape[0]):
        d = dinv[k]
        for a in range(3):
            s = d[a, 0] * r[k, 0] + d[a, 1] * r[k, 1] + d[a, 2] * r[k, 2]
            z[k, a] = s
            rz += s * r[k, a]
    return rz


@njit(cache=True, inline="always")
def _apply(diag, offd, act_i, act_j, act_p, x, y):
    if diag.shape[1] == 3:
        matvec3_into(diag, offd, act_i, act_j, act_p, x, y)
    else:
        matvec_into(diag, offd, act_i, act_j, act_p, x, y)


@njit(cache=True, inline="always")
def _precondition(dinv, r, z):
    if dinv.shape[1] == 3:
        return _precond3_into(dinv, r, z)
    return _precond_into(dinv, r, z)


@njit(cache=True)
def pcg(diag, offd, pi, pj, kind, dinv, b, x0, rtol, maxiter):
    """Block-Jacobi PCG; returns (x, iterations, relative residual ‖b − R x‖/‖b‖).

    Blocks of 6×6 (the full system, b of shape (N, 6)) or 3×3 (the translational system,
    (N, 3)); the vector updates run over the flat arrays and are the same for both.
    """
    n, nb = b.shape
    bf = np.ascontiguousarray(b).reshape(-1)
    bnorm = np.sqrt(_dot(bf, bf))
    if bnorm == 0.0:
        return np.zeros_like(b), 0, 0.0
    act_i, act_j, act_p = active_pairs(pi, pj, kind)
    x = x0.copy()
    r = np.empty((n, nb))
    q = np.empty((n, nb))
    z = np.empty((n, nb))
    p = np.empty((n, nb))
    xf, rf, qf, zf, pf = x.reshape(-1), r.reshape(-1), q.reshape(-1), z.reshape(-1), p.reshape(-1)
    m = n * nb
    _apply(diag, offd, act_i, act_j, act_p, x, q)
    rr = 0.0
    for k in range(m):
        rf[k] = bf[k] - qf[k]
        rr += rf[k] * rf[k]
    rz = _precondition(dinv, r, z)
    p[:] = z
    it = 0
    tol2 = (rtol * bnorm) ** 2
    while rr > tol2 and it < maxiter:
        _apply(diag, offd, act_i, act_j, act_p, p, q)
        pq = _dot(pf, qf)
        alpha = rz / pq
        rr = 0.0
        for k in range(m):
            xf[k] += alpha * pf[k]
            rf[k] -= alpha * qf[k]
            rr += rf[k] * rf[k]
        it += 1
        if rr <= tol2:
            break
        rz_new = _precondition(dinv, r, z)
        beta = rz_new / rz
        rz = rz_new
        for k in range(m):
            pf[k] = zf[k] + beta * pf[k]
    # true residual (guards against drift of the recurrence)
    _apply(diag, offd, act_i, act_j, act_p, x, q)
    rt = 0.0
    for k in range(m):
        e = bf[k] - qf[k]
        rt += e * e
    return x, it, np.sqrt(rt) / bnorm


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
    block_sizes: ClassVar[tuple[int, ...]] = (6, 3)

    def __init__(self, rtol: float = 1e-10) -> None:
        if not rtol > 0:
            from ..errors import ConfigError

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


class CGSolver(_Base):
    """Block-Jacobi PCG with warm start and a direct fallback (the default)."""

    name = "cg"
    param_names = ("rtol", "maxiter", "fallback")

    def __init__(self, rtol: float = 1e-6, maxiter: int = 2000, fallback: str = "splu") -> None:
        super().__init__(rtol)
        self.maxiter = int(maxiter)
        self.fallback = fallback
        self._fallback_solver: DirectSolver | None = None

    def solve_blocks(self, diag, offd, pi, pj, kind, rhs, x0=None):
        dinv = block_inverse(diag)
        single = rhs.ndim == 2
        bs = rhs[None] if single else rhs
        out = np.empty_like(bs)
        for k in range(bs.shape[0]):
            guess = np.zeros_like(bs[k]) if x0 is None else (x0 if x0.ndim == 2 else x0[k])
            x, it, res = pcg(diag, offd, pi, pj, kind, dinv, bs[k], guess, self.rtol, self.maxiter)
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
