"""Is the 3-core the rigid cluster? Issue 15 item 6 on a sweep folder's points (docs/rigidity.md
"On the study's frames"), from the per-frame series alone (compact copies suffice).

    .venv/bin/python study/rigidity_study.py study/data/calibration [--part=kn2e5]

Needs the points analysed with the rigidity measures (``[analysis] rigidity = true``; the
``rigid_core`` series for the stress and the overlaps). Per point, with block-bootstrap 95 %
intervals (shearnet.analysis.statistics; blocks of 5 correlation strains): the fraction of frames
holding a rigid cluster and a 3-core, how often one comes without the other, the overlaps
(``rigid_in_3core``: share of the largest rigid cluster R inside the 3-core; ``core3_in_rigid``:
share of the 3-core inside rigid clusters), R's size, σ̄^R / σ̄³ on frames holding both, and
floppy modes per particle. Per part and φ: the rigidity onset (R in ≥ 5 % of the frames) beside
the 3-core onset and the χ_σ peak; floppy modes per particle against the frictional Z, binned,
beside Maxwell's count for all-sticking contacts, 6 − 3Z/2 (zero at Z = 4), and the share of
those frames holding a rigid cluster. Per φ and rate: how long memberships of the LCC, the
3-core and the rigid cluster last (mean lifetime, e-folding strain of membership; fig21).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _iv(x) -> str:
    from shearnet.analysis.statistics import block_bootstrap
    from shearnet.errors import ConfigError

    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return "—"
    try:
        iv = block_bootstrap(x)
    except ConfigError:
        return f"{np.mean(x):.3g} (n={len(x)})"
    return f"{iv.value:.3g} [{iv.lo:.3g}, {iv.hi:.3g}]"


def point_rows(sd) -> list[dict]:
    rows = []
    for phi, items in sd.by_phi().items():
        for p, r, a in items:
            net, f = p.net, p.fsel
            pid = r["id"] + (f" (seeds {r['seed']})" if "seeds" in r else "")  # seeds pooled
            if "largest_rigid_size" not in net.data:
                rows.append({"point": pid, "skip": "no rigidity series (analysed without [analysis] rigidity)"})
                continue
            R = np.asarray(net.largest_rigid_size)[f] > 0
            c3 = (net.shell_size[f][:, 3] > 0) if net.kmax >= 3 else np.zeros(f.sum(), bool)
            row = {"point": pid, "phi": phi, "rate": p.rate, "frames": int(f.sum()),
                   "eta": a["viscosity"], "Z": float(np.mean(net.Z[f])),
                   "P_R": _iv(R), "P_3": _iv(c3), "R_not3": int((R & ~c3).sum()), "3_notR": int((c3 & ~R).sum()),
                   "size_R": _iv(np.where(R, np.asarray(net.largest_rigid_fraction)[f], np.nan)),
                   "floppy": _iv(np.asarray(net.floppy_modes)[f] / net.N)}
            if "rigid_stress" in net.data:
                rs = np.asarray(net.rigid_stress)[f]
                s3 = net.core_stress[f][:, 3] if net.kmax >= 3 else np.full(f.sum(), np.nan)
                row.update(R_in_3=_iv(np.asarray(net.rigid_in_3core)[f]), c3_in_R=_iv(np.asarray(net.core3_in_rigid)[f]),
                           stress_ratio=_iv(np.where(R & c3, rs / s3, np.nan)))
            rows.append(row)
    return rows


def onsets(sd) -> list[str]:
    from shearnet.analysis.sweep_measures import core_onset, core_onset_rate, rate_of_max, stress_susceptibility
    from shearnet.plots import data as D

    out = []
    for phi, items in sd.by_phi().items():
        items = [t for t in items if "largest_rigid_size" in t[0].net.data]
        if len(items) < 2:
            continue
        rate = np.array([p.rate for p, _, _ in items])
        pres_R = [(np.asarray(p.net.largest_rigid_size)[p.fsel] > 0).astype(float) for p, _, _ in items]
        oR, oR_lo, oR_hi = core_onset(rate, pres_R)
        # the 3-core: present where some coreness is >= 3 (not only the 3-shell), one rule with Fig. 16
        o3, o3_lo, o3_hi = core_onset_rate(D.summaries(items))
        # one state point per rate (seeds pooled by SweepData.by_phi)
        chi = stress_susceptibility(rate, np.array([a["stress"] for _, _, a in items])) if len(rate) > 2 else None
        peak = f"{rate_of_max(rate, chi):g}" if chi is not None else "— (fewer than 3 rates)"
        def r(x: float) -> str:  # NaN: no rate qualifies
            return f"{x:g}" if np.isfinite(x) else "none"

        out.append(f"φ={phi:g}: rigid cluster in ≥ 5 % of frames from γ̇ = {r(oR)} [{r(oR_lo)}, {r(oR_hi)}]; "
                   f"3-core from {r(o3)} [{r(o3_lo)}, {r(o3_hi)}]; χ_σ peak at {peak} (rates {rate.tolist()})")
    return out


def floppy_vs_z(sd, width: float = 0.25) -> list[str]:
    out = []
    for phi, items in sd.by_phi().items():
        items = [t for t in items if "floppy_modes" in t[0].net.data]
        if not items:
            continue
        Z = np.concatenate([np.asarray(p.net.Z)[p.fsel] for p, _, _ in items])
        fl = np.concatenate([np.asarray(p.net.floppy_modes)[p.fsel] / p.net.N for p, _, _ in items])
        red = np.concatenate([np.asarray(p.net.redundant)[p.fsel] / p.net.N for p, _, _ in items])
        rig = np.concatenate([np.asarray(p.net.largest_rigid_size)[p.fsel] > 0 for p, _, _ in items])
        edges = np.arange(0.0, Z.max() + width, width)
        cells = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            m = (Z >= lo) & (Z < hi)
            if m.sum() >= 5:
                cells.append(f"Z∈[{lo:.2g},{hi:.2g}): {fl[m].mean():.3g} ({m.sum()} fr., redundant/N {red[m].mean():.2g}, "
                             f"rigid cluster in {rig[m].mean():.2f})")
        out.append(f"φ={phi:g}: floppy modes / N by frictional Z — " + "; ".join(cells)
                   + f". Maxwell, all sticking: 6 − 1.5 Z (0 at Z = 4)")
    return out


def lifetimes(sd) -> list[str]:
    """Per φ: how long memberships last (fig21, D.lifetimes_by_phi): per rate the mean lifetime
    of the membership runs inside the window and the e-folding strain of membership with its
    block-bootstrap interval, for the LCC, the 3-core and the largest rigid cluster; and the
    rate where each e-folding strain peaks."""
    from shearnet.plots import data as D

    out = []
    names = {"lcc": "LCC", "core3": "3-core", "rigid": "rigid"}
    for phi, d in D.lifetimes_by_phi(sd).items():
        cells = []
        for i, r in enumerate(d["rate"]):
            cells.append(f"{r:g}: " + ", ".join(
                f"{names[s]} {d[s + '_lifetime'][i]:.2g} / {d[s + '_efold'][i]:.2g} [{d[s + '_efold_lo'][i]:.2g}, "
                f"{d[s + '_efold_hi'][i]:.2g}]" for s in D.LIFETIME_STRUCTURES if d[s + "_frames"][i]))
        peaks = []
        for s in D.LIFETIME_STRUCTURES:
            c = d[s + "_efold"]
            if np.isfinite(c).any():
                i = int(np.nanargmax(c))
                peaks.append(f"{names[s]} {c[i]:.2g} at {d['rate'][i]:g}")
        out.append(f"φ={phi:g}: membership lifetime / e-folding strain [95 %] — " + "; ".join(cells)
                   + ". Largest e-folding strain: " + ", ".join(peaks))
    return out


def main() -> int:
    from shearnet.plots import data as D

    args = [a for a in sys.argv[1:] if not a.startswith("--part")]
    part = next((a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--part=")), None)
    sd = D.load_sweep_dir(Path(args[0]) if args else ROOT / "study" / "data" / "calibration", min_frames=20, part=part)
    print(f"{sd.name}{' part ' + part if part else ''}: {len(sd.points)} points with data; {sd.note()}\n")
    cols = ["point", "frames", "eta", "Z", "P_R", "P_3", "R_not3", "3_notR", "size_R", "R_in_3", "c3_in_R",
            "stress_ratio", "floppy"]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for row in point_rows(sd):
        if "skip" in row:
            print(f"| {row['point']} | {row['skip']} |")
            continue
        print("| " + " | ".join(f"{row[c]:.3g}" if isinstance(row.get(c), float) else str(row.get(c, "—"))
                                for c in cols) + " |")
    print()
    for line in onsets(sd) + floppy_vs_z(sd) + lifetimes(sd):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
