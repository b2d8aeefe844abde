"""Frames of a run file for particle viewers: GSD (HOOMD-blue, OVITO) and extended XYZ.

    shearnet export RUN.h5 --format gsd|xyz --out FILE [--frames a:b]

``export_run(path, out, fmt, frames)`` from Python. The box mapping (shearnet's Lees–Edwards
cell → HOOMD's triclinic box with tilt ``xz``) is in :mod:`shearnet.export.frames`.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from .frames import ViewerRun, box_positions, frame_indices, hoomd_box
from .gsd_file import write_gsd
from .xyz_file import write_xyz

WRITERS = {"gsd": write_gsd, "xyz": write_xyz}

__all__ = ["export_run", "hoomd_box", "box_positions", "frame_indices", "ViewerRun", "WRITERS"]


def export_run(path: str | Path, out: str | Path, fmt: str | None = None, frames: str | None = None) -> tuple[Path, int]:
    """Write the frames ``frames`` (``"a:b"``, default all) of run file ``path`` to ``out``
    as ``fmt`` (``"gsd"`` | ``"xyz"``; default from the suffix of ``out``). Returns the file
    and the number of frames written."""
    out = Path(out)
    fmt = (fmt or out.suffix.lstrip(".")).lower()
    if fmt not in WRITERS:
        raise ConfigError(f"export format {fmt!r} is not known (gsd, xyz)")
    if not out.parent.exists():
        raise ConfigError(f"output folder {out.parent} does not exist")
    run = ViewerRun.open(path)
    sel = frame_indices(frames, run.n_frames)
    return WRITERS[fmt](run, sel, out), len(sel)
