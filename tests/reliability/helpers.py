"""Shared helpers of the reliability tests: small scenes, run-file comparison, a killable child."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).parent

#: the small scene of the kill/resume and determinism tests (N = 60, phi = 0.56, critical load)
SCENE = """\
[system]
N = {n}
phi = 0.56
seed = {seed}

[flow]
rate = 0.1
unit = "cl"

[contact]
model = "critical_load"
mu = 1.0
kn = "50000h"
kt = "25000h"
contact_relaxation_time = -1
contact_relaxation_time_tan = -1

[run]
strain = {strain}
sample_interval = 0.01
frame_interval = 0.01
checkpoint_interval = {checkpoint}

[output]
flush_interval = {flush}

[analysis]
network = {network}
"""


#: end strain of the shared reference scene (the ``scene`` fixture in conftest.py: 13 samples and frames)
STRAIN = 0.12


def write_scene(path: Path, *, n: int = 60, seed: int = 3, strain: float = 0.2, checkpoint: float = 0.02,
                flush: float = 0.2, network: bool = True) -> Path:
    path.write_text(SCENE.format(n=n, seed=seed, strain=strain, checkpoint=checkpoint, flush=flush,
                                 network="true" if network else "false"))
    return path


# ------------------------------------------------------------------------------ comparison
COMMIT_GROUPS = ("rheology", "frames", "frames/contacts")


def committed(f: h5py.File) -> dict[str, int]:
    return {g: int(f[g].attrs["n_committed"]) for g in COMMIT_GROUPS}


def run_datasets(path, *, upto: dict[str, int] | None = None) -> dict[str, np.ndarray]:
    """Every dataset of a run file outside ``/checkpoint``, cut to the committed lengths
    (or to ``upto``); ``frames/contacts/offsets`` to ``n_frames + 1``."""
    out: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        n = committed(f) if upto is None else upto

        def visit(name, obj):
            if not isinstance(obj, h5py.Dataset) or name.startswith("checkpoint"):
                return
            grp = name.rsplit("/", 1)[0] if "/" in name else ""
            a = obj[()]
            if name == "frames/contacts/offsets":
                a = a[: n["frames"] + 1]
            elif grp in n:
                a = a[: n[grp]]
            out[name] = a

        f.visititems(visit)
    return out


def assert_identical(a: dict[str, np.ndarray], b: dict[str, np.ndarray], what: str = "") -> None:
    """Bitwise equality of two dataset dicts (same names, shapes, dtypes and bytes)."""
    assert sorted(a) == sorted(b), f"{what}: datasets differ: {sorted(set(a) ^ set(b))}"
    for k in a:
        x, y = a[k], b[k]
        assert x.dtype == y.dtype and x.shape == y.shape, f"{what}: {k}: {x.dtype}{x.shape} vs {y.dtype}{y.shape}"
        if x.tobytes() != y.tobytes():
            idx = np.argwhere(~((x == y) | (np.isnan(x) & np.isnan(y)) if x.dtype.kind == "f" else x == y))
            raise AssertionError(f"{what}: {k} differs first at {tuple(idx[0]) if len(idx) else '?'}")


def checkpoint_of(path):
    from shearnet.io.hdf5 import open_run

    with open_run(path) as rd:
        return rd.checkpoint()


def assert_same_checkpoint(a, b) -> None:
    assert a.strain == b.strain and a.scalars == b.scalars
    assert (a.n_rheology, a.n_frames, a.n_contacts) == (b.n_rheology, b.n_frames, b.n_contacts)
    assert sorted(a.arrays) == sorted(b.arrays)
    for k in a.arrays:
        assert a.arrays[k].dtype == b.arrays[k].dtype and a.arrays[k].tobytes() == b.arrays[k].tobytes(), k


# ------------------------------------------------------------------------------ child process
class Child:
    """``shearnet`` CLI in a subprocess (tests/reliability/kill_child.py) whose flushes and
    checkpoints are logged, one line each, to ``log``."""

    def __init__(self, args: list[str], log: Path, env: dict[str, str] | None = None):
        self.log = log
        env = {**os.environ, **(env or {})}
        env.pop("PYTHONHASHSEED", None)  # each child gets its own random hash seed
        self.fh = open(log, "w")
        self.proc = subprocess.Popen([sys.executable, str(HERE / "kill_child.py"), *args],
                                     stdout=self.fh, stderr=subprocess.STDOUT, env=env)

    def lines(self) -> list[str]:
        return self.log.read_text().splitlines()

    def wait_for(self, prefix: str, count: int = 1, timeout: float = 120.0) -> None:
        t0 = time.monotonic()
        while sum(ln.startswith(prefix) for ln in self.lines()) < count:
            if self.proc.poll() is not None:
                raise AssertionError(f"child exited ({self.proc.returncode}) before {count} x {prefix!r}:\n"
                                     + "\n".join(self.lines()[-20:]))
            if time.monotonic() - t0 > timeout:
                raise AssertionError(f"timeout waiting for {prefix!r}")
            time.sleep(0.01)

    def last_flushed(self) -> dict[str, int]:
        """Committed lengths of the last flush the child reported as complete."""
        last = {g: 0 for g in COMMIT_GROUPS}
        for ln in self.lines():
            if ln.startswith("flushed "):
                r, fr, c = (int(x) for x in ln.split()[1:4])
                last = {"rheology": r, "frames": fr, "frames/contacts": c}
        return last

    def finish(self, timeout: float = 120.0) -> int:
        rc = self.proc.wait(timeout)
        self.fh.close()
        return rc
