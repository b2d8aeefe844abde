"""Random bidisperse packings (spec §9.1)."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from shearnet.errors import ConfigError
from shearnet.packing import box_length, random_packing, species_counts


def np_min_gap(pos, rad, L):
    d = pos[None, :, :] - pos[:, None, :]
    d -= L * np.floor(d / L + 0.5)
    r = np.linalg.norm(d, axis=-1)
    g = 2 * r / (rad[:, None] + rad[None, :]) - 2
    np.fill_diagonal(g, np.inf)
    return g.min()


@pytest.mark.parametrize("n, counts", [(500, (366, 134)), (200, (147, 53)), (50, (37, 13)), (2, (1, 1)),
                                       (3, (2, 1))])
def test_species_counts_as_lfdem(n, counts):
    assert species_counts(n) == counts
    n1, n2 = counts
    # equal volumes of the two species, to within one particle
    assert abs(n1 * 1.0 - n2 * 1.4**3) <= 1.4**3


def test_box_length_reference():
    assert box_length(366, 134, 0.56) == pytest.approx(17.6389303175718, rel=1e-12)
    assert box_length(147, 53, 0.45) == pytest.approx(13.9626, abs=5e-5)


@pytest.mark.parametrize("phi", [0.3, 0.56, 0.60])
def test_packing_n500(phi):
    t0 = time.perf_counter()
    p = random_packing(500, phi, seed=1)
    elapsed = time.perf_counter() - t0
    assert (p.n_small, p.n_large) == (366, 134)
    assert np.all(p.radii[:366] == 1.0) and np.all(p.radii[366:] == 1.4)
    L = p.box[0]
    assert np.all(p.box == L) and L == pytest.approx(box_length(366, 134, phi), rel=1e-15)
    phi_real = (4 * math.pi / 3) * np.sum(p.radii**3) / L**3
    assert phi_real == pytest.approx(phi, rel=1e-12) and p.phi == pytest.approx(phi, rel=1e-12)
    assert np.all(p.positions >= 0) and np.all(p.positions < L)
    gap = np_min_gap(p.positions, p.radii, L)
    assert gap > 0.009 and gap == pytest.approx(p.min_gap, rel=1e-12)  # ≈ +0.01 like LF_DEM
    assert p.steps < 5000 and elapsed < 60  # sanity, not a benchmark


def test_reference_box_at_056():
    p = random_packing(500, 0.56, seed=3)
    assert p.box[0] == pytest.approx(17.6389, abs=1e-4)


def test_deterministic_and_seed_dependent():
    a = random_packing(200, 0.55, seed=7)
    b = random_packing(200, 0.55, seed=7)
    c = random_packing(200, 0.55, seed=8)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert a.steps == b.steps
    assert not np.allclose(a.positions, c.positions)


@pytest.mark.parametrize("n, phi", [(2, 0.05), (5, 0.1), (20, 0.4), (50, 0.5), (50, 0.6)])
def test_small_n(n, phi):
    p = random_packing(n, phi, seed=2)
    assert p.n_small + p.n_large == n
    assert np_min_gap(p.positions, p.radii, p.box[0]) > 0


def test_to_configuration_roundtrip(tmp_path):
    from shearnet.io.lfdem.config import read_dat, write_dat

    p = random_packing(50, 0.5, seed=4)
    f = tmp_path / "p.dat"
    write_dat(p.to_configuration(), f)
    c = read_dat(f)
    np.testing.assert_array_equal(c.positions, p.positions)
    assert c.min_reduced_gap()[0] == pytest.approx(p.min_gap)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(n=500, phi=0.0), "phi = 0 is outside (0, 0.74)"),
        (dict(n=500, phi=-0.1), "is outside (0, 0.74)"),
        (dict(n=500, phi=0.74), "phi = 0.74 is outside (0, 0.74)"),
        (dict(n=500, phi=0.9), "is outside"),
        (dict(n=500, phi=float("nan")), "phi must be a number"),
        (dict(n=500, phi="0.5"), "phi must be a number"),
        (dict(n=500, phi=0.65), "phi = 0.65 is above what the random packer can reach"),
        (dict(n=1, phi=0.5), "N = 1: a packing needs at least 2 particles"),
        (dict(n=0, phi=0.5), "at least 2 particles"),
        (dict(n=2.5, phi=0.5), "N must be an integer"),
        (dict(n=10, phi=0.5, seed=-1), "seed must be a non-negative integer"),
        (dict(n=10, phi=0.5, size_ratio=0), "size ratio must be > 0"),
        (dict(n=2, phi=0.5), "gives a box of 3.154 a, not larger than two large diameters"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(ConfigError) as ei:
        random_packing(**kwargs)
    assert message in str(ei.value)


def test_unreachable_phi_fails_with_a_message():
    with pytest.raises(ConfigError, match=r"cannot pack N = 50 spheres at phi = 0.63 without overlaps"):
        random_packing(50, 0.63, seed=1)
    with pytest.raises(ConfigError, match="did not converge in 10 steps"):
        random_packing(200, 0.6, seed=1, max_steps=10)
