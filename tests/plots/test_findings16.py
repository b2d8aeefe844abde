"""study/findings16.py (the sixteen findings of the paper against a sweep, docs/study.md §5) on
hand-built sweeps whose answers are counted off the construction."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from shearnet.analysis import Frame, Frames, analyze
from shearnet.sweep.averages import PointData

from test_selection import K4, sweep  # the hand-built sweeps of tests/plots/test_selection.py

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("findings16", ROOT / "study" / "findings16.py")
F = importlib.util.module_from_spec(_spec)
sys.modules["findings16"] = F  # dataclasses look their module up there
_spec.loader.exec_module(F)


def star(k: int) -> list[tuple[int, int]]:
    """Particle 0 in frictional contact with particles 1 … k: degree k, k leaves of degree 1."""
    return [(0, j) for j in range(1, k + 1)]


def clique(m: int) -> list[tuple[int, int]]:
    return [(a, b) for a in range(m) for b in range(a + 1, m)]


def point(phi: float, rate: float, graphs: list, N: int, stress: float = 1.0, sxz=None) -> PointData:
    """One frame per entry of ``graphs`` (its frictional contact list; strain 0, 0.1, ...), σ constant;
    per-particle stresslets σ_i^xz = ``sxz`` (default 1)."""
    s = np.zeros((N, 6))
    s[:, 2] = 1.0 if sxz is None else sxz
    frames = []
    for t, edges in enumerate(graphs):
        e = np.asarray(edges, np.int64).reshape(-1, 2)
        frames.append(Frame(positions=None, radii=None, box=np.array([10.0, 10.0, 10.0]), pairs=e,
                            state=np.full(len(e), 2), n=N, strain=0.1 * t, stress=s))
    net = analyze(Frames.from_frames(frames))
    T = len(graphs)
    return PointData(path=Path(f"phi{phi}_rate{rate}.h5"), phi=phi, rate=rate, N=N,
                     strain=np.asarray(net.strain, float), stress=np.full(T, stress),
                     viscosity=np.full(T, stress / rate), net=net, discard=0.0, complete=True)


def test_max_degree_row():
    """Paper §III A: the largest Z_i is 8. A star of 9 leaves has a particle of degree 9 (differs);
    one of 8 (agrees); a sweep whose largest degree is 3 and ⟨Z⟩ < 3 cannot test it."""
    thick = clique(5)  # K5 on N = 5: ⟨Z⟩ = 4 ≥ 3, the sweep is 'thickened'
    sd = sweep([point(0.56, 0.02, [star(9)] * 6, N=12), point(0.56, 0.03, [thick] * 6, N=5)])
    r = F.row_max_degree(sd)
    assert r.ours.startswith("9 (at φ=0.56 γ̇=0.02; over 12 frames of 2 points)")
    assert r.verdict == "**differs** (9 > 8)"
    assert F.row_max_degree(sweep([point(0.54, 0.05, [star(8)] * 6, N=12)])).verdict == "**agrees**"
    low = F.row_max_degree(sweep([point(0.54, 0.05, [star(3)] * 6, N=12)]))
    # ⟨Z⟩ = 2·3/12 = 0.5
    assert low.ours.startswith("3 (") and low.verdict.startswith("**not measurable here** (max ⟨Z⟩ = 0.5 < 3")


def test_onset_row_takes_the_nearest_rate_and_says_so():
    """Paper §III A: ≈ 10 % of particles with one or two contacts at φ = 0.54, γ̇ = 0.03; < 5 % frictional
    particles at φ = 0.56, γ̇ = 0.015. The sweep has 0.02 and 0.035 at 0.54: the nearest to 0.03 (in
    ratio: 1.17 against 1.5) is 0.035, where one contact of N = 20 gives 2/20 = 0.1 in every frame;
    at 0.02 a star of 9 would give 9/20 = 0.45 (degree 1) — the wrong pick would differ. At 0.56 the
    only rate 0.012 (×1.25 below 0.015) has no contact: ⟨n⟩ = 0 < 0.05."""
    sd = sweep([point(0.54, 0.02, [star(9)] * 6, N=20), point(0.54, 0.035, [[(0, 1)]] * 6, N=20),
                point(0.56, 0.012, [[]] * 6, N=20)])
    r = F.row_onset(sd)
    assert "φ=0.54 γ̇=0.035 (6 frames): P(Z_i ∈ {1,2}) = 0.1 [0.1, 0.1] (⟨n⟩ = 0.1 [0.1, 0.1])" in r.ours
    assert "φ=0.56 γ̇=0.012 (6 frames): ⟨n⟩ = 0 [0, 0]" in r.ours
    assert r.verdict == ("**agrees** (φ=0.54: no rate at 0.03: nearest 0.035; "
                         "φ=0.56: no rate at 0.015: nearest 0.012)")
    # at 0.018 (above 0.015) a contact per frame gives ⟨n⟩ = 0.1 ≥ 0.05: ⟨n⟩ rises with γ̇, so this
    # does not contradict the paper's < 5 % at 0.015 — not measurable, with the reason
    sd2 = sweep([point(0.54, 0.035, [[(0, 1)]] * 6, N=20), point(0.56, 0.018, [[(0, 1)]] * 6, N=20)])
    v = F.row_onset(sd2).verdict
    assert v.startswith("**agrees** where measurable (φ=0.54: no rate at 0.03: nearest 0.035)")
    assert "not measurable here: φ=0.56: ⟨n⟩ ≥ 0.05 at 0.018 > 0.015, and ⟨n⟩ rises with γ̇" in v
    # a star of 3 and a contact at 0.035: 3 + 2 of 20 particles with degree 1 = 0.25, not ≈ 0.1 (the
    # centre has degree 3: ⟨n⟩ = 6/20 = 0.3 counts it, P(Z_i ∈ {1, 2}) does not)
    sd3 = sweep([point(0.54, 0.035, [star(3) + [(4, 5)]] * 6, N=20)])
    r3 = F.row_onset(sd3)
    assert "P(Z_i ∈ {1,2}) = 0.25 [0.25, 0.25] (⟨n⟩ = 0.3 [0.3, 0.3])" in r3.ours
    assert r3.verdict.startswith("**differs** (φ=0.54: no rate at 0.03: nearest 0.035)")
    assert "φ=0.56: needs φ = 0.56 (sweep has 0.54)" in r3.verdict


def test_not_measurable_rows_name_what_is_missing():
    """A sweep of φ = 0.54 at 0.02 and 0.035 only: no φ = 0.56 (rows 3, 4), no rate within ×1.5 of
    0.13 (row 16), χ_σ with two rates (row 14)."""
    sd = sweep([point(0.54, 0.02, [[]] * 6, N=8), point(0.54, 0.035, [K4] * 6, N=8)])
    assert F.row_dst_window(sd).verdict == "**not measurable here** (φ=0.56: needs φ = 0.56 (sweep has 0.54))"
    assert F.row_z_after_jump(sd).verdict == "**not measurable here** (φ=0.56: needs φ = 0.56 (sweep has 0.54))"
    assert F.row_dominance(sd).verdict == (
        "**not measurable here** (φ=0.54 (CST): no rate within ×1.5 of 0.13: nearest 0.035)")
    assert F.row_chi_peak(sd).verdict == (
        "**not measurable here** (φ=0.54: 2 rate(s): χ_σ needs ≥ 3 for a maximum)")
    # ⟨Z_net⟩ at 0.02: empty frames count as 0 (docs/analysis.md), the paper's ≈ 1 is not met
    zn = F.row_znet(sd)
    assert zn.ours == "φ=0.54 γ̇=0.02 (6 frames): 0 [0, 0]" and zn.verdict == "**differs** (φ=0.54)"
    assert len(F.table(sd)) == 16


def test_3core_jump_row_counts_3core_frames():
    """Paper §IV: the 3-core jumps to f_3 ≥ 0.3. N = 20: K6 is a 3-core of 6/20 = 0.3, K4 one of
    4/20 = 0.2. 8 K6 frames and 4 empty: 8 of 8 3-core frames ≥ 0.3; 2 K6 and 6 K4: 2 of 8 = 0.25."""
    big = sweep([point(0.56, 0.03, [clique(6)] * 8 + [[]] * 4, N=20)])
    r = F.row_3core_jump(big)
    assert r.ours.startswith("1.00 [1.00, 1.00] of 8 3-core frames (φ=0.56 γ̇=0.03 (12 frames))")
    assert r.verdict == "**agrees**"
    small = sweep([point(0.56, 0.03, [clique(6)] * 2 + [clique(4)] * 6, N=20)])
    r = F.row_3core_jump(small)
    assert r.ours.startswith("0.25 [") and "of 8 3-core frames" in r.ours
    assert r.verdict == "**differs**"
    # K6 is its own 5-core: the paper's maximum coreness 3 is exceeded
    assert F.row_max_coreness(small).ours == "5 (at φ=0.56 γ̇=0.03)"
    assert F.row_max_coreness(small).verdict == "**differs** (5 > 3)"


def test_cli_bad_input(tmp_path, capsys):
    assert F.main([str(tmp_path)]) == 2
    assert "no readable index.json" in capsys.readouterr().err
    assert F.main([]) == 2


def test_rows_over_a_three_rate_dst_sweep():
    """φ = 0.56 at 0.012, 0.02, 0.03 (N = 8): no contact, one contact (Z = 2/8 = 0.25), K4 (Z = 12/8 =
    1.5) in every frame; σ = 1, 2, 10. The steepest ⟨Z⟩ rise is 0.02 → 0.03, inside the paper's window
    0.02–0.033 (row 3), but ⟨Z⟩ = 1.5 above it, not ≈ 3 (row 4). χ_σ by second-order differences on
    the uneven grid: (2 − 1)/0.008 = 125, (0.008²·10 + (0.01² − 0.008²)·2 − 0.01²·1)/(0.008·0.01·0.018)
    = 425, (10 − 2)/0.01 = 800: the maximum is at 0.03, the first rate with a 3-core (row 14)."""
    sd = sweep([point(0.56, 0.012, [[]] * 6, N=8, stress=1.0), point(0.56, 0.02, [[(0, 1)]] * 6, N=8, stress=2.0),
                point(0.56, 0.03, [K4] * 6, N=8, stress=10.0)])
    r3 = F.row_dst_window(sd)
    assert "steepest ⟨Z⟩ rise 0.25 → 1.5 between γ̇ = 0.02 and 0.03" in r3.ours
    assert r3.verdict == "**agrees** (φ=0.56: jump bracket 0.02–0.03 (no rate decided bimodal))"
    r4 = F.row_z_after_jump(sd)
    assert r4.ours == "φ=0.56 γ̇=0.03 (6 frames): ⟨Z⟩ = 1.5 [1.5, 1.5]" and r4.verdict == "**differs** (φ=0.56)"
    r14 = F.row_chi_peak(sd)
    assert "max χ_σ at 0.03; 3-core onset 0.03 [0.03, 0.03]" in r14.ours
    assert "0.012: 125 ±" in r14.ours and "0.02: 425 ±" in r14.ours and "0.03: 800 ±" in r14.ours
    assert r14.verdict == "**agrees**"
    # η_r = σ/γ̇ = 83, 100, 333: thickening (333 > 2·83), but 6 frames cannot decide two stress states
    r2 = F.row_cst_dst(sd)
    assert "η_r 83.3 → 100 → 333" in r2.ours
    assert "φ=0.56: no rate bimodal, ln σ undecided at γ̇ = 0.012, 0.02, 0.03 (runs too short)" in r2.verdict
    assert "φ=0.54: needs φ = 0.54 (sweep has 0.56)" in r2.verdict


def test_jump_bracket_is_the_steepest_rise_per_log_rate():
    """An uneven grid 0.01, 0.017, 0.019 with ⟨Z⟩ = 0, 1 (four pairs on N = 8), 1.75 (K4 and a
    pair): the plain steps are 1 and 0.75, but per ln γ̇ they are 1/ln 1.7 = 1.88 and
    0.75/ln(19/17) = 6.72 — the jump is 0.017 → 0.019 and ⟨Z⟩ after it is 1.75."""
    pairs = [(0, 1), (2, 3), (4, 5), (6, 7)]
    sd = sweep([point(0.56, 0.01, [[]] * 6, N=8), point(0.56, 0.017, [pairs] * 6, N=8),
                point(0.56, 0.019, [K4 + [(4, 5)]] * 6, N=8)])
    z = [a["Z"] for _, _, a in sd.by_phi()[0.56]]
    assert z == pytest.approx([0.0, 1.0, 1.75])
    assert F.jump_bracket(sd.by_phi()[0.56]) == pytest.approx((0.017, 0.019, 1.0, 1.75))
    assert F.row_z_after_jump(sd).ours.startswith("φ=0.56 γ̇=0.019")


def test_f1_peak_needs_an_interior_maximum():
    """Paper §IV: the 2-core is born at the maximum of f_1(Z). Frames at Z = 0.11, 0.16, 0.21 (three
    each) fall in the bins [0.1, 0.15), [0.15, 0.2), [0.2, 0.25) of centres 0.125, 0.175, 0.225."""
    Z = np.repeat([0.11, 0.16, 0.21], 3)
    def run(f1):
        return [np.column_stack([Z, np.repeat(f1, 3)])]
    assert F.f1_peak(run([0.1, 0.3, 0.2])) == pytest.approx(0.175)
    assert np.isnan(F.f1_peak(run([0.1, 0.2, 0.3])))  # still rising at the largest sampled Z
    assert np.isnan(F.f1_peak(run([0.3, 0.2, 0.1])))  # falling from the smallest sampled Z


def test_sigmoidal_row():
    """Paper §III A: ⟨Z⟩ and ⟨n⟩ sigmoidal. N = 8 at γ̇ = 0.01, 0.02, 0.04, 0.08: Z = 0, 2/8 = 0.25,
    12/8 = 1.5 (K4), 14/8 = 1.75 (K4 and a contact): steps per ln γ̇ ∝ 0.25, 1.25, 0.25 — it levels
    off (agrees). Swapping the last two graphs makes ⟨Z⟩ fall (1.75 → 1.5); ending on the steepest
    step (0, 0, 0.25, 1.5) is no saturation (both differ)."""
    rates = (0.01, 0.02, 0.04, 0.08)
    def sd_of(graphs):
        return sweep([point(0.54, r, [g] * 6, N=8) for r, g in zip(rates, graphs)])
    one, k4, k4p = [(0, 1)], K4, K4 + [(4, 5)]
    r = F.row_sigmoidal(sd_of([[], one, k4, k4p]))
    assert r.ours == "φ=0.54: ⟨Z⟩ = 0, 0.25, 1.5, 1.75 at γ̇ = 0.01, 0.02, 0.04, 0.08"
    assert r.verdict == "**agrees**"
    assert F.row_sigmoidal(sd_of([[], one, k4p, k4])).verdict == "**differs** (φ=0.54: falls: ⟨Z⟩ 0.04→0.08, ⟨n⟩ 0.04→0.08)"
    assert F.row_sigmoidal(sd_of([[], [], one, k4])).verdict == (
        "**differs** (φ=0.54: still steepening at the highest rate (no saturation seen))")
    assert len(F.markdown(sd_of([[], one, k4, k4p]), F.table(sd_of([[], one, k4, k4p]))).splitlines()) > 16


def test_core_stress_and_dominance_rows():
    """N = 8: K4 on 0–3 and the triangle 3–4–5: particles 0–3 form the 3-core, 4 and 5 the 2-shell.
    σ_i^xz = 10 (0–3), 1 (4, 5), 0.5 (6, 7): eq. (2) σ̄³ = (8/4)·40 = 80, σ̄² = (8/2)·2 = 8, ratio 10 —
    an order of magnitude, as the paper's DST (agrees at φ = 0.56), not its CST 'comparable' (differs at
    φ = 0.54). Row 16 at 0.13 (CST) / 0.09 (DST): 2-shell 2/8 against a 3-core of 4/8 is 3-core
    dominant; a triangle alone (2-shell 3/8, no 3-core) is 2-core dominant."""
    g = K4 + [(3, 4), (4, 5), (5, 3)]
    sxz = np.array([10, 10, 10, 10, 1, 1, 0.5, 0.5])
    sd = sweep([point(0.54, 0.13, [g] * 6, N=8, sxz=sxz), point(0.56, 0.09, [g] * 6, N=8, sxz=sxz)])
    r = F.row_core_stress(sd)
    assert "φ=0.54 γ̇=0.13 (6 frames) (CST, 6 3-core frames): 10 [10, 10]" in r.ours
    assert "φ=0.56 γ̇=0.09 (6 frames) (DST, 6 3-core frames): 10 [10, 10]" in r.ours
    assert r.verdict == "**differs** (φ=0.54 (CST)); agrees at φ=0.56 (DST)"
    d = F.row_dominance(sd)
    assert d.ours == "φ=0.54 γ̇=0.13 (6 frames) (CST): 0.00 [0.00, 0.00]; φ=0.56 γ̇=0.09 (6 frames) (DST): 0.00 [0.00, 0.00]"
    assert d.verdict == "**differs** (φ=0.54 (CST)); agrees at φ=0.56 (DST)"
    tri = [(0, 1), (1, 2), (0, 2)]
    sd2 = sweep([point(0.54, 0.12, [tri] * 3 + [g] * 3, N=8), point(0.56, 0.09, [tri] + [g] * 5, N=8)])
    d2 = F.row_dominance(sd2)
    assert d2.ours.startswith("φ=0.54 γ̇=0.12 (6 frames) (CST): 0.50 [")
    assert "φ=0.56 γ̇=0.09 (6 frames) (DST): 0.17 [" in d2.ours
    assert d2.verdict == "**differs** (φ=0.56 (DST)); agrees at φ=0.54 (CST): no rate at 0.13: nearest 0.12"


def test_pn_row_counts_unimodal_only_inside_the_papers_window():
    """Paper Fig. 3: P(n) bimodal at φ = 0.56 in 0.02 < γ̇ < 0.033. A constant n (one contact of N = 8
    in 24 frames: enough decorrelated samples, no spread) is decided unimodal; at 0.018, outside
    the window, that says nothing against the paper; at 0.024, inside it, it differs."""
    g = [[(0, 1)]] * 24
    out = F.row_pn_bimodal(sweep([point(0.56, 0.018, g, N=8)]))
    assert "φ=0.56 γ̇=0.018 (24 frames) unimodal" in out.ours
    assert "φ=0.56: unimodal at 0.018, outside the paper's window 0.02–0.033" in out.verdict
    assert out.verdict.startswith("**not measurable here**")
    inside = F.row_pn_bimodal(sweep([point(0.56, 0.024, g, N=8)]))
    assert inside.verdict.startswith("**differs** (φ=0.56: unimodal at 0.024)")


def test_2core_birth_row_gives_the_lcc_and_the_whole_network_readings():
    """N = 18, six frames per rate: a pair (Z = 0.111), two pairs (0.222), a 3-edge path (0.333), a
    triangle and a pair (0.444). The LCC's 1-shell f_1 = 2, 2, 4, 0 particles (the triangle is the
    LCC, the second pair outside it) peaks at Z = 0.333 (bin centre 0.325); the whole network's
    2, 4, 4, 2 first peaks at 0.222 (centre 0.225). A file without f_k_network gives the LCC only."""
    graphs = [[(0, 1)], [(0, 1), (2, 3)], [(0, 1), (1, 2), (2, 3)], [(0, 1), (1, 2), (0, 2), (3, 4)]]
    pts = [point(0.56, r, [g] * 6, N=18) for r, g in zip((0.01, 0.02, 0.03, 0.04), graphs)]
    assert pts[3].net.f_k[0].tolist() == pytest.approx([15 / 18, 0.0, 3 / 18])
    assert pts[3].net.f_k_network[0].tolist() == pytest.approx([13 / 18, 2 / 18, 3 / 18])
    r = F.row_2core_birth(sweep(pts))
    assert "LCC 0.325 [0.325, 0.325]; whole network 0.225 [0.225, 0.225]" in r.ours
    assert r.verdict == "**agrees**"  # the LCC reading decides: 0.325 meets [0.224, 0.35]
    del pts[0].net.data["f_k_network"]
    r = F.row_2core_birth(sweep(pts))
    assert "LCC 0.325 [0.325, 0.325]" in r.ours and "whole network" not in r.ours
