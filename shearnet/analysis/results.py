"""The per-frame results of the network analysis of a run, and their HDF5 ``/analysis`` layout.

A :class:`NetworkResult` is a set of named series (numpy arrays with the frame index first,
or one row per k-core cluster) plus N, the box volume and metadata. Which series exist is
decided by the measures that computed them (:mod:`shearnet.analysis.measures`); each
series' shape kind is declared once, in :data:`SERIES`, by the measure that writes it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import __version__
from ..errors import InputFileError, NotComputedError, OutputError

FORMAT_VERSION = 1
_ROOT_ATTRS = ("N", "T", "kmax", "volume", "format_version", "shearnet_version", "measures")


@dataclass(frozen=True)
class Series:
    """How one series is shaped: ``axis`` "frame" (one row per frame), "k" (T × (kmax + 1),
    padded with ``fill`` when results of different kmax are joined) or "record" (one row per
    k-core cluster; ``frame_index`` marks the column holding the frame, shifted when joined).
    ``compact``: integers stored as int16 when they fit (per-particle series)."""

    description: str
    axis: str = "frame"
    fill: float = 0
    frame_index: bool = False
    compact: bool = False


#: every series a measure can write, name -> :class:`Series` (filled by the measures)
SERIES: dict[str, Series] = {}


class NetworkResult:
    """Every computed series of a run (``result.Z``, ``result.f_k``, ... ; see docs/analysis.md)."""

    def __init__(self, N: int, volume: float, data: dict[str, np.ndarray], meta: dict[str, Any] | None = None):
        self.N = int(N)
        self.volume = float(volume)
        self.data = dict(data)
        self.meta = dict(meta or {})

    def __getattr__(self, name: str):
        data = self.__dict__.get("data")
        if data is not None and name in data:
            return data[name]
        if name in SERIES:
            raise NotComputedError(f"{name} was not computed: its measure was not run "
                                   f"(computed: {', '.join(data or ())})")
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")

    def __len__(self) -> int:
        return len(self.data["strain"])

    @property
    def T(self) -> int:
        return len(self)

    @property
    def kmax(self) -> int:
        """Largest coreness of any frame (the per-k series have kmax + 1 columns)."""
        return int(self.max_coreness.max()) if self.T else 0

    @property
    def core_fraction(self) -> np.ndarray:
        """T × (kmax+1): fraction of particles in the k-core (coreness ≥ k)."""
        return np.cumsum(self.f_k[:, ::-1], axis=1)[:, ::-1]

    def core_cluster_sizes(self, t: int, k: int) -> np.ndarray:
        """Sizes of the clusters of the k-core of the scope at frame ``t``."""
        sel = (self.core_cluster_frame == t) & (self.core_cluster_k == k)
        return self.core_cluster_size[sel]

    def series(self, name: str) -> np.ndarray:
        if name == "core_fraction":
            return self.core_fraction
        if name not in self.data:
            getattr(self, name)  # NotComputedError for a known series
            raise KeyError(f"unknown series {name!r}")
        return np.asarray(self.data[name])

    # -- joining ----------------------------------------------------------------------
    @classmethod
    def concatenate(cls, parts: list["NetworkResult"]) -> "NetworkResult":
        """Join results of consecutive frames (e.g. accumulated on the fly)."""
        if not parts:
            raise ValueError("nothing to concatenate")
        p0 = parts[0]
        if any(set(p.data) != set(p0.data) for p in parts):
            raise ValueError("results with different measures cannot be joined")
        shift = np.cumsum([0] + [len(p) for p in parts[:-1]])
        data = {}
        for name in p0.data:
            spec = SERIES.get(name, Series(""))
            arrs = [p.data[name] for p in parts]
            if spec.axis == "k":
                K = max(a.shape[-1] for a in arrs)
                arrs = [np.pad(a, ((0, 0), (0, K - a.shape[-1])), constant_values=spec.fill) for a in arrs]
            elif spec.frame_index:
                arrs = [a + s for a, s in zip(arrs, shift)]
            data[name] = np.concatenate(arrs)
        return cls(p0.N, p0.volume, data, p0.meta)

    # -- comparison -------------------------------------------------------------------
    def assert_equal(self, other: "NetworkResult", rtol: float = 1e-12) -> None:
        """Raise AssertionError naming the first series that differs (floats to ``rtol``)."""
        if set(self.data) != set(other.data):
            raise AssertionError(f"different series: {sorted(set(self.data) ^ set(other.data))}")
        for name in self.data:
            a, b = self.series(name), other.series(name)
            if a.shape != b.shape:
                raise AssertionError(f"{name}: shapes {a.shape} vs {b.shape}")
            if a.dtype.kind == "f":
                if not np.allclose(a, b, rtol=rtol, atol=rtol, equal_nan=True):
                    i = np.argwhere(~np.isclose(a, b, rtol=rtol, atol=rtol, equal_nan=True))[0]
                    raise AssertionError(f"{name} differs at {tuple(i)}: {a[tuple(i)]} vs {b[tuple(i)]}")
            elif not np.array_equal(a, b):
                i = np.argwhere(a != b)[0]
                raise AssertionError(f"{name} differs at {tuple(i)}: {a[tuple(i)]} vs {b[tuple(i)]}")

    # -- HDF5 -------------------------------------------------------------------------
    def write(self, h5file, *, overwrite: bool = False, group: str = "analysis", extra_attrs=None,
              add: bool = False) -> None:
        """Write the ``/analysis`` group into an open h5py file (other groups untouched).

        ``add``: into the existing group, only the series it does not hold yet (its frames must be
        these: same N and T); the group's ``measures`` attribute gains this result's."""
        if add and group in h5file:
            self._add_to(h5file[group])
            return
        if group in h5file:
            if not overwrite:
                raise OutputError(f"{getattr(h5file, 'filename', '')}: /{group} already exists; "
                                  "pass overwrite=True (CLI: --overwrite) to replace it")
            del h5file[group]
        g = h5file.create_group(group)
        g.attrs.update(format_version=FORMAT_VERSION, shearnet_version=__version__, N=self.N, T=self.T,
                       volume=self.volume)
        if "max_coreness" in self.data:
            g.attrs["kmax"] = self.kmax
        for k, v in {**self.meta, **(extra_attrs or {})}.items():
            g.attrs[k] = v
        for name, arr in self.data.items():
            _write_series(g, name, arr)

    def _add_to(self, g) -> None:
        where = f"{getattr(g.file, 'filename', '')}:{g.name}"
        for key, mine in (("N", self.N), ("T", self.T)):
            if int(g.attrs.get(key, -1)) != mine:
                raise OutputError(f"{where} was computed for {key} = {g.attrs.get(key)}, these frames have "
                                  f"{key} = {mine} (the run went on since?): replace it with --overwrite")
        for name, arr in self.data.items():
            if name not in g:
                _write_series(g, name, arr)
        have = [m for m in str(g.attrs.get("measures", "")).split(",") if m]
        new = [m for m in str(self.meta.get("measures", "")).split(",") if m and m not in have]
        g.attrs["measures"] = ",".join(have + new)

    @classmethod
    def read(cls, h5file, group: str = "analysis") -> "NetworkResult":
        """Read back a result written by :meth:`write` (every series the group holds)."""
        where = f"{getattr(h5file, 'filename', '')}:/{group}"
        if group not in h5file:
            raise InputFileError(f"{getattr(h5file, 'filename', '')}: no /{group} group; "
                                 "run `shearnet analyze` first")
        g = h5file[group]
        for key in ("N", "T"):
            if key not in g.attrs:
                raise InputFileError(f"{where}: attribute {key!r} is missing (not written by shearnet?)")
        if "strain" not in g:
            raise InputFileError(f"{where}: the 'strain' series is missing")
        T = int(g.attrs["T"])
        data = {}
        for name, ds in g.items():
            if not hasattr(ds, "shape"):
                continue  # a subgroup (stats)
            spec = SERIES.get(name, Series(""))
            if spec.axis != "record" and ds.shape[:1] != (T,):
                raise InputFileError(f"{where}/{name} has {ds.shape[0] if ds.shape else 0} rows for "
                                     f"T = {T} frames (truncated file?)")
            a = ds[()]
            data[name] = a.astype(np.int32) if spec.compact else a
        meta = {k: g.attrs[k] for k in g.attrs if k not in _ROOT_ATTRS}
        return cls(int(g.attrs["N"]), float(g.attrs.get("volume", np.nan)), data, meta)


def _write_series(g, name: str, arr) -> None:
    """One series as a dataset of ``g`` (compact integer series narrowed, large ones gzipped)."""
    spec = SERIES.get(name, Series(""))
    arr = np.asarray(arr)
    if spec.compact and arr.dtype.kind == "i":
        arr = arr.astype(np.int16 if arr.size and np.abs(arr).max() < 32767 else np.int32)
    ds = g.create_dataset(name, data=arr, compression="gzip" if arr.size > 4096 else None)
    ds.attrs["description"] = spec.description
