"""Test data shipped with the repository (a bare clone tests itself).

``lfdem/``: outputs of the C++ LF_DEM (repository ``ryseto/LF_DEM``) used for validation;
provenance, column meanings and tolerances in ``lfdem/README.md``. ``states/``: engine
checkpoints of states a short run cannot reach (``states/README.md``), restored by
:func:`load_state`.
"""
import json
from pathlib import Path

import numpy as np

LFDEM = Path(__file__).resolve().parent / "lfdem"
STATES = Path(__file__).resolve().parent / "states"
#: the production study's lubricated, unthickened state (φ = 0.55, γ̇ = 0.025, kn = 2·10⁵ h)
LUBRICATED = "lubricated_phi0.55_rate0.025_g0.5"


def reference_dir() -> Path:
    """Folder of the LF_DEM reference outputs."""
    return LFDEM


def load_state(name: str = LUBRICATED, **sections):
    """A Simulation restored from ``states/NAME.npz``: built from the configuration stored with
    it (``sections`` override parts of it, e.g. ``integrator={"error_tol": 0.1}``)."""
    from shearnet.config import build_simulation

    with np.load(STATES / f"{name}.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if not k.startswith("__")}
        scalars = json.loads(str(z["__scalars__"]))
        cfg = json.loads(str(z["__meta__"]))["config"]
    for sec, values in sections.items():
        cfg[sec] = {**cfg.get(sec, {}), **values}
    sim = build_simulation(cfg, initial=(arrays["positions"], arrays["radius"], arrays["box"], scalars["offset"]))
    sim.restore_state(arrays, scalars)
    return sim
