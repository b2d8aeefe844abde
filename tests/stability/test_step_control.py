"""Time-step convergence where stiff tangential springs chatter, and the predictor–corrector's
stability control (``[integrator] error_tol``, docs/physics.md "Time-step convergence").

State: the production study's lubricated point (φ = 0.55, γ̇ = 0.025, kn = 2·10⁵ h,
tests/data/states). There LF_DEM's step rule lets sliding contacts chatter between the
predictor and the corrector, and the run is not converged in the step: a step 8× smaller
gives twice the sticking contacts and a viscosity 30 % higher within 0.02 of strain. The
control must reproduce the small step's trajectory at fewer steps, and leave a smooth run's
steps alone.
"""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.config import build_simulation, default_config
from shearnet.errors import ConfigError
from shearnet.models.integrators import PredictorCorrector
from tests.data import load_state


def sampled_run(strain=0.02, **integrator):
    """(steps, [(strain, sticking contacts, η_r)] every 0.005) from the lubricated state."""
    sim = load_state(integrator=integrator)
    rows = []

    class Rec:
        def write(self, s, smp):
            rows.append((smp.strain, int((s.pairs.state == 2).sum()), float(smp.derived["viscosity"])))

    sim.add_writer(Rec(), 0.005)
    s0 = sim.steps
    sim.run(strain)
    return sim.steps - s0, rows, sim


def test_the_rule_is_not_converged_where_contacts_chatter_and_the_control_is():
    """Measured (0.02 of strain, samples every 0.005): LF_DEM's rule 97–109 sticking contacts,
    η_r 41.5–42.5; disp_max/8 131–188 and 44.1–55.9; the control 130–190 and 44.0–55.8 in 865
    steps against the small step's 875 (the factor is still returning from its first cut; over
    0.3 of strain the control takes 0.56× the small step's steps, docs/physics.md)."""
    n_rule, rule, _ = sampled_run()
    n_fine, fine, _ = sampled_run(disp_max=1.25e-4)
    n_ctl, ctl, sim = sampled_run(error_tol=0.1)
    assert len(rule) == len(fine) == len(ctl) == 4
    for (s, stick_f, eta_f), (_, stick_c, eta_c), (_, stick_r, eta_r) in zip(fine, ctl, rule):
        assert abs(eta_c - eta_f) < 0.02 * eta_f, (s, eta_c, eta_f)
        assert abs(stick_c - stick_f) <= max(4, 0.03 * stick_f), (s, stick_c, stick_f)
    # the rule drifts away from the converged trajectory: at the last sample 30 % in η_r and
    # half the sticking contacts
    assert rule[-1][2] < 0.85 * fine[-1][2] and rule[-1][1] < 0.7 * fine[-1][1]
    assert n_rule < n_ctl < 1.05 * n_fine
    assert sim.integrator.dt_factor < 0.5 and sim.integrator.step_error < 0.1


def test_the_discrepancy_tells_chatter_from_smooth_flow():
    """e/disp_max: ≈ 3.3–3.8 while the contacts chatter, < 0.01 once the step resolves them."""
    chatter = load_state()  # the rule alone measures the discrepancy too
    smooth = load_state(integrator={"disp_max": 1.25e-4})
    for sim, lo, hi in ((chatter, 1.0, 10.0), (smooth, 0.0, 0.05)):
        err = []
        for _ in range(20):
            sim.integrator.step(sim, 1.0)
            sim.steps += 1
            err.append(sim.integrator.step_error)
        assert lo < np.median(err[5:]) < hi and sim.integrator.dt_factor == 1.0


def test_without_chatter_the_controlled_steps_are_the_rules_bit_for_bit():
    cfg = default_config()
    cfg["system"].update(N=60, phi=0.5, seed=3)
    cfg["run"]["threads"] = 1
    runs = []
    for tol in (0.0, 0.1):
        cfg["integrator"]["error_tol"] = tol
        sim = build_simulation(cfg)
        sim.run(0.05)
        runs.append(sim)
    assert runs[1].integrator.dt_factor == 1.0 and runs[1].integrator.step_error < 0.1
    assert runs[0].steps == runs[1].steps
    assert runs[0].state.pos.tobytes() == runs[1].state.pos.tobytes()


def test_the_factor_is_in_the_checkpoint_and_the_resume_is_bit_identical():
    sim = load_state(integrator={"error_tol": 0.1})
    sim.run(0.002)
    assert sim.integrator.dt_factor < 0.9
    arrays, scalars = sim.checkpoint_state()
    assert scalars["integrator.dt_factor"] == sim.integrator.dt_factor
    other = load_state(integrator={"error_tol": 0.1})
    other.restore_state(arrays, scalars)
    sim.run(0.002)
    other.run(0.002)
    assert sim.steps == other.steps and sim.state.pos.tobytes() == other.state.pos.tobytes()


def test_the_control_cuts_at_most_fivefold_and_grows_a_tenth_of_a_percent_per_step():
    pc = PredictorCorrector(error_tol=0.1)
    r = np.ones(4)
    big = np.zeros((4, 6))
    big[0, 0] = 1e6  # e/tol enormous
    pc.control(big, r, 1.0)
    assert pc.dt_factor == pytest.approx(0.2)
    pc.control(np.zeros((4, 6)), r, 1.0)
    assert pc.dt_factor == pytest.approx(0.2002)
    mild = np.zeros((4, 6))
    mild[1, 3] = 2 * 4 * 0.1 * 1e-3  # rotation counts with its radius: e = dt/2 · a|Δω| = 4 tol · disp_max
    pc.control(mild, r, 1.0)
    assert pc.step_error == pytest.approx(0.4) and pc.dt_factor == pytest.approx(0.2002 * 0.45)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), "x"])
def test_a_bad_error_tol_names_the_key(bad):
    with pytest.raises(ConfigError, match="error_tol"):
        PredictorCorrector(error_tol=bad)


def test_the_rheology_records_the_largest_discrepancy_between_samples():
    """``/rheology/step_error``: the chatter shows in a run with the rule alone (> 1 at every
    sample), not in the controlled run once the factor has settled; NaN for Euler, which has
    no estimate."""
    from shearnet.io.output import rheology_record

    def record(sim, strain):
        rows = []

        class Rec:
            def write(self, s, smp):
                rows.append(rheology_record(s, smp).step_error)

        sim.add_writer(Rec(), 0.002)
        sim.run(strain)
        return rows

    rule = record(load_state(), 0.008)
    ctl = record(load_state(integrator={"error_tol": 0.1}), 0.008)
    euler = record(load_state(integrator={"method": "euler"}), 0.002)
    assert len(rule) == len(ctl) == 4 and all(e > 1.0 for e in rule)  # measured: 3.2–3.8
    assert ctl[0] > 1.0 and max(ctl[1:]) < 0.1  # the first cut, then below the chatter (measured ≤ 0.003)
    assert all(np.isnan(e) for e in euler)
