"""The paper's figures from a sweep (matplotlib, Agg backend; PNG and PDF).

Every ``fig_*`` function takes a :class:`~shearnet.plots.data.SweepData`, draws the values
returned by the matching :mod:`shearnet.plots.data` function and returns the figure.
Units: shear rate γ̇ in F_CL/(6πη₀a²); stress σ in F_CL/(6πa²); per-particle stresslets
and core-averaged stress σ̄^k in F_CL·a/(6π); lengths as fractions of the box side.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from . import data as D  # noqa: E402

RATE = r"$\dot\gamma$  [$F_{CL}/(6\pi\eta_0 a^2)$]"
STRESS = r"$\sigma_{xz}$  [$F_{CL}/(6\pi a^2)$]"
CORESTRESS = r"$\bar\sigma^k$  [$F_{CL}\,a/(6\pi)$]"
PHI_COLORS = {0.54: "black", 0.55: "tab:blue", 0.555: "tab:green", 0.56: "tab:red"}
K_COLORS = {0: "0.55", 1: "black", 2: "tab:blue", 3: "tab:red", 4: "tab:purple"}
STYLE = {"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9,
         "legend.fontsize": 8, "lines.markersize": 4.5, "lines.linewidth": 1.2, "axes.grid": True,
         "grid.alpha": 0.25, "figure.constrained_layout.use": True}


def phi_color(phi: float) -> str:
    if phi in PHI_COLORS:
        return PHI_COLORS[phi]
    cyc = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return cyc[int(round(phi * 1000)) % len(cyc)]


def _label(fig, sd) -> None:
    note = sd.note()
    if not note:
        return
    import textwrap

    w = max(40, int(fig.get_figwidth() * 16))
    note = "\n".join(textwrap.wrap(note, w))
    st = fig._suptitle  # the note goes into the (constrained-layout managed) suptitle
    if st is not None and st.get_text():
        fig.suptitle(st.get_text() + "\n" + note, fontsize=8, color="tab:red")
    else:
        fig.suptitle(note, fontsize=7, color="tab:red")


def _rate_plot(ax, rate, y, phi, complete, label=True, err=None, **kw):
    c = phi_color(phi)
    ax.plot(rate, y, "-", color=c, alpha=0.6)
    for filled in (True, False):
        sel = complete == filled
        if sel.any():
            ax.errorbar(rate[sel], y[sel], yerr=None if err is None else err[sel], fmt="o", color=c,
                        mfc=c if filled else "white", label=f"φ = {phi:g}" if label and filled or
                        (label and not filled and not complete.any()) else None, capsize=2, **kw)
    ax.set_xscale("log")


def fig01_degree_distribution(sd):
    dd = D.degree_distributions(sd)
    fig, axes = plt.subplots(1, len(dd), figsize=(3.4 * len(dd), 3.0), squeeze=False)
    for ax, (phi, d) in zip(axes[0], dd.items()):
        cmap = plt.get_cmap("viridis")
        for i, (r, P) in enumerate(zip(d["rate"], d["P"])):
            z = np.arange(len(P))
            ax.semilogy(z, np.where(P > 0, P, np.nan), "o-", color=cmap(i / max(len(d["rate"]) - 1, 1)),
                        label=f"γ̇ = {r:g}")
        ax.set_xlabel(r"$Z_i$ (frictional contacts of a particle)")
        ax.set_ylabel(r"$P(Z_i)$")
        ax.set_title(f"φ = {phi:g}")
        ax.legend(ncol=2)
    _label(fig, sd)
    return fig


def _vs_rate(sd, panels, figsize, column: bool = True, errors: bool = False):
    """One panel per ``(key, ylabel, log_y)`` of :func:`~shearnet.plots.data.averages_by_phi`
    against the rate, a line per φ (legend in the first panel); a column of panels sharing
    the rate axis, or a row with the rate axis under each."""
    av = D.averages_by_phi(sd)
    shape = (len(panels), 1) if column else (1, len(panels))
    fig, axes = plt.subplots(*shape, figsize=figsize, sharex=column)
    for phi, d in av.items():
        for i, (ax, (key, _, _)) in enumerate(zip(axes, panels)):
            _rate_plot(ax, d["rate"], d[key], phi, d["complete"], label=i == 0,
                       err=d[key + "_err"] if errors else None)
    for ax, (_, ylabel, log_y) in zip(axes, panels):
        ax.set_ylabel(ylabel)
        if log_y:
            ax.set_yscale("log")
    for ax in axes[-1:] if column else axes:
        ax.set_xlabel(RATE)
    axes[0].legend()
    _label(fig, sd)
    return fig


def fig02_growth(sd):
    return _vs_rate(sd, [("n", r"$\langle n\rangle$ (fraction in the network)", False),
                         ("Z", r"$\langle Z\rangle$ (frictional contacts / particle)", False),
                         ("viscosity", r"$\eta_r$ (relative viscosity)", True)], (4.0, 6.6), errors=True)


def _temporal(sd, name, xlabel):
    td = D.temporal_distributions(sd, name)
    fig, axes = plt.subplots(2, len(td), figsize=(3.6 * len(td), 5.6), squeeze=False)
    for j, (phi, d) in enumerate(td.items()):
        e = d["edges"]
        c = 0.5 * (e[1:] + e[:-1])
        ax = axes[0, j]
        for r, P in zip(d["rate"], d["P"]):
            sel = P > 0
            sc = ax.scatter(np.full(sel.sum(), r), c[sel], c=P[sel], s=12, cmap="viridis", marker="s")
        ax.set_xscale("log")
        ax.set_xlabel(RATE)
        ax.set_ylabel(xlabel)
        ax.set_title(f"φ = {phi:g}")
        fig.colorbar(sc, ax=ax, label=f"P({name})")
        ax = axes[1, j]
        cmap = plt.get_cmap("viridis")
        for i, (r, P, m) in enumerate(zip(d["rate"], d["P"], d["modes"])):
            ax.plot(c, P, "-", color=cmap(i / max(len(d["rate"]) - 1, 1)),
                    label=f"γ̇ = {r:g}" + (" (bimodal)" if m >= 2 else ""))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"P({name})")
        ax.legend(ncol=1)
    _label(fig, sd)
    return fig


def fig03_n_distribution(sd):
    return _temporal(sd, "n", r"$n$ (fraction of particles in the network)")


def fig04_Z_distribution(sd):
    return _temporal(sd, "Z", r"$Z$ (mean frictional degree)")


def fig05_Z_vs_stress(sd):
    zs = D.z_vs_stress(sd)
    fig, ax = plt.subplots(figsize=(4.2, 3.3))
    for phi, d in zs.items():
        ok = d["stress"] > 0
        ax.scatter(d["stress"][ok], d["Z"][ok], s=3, alpha=0.35, color=phi_color(phi), label=f"φ = {phi:g}",
                   rasterized=True)
    ax.set_xscale("log")
    ax.set_xlabel(STRESS)
    ax.set_ylabel(r"$Z$ (instantaneous)")
    ax.axhline(0.28, color="0.5", ls=":", lw=1)
    ax.text(ax.get_xlim()[0], 0.3, "  Z = 0.28 (paper Z_c)", fontsize=7, color="0.4")
    ax.legend(markerscale=3)
    _label(fig, sd)
    return fig


def fig06_Z_net(sd):
    return _vs_rate(sd, [("Z_net", r"$\langle Z_{net}\rangle = \langle Z/n\rangle$", False),
                         ("viscosity", r"$\eta_r$", True)], (4.0, 5.0))


def fig07_lcc_size(sd):
    return _vs_rate(sd, [("lcc_fraction", r"$\langle f\rangle$ = LCC size / N", False),
                         ("lcc_fraction_net", r"$\langle f_{net}\rangle$ = LCC size / (nN)", False)], (7.0, 3.0),
                    column=False)


def fig08_lcc_extent(sd):
    av = D.averages_by_phi(sd)
    fig, axes = plt.subplots(1, len(av), figsize=(3.4 * len(av), 3.0), squeeze=False)
    for ax, (phi, d) in zip(axes[0], av.items()):
        ax.plot(d["rate"], d["lcc_fraction"], "o-", color="black", label="f (size / N)")
        for comp, col, nm in (("x", "tab:blue", "flow x"), ("y", "tab:red", "vorticity y"), ("z", "tab:green", "gradient z")):
            ax.plot(d["rate"], d[f"lcc_extent_{comp}"], "s--", color=col, label=f"extent {nm} / L")
        ax.set_xscale("log")
        ax.set_xlabel(RATE)
        ax.set_ylabel("LCC size and extent (fraction)")
        ax.set_title(f"φ = {phi:g}")
        ax.legend()
    _label(fig, sd)
    return fig


def fig09_f_s_vs_Z(sd):
    lz = D.lcc_vs_Z(sd)
    zc_all = D.z_c_estimates(sd)
    fig, axes = plt.subplots(3, 1, figsize=(4.0, 7.0), sharex=True)
    for phi, d in lz.items():
        c = phi_color(phi)
        ok = d["count"] >= 3
        axes[0].plot(d["Z"][ok], d["f"][ok], "o-", color=c, label=f"φ = {phi:g}")
        axes[1].plot(d["Z"][ok], d["s"][ok], "o-", color=c)
        axes[2].plot(d["Z"][ok], d["rate"][ok], "o-", color=c, mfc="white")
        zc = zc_all[phi]["molloy_reed"]
        if math.isfinite(zc):
            for ax in axes[:2]:
                ax.axvline(zc, color=c, ls=":", lw=1)
    for ax in axes:
        ax.axvline(0.28, color="0.5", ls="--", lw=0.8)
    axes[0].set_ylabel(r"$f$ (LCC / N)")
    axes[1].set_ylabel(r"Molloy–Reed $s$ (negative beyond percolation)")
    axes[1].set_yscale("symlog", linthresh=1.0)
    axes[2].set_ylabel(r"$\dot\gamma$ (Z-averaged)")
    axes[2].set_yscale("log")
    axes[2].set_xlabel("$Z$ (instantaneous mean degree)\n"
                       r"dashed: paper $Z_c$ = 0.28; dotted: divergence of $s$", fontsize=8)
    axes[0].legend()
    _label(fig, sd)
    return fig


def fig12_fk_vs_rate(sd):
    av = D.averages_by_phi(sd)
    fig, axes = plt.subplots(2, len(av), figsize=(3.4 * len(av), 5.0), squeeze=False, sharex="col")
    for j, (phi, d) in enumerate(av.items()):
        ax = axes[0, j]
        for k in range(4):
            ax.plot(d["rate"], d[f"f{k}"] if k else np.nan * d["rate"], "o-", color=K_COLORS[k],
                    label=f"k = {k}" if k else None)
        ax.set_xscale("log")
        ax.set_ylabel(r"$\langle f_k\rangle$ (coreness k, LCC)")
        ax.set_title(f"φ = {phi:g}")
        ax.legend()
        ax = axes[1, j]
        ax.plot(d["rate"], d["viscosity"], "o-", color=phi_color(phi))
        ax.set_yscale("log")
        ax.set_xscale("log")
        ax.set_ylabel(r"$\eta_r$")
        ax.set_xlabel(RATE)
    _label(fig, sd)
    return fig


def fig13_fk_distribution(sd):
    # the highest rate of each φ (paper: the highest simulated rates)
    picks = {phi: items[-1][0] for phi, items in sd.by_phi().items()}
    fig, axes = plt.subplots(1, len(picks), figsize=(3.4 * len(picks), 3.0), squeeze=False)
    for ax, (phi, p) in zip(axes[0], picks.items()):
        fd = D.fk_distributions(sd, p)
        for k, d in fd.items():
            c = 0.5 * (d["edges"][1:] + d["edges"][:-1])
            ax.plot(c, d["P"], "o-", color=K_COLORS[k], label=f"P(f_{k})")
        ax.set_xlabel(r"$f_k$")
        ax.set_ylabel(r"$P(f_k)$ (integral = fraction of time present)")
        ax.set_title(f"φ = {phi:g}, γ̇ = {p.rate:g}")
        ax.legend()
    _label(fig, sd)
    return fig


def fig14_fk_vs_Z(sd):
    zc = D.z_conditioned_by_phi(sd)
    fig, ax = plt.subplots(figsize=(4.4, 3.4))
    for phi, d in zc.items():
        ok = d["count"] >= 3
        for k in range(1, d["f_k"].shape[1]):
            ax.plot(d["Z"][ok], d["f_k"][ok, k], "o-", color=K_COLORS.get(k, "k"),
                    mfc=phi_color(phi), ms=3.5, alpha=0.8, label=f"k = {k}, φ = {phi:g}")
    ax.set_xlabel(r"$Z$ (instantaneous mean degree)")
    ax.set_ylabel(r"$f_k^Z$ (Z-averaged shell occupancy)")
    if ax.get_legend_handles_labels()[0]:  # a sweep without any k ≥ 1 frame has nothing to label
        ax.legend(fontsize=6, ncol=2)
    _label(fig, sd)
    return fig


def fig15_f3_rate_vs_Z(sd):
    zc = D.z_conditioned_by_phi(sd)
    fig, ax = plt.subplots(figsize=(4.4, 3.4))
    ax2 = ax.twinx()
    for phi, d in zc.items():
        ok = d["count"] >= 3
        f3 = d["core_fraction"][:, 3] if d["core_fraction"].shape[1] > 3 else np.zeros(len(d["Z"]))
        ax.plot(d["Z"][ok], f3[ok], "o-", color=phi_color(phi), label=f"$f_3^Z$, φ = {phi:g}")
        ax2.plot(d["Z"][ok], d["rate"][ok], "s--", color=phi_color(phi), mfc="white", label=f"γ̇^Z, φ = {phi:g}")
    ax.set_xlabel(r"$Z$")
    ax.set_ylabel(r"$f_3^Z$ (filled)")
    ax2.set_ylabel(r"$\dot\gamma^Z$ (open)  [$F_{CL}/(6\pi\eta_0 a^2)$]")
    ax.legend(loc="upper left")
    ax.grid(True)
    _label(fig, sd)
    return fig


def fig16_f3_chi(sd):
    cd = D.chi_and_f3(sd)
    fig, axes = plt.subplots(2, len(cd), figsize=(3.4 * len(cd), 5.0), squeeze=False, sharex="col")
    for j, (phi, d) in enumerate(cd.items()):
        c = phi_color(phi)
        axes[0, j].plot(d["rate"], d["f3"], "o-", color=c)
        axes[0, j].set_ylabel(r"$\langle f_3\rangle$ (3-core fraction)")
        axes[0, j].set_title(f"φ = {phi:g}")
        axes[1, j].plot(d["rate"], d["chi"], "o-", color=c)
        r3 = d["rate_first_3core"]
        if math.isfinite(r3):
            i = int(np.argmin(np.abs(d["rate"] - r3)))
            axes[1, j].plot([r3], [d["chi"][i]], "o", color="red", ms=8, mfc="none", mew=2,
                            label="first 3-core")
            axes[1, j].legend()
        axes[1, j].set_ylabel(r"$\chi_\sigma = \partial\sigma/\partial\dot\gamma$  [$\eta_0$]")
        axes[1, j].set_xlabel(RATE)
        for ax in axes[:, j]:
            ax.set_xscale("log")
    _label(fig, sd)
    return fig


def _core_stress(sd, which: str, title: str):
    picks = D.pick_core_stress_points(sd)[which]
    if not picks:
        return None
    fig, axes = plt.subplots(len(picks), 2, figsize=(7.0, 2.6 * len(picks)), squeeze=False)
    for i, (phi, p) in enumerate(picks.items()):
        cs = D.core_stress_series(p)
        ax = axes[i, 0]
        ax.semilogy(cs["strain"], np.where(cs["total"] > 0, cs["total"], np.nan), "-", color="0.3", lw=0.8,
                    label="system Σσ_i")
        for k, v in cs["series"].items():
            ax.semilogy(cs["strain"], np.where(v > 0, v, np.nan), ".", ms=2, color=K_COLORS.get(k, "k"),
                        label=f"k = {k}")
        ax.set_xlabel(r"strain $\gamma$")
        ax.set_ylabel(CORESTRESS)
        ax.set_title(f"φ = {phi:g}, γ̇ = {p.rate:g}")
        ax.legend(fontsize=6, markerscale=3, ncol=2)
        ax = axes[i, 1]
        e = cs["edges"]
        c = np.sqrt(e[1:] * e[:-1])
        ax.semilogx(c, cs["P"]["total"], "-", color="0.3", label="system")
        for k in cs["series"]:
            ax.semilogx(c, cs["P"][k], "o-", ms=3, color=K_COLORS.get(k, "k"), label=f"k = {k}")
        ax.set_xlabel(CORESTRESS)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_ylabel(r"$P(\bar\sigma^k)$ per decade")
    fig.suptitle(title)
    _label(fig, sd)
    return fig


def fig17_core_stress_onset(sd):
    return _core_stress(sd, "onset", "Core-averaged stress at the onset of thickening")


def fig18_core_stress_below_3core(sd):
    return _core_stress(sd, "below_3core", "Core-averaged stress just below the first 3-core")


def fig19_core_stress_first_3core(sd):
    return _core_stress(sd, "first_3core", "Core-averaged stress at the first 3-core")


def fig10_snapshot(sd):
    s = D.snapshot(sd)
    fig = plt.figure(figsize=(7.2, 3.4))
    pos, cor, rad = s["positions"], s["coreness"], s["radii"]
    for j, (sel, ttl) in enumerate(((np.ones(len(cor), bool), "all particles"),
                                    (cor >= 1, "frictional network (LCC)"),
                                    (cor >= max(int(cor.max()), 1), f"{max(int(cor.max()), 1)}-core"))):
        ax = fig.add_subplot(1, 3, j + 1, projection="3d")
        cols = np.array([K_COLORS.get(int(k), "k") for k in cor], dtype=object)
        ax.scatter(pos[sel, 0], pos[sel, 1], pos[sel, 2], s=(rad[sel] * 9) ** 2 / 4, c=list(cols[sel]),
                   alpha=0.8 if j else 0.5, edgecolors="none")
        ax.set_xlim(0, s["box"][0])
        ax.set_ylim(0, s["box"][1])
        ax.set_zlim(0, s["box"][2])
        ax.set_xlabel("x / a (flow)", fontsize=7)
        ax.set_ylabel("y / a", fontsize=7)
        ax.set_zlabel("z / a (gradient)", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.set_title(ttl)
    handles = [plt.Line2D([], [], marker="o", ls="", color=K_COLORS[k], label=f"coreness {k}") for k in range(4)]
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.04), ncol=4, fontsize=7)
    fig.suptitle(f"φ = {s['phi']:g}, γ̇ = {s['rate']:g}, strain {s['strain']:.2f}: coloured by coreness")
    _label(fig, sd)
    return fig


FIGURES: dict[str, Callable] = {
    "fig01_degree_distribution": fig01_degree_distribution,
    "fig02_n_Z_viscosity": fig02_growth,
    "fig03_n_distribution": fig03_n_distribution,
    "fig04_Z_distribution": fig04_Z_distribution,
    "fig05_Z_vs_stress": fig05_Z_vs_stress,
    "fig06_Z_net": fig06_Z_net,
    "fig07_lcc_size": fig07_lcc_size,
    "fig08_lcc_extent": fig08_lcc_extent,
    "fig09_f_s_vs_Z": fig09_f_s_vs_Z,
    "fig10_snapshot_coreness": fig10_snapshot,
    "fig12_fk_vs_rate": fig12_fk_vs_rate,
    "fig13_fk_distribution": fig13_fk_distribution,
    "fig14_fk_vs_Z": fig14_fk_vs_Z,
    "fig15_f3_rate_vs_Z": fig15_f3_rate_vs_Z,
    "fig16_f3_chi": fig16_f3_chi,
    "fig17_core_stress_onset": fig17_core_stress_onset,
    "fig18_core_stress_below_3core": fig18_core_stress_below_3core,
    "fig19_core_stress_first_3core": fig19_core_stress_first_3core,
}


def tidy_log_axes(fig) -> None:
    """Enough labelled ticks on every log axis: at 1, 2 and 5 × 10^n when it spans less
    than 2.5 decades (a 20–600 axis reads 20, 50, 100, 200, 500), every decade up to 6,
    matplotlib's choice beyond; minor ticks unlabelled."""
    for ax in fig.axes:
        for axis, scale, lim in ((ax.xaxis, ax.get_xscale(), ax.get_xlim()), (ax.yaxis, ax.get_yscale(), ax.get_ylim())):
            lo, hi = sorted(lim)
            if scale != "log" or lo <= 0:
                continue
            decades = math.log10(hi / lo)
            if decades < 2.5:
                axis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
                axis.set_major_formatter(matplotlib.ticker.FuncFormatter(_tick_label))
            elif decades <= 6:
                axis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0,), numticks=12))
            axis.set_minor_locator(matplotlib.ticker.LogLocator(base=10, subs=np.arange(2, 10) * 1.0, numticks=12))
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def _tick_label(v: float, _pos=None) -> str:
    """Plain numbers on log axes (0.005, 20, 500); powers of ten beyond 10^±5."""
    if v <= 0:
        return ""
    e = math.floor(math.log10(v) + 1e-9)
    if -5 <= e <= 5:
        return f"{v:.{max(0, -e)}f}" if e < 0 else f"{v:.0f}"
    m = v / 10 ** e
    return rf"${m:g}\times10^{{{e}}}$" if abs(m - 1) > 1e-9 else rf"$10^{{{e}}}$"


def make_figures(sd, out: str | Path, formats=("png", "pdf"), only: list[str] | None = None,
                 dpi: int = 100) -> dict[str, list[Path] | str]:
    """Draw every figure into ``out``; returns name -> written files (or the reason it was skipped)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    done: dict[str, list[Path] | str] = {}
    with plt.rc_context(STYLE):
        for name, fn in FIGURES.items():
            if only and name not in only and not any(name.startswith(o) for o in only):
                continue
            try:
                fig = fn(sd)
            except Exception as exc:  # a figure that the data cannot support yet
                done[name] = f"skipped: {type(exc).__name__}: {exc}"
                plt.close("all")
                continue
            if fig is None:
                done[name] = "skipped: no suitable point in the data"
                continue
            files = []
            try:
                tidy_log_axes(fig)
                for fmt in formats:
                    f = out / f"{name}.{fmt}"
                    fig.savefig(f, dpi=dpi)
                    files.append(f)
            except Exception as exc:  # e.g. a log axis with nothing positive to show yet
                for f in files:
                    f.unlink(missing_ok=True)
                done[name] = f"skipped: {type(exc).__name__}: {exc}"
                continue
            finally:
                plt.close(fig)
            done[name] = files
    return done
