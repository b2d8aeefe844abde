"""``shearnet plot`` / ``shearnet.plots.plot_run``: the single-run sheet.

A simulated run (N = 40, strain 0.05, ``sim`` in conftest.py) for the steady panels; a synthetic oscillatory file
(σ = σ₀ sin(ωt + δ) against γ = γ₀ sin ωt, 100 samples per cycle) for the Lissajous curves,
whose normalised elastic loop must enclose π sin δ.
"""
from __future__ import annotations

import h5py
import numpy as np
import pytest

pytest.importorskip("matplotlib")

from shearnet.cli import main as cli  # noqa: E402
from shearnet.config import default_config, merge  # noqa: E402
from shearnet.io.hdf5 import RunWriter  # noqa: E402
from shearnet.io.sample import FrameSample, RheologySample  # noqa: E402
from shearnet.plots import plot_run  # noqa: E402
from shearnet.plots.run import loop_area, run_sheet_data  # noqa: E402


def test_sheet_numbers_are_the_run_file(sim):
    d = run_sheet_data(sim, discard=0.02)
    with h5py.File(sim, "r") as f:
        strain = f["rheology/strain"][()]
        eta = f["rheology/viscosity"][()]
        Z = f["analysis/Z"][()]
        fstrain = f["analysis/strain"][()]
        fk = f["analysis/f_k"][()]
    assert d["N"] == 40 and d["phi"] == pytest.approx(0.6) and d["seed"] == 3 and d["complete"]
    assert np.array_equal(d["viscosity"], eta) and np.array_equal(d["Z"], Z)
    assert d["mean"]["viscosity"] == pytest.approx(eta[strain >= 0.02 - 1e-12].mean())
    win = fstrain >= 0.02 - 1e-12
    assert d["frames_averaged"] == win.sum() == 7
    assert d["mean"]["Z"] == pytest.approx(Z[win].mean())
    P = d["degree_distribution"]  # normalised by N T; its first moment is the window's <Z>
    assert P.sum() == pytest.approx(1.0) and (np.arange(len(P)) * P).sum() == pytest.approx(Z[win].mean())
    assert np.allclose(d["f_k"].sum(axis=1), 1.0) and np.array_equal(d["f_k"], fk)
    assert d["oscillatory"] is None


def test_plot_run_writes_png_and_pdf(sim, tmp_path, capsys):
    fig, files = plot_run(sim, tmp_path / "a")
    assert [f.name for f in files] == ["sim.png", "sim.pdf"] and all(f.stat().st_size > 5000 for f in files)
    # 6 panels + the twin axis + the rigidity and membership rows (the shared run is analysed with rigidity)
    assert len([ax for ax in fig.axes if ax.get_label() != "<colorbar>"]) == 13
    title = fig._suptitle.get_text()
    assert "N = 40" in title and "φ = 0.6" in title and "seed 3" in title and "γ ≥" in title
    assert cli(["plot", str(sim), "--out", str(tmp_path / "b"), "--formats", "png"]) == 0
    assert (tmp_path / "b" / "sim.png").exists() and not (tmp_path / "b" / "sim.pdf").exists()
    capsys.readouterr()
    for args, msg in (([str(tmp_path / "none.h5")], "does not exist"),
                      ([str(sim), "--formats", "gif"], "unsupported")):
        assert cli(["plot", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("shearnet plot: error:") and msg in err and "\n" not in err


@pytest.fixture(scope="module")
def oscillatory(tmp_path_factory):
    """5 cycles, ω = 2π/T₀ with T₀ = 2, γ₀ = 0.1, phase δ = 30°; G′, G″ per cycle."""
    path = tmp_path_factory.mktemp("osc") / "osc.h5"
    T0, gamma0, delta, n = 2.0, 0.1, np.pi / 6, 100
    w = 2 * np.pi / T0
    t = np.arange(5 * n + 1) * T0 / n
    rng = np.random.default_rng(1)
    with RunWriter(path, config=merge(default_config(), {}), radius=np.ones(8), box=(5.0, 5.0, 5.0), phi=0.3,
                   force_unit="cl", rate_in_force_units=gamma0 * w, flush_interval=None) as wr:
        for k, tk in enumerate(t):
            rate = gamma0 * w * np.cos(w * tk)
            stress = 3.0 * np.sin(w * tk + delta) + 7.0  # an offset the normalisation must remove
            wr.append_rheology(RheologySample(strain=gamma0 * w * tk, time=tk, shear_rate=rate, viscosity=1.0,
                                              stress=np.array([0, 0, stress, 0, 0, 0.0])))
            if k % 50 == 0:
                wr.append_frame(FrameSample(strain=gamma0 * w * tk, time=tk, shear_rate=rate, le_offset=0.0,
                                            positions=rng.random((8, 3)) * 5.0,
                                            particle_stress={"total": np.zeros((8, 6))}))
    with h5py.File(path, "a") as f:
        g = f.create_group("oscillatory")
        g["cycle"] = np.arange(1, 6)
        g["storage_modulus"] = np.full(5, 3.0 / gamma0 * np.cos(delta))
        g["loss_modulus"] = np.full(5, 3.0 / gamma0 * np.sin(delta))
    return path, delta


def test_lissajous_loops(oscillatory, tmp_path):
    path, delta = oscillatory
    d = run_sheet_data(path, discard=0.0)
    loops = d["lissajous"]
    assert len(loops) == 3  # the last three full cycles (maximum of γ to maximum)
    for c in loops:
        assert len(c["gamma"]) in (100, 101)  # one period (and its closing sample when the turn is sampled late)
        assert np.max(np.abs(c["gamma"])) == pytest.approx(1.0) and np.max(np.abs(c["stress"])) == pytest.approx(1.0)
        # elastic loop: area π sin δ (dissipated energy); viscous loop: π cos δ
        assert loop_area(c["gamma"], c["stress"]) == pytest.approx(np.pi * np.sin(delta), rel=2e-3)
        assert loop_area(c["rate"], c["stress"]) == pytest.approx(np.pi * np.cos(delta), rel=2e-3)
    fig, files = plot_run(path, tmp_path, formats=("png",), discard=0.0)
    assert len([ax for ax in fig.axes]) == 10  # 9 panels + the twin axis
    assert files[0].stat().st_size > 5000


def test_run_without_frames_has_its_rheology_panels(tmp_path, capsys):
    """[output] frames = false: η_r and the flow history are drawn, the network panels say why
    they are empty (no error, no traceback)."""
    p = tmp_path / "noframes.h5"
    strain = np.linspace(0.0, 0.2, 21)
    with RunWriter(p, config=merge(default_config(), {}), radius=np.ones(8), box=(5.0, 5.0, 5.0), phi=0.3,
                   force_unit="cl", rate_in_force_units=0.1, flush_interval=None) as wr:
        for g in strain:
            wr.append_rheology(RheologySample(strain=g, time=10 * g, shear_rate=0.1, viscosity=10 + g,
                                              stress=np.array([0, 0, 0.1 * (10 + g), 0, 0, 0.0])))
    d = run_sheet_data(p)
    assert d["net_strain"] is None and d["complete"]
    assert d["discard"] == pytest.approx(0.1)  # a run shorter than twice the transient averages its second half
    assert d["mean"]["viscosity"] == pytest.approx(np.mean(10 + strain[strain >= 0.1 - 1e-12]))
    fig, files = plot_run(p, tmp_path, formats=("png",))
    assert files[0].stat().st_size > 5000
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert sum("no frames in this run" in t for t in texts) == 4
    assert cli(["plot", str(p), "--out", str(tmp_path / "c")]) == 0
    capsys.readouterr()


def test_rigidity_row_only_with_rigidity_data(sim, tmp_path):
    """The online rigidity measures ([analysis] rigidity = true) equal the offline ones on the
    stored frames; the sheet's rigidity row draws them and is left out without them."""
    import shutil

    from shearnet.analysis import Frames, analyze
    from shearnet.analysis.measures import RIGIDITY_MEASURES

    d = run_sheet_data(sim, discard=0.02)
    rig = d["rigidity"]
    off = analyze(Frames.from_h5(sim), measures=["kcore", "largest_cluster"] + list(RIGIDITY_MEASURES))
    with h5py.File(sim, "r") as f:
        a = f["analysis"]
        for key in ("floppy_modes", "redundant", "largest_rigid_fraction", "rigid_cluster", "constraint_coreness"):
            assert np.array_equal(a[key][()], off.series(key)), key
        assert set(a["lifetimes"]) == {"rigid", "lcc", "core3"}
        N = f.attrs["N"]
        assert np.array_equal(rig["rigid"], a["largest_rigid_fraction"][()])
        assert np.array_equal(rig["lcc"], a["lcc_fraction"][()])
        assert np.allclose(rig["floppy_modes"], a["floppy_modes"][()] / N)
    assert np.array_equal(rig["core"], off.core_fraction[:, 3] if off.kmax >= 3 else np.zeros(off.T))
    # no rigid cluster and no 3-core in this short run: both overlaps undefined, and said so (NaN)
    assert np.isnan(rig["core_in_rigid"]).all() and np.isnan(rig["rigid_in_core"]).all()
    assert rig["floppy_modes"][0] == pytest.approx(6 - 3 / 40)  # no contacts: 6 N − 3 floppy modes
    # the membership row: over the window only (strain ≥ 0.02), the LCC's C(Δγ) written out by hand
    with h5py.File(sim, "r") as f:
        a = f["analysis"]
        win = a["strain"][()] >= 0.02 - 1e-12
        lcc = (a["coreness"][()] >= 1)[win].astype(float)
        sizes = a["contact_cluster_size"][()][np.isin(a["contact_cluster_frame"][()], np.flatnonzero(win))]
    mem = rig["membership"]["lcc"]
    T = len(lcc)
    for lag in (0, 1, T // 2):
        x, y = lcc[:T - lag].ravel(), lcc[lag:].ravel()
        c = ((x * y).mean() - x.mean() * y.mean()) / np.sqrt(x.mean() * (1 - x.mean()) * y.mean() * (1 - y.mean()))
        assert mem["autocorrelation"][lag] == pytest.approx(c)
    assert len(mem["autocorrelation"]) == T // 2 + 1
    assert np.array_equal(np.sort(rig["cluster_sizes"]["contact"]), np.sort(sizes))
    plain = tmp_path / "plain.h5"
    shutil.copyfile(sim, plain)
    assert cli(["analyze", str(plain), "--overwrite"]) == 0
    assert run_sheet_data(plain)["rigidity"] is None
    fig, _ = plot_run(plain)
    assert len([ax for ax in fig.axes if ax.get_label() != "<colorbar>"]) == 7  # neither rigidity row
