"""Statistics of correlated time series: correlation strain, block-bootstrap intervals, and a
bimodality test on decorrelated samples (issue 13 item 4; docs/study.md §"Statistics").

A run's per-frame series (⟨n⟩, Z, f_3, σ, …) are correlated over a strain of order 0.1–1, so
neither the frame count nor a plain bootstrap gives honest errors. Here:

* :func:`correlation_strain` — the integrated autocorrelation strain
  γ_corr = Δγ (1/2 + Σ_{t≥1} ρ(t)), with Sokal's automatic window (the sum stops at the first
  lag M ≥ c·τ(M), c = 5): for an AR(1) series of coefficient r, τ = (1 + r) / (2 (1 − r)).
  The standard error of a mean over a strain Γ is then σ √(2 γ_corr / Γ).
* :func:`block_bootstrap` — the moving-block bootstrap (Künsch 1989) of any statistic, blocks
  of 5 γ_corr (so that block means are nearly independent), percentile interval.
* :func:`bimodality` — a 1- against a 2-component Gaussian mixture (scikit-learn's
  ``GaussianMixture``) by BIC on samples thinned to one per 2 γ_corr, *and* Ashman's separation
  D = √2 |μ₁ − μ₂| / √(s₁² + s₂²) > 2, *and* Hartigan's dip test rejecting unimodality
  (p < 0.05, the ``diptest`` package) on the samples dequantised over their lattice: BIC alone
  prefers two components for any skewed unimodal law once there are enough samples; D > 2 is
  the condition for a mixture of two normals to be clearly bimodal (Ashman, Bird & Zepf 1994);
  and both are fooled by a count with a point mass at zero (n and Z of a nearly empty network
  take the values 0, 4/N, 6/N, … with most frames at 0): a mixture component collapses onto the
  repeated value (the Gaussian-mixture likelihood is unbounded there), which gives ΔBIC ≈ 40–60
  and D ≈ 2–4 for a distribution whose only mode is 0. The dip test (Hartigan & Hartigan 1985)
  asks the nonparametric question — does the empirical distribution depart from the closest
  unimodal one — and is not fooled by an atom at the boundary once the lattice gaps are smoothed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConfigError

#: Sokal's window constant (the autocorrelation sum stops at the first lag M ≥ C·τ(M))
SOKAL_C = 5.0
#: the thinning of the bimodality test keeps one sample per this many τ
DECORRELATION = 2.0
#: the dip test's level, and how many dequantising jitters its p-value is the median over
DIP_ALPHA = 0.05
DIP_JITTERS = 11
#: bootstrap blocks span this many τ: the variance of block means of length b underestimates the
#: variance of the mean by ≈ 2τ/b (AR(1): 43 % at b = 2τ, 20 % at 5τ), so intervals from short
#: blocks are too narrow (measured coverage of nominal 95 % on AR(1), n = 1000: 85 % at 2τ)
BLOCK_TAUS = 5.0


def _series(x, name: str = "series") -> np.ndarray:
    x = np.asarray(x, float).ravel()
    x = x[np.isfinite(x)]
    if len(x) < 4:
        raise ConfigError(f"{name}: need at least 4 finite samples, got {len(x)}")
    return x


def autocorrelation_time(x) -> float:
    """Integrated autocorrelation time τ = 1/2 + Σ_{t=1}^{M} ρ(t) in samples (Sokal's window).

    A constant series gives 0.5 (no correlation to measure)."""
    x = _series(x)
    n = len(x)
    d = x - x.mean()
    var = float(d @ d) / n
    if var == 0.0:
        return 0.5
    f = np.fft.rfft(d, 2 * n)  # zero padding: the linear, not circular, autocorrelation
    acf = np.fft.irfft(f * np.conj(f))[:n] / (var * n)
    tau = 0.5
    for m in range(1, n):
        tau += acf[m]
        if m >= SOKAL_C * tau:
            break
    return float(max(tau, 0.5))


def correlation_strain(x, dstrain: float) -> float:
    """Integrated autocorrelation strain of a series sampled every ``dstrain`` of strain."""
    if not dstrain > 0:
        raise ConfigError(f"correlation_strain: the sampling strain must be > 0, got {dstrain!r}")
    return autocorrelation_time(x) * float(dstrain)


@dataclass(frozen=True)
class Interval:
    """A statistic with its confidence interval: ``value`` on the data, ``lo``–``hi`` the
    percentile interval at ``level`` from ``n_boot`` resamples of blocks of ``block`` samples."""

    value: float
    lo: float
    hi: float
    level: float
    block: int
    n_boot: int

    @property
    def half_width(self) -> float:
        return 0.5 * (self.hi - self.lo)

    def __contains__(self, v: float) -> bool:
        return self.lo <= v <= self.hi

    def __str__(self) -> str:
        return f"{self.value:.4g} [{self.lo:.4g}, {self.hi:.4g}]"


def block_length(x) -> int:
    """Samples per bootstrap block: BLOCK_TAUS × τ, at least 1, at most a quarter of the series
    (a run shorter than 20 τ gets blocks shorter than 5 τ, and too narrow an interval)."""
    x = _series(x)
    return int(min(max(1, math.ceil(BLOCK_TAUS * autocorrelation_time(x))), max(1, len(x) // 4)))


def _block_indices(rng, n: int, b: int, m: int) -> np.ndarray:
    """``m`` moving-block resamples of ``n`` indices: ⌈n/b⌉ blocks of ``b`` consecutive indices
    from uniform starts, wrapped circularly, cut to n; shape (m, n)."""
    starts = rng.integers(0, n, (m, -(-n // b)))
    return ((starts[:, :, None] + np.arange(b)) % n).reshape(m, -1)[:, :n]


def _percentiles(vals: np.ndarray, level: float) -> tuple[float, float]:
    if not np.isfinite(vals).any():
        return math.nan, math.nan
    a = (1 - level) / 2
    lo, hi = np.nanquantile(vals, [a, 1 - a])
    return float(lo), float(hi)


def _check_level(level: float, who: str) -> None:
    if not 0 < level < 1:
        raise ConfigError(f"{who}: level must lie in (0, 1), got {level!r}")


def block_bootstrap(x, stat: Callable[[np.ndarray], float] = np.mean, *, block: int | None = None,
                    n_boot: int = 2000, level: float = 0.95, seed: int = 0) -> Interval:
    """Moving-block bootstrap interval of ``stat`` over a correlated series ``x`` (rows of a 2-D
    ``x`` are resampled together, so a statistic of several aligned series is allowed).

    Each resample concatenates ⌈n/b⌉ blocks of ``b`` consecutive samples starting at uniformly
    drawn positions (circularly wrapped), cut to n. ``block`` defaults to
    :func:`block_length` of the first column."""
    arr = np.asarray(x, float)
    if arr.ndim == 1:
        arr = arr[np.isfinite(arr)]
    n = len(arr)
    if n < 4:
        raise ConfigError(f"block_bootstrap: need at least 4 samples, got {n}")
    _check_level(level, "block_bootstrap")
    b = block_length(arr if arr.ndim == 1 else arr[:, 0]) if block is None else int(block)
    if not 1 <= b <= n:
        raise ConfigError(f"block_bootstrap: block must lie in 1..{n}, got {block!r}")
    rng = np.random.default_rng(seed)
    vals = np.empty(n_boot)
    chunk = max(1, 2_000_000 // n)  # resamples drawn at once (index memory ≈ 16 MB)
    for r0 in range(0, n_boot, chunk):
        m = min(chunk, n_boot - r0)
        idx = _block_indices(rng, n, b, m)
        if stat is np.mean and arr.ndim == 1:  # the common case, vectorised
            vals[r0:r0 + m] = arr[idx].mean(axis=1)
        else:
            vals[r0:r0 + m] = [stat(arr[i]) for i in idx]
    lo, hi = _percentiles(vals, level)
    return Interval(float(stat(arr)), lo, hi, float(level), b, int(n_boot))


@dataclass(frozen=True)
class Bimodality:
    """Result of :func:`bimodality`: ``bimodal`` when BIC prefers two components by more than
    ``min_delta_bic``, Ashman's D exceeds 2 and the dip test rejects unimodality (``dip_p`` <
    ``DIP_ALPHA``); the fitted means, s.d.s and weights of the two components (ascending
    means), Hartigan's dip and its p-value, the samples used (one per ``stride``)."""

    bimodal: bool
    delta_bic: float  # BIC(1) − BIC(2): > 0 favours two components
    ashman_d: float
    means: tuple[float, float]
    sds: tuple[float, float]
    weights: tuple[float, float]
    samples: int
    stride: int
    dip: float = 0.0
    dip_p: float = 1.0


def dip_test(y, *, seed: int = 0) -> tuple[float, float]:
    """Hartigan's dip and its p-value (``diptest``), each the median over ``DIP_JITTERS``
    dequantisations of ``y``.

    A lattice-valued sample (a count over N particles: n and Z move in steps of 1/N, most often
    2/N as contacts come in pairs) has gaps the physics does not: the empirical CDF is flat
    between occupied values, which the dip reads as a departure from unimodality. Each value is
    spread uniformly over ±h, h the smallest spacing between distinct values (a continuous
    series has h ≈ 0 and is left as it is), which also fills the gaps of the pair lattice; the
    median over seeded jitters makes the p-value a property of the sample, not of one draw."""
    try:
        import diptest  # optional extra "stats"
    except ImportError as exc:
        raise ConfigError("bimodality needs the diptest package: pip install 'shearnet[stats]'") from exc
    y = _series(y, "dip_test")
    u = np.unique(y)
    h = float(np.diff(u).min()) if len(u) > 1 else 0.0
    rng = np.random.default_rng(seed)
    res = np.array([diptest.diptest(y + rng.uniform(-h, h, len(y))) for _ in range(DIP_JITTERS)])
    return float(np.median(res[:, 0])), float(np.median(res[:, 1]))


def bimodality(x, *, stride: int | None = None, min_delta_bic: float = 10.0, seed: int = 0) -> Bimodality:
    """Is the distribution of a correlated series bimodal? (P(n) in DST vs CST, paper Fig. 3).

    The series is thinned to every ``stride``-th sample (default DECORRELATION × τ), then a 1-
    and a 2-component Gaussian mixture are fitted; bimodal = ΔBIC > ``min_delta_bic`` (10:
    "very strong" evidence on Kass & Raftery's scale), D > 2 and the dip test's p < DIP_ALPHA
    (:func:`dip_test`). The conjunction is conservative: on 20 samples of two equally weighted,
    equally wide states the dip test detects D = 4.3 in ≈ 40 % of draws and D = 7 in ≈ 99 %
    (docs/study.md §4b), so "unimodal" on a short run means "not shown to be bimodal"."""
    try:
        from sklearn.mixture import GaussianMixture  # optional extra "stats"
    except ImportError as exc:
        raise ConfigError("bimodality needs scikit-learn: pip install 'shearnet[stats]'") from exc

    x = _series(x, "bimodality")
    s = max(1, math.ceil(DECORRELATION * autocorrelation_time(x))) if stride is None else int(stride)
    if s < 1:
        raise ConfigError(f"bimodality: stride must be >= 1, got {stride!r}")
    y = x[::s].reshape(-1, 1)
    if len(y) < 10:
        raise ConfigError(f"bimodality: {len(y)} decorrelated samples (every {s}th of {len(x)}); need at least 10 — "
                          "a longer run")
    if np.ptp(y) == 0:
        return Bimodality(False, -math.inf, 0.0, (float(y[0, 0]),) * 2, (0.0, 0.0), (1.0, 0.0), len(y), s)
    g1 = GaussianMixture(1, random_state=seed).fit(y)
    g2 = GaussianMixture(2, n_init=3, random_state=seed).fit(y)
    dbic = float(g1.bic(y) - g2.bic(y))
    order = np.argsort(g2.means_.ravel())
    mu = g2.means_.ravel()[order]
    sd = np.sqrt(g2.covariances_.ravel()[order])
    w = g2.weights_[order]
    d = float(math.sqrt(2.0) * abs(mu[1] - mu[0]) / math.sqrt(sd[0] ** 2 + sd[1] ** 2))
    dip, dip_p = dip_test(y, seed=seed)
    return Bimodality(bool(dbic > min_delta_bic and d > 2.0 and dip_p < DIP_ALPHA), dbic, d,
                      (float(mu[0]), float(mu[1])), (float(sd[0]), float(sd[1])), (float(w[0]), float(w[1])),
                      len(y), s, dip, dip_p)


def joint_block_bootstrap(series: list, stat: Callable[[list], float], *, n_boot: int = 1000,
                          level: float = 0.95, seed: int = 0) -> Interval:
    """Block-bootstrap interval of a statistic of several independent runs (e.g. Z_c from the
    frames of every rate of one φ): each run's rows are resampled in blocks of its own
    :func:`block_length` (of its first column), independently of the others, and ``stat`` gets
    the list of resampled runs. ``Interval.block`` is the longest block used."""
    runs = [np.asarray(s, float) for s in series]
    if not runs or any(len(r) < 4 for r in runs):
        raise ConfigError("joint_block_bootstrap: every run needs at least 4 samples")
    _check_level(level, "joint_block_bootstrap")
    blocks = [block_length(r if r.ndim == 1 else r[:, 0]) for r in runs]
    rng = np.random.default_rng(seed)
    vals = np.empty(n_boot)
    for k in range(n_boot):
        res = []
        for r, b in zip(runs, blocks):
            res.append(r[_block_indices(rng, len(r), b, 1)[0]])
        vals[k] = stat(res)
    lo, hi = _percentiles(vals, level)
    return Interval(float(stat(runs)), lo, hi, float(level), max(blocks), int(n_boot))
