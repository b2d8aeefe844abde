"""Suite-wide fixtures.

Installed plugins are not loaded implicitly inside the test suite (as pytest and datasette
do): around every test the process-wide registry (``shearnet.plugins.get_registry()``, used
by ``config.build_simulation``, the CLI and the analysis backends) is a fresh built-ins-only
:class:`~shearnet.plugins.Registry`. A test that wants the installed plugins opts in with
``@pytest.mark.entry_points`` (or builds ``Registry()`` itself). The registry of the test
is the ``shearnet_registry`` fixture.
"""
from __future__ import annotations

import pytest

from shearnet import plugins


def pytest_configure(config) -> None:
    config.addinivalue_line(
        "markers", "entry_points: the test may load installed plugins (shearnet entry-point group)")
    # also outside tests (module/session fixtures, collection): built-ins only
    plugins.set_registry(plugins.Registry(load_entry_points=False))


@pytest.fixture(autouse=True)
def shearnet_registry(request):
    reg = plugins.Registry(load_entry_points=request.node.get_closest_marker("entry_points") is not None)
    with plugins.use_registry(reg):
        yield reg


_PACKINGS: dict[tuple[int, float, int], object] = {}


@pytest.fixture(scope="session")
def simulation_factory():
    """Build a small :class:`~shearnet.engine.Simulation` on a cached random packing.

    ``simulation_factory(n=40, phi=0.55, seed=3, control="rate", stress=1.0, contact=None,
    units=None, **kw)``: a critical-load contact (μ = 1, kn = 2000 cl, kt = 1000 cl) unless
    ``contact`` is given; units ``cl`` at γ̇ = 0.5 (rate control) or at σ = ``stress``
    (``control="stress"``) unless ``units`` is given; ``kw`` go to ``Simulation`` (forces,
    integrator, solver, boundary, hydro, ...). Packings are generated once per session.
    """
    from shearnet.engine import Simulation
    from shearnet.models.contact import CriticalLoadContact
    from shearnet.packing import random_packing
    from shearnet.units import Units

    def make(n: int = 40, phi: float = 0.55, seed: int = 3, *, control: str = "rate", stress: float = 1.0,
             contact=None, units=None, **kw):
        key = (n, phi, seed)
        if key not in _PACKINGS:
            _PACKINGS[key] = random_packing(n, phi, seed)
        pk = _PACKINGS[key]
        if units is None:
            units = Units("cl", 0.5) if control == "rate" else Units("cl", 0.5, control="stress", stress=stress)
        contact = contact if contact is not None else CriticalLoadContact(mu=1.0, kn="2000cl", kt="1000cl")
        return Simulation(pk.positions, pk.radii, pk.box, contact=contact, units=units, **kw)

    return make
