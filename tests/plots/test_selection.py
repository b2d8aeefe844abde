"""Which run each of Figs. 13 and 17-19 draws, on hand-built sweeps whose answers are read off
the construction (paper §IV, §IV A and the figure captions)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import matplotlib.pyplot as plt  # noqa: E402

from shearnet.analysis import Frame, Frames, analyze  # noqa: E402
from shearnet.plots import data as D  # noqa: E402
from shearnet.plots.figures import FIGURES, make_figures  # noqa: E402
from shearnet.sweep.averages import PointData, averages_of  # noqa: E402

N = 8
EMPTY: list = []
TRIANGLE = [(0, 1), (1, 2), (0, 2)]  # a 2-core, no 3-core
K4 = [(a, b) for a in range(4) for b in range(a + 1, 4)]  # a 3-core


def point(phi: float, rate: float, edges, stress: float, T: int = 6) -> PointData:
    """T frames (strain 0, 0.1, ...) of the same contact graph, constant stress σ."""
    s = np.zeros((N, 6))
    s[:, 2] = 1.0
    e = np.asarray(edges, np.int64).reshape(-1, 2)
    frames = [Frame(positions=None, radii=None, box=np.array([10.0, 10.0, 10.0]), pairs=e,
                    state=np.full(len(e), 2), n=N, strain=0.1 * t, stress=s) for t in range(T)]
    net = analyze(Frames.from_frames(frames))
    strain = np.asarray(net.strain, float)
    return PointData(path=Path(f"phi{phi}_rate{rate}.h5"), phi=phi, rate=rate, N=N, strain=strain,
                     stress=np.full(T, stress), viscosity=np.full(T, stress / rate), net=net, discard=0.0,
                     complete=True)


def sweep(points: list[PointData]) -> D.SweepData:
    rows = [{"seed": 1, "status": "done"} for _ in points]
    return D.SweepData(out=Path("."), name="hand-built", points=points, rows=rows, n_planned=len(points),
                       discard=0.0, averages=[averages_of(p) for p in points], all_rows=rows)


# φ = 0.55: no contact, triangle (the onset: a 2-shell in every frame), triangle, K4 (first
# 3-core) ... The stress rises most steeply from 0.04 to 0.05: χ by np.gradient's central
# differences on the 0.01 grid: χ(0.04) = (5 − 1.2)/0.02 = 190, χ(0.05) = (5.5 − 1.3)/0.02 = 210,
# χ(0.06) = (5.5 − 5)/0.01 = 50: the χ_σ peak is at 0.05, not at the first 3-core (0.04).
P55 = [(0.01, EMPTY, 1.0), (0.02, TRIANGLE, 1.1), (0.03, TRIANGLE, 1.2), (0.04, K4, 1.3), (0.05, K4, 5.0),
       (0.06, K4, 5.5)]
# φ = 0.56: the first 3-core (0.03) comes one rate after the onset (0.02): "one rate below the
# first 3-core" is the onset run itself. χ: (2 − 1)/0.01 = 100, (10 − 1)/0.02 = 450, (10 − 2)/0.01 = 800.
P56 = [(0.01, EMPTY, 1.0), (0.02, TRIANGLE, 2.0), (0.03, K4, 10.0)]


@pytest.fixture(scope="module")
def sd():
    return sweep([point(0.55, r, e, s) for r, e, s in P55] + [point(0.56, r, e, s) for r, e, s in P56])


def titles(fig) -> list[str]:
    return [ax.get_title() for ax in fig.axes if ax.get_title()]


def test_fig19_is_at_the_chi_peak(sd):
    """Paper Fig. 19: 'at peak in stress susceptibility' — here 0.05 (φ = 0.55), 0.03 (φ = 0.56)."""
    cp = D.pick_core_stress_points(sd)
    assert {phi: p.rate for phi, p in cp["max_chi"].items()} == {0.55: 0.05, 0.56: 0.03}
    assert cp["core3_onset"] == {0.55: 0.04, 0.56: 0.03}
    fig = FIGURES["fig19_core_stress_max_chi"](sd)
    t = titles(fig)
    assert "φ = 0.55, γ̇ = 0.05: time series\nmax χ_σ; 3-core onset at γ̇ = 0.04" in t
    assert "φ = 0.56, γ̇ = 0.03: time series\nmax χ_σ; 3-core onset at γ̇ = 0.03" in t
    assert "susceptibility" in fig._suptitle.get_text()
    plt.close(fig)


def test_fig17_and_fig18_never_draw_the_same_run(sd, tmp_path):
    cp = D.pick_core_stress_points(sd)
    assert {phi: p.rate for phi, p in cp["onset"].items()} == {0.55: 0.02, 0.56: 0.02}
    # φ = 0.55: one rate below the 3-core onset (0.04) is 0.03, not the onset; φ = 0.56 left out
    assert {phi: p.rate for phi, p in cp["below_3core"].items()} == {0.55: 0.03}
    assert "onset run of Fig. 17 (γ̇ = 0.02)" in cp["left_out"]["below_3core"][0.56]
    for phi, p in cp["below_3core"].items():
        assert p is not cp["onset"][phi]
    fig = FIGURES["fig18_core_stress_below_3core"](sd)
    assert [x for x in titles(fig) if "time series" in x] == ["φ = 0.55, γ̇ = 0.03: time series"]
    assert "φ = 0.56 left out" in fig._suptitle.get_text()
    plt.close(fig)
    # a sweep of φ = 0.56 alone has no run for Fig. 18: skipped, with the reason
    only56 = sweep([point(0.56, r, e, s) for r, e, s in P56])
    done = make_figures(only56, tmp_path, formats=("png",), only=["fig17", "fig18"], dpi=30)
    assert isinstance(done["fig17_core_stress_onset"], list)
    assert done["fig18_core_stress_below_3core"] == (
        "skipped: no run just below the 3-core onset other than the onset run of Fig. 17: φ = 0.56: the rate "
        "just below the 3-core onset is the onset run of Fig. 17 (γ̇ = 0.02)")
    assert "onset run of Fig. 17" in (tmp_path / "captions.md").read_text()


def test_fig13_is_at_the_papers_phi(sd):
    """Paper Fig. 13: φ = 0.54 and 0.55 at their highest rates. The sweep (0.55, 0.56) has 0.55,
    which is also the closest to 0.54: one panel, φ = 0.55 at 0.06; φ = 0.56 is not drawn."""
    (pan,) = D.fig13_picks(sd)
    assert pan["phi"] == 0.55 and pan["point"].rate == 0.06 and pan["targets"] == [0.54, 0.55]
    assert pan["note"] == "closest to the paper's φ = 0.54 (not in the sweep)"
    fig = FIGURES["fig13_fk_distribution"](sd)
    (t,) = titles(fig)
    assert t.replace("\n", " ") == "φ = 0.55, γ̇ = 0.06 (highest rate) closest to the paper's φ = 0.54 (not in the sweep)"
    plt.close(fig)
    # neither paper φ in the sweep: 0.53 stands for 0.54 and 0.56 for 0.55, both said
    other = sweep([point(0.53, 0.02, TRIANGLE, 1.0), point(0.56, 0.01, EMPTY, 1.0), point(0.56, 0.03, K4, 2.0)])
    assert [(p["phi"], p["point"].rate, p["note"]) for p in D.fig13_picks(other)] == [
        (0.53, 0.02, "closest to the paper's φ = 0.54 (not in the sweep)"),
        (0.56, 0.03, "closest to the paper's φ = 0.55 (not in the sweep)")]
    # 0.54 and 0.56 are equally close to 0.55: the larger φ (the DST side) is drawn for it
    tie = sweep([point(0.54, 0.02, TRIANGLE, 1.0), point(0.56, 0.02, TRIANGLE, 1.0)])
    assert [(p["phi"], p["note"]) for p in D.fig13_picks(tie)] == [
        (0.54, ""), (0.56, "closest to the paper's φ = 0.55 (not in the sweep)")]
