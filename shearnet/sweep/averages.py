"""Reading a point's run file (finished, interrupted or still running) and its per-point
averages — the numbers of the sweep index, of ``study/*_points.csv`` and of the figures.

Files still being written are read in ``live`` mode, cut to the committed lengths of the
writer's last flush (docs/format.md); without an up-to-date ``/analysis`` group the
network analysis is computed from the frames on the spot.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.frames import Frames
from ..analysis.measures import analyze
from ..analysis.results import NetworkResult
from ..analysis.run import DISCARD_STRAIN, averaging_start, block_sem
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

    @property
    def rsel(self) -> np.ndarray:
        return self.strain >= self.discard - 1e-12

    @property
    def fsel(self) -> np.ndarray:
        return self.net.strain >= self.discard - 1e-12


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
