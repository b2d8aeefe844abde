"""LF_DEM quirks are reproduced by default and each can be switched off (spec §13)."""
import numpy as np
import pytest

from data import reference_dir
from shearnet.config import build_simulation
from shearnet.contact import kernels as CK
from shearnet.hydro import resistance as HR
from shearnet.io.lfdem.compat import lfdem_to_config

CHECK = reference_dir() / "lfdem-check"


def _gamma0(**hydro):
    cfg = lfdem_to_config(CHECK / "gamma0-hydro" / "hydro_gamma0.txt", CHECK / "D3N200VF0.45Bidi1.4_0.5Cubic_1.dat",
                          rate="1h")
    cfg["hydro"].update(hydro)
    sim = build_simulation(cfg)
    sim.initialize()
    return sim.sample()


def test_traceless_option_removes_lubrication_pressure_only():
    lf = _gamma0()
    tl = _gamma0(traceless_stresslet=True)
    assert lf.derived["pressure"] > 1e-3  # LF_DEM: lubrication stresslets carry a trace
    assert abs(tl.derived["pressure"]) < 1e-12  # no contacts, no repulsion: Π = 0
    assert tl.derived["viscosity"] == pytest.approx(lf.derived["viscosity"], rel=1e-12)


def test_rotational_stresslet_textbook_differs_but_not_for_viscosity_sign():
    ym = _gamma0()
    yh = _gamma0(rotational_stresslet="YH")
    assert ym.derived["viscosity"] == pytest.approx(5.2027, rel=1e-4)
    assert abs(yh.derived["viscosity"] - ym.derived["viscosity"]) > 1e-4


def test_einstein_stresslet_adds_dilute_term():
    base = _gamma0()
    ein = _gamma0(einstein_stresslet=True)
    # 1 + 2.5 φ: the one-body term adds 2.5 φ to η_r exactly
    phi = 0.450002
    assert ein.derived["viscosity"] - base.derived["viscosity"] == pytest.approx(2.5 * phi, rel=1e-4)


@pytest.mark.parametrize("ratio", [1.0, 1.4])
def test_dashpot_torque_rules(ratio):
    rad = np.array([1.0, ratio])
    n = np.array([[0.48, 0.6, 0.64]])
    d = n * (1.0 + ratio) * 0.999
    pi, pj = np.array([0], np.int32), np.array([1], np.int32)
    kind = np.array([HR.KIND_DASHPOT], np.int8)
    cn, ct = 40.0, 6.9
    lever, block = np.zeros((2, 6)), np.zeros((2, 6))
    HR.rhs_dashpot(pi, pj, n, d, kind, rad, cn, ct, 1.0, lever, True)
    HR.rhs_dashpot(pi, pj, n, d, kind, rad, cn, ct, 1.0, block, False)
    # block rule = −R^d · (affine velocities of the pair)
    diag, offd = HR.assemble(pi, pj, n, np.array([-0.001]), kind, rad, 0.0, HR.LUB_TANGENTIAL, 1e-3, cn, ct)
    R = np.zeros((12, 12))
    R[:6, :6], R[6:, 6:], R[6:, :6], R[:6, 6:] = diag[0], diag[1], offd[0], offd[0].T
    U = np.zeros(12)
    U[6] = d[0, 2]
    U[4] = U[10] = 0.5
    np.testing.assert_allclose(block.ravel(), -R @ U, atol=1e-12)
    np.testing.assert_allclose(lever[:, :3], block[:, :3], atol=1e-12)  # forces agree
    if ratio == 1.0:
        np.testing.assert_allclose(lever, block, atol=1e-12)  # equal spheres: the rules coincide
    else:
        assert np.abs(lever[:, 3:] - block[:, 3:]).max() > 1e-3


def test_rotate_keeps_stretch_length_project_shrinks_it():
    n_old = np.array([[0.0, 0.0, 1.0]])
    th = 0.1
    n_new = np.array([[np.sin(th), 0.0, np.cos(th)]])
    xt = np.array([[0.01, 0.0, 0.0]])
    rot = xt.copy()
    CK.rotate_stretch(n_old, n_new, np.array([2], np.int8), rot)
    assert np.linalg.norm(rot) == pytest.approx(0.01, rel=1e-12)
    assert abs(rot[0] @ n_new[0]) < 1e-15
    proj = xt - (xt[0] @ n_new[0]) * n_new
    assert np.linalg.norm(proj) == pytest.approx(0.01 * np.cos(th), rel=1e-12)
