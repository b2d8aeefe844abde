"""Contract tests over every registered model of every kind: the built-ins and the
installed plugins (this module opts in to loading entry points).

Each model must: be a subclass of its kind's interface and carry its registered name;
construct from its configuration (``Registry.create`` → ``from_params``); round-trip its
parameters (``from_params(params()) == obj``, keys = ``param_names``); reject unknown
parameters with a ConfigError naming them; be picklable (pickle round trip equal, needed
for Dask sweeps); force models declare ``needs`` from the engine's vocabulary and return
well-formed PairForces once bound to a small simulation.
"""
from __future__ import annotations

import pickle

import numpy as np
import pytest

from shearnet.analysis.backends import GraphBackend
from shearnet.models.contact import FrictionlessContact
from shearnet.errors import ConfigError
from shearnet.interfaces import Boundary, Configurable, ForceModel, GraphAnalyzer, Integrator, LinearSolver
from shearnet.packing import random_packing
from shearnet.plugins import KINDS, Registry
from shearnet.engine import Simulation
from shearnet.units import Units

pytestmark = pytest.mark.entry_points

#: explicit opt-in: built-ins and every installed plugin distribution
REGISTRY = Registry(load_entry_points=True)
ENTRIES = REGISTRY.entries()
IDS = [f"{e.kind}:{e.name}[{e.source}]" for e in ENTRIES]
BASES = {"force_model": ForceModel, "integrator": Integrator, "boundary": Boundary, "solver": LinearSolver,
         "graph_backend": GraphBackend, "analyzer": GraphAnalyzer}
#: quantities a force model may ask the engine for (interfaces.ForceModel.needs)
NEEDS_VOCABULARY = {"contacts", "tangential", "rolling", "dashpot"}


def build(entry):
    # every model builds without its optional dependency (pardiso imports pypardiso only to solve)
    return REGISTRY.create(entry.kind, entry.name, {})


def test_every_kind_is_populated_and_plugins_are_seen():
    assert set(BASES) == set(KINDS)
    for kind in KINDS:
        assert REGISTRY.names(kind), kind
    assert {e.source for e in ENTRIES} >= {"shearnet"}


@pytest.mark.parametrize("entry", ENTRIES, ids=IDS)
def test_interface_and_name(entry):
    assert isinstance(entry.obj, type) and issubclass(entry.obj, BASES[entry.kind])
    assert issubclass(entry.obj, Configurable)
    assert entry.obj.name == entry.name
    assert entry.version, f"{entry.source} registers {entry.name!r} without a version"


@pytest.mark.parametrize("entry", ENTRIES, ids=IDS)
def test_constructed_from_config_and_params_round_trip(entry):
    obj = build(entry)
    p = obj.params()
    assert isinstance(p, dict) and tuple(p) == tuple(type(obj).param_names)
    again = REGISTRY.create(entry.kind, entry.name, p)
    assert again == obj and again.params() == p
    assert type(obj).from_params(p) == obj
    with pytest.raises(ConfigError, match="unknown parameter 'no_such_parameter'"):
        REGISTRY.create(entry.kind, entry.name, {"no_such_parameter": 1})


@pytest.mark.parametrize("entry", ENTRIES, ids=IDS)
def test_picklable(entry):
    obj = build(entry)
    back = pickle.loads(pickle.dumps(obj))
    assert type(back) is type(obj) and back == obj and back.params() == obj.params()


FORCE_ENTRIES = [e for e in ENTRIES if e.kind == "force_model"]


@pytest.fixture(scope="module")
def small_packing():
    return random_packing(30, 0.55, seed=5)


@pytest.mark.parametrize("entry", FORCE_ENTRIES, ids=[f"{e.name}[{e.source}]" for e in FORCE_ENTRIES])
def test_force_model_declares_needs_and_returns_pair_forces(entry, small_packing):
    obj = build(entry)
    needs = obj.needs
    assert isinstance(needs, frozenset) and needs <= NEEDS_VOCABULARY, needs
    assert isinstance(obj.group, str) and obj.group
    pk = small_packing
    extra = obj.group != "contact" or not hasattr(obj, "cn")
    units = Units("h", 1.0, others=(("cl", 1.0), ("r", 1.0)))
    sim = Simulation(pk.positions, pk.radii, pk.box, units=units,
                     contact=FrictionlessContact(kn="1000h") if extra else obj, forces=[obj] if extra else [])
    # what the model does not ask for is not computed
    assert sim.tangential == ("tangential" in needs and getattr(sim.contact, "frictional", True))
    sim.initialize()
    pf = obj.forces(sim.state, sim.pairs)
    m = len(sim.pairs)
    assert pf.force.shape == pf.torque_i.shape == pf.torque_j.shape == (m, 3)
    assert np.isfinite(pf.force).all()
    # a bound model still pickles (Dask ships configured simulations' models)
    assert pickle.loads(pickle.dumps(obj)) == obj
