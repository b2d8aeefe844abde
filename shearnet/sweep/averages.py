"""Reading a point's run file (finished, interrupted or still running) and its per-point
averages — the numbers of the sweep index, of ``study/*_points.csv`` and of the figures.

Files still being written are read in ``live`` mode, cut to the committed lengths of the
writer's last flush (docs/format.md); without an up-to-date ``/analysis`` group the
network analysis is computed from the frames on the spot.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.frames import Frames
from ..analysis.measures import analyze
from ..analysis.results import NetworkResult
from ..analysis.run import DISCARD_STRAIN, averaging_start, block_sem
from ..errors import ConfigError
from ..io.hdf5 import open_run

XZ = 2  # LF_DEM stress order xx, xy, xz, yz, yy, zz


@dataclass
class PointData:
    """Everything the figures need from one point."""

    path: Path
    phi: float
    rate: float
    N: int
    strain: np.ndarray  # rheology samples
    stress: np.ndarray  # σ_xz (output units F_X/(6πa²))
    viscosity: np.ndarray
    net: NetworkResult
    discard: float
    complete: bool  # closed cleanly and analysed
    target: float = math.nan
    #: the runs (seeds) a state point pooled by :func:`pool_runs` joins; () for one run
    runs: tuple["PointData", ...] = ()
    _rsel: np.ndarray | None = field(default=None, repr=False)
    _fsel: np.ndarray | None = field(default=None, repr=False)

    @property
    def rsel(self) -> np.ndarray:
        """Rheology samples inside the averaging window (each pooled run's own window)."""
        return self._rsel if self._rsel is not None else self.strain >= self.discard - 1e-12

    @property
    def fsel(self) -> np.ndarray:
        """Frames inside the averaging window (each pooled run's own window)."""
        return self._fsel if self._fsel is not None else self.net.strain >= self.discard - 1e-12

    @property
    def members(self) -> tuple["PointData", ...]:
        """The single runs behind this point: its pooled runs, or itself."""
        return self.runs or (self,)


def state_key(p) -> tuple[float, float]:
    """The state point (φ, γ̇) a run belongs to, rounded so that runs of one grid point agree."""
    return round(float(p.phi), 6), round(float(p.rate), 9)


def pool_runs(runs: list[PointData]) -> PointData:
    """One state point (φ, γ̇, N) from several runs of it, e.g. packing seeds (docs/analysis.md,
    "Averaging"): their samples and frames joined, each run cut by its own averaging window, so
    every average, distribution and bootstrap over the pooled point weights each frame equally
    (for runs of equal length: the mean over seeds). Series not computed for every run are left
    out. Things that need one run's file or its strain axis use :attr:`PointData.members`."""
    if not runs:
        raise ConfigError("pool_runs: no run to pool")
    if len(runs) == 1:
        return runs[0]
    p0 = runs[0]
    other = [p.path for p in runs if (state_key(p), p.N) != (state_key(p0), p0.N)]
    if other:
        raise ConfigError(f"pool_runs: {other[0]} is another state point than {p0.path} "
                          f"(φ = {p0.phi:g}, γ̇ = {p0.rate:g}, N = {p0.N})")
    common = set.intersection(*(set(p.net.data) for p in runs))
    net = NetworkResult.concatenate([NetworkResult(p.net.N, p.net.volume,
                                                   {k: v for k, v in p.net.data.items() if k in common},
                                                   p.net.meta) for p in runs])
    cat = np.concatenate
    return PointData(path=p0.path, phi=p0.phi, rate=p0.rate, N=p0.N, strain=cat([p.strain for p in runs]),
                     stress=cat([p.stress for p in runs]), viscosity=cat([p.viscosity for p in runs]), net=net,
                     discard=min(p.discard for p in runs), complete=all(p.complete for p in runs),
                     target=min(p.target for p in runs), runs=tuple(runs),
                     _rsel=cat([p.rsel for p in runs]), _fsel=cat([p.fsel for p in runs]))


def load_point(h5: str | Path, discard: float = DISCARD_STRAIN, backend: str = "numba") -> PointData:
    """Read a run file; use its ``/analysis`` when it covers every committed frame. The
    transient is cut by the averaging rule (:func:`~shearnet.analysis.run.averaging_start`)."""
    h5 = Path(h5)
    with open_run(h5, live=True) as rd:
        rh = rd.rheology()
        attrs = rd.attrs
        nf = rd.n_frames
        net = None
        if "analysis" in rd.file and int(rd.file["analysis"].attrs.get("T", -1)) == nf:
            net = NetworkResult.read(rd.file)
        clean = not rd.interrupted
        try:
            target = float(rd.config["run"]["strain"])
        except Exception:
            target = math.nan
    analysed = net is not None
    if net is None:
        net = analyze(Frames.from_h5(h5, live=True), backend)
    strain = np.asarray(rh["strain"], float)
    end = float(strain.max()) if len(strain) else 0.0
    return PointData(path=h5, phi=float(attrs["phi"]), rate=float(attrs["rate_in_force_units"]), N=int(attrs["N"]),
                     strain=strain, stress=np.asarray(rh["stress"])[:, XZ], viscosity=np.asarray(rh["viscosity"]),
                     net=net, discard=averaging_start(end, discard), complete=clean and analysed,
                     target=target)


#: scalar network series averaged into the index (name in NetworkResult)
NET_SCALARS = ("n", "Z", "Z_net", "lcc_fraction", "lcc_fraction_net", "molloy_reed", "max_coreness")
KMAX_COLUMNS = 3  # f_0 ... f_3 always present in the index


def averages_of(pd: PointData) -> dict[str, Any]:
    """Per-point time averages after the transient, with block standard errors."""
    r, f = pd.rsel, pd.fsel
    net = pd.net
    out: dict[str, Any] = {"phi": pd.phi, "rate": pd.rate, "N": pd.N,
                           "strain_end": float(pd.strain.max()) if len(pd.strain) else 0.0,
                           "averaged_from": pd.discard, "samples": int(r.sum()), "frames": int(f.sum())}
    for name, x in (("viscosity", pd.viscosity[r]), ("stress", pd.stress[r])):
        out[name] = float(np.mean(x)) if len(x) else math.nan
        out[name + "_err"] = block_sem(x)
    for name in NET_SCALARS:
        x = np.asarray(net.series(name), float)[f]
        x = x[np.isfinite(x)]
        out[name] = float(np.mean(x)) if len(x) else math.nan
        out[name + "_err"] = block_sem(x)
    fk = net.f_k[f]
    cf = net.core_fraction[f]
    for k in range(max(KMAX_COLUMNS, net.kmax) + 1):
        out[f"f{k}"] = float(fk[:, k].mean()) if k <= net.kmax and len(fk) else 0.0
        out[f"core{k}"] = float(cf[:, k].mean()) if k <= net.kmax and len(cf) else 0.0
        out[f"presence{k}"] = float((fk[:, k] > 0).mean()) if k <= net.kmax and len(fk) else 0.0
    ext = net.lcc_extent[f]
    for i, ax in enumerate("xyz"):
        out[f"lcc_extent_{ax}"] = float(np.nanmean(ext[:, i])) if len(ext) and np.isfinite(ext[:, i]).any() else math.nan
        out[f"percolating_{ax}"] = float(net.percolating[f][:, i].mean()) if len(ext) else math.nan
    out["max_degree"] = int(net.degree[f].max()) if net.degree[f].size else 0
    out["max_coreness_seen"] = int(net.max_coreness[f].max()) if f.any() else 0
    out["complete"] = bool(pd.complete)
    return out


def point_averages(h5: str | Path, discard: float = DISCARD_STRAIN) -> dict[str, Any]:
    return averages_of(load_point(h5, discard))
