"""What a referee checks on the sweep figures: labelled log ticks, coreness colours that can be
told apart, N / φ / seeds / averaging window on every figure and in captions.md, both snapshots
(paper Figs. 10 and 11) or the reason one is missing."""
from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

pytest.importorskip("matplotlib")

import matplotlib.colors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

from shearnet.io.hdf5 import open_run  # noqa: E402
from shearnet.plots import data as D  # noqa: E402
from shearnet.plots.figures import FIGURES, K_COLORS, _tick_label, make_figures, tidy_log_axes  # noqa: E402
from shearnet.sweep.averages import averages_of, load_point  # noqa: E402


@pytest.fixture(scope="module")
def one_point(sim):
    """The shared simulated run as a one-point sweep."""
    pd = load_point(sim, discard=0.02)
    row = {"seed": 3, "status": "done"}
    return D.SweepData(out=sim.parent, name="one", points=[pd], rows=[row], n_planned=1, discard=0.02,
                       averages=[averages_of(pd)], all_rows=[row])


def visible_labels(ax, which="y"):
    ax.figure.canvas.draw()
    axis = ax.yaxis if which == "y" else ax.xaxis
    lo, hi = sorted(ax.get_ylim() if which == "y" else ax.get_xlim())
    return [t.get_text() for t, v in zip(axis.get_ticklabels(), axis.get_majorticklocs())
            if lo <= v <= hi and t.get_text()]


@pytest.mark.parametrize("span, expected, count", [((20, 600), ["20", "50", "100", "200", "500"], 5),
                                                   ((0.005, 0.15), ["0.005", "0.01", "0.02", "0.05", "0.1"], 5),
                                                   ((1.1e4, 2.6e4), ["20000"], 3),  # 1..9 x 10^n on a sliver
                                                   # the pilot's rates: a quarter decade, halves
                                                   ((0.017, 0.033), ["0.02", "0.025", "0.03"], 3),
                                                   ((1, 1e5), [], 6)])  # every decade
def test_log_axes_have_labelled_ticks(span, expected, count):
    fig, ax = plt.subplots()
    ax.semilogy([0, 1], span)
    ax.set_ylim(*span)
    tidy_log_axes(fig)
    got = visible_labels(ax)
    assert all(e in got for e in expected) and len(got) >= count, got
    plt.close(fig)


def test_tick_label():
    assert [_tick_label(v) for v in (0.005, 0.02, 1, 20, 500, 1e6, 2e-7, 0.025, 1.5, 0.0175)] == \
        ["0.005", "0.02", "1", "20", "500", r"$10^{6}$", r"$2\times10^{-7}$", "0.025", "1.5", "0.0175"]


def _lab(c):
    """CIE L*a*b* (D65) of a matplotlib colour: an independent colour-difference measure."""
    rgb = np.array(matplotlib.colors.to_rgb(c))
    lin = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ lin
    f = np.cbrt(xyz / np.array([0.9505, 1.0, 1.089]))
    f = np.where(xyz / np.array([0.9505, 1.0, 1.089]) > (6 / 29) ** 3, f,
                 xyz / np.array([0.9505, 1.0, 1.089]) / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


def test_coreness_colours_can_be_told_apart():
    """Every pair of coreness colours differs by ΔE*ab ≥ 30 (the old grey/black pair of fig10
    was 0.55 grey against black, told apart by lightness alone under transparency)."""
    for a, b in itertools.combinations(range(5), 2):
        dE = np.linalg.norm(_lab(K_COLORS[a]) - _lab(K_COLORS[b]))
        assert dE >= 30, (a, b, dE)


def test_every_figure_states_its_data_and_captions_list_all(one_point, tmp_path):
    txt = D.describe(one_point)
    assert txt.startswith("N = 40; φ = 0.6; 1 seed per point (seed 3); averages over strain ≥ 0.02 of runs to 0.05")
    assert "(7 frames per point)" in txt
    done = make_figures(one_point, tmp_path, formats=("png",), dpi=40)
    assert set(done) == set(FIGURES) and "fig11_snapshot_3core" in FIGURES
    assert isinstance(done["fig10_snapshot_2core"], list)  # the last frames of the run hold a 2-core
    assert "maximum coreness 3" in done["fig11_snapshot_3core"]  # no 3-core in this run: said, not silent
    cap = (tmp_path / "captions.md").read_text()
    assert txt in cap
    for name in FIGURES:
        assert f"* `{name}`: Fig. " in cap
    assert "fig11_snapshot_3core`: Fig. 11" in cap and "skipped" in cap.split("fig11_snapshot_3core")[1].split("\n")[0]
    # a second call with --only keeps the other captions
    make_figures(one_point, tmp_path, formats=("png",), only=["fig02"], dpi=40)
    assert (tmp_path / "captions.md").read_text().count("* `") == len(FIGURES)


def test_snapshot_frame_has_the_largest_k_core(one_point, sim):
    s = D.snapshot(one_point, 2)
    with open_run(sim) as rd:
        fr = rd.frame(s["frame"])
        mc = rd.file["analysis/max_coreness"][()]
        strain = rd.file["analysis/strain"][()]
    g = nx.Graph()
    g.add_nodes_from(range(40))
    g.add_edges_from(map(tuple, fr.pairs[fr.state >= 2]))
    lcc = g.subgraph(max(nx.connected_components(g), key=len))
    core = nx.core_number(lcc)
    assert max(core.values()) == 2 and mc[s["frame"]] == 2
    assert s["core_fraction"] == pytest.approx(sum(v >= 2 for v in core.values()) / 40)
    assert np.array_equal(s["coreness"] >= 2, np.isin(np.arange(40), [i for i, v in core.items() if v >= 2]))
    # no frame after the transient with max coreness 2 has a larger 2-core
    nets = one_point.points[0].net
    cand = np.nonzero((strain >= 0.02 - 1e-12) & (mc == 2))[0]
    assert s["core_fraction"] == pytest.approx(nets.core_fraction[cand, 2].max())
    with pytest.raises(Exception, match="maximum coreness 3"):
        D.snapshot(one_point, 3)


def test_points_csv_draws_the_average_figures_like_the_run_files(one_point, tmp_path, capsys):
    """`shearnet figures --from-csv` (docs/figures without the study's run files): the same
    per-point averages (6 significant digits in the CSV) and description as the run files."""
    from shearnet.cli import main as cli
    from shearnet.plots.figures import AVERAGE_FIGURES

    csv = D.write_points_csv(one_point, tmp_path / "points.csv")
    sd = D.load_points_csv(csv)
    assert D.describe(sd) == D.describe(one_point)
    a, b = D.averages_by_phi(sd)[0.6], D.averages_by_phi(one_point)[0.6]
    for k in ("rate", "viscosity", "n", "Z", "Z_net", "lcc_fraction", "lcc_extent_z", "f1", "f2"):
        assert np.allclose(a[k], b[k], rtol=1e-5, equal_nan=True), k
    assert cli(["figures", "--from-csv", str(csv), "--out", str(tmp_path / "f"), "--formats", "png", "--dpi", "40"]) == 0
    out = capsys.readouterr().out
    assert sorted(p.stem for p in (tmp_path / "f").glob("*.png")) == sorted(AVERAGE_FIGURES)
    assert out.count("skipped: needs the run files") == len(FIGURES) - len(AVERAGE_FIGURES)
    for args, msg in ((["--out", "x"], "give a sweep folder"),
                      ([str(tmp_path), "--from-csv", str(csv), "--out", "x"], "not both"),
                      (["--from-csv", str(tmp_path / "none.csv"), "--out", "x"], "no such points CSV"),
                      (["--from-csv", str(csv), "--csv", "y.csv", "--out", "x"], "need the sweep folder")):
        assert cli(["figures", *args]) == 2
        assert msg in capsys.readouterr().err


def test_compact_copy_keeps_both_snapshot_frames(one_point, sim, tmp_path):
    """sweep.compact keeps the positions of the Fig. 10 (and, when there is one, Fig. 11) frame."""
    from shearnet.sweep.compact import compact_point

    compact_point(sim, tmp_path / "c.h5", discard=0.02)
    pd = load_point(tmp_path / "c.h5", discard=0.02)
    small = D.SweepData(out=tmp_path, name="c", points=[pd], rows=one_point.rows, n_planned=1, discard=0.02,
                        averages=[averages_of(pd)], all_rows=one_point.rows)
    a, b = D.snapshot(small, 2), D.snapshot(one_point, 2)
    assert a["frame"] == b["frame"] and np.array_equal(a["coreness"], b["coreness"])
    np.testing.assert_allclose(a["positions"], b["positions"], rtol=1e-6, atol=1e-5)
    with open_run(tmp_path / "c.h5") as rd:
        assert rd.compact and sorted(rd.file["snapshot"]) == ["k2"]  # this run has no 3-core


def test_rigidity_figure_from_a_small_run_and_skipped_without_data(one_point, sim, tmp_path):
    """fig20 from the shared run (analysed with rigidity): the per-point numbers are the
    window averages of /analysis; a sweep without rigidity data skips it, saying why."""
    import dataclasses

    rb = D.rigidity_by_phi(one_point)[0.6]
    with open_run(sim) as rd:
        a = rd.file["analysis"]
        win = a["strain"][()] >= 0.02 - 1e-12
        assert rb["floppy"][0] == pytest.approx(a["floppy_modes"][()][win].mean() / 40)
        assert rb["lcc"][0] == pytest.approx(a["lcc_fraction"][()][win].mean())
        assert rb["Z"][0] == pytest.approx(a["Z"][()][win].mean())
        assert rb["rigid"][0] == pytest.approx(a["largest_rigid_fraction"][()][win].mean())
    done = make_figures(one_point, tmp_path, formats=("png",), only=["fig20", "fig21"], dpi=40)
    assert isinstance(done["fig20_rigidity"], list) and done["fig20_rigidity"][0].stat().st_size > 5000
    assert isinstance(done["fig21_lifetimes"], list) and done["fig21_lifetimes"][0].stat().st_size > 5000, done
    # fig21 on the shared run (window 0.02-0.05, frames 0.005 apart): the LCC's e-folding strain
    # over blocks of 3 frames (0.015; lags to 1), written out pair by pair
    from shearnet.analysis.rigidity.lifetimes import e_folding_strain
    from shearnet.analysis.rigidity.run import memberships
    from test_seeds import brute_c

    lt = D.lifetimes_by_phi(one_point, block_strain=0.015)[0.6]
    pd = one_point.points[0]
    ms = {s: m[pd.fsel] for s, m in memberships(pd.net).items()}
    lcc = ms["lcc"]
    blocks = [lcc[i:i + 3] for i in range(0, 3 * (len(lcc) // 3), 3)]
    want = e_folding_strain(0.005 * np.arange(2), [brute_c(blocks, 0), brute_c(blocks, 1)])
    assert lt["lcc_frames"][0] == int(lcc.any(axis=1).sum()) > 0 and len(blocks) >= 2
    assert lt["lcc_efold"][0] == pytest.approx(want if np.isfinite(want) else np.inf)
    assert lt["rigid_frames"][0] == int(ms["rigid"].any(axis=1).sum())
    pd = one_point.points[0]
    net = pd.net
    bare = type(net)(net.N, net.volume, {k: v for k, v in net.data.items() if k not in
                                         ("largest_rigid_fraction", "rigid_cluster", "floppy_modes")}, net.meta)
    sd = dataclasses.replace(one_point, points=[dataclasses.replace(pd, net=bare)])
    done = make_figures(sd, tmp_path / "b", formats=("png",), only=["fig20"], dpi=40)
    assert "no point has rigidity data" in done["fig20_rigidity"]
