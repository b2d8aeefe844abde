"""Location of the LF_DEM reference data used by the test suite and the benchmarks.

``$SHEARNET_REFERENCE`` if set, else ``shared/reference`` beside the repository checkout
(the layout of the development machines and CI).
"""
from __future__ import annotations

import os
from pathlib import Path


def reference_dir() -> Path:
    env = os.environ.get("SHEARNET_REFERENCE")
    if env:
        return Path(env)
    repo = Path(__file__).resolve().parents[1]
    for cand in (repo.parent / "shared" / "reference", Path("/work/shared/reference")):
        if cand.is_dir():
            return cand
    raise FileNotFoundError(
        "LF_DEM reference data not found: set SHEARNET_REFERENCE or place shared/reference beside the repo"
    )
