"""Measures over a set of runs (a φ × γ̇ sweep): flow curve, stress susceptibility
χ_σ = ∂σ/∂γ̇, its maximum, the 3-core onset, and Z-conditioned averages (paper Figs. 14–16).

Each run enters as a :class:`RunSummary` (φ, γ̇, time-averaged σ and η, and the per-frame
Z, f_k and γ̇ series), built from arrays or read from a run file with ``/rheology`` and
``/analysis`` groups.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

import h5py

from ..errors import ConfigError, InputFileError
from .results import NetworkResult
from .run import averaging_mask, block_sem
from .statistics import block_bootstrap

XZ = 2
#: a k-core has set in at a rate when it is present in at least this fraction of the frames
#: (:func:`core_onset`; issue 13 item 4) — the one onset rule of the figures, tables and scripts
ONSET_PRESENCE = 0.05


@dataclass
class RunSummary:
    """What the sweep measures need from one run."""

    phi: float
    rate: float
    stress: float  # time-averaged shear stress σ_xz (output units)
    viscosity: float = float("nan")  # time-averaged η_r
    Z: np.ndarray = field(default_factory=lambda: np.zeros(0))  # per frame
    f_k: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))  # per frame × k
    #: the whole network's shells per frame × k (``f_k_network``; None for older files)
    f_k_network: np.ndarray | None = None
    frame_rate: np.ndarray | None = None  # per-frame shear rate (rate control: constant)
    stress_sem: float = float("nan")
    source: str = ""

    @classmethod
    def from_result(cls, result: NetworkResult, *, phi: float, rate: float, stress: float,
                    viscosity: float = float("nan"), discard_strain: float | None = None,
                    frames: np.ndarray | None = None, **kw) -> "RunSummary":
        """The frames the averaging rule keeps (:func:`~shearnet.analysis.run.averaging_start`),
        or the boolean mask ``frames`` where the caller already holds it (a pooled state point:
        each seed cut by its own window, which one mask over the joined strain cannot redo)."""
        if frames is None:
            sel, _ = averaging_mask(result.strain, discard_strain)
        else:
            sel = np.asarray(frames, bool)
            if sel.shape != np.shape(result.strain):
                raise ConfigError(f"RunSummary.from_result: frames mask has {sel.size} entries for "
                                  f"{np.size(result.strain)} frames")
        fr = result.shear_rate[sel]
        if not np.all(np.isfinite(fr)):
            fr = np.full(sel.sum(), rate)
        fkn = result.data.get("f_k_network")
        return cls(phi=phi, rate=rate, stress=stress, viscosity=viscosity, Z=result.Z[sel],
                   f_k=result.f_k[sel], f_k_network=None if fkn is None else np.asarray(fkn)[sel],
                   frame_rate=fr, **kw)

    @classmethod
    def from_h5(cls, path: str | Path, discard_strain: float | None = None) -> "RunSummary":
        """From a run file: ``/rheology`` (σ, η, γ̇) and ``/analysis`` (Z, f_k), averaged under
        the averaging rule."""
        path = Path(path)
        try:
            h5 = h5py.File(path, "r")
        except (OSError, FileNotFoundError) as exc:
            raise InputFileError(f"{path}: cannot open run file ({exc})") from None
        with h5:
            if "rheology" not in h5:
                raise InputFileError(f"{path}: no /rheology group (needed for the flow curve)")
            rh = h5["rheology"]
            sel, _ = averaging_mask(rh["strain"][()], discard_strain)
            if not sel.any():
                raise InputFileError(f"{path}: /rheology holds no samples")
            sig = rh["stress"][()][sel, XZ]
            eta = rh["viscosity"][()][sel] if "viscosity" in rh else np.full(sel.sum(), np.nan)
            rates = rh["shear_rate"][()][sel] if "shear_rate" in rh else None
            rate = float(h5.attrs.get("rate_in_force_units", np.nan))
            if not np.isfinite(rate) and rates is not None:
                rate = float(np.mean(rates))
            phi = float(h5.attrs.get("phi", np.nan))
            res = NetworkResult.read(h5)
        return cls.from_result(res, phi=phi, rate=rate, stress=float(np.mean(sig)),
                               viscosity=float(np.mean(eta)), discard_strain=discard_strain,
                               stress_sem=block_sem(sig), source=str(path))


def _group(runs: Iterable[RunSummary]) -> dict[float, list[RunSummary]]:
    out: dict[float, list[RunSummary]] = {}
    for r in runs:
        out.setdefault(round(float(r.phi), 10), []).append(r)
    for v in out.values():
        v.sort(key=lambda r: r.rate)
    return dict(sorted(out.items()))


def flow_curve(runs: Sequence[RunSummary]) -> dict[float, dict[str, np.ndarray]]:
    """Per φ: sorted ``rate``, ``stress`` σ(γ̇), ``viscosity`` η(γ̇) and ``stress_sem``."""
    out = {}
    for phi, rs in _group(runs).items():
        out[phi] = {"rate": np.array([r.rate for r in rs]), "stress": np.array([r.stress for r in rs]),
                    "viscosity": np.array([r.viscosity for r in rs]),
                    "stress_sem": np.array([r.stress_sem for r in rs])}
    return out


def smooth(y: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average over ``window`` (odd) points, shrinking at the ends."""
    y = np.asarray(y, float)
    if window <= 1:
        return y.copy()
    if window % 2 == 0:
        raise ConfigError(f"smoothing window must be odd, got {window}")
    h = window // 2
    out = np.empty_like(y)
    for i in range(len(y)):
        a, b = max(0, i - h), min(len(y), i + h + 1)
        w = min(i - a, b - 1 - i)  # symmetric window keeps linear functions exact
        out[i] = y[i - w:i + w + 1].mean()
    return out


def stress_susceptibility(rate: np.ndarray, stress: np.ndarray, smoothing: int = 1,
                          log: bool = False) -> np.ndarray:
    """χ_σ = ∂σ/∂γ̇ by second-order finite differences on the (non-uniform) rate grid.

    ``smoothing`` (odd number of points) applies a centred moving average to σ first;
    with ``log`` the derivative is taken on ln γ̇ and divided by γ̇,
    χ_σ = (1/γ̇) ∂σ/∂ln γ̇ (better conditioned on a geometric rate grid).
    """
    rate = np.asarray(rate, float)
    stress = np.asarray(stress, float)
    if rate.shape != stress.shape or rate.ndim != 1:
        raise ConfigError("rate and stress must be 1-D arrays of equal length")
    if len(rate) < 2:
        raise ConfigError("χ_σ needs at least two shear rates")
    order = np.argsort(rate)
    r, s = rate[order], smooth(stress[order], smoothing)
    if np.any(np.diff(r) <= 0):
        raise ConfigError("shear rates must be distinct")
    if log:
        chi = np.gradient(s, np.log(r)) / r
    else:
        chi = np.gradient(s, r)
    out = np.empty_like(chi)
    out[order] = chi
    return out


def stress_susceptibility_err(rate: np.ndarray, stress_err: np.ndarray, smoothing: int = 1,
                              log: bool = False) -> np.ndarray:
    """Standard error of :func:`stress_susceptibility` from the per-rate errors of σ.

    χ_σ is linear in σ, χ = J σ, so with independent runs (independent errors per rate)
    δχ_i = √(Σ_j J_ij² δσ_j²); J's columns are χ_σ of the unit vectors, i.e. exactly the finite
    differences and the smoothing used for χ_σ."""
    rate = np.asarray(rate, float)
    err = np.asarray(stress_err, float)
    if err.shape != rate.shape:
        raise ConfigError("rate and stress_err must be 1-D arrays of equal length")
    J = np.column_stack([stress_susceptibility(rate, np.eye(len(rate))[j], smoothing, log)
                         for j in range(len(rate))])
    return np.sqrt((J ** 2) @ (err ** 2))


def core_onset(rate: Sequence[float], presence: Sequence[np.ndarray], min_presence: float = ONSET_PRESENCE,
               **bootstrap) -> tuple[float, float, float]:
    """The 3-core (or any k-core) onset that does not grow with run length: the lowest rate at
    which the core is present (f_k > 0) in at least ``min_presence`` of the frames.

    ``presence[i]``: the per-frame 0/1 presence series of rate ``rate[i]`` (after the transient).
    Returns (onset, lo, hi): ``lo`` the lowest rate whose upper bootstrap bound reaches
    ``min_presence`` (the onset could be there), ``hi`` the lowest rate whose lower bound does
    (it is there for sure); NaN where no rate qualifies. The presence fraction converges with
    run length, unlike "any frame with a core" whose rate falls as runs get longer."""
    order = np.argsort(np.asarray(rate, float))
    onset = lo = hi = float("nan")
    for i in order:
        x = np.asarray(presence[i], float)
        if len(x) < 4:
            continue
        iv = block_bootstrap(x, **bootstrap)
        r = float(rate[i])
        if np.isnan(lo) and iv.hi >= min_presence:
            lo = r
        if np.isnan(onset) and iv.value >= min_presence:
            onset = r
        if np.isnan(hi) and iv.lo >= min_presence:
            hi = r
    return onset, lo, hi


def rate_of_max(rate: np.ndarray, values: np.ndarray) -> float:
    """Shear rate at which ``values`` (e.g. χ_σ) is largest."""
    values = np.asarray(values, float)
    if not np.isfinite(values).any():
        return float("nan")
    return float(np.asarray(rate)[np.nanargmax(values)])


def core_presence(f_k: np.ndarray, k: int = 3) -> np.ndarray:
    """Per frame, 1.0 where some particle has coreness ≥ ``k``, from a frames × shells array of
    shell fractions (``RunSummary.f_k``), else 0.0."""
    fk = np.atleast_2d(np.asarray(f_k, float))
    return (fk[:, k:].sum(axis=1) > 0).astype(float) if fk.shape[1] > k else np.zeros(len(fk))


def core_onset_rate(runs: Sequence[RunSummary], k: int = 3, min_presence: float = ONSET_PRESENCE,
                    **bootstrap) -> tuple[float, float, float]:
    """:func:`core_onset` (onset, lo, hi) of the k-core over the runs of one φ: the lowest rate
    whose k-core is present in ≥ ``min_presence`` of the frames (the frames the averaging rule
    keeps), not the lowest with any k-core frame, which falls as runs get longer."""
    rs = sorted(runs, key=lambda r: r.rate)
    if len({round(r.phi, 10) for r in rs}) > 1:
        raise ConfigError("core_onset_rate: give the runs of one volume fraction")
    return core_onset([r.rate for r in rs], [core_presence(r.f_k, k) for r in rs], min_presence, **bootstrap)


def z_conditioned(runs: Sequence[RunSummary], bins: int | np.ndarray = 40,
                  z_range: tuple[float, float] | None = None) -> dict[str, np.ndarray]:
    """Average f_k and γ̇ over the frames of all ``runs`` binned by their instantaneous Z.

    Returns ``Z`` (bin centres), ``edges``, ``count`` (frames per bin), ``f_k`` (bins × k;
    f_k^Z), ``core_fraction`` (bins × k) and ``rate`` (γ̇^Z), NaN for empty bins (Figs. 14–15);
    ``f_k_network`` the same of the whole network's shells when every run has them, else None.
    """
    if not runs:
        raise ConfigError("z_conditioned: no runs")
    Z = np.concatenate([np.asarray(r.Z, float) for r in runs])

    def joined(arrays):
        K = max(np.atleast_2d(a).shape[1] for a in arrays)
        return np.concatenate([np.pad(np.atleast_2d(a), ((0, 0), (0, K - np.atleast_2d(a).shape[1]))) for a in arrays])

    fk = joined([r.f_k for r in runs])
    rate = np.concatenate([np.asarray(r.frame_rate if r.frame_rate is not None else np.full(len(r.Z), r.rate),
                                      float) for r in runs])
    edges = np.histogram_bin_edges(Z, bins=bins, range=z_range)
    idx = np.clip(np.searchsorted(edges, Z, side="right") - 1, 0, len(edges) - 2)
    inside = (Z >= edges[0]) & (Z <= edges[-1])
    nb = len(edges) - 1
    count = np.bincount(idx[inside], minlength=nb)

    def binned(w):
        with np.errstate(invalid="ignore", divide="ignore"):
            m = np.bincount(idx[inside], weights=w[inside], minlength=nb) / count
        m[count == 0] = np.nan
        return m

    f = np.stack([binned(fk[:, k]) for k in range(fk.shape[1])], axis=1)
    g = binned(rate)
    cf = np.cumsum(f[:, ::-1], axis=1)[:, ::-1]
    fn = None
    if all(r.f_k_network is not None for r in runs):
        fkn = joined([r.f_k_network for r in runs])
        fn = np.stack([binned(fkn[:, k]) for k in range(fkn.shape[1])], axis=1)
    return {"Z": 0.5 * (edges[1:] + edges[:-1]), "edges": edges, "count": count, "f_k": f,
            "core_fraction": cf, "rate": g, "f_k_network": fn}


def sweep_table(runs: Sequence[RunSummary], smoothing: int = 1, k: int = 3) -> dict[float, dict[str, object]]:
    """Per φ: the flow curve, χ_σ, the rate of max χ_σ and the k-core onset (:func:`core_onset_rate`)."""
    out = {}
    curves = flow_curve(runs)
    groups = _group(runs)
    for phi, c in curves.items():
        chi = stress_susceptibility(c["rate"], c["stress"], smoothing) if len(c["rate"]) > 1 else np.full(1, np.nan)
        out[phi] = {**c, "chi": chi, "rate_max_chi": rate_of_max(c["rate"], chi),
                    "rate_core_onset": core_onset_rate(groups[phi], k=k)[0]}
    return out
