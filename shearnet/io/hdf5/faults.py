"""Surviving a failed write of the run file (docs/reliability.md, *Write errors*).

When the disk fills up, the file is removed under the run or any other write fails, the
HDF5 library's in-memory state no longer matches the file, and every further write (even the
one ``H5Fclose`` makes) can only damage what is on disk — before, h5py printed one traceback
per failing object and the interpreter died in HDF5's exit handlers (exit 139). So the writer
*abandons* the handle: the file descriptor is pointed at an anonymous in-memory file, the
library closes into that, and the file on disk stays exactly as the last completed write left
it — which the crash-safety protocol (:mod:`.commit`) makes as good as after a kill at that
instant: it opens, keeps every committed sample and a complete checkpoint.
"""
from __future__ import annotations

import errno as _errno
import os
import re
from pathlib import Path

import h5py

from .commit import checkpoint_group, committed_lengths


def reason(exc: BaseException) -> str:
    """The operating system's words for a failed write (h5py folds the errno into its text)."""
    if isinstance(exc, OSError) and exc.errno and exc.strerror:
        return exc.strerror
    m = re.search(r"errno = (\d+)", str(exc))
    if m and int(m.group(1)):
        return os.strerror(int(m.group(1)))
    return str(exc).split("\n")[0] or type(exc).__name__


def abandon(h5: h5py.File) -> None:
    """Close ``h5`` without writing another byte to its file (see the module docstring)."""
    try:
        fd = h5.id.get_vfd_handle()
        scratch = os.memfd_create("shearnet-abandoned-run-file")
        os.dup2(scratch, fd)
        os.close(scratch)
    except (OSError, TypeError, ValueError, AttributeError):
        pass  # not a plain POSIX file: close as it is
    try:
        h5.close()
    except Exception:  # the close may still fail; the file on disk is untouched either way
        pass


def in_place(h5: h5py.File, path: Path) -> bool:
    """False if the open file is no longer the one at ``path`` (removed or replaced)."""
    try:
        fst = os.fstat(h5.id.get_vfd_handle())
    except (OSError, TypeError, ValueError):
        return True
    try:
        pst = os.stat(path)
    except FileNotFoundError:
        return False
    except OSError:
        return True
    return fst.st_nlink > 0 and (fst.st_ino, fst.st_dev) == (pst.st_ino, pst.st_dev)


def rescue(h5: h5py.File, path: Path) -> Path | None:
    """Copy the removed file that ``h5`` still holds open back to ``path`` (or, if another
    file took its place, to ``path.recovered``); the copy's path, or None if that failed."""
    target = path if not path.exists() else path.with_name(path.name + ".recovered")
    try:
        fd = h5.id.get_vfd_handle()
        size = os.fstat(fd).st_size
        out = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        try:
            pos = 0
            while pos < size:
                block = os.pread(fd, min(1 << 22, size - pos), pos)
                if not block:
                    break
                os.write(out, block)
                pos += len(block)
            os.fsync(out)
        finally:
            os.close(out)
    except (OSError, TypeError, ValueError):
        return None
    return target


def holdings(path: Path) -> str:
    """What the run file at ``path`` holds, read back from disk, in words."""
    try:
        with h5py.File(path, "r", locking=False) as f:
            n_rheo, n_frames, _ = committed_lengths(f)
            strain = f["rheology/strain"][n_rheo - 1] if n_rheo else None
            g = checkpoint_group(f)
            cp = None if g is None else float(g.attrs["strain"])
    except FileNotFoundError:
        return "the file no longer exists"
    except Exception as exc:  # noqa: BLE001 - any failure to read is reported, not raised
        return f"the file cannot be read back ({reason(exc)})"
    upto = f" up to strain {strain:.4g}" if strain is not None else ""
    where = f"a checkpoint at strain {cp:.4g}" if cp is not None else "no checkpoint"
    return f"the file keeps {n_rheo} samples{upto}, {n_frames} frames and {where}"


def is_disk_full(exc: BaseException) -> bool:
    return "No space left" in reason(exc) or getattr(exc, "errno", None) in (_errno.ENOSPC, _errno.EDQUOT)
