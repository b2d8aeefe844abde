"""Determinism (issue 5, item 3): the same config and seed give bit-identical run files —
across processes with different hash seeds, and in this process; another seed differs."""
from __future__ import annotations

import os
import subprocess
import sys

import h5py

from shearnet.cli import main

from .helpers import assert_identical, assert_same_checkpoint, checkpoint_of, run_datasets, write_scene


def _subprocess_run(toml, out, hashseed: str) -> None:
    env = {**os.environ, "PYTHONHASHSEED": hashseed}
    r = subprocess.run([sys.executable, "-m", "shearnet.cli", "run", str(toml), "--out", str(out), "--quiet"],
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr


def test_same_seed_gives_identical_hdf5_datasets(tmp_path):
    toml = write_scene(tmp_path / "scene.toml", strain=0.04, checkpoint=0.02)
    a, b, c = tmp_path / "a.h5", tmp_path / "b.h5", tmp_path / "c.h5"
    _subprocess_run(toml, a, "1")
    _subprocess_run(toml, b, "2")  # set iteration order differs between these two
    assert main(["run", str(toml), "--out", str(c), "--quiet"]) == 0
    da = run_datasets(a)
    assert {"rheology/stress", "frames/positions", "frames/contacts/pairs", "analysis/coreness"} <= set(da)
    assert len(da["rheology/strain"]) == 5
    for other in (b, c):
        assert_identical(da, run_datasets(other), f"{a.name} vs {other.name}")
        assert_same_checkpoint(checkpoint_of(a), checkpoint_of(other))
    with h5py.File(a, "r") as fa, h5py.File(c, "r") as fc:
        assert fa.attrs["config"] == fc.attrs["config"]


def test_another_seed_gives_another_run(tmp_path):
    t1 = write_scene(tmp_path / "s3.toml", strain=0.02, seed=3, network=False)
    t2 = write_scene(tmp_path / "s4.toml", strain=0.02, seed=4, network=False)
    assert main(["run", str(t1), "--out", str(tmp_path / "s3.h5"), "--quiet"]) == 0
    assert main(["run", str(t2), "--out", str(tmp_path / "s4.h5"), "--quiet"]) == 0
    p3 = run_datasets(tmp_path / "s3.h5")["frames/positions"]
    p4 = run_datasets(tmp_path / "s4.h5")["frames/positions"]
    assert p3.shape == p4.shape and (p3 != p4).any()
