"""Which rates get the second packing: the stage-1 cut of the production study written down as a
rule and applied to the seed-1 points (docs/study.md §4, "Cost and the design cut").

    .venv/bin/python study/stage1.py study/data/paper [study/paper.toml] [--part=paper] [--budget=HOURS]

The sweep file lists a second packing (seed 2) at every fine-grid rate; the cut keeps, per φ,
the candidates (the sweep file's seed-2 rates of that φ) within one grid step of a rate where
something decides a headline, measured on the seed-1 points of the folder:

* ⟨Z⟩ within [1, 3]: the frictional network builds up (Figs. 2, 4, 6);
* the two rates bracketing the steepest rise of ln η_r per ln γ̇ (the jump, Figs. 2, 4);
* the 3-core onset (``core_onset_rate``: present in ≥ 5 % of the frames; findings 14, 15);
* the χ_σ peak (``stress_susceptibility``; findings 14, 15; Fig. 19).

"One grid step" is a neighbour in the candidates' own rate list. Prints per φ the rates kept
and why, the strain and the expected wall time (``shearnet.sweep.budget.cost_per_strain``, the
estimate ``--end-by`` starts points by: the slower of the finished neighbours in rate at that φ),
and the ``[[sweep.part]]`` tables to replace the seed-2 parts
of the sweep file with.

``--budget=HOURS`` cuts the kept rates to that many worker-hours, by tier (``tier``): first the
rates that decide a headline themselves (the jump's bracket, the onset, the peak), then their
grid neighbours, then the ⟨Z⟩ window; within the tier that does not fit whole, the cheapest
first. The rates cut are printed with their tier; rates whose seed 2 is already in the folder are
neither kept nor counted.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from shearnet.analysis.sweep_measures import core_onset_rate, rate_of_max, stress_susceptibility
from shearnet.plots import data as D
from shearnet.sweep.budget import cost_per_strain, known_costs
from shearnet.sweep.spec import load_sweep

Z_WINDOW = (1.0, 3.0)
ROOT = Path(__file__).resolve().parents[1]


def reasons(rate, Z, eta, onset: float, peak: float) -> dict[float, list[str]]:
    """{measured rate: why it decides a headline} for one φ's seed-1 points (sorted by rate)."""
    rate, Z, eta = (np.asarray(v, float) for v in (rate, Z, eta))
    out: dict[float, list[str]] = {}
    for r, z in zip(rate, Z):
        if Z_WINDOW[0] <= z <= Z_WINDOW[1]:
            out.setdefault(float(r), []).append(f"⟨Z⟩ = {z:.2f}")
    if len(rate) > 1:
        slope = np.diff(np.log(eta)) / np.diff(np.log(rate))
        j = int(np.nanargmax(slope))
        for r in rate[j:j + 2]:
            out.setdefault(float(r), []).append(f"η_r jump {rate[j]:g}–{rate[j + 1]:g} (slope {slope[j]:.2f})")
    for r, what in ((onset, "3-core onset"), (peak, "χ_σ peak")):
        if math.isfinite(r):
            out.setdefault(float(r), []).append(what)
    return out


def keep(candidates, decided: dict[float, list[str]]) -> dict[float, list[str]]:
    """The candidate rates within one step of the candidate grid of a decided rate: a decided
    rate off the grid keeps the candidates on either side of it (and a candidate equal to it)."""
    grid = sorted(float(c) for c in candidates)
    out: dict[float, list[str]] = {}
    for r, why in decided.items():
        i = int(np.searchsorted(grid, r - 1e-12))  # first candidate ≥ r
        on = i < len(grid) and math.isclose(grid[i], r, rel_tol=1e-9)
        near = [i - 1, i, i + 1] if on else [i - 1, i]
        for k in near:
            if 0 <= k < len(grid):
                out.setdefault(grid[k], []).extend(why if on and k == i else [f"next to {r:g} ({', '.join(why)})"])
    return dict(sorted(out.items()))


HEADLINES = ("η_r jump", "3-core onset", "χ_σ peak")


def tier(why: list[str]) -> int:
    """0: the rate decides a headline itself; 1: it is a grid neighbour of one; 2: only the ⟨Z⟩
    window (or a neighbour of it) keeps it."""
    def one(w: str) -> int:
        head = any(h in w for h in HEADLINES)
        return 2 if not head else (1 if w.startswith("next to") else 0)
    return min(one(w) for w in why)


def cut(kept: list[tuple[float, float, list[str], float]], budget: float):
    """Split ``[(φ, γ̇, why, seconds)]`` into (chosen, dropped) within ``budget`` seconds: whole
    tiers in order while they fit, the tier that does not fit cheapest first (ties by φ, γ̇)."""
    order = sorted(kept, key=lambda k: (tier(k[2]), k[3], k[0], k[1]))
    chosen, dropped, spent = [], [], 0.0
    for k in order:
        if spent + k[3] <= budget and not dropped:
            chosen.append(k)
            spent += k[3]
        else:
            dropped.append(k)
    return chosen, dropped


def main(argv: list[str]) -> int:
    opts = dict(a[2:].split("=", 1) for a in argv if a.startswith("--") and "=" in a)
    args = [a for a in argv if not a.startswith("--")]
    if not args or set(opts) - {"part", "budget"}:
        print(__doc__)
        return 2
    part = opts.get("part")
    budget = float(opts["budget"]) * 3600 if "budget" in opts else math.inf
    spec = load_sweep(Path(args[1]) if len(args) > 1 else ROOT / "study" / "paper.toml")
    sd = D.load_sweep_dir(Path(args[0]), min_frames=20, part=part)
    print(f"{sd.name}: {sd.n_done} of {sd.n_planned} points finished")
    second = [p for p in spec.points if p.seed == 2 and (part is None or p.label == part)]
    strain = {(round(p.phi, 6), round(p.rate, 9)): p.strain for p in second}
    label = part or (second[0].label if second else "")
    index_rows = known_costs(Path(args[0]))  # what the sweep's --end-by costs points by
    kept_all = []  # (φ, γ̇, why, expected seconds)
    for phi, items in sd.by_phi().items():
        items = [t for t in items if 1 in t[1].get("seeds", [t[1].get("seed")])]
        cands = sorted({p.rate for p in second if math.isclose(p.phi, phi, abs_tol=1e-9)})
        if not cands or len(items) < 2:
            print(f"φ = {phi:g}: {len(items)} seed-1 rate(s), {len(cands)} candidate(s): nothing to decide")
            continue
        rate = [p.rate for p, _, _ in items]
        Z = [a["Z"] for _, _, a in items]
        eta = [a["viscosity"] for _, _, a in items]
        chi = stress_susceptibility(np.array(rate), np.array([a["stress"] for _, _, a in items]))
        onset = core_onset_rate(D.summaries(items), k=3)[0]
        kept = keep(cands, reasons(rate, Z, eta, onset, rate_of_max(np.array(rate), chi)))
        done = sorted(p.rate for p, r, _ in items if 2 in r.get("seeds", [r.get("seed")]))
        print(f"φ = {phi:g}: {len(kept)} of {len(cands)} candidates (seed-1 rates {rate})"
              + (f"; seed 2 done at {done}" if done else ""))
        for r, why in kept.items():
            if any(math.isclose(r, d, rel_tol=1e-9) for d in done):
                continue
            wps = cost_per_strain(index_rows, label, phi, r)
            kept_all.append((phi, r, why, strain.get((round(phi, 6), round(r, 9)), math.nan)
                             * (math.nan if wps is None else wps)))
    chosen, dropped = cut([k for k in kept_all if math.isfinite(k[3])], budget)
    unknown = [k for k in kept_all if not math.isfinite(k[3])]
    for title, rows in (("kept", chosen + unknown), ("cut by the budget", dropped)):
        if rows:
            print(f"\n{title}:")
        for phi, r, why, sec in sorted(rows, key=lambda k: (k[0], k[1])):
            cost = f"≈ {sec / 60:.0f} min" if math.isfinite(sec) else "cost not measured yet"
            print(f"  φ = {phi:g}, {r:g} (tier {tier(why)}): {'; '.join(why)}; {cost}")
    total = sum(k[3] for k in chosen)
    print(f"\nexpected: {total / 3600:.1f} worker-hours at the finished points' costs"
          + (f" (budget {budget / 3600:g})" if math.isfinite(budget) else "")
          + (f"; {len(unknown)} point(s) without a measured cost not counted" if unknown else "") + "\n")
    for phi in sorted({k[0] for k in chosen + unknown}):
        rates = sorted(k[1] for k in chosen + unknown if k[0] == phi)
        strains = sorted({strain[(round(phi, 6), round(r, 9))] for r in rates})
        print(f'[[sweep.part]]\nlabel = "{label}"\nphi = [{phi:g}]\nrate = [{", ".join(f"{r:g}" for r in rates)}]\n'
              f"seed = [2]\nstrain = {strains[0]:g}\nstage = 1\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
