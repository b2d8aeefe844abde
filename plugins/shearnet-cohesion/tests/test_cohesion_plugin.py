"""shearnet-cohesion: force law against its analytic form, central forces, config, a short run."""
from __future__ import annotations

import json
import pickle

import h5py
import numpy as np
import pytest
import shearnet_cohesion  # not importorskip: a dev environment without the plugin must fail here

from shearnet.config import build_simulation, default_config, merge
from shearnet.engine import Simulation
from shearnet.errors import ConfigError
from shearnet.models.contact import FrictionlessContact
from shearnet.packing import random_packing
from shearnet.plugins import Registry, use_registry
from shearnet.runner import run_config
from shearnet.units import Units

Cohesion = shearnet_cohesion.Cohesion


def analytic(h, a1, a2, F, lam):
    astar = a1 * a2 / (a1 + a2)
    return F * astar * (1.0 if h <= 0 else max(0.0, 1.0 - h / lam))


def two_spheres(h, direction, model, a=(1.0, 1.4)):
    n = np.asarray(direction, float) / np.linalg.norm(direction)
    x0 = np.array([10.0, 10.0, 10.0])
    pos = np.array([x0, x0 + (a[0] + a[1] + h) * n])
    sim = Simulation(pos, np.array(a), [20.0, 20.0, 20.0], contact=FrictionlessContact(kn="1000h"),
                     forces=[model], units=Units("h", 1.0))
    sim.initialize()
    return sim, n


@pytest.mark.parametrize("h", [-0.01, 0.0, 0.01, 0.03, 0.049, 0.06, 0.3])
def test_force_law_matches_analytic_form(h):
    model = Cohesion(amplitude=0.7, range=0.05)
    sim, n = two_spheres(h, [0.3, -1.0, 0.2], model)
    assert len(sim.pairs) == 1
    pf = model.forces(sim.state, sim.pairs)
    expect = analytic(h, 1.0, 1.4, 0.7, 0.05)
    # attractive: the force on particle i points towards j
    np.testing.assert_allclose(pf.force[0], expect * n, rtol=1e-12, atol=1e-15)
    assert np.all(pf.torque_i == 0) and np.all(pf.torque_j == 0)


def test_units_suffix_converts_amplitude():
    model = Cohesion(amplitude="2h", range=0.05)
    sim = Simulation(np.array([[5.0, 5, 5], [7.01, 5, 5]]), np.ones(2), [20.0] * 3,
                     contact=FrictionlessContact(kn="1000h"), forces=[model], units=Units("cl", 0.5))
    assert model.amplitude_i == pytest.approx(2.0)
    assert sim.forces[0] is model


def test_attraction_pulls_the_pair_together():
    model = Cohesion(amplitude=1.0, range=0.1)
    sim, n = two_spheres(0.02, [0.0, 1.0, 0.0], model)  # along y: no affine squeeze
    u = sim.velocities()
    assert u[0, 1] > 0 > u[1, 1]


def test_momentum_and_angular_momentum_conserved():
    pk = random_packing(60, 0.5, seed=3)
    model = Cohesion(amplitude=0.5, range=0.1)
    sim = Simulation(pk.positions, pk.radii, pk.box, contact=FrictionlessContact(kn="1000h"),
                     forces=[model], units=Units("h", 1.0), hydro=None)
    sim.initialize()
    pl = sim.pairs
    pf = model.forces(sim.state, pl)
    assert np.count_nonzero(np.linalg.norm(pf.force, axis=1)) > 10
    F = np.zeros((sim.state.n, 3))
    np.add.at(F, pl.i, pf.force)
    np.add.at(F, pl.j, -pf.force)
    np.testing.assert_allclose(F.sum(axis=0), 0.0, atol=1e-12)
    # central forces: (x_i − x_j) × f = −d × f = 0 on every pair (no spurious torque)
    np.testing.assert_allclose(np.cross(pl.d, pf.force), 0.0, atol=1e-12)


def cohesion_scene(**run):
    """A registry with the plugin and a 40-particle frictionless config with cohesion."""
    reg = Registry(load_entry_points=False)
    reg.register_plugin(shearnet_cohesion, source="shearnet-cohesion")
    cfg = merge(default_config(), {
        "system": {"N": 40, "phi": 0.5, "seed": 2}, "flow": {"rate": 1.0, "unit": "h"},
        "contact": {"model": "frictionless", "kn": "2000h"},
        "forces": [{"model": "cohesion", "amplitude": "0.5h", "range": 0.05}],
        "run": run,
    })
    return reg, cfg


def test_short_sheared_run_with_cohesion_from_toml_config():
    reg, cfg = cohesion_scene()
    sim = build_simulation(cfg, registry=reg)
    assert isinstance(sim.forces[0], Cohesion) and sim.forces[0].params() == {"amplitude": "0.5h", "range": 0.05}
    sim.run(0.05)
    smp = sim.sample(per_particle=False)
    s = smp.stress["cohesion"]
    assert np.isfinite(s).all() and np.any(s != 0)
    # attraction puts the suspension under tension: negative cohesive pressure
    assert -(s[0] + s[4] + s[5]) / 3.0 < 0


def test_cohesion_stress_group_reaches_the_run_file(tmp_path):
    """The plugin's group is a stress group of the file: /rheology/stress_cohesion,
    /frames/particle_stress_cohesion and the stress_groups attribute, in output units, and the
    groups still add up to the total."""
    reg, cfg = cohesion_scene(strain=0.02, sample_interval=0.01, frame_interval=0.01)
    out = tmp_path / "cohesion.h5"
    with use_registry(reg):
        run_config(cfg, out)
    with h5py.File(out, "r") as f:
        groups = json.loads(f.attrs["stress_groups"])
        assert groups == ["hydro", "contact", "dashpot", "repulsion", "cohesion"]
        rh, fr = f["rheology"], f["frames"]
        coh = rh["stress_cohesion"][()]
        assert coh.shape == (3, 6) and np.all(coh[1:, 0] != 0)
        total = sum(rh[f"stress_{g}"][()] for g in groups)
        np.testing.assert_allclose(total, rh["stress"][()], rtol=1e-12, atol=1e-12)
        ps = fr["particle_stress_cohesion"][()]
        assert ps.shape == (3, 40, 6)
        # the bulk stress is the volume average of the stresslets: Σ_i S_i / V
        vol = float(np.prod(f.attrs["box"]))
        np.testing.assert_allclose(ps.sum(axis=1) / vol, coh, rtol=1e-10, atol=1e-14)


def test_validation_and_pickle():
    with pytest.raises(ConfigError, match="range"):
        Cohesion(range=-1.0)
    with pytest.raises(ConfigError, match="unknown parameter"):
        Cohesion.from_params({"amplitud": 1.0})
    m = Cohesion(amplitude="0.2cl", range=0.02)
    assert pickle.loads(pickle.dumps(m)) == m and Cohesion.from_params(m.params()) == m
    with pytest.raises(ConfigError, match="pair-search reach"):
        Simulation(np.array([[5.0, 5, 5], [7.01, 5, 5]]), np.ones(2), [20.0] * 3,
                   contact=FrictionlessContact(kn="1000h"), forces=[Cohesion(range=0.8)])
