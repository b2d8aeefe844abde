"""Checkpoints and resume (issue 5, item 1): SIGKILL at a random moment, SIGINT/SIGTERM,
resume bit-identical to an uninterrupted run; the checkpoint holds the complete state."""
from __future__ import annotations

import random
import signal
import time

import h5py
import pytest

from shearnet.cli import main

from .helpers import (STRAIN, Child, assert_identical, assert_same_checkpoint, checkpoint_of, committed,
                      run_datasets, write_scene)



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
    for need in ("positions", "radius", "box", "velocity_guess", "velocity_history0", "velocity_history1",
                 "pairs_xt", "pairs_xt_old", "pairs_state", "pairs_fn", "pairs_active", "pairs_i", "pairs_j"):
        assert need in names, need
    for need in ("strain", "time", "offset", "dt", "rate", "steps", "max_slip", "dt_sum", "dt_count",
                 "guess_same_phase"):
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


# ------------------------------------------------------------------ resume always works (issue 16, item 2)
def test_killed_right_after_the_file_appeared_resumes_bit_identical(scene, tmp_path, capsys):
    """The run file holds the starting state as its first checkpoint from the instant it
    exists: a run dead before its first step (or first flush) still resumes, to the same bits."""
    toml, ref = scene
    out = tmp_path / "early.h5"
    child = Child(["run", str(toml), "--out", str(out), "--quiet"], tmp_path / "child.log",
                  env={"SHEARNET_TEST_EXIT_AFTER_OPEN": "1"})
    assert child.finish() == 137
    assert not any(ln.startswith("flushed") for ln in child.lines())
    with h5py.File(out, "r") as f:  # plain h5py
        assert f.attrs["closed_cleanly"] == 0 and committed(f)["rheology"] == 0
    cp = checkpoint_of(out)
    assert cp.strain == 0.0 and cp.scalars["steps"] == 0 and (cp.n_rheology, cp.n_frames) == (0, 0)
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert f"run finished: strain {STRAIN:.4f}" in capsys.readouterr().out
    _assert_matches_reference(out, ref)


def test_sigkill_in_the_first_moments_then_resume_is_bit_identical(scene, tmp_path):
    """A kill at a random moment of the first 0.3 s after the file exists (before, the run was
    then "holding no complete checkpoint")."""
    toml, ref = scene
    out = tmp_path / "first.h5"
    child = Child(["run", str(toml), "--out", str(out), "--quiet"], tmp_path / "child.log")
    child.wait_for("opened")
    time.sleep(random.Random(16).uniform(0.0, 0.3))
    child.proc.send_signal(signal.SIGKILL)
    assert child.finish() == -signal.SIGKILL
    assert checkpoint_of(out) is not None
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    _assert_matches_reference(out, ref)


def test_wall_clock_checkpoints_between_output_instants_resume_bit_identical(scene, tmp_path):
    """``[run] checkpoint_wall``: checkpoints on the wall clock beside the strain clock, taken
    between steps; they leave the run unchanged, and a resume from one that falls between two
    output instants is bit-identical to the uninterrupted run."""
    toml, ref = scene
    wall = tmp_path / "wall.toml"
    # strain checkpoints off (interval beyond the end strain): every checkpoint but the first
    # and the last comes from the wall clock, one after nearly every step
    wall.write_text(toml.read_text().replace("checkpoint_interval = 0.02",
                                             'checkpoint_interval = 1.0\ncheckpoint_wall = "1ms"'))
    straight = tmp_path / "straight.h5"
    assert main(["run", str(wall), "--out", str(straight), "--quiet"]) == 0
    with h5py.File(straight, "r") as f:
        seqs = [int(f[f"checkpoint/{s}"].attrs["seq"]) for s in "ab"]
    assert max(seqs) > 20  # the initial one, the final one and the wall-clock ones
    assert_identical(run_datasets(straight), run_datasets(ref), "wall-clock checkpoints vs none")
    out = tmp_path / "walled.h5"
    child = Child(["run", str(wall), "--out", str(out), "--quiet"], tmp_path / "child.log",
                  env={"SHEARNET_TEST_EXIT_AT_OFFGRID_CHECKPOINT": "0.01"})
    assert child.finish() == 137
    cp = checkpoint_of(out)
    assert 0 < cp.strain < STRAIN and abs(cp.strain / 0.01 - round(cp.strain / 0.01)) > 1e-6
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert_identical(run_datasets(out), run_datasets(ref), "resumed from a wall-clock checkpoint")


def test_resume_may_change_safe_settings_and_records_them(scene, tmp_path, capsys):
    """kn, kt, max_overlap, disp_max and the output clocks may change at a resume (issue 14,
    item 1): the change is recorded in ``resume_changes`` and the stored configuration; the
    new kn is the one the continued run uses; a physics key is still refused."""
    import json

    from shearnet.io.hdf5 import open_run

    toml, ref = scene
    part = tmp_path / "part.h5"
    assert main(["run", str(toml), "--out", str(part), "--strain", "0.06", "--quiet"]) == 0
    stiffer = tmp_path / "stiffer.toml"
    stiffer.write_text(toml.read_text().replace('kn = "50000h"', 'kn = "150000h"'))
    assert main(["run", str(stiffer), "--resume", str(part), "--strain", "0.09", "--quiet"]) == 0
    with open_run(part) as rd, open_run(ref) as rf:
        assert rd.config["contact"]["kn"] == "150000h"
        eta, ref_eta = rd.rheology("viscosity"), rf.rheology("viscosity")[:10]
    # up to the checkpoint the same run; after it the stiffer springs act
    assert eta[:7].tobytes() == ref_eta[:7].tobytes() and (eta[7:] != ref_eta[7:]).all()
    sparse = tmp_path / "sparse.toml"
    sparse.write_text(stiffer.read_text().replace("sample_interval = 0.01", "sample_interval = 0.02"))
    assert main(["run", str(sparse), "--resume", str(part), "--quiet"]) == 0
    with open_run(part) as rd:
        log = json.loads(rd.attrs["resume_changes"])
        strain = rd.rheology("strain")
    assert log == [{"resume": 1, "strain": 0.06, "changed": {"contact.kn": ["50000h", "150000h"]}},
                   {"resume": 2, "strain": 0.09, "changed": {"run.sample_interval": [0.01, 0.02]}}]
    # samples every 0.01 up to the second checkpoint, every 0.02 after it
    assert strain == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10, 0.12],
                                   abs=1e-12)
    # a physics key may not change
    hotter = tmp_path / "hotter.toml"
    hotter.write_text(toml.read_text().replace("phi = 0.56", "phi = 0.55"))
    capsys.readouterr()
    assert main(["run", str(hotter), "--resume", str(part), "--strain", "0.2", "--quiet"]) == 2
    assert "differs in 'system.phi'" in capsys.readouterr().err


def test_no_progress_bar_before_nothing_to_do_or_a_refused_resume(scene, tmp_path, capsys):
    """The progress bar appears at the first step: none for a resume that has nothing to do or
    is refused (it used to print ``strain 0.000/0.200 0 steps/s`` first)."""
    toml, ref = scene
    done = tmp_path / "done.h5"
    done.write_bytes(ref.read_bytes())
    capsys.readouterr()
    assert main(["run", "--resume", str(done)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("run already complete at strain 0.12") and "steps/s" not in out
    other = tmp_path / "other.toml"
    other.write_text(toml.read_text().replace("phi = 0.56", "phi = 0.5"))
    assert main(["run", str(other), "--resume", str(done), "--strain", "0.2"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and "differs in 'system.phi'" in cap.err
    assert main(["run", "--resume", str(done), "--strain", "0.13"]) == 0
    assert "strain 0.130/0.130" in capsys.readouterr().out  # a run that steps still shows it
