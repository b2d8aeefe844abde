"""study/stage1.py: the stage-1 cut (which rates get the second packing) on a flow curve whose
answer is read off its construction."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("stage1", ROOT / "study" / "stage1.py")
S = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(S)


def test_reasons_name_the_network_window_the_jump_the_onset_and_the_peak():
    rate = [0.005, 0.01, 0.017, 0.025, 0.05]
    Z = [0.0, 0.03, 1.2, 3.5, 3.6]  # only 0.017 inside [1, 3]
    eta = [33, 35, 230, 1230, 1300]  # steepest ln η per ln γ̇: 0.017 → 0.025 (slope 4.3; 0.01 → 0.017: 3.6)
    why = S.reasons(rate, Z, eta, onset=0.017, peak=0.025)
    slope = np.diff(np.log(eta)) / np.diff(np.log(rate))
    assert int(np.argmax(slope)) == 2  # the construction: the jump is 0.017–0.025
    assert sorted(why) == [0.017, 0.025]
    assert why[0.017][0] == "⟨Z⟩ = 1.20" and "3-core onset" in why[0.017]
    assert any(w.startswith("η_r jump 0.017–0.025") for w in why[0.025]) and "χ_σ peak" in why[0.025]


def test_keep_takes_one_grid_step_either_side_and_brackets_an_off_grid_rate():
    grid = [0.015, 0.017, 0.019, 0.021, 0.023, 0.025, 0.027, 0.029, 0.031, 0.033, 0.035]
    kept = S.keep(grid, {0.021: ["⟨Z⟩ = 1.50"], 0.05: ["3-core onset"], 0.024: ["χ_σ peak"]})
    # 0.021 on the grid: itself and both neighbours; 0.024 off it: 0.023 and 0.025; 0.05 above the
    # grid: its last rate only
    assert list(kept) == [0.019, 0.021, 0.023, 0.025, 0.035]
    assert kept[0.021] == ["⟨Z⟩ = 1.50"]
    assert kept[0.019] == ["next to 0.021 (⟨Z⟩ = 1.50)"]
    assert kept[0.025] == ["next to 0.024 (χ_σ peak)"]
    assert kept[0.035] == ["next to 0.05 (3-core onset)"]


def test_tier_orders_headlines_then_their_neighbours_then_the_network_window():
    assert S.tier(["⟨Z⟩ = 2.35", "χ_σ peak"]) == 0
    assert S.tier(["η_r jump 0.019–0.021 (slope 7.37)"]) == 0
    assert S.tier(["next to 0.021 (η_r jump 0.019–0.021 (slope 7.37), 3-core onset)", "⟨Z⟩ = 1.2"]) == 1
    assert S.tier(["⟨Z⟩ = 1.15", "next to 0.035 (⟨Z⟩ = 1.71)"]) == 2


def test_cut_fills_whole_tiers_in_order_and_the_last_one_cheapest_first():
    head, near, band = ["3-core onset"], ["next to 0.02 (χ_σ peak)"], ["⟨Z⟩ = 1.5"]
    kept = [(0.54, 0.045, head, 1200.0), (0.56, 0.019, head, 1700.0), (0.55, 0.023, near, 900.0),
            (0.55, 0.027, near, 800.0), (0.54, 0.03, band, 100.0)]
    chosen, dropped = S.cut(kept, budget=3700.0)
    # tier 0 whole (2900 s), then tier 1 cheapest first: 0.027 (800 s) fits, 0.023 does not, and
    # nothing after a rate that did not fit is taken (the cheap tier-2 point stays cut)
    assert [(p, r) for p, r, _, _ in chosen] == [(0.54, 0.045), (0.56, 0.019), (0.55, 0.027)]
    assert [(p, r) for p, r, _, _ in dropped] == [(0.55, 0.023), (0.54, 0.03)]
    everything, none = S.cut(kept, budget=float("inf"))
    assert len(everything) == 5 and none == []
