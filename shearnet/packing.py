"""Seeded random bidisperse packings without overlaps (spec §9.1).

LF_DEM's own generator (``LF_DEM -g``) aborts at HEAD, so shearnet has its own, which follows
the same recipe natively:

1. **Numbers and box** exactly as LF_DEM: radii ``a1 = 1`` and ``a2`` (default 1.4) with a
   volume share ``small_volume_share`` (default 1/2) of the small species,
   ``n1 = N (φ1/v1)/(φ1/v1 + φ2/v2)`` rounded half-down, ``n2 = N − n1``; cubic box
   ``L = [(4π/3)(n1 a1³ + n2 a2³)/φ]^{1/3}``; particles ``0 … n1−1`` are small
   (N = 500: 366 + 134, L = 17.6389 at φ = 0.56).
2. **Random positions**, uniform in the box, from ``numpy.random.default_rng(seed)``
   (overlaps allowed).
3. **Soft-sphere relaxation** with the radii inflated by ``inflate`` (1.01, as LF_DEM): every
   overlapping pair (plain periodic minimum image; there is no shear) repels with a harmonic
   force ``f = (a_i' + a_j' − r)`` along the line of centres; particles move overdamped,
   ``x ← x + dt F / a_i`` (Stokes mobility, as LF_DEM's relaxation), in a numba loop with a
   cell list (brute force below 3 cells per side). The step ``dt`` is the largest stable one
   for this stiffness, capped so that no particle moves more than ``0.1 a`` per step.
   An overdamped descent slows down near jamming, so the velocity is accelerated along the
   descent direction with the FIRE rule (Bitzek et al. 2006: inertia mixed toward the force
   direction, step grown while the power ``F·v`` stays positive, reset when it turns
   negative) — the fixed point, and hence the result, is that of the overdamped relaxation.
4. **Stop** when the minimum reduced gap of the inflated spheres is ``≥ −0.01`` (LF_DEM's
   criterion); with the true radii this leaves a minimum reduced gap of
   ``≥ 1.01·1.99 − 2 ≈ +0.0099``. The true-radius gap is then checked again by an
   independent all-pairs scan (a failure there is a bug, raised as an error).

The run is deterministic for a given seed (sequential numba loops, fixed summation order).
It reaches φ = 0.60 for N = 500 in about 0.1 s (plus the one-off numba compilation) and
φ = 0.62 in under a second; measured over 8 seeds, φ = 0.60 always succeeds (N = 50 … 500),
φ = 0.62 always for N ≥ 200 but not for N = 50 (small systems jam earlier), φ = 0.63 only
for some seeds. φ ≥ :data:`PHI_MAX` (0.635) is refused at once (random
bidisperse packings jam near 0.64, and the radii are inflated); below that, if the relaxation
stalls (no progress of the minimum gap for 8000 steps) or exceeds ``max_steps`` it raises
:class:`ConfigError` instead of hanging.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from .errors import ConfigError
from .io.lfdem.config import Configuration, min_reduced_gap

__all__ = ["PackingResult", "species_counts", "box_length", "random_packing", "PHI_MAX"]

#: volume fractions at or above this are refused before trying (random close packing)
PHI_MAX = 0.635
#: φ must lie in (0, PHI_LIMIT) (anything ≥ 0.74 cannot be packed by spheres at all)
PHI_LIMIT = 0.74


@dataclass
class PackingResult:
    """A packing: positions in ``[0, L)³``, radii, cubic box, and how it was made."""

    positions: np.ndarray
    radii: np.ndarray
    box: np.ndarray
    phi: float
    seed: int
    n_small: int
    n_large: int
    min_gap: float
    steps: int
    seconds: float

    def to_configuration(self):
        """As an :class:`shearnet.io.lfdem.config.Configuration` (LE offset 0, no contacts)."""
        return Configuration(self.positions.copy(), self.radii.copy(), self.box.copy(), 0.0, self.phi)


def species_counts(n: int, size_ratio: float = 1.4, small_volume_share: float = 0.5) -> tuple[int, int]:
    """``(n1, n2)`` as LF_DEM: ``n1 = N (φ1/v1)/(φ1/v1 + φ2/v2)`` rounded half-down."""
    _check_n(n)
    if not (size_ratio > 0 and math.isfinite(size_ratio)):
        raise ConfigError(f"size ratio must be > 0, not {size_ratio!r}")
    if not (0 <= small_volume_share <= 1):
        raise ConfigError(f"small_volume_share must be in [0, 1], not {small_volume_share!r}")
    v1, v2 = 1.0, size_ratio**3
    s1, s2 = small_volume_share / v1, (1 - small_volume_share) / v2
    x = n * s1 / (s1 + s2)
    n1 = math.floor(x) if x - math.floor(x) <= 0.5 else math.floor(x) + 1
    n1 = min(max(n1, 0), n)
    return n1, n - n1


def box_length(n1: int, n2: int, phi: float, size_ratio: float = 1.4) -> float:
    """Cubic box edge for the given counts and volume fraction."""
    return ((4.0 * math.pi / 3.0) * (n1 + n2 * size_ratio**3) / phi) ** (1.0 / 3.0)


def _check_n(n):
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ConfigError(f"N must be an integer, not {n!r}")
    if n < 2:
        raise ConfigError(f"N = {n}: a packing needs at least 2 particles")


# ---------------------------------------------------------------------------------------
# numba kernels
# ---------------------------------------------------------------------------------------


@njit(cache=True)
def _build_cells(pos, L, nc):
    n = pos.shape[0]
    head = -np.ones(nc * nc * nc, dtype=np.int64)
    nxt = np.empty(n, dtype=np.int64)
    cs = L / nc
    for i in range(n):
        cx = int(pos[i, 0] / cs) % nc
        cy = int(pos[i, 1] / cs) % nc
        cz = int(pos[i, 2] / cs) % nc
        c = (cx * nc + cy) * nc + cz
        nxt[i] = head[c]
        head[c] = i
    return head, nxt


@njit(cache=True, inline="always")
def _pair_force(pos, rad, i, j, L, force):
    """Add the harmonic repulsion of pair (i, j); return the reduced gap (inflated radii)."""
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    dz = pos[j, 2] - pos[i, 2]
    dx -= L * np.floor(dx / L + 0.5)
    dy -= L * np.floor(dy / L + 0.5)
    dz -= L * np.floor(dz / L + 0.5)
    s = rad[i] + rad[j]
    r2 = dx * dx + dy * dy + dz * dz
    if r2 >= s * s:
        return 1.0
    r = math.sqrt(r2)
    if r < 1e-12:  # coincident centres: push apart along x deterministically
        dx, r = 1e-12, 1e-12
    ov = s - r
    fx = ov * dx / r
    fy = ov * dy / r
    fz = ov * dz / r
    force[i, 0] -= fx
    force[i, 1] -= fy
    force[i, 2] -= fz
    force[j, 0] += fx
    force[j, 1] += fy
    force[j, 2] += fz
    return 2.0 * r / s - 2.0


@njit(cache=True)
def _forces(pos, rad, L, nc, force):
    """Harmonic overlap forces; returns the minimum reduced gap among overlapping pairs
    (1.0 if none overlaps)."""
    n = pos.shape[0]
    force[:, :] = 0.0
    gmin = 1.0
    if nc < 3:
        for i in range(n):
            for j in range(i + 1, n):
                g = _pair_force(pos, rad, i, j, L, force)
                if g < gmin:
                    gmin = g
        return gmin
    head, nxt = _build_cells(pos, L, nc)
    cs = L / nc
    for i in range(n):
        cx = int(pos[i, 0] / cs) % nc
        cy = int(pos[i, 1] / cs) % nc
        cz = int(pos[i, 2] / cs) % nc
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                for oz in range(-1, 2):
                    c = (((cx + ox) % nc) * nc + (cy + oy) % nc) * nc + (cz + oz) % nc
                    j = head[c]
                    while j >= 0:
                        if j > i:
                            g = _pair_force(pos, rad, i, j, L, force)
                            if g < gmin:
                                gmin = g
                        j = nxt[j]
    return gmin


@njit(cache=True)
def _relax(pos, rad, L, nc, target_gap, max_steps, dt_max, max_disp, stall_steps):
    """FIRE-accelerated overdamped descent; returns (steps, min inflated gap, status).

    status 0: converged; 1: max_steps reached; 2: stalled (no progress in stall_steps).
    """
    n = pos.shape[0]
    force = np.zeros((n, 3))
    vel = np.zeros((n, 3))
    inv_a = 1.0 / rad
    dt = 0.1 * dt_max
    alpha0 = 0.1
    alpha = alpha0
    n_pos = 0
    best = -np.inf
    best_step = 0
    g = _forces(pos, rad, L, nc, force)
    for step in range(max_steps):
        if g >= target_gap:
            return step, g, 0
        if g > best + 1e-6:
            best = g
            best_step = step
        elif step - best_step > stall_steps:
            return step, g, 2
        # overdamped drift F/a, accelerated with FIRE
        p = 0.0
        fn = 0.0
        vn = 0.0
        for i in range(n):
            for c in range(3):
                f = force[i, c] * inv_a[i]
                p += f * vel[i, c]
                fn += f * f
                vn += vel[i, c] * vel[i, c]
        fn = math.sqrt(fn)
        vn = math.sqrt(vn)
        if p > 0.0:
            for i in range(n):
                for c in range(3):
                    f = force[i, c] * inv_a[i]
                    vel[i, c] = (1.0 - alpha) * vel[i, c] + (alpha * vn / fn * f if fn > 0 else 0.0)
            n_pos += 1
            if n_pos > 5:
                dt = min(1.1 * dt, dt_max)
                alpha *= 0.99
        else:
            n_pos = 0
            dt *= 0.5
            alpha = alpha0
            vel[:, :] = 0.0
        # semi-implicit Euler step (unit "mass"), with a displacement cap
        vmax = 0.0
        for i in range(n):
            for c in range(3):
                vel[i, c] += dt * force[i, c] * inv_a[i]
            v2 = vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2
            if v2 > vmax:
                vmax = v2
        vmax = math.sqrt(vmax)
        h = dt
        if vmax * h > max_disp:
            h = max_disp / vmax
        for i in range(n):
            for c in range(3):
                x = pos[i, c] + h * vel[i, c]
                x -= L * math.floor(x / L)
                if x >= L:
                    x -= L
                pos[i, c] = x
        g = _forces(pos, rad, L, nc, force)
    return max_steps, g, 1


# ---------------------------------------------------------------------------------------
# public entry point
# ---------------------------------------------------------------------------------------


def random_packing(
    n: int,
    phi: float,
    seed: int = 1,
    *,
    size_ratio: float = 1.4,
    small_volume_share: float = 0.5,
    inflate: float = 1.01,
    target_gap: float = -0.01,
    max_steps: int = 200_000,
) -> PackingResult:
    """A random bidisperse packing of ``n`` spheres at volume fraction ``phi`` (see module
    docstring). Raises :class:`ConfigError` for bad arguments or when ``phi`` cannot be
    reached."""
    _check_n(n)
    if not isinstance(phi, (int, float, np.floating)) or isinstance(phi, bool) or not math.isfinite(phi):
        raise ConfigError(f"phi must be a number, not {phi!r}")
    if not (0.0 < phi < PHI_LIMIT):
        raise ConfigError(f"phi = {phi:g} is outside (0, {PHI_LIMIT:g})")
    if phi >= PHI_MAX:
        raise ConfigError(
            f"phi = {phi:g} is above what the random packer can reach (random bidisperse packings "
            f"jam near 0.64, and the radii are inflated by 1 %); phi <= 0.60 always works, up to "
            "about 0.62 for N >= 200"
        )
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, not {seed!r}")
    if not (inflate >= 1.0):
        raise ConfigError(f"inflate must be >= 1, not {inflate!r}")
    t0 = time.perf_counter()
    n1, n2 = species_counts(n, size_ratio, small_volume_share)
    L = box_length(n1, n2, phi, size_ratio)
    radii = np.empty(n)
    radii[:n1] = 1.0
    radii[n1:] = size_ratio
    if L <= 4 * radii.max() * inflate:
        raise ConfigError(
            f"N = {n} at phi = {phi:g} gives a box of {L:.4g} a, not larger than two large diameters "
            f"({4 * radii.max() * inflate:.4g} a): a particle would touch several images of another; "
            "use more particles or a lower phi"
        )
    rng = np.random.default_rng(int(seed))
    pos = rng.random((n, 3)) * L
    rad_inf = radii * inflate
    reach = 2.0 * rad_inf.max()
    nc = int(L // reach)
    if nc < 3:
        nc = 1  # brute force
    steps, g, status = _relax(pos, rad_inf, L, nc, float(target_gap), int(max_steps), 0.5, 0.1, 8_000)
    seconds = time.perf_counter() - t0
    if status != 0:
        why = "stopped making progress" if status == 2 else f"did not converge in {max_steps} steps"
        raise ConfigError(
            f"cannot pack N = {n} spheres at phi = {phi:g} without overlaps: the relaxation {why} "
            f"(minimum reduced gap {g:.4f} with radii inflated by {inflate:g}, target {target_gap:g}); "
            "this phi is above what the packer reaches; phi <= 0.60 always works, up to about 0.62 for N >= 200"
        )
    box = np.full(3, L)
    gap, i, j = min_reduced_gap(pos, radii, box, 0.0)
    if not gap > 0:
        raise ConfigError(  # pragma: no cover - would be a bug in the relaxation
            f"packing check failed: particles {i} and {j} overlap (reduced gap {gap:.4g})"
        )
    return PackingResult(pos, radii, box, (4 * math.pi / 3) * float(np.sum(radii**3)) / L**3,
                         int(seed), n1, n2, gap, int(steps), seconds)
