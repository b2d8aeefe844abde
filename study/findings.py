"""The paper's findings measured on a sweep folder, as a markdown table (for docs/study.md).

    .venv/bin/python study/findings.py [runs/reduced]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    from shearnet.plots import data as D

    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "runs" / "reduced"
    sd = D.load_sweep_dir(out, min_frames=20)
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
        print(f"φ={phi:g}: rates {list(d['rate'])}; first 3-core at {d['rate_first_3core']}, max chi at {d['rate_max_chi']}")
    for phi, d in av.items():
        z = d["Z"]
        print(f"φ={phi:g}: <Z>(γ̇) = {np.round(z, 3).tolist()} (monotonic: {bool(np.all(np.diff(z) >= 0))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
