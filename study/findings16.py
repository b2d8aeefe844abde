"""The paper's sixteen checkable findings against a sweep folder, as one markdown table
(docs/study.md §5; issue 13 item 6).

    .venv/bin/python study/findings16.py SWEEP_DIR [--part=LABEL]

One row per finding: # | finding (paper §/Fig.) | paper value | ours [95 % interval] | verdict.
Each row is one small function (``row_*``) whose docstring quotes the paper and whose
``criterion`` states the numeric test; the list of criteria is printed under the table.
Everything comes from the folder's run files alone (compact copies suffice), through
shearnet.plots.data, shearnet.analysis.statistics and shearnet.analysis.sweep_measures.

Common rules (docs/study.md §4b):
* intervals: moving-block bootstrap, 95 % percentile (``block_bootstrap``; several runs at once:
  ``joint_block_bootstrap``); bimodal = the stated test of ``bimodality`` (ΔBIC > 10,
  Ashman's D > 2 and Hartigan's dip test p < 0.05 on decorrelated samples; fewer than 10 of them: undecided);
* "≈ x" (a value the paper reads off a figure) agrees when our interval meets
  [x / APPROX, x · APPROX], APPROX = 1.25;
* a φ or rate the paper quotes and the sweep lacks: the nearest one is taken and named in the
  row; a rate more than a factor RATE_FACTOR = 1.5 away, or a φ more than PHI_TOL = 0.005 away,
  makes the row (or that φ's part of it) "not measurable here";
* the paper's φ = 0.54 is CST and its φ ≥ 0.55 DST (§II, §V): a sweep φ within PHI_TOL of
  0.54 stands for CST, a φ ≥ 0.55 − PHI_TOL for DST.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from shearnet.analysis.statistics import Interval, bimodality, block_bootstrap, joint_block_bootstrap
from shearnet.analysis.sweep_measures import core_onset_rate, rate_of_max, stress_susceptibility, stress_susceptibility_err
from shearnet.errors import ConfigError
from shearnet.plots import data as D

APPROX = 1.25
RATE_FACTOR = 1.5
PHI_TOL = 0.005 + 1e-9
CST_PHI, DST_PHI_MIN = 0.54, 0.55
AGREES, DIFFERS, NOT_MEASURABLE = "agrees", "differs", "not measurable here"


@dataclass
class Row:
    finding: str
    paper: str
    criterion: str
    ours: str = ""
    verdict: str = ""


# ------------------------------------------------------------------ helpers
def iv_str(iv: Interval, fmt: str = ".3g") -> str:
    if not math.isfinite(iv.value):
        return "n/a"
    return f"{iv.value:{fmt}} [{iv.lo:{fmt}}, {iv.hi:{fmt}}]"


def approx(iv: Interval, x: float) -> bool:
    """The 'agrees' test of a paper value '≈ x': our 95 % interval meets [x/APPROX, x·APPROX]."""
    return math.isfinite(iv.value) and iv.hi >= x / APPROX and iv.lo <= x * APPROX


def num(x: float) -> str:
    return f"{x:g}" if math.isfinite(x) else "none"


def label(p, frames: bool = True) -> str:
    """"φ=… γ̇=… (K frames)"; a state point pooled from several seeds says how many."""
    s = f"φ={D.key(p.phi):g} γ̇={p.rate:g}"
    seeds = f"{len(p.runs)} seeds" if p.runs else ""
    what = ", ".join(x for x in (seeds, f"{int(p.fsel.sum())} frames" if frames else "") if x)
    return s + (f" ({what})" if what else "")


def nearest_phi(sd: D.SweepData, target: float) -> tuple[float | None, str]:
    """The sweep's φ closest to the paper's ``target`` (ties: the larger), with a note, or None
    and the reason when it is more than PHI_TOL away."""
    phis = sd.phis
    best = min(phis, key=lambda f: (abs(f - target), -f))
    if abs(best - target) > PHI_TOL:
        return None, f"needs φ = {target:g} (sweep has {', '.join(f'{f:g}' for f in phis)})"
    return best, "" if abs(best - target) < 1e-9 else f"no φ = {target:g}: nearest {best:g}"


def nearest_rate(items, target: float):
    """(point, averages, note) of the rate closest to ``target`` in ratio, or (None, None,
    reason) when no rate lies within a factor RATE_FACTOR."""
    p, _, a = min(items, key=lambda t: abs(math.log(t[0].rate / target)))
    if abs(math.log(p.rate / target)) > math.log(RATE_FACTOR):
        return None, None, f"no rate within ×{RATE_FACTOR:g} of {target:g}: nearest {p.rate:g}"
    return p, a, "" if math.isclose(p.rate, target, rel_tol=1e-9) else f"no rate at {target:g}: nearest {p.rate:g}"


def regime(phi: float) -> str | None:
    if abs(phi - CST_PHI) <= PHI_TOL:
        return "CST"
    if phi >= DST_PHI_MIN - PHI_TOL:
        return "DST"
    return None


def combine(parts: list[tuple[str, str, str]]) -> str:
    """One verdict from per-φ (or per-part) verdicts (who, status, reason): differs if any part
    differs; agrees if every part agrees; agrees where measurable when the rest cannot be
    measured; not measurable when none can."""
    st = [s for _, s, _ in parts]
    def lst(which):
        return "; ".join(f"{w}: {r}" if r else w for w, s, r in parts if s == which)
    if DIFFERS in st:
        out = f"**{DIFFERS}** ({lst(DIFFERS)})"
        if AGREES in st:
            out += f"; agrees at {lst(AGREES)}"
    elif st and all(s == AGREES for s in st):
        return f"**{AGREES}**" + (f" ({lst(AGREES)})" if any(r for _, _, r in parts) else "")
    elif AGREES in st:
        out = f"**{AGREES}** where measurable ({lst(AGREES)})"
    else:
        return f"**{NOT_MEASURABLE}** ({lst(NOT_MEASURABLE)})"
    if NOT_MEASURABLE in st:
        out += f"; {NOT_MEASURABLE}: {lst(NOT_MEASURABLE)}"
    return out


def series(p, name: str) -> np.ndarray:
    return np.asarray(p.net.series(name), float)[p.fsel]


def core3(p) -> np.ndarray:
    """Per frame (after the transient): fraction of particles in the 3-core (coreness ≥ 3)."""
    return p.net.core_fraction[p.fsel][:, 3] if p.net.kmax >= 3 else np.zeros(int(p.fsel.sum()))


def shell(p, k: int, name: str = "f_k") -> np.ndarray | None:
    """Per frame (after the transient): the k-shell fraction of ``f_k`` (the LCC's, §IV) or of
    ``f_k_network`` (the whole network's); None for a file analysed before ``name`` existed
    (``shearnet analyze RUN.h5 --add`` adds it)."""
    if name not in p.net.data:
        return None
    fk = np.asarray(p.net.series(name), float)[p.fsel]
    return fk[:, k] if fk.shape[1] > k else np.zeros(len(fk))


def bimodal_verdict(x: np.ndarray) -> tuple[bool | None, str]:
    """(True / False / None = undecided, text) of the stated bimodality test."""
    try:
        bm = bimodality(x)
    except ConfigError as exc:
        return None, f"undecided ({str(exc).split(';')[0]})"
    return bm.bimodal, f"{'bimodal' if bm.bimodal else 'unimodal'} (ΔBIC {bm.delta_bic:.3g}, D {bm.ashman_d:.2g}, dip p {bm.dip_p:.2g})"


def ln_stress(p) -> np.ndarray:
    s = np.asarray(p.stress, float)[p.rsel]
    return np.log(s) if np.all(s > 0) else s


def falling_steps(rate, iv: list[Interval]) -> list[str]:
    """Consecutive rates where the quantity falls for sure (upper bound below the lower bound before)."""
    return [f"{rate[i]:g}→{rate[i + 1]:g}" for i in range(len(iv) - 1) if iv[i + 1].hi < iv[i].lo]


# ------------------------------------------------------------------ the sixteen rows
def row_sigmoidal(sd) -> Row:
    """§III A, Fig. 2: "While ⟨n⟩ and ⟨Z⟩ follow simple sigmoidal trends"; ⟨Z⟩ "saturates as
    γ̇ → ∞, with increasing saturation values for larger φ"."""
    r = Row("⟨n⟩ and ⟨Z⟩ sigmoidal in γ̇ (§III A, Figs. 2, 6)", "rise from 0 and saturate, every φ",
            "at every φ with ≥ 3 rates: no consecutive rates where ⟨Z⟩ or ⟨n⟩ falls for sure (upper bound "
            "below the previous lower bound), and the last ⟨Z⟩ step (per ln γ̇) smaller than the steepest one "
            "(levelling off)")
    ours, parts = [], []
    for phi, items in sd.by_phi().items():
        rate = np.array([p.rate for p, _, _ in items])
        if len(rate) < 3:
            parts.append((f"φ={phi:g}", NOT_MEASURABLE, f"{len(rate)} rate(s), a sigmoid needs ≥ 3"))
            zs = ", ".join(f"{p.rate:g}: {iv_str(block_bootstrap(series(p, 'Z')))}" for p, _, _ in items)
            ours.append(f"φ={phi:g}: ⟨Z⟩ {zs}")
            continue
        ivZ = [block_bootstrap(series(p, "Z")) for p, _, _ in items]
        ivn = [block_bootstrap(series(p, "n")) for p, _, _ in items]
        z = np.array([i.value for i in ivZ])
        slope = np.diff(z) / np.diff(np.log(rate))
        falls = [f"⟨Z⟩ {x}" for x in falling_steps(rate, ivZ)] + [f"⟨n⟩ {x}" for x in falling_steps(rate, ivn)]
        level = slope[-1] < slope.max()
        ours.append(f"φ={phi:g}: ⟨Z⟩ = " + ", ".join(f"{x:.3g}" for x in z) + f" at γ̇ = {', '.join(f'{x:g}' for x in rate)}")
        if falls:
            parts.append((f"φ={phi:g}", DIFFERS, "falls: " + ", ".join(falls)))
        elif not level:
            parts.append((f"φ={phi:g}", DIFFERS, "still steepening at the highest rate (no saturation seen)"))
        else:
            parts.append((f"φ={phi:g}", AGREES, ""))
    r.ours, r.verdict = "; ".join(ours), combine(parts)
    return r


def row_cst_dst(sd) -> Row:
    """§II: "φ = 0.54 and 0.56 clearly exhibiting CST and DST, respectively"; §III A, Fig. 4: "The DST
    condition again displays temporal coexistence of two values"; §IV A: at φ = 0.56, γ̇ = 0.0218,
    "the system-average stress splitting into two sub-distributions"."""
    r = Row("CST at φ = 0.54, DST at φ = 0.56 (§II, Figs. 2, 4, 19)", "CST at 0.54, DST at 0.56",
            "thickening: η_r at the highest rate > 2 × η_r at the lowest (≥ 2 rates); DST: the per-sample ln σ is "
            "bimodal by the stated test at some rate; CST: thickening and no rate bimodal (undecided rates "
            "leave it open)")
    ours, parts = [], []
    for target, want in ((0.54, "CST"), (0.56, "DST")):
        phi, note = nearest_phi(sd, target)
        if phi is None:
            parts.append((f"φ={target:g}", NOT_MEASURABLE, note))
            continue
        who = f"φ={target:g}" + (f" ({note})" if note else "")
        items = sd.by_phi()[phi]
        eta = [a["viscosity"] for _, _, a in items]
        bm = [(p, *bimodal_verdict(ln_stress(p))) for p, _, _ in items]
        ours.append(f"φ={phi:g}: η_r {' → '.join(f'{e:.3g}' for e in eta)} at γ̇ "
                    f"{', '.join(f'{p.rate:g}' for p, _, _ in items)}; ln σ: "
                    + ", ".join(f"{p.rate:g} {t}" for p, _, t in bm))
        if len(items) < 2:
            parts.append((who, NOT_MEASURABLE, "one rate: no flow curve"))
            continue
        thick = eta[-1] > 2 * eta[0]
        two = [p.rate for p, b, _ in bm if b]
        open_ = [p.rate for p, b, _ in bm if b is None]
        if want == "DST":
            status = AGREES if thick and two else DIFFERS if not thick or not open_ else NOT_MEASURABLE
            reason = (f"two stress states at γ̇ = {', '.join(map(str, two))}" if status == AGREES else
                      "no thickening" if not thick else
                      f"no rate bimodal, ln σ undecided at γ̇ = {', '.join(map(str, open_))} (runs too short)"
                      if status == NOT_MEASURABLE else "no rate with two stress states")
        else:
            status = DIFFERS if (two or not thick) else NOT_MEASURABLE if open_ else AGREES
            reason = (f"two stress states at γ̇ = {', '.join(map(str, two))}" if two else "no thickening"
                      if not thick else f"ln σ undecided at γ̇ = {', '.join(map(str, open_))}" if open_ else "")
        parts.append((who, status, reason))
    r.ours, r.verdict = "; ".join(ours) or "—", combine(parts)
    return r


PAPER_WINDOW = (0.02, 0.033)


def jump_bracket(items) -> tuple[float, float, float, float]:
    """(lower rate, upper rate, ⟨Z⟩ below, ⟨Z⟩ above) of the consecutive rates with the steepest
    ⟨Z⟩ rise per ln γ̇ — per ln γ̇, as row 1 and study/stage1.py, because the largest plain step
    favours a wide gap of an uneven grid (0.01 → 0.017 over the fine 0.017 → 0.019)."""
    rate = np.array([p.rate for p, _, _ in items])
    z = np.array([a["Z"] for _, _, a in items])
    i = int(np.argmax(np.diff(z) / np.diff(np.log(rate))))
    return float(rate[i]), float(rate[i + 1]), float(z[i]), float(z[i + 1])


def row_dst_window(sd) -> Row:
    """§III A, Fig. 3: at φ = 0.56 "P(n) is bimodal in the transitional region 0.02 < γ̇ < 0.033";
    Fig. 4: "a jump from Z ≈ 0.5 to Z ≈ 3 occurs over a narrow range of 0.022 ≤ γ̇ ≤ 0.028"."""
    r = Row("DST window at φ = 0.56: where Z jumps / two states coexist (§III A, Figs. 3–4)",
            "0.02 < γ̇ < 0.033 (Z jump within 0.022–0.028)",
            "our window = the rates with bimodal per-frame Z (stated test); agrees if every one lies in "
            "[0.02, 0.033]; with none decided, the bracket of the steepest ⟨Z⟩ rise per ln γ̇ (≥ 2 rates) must overlap it")
    phi, note = nearest_phi(sd, 0.56)
    if phi is None:
        r.ours, r.verdict = "—", combine([("φ=0.56", NOT_MEASURABLE, note)])
        return r
    items = sd.by_phi()[phi]
    bm = [(p, *bimodal_verdict(series(p, "Z"))) for p, _, _ in items]
    two = [p.rate for p, b, _ in bm if b]
    r.ours = f"φ={phi:g}{' (' + note + ')' if note else ''}: P(Z) " + ", ".join(f"{p.rate:g} {t}" for p, _, t in bm)
    lo, hi = PAPER_WINDOW
    if two:
        ok = all(lo <= x <= hi for x in two)
        r.verdict = combine([(f"φ={phi:g}", AGREES if ok else DIFFERS, f"two states at γ̇ = {', '.join(map(str, two))}")])
        return r
    if len(items) < 2:
        r.verdict = combine([(f"φ={phi:g}", NOT_MEASURABLE, "no rate decided bimodal and one rate only: no jump bracket")])
        return r
    a, b, za, zb = jump_bracket(items)
    r.ours += f"; steepest ⟨Z⟩ rise {za:.3g} → {zb:.3g} between γ̇ = {a:g} and {b:g}"
    ok = b > lo and a < hi
    r.verdict = combine([(f"φ={phi:g}", AGREES if ok else DIFFERS, f"jump bracket {a:g}–{b:g} (no rate decided bimodal)")])
    return r


def row_z_after_jump(sd) -> Row:
    """§III A, Fig. 4: at φ = 0.56 "a jump from Z ≈ 0.5 to Z ≈ 3"."""
    r = Row("Z after the DST jump at φ = 0.56 (§III A, Fig. 4)", "≈ 3 (from ≈ 0.5)",
            f"⟨Z⟩ at the rate just above the steepest ⟨Z⟩ rise per ln γ̇ (≥ 2 rates; block-bootstrap interval) is ≈ 3 "
            f"(interval meets [{3 / APPROX:.3g}, {3 * APPROX:.3g}])")
    phi, note = nearest_phi(sd, 0.56)
    if phi is None:
        r.ours, r.verdict = "—", combine([("φ=0.56", NOT_MEASURABLE, note)])
        return r
    items = sd.by_phi()[phi]
    if len(items) < 2:
        p = items[0][0]
        r.ours = f"{label(p)}: ⟨Z⟩ = {iv_str(block_bootstrap(series(p, 'Z')))}"
        r.verdict = combine([(f"φ={phi:g}", NOT_MEASURABLE, "one rate: no jump to be above")])
        return r
    _, b, _, _ = jump_bracket(items)
    p = next(p for p, _, _ in items if p.rate == b)
    iv = block_bootstrap(series(p, "Z"))
    r.ours = f"{label(p)}{' (' + note + ')' if note else ''}: ⟨Z⟩ = {iv_str(iv)}"
    r.verdict = combine([(f"φ={phi:g}", AGREES if approx(iv, 3.0) else DIFFERS, "")])
    return r


def row_z_of_sigma(sd) -> Row:
    """§III A, Fig. 5: "the frictional contact number is a monotonically increasing function of σ̄ for
    any φ"; §V: "a strictly increasing function of the stress at a given φ"."""
    r = Row("Z(σ̄) monotonic (§III A, Fig. 5; §V)", "increasing, every φ",
            "fraction of consecutive log-spaced stress bins (≥ 5 frames each) where the binned Z does not fall "
            "(D.monotonic_fraction, 2 % tolerance) ≥ 0.9 at every φ; interval from the joint block bootstrap "
            "over the φ's runs")
    zs = D.z_vs_stress(sd)
    ours, parts = [], []
    for phi, d in zs.items():
        runs = [np.column_stack([d["stress"][d["rate"] == x], d["Z"][d["rate"] == x]]) for x in np.unique(d["rate"])]
        def frac(rs):
            both = np.concatenate(rs)
            return D.monotonic_fraction(both[:, 0], both[:, 1])
        iv = joint_block_bootstrap(runs, frac, n_boot=200)
        ours.append(f"φ={phi:g} ({len(d['Z'])} frames, {len(runs)} rates): {iv_str(iv, '.2f')}")
        if not math.isfinite(iv.value):
            parts.append((f"φ={phi:g}", NOT_MEASURABLE, "too few populated stress bins"))
        else:
            parts.append((f"φ={phi:g}", AGREES if iv.value >= 0.9 else DIFFERS, ""))
    r.ours, r.verdict = "; ".join(ours), combine(parts)
    return r


def row_max_degree(sd) -> Row:
    """§III A, Fig. 1: "an exponential decay towards Z_i = 8, which is the largest value observed for
    all γ̇ and φ considered in this study"."""
    r = Row("maximum frictional degree (§III A, Fig. 1; §IV)", "Z_i = 8",
            "the largest Z_i of any frame of any point = 8; > 8 differs; < 8 differs only if the sweep reached "
            "the thickened state (some ⟨Z⟩ ≥ 3), else not measurable")
    mx = max(a["max_degree"] for a in sd.averages)
    at = [label(p, frames=False) for p, a in zip(sd.points, sd.averages) if a["max_degree"] == mx]
    r.ours = f"{mx} (at {', '.join(at)}; over {sum(int(p.fsel.sum()) for p in sd.points)} frames of {len(sd.points)} points)"
    zmax = max(a["Z"] for a in sd.averages)
    if mx == 8:
        r.verdict = f"**{AGREES}**"
    elif mx > 8:
        r.verdict = f"**{DIFFERS}** ({mx} > 8)"
    elif zmax >= 3:
        r.verdict = f"**{DIFFERS}** ({mx} < 8 with thickened points)"
    else:
        r.verdict = f"**{NOT_MEASURABLE}** (max ⟨Z⟩ = {zmax:.3g} < 3: no thickened point, where the paper's 8 occurs)"
    return r


def row_onset(sd) -> Row:
    """§III A, Fig. 1: "For φ = 0.54 at the lowest shear rate displayed, γ̇ = 0.03, approximately 10% of
    the particles have either one or two contacts, and for φ = 0.56 particles with frictional contacts
    are less than 5% of the total for the lowest shear rate, γ̇ = 0.015"."""
    r = Row("network onset: particles with 1–2 contacts at φ = 0.54, γ̇ = 0.03; frictional particles at "
            "φ = 0.56, γ̇ = 0.015 (§III A, Fig. 1)", "≈ 0.10; < 0.05",
            f"φ = 0.54: per-frame fraction of particles with Z_i ∈ {{1, 2}} ≈ 0.1 (interval meets "
            f"[{0.1 / APPROX:.3g}, {0.1 * APPROX:.3g}]); φ = 0.56: ⟨n⟩ upper bound < 0.05 agrees, lower bound ≥ 0.05 "
            "differs (measured at a higher rate than 0.015 only a met bound counts: ⟨n⟩ rises with γ̇), else not "
            "measurable")
    ours, parts = [], []
    for target, rate in ((0.54, 0.03), (0.56, 0.015)):
        phi, note = nearest_phi(sd, target)
        who = f"φ={target:g}"
        if phi is None:
            parts.append((who, NOT_MEASURABLE, note))
            continue
        p, _, rnote = nearest_rate(sd.by_phi()[phi], rate)
        notes = ", ".join(x for x in (note, rnote) if x)
        if p is None:
            parts.append((who, NOT_MEASURABLE, rnote))
            continue
        if target == 0.54:
            deg = p.net.degree[p.fsel]
            iv = block_bootstrap(((deg == 1) | (deg == 2)).mean(axis=1))
            ours.append(f"{label(p)}: P(Z_i ∈ {{1,2}}) = {iv_str(iv)} (⟨n⟩ = {iv_str(block_bootstrap(series(p, 'n')))})")
            parts.append((who, AGREES if approx(iv, 0.1) else DIFFERS, notes))
        else:
            iv = block_bootstrap(series(p, "n"))
            ours.append(f"{label(p)}: ⟨n⟩ = {iv_str(iv)}")
            # ⟨n⟩ rises with γ̇: a bound met at a higher rate holds at 0.015, one broken at a higher rate says nothing
            st = AGREES if iv.hi < 0.05 else DIFFERS if iv.lo >= 0.05 else NOT_MEASURABLE
            if st == DIFFERS and p.rate > rate:
                st, notes = NOT_MEASURABLE, f"⟨n⟩ ≥ 0.05 at {p.rate:g} > {rate:g}, and ⟨n⟩ rises with γ̇ ({notes})"
            elif st == NOT_MEASURABLE:
                notes = "interval straddles 0.05" + (f", {notes}" if notes else "")
            parts.append((who, st, notes))
    r.ours, r.verdict = "; ".join(ours) or "—", combine(parts)
    return r


def row_pn_bimodal(sd) -> Row:
    """§III A, Fig. 3: "For φ = 0.54, under CST conditions, the distribution has a single maximum value
    for every γ̇. By contrast, for φ = 0.56, under DST conditions, P(n) is bimodal in the transitional
    region 0.02 < γ̇ < 0.033, as seen at γ̇ = 0.024 and 0.026"."""
    r = Row("P(n) bimodal in the DST window (φ = 0.56), unimodal at φ = 0.54 (§III A, Fig. 3)",
            "bimodal at 0.024, 0.026 (φ = 0.56); one maximum at every γ̇ (φ = 0.54)",
            "stated test (bimodality: ΔBIC > 10, D > 2 and dip p < 0.05 on samples one per 2 τ, ≥ 10 of them); φ = 0.56: agrees if "
            "some rate within the window 0.02–0.033 widened by ×1.5 is bimodal, differs if none is and a rate inside "
            "0.02–0.033 is decided unimodal; φ = 0.54: no rate bimodal")
    ours, parts = [], []
    for target in (0.54, 0.56):
        phi, note = nearest_phi(sd, target)
        who = f"φ={target:g}"
        if phi is None:
            parts.append((who, NOT_MEASURABLE, note))
            continue
        items = sd.by_phi()[phi]
        if target == 0.56:
            lo, hi = PAPER_WINDOW
            items = [t for t in items if lo / RATE_FACTOR <= t[0].rate <= hi * RATE_FACTOR]
            if not items:
                parts.append((who, NOT_MEASURABLE, f"no rate within ×{RATE_FACTOR:g} of the window {lo:g}–{hi:g}"))
                continue
        bm = [(p, *bimodal_verdict(series(p, "n"))) for p, _, _ in items]
        ours.append(", ".join(f"{label(p)} {t}" for p, _, t in bm))
        two = [p.rate for p, b, _ in bm if b]
        open_ = [p.rate for p, b, _ in bm if b is None]
        if target == 0.56:
            # a unimodal rate counts against the paper only inside its window proper
            lo, hi = PAPER_WINDOW
            one = [p.rate for p, b, _ in bm if b is False]
            inside = [x for x in one if lo <= x <= hi]
            st = AGREES if two else DIFFERS if inside and not open_ else NOT_MEASURABLE
            reason = (f"bimodal at {', '.join(map(str, two))}" if two else
                      f"unimodal at {', '.join(map(str, inside))}" if st == DIFFERS else
                      f"undecided at {', '.join(map(str, open_))}" if open_ else
                      f"unimodal at {', '.join(map(str, one))}, outside the paper's window {lo:g}–{hi:g}")
        else:
            st = DIFFERS if two else NOT_MEASURABLE if open_ else AGREES
            reason = (f"bimodal at {', '.join(map(str, two))}" if two else
                      f"undecided at {', '.join(map(str, open_))}" if open_ else "")
        parts.append((who + (f" ({note})" if note else ""), st, reason))
    r.ours, r.verdict = "; ".join(ours) or "—", combine(parts)
    return r


def row_znet(sd) -> Row:
    """§III A, Fig. 6: "The ⟨Z_net⟩ curves for all φ values studied nearly overlap up to γ̇ ≈ 0.02 where
    ⟨Z_net⟩ ≈ 1"."""
    r = Row("⟨Z_net⟩ at γ̇ ≈ 0.02, every φ (§III A, Fig. 6)", "≈ 1 for all φ",
            f"at every φ, ⟨Z_net⟩ (Z/n, 0 for empty frames) at the rate nearest 0.02 (within ×{RATE_FACTOR:g}) ≈ 1: "
            f"interval meets [{1 / APPROX:.3g}, {APPROX:.3g}]")
    ours, parts = [], []
    for phi, items in sd.by_phi().items():
        p, _, note = nearest_rate(items, 0.02)
        if p is None:
            parts.append((f"φ={phi:g}", NOT_MEASURABLE, note))
            continue
        iv = block_bootstrap(series(p, "Z_net"))
        ours.append(f"{label(p)}: {iv_str(iv)}")
        parts.append((f"φ={phi:g}", AGREES if approx(iv, 1.0) else DIFFERS, note))
    r.ours, r.verdict = "; ".join(ours) or "—", combine(parts)
    return r


def _zc_runs(items) -> list[np.ndarray]:
    return [np.column_stack([series(p, "Z"), 2 * series(p, "Z") - series(p, "Z2")]) for p, _, _ in items]


def row_zc(sd) -> Row:
    """§III B, Fig. 9: "the mean degree at this transition point is the same across all volume fractions,
    and is identified as Z_c ≈ 0.28"; §V: "percolation occurs in both CST and DST ... Z_c ≈ 0.28"."""
    r = Row("GCC emergence Z_c (Molloy–Reed divergence), same for every φ (§III B, Fig. 9; §V)", "Z_c ≈ 0.28, all φ",
            f"Z_c = first sign change of the Z-binned 2Z − ⟨Z_i²⟩ (D.molloy_reed_crossing, bins 0.05) over every frame "
            f"of the φ's rates, joint block-bootstrap interval; agrees if every φ's interval meets "
            f"[{0.28 / APPROX:.3g}, {0.28 * APPROX:.3g}] and the φ's intervals overlap")
    ours, parts, ivs = [], [], []
    for phi, items in sd.by_phi().items():
        def z_c(rs):
            both = np.concatenate(rs)
            return D.molloy_reed_crossing(both[:, 0], both[:, 1])
        iv = joint_block_bootstrap(_zc_runs(items), z_c, n_boot=300)
        ours.append(f"φ={phi:g} ({', '.join(f'{p.rate:g}' for p, _, _ in items)}; "
                    f"{sum(int(p.fsel.sum()) for p, _, _ in items)} frames): {iv_str(iv)}")
        if not math.isfinite(iv.value):
            parts.append((f"φ={phi:g}", NOT_MEASURABLE, "no sign change of 2Z − ⟨Z_i²⟩ in the sampled Z (no GCC or too few frames)"))
        else:
            ivs.append(iv)
            parts.append((f"φ={phi:g}", AGREES if approx(iv, 0.28) else DIFFERS, ""))
    if len(ivs) > 1 and max(i.lo for i in ivs) > min(i.hi for i in ivs):
        parts.append(("the φ", DIFFERS, "intervals do not overlap"))
    r.ours, r.verdict = "; ".join(ours), combine(parts)
    return r


def f1_peak(rs: list[np.ndarray], dz: float = 0.05) -> float:
    """Z of the maximum of the Z-binned 1-shell fraction f_1 (bins of ``dz``, ≥ 3 frames); NaN when
    the maximum is the first or the last populated bin (no maximum inside the sampled Z)."""
    both = np.concatenate(rs)
    edges = np.arange(0.0, 2.0 + dz / 2, dz)
    c, m, cnt = D.binned_mean(both[:, 0], both[:, 1], edges)
    ok = (cnt >= 3) & np.isfinite(m)
    if ok.sum() < 3:
        return math.nan
    c, m = c[ok], m[ok]
    i = int(np.argmax(m))
    return float(c[i]) if 0 < i < len(c) - 1 else math.nan


def row_2core_birth(sd) -> Row:
    """§IV, Fig. 14: "The 2-core emergence at Z_c,2 ≈ 0.28 can be seen to correspond closely to the
    maximum of f_1, indicating that 2-cores grow by the coalescence of 1-cores"."""
    r = Row("2-core born at the maximum of f_1 (§IV, Fig. 14)", "Z_c,2 ≈ 0.28 = Z_c",
            f"Z of the maximum of the Z-binned 1-shell fraction f_1 (of the LCC, §IV's decomposition of the "
            f"largest component; bins 0.05, ≥ 3 frames; the "
            f"maximum must not be the first or last populated bin) over every frame of the φ, joint block-bootstrap interval; agrees "
            f"if the interval meets [{0.28 / APPROX:.3g}, {0.28 * APPROX:.3g}] at every φ; beside it, not in the verdict, "
            f"the same of the whole network's f_1 (f_k_network: every component's 1-shell)")
    ours, parts = [], []
    for phi, items in sd.by_phi().items():
        runs = [np.column_stack([series(p, "Z"), shell(p, 1)]) for p, _, _ in items]
        iv = joint_block_bootstrap(runs, f1_peak, n_boot=300)
        whole = [shell(p, 1, "f_k_network") for p, _, _ in items]
        net = ("" if any(w is None for w in whole) else "; whole network " + iv_str(joint_block_bootstrap(
            [np.column_stack([series(p, "Z"), w]) for (p, _, _), w in zip(items, whole)], f1_peak, n_boot=300)))
        ours.append(f"φ={phi:g} ({', '.join(f'{p.rate:g}' for p, _, _ in items)}; "
                    f"{sum(int(p.fsel.sum()) for p, _, _ in items)} frames): LCC {iv_str(iv)}{net}")
        if not math.isfinite(iv.value):
            parts.append((f"φ={phi:g}", NOT_MEASURABLE, "f_1 has no maximum inside the sampled Z"))
        else:
            parts.append((f"φ={phi:g}", AGREES if approx(iv, 0.28) else DIFFERS, ""))
    r.ours, r.verdict = "; ".join(ours), combine(parts)
    return r


def row_max_coreness(sd) -> Row:
    """§IV, Fig. 12: "the maximum coreness observed is k = 3"; abstract: "Only k ≤ 3 is found"."""
    r = Row("maximum coreness (§IV, Fig. 12; abstract)", "k = 3",
            "the largest coreness of any frame = 3; > 3 differs; < 3 not measurable (no thickened point)")
    mx = max(a["max_coreness_seen"] for a in sd.averages)
    at = [label(p, frames=False) for p, a in zip(sd.points, sd.averages) if a["max_coreness_seen"] == mx]
    r.ours = f"{mx} (at {', '.join(at)})"
    r.verdict = (f"**{AGREES}**" if mx == 3 else f"**{DIFFERS}** ({mx} > 3)" if mx > 3 else
                 f"**{NOT_MEASURABLE}** (no frame with a 3-core: the sweep does not reach it)")
    return r


def row_3core_jump(sd) -> Row:
    """§IV, Fig. 14: "We observe a rapid jump from zero to f_3 ≥ 0.3 for the large majority of samples,
    with just a few smaller values of f_3 seen"; §V: "a significant fraction (≈ 0.3)"."""
    r = Row("3-core appears discontinuously, f_3 ≥ 0.3 (§IV, Figs. 12, 14; §V)", "f_3 ≥ 0.3 in the large majority of 3-core frames",
            "among the frames with a 3-core (all points), the fraction with 3-core fraction ≥ 0.3 is ≥ 0.75 and its "
            "joint block-bootstrap lower bound ≥ 0.5")
    runs = [np.column_stack([(core3(p) > 0), (core3(p) >= 0.3)]).astype(float) for p in sd.points]
    used = [label(p) for p in sd.points if core3(p).any()]
    total = sum(int(x[:, 0].sum()) for x in runs)
    if total == 0:
        r.ours, r.verdict = "no frame with a 3-core", f"**{NOT_MEASURABLE}** (no 3-core in any frame)"
        return r
    def frac(rs):
        both = np.concatenate(rs)
        n = both[:, 0].sum()
        return both[:, 1].sum() / n if n else math.nan
    iv = joint_block_bootstrap(runs, frac, n_boot=500)
    r.ours = f"{iv_str(iv, '.2f')} of {total} 3-core frames ({', '.join(used)})"
    r.verdict = f"**{AGREES}**" if iv.value >= 0.75 and iv.lo >= 0.5 else f"**{DIFFERS}**"
    return r


def row_chi_peak(sd) -> Row:
    """Abstract: the stress susceptibility ∂σ/∂γ̇ "is found to peak at the condition of onset of the
    3-core, regardless of whether the system exhibits CST or DST"; §IV, Fig. 16: "the emergence of the
    3-core is coincident with the maximum of this stress susceptibility for each φ studied"."""
    r = Row("χ_σ = ∂σ/∂γ̇ peaks at the first 3-core, every φ (abstract; §IV, Figs. 15–16; §V)", "coincident, CST and DST",
            "at every φ with ≥ 3 rates: the 3-core onset (core_onset: present in ≥ 5 % of frames, bootstrap "
            "bracket [lo, hi]) contains the rate of max χ_σ, or the onset rate's χ_σ is within 2 s.e. of the "
            "maximum (χ_σ + 2δχ ≥ χ_max − 2δχ_max)")
    ours, parts = [], []
    for phi, items in sd.by_phi().items():
        rate = np.array([p.rate for p, _, _ in items])
        onset, lo, hi = core_onset_rate(D.summaries(items))
        if len(rate) < 3:
            ours.append(f"φ={phi:g}: 3-core onset {num(onset)} [{num(lo)}, {num(hi)}]")
            parts.append((f"φ={phi:g}", NOT_MEASURABLE, f"{len(rate)} rate(s): χ_σ needs ≥ 3 for a maximum"))
            continue
        sig = np.array([a["stress"] for _, _, a in items])
        err = np.array([a["stress_err"] for _, _, a in items])
        chi, dchi = stress_susceptibility(rate, sig), stress_susceptibility_err(rate, err)
        rmax = rate_of_max(rate, chi)
        ours.append(f"φ={phi:g}: max χ_σ at {rmax:g}; 3-core onset {num(onset)} [{num(lo)}, {num(hi)}]; χ_σ "
                    + ", ".join(f"{x:g}: {c:.3g} ± {e:.2g}" for x, c, e in zip(rate, chi, dchi)))
        if not math.isfinite(onset):
            parts.append((f"φ={phi:g}", NOT_MEASURABLE, "no rate with a 3-core in ≥ 5 % of frames"))
            continue
        inside = (math.isfinite(lo) and math.isfinite(hi) and lo <= rmax <= hi) or rmax == onset
        i_on, i_max = int(np.where(rate == onset)[0][0]), int(np.argmax(np.where(np.isfinite(chi), chi, -np.inf)))
        close = chi[i_on] + 2 * dchi[i_on] >= chi[i_max] - 2 * dchi[i_max]
        parts.append((f"φ={phi:g}", AGREES if inside or close else DIFFERS,
                      "" if rmax == onset else f"max at {rmax:g}, onset {onset:g}"))
    r.ours, r.verdict = "; ".join(ours), combine(parts)
    return r


def stress_ratio(p) -> Interval:
    """⟨σ̄³⟩ / ⟨σ̄²⟩ over the frames (σ̄^k of eq. (2); each mean over the frames where the group
    exists), block-bootstrap interval over frames."""
    cs = p.net.core_stress[p.fsel]
    if cs.shape[1] < 4 or min(np.isfinite(cs[:, 2]).sum(), np.isfinite(cs[:, 3]).sum()) < 4:
        return Interval(math.nan, math.nan, math.nan, 0.95, 0, 0)  # fewer than 4 frames with a 2-shell / 3-core
    x = np.column_stack([cs[:, 2], cs[:, 3]])
    def ratio(a):
        with np.errstate(invalid="ignore", divide="ignore"):
            m3, m2 = (np.nanmean(a[:, 1]) if np.isfinite(a[:, 1]).any() else math.nan,
                      np.nanmean(a[:, 0]) if np.isfinite(a[:, 0]).any() else math.nan)
        return m3 / m2
    return block_bootstrap(x, ratio, n_boot=500)


def row_core_stress(sd) -> Row:
    """§IV A, Fig. 19: φ = 0.55 at the 3-core emergence (γ̇ = 0.0315) "contributes a core-averaged stress
    an order of magnitude larger than the k = 2 particles"; φ = 0.54 at γ̇ = 0.044 "the σ̄³ distribution
    overlaps with other cores"; abstract: "increases sharply with increase of k at the onset of DST; in
    CST, the difference is mild"."""
    r = Row("σ̄³ / σ̄² at the 3-core onset: ≫ in DST, mild in CST (§IV A, Fig. 19; abstract; §V)",
            "≈ 10 (DST, φ = 0.55 at 0.0315); ≈ 1, overlapping (CST, φ = 0.54 at 0.044)",
            "at each φ's 3-core onset rate (core_onset, ≥ 5 % of frames), ⟨σ̄³⟩/⟨σ̄²⟩ with its block-bootstrap "
            "interval; DST φ (≥ 0.55): interval meets [10^0.5, 10^1.5] (an order of magnitude); CST φ (0.54): "
            "interval reaches below 10^0.5 (comparable)")
    ours, parts = [], []
    for phi, items in sd.by_phi().items():
        reg = regime(phi)
        if reg is None:
            parts.append((f"φ={phi:g}", NOT_MEASURABLE, "neither the paper's CST (0.54) nor DST (≥ 0.55) φ"))
            continue
        onset, _, _ = core_onset_rate(D.summaries(items))
        if not math.isfinite(onset):
            parts.append((f"φ={phi:g} ({reg})", NOT_MEASURABLE, "no rate with a 3-core in ≥ 5 % of frames"))
            continue
        p = next(p for p, _, _ in items if p.rate == onset)
        iv = stress_ratio(p)
        ours.append(f"{label(p)} ({reg}, {int((core3(p) > 0).sum())} 3-core frames): {iv_str(iv)}")
        if not math.isfinite(iv.value):
            parts.append((f"φ={phi:g} ({reg})", NOT_MEASURABLE, "fewer than 4 frames with a 2-shell or with a 3-core"))
        elif reg == "DST":
            parts.append((f"φ={phi:g} (DST)", AGREES if iv.hi >= 10 ** 0.5 and iv.lo <= 10 ** 1.5 else DIFFERS, ""))
        else:
            parts.append((f"φ={phi:g} (CST)", AGREES if iv.lo < 10 ** 0.5 else DIFFERS, ""))
    r.ours, r.verdict = "; ".join(ours) or "—", combine(parts)
    return r


def row_dominance(sd) -> Row:
    """§IV, Fig. 13: "In CST for φ = 0.54, the 2-core dominant state is observed even at the highest γ̇
    simulated. On the other hand, for DST at φ ≥ 0.55, the 2-core dominant state is no longer observed at
    the highest shear rate" (γ̇ = 0.13 and 0.09); §V: "the 3-core is always dominant in the large-stress
    limit"."""
    r = Row("2-core-dominant state at the highest rate: persists in CST, gone in DST (§IV, Fig. 13; §V)",
            "present at φ = 0.54, γ̇ = 0.13; absent at φ ≥ 0.55 (0.55 at γ̇ = 0.09)",
            f"fraction of frames with f_2 > f_3 (2-shell larger than the 3-core, coreness ≥ 3) at the rate nearest the paper's "
            f"(0.13 CST, 0.09 DST; within ×{RATE_FACTOR:g}); CST agrees if ≥ 0.05, DST if < 0.05 (the core_onset "
            "presence threshold)")
    ours, parts = [], []
    for phi, items in sd.by_phi().items():
        reg = regime(phi)
        if reg is None:
            parts.append((f"φ={phi:g}", NOT_MEASURABLE, "neither the paper's CST (0.54) nor DST (≥ 0.55) φ"))
            continue
        p, _, note = nearest_rate(items, 0.13 if reg == "CST" else 0.09)
        if p is None:
            parts.append((f"φ={phi:g} ({reg})", NOT_MEASURABLE, note))
            continue
        iv = block_bootstrap((shell(p, 2) > core3(p)).astype(float))
        ours.append(f"{label(p)} ({reg}): {iv_str(iv, '.2f')}")
        ok = iv.value >= 0.05 if reg == "CST" else iv.value < 0.05
        parts.append((f"φ={phi:g} ({reg})", AGREES if ok else DIFFERS, note))
    r.ours, r.verdict = "; ".join(ours) or "—", combine(parts)
    return r


ROWS: list[Callable[[D.SweepData], Row]] = [
    row_sigmoidal, row_cst_dst, row_dst_window, row_z_after_jump, row_z_of_sigma, row_max_degree, row_onset,
    row_pn_bimodal, row_znet, row_zc, row_2core_birth, row_max_coreness, row_3core_jump, row_chi_peak,
    row_core_stress, row_dominance]


def table(sd: D.SweepData) -> list[Row]:
    return [f(sd) for f in ROWS]


def markdown(sd: D.SweepData, rows: list[Row]) -> str:
    cell = lambda s: s.replace("|", "\\|")
    state = [p for p, _, _ in sd.state_points()]  # seeds of one (φ, γ̇) pooled
    out = [f"Sweep {sd.name}: {len(sd.points)} runs, {len(state)} state points ({', '.join(label(p) for p in state)})"
           + (f"; {sd.note()}" if sd.note() else ""), "",
           "| # | finding (paper §/Fig.) | paper | ours [95 % interval] | verdict |", "|---|---|---|---|---|"]
    for i, r in enumerate(rows, 1):
        out.append(f"| {i} | {cell(r.finding)} | {cell(r.paper)} | {cell(r.ours)} | {cell(r.verdict)} |")
    out += ["", "Criteria (study/findings16.py):"] + [f"{i}. {r.criterion}" for i, r in enumerate(rows, 1)]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = [a for a in argv if not a.startswith("--part")]
    part = next((a.split("=", 1)[1] for a in argv if a.startswith("--part=")), None)
    if len(args) != 1:
        print("usage: study/findings16.py SWEEP_DIR [--part=LABEL]", file=sys.stderr)
        return 2
    try:
        sd = D.load_sweep_dir(Path(args[0]), min_frames=20, part=part)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(markdown(sd, table(sd)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
