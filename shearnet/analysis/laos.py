"""Oscillatory shear: per-cycle Fourier decomposition of the stress (LAOS) and the moduli.

Under γ(t) = γ₀ sin ωt the periodic stress response is expanded in odd harmonics,

    σ(t) = Σ_{n odd} [σ'_n sin(nωt) + σ''_n cos(nωt)],

so that G′ = σ'_1/γ₀ (storage, in phase with the strain), G″ = σ''_1/γ₀ (loss, in phase with
the rate) and G″/ω is the dynamic viscosity — the steady viscosity in the linear, quasi-steady
limit (Ewoldt, Hosoi & McKinley, J. Rheol. 52, 1427 (2008), Eqs. 2–5). Under stress control
σ = σ₀ sin ωt is imposed and the same decomposition of the measured strain gives the
compliance; :func:`moduli` takes either.

The samples of one cycle must be uniform in phase, ``phase_k = 2π k / M`` (k = 0…M−1) measured
from the cycle start; the discrete sums are then exact for harmonics below M/2.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError


def harmonics(signal: np.ndarray, phase: np.ndarray, n_max: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """In-phase (sin) and out-of-phase (cos) amplitudes of harmonics 1…n_max of one cycle.

    ``signal`` (M,) sampled at ``phase`` (M,) in radians, uniform over one period.
    Returns ``(a, b)`` of shape (n_max,): ``signal ≈ mean + Σ a_n sin(nφ) + b_n cos(nφ)``.
    """
    s = np.asarray(signal, float)
    ph = np.asarray(phase, float)
    m = len(s)
    if s.shape != ph.shape or m < 4:
        raise ConfigError(f"harmonics: need matching signal and phase arrays of >= 4 samples, got {s.shape}, {ph.shape}")
    if 2 * n_max >= m:
        raise ConfigError(f"harmonics: {m} samples per cycle resolve harmonics below {m // 2}, asked for {n_max}")
    n = np.arange(1, n_max + 1)[:, None]
    a = 2.0 / m * (np.sin(n * ph) * s).sum(axis=1)
    b = 2.0 / m * (np.cos(n * ph) * s).sum(axis=1)
    return a, b


@dataclass(frozen=True)
class CycleModuli:
    """First-harmonic moduli of one cycle and the odd-harmonic intensities I_n/I_1."""

    storage: float  # G′
    loss: float  # G″
    intensities: np.ndarray  # I_n / I_1 for n = 1, 3, 5, ... (I_1/I_1 = 1 first)

    @property
    def phase_angle(self) -> float:
        """δ = atan(G″/G′): 0 for an elastic solid, π/2 for a viscous liquid."""
        return float(np.arctan2(self.loss, self.storage))


def moduli(stress: np.ndarray, strain_amplitude: float, phase: np.ndarray, n_max: int = 9) -> CycleModuli:
    """G′, G″ and I_n/I_1 (odd n ≤ n_max) of one strain-controlled cycle, γ = γ₀ sin φ."""
    if not (strain_amplitude > 0):
        raise ConfigError(f"moduli: the strain amplitude must be > 0, got {strain_amplitude!r}")
    a, b = harmonics(stress, phase, n_max)
    mag = np.hypot(a, b)
    odd = mag[0::2]
    inten = odd / odd[0] if odd[0] > 0 else np.full_like(odd, np.nan)
    return CycleModuli(storage=float(a[0] / strain_amplitude), loss=float(b[0] / strain_amplitude), intensities=inten)
