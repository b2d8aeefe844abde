"""Graph backends: who runs the graph algorithms (components, k-cores, BFS).

A backend provides four primitives on its own graph object::

    g = backend.build(n, ei, ej)               # n nodes, undirected edges
    backend.components(g, mask)                # canonical labels of the induced subgraph
    backend.core_numbers(g)                    # coreness of every node
    backend.bfs_tree(g, root)                  # (order, parent) of root's component

and inherits :meth:`GraphBackend.analyze`, which turns them into every measure of a run
(geometry — Lees–Edwards unwrapping and percolation — uses the shared numba kernels on the
tree the backend returns; the percolation flags and extents do not depend on the tree).
The ``numba`` backend overrides :meth:`analyze` with one compiled call for all frames.

Built in: ``numba`` (default) and ``networkx``. ``igraph`` lives in the shearnet-igraph
plugin. Results are identical across backends (integers exactly, floats to round-off).
"""
from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError, InputFileError
from ..interfaces import Configurable
from . import kernels as K
from .frames import FRICTIONAL_STATES, Frame, Frames
from .results import NetworkResult

_ERRMSG = {K.ERR_RANGE: "particle index out of range", K.ERR_SELF: "a particle in contact with itself",
           K.ERR_DUP: "the same contact listed twice"}


def as_frames(frames: Frame | Frames) -> Frames:
    if isinstance(frames, Frames):
        return frames
    if isinstance(frames, Frame):
        return Frames.from_frames([frames])
    if isinstance(frames, (list, tuple)):
        return Frames.from_frames(frames)
    raise TypeError(f"expected a Frame or Frames, got {type(frames).__name__}")


def _use_state(states) -> np.ndarray:
    use = np.zeros(8, dtype=np.bool_)
    for s in states:
        if not 0 <= int(s) < 8:
            raise ValueError(f"contact state {s} outside 0..7")
        use[int(s)] = True
    return use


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

    # -- primitives ---------------------------------------------------------------------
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

    # -- the analysis -------------------------------------------------------------------
    def analyze(self, frames: Frame | Frames, *, lcc_only: bool = True,
                states=FRICTIONAL_STATES) -> NetworkResult:
        """Every per-frame measure of ``frames``, frame by frame with the primitives."""
        frames = as_frames(frames)
        n, T = frames.n, len(frames)
        use = _use_state(states)
        sxz, have_stress = frames.stress_xz()
        have_pos = frames.positions is not None
        raw: dict[str, list] = {k: [] for k in (
            "degree", "coreness", "n_active", "zsum", "z2sum", "n_clusters", "lcc_size", "extent",
            "perc", "kmax", "shell", "stress", "ncc", "lcc_k", "clf", "clk", "cls")}
        for t in range(T):
            a, b = frames.offsets[t], frames.offsets[t + 1]
            st = frames.state[a:b].astype(np.int64)
            sel = (st >= 0) & (st < len(use))
            sel[sel] = use[st[sel]]
            rows = np.flatnonzero(sel) + a
            ei = np.ascontiguousarray(frames.pairs[rows, 0])
            ej = np.ascontiguousarray(frames.pairs[rows, 1])
            _, _, code, bad = K.build_csr(n, ei, ej)
            if code != K.ERR_OK:
                _raise_graph_error(frames, code, t, rows[bad])
            deg = np.bincount(ei, minlength=n) + np.bincount(ej, minlength=n)
            active = deg > 0
            g = self.build(n, ei, ej)
            labels = K.canonical_labels(self.components(g, active))
            nc = int(labels.max()) + 1 if labels.size else 0
            sizes = np.bincount(labels[labels >= 0], minlength=nc)
            best = int(np.argmax(sizes)) if nc else -1
            in_lcc = labels == best if best >= 0 else np.zeros(n, bool)
            core = np.asarray(self.core_numbers(g), dtype=np.int64)
            scope = in_lcc if lcc_only else active
            core = np.where(scope, core, 0)
            km = int(core.max()) if n else 0
            shell = np.bincount(core, minlength=km + 1)
            cs = np.full((3, km + 1), np.nan)
            if have_stress:
                for gi in range(3):
                    sums = np.bincount(core, weights=sxz[gi, t], minlength=km + 1)
                    np.divide(sums * n, shell, out=cs[gi], where=shell > 0)
            ncc = np.zeros(km + 1, np.int64)
            lgc = np.zeros(km + 1, np.int64)
            # k = 0, 1: the k-core of the scope is the scope itself (its components)
            scope_sizes = sizes[best:best + 1] if lcc_only else sizes
            for k in range(min(km, 1) + 1):
                ncc[k] = len(scope_sizes)
                lgc[k] = scope_sizes.max() if len(scope_sizes) else 0
                raw["clf"].append(np.full(len(scope_sizes), t))
                raw["clk"].append(np.full(len(scope_sizes), k))
                raw["cls"].append(scope_sizes)
            for k in range(2, km + 1):
                sub = scope & (core >= k)
                lab_k = K.canonical_labels(self.components(g, sub))
                nk = int(lab_k.max()) + 1 if (lab_k >= 0).any() else 0
                sz = np.bincount(lab_k[lab_k >= 0], minlength=nk)
                ncc[k] = nk
                lgc[k] = sz.max() if nk else 0
                raw["clf"].append(np.full(nk, t))
                raw["clk"].append(np.full(nk, k))
                raw["cls"].append(sz)
            ext = np.full(3, np.nan)
            pc = np.zeros(3, bool)
            if have_pos:
                if best >= 0:
                    root = int(np.flatnonzero(in_lcc)[0])
                    order, parent = self.bfs_tree(g, root)
                    pos = frames.positions[t]
                    u = K.unwrap_tree(np.asarray(order, np.int64), np.asarray(parent, np.int64), pos,
                                      frames.box, float(frames.le_offset[t]))
                    ext, pc = K.cluster_geometry(ei, ej, in_lcc, u, pos, frames.box, float(frames.le_offset[t]))
                else:
                    ext = np.zeros(3)
            raw["degree"].append(deg)
            raw["coreness"].append(core)
            raw["n_active"].append(int(active.sum()))
            raw["zsum"].append(int(deg.sum()))
            raw["z2sum"].append(int((deg.astype(np.int64) ** 2).sum()))
            raw["n_clusters"].append(nc)
            raw["lcc_size"].append(int(sizes[best]) if best >= 0 else 0)
            raw["extent"].append(ext)
            raw["perc"].append(pc)
            raw["kmax"].append(km)
            raw["shell"].append(shell)
            raw["stress"].append(cs)
            raw["ncc"].append(ncc)
            raw["lcc_k"].append(lgc)
        Kc = max(raw["kmax"], default=0) + 1

        def stackk(lst, fill, dtype):
            out = np.full((T, Kc), fill, dtype=dtype)
            for t, a in enumerate(lst):
                out[t, : len(a)] = a
            return out

        core_stress = np.full((3, T, Kc), np.nan)
        for t, a in enumerate(raw["stress"]):
            core_stress[:, t, : a.shape[1]] = a
        cat = lambda key: np.concatenate(raw[key]) if raw[key] else np.zeros(0, np.int64)  # noqa: E731
        return NetworkResult.assemble(
            N=n, volume=float(np.prod(frames.box)), strain=frames.strain, shear_rate=_rates(frames),
            degree=np.array(raw["degree"]).reshape(T, n), coreness=np.array(raw["coreness"]).reshape(T, n),
            n_active=np.array(raw["n_active"]), zsum=np.array(raw["zsum"]), z2sum=np.array(raw["z2sum"]),
            n_clusters=np.array(raw["n_clusters"]), lcc_size=np.array(raw["lcc_size"]),
            lcc_extent=np.array(raw["extent"]).reshape(T, 3), percolating=np.array(raw["perc"]).reshape(T, 3),
            max_coreness=np.array(raw["kmax"]), shell_size=stackk(raw["shell"], 0, np.int64),
            core_stress=core_stress, n_core_clusters=stackk(raw["ncc"], 0, np.int64),
            largest_core_cluster=stackk(raw["lcc_k"], 0, np.int64),
            core_cluster_frame=cat("clf"), core_cluster_k=cat("clk"), core_cluster_size=cat("cls"),
            sigma_xz=_sigma(frames, sxz, have_stress), meta=_meta(self, frames, lcc_only, states),
        )


def _rates(frames: Frames) -> np.ndarray:
    if frames.shear_rate is None:
        return np.full(len(frames), np.nan)
    return np.asarray(frames.shear_rate, float)


def _sigma(frames: Frames, sxz: np.ndarray, have: bool) -> np.ndarray:
    if not have:
        return np.full(len(frames), np.nan)
    return sxz[0].sum(axis=1) / float(np.prod(frames.box))


def _meta(backend: GraphBackend, frames: Frames, lcc_only: bool, states) -> dict[str, Any]:
    return {"backend": backend.name, "source": frames.source, "coreness_scope": "lcc" if lcc_only else "network",
            "frictional_states": np.asarray(sorted(states), dtype=np.int64), "box": frames.box}


class NumbaBackend(GraphBackend):
    """shearnet's own kernels; a whole run in one compiled call (default backend).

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
        import os

        want = self.threads or (os.cpu_count() or 1)
        return max(1, min(want, T // self.min_frames_per_thread))

    def analyze(self, frames, *, lcc_only=True, states=FRICTIONAL_STATES):
        frames = as_frames(frames)
        use = _use_state(states)
        n, T = frames.n, len(frames)
        pairs = np.ascontiguousarray(frames.pairs)
        kcap = K.coreness_cap(n, frames.offsets)
        stress_args = K.stress_arguments(frames)
        have_pos = frames.positions is not None
        pos = np.ascontiguousarray(frames.positions, dtype=np.float64) if have_pos else np.zeros((T, 1, 3))
        outs = K._alloc_outputs(T, n, kcap)

        def run(t0, t1):
            return K.analyze_range(t0, t1, n, pairs, frames.state, frames.offsets, use, pos, have_pos,
                                   frames.box, frames.le_offset, *stress_args, lcc_only, kcap, *outs)

        nt = self._n_threads(T)
        if nt == 1:
            tails = [run(0, T)]
        else:
            from concurrent.futures import ThreadPoolExecutor

            cuts = np.linspace(0, T, nt + 1).astype(int)
            with ThreadPoolExecutor(nt) as ex:
                tails = list(ex.map(run, cuts[:-1], cuts[1:]))
        for clf, clk, cls, err, err_frame, err_edge in tails:
            if err != K.ERR_OK:
                _raise_graph_error(frames, err, err_frame, err_edge)
        (degree, coreness, n_active, zsum, z2sum, n_clusters, lcc_size, extent, perc, kmax, shell,
         core_stress, ncc, lgc, sigma_sum) = outs
        volume = float(np.prod(frames.box))
        return NetworkResult.assemble(
            N=n, volume=volume, strain=frames.strain, shear_rate=_rates(frames),
            degree=degree, coreness=coreness, n_active=n_active, zsum=zsum, z2sum=z2sum,
            n_clusters=n_clusters, lcc_size=lcc_size, lcc_extent=extent, percolating=perc,
            max_coreness=kmax, shell_size=shell, core_stress=core_stress, n_core_clusters=ncc,
            largest_core_cluster=lgc, core_cluster_frame=np.concatenate([x[0] for x in tails]),
            core_cluster_k=np.concatenate([x[1] for x in tails]),
            core_cluster_size=np.concatenate([x[2] for x in tails]),
            sigma_xz=sigma_sum / volume, meta=_meta(self, frames, lcc_only, states),
        )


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
    if registry is None:
        from ..plugins import get_registry

        registry = get_registry()
    cls = registry.get("graph_backend", backend)
    return cls() if isinstance(cls, type) else cls
