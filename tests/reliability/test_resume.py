"""Checkpoints and resume (issue 5, item 1): SIGKILL at a random moment, SIGINT/SIGTERM,
resume bit-identical to an uninterrupted run; the checkpoint holds the complete state."""
from __future__ import annotations

import random
import signal
import time

import h5py
import pytest

from shearnet.cli import main

from .helpers import (Child, assert_identical, assert_same_checkpoint, checkpoint_of, committed, run_datasets,
                      write_scene)

STRAIN = 0.12


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """The scene and its uninterrupted reference run (in this process)."""
    d = tmp_path_factory.mktemp("scene")
    toml = write_scene(d / "scene.toml", strain=STRAIN)
    ref = d / "ref.h5"
    assert main(["run", str(toml), "--out", str(ref), "--quiet"]) == 0
    return toml, ref


def _check_killed_file(path, child: Child, ref):
    """A killed file opens with plain h5py, holds every flushed sample, bit-identical to the
    reference's first rows; returns the committed lengths."""
    with h5py.File(path, "r") as f:  # plain h5py, no repair
        n = committed(f)
        assert f.attrs["closed_cleanly"] == 0
        off = f["frames/contacts/offsets"][: n["frames"] + 1]
        assert off[-1] == n["frames/contacts"]
    flushed = child.last_flushed()
    for g in n:
        assert n[g] >= flushed[g], f"{g}: {n[g]} committed rows < {flushed[g]} reported flushed"
    assert n["rheology"] > 0
    got = run_datasets(path)
    want = run_datasets(ref, upto=n)
    want = {k: v for k, v in want.items() if k in got}
    assert not any(k.startswith("analysis") for k in got)  # written at the end only
    assert_identical(got, want, "killed file vs reference prefix")
    return n


def _assert_matches_reference(path, ref):
    assert_identical(run_datasets(path), run_datasets(ref), "resumed vs uninterrupted")
    assert_same_checkpoint(checkpoint_of(path), checkpoint_of(ref))
    with h5py.File(path, "r") as f:
        assert f.attrs["closed_cleanly"] == 1 and f.attrs["resume_count"] >= 1


def _kill_at_random(toml, out, log, rng, args=()):
    child = Child(["run", str(toml), "--out", str(out), "--quiet", *args], log)
    child.wait_for("checkpoint")  # resumable from here on
    time.sleep(rng.uniform(0.0, 1.0))
    assert child.proc.poll() is None, "the run ended before the kill; lengthen it"
    child.proc.send_signal(signal.SIGKILL)
    assert child.finish() == -signal.SIGKILL
    return child


def test_sigkill_at_random_moment_then_resume_is_bit_identical(scene, tmp_path, capsys):
    toml, ref = scene
    out = tmp_path / "killed.h5"
    child = _kill_at_random(toml, out, tmp_path / "child.log", random.Random(20250105))
    n = _check_killed_file(out, child, ref)
    cp = checkpoint_of(out)
    assert 0 < cp.strain < STRAIN and cp.n_rheology <= n["rheology"]
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert f"run finished: strain {STRAIN:.4f}" in capsys.readouterr().out
    _assert_matches_reference(out, ref)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sigint_sigterm_stop_cleanly_with_checkpoint_then_resume(scene, tmp_path, sig, capsys):
    toml, ref = scene
    out = tmp_path / "stopped.h5"
    child = Child(["run", str(toml), "--out", str(out), "--quiet"], tmp_path / "child.log")
    child.wait_for("checkpoint", 2)
    # a second writer on the live file is refused with a clear message, and changes nothing
    capsys.readouterr()
    assert main(["run", "--resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{out} is already being written by process {child.proc.pid}" in err and "Traceback" not in err
    assert main(["run", str(toml), "--out", str(out), "--overwrite", "--quiet"]) == 2
    assert "is already being written by process" in capsys.readouterr().err
    child.proc.send_signal(sig)
    assert child.finish() == 130
    text = "\n".join(child.lines())
    assert "run interrupted (checkpoint written; continue with --resume)" in text
    assert "Traceback" not in text
    with h5py.File(out, "r") as f:
        assert f.attrs["closed_cleanly"] == 1
        n = committed(f)
    assert not (out.parent / (out.name + ".lock")).exists()
    cp = checkpoint_of(out)
    # the stop checkpoint is the exit state: every committed sample precedes it
    assert cp.n_rheology == n["rheology"] and cp.n_frames == n["frames"] and 0 < cp.strain < STRAIN
    last = [ln for ln in child.lines() if ln.startswith("checkpoint")][-1]
    assert float(last.split()[2]) == cp.strain
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    _assert_matches_reference(out, ref)


def test_resume_continues_to_a_larger_strain_and_is_a_no_op_when_complete(scene, tmp_path, capsys):
    toml, ref = scene
    short = tmp_path / "short.h5"
    assert main(["run", str(toml), "--out", str(short), "--strain", "0.06", "--quiet"]) == 0
    before = short.read_bytes()
    assert main(["run", "--resume", str(short), "--strain", "0.06", "--quiet"]) == 0
    assert "nothing to do" in capsys.readouterr().out
    assert short.read_bytes() == before  # not even reopened
    # with the config file given again (it must agree with the stored one; only the end strain differs)
    assert main(["run", str(toml), "--resume", str(short), "--quiet"]) == 0
    got, want = run_datasets(short), run_datasets(ref)
    # the on-the-fly analysis of the short run was replaced by one over all frames
    assert_identical(got, want, "0.06 + resume vs straight")


def test_checkpoint_holds_the_complete_dynamical_state(scene, tmp_path):
    """Restoring the stored checkpoint into a freshly built simulation reproduces the engine's
    own state snapshot exactly, and every attribute the step reads."""
    from shearnet.config import build_simulation, default_config, merge
    from shearnet.io.hdf5 import open_run

    toml, ref = scene
    with open_run(ref) as rd:
        cfg = merge(default_config(), rd.config)
        cp = rd.checkpoint()
    names = set(cp.arrays)
    for need in ("positions", "radius", "box", "velocity_guess", "pairs_xt", "pairs_xt_old", "pairs_state",
                 "pairs_fn", "pairs_active", "pairs_i", "pairs_j"):
        assert need in names, need
    for need in ("strain", "time", "offset", "dt", "rate", "steps", "max_slip", "dt_sum", "dt_count"):
        assert need in cp.scalars, need
    n = round(STRAIN / 0.01) + 1
    assert cp.scalars["strain"] == cp.strain == STRAIN and cp.n_rheology == n and cp.n_frames == n
    a = cp.arrays
    sim = build_simulation(cfg, initial=(a["positions"], a["radius"], a["box"], cp.scalars["offset"]))
    sim.restore_state(cp.arrays, cp.scalars)
    arrays, scalars = sim.checkpoint_state()
    assert scalars == cp.scalars
    assert sorted(arrays) == sorted(cp.arrays)
    for k, v in arrays.items():
        assert v.dtype == cp.arrays[k].dtype and v.tobytes() == cp.arrays[k].tobytes(), k
    st = sim.state
    assert (st.strain, st.time, st.offset, st.dt, sim.steps) == (
        cp.scalars["strain"], cp.scalars["time"], cp.scalars["offset"], cp.scalars["dt"], cp.scalars["steps"])


def test_lfdem_run_is_resumable(tmp_path, capsys):
    """A run started with `shearnet lfdem` continues with `run --resume`, bit-identically,
    even after the LF_DEM configuration file has gone (the state comes from the checkpoint)."""
    from shearnet.io.lfdem.config import Configuration, write_dat
    from shearnet.packing import random_packing

    pk = random_packing(60, 0.55, 5)
    conf = tmp_path / "D3N60VF0.55.dat"
    write_dat(Configuration(pk.positions, pk.radii, pk.box), conf)
    body = ("lubrication_model = tangential;\nfriction_model = 2;\nkn = 50000h;\nkt = 25000h;\n"
            "time_interval_output_data = 0.01h;\ntime_interval_output_config = 0.01h;\n")
    (tmp_path / "full.txt").write_text(body + "time_end = 0.1h;\n")
    (tmp_path / "half.txt").write_text(body + "time_end = 0.05h;\n")
    full, part = tmp_path / "full.h5", tmp_path / "part.h5"
    for par, out in (("full.txt", full), ("half.txt", part)):
        assert main(["lfdem", "-r", "0.1cl", str(conf), str(tmp_path / par), "--out", str(out), "--quiet"]) == 0
    assert checkpoint_of(part).strain == 0.05
    conf.unlink()
    assert main(["run", "--resume", str(part), "--strain", "0.1", "--quiet"]) == 0
    assert "run finished: strain 0.1000" in capsys.readouterr().out
    assert_identical(run_datasets(part), run_datasets(full), "lfdem 0.05 + resume vs lfdem 0.1")
    assert_same_checkpoint(checkpoint_of(part), checkpoint_of(full))


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
def test_repeated_sigkill_also_during_resume(tmp_path, seed):
    """Longer scene (0.3 strain), several kills per run: the first run and each resume are
    killed at random moments until one resume finishes; the result is bit-identical."""
    toml = write_scene(tmp_path / "scene.toml", strain=0.3, seed=4, flush=0.1)
    ref = tmp_path / "ref.h5"
    assert main(["run", str(toml), "--out", str(ref), "--quiet"]) == 0
    rng = random.Random(1000 + seed)
    out = tmp_path / "killed.h5"
    child = _kill_at_random(toml, out, tmp_path / "c0.log", rng)
    _check_killed_file(out, child, ref)
    for k in range(1, 4):
        child = Child(["run", "--resume", str(out), "--quiet"], tmp_path / f"c{k}.log")
        child.wait_for("checkpoint")
        time.sleep(rng.uniform(0.0, 0.8))
        child.proc.send_signal(signal.SIGKILL)
        rc = child.finish()
        if rc == 0:
            break
        assert rc == -signal.SIGKILL
        _check_killed_file(out, child, ref)
    if rc != 0:
        assert main(["run", "--resume", str(out), "--quiet"]) == 0
    _assert_matches_reference(out, ref)
