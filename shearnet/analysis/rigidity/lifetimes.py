"""How long structures live (issue 15 item 4, docs/rigidity.md).

Input: a membership matrix ``m`` (T × N bool: particle i belongs to the structure in frame t,
e.g. the 3-core, the largest cluster, the largest rigid cluster) and the frames' strains.

* **lifetimes**: every maximal run of consecutive memberships of one particle, frames a..b,
  lives ``γ_{b+1} − γ_a`` (the strain until the first frame it is out; the last frame's
  successor is extrapolated with the last strain step). Runs that touch the first or the last
  frame are *censored* (their true length is unknown) and flagged.
* **persistence** P(Δ) = Σ_{t,i} m_i(t) m_i(t+Δ) / Σ_{t,i} m_i(t): probability that a member is a
  member Δ frames later (1 at Δ = 0).
* **autocorrelation** C(Δ) = (⟨m m_Δ⟩ − ⟨m⟩⟨m_Δ⟩) / (⟨m⟩ − ⟨m⟩²) over the pairs (t, t + Δ)
  and particles (1 at Δ = 0, 0 for independent frames).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ...errors import ConfigError, InputFileError
from ..statistics import Interval


@njit(cache=True)
def _runs(m, gamma_next, strain):
    T, N = m.shape
    cap = T * N // 2 + 1
    dur = np.empty(cap)
    cens = np.empty(cap, dtype=np.bool_)
    start = np.empty(cap, dtype=np.int64)
    k = 0
    for i in range(N):
        t = 0
        while t < T:
            if not m[t, i]:
                t += 1
                continue
            a = t
            while t < T and m[t, i]:
                t += 1
            b = t - 1
            dur[k] = gamma_next[b] - strain[a]
            cens[k] = a == 0 or b == T - 1
            start[k] = a
            k += 1
    return dur[:k], cens[:k], start[:k]


@dataclass
class Lifetimes:
    """Lifetimes and correlations of one structure's membership over a run."""

    durations: np.ndarray  # strain each membership run lasted
    censored: np.ndarray  # run touches the first or last frame
    start_frame: np.ndarray
    lag: np.ndarray  # frames
    lag_strain: np.ndarray  # mean strain separation of the frame pairs at each lag
    persistence: np.ndarray
    autocorrelation: np.ndarray

    @property
    def mean_lifetime(self) -> float:
        """Mean strain of the uncensored runs (NaN if none)."""
        d = self.durations[~self.censored]
        return float(d.mean()) if len(d) else float("nan")

    def distribution(self, bins=30, censored: bool = False):
        """Histogram density of the lifetimes (uncensored unless ``censored``): (density, edges)."""
        d = self.durations if censored else self.durations[~self.censored]
        if not len(d):
            return np.zeros(0), np.zeros(1)
        return np.histogram(d, bins=bins, density=True)


def membership_runs(member: np.ndarray, strain: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The membership runs of a T × N membership matrix (module docstring): their durations
    (strain), whether each is censored (touches the first or last frame), their first frames."""
    m = np.ascontiguousarray(member, dtype=np.bool_)
    strain = np.asarray(strain, float)
    if m.ndim != 2 or len(strain) != m.shape[0]:
        raise InputFileError(f"membership has shape {m.shape} for {len(strain)} strains; expected (T, N)")
    T = m.shape[0]
    if T >= 2 and np.any(np.diff(strain) <= 0):
        raise InputFileError("frame strains must increase to measure lifetimes")
    step = strain[-1] - strain[-2] if T >= 2 else 0.0
    gamma_next = np.append(strain[1:], strain[-1] + step) if T else strain
    return _runs(m, gamma_next, strain)


def membership_lifetimes(member: np.ndarray, strain: np.ndarray, max_lag: int | None = None) -> Lifetimes:
    """:class:`Lifetimes` of a T × N membership matrix (module docstring)."""
    dur, cens, start = membership_runs(member, strain)
    sums = pair_sums(member, np.asarray(strain, float), max_lag)
    return Lifetimes(durations=dur, censored=cens, start_frame=start, lag=np.arange(len(sums)),
                     lag_strain=sums[:, 4] / np.maximum(sums[:, 0], 1), persistence=persistence(sums),
                     autocorrelation=autocorrelation(sums))


def pair_sums(member: np.ndarray, strain: np.ndarray, max_lag: int | None = None) -> np.ndarray:
    """Per lag Δ = 0 … ``max_lag`` (frames; default T − 1) the sums over the pairs (t, t + Δ)
    and particles that persistence and autocorrelation are made of: columns (pairs n, Σ m(t),
    Σ m(t+Δ), Σ m(t) m(t+Δ), Σ (γ_{t+Δ} − γ_t)). Sums of several runs of one state point
    (seeds, truncated to common lags) give their pooled persistence and autocorrelation exactly."""
    m = np.asarray(member, dtype=float)
    T, N = m.shape
    L = T if max_lag is None else min(T, max_lag + 1)
    out = np.zeros((L, 5))
    for d in range(L):
        a, b = m[:T - d], m[d:]
        out[d] = ((T - d) * N, a.sum(), b.sum(), (a * b).sum(), N * np.sum(strain[d:] - strain[:T - d]))
    return out


def persistence(sums: np.ndarray) -> np.ndarray:
    """P(Δ) = Σ m(t) m(t+Δ) / Σ m(t) from :func:`pair_sums` (NaN where no member)."""
    s = np.asarray(sums, float)
    return np.divide(s[:, 3], s[:, 1], out=np.full(len(s), np.nan), where=s[:, 1] > 0)


def autocorrelation(sums: np.ndarray) -> np.ndarray:
    """C(Δ) = (⟨m m_Δ⟩ − ⟨m⟩⟨m_Δ⟩) / √(⟨m⟩(1 − ⟨m⟩)⟨m_Δ⟩(1 − ⟨m_Δ⟩)) from :func:`pair_sums`
    (binary m: ⟨m²⟩ = ⟨m⟩); NaN where membership does not vary."""
    s = np.asarray(sums, float)
    n = np.maximum(s[:, 0], 1)
    pa, pb, pab = s[:, 1] / n, s[:, 2] / n, s[:, 3] / n
    var = np.sqrt(pa * (1 - pa) * pb * (1 - pb))
    return np.divide(pab - pa * pb, var, out=np.full(len(s), np.nan), where=var > 0)


def e_folding_strain(lag_strain: np.ndarray, acf: np.ndarray, level: float = math.exp(-1)) -> float:
    """The strain lag at which the autocorrelation first falls to ``level`` (1/e), linear
    between lags; NaN if it stays above it over the lags given (or is undefined)."""
    c = np.asarray(acf, float)
    below = np.flatnonzero(c <= level)
    if not len(below) or below[0] == 0 or not np.isfinite(c[: below[0] + 1]).all():
        return math.nan
    i = below[0]
    x0, x1, y0, y1 = lag_strain[i - 1], lag_strain[i], c[i - 1], c[i]
    return float(x0 + (y0 - level) * (x1 - x0) / (y0 - y1))


#: strain of the blocks that :func:`e_folding_interval` resamples: lags to half a block (0.3)
#: reach past most e-folding strains of the study's memberships (0.01–0.25 measured; longer
#: ones come out open, "inf"), and a window of 4.5 holds 7 blocks
EFOLD_BLOCK_STRAIN = 0.6


def e_folding_interval(runs, block_strain: float = EFOLD_BLOCK_STRAIN, *, n_boot: int = 400,
                       level: float = 0.95, seed: int = 0) -> Interval:
    """The e-folding strain of membership (:func:`e_folding_strain`) of one state point's runs,
    ``runs`` a list of (T × N membership, strains), with a block-bootstrap interval: each run is
    cut into consecutive blocks of ``block_strain``, the pair sums of :func:`pair_sums` are
    taken inside each block (lags to half a block), and the blocks of all runs are resampled
    with replacement. ``value`` from all blocks. A resample whose C stays above 1/e over the
    lags counts as beyond them (``hi`` = inf); ``value`` NaN with fewer than 2 blocks or where
    membership never varies."""
    if not 0 < level < 1:
        raise ConfigError(f"e_folding_interval: level must lie in (0, 1), got {level!r}")
    blocks, b = [], 0
    for m, g in runs:
        m, g = np.asarray(m, bool), np.asarray(g, float)
        if len(g) < 2:
            continue
        br = max(2, int(round(block_strain / float(np.median(np.diff(g))))))  # frames per block
        b = max(b, br)
        for i in range(len(g) // br):
            blocks.append(pair_sums(m[i * br:(i + 1) * br], g[i * br:(i + 1) * br], max_lag=br // 2))
    if len(blocks) < 2:
        return Interval(math.nan, math.nan, math.nan, float(level), 0, 0)
    L = min(len(x) for x in blocks)
    S = np.stack([x[:L] for x in blocks])

    def stat(tot: np.ndarray) -> float:
        c = autocorrelation(tot)
        if not np.isfinite(c[0]):
            return math.nan  # membership never varies in these blocks
        e = e_folding_strain(tot[:, 4] / np.maximum(tot[:, 0], 1), c)
        return e if np.isfinite(e) else math.inf

    value = stat(S.sum(axis=0))
    rng = np.random.default_rng(seed)
    vals = np.array([stat(S[rng.integers(0, len(S), len(S))].sum(axis=0)) for _ in range(n_boot)])
    vals = vals[~np.isnan(vals)]
    if np.isnan(value) or not len(vals):
        return Interval(value, math.nan, math.nan, float(level), b, int(n_boot))
    a = (1 - level) / 2
    # order statistics, not interpolation: inf (beyond the lags) sorts last and stays an open end
    lo, hi = np.quantile(vals, a, method="lower"), np.quantile(vals, 1 - a, method="higher")
    return Interval(float(value), float(lo), float(hi), float(level), b, int(n_boot))
