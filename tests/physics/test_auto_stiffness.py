"""``[contact] kn = "auto"`` / ``kt = "auto"``: overlap-controlled stiffness (issue 13,
shearnet/contact/stiffness.py, docs/physics.md)."""
import math

import numpy as np
import pytest

from shearnet.config import build_simulation, default_config, merge
from shearnet.contact.stiffness import GAMMA_DOWN, GAMMA_UP, AutoStiffness, Channel
from shearnet.errors import ConfigError

AUTO = {"model": "critical_load", "kn": "auto", "kt": "auto"}


def _sim(contact, N=50, seed=3, rate=0.1):
    cfg = merge(default_config(), {"system": {"N": N, "phi": 0.56, "seed": seed},
                                   "flow": {"rate": rate, "unit": "cl"}, "contact": contact,
                                   "run": {"max_overlap": 0.5}})
    return build_simulation(cfg)


@pytest.mark.parametrize("bad, words", [
    ({"overlap_target": 0.0}, "overlap_target must be a fraction"),
    ({"overlap_target": 1.5}, "overlap_target must be a fraction"),
    ({"stretch_target": -0.1}, "stretch_target must be a fraction"),
    ({"overlap_target": "5%"}, r"overlap_target = .5%.: expected a number"),
    ({"kn_min": 1e7, "kn_max": 1e3}, "stiffness bounds"),
    ({"kn_min": -5.0}, "kn_min must be a positive"),
    ({"kn": "outo"}, "kn"),
])
def test_bad_values_are_named(bad, words):
    with pytest.raises(ConfigError, match=words):
        _sim({**AUTO, **bad})


def test_channel_rule():
    """Stiffen at the rate ln(m/m*)/γ_up, hold while the held peak is at the target, soften at
    ln(m_hold/m*)/γ_down, stay within the bounds."""
    ch = Channel(0.05, 10.0, 1e6)
    k = ch.advance(1000.0, 0.1, 1e-3)  # overlap 2× the target
    assert k == pytest.approx(1000.0 * math.exp(math.log(2.0) * 1e-3 / GAMMA_UP), rel=1e-12)
    assert ch.advance(k, 0.04, 1e-3) == k  # below target but the held peak is not: keep
    ch.hold = 0.025
    k2 = ch.advance(k, 0.02, 1e-3)
    hold = 0.025 * math.exp(-1e-3 / 0.05)
    assert k2 == pytest.approx(k * math.exp(math.log(hold / 0.05) * 1e-3 / GAMMA_DOWN), rel=1e-12)
    assert Channel(0.05, 10.0, 20.0).advance(19.0, 1.0, 1.0) == 20.0


def test_stiffness_follows_and_resume_is_bit_identical():
    """A run with kn, kt = "auto" continued from its checkpoint equals the uninterrupted run to
    the last bit (positions, stiffnesses, controller state), and kt = "0.5kn" follows kn."""
    soft = {**AUTO, "kn_min": 20.0}  # start soft: overlaps beyond the target, kn must stiffen
    a = _sim(soft)
    a.run(0.04)
    saved = a.checkpoint_state()
    a.run(0.08)
    b = _sim(soft)
    b.restore_state(*saved)
    b.run(0.08)
    assert a.steps == b.steps
    np.testing.assert_array_equal(a.state.pos, b.state.pos)
    assert (a.contact.kn_i, a.contact.kt_i) == (b.contact.kn_i, b.contact.kt_i)
    assert a.contact.kn_i > 20.0 * a.units.force(1.0, "cl")  # it did adapt
    c = _sim({**soft, "kt": "0.5kn"})
    c.run(0.02)
    assert c.contact.kt_i == pytest.approx(0.5 * c.contact.kn_i, rel=1e-14)


def test_controller_state_survives_a_checkpoint():
    ctl = AutoStiffness(Channel(0.05, 1.0, 1e9), Channel(0.05, 1.0, 1e9))
    ctl.after_step(0.0, 100.0, 50.0, 0.1, 0.2)
    ctl.after_step(0.01, 100.0, 50.0, 0.1, 0.2)
    other = AutoStiffness(Channel(0.05, 1.0, 1e9), Channel(0.05, 1.0, 1e9))
    other.restore(ctl.scalars())
    assert other.after_step(0.02, 100.0, 50.0, 0.07, 0.01) == ctl.after_step(0.02, 100.0, 50.0, 0.07, 0.01)


def _thickening(N: int, end: float):
    """Shear start-up at φ = 0.56, 0.1 cl, critical load, kn = kt = "auto": the suspension
    thickens (η_r ≈ 19 → ≳ 500); per step the largest overlap, per sample η_r."""
    cfg = merge(default_config(), {"system": {"N": N, "phi": 0.56, "seed": 1},
                                   "flow": {"rate": 0.1, "unit": "cl"}, "contact": AUTO, "run": {"max_overlap": 0.5}})
    sim = build_simulation(cfg)
    eta, steps = [], []

    class _Eta:
        def write(self, s, smp):
            eta.append((smp.strain, smp.derived["viscosity"]))

    sim.add_writer(_Eta(), 0.01)
    sim.run(end, progress=lambda s: steps.append((s.state.strain, s.max_overlap_fraction())))
    return np.array(eta), np.array(steps), sim


def _window_max(steps, start, end, width=0.05):
    edges = np.arange(start, end + 1e-9, width)
    return np.array([steps[(steps[:, 0] > a) & (steps[:, 0] <= a + width), 1].max() for a in edges[:-1]])


@pytest.mark.slow
def test_overlap_stays_at_the_target_through_thickening():
    """N = 200 to strain 0.6: η_r rises ≈ 100× (19 → ~2000, a DST-like jump at γ ≈ 0.3 where the
    largest overlap overshoots to 1.45× the target while kn stiffens 1e4 → 1.9e5 h); after the
    adaptation settles (γ ≥ 0.45) the largest overlap of every 0.05-strain window is within 20 %
    of the 5 % target (measured 0.99, 1.05, 1.02; ~1 min on an idle core)."""
    eta, steps, sim = _thickening(200, 0.6)
    assert eta[-10:, 1].mean() > 10 * eta[0, 1]
    wmax = _window_max(steps, 0.45, 0.6) / 0.05
    assert wmax.min() > 0.8 and wmax.max() < 1.2, wmax


def test_stiffness_history_in_the_run_file(tmp_path):
    """/rheology/kn and /rheology/kt hold the stiffness of every sample (run force units)."""
    import h5py

    from shearnet.runner import run_config

    cfg = merge(default_config(), {"system": {"N": 50, "phi": 0.56, "seed": 3}, "flow": {"rate": 0.1, "unit": "cl"},
                                   "contact": {**AUTO, "kn_min": 20.0}, "output": {"frames": False},
                                   "run": {"strain": 0.08, "max_overlap": 0.5}})
    out = tmp_path / "auto.h5"
    run_config(cfg, out)
    with h5py.File(out, "r") as f:
        kn, kt = f["rheology/kn"][:], f["rheology/kt"][:]
    assert len(kn) == len(kt) == 9
    assert kn[0] == kt[0] * 2 == 20.0  # the start: kn_min (cl units), kt = kn_min/2
    assert np.all(np.diff(kn) >= 0) and kn[-1] > kn[0]  # stiffened as contacts formed
