"""The numbers behind every figure, computed from a sweep folder (finished and partial points).

Each function returns plain dicts of numpy arrays; the figure functions in
:mod:`shearnet.plots.figures` only draw them, so tests check these values, not pixels.
Per-φ dicts are keyed by φ rounded to 6 digits, rates sorted increasingly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.rigidity.lifetimes import EFOLD_BLOCK_STRAIN, e_folding_interval, membership_runs
from ..analysis.rigidity.run import core_overlap, memberships
from ..analysis.run import DISCARD_STRAIN, RunStatistics, block_sem
from ..analysis.sweep_measures import RunSummary, core_onset_rate, stress_susceptibility, z_conditioned
from ..errors import ConfigError
from ..sweep.averages import PointData, averages_of, load_point, pool_runs, state_key
from ..sweep.compact import snapshot_frame
from ..sweep.driver import read_index


@dataclass
class SweepData:
    """The loaded points of a sweep folder."""

    out: Path
    name: str
    points: list[PointData]
    rows: list[dict[str, Any]]  # index rows of the loaded points (same order)
    n_planned: int
    discard: float
    averages: list[dict[str, Any]] = field(default_factory=list)
    all_rows: list[dict[str, Any]] = field(default_factory=list)  # every index row
    _state: list | None = field(default=None, init=False, repr=False, compare=False)  # state_points() cache

    @property
    def n_done(self) -> int:
        return sum(1 for r in self.rows if r.get("status") == "done")

    @property
    def n_failed(self) -> int:
        return sum(1 for r in self.all_rows if r.get("status") == "failed")

    @property
    def partial(self) -> bool:
        """Points still to run (not finished, not failed) or loaded points still being written."""
        return self.n_done + self.n_failed < self.n_planned or any(not p.complete for p in self.points)

    @property
    def phis(self) -> list[float]:
        return sorted({key(p.phi) for p in self.points})

    def state_points(self) -> list[tuple[PointData, dict, dict]]:
        """One (point, index row, averages) per state point (φ, γ̇), sorted: the runs of one
        state point (seeds) pooled by :func:`~shearnet.sweep.averages.pool_runs` — the sweep's
        averaging rule (docs/analysis.md): every curve over γ̇ (χ_σ, onsets, brackets) sees each
        rate once. The pooled row lists the runs' ``seeds``; ``seed`` reads "1 2 3"."""
        if self._state is None:
            groups: dict[tuple[float, float], list] = {}
            for p, r, a in zip(self.points, self.rows, self.averages):
                groups.setdefault(state_key(p), []).append((p, r, a))
            out = []
            for (phi, rate), g in sorted(groups.items()):
                if len(g) == 1:
                    out.append(g[0])
                    continue
                if not all(isinstance(p, PointData) for p, _, _ in g):
                    raise ConfigError(f"{self.out}: {len(g)} rows at φ = {phi:g}, γ̇ = {rate:g}; a points CSV "
                                      "holds one row per state point (seeds pooled): write it again with --csv")
                seeds = [r.get("seed") for _, r, _ in g]
                pooled = pool_runs([p for p, _, _ in g])
                row = {**g[0][1], "seeds": seeds, "seed": " ".join(str(x) for x in seeds),
                       "status": "done" if all(r.get("status") == "done" for _, r, _ in g) else "running"}
                out.append((pooled, row, averages_of(pooled)))
            self._state = out
        return self._state

    def by_phi(self) -> dict[float, list[tuple[PointData, dict, dict]]]:
        """Per φ the state points (:meth:`state_points`: seeds pooled) in order of γ̇."""
        out: dict[float, list] = {}
        for p, r, a in self.state_points():
            out.setdefault(key(p.phi), []).append((p, r, a))
        return dict(sorted(out.items()))

    def note(self) -> str:
        """The 'partial data' label put on every figure (empty when the sweep is complete)."""
        if not self.partial:
            return ""
        running = [p for p in self.points if not p.complete]
        s = f"PARTIAL DATA: {self.n_done} of {self.n_planned} points finished"
        s += f" ({self.n_failed} failed)" if self.n_failed else ""
        if running:
            s += "; open symbols: runs in progress (strain " + ", ".join(
                f"{p.strain.max():.2g}" for p in running) + ")"
        return s


def key(phi: float) -> float:
    return round(float(phi), 6)


def load_sweep_dir(out: str | Path, discard: float | None = None, min_frames: int = 20,
                   part: str | None = None) -> SweepData:
    """Load every point of a sweep folder that has a run file with at least ``min_frames`` frames
    (only those of the labelled ``part`` when given: a sweep of parts mixes scenes)."""
    out = Path(out)
    idx = read_index(out)
    d = float(discard if discard is not None else idx["sweep"].get("discard_strain", DISCARD_STRAIN))
    rows_all = list(idx["points"])
    if part is not None:
        labels = sorted({r.get("label", "") for r in rows_all})
        rows_all = [r for r in rows_all if r.get("label", "") == part]
        if not rows_all:
            raise ConfigError(f"{out}: no part labelled {part!r} (parts: {', '.join(map(repr, labels))})")
    pts, rows = [], []
    for row in rows_all:
        h5 = out / row["file"]
        if not h5.exists():
            continue
        try:
            pd = load_point(h5, d)
        except Exception:  # a point that has not written anything usable yet
            continue
        if pd.fsel.sum() < min_frames:
            continue
        pts.append(pd)
        rows.append(row)
    if not pts:
        raise ConfigError(f"{out}: no point has data yet (need run files with >= {min_frames} frames)")
    sd = SweepData(out=out, name=idx["sweep"].get("name", out.name) + (f" [{part}]" if part else ""), points=pts,
                   rows=rows, n_planned=len(rows_all), discard=d)
    sd.averages = [averages_of(p) for p in pts]
    sd.all_rows = rows_all
    return sd


# ------------------------------------------------------------------ per-φ averages (Figs. 2, 6-8, 12)
AVG_KEYS = ("viscosity", "viscosity_err", "stress", "stress_err", "n", "n_err", "Z", "Z_err", "Z_net",
            "lcc_fraction", "lcc_fraction_net", "lcc_extent_x", "lcc_extent_y", "lcc_extent_z",
            "f0", "f1", "f2", "f3", "core3", "presence3", "molloy_reed", "max_degree", "max_coreness_seen")


def averages_by_phi(sd: SweepData) -> dict[float, dict[str, np.ndarray]]:
    out = {}
    for phi, items in sd.by_phi().items():
        d = {"rate": np.array([p.rate for p, _, _ in items]),
             "complete": np.array([p.complete for p, _, _ in items])}
        for k in AVG_KEYS:
            d[k] = np.array([a.get(k, math.nan) for _, _, a in items], float)
        out[phi] = d
    return out


# ------------------------------------------------------------------ Fig. 1
def degree_distributions(sd: SweepData) -> dict[float, dict[str, Any]]:
    """P(Z_i) per point, normalised by N·T (frames after the transient)."""
    out = {}
    for phi, items in sd.by_phi().items():
        P = []
        for p, _, _ in items:
            deg = p.net.degree[p.fsel]
            P.append(np.bincount(deg.ravel(), minlength=9) / deg.size)
        L = max(len(x) for x in P)
        out[phi] = {"rate": np.array([p.rate for p, _, _ in items]),
                    "P": np.array([np.pad(x, (0, L - len(x))) for x in P])}
    return out


# ------------------------------------------------------------------ Figs. 3-4
def temporal_distributions(sd: SweepData, name: str, bins: int = 40,
                           value_range: tuple[float, float] | None = None) -> dict[float, dict[str, Any]]:
    """Per φ: for each rate the histogram density P(x) of the per-frame series ``name`` (n or Z)."""
    if value_range is None:
        hi = max(float(np.max(p.net.series(name)[p.fsel])) for p in sd.points)
        value_range = (0.0, 1.0) if name == "n" else (0.0, max(hi * 1.05, 1e-3))
    edges = np.linspace(value_range[0], value_range[1], bins + 1)
    out = {}
    for phi, items in sd.by_phi().items():
        P = np.array([np.histogram(np.asarray(p.net.series(name), float)[p.fsel], bins=edges, density=True)[0]
                      for p, _, _ in items])
        out[phi] = {"rate": np.array([p.rate for p, _, _ in items]), "edges": edges, "P": P,
                    "modes": np.array([count_modes(row) for row in P])}
    return out


def count_modes(density: np.ndarray, smooth: int = 3, min_height: float = 0.1) -> int:
    """Number of separated maxima of a histogram (moving average over ``smooth`` bins; a
    maximum counts if it exceeds ``min_height`` of the highest and the dip between two
    counted maxima falls below 60 % of the lower one)."""
    y = np.convolve(np.asarray(density, float), np.ones(smooth) / smooth, mode="same")
    if not np.any(y > 0):
        return 0
    top = y.max()
    peaks = [i for i in range(len(y)) if y[i] >= min_height * top and (i == 0 or y[i] > y[i - 1])
             and (i == len(y) - 1 or y[i] >= y[i + 1])]
    kept = []
    for i in peaks:
        if kept and y[kept[-1]:i + 1].min() > 0.6 * min(y[kept[-1]], y[i]):
            if y[i] > y[kept[-1]]:
                kept[-1] = i
            continue
        kept.append(i)
    return len(kept)


# ------------------------------------------------------------------ Fig. 5
def z_vs_stress(sd: SweepData) -> dict[float, dict[str, np.ndarray]]:
    """Per φ: instantaneous (σ_xz, Z) of every frame after the transient, all rates."""
    out = {}
    for phi, items in sd.by_phi().items():
        sig, Z, rate = [], [], []
        for p in (run for q, _, _ in items for run in q.members):  # per run: its own strain axis
            f = p.fsel
            sig.append(np.interp(p.net.strain[f], p.strain, p.stress))
            Z.append(p.net.Z[f])
            rate.append(np.full(f.sum(), p.rate))
        out[phi] = {"stress": np.concatenate(sig), "Z": np.concatenate(Z), "rate": np.concatenate(rate)}
    return out


def binned_mean(x: np.ndarray, y: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres, mean of y per x-bin (NaN where empty), counts."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    inside = (x >= edges[0]) & (x <= edges[-1])
    nb = len(edges) - 1
    cnt = np.bincount(idx[inside], minlength=nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.bincount(idx[inside], weights=y[inside], minlength=nb) / cnt
    m[cnt == 0] = np.nan
    return 0.5 * (edges[1:] + edges[:-1]), m, cnt


def monotonic_fraction(stress: np.ndarray, Z: np.ndarray, bins: int = 20) -> float:
    """Fraction of consecutive stress bins (log-spaced, populated) where the mean Z does not fall."""
    s = np.asarray(stress, float)
    ok = s > 0
    if ok.sum() < 4:
        return math.nan
    edges = np.geomspace(s[ok].min(), s[ok].max() * (1 + 1e-9), bins + 1)
    _, m, cnt = binned_mean(s[ok], np.asarray(Z)[ok], edges)
    m = m[cnt >= 5]
    if len(m) < 2:
        return math.nan
    return float(np.mean(np.diff(m) >= -0.02 * max(np.nanmax(m), 1e-9)))


def _z_max(sd: SweepData) -> float:
    """Upper end of the Z bins: just above the largest Z of any frame after the transient."""
    return max(float(p.net.Z[p.fsel].max()) for p in sd.points) * 1.01 + 1e-9


# ------------------------------------------------------------------ Fig. 9
def lcc_vs_Z(sd: SweepData, bins: int = 30, z_max: float | None = None) -> dict[float, dict[str, np.ndarray]]:
    """Per φ, Z-binned means over all frames: LCC fraction f, Molloy–Reed s (finite values) and γ̇."""
    zmax = z_max or _z_max(sd)
    edges = np.linspace(0.0, zmax, bins + 1)
    out = {}
    for phi, items in sd.by_phi().items():
        Z = np.concatenate([p.net.Z[p.fsel] for p, _, _ in items])
        f = np.concatenate([p.net.lcc_fraction[p.fsel] for p, _, _ in items])
        s = np.concatenate([p.net.molloy_reed[p.fsel] for p, _, _ in items])
        g = np.concatenate([np.full(p.fsel.sum(), p.rate) for p, _, _ in items])
        c, mf, cnt = binned_mean(Z, f, edges)
        s = np.where(np.isfinite(s) & (s > 0), s, np.nan)
        _, ms, _ = binned_mean(Z, s, edges)
        _, mg, _ = binned_mean(Z, g, edges)
        out[phi] = {"Z": c, "f": mf, "s": ms, "rate": mg, "count": cnt}
    return out


def molloy_reed_crossing(Z: np.ndarray, denom: np.ndarray, dz: float = 0.05, z_max: float = 2.0,
                         min_count: int = 3) -> float:
    """Z_c as the divergence of the Molloy–Reed susceptibility (paper §III B): frames binned by
    their mean degree Z (bins of ``dz`` up to ``z_max``, at least ``min_count`` frames), the
    first Z where the binned denominator 2Z − ⟨Z_i²⟩ of s turns from positive to negative,
    interpolated linearly. NaN if it never does (no giant component, or too few frames)."""
    edges = np.arange(0.0, z_max + dz / 2, dz)
    c, m, cnt = binned_mean(Z, denom, edges)
    ok = (cnt >= min_count) & np.isfinite(m)
    c, m = c[ok], m[ok]
    for i in range(1, len(c)):
        if m[i - 1] > 0 >= m[i]:
            return float(c[i - 1] + (c[i] - c[i - 1]) * m[i - 1] / (m[i - 1] - m[i]))
    return math.nan


def z_c_estimates(sd: SweepData, dz: float = 0.05) -> dict[float, dict[str, float]]:
    """Per φ, the GCC / 2-core emergence (paper ≈ 0.28) from all frames of all rates:
    ``molloy_reed`` (divergence of s, :func:`molloy_reed_crossing`) and ``f1_max`` (the Z of the
    maximum of the Z-binned 1-shell fraction f_1, where the paper finds the 2-core born)."""
    edges = np.arange(0.0, 2.0 + dz / 2, dz)
    out = {}
    for phi, items in sd.by_phi().items():
        Z = np.concatenate([p.net.Z[p.fsel] for p, _, _ in items])
        z2 = np.concatenate([p.net.Z2[p.fsel] for p, _, _ in items])
        f1 = np.concatenate([p.net.f_k[p.fsel][:, 1] if p.net.kmax >= 1 else np.zeros(p.fsel.sum())
                             for p, _, _ in items])
        c, mf1, cnt = binned_mean(Z, f1, edges)
        ok = (cnt >= 3) & np.isfinite(mf1)
        out[phi] = {"molloy_reed": molloy_reed_crossing(Z, 2.0 * Z - z2, dz),
                    "f1_max": float(c[ok][np.argmax(mf1[ok])]) if ok.any() else math.nan}
    return out


# ------------------------------------------------------------------ Fig. 13
def fk_distributions(sd: SweepData, p: PointData, ks=(2, 3), bins: int = 25) -> dict[int, dict[str, np.ndarray]]:
    st = RunStatistics(discard_strain=p.discard).compute(p.net)
    out = {}
    for k in ks:
        dens, edges = st.distribution("f_k", k=k, bins=bins, range=(0.0, 1.0))
        out[k] = {"P": dens, "edges": edges}
    return out


# ------------------------------------------------------------------ Figs. 14-15
def summaries(items) -> list[RunSummary]:
    """The sweep measures' view of state points ``(point, row, averages)``: the frames each
    point's averaging window keeps (``PointData.fsel``; per seed for pooled points)."""
    return [RunSummary.from_result(p.net, phi=p.phi, rate=p.rate, stress=a["stress"], viscosity=a["viscosity"],
                                   frames=p.fsel) for p, _, a in items]


def z_conditioned_by_phi(sd: SweepData, bins: int = 30) -> dict[float, dict[str, np.ndarray]]:
    zmax = _z_max(sd)
    return {phi: z_conditioned(summaries(items), bins=bins, z_range=(0.0, zmax))
            for phi, items in sd.by_phi().items()}


# ------------------------------------------------------------------ Fig. 16
def chi_and_f3(sd: SweepData, smoothing: int = 1) -> dict[float, dict[str, Any]]:
    """Per φ: rate, ⟨f_3⟩ (3-core fraction), χ_σ = ∂σ/∂γ̇, the 3-core onset (present in ≥ 5 % of
    the frames, :func:`~shearnet.analysis.sweep_measures.core_onset_rate`, with its bootstrap
    bracket) and the rate of max χ_σ."""
    out = {}
    for phi, items in sd.by_phi().items():
        rate = np.array([p.rate for p, _, _ in items])
        sig = np.array([a["stress"] for _, _, a in items])
        f3 = np.array([a.get("core3", 0.0) for _, _, a in items])
        chi = stress_susceptibility(rate, sig, smoothing) if len(rate) > 1 else np.full(len(rate), np.nan)
        onset, lo, hi = core_onset_rate(summaries(items), k=3)
        rmax = float(rate[np.nanargmax(chi)]) if np.isfinite(chi).any() else math.nan
        out[phi] = {"rate": rate, "stress": sig, "f3": f3, "chi": chi, "rate_3core_onset": onset,
                    "3core_onset_bracket": (lo, hi), "rate_max_chi": rmax}
    return out


# ------------------------------------------------------------------ Figs. 17-19
def core_stress_series(p: PointData, bins: int = 30) -> dict[str, Any]:
    """σ̄^k(γ) for every k and the system Σ_i σ_i^xz, plus their distributions (log-spaced bins).

    σ̄^k = (1/f_k) Σ_{coreness k} σ_i^xz (paper Eq. 2, stresslets in F_CL a/(6π)), k = 0 the
    particles without frictional contact (docs/analysis.md); the system value is
    Σ_i σ_i^xz = V σ_xz. P(σ̄^k) integrates to the fraction of time group k exists.
    A pooled state point (several seeds): P over all its frames, the traces of its first run.
    """
    def traces(q):
        f = q.fsel
        cs = q.net.core_stress[f]
        return q.net.strain[f], {k: cs[:, k] for k in range(cs.shape[1])}, q.net.sigma_xz[f] * q.net.volume

    full = traces(p)
    trace = traces(p.members[0]) if len(p.members) > 1 else full  # over strain: one run (the first seed)
    _, series, total = full
    allv = np.concatenate([v[np.isfinite(v) & (v > 0)] for v in list(series.values()) + [total]])
    if len(allv) == 0:
        allv = np.array([1.0, 10.0])
    edges = np.geomspace(allv.min(), allv.max() * (1 + 1e-9), bins + 1)
    dist = {}
    for k, v in series.items():
        ok = np.isfinite(v) & (v > 0)
        h = np.histogram(v[ok], bins=edges)[0] / max(len(v), 1) / np.diff(np.log10(edges))
        dist[k] = h
    ok = np.isfinite(total) & (total > 0)
    dist["total"] = np.histogram(total[ok], bins=edges)[0] / max(len(total), 1) / np.diff(np.log10(edges))
    return {"strain": trace[0], "series": trace[1], "total": trace[2], "edges": edges, "P": dist,
            "phi": p.phi, "rate": p.rate, "runs": len(p.members)}


#: the paper's Fig. 13: (a) φ = 0.54 (CST) and (b) φ = 0.55 (DST), each at its highest rate
FIG13_PHIS = (0.54, 0.55)


def fig13_picks(sd: SweepData, targets=FIG13_PHIS) -> list[dict[str, Any]]:
    """The panels of Fig. 13: for each of the paper's φ (0.54, 0.55) the sweep's φ closest to it
    (a tie goes to the larger φ), at its highest rate; a φ standing in for two targets is drawn
    once. Each panel: ``phi``, ``point``, ``targets`` (the paper's φ it stands for) and ``note``
    ("" when the sweep has the paper's φ, else which paper φ it replaces)."""
    by = sd.by_phi()
    if not by:
        raise ConfigError("Fig. 13: no point in the data")
    phis = sorted(by)
    panels: dict[float, list[float]] = {}
    for t in targets:
        best = min(phis, key=lambda f: (abs(f - t), -f))
        panels.setdefault(best, []).append(t)
    out = []
    for phi, ts in panels.items():
        missing = [t for t in ts if abs(t - phi) > 1e-9]
        note = ("" if not missing else "closest to the paper's φ = " + ", ".join(f"{t:g}" for t in missing)
                + " (not in the sweep)")
        out.append({"phi": phi, "point": by[phi][-1][0], "targets": ts, "note": note})
    return out


def pick_core_stress_points(sd: SweepData) -> dict[str, dict[float, Any]]:
    """Per φ the runs of Figs. 17-19 (paper §IV A), each point used by one figure only:

    * ``onset`` (Fig. 17, "at the onset of shear thickening"): the lowest rate with a 2-shell
      present in ≥ 1 % of the frames, else the lowest rate;
    * ``below_3core`` (Fig. 18, "just below the appearance of the 3-core"): one rate below the
      3-core onset (the lowest rate with a 3-core in ≥ 5 % of the frames, :func:`chi_and_f3`; the
      highest rate if no rate has one); left out when that is the onset run of Fig. 17 (no rate
      between the two) or the lowest rate is the 3-core onset;
    * ``max_chi`` (Fig. 19, "at peak in stress susceptibility"): the rate of the largest
      χ_σ = ∂σ/∂γ̇ (:func:`chi_and_f3`); left out with fewer than two rates.

    ``left_out[which][φ]`` says why a φ has no point for a figure; ``core3_onset[φ]`` and
    ``max_chi_rate[φ]`` are the rates used (NaN if none)."""
    out: dict[str, dict] = {"onset": {}, "below_3core": {}, "max_chi": {}, "core3_onset": {},
                            "max_chi_rate": {}, "left_out": {"onset": {}, "below_3core": {}, "max_chi": {}}}
    chi = chi_and_f3(sd)
    for phi, items in sd.by_phi().items():
        pts = [p for p, _, _ in items]
        r3 = chi[phi]["rate_3core_onset"]
        i3 = next((i for i, p in enumerate(pts) if p.rate == r3), None)
        onset = next((p for p in pts if p.net.kmax >= 2 and (p.net.shell_size[p.fsel][:, 2] > 0).mean() >= 0.01),
                     pts[0])
        out["onset"][phi] = onset
        out["core3_onset"][phi] = pts[i3].rate if i3 is not None else math.nan
        below = pts[-1] if i3 is None else pts[i3 - 1] if i3 > 0 else None
        if below is None:
            out["left_out"]["below_3core"][phi] = f"the lowest rate (γ̇ = {pts[0].rate:g}) is the 3-core onset"
        elif below is onset:
            out["left_out"]["below_3core"][phi] = (
                f"the rate just below the 3-core onset is the onset run of Fig. 17 (γ̇ = {onset.rate:g})"
                if i3 is not None else f"no 3-core onset at any rate and the highest rate is the onset run of "
                                       f"Fig. 17 (γ̇ = {onset.rate:g})")
        else:
            out["below_3core"][phi] = below
        rmax = chi[phi]["rate_max_chi"]
        out["max_chi_rate"][phi] = rmax
        if math.isfinite(rmax):
            out["max_chi"][phi] = next(p for p in pts if p.rate == rmax)
        else:
            out["left_out"]["max_chi"][phi] = f"χ_σ needs at least two rates ({len(pts)} here)"
    return out


# ------------------------------------------------------------------ snapshots (Figs. 10-11)
def snapshot(sd: SweepData, k: int = 3) -> dict[str, Any]:
    """The frame (after the transient) whose largest coreness is exactly ``k`` and whose
    k-core is the largest, over all points: positions, radii, coreness, box (paper Fig. 10 is
    such a frame with k = 2, Fig. 11 with k = 3). ConfigError if no frame has max coreness k."""
    from ..io.hdf5 import open_run

    best, score = None, -1.0
    for p in sd.points:
        t = snapshot_frame(p.net.f_k, p.net.max_coreness, p.net.strain, p.discard, k)
        if t is not None and p.net.core_fraction[t, k] > score:
            best, score = (p, t), float(p.net.core_fraction[t, k])
    if best is None:
        raise ConfigError(f"no frame after the transient has maximum coreness {k}")
    p, t = best
    with open_run(p.path, live=True) as rd:
        if rd.compact:  # a compact study copy keeps the positions of the snapshot frames only
            pos = np.asarray(rd.file[f"snapshot/k{k}/positions"], float)
        else:
            pos = np.asarray(rd.frame(t).positions)
        rad, box = rd.radius, rd.box
    return {"positions": pos, "radii": rad, "coreness": p.net.coreness[t], "box": box, "k": k,
            "strain": float(p.net.strain[t]), "phi": p.phi, "rate": p.rate, "frame": t, "core_fraction": score}


# ------------------------------------------------------------------ what every figure states
# ------------------------------------------------------------------ rigidity (docs/rigidity.md)
def rigidity_by_phi(sd: SweepData, k: int = 3) -> dict[float, dict[str, np.ndarray]]:
    """Per φ and rate, over the averaging window of the points whose ``/analysis`` holds the
    rigidity measures: ⟨largest rigid cluster⟩ / N (``rigid``, block s.e. ``rigid_err``), the
    k-core and LCC fractions, the mean overlaps |C ∩ R|/|C| and |C ∩ R|/|R| over the frames
    where the structure exists (NaN if never), floppy modes and redundant constraints per
    particle, ⟨Z⟩ (frictional). Raises ConfigError when no point has rigidity data."""
    rows: list[tuple[float, dict[str, Any]]] = []
    for p, _, _ in sd.state_points():
        net = getattr(p, "net", None)
        if net is None or "largest_rigid_fraction" not in net.data:
            continue
        f = p.fsel
        ov = core_overlap(net, k)
        cf = net.core_fraction
        row = {"rate": p.rate, "complete": p.complete,
               "rigid": float(net.largest_rigid_fraction[f].mean()), "rigid_err": block_sem(net.largest_rigid_fraction[f]),
               "core": float(cf[f, k].mean()) if cf.shape[1] > k else 0.0, "lcc": float(net.lcc_fraction[f].mean()),
               "floppy": float(net.floppy_modes[f].mean()) / net.N, "redundant": float(net.redundant[f].mean()) / net.N,
               "Z": float(net.Z[f].mean())}
        for name in ("core_in_rigid", "rigid_in_core"):
            x = ov[name][f]
            row[name] = float(np.nanmean(x)) if np.isfinite(x).any() else math.nan
        rows.append((p.phi, row))
    if not rows:
        raise ConfigError("no point has rigidity data: run `shearnet analyze RUN.h5 --rigidity` "
                          "(or set [analysis] rigidity = true)")
    return _by_phi_and_rate(rows)


def _by_phi_and_rate(rows: list[tuple[float, dict[str, Any]]]) -> dict[float, dict[str, np.ndarray]]:
    """Per-point rows ``(φ, {"rate": …, name: value})`` as per-φ arrays in order of rate."""
    out: dict[float, dict[str, list]] = {}
    for phi, row in rows:
        d = out.setdefault(key(phi), {})
        for name, v in row.items():
            d.setdefault(name, []).append(v)
    return {phi: {name: np.asarray(v)[np.argsort(d["rate"])] for name, v in d.items()}
            for phi, d in sorted(out.items())}


#: the structures whose membership fig21 follows, as :func:`memberships` names them
LIFETIME_STRUCTURES = ("lcc", "core3", "rigid")


def lifetimes_by_phi(sd: SweepData, block_strain: float = EFOLD_BLOCK_STRAIN) -> dict[float, dict[str, np.ndarray]]:
    """Per φ and rate, how long particles stay members of the LCC (``lcc``), the 3-core
    (``core3``) and the largest rigid cluster (``rigid``, points with rigidity data), over each
    run's averaging window (:mod:`shearnet.analysis.rigidity.lifetimes`): ``<s>_lifetime`` the
    mean strain of the membership runs that start and end inside the window (NaN where none
    does), ``<s>_runs`` their number, ``<s>_frames`` the frames in which the structure exists,
    ``<s>_efold`` the strain lag at which the membership autocorrelation C(Δγ) falls to
    1/e with its block-bootstrap interval ``<s>_efold_lo``, ``<s>_efold_hi``
    (:func:`~shearnet.analysis.rigidity.lifetimes.e_folding_interval`: inf where C stays above
    1/e over the lags, NaN where membership never varies). Seeds of a state point are pooled
    exactly: their uncensored runs joined, their blocks of frames resampled together.
    Raises ConfigError when no point has the coreness series."""
    rows: list[tuple[float, dict[str, Any]]] = []
    for p, _, _ in sd.state_points():
        runs = [q for q in p.members if getattr(q, "net", None) is not None and "coreness" in q.net.data]
        if not runs:
            continue
        dur = {s: [] for s in LIFETIME_STRUCTURES}
        frames = {s: 0 for s in LIFETIME_STRUCTURES}
        members: dict[str, list] = {s: [] for s in LIFETIME_STRUCTURES}
        for q in runs:
            f = q.fsel
            g = q.net.strain[f]
            if len(g) < 2:
                continue
            for s, m in memberships(q.net).items():
                mw = m[f]  # the window's frames
                frames[s] += int(mw.any(axis=1).sum())
                d, cens, _ = membership_runs(mw, g)
                dur[s].append(d[~cens])
                members[s].append((mw, g))
        row: dict[str, Any] = {"rate": p.rate, "complete": p.complete}
        for s in LIFETIME_STRUCTURES:
            x = np.concatenate(dur[s]) if dur[s] else np.zeros(0)
            row[f"{s}_lifetime"] = float(x.mean()) if len(x) else math.nan
            row[f"{s}_runs"] = len(x)
            row[f"{s}_frames"] = frames[s]
            iv = e_folding_interval(members[s], block_strain) if frames[s] else None
            row[f"{s}_efold"], row[f"{s}_efold_lo"], row[f"{s}_efold_hi"] = \
                (iv.value, iv.lo, iv.hi) if iv is not None else (math.nan, math.nan, math.nan)
        rows.append((p.phi, row))
    if not rows:
        raise ConfigError("no point has the coreness series: the membership lifetimes need the network "
                          "analysis (`shearnet analyze RUN.h5`)")
    return _by_phi_and_rate(rows)


def describe(sd: SweepData) -> str:
    """N, φ, seeds and the averaging window of the loaded points, for every figure's footer
    and caption: e.g. ``N = 500; φ = 0.54, 0.56; 1 seed per point (seed 1); averages over
    strain ≥ 1 of runs to 3–6 (200–500 frames per point)``."""
    Ns = sorted({int(a["N"]) for a in sd.averages})
    seeds = sorted({r.get("seed") for r in sd.rows if r.get("seed") not in (None, "")})
    per = {}
    for p, r in zip(sd.points, sd.rows):
        per.setdefault((key(p.phi), p.rate), set()).add(r.get("seed"))
    nseed = sorted({len(v) for v in per.values()})

    def rng(a):
        return f"{min(a):g}" if min(a) == max(a) else f"{min(a):g}–{max(a):g}"

    seed_txt = (f"{rng(nseed)} seed{'s' if max(nseed) > 1 else ''} per point"
                + (f" (seed {', '.join(str(x) for x in seeds)})" if 0 < len(seeds) <= 4 else ""))
    return (f"N = {', '.join(str(n) for n in Ns)}; φ = {', '.join(f'{x:g}' for x in sd.phis)}; {seed_txt}; "
            f"averages over strain ≥ {rng([round(float(a['averaged_from']), 6) for a in sd.averages])} of runs to "
            f"{rng([round(float(a['strain_end']), 2) for a in sd.averages])} "
            f"({rng([int(a['frames']) for a in sd.averages])} frames per point)")


# ------------------------------------------------------------------ small CSV of per-point averages
CSV_COLUMNS = ["phi", "rate", "seed", "N", "status", "complete", "strain_end", "averaged_from", "frames",
               "wall_per_strain", "viscosity", "viscosity_err", "stress", "stress_err", "n", "n_err", "Z", "Z_err",
               "Z_net", "lcc_fraction", "lcc_fraction_net", "lcc_extent_x", "lcc_extent_y", "lcc_extent_z",
               "molloy_reed", "f0", "f1", "f2", "f3", "core3", "presence3", "max_degree", "max_coreness_seen"]


@dataclass
class AveragesOnly:
    """A point known by its per-point averages only (a row of a points CSV, no run file)."""

    phi: float
    rate: float
    N: int
    complete: bool
    strain: np.ndarray  # (strain_end,): what the partial-data note quotes


def load_points_csv(path: str | Path) -> SweepData:
    """The points of a CSV written by :func:`write_points_csv` (``study/*_points.csv``): enough
    for the figures of per-point averages (:data:`AVERAGE_FIGURES`), not for per-frame ones."""
    import csv

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such points CSV")
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    missing = [c for c in ("phi", "rate", "N", "complete", "strain_end", "averaged_from", "frames") if rows and c not in rows[0]]
    if not rows or missing:
        raise ConfigError(f"{path}: not a points CSV of `shearnet figures --csv` "
                          + (f"(missing columns {missing})" if missing else "(no rows)"))

    def num(v):
        try:
            return float(v)
        except ValueError:
            return math.nan

    pts, avs, meta = [], [], []
    for r in rows:
        a = {k: num(v) for k, v in r.items() if k not in ("status", "complete", "seed")}
        a["complete"] = r["complete"] == "True"
        pts.append(AveragesOnly(phi=a["phi"], rate=a["rate"], N=int(a["N"]), complete=a["complete"],
                                strain=np.array([a["strain_end"]])))
        avs.append(a)
        meta.append({"seed": r.get("seed"), "status": r.get("status", "")})
    return SweepData(out=path.parent, name=path.stem, points=pts, rows=meta, n_planned=len(rows),
                     discard=min(a["averaged_from"] for a in avs), averages=avs, all_rows=meta)


def write_points_csv(sd: SweepData, path: str | Path) -> Path:
    """One row per loaded point (finished or partial): the per-point averages of the figures."""
    import csv

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = sd.state_points()  # one row per state point, seeds pooled: the numbers the figures draw
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for p, r, a in rows:
            vals = {**a, "seed": r.get("seed", ""), "status": r.get("status", ""),
                    "wall_per_strain": r.get("wall_per_strain", "")}
            out = []
            for c in CSV_COLUMNS:
                v = vals.get(c, "")
                out.append(f"{v:.6g}" if isinstance(v, float) and math.isfinite(v) else
                           ("" if isinstance(v, float) else str(v)))
            w.writerow(out)
    return path
