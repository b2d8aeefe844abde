"""Rigidity of one frame: floppy modes, redundant constraints, rigid clusters (issue 15).

``frame_rigidity(frame)`` builds the rigidity matrix (:mod:`.matrix`), factorises it, samples
its null space and labels the rigid clusters (:mod:`.clusters`); the largest rigid cluster's
extent and percolation through the Lees–Edwards images use the LCC kernels of
:mod:`shearnet.analysis.kernels`. See docs/rigidity.md.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import ConfigError, InputFileError
from ..frames import Frame, Frames
from ..kernels import cluster_geometry, edge_separations
from . import clusters as CL
from .matrix import contact_rows, factorize

#: contact states counted by default (frictionless 1, sticking 2, sliding 3) and the option
ALL_CONTACTS = (1, 2, 3)
FRICTIONAL_ONLY = (2, 3)
#: a pair moves rigidly when its deviation (relative to the sample's largest entry) is below this
RIGID_THRESHOLD = 1e-7


@dataclass(frozen=True)
class RigidityOptions:
    """How the rigidity of a frame is computed (:func:`frame_rigidity`; the same for every
    frame of an analysis): ``states`` the contact states that constrain (default every
    contact, :data:`FRICTIONAL_ONLY` the paper's frictional network), ``dim`` (2, 3 or
    ``"auto"``), ``lever``, ``rolling``, ``samples`` and ``seed`` of the null-space samples."""

    states: tuple[int, ...] = ALL_CONTACTS
    dim: int | str = "auto"
    lever: str = "contact"
    rolling: bool = False
    samples: int = 6
    seed: int = 0

    def __post_init__(self) -> None:
        states = tuple(sorted({int(s) for s in self.states}))
        bad = [s for s in states if s not in (1, 2, 3)]
        if bad or not states:
            raise ConfigError(f"rigidity states must be among 1 (frictionless), 2 (sticking), 3 (sliding); "
                              f"got {tuple(self.states)}")
        if self.lever not in ("contact", "radius"):
            raise ConfigError(f"rigidity lever must be 'contact' or 'radius', got {self.lever!r}")
        if self.dim not in (2, 3, "auto"):
            raise ConfigError(f"rigidity dim must be 2, 3 or 'auto', got {self.dim!r}")
        if int(self.samples) < 1:
            raise ConfigError(f"rigidity samples must be >= 1, got {self.samples}")
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "rolling", bool(self.rolling))

    def dimension(self, frame: Frame, attrs=None) -> int:
        """The frame's dimension: ``dim``, or for ``"auto"`` the ``dimension`` attribute of the
        :class:`Frames` it comes from (LF_DEM monolayers) or its box (:func:`frame_dimension`)."""
        if self.dim == "auto" and attrs and "dimension" in attrs:
            return int(attrs["dimension"])
        return frame_dimension(frame, self.dim)

    def frame(self, frame: Frame, *, clusters: bool = True, attrs=None) -> "FrameRigidity":
        """:func:`frame_rigidity` of ``frame`` with these options."""
        return frame_rigidity(frame, states=self.states, dim=self.dimension(frame, attrs), lever=self.lever,
                              rolling=self.rolling, samples=self.samples, seed=self.seed, clusters=clusters)


@dataclass
class FrameRigidity:
    """Rigidity measures of one frame (docs/rigidity.md); the cluster fields are ``None`` when
    computed with ``clusters=False`` (counts only: no null-space samples)."""

    dim: int
    n_rows: int
    rank: int
    floppy_modes: int  # nullity − global translations (3 in 3D, 2 in 2D)
    redundant: int  # rows − rank
    rank_margin: float  # smallest accepted pivot / largest dropped column norm
    dropped: float
    accepted: float
    rigid_cluster: np.ndarray | None = None  # (N,) canonical label, −1 outside every rigid cluster
    n_rigid_clusters: int | None = None
    largest_rigid_size: int | None = None
    largest_rigid_fraction: float | None = None
    rigid_extent: np.ndarray | None = None  # (3,)
    rigid_percolating: np.ndarray | None = None  # (3,) bool
    cluster_margin: float | None = None  # smallest non-rigid deviation / largest rigid deviation
    contact_clusters: np.ndarray | None = field(default=None, repr=False)  # (N,) components of the counted contacts

    @property
    def cluster_sizes(self) -> np.ndarray:
        """Sizes of the rigid clusters, in label order."""
        if self.rigid_cluster is None:
            raise ConfigError("rigid clusters were not computed (frame_rigidity(..., clusters=False))")
        lab = self.rigid_cluster[self.rigid_cluster >= 0]
        return np.bincount(lab) if len(lab) else np.zeros(0, np.int64)


def frame_dimension(frame: Frame, dim) -> int:
    """2 for an LF_DEM monolayer (``Ly = 0`` or every ``y`` equal) when ``dim='auto'``."""
    if dim in (2, 3):
        return int(dim)
    if dim != "auto":
        raise ConfigError(f"rigidity dim must be 2, 3 or 'auto', got {dim!r}")
    if frame.box[1] == 0:
        return 2
    return 3


def _geometry(frame: Frame, dim: int):
    """Positions, box and offset with the 2D frames placed in the y = 0 plane."""
    pos = np.ascontiguousarray(frame.positions, dtype=float)
    box = frame.box.astype(float).copy()
    if dim == 2:
        pos = pos.copy()
        pos[:, 1] = 0.0
        if box[1] <= 0:
            box[1] = 1.0  # any positive width: y separations are all zero
    return pos, box, float(frame.le_offset)


def frame_rigidity(frame: Frame, *, states=ALL_CONTACTS, dim="auto", lever: str = "contact",
                   rolling: bool = False, samples: int = 6, seed: int = 0,
                   threshold: float = RIGID_THRESHOLD, tol: float | None = None,
                   clusters: bool = True) -> FrameRigidity:
    """Every rigidity measure of ``frame`` (module docstring).

    ``states``: contact states that constrain (default all contacts, ``(2, 3)`` the frictional
    network of the paper); ``lever``: ``"contact"`` or ``"radius"`` (:mod:`.matrix`);
    ``rolling``: rolling constraints on sticking contacts (3D); ``samples``: random null
    vectors for the cluster test; ``clusters=False``: the counts only (rank, floppy modes,
    redundant constraints), no null-space samples.
    """
    if frame.positions is None or frame.radii is None:
        raise InputFileError("rigidity needs particle positions and radii in the frames")
    opts = RigidityOptions(states, dim, lever, rolling, samples, seed)  # validates
    dim = frame_dimension(frame, dim)
    d = 6 if dim == 3 else 3
    if rolling and dim == 2:
        raise ConfigError("rolling constraints are implemented for 3D frames only")
    n = frame.n
    pos, box, offset = _geometry(frame, dim)
    counted = np.zeros(4, np.bool_)
    counted[list(opts.states)] = True
    st = frame.state
    sel = counted[np.clip(st, 0, 3)] & (st > 0)
    ei = np.ascontiguousarray(frame.pairs[sel, 0])
    ej = np.ascontiguousarray(frame.pairs[sel, 1])
    stc = np.ascontiguousarray(st[sel])
    m = len(ei)
    sep = np.empty((m, 3))
    edge_separations(m, ei, ej, pos, box, offset, sep)
    if m and np.any(np.einsum("ij,ij->i", sep, sep) == 0):
        raise InputFileError("two particles in contact sit at the same position")
    radii = np.ascontiguousarray(frame.radii, dtype=float)
    ci, cj, rptr, rows = contact_rows(d, m, ei, ej, stc, sep, radii, counted, lever == "contact", rolling)
    fa = factorize(n, d, ci, cj, rptr, rows, tol=tol)
    ntrans = 3 if dim == 3 else 2
    counts = dict(dim=dim, n_rows=fa.n_rows, rank=fa.rank, floppy_modes=int(fa.nullity - ntrans),
                  redundant=int(fa.n_rows - fa.rank),
                  rank_margin=fa.accepted / max(fa.dropped, np.finfo(float).tiny),
                  dropped=fa.dropped, accepted=fa.accepted)
    if not clusters:
        return FrameRigidity(**counts)
    labels = np.full(n, -1, np.int64)
    cluster_margin = np.inf
    length = float(np.mean(radii))
    if m:
        X = fa.null_vectors(samples, np.random.default_rng(seed))
        dev = CL.edge_deviation(d, ci, cj, sep, X, length)
        rigid = dev <= threshold
        pieces = CL.union_pieces(n, ci, cj, rigid)
        comp, u = CL.unwrap_components(n, ci, cj, sep, pos)
        merged, closest = CL.merge_pieces(d, pieces, comp, u, X, box, offset, threshold, length)
        worst_rigid = dev[rigid].max() if rigid.any() else 0.0
        best_loose = min(dev[~rigid].min() if (~rigid).any() else np.inf, closest)
        cluster_margin = best_loose / max(worst_rigid, 1e-16)
        sizes = np.bincount(merged, minlength=merged.max() + 1)
        keep = sizes >= 2
        newid = np.cumsum(keep) - 1
        labels = np.where(keep[merged], newid[merged], -1)
    nclus = int(labels.max() + 1) if n else 0
    extent = np.zeros(3)
    perc = np.zeros(3, bool)
    lsize = 0
    if nclus:
        sizes = np.bincount(labels[labels >= 0])
        big = int(np.argmax(sizes))  # ties: the smallest particle index (canonical labels)
        lsize = int(sizes[big])
        members = labels == big
        inside = members[ei] & members[ej]
        e_i, e_j = ei[inside], ej[inside]
        _, uc = CL.unwrap_components(n, e_i, e_j, sep[inside], pos)
        extent, perc = cluster_geometry(e_i, e_j, members, uc, pos, box, offset)
    return FrameRigidity(
        **counts, rigid_cluster=labels, n_rigid_clusters=nclus, largest_rigid_size=lsize,
        largest_rigid_fraction=lsize / n if n else 0.0, rigid_extent=np.asarray(extent),
        rigid_percolating=np.asarray(perc, bool), cluster_margin=float(cluster_margin),
        contact_clusters=CL.component_labels(n, ei, ej))


#: the contact sets of the CLI and the ``[analysis] rigidity_contacts`` key
CONTACT_SETS = {"all": ALL_CONTACTS, "frictional": FRICTIONAL_ONLY}


def rigidity_options(analysis: dict) -> RigidityOptions | None:
    """The options of an ``[analysis]`` table (``rigidity``, ``rigidity_contacts``); ``None``
    when the rigidity measures are off."""
    if not analysis.get("rigidity", False):
        return None
    return RigidityOptions(states=CONTACT_SETS[analysis.get("rigidity_contacts", "all")])


def frames_rigidity(frames: Frames, options: RigidityOptions | None = None, *,
                    clusters: bool = True) -> list[FrameRigidity]:
    """:func:`frame_rigidity` of every frame of ``frames`` with ``options`` (default
    :class:`RigidityOptions`); what the rigidity measures of :mod:`shearnet.analysis.measures`
    are built on."""
    options = options or RigidityOptions()
    return [options.frame(frames[t], clusters=clusters, attrs=frames.attrs) for t in range(len(frames))]
