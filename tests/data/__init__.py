"""Test data shipped with the repository (a bare clone tests itself).

``lfdem/``: outputs of the C++ LF_DEM (repository ``ryseto/LF_DEM``) used for validation;
provenance, column meanings and tolerances in ``lfdem/README.md``.
"""
from pathlib import Path

LFDEM = Path(__file__).resolve().parent / "lfdem"


def reference_dir() -> Path:
    """Folder of the LF_DEM reference outputs."""
    return LFDEM
