"""GSD (HOOMD-blue's trajectory format, read by OVITO) from a run file.

Per frame: ``particles/position`` (float32, inside the sheared box of
:func:`~shearnet.export.frames.hoomd_box`), ``particles/diameter`` = 2 × radius,
``particles/types`` one per radius (``a1``, ``a1.4``), ``configuration/box`` with the tilt
``xz = δ'/Lz``, ``configuration/step`` = the frame index of the run file; the contacts as
bonds whose type is the contact state (``frictionless``, ``sticking``, ``sliding``); per-particle
properties under ``log/particles/<name>`` (OVITO imports them as particle properties), the
contact normal force under ``log/bonds/normal_force``, strain / time / shear rate / δ under
``log/<name>``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError
from .frames import CONTACT_TYPES, ViewerRun

try:
    import gsd.hoomd
except ImportError:  # optional dependency (extra "export")
    gsd = None

BOND_TYPES = [CONTACT_TYPES[s] for s in sorted(CONTACT_TYPES)]
BOND_TYPEID = {s: i for i, s in enumerate(sorted(CONTACT_TYPES))}


def write_gsd(run: ViewerRun, frames, out: str | Path) -> Path:
    """Write ``frames`` (frame indices) of ``run`` to the GSD file ``out`` (replaced)."""
    if gsd is None:
        raise ConfigError("GSD export needs the gsd package: pip install 'shearnet[export]' (or pip install gsd)")
    out = Path(out)
    with gsd.hoomd.open(str(out), mode="w") as traj:
        for t in frames:
            f = run.frame(t)
            g = gsd.hoomd.Frame()
            g.configuration.step = int(t)
            g.configuration.box = f.box
            g.particles.N = len(run.radius)
            g.particles.types = run.types
            g.particles.typeid = run.typeid
            g.particles.position = f.position
            g.particles.diameter = 2.0 * run.radius
            g.bonds.N = len(f.pairs)
            g.bonds.types = BOND_TYPES
            g.bonds.typeid = np.array([BOND_TYPEID[int(s)] for s in f.state], np.uint32)
            g.bonds.group = f.pairs.astype(np.uint32).reshape(-1, 2)
            g.log = {"strain": np.array([f.strain]), "time": np.array([f.time]),
                     "shear_rate": np.array([f.shear_rate]), "le_offset": np.array([f.le_offset]),
                     "bonds/normal_force": f.normal_force.astype(np.float32)}
            for name, a in f.particle.items():
                a = np.asarray(a)
                g.log[f"particles/{name}"] = np.ascontiguousarray(a, np.float32 if a.dtype.kind == "f" else np.int32)
            traj.append(g)
    return out
