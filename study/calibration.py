"""The calibration pilot's markers per part, beside the paper's values (docs/calibration.md).

    .venv/bin/python study/calibration.py [runs/calibration | study/data/calibration]

Reads a sweep folder of ``study/calibration.toml`` (the run files or their compact copies,
``python -m shearnet.sweep.compact``) and prints markdown tables: per point the averages after
the transient (averaging rule of shearnet.analysis.run), with the largest overlap seen; per part
and φ the paper's markers (docs/paper.md): the DST jump (the pair of neighbouring rates with the
largest viscosity ratio), ⟨Z⟩ above it, ⟨n⟩ and ⟨Z_net⟩ at the paper's reference rates
(interpolated linearly in the rate between the two measured rates that bracket it), the largest
frictional degree, and σ̄³/σ̄² (paper Eq. 2) over the frames of the first point with a 3-core;
per (φ, γ̇) where a variant ran, every run beside the base part's seed-1 run with the distance
in combined block errors (:func:`variants`).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: the paper's values (docs/paper.md: Figs. 1, 4, 6, 17-19)
PAPER = {"max_degree": "8", "n(0.54, 0.03)": "≈ 0.1", "Z_net = 1 at": "γ̇ ≈ 0.02", "DST window (0.56)": "0.02–0.033",
         "Z after jump (0.56)": "≈ 3", "σ̄³/σ̄² (DST)": "≈ 10"}


def _interp(rate: np.ndarray, y: np.ndarray, at: float) -> float:
    """y at ``at``, linear between the measured rates that bracket it (NaN outside)."""
    if len(rate) < 2 or not rate.min() <= at <= rate.max():
        return math.nan
    return float(np.interp(at, rate, y))


def _crossing(rate: np.ndarray, y: np.ndarray, level: float) -> float:
    """The rate where y first reaches ``level`` (linear between neighbouring rates; NaN if never)."""
    for k in range(1, len(rate)):
        if y[k - 1] < level <= y[k]:
            return float(rate[k - 1] + (level - y[k - 1]) * (rate[k] - rate[k - 1]) / (y[k] - y[k - 1]))
    return math.nan


def max_overlap(p) -> float:
    """The largest overlap over the averaged samples, −min ξ (ξ = 2r/(a_i + a_j) − 2, /rheology/min_gap)."""
    from shearnet.io.hdf5 import open_run

    worst = math.nan
    for run in p.members:  # a state point pooled from seeds: the largest over its runs
        with open_run(run.path, live=True) as rd:
            g = np.asarray(rd.rheology("min_gap"), float)
            s = np.asarray(rd.rheology("strain"), float)
        sel = s >= run.discard - 1e-12
        if sel.any():
            worst = float(np.nanmax([worst, -np.nanmin(g[sel])]))
    return worst


def core_stress_ratio(p) -> float:
    """⟨σ̄³⟩/⟨σ̄²⟩ (paper Eq. 2, Figs. 17-19), each mean over the frames where its group exists
    (the paper's P(σ̄^k) over the run): the one definition, ``findings16.stress_ratio``."""
    from findings16 import stress_ratio  # study/ is this script's folder (sys.path[0])

    return stress_ratio(p).value


def load_parts(out: Path, min_frames: int = 20) -> dict:
    """label → the part's loaded points (``plots.data.SweepData``), parts without data left out."""
    from shearnet.errors import ConfigError
    from shearnet.plots import data as D
    from shearnet.sweep.driver import read_index

    parts = {}
    for label in sorted({r.get("label", "") for r in read_index(out)["points"]}):
        try:
            parts[label] = D.load_sweep_dir(out, min_frames=min_frames, part=label)
        except ConfigError:  # a part with no data yet
            continue
    return parts


def main() -> int:
    from shearnet.analysis.sweep_measures import ONSET_PRESENCE
    from shearnet.plots import data as D

    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "runs" / "calibration"
    parts = load_parts(out)
    print("| part | φ | γ̇ | strain | η_r | ⟨Z⟩ | ⟨n⟩ | ⟨Z_net⟩ | ⟨f_3⟩ | max Z_i | max overlap |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    markers = []
    for label, sd in parts.items():
        by_phi = sd.by_phi()
        # one row per run (seed-to-seed spread), in index order within a rate; the markers pool seeds
        for run, r, a in sorted(zip(sd.points, sd.rows, sd.averages), key=lambda t: (D.key(t[0].phi), t[0].rate)):
            phi = D.key(run.phi)
            several = any(len(q.members) > 1 for q, _, _ in by_phi[phi])
            who = f"{label} (seed {r.get('seed', 1)})" if several else label
            print(f"| {who} | {phi:g} | {run.rate:g} | {run.strain.max():.2f}"
                  f"{'' if run.complete else ' (running)'} | "
                  f"{a['viscosity']:.3g} ± {a['viscosity_err']:.2g} | {a['Z']:.3g} | {a['n']:.3g} | "
                  f"{a['Z_net']:.3g} | {a['core3']:.3g} | {a['max_degree']} | {max_overlap(run):.3f} |")
        for phi, items in by_phi.items():
            seeds = sorted({int(x) for _, r, _ in items for x in r.get("seeds", [r.get("seed", 1)])})
            rate = np.array([p.rate for p, _, _ in items])
            eta = np.array([a["viscosity"] for _, _, a in items])
            Z = np.array([a["Z"] for _, _, a in items])
            n = np.array([a["n"] for _, _, a in items])
            znet = np.array([a["Z_net"] for _, _, a in items])
            jump, z_after = "—", math.nan
            if len(rate) > 1:
                k = int(np.argmax(eta[1:] / eta[:-1])) + 1
                jump = f"{rate[k - 1]:g}–{rate[k]:g} (×{eta[k] / eta[k - 1]:.2g})"
                z_after = float(np.mean(Z[k:]))
            first3 = next((p for p, _, a in items if a["presence3"] >= ONSET_PRESENCE), None)  # the 3-core onset
            markers.append((label, phi, seeds, jump, z_after, _interp(rate, n, 0.03), _crossing(rate, znet, 1.0),
                            max(a["max_degree"] for _, _, a in items),
                            core_stress_ratio(first3) if first3 is not None else math.nan,
                            first3.rate if first3 is not None else math.nan))
    print()
    print("| part | φ | seeds | largest η_r jump between rates | ⟨Z⟩ above it | ⟨n⟩ at γ̇ = 0.03 | γ̇ at ⟨Z_net⟩ = 1 | "
          "max Z_i | σ̄³/σ̄² at the first 3-core (γ̇) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for label, phi, seeds, jump, z_after, n03, zc, dmax, ratio, r3 in markers:
        print(f"| {label} | {phi:g} | {','.join(map(str, seeds))} | {jump} | {z_after:.3g} | {n03:.3g} | {zc:.3g} | {dmax} | "
              f"{ratio:.3g} ({r3:g}) |")
    print("| paper | | | " + " | ".join(PAPER[k] for k in ("DST window (0.56)", "Z after jump (0.56)", "n(0.54, 0.03)",
                                                        "Z_net = 1 at", "max_degree", "σ̄³/σ̄² (DST)")) + " |")
    print()
    variants(out, parts=parts)
    return 0


#: the variants (plain bound, dashpot, seed 2) are compared with this part's seed-1 run
BASE_PART = "kn2e5"


def variants(out: Path, min_frames: int = 20, parts: dict | None = None) -> None:
    """Every run at a (φ, γ̇) where the variants ran, beside the base part's seed-1 run there:
    η_r and ⟨Z⟩ with block errors and their distance from the base in combined errors
    (z = Δ / √(δ² + δ_base²); block errors of 10 blocks, correlations within a block ignored).
    ``parts``: the folder's parts already loaded by :func:`load_parts`."""
    from shearnet.plots import data as D

    parts = load_parts(out, min_frames) if parts is None else parts
    runs = [(label, r.get("seed", 1), p, a) for label, sd in parts.items()
            for p, r, a in zip(sd.points, sd.rows, sd.averages)]
    states = sorted({(D.key(p.phi), p.rate) for lab, _, p, _ in runs if lab != BASE_PART})
    print(f"| φ | γ̇ | run | η_r | z(η_r) vs {BASE_PART} seed 1 | ⟨Z⟩ | z(⟨Z⟩) | ⟨n⟩ | max Z_i | σ̄³/σ̄² | largest overlap |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for phi, rate in states:
        here = [t for t in runs if D.key(t[2].phi) == phi and math.isclose(t[2].rate, rate)]
        base = next((a for lab, seed, _, a in here if lab == BASE_PART and int(seed) == 1), None)
        for lab, seed, p, a in sorted(here, key=lambda t: (t[0] != BASE_PART, t[0], int(t[1]))):
            def z(k):
                if base is None or (lab == BASE_PART and int(seed) == 1):
                    return "—"
                d = math.hypot(a[k + "_err"], base[k + "_err"])
                return f"{(a[k] - base[k]) / d:+.1f}" if d > 0 else "—"
            ratio = core_stress_ratio(p) if a["presence3"] > 0 else math.nan
            print(f"| {phi:g} | {rate:g} | {lab} seed {seed} | {a['viscosity']:.3g} ± {a['viscosity_err']:.2g} | "
                  f"{z('viscosity')} | {a['Z']:.3g} ± {a['Z_err']:.2g} | {z('Z')} | {a['n']:.3g} | {a['max_degree']} | "
                  f"{ratio:.3g} | {max_overlap(p):.3f} |")


if __name__ == "__main__":
    sys.exit(main())
