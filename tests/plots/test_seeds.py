"""Several seeds at one state point (φ, γ̇): the sweep's averaging rule pools them
(shearnet.sweep.averages.pool_runs, SweepData.state_points), so that every curve over γ̇ sees
each rate once — the production study has seeds 2 and 3 at the rates that decide the headlines,
and χ_σ, Figs. 16-19 and study/findings16.py failed on it with "shear rates must be distinct"."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shearnet.errors import ConfigError
from shearnet.plots import data as D
from shearnet.sweep.averages import averages_of, pool_runs

from test_findings16 import F, clique, point  # F: study/findings16.py, loaded there


def seeded_sweep(points_and_seeds) -> D.SweepData:
    pts = [p for p, _ in points_and_seeds]
    rows = [{"seed": s, "status": "done", "id": f"phi{p.phi}_rate{p.rate}_s{s}"} for p, s in points_and_seeds]
    return D.SweepData(out=Path("."), name="seeds", points=pts, rows=rows, n_planned=len(pts), discard=0.0,
                       averages=[averages_of(p) for p in pts], all_rows=rows)


@pytest.fixture()
def sd():
    # φ = 0.56: σ = 1 at 0.01, seeds 1 and 2 at 0.02 with σ = 1 and 3 (6 frames each), σ = 10 at 0.03.
    # Seed 2 has degree-2 triangles (⟨Z⟩ = 3·2/6 = 1), seed 1 no contact (⟨Z⟩ = 0).
    s2 = point(0.56, 0.02, [clique(3)] * 6, N=6, stress=3.0)
    return seeded_sweep([(point(0.56, 0.01, [[]] * 6, N=6, stress=1.0), 1),
                         (point(0.56, 0.02, [[]] * 6, N=6, stress=1.0), 1), (s2, 2),
                         (point(0.56, 0.03, [clique(4)] * 6, N=6, stress=10.0), 1)])


def test_state_points_pool_the_seeds_of_a_rate(sd):
    items = sd.by_phi()[0.56]
    assert [p.rate for p, _, _ in items] == [0.01, 0.02, 0.03]
    p, row, a = items[1]
    assert row["seeds"] == [1, 2] and row["seed"] == "1 2" and len(p.members) == 2
    # equal run lengths: the pooled averages are the seed means, (1 + 3)/2 and (0 + 1)/2
    assert a["stress"] == pytest.approx(2.0) and a["Z"] == pytest.approx(0.5) and a["frames"] == 12
    assert a["viscosity"] == pytest.approx((1.0 + 3.0) / 2 / 0.02)
    assert sd.state_points() is sd.state_points()  # computed once


def test_chi_over_rates_uses_the_seed_mean(sd):
    """np.gradient on the 0.01 grid: χ(0.01) = (2 − 1)/0.01 = 100 with the seed mean σ(0.02) = 2
    (seed 1 alone would give 0, seed 2 alone 200), χ(0.02) = (10 − 1)/0.02 = 450, χ(0.03) = (10 − 2)/0.01."""
    c = D.chi_and_f3(sd)[0.56]
    assert np.allclose(c["chi"], [100.0, 450.0, 800.0]) and c["rate_max_chi"] == 0.03


def test_each_run_keeps_its_own_averaging_window():
    """Seed 1 averaged from strain 0 (6 frames), seed 2 from 0.25 (frames at 0.3, 0.4, 0.5): 9
    frames pooled; σ of seed 2's transient (first three samples 100) must not enter."""
    a = point(0.55, 0.02, [[]] * 6, N=6, stress=1.0)
    b = point(0.55, 0.02, [clique(3)] * 6, N=6, stress=3.0)
    b.stress[:3] = 100.0
    b.discard = 0.25
    pooled = pool_runs([a, b])
    assert pooled.fsel.sum() == 9 and pooled.rsel.sum() == 9
    av = averages_of(pooled)
    assert av["stress"] == pytest.approx((6 * 1.0 + 3 * 3.0) / 9) and av["Z"] == pytest.approx(3 / 9)
    assert pool_runs([a]) is a
    with pytest.raises(ConfigError, match="another state point"):
        pool_runs([a, point(0.55, 0.03, [[]] * 6, N=6)])


def test_sweep_measures_see_each_seeds_own_window():
    """Figs. 14-16 and the 3-core onset read state points through ``D.summaries``: seed 2 (a
    4-clique, a 3-core in every frame) is averaged from 0.25, seed 1 (no contact) from 0; one
    window over the joined strain axis (the pooled point's min discard, 0) would keep 12 frames
    and a 3-core presence of 6/12 instead of 3/9."""
    from shearnet.analysis.sweep_measures import RunSummary, core_presence

    a = point(0.55, 0.02, [[]] * 6, N=6, stress=1.0)
    b = point(0.55, 0.02, [clique(4)] * 6, N=6, stress=3.0)
    b.discard = 0.25
    pooled = pool_runs([a, b])
    (s,) = D.summaries([(pooled, {}, averages_of(pooled))])
    assert len(s.Z) == 9 and core_presence(s.f_k).mean() == pytest.approx(3 / 9)
    assert s.Z.mean() == pytest.approx(3 * (4 * 3 / 6) / 9)
    with pytest.raises(ConfigError, match="frames mask has 3 entries for 12 frames"):
        RunSummary.from_result(pooled.net, phi=0.55, rate=0.02, stress=2.0, frames=np.ones(3, bool))


def brute_c(blocks, lag):
    """Membership autocorrelation at ``lag`` frames over every (t, t + lag) pair inside each of
    ``blocks`` (T_b × N memberships), written out pair by pair (the tests' own implementation)."""
    a, b = [], []
    for m in blocks:
        for t in range(len(m) - lag):
            a += list(m[t])
            b += list(m[t + lag])
    a, b = np.array(a, float), np.array(b, float)
    pa, pb = a.mean(), b.mean()
    return ((a * b).mean() - pa * pb) / np.sqrt(pa * (1 - pa) * pb * (1 - pb))


def test_membership_lifetimes_by_hand_and_pooled_over_seeds():
    """fig21's numbers. Seed 1: a 4-clique (LCC and 3-core) on 6 particles in frames 0-1, 4-5,
    8-9 of 12 (strain 0.1 apart): the run 0-1 touches the first frame (censored), 4-5 and 8-9
    live 0.2 each (8 runs). Seed 2 has it in frames 2-7: 4 runs of 0.6; pooled (8·0.2 + 4·0.6)/12.
    The e-folding strain of the pooled seeds: the 1/e crossing of C taken pair by pair inside
    e_folding_interval's blocks (0.6 strain = 6 frames, two per run, lags to 3)."""
    from shearnet.analysis.rigidity.lifetimes import e_folding_strain

    on, off = clique(4), []
    ga = [on, on, off, off] * 3
    gb = [off, off] + [on] * 6 + [off] * 4
    a = point(0.56, 0.02, ga, N=6)
    d = D.lifetimes_by_phi(seeded_sweep([(a, 1)]))[0.56]
    for s in ("lcc", "core3"):
        assert d[f"{s}_lifetime"][0] == pytest.approx(0.2) and d[f"{s}_runs"][0] == 8 and d[f"{s}_frames"][0] == 6
    assert np.isnan(d["rigid_efold"][0]) and d["rigid_runs"][0] == 0 and d["rigid_frames"][0] == 0
    b = point(0.56, 0.02, gb, N=6)
    d = D.lifetimes_by_phi(seeded_sweep([(a, 1), (b, 2)]))[0.56]
    assert d["core3_lifetime"][0] == pytest.approx(4.0 / 12) and d["core3_runs"][0] == 12
    member = [np.array([np.isin(np.arange(6), np.unique(g)) for g in gs]) for gs in (ga, gb)]
    blocks = [m[i:i + 6] for m in member for i in (0, 6)]
    c = [brute_c(blocks, lag) for lag in range(4)]
    want = e_folding_strain(0.1 * np.arange(4), c)
    assert 0.1 < want < 0.2 and d["core3_efold"][0] == pytest.approx(want)
    assert d["core3_efold_lo"][0] <= want <= d["core3_efold_hi"][0]
    # a triangle is in the LCC but never in the 3-core: nothing to follow there
    t = point(0.56, 0.03, [clique(3)] * 8, N=6)
    d = D.lifetimes_by_phi(seeded_sweep([(a, 1), (t, 1)]))[0.56]
    assert d["lcc_frames"][1] == 8 and d["core3_frames"][1] == 0 and np.isnan(d["core3_efold"][1])


def test_stress_of_each_frame_comes_from_its_own_run(sd):
    """Fig. 5 interpolates σ at each frame's strain: on a pooled point's joined strain axis seed 2's
    frames would get seed 1's stress."""
    d = D.z_vs_stress(sd)[0.56]
    at = d["rate"] == 0.02
    assert sorted(set(d["stress"][at])) == [1.0, 3.0]
    assert np.all(d["stress"][at & (d["Z"] == 1.0)] == 3.0)


def test_points_csv_holds_one_row_per_state_point(sd, tmp_path):
    path = D.write_points_csv(sd, tmp_path / "points.csv")
    back = D.load_points_csv(path)
    assert [round(p.rate, 6) for p in back.points] == [0.01, 0.02, 0.03]
    assert back.averages[1]["stress"] == pytest.approx(2.0) and back.rows[1]["seed"] == "1 2"
    # a CSV with two rows at one state point (per run) is refused with the reason, not drawn twice
    text = path.read_text().splitlines()
    (tmp_path / "twice.csv").write_text("\n".join(text + [text[2]]) + "\n")
    with pytest.raises(ConfigError, match="2 rows at φ = 0.56, γ̇ = 0.02"):
        D.load_points_csv(tmp_path / "twice.csv").by_phi()


def test_findings16_rows_run_on_seeded_rates(sd):
    rows = F.table(sd)
    assert len(rows) == 16
    chi = next(r for r in rows if r.finding.startswith("χ_σ"))
    assert "max χ_σ at 0.03" in chi.ours and "0.01: 100 ±" in chi.ours
    # the steepest ⟨Z⟩ rise is 0.02 → 0.03: 0.5 (seed mean) → 2 (K4 on N = 6: 4·3/6); per run the
    # rise 0.02 (seed 2, ⟨Z⟩ 1) → 0.02 (seed 1, ⟨Z⟩ 0) made no bracket
    assert F.row_z_after_jump(sd).ours == "φ=0.56 γ̇=0.03 (6 frames): ⟨Z⟩ = 2 [2, 2]"
    assert F.label(sd.by_phi()[0.56][1][0]) == "φ=0.56 γ̇=0.02 (2 seeds, 12 frames)"
