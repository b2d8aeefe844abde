"""The measure layer: every result of the network analysis, assembled from the backend's
:class:`~shearnet.analysis.backends.Primitives` (paper §III–IV; docs/analysis.md).

A measure is one function registered with :func:`measure`: the primitives it needs, the
series it returns (name → :class:`~shearnet.analysis.results.Series`) and how it computes
them, for all frames at once. :func:`analyze` asks the backend for the union of the needs of
the measures asked for — nothing else is computed — and calls each measure once. Adding a
measure is this one definition (docs/analysis.md, "Adding a measure")::

    @measure("mean_coreness", needs=("coreness",),
             series={"mean_coreness": Series("mean coreness (1/N) Σ_i k_i")})
    def _mean_coreness(p):
        return {"mean_coreness": p.coreness.mean(axis=1)}
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from . import kernels as K
from .backends import FRAME_PRIMITIVES, GraphBackend, Primitives, as_frames, closure, get_backend
from .frames import FRICTIONAL_STATES, STRESS_PARTS, XZ, Frame, Frames
from .results import SERIES, NetworkResult, Series
from .rigidity.cores import frame_constraint_coreness
from .rigidity.frame import RigidityOptions, frames_rigidity


@dataclass(frozen=True)
class Measure:
    """One registered measure (see :func:`measure`)."""

    name: str
    needs: frozenset[str]
    series: dict[str, Series]
    compute: Callable[[Primitives], dict[str, np.ndarray]]
    default: bool = True


#: every registered measure, in registration order (name -> :class:`Measure`)
MEASURES: dict[str, Measure] = {}


def measure(name: str, *, needs=(), series: dict[str, Series], default: bool = True):
    """Register ``fn(primitives) -> {series name: array}`` as the measure ``name``.

    ``needs``: primitives (``degree``, ``components``, ``coreness``, ``core_clusters``,
    ``geometry``, ``stress``, ``rigidity``, ``rigid_clusters``); ``series``: what it returns, each declared once; ``default``:
    part of the full analysis (``shearnet analyze``, :class:`NetworkAnalysis`) — an expensive
    measure can be opt-in (``analyze(frames, measures=[...])``).
    """
    def register(fn):
        if name in MEASURES:
            raise ConfigError(f"measure {name!r} is registered twice")
        taken = set(series) & set(SERIES)
        if taken:
            raise ConfigError(f"measure {name!r}: series {sorted(taken)} already belong to another measure")
        closure(needs)  # unknown primitives fail here, at import
        MEASURES[name] = Measure(name, frozenset(needs), dict(series), fn, default)
        SERIES.update(series)
        return fn

    return register


def default_measures() -> list[str]:
    return [m.name for m in MEASURES.values() if m.default]


def missing_measures(path, names) -> tuple[list[str], str] | None:
    """``(the measures of names with a series the file's /analysis group lacks, the group's
    coreness scope)``, None when the file has no such group: what ``shearnet analyze --add``
    and ``shearnet sweep --reanalyse missing`` compute (the file is closed on return)."""
    import h5py

    with h5py.File(path, "r") as f:
        g = f.get("analysis")
        if g is None:
            return None
        have = set(g)
        return [m for m in names if not set(MEASURES[m].series) <= have], str(g.attrs.get("coreness_scope", "lcc"))


def analyze(frames: Frame | Frames, backend: str | GraphBackend = "numba", measures=None, *,
            coreness_scope: str = "lcc", frictional_states=FRICTIONAL_STATES,
            rigidity: RigidityOptions | None = None) -> NetworkResult:
    """The measures ``measures`` (names; default: every default measure) of ``frames``.

    ``coreness_scope``: "lcc" (coreness within the largest component, paper §IV) or
    "network"; ``rigidity``: how the opt-in rigidity measures (:data:`RIGIDITY_MEASURES`)
    are computed (default :class:`~shearnet.analysis.rigidity.frame.RigidityOptions`: every
    contact constrains). The result always holds ``strain`` and ``shear_rate``.
    """
    if coreness_scope not in ("lcc", "network"):
        raise ConfigError(f"coreness_scope must be 'lcc' (paper §IV) or 'network', got {coreness_scope!r}")
    frames = as_frames(frames)
    names = ["frame"] + [m for m in (default_measures() if measures is None else measures) if m != "frame"]
    unknown = [m for m in names if m not in MEASURES]
    if unknown:
        raise ConfigError(f"unknown measure(s) {unknown}; available: {', '.join(MEASURES)}")
    ms = [MEASURES[m] for m in dict.fromkeys(names)]
    needs = closure(set().union(*(m.needs for m in ms)) - {"degree", "stress"})
    be = get_backend(backend)
    rigidity = rigidity or RigidityOptions()
    p = be.primitives(frames, needs - set(FRAME_PRIMITIVES), lcc_only=coreness_scope == "lcc",
                      states=frictional_states)
    p.rigidity_options = rigidity
    if "rigidity" in needs:  # the rigid clusters only when a measure asks for them
        p.rigidity = frames_rigidity(frames, rigidity, clusters="rigid_clusters" in needs)
    data: dict[str, np.ndarray] = {}
    for m in ms:
        data.update(m.compute(p))
    meta: dict[str, Any] = {"backend": be.name, "source": frames.source, "coreness_scope": coreness_scope,
                            "frictional_states": np.asarray(sorted(frictional_states), dtype=np.int64),
                            "box": frames.box, "measures": ",".join(m.name for m in ms)}
    if any(m.name in RIGIDITY_MEASURES for m in ms):
        meta.update(rigidity_states=np.asarray(rigidity.states, np.int64), rigidity_rolling=rigidity.rolling,
                    rigidity_dim=rigidity.dimension(frames[0], frames.attrs) if len(frames) else 3,
                    rigidity_lever=rigidity.lever, rigidity_samples=rigidity.samples, rigidity_seed=rigidity.seed)
    return NetworkResult(frames.n, float(np.prod(frames.box)), data, meta)


# ---------------------------------------------------------------------------------------
# the built-in measures (paper §III–IV)
# ---------------------------------------------------------------------------------------
@measure("frame", series={"strain": Series("strain of the frame"),
                          "shear_rate": Series("shear rate of the frame (NaN if unknown)")})
def _frame(p):
    fr = p.frames
    rate = np.full(p.T, np.nan) if fr.shear_rate is None else np.asarray(fr.shear_rate, float)
    return {"strain": fr.strain.copy(), "shear_rate": rate}


@measure("degree", needs=("degree",), series={
    "degree": Series("T x N: Z_i", compact=True),
    "n": Series("fraction of particles with Z_i > 0"),
    "Z": Series("mean frictional degree (1/N) sum Z_i"),
    "Z2": Series("mean squared degree (1/N) sum Z_i^2"),
    "Z_net": Series("Z / n (0 when n = 0)")})
def _degree(p):
    """Paper §III A: n, Z = (1/N) Σ Z_i, ⟨Z_i²⟩ and Z_net = Z/n (0 for an empty network)."""
    return {"degree": p.degree, "n": p.n_active / p.N, "Z": p.zsum / p.N, "Z2": p.z2sum / p.N,
            "Z_net": np.divide(p.zsum, p.n_active, out=np.zeros(p.T), where=p.n_active > 0)}


@measure("molloy_reed", needs=("degree",), series={
    "molloy_reed": Series("paper's printed form 1 + <Z_i^2>/(2Z - <Z_i^2>)"),
    "molloy_reed_standard": Series("mean cluster size form 1 + Z^2/(2Z - <Z_i^2>)")})
def _molloy_reed(p):
    """Paper §III B: s = 1 + ⟨Z_i²⟩/(2Z − ⟨Z_i²⟩) as printed (2 for an empty network) and the
    standard mean cluster size 1 + Z²/(2Z − ⟨Z_i²⟩) (1 for an empty network)."""
    Z, Z2 = p.zsum / p.N, p.z2sum / p.N
    return {"molloy_reed": _mr(Z2, 2 * Z - Z2, empty=2.0),
            "molloy_reed_standard": _mr(Z ** 2, 2 * Z - Z2, empty=1.0)}


def _mr(num, den, empty):
    out = np.full(num.shape, np.inf)
    ok = den != 0
    out[ok] = 1.0 + num[ok] / den[ok]
    out[(num == 0) & (den == 0)] = empty
    return out


@measure("largest_cluster", needs=("components",), series={
    "n_clusters": Series("number of connected components of the network (>= 2 particles)"),
    "lcc_size": Series("particles in the largest connected component"),
    "lcc_fraction": Series("f = lcc_size / N"),
    "lcc_fraction_net": Series("f_net = (N/n) f = lcc_size / (n N)")})
def _largest_cluster(p):
    """Paper §III B: the largest connected component, f = size/N and f_net = (N/n) f."""
    return {"n_clusters": p.n_clusters, "lcc_size": p.lcc_size, "lcc_fraction": p.lcc_size / p.N,
            "lcc_fraction_net": np.divide(p.lcc_size, p.n_active, out=np.zeros(p.T), where=p.n_active > 0)}


@measure("lcc_geometry", needs=("geometry",), series={
    "lcc_extent": Series("T x 3: LCC extent in x, y, z as a fraction of the box side"),
    "percolating": Series("T x 3: LCC connects to its own periodic image along x, y, z")})
def _lcc_geometry(p):
    """Paper §III B, Fig. 8: extent and percolation through the Lees–Edwards images."""
    return {"lcc_extent": p.extent, "percolating": p.percolating}


@measure("kcore", needs=("coreness",), series={
    "coreness": Series("T x N: coreness within the LCC (0 outside it)", compact=True),
    "max_coreness": Series("largest coreness of the frame"),
    "shell_size": Series("T x (kmax+1): N_k, particles with coreness exactly k", axis="k"),
    "f_k": Series("T x (kmax+1): N_k / N", axis="k")})
def _kcore(p):
    """Paper §IV: coreness, k_max, N_k and f_k = N_k / N."""
    return {"coreness": p.coreness, "max_coreness": p.coreness.max(axis=1, initial=0).astype(np.int64),
            "shell_size": p.shell_size, "f_k": p.shell_size / p.N}


@measure("kcore_network", needs=("network_coreness",), series={
    "shell_size_network": Series("T x (kmax+1): particles with whole-network coreness exactly k (k = 0: Z_i = 0)",
                                 axis="k"),
    "f_k_network": Series("T x (kmax+1): shell_size_network / N", axis="k")})
def _kcore_network(p):
    """The other reading of §IV's shells: coreness in the whole network, every component's
    k-cores counted (f_k with the LCC scope leaves out the cores of the smaller clusters and
    counts their particles in f_0); f_0 = 1 − n."""
    c = p.network_coreness
    size = K.shell_counts(c, int(c.max()) + 1 if c.size else 1)
    return {"shell_size_network": size, "f_k_network": size / p.N}


@measure("core_clusters", needs=("core_clusters",), series={
    "n_core_clusters": Series("T x (kmax+1): connected components of the k-core of the LCC", axis="k"),
    "largest_core_cluster": Series("T x (kmax+1): particles in the largest of them", axis="k"),
    "core_cluster_frame": Series("C: frame of each k-core cluster", axis="record", frame_index=True),
    "core_cluster_k": Series("C: k of each k-core cluster", axis="record"),
    "core_cluster_size": Series("C: particles in each k-core cluster (per frame and k, in order of "
                                "smallest particle)", axis="record")})
def _core_clusters(p):
    """Paper §IV: the connected components of every k-core of the scope."""
    frame, k, size = p.core_clusters
    count, largest = K.cluster_table(frame, k, size, p.T, p.K)
    return {"n_core_clusters": count, "largest_core_cluster": largest, "core_cluster_frame": frame,
            "core_cluster_k": k, "core_cluster_size": size}


@measure("core_stress", needs=("coreness", "stress"), series={
    "core_stress": Series("T x (kmax+1): (1/f_k) sum_{coreness k} sigma_i^xz, total stresslet; k = 0: the "
                          "particles without frictional contact, f_0 = 1 - n (NaN if the group is empty)",
                          axis="k", fill=np.nan),
    "core_stress_hydro": Series("same for the hydrodynamic part", axis="k", fill=np.nan),
    "core_stress_contact": Series("same for the contact part", axis="k", fill=np.nan),
    "sigma_xz": Series("sum_i sigma_i^xz / V from the per-particle total stresslets (NaN if absent)")})
def _core_stress(p):
    """Paper eq. (2), §IV A: σ̄^k = (1/f_k) Σ_{i: coreness k} σ_i^xz, per stress part (a missing
    total is hydro + contact); k = 0 are the particles "with purely hydrodynamic interactions"
    (Z_i = 0, f_0 = N_0/N = 1 − n), not the frictional particles outside the LCC (in no group
    with the LCC scope); NaN where the group is empty or the part is absent."""
    Kc = p.K
    count = p.shell_size.copy()
    count[:, 0] = p.N - p.n_active
    sums = {}
    for part in STRESS_PARTS:
        if part in p.frames.stress:
            s = p.frames.stress[part]
            sums[part] = p.map_frames(lambda t0, t1: K.core_group_sums(p.coreness[t0:t1], p.degree[t0:t1],
                                                                       s[t0:t1], XZ, Kc))
    if "total" not in sums and "hydro" in sums and "contact" in sums:
        sums["total"] = sums["hydro"] + sums["contact"]
    out = {}
    for part in STRESS_PARTS:
        cs = np.full((p.T, Kc), np.nan)
        if part in sums:
            np.divide(sums[part] * p.N, count, out=cs, where=count > 0)
        out["core_stress" if part == "total" else f"core_stress_{part}"] = cs
    # σ_xz over every particle (the groups leave out frictional particles outside the LCC)
    st = p.frames.stress
    parts = ["total"] if "total" in st else ["hydro", "contact"] if "total" in sums else []
    tot = sum((st[q][:, :, XZ].sum(axis=1) for q in parts), np.zeros(p.T)) if parts else np.full(p.T, np.nan)
    out["sigma_xz"] = tot / float(np.prod(p.frames.box))
    return out


# ---------------------------------------------------------------------------------------
# rigidity (issue 15, docs/rigidity.md): opt-in, each dearer than the whole k-core analysis
# ---------------------------------------------------------------------------------------
#: the rigidity measures, not part of the default analysis (``analyze(..., measures=...)``,
#: ``shearnet analyze --rigidity``, ``[analysis] rigidity = true``)
RIGIDITY_MEASURES = ("rigidity", "rigid_clusters", "rigid_core", "constraint_cores")


def _per_frame(p, name, dtype):
    """The field ``name`` of every frame's :class:`~shearnet.analysis.rigidity.FrameRigidity`, stacked."""
    return np.array([getattr(r, name) for r in p.rigidity], dtype)


@measure("rigidity", needs=("rigidity",), default=False, series={
    "n_constraints": Series("rows of the rigidity matrix: 1 per counted frictionless or sliding contact, "
                            "3 (2D: 2) per sticking one"),
    "rigidity_rank": Series("rank of the rigidity matrix"),
    "floppy_modes": Series("nullity of the rigidity matrix - global translations (3 in 3D, 2 in 2D)"),
    "redundant": Series("redundant constraints: rows - rank"),
    "rank_margin": Series("smallest accepted pivot / largest dropped column norm of the rank decisions")})
def _rigidity(p):
    """docs/rigidity.md: floppy modes = d N − rank − (3 or 2), redundant = rows − rank."""
    return {"n_constraints": _per_frame(p, "n_rows", np.int64), "rigidity_rank": _per_frame(p, "rank", np.int64),
            "floppy_modes": _per_frame(p, "floppy_modes", np.int64), "redundant": _per_frame(p, "redundant", np.int64),
            "rank_margin": _per_frame(p, "rank_margin", float)}


@measure("rigid_clusters", needs=("rigid_clusters",), default=False, series={
    "rigid_cluster": Series("T x N: rigid cluster label (canonical, by smallest particle), -1 outside", compact=True),
    "n_rigid_clusters": Series("rigid clusters of >= 2 particles"),
    "largest_rigid_size": Series("particles in the largest rigid cluster"),
    "largest_rigid_fraction": Series("largest_rigid_size / N"),
    "rigid_extent": Series("T x 3: extent of the largest rigid cluster (fraction of the box side)"),
    "rigid_percolating": Series("T x 3: the largest rigid cluster connects to its own image along x, y, z"),
    "cluster_margin": Series("smallest non-rigid deviation / largest rigid deviation of the cluster test"),
    "rigid_cluster_frame": Series("C: frame of each rigid cluster", axis="record", frame_index=True),
    "rigid_cluster_size": Series("C: particles in each rigid cluster (per frame, by smallest particle)",
                                 axis="record"),
    "contact_cluster_frame": Series("K: frame of each connected component (>= 2 particles) of the contacts "
                                    "counted by the rigidity matrix", axis="record", frame_index=True),
    "contact_cluster_size": Series("K: its size", axis="record")})
def _rigid_clusters(p):
    """docs/rigidity.md: maximal sets of ≥ 2 particles moving as one rigid body in every
    null motion; the largest one's extent and percolation by the LCC rules (docs/analysis.md)."""
    sizes = [r.cluster_sizes for r in p.rigidity]
    csz = []
    for r in p.rigidity:
        c = np.bincount(r.contact_clusters)
        csz.append(c[c >= 2])
    return {"rigid_cluster": _per_frame(p, "rigid_cluster", np.int64),
            "n_rigid_clusters": _per_frame(p, "n_rigid_clusters", np.int64),
            "largest_rigid_size": _per_frame(p, "largest_rigid_size", np.int64),
            "largest_rigid_fraction": _per_frame(p, "largest_rigid_fraction", float),
            "rigid_extent": _per_frame(p, "rigid_extent", float),
            "rigid_percolating": _per_frame(p, "rigid_percolating", np.bool_),
            "cluster_margin": _per_frame(p, "cluster_margin", float),
            **_records("rigid_cluster", sizes), **_records("contact_cluster", csz)}


@measure("rigid_core", needs=("rigid_clusters", "coreness", "stress"), default=False, series={
    "rigid_stress": Series("(N / N_R) sum over the largest rigid cluster of sigma_i^xz, total stresslet: "
                           "the rigid cluster's sigma-bar, as core_stress for a k-core (NaN without one)"),
    "rigid_in_3core": Series("fraction of the largest rigid cluster's particles with coreness >= 3 "
                             "(NaN without a rigid cluster)"),
    "core3_in_rigid": Series("fraction of the 3-core's particles in some rigid cluster (NaN without a 3-core)")})
def _rigid_core(p):
    """docs/rigidity.md "the 3-core and the rigid cluster": is the 3-core (paper §IV) the rigid
    cluster, and is the rigid cluster's stress σ̄^R = (N/N_R) Σ_{i∈R} σ_i^xz (paper eq. (2) with
    the largest rigid cluster R for the k-core) that of the 3-core? Ties for the largest
    cluster go to the smallest label."""
    out = {k: np.full(p.T, np.nan) for k in ("rigid_stress", "rigid_in_3core", "core3_in_rigid")}
    sxz = p.frames.stress_xz()[0][0]  # total xz stresslets (hydro + contact if no total; NaN if absent)
    for t, r in enumerate(p.rigidity):
        lab = r.rigid_cluster
        core3 = p.coreness[t] >= 3
        if core3.any():
            out["core3_in_rigid"][t] = np.mean(lab[core3] >= 0)
        if not (lab >= 0).any():
            continue
        big = lab == np.argmax(np.bincount(lab[lab >= 0]))
        out["rigid_in_3core"][t] = np.mean(core3[big])
        out["rigid_stress"][t] = p.N / big.sum() * sxz[t][big].sum()
    return out


def _records(prefix, sizes):
    return {f"{prefix}_frame": np.repeat(np.arange(len(sizes)), [len(s) for s in sizes]).astype(np.int64),
            f"{prefix}_size": np.concatenate(sizes).astype(np.int64) if sizes else np.zeros(0, np.int64)}


@measure("constraint_cores", default=False, series={
    "constraint_coreness": Series("T x N: constraint-counting coreness (degree = constraints of the contacts "
                                  "the rigidity matrix counts: sticking 3 in 3D / 2 in 2D, else 1)", compact=True),
    "max_constraint_coreness": Series("largest constraint coreness of the frame"),
    "constraint_core_size": Series("T x (cmax+1): particles in the constraint k-core (constraint coreness >= k)",
                                   axis="k")})
def _constraint_cores(p):
    """docs/rigidity.md: the core decomposition with c_i = Σ_e w_e, exact peeling (no rank needed)."""
    fr = p.frames
    cc = np.zeros((p.T, p.N), np.int64)
    for t in range(p.T):
        cc[t] = frame_constraint_coreness(fr[t], p.rigidity_options, fr.attrs)
    cmax = cc.max(axis=1, initial=0)
    width = int(cmax.max(initial=0)) + 1
    shell = np.stack([np.bincount(c, minlength=width) for c in cc]) if p.T else np.zeros((0, width), np.int64)
    return {"constraint_coreness": cc, "max_constraint_coreness": cmax.astype(np.int64),
            "constraint_core_size": np.cumsum(shell[:, ::-1], axis=1)[:, ::-1].astype(np.int64)}
