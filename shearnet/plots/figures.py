"""The paper's figures from a sweep (matplotlib, Agg backend; PNG and PDF).

Every ``fig_*`` function takes a :class:`~shearnet.plots.data.SweepData`, draws the values
returned by the matching :mod:`shearnet.plots.data` function and returns the figure.
Units: shear rate γ̇ in F_CL/(6πη₀a²); stress σ in F_CL/(6πa²); per-particle stresslets
and core-averaged stress σ̄^k in F_CL·a/(6π); lengths as fractions of the box side.
"""
from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from ..analysis.sweep_measures import ONSET_PRESENCE  # noqa: E402
from . import data as D  # noqa: E402

RATE = r"$\dot\gamma$  [$F_{CL}/(6\pi\eta_0 a^2)$]"
STRESS = r"$\sigma_{xz}$  [$F_{CL}/(6\pi a^2)$]"
CORESTRESS = r"$\bar\sigma^k$  [$F_{CL}\,a/(6\pi)$]"
PHI_COLORS = {0.54: "black", 0.55: "tab:blue", 0.555: "tab:green", 0.56: "tab:red"}
#: coreness colours (Paul Tol's "bright" scheme, told apart with colour-vision deficiencies):
#: k = 0 light grey (outside the network), 1 green, 2 blue, 3 red, 4 purple
K_COLORS = {0: "#BBBBBB", 1: "#228833", 2: "#4477AA", 3: "#EE6677", 4: "#AA3377"}
STYLE = {"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9,
         "legend.fontsize": 8, "lines.markersize": 4.5, "lines.linewidth": 1.2, "axes.grid": True,
         "grid.alpha": 0.25, "figure.constrained_layout.use": True}


def phi_color(phi: float) -> str:
    if phi in PHI_COLORS:
        return PHI_COLORS[phi]
    cyc = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return cyc[int(round(phi * 1000)) % len(cyc)]


def _label(fig, sd) -> None:
    """Every figure states N, φ, the seeds and the averaging window (footer), and carries the
    red PARTIAL DATA note while the sweep is incomplete."""
    w = max(40, int(fig.get_figwidth() * 16))
    fig.supxlabel("\n".join(textwrap.wrap(D.describe(sd), w)), fontsize=6.5, color="0.35")
    note = sd.note()
    if not note:
        return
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
    fig, axes = plt.subplots(1, len(dd), figsize=(4.4 * len(dd), 3.0), squeeze=False)
    for ax, (phi, d) in zip(axes[0], dd.items()):
        cmap = plt.get_cmap("viridis")
        for i, (r, P) in enumerate(zip(d["rate"], d["P"])):
            z = np.arange(len(P))
            ax.semilogy(z, np.where(P > 0, P, np.nan), "o-", color=cmap(i / max(len(d["rate"]) - 1, 1)),
                        label=f"γ̇ = {r:g}")
        ax.set_xlabel(r"$Z_i$ (frictional contacts of a particle)")
        ax.set_ylabel(r"$P(Z_i)$")
        ax.set_title(f"φ = {phi:g}")
        ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=6.5)  # beside the panel: 12 rates would cover the curves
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
    fig, axes = plt.subplots(2, len(td), figsize=(4.6 * len(td), 5.6), squeeze=False)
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
        ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=6.5)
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
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside upper center", ncol=4)  # off the data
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
    # the paper's φ = 0.54 and 0.55 (or the sweep's closest, said in the title), highest rate
    panels = D.fig13_picks(sd)
    fig, axes = plt.subplots(1, len(panels), figsize=(3.4 * len(panels), 3.2), squeeze=False)
    for ax, pan in zip(axes[0], panels):
        phi, p = pan["phi"], pan["point"]
        fd = D.fk_distributions(sd, p)
        for k, d in fd.items():
            c = 0.5 * (d["edges"][1:] + d["edges"][:-1])
            ax.plot(c, d["P"], "o-", color=K_COLORS[k], label=f"P(f_{k})")
        ax.set_xlabel(r"$f_k$")
        ax.set_ylabel(r"$P(f_k)$ (integral = fraction of time present)")
        ax.set_title("\n".join([f"φ = {phi:g}, γ̇ = {p.rate:g} (highest rate)"] + textwrap.wrap(pan["note"], 38)))
        ax.legend()
    _label(fig, sd)
    return fig


def fig14_fk_vs_Z(sd):
    zc = D.z_conditioned_by_phi(sd)
    fig, ax = plt.subplots(figsize=(5.6, 3.4))
    for phi, d in zc.items():
        ok = d["count"] >= 3
        for k in range(1, d["f_k"].shape[1]):
            ax.plot(d["Z"][ok], d["f_k"][ok, k], "o-", color=K_COLORS.get(k, "k"),
                    mfc=phi_color(phi), ms=3.5, alpha=0.8, label=f"k = {k}, φ = {phi:g}")
        if d.get("f_k_network") is not None and d["f_k_network"].shape[1] > 1:
            # the other reading of §IV (docs/analysis.md): every component's 1-shell, not the LCC's
            ax.plot(d["Z"][ok], d["f_k_network"][ok, 1], "--", color=K_COLORS.get(1, "k"), lw=1.0,
                    alpha=0.8, label=f"k = 1 whole network, φ = {phi:g}")
    ax.set_xlabel(r"$Z$ (instantaneous mean degree)")
    ax.set_ylabel(r"$f_k^Z$ (Z-averaged shell occupancy)")
    if ax.get_legend_handles_labels()[0]:  # a sweep without any k ≥ 1 frame has nothing to label
        ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=6.5)
    _label(fig, sd)
    return fig


def fig15_f3_rate_vs_Z(sd):
    zc = D.z_conditioned_by_phi(sd)
    fig, ax = plt.subplots(figsize=(4.8, 3.9))
    ax2 = ax.twinx()
    for phi, d in zc.items():
        ok = d["count"] >= 3
        f3 = d["core_fraction"][:, 3] if d["core_fraction"].shape[1] > 3 else np.zeros(len(d["Z"]))
        ax.plot(d["Z"][ok], f3[ok], "o-", color=phi_color(phi), label=f"$f_3^Z$, φ = {phi:g}")
        ax2.plot(d["Z"][ok], d["rate"][ok], "s--", color=phi_color(phi), mfc="white", label=f"γ̇^Z, φ = {phi:g}")
    ax.set_xlabel(r"$Z$ (instantaneous mean degree)")
    ax.set_ylabel(r"$f_3^Z$ (filled circles)")
    ax2.set_ylabel(r"$\dot\gamma^Z$ (open squares)  [$F_{CL}/(6\pi\eta_0 a^2)$]")
    ax2.set_yscale("log")
    ax2.grid(False)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=7)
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
        r3 = d["rate_3core_onset"]
        if math.isfinite(r3):
            i = int(np.argmin(np.abs(d["rate"] - r3)))
            axes[1, j].plot([r3], [d["chi"][i]], "o", color="red", ms=8, mfc="none", mew=2,
                            label=f"3-core onset (≥ {ONSET_PRESENCE:.0%} of frames)")
            axes[1, j].legend()
        axes[1, j].set_ylabel(r"$\chi_\sigma = \partial\sigma/\partial\dot\gamma$  [$\eta_0$]")
        axes[1, j].set_xlabel(RATE)
        for ax in axes[:, j]:
            ax.set_xscale("log")
    _label(fig, sd)
    return fig


class FigureSkipped(Exception):
    """Raised by a figure function that the data cannot support; the message is the reason
    :func:`make_figures` records (``skipped: <reason>``)."""


def _core_stress(sd, which: str, title: str, what: str):
    """Figs. 17-19: σ̄^k(γ) and P(σ̄^k) of the runs :func:`~shearnet.plots.data.pick_core_stress_points`
    picks for ``which``; the φ left out are named with the reason (``what``: the rule, for it)."""
    cp = D.pick_core_stress_points(sd)
    picks, left = cp[which], cp["left_out"][which]
    if not picks:
        raise FigureSkipped(f"no run {what}: " + "; ".join(f"φ = {phi:g}: {why}" for phi, why in left.items()))
    fig, axes = plt.subplots(len(picks), 2, figsize=(8.2, 2.7 * len(picks)), squeeze=False)
    for i, (phi, p) in enumerate(picks.items()):
        cs = D.core_stress_series(p)
        ax = axes[i, 0]
        ax.semilogy(cs["strain"], np.where(cs["total"] > 0, cs["total"], np.nan), "-", color="black", lw=0.8)
        for k, v in cs["series"].items():
            ax.semilogy(cs["strain"], np.where(v > 0, v, np.nan), ".", ms=2.5, color=K_COLORS.get(k, "k"))
        ax.set_xlabel(r"strain $\gamma$")
        ax.set_ylabel(CORESTRESS)
        extra = ""
        if which == "max_chi":
            r3 = cp["core3_onset"][phi]
            extra = "\nmax χ_σ; 3-core onset " + (f"at γ̇ = {r3:g}" if math.isfinite(r3) else "at no rate")
        one = f" (the first of {cs['runs']} runs)" if cs["runs"] > 1 else ""
        ax.set_title(f"φ = {phi:g}, γ̇ = {p.rate:g}: time series{one}{extra}")
        ax = axes[i, 1]
        e = cs["edges"]
        c = np.sqrt(e[1:] * e[:-1])
        handles = ax.semilogx(c, cs["P"]["total"], "-", color="black",
                              label=r"system $\sum_i \sigma_i^{xz}$ (all particles)")
        for k in cs["series"]:
            handles += ax.semilogx(c, cs["P"][k], "o-", ms=3, color=K_COLORS.get(k, "k"),
                                   label=rf"$\bar\sigma^{k}$, " + ("no frictional contact" if k == 0 else f"coreness {k}"))
        ax.set_xlabel(CORESTRESS)
        ax.set_ylabel(r"$P(\bar\sigma^k)$ per decade")
        ax.set_title("distributions (area = fraction of time present)")
        ax.legend(handles=handles, loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=7,
                  title="both panels", title_fontsize=7)
    if left:
        title += "\n" + "\n".join(textwrap.wrap("; ".join(f"φ = {phi:g} left out: {why}"
                                                         for phi, why in left.items()), 110))
    fig.suptitle(title)
    _label(fig, sd)
    return fig


def fig17_core_stress_onset(sd):
    return _core_stress(sd, "onset", "Core-averaged stress at the onset of thickening", "at the onset")


def fig18_core_stress_below_3core(sd):
    return _core_stress(sd, "below_3core", "Core-averaged stress just below the 3-core onset",
                        "just below the 3-core onset other than the onset run of Fig. 17")


def fig19_core_stress_max_chi(sd):
    return _core_stress(sd, "max_chi", "Core-averaged stress at the peak of the stress susceptibility χ_σ",
                        "at the peak of χ_σ")


def _snapshot(sd, k: int):
    """Paper Figs. 10-11: one frame whose largest coreness is k; all particles, the frictional
    network (the LCC) and the k-core, coloured by coreness."""
    s = D.snapshot(sd, k)
    fig = plt.figure(figsize=(9.6, 3.9), layout="none")
    pos, cor, rad, box = s["positions"], s["coreness"], s["radii"], s["box"]
    cols = np.array([K_COLORS.get(int(c), "k") for c in cor], dtype=object)
    for j, (sel, ttl) in enumerate(((np.ones(len(cor), bool), "all particles"),
                                    (cor >= 1, "frictional network (LCC)"),
                                    (cor >= k, f"{k}-core only"))):
        ax = fig.add_subplot(1, 3, j + 1, projection="3d")
        # markers at about half the spheres' diameter on the ~3 in (216 pt) panel: the inside stays visible
        size = (0.3 * 216 * 2 * rad[sel] / float(np.max(box))) ** 2
        ax.scatter(pos[sel, 0], pos[sel, 1], pos[sel, 2], s=size, c=list(cols[sel]),
                   alpha=0.85, edgecolors="0.3" if j else "none", linewidths=0.2, depthshade=False)
        ax.set_xlim(0, box[0])
        ax.set_ylim(0, box[1])
        ax.set_zlim(0, box[2])
        ax.set_box_aspect(tuple(box))
        ax.set_xlabel("x / a  (flow)", fontsize=7, labelpad=-6)
        ax.set_ylabel("y / a  (vorticity)", fontsize=7, labelpad=-6)
        ax.set_zlabel("z / a  (gradient)", fontsize=7, labelpad=-6)
        ax.tick_params(labelsize=5.5, pad=-2)
        ax.set_title(f"{ttl}: {int(sel.sum())} particles", fontsize=8, pad=0)
    fig.subplots_adjust(left=0.0, right=0.97, bottom=0.2, top=0.86, wspace=0.12)
    handles = [plt.Line2D([], [], marker="o", ls="", ms=7, color=K_COLORS[c],
                          label=f"coreness {c}" + (" (not in the LCC)" if c == 0 else "")) for c in range(k + 1)]
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.07), ncol=k + 1, fontsize=7)
    fig.suptitle(f"φ = {s['phi']:g}, γ̇ = {s['rate']:g}, strain {s['strain']:.2f}: a frame with maximum "
                 f"coreness {k} ({100 * s['core_fraction']:.0f} % of the particles in the {k}-core)", fontsize=9)
    fig.text(0.5, 0.01, "\n".join(textwrap.wrap(D.describe(sd), 150)), ha="center", fontsize=6.5, color="0.35")
    if sd.note():
        fig.text(0.5, 0.93, sd.note(), ha="center", fontsize=7, color="tab:red")
    return fig


def fig10_snapshot(sd):
    return _snapshot(sd, 2)


def fig11_snapshot(sd):
    return _snapshot(sd, 3)


def fig20_rigidity(sd):
    """The largest rigid cluster beside the 3-core and the LCC against γ̇, their overlap, and
    floppy modes per particle against Z (docs/rigidity.md; points with rigidity data only)."""
    rb = D.rigidity_by_phi(sd)
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.3))
    for phi, d in rb.items():
        c = phi_color(phi)
        ax = axes[0]
        _rate_plot(ax, d["rate"], d["rigid"], phi, d["complete"], err=d["rigid_err"])
        ax.plot(d["rate"], d["core"], "s--", color=c, mfc="white", label=f"3-core, φ = {phi:g}")
        ax.plot(d["rate"], d["lcc"], "^:", color=c, mfc="white", label=f"LCC, φ = {phi:g}")
        ax = axes[1]
        ax.plot(d["rate"], d["core_in_rigid"], "o-", color=c, label=f"3-core inside rigid, φ = {phi:g}")
        ax.plot(d["rate"], d["rigid_in_core"], "s--", color=c, mfc="white", label=f"rigid inside 3-core, φ = {phi:g}")
        ax.set_xscale("log")
        axes[2].plot(d["Z"], d["floppy"], "o", color=c, label=f"φ = {phi:g}")
    axes[0].set_ylabel(r"$\langle$largest rigid cluster$\rangle$ / N (filled), 3-core, LCC")
    axes[0].set_ylim(-0.02, 1.02)
    axes[1].set_ylabel("overlap (frames where both exist)")
    axes[1].set_ylim(-0.02, 1.05)
    for ax in axes[:2]:
        ax.set_xlabel(RATE)
        ax.legend(fontsize=6.5)
    ax = axes[2]
    ax.axvline(4, color="0.5", ls=":", lw=1)
    ax.set_xlabel(r"$\langle Z\rangle$ (frictional contacts / particle)")
    ax.set_ylabel("floppy modes / N")
    ax.legend(fontsize=6.5)
    _label(fig, sd)
    return fig


def fig21_lifetimes(sd):
    """How long particles stay members of the LCC, the 3-core and the largest rigid cluster,
    against γ̇ (issue 15 item 4; docs/rigidity.md "Lifetimes")."""
    lt = D.lifetimes_by_phi(sd)
    style = {"lcc": ("^", ":", "LCC"), "core3": ("s", "--", "3-core"), "rigid": ("o", "-", "largest rigid cluster")}
    fig, axes = plt.subplots(1, 2, figsize=(8.6, 3.3))
    for phi, d in lt.items():
        c = phi_color(phi)
        for s, (m, ls, name) in style.items():
            if d[f"{s}_frames"].any():
                axes[0].plot(d["rate"], d[f"{s}_lifetime"], marker=m, ls=ls, color=c, label=f"{name}, φ = {phi:g}")
                e = d[f"{s}_efold"]
                lo, hi = d[f"{s}_efold_lo"], np.minimum(d[f"{s}_efold_hi"], 1.0)  # an open end drawn to 1
                axes[1].errorbar(d["rate"], e, yerr=[np.clip(e - lo, 0, None), np.clip(hi - e, 0, None)],
                                 marker=m, ls=ls, color=c, capsize=2, ms=4)
    for ax, what in zip(axes, ("lifetime", "efold")):
        if any(np.isfinite(d[f"{s}_{what}"]).any() for d in lt.values() for s in style):
            ax.set_yscale("log")  # 0.01 (one frame) to ~1; NaN everywhere in a short window
    axes[0].set_ylabel("mean membership lifetime (strain)")
    axes[1].set_ylabel(r"e-folding strain of membership ($C(\Delta\gamma) = 1/e$)")
    rates = np.concatenate([d["rate"] for d in lt.values()])
    for ax in axes:
        ax.set_xscale("log")
        # limits from the rates: a panel whose values are all NaN (no run ends in a short window) has no data limits
        ax.set_xlim(rates.min() / 1.3, rates.max() * 1.3)
        ax.set_xlabel(RATE)
    if not axes[0].get_legend_handles_labels()[0]:
        plt.close(fig)
        raise FigureSkipped("no frame of any point has a frictional cluster: no membership to follow")
    axes[0].legend(fontsize=6, ncol=2)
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
    "fig10_snapshot_2core": fig10_snapshot,
    "fig11_snapshot_3core": fig11_snapshot,
    "fig12_fk_vs_rate": fig12_fk_vs_rate,
    "fig13_fk_distribution": fig13_fk_distribution,
    "fig14_fk_vs_Z": fig14_fk_vs_Z,
    "fig15_f3_rate_vs_Z": fig15_f3_rate_vs_Z,
    "fig16_f3_chi": fig16_f3_chi,
    "fig17_core_stress_onset": fig17_core_stress_onset,
    "fig18_core_stress_below_3core": fig18_core_stress_below_3core,
    "fig19_core_stress_max_chi": fig19_core_stress_max_chi,
    "fig20_rigidity": fig20_rigidity,
    "fig21_lifetimes": fig21_lifetimes,
}


#: one-line captions (the paper's figure and what is drawn); make_figures writes them with the
#: data description of :func:`~shearnet.plots.data.describe` to FIGDIR/captions.md
CAPTIONS = {
    "fig01_degree_distribution": "Fig. 1: P(Z_i), the distribution of frictional contacts per particle, one curve per shear rate, one panel per φ.",
    "fig02_n_Z_viscosity": "Fig. 2: ⟨n⟩ (fraction of particles in the frictional network), ⟨Z⟩ and η_r against γ̇ (error bars: block standard errors).",
    "fig03_n_distribution": "Fig. 3: temporal distribution P(n) per rate: colour map against γ̇ (top) and curves (bottom; bimodal ones marked).",
    "fig04_Z_distribution": "Fig. 4: temporal distribution P(Z) per rate, as Fig. 3.",
    "fig05_Z_vs_stress": "Fig. 5: instantaneous Z against σ_xz, every frame of every rate; dotted: the paper's Z_c = 0.28.",
    "fig06_Z_net": "Fig. 6: ⟨Z_net⟩ = ⟨Z/n⟩ and η_r against γ̇.",
    "fig07_lcc_size": "Fig. 7: largest cluster (LCC) size over N and over the network size nN against γ̇.",
    "fig08_lcc_extent": "Fig. 8: LCC size and its extent along flow x, vorticity y and gradient z (fractions of the box) against γ̇.",
    "fig09_f_s_vs_Z": "Fig. 9: Z-binned LCC fraction f, Molloy–Reed s and γ̇; dashed: paper Z_c = 0.28, dotted: divergence of s.",
    "fig10_snapshot_2core": "Fig. 10: a frame whose largest coreness is 2 (the largest such 2-core): all particles, the frictional network (LCC), the 2-core.",
    "fig11_snapshot_3core": "Fig. 11: a frame whose largest coreness is 3 (the largest such 3-core): all particles, the frictional network (LCC), the 3-core.",
    "fig12_fk_vs_rate": "Fig. 12: ⟨f_k⟩ (fraction with coreness k within the LCC, k = 1, 2, 3) and η_r against γ̇.",
    "fig13_fk_distribution": "Fig. 13: P(f_2), P(f_3) at the highest rate of the paper's φ = 0.54 and φ = 0.55 (a φ the sweep lacks is replaced by its closest φ, named in the panel title; integral = fraction of time the shell exists).",
    "fig14_fk_vs_Z": "Fig. 14: Z-conditioned shell occupancy f_k^Z, all rates of a φ together (shells of the LCC, §IV; dashed: the whole network's 1-shell).",
    "fig15_f3_rate_vs_Z": "Fig. 15: Z-conditioned 3-core fraction f_3^Z (left axis) and rate γ̇^Z (right axis).",
    "fig16_f3_chi": "Fig. 16: ⟨f_3⟩ and χ_σ = ∂σ/∂γ̇ against γ̇; ringed: the 3-core onset (the lowest rate with a 3-core in ≥ 5 % of the frames).",
    "fig17_core_stress_onset": "Fig. 17: core-averaged stress σ̄^k(γ) (paper Eq. 2; k = 0: the particles without frictional contact) and P(σ̄^k) at the onset of thickening (lowest rate with a 2-shell in ≥ 1 % of the frames).",
    "fig18_core_stress_below_3core": "Fig. 18: as Fig. 17, one rate below the 3-core onset (the lowest rate with a 3-core in ≥ 5 % of the frames; a φ whose rate there is the onset run of Fig. 17 is left out, and named).",
    "fig19_core_stress_max_chi": "Fig. 19: as Fig. 17, at the peak of the stress susceptibility χ_σ = ∂σ/∂γ̇ (the paper's caption; the 3-core onset rate in the panel title).",
    "fig20_rigidity": "Fig. 20 (not in the paper; docs/rigidity.md): ⟨largest rigid cluster⟩ / N beside the 3-core "
                      "and LCC fractions against γ̇, their overlap, floppy modes per particle against ⟨Z⟩ "
                      "(points analysed with --rigidity).",
    "fig21_lifetimes": "Fig. 21 (not in the paper; docs/rigidity.md): how long a particle stays a member of the LCC, "
                       "the 3-core and the largest rigid cluster: the mean strain of its membership runs that start "
                       "and end inside the averaging window, and the strain lag at which the autocorrelation of "
                       "membership falls to 1/e (below the frame interval: within one frame), with its block-bootstrap "
                       "95 % interval (blocks of 0.6 strain), against γ̇.",
}


#: the figures drawn from per-point averages alone (``shearnet figures --from-csv``)
AVERAGE_FIGURES = ("fig02_n_Z_viscosity", "fig06_Z_net", "fig07_lcc_size", "fig08_lcc_extent", "fig12_fk_vs_rate")


def write_captions(sd, done: dict, out: Path) -> Path:
    """FIGDIR/captions.md: every figure written (or why not) with its caption and the data it shows."""
    lines = ["# Figures", "", f"Data: {sd.name} — {D.describe(sd)}.", ""]
    if sd.note():
        lines += [f"**{sd.note()}**", ""]
    lines += ["Units: γ̇ in F_CL/(6πη₀a²), σ in F_CL/(6πa²), σ̄^k in F_CL·a/(6π).", ""]
    f = out / "captions.md"
    entries = {}
    if f.exists():  # a call with --only keeps the captions of the figures it did not draw
        for ln in f.read_text().splitlines():
            if ln.startswith("* `"):
                entries[ln[3:ln.index("`", 3)]] = ln
    for name, res in done.items():
        entries[name] = f"* `{name}`: {CAPTIONS.get(name, '')}" + ("" if isinstance(res, list) else f" — *{res}*")
    lines += [entries[n] for n in FIGURES if n in entries]
    f.write_text("\n".join(lines) + "\n")
    return f


def tidy_log_axes(fig) -> None:
    """Enough labelled ticks on every log axis: at 1, 2 and 5 × 10^n when it spans less
    than 2.5 decades (a 20–600 axis reads 20, 50, 100, 200, 500), at every 1…9 × 10^n when
    even that gives fewer than three, then at every 1, 1.5, …, 9.5 × 10^n (0.018–0.032 reads
    0.02, 0.025, 0.03), every decade up to 6 decades, matplotlib's choice beyond; minor
    ticks unlabelled."""
    for ax in fig.axes:
        for axis, scale, lim in ((ax.xaxis, ax.get_xscale(), ax.get_xlim()), (ax.yaxis, ax.get_yscale(), ax.get_ylim())):
            lo, hi = sorted(lim)
            if scale != "log" or lo <= 0:
                continue
            decades = math.log10(hi / lo)
            if decades < 2.5:
                # the pilot's 0.018–0.032 (a quarter decade) has only 0.02 and 0.03 at 1…9 × 10^n:
                # matplotlib then labelled its own minor ticks, "0.02, 0.02, 0.03"; halves give 0.025
                for subs in ((1.0, 2.0, 5.0), tuple(float(m) for m in range(1, 10)),
                             tuple(m / 2 for m in range(2, 20))):
                    ticks = [m * 10.0 ** e for e in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
                             for m in subs if lo <= m * 10.0 ** e <= hi]
                    if len(ticks) >= 3:
                        break
                else:
                    continue  # a sliver of a decade: matplotlib labels it itself
                # fixed ticks: LogLocator falls back to linear ones below a decade, whatever its subs
                axis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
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
    if -5 <= e <= 5:  # three significant digits, trailing zeros dropped (0.025, not 0.03)
        t = f"{v:.{max(0, 2 - e)}f}"
        return t.rstrip("0").rstrip(".") if "." in t else t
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
            if name not in AVERAGE_FIGURES and any(isinstance(p, D.AveragesOnly) for p in sd.points):
                done[name] = "skipped: needs the run files (per-frame data); a points CSV holds per-point averages"
                continue
            try:
                fig = fn(sd)
            except FigureSkipped as exc:  # the figure states why
                done[name] = f"skipped: {exc}"
                plt.close("all")
                continue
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
    write_captions(sd, done, out)
    return done
