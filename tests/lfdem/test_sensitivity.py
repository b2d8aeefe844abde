"""Why single samples of the 0.1 cl N = 500 run part from LF_DEM's (docs/physics.md, "Compared
with LF_DEM"; the full study: ``benchmarks/clm_divergence.py``).

Round-off does not: moving every coordinate by ≤ 1e-12 leaves every sample to strain 0.08 equal to
~1e-10, contact stress included. The step sequence does: shortening every step by 0.1 % moves the
contact stress of single samples by up to 1.4 % — the size of the differences to LF_DEM there.
"""
import numpy as np
import pytest

from data import reference_dir
from shearnet.config import build_simulation
from shearnet.io.lfdem.compat import lfdem_to_config
from shearnet.io.lfdem.config import read_configuration

CLM = reference_dir() / "lfdem-clm-N500"
END = 0.09


class _Eta:
    def __init__(self):
        self.rows = []

    def write(self, sim, smp):
        self.rows.append((smp.strain, smp.derived["viscosity"], smp.derived["viscosity_contact"]))


def _run(shift: float = 0.0, disp_scale: float = 1.0) -> np.ndarray:
    cfg = lfdem_to_config(CLM / "clm_mu1.txt", CLM / "D3N500VF0.56Bidi1.4_0.5Cubic_1_.dat", rate="0.1cl")
    cfg["integrator"]["disp_max"] *= disp_scale
    conf = read_configuration(cfg["system"]["configuration"])
    pos = conf.positions + np.random.default_rng(1).uniform(-shift, shift, conf.positions.shape)
    sim = build_simulation(cfg, initial=(pos, conf.radii, conf.box, conf.le_offset))
    rec = _Eta()
    sim.add_writer(rec, 0.01)
    sim.run(END)
    return np.array(rec.rows)


@pytest.fixture(scope="module")
def runs():
    """Three runs to strain 0.09 (≈ 370 steps each, ≈ 20 s in all on an idle core)."""
    return _run(), _run(shift=1e-12), _run(disp_scale=0.999)


def test_round_off_does_not_part_the_samples(runs):
    ref, shifted, _ = runs
    np.testing.assert_allclose(shifted[:, 0], ref[:, 0], atol=1e-12)
    # total and contact viscosity (η_c > 0 from γ = 0.04): the 1e-12 grows ×10 per 0.01 strain once
    # contacts carry the load (measured 2e-13 at 0.05, 1.3e-9 at 0.08, 5.7e-9 at 0.09)
    np.testing.assert_allclose(shifted[:9, 1], ref[:9, 1], rtol=1e-8)
    np.testing.assert_allclose(shifted[4:9, 2], ref[4:9, 2], rtol=1e-8)
    np.testing.assert_allclose(shifted[9:, 1:], ref[9:, 1:], rtol=1e-7)


def test_the_step_sequence_moves_single_samples_by_the_lfdem_difference(runs):
    """0.1 % shorter steps: the contact stress of single samples at γ = 0.04–0.09 moves by
    1e-4–1.4 % (measured 8.6e-5, 9.6e-4, 6.8e-4, 8.0e-4, 8.1e-3, 1.4e-2), as it differs from LF_DEM's
    there (≤ 1.6 %); the pre-contact samples stay within 1e-7 (measured ≤ 1.2e-8)."""
    ref, _, shorter = runs
    rel_c = np.abs(shorter[4:, 2] / ref[4:, 2] - 1)
    assert 5e-3 < rel_c.max() < 3e-2
    assert np.abs(shorter[:4, 1] / ref[:4, 1] - 1).max() < 1e-7
