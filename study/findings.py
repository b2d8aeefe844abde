"""The paper's findings measured on a sweep folder, as markdown tables (for docs/study.md).

    .venv/bin/python study/findings.py [runs/reduced] [--part LABEL]

The second part of the output carries the intervals of issue 13 item 4
(shearnet.analysis.statistics): block-bootstrap 95 % intervals of ⟨n⟩ and ⟨Z⟩ per point, the
P(n) bimodality test on decorrelated samples, χ_σ with propagated errors, the 3-core onset
(present in ≥ 5 % of frames) with its bracket, and Z_c from the Molloy–Reed divergence with
a joint block-bootstrap interval over every rate of a φ.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    from shearnet.plots import data as D

    args = [a for a in sys.argv[1:] if not a.startswith("--part")]
    part = next((a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--part=")), None)
    out = Path(args[0]) if args else ROOT / "runs" / "reduced"
    sd = D.load_sweep_dir(out, min_frames=20, part=part)
    av = D.averages_by_phi(sd)
    print(f"points with data: {len(sd.points)} ({sd.n_done} finished of {sd.n_planned}); {sd.note()}\n")
    print("| point | strain | complete | eta_r | <Z> | <n> | <f_3> | max Z_i | max k | P(n) modes | frames with 0<f_3<0.3 among f_3>0 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    td = D.temporal_distributions(sd, "n")
    for phi, items in sd.by_phi().items():
        for j, (p, r, a) in enumerate(items):
            f3 = p.net.core_fraction[p.fsel][:, 3] if p.net.kmax >= 3 else np.zeros(p.fsel.sum())
            pos = f3[f3 > 0]
            small = f"{np.mean(pos < 0.3):.2f} of {len(pos)}" if len(pos) else "no 3-core"
            print(f"| φ={phi:g} γ̇={p.rate:g} | {p.strain.max():.2f} | {p.complete} | {a['viscosity']:.3g} | "
                  f"{a['Z']:.3g} | {a['n']:.3g} | {a['core3']:.3g} | {a['max_degree']} | {a['max_coreness_seen']} | "
                  f"{td[phi]['modes'][j]} | {small} |")
    print()
    zs = D.z_vs_stress(sd)
    for phi, d in zs.items():
        print(f"φ={phi:g}: Z(σ) non-decreasing in {D.monotonic_fraction(d['stress'], d['Z']):.2f} of stress bins")
    for phi, d in D.z_c_estimates(sd).items():
        print(f"φ={phi:g}: Z_c from the divergence of s = {d['molloy_reed']:.3g}; "
              f"Z at the maximum of f_1 (2-core birth) = {d['f1_max']:.3g}")
    cd = D.chi_and_f3(sd)
    for phi, d in cd.items():
        print(f"φ={phi:g}: rates {d['rate'].tolist()}; 3-core onset at {d['rate_3core_onset']}, max chi at {d['rate_max_chi']}")
    for phi, d in av.items():
        z = d["Z"]
        print(f"φ={phi:g}: <Z>(γ̇) = {np.round(z, 3).tolist()} (monotonic: {bool(np.all(np.diff(z) >= 0))})")
    print()
    intervals(sd)
    return 0


def intervals(sd) -> None:
    """The statistics of issue 13 item 4 (95 % intervals; module docstring)."""
    from shearnet.analysis.statistics import bimodality, block_bootstrap, correlation_strain, joint_block_bootstrap
    from shearnet.analysis.sweep_measures import core_onset_rate, stress_susceptibility, stress_susceptibility_err
    from shearnet.errors import ConfigError
    from shearnet.plots import data as D

    print("| point | frames | γ_corr(n) | ⟨n⟩ [95 %] | ⟨Z⟩ [95 %] | P(n): ΔBIC, Ashman D, dip p, verdict |")
    print("|---|---|---|---|---|---|")
    for phi, items in sd.by_phi().items():
        for p, _, _ in items:
            n = np.asarray(p.net.n, float)[p.fsel]
            Z = np.asarray(p.net.Z, float)[p.fsel]
            ds = float(np.median(np.diff(p.net.strain[p.fsel]))) if p.fsel.sum() > 1 else math.nan
            try:
                bm = bimodality(n)
                verdict = f"{bm.delta_bic:.3g}, {bm.ashman_d:.2g}, {bm.dip_p:.2g}, {'bimodal' if bm.bimodal else 'unimodal'} ({bm.samples} samples)"
            except ConfigError as exc:
                verdict = f"undecided: {exc}"
            print(f"| φ={phi:g} γ̇={p.rate:g} | {len(n)} | {correlation_strain(n, ds):.3g} | {block_bootstrap(n)} | "
                  f"{block_bootstrap(Z)} | {verdict} |")
    print()
    for phi, items in sd.by_phi().items():
        rate = np.array([p.rate for p, _, _ in items])
        if len(rate) > 1:
            sig = np.array([a["stress"] for _, _, a in items])
            err = np.array([a["stress_err"] for _, _, a in items])
            chi, dchi = stress_susceptibility(rate, sig), stress_susceptibility_err(rate, err)
            print(f"φ={phi:g}: χ_σ = " + ", ".join(f"{r:g}: {c:.3g} ± {e:.2g}" for r, c, e in zip(rate, chi, dchi)))
        onset, lo, hi = core_onset_rate(D.summaries(items))
        print(f"φ={phi:g}: 3-core onset (present in ≥ 5 % of frames) at γ̇ = {onset:g}, bracket [{lo:g}, {hi:g}]")
        runs = [np.column_stack([p.net.Z[p.fsel], 2 * p.net.Z[p.fsel] - p.net.Z2[p.fsel]]) for p, _, _ in items]
        def z_c(rs):
            both = np.concatenate(rs)  # once per resample: (Z, 2Z − ⟨Z_i²⟩) of every frame
            return D.molloy_reed_crossing(both[:, 0], both[:, 1])

        zc = joint_block_bootstrap(runs, z_c, n_boot=300)
        print(f"φ={phi:g}: Z_c (Molloy–Reed divergence) = {zc}")


if __name__ == "__main__":
    sys.exit(main())
