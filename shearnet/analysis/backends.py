"""Graph backends: who runs the graph algorithms, and the primitives they supply.

A backend implements four operations on its own graph object::

    g = backend.build(n, ei, ej)               # n nodes, undirected edges
    backend.components(g, mask)                # canonical labels of the induced subgraph
    backend.core_numbers(g)                    # coreness of every node
    backend.bfs_tree(g, root)                  # (order, parent) of root's component

and inherits :meth:`GraphBackend.primitives`, which turns them into the :class:`Primitives`
of a run — degrees, components, coreness, k-core clusters, LCC geometry — computing only
what the requested measures need. The geometry (Lees–Edwards unwrapping and percolation)
uses the shared numba kernels on the tree the backend returns. The measure layer
(:mod:`shearnet.analysis.measures`) assembles every result from the primitives, whatever the
backend. The ``numba`` backend overrides :meth:`primitives` with one compiled call per
frame range.

Built in: ``numba`` (default) and ``networkx``. ``igraph`` lives in the shearnet-igraph
plugin. Results are identical across backends (integers exactly, floats to round-off).
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError, InputFileError
from ..interfaces import Configurable
from ..plugins import get_registry
from . import kernels as K
from .frames import FRICTIONAL_STATES, Frame, Frames

_ERRMSG = {K.ERR_RANGE: "particle index out of range", K.ERR_SELF: "a particle in contact with itself",
           K.ERR_DUP: "the same contact listed twice"}

#: the primitives a backend can supply (degrees always come with the graph)
PRIMITIVES = ("components", "coreness", "network_coreness", "core_clusters", "geometry")
#: primitives the measure layer computes itself, frame by frame (not graph algorithms, opt-in:
#: :func:`shearnet.analysis.measures.analyze`): the rigidity counts and the rigid clusters
FRAME_PRIMITIVES = ("rigidity", "rigid_clusters")
#: what each primitive is built on
_REQUIRES = {"core_clusters": ("coreness",), "coreness": ("components",), "network_coreness": ("coreness",),
             "geometry": ("components",),
             "rigid_clusters": ("rigidity",)}


def closure(needs) -> frozenset[str]:
    """``needs`` with everything they are built on (coreness within the LCC needs the components)."""
    out = set(needs)
    unknown = out - set(PRIMITIVES) - set(FRAME_PRIMITIVES) - {"degree", "stress"}
    if unknown:
        raise ConfigError(f"unknown primitive(s) {sorted(unknown)}; available: degree, stress, "
                          f"{', '.join(PRIMITIVES + FRAME_PRIMITIVES)}")
    todo = list(out)
    while todo:
        for r in _REQUIRES.get(todo.pop(), ()):
            if r not in out:
                out.add(r)
                todo.append(r)
    return frozenset(out)


@dataclass
class Primitives:
    """What a backend supplies for T frames of N particles (``None`` where not computed).

    ``degree`` (T, N) Z_i, ``degree_sums`` (T, 3) the particles with Z_i > 0, Σ Z_i and
    Σ Z_i² per frame; ``labels`` (T, N) canonical component labels of the network
    (particles with Z_i > 0; -1 for the others), ``n_clusters`` (T) their number, ``lcc``
    (T) the label of the largest (ties: the one holding the smallest particle; -1 for an
    empty network), ``lcc_size`` (T); ``coreness`` (T, N) within the scope (the LCC for
    ``lcc_only``, paper §IV; 0 outside it); ``network_coreness`` (T, N) the coreness in the
    whole network whatever the scope (the same pass: the scope only masks it); ``core_clusters`` (frame, k, size) of every
    connected component of every k-core of the scope; ``extent``, ``percolating`` (T, 3) of
    the LCC through the Lees–Edwards images (NaN / False without positions); ``rigidity``
    (T) the :class:`~shearnet.analysis.rigidity.FrameRigidity` of every frame (with its rigid
    clusters for ``rigid_clusters``) and ``rigidity_options`` how they are computed (set by
    the measure layer, not the backend).
    """

    frames: Frames
    use_state: np.ndarray
    lcc_only: bool
    degree: np.ndarray
    degree_sums: np.ndarray
    labels: np.ndarray | None = None
    n_clusters: np.ndarray | None = None
    lcc: np.ndarray | None = None
    lcc_size: np.ndarray | None = None
    coreness: np.ndarray | None = None
    network_coreness: np.ndarray | None = None
    core_clusters: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    extent: np.ndarray | None = None
    percolating: np.ndarray | None = None
    rigidity: list | None = None
    rigidity_options: Any = None
    #: threads a measure may use for per-frame kernels (:meth:`map_frames`)
    threads: int = 1

    @property
    def T(self) -> int:
        return len(self.frames)

    @property
    def N(self) -> int:
        return self.frames.n

    @cached_property
    def K(self) -> int:
        """Width of the per-k arrays: max coreness over the frames + 1."""
        if self.coreness is None:
            raise ConfigError("the per-k measures need the 'coreness' primitive")
        return int(self.coreness.max()) + 1 if self.coreness.size else 1

    @property
    def n_active(self) -> np.ndarray:
        """Particles with Z_i > 0, per frame."""
        return self.degree_sums[:, 0]

    @property
    def zsum(self) -> np.ndarray:
        """Σ_i Z_i per frame."""
        return self.degree_sums[:, 1]

    @property
    def z2sum(self) -> np.ndarray:
        """Σ_i Z_i² per frame."""
        return self.degree_sums[:, 2]

    @cached_property
    def shell_size(self) -> np.ndarray:
        """N_k, particles with coreness exactly k, (T, K)."""
        return K.shell_counts(self.coreness, self.K)

    def map_frames(self, fn):
        """``fn(t0, t1)`` (an array with the frame axis first, e.g. a GIL-free numba kernel on
        frames t0 <= t < t1) over contiguous frame ranges in :attr:`threads` threads, joined."""
        return _map_ranges(fn, self.T, self.threads, np.concatenate)

    def edges(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        """``(ei, ej)`` of the network's edges (frictional contacts) in frame ``t``."""
        return frame_edges(self.frames, t, self.use_state)


def _map_ranges(fn, T: int, threads: int, join):
    """``join([fn(t0, t1) for contiguous ranges])``, the ranges in parallel threads."""
    if threads <= 1:
        return join([fn(0, T)])
    cuts = np.linspace(0, T, threads + 1).astype(int)
    with ThreadPoolExecutor(threads) as ex:
        return join(list(ex.map(fn, cuts[:-1], cuts[1:])))


def as_frames(frames: Frame | Frames) -> Frames:
    if isinstance(frames, Frames):
        return frames
    if isinstance(frames, Frame):
        return Frames.from_frames([frames])
    if isinstance(frames, (list, tuple)):
        return Frames.from_frames(frames)
    raise TypeError(f"expected a Frame or Frames, got {type(frames).__name__}")


def use_state_mask(states) -> np.ndarray:
    """Bool mask over contact states 0..7: which are edges of the network."""
    use = np.zeros(8, dtype=np.bool_)
    for s in states:
        if not 0 <= int(s) < 8:
            raise ConfigError(f"contact state {s} outside 0..7")
        use[int(s)] = True
    return use


def edge_rows(frames: Frames, t: int, use_state: np.ndarray) -> np.ndarray:
    """Rows of ``frames.pairs`` that are edges of frame ``t`` (state selected by ``use_state``)."""
    a, b = frames.offsets[t], frames.offsets[t + 1]
    st = frames.state[a:b].astype(np.int64)
    sel = (st >= 0) & (st < len(use_state))
    sel[sel] = use_state[st[sel]]
    return np.flatnonzero(sel) + a


def frame_edges(frames: Frames, t: int, use_state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(ei, ej)`` of the contacts of frame ``t`` whose state is an edge (``use_state``)."""
    rows = edge_rows(frames, t, use_state)
    return np.ascontiguousarray(frames.pairs[rows, 0]), np.ascontiguousarray(frames.pairs[rows, 1])


def _raise_graph_error(frames: Frames, code: int, t: int, e: int) -> None:
    i, j = frames.pairs[e]
    raise InputFileError(
        f"{frames.source or 'frames'}: frame {t} (strain {frames.strain[t]:g}): "
        f"{_ERRMSG.get(code, 'invalid contact list')} (contact row {e}: {i}-{j})"
    )


class GraphBackend(Configurable):
    """Base class of graph backends (registered as kind ``graph_backend``)."""

    name: ClassVar[str] = ""
    param_names: ClassVar[tuple[str, ...]] = ()

    # -- operations on one graph (what a backend implements) ---------------------------
    def build(self, n: int, ei: np.ndarray, ej: np.ndarray) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def components(self, g: Any, mask: np.ndarray | None = None) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def core_numbers(self, g: Any) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def bfs_tree(self, g: Any, root: int) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def to_graph(self, frame: Frame, states=FRICTIONAL_STATES) -> Any:
        """Export the frictional network of a frame as this backend's graph object."""
        sel = np.isin(frame.state, states)
        p = frame.pairs[sel]
        return self.build(frame.n, np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]))

    # -- the primitives of a run ---------------------------------------------------------
    def primitives(self, frames: Frames, needs=PRIMITIVES, *, lcc_only: bool = True,
                   states=FRICTIONAL_STATES) -> Primitives:
        """The :class:`Primitives` in ``needs`` (closed under :func:`closure`), frame by frame."""
        needs = closure(needs)
        n, T = frames.n, len(frames)
        use = use_state_mask(states)
        have_pos = frames.positions is not None
        p = _empty_primitives(frames, use, lcc_only, needs)
        cls: list[tuple[int, int, np.ndarray]] = []
        for t in range(T):
            rows = edge_rows(frames, t, use)
            ei = np.ascontiguousarray(frames.pairs[rows, 0])
            ej = np.ascontiguousarray(frames.pairs[rows, 1])
            _, _, code, bad = K.build_csr(n, ei, ej)
            if code != K.ERR_OK:
                _raise_graph_error(frames, code, t, rows[bad])
            deg = np.bincount(ei, minlength=n) + np.bincount(ej, minlength=n)
            p.degree[t] = deg
            p.degree_sums[t] = np.count_nonzero(deg), deg.sum(), (deg.astype(np.int64) ** 2).sum()
            if "components" not in needs:
                continue
            g = self.build(n, ei, ej)
            labels = K.canonical_labels(self.components(g, deg > 0))
            nc = int(labels.max()) + 1 if labels.size else 0
            sizes = np.bincount(labels[labels >= 0], minlength=nc)
            best = int(np.argmax(sizes)) if nc else -1
            in_lcc = labels == best if best >= 0 else np.zeros(n, bool)
            p.labels[t], p.n_clusters[t], p.lcc[t] = labels, nc, best
            p.lcc_size[t] = sizes[best] if best >= 0 else 0
            if "geometry" in needs and have_pos:
                if best >= 0:
                    order, parent = self.bfs_tree(g, int(np.flatnonzero(in_lcc)[0]))
                    pos, off = frames.positions[t], float(frames.le_offset[t])
                    u = K.unwrap_tree(np.asarray(order, np.int64), np.asarray(parent, np.int64), pos,
                                      frames.box, off)
                    p.extent[t], p.percolating[t] = K.cluster_geometry(ei, ej, in_lcc, u, pos, frames.box, off)
                else:
                    p.extent[t] = 0.0
            if "coreness" not in needs:
                continue
            scope = in_lcc if lcc_only else deg > 0
            whole = np.asarray(self.core_numbers(g), dtype=np.int64)
            core = np.where(scope, whole, 0)
            p.coreness[t] = core
            if lcc_only and p.network_coreness is not None:  # else it is p.coreness, just written
                p.network_coreness[t] = np.where(deg > 0, whole, 0)
            if "core_clusters" not in needs:
                continue
            # k = 0, 1: the k-core of the scope is the scope itself (its components)
            scope_sizes = sizes[best:best + 1] if lcc_only else sizes
            km = int(core.max()) if n else 0
            for k in range(min(km, 1) + 1):
                cls.append((t, k, scope_sizes))
            for k in range(2, km + 1):
                lab_k = K.canonical_labels(self.components(g, scope & (core >= k)))
                nk = int(lab_k.max()) + 1 if (lab_k >= 0).any() else 0
                cls.append((t, k, np.bincount(lab_k[lab_k >= 0], minlength=nk)))
        if "core_clusters" in needs:
            p.core_clusters = (np.array([t for t, _, s in cls for _ in s], np.int64),
                               np.array([k for _, k, s in cls for _ in s], np.int64),
                               np.concatenate([s for _, _, s in cls]).astype(np.int64) if cls
                               else np.zeros(0, np.int64))
        return p


def _empty_primitives(frames: Frames, use: np.ndarray, lcc_only: bool, needs) -> Primitives:
    """:class:`Primitives` with output arrays for ``needs`` (geometry: NaN extent without positions)."""
    n, T = frames.n, len(frames)
    p = Primitives(frames=frames, use_state=use, lcc_only=lcc_only, degree=np.zeros((T, n), np.int32),
                   degree_sums=np.zeros((T, 3), np.int64))
    if "components" in needs:
        p.labels = np.full((T, n), -1, np.int32)
        p.n_clusters, p.lcc, p.lcc_size = (np.zeros(T, np.int64), np.full(T, -1, np.int64), np.zeros(T, np.int64))
    if "coreness" in needs:
        p.coreness = np.zeros((T, n), np.int32)
    if "network_coreness" in needs:  # with the network scope it is the coreness itself
        p.network_coreness = np.zeros((T, n), np.int32) if lcc_only else p.coreness
    if "geometry" in needs:
        p.extent = np.full((T, 3), np.nan)
        p.percolating = np.zeros((T, 3), np.bool_)
    return p


class NumbaBackend(GraphBackend):
    """shearnet's own kernels; the primitives of a whole run in one compiled call (default).

    ``threads``: frames are split into that many contiguous ranges analysed in parallel
    threads (the kernel releases the GIL); 0 means one per CPU core, 1 runs serially
    (use 1 next to a running simulation). Results do not depend on it.
    """

    name = "numba"
    param_names = ("threads",)
    #: fewest frames per thread worth a thread
    min_frames_per_thread = 64

    def __init__(self, threads: int = 0) -> None:
        if int(threads) < 0:
            raise ConfigError(f"threads must be >= 0 (0 = one per core), got {threads}")
        self.threads = int(threads)

    def build(self, n, ei, ej):
        ei = np.ascontiguousarray(ei, dtype=np.int64)
        ej = np.ascontiguousarray(ej, dtype=np.int64)
        indptr, nbr, code, bad = K.build_csr(n, ei, ej)
        if code != K.ERR_OK:
            raise InputFileError(f"invalid edge list: {_ERRMSG[code]} (edge {bad})")
        return (n, indptr, nbr, ei, ej)

    def components(self, g, mask=None):
        n, indptr, nbr, _, _ = g
        allowed = np.ones(n, np.bool_) if mask is None else np.ascontiguousarray(mask, dtype=np.bool_)
        labels = np.empty(n, np.int64)
        K._components_csr(n, indptr, nbr, allowed, labels, np.empty(n, np.int64))
        return labels

    def core_numbers(self, g):
        n, _, _, ei, ej = g
        return K.core_numbers(n, ei, ej)

    def bfs_tree(self, g, root):
        n, indptr, nbr, _, _ = g
        return K.bfs_tree(n, indptr, nbr, int(root))

    def _n_threads(self, T: int) -> int:
        want = self.threads or (os.cpu_count() or 1)
        return max(1, min(want, T // self.min_frames_per_thread))

    def primitives(self, frames, needs=PRIMITIVES, *, lcc_only=True, states=FRICTIONAL_STATES):
        needs = closure(needs)
        n, T = frames.n, len(frames)
        use = use_state_mask(states)
        p = _empty_primitives(frames, use, lcc_only, needs)
        geom = "geometry" in needs and frames.positions is not None
        i64, i32 = np.zeros(1, np.int64), np.zeros((1, 1), np.int32)
        out = (p.degree, p.degree_sums, _or(p.labels, i32), _or(p.n_clusters, i64), _or(p.lcc, i64), _or(p.lcc_size, i64),
               _or(p.coreness, i32), _or(p.network_coreness, i32), _or(p.extent, np.zeros((1, 3))),
               _or(p.percolating, np.zeros((1, 3), np.bool_)))
        graph = (n, frames.pairs, frames.state, frames.offsets, use)
        pos = frames.positions if geom else np.zeros((1, 1, 3))
        # with the network scope network_coreness is the coreness array: the kernel writes it once
        flags = ("components" in needs, "coreness" in needs, "core_clusters" in needs, geom, bool(lcc_only),
                 "network_coreness" in needs and bool(lcc_only))

        def run(t0, t1):
            return K.primitives_range(t0, t1, graph, (pos, frames.box, frames.le_offset), flags, out)

        p.threads = self._n_threads(T)
        tails = _map_ranges(run, T, p.threads, list)
        for *_, err, err_frame, err_edge in tails:
            if err != K.ERR_OK:
                _raise_graph_error(frames, err, err_frame, err_edge)
        if "core_clusters" in needs:
            p.core_clusters = tuple(np.concatenate([x[i] for x in tails]) for i in range(3))
        return p


def _or(a, dummy):
    return dummy if a is None else a


class NetworkxBackend(GraphBackend):
    """networkx (pure Python): the reference implementation of the graph algorithms."""

    name = "networkx"

    def build(self, n, ei, ej):
        import networkx as nx

        g = nx.Graph()
        g.add_nodes_from(range(n))
        g.add_edges_from(zip(np.asarray(ei).tolist(), np.asarray(ej).tolist()))
        return g

    def components(self, g, mask=None):
        import networkx as nx

        n = g.number_of_nodes()
        labels = np.full(n, -1, np.int64)
        h = g if mask is None else g.subgraph(np.flatnonzero(mask).tolist())
        for c, comp in enumerate(nx.connected_components(h)):
            labels[list(comp)] = c
        return K.canonical_labels(labels)

    def core_numbers(self, g):
        import networkx as nx

        core = nx.core_number(g)
        out = np.zeros(g.number_of_nodes(), np.int64)
        out[list(core.keys())] = list(core.values())
        return out

    def bfs_tree(self, g, root):
        import networkx as nx

        n = g.number_of_nodes()
        parent = np.full(n, -2, np.int64)
        parent[root] = -1
        order = [root]
        for a, b in nx.bfs_edges(g, root):
            parent[b] = a
            order.append(b)
        return np.asarray(order, np.int64), parent


BUILTIN_BACKENDS = (NumbaBackend, NetworkxBackend)
DEFAULT_BACKEND = "numba"


def get_backend(backend: str | GraphBackend | None = None, registry=None) -> GraphBackend:
    """A backend instance from a name (looked up in the plugin registry) or an instance."""
    if backend is None:
        backend = DEFAULT_BACKEND
    if isinstance(backend, GraphBackend):
        return backend
    if isinstance(backend, type) and issubclass(backend, GraphBackend):
        return backend()
    if backend in ("numba", "networkx") and registry is None:
        return {"numba": NumbaBackend, "networkx": NetworkxBackend}[backend]()
    cls = (registry or get_registry()).get("graph_backend", backend)
    return cls() if isinstance(cls, type) else cls
