"""Two-sphere resistances against the asymptotic forms (spec §4.3–§4.6, §11.1)."""
import math

import numpy as np
import pytest

from shearnet.hydro import resistance as HR
from shearnet.hydro.lubrication import NAMES, prefactors
from shearnet.stress import ROT_YM, stresslet_gu, stresslet_me

# spec §4.3 table: (ii, ij, ji, jj) for a_i = 1, a_j = 1.4
TABLE_14 = {
    "XA": (.28356, -.28356, -.28356, .28356), "YA": (.19769, -.19769, -.19769, .19769),
    "YB": (-.17500, .17500, -.29944, .29944), "YC": (.31111, .10889, .10889, .60978),
    "XG": (.28356, -.28356, .39699, -.39699), "YG": (.11019, -.11019, .12704, -.12704),
    "YH": (.01944, .24500, .19056, .11433), "XM": (.18904, .26466, .26466, .37052),
    "YM": (.20093, .06352, .06352, .24137),
}
TABLE_11 = {
    "XA": (1 / 4, -1 / 4, -1 / 4, 1 / 4), "YA": (1 / 6, -1 / 6, -1 / 6, 1 / 6),
    "YB": (-1 / 6, 1 / 6, -1 / 6, 1 / 6), "YC": (4 / 15, 1 / 15, 1 / 15, 4 / 15),
    "XG": (1 / 4, -1 / 4, 1 / 4, -1 / 4), "YG": (1 / 12, -1 / 12, 1 / 12, -1 / 12),
    "YH": (1 / 30, 2 / 15, 2 / 15, 1 / 30), "XM": (1 / 6, 1 / 6, 1 / 6, 1 / 6),
    "YM": (2 / 15, 1 / 30, 1 / 30, 2 / 15),
}


def test_equal_sphere_prefactors_exact():
    t = prefactors(1.0, 1.0)
    for k, name in enumerate(NAMES):
        np.testing.assert_allclose(t[k], TABLE_11[name], rtol=0, atol=1e-12, err_msg=name)


def test_bidisperse_prefactors_match_spec_table():
    t = prefactors(1.0, 1.4)
    for k, name in enumerate(NAMES):
        np.testing.assert_allclose(t[k], TABLE_14[name], rtol=0, atol=6e-6, err_msg=name)


def test_relabelling_flips_odd_functions():
    a, b = prefactors(1.0, 1.4), prefactors(1.4, 1.0)
    perm = [3, 2, 1, 0]  # ii<->jj, ij<->ji
    for k, name in enumerate(NAMES):
        sign = -1.0 if name in ("YB", "XG", "YG") else 1.0
        np.testing.assert_allclose(b[k], sign * a[k][perm], atol=1e-12, err_msg=name)


def _pair(ai, aj, xi, n, lub=HR.LUB_TANGENTIAL, delta=1e-3):
    radius = np.array([ai, aj])
    r = (2 + xi) * 0.5 * (ai + aj)
    nvec = np.asarray(n, float)[None, :] / np.linalg.norm(n)
    pi, pj = np.array([0], np.int32), np.array([1], np.int32)
    kind = np.array([HR.KIND_LUB], np.int8)
    diag, offd = HR.assemble(pi, pj, nvec, np.array([xi]), kind, radius, 1e-300, lub, delta, 0.0, 0.0)
    R = np.zeros((12, 12))
    R[:6, :6], R[6:, 6:] = diag[0], diag[1]
    R[6:, :6], R[:6, 6:] = offd[0], offd[0].T
    return R, radius, r, nvec, pi, pj, kind


@pytest.mark.parametrize("xi", [1e-4, 1e-3, 1e-2, 0.1, 0.4])
@pytest.mark.parametrize("ratio", [1.0, 1.4, 1 / 1.4, 2.0])
def test_squeeze_force_is_reynolds(xi, ratio):
    """|F| = 6πη a*² V / (h + δ ā) with the reduced radius a* (spec §11.1 item 2)."""
    ai, aj = 1.0, ratio
    R, *_ = _pair(ai, aj, xi, [0.3, -0.5, 0.8])
    n = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    u = np.zeros(12)
    u[0:3] = 0.5 * n  # approaching at relative speed 1
    u[6:9] = -0.5 * n
    F = -R @ u
    abar = 0.5 * (ai + aj)
    astar = ai * aj / (ai + aj)
    h = xi * abar
    expected = astar**2 / (h + 1e-3 * abar)  # internal units: force / (6 π η0 a)
    np.testing.assert_allclose(-F[0:3] @ n, expected, rtol=1e-12)
    np.testing.assert_allclose(F[0:3], -F[6:9], rtol=1e-12)  # momentum


def test_equal_unit_spheres_squeeze():
    R, *_ = _pair(1.0, 1.0, 0.01, [0, 0, 1])
    u = np.zeros(12)
    u[2], u[8] = 0.5, -0.5
    F = -R @ u
    assert F[2] == pytest.approx(-1 / (4 * (0.01 + 1e-3)), rel=1e-12)


@pytest.mark.parametrize("ratio", [1.0, 1.4, 1 / 1.4])
def test_pair_block_symmetric_psd_and_rigid_modes(ratio):
    rng = np.random.default_rng(3)
    n = rng.normal(size=3)
    R, radius, r, nvec, *_ = _pair(1.0, ratio, 0.05, n)
    assert np.abs(R - R.T).max() < 1e-14
    ev = np.linalg.eigvalsh(R)
    assert ev.min() >= -1e-12 * ev.max()
    # rigid motion with lever (a_i + a_j) n: zero force and torque exactly
    lever = (radius[0] + radius[1]) * nvec[0]
    for _ in range(5):
        V, W = rng.normal(size=3), rng.normal(size=3)
        u = np.concatenate([V, W, V + np.cross(W, lever), W])
        assert np.abs(R @ u).max() < 1e-12 * np.abs(R).max() * 10


@pytest.mark.parametrize("ratio", [1.0, 1.4, 1 / 1.4])
def test_fixed_pair_in_linear_flow_feels_no_singular_force(ratio):
    """R·U∞ + F^E = 0 and R_SU·U∞ + R_SE:E∞ = 0 with the (a_i+a_j)n lever (spec §11.1 item 5)."""
    rng = np.random.default_rng(5)
    for _ in range(4):
        n = rng.normal(size=3)
        R, radius, r, nvec, pi, pj, kind = _pair(1.0, ratio, 0.02, n)
        d = (radius[0] + radius[1]) * nvec[0]
        # non-affine velocity of particles held fixed: u = -U∞(x), ω = -Ω∞; i at origin
        u = np.zeros((2, 6))
        u[1, 0] = -d[2]
        u[:, 4] = -0.5
        F = np.zeros((2, 6))
        HR.rhs_strain(pi, pj, nvec, np.array([0.02]), kind, radius, HR.LUB_TANGENTIAL, 1e-3, 1.0, F)
        total = -(R @ u.ravel()) + F.ravel()
        assert np.abs(total).max() < 1e-10 * np.abs(F).max()
        S = np.zeros((2, 6))
        stresslet_gu(pi, pj, nvec, np.array([0.02]), kind, radius, HR.LUB_TANGENTIAL, 1e-3, u, ROT_YM, S)
        stresslet_me(pi, pj, nvec, np.array([0.02]), kind, radius, HR.LUB_TANGENTIAL, 1e-3, 1.0, S)
        Sref = np.zeros((2, 6))
        stresslet_me(pi, pj, nvec, np.array([0.02]), kind, radius, HR.LUB_TANGENTIAL, 1e-3, 1.0, Sref)
        assert np.abs(S).max() < 1e-10 * np.abs(Sref).max()


def _jo_yh_leading(beta):
    """Leading coefficients of Y^H_11 and Y^H_12 (Jeffrey & Onishi 1984; Townsend 2018):
    g2 = β(2 − β)/(10(1 + β)²), g5 = β²(1 + 7β)/(20(1 + β)²), the factors of ln(1/ξ)."""
    return beta * (2 - beta) / (10 * (1 + beta) ** 2), beta**2 * (1 + 7 * beta) / (20 * (1 + beta) ** 2)


@pytest.mark.parametrize("xi", [0.003, 0.03, 0.3])
def test_equal_pair_torque_in_shear(xi):
    """Both members of an equal pair moving with the flow get T^E = (1/3) L_Y n × (E∞·n)
    (spec §11.1 item 6), L_Y = ln(1/(ξ + δ)).

    Independent of the code: J&O's H tensor contracted with a symmetric E gives
    2 Y^H n × (E·n); with H normalised by 8πη0 a³ (= (4/3) in units of 6πη0 a³) and, for
    equal spheres, Y^H_11 + Y^H_12 = (g2 + g5) L_Y = L_Y/8, the torque is 2 (4/3) L_Y/8 = L_Y/3.
    Sign: n = e_z, γ̇ = 1: the upper sphere's surface slides past the lower one's at +a e_x, so
    the gap fluid drags the lower sphere's top along +x and the upper sphere's bottom along −x,
    a torque +e_y on both, the direction of n × (E∞·n) = e_y/2.
    """
    g2, g5 = _jo_yh_leading(1.0)
    assert 2 * (4 / 3) * (g2 + g5) == pytest.approx(1 / 3, rel=1e-15)
    delta = 1e-3
    ly = math.log(1 / (xi + delta))
    for n in (np.array([0.6, 0.0, 0.8]), np.array([0.0, 0.0, 1.0]), np.array([0.48, 0.6, 0.64])):
        R, radius, r, nvec, pi, pj, kind = _pair(1.0, 1.0, xi, n, delta=delta)
        F = np.zeros((2, 6))
        HR.rhs_strain(pi, pj, nvec, np.array([xi]), kind, radius, HR.LUB_TANGENTIAL, delta, 1.0, F)
        En = 0.5 * np.array([n[2], 0, n[0]])  # E∞·n of simple shear u = z e_x at unit rate
        expected = 2 * (4 / 3) * (g2 + g5) * ly * np.cross(n, En)
        np.testing.assert_allclose(F[0, 3:], expected, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(F[1, 3:], expected, rtol=1e-12, atol=1e-15)
    assert F[0, 3:] @ np.cross(n, En) > 0


def test_bidisperse_pair_torque_in_shear():
    """T_i^E = 2 (YH_ii + YH_ji) L_Y n × (E∞·n), T_j^E = 2 (YH_ij + YH_jj) L_Y n × (E∞·n)
    (spec §4.5) with the spec's table values for a_i = 1, a_j = 1.4 (``TABLE_14``)."""
    xi, delta = 0.02, 1e-3
    n = np.array([0.48, 0.6, 0.64])
    R, radius, r, nvec, pi, pj, kind = _pair(1.0, 1.4, xi, n, delta=delta)
    F = np.zeros((2, 6))
    HR.rhs_strain(pi, pj, nvec, np.array([xi]), kind, radius, HR.LUB_TANGENTIAL, delta, 1.0, F)
    ii, ij, ji, jj = TABLE_14["YH"]
    ly = math.log(1 / (xi + delta))
    t = ly * np.cross(n, 0.5 * np.array([n[2], 0, n[0]]))
    np.testing.assert_allclose(F[0, 3:], 2 * (ii + ji) * t, rtol=2e-5)  # the table has 5 digits (measured 9.3e-6)
    np.testing.assert_allclose(F[1, 3:], 2 * (ij + jj) * t, rtol=2e-5)


def test_normal_model_has_no_tangential_terms():
    R, *_ = _pair(1.0, 1.4, 0.05, [0, 0, 1], lub=HR.LUB_NORMAL)
    # only the squeeze mode (along z) is resisted; rotations are free
    assert np.abs(R[3:6, :]).max() < 1e-250
    assert R[2, 2] > 0 and abs(R[0, 0]) < 1e-250
