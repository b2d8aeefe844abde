"""Extended XYZ (OVITO, ASE) from a run file: one block per frame.

Comment line: ``Lattice="a1 a2 a3"`` (the sheared cell's lattice vectors, row after row, the
same cell as the GSD export), ``Origin`` (its corner, OVITO's extension), ``pbc="T T T"``,
``Properties=species:S:1:pos:R:3:radius:R:1:...`` and the frame's ``strain``, ``time``,
``shear_rate``, ``le_offset``, ``frame``. Columns: type name, position, radius, then every
per-particle property (coreness, frictional degree, stresslet in Voigt order, the number of
contacts of each state, ...). The format has no bonds: the contacts themselves are in the
GSD export only.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .frames import ViewerRun, ViewerFrame


def lattice(box: np.ndarray) -> np.ndarray:
    """Rows a1, a2, a3 of a ``[Lx, Ly, Lz, xy, xz, yz]`` box."""
    lx, ly, lz, xy, xz, yz = box
    return np.array([[lx, 0.0, 0.0], [xy * ly, ly, 0.0], [xz * lz, yz * lz, lz]])


def _columns(f: ViewerFrame):
    cols = []
    for name, a in f.particle.items():
        a = np.asarray(a)
        width = 1 if a.ndim == 1 else a.shape[1]
        kind = "R" if a.dtype.kind == "f" else "I"
        cols.append((name, kind, width, a.reshape(len(a), width)))
    return cols


def frame_block(run: ViewerRun, f: ViewerFrame) -> str:
    cell = lattice(f.box)
    origin = -0.5 * cell.sum(axis=0)
    cols = _columns(f)
    props = "species:S:1:pos:R:3:radius:R:1" + "".join(f":{n}:{k}:{w}" for n, k, w, _ in cols)
    head = (f'Lattice="{" ".join(f"{v:.10g}" for v in cell.ravel())}" '
            f'Origin="{" ".join(f"{v:.10g}" for v in origin)}" pbc="T T T" Properties={props} '
            f"strain={f.strain:.10g} time={f.time:.10g} shear_rate={f.shear_rate:.10g} "
            f"le_offset={f.le_offset:.10g} frame={f.index}")
    lines = [str(len(run.radius)), head]
    names = np.array(run.types)[run.typeid]
    for i in range(len(run.radius)):
        parts = [names[i], *(f"{v:.8g}" for v in f.position[i]), f"{run.radius[i]:.8g}"]
        for _, kind, _, a in cols:
            parts += [f"{v:.8g}" if kind == "R" else str(int(v)) for v in a[i]]
        lines.append(" ".join(parts))
    return "\n".join(lines) + "\n"


def write_xyz(run: ViewerRun, frames, out: str | Path) -> Path:
    """Write ``frames`` of ``run`` to the extended XYZ file ``out`` (replaced)."""
    out = Path(out)
    with out.open("w") as fh:
        for t in frames:
            fh.write(frame_block(run, run.frame(t)))
    return out
