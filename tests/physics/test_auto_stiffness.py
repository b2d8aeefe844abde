"""``[contact] kn = "auto"`` / ``kt = "auto"``: overlap-controlled stiffness that only stiffens
(issue 13; shearnet/contact/stiffness.py, docs/physics.md "Overlap-controlled stiffness")."""
import math

import h5py
import numpy as np
import pytest

from shearnet.config import build_simulation, default_config, merge
from shearnet.contact.stiffness import GAMMA_UP, MAX_EXCESS, stiffened
from shearnet.errors import ConfigError
from shearnet.runner import run_config

AUTO = {"model": "critical_load", "kn": "auto", "kt": "auto"}
#: kn_min = 50 cl = 500 h: soft enough that the start-up below overlaps beyond the target at once
SOFT = {**AUTO, "kn_min": 50.0}


def _cfg(contact, N=50, seed=1, rate=0.1, **run):
    return merge(default_config(), {"system": {"N": N, "phi": 0.56, "seed": seed},
                                    "flow": {"rate": rate, "unit": "cl"}, "contact": contact,
                                    "run": {"max_overlap": 0.5, **run}})


@pytest.mark.parametrize("bad, words", [
    ({"overlap_target": 0.0}, r"overlap_target must be a fraction of the smaller radius in \(0, 1\), got 0.0"),
    ({"overlap_target": 1.0}, "overlap_target must be a fraction"),
    ({"overlap_target": -0.05}, "overlap_target must be a fraction"),
    ({"stretch_target": 1.5}, "stretch_target must be a fraction"),
    ({"overlap_target": "5%"}, r"overlap_target = .5%.: expected a number"),
    ({"kn_min": 1e7, "kn_max": 1e3}, r"kn = \"auto\" needs kn_min < kn_max"),
    ({"kn_min": -5.0}, "kn_min must be a positive"),
    ({"kn": "outo"}, "kn"),
    ({"model": "frictionless"}, r"kt = \"auto\": the 'frictionless' contact \(mu = 0\) has no tangential spring"),
    ({"model": "coulomb", "mu": 0.0}, r"kt = \"auto\": the 'coulomb' contact \(mu = 0\) has no tangential spring"),
    ({"model": "repulsion", "kt": None, "amplitude": "1cl"}, "unknown parameter 'kn' for ForceModel 'repulsion'"),
])
def test_bad_values_are_named(bad, words):
    contact = {k: v for k, v in {**AUTO, **bad}.items() if v is not None}
    with pytest.raises(ConfigError, match=words) as exc:
        build_simulation(_cfg(contact, N=20))
    assert "\n" not in str(exc.value)


def test_the_rule():
    """ln k rises by ln(m/m*) Δγ/γ_up while m > m* and m has not fallen since the step before,
    the excess counted up to a factor 4, never past k_max; otherwise k stays (it never softens)."""
    k = stiffened(1000.0, 0.1, 0.09, 0.05, 1e-3, 1e9)  # overlap 2× the target, still rising
    assert k == pytest.approx(1000.0 * 2.0 ** (1e-3 / GAMMA_UP), rel=1e-14)
    assert stiffened(1000.0, 0.1, 0.1, 0.05, 1e-3, 1e9) == k  # flat counts as not falling
    assert stiffened(1000.0, 0.5, 0.0, 0.05, 1e-3, 1e9) == pytest.approx(1000.0 * 4.0 ** (1e-3 / GAMMA_UP), rel=1e-14)
    assert stiffened(1000.0, 0.1, 0.11, 0.05, 1e-3, 1e9) == 1000.0  # falling: the spring already answers
    assert stiffened(1000.0, 0.05, 0.0, 0.05, 1e-3, 1e9) == 1000.0
    assert stiffened(1000.0, 0.0, 0.0, 0.05, 1e-3, 1e9) == 1000.0
    assert stiffened(1000.0, 1.0, 0.0, 0.05, 1.0, 2000.0) == 2000.0
    assert stiffened(3000.0, 1.0, 0.0, 0.05, 1.0, 2000.0) == 3000.0  # above the bound (set by hand): kept


def _startup(contact, end, N=50):
    """Start-up of shear at φ = 0.56, 0.1 cl, critical load: per step (strain, largest overlap,
    kn, kt), per 0.01 of strain η_r."""
    sim = build_simulation(_cfg(contact, N=N))
    eta, steps = [], []

    class _Eta:
        def write(self, s, smp):
            eta.append(smp.derived["viscosity"])

    sim.add_writer(_Eta(), 0.01)
    sim.run(end, progress=lambda s: steps.append((s.state.strain, s.max_overlap_fraction(),
                                                   s.contact.kn_i, s.contact.kt_i)))
    return np.array(eta), np.array(steps), sim


def _window_max(steps, start, end, width=0.05):
    edges = np.arange(start, end - 1e-9, width)
    return np.array([steps[(steps[:, 0] > a) & (steps[:, 0] <= a + width), 1].max() for a in edges])


def test_overlap_follows_the_target_while_the_stress_rises():
    """N = 50 from kn_min = 50 cl to strain 0.45: η_r rises ≈ 14× (15 → 200); once the first
    contacts reach the target (γ ≈ 0.1) the largest overlap of every 0.05-strain window is within
    +20 % of it (measured 1.03–1.17: the load keeps rising ahead of the stiffening); kn and kt
    never decrease and rise no faster than the rule allows."""
    eta, steps, sim = _startup(SOFT, 0.45)
    assert eta[-3:].mean() > 10 * eta[0]
    wmax = _window_max(steps, 0.1, 0.45) / 0.05
    assert wmax.min() > 1.0 and wmax.max() < 1.2, wmax
    kn, kt = steps[:, 2], steps[:, 3]
    assert np.all(np.diff(kn) >= 0) and np.all(np.diff(kt) >= 0)
    assert kn[-1] > 8 * kn[0] and kt[-1] > 4 * kt[0]  # it adapted (measured ×10.3, ×7.7)
    # the fastest rise: ln k by at most ln 4 per γ_up of strain (the displacement-limited dt follows)
    dg = np.diff(steps[:, 0])
    assert np.max(np.diff(np.log(kn)) / dg) <= MAX_EXCESS / GAMMA_UP * (1 + 1e-6)


@pytest.mark.slow
def test_overlap_through_a_thickening_burst():
    """N = 200 to strain 0.6 from kn_min = 1000 cl (1e4 h): η_r rises ≈ 25 → 1 900 in a DST-like
    burst at γ ≈ 0.3 and stays at 1 100–2 200. While the stress rises (γ = 0.2–0.35) the largest
    overlap of each 0.05-strain window stays within +45 % of the target (measured 1.07, 1.14,
    1.36: the burst outruns the stiffening); kn then keeps what the burst needed (1.6e5 h) and
    the largest overlap stays within 0.6–1 × the target (measured 0.71–0.88)."""
    eta, steps, sim = _startup(AUTO, 0.6, N=200)
    assert eta.max() > 50 * eta[0]
    rising = _window_max(steps, 0.2, 0.35) / 0.05
    assert rising.min() > 1.0 and rising.max() < 1.45, rising
    after = _window_max(steps, 0.4, 0.6) / 0.05
    assert after.min() > 0.6 and after.max() < 1.0, after
    assert np.all(np.diff(steps[:, 2]) >= 0)


def _rows(path):
    with h5py.File(path, "r") as f:
        rh = {k: f["rheology"][k][()] for k in f["rheology"]}
        fr = {k: f["frames"][k][()] for k in ("strain", "positions")}
        attrs = {k: (f["rheology"][k].attrs["units"], f["rheology"][k].attrs["description"]) for k in ("kn", "kt")}
    return rh, fr, attrs


class _Kill(Exception):
    pass


def test_history_in_the_file_and_resume_is_bit_identical(tmp_path):
    """/rheology/kn, kt hold the stiffness of every sample (run force units, with units and
    description); a run killed after its checkpoint at γ = 0.1 and resumed writes the same
    samples and frames, to the last bit, as the uninterrupted run."""
    cfg = _cfg(SOFT, strain=0.2, checkpoint_interval=0.1)
    ref = tmp_path / "ref.h5"
    run_config(cfg, ref)
    rh, fr, attrs = _rows(ref)
    assert attrs["kn"][0] == attrs["kt"][0] == "F_cl / a"
    assert "kn = \"auto\"" in attrs["kn"][1]
    kn, kt = rh["kn"], rh["kt"]
    assert len(kn) == len(kt) == 21
    assert kn[0] == 2 * kt[0] == 50.0  # the start: kn_min (cl units), kt = kn_min/2
    assert np.all(np.diff(kn) >= 0) and kn[-1] > 1.5 * kn[0]  # stiffened as contacts formed

    def kill(s):
        if s.state.strain > 0.15:
            raise _Kill

    cut = tmp_path / "cut.h5"
    with pytest.raises(_Kill):
        run_config(cfg, cut, progress=kill)
    with h5py.File(cut, "r") as f:
        assert 0.15 <= f["rheology/strain"][-1] and f["rheology/kn"][10] < kn[-1]
    run_config(cfg, cut, resume=True)
    rh2, fr2, _ = _rows(cut)
    assert rh2.keys() == rh.keys()
    for k, v in rh.items():
        np.testing.assert_array_equal(rh2[k], v, err_msg=k)
    for k, v in fr.items():
        np.testing.assert_array_equal(fr2[k], v, err_msg=k)


def test_a_file_from_before_gains_the_columns_on_resume(tmp_path):
    """A run file written before /rheology/kn, kt existed, resumed with kn = "auto": the columns
    appear, NaN (not recorded) before the checkpoint, the stiffness after, with their units."""
    path = tmp_path / "old.h5"
    fixed = {"model": "critical_load", "kn": 50.0, "kt": "0.5kn", "kn_min": 50.0}
    run_config(_cfg(fixed, strain=0.1, checkpoint_interval=0.1), path)
    with h5py.File(path, "r+") as f:
        del f["rheology/kn"], f["rheology/kt"]
    run_config(_cfg({**fixed, "kn": "auto", "kt": "0.5kn"}, strain=0.2), path, resume=True)
    rh, _, attrs = _rows(path)
    assert len(rh["kn"]) == len(rh["strain"]) == 21 and attrs["kt"][0] == "F_cl / a"
    assert np.isnan(rh["kn"][:11]).all() and np.isnan(rh["kt"][:11]).all()
    assert rh["kn"][11] >= 50.0 and np.all(np.diff(rh["kn"][11:]) >= 0)
    np.testing.assert_allclose(rh["kt"][11:], 0.5 * rh["kn"][11:], rtol=1e-14)  # kt = 0.5kn follows


def test_fixed_stiffness_does_not_move():
    """Without "auto" the stiffness is the configured one at every step (the hook is inert)."""
    sim = build_simulation(_cfg({"model": "critical_load", "kn": 50.0}))
    k0 = (sim.contact.kn_i, sim.contact.kt_i)
    seen = set()
    sim.run(0.05, progress=lambda s: seen.add((s.contact.kn_i, s.contact.kt_i)))
    assert seen == {k0} and math.isclose(k0[1], 0.5 * k0[0])


def test_an_overlap_beyond_the_limit_names_kn_min():
    """The stiffening lags a load that rises faster than it: the stop says to start stiffer."""
    from shearnet.errors import InstabilityError

    sim = build_simulation(_cfg(SOFT, max_overlap=0.05))  # at the target: the first excess stops
    with pytest.raises(InstabilityError, match=r"\[contact\] kn_min ≈ \d.*kn = \"auto\" starts at kn_min and had "
                                               r"reached 50 here"):
        sim.run(0.2)


def test_the_controller_state_goes_through_a_checkpoint():
    """kn, kt and the gate (the largest overlap and stretch of the step before) come back from
    a checkpoint, so the continued run is the uninterrupted one to the last bit."""
    a = build_simulation(_cfg(SOFT))
    a.run(0.2)
    saved = a.checkpoint_state()
    b = build_simulation(_cfg(SOFT))
    b.restore_state(*saved)
    state = lambda s: (s.contact.kn_i, s.contact.kt_i, s.contact.last_overlap, s.contact.last_stretch)  # noqa: E731
    assert state(b) == state(a) and a.contact.kn_i > 500 * a.units.force(1.0, "h") and a.contact.last_stretch > 0
    a.run(0.03)
    b.run(0.03)
    assert a.steps == b.steps and state(b) == state(a)
    np.testing.assert_array_equal(a.state.pos, b.state.pos)


def test_an_auto_kt_beside_a_fixed_kn_starts_at_kn_min_over_two():
    """kt = "auto" with a fixed kn starts at kn_min/2, as with kn = "auto" (a kt that started at
    kn/2 and only stiffened could never be softer than the fixed spring it replaces), and
    stiffens once the largest tangential stretch passes stretch_target. Measured (N = 50,
    φ = 0.56, 0.1 cl, kn = 2·10⁵ h, kn_min = 50 cl): unchanged to γ = 0.2 (largest stretch
    0.049), ×2.87 by 0.3 with the stretch back at 0.023."""
    sim = build_simulation(_cfg({"model": "critical_load", "kn": "200000h", "kt": "auto", "kn_min": 50.0}, N=50))
    c = sim.contact
    kn0, kt0 = c.kn_i, c.kt_i
    assert kt0 == pytest.approx(0.5 * 50.0 / sim.units.force_factor) and kn0 / kt0 == pytest.approx(800.0)
    sim.run(0.1)
    assert c.kt_i == kt0  # the stretches are still below the target
    sim.run(0.2)
    stretch = np.sqrt((sim.pairs.xt ** 2).sum(axis=1)) / np.minimum(sim.state.radius[sim.pairs.i],
                                                                     sim.state.radius[sim.pairs.j])
    assert c.kn_i == kn0 and 2.0 < c.kt_i / kt0 < 4.0 and stretch.max() < c.stretch_target
