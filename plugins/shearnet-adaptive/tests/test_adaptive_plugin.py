"""shearnet-adaptive: error control against a fine reference (rate and stress control), identity
with the engine's predictor–corrector at a fixed step, rejection, step counts under stress
control, bit-identical resume from a checkpoint, TOML config."""
from __future__ import annotations

import numpy as np
import pytest
import shearnet_adaptive  # not importorskip: a dev environment without the plugin must fail here

from shearnet.config import build_simulation, default_config, merge
from shearnet.engine import Simulation
from shearnet.errors import ConfigError
from shearnet.models.contact import CriticalLoadContact
from shearnet.models.integrators import PredictorCorrector
from shearnet.packing import random_packing
from shearnet.plugins import Registry
from shearnet.units import Units

AdaptiveHeun = shearnet_adaptive.AdaptiveHeun


@pytest.fixture(scope="module")
def packing():
    return random_packing(40, 0.55, 3)


def make(pk, integrator, control="rate"):
    units = Units("cl", 0.5) if control == "rate" else Units("cl", 0.5, control="stress", stress=1.0)
    return Simulation(pk.positions, pk.radii, pk.box, integrator=integrator, units=units,
                      contact=CriticalLoadContact(mu=1.0, kn="2000cl", kt="1000cl"))


class Clock:
    """A writer on the 0.01 strain clock (the step that reaches an output lands on it)."""

    def write(self, sim, smp) -> None:
        pass


def pos_diff(a, b):
    d = a.state.pos - b.state.pos
    d -= np.round(d / a.state.box) * a.state.box
    return float(np.abs(d).max())


@pytest.fixture(scope="module")
def reference(packing):
    ref = make(packing, PredictorCorrector(fixed_dt=True, dt=2e-5))
    ref.run(0.02)
    return ref


def test_global_error_follows_the_tolerance(packing, reference):
    errs = {}
    for tol in (1e-3, 1e-5):
        integ = AdaptiveHeun(tol=tol)
        sim = make(packing, integ)
        sim.run(0.02)
        assert sim.state.strain == pytest.approx(0.02, abs=1e-12)
        errs[tol] = pos_diff(sim, reference)
        assert errs[tol] < 10 * tol
        assert integ.accepted == sim.steps and integ.last_error <= tol
    assert errs[1e-5] < 0.1 * errs[1e-3], errs


def test_stress_control_steps_are_strains_not_times(packing):
    """Under stress control (γ̇ ≈ 0.06 here) the cap and the step sizes are strains: as many
    steps as under rate control and within 2× of predictor–corrector (it took 438 steps
    against predictor–corrector's 22 when the cap was read as a time)."""
    steps = {}
    for name, integ in (("pc", PredictorCorrector()), ("adaptive", AdaptiveHeun(tol=1e-4))):
        sim = make(packing, integ, "stress")
        sim.add_writer(Clock(), 0.01)
        sim.run(0.02)
        assert sim.state.strain == pytest.approx(0.02, abs=1e-12)
        assert 0.03 < sim.state.rate < 0.1
        steps[name] = sim.steps
    assert steps["adaptive"] <= 2 * steps["pc"], steps
    rate = make(packing, AdaptiveHeun(tol=1e-4))
    rate.add_writer(Clock(), 0.01)
    rate.run(0.02)
    assert steps["adaptive"] == rate.steps, (steps, rate.steps)


def test_stress_control_error_follows_the_tolerance(packing):
    ref = make(packing, PredictorCorrector(fixed_dt=True, dt=2e-5), "stress")
    ref.run(0.01)
    for tol in (1e-3, 1e-5):
        sim = make(packing, AdaptiveHeun(tol=tol), "stress")
        sim.run(0.01)
        assert pos_diff(sim, ref) < 10 * tol
        assert sim.state.rate == pytest.approx(ref.state.rate, rel=100 * tol)


def test_resume_from_a_checkpoint_is_bit_identical(packing):
    """The proposed next step (dt_next) travels in the checkpoint: a fresh integrator restored
    from it takes exactly the steps of the uninterrupted run."""
    straight = make(packing, AdaptiveHeun(tol=1e-5), "stress")
    straight.add_writer(Clock(), 0.01)
    straight.run(0.02)
    first = make(packing, AdaptiveHeun(tol=1e-5), "stress")
    first.add_writer(Clock(), 0.01)
    first.run(0.01)
    arrays, scalars = first.checkpoint_state()
    assert scalars["integrator.dt_next"] == first.integrator.dt_next != AdaptiveHeun().dt_next
    resumed = make(packing, AdaptiveHeun(tol=1e-5), "stress")
    resumed.add_writer(Clock(), 0.01)
    resumed.restore_state(arrays, scalars)
    assert resumed.integrator.dt_next == first.integrator.dt_next
    resumed.run(until=0.02)
    assert resumed.steps == straight.steps
    assert resumed.state.pos.tobytes() == straight.state.pos.tobytes()
    assert resumed.pairs.xt.tobytes() == straight.pairs.xt.tobytes()
    assert resumed.state.rate == straight.state.rate


def test_fixed_step_is_the_engine_predictor_corrector(packing):
    dt = 2e-4
    a = make(packing, AdaptiveHeun(tol=1e9, dt_init=dt, dt_min=dt, dt_max=dt))
    b = make(packing, PredictorCorrector(fixed_dt=True, dt=dt))
    a.run(0.004)
    b.run(0.004)
    assert a.steps == b.steps == 20
    assert pos_diff(a, b) < 1e-12
    np.testing.assert_array_equal(a.pairs.state, b.pairs.state)


def test_too_large_step_is_rejected_and_retried(packing):
    integ = AdaptiveHeun(tol=1e-6, dt_init=1e-2)
    sim = make(packing, integ)
    sim.initialize()
    dt = integ.step(sim, 1.0)
    assert integ.rejected >= 1 and integ.accepted == 1
    assert dt < 1e-2 and integ.last_error <= 1e-6
    assert sim.state.strain == pytest.approx(dt) and sim.state.time == pytest.approx(dt)
    # the rejected attempts left no trace: redoing the accepted step from scratch agrees
    again = make(packing, AdaptiveHeun(tol=1e9, dt_init=dt, dt_min=dt, dt_max=dt))
    again.initialize()
    again.integrator.step(again, 1.0)
    assert pos_diff(sim, again) < 1e-13


def test_from_toml_config_and_validation():
    reg = Registry(load_entry_points=False)
    reg.register_plugin(shearnet_adaptive, source="shearnet-adaptive")
    cfg = merge(default_config(), {"system": {"N": 30, "phi": 0.5}, "integrator": {"method": "adaptive_heun",
                                                                                   "tol": 1e-4}})
    sim = build_simulation(cfg, registry=reg)
    assert sim.integrator == AdaptiveHeun(tol=1e-4)
    sim.run(0.01)
    assert sim.integrator.accepted == sim.steps > 0
    with pytest.raises(ConfigError, match="tol"):
        AdaptiveHeun(tol=0)
    with pytest.raises(ConfigError, match="dt_min <= dt_init"):
        AdaptiveHeun(dt_init=1.0)
