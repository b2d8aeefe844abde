"""The crash-safety protocol of the run file (docs/reliability.md, *Crash-safe output*).

Everything here orders writes so that a kill at any instant leaves a file that opens and
whose committed contents are consistent:

* :func:`grow` / :func:`grow_gzip` extend a dataset with file space allocated at the
  extension (:func:`early`), never inside ``H5Fflush``;
* :func:`reserve` makes the file system allocate that space before HDF5 writes into it, so
  a full disk fails one ``fallocate`` of ours, never a write of the library (which, on
  ``ENOSPC``, skips the failing blocks and writes the rest: measured, a resume of such a file
  found "wrong B-tree signature");
* :func:`flush_file` publishes the end-of-allocation address in the superblock before each
  ``H5Fflush``, so on-disk metadata never points past it;
* :func:`commit_lengths` is phase 2 of a flush (the ``n_committed`` attributes readers trust);
* :func:`write_checkpoint_slot` / :func:`checkpoint_group` implement the two checkpoint slots.
"""
from __future__ import annotations

import errno
import json
import os
import struct
import zlib
from collections.abc import Mapping

import h5py
import numpy as np

from ..sample import Checkpoint
from .layout import CHECKPOINT_SLOTS, COMMITTED, MANIFEST


def grow(ds: h5py.Dataset, start: int, block: np.ndarray) -> None:
    """Extend ``ds`` along axis 0 to ``start + len(block)`` and write ``block`` there.

    Uses the low-level API (``H5Dset_extent`` + one hyperslab ``H5Dwrite``): the
    high-level ``resize``/``__setitem__`` pair costs ~4x more per call.
    """
    block = np.ascontiguousarray(block, dtype=ds.dtype)
    n = block.shape[0]
    dsid = ds.id
    shape = (start + n, *block.shape[1:])
    dsid.set_extent(shape)
    if n == 0:
        return
    reserve(h5py.h5i.get_file_id(dsid))
    fspace = dsid.get_space()
    fspace.select_hyperslab((start,) + (0,) * (block.ndim - 1), block.shape)
    mspace = h5py.h5s.create_simple(block.shape)
    dsid.write(mspace, fspace, block)


def early() -> h5py.h5p.PropDCID:
    """Dataset creation list with file space allocated at ``H5Dset_extent`` (not when the
    chunk cache is flushed inside ``H5Fflush``) and no fill-value writes: every allocation
    then happens before :func:`flush_file` publishes the EOA."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    dcpl.set_fill_time(h5py.h5d.FILL_TIME_NEVER)
    return dcpl


def grow_gzip(ds: h5py.Dataset, start: int, block: np.ndarray) -> None:
    """Like :func:`grow` for a gzip dataset with one row per chunk: each row is compressed
    here and written with ``H5Dwrite_chunk``, which allocates and writes the chunk at once
    (a cached compressed chunk would be allocated only inside ``H5Fflush``)."""
    block = np.ascontiguousarray(block, dtype=ds.dtype)
    dsid = ds.id
    dsid.set_extent((start + block.shape[0], *block.shape[1:]))
    zero = (0,) * (block.ndim - 1)
    chunks = [zlib.compress(block[k].tobytes(), 1) for k in range(block.shape[0])]
    # the chunks are allocated at the write, at the end of the file: reserve room for them
    reserve(h5py.h5i.get_file_id(dsid), sum(len(c) for c in chunks) + 512 * len(chunks))
    for k, chunk in enumerate(chunks):
        dsid.write_direct_chunk((start + k, *zero), chunk)


def reserve(fid: h5py.h5f.FileID, extra: int = 0, whole: bool = False) -> None:
    """Have the file system allocate every byte below the file's end of allocation (plus
    ``extra`` bytes beyond it) before HDF5 writes there: ``posix_fallocate`` from the current
    end of file (from 0 with ``whole``, e.g. a file reopened after a failure). On a full disk
    this raises ``OSError(ENOSPC)`` before the library has written anything of the flush."""
    try:
        fd = fid.get_vfd_handle()
    except (TypeError, ValueError):  # not a POSIX file driver
        return
    size = os.fstat(fd).st_size
    end = int(fid.get_filesize()) + extra  # max(EOA, EOF) of the open file
    start = 0 if whole else size
    if end > start:
        os.posix_fallocate(fd, start, end - start)


def set_attr(obj, name: str, value) -> None:
    """Update an existing attribute in place (``attrs[name] = v`` deletes and re-creates)."""
    obj.attrs.modify(name, value)


def superblock_eoa_ok(h5: h5py.File) -> bool:
    """True if the file starts with a version-0 superblock with 8-byte addresses (the case
    in which :func:`flush_file` can publish the EOA)."""
    try:
        head = os.pread(h5.id.get_vfd_handle(), 48, 0)
    except (OSError, TypeError, ValueError):
        return False
    return head[:8] == b"\x89HDF\r\n\x1a\n" and head[8] == 0 and head[13] == 8


def flush_file(h5: h5py.File, patch_eoa: bool, fsync: bool) -> None:
    """``H5Fflush``, preceded by publishing the new end-of-allocation address.

    ``H5Fflush`` writes the superblock (which holds the EOA) *after* the object
    headers and B-tree nodes, so a kill inside a flush could leave on-disk metadata
    pointing past the stored EOA ("addr overflow" on read; measured in 1 of 200
    kills). Before flushing we therefore extend the physical file to the in-memory EOA
    (sparse ``ftruncate``) and write that EOA into the superblock (version 0: the
    8-byte field at offset 40, no checksum) -- exactly what the library writes there
    moments later. At every instant on disk, EOF >= EOA >= every referenced address.
    (With :func:`reserve`, EOF may exceed the library's EOA; publishing EOF is as safe.)
    """
    reserve(h5.id)  # metadata allocated since the last grow (attributes, heaps) gets its space too
    if patch_eoa:
        fd = h5.id.get_vfd_handle()
        eoa = int(h5.id.get_filesize())  # max(EOA, EOF) of the open file; EOF >= EOA after reserve
        if os.fstat(fd).st_size < eoa:
            os.ftruncate(fd, eoa)
        os.pwrite(fd, struct.pack("<Q", eoa), 40)
    h5.flush()
    if fsync:
        try:
            fd = h5.id.get_vfd_handle()
        except (TypeError, ValueError):  # non-sec2 driver
            return
        try:
            os.fsync(fd)
        except OSError as exc:
            if exc.errno != errno.EINVAL:  # EINVAL: this file system has no fsync; EIO is a failed write
                raise


def commit_lengths(groups: Mapping[str, h5py.Group], n_rheology: int, n_frames: int, n_contacts: int) -> None:
    """Phase 2 of a flush: the committed lengths of ``/rheology``, ``/frames`` and
    ``/frames/contacts`` (in place; the caller flushes)."""
    set_attr(groups["rheology"], COMMITTED, n_rheology)
    set_attr(groups["frames"], COMMITTED, n_frames)
    set_attr(groups["frames/contacts"], COMMITTED, n_contacts)


def committed_lengths(f: h5py.File) -> tuple[int, int, int]:
    """``(n_rheology, n_frames, n_contacts)`` of the last completed flush."""
    return (int(f["rheology"].attrs[COMMITTED]), int(f["frames"].attrs[COMMITTED]),
            int(f["frames/contacts"].attrs[COMMITTED]))


# --------------------------------------------------------------------------- checkpoints
def _slot_info(g: h5py.Group) -> tuple[int, bool]:
    try:
        return int(g.attrs["seq"]), bool(g.attrs["complete"])
    except Exception:  # unreadable slot: never chosen
        return -1, False


def checkpoint_group(f: h5py.File) -> h5py.Group | None:
    """The complete checkpoint slot with the highest sequence number, or None."""
    cp = f.get("checkpoint")
    if not isinstance(cp, h5py.Group):
        return None
    best, best_seq = None, 0
    for name in CHECKPOINT_SLOTS:
        g = cp.get(name)
        if isinstance(g, h5py.Group):
            seq, complete = _slot_info(g)
            if complete and seq > best_seq:
                best, best_seq = g, seq
    return best


def load_checkpoint(g: h5py.Group) -> Checkpoint:
    """The checkpoint stored in slot ``g``."""
    manifest = json.loads(g[MANIFEST][()].tobytes().decode())
    arrays = {}
    for name, shape in manifest["arrays"].items():
        ds = g[name]
        arrays[name] = ds[: shape[0]] if shape else ds[:1].reshape(())
    return Checkpoint(
        strain=float(g.attrs["strain"]),
        arrays=arrays,
        scalars=manifest["scalars"],
        n_rheology=int(g.attrs["n_rheology"]),
        n_frames=int(g.attrs["n_frames"]),
        n_contacts=int(g.attrs["n_contacts"]),
    )


def write_checkpoint_slot(f: h5py.File, patch_eoa: bool, seq: int, strain: float,
                          arrays: Mapping[str, np.ndarray], manifest: str,
                          lengths: tuple[int, int, int]) -> None:
    """Write checkpoint number ``seq`` into the slot that does not hold the newest one:
    mark it incomplete, flush; overwrite it in place, flush + fsync; mark it complete,
    flush + fsync. A kill at any instant leaves the previous checkpoint intact."""
    cp = f["checkpoint"]
    newest = checkpoint_group(f)
    g = cp["b"] if newest is not None and newest.name.endswith("/a") else cp["a"]
    # 1. the slot is no longer a valid checkpoint
    set_attr(g, "complete", 0)
    flush_file(f, patch_eoa, False)
    # 2. overwrite its contents in place (datasets are created only the first time a
    #    name is seen in this slot; a changed dtype/trailing shape re-creates it)
    for name, arr in arrays.items():
        block = arr.reshape(1) if arr.ndim == 0 else arr
        ds = g.get(name)
        if ds is not None and (ds.dtype != block.dtype or ds.shape[1:] != block.shape[1:]):
            del g[name]
            ds = None
        if ds is None:
            ds = g.create_dataset(name, (0, *block.shape[1:]), dtype=block.dtype,
                                  maxshape=(None, *block.shape[1:]), chunks=True, dcpl=early())
        grow(ds, 0, block)
    grow(g[MANIFEST], 0, np.frombuffer(manifest.encode(), dtype=np.uint8))
    set_attr(g, "strain", float(strain))
    for name, n in zip(("n_rheology", "n_frames", "n_contacts"), lengths):
        set_attr(g, name, n)
    set_attr(g, "seq", seq)
    flush_file(f, patch_eoa, True)
    # 3. commit
    set_attr(g, "complete", 1)
    flush_file(f, patch_eoa, True)
