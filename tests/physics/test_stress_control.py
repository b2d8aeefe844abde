"""Stress control traces both branches of the DST flow curve at φ = 0.56 (issue 4, spec §7.5)."""
import numpy as np
import pytest

from shearnet.config import build_simulation, default_config, merge


def _run(sigma: float, strain: float, n: int = 100):
    cfg = merge(default_config(), {
        "system": {"N": n, "phi": 0.56, "seed": 1},
        "flow": {"control": "stress", "stress": sigma, "unit": "cl"},
        "contact": {"model": "critical_load", "mu": 1.0, "kn": "5000cl", "kt": "2500cl",
                    "contact_relaxation_time": -1, "contact_relaxation_time_tan": -1},
    })
    sim = build_simulation(cfg)
    rows = []

    class Rec:
        def write(self, s, smp):
            rows.append((smp.strain, smp.rate, smp.derived["viscosity"],
                         s.diagnostics()["frictional_contacts_per_particle"], smp.stress["total"][2]))

    sim.add_writer(Rec(), 0.02)
    sim.run(strain)
    return sim, np.array(rows)


def test_imposed_stress_is_held_and_low_branch_is_frictionless():
    """σ = 0.3 F_CL/(6πa²): the suspension stays on the lower branch (measured: γ̇ ≈ 0.0095,
    η_r ≈ 32, almost no frictional contacts over strain 0.3–0.6)."""
    sim, r = _run(0.3, 0.6)
    np.testing.assert_allclose(r[:, 4] * sim.units.stress_factor, 0.3, rtol=1e-10)
    late = r[r[:, 0] >= 0.3]
    assert late[:, 2].mean() < 60
    assert late[:, 3].mean() < 0.3
    assert np.all(late[:, 1] > 0)


@pytest.mark.slow
def test_high_stress_sits_on_the_upper_branch():
    """σ = 20: frictional network with Z ≈ 3.3 and η_r ≈ 600, more than 5× the lower branch,
    at a shear rate (≈ 0.04) of the same order as the lower branch's (the S-shaped flow curve).
    About 20 minutes on a loaded 2-core machine."""
    _, low = _run(0.3, 0.6)
    _, high = _run(20.0, 0.6)
    lo, hi = low[low[:, 0] >= 0.3], high[high[:, 0] >= 0.3]
    assert hi[:, 3].mean() > 2.5
    assert hi[:, 2].mean() > 5 * lo[:, 2].mean()
    assert 0.2 < hi[:, 1].mean() / lo[:, 1].mean() < 20
