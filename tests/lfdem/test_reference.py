"""Agreement with the C++ LF_DEM (tests/data/lfdem/README.md gives the tolerances).

Runs go through the same path as ``shearnet lfdem``: LF_DEM's parameter and configuration
files are translated by :func:`shearnet.io.lfdem.compat.lfdem_to_config`.
"""
import math

import h5py
import numpy as np
import pytest

from data import reference_dir
from shearnet.cli import main as cli_main
from shearnet.config import build_simulation
from shearnet.analysis.run import block_sem
from shearnet.io.lfdem.compat import lfdem_to_config
from shearnet.runner import run_config

REF = reference_dir()
CHECK = REF / "lfdem-check"
CLM = REF / "lfdem-clm-N500"
CONF200 = CHECK / "D3N200VF0.45Bidi1.4_0.5Cubic_1.dat"


def _data(path):
    return np.loadtxt(path, comments="#")


class _Collect:
    def __init__(self):
        self.rows = []

    def write(self, sim, smp):
        self.rows.append(smp)


def test_gamma0_bulk_stress_and_stresslets():
    """γ = 0 stress of the N = 200 check configuration: bulk to 1e-4, stresslets to 1e-3."""
    cfg = lfdem_to_config(CHECK / "gamma0-hydro" / "hydro_gamma0.txt", CONF200, rate="1h")
    sim = build_simulation(cfg)
    sim.initialize()
    smp = sim.sample()
    st = _data(next((CHECK / "gamma0-hydro").glob("st_*.dat")))[0]
    data = _data(next((CHECK / "gamma0-hydro").glob("data_*.dat")))[0]
    sig = smp.stress["total"] * sim.units.stress_factor
    np.testing.assert_allclose(sig, st[3:9], rtol=1e-4, atol=1e-4 * np.abs(st[3:9]).max() * 0)
    d = smp.derived
    assert d["viscosity"] == pytest.approx(5.2027, rel=1e-4)
    assert d["N1"] == pytest.approx(-0.0449496, rel=1e-4)
    assert d["N2"] == pytest.approx(-0.0849477, rel=1e-4)
    assert d["pressure"] * sim.units.stress_factor == pytest.approx(0.088077, rel=1e-4)
    assert data[3] == pytest.approx(5.2027)  # the file is what we think it is
    pst = _data(next((CHECK / "gamma0-hydro").glob("pst_*.dat")))[:200]
    mine = smp.particle_stress["hydro"] * sim.units.stress_factor
    rel = np.linalg.norm(mine - pst[:, 6:12]) / np.linalg.norm(pst[:, 6:12])
    assert rel < 1e-3
    np.testing.assert_allclose(mine[0], [5.04842, -6.61369, 42.0597, -0.416618, 0.764305, -5.62214], rtol=1e-4)
    # velocities (max non-affine speeds of the data file, columns 23-24)
    v = sim.velocities()
    assert np.linalg.norm(v[:, :3], axis=1).max() == pytest.approx(0.98891, rel=1e-4)
    assert np.linalg.norm(v[:, 3:], axis=1).max() == pytest.approx(0.32808, rel=1e-4)


def test_gamma0_without_stokes_drag():
    """spec §11.4 column sd_coeff = 1e-8: η_r = 4.62741."""
    cfg = lfdem_to_config(CHECK / "gamma0-hydro" / "hydro_gamma0.txt", CONF200, rate="1h")
    cfg["hydro"]["sd_coeff"] = 1e-8
    sim = build_simulation(cfg)
    sim.initialize()
    d = sim.sample(per_particle=False).derived
    assert d["viscosity"] == pytest.approx(4.62741, rel=1e-4)
    assert d["N1"] == pytest.approx(-0.10406, rel=1e-3)
    assert d["N2"] == pytest.approx(-0.063103, rel=1e-3)


def test_rate_controlled_repulsive_regression_line_by_line(tmp_path):
    """LF_DEM -r 0.2r <.bin> repulsive.txt: η_r and its hydrodynamic part within 1e-5 at every
    output. Measured 1.18e-6 and 9.6e-7: the file's 6-digit print precision (half a unit of
    the last digit of η_r ≈ 4.63 is 1.1e-6), so 1e-5 leaves ~10× for platform round-off.

    The v2.0 LF_DEM that wrote the file emits its first line after one step (strain 5e-5),
    so the sample clock is phased by one step.
    """
    cfg = lfdem_to_config(CHECK / "repulsive.txt", CHECK / "D3N200VF0.45Bidi1.4_0.5Cubic_1.bin", rate="0.2r")
    cfg["run"]["sample_phase"] = cfg["integrator"]["dt"]
    cfg["run"]["sample_step"] = "none"  # v2.0 sampled inside its last step, without HEAD's zero-length step
    cfg["run"]["strain"] = 0.0101
    sim = build_simulation(cfg)
    rec = _Collect()
    sim.add_writer(rec, cfg["run"]["sample_interval"], cfg["run"]["sample_phase"])
    sim.run(cfg["run"]["strain"])
    ref = _data(next(CHECK.glob("data_*_repulsive_rate0.2r.dat")))
    assert len(rec.rows) == len(ref) == 11
    for smp, row in zip(rec.rows, ref):
        assert smp.strain == pytest.approx(row[1], abs=1e-9)
        assert smp.derived["viscosity"] == pytest.approx(row[3], rel=1e-5)
        assert smp.derived["viscosity_hydro"] == pytest.approx(row[4], rel=1e-5)
        assert smp.rate * sim.units.force_factor == pytest.approx(row[2], rel=1e-12)
    # the interaction count follows LF_DEM's too (new pairs appear at the same outputs)
    assert len(sim.pairs) == int(ref[-1, 21])


def test_lfdem_cli_writes_run_file(tmp_path):
    out = tmp_path / "rep.h5"
    rc = cli_main(["lfdem", "-r", "0.2r", str(CHECK / "D3N200VF0.45Bidi1.4_0.5Cubic_1.bin"),
                   str(CHECK / "repulsive.txt"), "--out", str(out), "--quiet"])
    assert rc == 0
    with h5py.File(out, "r") as f:
        eta = f["rheology/viscosity"][:]
        strain = f["rheology/strain"][:]
        assert f.attrs["force_unit"] == "r"
        np.testing.assert_allclose(strain, np.arange(11) * 1e-3, atol=1e-9)
        # HEAD-style sampling starts at γ = 0; the stored line at 5e-5 lies between ours
        ref = _data(next(CHECK.glob("data_*_repulsive_rate0.2r.dat")))
        assert abs(eta[0] / ref[0, 3] - 1) < 2e-3
        assert f["frames/positions"].shape == (2, 200, 3)


@pytest.fixture(scope="module")
def clm_run():
    """LF_DEM's N = 500 critical-load run (``-r 0.1cl``) from its own configuration to strain
    0.3, through the thickening (η_r 18 → 326); ≈ 40 s."""
    cfg = lfdem_to_config(CLM / "clm_mu1.txt", CLM / "D3N500VF0.56Bidi1.4_0.5Cubic_1_.dat", rate="0.1cl")
    sim = build_simulation(cfg)
    rec = _Collect()
    sim.add_writer(rec, 0.01)
    sim.run(0.05)
    at005 = sim.diagnostics()
    sim.run(until=0.3)
    return sim, rec.rows, at005


def test_clm_n500_follows_lfdem_through_thickening(clm_run):
    """Every sample to strain 0.08 within 1 % of LF_DEM (measured ≤ 0.55 % with LF_DEM's step
    rule and its zero-length sampling step), the first 0.05 strain within 0.1 % (measured
    ≤ 0.025 %), the pre-contact sample at γ = 0.03 within 2e-5 (measured 3.4e-6; 1.5e-4 without
    the sampling step, which activates a pair found in the last step), and the mean over 0.1–0.3
    within 1 % (measured 0.41 %). Single samples carry a time-discretisation part of ~1 % in the
    contact stress and part after 0.09 (docs/physics.md, "Compared with LF_DEM")."""
    sim, rows, _ = clm_run
    ref = _data(next(CLM.glob("data_*.dat")))
    assert rows[0].derived["viscosity"] == pytest.approx(18.0521, rel=1e-4)
    assert len(rows) == 31
    strain = np.array([r.strain for r in rows])
    eta = np.array([r.derived["viscosity"] for r in rows])
    np.testing.assert_allclose(strain, ref[:31, 1], atol=1e-9)
    rel = np.abs(eta / ref[:31, 3] - 1)
    assert rel[3] < 2e-5
    assert rel[strain <= 0.05 + 1e-9].max() < 1e-3
    assert rel[strain <= 0.08 + 1e-9].max() < 1e-2
    window = strain >= 0.1 - 1e-9
    assert abs(eta[window].mean() / ref[:31][window, 3].mean() - 1) < 1e-2
    # LF_DEM's step rule (slip of every active contact): 2 546 steps to strain 0.3 here
    assert 2400 < sim.steps < 2650


def test_clm_n500_contacts_follow_lfdem(clm_run):
    _, _, d = clm_run
    ref = _data(next(CLM.glob("data_*.dat")))
    # at γ = 0.05: contact number and frictional contact number columns (18, 19): the same
    # contacts (29 and 19 of them), so equal to the printed digits
    assert d["contacts_per_particle"] == pytest.approx(ref[5, 17], abs=1e-9)
    assert d["frictional_contacts_per_particle"] == pytest.approx(ref[5, 18], abs=1e-9)


@pytest.mark.slow
def test_clm_n500_statistics_match_lfdem(tmp_path):
    """Time-averaged η_r and frictional Z over strain 0.5–1.45 within 2 standard errors of the
    difference (block averages), starting from the same configuration (~15 min)."""
    cfg = lfdem_to_config(CLM / "clm_mu1.txt", CLM / "D3N500VF0.56Bidi1.4_0.5Cubic_1_.dat", rate="0.1cl")
    cfg["run"]["strain"] = 1.45
    cfg["output"]["frames"] = False
    out = tmp_path / "clm.h5"
    run_config(cfg, out)
    ref = _data(next(CLM.glob("data_*.dat")))
    with h5py.File(out, "r") as f:
        strain = f["rheology/strain"][:]
        eta = f["rheology/viscosity"][:]
        z = f["rheology/frictional_contacts_per_particle"][:]
    for mine, theirs in ((eta[strain >= 0.5], ref[ref[:, 1] >= 0.5, 3]), (z[strain >= 0.5], ref[ref[:, 1] >= 0.5, 18])):
        diff = abs(mine.mean() - theirs.mean())
        err = math.hypot(block_sem(mine, 5), block_sem(theirs, 5))
        assert diff < 2 * err + 1e-12, (mine.mean(), theirs.mean(), err)


def test_output_units_follow_lfdem(tmp_path):
    """The run file's /rheology in the force units of the run (spec §1.4) against LF_DEM's own
    output in repulsion units (``data_``/``st_`` of the -r 0.2r regression): time, strain, rate,
    stress tensors by group, η_r, N1, N2 and the particle pressure on the first three lines.
    Measured: stresses ≤ 6.3e-7 of the largest component, η_r and the scalars ≤ 1.2e-6 (the
    6-digit print precision); the tolerances leave ~10× for platform round-off."""
    out = tmp_path / "rep.h5"
    cfg = lfdem_to_config(CHECK / "repulsive.txt", CHECK / "D3N200VF0.45Bidi1.4_0.5Cubic_1.bin", rate="0.2r")
    cfg["run"]["sample_phase"] = cfg["integrator"]["dt"]  # the v2.0 sample clock, as in the regression above
    cfg["run"]["sample_step"] = "none"
    cfg["run"]["strain"] = 2.1e-3
    run_config(cfg, out)
    data = _data(next(CHECK.glob("data_*_repulsive_rate0.2r.dat")))[:3]
    st = _data(next(CHECK.glob("st_*_repulsive_rate0.2r.dat")))[:3]
    with h5py.File(out, "r") as f:
        assert f.attrs["force_unit"] == "r"
        rh = {k: f["rheology"][k][:] for k in f["rheology"]}
    assert len(rh["strain"]) == 3
    np.testing.assert_allclose(rh["strain"], data[:, 1], rtol=1e-9)
    np.testing.assert_allclose(rh["time"], data[:, 0], rtol=1e-9)  # time in 6πη0a²/F_R: strain / 0.2
    np.testing.assert_allclose(rh["shear_rate"], data[:, 2], rtol=1e-12)
    scale = np.abs(st[:, 3:9]).max()
    for name, col in (("stress", 3), ("stress_hydro", 9), ("stress_repulsion", 21)):  # xx, xy, xz, yz, yy, zz
        np.testing.assert_allclose(rh[name], st[:, col:col + 6], rtol=0, atol=1e-5 * scale, err_msg=name)
    np.testing.assert_allclose(rh["stress"][:, 2], data[:, 9], rtol=1e-5)  # shear stress column
    for name, col in (("viscosity", 3), ("N1", 10), ("N2", 11), ("pressure", 12)):
        np.testing.assert_allclose(rh[name], data[:, col], rtol=1e-5, err_msg=name)


def test_stress_controlled_repulsive_regression():
    """LF_DEM -s 5r <.dat> repulsive_stress.txt: rate and viscosity at every output within 1e-3
    (measured ≤ 5e-6; pairs found in the last step before a sample are active in it, as in
    LF_DEM's zero-length sampling step, docs/physics.md)."""
    cfg = lfdem_to_config(CHECK / "repulsive_stress.txt", CONF200, stress="5r")
    sim = build_simulation(cfg)
    rec = _Collect()
    sim.add_writer(rec, 1e-3)
    sim.run(0.01)
    ref = _data(next(CHECK.glob("data_*_repulsive_stress_stress5r.dat")))
    assert len(rec.rows) == len(ref) == 11
    errs = []
    for smp, row in zip(rec.rows, ref):
        assert smp.strain == pytest.approx(row[1], abs=1e-9)
        assert smp.stress["total"][2] * sim.units.stress_factor == pytest.approx(5.0, rel=1e-10)
        errs.append(max(abs(smp.rate / row[2] - 1), abs(smp.derived["viscosity"] / row[3] - 1)))
        assert smp.time == pytest.approx(row[0], rel=2e-4)
    errs = np.array(errs)
    assert errs.max() < 1e-3
    assert errs.max() < 1e-5  # what it measures now: a regression here is a change of behaviour
