"""freud-style analysers of the frictional contact network.

Parameters go in the constructor; ``compute(frame)`` takes a :class:`Frame` (results per
particle / scalars) or a :class:`Frames` batch (results with the frame index first) and
returns ``self``; results are read-only properties raising
:class:`~shearnet.errors.NotComputedError` before ``compute``. Each analyser runs only the
measures it reports (``Degrees`` needs no component search, ``KCore`` no geometry), and
``plot(ax)`` draws its natural picture on a matplotlib axis.

>>> nw = NetworkAnalysis(backend="numba").compute(frames)
>>> nw.Z, nw.fraction, nw.f_k               # (T,), (T,), (T, kmax+1)
>>> KCore().compute(frames[10]).coreness    # (N,)
>>> Degrees().compute(frames).plot(ax)      # P(Z_i)
"""
from __future__ import annotations

import warnings
from typing import ClassVar

import numpy as np

from ..errors import ConfigError, NotComputedError
from ..interfaces import GraphAnalyzer
from .frames import FRICTIONAL_STATES, Frame, Frames
from .measures import RIGIDITY_MEASURES, analyze, default_measures
from .rigidity.frame import RigidityOptions
from .results import NetworkResult


def _result_property(attr: str, doc: str):
    def getter(self):
        val = getattr(self._require(attr), attr)
        return val if self._batch else val[0]

    getter.__name__ = attr
    return property(getter, doc=doc)


class _NetworkAnalyzer(GraphAnalyzer):
    """Common machinery: backend, coreness scope, network states, the computed result."""

    param_names: ClassVar[tuple[str, ...]] = ("backend", "coreness_scope", "frictional_states")
    #: the measures (shearnet.analysis.measures) this analyser reports
    measures: ClassVar[tuple[str, ...]] = ()
    #: how the rigidity measures are computed (only :class:`NetworkAnalysis` runs them)
    rigidity: RigidityOptions | None = None

    def __init__(self, backend: str = "numba", coreness_scope: str = "lcc",
                 frictional_states: tuple[int, ...] = FRICTIONAL_STATES) -> None:
        if coreness_scope not in ("lcc", "network"):
            raise ConfigError(f"coreness_scope must be 'lcc' (paper §IV) or 'network', got {coreness_scope!r}")
        self.backend = backend
        self.coreness_scope = coreness_scope
        self.frictional_states = tuple(int(s) for s in frictional_states)
        self._result: NetworkResult | None = None
        self._batch = False

    def _measures(self) -> list[str] | None:
        """The measures :meth:`compute` runs (``None``: every default measure)."""
        return list(self.measures) or None

    def compute(self, frame: Frame | Frames) -> "_NetworkAnalyzer":
        self._batch = isinstance(frame, Frames)
        self._result = analyze(frame, self.backend, self._measures(), coreness_scope=self.coreness_scope,
                               frictional_states=self.frictional_states, rigidity=self.rigidity)
        return self

    def _require(self, what: str) -> NetworkResult:
        if self._result is None:
            raise NotComputedError(f"{type(self).__name__}.{what} is not available: call compute(frame) first")
        return self._result

    @property
    def result(self) -> NetworkResult:
        """The :class:`NetworkResult` of the measures computed (always batch shaped)."""
        return self._require("result")

    strain = _result_property("strain", "strain of the frame(s)")


def _against_strain(an: _NetworkAnalyzer, ax, series: dict[str, np.ndarray], ylabel: str):
    x = np.atleast_1d(an.strain)
    for label, y in series.items():
        ax.plot(x, np.atleast_1d(y), "o-" if len(x) < 30 else "-", label=label)
    ax.set_xlabel("strain γ")
    ax.set_ylabel(ylabel)
    if len(series) > 1:
        ax.legend()
    return ax


class Degrees(_NetworkAnalyzer):
    """Degrees Z_i, n, Z, Z_net and the degree distribution P(Z_i) (paper §III A)."""

    name = "degree"
    measures = ("degree",)
    degree = _result_property("degree", "Z_i of every particle")
    n = _result_property("n", "fraction of particles with Z_i > 0")
    Z = _result_property("Z", "mean degree (1/N) Σ Z_i")
    Z2 = _result_property("Z2", "mean squared degree (1/N) Σ Z_i²")
    Z_net = _result_property("Z_net", "Z/n (0 for an empty network)")

    @property
    def degree_distribution(self) -> np.ndarray:
        """P(Z_i) over all computed frames: histogram of Z_i normalised by N·T."""
        return degree_distribution(self._require("degree_distribution").degree)

    def plot(self, ax):
        """P(Z_i) as bars (paper Fig. 3)."""
        p = self.degree_distribution
        ax.bar(np.arange(len(p)), p)
        ax.set_xlabel("frictional degree $Z_i$")
        ax.set_ylabel("$P(Z_i)$")
        return ax


class MolloyReed(_NetworkAnalyzer):
    """Molloy–Reed susceptibility, the paper's printed form and the standard one (§III B)."""

    name = "molloy_reed"
    measures = ("molloy_reed",)
    s = _result_property("molloy_reed", "1 + <Z_i²>/(2Z − <Z_i²>) (paper, as printed)")
    s_standard = _result_property("molloy_reed_standard", "1 + Z²/(2Z − <Z_i²>) (mean cluster size)")

    def plot(self, ax):
        """Both forms against strain (paper Fig. 9)."""
        return _against_strain(self, ax, {"paper": self.s, "standard": self.s_standard}, "Molloy–Reed s")


class LargestCluster(_NetworkAnalyzer):
    """Largest connected component: size, f, f_net, extent, percolation (§III B)."""

    name = "largest_cluster"
    measures = ("degree", "largest_cluster", "lcc_geometry")
    size = _result_property("lcc_size", "particles in the LCC")
    fraction = _result_property("lcc_fraction", "f = size/N")
    fraction_net = _result_property("lcc_fraction_net", "f_net = (N/n) f")
    extent = _result_property("lcc_extent", "extent in x, y, z as a fraction of the box side")
    percolating = _result_property("percolating", "connects to its own image along x, y, z")
    n_clusters = _result_property("n_clusters", "connected components with ≥ 2 particles")

    def plot(self, ax):
        """f and f_net against strain (paper Fig. 7)."""
        return _against_strain(self, ax, {"f": self.fraction, "$f_{net}$": self.fraction_net}, "LCC fraction")


class KCore(_NetworkAnalyzer):
    """k-core decomposition within the LCC: coreness, f_k, k-core clusters (§IV)."""

    name = "kcore"
    measures = ("kcore", "core_clusters")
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

    def plot(self, ax):
        """f_k against strain, one line per k (paper Figs. 12–13)."""
        fk = np.atleast_2d(self.f_k)
        return _against_strain(self, ax, {f"k = {k}": fk[:, k] for k in range(fk.shape[1])}, "$f_k$")


class CoreStress(_NetworkAnalyzer):
    """Stress by core, paper eq. (2): σ̄^k = (1/f_k) Σ_{coreness k} σ_i^xz (§IV A); k = 0 the
    particles without frictional contact (docs/analysis.md)."""

    name = "core_stress"
    measures = ("core_stress",)
    total = _result_property("core_stress", "from the total stresslets (NaN where the group is empty)")
    hydro = _result_property("core_stress_hydro", "from the hydrodynamic part")
    contact = _result_property("core_stress_contact", "from the contact part")

    def plot(self, ax):
        """σ̄^k against k (averaged over the frames in which shell k exists; paper Fig. 17)."""
        for label, v in (("total", self.total), ("hydro", self.hydro), ("contact", self.contact)):
            v = np.atleast_2d(v)
            if np.isfinite(v).any():
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # a k never present: NaN
                    m = np.nanmean(v, axis=0)
                ax.plot(np.arange(len(m)), m, "o-", label=label)
        ax.set_xlabel("coreness k")
        ax.set_ylabel(r"$\bar\sigma^k$")
        ax.legend()
        return ax


class NetworkAnalysis(Degrees, MolloyReed, LargestCluster, KCore, CoreStress):
    """Every default measure at once (what ``shearnet analyze`` writes to ``/analysis``);
    with ``rigidity`` (a :class:`~shearnet.analysis.rigidity.frame.RigidityOptions`) also the
    opt-in rigidity measures (``shearnet analyze --rigidity``, docs/rigidity.md)."""

    name = "network"
    param_names: ClassVar[tuple[str, ...]] = _NetworkAnalyzer.param_names + ("rigidity",)
    measures = ()  # all default measures

    def __init__(self, backend: str = "numba", coreness_scope: str = "lcc",
                 frictional_states: tuple[int, ...] = FRICTIONAL_STATES, rigidity: RigidityOptions | None = None) -> None:
        super().__init__(backend, coreness_scope, frictional_states)
        self.rigidity = rigidity

    def _measures(self) -> list[str] | None:
        return None if self.rigidity is None else default_measures() + list(RIGIDITY_MEASURES)
    s = MolloyReed.s
    total = CoreStress.total
    plot = KCore.plot

    def write(self, h5file, overwrite: bool = False) -> None:
        self._require("write").write(h5file, overwrite=overwrite)


def degree_distribution(degree: np.ndarray) -> np.ndarray:
    """P(Z_i): counts of each degree over all particles and frames, divided by N·T."""
    degree = np.atleast_2d(degree)
    return np.bincount(degree.ravel(), minlength=1) / degree.size

