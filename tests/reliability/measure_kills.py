"""Measure kill/resume outcomes (numbers quoted in docs/reliability.md, *Checkpoints and resume*).

``python -m tests.reliability.measure_kills [KILLS] [SEED]``: one uninterrupted reference run
of the test scene (N = 60, φ = 0.56, critical load, strain 0.2, checkpoints every 0.02, flush
every 0.2 s), then KILLS runs each SIGKILLed at a uniformly random moment (seeded) between
its start and its expected end, each checked with plain h5py against the reference and then
resumed in a fresh process and compared bit for bit.
"""
from __future__ import annotations

import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py

from .helpers import Child, assert_identical, committed, run_datasets, write_scene


def main(kills: int = 20, seed: int = 7, after_checkpoint: int = 0) -> None:
    """``after_checkpoint = 1``: kill at a random moment after the first checkpoint (so every
    kill is resumable); 0: at a random moment after the start."""
    rng = random.Random(seed)
    d = Path(tempfile.mkdtemp(prefix="shearnet-kills-"))
    toml = write_scene(d / "scene.toml", strain=0.2)
    ref = d / "ref.h5"
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-m", "shearnet.cli", "run", str(toml), "--out", str(ref), "--quiet"],
                   check=True, capture_output=True)
    t_run = time.monotonic() - t0
    want = run_datasets(ref)
    stats = {"kills": 0, "before_file": 0, "before_checkpoint": 0, "opened": 0, "flushed_kept": 0,
             "prefix_identical": 0, "resumed_identical": 0, "finished_first": 0}
    for k in range(kills):
        out = d / f"k{k}.h5"
        child = Child(["run", str(toml), "--out", str(out), "--quiet"], d / f"k{k}.log")
        if after_checkpoint:
            t1 = time.monotonic()
            child.wait_for("checkpoint")
            time.sleep(rng.uniform(0.0, max(t_run - (time.monotonic() - t1), 0.5)))
        else:
            time.sleep(rng.uniform(0.0, t_run))
        if child.proc.poll() is not None:
            stats["finished_first"] += 1
            child.finish()
            continue
        child.proc.send_signal(signal.SIGKILL)
        child.finish()
        stats["kills"] += 1
        if not out.exists():
            stats["before_file"] += 1
            continue
        try:
            with h5py.File(out, "r") as f:
                n = committed(f)
            stats["opened"] += 1
        except OSError as exc:
            print(f"kill {k}: file does not open: {exc}")
            continue
        fl = child.last_flushed()
        stats["flushed_kept"] += all(n[g] >= fl[g] for g in n)
        got = run_datasets(out)
        try:
            assert_identical(got, {k2: v for k2, v in run_datasets(ref, upto=n).items() if k2 in got})
            stats["prefix_identical"] += 1
        except AssertionError as exc:
            print(f"kill {k}: prefix differs: {exc}")
        if not any(ln.startswith("checkpoint") for ln in child.lines()):
            stats["before_checkpoint"] += 1
            continue
        r = subprocess.run([sys.executable, "-m", "shearnet.cli", "run", "--resume", str(out), "--quiet"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            print(f"kill {k}: resume failed: {r.stderr}")
            continue
        try:
            assert_identical(run_datasets(out), want)
            stats["resumed_identical"] += 1
        except AssertionError as exc:
            print(f"kill {k}: resumed run differs: {exc}")
        print(f"kill {k}: committed {n['rheology']} rows, checkpoints {sum(ln.startswith('checkpoint') for ln in child.lines())}",
              flush=True)
    print(f"reference run {t_run:.1f} s; {stats}")
    import shutil

    shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
