"""Statistics of one run: time averages, block standard errors, temporal distributions,
and the averaging rule every table uses.

**One averaging rule** (docs/analysis.md, "Averaging"): time averages leave out the start-up
transient, the strain below ``min(discard, γ_end / 2)`` with ``discard`` =
:data:`DISCARD_STRAIN` = 1 strain unit unless given — the first strain unit, or the first
half of a run shorter than two strain units. ``shearnet run``'s summary, ``shearnet
analyze``, the sweep's per-point averages and the figures all use it, and every table says
"averaged over strain ≥ X, K samples" with the K actually averaged.

>>> st = RunStatistics().compute(result)          # the rule; RunStatistics(discard_strain=2.0)
>>> st.mean["Z"], st.sem["Z"], st.degree_distribution, st.distribution("f_k", k=3)
>>> st.window                                      # 'averaged over strain ≥ 1, 400 frames'
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, InputFileError, NotComputedError
from ..io.hdf5 import open_run
from .kernels import degree_histogram
from .results import NetworkResult

#: scalar per-frame series averaged over time
SCALARS = ("n", "Z", "Z2", "Z_net", "molloy_reed", "molloy_reed_standard", "lcc_fraction",
           "lcc_fraction_net", "max_coreness", "sigma_xz",
           # the opt-in rigidity measures (averaged when computed)
           "floppy_modes", "redundant", "n_rigid_clusters", "largest_rigid_fraction", "max_constraint_coreness")
#: the start-up transient left out of every time average (strain units), see averaging_start
DISCARD_STRAIN = 1.0
#: tolerance on strain comparisons (strains are sums of steps)
_EPS = 1e-12


def averaging_start(strain_end: float, discard: float | None = None) -> float:
    """The strain from which time averages are taken: ``min(discard, strain_end / 2)``
    (``discard`` defaults to :data:`DISCARD_STRAIN`), so a short run keeps its second half."""
    d = DISCARD_STRAIN if discard is None else float(discard)
    if not (math.isfinite(d) and d >= 0):
        raise ConfigError(f"discard_strain must be a finite number >= 0, got {discard!r}")
    return min(d, 0.5 * float(strain_end))


def window_text(start: float, count: int, what: str = "samples") -> str:
    """The line every table carries: ``averaged over strain ≥ X, K samples``."""
    return f"averaged over strain ≥ {start:.4g}, {count} {what}"


def averaging_mask(strain: np.ndarray, discard: float | None = None) -> tuple[np.ndarray, float]:
    """``(selected, start)`` of the samples averaged under the rule (:func:`averaging_start`)."""
    strain = np.asarray(strain, float)
    if len(strain) == 0:
        return np.zeros(0, bool), math.nan
    start = averaging_start(strain.max(), discard)
    return strain >= start - _EPS, start


def block_sem(x: np.ndarray, n_blocks: int = 10) -> float:
    """Standard error of the mean of a correlated series from ``n_blocks`` contiguous block
    averages: s.d. of the block means / √n_blocks (Flyvbjerg–Petersen; blocks longer than the
    correlation time give independent means). NaN below 2 finite samples."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    nb = min(n_blocks, len(x))
    if nb < 2:
        return float("nan")
    blocks = np.array([b.mean() for b in np.array_split(x, nb)])
    return float(blocks.std(ddof=1) / np.sqrt(nb))


class RunStatistics:
    """Time averages and temporal distributions of a :class:`NetworkResult`.

    ``discard_strain``: the transient, applied through the averaging rule
    (:func:`averaging_start`; default :data:`DISCARD_STRAIN`); ``n_blocks`` sets the
    block-average error estimate.
    """

    def __init__(self, discard_strain: float | None = None, n_blocks: int = 10) -> None:
        averaging_start(math.inf, discard_strain)  # validates
        self.discard_strain = discard_strain
        self.n_blocks = int(n_blocks)
        self._res: NetworkResult | None = None
        self._sel: np.ndarray | None = None
        self.start = math.nan

    def compute(self, result: NetworkResult) -> "RunStatistics":
        if result.T == 0:
            raise InputFileError(f"{result.meta.get('source') or 'the result'} has no frames: nothing to average")
        self._sel, self.start = averaging_mask(result.strain, self.discard_strain)
        self._res = result
        return self

    def _need(self) -> tuple[NetworkResult, np.ndarray]:
        if self._res is None:
            raise NotComputedError("RunStatistics: call compute(result) first")
        return self._res, self._sel

    @property
    def n_frames(self) -> int:
        """K, the frames averaged."""
        return int(self._need()[1].sum())

    @property
    def window(self) -> str:
        """``averaged over strain ≥ X, K frames``."""
        return window_text(self.start, self.n_frames, "frames")

    def series(self, name: str, k: int | None = None) -> np.ndarray:
        res, sel = self._need()
        a = res.series(name)[sel] if name != "core_fraction" else res.core_fraction[sel]
        if k is not None:
            a = a[:, k] if k < a.shape[1] else np.full(len(a), 0.0 if name in ("f_k", "core_fraction") else np.nan)
        return a

    @property
    def mean(self) -> dict[str, Any]:
        """Time averages: scalars, and per-k vectors ``f_k``, ``core_fraction``, ``core_stress*``
        (NaN-ignoring: a core stress averages the frames where that shell exists),
        ``lcc_extent`` (3) and ``percolating`` (3, the fraction of time); with the rigidity
        measures also their scalars and ``rigid_percolating`` (3, the fraction of time)."""
        res, sel = self._need()
        out: dict[str, Any] = {k: float(np.mean(self.series(k))) for k in SCALARS if k in res.data}
        out["f_k"] = res.f_k[sel].mean(axis=0)
        out["core_fraction"] = res.core_fraction[sel].mean(axis=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a shell never present: NaN
            for name in ("core_stress", "core_stress_hydro", "core_stress_contact"):
                out[name] = np.nanmean(res.series(name)[sel], axis=0)
            out["lcc_extent"] = np.nanmean(res.lcc_extent[sel], axis=0)
        out["percolating"] = res.percolating[sel].mean(axis=0)
        if "rigid_percolating" in res.data:
            out["rigid_percolating"] = res.rigid_percolating[sel].mean(axis=0)
        out["presence"] = (res.shell_size[sel] > 0).mean(axis=0)
        return out

    @property
    def sem(self) -> dict[str, float]:
        """Block-average standard errors of the scalar time averages."""
        return {k: block_sem(self.series(k), self.n_blocks) for k in SCALARS if k in self._need()[0].data}

    @property
    def degree_distribution(self) -> np.ndarray:
        """P(Z_i), normalised by N·T (paper §III A)."""
        res, sel = self._need()
        counts = degree_histogram(np.ascontiguousarray(res.degree), np.ascontiguousarray(sel))
        return counts / (int(sel.sum()) * res.N)

    def distribution(self, name: str, k: int | None = None, bins: int | np.ndarray = 50,
                     range: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Temporal distribution P(x) of a per-frame series (``n``, ``Z``, ``f_k``, ``core_stress``...).

        Returns ``(density, edges)``. For per-k series (pass ``k``) only the frames where the
        shell exists enter, and the density is scaled by the fraction of such frames, so that
        its integral is the fraction of time the k-shell is observed (paper §IV A).
        """
        res, sel = self._need()
        x = self.series(name, k)
        if x.ndim != 1:
            raise ConfigError(f"{name} is per k: pass k=")
        weight = 1.0
        if k is not None:
            present = (res.shell_size[sel][:, k] > 0) if k <= res.kmax else np.zeros(len(x), bool)
            present &= np.isfinite(x)
            weight = present.mean() if len(x) else 0.0
            x = x[present]
        x = x[np.isfinite(x)]
        if len(x) == 0:
            edges = np.linspace(*(range or (0.0, 1.0)), (bins if np.isscalar(bins) else len(bins) - 1) + 1)
            return np.zeros(len(edges) - 1), edges
        dens, edges = np.histogram(x, bins=bins, range=range, density=True)
        return dens * weight, edges

    def write(self, group) -> None:
        """Write ``stats`` into an ``/analysis`` h5py group (time averages as attributes)."""
        if "stats" in group:
            del group["stats"]
        g = group.create_group("stats")
        g.attrs["averaged_from"] = self.start
        g.attrs["n_frames"] = self.n_frames
        mean, sem = self.mean, self.sem
        for k, v in mean.items():
            if np.ndim(v) == 0:
                g.attrs[f"mean_{k}"] = v
                if k in sem:
                    g.attrs[f"sem_{k}"] = sem[k]
            else:
                g.create_dataset(f"mean_{k}", data=np.asarray(v, float))
        g.create_dataset("degree_distribution", data=self.degree_distribution)


#: /rheology/step_error above which a sample interval had a step that was not converged: the
#: lubricated production state's chatter gives 3.2–5.6, converged steps < 0.02
UNCONVERGED_STEP_ERROR = 1.0
#: the share of such samples in the averaging window above which ``shearnet run`` warns
UNCONVERGED_WARN_SHARE = 0.1


def run_summary(path: str | Path, discard: float | None = None) -> dict[str, Any]:
    """What ``shearnet run`` prints: mean relative viscosity and frictional contacts per
    particle from ``/rheology``, and the network averages of ``/analysis`` if present, each
    under the averaging rule, with its window (``averaged_from``, ``samples`` / ``frames``)."""
    with open_run(path) as rd:
        strain = np.asarray(rd.rheology("strain"), float)
        eta = np.asarray(rd.rheology("viscosity"), float)
        zf = np.asarray(rd.rheology("frictional_contacts_per_particle"), float)
        # a file of an older version has no step_error column (NaN: not recorded)
        err = (np.asarray(rd.rheology("step_error"), float) if "step_error" in rd.file["rheology"]
               else np.full(len(strain), np.nan))
        net = NetworkResult.read(rd.file) if "analysis" in rd.file else None
    keep, start = averaging_mask(strain, discard)
    out: dict[str, Any] = {"strain_end": float(strain.max()) if len(strain) else 0.0, "averaged_from": start,
                           "samples": int(keep.sum())}
    for name, x in (("viscosity", eta[keep]), ("frictional_Z", zf[keep])):
        out[name] = float(np.mean(x)) if len(x) else math.nan
        out[name + "_err"] = block_sem(x)
    # the share of the window's samples after a step whose error estimate exceeded 1 (sliding
    # contacts chattering, docs/physics.md "Time-step convergence"); NaN where not recorded
    e = err[keep]
    e = e[np.isfinite(e)]
    out["unconverged_share"] = float(np.mean(e > UNCONVERGED_STEP_ERROR)) if len(e) else math.nan
    if net is not None and net.T:
        st = RunStatistics(discard).compute(net)
        m = st.mean
        out["network"] = {"averaged_from": st.start, "frames": st.n_frames, "n": m["n"], "Z": m["Z"],
                          "lcc_fraction": m["lcc_fraction"], "max_coreness": int(st.series("max_coreness").max()),
                          "f3": float(m["f_k"][3]) if len(m["f_k"]) > 3 else 0.0}
        if "largest_rigid_fraction" in m:  # the opt-in rigidity measures
            out["network"].update(largest_rigid_fraction=m["largest_rigid_fraction"],
                                  floppy_per_particle=m["floppy_modes"] / net.N)
    return out
