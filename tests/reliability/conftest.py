"""The reference run the resume, write-error and info tests compare with (built once)."""
from __future__ import annotations

import pytest

from shearnet.cli import main

from .helpers import STRAIN, write_scene


@pytest.fixture(scope="session")
def scene(tmp_path_factory):
    """``(scene.toml, ref.h5)``: the small scene (helpers.SCENE) and its uninterrupted run."""
    d = tmp_path_factory.mktemp("scene")
    toml = write_scene(d / "scene.toml", strain=STRAIN)
    ref = d / "ref.h5"
    assert main(["run", str(toml), "--out", str(ref), "--quiet"]) == 0
    return toml, ref
