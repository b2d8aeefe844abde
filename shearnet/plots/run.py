"""One figure sheet for one run: ``shearnet plot RUN.h5`` / :func:`plot_run`.

Panels against strain: η_r, the flow history (imposed γ̇ or σ and the response), ⟨Z⟩, n and
f_k; P(Z_i) over the averaging window; when the run file holds the rigidity measures
(``shearnet analyze --rigidity``, ``[analysis] rigidity = true``) a row with the largest rigid
cluster beside the 3-core and the LCC, their overlap, and the floppy modes and redundant
constraints per particle (docs/rigidity.md); for oscillatory runs (a ``/oscillatory`` group) the
elastic and viscous Lissajous curves of the last cycles and G′, G″ per cycle. The run file is
read with :func:`shearnet.sweep.averages.load_point` (its ``/analysis``, or the network
analysis computed on the spot), so finished, interrupted and live runs alike.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from ..analysis.rigidity.lifetimes import e_folding_interval, membership_lifetimes  # noqa: E402
from ..analysis.rigidity.run import core_overlap, memberships  # noqa: E402
from ..analysis.run import RunStatistics, averaging_start  # noqa: E402
from ..errors import InputFileError  # noqa: E402
from ..io.hdf5 import open_run  # noqa: E402
from ..sweep.averages import XZ, load_point  # noqa: E402
from .figures import K_COLORS, STYLE, tidy_log_axes  # noqa: E402

#: cycles drawn in the Lissajous panels (the last ones: the steady response)
LISSAJOUS_CYCLES = 3


def _cycle_bounds(rate: np.ndarray) -> list[tuple[int, int]]:
    """Sample ranges of full cycles: from one maximum of γ (γ̇ turning from + to −) to the next."""
    s = np.sign(rate)
    turns = np.nonzero((s[:-1] > 0) & (s[1:] <= 0))[0] + 1
    return [(int(a), int(b) + 1) for a, b in zip(turns[:-1], turns[1:])]


def lissajous(time: np.ndarray, rate: np.ndarray, stress: np.ndarray, cycles: int = LISSAJOUS_CYCLES) -> list[dict]:
    """Normalised Lissajous curves of the last ``cycles`` full cycles.

    γ(t) = ∫ γ̇ dt (trapezoid), then γ/γ₀, γ̇/γ̇₀ and σ/σ₀ about the mid-range of the cycle, with
    γ₀, γ̇₀, σ₀ its half peak-to-peak amplitudes (so no time unit enters). For σ = σ₀ sin(ωt + δ) and γ = γ₀ sin ωt
    the elastic loop (σ/σ₀ against γ/γ₀) encloses the area π sin δ (π for a viscous response,
    0 for an elastic one): the energy dissipated per cycle, π γ₀ σ₀ sin δ, in reduced units.
    """
    gamma = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(time))])
    out = []
    for a, b in _cycle_bounds(rate)[-cycles:]:
        out.append({"gamma": _unit(gamma[a:b]), "rate": _unit(rate[a:b]), "stress": _unit(stress[a:b]),
                    "samples": (a, b)})
    return out


def _unit(x: np.ndarray) -> np.ndarray:
    """x about its mid-range, divided by its half peak-to-peak amplitude."""
    half = 0.5 * (x.max() - x.min())
    return (x - 0.5 * (x.max() + x.min())) / (half if half > 0 else 1.0)


def loop_area(x: np.ndarray, y: np.ndarray) -> float:
    """|Area| enclosed by the closed polygon (x, y) (shoelace)."""
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def run_sheet_data(path: str | Path, discard: float | None = None) -> dict[str, Any]:
    """The numbers of the sheet (tests check these, not pixels). A run without frames
    (``[output] frames = false``) has its rheology panels only (``d["net_strain"]`` is None)."""
    path = Path(path)
    with open_run(path, live=True) as rd:
        rh, cfg, attrs, n_frames, clean = rd.rheology(), rd.config, rd.attrs, rd.n_frames, not rd.interrupted
        osc = None
        if "oscillatory" in rd.file:
            osc = {k: ds[()] for k, ds in rd.file["oscillatory"].items() if hasattr(ds, "shape")}
    if len(rh["strain"]) == 0:
        raise InputFileError(f"{path}: no samples yet (nothing flushed to /rheology)")
    flow = cfg.get("flow", {})
    d: dict[str, Any] = {
        "path": path, "N": int(attrs["N"]), "phi": float(attrs["phi"]), "seed": cfg.get("system", {}).get("seed"),
        "control": flow.get("control", "rate"), "unit": flow.get("unit", ""),
        "protocol": flow.get("protocol", "steady"),
        "shear_rate": np.asarray(rh["shear_rate"], float), "time": np.asarray(rh["time"], float),
        "oscillatory": osc, "net_strain": None, "rigidity": None,
    }
    if n_frames:
        pd = load_point(path) if discard is None else load_point(path, discard)
        st = RunStatistics(discard_strain=pd.discard).compute(pd.net)
        d.update(complete=pd.complete, discard=pd.discard, strain=pd.strain, viscosity=pd.viscosity, stress=pd.stress,
                 frames_averaged=int(pd.fsel.sum()), net_strain=pd.net.strain, Z=pd.net.Z, n=pd.net.n, f_k=pd.net.f_k,
                 degree_distribution=st.degree_distribution, mean={"Z": st.mean["Z"], "n": st.mean["n"]})
        d["rigidity"] = rigidity_sheet_data(pd.net, window=pd.fsel)
    else:
        strain = np.asarray(rh["strain"], float)
        d.update(complete=clean, discard=averaging_start(float(strain.max()), discard), strain=strain, viscosity=np.asarray(rh["viscosity"], float),
                 stress=np.asarray(rh["stress"], float)[:, XZ], frames_averaged=0, mean={})
    sel = d["strain"] >= d["discard"] - 1e-12
    d["mean"]["viscosity"] = float(np.mean(d["viscosity"][sel])) if sel.any() else math.nan
    if osc is not None:
        d["lissajous"] = lissajous(d["time"], d["shear_rate"], d["stress"])
    return d


def rigidity_sheet_data(net, k: int = 3, window: np.ndarray | None = None) -> dict[str, Any] | None:
    """The rigidity rows' numbers from the run's network result, ``None`` without the
    rigidity measures (the largest rigid cluster is what the rows are about). Over the frames of
    ``window`` (the averaging window; default all): ``membership`` — per structure of
    :func:`~shearnet.analysis.rigidity.run.memberships` the autocorrelation of membership against
    the strain lag (to half the window), the lag where it falls to 1/e with its interval
    (``efold``, :func:`~shearnet.analysis.rigidity.lifetimes.e_folding_interval`) and the
    lifetimes of the membership runs inside it
    (:mod:`~shearnet.analysis.rigidity.lifetimes`) — and ``cluster_sizes``: the sizes of the
    rigid clusters and of the contact components (≥ 2 particles) of those frames."""
    if "largest_rigid_fraction" not in net.data:
        return None
    cf = net.core_fraction
    out: dict[str, Any] = {"rigid": net.largest_rigid_fraction, "lcc": net.lcc_fraction, "k": k,
                           "core": cf[:, k] if cf.shape[1] > k else np.zeros(net.T)}
    if "rigid_cluster" in net.data and "coreness" in net.data:
        out.update(core_overlap(net, k))
    for key in ("floppy_modes", "redundant"):
        if key in net.data:
            out[key] = net.series(key) / net.N
    f = np.ones(net.T, bool) if window is None else np.asarray(window, bool)
    g = np.asarray(net.strain, float)[f]
    out["membership"] = {}
    if len(g) >= 2:
        for name, m in memberships(net, k).items():
            lt = membership_lifetimes(m[f], g, max_lag=max(1, len(g) // 2))
            out["membership"][name] = {"lag_strain": lt.lag_strain, "autocorrelation": lt.autocorrelation,
                                       "efold": e_folding_interval([(m[f], g)]),
                                       "lifetimes": lt.durations[~lt.censored]}
    frames = np.flatnonzero(f)
    out["cluster_sizes"] = {what: np.asarray(net.data[f"{what}_cluster_size"])[
        np.isin(np.asarray(net.data[f"{what}_cluster_frame"]), frames)]
        for what in ("rigid", "contact") if f"{what}_cluster_size" in net.data}
    return out


def _no_frames(ax, what: str) -> None:
    ax.cla()  # whatever the panel drew without data (window shading, log scale)
    ax.text(0.5, 0.5, f"{what}:\nno frames in this run\n([output] frames = false)", ha="center", va="center",
            transform=ax.transAxes, color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


def _window(ax, d) -> None:
    ax.axvspan(d["discard"], max(float(d["strain"].max()) if len(d["strain"]) else d["discard"], d["discard"]),
               color="0.85", alpha=0.5, lw=0, zorder=0)


def draw_run_sheet(d: dict[str, Any]):
    """The figure of :func:`run_sheet_data`'s numbers."""
    osc = d["oscillatory"] is not None
    rig = d["rigidity"]
    rows = 2 + osc + 2 * (rig is not None)
    fig, axes = plt.subplots(rows, 3, figsize=(11.0, 3.1 * rows))
    unit = d["unit"]
    rate_lbl = rf"$\dot\gamma$ [$F_{{{unit.upper()}}}/(6\pi\eta_0 a^2)$]"
    stress_lbl = rf"$\sigma_{{xz}}$ [$F_{{{unit.upper()}}}/(6\pi a^2)$]"
    # under oscillatory shear the run clock (the x of every time series) counts cycles
    strain_lbl = "cycles" if osc else r"strain $\gamma$"
    win = f"averaging window γ ≥ {d['discard']:.3g} (shaded)"

    ax = axes[0, 0]
    _window(ax, d)
    ax.plot(d["strain"], d["viscosity"], "-", color="black", lw=0.9, label=r"$\eta_r(\gamma)$")
    if math.isfinite(d["mean"]["viscosity"]):
        ax.axhline(d["mean"]["viscosity"], color="tab:red", ls="--", lw=1,
                   label=rf"mean {d['mean']['viscosity']:.3g} over the window")
    pos = d["viscosity"][d["viscosity"] > 0]
    if len(pos) and pos.max() / pos.min() > 10:
        ax.set_yscale("log")
    ax.set_xlabel(strain_lbl)
    ax.set_ylabel(r"$\eta_r$ (relative viscosity)")
    ax.legend(loc="best")

    ax = axes[0, 1]
    imposed = "stress" if d["control"] == "stress" else "rate"
    ax.plot(d["strain"], d["shear_rate"], "-", color="tab:blue", lw=0.9,
            label=r"$\dot\gamma$" + (" (imposed)" if imposed == "rate" else " (response)"))
    ax.set_xlabel(strain_lbl)
    ax.set_ylabel(rate_lbl, color="tab:blue")
    ax2 = ax.twinx()
    ax2.plot(d["strain"], d["stress"], "-", color="tab:orange", lw=0.9,
             label=r"$\sigma_{xz}$" + (" (imposed)" if imposed == "stress" else " (response)"))
    ax2.set_ylabel(stress_lbl, color="tab:orange")
    ax2.grid(False)
    for a, y in ((ax, d["shear_rate"]), (ax2, d["stress"])):  # zero on the scale: a constant reads as one
        if len(y) and np.all(np.isfinite(y)):
            a.set_ylim(min(0.0, 1.1 * float(y.min())), max(0.0, 1.1 * float(y.max())) or 1.0)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="best")
    ax.set_title(f"flow history ({d['protocol']}, {imposed} control)")

    frames = d["net_strain"] is not None
    ax = axes[0, 2]
    P = d["degree_distribution"] if frames else np.zeros(0)
    z = np.arange(len(P))
    ax.semilogy(z, np.where(P > 0, P, np.nan), "o-", color="black")
    ax.set_xlim(-0.5, max(len(P) - 0.5, 1.5))
    ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax.set_xlabel(r"$Z_i$ (frictional contacts of a particle)")
    ax.set_ylabel(r"$P(Z_i)$")
    ax.set_title(f"over the window ({d['frames_averaged']} frames)")

    for ax, key, lbl in ((axes[1, 0], "Z", r"$Z$ (frictional contacts / particle)"),
                         (axes[1, 1], "n", r"$n$ (fraction in the network)"))[: 2 if frames else 0]:
        _window(ax, d)
        ax.plot(d["net_strain"], d[key], "-", color="black", lw=0.9, label="per frame")
        ax.axhline(d["mean"][key], color="tab:red", ls="--", lw=1, label=f"mean {d['mean'][key]:.3g} over the window")
        ax.set_xlabel(strain_lbl)
        ax.set_ylabel(lbl)
        ax.legend(loc="best")

    ax = axes[1, 2]
    _window(ax, d)
    fk = d["f_k"] if frames else np.zeros((0, 0))
    for k in range(fk.shape[1]):
        ax.plot(d["net_strain"], fk[:, k], "-", lw=0.9, color=K_COLORS.get(k, f"C{k}"),
                label=f"k = {k}" + (" (outside the LCC)" if k == 0 else ""))
    ax.set_xlabel(strain_lbl)
    ax.set_ylabel(r"$f_k$ (fraction with coreness k)")
    ax.set_ylim(-0.02, 1.02)
    if fk.shape[1]:
        ax.legend(loc="best", ncol=2)

    if osc:
        cmap = plt.get_cmap("viridis")
        loops = d["lissajous"]
        for j, (key, xl) in enumerate((("gamma", r"$\gamma/\gamma_0$"), ("rate", r"$\dot\gamma/\dot\gamma_0$"))):
            ax = axes[2, j]
            for i, c in enumerate(loops):
                ax.plot(c[key], c["stress"], "-", color=cmap(i / max(len(loops) - 1, 1)),
                        label=f"cycle ending at γ = {d['strain'][c['samples'][1] - 1]:.3g}")
            ax.set_xlabel(xl)
            ax.set_ylabel(r"$\sigma/\sigma_0$")
            ax.set_title("elastic Lissajous" if key == "gamma" else "viscous Lissajous")
            ax.set_aspect("equal", adjustable="datalim")
            if loops:
                ax.legend(loc="upper left", fontsize=7)
        ax = axes[2, 2]
        o = d["oscillatory"]
        cyc = o.get("cycle", np.arange(len(o.get("storage_modulus", []))))
        for key, lbl, col in (("storage_modulus", r"$G'$", "tab:blue"), ("loss_modulus", r"$G''$", "tab:red")):
            if key in o:
                ax.plot(cyc, o[key], "o-", color=col, label=lbl)
        ax.set_xlabel("cycle")
        ax.set_ylabel(r"moduli [$F_{%s}/(6\pi a^2)$]" % unit.upper())
        ax.legend(loc="best")

    if rig is not None:
        _draw_rigidity(axes[2 + osc], d, rig, strain_lbl)
        _draw_membership(axes[3 + osc], rig)

    if not frames:
        for a, what in ((axes[0, 2], "P(Z_i)"), (axes[1, 0], "Z"), (axes[1, 1], "n"), (axes[1, 2], "f_k")):
            _no_frames(a, what)
    seed = f", seed {d['seed']}" if d["seed"] is not None else ""
    state = "" if d["complete"] else " — INCOMPLETE (running or interrupted)"
    fig.suptitle(f"{d['path'].name}: N = {d['N']}, φ = {d['phi']:g}{seed}, strain 0–{float(d['strain'].max()):.3g}, "
                 f"{win}{state}", fontsize=9, color="black" if d["complete"] else "tab:red")
    tidy_log_axes(fig)
    return fig


def _draw_rigidity(axes, d, rig, strain_lbl) -> None:
    """The rigidity row: largest rigid cluster, k-core and LCC fractions; overlap; floppy modes."""
    g, k = d["net_strain"], rig["k"]
    ax = axes[0]
    _window(ax, d)
    ax.plot(g, rig["rigid"], "-", color="black", lw=1.1, label="largest rigid cluster")
    ax.plot(g, rig["core"], "--", color=K_COLORS[3], lw=1.0, label=f"{k}-core (of the LCC)")
    ax.plot(g, rig["lcc"], ":", color=K_COLORS[1], lw=1.0, label="LCC")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(strain_lbl)
    ax.set_ylabel("fraction of the N particles")
    ax.set_title("rigidity (docs/rigidity.md)")
    ax.legend(loc="best")
    ax = axes[1]
    if "core_in_rigid" in rig:
        _window(ax, d)
        ax.plot(g, rig["core_in_rigid"], "o-", color=K_COLORS[3], ms=2.5, lw=0.9,
                label=f"{k}-core inside the rigid cluster")
        ax.plot(g, rig["rigid_in_core"], "s--", color="black", ms=2.5, lw=0.9,
                label=f"rigid cluster inside the {k}-core")
        ax.set_ylim(-0.02, 1.05)
        ax.set_xlim(axes[0].get_xlim())  # the same strain axis when the first frames have no structure
        ax.set_xlabel(strain_lbl)
        ax.set_ylabel("overlap fraction (gaps: structure absent)")
        ax.legend(loc="best")
    else:
        ax.set_axis_off()
    ax = axes[2]
    if "floppy_modes" in rig:
        _window(ax, d)
        ax.plot(g, rig["floppy_modes"], "-", color="tab:blue", lw=0.9, label="floppy modes / N")
        ax.plot(g, rig["redundant"], "-", color="tab:orange", lw=0.9, label="redundant constraints / N")
        ax.set_xlabel(strain_lbl)
        ax.set_ylabel("per particle")
        ax.legend(loc="best")
    else:
        ax.set_axis_off()


#: the membership row's structures: label and colour
_MEMBERS = {"lcc": ("LCC", K_COLORS[1]), "core3": ("3-core", K_COLORS[3]), "rigid": ("largest rigid cluster", "black")}


def _draw_membership(axes, rig) -> None:
    """How long structures live, over the averaging window (issue 15 item 4): autocorrelation
    of membership against the strain lag, the lifetimes of the membership runs, cluster sizes."""
    mem = rig["membership"]
    ax = axes[0]
    for name, (label, c) in _MEMBERS.items():
        if name in mem and np.isfinite(mem[name]["autocorrelation"]).any():
            ax.plot(mem[name]["lag_strain"], mem[name]["autocorrelation"], "-", color=c, lw=1.0,
                    label=f"{label} (1/e at {mem[name]['efold'].value:.2g} [{mem[name]['efold'].lo:.2g}, {mem[name]['efold'].hi:.2g}])")
    ax.axhline(math.exp(-1), color="0.5", ls=":", lw=0.8)
    ax.set_ylim(-0.2, 1.02)
    ax.set_xlabel("strain lag Δγ")
    ax.set_ylabel("autocorrelation of membership C(Δγ)")
    ax.set_title("membership over the averaging window")
    ax = axes[1]
    for name, (label, c) in _MEMBERS.items():
        x = mem.get(name, {}).get("lifetimes", np.zeros(0))
        if len(x):
            ax.hist(x, bins=np.linspace(0, x.max() * 1.001, 25), density=True, histtype="step", color=c,
                    label=f"{label} ({len(x)} runs, mean {x.mean():.2g})")
    ax.set_xlabel("membership lifetime (strain; runs inside the window)")
    ax.set_ylabel("density")
    ax = axes[2]
    for what, c in (("contact", "tab:blue"), ("rigid", "black")):
        sz = rig["cluster_sizes"].get(what, np.zeros(0))
        if len(sz):
            s, n = np.unique(sz, return_counts=True)
            ax.plot(s, n / n.sum(), "o", ms=3, color=c, label=f"{what} clusters ({len(sz)})")
    ax.set_xlabel("cluster size (particles)")
    ax.set_ylabel("fraction of the clusters")
    for a in axes:
        if a.get_legend_handles_labels()[0]:
            a.legend(loc="best", fontsize=6.5)
        else:
            a.text(0.5, 0.5, "no member in the window", ha="center", va="center", transform=a.transAxes, color="0.5")
    if rig["cluster_sizes"] and any(len(v) for v in rig["cluster_sizes"].values()):
        axes[2].set_xscale("log")
        axes[2].set_yscale("log")


def plot_run(path: str | Path, out: str | Path | None = None, formats=("png", "pdf"), dpi: int = 100,
             discard: float | None = None):
    """The figure sheet of run file ``path``; with ``out`` (a folder) also written there as
    ``<run name>.png`` / ``.pdf``. Returns ``(figure, files)``."""
    if not Path(path).exists():
        raise InputFileError(f"run file {path} does not exist")
    with plt.rc_context({**STYLE, "figure.constrained_layout.use": True}):
        fig = draw_run_sheet(run_sheet_data(path, discard))
        files = []
        if out is not None:
            out = Path(out)
            out.mkdir(parents=True, exist_ok=True)
            for fmt in formats:
                f = out / f"{Path(path).stem}.{fmt}"
                fig.savefig(f, dpi=dpi)
                files.append(f)
    return fig, files
