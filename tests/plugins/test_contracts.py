"""Contract tests over every registered model of every kind — the built-ins and the installed
plugins (this module opts in to loading entry points) — and over minimal user subclasses that
implement only the abstract methods of each interface.

Each registered model must: be a subclass of its kind's interface and carry its registered
name; construct from its configuration (``Registry.create`` → ``from_params``); round-trip its
parameters (``from_params(params()) == obj``, keys = ``param_names``); reject unknown
parameters with a ConfigError naming them; be picklable (pickle round trip equal, needed for
Dask sweeps). Every engine model (force model, integrator, boundary, solver) and every minimal
user subclass runs inside a ``Simulation`` for a few steps under rate and under stress control,
samples on the way, and survives a checkpoint round trip. Every plugin distribution of
``plugins/`` must be installed in the dev environment: a missing one fails here.
"""
from __future__ import annotations

import math
import pickle
import tomllib
from pathlib import Path

import numpy as np
import pytest

from shearnet.analysis import analyzers
from shearnet.analysis.backends import GraphBackend
from shearnet.boundary.lees_edwards import wrap_positions
from shearnet.errors import ConfigError, SolverError
from shearnet.interfaces import (NEEDS, Boundary, Configurable, ContactModel, ForceModel, GraphAnalyzer,
                                 Integrator, LinearSolver, PairForces, time_step_cap)
from shearnet.models.contact import FrictionlessContact
from shearnet.plugins import KINDS, Registry
from shearnet.units import Units

pytestmark = pytest.mark.entry_points

ROOT = Path(__file__).resolve().parents[2]
#: explicit opt-in: built-ins and every installed plugin distribution
REGISTRY = Registry(load_entry_points=True)
ENTRIES = REGISTRY.entries()
IDS = [f"{e.kind}:{e.name}[{e.source}]" for e in ENTRIES]
BASES = {"force_model": ForceModel, "integrator": Integrator, "boundary": Boundary, "solver": LinearSolver,
         "graph_backend": GraphBackend}
NEEDS_VOCABULARY = {"contacts", "tangential", "rolling", "dashpot"}


def build(entry):
    # every model builds without its optional dependency (pardiso imports pypardiso only to solve)
    return REGISTRY.create(entry.kind, entry.name, {})


def test_every_kind_is_populated_and_plugins_are_seen():
    assert set(BASES) == set(KINDS)
    assert NEEDS == NEEDS_VOCABULARY
    for kind in KINDS:
        assert REGISTRY.names(kind), kind
    assert {e.source for e in ENTRIES} >= {"shearnet"}


def test_every_plugin_distribution_of_the_repository_is_installed():
    """The plugin tests import their plugin directly (no importorskip); this says which one is
    missing from the environment, with the command that installs it."""
    sources = {e.source for e in ENTRIES}
    for pyproject in sorted(ROOT.glob("plugins/*/pyproject.toml")):
        dist = tomllib.loads(pyproject.read_text())["project"]["name"]
        assert dist in sources, f"plugin {dist} is not installed: pip install -e {pyproject.parent} (or make setup)"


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


#: the analysis package's analysers (built by the user or the run, never looked up by name)
ANALYSERS = sorted((c for n, c in vars(analyzers).items() if isinstance(c, type) and issubclass(c, GraphAnalyzer)
                    and c is not GraphAnalyzer and not n.startswith("_")), key=lambda c: c.__name__)


def test_analysers_are_found():
    assert {c.__name__ for c in ANALYSERS} >= {"Degrees", "MolloyReed", "LargestCluster", "KCore", "CoreStress",
                                               "NetworkAnalysis"}


@pytest.mark.parametrize("cls", ANALYSERS, ids=lambda c: c.__name__)
def test_analyser_params_round_trip_and_pickle(cls):
    assert issubclass(cls, Configurable)
    obj = cls()
    p = obj.params()
    assert isinstance(p, dict) and tuple(p) == tuple(cls.param_names)
    assert cls.from_params(p) == obj
    other = {**p, "backend": "networkx", "coreness_scope": "network", "frictional_states": (3,)}
    assert cls.from_params(other).params() == other and cls.from_params(other) != obj
    with pytest.raises(ConfigError, match="unknown parameter 'no_such_parameter'"):
        cls.from_params({"no_such_parameter": 1})
    back = pickle.loads(pickle.dumps(cls.from_params(other)))
    assert type(back) is cls and back.params() == other


# ---- minimal user subclasses: only the abstract methods --------------------------------
class MinimalForce(ForceModel):
    """A soft central repulsion f = 0.05 a* exp(−h/0.05), booked as its own stress group."""

    name = "minimal_force"
    group = "minimal"

    def forces(self, state, pairs):
        ai, aj = state.radius[pairs.i], state.radius[pairs.j]
        h = pairs.r - ai - aj
        mag = 0.05 * ai * aj / (ai + aj) * np.exp(-np.maximum(h, 0.0) / 0.05)
        zero = np.zeros((len(h), 3))
        return PairForces(-mag[:, None] * pairs.n, zero, zero, None)


class MinimalContact(ContactModel):
    """A Hertzian normal force f_n = 2000 ā² |ξ|^{3/2}; no dashpot, no friction."""

    name = "minimal_contact"

    def normal_force(self, state, pairs):
        abar = 0.5 * (state.radius[pairs.i] + state.radius[pairs.j])
        return 2000.0 * abar**2 * np.maximum(-pairs.xi, 0.0) ** 1.5


class MinimalIntegrator(Integrator):
    """Explicit Euler with steps of 5e-4 strain, landing on the cap."""

    name = "minimal_euler"

    def step(self, sim, strain_cap):
        vel = sim.velocities()
        rate = sim.state.rate
        dt = min(5e-4 / abs(rate) if rate != 0 else 5e-4, time_step_cap(strain_cap, rate))
        x0 = sim.state.pos.copy()
        sim.advance_cell(dt)
        sim.displace(x0, vel, dt)
        sim.update_interactions(vel, dt, save_old=True)
        sim.search_pairs()
        return dt


class MinimalBoundary(Boundary):
    """Simple shear written against the interface (the cell lives in the state)."""

    name = "minimal_shear"

    def shear_rate(self, time):
        return 1.0

    def advance(self, state, dt, rate):
        state.strain += rate * dt
        state.offset = (state.offset + rate * state.box[2] * dt) % state.box[0]

    def wrap(self, state, pos):
        wrap_positions(pos, state.box, state.offset, np.zeros((0, 3)), 0.0)


class MinimalSolver(LinearSolver):
    """Dense LAPACK solve of the pair-block matrix (offd[p] is the block R^{ji})."""

    name = "minimal_dense"

    def solve_blocks(self, diag, offd, pi, pj, kind, rhs, x0=None):
        n, b = diag.shape[0], diag.shape[1]
        a = np.zeros((n * b, n * b))
        for k in range(n):
            a[k * b:(k + 1) * b, k * b:(k + 1) * b] = diag[k]
        for p in np.flatnonzero(kind != 0):
            i, j = pi[p], pj[p]
            a[j * b:(j + 1) * b, i * b:(i + 1) * b] = offd[p]
            a[i * b:(i + 1) * b, j * b:(j + 1) * b] = offd[p].T
        return np.linalg.solve(a, rhs.reshape(-1, n * b).T).T.reshape(rhs.shape)


USER_MODELS = {"force_model": [MinimalForce, MinimalContact], "integrator": [MinimalIntegrator],
               "boundary": [MinimalBoundary], "solver": [MinimalSolver]}


# ---- every engine model inside a Simulation ---------------------------------------------
ENGINE_KINDS = ("force_model", "integrator", "boundary", "solver")
RUN_CASES = [(e.kind, e.name, None) for e in ENTRIES if e.kind in ENGINE_KINDS] + \
            [(kind, cls.name, cls) for kind, classes in USER_MODELS.items() for cls in classes]
RUN_IDS = [f"{k}:{n}{'[user]' if c else ''}" for k, n, c in RUN_CASES]


class Samples:
    def __init__(self) -> None:
        self.rows = []

    def write(self, sim, smp) -> None:
        self.rows.append(smp)


def scene(kind: str, obj, control: str, make):
    """A 30-particle frictionless scene with ``obj`` in its slot, under rate or stress control."""
    if control == "rate":
        units = Units("h", 1.0, others=(("cl", 1.0), ("r", 1.0)))
    else:  # stress control: no hydrodynamic units; repulsion and critical-load scales of 1
        units = Units("r", control="stress", stress=2.0, others=(("cl", 1.0),))
    kw = {"contact": FrictionlessContact(kn="1000r" if control == "stress" else "1000h")}
    if kind == "force_model":
        if isinstance(obj, ContactModel):
            kw["contact"] = obj
        else:
            kw["forces"] = [obj]
    else:
        kw[{"integrator": "integrator", "boundary": "boundary", "solver": "solver"}[kind]] = obj
    return make(n=30, phi=0.55, seed=5, units=units, **kw)


@pytest.mark.parametrize("control", ["rate", "stress"])
@pytest.mark.parametrize("kind,name,cls", RUN_CASES, ids=RUN_IDS)
def test_runs_inside_a_simulation(kind, name, cls, control, simulation_factory):
    obj = cls() if cls is not None else REGISTRY.create(kind, name, {})
    sim = scene(kind, obj, control, simulation_factory)
    if name == "pardiso" and not _has("pypardiso"):
        # without its optional dependency the solver refuses in one line naming the package
        with pytest.raises(SolverError, match="pypardiso"):
            sim.run(0.002)
        return
    rec = Samples()
    sim.add_writer(rec, 0.001)
    sim.run(0.002)
    st = sim.state
    assert st.strain == pytest.approx(0.002, abs=1e-9) and sim.steps >= 2
    assert np.isfinite(st.pos).all() and (st.pos >= 0).all() and (st.pos < st.box).all()
    assert [round(r.strain, 9) for r in rec.rows] == [0.0, 0.001, 0.002]
    groups = sim.stress_groups
    last = rec.rows[-1]
    assert set(groups) | {"total"} <= set(last.stress) and all(np.isfinite(v).all() for v in last.stress.values())
    if control == "stress":  # the controlled rate meets the imposed stress (spec §7.5)
        assert last.rate > 0
        assert 6 * math.pi * last.stress["total"][2] == pytest.approx(2.0, rel=1e-6)
    if kind == "force_model":
        assert obj.group in groups
    # a checkpoint round trip restores the state exactly (model scalars included)
    arrays, scalars = sim.checkpoint_state()
    fresh = scene(kind, cls() if cls is not None else REGISTRY.create(kind, name, {}), control, simulation_factory)
    fresh.restore_state(arrays, scalars)
    a2, s2 = fresh.checkpoint_state()
    assert s2 == scalars and all(a2[k].tobytes() == v.tobytes() for k, v in arrays.items())


def _has(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


def test_user_contact_needs_only_its_normal_law():
    """ContactModel declares everything the engine reads, with defaults: a subclass with only
    ``normal_force`` is frictionless (no tangential machinery), without dashpot."""
    c = MinimalContact()
    assert (c.cn, c.ct, c.frictional, c.stretch_transport) == (0.0, 0.0, False, "project")
    assert c.needs == {"contacts", "dashpot"} and c.group == "contact"
    with pytest.raises(TypeError, match="normal_force"):
        type("NoLaw", (ContactModel,), {"name": "nolaw"})()


def test_a_force_model_as_contact_is_a_clear_error(simulation_factory):
    from shearnet.models.repulsion import Repulsion

    with pytest.raises(ConfigError, match="must be a ContactModel.*Repulsion.*forces="):
        simulation_factory(contact=Repulsion())


FORCE_ENTRIES = [e for e in ENTRIES if e.kind == "force_model"]
FORCE_CASES = [(e.name, e) for e in FORCE_ENTRIES] + [(c.name, c) for c in USER_MODELS["force_model"]]


@pytest.mark.parametrize("name,entry", FORCE_CASES,
                         ids=[f"{n}[{getattr(e, 'source', 'user')}]" for n, e in FORCE_CASES])
def test_force_model_declares_needs_and_returns_pair_forces(name, entry, simulation_factory):
    obj = build(entry) if hasattr(entry, "kind") else entry()
    needs = obj.needs
    assert isinstance(needs, frozenset) and needs <= NEEDS_VOCABULARY, needs
    assert isinstance(obj.group, str) and obj.group
    sim = scene("force_model", obj, "rate", simulation_factory)
    # what the model does not ask for is not computed
    assert sim.tangential == ("tangential" in needs and sim.contact.frictional)
    sim.initialize()
    pf = obj.forces(sim.state, sim.pairs)
    m = len(sim.pairs)
    assert pf.force.shape == pf.torque_i.shape == pf.torque_j.shape == (m, 3)
    assert np.isfinite(pf.force).all()
    # a bound model still pickles (Dask ships configured simulations' models)
    assert pickle.loads(pickle.dumps(obj)) == obj
