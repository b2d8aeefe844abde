"""The HDF5 run file: round trip, refusal rules, locking, crash safety, checkpoints, resume."""
from __future__ import annotations

import json
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shearnet.errors import InputFileError, OutputError, ShearnetError
from shearnet.io.hdf5 import FORMAT_VERSION, RHEOLOGY_SCALARS, RunReader, RunWriter, open_run
from shearnet.io.sample import FrameSample, RheologySample

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import crash_child as cc  # noqa: E402

CHILD = str(HERE / "crash_child.py")


def make_writer(path, **kw) -> RunWriter:
    return RunWriter(path, **{**cc.writer_kwargs(), "flush_interval": None, **kw})


def write_rows(w: RunWriter, i0: int, i1: int, j0: int) -> int:
    """Rheology rows i0..i1-1 and one frame per second row (as the child does)."""
    j = j0
    for i in range(i0, i1):
        w.append_rheology(cc.rheology_row(i))
        if (i + 1) % 2 == 0:
            w.append_frame(cc.frame_row(j))
            j += 1
    return j


def spawn(*args) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, CHILD, *map(str, args)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline().strip()
    assert line == "ready", (line, p.stderr.read() if p.poll() is not None else "")
    return p


def kill(p: subprocess.Popen) -> list[str]:
    p.send_signal(signal.SIGKILL)
    out = p.stdout.read()
    p.wait()
    assert p.returncode == -signal.SIGKILL
    return out.splitlines()


def dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


# --------------------------------------------------------------------------- round trip
def test_round_trip_every_dataset(tmp_path):
    path = tmp_path / "run.h5"
    cfg = cc.CONFIG
    with make_writer(path) as w:
        j = write_rows(w, 0, 7, 0)
        w.flush()
        j = write_rows(w, 7, 12, j)  # left in the buffer: close() must flush it
    assert not (tmp_path / "run.h5.lock").exists()

    with open_run(path) as r:
        assert r.n_rheology == 12 and r.n_frames == j == 6 and len(r) == 6
        a = r.attrs
        assert a["format"] == "shearnet-run" and a["format_version"] == FORMAT_VERSION
        assert a["shearnet_version"] and a["force_unit"] == "cl"
        assert a["rate_in_force_units"] == 0.1 and a["phi"] == 0.5 and a["N"] == cc.N
        assert np.array_equal(a["box"], [9.0, 9.0, 9.0])
        assert r.config == cfg and json.loads(a["config"]) == cfg
        assert r.stress_groups == cc.GROUPS and not r.interrupted
        assert np.array_equal(r.radius, cc.writer_kwargs()["radius"])
        assert np.array_equal(r.particles()["radius"], r.radius)

        rh = r.rheology()
        expected_names = {n for n, _ in RHEOLOGY_SCALARS} | {"stress"} | {
            f"stress_{g}" for g in cc.GROUPS}
        assert set(rh) == expected_names
        for i in range(12):
            exp = cc.rheology_row(i)
            for name, dt in RHEOLOGY_SCALARS:
                np.testing.assert_equal(rh[name][i], getattr(exp, name), err_msg=name)  # NaN (no kn given) equals NaN
                assert rh[name].dtype == np.dtype(dt)
            assert np.array_equal(rh["stress"][i], exp.stress)
            for g in cc.GROUPS:
                assert np.array_equal(rh[f"stress_{g}"][i], exp.group_stress[g])
        assert np.array_equal(r.rheology("viscosity"), rh["viscosity"])

        offsets = r.offsets
        assert offsets[0] == 0 and offsets[-1] == r.n_contacts
        assert np.array_equal(np.diff(offsets), [cc.n_contacts(k) for k in range(6)])
        positions = r.frames("positions")
        assert positions.shape == (6, cc.N, 3)
        for k in range(6):
            exp, got = cc.frame_row(k), r.frame(k)
            for name in ("strain", "time", "shear_rate", "le_offset"):
                assert getattr(got, name) == getattr(exp, name)
                assert r.frames(name)[k] == getattr(exp, name)
            assert np.array_equal(got.positions, exp.positions)
            assert np.array_equal(positions[k], exp.positions)
            assert set(got.particle_stress) == set(exp.particle_stress)
            for g, v in exp.particle_stress.items():
                assert np.array_equal(got.particle_stress[g], v), g
            assert got.pairs.dtype == np.int32 and got.state.dtype == np.int8
            assert np.array_equal(got.pairs, exp.pairs)
            assert np.array_equal(got.state, exp.state)
            assert np.array_equal(got.normal_force, exp.normal_force)
        assert r.frame(0).n_contacts == 0  # frames without contacts are fine
        assert np.array_equal(r.frame(-1).positions, cc.frame_row(5).positions)
        with pytest.raises(IndexError):
            r.frame(6)
        assert r.checkpoint() is None

    # the file is an ordinary HDF5 file with the documented names
    with h5py.File(path, "r") as f:
        for name in ("rheology/strain", "rheology/viscosity", "rheology/stress",
                     "rheology/shear_rate", "frames/strain", "frames/positions",
                     "particles/radius", "frames/particle_stress",
                     "frames/particle_stress_hydro", "frames/particle_stress_contact",
                     "frames/contacts/pairs", "frames/contacts/state",
                     "frames/contacts/offsets", "frames/contacts/normal_force"):
            assert name in f, name
        assert f["rheology/stress"].shape == (12, 6)
        assert f["frames/contacts/offsets"].shape == (7,)
        assert f.libver[0] == "earliest"  # classic format: readable after a crash


def test_group_rules_and_shape_checks(tmp_path):
    with make_writer(tmp_path / "a.h5") as w:
        with pytest.raises(OutputError, match="cohesion"):
            w.append_rheology(RheologySample(0, 0, 1, 1, np.zeros(6), {"cohesion": np.ones(6)}))
        bad = cc.frame_row(3)
        bad.positions = bad.positions[:-1]
        with pytest.raises(OutputError, match="positions have shape"):
            w.append_frame(bad)
        bad = cc.frame_row(3)
        bad.state = bad.state[:-1]
        with pytest.raises(OutputError, match="disagree in length"):
            w.append_frame(bad)
        # groups absent from a sample are stored as zeros
        w.append_rheology(RheologySample(0, 0, 1, 2.0, np.ones(6), {"hydro": np.full(6, 3.0)}))
        f = cc.frame_row(1)
        f.particle_stress = {"total": f.particle_stress["total"]}
        w.append_frame(f)
    with open_run(tmp_path / "a.h5") as r:
        rh = r.rheology()
        assert np.array_equal(rh["stress_hydro"][0], np.full(6, 3.0))
        assert not rh["stress_contact"].any()
        assert rh["min_gap"][0] != rh["min_gap"][0]  # NaN default
        fr = r.frame(0)
        assert not fr.particle_stress["contact"].any()


def test_without_particle_stress(tmp_path):
    path = tmp_path / "a.h5"
    with make_writer(path, particle_stress=False) as w:
        f = cc.frame_row(1)
        with pytest.raises(OutputError, match="particle_stress=False"):
            w.append_frame(f)
        f.particle_stress = {}
        w.append_frame(f)
        w.write_checkpoint(0.0, {}, {})
        assert w.file["frames/positions"].shape == (1, cc.N, 3)  # public handle
    with h5py.File(path, "r") as h:
        assert not any(k.startswith("particle_stress") for k in h["frames"])
    with make_writer(path, resume=True) as w:  # the file decides
        w.append_frame(f)
    with open_run(path) as r:
        assert r.n_frames == 2 and r.frame(1).particle_stress == {}
        assert np.array_equal(r.frame(1).pairs, cc.frame_row(1).pairs)


def test_writer_copies_the_callers_arrays(tmp_path):
    with make_writer(tmp_path / "a.h5") as w:
        f = cc.frame_row(2)
        pos = f.positions
        w.append_frame(f)
        pos[:] = -1.0  # the engine reuses its buffers
    with open_run(tmp_path / "a.h5") as r:
        assert np.array_equal(r.frame(0).positions, cc.frame_row(2).positions)


def committed_on_disk(path) -> int:
    """n_committed of /rheology as another process sees it on disk (locking off)."""
    code = ("import h5py,sys; f=h5py.File(sys.argv[1],'r',locking=False); "
            "print(f['rheology'].attrs['n_committed'])")
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                         text=True, check=True)
    return int(out.stdout)


def test_automatic_flush_interval(tmp_path):
    path = tmp_path / "a.h5"
    w = make_writer(path, flush_interval=0.0)
    w.append_rheology(cc.rheology_row(0))
    assert committed_on_disk(path) == 1  # on disk without an explicit flush
    w.close()
    w = make_writer(path, overwrite=True, flush_interval=3600.0)
    w.append_rheology(cc.rheology_row(0))
    assert committed_on_disk(path) == 0
    w.flush()
    assert committed_on_disk(path) == 1
    w.close()


@pytest.mark.parametrize("compression", ["gzip"])
def test_compression_round_trip(tmp_path, compression):
    path = tmp_path / "c.h5"
    with make_writer(path, compression=compression) as w:
        write_rows(w, 0, 6, 0)
    with h5py.File(path, "r") as f:
        assert f["frames/positions"].compression == compression
        assert f["frames/contacts/pairs"].compression is None  # rewritten chunks: never
    with open_run(path) as r:
        assert np.array_equal(r.frame(2).particle_stress["hydro"],
                              cc.frame_row(2).particle_stress["hydro"])
    with pytest.raises(OutputError, match="compression"):
        make_writer(tmp_path / "d.h5", compression="lzf")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ops=st.lists(st.one_of(st.just("r"), st.integers(0, 9000), st.just("flush")),
                    max_size=25))
def test_random_append_and_flush_sequences(ops):
    """Any interleaving of appends and flushes reads back exactly (contacts across chunks)."""
    rng = np.random.default_rng(len(ops))
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "p.h5"
        frames, rows = [], 0
        with make_writer(path) as w:
            for op in ops:
                if op == "r":
                    w.append_rheology(cc.rheology_row(rows))
                    rows += 1
                elif op == "flush":
                    w.flush()
                else:
                    f = cc.frame_row(len(frames))
                    f.pairs = rng.integers(0, 99, (op, 2)).astype(np.int32)
                    f.state = rng.integers(1, 4, op).astype(np.int8)
                    f.normal_force = rng.random(op)
                    frames.append(f)
                    w.append_frame(f)
        with open_run(path) as r:
            assert r.n_rheology == rows and r.n_frames == len(frames)
            assert r.n_contacts == sum(f.n_contacts for f in frames)
            assert np.array_equal(r.rheology("strain"), 0.01 * np.arange(rows))
            for k, f in enumerate(frames):
                pairs, state, fn = r.contacts(k)
                assert np.array_equal(pairs, f.pairs) and np.array_equal(state, f.state)
                assert np.array_equal(fn, f.normal_force)


# --------------------------------------------------------------------------- refusal
def test_existing_file_is_refused_unless_overwrite(tmp_path):
    path = tmp_path / "run.h5"
    path.write_text("precious")
    with pytest.raises(OutputError, match="--overwrite") as ei:
        make_writer(path)
    assert isinstance(ei.value, ShearnetError) and ei.value.exit_code == 2
    assert path.read_text() == "precious"  # nothing written
    assert not (tmp_path / "run.h5.lock").exists()
    with make_writer(path, overwrite=True) as w:
        w.append_rheology(cc.rheology_row(0))
    with open_run(path) as r:
        assert r.n_rheology == 1
    with pytest.raises(OutputError, match="JSON"):  # refused before the old file is touched
        make_writer(path, overwrite=True, config={"x": object()})
    with open_run(path) as r:
        assert r.n_rheology == 1
    with pytest.raises(OutputError, match="exclude"):
        make_writer(path, overwrite=True, resume=True)
    with pytest.raises(OutputError, match="does not exist"):
        make_writer(tmp_path / "nope" / "run.h5")


def test_second_writer_in_same_process_refused(tmp_path):
    path = tmp_path / "run.h5"
    with make_writer(path):
        lock = (tmp_path / "run.h5.lock").read_text().split()
        assert int(lock[0]) == os.getpid() and lock[1] == socket.gethostname()
        with pytest.raises(OutputError, match=rf"already being written by process {os.getpid()}"):
            make_writer(path, overwrite=True)
        with pytest.raises(OutputError, match="already being written"):
            make_writer(path, resume=True)
    assert not (tmp_path / "run.h5.lock").exists()


def test_second_writer_from_another_process_refused(tmp_path):
    path = tmp_path / "run.h5"
    p = spawn("samples", path, "--flush-every", "1000000")
    try:
        with pytest.raises(OutputError, match=rf"already being written by process {p.pid}"):
            make_writer(path, overwrite=True)
        with pytest.raises(InputFileError, match=rf"being written by process {p.pid}.*live=True"):
            open_run(path)
        with open_run(path, live=True) as r:  # the last flushed state
            assert r.n_rheology == 0 and r.interrupted
        # without the lock file, HDF5's own file lock still refuses a second writer
        (tmp_path / "run.h5.lock").unlink()
        with pytest.raises(OutputError, match="HDF5 file lock"):
            make_writer(path, resume=True)
    finally:
        kill(p)


def test_stale_lock_of_dead_process_is_taken_over(tmp_path):
    path = tmp_path / "run.h5"
    lock = tmp_path / "run.h5.lock"
    lock.write_text(f"{dead_pid()} {socket.gethostname()} 1\n")
    with make_writer(path):
        assert int(lock.read_text().split()[0]) == os.getpid()
    assert not lock.exists()
    # a live PID whose start time differs is a reused PID: stale as well
    lock.write_text(f"{os.getppid()} {socket.gethostname()} 1\n")
    with make_writer(path, overwrite=True):
        assert int(lock.read_text().split()[0]) == os.getpid()
    # a lock from another host is never taken over
    lock.write_text(f"{dead_pid()} some-other-host 1\n")
    with pytest.raises(OutputError, match="some-other-host"):
        make_writer(path, overwrite=True)
    lock.unlink()


# --------------------------------------------------------------------------- crash safety
def test_sigkill_leaves_every_flushed_sample_intact(tmp_path):
    rng = random.Random(20261214)
    outcomes = []
    for k in range(4):
        path = tmp_path / f"kill{k}.h5"
        p = spawn("samples", path, "--flush-every", 3)
        time.sleep(rng.uniform(0.02, 0.35))
        lines = kill(p)
        flushed = [tuple(map(int, ln.split()[1:])) for ln in lines if ln.startswith("flushed")]
        # plain h5py, no repair step: the file opens and every committed row is right
        res = cc.check_samples_file(path)
        last = flushed[-1] if flushed else (0, 0, 0)
        assert (res["T"], res["F"], res["M"]) >= last  # nothing reported flushed is lost
        assert res["T"] >= last[0] and res["F"] >= last[1] and res["M"] >= last[2]
        with open_run(path) as r:
            assert r.interrupted
            assert len(r.rheology("strain")) == len(r.rheology("viscosity")) == res["T"]
            assert len(r.frames("positions")) == len(r.offsets) - 1 == res["F"]
            assert r.offsets[-1] == r.n_contacts == res["M"]
        outcomes.append(res["T"])
    assert max(outcomes) > 0


def test_sigkill_during_checkpoint_writes_keeps_a_complete_checkpoint(tmp_path):
    rng = random.Random(5)
    size = 20000
    seen = []
    for k in range(4):
        path = tmp_path / f"cp{k}.h5"
        p = spawn("checkpoint", path, "--size", size)
        time.sleep(rng.uniform(0.05, 0.4))
        lines = kill(p)
        done = [int(ln.split()[1]) for ln in lines if ln.startswith("checkpoint")]
        seq = cc.check_checkpoint_file(path, size)  # exact content of the chosen one
        assert seq >= (done[-1] if done else 0)
        assert seq <= (done[-1] if done else 0) + 1  # at most the one in flight, complete
        with h5py.File(path, "r") as f:  # plain h5py: the rule is simple to apply
            slots = [f["checkpoint"][s] for s in ("a", "b")]
            best = max((int(g.attrs["seq"]) for g in slots if g.attrs["complete"]), default=0)
            assert best == seq
        seen.append(seq)
    assert max(seen) >= 2  # the kills hit after a few replacements


# --------------------------------------------------------------------------- checkpoint & resume
def test_checkpoint_round_trip_and_replacement(tmp_path):
    path = tmp_path / "run.h5"
    arrays = {"positions": np.random.default_rng(1).random((cc.N, 3)),
              "spring": np.arange(12, dtype=np.float32).reshape(4, 3),
              "contact_state": np.array([1, 2, 3], np.int8), "empty": np.zeros((0, 3))}
    rng = np.random.default_rng(42)
    scalars = {"dt": 1 / 3, "stage": 1, "nan": float("nan"), "flag": True, "name": "pc",
               "rng": rng.bit_generator.state, "counters": [1, 2], "np": np.float64(0.1)}
    with make_writer(path) as w:
        write_rows(w, 0, 4, 0)
        w.write_checkpoint(0.04, arrays, scalars)
        write_rows(w, 4, 6, 2)
        w.write_checkpoint(0.06, {"positions": arrays["positions"] + 1}, {"stage": 2})
        with pytest.raises(OutputError, match="invalid checkpoint array name"):
            w.write_checkpoint(0.1, {"a/b": np.zeros(1)}, {})
        with pytest.raises(OutputError, match="invalid checkpoint array name"):
            w.write_checkpoint(0.1, {"_manifest": np.zeros(1)}, {})
        with pytest.raises(OutputError, match="plain values"):
            w.write_checkpoint(0.1, {}, {"x": np.zeros(2)})
    with open_run(path) as r:
        cp = r.checkpoint()
        assert cp.strain == 0.06 and cp.scalars == {"stage": 2}
        assert (cp.n_rheology, cp.n_frames) == (6, 3)
        assert cp.n_contacts == sum(cc.n_contacts(j) for j in range(3))
        assert np.array_equal(cp.arrays["positions"], arrays["positions"] + 1)
    with h5py.File(path, "r") as f:
        assert sorted(f["checkpoint"]) == ["a", "b"]
        assert f["checkpoint/b"].attrs["seq"] == 2 and f["checkpoint/b"].attrs["complete"] == 1
        assert f["checkpoint/a"].attrs["seq"] == 1  # the previous one, kept as a fallback

    with make_writer(path, overwrite=True) as w:
        w.write_checkpoint(0.5, arrays, scalars)
        w.write_checkpoint(0.6, {"positions": np.zeros((2, 2), np.int16)}, {})  # in b
        shrunk = {**arrays, "spring": arrays["spring"][:1], "zero_d": np.array(2.5)}
        w.write_checkpoint(0.7, shrunk, scalars)  # back in a: shrinks, adds a name
    with open_run(path) as r:
        cp = r.checkpoint()
    assert cp.strain == 0.7 and cp.arrays["zero_d"].shape == () and cp.arrays["zero_d"] == 2.5
    arrays = shrunk
    for k, v in arrays.items():
        assert cp.arrays[k].dtype == v.dtype and np.array_equal(cp.arrays[k], v)
    back = cp.scalars
    assert back["dt"] == 1 / 3 and back["nan"] != back["nan"] and back["np"] == 0.1
    assert back["rng"] == rng.bit_generator.state  # 128-bit integers survive
    g = np.random.default_rng()
    g.bit_generator.state = back["rng"]
    assert g.random() == rng.random()


def test_reader_prefers_complete_newest_checkpoint(tmp_path):
    """The states a kill can leave between the steps of a checkpoint write."""
    path = tmp_path / "run.h5"
    with make_writer(path) as w:
        w.write_checkpoint(1.0, {"x": np.ones(3)}, {"s": 1})  # slot a, seq 1
        w.write_checkpoint(2.0, {"x": np.full(3, 2.0)}, {"s": 2})  # slot b, seq 2
    with open_run(path) as r:
        assert r.checkpoint().strain == 2.0
    with h5py.File(path, "r+") as f:  # killed while rewriting slot a (marked incomplete)
        f["checkpoint/a"].attrs.modify("complete", 0)
        f["checkpoint/a"].attrs.modify("seq", 3)
    with open_run(path) as r:
        assert r.checkpoint().strain == 2.0
    with h5py.File(path, "r+") as f:  # an unreadable slot is skipped, not fatal
        del f["checkpoint/b"].attrs["seq"]
    with open_run(path) as r:
        assert r.checkpoint() is None
    with pytest.raises(OutputError, match="no complete checkpoint"):
        make_writer(path, resume=True)


def test_resume_truncates_samples_after_the_checkpoint(tmp_path):
    path = tmp_path / "run.h5"
    with make_writer(path) as w:
        j = write_rows(w, 0, 10, 0)
        w.write_checkpoint(0.09, {"x": np.zeros(2)}, {"i": 10, "j": j})
        write_rows(w, 10, 17, j)  # written after the checkpoint: must disappear
    with open_run(path) as r:
        assert r.n_rheology == 17
    with make_writer(path, resume=True) as w:
        cp = w.checkpoint
        assert cp.scalars == {"i": 10, "j": 5} and w.n_rheology == 10 and w.n_frames == 5
        write_rows(w, cp.scalars["i"], 20, cp.scalars["j"])
    with open_run(path) as r:
        assert r.n_rheology == 20 and r.n_frames == 10 and r.attrs["resume_count"] == 1
        assert np.array_equal(r.rheology("strain"), 0.01 * np.arange(20))  # no duplicates
        assert np.array_equal(np.diff(r.offsets), [cc.n_contacts(k) for k in range(10)])
        for k in range(10):
            assert np.array_equal(r.frame(k).pairs, cc.frame_row(k).pairs)
        with h5py.File(path, "r") as f:
            assert all(ds.shape[0] == 20 for ds in f["rheology"].values())


def test_sigkill_then_resume_gives_the_uninterrupted_result(tmp_path):
    path = tmp_path / "run.h5"
    p = spawn("samples", path, "--flush-every", 2, "--checkpoint-every", 8)
    seen = []
    while len(seen) < 200:  # kill after checkpoint 3 and two more flushes, mid-run
        seen.append(p.stdout.readline())
        if any(ln.startswith("checkpoint 3 ") for ln in seen) and seen[-1].startswith(
                "flushed") and seen[-2].startswith("flushed"):
            break
    kill(p)
    with open_run(path) as r:  # samples beyond the checkpoint exist: truncation matters
        assert r.n_rheology > r.checkpoint().n_rheology > 0
    assert (tmp_path / "run.h5.lock").exists()  # stale lock left behind, taken over below
    args = ["--flush-every", "2", "--checkpoint-every", "8", "--until", "60"]
    q = subprocess.run([sys.executable, CHILD, "samples", str(path), "--resume", *args],
                       capture_output=True, text=True)
    assert q.returncode == 0, q.stderr
    ref = tmp_path / "ref.h5"
    subprocess.run([sys.executable, CHILD, "samples", str(ref), *args], check=True,
                   capture_output=True)
    with open_run(path) as a, open_run(ref) as b:
        assert a.n_rheology == b.n_rheology == 60 and not a.interrupted
        for k, v in b.rheology().items():
            assert np.array_equal(a.rheology(k), v, equal_nan=True), k
        for name in ("strain", "positions", "particle_stress", "particle_stress_contact"):
            assert np.array_equal(a.frames(name), b.frames(name))
        assert np.array_equal(a.offsets, b.offsets)
        for k in range(a.n_frames):
            assert np.array_equal(a.contacts(k)[0], b.contacts(k)[0])
    assert cc.check_samples_file(path)["raw_agree"]


def test_resume_refusals(tmp_path):
    path = tmp_path / "run.h5"
    with pytest.raises(OutputError, match="does not exist"):
        make_writer(path, resume=True)
    with make_writer(path) as w:
        write_rows(w, 0, 3, 0)
    with pytest.raises(OutputError, match="no complete checkpoint"):
        make_writer(path, resume=True)
    with make_writer(path, overwrite=True) as w:
        w.write_checkpoint(0.0, {}, {})
    other = {"system": {"N": cc.N, "phi": 0.5, "seed": 8}, "run": {"strain": 5.0}}
    with pytest.raises(OutputError, match=r"differs in 'run\.strain'"):
        make_writer(path, resume=True, config=other)
    with pytest.raises(OutputError, match=r"differs in 'system\.seed'.*file: 7, now: 8"):
        make_writer(path, resume=True, config=other, must_match=["system.N", "system.seed"])
    ok = {**other, "system": cc.CONFIG["system"]}
    with make_writer(path, resume=True, config=ok, must_match=["system"]) as w:
        assert w.checkpoint.strain == 0.0
    with pytest.raises(OutputError, match="'phi'"):
        make_writer(path, resume=True, phi=0.55)
    with pytest.raises(OutputError, match="'N'"):
        make_writer(path, resume=True, radius=np.ones(cc.N + 1))
    with pytest.raises(OutputError, match="radii differ"):
        make_writer(path, resume=True, radius=np.ones(cc.N))
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(OutputError, match="format version 2.*Upgrade"):
        make_writer(path, resume=True)
    assert not (tmp_path / "run.h5.lock").exists()  # refusals release the lock


# --------------------------------------------------------------------------- reader errors
def test_reader_errors(tmp_path):
    with pytest.raises(InputFileError, match="does not exist"):
        open_run(tmp_path / "missing.h5")
    with pytest.raises(InputFileError, match="not a file"):
        RunReader(tmp_path)
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(InputFileError, match="not an HDF5 file"):
        open_run(tmp_path / "text.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = 1
    with pytest.raises(InputFileError, match="not a shearnet run file"):
        open_run(tmp_path / "other.h5")
    path = tmp_path / "run.h5"
    with make_writer(path) as w:
        write_rows(w, 0, 2, 0)
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = 7
        f.attrs["shearnet_version"] = "9.0"
    with pytest.raises(InputFileError, match=r"format version 7 by shearnet 9\.0.*up to version 1"):
        open_run(path)
