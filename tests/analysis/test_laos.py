"""LAOS decomposition against signals whose Fourier content is known in closed form."""
import numpy as np
import pytest

from shearnet.analysis.laos import harmonics, moduli
from shearnet.errors import ConfigError

M = 100
PHASE = 2 * np.pi * np.arange(M) / M


def test_kelvin_voigt_solid_gives_its_modulus_and_viscosity():
    """σ = G γ + η γ̇ with γ = γ₀ sin ωt: G′ = G, G″ = ηω, no higher harmonics."""
    g0, omega, G, eta = 0.05, 2.0, 3.0, 7.0
    stress = G * g0 * np.sin(PHASE) + eta * g0 * omega * np.cos(PHASE) + 11.0  # offset: pre-stress
    m = moduli(stress, g0, PHASE)
    assert m.storage == pytest.approx(G, rel=1e-12)
    assert m.loss / omega == pytest.approx(eta, rel=1e-12)
    assert m.phase_angle == pytest.approx(np.arctan2(eta * omega, G), rel=1e-12)
    np.testing.assert_allclose(m.intensities[1:], 0.0, atol=1e-12)


def test_cubic_viscous_nonlinearity_gives_the_third_harmonic():
    """σ = η γ̇³ with γ̇ = γ̇₀ cos φ: cos³ = (3 cos φ + cos 3φ)/4, so I_3/I_1 = 1/3 exactly."""
    rate0, eta = 0.2, 5.0
    stress = eta * (rate0 * np.cos(PHASE)) ** 3
    a, b = harmonics(stress, PHASE, n_max=5)
    np.testing.assert_allclose(a, 0.0, atol=1e-14)
    assert b[0] == pytest.approx(0.75 * eta * rate0**3, rel=1e-12)
    assert b[2] == pytest.approx(0.25 * eta * rate0**3, rel=1e-12)
    assert moduli(stress, 1.0, PHASE, n_max=5).intensities[1] == pytest.approx(1 / 3, rel=1e-12)


def test_bad_input_is_refused():
    with pytest.raises(ConfigError, match="resolve harmonics below"):
        harmonics(np.zeros(10), np.linspace(0, 2 * np.pi, 10, endpoint=False), n_max=9)
    with pytest.raises(ConfigError, match="matching"):
        harmonics(np.zeros(10), np.zeros(9))
    with pytest.raises(ConfigError, match="amplitude must be > 0"):
        moduli(np.zeros(M), 0.0, PHASE)
