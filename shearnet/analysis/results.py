"""The per-frame results of the network analysis of a run, and their HDF5 ``/analysis`` layout."""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..errors import OutputError

#: the per-frame series written to /analysis (name -> description); see docs/analysis.md
SERIES = {
    "strain": "strain of the frame",
    "shear_rate": "shear rate of the frame (NaN if unknown)",
    "n": "fraction of particles with Z_i > 0",
    "Z": "mean frictional degree (1/N) sum Z_i",
    "Z2": "mean squared degree (1/N) sum Z_i^2",
    "Z_net": "Z / n (0 when n = 0)",
    "molloy_reed": "paper's printed form 1 + <Z_i^2>/(2Z - <Z_i^2>)",
    "molloy_reed_standard": "mean cluster size form 1 + Z^2/(2Z - <Z_i^2>)",
    "n_clusters": "number of connected components of the network (>= 2 particles)",
    "lcc_size": "particles in the largest connected component",
    "lcc_fraction": "f = lcc_size / N",
    "lcc_fraction_net": "f_net = (N/n) f = lcc_size / (n N)",
    "lcc_extent": "T x 3: LCC extent in x, y, z as a fraction of the box side",
    "percolating": "T x 3: LCC connects to its own periodic image along x, y, z",
    "degree": "T x N: Z_i",
    "coreness": "T x N: coreness within the LCC (0 outside it)",
    "max_coreness": "largest coreness of the frame",
    "shell_size": "T x (kmax+1): N_k, particles with coreness exactly k",
    "f_k": "T x (kmax+1): N_k / N",
    "core_stress": "T x (kmax+1): (1/f_k) sum_{coreness k} sigma_i^xz, total stresslet (NaN if N_k = 0)",
    "core_stress_hydro": "same for the hydrodynamic part",
    "core_stress_contact": "same for the contact part",
    "sigma_xz": "sum_i sigma_i^xz / V from the per-particle total stresslets (NaN if absent)",
    "n_core_clusters": "T x (kmax+1): connected components of the k-core of the LCC",
    "largest_core_cluster": "T x (kmax+1): particles in the largest of them",
    "core_cluster_frame": "C: frame of each k-core cluster",
    "core_cluster_k": "C: k of each k-core cluster",
    "core_cluster_size": "C: particles in each k-core cluster (per frame and k, in order of smallest particle)",
}
FORMAT_VERSION = 1


@dataclass
class NetworkResult:
    """Every per-frame measure of a run (arrays with the frame index first)."""

    N: int
    volume: float
    strain: np.ndarray
    shear_rate: np.ndarray
    degree: np.ndarray
    coreness: np.ndarray
    n_active: np.ndarray
    zsum: np.ndarray
    z2sum: np.ndarray
    n_clusters: np.ndarray
    lcc_size: np.ndarray
    lcc_extent: np.ndarray
    percolating: np.ndarray
    max_coreness: np.ndarray
    shell_size: np.ndarray
    core_stress_all: np.ndarray  # (3, T, K)
    n_core_clusters: np.ndarray
    largest_core_cluster: np.ndarray
    core_cluster_frame: np.ndarray
    core_cluster_k: np.ndarray
    core_cluster_size: np.ndarray
    sigma_xz: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    # -- construction -----------------------------------------------------------------
    @classmethod
    def assemble(cls, *, N, volume, strain, shear_rate, degree, coreness, n_active, zsum, z2sum,
                 n_clusters, lcc_size, lcc_extent, percolating, max_coreness, shell_size,
                 core_stress, n_core_clusters, largest_core_cluster, core_cluster_frame,
                 core_cluster_k, core_cluster_size, sigma_xz, meta=None) -> "NetworkResult":
        """Build from raw kernel outputs, trimming the k axis to ``max(max_coreness) + 1``."""
        T = len(strain)
        K = int(max_coreness.max()) + 1 if T else 1
        K = max(K, 1)

        def fit(a, fill):
            a = np.asarray(a)
            if a.shape[-1] >= K:
                return np.ascontiguousarray(a[..., :K])
            pad = np.full(a.shape[:-1] + (K - a.shape[-1],), fill, dtype=a.dtype)
            return np.concatenate([a, pad], axis=-1)

        return cls(
            N=int(N), volume=float(volume), strain=np.asarray(strain, float),
            shear_rate=np.asarray(shear_rate, float), degree=np.asarray(degree, np.int32),
            coreness=np.asarray(coreness, np.int32), n_active=np.asarray(n_active, np.int64),
            zsum=np.asarray(zsum, np.int64), z2sum=np.asarray(z2sum, np.int64),
            n_clusters=np.asarray(n_clusters, np.int64), lcc_size=np.asarray(lcc_size, np.int64),
            lcc_extent=np.asarray(lcc_extent, float), percolating=np.asarray(percolating, bool),
            max_coreness=np.asarray(max_coreness, np.int64), shell_size=fit(shell_size, 0),
            core_stress_all=fit(core_stress, np.nan), n_core_clusters=fit(n_core_clusters, 0),
            largest_core_cluster=fit(largest_core_cluster, 0),
            core_cluster_frame=np.asarray(core_cluster_frame, np.int64),
            core_cluster_k=np.asarray(core_cluster_k, np.int64),
            core_cluster_size=np.asarray(core_cluster_size, np.int64),
            sigma_xz=np.asarray(sigma_xz, float), meta=dict(meta or {}),
        )

    @classmethod
    def concatenate(cls, parts: list["NetworkResult"]) -> "NetworkResult":
        """Join results of consecutive frames (e.g. accumulated on the fly)."""
        if not parts:
            raise ValueError("nothing to concatenate")
        K = max(p.kmax for p in parts) + 1
        shift = np.cumsum([0] + [len(p) for p in parts[:-1]])

        def padk(a, fill):
            if a.shape[-1] >= K:
                return a
            pad = np.full(a.shape[:-1] + (K - a.shape[-1],), fill, dtype=a.dtype)
            return np.concatenate([a, pad], axis=-1)

        cat = np.concatenate
        p0 = parts[0]
        return cls(
            N=p0.N, volume=p0.volume, strain=cat([p.strain for p in parts]),
            shear_rate=cat([p.shear_rate for p in parts]), degree=cat([p.degree for p in parts]),
            coreness=cat([p.coreness for p in parts]), n_active=cat([p.n_active for p in parts]),
            zsum=cat([p.zsum for p in parts]), z2sum=cat([p.z2sum for p in parts]),
            n_clusters=cat([p.n_clusters for p in parts]), lcc_size=cat([p.lcc_size for p in parts]),
            lcc_extent=cat([p.lcc_extent for p in parts]), percolating=cat([p.percolating for p in parts]),
            max_coreness=cat([p.max_coreness for p in parts]),
            shell_size=cat([padk(p.shell_size, 0) for p in parts]),
            core_stress_all=cat([padk(p.core_stress_all, np.nan) for p in parts], axis=1),
            n_core_clusters=cat([padk(p.n_core_clusters, 0) for p in parts]),
            largest_core_cluster=cat([padk(p.largest_core_cluster, 0) for p in parts]),
            core_cluster_frame=cat([p.core_cluster_frame + s for p, s in zip(parts, shift)]),
            core_cluster_k=cat([p.core_cluster_k for p in parts]),
            core_cluster_size=cat([p.core_cluster_size for p in parts]),
            sigma_xz=cat([p.sigma_xz for p in parts]), meta=dict(p0.meta),
        )

    # -- derived measures -----------------------------------------------------------
    def __len__(self) -> int:
        return len(self.strain)

    @property
    def T(self) -> int:
        return len(self.strain)

    @property
    def kmax(self) -> int:
        return self.shell_size.shape[1] - 1

    @property
    def n(self) -> np.ndarray:
        return self.n_active / self.N

    @property
    def Z(self) -> np.ndarray:
        return self.zsum / self.N

    @property
    def Z2(self) -> np.ndarray:
        return self.z2sum / self.N

    @property
    def Z_net(self) -> np.ndarray:
        return np.divide(self.zsum, self.n_active, out=np.zeros(self.T), where=self.n_active > 0)

    @property
    def molloy_reed(self) -> np.ndarray:
        """Paper's printed form s = 1 + <Z_i²>/(2Z − <Z_i²>); 2 for an empty network."""
        return _mr(self.Z2, 2 * self.Z - self.Z2, empty=2.0)

    @property
    def molloy_reed_standard(self) -> np.ndarray:
        """Mean cluster size 1 + Z²/(2Z − <Z_i²>); 1 for an empty network."""
        return _mr(self.Z ** 2, 2 * self.Z - self.Z2, empty=1.0)

    @property
    def lcc_fraction(self) -> np.ndarray:
        return self.lcc_size / self.N

    @property
    def lcc_fraction_net(self) -> np.ndarray:
        return np.divide(self.lcc_size, self.n_active, out=np.zeros(self.T), where=self.n_active > 0)

    @property
    def f_k(self) -> np.ndarray:
        return self.shell_size / self.N

    @property
    def core_fraction(self) -> np.ndarray:
        """T × (kmax+1): fraction of particles in the k-core (coreness ≥ k)."""
        return np.cumsum(self.f_k[:, ::-1], axis=1)[:, ::-1]

    @property
    def core_stress(self) -> np.ndarray:
        return self.core_stress_all[0]

    @property
    def core_stress_hydro(self) -> np.ndarray:
        return self.core_stress_all[1]

    @property
    def core_stress_contact(self) -> np.ndarray:
        return self.core_stress_all[2]

    def core_cluster_sizes(self, t: int, k: int) -> np.ndarray:
        """Sizes of the clusters of the k-core of the LCC at frame ``t``."""
        sel = (self.core_cluster_frame == t) & (self.core_cluster_k == k)
        return self.core_cluster_size[sel]

    def series(self, name: str) -> np.ndarray:
        if name not in SERIES:
            raise KeyError(f"unknown series {name!r}")
        return np.asarray(getattr(self, name))

    # -- comparison -------------------------------------------------------------------
    def assert_equal(self, other: "NetworkResult", rtol: float = 1e-12) -> None:
        """Raise AssertionError naming the first measure that differs (floats to ``rtol``)."""
        for name in SERIES:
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
    def write(self, h5file, *, overwrite: bool = False, group: str = "analysis", extra_attrs=None) -> None:
        """Write the ``/analysis`` group into an open h5py file (other groups untouched)."""
        from .. import __version__

        if group in h5file:
            if not overwrite:
                raise OutputError(f"{getattr(h5file, 'filename', '')}: /{group} already exists; "
                                  "pass overwrite=True (CLI: --overwrite) to replace it")
            del h5file[group]
        g = h5file.create_group(group)
        g.attrs["format_version"] = FORMAT_VERSION
        g.attrs["shearnet_version"] = __version__
        g.attrs["N"] = self.N
        g.attrs["T"] = self.T
        g.attrs["kmax"] = self.kmax
        g.attrs["volume"] = self.volume
        for k, v in {**self.meta, **(extra_attrs or {})}.items():
            g.attrs[k] = v
        for name, desc in SERIES.items():
            arr = self.series(name)
            if arr.dtype == np.int64 and name in ("degree", "coreness"):
                arr = arr.astype(np.int16 if arr.size and arr.max() < 32767 else np.int32)
            ds = g.create_dataset(name, data=arr, compression="gzip" if arr.size > 4096 else None)
            ds.attrs["description"] = desc

    @classmethod
    def read(cls, h5file, group: str = "analysis") -> "NetworkResult":
        """Read back a result written by :meth:`write`."""
        from ..errors import InputFileError

        if group not in h5file:
            raise InputFileError(f"{getattr(h5file, 'filename', '')}: no /{group} group; run `shearnet analyze` first")
        g = h5file[group]
        N = int(g.attrs["N"])
        cs = np.stack([g["core_stress"][()], g["core_stress_hydro"][()], g["core_stress_contact"][()]])
        deg = g["degree"][()].astype(np.int32)
        meta = {k: g.attrs[k] for k in g.attrs if k not in ("N", "T", "kmax", "format_version", "shearnet_version")}
        return cls(
            N=N, volume=float(g.attrs.get("volume", np.nan)), strain=g["strain"][()],
            shear_rate=g["shear_rate"][()], degree=deg, coreness=g["coreness"][()].astype(np.int32),
            n_active=np.round(g["n"][()] * N).astype(np.int64),
            zsum=deg.sum(axis=1, dtype=np.int64), z2sum=(deg.astype(np.int64) ** 2).sum(axis=1),
            n_clusters=g["n_clusters"][()], lcc_size=g["lcc_size"][()], lcc_extent=g["lcc_extent"][()],
            percolating=g["percolating"][()].astype(bool), max_coreness=g["max_coreness"][()],
            shell_size=g["shell_size"][()], core_stress_all=cs, n_core_clusters=g["n_core_clusters"][()],
            largest_core_cluster=g["largest_core_cluster"][()], core_cluster_frame=g["core_cluster_frame"][()],
            core_cluster_k=g["core_cluster_k"][()], core_cluster_size=g["core_cluster_size"][()],
            sigma_xz=g["sigma_xz"][()], meta=meta,
        )


def _mr(num, den, empty):
    num = np.asarray(num, float)
    den = np.asarray(den, float)
    out = np.full(num.shape, np.inf)
    ok = den != 0
    out[ok] = 1.0 + num[ok] / den[ok]
    out[(num == 0) & (den == 0)] = empty
    return out


def result_fields() -> list[str]:
    return [f.name for f in fields(NetworkResult)]
