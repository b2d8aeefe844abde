"""Fixtures of the network-analysis tests (builders live in analysis_helpers.py)."""
from __future__ import annotations

import glob

import numpy as np
import pytest

from analysis_helpers import CHECK, REF  # noqa: F401
from shearnet.analysis.frames import Frames

@pytest.fixture(scope="session")
def lfdem_frames() -> Frames:
    par = glob.glob(str(REF / "par_*"))[0]
    int_ = glob.glob(str(REF / "int_*"))[0]
    return Frames.from_lfdem(par, int_)


@pytest.fixture(scope="session")
def lfdem_data() -> np.ndarray:
    path = glob.glob(str(REF / "data_*"))[0]
    return np.loadtxt(path, comments="#")


BACKENDS = ["numba", "networkx", "igraph"]


def _backend(name):
    from shearnet.analysis.backends import get_backend

    if name == "igraph":
        import shearnet_igraph  # noqa: F401  (installed by `make`; missing is a failure, not a skip)
        from shearnet.plugins import Registry

        # explicit opt-in: the suite's own registry does not load entry points (tests/conftest.py)
        return get_backend(name, registry=Registry(load_entry_points=True))
    return get_backend(name)


@pytest.fixture(params=BACKENDS)
def backend(request):
    return _backend(request.param)


@pytest.fixture(scope="session")
def all_backends():
    return {nm: _backend(nm) for nm in BACKENDS}
