"""Rigidity over a run: the freud-style analyser, the on-the-fly writer and the HDF5 layout
``/analysis/rigidity``, ``/analysis/constraint_coreness``, ``/analysis/lifetimes`` (issue 15,
docs/rigidity.md, docs/format.md)."""
from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ...errors import NotComputedError, OutputError
from ...interfaces import GraphAnalyzer
from ..frames import Frame, Frames
from .clusters import component_labels
from .cores import constraint_core_numbers, constraint_weights
from .frame import ALL_CONTACTS, frame_dimension, frame_rigidity
from .lifetimes import Lifetimes, membership_lifetimes

#: per-frame datasets of /analysis/rigidity (name -> description)
RIGIDITY_SERIES = {
    "strain": "strain of the frame",
    "n_rows": "constraints (rows of the rigidity matrix)",
    "rank": "rank of the rigidity matrix",
    "floppy_modes": "nullity - global translations (3 in 3D, 2 in 2D)",
    "redundant": "rows - rank (redundant constraints)",
    "n_rigid_clusters": "rigid clusters of >= 2 particles",
    "largest_rigid_size": "particles in the largest rigid cluster",
    "largest_rigid_fraction": "largest_rigid_size / N",
    "rigid_extent": "T x 3: extent of the largest rigid cluster (fraction of the box side)",
    "rigid_percolating": "T x 3: the largest rigid cluster connects to its own image along x, y, z",
    "rigid_cluster": "T x N: rigid cluster label (canonical, by smallest particle), -1 outside",
    "rank_margin": "smallest accepted pivot / largest dropped column norm of the rank decisions",
    "cluster_margin": "smallest non-rigid deviation / largest rigid deviation of the cluster test",
    "rigid_cluster_frame": "C: frame of each rigid cluster",
    "rigid_cluster_size": "C: particles in each rigid cluster",
    "contact_cluster_frame": "K: frame of each connected component (>= 2 particles) of the counted contacts",
    "contact_cluster_size": "K: its size",
}


def _prop(name, doc):
    def get(self):
        if self._res is None:
            raise NotComputedError(f"{type(self).__name__}.{name} is not available: call compute(frame) first")
        v = self._res[name]
        return v if self._batch else v[0]

    get.__name__ = name
    return property(get, doc=doc)


class RigidityAnalysis(GraphAnalyzer):
    """Rigidity of the contact network per frame (docs/rigidity.md).

    Parameters: ``states`` contact states that constrain (default every contact, ``(2, 3)`` the
    paper's frictional network), ``dim`` (2, 3 or ``"auto"``), ``lever``, ``rolling``,
    ``samples`` and ``seed`` of the null-space samples. ``compute(Frame | Frames)``.
    """

    name = "rigidity"
    param_names: ClassVar[tuple[str, ...]] = ("states", "dim", "lever", "rolling", "samples", "seed")

    def __init__(self, states=ALL_CONTACTS, dim="auto", lever: str = "contact", rolling: bool = False,
                 samples: int = 6, seed: int = 0) -> None:
        self.states = tuple(int(s) for s in states)
        self.dim, self.lever, self.rolling = dim, lever, bool(rolling)
        self.samples, self.seed = int(samples), int(seed)
        self._res: dict[str, np.ndarray] | None = None
        self._batch = False
        self.N = 0

    def _frame(self, f: Frame, dim=None) -> dict[str, Any]:
        r = frame_rigidity(f, states=self.states, dim=dim or self.dim, lever=self.lever, rolling=self.rolling,
                           samples=self.samples, seed=self.seed)
        sel = np.isin(f.state, self.states) & (f.state > 0)
        ei = np.ascontiguousarray(f.pairs[sel, 0])
        ej = np.ascontiguousarray(f.pairs[sel, 1])
        cc = constraint_core_numbers(f.n, ei, ej, constraint_weights(f.state[sel], r.dim))
        lab = component_labels(f.n, ei, ej)
        csz = np.bincount(lab)
        return {"r": r, "cc": cc, "csz": csz[csz >= 2], "strain": f.strain}

    def compute(self, frame: Frame | Frames) -> "RigidityAnalysis":
        self._batch = isinstance(frame, Frames)
        # LF_DEM monolayers are read as disks in a box of unit thickness: Frames say so
        dim = frame.attrs.get("dimension", self.dim) if self._batch and self.dim == "auto" else self.dim
        rows = [self._frame(f, dim) for f in (frame if self._batch else [frame])]
        self._res = assemble(rows)
        self.N = frame.n
        self.dimension = rows[0]["r"].dim if rows else 3
        return self

    floppy_modes = _prop("floppy_modes", "nullity − global translations")
    redundant = _prop("redundant", "rows − rank")
    rank = _prop("rank", "rank of the rigidity matrix")
    n_rows = _prop("n_rows", "constraints")
    rigid_cluster = _prop("rigid_cluster", "rigid cluster label per particle (−1 outside)")
    n_rigid_clusters = _prop("n_rigid_clusters", "rigid clusters of ≥ 2 particles")
    largest_rigid_fraction = _prop("largest_rigid_fraction", "largest rigid cluster / N")
    largest_rigid_size = _prop("largest_rigid_size", "particles in the largest rigid cluster")
    rigid_percolating = _prop("rigid_percolating", "largest rigid cluster percolates along x, y, z")
    rigid_extent = _prop("rigid_extent", "largest rigid cluster's extent (fraction of the box)")
    rank_margin = _prop("rank_margin", "margin of the rank decisions")
    cluster_margin = _prop("cluster_margin", "margin of the rigid-cluster test")
    constraint_coreness = _prop("constraint_coreness", "constraint-counting coreness per particle")

    @property
    def result(self) -> dict[str, np.ndarray]:
        if self._res is None:
            raise NotComputedError("RigidityAnalysis.result is not available: call compute(frame) first")
        return self._res

    def largest_member(self) -> np.ndarray:
        """T × N: membership of the largest rigid cluster (ties: smallest particle)."""
        lab = self.result["rigid_cluster"]
        out = np.zeros(lab.shape, bool)
        for t in range(lab.shape[0]):
            if (lab[t] >= 0).any():
                out[t] = lab[t] == np.argmax(np.bincount(lab[t][lab[t] >= 0]))
        return out

    def lifetimes(self, coreness: np.ndarray | None = None, k: int = 3, max_lag: int | None = None) -> dict[str, Lifetimes]:
        """Lifetimes of membership in the largest rigid cluster and, given the LCC-scope
        coreness of the network analysis (T × N, 0 outside the LCC), of the LCC and the k-core."""
        strain = self.result["strain"]
        out = {"rigid": membership_lifetimes(self.largest_member(), strain, max_lag)}
        if coreness is not None:
            out["lcc"] = membership_lifetimes(coreness >= 1, strain, max_lag)
            out[f"core{k}"] = membership_lifetimes(coreness >= k, strain, max_lag)
        return out

    def write(self, h5file, *, overwrite: bool = False, lifetimes: dict[str, Lifetimes] | None = None,
              group: str = "analysis") -> None:
        """Write ``/analysis/rigidity``, ``/analysis/constraint_coreness`` (and lifetimes)."""
        write_rigidity(h5file, self.result, self.attrs(), overwrite=overwrite, lifetimes=lifetimes, group=group)

    def attrs(self) -> dict[str, Any]:
        return {"states": np.asarray(self.states), "dim": getattr(self, "dimension", 0), "lever": self.lever,
                "rolling": self.rolling, "samples": self.samples, "seed": self.seed, "N": self.N}

    def plot(self, ax=None):
        """Largest rigid fraction and floppy modes per particle against strain."""
        import matplotlib.pyplot as plt

        ax = ax or plt.gca()
        res = self.result
        ax.plot(res["strain"], res["largest_rigid_fraction"], label="largest rigid cluster / N")
        ax.plot(res["strain"], res["floppy_modes"] / max(self.N, 1), label="floppy modes / N")
        ax.set_xlabel("strain γ")
        ax.legend()
        return ax


def assemble(rows: list[dict]) -> dict[str, np.ndarray]:
    """Per-frame dicts of :meth:`RigidityAnalysis._frame` → batch arrays."""
    T = len(rows)
    res: dict[str, Any] = {}
    for name in ("n_rows", "rank", "floppy_modes", "redundant", "n_rigid_clusters", "largest_rigid_size"):
        res[name] = np.array([getattr(r["r"], name) for r in rows], np.int64)
    for name in ("largest_rigid_fraction", "rank_margin", "cluster_margin"):
        res[name] = np.array([getattr(r["r"], name) for r in rows], float)
    res["strain"] = np.array([r["strain"] for r in rows], float)
    res["rigid_extent"] = np.array([r["r"].rigid_extent for r in rows], float).reshape(T, 3)
    res["rigid_percolating"] = np.array([r["r"].rigid_percolating for r in rows], bool).reshape(T, 3)
    res["rigid_cluster"] = np.array([r["r"].rigid_cluster for r in rows], np.int64)
    res["constraint_coreness"] = np.array([r["cc"] for r in rows], np.int64)
    sizes = [r["r"].cluster_sizes for r in rows]
    res["rigid_cluster_frame"] = np.repeat(np.arange(T), [len(s) for s in sizes]).astype(np.int64)
    res["rigid_cluster_size"] = np.concatenate(sizes).astype(np.int64) if T else np.zeros(0, np.int64)
    cs = [r["csz"] for r in rows]
    res["contact_cluster_frame"] = np.repeat(np.arange(T), [len(s) for s in cs]).astype(np.int64)
    res["contact_cluster_size"] = np.concatenate(cs).astype(np.int64) if T else np.zeros(0, np.int64)
    return res


def write_rigidity(h5file, res, attrs, *, overwrite=False, lifetimes=None, group="analysis") -> None:
    """The HDF5 layout of docs/format.md; the rest of ``/analysis`` is left as it is."""
    g = h5file.require_group(group)
    names = ["rigidity", "constraint_coreness"] + (["lifetimes"] if lifetimes else [])
    for name in names:
        if name in g:
            if not overwrite:
                raise OutputError(f"{getattr(h5file, 'filename', '')}: /{group}/{name} already exists; "
                                  "pass overwrite=True (CLI: --overwrite) to replace it")
            del g[name]
    rg = g.create_group("rigidity")
    for k, v in attrs.items():
        rg.attrs[k] = v
    for name, desc in RIGIDITY_SERIES.items():
        arr = res[name]
        if name == "rigid_cluster":
            arr = arr.astype(np.int32)
        ds = rg.create_dataset(name, data=arr, compression="gzip" if arr.size > 4096 else None)
        ds.attrs["description"] = desc
    cc = res["constraint_coreness"]
    ds = g.create_dataset("constraint_coreness", data=cc.astype(np.int16 if cc.size and cc.max() < 32767 else np.int32),
                          compression="gzip" if cc.size > 4096 else None)
    ds.attrs["description"] = ("T x N: constraint-counting coreness (degree = constraints of the "
                               "counted contacts: sticking 3 in 3D / 2 in 2D, else 1)")
    ds.attrs["states"] = attrs.get("states", np.asarray(ALL_CONTACTS))
    if lifetimes:
        lg = g.create_group("lifetimes")
        for key, lt in lifetimes.items():
            sg = lg.create_group(key)
            sg.attrs["mean_lifetime"] = lt.mean_lifetime
            for name, desc in (("durations", "strain each membership run lasted"),
                               ("censored", "run touches the first or last frame"),
                               ("start_frame", "first frame of the run"),
                               ("lag", "lag in frames"), ("lag_strain", "mean strain separation at the lag"),
                               ("persistence", "P(member at t + lag | member at t)"),
                               ("autocorrelation", "normalised connected membership autocorrelation")):
                d = sg.create_dataset(name, data=getattr(lt, name))
                d.attrs["description"] = desc


def read_rigidity(h5file, group: str = "analysis") -> dict[str, np.ndarray]:
    """Read back ``/analysis/rigidity`` (+ ``constraint_coreness``) as written by :func:`write_rigidity`."""
    from ...errors import InputFileError

    if group not in h5file or "rigidity" not in h5file[group]:
        raise InputFileError(f"{getattr(h5file, 'filename', '')}: no /{group}/rigidity; run "
                             "`shearnet analyze --rigidity` first")
    rg = h5file[group]["rigidity"]
    out = {k: rg[k][()] for k in rg}
    out["rigid_cluster"] = out["rigid_cluster"].astype(np.int64)
    out["constraint_coreness"] = h5file[group]["constraint_coreness"][()].astype(np.int64)
    return out


class RigidityWriter:
    """On-the-fly rigidity analysis: ``on_frame(frame)`` (also ``__call__``) analyses each frame
    and keeps only its results; ``finalize(h5file, overwrite=False, coreness=None)`` writes the
    layout of :func:`write_rigidity` (with lifetimes; those of the LCC and 3-core when the
    network analysis' coreness is given). Independent of the engine, like
    :class:`shearnet.analysis.NetworkAnalysisWriter`."""

    def __init__(self, **params) -> None:
        self.analysis = RigidityAnalysis(**params)
        self._rows: list[dict] = []
        self.N = 0

    def on_frame(self, frame: Frame) -> None:
        self._rows.append(self.analysis._frame(frame))
        self.N = frame.n
        self.analysis.dimension = self._rows[-1]["r"].dim

    __call__ = on_frame

    def finalize(self, h5file, *, overwrite: bool = False, coreness: np.ndarray | None = None) -> RigidityAnalysis:
        a = self.analysis
        a._res, a._batch, a.N = assemble(self._rows), True, self.N
        a.write(h5file, overwrite=overwrite, lifetimes=a.lifetimes(coreness) if len(self._rows) >= 2 else None)
        return a
