"""Per-cycle moduli of an oscillatory run (``/oscillatory``, docs/protocols.md) from its
``/rheology`` samples, with the LAOS decomposition of :mod:`.laos`.

Samples come ``M = samples_per_cycle`` times a cycle on the cycle clock (``/rheology/strain``
counts cycles ωt/2π), so cycle j holds the M samples of clock in [j, j + 1), uniform in phase
φ = 2π(clock − j). Rate control, γ = γ₀ sin φ: G′, G″ and the odd-harmonic intensities of the
shear stress σ_xz (:func:`.laos.moduli`). Stress control, σ = σ₀ sin φ: the same decomposition
of the measured strain γ(t) (its drift over the cycle removed) gives the compliance
J* = J′ − iJ″, and G* = 1/J*: G′ = J′/|J*|², G″ = J″/|J*|².
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .laos import moduli

#: the shear-stress column of the six-component stresses (xx, xy, xz, yz, yy, zz)
XZ = 2
#: highest odd harmonic stored (fewer when the samples per cycle resolve fewer)
N_MAX = 9


def cycle_moduli(rheology: dict[str, np.ndarray], flow: dict[str, Any], samples_per_cycle: int) -> dict[str, np.ndarray]:
    """``{cycle, storage_modulus, loss_modulus, harmonics}`` of every complete cycle.

    ``rheology``: the ``/rheology`` arrays (``strain`` the cycle clock, ``stress``,
    ``shear_strain``); ``flow``: the run's ``[flow]`` table. Moduli in the run's stress unit
    F_X/(6πa²); ``harmonics[j]`` holds I_n/I_1 for n = 1, 3, 5, … ≤ 9.
    """
    m = int(samples_per_cycle)
    clock = np.asarray(rheology["strain"], float)
    stress_control = flow["control"] == "stress"
    signal = np.asarray(rheology["shear_strain"] if stress_control else rheology["stress"][:, XZ], float)
    n_max = min(N_MAX, (m - 1) // 2)
    n_max -= 1 - n_max % 2  # odd
    slot = np.rint(clock * m).astype(np.int64)
    on_grid = np.abs(clock * m - slot) < 1e-6 * m
    cycles, g1, g2, harm = [], [], [], []
    for j in range(int(slot[on_grid].max() // m) if on_grid.any() else 0):
        sel = np.flatnonzero(on_grid & (slot >= j * m) & (slot < (j + 1) * m))
        if len(sel) != m:
            continue
        phase = 2.0 * np.pi * (clock[sel] - j)
        s = signal[sel]
        if stress_control:
            end = np.flatnonzero(on_grid & (slot == (j + 1) * m))
            if not len(end):
                continue
            s = s - (signal[end[0]] - s[0]) * (phase / (2.0 * np.pi))  # the cycle's drift
            c = moduli(s, float(flow["stress"]), phase, n_max)
            mag2 = c.storage**2 + c.loss**2
            g1.append(c.storage / mag2)
            g2.append(-c.loss / mag2)  # the strain lags the stress: b₁ = −γ₀ sin δ
        else:
            c = moduli(s, float(flow["amplitude"]), phase, n_max)
            g1.append(c.storage)
            g2.append(c.loss)
        cycles.append(j)
        harm.append(c.intensities)
    k = (n_max + 1) // 2
    return {"cycle": np.asarray(cycles, np.int64), "storage_modulus": np.asarray(g1, float),
            "loss_modulus": np.asarray(g2, float), "harmonics": np.asarray(harm, float).reshape(len(cycles), k)}
