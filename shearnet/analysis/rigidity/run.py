"""Rigidity over a run: the freud-style analyser on the rigidity measures of the one analysis
pipeline (:mod:`shearnet.analysis.measures`, series in ``/analysis``), and the membership
lifetimes written to ``/analysis/lifetimes`` (issue 15, docs/rigidity.md, docs/format.md)."""
from __future__ import annotations

from typing import ClassVar

import numpy as np

from ...errors import InputFileError, NotComputedError, OutputError
from ...interfaces import GraphAnalyzer
from ..frames import Frame, Frames
from ..measures import RIGIDITY_MEASURES, analyze
from ..results import NetworkResult
from .frame import ALL_CONTACTS, RigidityOptions
from .lifetimes import Lifetimes, membership_lifetimes


def largest_rigid_member(rigid_cluster: np.ndarray) -> np.ndarray:
    """T × N: membership of each frame's largest rigid cluster (ties: the cluster of the
    smallest particle, as ``largest_rigid_size``) from the T × N labels (−1 outside)."""
    lab = np.atleast_2d(rigid_cluster)
    out = np.zeros(lab.shape, bool)
    for t, row in enumerate(lab):
        inside = row[row >= 0]
        if len(inside):
            out[t] = row == np.argmax(np.bincount(inside))
    return out


def core_overlap(result: NetworkResult, k: int = 3) -> dict[str, np.ndarray]:
    """Per frame, the overlap of the largest rigid cluster R with the k-core C of the LCC:
    ``core_in_rigid`` = |C ∩ R| / |C| (NaN without a k-core), ``rigid_in_core`` = |C ∩ R| / |R|
    (NaN without a rigid cluster), and ``both`` = |C ∩ R|. Needs the ``rigid_clusters`` and
    ``kcore`` measures."""
    R = largest_rigid_member(result.rigid_cluster)
    C = np.atleast_2d(result.coreness) >= k
    both = (R & C).sum(axis=1)
    nc, nr = C.sum(axis=1), R.sum(axis=1)
    return {"core_in_rigid": np.divide(both, nc, out=np.full(len(both), np.nan), where=nc > 0),
            "rigid_in_core": np.divide(both, nr, out=np.full(len(both), np.nan), where=nr > 0),
            "both": both}


def memberships(result: NetworkResult, k: int = 3) -> dict[str, np.ndarray]:
    """T × N memberships of the structures whose lifetimes are measured: ``rigid`` (largest
    rigid cluster, needs the ``rigid_clusters`` measure) and, with the ``kcore`` measure
    (LCC-scope coreness), ``lcc`` and ``core{k}``."""
    out = {}
    if "rigid_cluster" in result.data:
        out["rigid"] = largest_rigid_member(result.rigid_cluster)
    if "coreness" in result.data:
        out["lcc"] = result.coreness >= 1
        out[f"core{k}"] = result.coreness >= k
    return out


def run_lifetimes(result: NetworkResult, k: int = 3, max_lag: int | None = None) -> dict[str, Lifetimes]:
    """Lifetimes of every structure of :func:`memberships` (``{}`` below 2 frames)."""
    if result.T < 2:
        return {}
    return {key: membership_lifetimes(m, result.strain, max_lag) for key, m in memberships(result, k).items()}


_LIFETIME_SERIES = (("durations", "strain each membership run lasted"),
                    ("censored", "run touches the first or last frame"),
                    ("start_frame", "first frame of the run"),
                    ("lag", "lag in frames"), ("lag_strain", "mean strain separation at the lag"),
                    ("persistence", "P(member at t + lag | member at t)"),
                    ("autocorrelation", "normalised connected membership autocorrelation"))


def write_lifetimes(h5file, lifetimes: dict[str, Lifetimes], *, overwrite: bool = False,
                    group: str = "analysis") -> None:
    """``/analysis/lifetimes/<structure>/`` (docs/format.md); the rest of ``/analysis`` is kept."""
    g = h5file.require_group(group)
    if "lifetimes" in g:
        if not overwrite:
            raise OutputError(f"{getattr(h5file, 'filename', '')}: /{group}/lifetimes already exists; "
                              "pass overwrite=True (CLI: --overwrite) to replace it")
        del g["lifetimes"]
    lg = g.create_group("lifetimes")
    for key, lt in lifetimes.items():
        sg = lg.create_group(key)
        sg.attrs["mean_lifetime"] = lt.mean_lifetime
        for name, desc in _LIFETIME_SERIES:
            sg.create_dataset(name, data=getattr(lt, name)).attrs["description"] = desc


def read_lifetimes(h5file, group: str = "analysis") -> dict[str, dict[str, np.ndarray]]:
    """``/analysis/lifetimes`` as written by :func:`write_lifetimes` (structure → arrays)."""
    if group not in h5file or "lifetimes" not in h5file[group]:
        raise InputFileError(f"{getattr(h5file, 'filename', '')}: no /{group}/lifetimes; run "
                             "`shearnet analyze --rigidity` first")
    lg = h5file[group]["lifetimes"]
    return {key: {**{n: sg[n][()] for n in sg}, "mean_lifetime": float(sg.attrs["mean_lifetime"])}
            for key, sg in lg.items()}


def _prop(name, doc):
    def get(self):
        v = getattr(self.result, name)
        return v if self._batch else v[0]

    get.__name__ = name
    return property(get, doc=doc)


class RigidityAnalysis(GraphAnalyzer):
    """Rigidity of the contact network per frame (docs/rigidity.md): the rigidity measures
    (:data:`~shearnet.analysis.measures.RIGIDITY_MEASURES`) of :func:`~shearnet.analysis.analyze`.

    Parameters: those of :class:`~.frame.RigidityOptions` (``states`` default every contact,
    ``(2, 3)`` the paper's frictional network; ``dim``, ``lever``, ``rolling``, ``samples``,
    ``seed``) and ``measures`` (a subset of the rigidity measures; ``("rigidity",)`` gives the
    counts without the null-space samples). ``compute(Frame | Frames)``.
    """

    name = "rigidity"
    param_names: ClassVar[tuple[str, ...]] = ("states", "dim", "lever", "rolling", "samples", "seed")

    def __init__(self, states=ALL_CONTACTS, dim="auto", lever: str = "contact", rolling: bool = False,
                 samples: int = 6, seed: int = 0, measures=RIGIDITY_MEASURES) -> None:
        self.options = RigidityOptions(states, dim, lever, rolling, samples, seed)
        self.states, self.dim, self.lever = self.options.states, dim, lever
        self.rolling, self.samples, self.seed = self.options.rolling, int(samples), int(seed)
        self.measures = tuple(measures)
        self._result: NetworkResult | None = None
        self._batch = False

    def compute(self, frame: Frame | Frames) -> "RigidityAnalysis":
        self._batch = isinstance(frame, Frames)
        self._result = analyze(frame, measures=list(self.measures), rigidity=self.options)
        return self

    @property
    def result(self) -> NetworkResult:
        """The :class:`~shearnet.analysis.NetworkResult` of the rigidity measures (batch shaped)."""
        if self._result is None:
            raise NotComputedError(f"{type(self).__name__}.result is not available: call compute(frame) first")
        return self._result

    @property
    def N(self) -> int:
        return self.result.N

    strain = _prop("strain", "strain of the frame(s)")
    floppy_modes = _prop("floppy_modes", "nullity − global translations")
    redundant = _prop("redundant", "rows − rank")
    rank = _prop("rigidity_rank", "rank of the rigidity matrix")
    n_constraints = _prop("n_constraints", "rows of the rigidity matrix")
    rank_margin = _prop("rank_margin", "margin of the rank decisions")
    rigid_cluster = _prop("rigid_cluster", "rigid cluster label per particle (−1 outside)")
    n_rigid_clusters = _prop("n_rigid_clusters", "rigid clusters of ≥ 2 particles")
    largest_rigid_fraction = _prop("largest_rigid_fraction", "largest rigid cluster / N")
    largest_rigid_size = _prop("largest_rigid_size", "particles in the largest rigid cluster")
    rigid_percolating = _prop("rigid_percolating", "largest rigid cluster percolates along x, y, z")
    rigid_extent = _prop("rigid_extent", "largest rigid cluster's extent (fraction of the box)")
    cluster_margin = _prop("cluster_margin", "margin of the rigid-cluster test")
    constraint_coreness = _prop("constraint_coreness", "constraint-counting coreness per particle")

    def largest_member(self) -> np.ndarray:
        """T × N: membership of the largest rigid cluster (:func:`largest_rigid_member`)."""
        return largest_rigid_member(self.result.rigid_cluster)

    def lifetimes(self, coreness: np.ndarray | None = None, k: int = 3, max_lag: int | None = None) -> dict[str, Lifetimes]:
        """Lifetimes of membership in the largest rigid cluster and, given the LCC-scope
        coreness of the network analysis (T × N, 0 outside the LCC), of the LCC and the k-core."""
        res = self.result
        if coreness is not None:
            res = NetworkResult(res.N, res.volume, {**res.data, "coreness": np.asarray(coreness)}, res.meta)
        return run_lifetimes(res, k, max_lag)

    def plot(self, ax=None):
        """Largest rigid fraction and floppy modes per particle against strain."""
        import matplotlib.pyplot as plt

        ax = ax or plt.gca()
        res = self.result
        if "largest_rigid_fraction" in res.data:
            ax.plot(res.strain, res.largest_rigid_fraction, label="largest rigid cluster / N")
        if "floppy_modes" in res.data:
            ax.plot(res.strain, res.floppy_modes / max(res.N, 1), label="floppy modes / N")
        ax.set_xlabel("strain γ")
        ax.legend()
        return ax
