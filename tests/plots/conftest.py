"""A short simulated run shared by the figure tests: N = 40, φ = 0.6, critical load,
γ̇ = 1 F_CL/(6πη₀a²) to strain 0.05 with the network and rigidity analysis; contacts form from strain 0.03
and the last frames hold a 2-core."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def sim(tmp_path_factory):
    from shearnet.config import default_config, merge
    from shearnet.runner import run_config

    cfg = merge(default_config(), {"system": {"N": 40, "phi": 0.6, "seed": 3}, "flow": {"rate": 1.0, "unit": "cl"},
                                   "contact": {"model": "critical_load", "mu": 1.0, "kn": "50000h", "kt": "25000h"},
                                   "run": {"strain": 0.05, "sample_interval": 0.005, "frame_interval": 0.005},
                                   "analysis": {"network": True, "rigidity": True}})
    h5 = tmp_path_factory.mktemp("sheet") / "sim.h5"
    run_config(cfg, h5)
    return h5
