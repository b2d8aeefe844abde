"""What a run file holds: the format tag and version, the datasets of ``/rheology``,
``/frames`` and ``/checkpoint``, their chunking, and the version check (docs/format.md)."""
from __future__ import annotations

from pathlib import Path

import h5py

from ... import __version__
from ...errors import InputFileError

FORMAT = "shearnet-run"
FORMAT_VERSION = 1

#: per-row scalar datasets of /rheology (name, dtype); the vector ones are below
RHEOLOGY_SCALARS: tuple[tuple[str, str], ...] = (
    ("strain", "f8"),
    ("time", "f8"),
    ("shear_rate", "f8"),
    ("viscosity", "f8"),
    ("N1", "f8"),
    ("N2", "f8"),
    ("pressure", "f8"),
    ("pressure_contact", "f8"),
    ("min_gap", "f8"),
    ("max_tangential_stretch", "f8"),
    ("contacts_per_particle", "f8"),
    ("frictional_contacts_per_particle", "f8"),
    ("n_interactions", "i8"),
    ("dt_mean", "f8"),
    ("kn", "f8"),
    ("kt", "f8"),
)
FRAME_SCALARS: tuple[str, ...] = ("strain", "time", "shear_rate", "le_offset")
CONTACT_FIELDS: tuple[tuple[str, str, tuple[int, ...]], ...] = (
    ("pairs", "i4", (2,)),
    ("state", "i1", ()),
    ("normal_force", "f8", ()),
)

RHEOLOGY_CHUNK = 1024
CONTACT_CHUNK = 4096
COMMITTED = "n_committed"
CHECKPOINT_SLOTS = ("a", "b")
CHECKPOINT_ATTRS = ("seq", "complete", "strain", "n_rheology", "n_frames", "n_contacts")
MANIFEST = "_manifest"


def file_version(f: h5py.File, path: Path) -> int:
    """The format version of the open file ``f``; :class:`InputFileError` if it is not a run
    file or was written by a newer shearnet."""
    if f.attrs.get("format") != FORMAT:
        raise InputFileError(
            f"{path} is an HDF5 file but not a shearnet run file (no format={FORMAT!r} attribute)"
        )
    version = int(f.attrs.get("format_version", -1))
    if version > FORMAT_VERSION:
        raise InputFileError(
            f"{path} was written in run-file format version {version} by shearnet "
            f"{f.attrs.get('shearnet_version', '?')}; this shearnet ({__version__}) reads up to "
            f"version {FORMAT_VERSION}. Upgrade shearnet to read it."
        )
    if version < 1:
        raise InputFileError(f"{path} has an invalid format_version {version}")
    return version
