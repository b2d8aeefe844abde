"""A failed write of the run file is a fault the run survives (issue 16, item 2): a full disk,
a file-size limit, lost permissions, an I/O error, the file removed under the run. Each gives
one message naming the file, the strain and what the file still holds, exit status 74, the
lock released, and a file that ``--resume`` continues, once the cause is gone, to the same bits
as a run that never failed. (Before: a full 600 kB tmpfs gave 3–36 h5py tracebacks, a
segmentation fault (exit 139) and a stale lock file.)"""
from __future__ import annotations

import errno
import os
import re
import subprocess
import uuid
from pathlib import Path

import h5py
import pytest

from shearnet.cli import main

from .helpers import STRAIN, Child, assert_identical, assert_same_checkpoint, checkpoint_of, run_datasets

#: the file is ~90 kB once created (with its first checkpoint) and ~1.2 MB at the end: a
#: limit of 800 kB is reached in the middle of the run (the checkpoint grew with the engine state)
LIMIT = 800_000
MESSAGE = re.compile(r"^shearnet: error: cannot write the run file (?P<path>\S+) at strain (?P<strain>[0-9.e-]+): "
                     r"(?P<why>.+?); the file keeps (?P<rows>\d+) samples up to strain [0-9.e-]+, \d+ frames and "
                     r"a checkpoint at strain (?P<cp>[0-9.e-]+); (free some space|fix the cause), then continue "
                     r"with `shearnet run --resume (?P=path)`$")


def _check_stopped(out: Path, err: str, why: str) -> re.Match:
    """One line, no traceback, the lock gone, the file opening with what the message says."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    m = MESSAGE.match(lines[0])
    assert m, lines[0]
    assert m["path"] == str(out) and why in m["why"]
    assert not Path(str(out) + ".lock").exists()
    with h5py.File(out, "r") as f:  # plain h5py
        assert int(f["rheology"].attrs["n_committed"]) == int(m["rows"])
        assert f.attrs["closed_cleanly"] == 0
    cp = checkpoint_of(out)
    assert cp.strain == float(m["cp"]) and cp.strain <= float(m["strain"]) < STRAIN
    return m


def _assert_resumes_to_reference(out: Path, ref: Path) -> None:
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert_identical(run_datasets(out), run_datasets(ref), "resumed after the write error vs never failed")
    assert_same_checkpoint(checkpoint_of(out), checkpoint_of(ref))


def _mount_tmpfs(where: Path, size: int) -> bool:
    where.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", f"shearnet-test-{uuid.uuid4().hex[:8]}",
                        str(where)], capture_output=True)
    return r.returncode == 0


def test_full_disk_on_a_small_tmpfs(scene, tmp_path, capsys):
    """The run's file system fills up (a 400 kB tmpfs, mounted by the test): the run stops with
    the message; once the file system is enlarged, --resume finishes it bit-identically."""
    toml, ref = scene
    mnt = tmp_path / "small"
    if not _mount_tmpfs(mnt, LIMIT):
        pytest.skip("mounting a tmpfs is not permitted here; test_file_size_limit covers a real write error")
    try:
        out = mnt / "run.h5"
        child = Child(["run", str(toml), "--out", str(out), "--quiet"], tmp_path / "child.log")
        assert child.finish() == 74
        m = _check_stopped(out, "\n".join(child.lines()[-1:]), "No space left on device")
        assert "free some space" in child.lines()[-1] and int(m["rows"]) > 0
        subprocess.run(["mount", "-o", "remount,size=20m", str(mnt)], check=True)
        _assert_resumes_to_reference(out, ref)
    finally:
        subprocess.run(["umount", "-l", str(mnt)])


def test_file_size_limit(scene, tmp_path):
    """The same with the file-size limit of the process (RLIMIT_FSIZE, EFBIG): a real kernel
    write error on any machine."""
    toml, ref = scene
    out = tmp_path / "run.h5"
    child = Child(["run", str(toml), "--out", str(out), "--quiet"], tmp_path / "child.log",
                  env={"SHEARNET_TEST_FSIZE": str(LIMIT)})
    assert child.finish() == 74
    lines = [ln for ln in child.lines() if ln.startswith("shearnet")]
    assert "Traceback" not in "\n".join(child.lines())
    _check_stopped(out, lines[-1], os.strerror(errno.EFBIG))
    _assert_resumes_to_reference(out, ref)


@pytest.mark.parametrize("code", [errno.EACCES, errno.EIO], ids=["permission-lost", "io-error"])
def test_injected_write_errors(scene, tmp_path, capsys, monkeypatch, code):
    """Permissions lost (EACCES when the file system refuses the space) and an I/O error
    inside the HDF5 library's own flush (h5py's RuntimeError with the errno in its text),
    injected in the middle of the run."""
    from shearnet.io.hdf5 import commit

    toml, ref = scene
    out = tmp_path / "run.h5"
    calls = {"n": 0}
    if code == errno.EACCES:
        real = commit.os.posix_fallocate

        def failing(fd, offset, length):
            calls["n"] += 1
            if calls["n"] > 40:
                raise PermissionError(code, os.strerror(code))
            return real(fd, offset, length)

        monkeypatch.setattr(commit.os, "posix_fallocate", failing)
    else:
        real = h5py.File.flush

        def failing(self):
            calls["n"] += 1
            if calls["n"] > 12:
                raise RuntimeError(f"Unable to synchronously flush file (file write failed: errno = {code}, "
                                   f"error message = '{os.strerror(code)}')")
            return real(self)

        monkeypatch.setattr(h5py.File, "flush", failing)
    assert main(["run", str(toml), "--out", str(out), "--quiet"]) == 74
    m = _check_stopped(out, capsys.readouterr().err, os.strerror(code))
    assert "fix the cause" in m.group(0)
    monkeypatch.undo()
    _assert_resumes_to_reference(out, ref)


def test_run_file_removed_under_the_run(scene, tmp_path):
    """Someone deletes RUN.h5 while it is written: the run notices at its next write, stops,
    and puts back what the file held (the open file survives its name), ready to resume."""
    toml, ref = scene
    out = tmp_path / "run.h5"
    child = Child(["run", str(toml), "--out", str(out), "--quiet"], tmp_path / "child.log")
    child.wait_for("flushed", 2)
    out.unlink()
    assert child.finish() == 74
    last = child.lines()[-1]
    assert "the file was removed or replaced while the run was writing it; what it held was saved to " \
           f"{out}" in last
    assert out.exists() and not Path(str(out) + ".lock").exists()
    assert checkpoint_of(out) is not None
    _assert_resumes_to_reference(out, ref)
