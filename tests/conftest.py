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
