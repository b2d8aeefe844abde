"""freud-style analysers of the frictional contact network.

Parameters go in the constructor; ``compute(frame)`` takes a :class:`Frame` (results per
particle / scalars) or a :class:`Frames` batch (results with the frame index first, all
frames in one compiled call with the numba backend) and returns ``self``; results are
read-only properties raising :class:`~shearnet.errors.NotComputedError` before ``compute``.

>>> nw = NetworkAnalysis(backend="numba").compute(frames)
>>> nw.Z, nw.lcc_fraction, nw.f_k          # (T,), (T,), (T, kmax+1)
>>> KCore().compute(frames[10]).coreness   # (N,)
"""
from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError, NotComputedError
from ..interfaces import GraphAnalyzer
from .backends import get_backend
from .frames import FRICTIONAL_STATES, Frame, Frames
from .results import NetworkResult


def _result_property(attr: str, doc: str):
    def getter(self):
        res = self._require(attr)
        val = getattr(res, attr)
        return val if self._batch else val[0]

    getter.__name__ = attr
    return property(getter, doc=doc)


class _NetworkAnalyzer(GraphAnalyzer):
    """Common machinery: backend choice, coreness scope, the computed :class:`NetworkResult`."""

    param_names: ClassVar[tuple[str, ...]] = ("backend", "coreness_scope", "frictional_states")

    def __init__(self, backend: str = "numba", coreness_scope: str = "lcc",
                 frictional_states: tuple[int, ...] = FRICTIONAL_STATES) -> None:
        if coreness_scope not in ("lcc", "network"):
            raise ConfigError(f"coreness_scope must be 'lcc' (paper §IV) or 'network', got {coreness_scope!r}")
        self.backend = backend
        self.coreness_scope = coreness_scope
        self.frictional_states = tuple(int(s) for s in frictional_states)
        self._result: NetworkResult | None = None
        self._batch = False

    def compute(self, frame: Frame | Frames) -> "_NetworkAnalyzer":
        be = get_backend(self.backend)
        self._batch = isinstance(frame, Frames)
        self._result = be.analyze(frame, lcc_only=self.coreness_scope == "lcc",
                                  states=self.frictional_states)
        return self

    def _require(self, what: str) -> NetworkResult:
        if self._result is None:
            raise NotComputedError(f"{type(self).__name__}.{what} is not available: call compute(frame) first")
        return self._result

    @property
    def result(self) -> NetworkResult:
        """The full :class:`NetworkResult` (always batch shaped)."""
        return self._require("result")


class Degrees(_NetworkAnalyzer):
    """Degrees Z_i, n, Z, Z_net and the degree distribution P(Z_i) (paper §III A)."""

    name = "degree"
    degree = _result_property("degree", "Z_i of every particle")
    n = _result_property("n", "fraction of particles with Z_i > 0")
    Z = _result_property("Z", "mean degree (1/N) Σ Z_i")
    Z2 = _result_property("Z2", "mean squared degree (1/N) Σ Z_i²")
    Z_net = _result_property("Z_net", "Z/n (0 for an empty network)")

    @property
    def degree_distribution(self) -> np.ndarray:
        """P(Z_i) over all computed frames: histogram of Z_i normalised by N·T."""
        res = self._require("degree_distribution")
        return degree_distribution(res.degree)


class MolloyReed(_NetworkAnalyzer):
    """Molloy–Reed susceptibility, the paper's printed form and the standard one (§III B)."""

    name = "molloy_reed"
    s = _result_property("molloy_reed", "1 + <Z_i²>/(2Z − <Z_i²>) (paper, as printed)")
    s_standard = _result_property("molloy_reed_standard", "1 + Z²/(2Z − <Z_i²>) (mean cluster size)")


class LargestCluster(_NetworkAnalyzer):
    """Largest connected component: size, f, f_net, extent, percolation (§III B)."""

    name = "largest_cluster"
    size = _result_property("lcc_size", "particles in the LCC")
    fraction = _result_property("lcc_fraction", "f = size/N")
    fraction_net = _result_property("lcc_fraction_net", "f_net = (N/n) f")
    extent = _result_property("lcc_extent", "extent in x, y, z as a fraction of the box side")
    percolating = _result_property("percolating", "connects to its own image along x, y, z")
    n_clusters = _result_property("n_clusters", "connected components with ≥ 2 particles")


class KCore(_NetworkAnalyzer):
    """k-core decomposition within the LCC: coreness, f_k, k-core clusters (§IV)."""

    name = "kcore"
    coreness = _result_property("coreness", "coreness of every particle (0 outside the LCC)")
    max_coreness = _result_property("max_coreness", "largest coreness")
    shell_size = _result_property("shell_size", "N_k, particles with coreness exactly k")
    f_k = _result_property("f_k", "N_k / N for k = 0..kmax")
    core_fraction = _result_property("core_fraction", "fraction of particles in the k-core (coreness ≥ k)")
    n_core_clusters = _result_property("n_core_clusters", "connected components of each k-core")
    largest_core_cluster = _result_property("largest_core_cluster", "size of the largest of them")

    def core_cluster_sizes(self, k: int, t: int = 0) -> np.ndarray:
        """Sizes of the clusters of the k-core (of frame ``t`` for a batch)."""
        return self._require("core_cluster_sizes").core_cluster_sizes(t, k)


class CoreStress(_NetworkAnalyzer):
    """Stress by core, paper eq. (2): σ̄^k = (1/f_k) Σ_{coreness k} σ_i^xz (§IV A)."""

    name = "core_stress"
    total = _result_property("core_stress", "from the total stresslets (NaN where N_k = 0)")
    hydro = _result_property("core_stress_hydro", "from the hydrodynamic part")
    contact = _result_property("core_stress_contact", "from the contact part")


class NetworkAnalysis(Degrees, MolloyReed, LargestCluster, KCore, CoreStress):
    """Every measure at once (what ``shearnet analyze`` writes to ``/analysis``)."""

    name = "network"
    s = MolloyReed.s
    total = CoreStress.total

    def write(self, h5file, overwrite: bool = False) -> None:
        self._require("write").write(h5file, overwrite=overwrite)


def degree_distribution(degree: np.ndarray) -> np.ndarray:
    """P(Z_i): counts of each degree over all particles and frames, divided by N·T."""
    degree = np.atleast_2d(degree)
    return np.bincount(degree.ravel(), minlength=1) / degree.size


class NetworkAnalysisWriter:
    """On-the-fly analysis: feed frames as the simulation produces them, write ``/analysis``.

    ``on_frame(frame)`` keeps the frame's *results* only (frames are analysed in chunks of
    ``chunk`` with one compiled call each, then dropped), so a long sweep need not keep the
    networks. ``finalize(h5file)`` writes the ``/analysis`` group (see docs/analysis.md).
    Independent of the engine: it takes :class:`Frame` objects.
    """

    def __init__(self, backend: str = "numba", coreness_scope: str = "lcc",
                 frictional_states: tuple[int, ...] = FRICTIONAL_STATES, chunk: int = 64) -> None:
        self.analysis = NetworkAnalysis(backend, coreness_scope, frictional_states)
        self.chunk = int(chunk)
        self._pending: list[Frame] = []
        self._parts: list[NetworkResult] = []

    def on_frame(self, frame: Frame) -> None:
        self._pending.append(frame)
        if len(self._pending) >= self.chunk:
            self.flush()

    __call__ = on_frame

    def flush(self) -> None:
        if self._pending:
            self._parts.append(self.analysis.compute(Frames.from_frames(self._pending)).result)
            self._pending = []

    @property
    def n_frames(self) -> int:
        return sum(len(p) for p in self._parts) + len(self._pending)

    @property
    def result(self) -> NetworkResult:
        self.flush()
        if not self._parts:
            raise NotComputedError("NetworkAnalysisWriter.result: no frame was given to on_frame()")
        if len(self._parts) > 1:
            self._parts = [NetworkResult.concatenate(self._parts)]
        return self._parts[0]

    def finalize(self, h5file, overwrite: bool = False, extra_attrs: dict[str, Any] | None = None) -> NetworkResult:
        """Write ``/analysis`` (and ``/analysis/stats``) into an open h5py file; returns the result."""
        from .run import RunStatistics

        res = self.result
        res.write(h5file, overwrite=overwrite, extra_attrs=extra_attrs)
        RunStatistics().compute(res).write(h5file["analysis"])
        return res


ANALYZERS = (Degrees, MolloyReed, LargestCluster, KCore, CoreStress, NetworkAnalysis)
