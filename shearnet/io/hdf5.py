"""The HDF5 run file: :class:`RunWriter`, :class:`RunReader` / :func:`open_run`.

Layout, units and the crash-safety protocol are specified in ``docs/format.md`` and
``docs/reliability.md`` (section *Crash-safe output*). In short:

* samples are buffered in memory and written to the file only inside :meth:`RunWriter.flush`
  (explicit, or automatic every ``flush_interval`` seconds of wall time);
* a flush is a two-phase commit: (1) grow and fill the datasets, ``H5Fflush``;
  (2) update the ``n_committed`` attribute of ``/rheology``, ``/frames`` and
  ``/frames/contacts``, ``H5Fflush``. Readers trust only ``n_committed``, so a kill at
  any instant leaves every sample of the last completed flush readable and consistent;
* before every ``H5Fflush`` the in-memory end-of-allocation address is written into the
  superblock (and the file extended to it), and no file space is ever allocated inside
  ``H5Fflush`` (chunks are allocated at ``H5Dset_extent``), so on-disk metadata never
  points past the stored EOA, whatever instant the kill comes;
* the file stays in the classic HDF5 format (superblock v0, no SWMR): after a SIGKILL it
  opens with a plain ``h5py.File(path, "r")`` (SWMR files do not — see the docs);
* ``/checkpoint`` holds two slots, ``a`` and ``b``, created with the file. A checkpoint is
  written into the slot that does *not* hold the newest one: mark it incomplete, commit,
  overwrite its datasets in place, commit, mark it complete with the next sequence number,
  commit. Readers take the complete slot with the highest ``seq``, so a kill at any
  instant leaves the previous checkpoint intact. No link is created, deleted or renamed
  once the file exists (renaming links was measured to corrupt the parent group's heap in
  about 1 of 150 kills), and every attribute update is an in-place ``H5Awrite``;
* one writer per file: a lock file ``RUN.h5.lock`` holding the writer's PID (stale locks of
  dead processes are taken over), plus HDF5's own ``flock`` on the file.
"""
from __future__ import annotations

import json
import os
import socket
import struct
import time
import zlib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .. import __version__
from ..errors import InputFileError, OutputError
from .sample import DEFAULT_STRESS_GROUPS, Checkpoint, FrameSample, RheologySample

FORMAT = "shearnet-run"
FORMAT_VERSION = 1

#: per-row scalar datasets of /rheology (name, dtype); the vector ones are below
RHEOLOGY_SCALARS: tuple[tuple[str, str], ...] = (
    ("strain", "f8"),
    ("time", "f8"),
    ("shear_rate", "f8"),
    ("viscosity", "f8"),
    ("N1", "f8"),
    ("N2", "f8"),
    ("pressure", "f8"),
    ("pressure_contact", "f8"),
    ("min_gap", "f8"),
    ("max_tangential_stretch", "f8"),
    ("contacts_per_particle", "f8"),
    ("frictional_contacts_per_particle", "f8"),
    ("n_interactions", "i8"),
    ("dt_mean", "f8"),
)
FRAME_SCALARS: tuple[str, ...] = ("strain", "time", "shear_rate", "le_offset")
CONTACT_FIELDS: tuple[tuple[str, str, tuple[int, ...]], ...] = (
    ("pairs", "i4", (2,)),
    ("state", "i1", ()),
    ("normal_force", "f8", ()),
)

RHEOLOGY_CHUNK = 1024
CONTACT_CHUNK = 4096
COMMITTED = "n_committed"
CHECKPOINT_SLOTS = ("a", "b")
_CP_ATTRS = ("seq", "complete", "strain", "n_rheology", "n_frames", "n_contacts")
MANIFEST = "_manifest"


# --------------------------------------------------------------------------- lock file
def _proc_start(pid: int) -> str | None:
    """Start time of ``pid`` (clock ticks since boot) on Linux, to detect PID reuse."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            data = fh.read()
        return data[data.rindex(b")") + 2 :].split()[19].decode()
    except (OSError, IndexError, ValueError):
        return None


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class RunLock:
    """``RUN.h5.lock`` next to the run file: ``pid host start-time``, one line.

    Acquired with ``O_CREAT | O_EXCL``. An existing lock is *stale* when it was written on
    this host by a process that no longer exists (or whose PID has been reused, detected
    through the process start time); a stale lock is taken over. A lock from another host
    is never taken over automatically (delete it by hand if you know that run is dead).
    """

    def __init__(self, run_path: Path):
        self.path = Path(str(run_path) + ".lock")
        self.held = False
        self._token = f"{os.getpid()} {socket.gethostname()} {_proc_start(os.getpid()) or '-'}\n"

    def _read(self) -> tuple[int, str, str] | None:
        try:
            parts = self.path.read_text().split()
            return int(parts[0]), parts[1], parts[2] if len(parts) > 2 else "-"
        except (OSError, ValueError, IndexError):
            return None

    def _stale(self, info: tuple[int, str, str] | None) -> bool:
        if info is None:  # unreadable/half-written lock: treat as stale only if old
            try:
                return time.time() - self.path.stat().st_mtime > 10.0
            except OSError:
                return True
        pid, host, start = info
        if host != socket.gethostname():
            return False
        if not _pid_alive(pid):
            return True
        now = _proc_start(pid)
        return start != "-" and now is not None and now != start

    def acquire(self, run_path: Path) -> None:
        for _ in range(5):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                info = self._read()
                if self._stale(info):
                    try:
                        self.path.unlink()
                    except FileNotFoundError:
                        pass
                    continue
                who = f"process {info[0]} on {info[1]}" if info else "another process"
                raise OutputError(
                    f"{run_path} is already being written by {who} (lock file {self.path}); "
                    "a run file takes one writer at a time. If that run is dead, delete the "
                    "lock file and try again."
                ) from None
            with os.fdopen(fd, "w") as fh:
                fh.write(self._token)
            self.held = True
            return
        raise OutputError(f"could not acquire the lock file {self.path} (contended)")

    def release(self) -> None:
        if not self.held:
            return
        self.held = False
        try:
            if self.path.read_text() == self._token:
                self.path.unlink()
        except OSError:
            pass


# --------------------------------------------------------------------------- helpers
def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        raise OutputError("checkpoint scalars must be plain values; put arrays in `arrays`")
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def _config_json(config: Mapping[str, Any]) -> str:
    try:
        return json.dumps(_jsonable(dict(config)), sort_keys=True)
    except TypeError as exc:
        raise OutputError(f"the configuration cannot be stored as JSON: {exc}") from None


def _lookup(cfg: Mapping[str, Any], dotted: str) -> Any:
    cur: Any = cfg
    for part in dotted.split("."):
        if not isinstance(cur, Mapping) or part not in cur:
            return _MISSING
        cur = cur[part]
    return cur


_MISSING = object()


def _first_difference(a: Any, b: Any, prefix: str = "") -> str | None:
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        for k in sorted(set(a) | set(b)):
            key = f"{prefix}.{k}" if prefix else str(k)
            if k not in a or k not in b:
                return key
            d = _first_difference(a[k], b[k], key)
            if d is not None:
                return d
        return None
    return None if a == b else (prefix or "<root>")


def config_difference(stored: Mapping[str, Any], new: Mapping[str, Any], keys: Iterable[str] | None = None,
                      absent: Any = _MISSING) -> tuple[str, Any, Any] | None:
    """The first dotted key where two configurations (in their stored JSON form) differ, with
    both values (``absent`` where a side lacks the key): over the whole configuration, or over
    ``keys`` only, each narrowed to its first differing sub-key. ``None`` if they agree."""
    if keys is None:
        key = _first_difference(stored, new)
    else:
        key = next((_first_difference(_lookup(stored, k), _lookup(new, k), k) or k for k in keys
                    if _lookup(stored, k) != _lookup(new, k)), None)
    if key is None:
        return None
    old_v, new_v = _lookup(stored, key), _lookup(new, key)
    return key, absent if old_v is _MISSING else old_v, absent if new_v is _MISSING else new_v


def _grow(ds: h5py.Dataset, start: int, block: np.ndarray) -> None:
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
    fspace = dsid.get_space()
    fspace.select_hyperslab((start,) + (0,) * (block.ndim - 1), block.shape)
    mspace = h5py.h5s.create_simple(block.shape)
    dsid.write(mspace, fspace, block)


def _early() -> h5py.h5p.PropDCID:
    """Dataset creation list with file space allocated at ``H5Dset_extent`` (not when the
    chunk cache is flushed inside ``H5Fflush``) and no fill-value writes: every allocation
    then happens before :meth:`RunWriter._h5flush` publishes the EOA."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    dcpl.set_fill_time(h5py.h5d.FILL_TIME_NEVER)
    return dcpl


def _grow_gzip(ds: h5py.Dataset, start: int, block: np.ndarray) -> None:
    """Like :func:`_grow` for a gzip dataset with one row per chunk: each row is compressed
    here and written with ``H5Dwrite_chunk``, which allocates and writes the chunk at once
    (a cached compressed chunk would be allocated only inside ``H5Fflush``)."""
    block = np.ascontiguousarray(block, dtype=ds.dtype)
    dsid = ds.id
    dsid.set_extent((start + block.shape[0], *block.shape[1:]))
    zero = (0,) * (block.ndim - 1)
    for k in range(block.shape[0]):
        dsid.write_direct_chunk((start + k, *zero), zlib.compress(block[k].tobytes(), 1))


def _file_version(f: h5py.File, path: Path) -> int:
    if f.attrs.get("format") != FORMAT:
        raise InputFileError(
            f"{path} is an HDF5 file but not a shearnet run file (no format={FORMAT!r} attribute)"
        )
    version = int(f.attrs.get("format_version", -1))
    if version > FORMAT_VERSION:
        raise InputFileError(
            f"{path} was written in run-file format version {version} by shearnet "
            f"{f.attrs.get('shearnet_version', '?')}; this shearnet ({__version__}) reads up to "
            f"version {FORMAT_VERSION}. Upgrade shearnet to read it."
        )
    if version < 1:
        raise InputFileError(f"{path} has an invalid format_version {version}")
    return version


def _slot_info(g: h5py.Group) -> tuple[int, bool]:
    try:
        return int(g.attrs["seq"]), bool(g.attrs["complete"])
    except Exception:  # unreadable slot: never chosen
        return -1, False


def _checkpoint_group(f: h5py.File) -> h5py.Group | None:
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


def _load_checkpoint(g: h5py.Group) -> Checkpoint:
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


def _set(obj, name: str, value) -> None:
    """Update an existing attribute in place (``attrs[name] = v`` deletes and re-creates)."""
    obj.attrs.modify(name, value)


# --------------------------------------------------------------------------- writer
class RunWriter:
    """Writes one run file (see the module docstring and ``docs/format.md``).

    Parameters beyond the layout attributes:

    ``stress_groups``
        names of the stress groups; ``/rheology/stress_<g>`` and
        ``/frames/particle_stress_<g>`` are created for each. A sample naming another group
        is an error; a group missing from a sample is written as zeros (no contribution).
    ``flush_interval``
        seconds of wall time between automatic flushes at append time (0: flush at every
        append; ``None``: only explicit :meth:`flush` / checkpoints / close).
    ``compression``
        ``None`` (default) or ``"gzip"`` (level 1); applied only to the per-frame datasets
        whose chunk is one frame (positions, particle stresses), compressed here and
        written once with ``H5Dwrite_chunk`` (this keeps the crash guarantee; see docs).
    ``fsync``
        also ``fsync`` the file at every flush (protects against power loss, not only
        process death; checkpoints are always fsynced).
    ``particle_stress``
        ``False``: no ``/frames/particle_stress*`` datasets (frames then must not carry
        particle stresses). On resume the file decides.
    ``must_match``
        with ``resume=True``: dotted config keys that must be equal in the stored and the
        passed config (``None``: the whole config must be equal).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        config: Mapping[str, Any],
        radius: np.ndarray,
        box: Iterable[float],
        phi: float,
        force_unit: str,
        rate_in_force_units: float,
        overwrite: bool = False,
        resume: bool = False,
        stress_groups: Iterable[str] = DEFAULT_STRESS_GROUPS,
        flush_interval: float | None = 1.0,
        compression: str | None = None,
        fsync: bool = False,
        must_match: Iterable[str] | None = None,
        particle_stress: bool = True,
    ):
        self.path = Path(path)
        self.radius = np.ascontiguousarray(radius, dtype=np.float64)
        self.N = int(self.radius.shape[0])
        self.box = np.asarray(tuple(box), dtype=np.float64)
        self.groups = tuple(stress_groups)
        self.flush_interval = flush_interval
        self.with_particle_stress = bool(particle_stress)
        self.fsync = fsync
        if compression not in (None, "gzip"):
            raise OutputError(f"unknown compression {compression!r} (use None or 'gzip')")
        self._gzip = compression == "gzip"
        if self.radius.ndim != 1 or self.N < 1:
            raise OutputError("radius must be a non-empty 1-D array")
        if self.box.shape != (3,):
            raise OutputError("box must be (Lx, Ly, Lz)")
        if overwrite and resume:
            raise OutputError("--overwrite and --resume exclude each other")
        self._rheo_buf: list[RheologySample] = []
        self._frame_buf: list[FrameSample] = []
        self.checkpoint: Checkpoint | None = None
        self._h5: h5py.File | None = None
        self._patch_eoa = False
        self._lock = RunLock(self.path)
        self._config_json = _config_json(config)  # before anything is touched

        if not resume and self.path.exists() and not overwrite:
            raise OutputError(
                f"output file {self.path} already exists; pass --overwrite to replace it "
                "(or --resume to continue the run in it)"
            )
        if resume and not self.path.exists():
            raise OutputError(f"cannot resume: {self.path} does not exist")
        if not self.path.parent.exists():
            raise OutputError(f"output directory {self.path.parent} does not exist")
        self._lock.acquire(self.path)
        try:
            if resume:
                self._open_resume(config, phi, force_unit, rate_in_force_units, must_match)
            else:
                self._create(config, phi, force_unit, rate_in_force_units)
        except BaseException:
            if self._h5 is not None:
                self._h5.close()
                self._h5 = None
            self._lock.release()
            raise
        self._last_flush = time.monotonic()

    # -- creation ---------------------------------------------------------------
    def _h5open(self, mode: str, path: Path | None = None) -> h5py.File:
        try:
            return h5py.File(path or self.path, mode)
        except (OSError, BlockingIOError) as exc:
            msg = str(exc)
            if "unable to lock" in msg.lower():  # not "sblock" of a truncated file
                raise OutputError(
                    f"{self.path} is open in another process (HDF5 file lock): {msg}"
                ) from None
            raise OutputError(f"cannot open {self.path} for writing: {msg}") from None

    def _create(self, config, phi, force_unit, rate) -> None:
        # Built under a temporary name and renamed into place once complete (os.replace is
        # atomic): a kill during creation never leaves a half-made RUN.h5 (measured: "bad
        # object header version number" on open), and --overwrite keeps the old file (whose
        # lock is ours) until the new one is ready.
        tmp = self.path.with_name(f".{self.path.name}.creating-{os.getpid()}")
        try:
            self._create_at(tmp, config, phi, force_unit, rate)
            self._h5.close()
            self._h5 = None
            os.replace(tmp, self.path)
        except BaseException:
            if self._h5 is not None:
                self._h5.close()
                self._h5 = None
            tmp.unlink(missing_ok=True)
            raise
        self._h5 = self._h5open("r+")
        self._cache_datasets()
        self._patch_eoa = self._superblock_eoa_ok()

    def _create_at(self, tmp: Path, config, phi, force_unit, rate) -> None:
        tmp.unlink(missing_ok=True)
        f = self._h5 = self._h5open("w-", tmp)
        a = f.attrs
        a["format"] = FORMAT
        a["format_version"] = FORMAT_VERSION
        a["shearnet_version"] = __version__
        a["config"] = self._config_json
        a["force_unit"] = str(force_unit)
        a["rate_in_force_units"] = float(rate)
        a["box"] = self.box
        a["N"] = self.N
        a["phi"] = float(phi)
        a["stress_groups"] = json.dumps(list(self.groups))
        a["closed_cleanly"] = 0
        a["resume_count"] = 0
        f.create_group("particles").create_dataset("radius", data=self.radius)

        rh = f.create_group("rheology")
        for name, dt in RHEOLOGY_SCALARS:
            rh.create_dataset(name, (0,), dtype=dt, maxshape=(None,), chunks=(RHEOLOGY_CHUNK,),
                              dcpl=_early())
        for name in ["stress"] + [f"stress_{g}" for g in self.groups]:
            rh.create_dataset(name, (0, 6), dtype="f8", maxshape=(None, 6),
                              chunks=(RHEOLOGY_CHUNK // 4, 6), dcpl=_early())
        rh.attrs[COMMITTED] = 0

        fr = f.create_group("frames")
        for name in FRAME_SCALARS:
            fr.create_dataset(name, (0,), dtype="f8", maxshape=(None,), chunks=(RHEOLOGY_CHUNK,),
                              dcpl=_early())
        N = self.N

        def per_frame() -> dict:  # a fresh creation list per dataset (h5py fills it in)
            return dict(compression="gzip", compression_opts=1) if self._gzip else dict(dcpl=_early())

        fr.create_dataset("positions", (0, N, 3), dtype="f8", maxshape=(None, N, 3),
                          chunks=(1, N, 3), **per_frame())
        for name in self._ps_names():
            fr.create_dataset(name, (0, N, 6), dtype="f8", maxshape=(None, N, 6),
                              chunks=(1, N, 6), **per_frame())
        fr.attrs[COMMITTED] = 0
        ct = fr.create_group("contacts")
        for name, dt, tail in CONTACT_FIELDS:
            ct.create_dataset(name, (0, *tail), dtype=dt, maxshape=(None, *tail),
                              chunks=(CONTACT_CHUNK, *tail), dcpl=_early())
        ct.create_dataset("offsets", (0,), dtype="i8", maxshape=(None,),
                          chunks=(RHEOLOGY_CHUNK,), dcpl=_early())
        _grow(ct["offsets"], 0, np.zeros(1, np.int64))
        ct.attrs[COMMITTED] = 0
        cp = f.create_group("checkpoint")
        for name in CHECKPOINT_SLOTS:
            g = cp.create_group(name)
            for attr in _CP_ATTRS:
                g.attrs[attr] = 0.0 if attr == "strain" else 0
            g.create_dataset(MANIFEST, (0,), dtype="u1", maxshape=(None,), chunks=(4096,),
                             dcpl=_early())
        self._n_rheo = self._n_frames = self._n_contacts = 0
        self._seq = 0
        f.flush()

    def _open_resume(self, config, phi, force_unit, rate, must_match) -> None:
        f = self._h5 = self._h5open("r+")
        self._patch_eoa = self._superblock_eoa_ok()
        try:
            _file_version(f, self.path)
        except InputFileError as exc:
            raise OutputError(f"cannot resume: {exc}") from None
        stored = json.loads(f.attrs["config"])
        new = json.loads(self._config_json)
        diff = config_difference(stored, new, must_match)
        if diff is not None:
            raise OutputError(self._mismatch(*diff))
        radius = f["particles/radius"][()]
        checks = [
            ("N", int(f.attrs["N"]), self.N),
            ("box", tuple(f.attrs["box"]), tuple(self.box)),
            ("phi", float(f.attrs["phi"]), float(phi)),
            ("force_unit", str(f.attrs["force_unit"]), str(force_unit)),
            ("rate_in_force_units", float(f.attrs["rate_in_force_units"]), float(rate)),
            ("stress_groups", tuple(json.loads(f.attrs["stress_groups"])), self.groups),
        ]
        for key, old_v, new_v in checks:
            if old_v != new_v:
                raise OutputError(self._mismatch(key, old_v, new_v))
        if radius.shape != self.radius.shape or not np.array_equal(radius, self.radius):
            raise OutputError(f"cannot resume {self.path}: the particle radii differ")
        g = _checkpoint_group(f)
        if g is None:
            raise OutputError(
                f"cannot resume {self.path}: it holds no complete checkpoint "
                "(the run was killed before its first checkpoint; start it again with --overwrite)"
            )
        cp = _load_checkpoint(g)
        self._seq = int(g.attrs["seq"])
        self.with_particle_stress = "particle_stress" in f["frames"]
        committed = (int(f["rheology"].attrs[COMMITTED]), int(f["frames"].attrs[COMMITTED]),
                     int(f["frames/contacts"].attrs[COMMITTED]))
        if any(c < n for c, n in zip(committed, (cp.n_rheology, cp.n_frames, cp.n_contacts))):
            raise OutputError(f"cannot resume {self.path}: samples before the checkpoint are missing")
        self._cache_datasets()
        self._truncate(cp.n_rheology, cp.n_frames, cp.n_contacts)
        _set(f, "closed_cleanly", 0)
        _set(f, "resume_count", int(f.attrs["resume_count"]) + 1)
        self._h5flush(True)
        self.checkpoint = cp

    def _ps_names(self) -> list[str]:
        if not self.with_particle_stress:
            return []
        return ["particle_stress"] + [f"particle_stress_{g}" for g in self.groups]

    def _cache_datasets(self) -> None:
        """Dataset handles by path (an h5py group lookup costs ~0.1 ms)."""
        f = self._h5
        self._ds: dict[str, h5py.Dataset] = {}
        for gname in ("rheology", "frames", "frames/contacts"):
            for k, ds in f[gname].items():
                if isinstance(ds, h5py.Dataset):
                    self._ds[f"{gname}/{k}"] = ds
        self._grp = {g: f[g] for g in ("rheology", "frames", "frames/contacts")}

    def _mismatch(self, key, old_v, new_v) -> str:
        fmt = lambda v: "<absent>" if v is _MISSING else repr(v)  # noqa: E731
        return (f"cannot resume {self.path}: its configuration differs in {key!r} "
                f"(file: {fmt(old_v)}, now: {fmt(new_v)}); resume with the same configuration "
                "or start a new run")

    def _truncate(self, n_rheo: int, n_frames: int, n_contacts: int) -> None:
        f = self._h5
        for ds in f["rheology"].values():
            ds.resize(n_rheo, axis=0)
        for name, ds in f["frames"].items():
            if isinstance(ds, h5py.Dataset):
                ds.resize(n_frames, axis=0)
        ct = f["frames/contacts"]
        ct["offsets"].resize(n_frames + 1, axis=0)
        for name, _, _ in CONTACT_FIELDS:
            ct[name].resize(n_contacts, axis=0)
        if int(ct["offsets"][n_frames]) != n_contacts:
            raise OutputError(f"cannot resume {self.path}: contact offsets disagree with the checkpoint")
        _set(f["rheology"], COMMITTED, n_rheo)
        _set(f["frames"], COMMITTED, n_frames)
        _set(ct, COMMITTED, n_contacts)
        self._n_rheo, self._n_frames, self._n_contacts = n_rheo, n_frames, n_contacts

    # -- appending ---------------------------------------------------------------
    @property
    def n_rheology(self) -> int:
        """Rheology rows written so far (committed + buffered)."""
        return self._n_rheo + len(self._rheo_buf)

    @property
    def n_frames(self) -> int:
        return self._n_frames + len(self._frame_buf)

    @property
    def file(self) -> h5py.File:
        """The open :class:`h5py.File`, for writers of other groups (``/analysis``).

        Call :meth:`flush` first; create such groups at the end of a run (link creation is
        not covered by the crash-safety protocol, see docs/reliability.md).
        """
        self._check_open()
        return self._h5

    def _check_open(self) -> None:
        if self._h5 is None:
            raise OutputError(f"the run file {self.path} is closed")

    def _check_groups(self, names: Iterable[str], what: str) -> None:
        unknown = [n for n in names if n not in self.groups]
        if unknown:
            raise OutputError(
                f"{what} group {unknown[0]!r} is not one of the file's stress groups "
                f"{list(self.groups)} (pass stress_groups= to RunWriter)"
            )

    def append_rheology(self, sample: RheologySample) -> None:
        self._check_open()
        self._check_groups(sample.group_stress, "stress")
        s = RheologySample(**{**sample.__dict__})
        s.stress = np.array(sample.stress, dtype=np.float64).reshape(6)
        s.group_stress = {k: np.array(v, dtype=np.float64).reshape(6)
                          for k, v in sample.group_stress.items()}
        self._rheo_buf.append(s)
        self._maybe_flush()

    def append_frame(self, frame: FrameSample) -> None:
        self._check_open()
        groups = [g for g in frame.particle_stress if g != "total"]
        self._check_groups(groups, "particle stress")
        if frame.particle_stress and not self.with_particle_stress:
            raise OutputError("this run file was created with particle_stress=False; "
                              "frames must not carry particle stresses")
        N = self.N
        pos = np.array(frame.positions, dtype=np.float64)
        if pos.shape != (N, 3):
            raise OutputError(f"frame positions have shape {pos.shape}, expected {(N, 3)}")
        ps = {}
        for k, v in frame.particle_stress.items():
            arr = np.array(v, dtype=np.float64)
            if arr.shape != (N, 6):
                raise OutputError(f"particle stress {k!r} has shape {arr.shape}, expected {(N, 6)}")
            ps[k] = arr
        pairs = np.array(frame.pairs, dtype=np.int32).reshape(-1, 2)
        M = pairs.shape[0]
        state = np.array(frame.state, dtype=np.int8).reshape(-1)
        fn = np.array(frame.normal_force, dtype=np.float64).reshape(-1)
        if state.shape[0] != M or fn.shape[0] != M:
            raise OutputError(
                f"frame contacts disagree in length: pairs {M}, state {state.shape[0]}, "
                f"normal_force {fn.shape[0]}"
            )
        self._frame_buf.append(FrameSample(
            strain=float(frame.strain), time=float(frame.time),
            shear_rate=float(frame.shear_rate), le_offset=float(frame.le_offset),
            positions=pos, particle_stress=ps, pairs=pairs, state=state, normal_force=fn))
        self._maybe_flush()

    def _maybe_flush(self) -> None:
        if self.flush_interval is not None and (
            time.monotonic() - self._last_flush >= self.flush_interval
        ):
            self.flush()

    # -- committing ----------------------------------------------------------------
    def _superblock_eoa_ok(self) -> bool:
        """True if the file starts with a version-0 superblock with 8-byte addresses."""
        try:
            head = os.pread(self._h5.id.get_vfd_handle(), 48, 0)
        except (OSError, TypeError, ValueError):
            return False
        return head[:8] == b"\x89HDF\r\n\x1a\n" and head[8] == 0 and head[13] == 8

    def _h5flush(self, fsync: bool) -> None:
        """``H5Fflush``, preceded by publishing the new end-of-allocation address.

        ``H5Fflush`` writes the superblock (which holds the EOA) *after* the object
        headers and B-tree nodes, so a kill inside a flush could leave on-disk metadata
        pointing past the stored EOA ("addr overflow" on read; measured in 1 of 200
        kills). Before flushing we therefore extend the physical file to the in-memory EOA
        (sparse ``ftruncate``) and write that EOA into the superblock (version 0: the
        8-byte field at offset 40, no checksum) -- exactly what the library writes there
        moments later. At every instant on disk, EOF >= EOA >= every referenced address.
        """
        if self._patch_eoa:
            fd = self._h5.id.get_vfd_handle()
            eoa = int(self._h5.id.get_filesize())  # max(EOA, EOF) of the open file
            if os.fstat(fd).st_size < eoa:
                os.ftruncate(fd, eoa)
            os.pwrite(fd, struct.pack("<Q", eoa), 40)
        self._h5.flush()
        if fsync:
            try:
                os.fsync(self._h5.id.get_vfd_handle())
            except (OSError, TypeError, ValueError):  # non-sec2 driver
                pass

    def flush(self) -> None:
        """Write the buffered samples and commit them (two-phase, see module docstring)."""
        self._check_open()
        if not self._rheo_buf and not self._frame_buf:
            self._last_flush = time.monotonic()
            return
        n_rheo, n_frames, n_contacts = self._n_rheo, self._n_frames, self._n_contacts
        # phase 1: data
        if self._rheo_buf:
            rows, ds = self._rheo_buf, self._ds
            for name, dt in RHEOLOGY_SCALARS:
                _grow(ds[f"rheology/{name}"], n_rheo, np.array([getattr(r, name) for r in rows], dtype=dt))
            _grow(ds["rheology/stress"], n_rheo, np.stack([r.stress for r in rows]))
            zero = np.zeros(6)
            for g in self.groups:
                _grow(ds[f"rheology/stress_{g}"], n_rheo,
                      np.stack([r.group_stress.get(g, zero) for r in rows]))
            n_rheo += len(rows)
        if self._frame_buf:
            rows, ds = self._frame_buf, self._ds
            for name in FRAME_SCALARS:
                _grow(ds[f"frames/{name}"], n_frames, np.array([getattr(r, name) for r in rows]))
            grow = _grow_gzip if self._gzip else _grow
            grow(ds["frames/positions"], n_frames, np.stack([r.positions for r in rows]))
            zero = np.zeros((self.N, 6))
            for name in self._ps_names():
                g = name[len("particle_stress_"):] if name != "particle_stress" else "total"
                grow(ds[f"frames/{name}"], n_frames,
                     np.stack([r.particle_stress.get(g, zero) for r in rows]))
            counts = np.array([r.pairs.shape[0] for r in rows], dtype=np.int64)
            _grow(ds["frames/contacts/pairs"], n_contacts, np.concatenate([r.pairs for r in rows]))
            _grow(ds["frames/contacts/state"], n_contacts, np.concatenate([r.state for r in rows]))
            _grow(ds["frames/contacts/normal_force"], n_contacts, np.concatenate([r.normal_force for r in rows]))
            _grow(ds["frames/contacts/offsets"], n_frames + 1, n_contacts + np.cumsum(counts))
            n_frames += len(rows)
            n_contacts += int(counts.sum())
        self._h5flush(self.fsync)
        # phase 2: commit
        _set(self._grp["rheology"], COMMITTED, n_rheo)
        _set(self._grp["frames"], COMMITTED, n_frames)
        _set(self._grp["frames/contacts"], COMMITTED, n_contacts)
        self._h5flush(self.fsync)
        self._n_rheo, self._n_frames, self._n_contacts = n_rheo, n_frames, n_contacts
        self._rheo_buf.clear()
        self._frame_buf.clear()
        self._last_flush = time.monotonic()

    def write_checkpoint(self, strain: float, arrays: Mapping[str, np.ndarray],
                         scalars: Mapping[str, Any]) -> None:
        """Store the complete dynamical state in ``/checkpoint``, atomically.

        Flushes the samples first; the checkpoint records the output lengths so a resume
        truncates exactly the samples written after it. ``arrays`` are stored as datasets
        (exact dtype and values); ``scalars`` as JSON (ints of any size, floats round-trip
        exactly, NaN, nested dicts/lists allowed, e.g. an RNG state).
        """
        self._check_open()
        arrays = {k: np.asarray(v) for k, v in arrays.items()}
        for name in arrays:
            if not name or "/" in name or name == MANIFEST:
                raise OutputError(f"invalid checkpoint array name {name!r}")
        manifest = json.dumps({"arrays": {k: list(v.shape) for k, v in arrays.items()},
                               "scalars": _jsonable(dict(scalars))})
        self.flush()
        f = self._h5
        cp = f["checkpoint"]
        newest = _checkpoint_group(f)
        g = cp["b"] if newest is not None and newest.name.endswith("/a") else cp["a"]
        # 1. the slot is no longer a valid checkpoint
        _set(g, "complete", 0)
        self._h5flush(False)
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
                                      maxshape=(None, *block.shape[1:]), chunks=True,
                                      dcpl=_early())
            _grow(ds, 0, block)
        ds = g[MANIFEST]
        _grow(ds, 0, np.frombuffer(manifest.encode(), dtype=np.uint8))
        _set(g, "strain", float(strain))
        _set(g, "n_rheology", self._n_rheo)
        _set(g, "n_frames", self._n_frames)
        _set(g, "n_contacts", self._n_contacts)
        _set(g, "seq", self._seq + 1)
        self._h5flush(True)
        # 3. commit
        _set(g, "complete", 1)
        self._h5flush(True)
        self._seq += 1

    def close(self) -> None:
        if self._h5 is None:
            return
        try:
            self.flush()
            _set(self._h5, "closed_cleanly", 1)
            self._h5flush(True)
        finally:
            self._h5.close()
            self._h5 = None
            self._lock.release()

    def __enter__(self) -> "RunWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            if self._h5 is not None:
                self.close()
        except Exception:
            pass


# --------------------------------------------------------------------------- reader
class RunReader:
    """Read-only access to a run file; arrays are cut to the committed lengths.

    ``live=True`` opens a file that a running writer holds (HDF5 file locking off); what
    it sees is the state of the writer's last flush.
    """

    def __init__(self, path: str | os.PathLike, *, live: bool = False):
        self.path = Path(path)
        if not self.path.exists():
            raise InputFileError(f"run file {self.path} does not exist")
        if not self.path.is_file():
            raise InputFileError(f"run file {self.path} is not a file")
        if not h5py.is_hdf5(self.path):
            raise InputFileError(f"{self.path} is not an HDF5 file (not a shearnet run file)")
        try:
            self._f = h5py.File(self.path, "r", locking=False if live else None)
        except OSError as exc:
            msg = str(exc)
            if "unable to lock" in msg.lower():  # not "sblock" of a truncated file
                lock = RunLock(self.path)._read()
                who = f" by process {lock[0]} on {lock[1]}" if lock else ""
                raise InputFileError(
                    f"{self.path} is being written{who}; open it with live=True "
                    "(or HDF5_USE_FILE_LOCKING=FALSE) to read the last flushed state"
                ) from None
            raise InputFileError(f"cannot open {self.path}: {msg}") from None
        try:
            self.format_version = _file_version(self._f, self.path)
        except BaseException:
            self._f.close()
            raise
        f = self._f
        self.n_rheology = int(f["rheology"].attrs[COMMITTED])
        self.n_frames = int(f["frames"].attrs[COMMITTED])
        self.n_contacts = int(f["frames/contacts"].attrs[COMMITTED])
        self.offsets = f["frames/contacts/offsets"][: self.n_frames + 1]

    # metadata
    @property
    def file(self) -> h5py.File:
        """The underlying read-only :class:`h5py.File` (for ``/analysis`` etc.)."""
        return self._f

    @property
    def attrs(self) -> dict[str, Any]:
        out = {}
        for k, v in self._f.attrs.items():
            out[k] = v.decode() if isinstance(v, bytes) else v
        return out

    @property
    def config(self) -> dict[str, Any]:
        return json.loads(self._f.attrs["config"])

    @property
    def stress_groups(self) -> tuple[str, ...]:
        return tuple(json.loads(self._f.attrs.get("stress_groups", "[]")))

    @property
    def interrupted(self) -> bool:
        """True if the writer did not close the file (killed, or still running)."""
        return not bool(self._f.attrs.get("closed_cleanly", 0))

    @property
    def N(self) -> int:
        return int(self._f.attrs["N"])

    @property
    def box(self) -> np.ndarray:
        return np.asarray(self._f.attrs["box"])

    @property
    def radius(self) -> np.ndarray:
        return self._f["particles/radius"][()]

    def particles(self) -> dict[str, np.ndarray]:
        return {k: ds[()] for k, ds in self._f["particles"].items()}

    # rheology
    def rheology(self, name: str | None = None):
        """All of ``/rheology`` as ``{name: array}`` (or one array by name)."""
        g = self._f["rheology"]
        if name is not None:
            return g[name][: self.n_rheology]
        return {k: ds[: self.n_rheology] for k, ds in g.items()}

    # frames
    def frames(self, name: str):
        """One per-frame dataset of ``/frames`` (e.g. ``"strain"``, ``"positions"``)."""
        return self._f["frames"][name][: self.n_frames]

    def contacts(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(pairs, state, normal_force)`` of frame ``index``."""
        i = self._index(index)
        lo, hi = int(self.offsets[i]), int(self.offsets[i + 1])
        c = self._f["frames/contacts"]
        return c["pairs"][lo:hi], c["state"][lo:hi], c["normal_force"][lo:hi]

    def _index(self, index: int) -> int:
        i = index + self.n_frames if index < 0 else index
        if not 0 <= i < self.n_frames:
            raise IndexError(f"frame {index} out of range ({self.n_frames} frames)")
        return i

    def frame(self, index: int) -> FrameSample:
        i = self._index(index)
        fr = self._f["frames"]
        ps = {"total": fr["particle_stress"][i]} if "particle_stress" in fr else {}
        for k in fr:
            if k.startswith("particle_stress_"):
                ps[k[len("particle_stress_"):]] = fr[k][i]
        pairs, state, fn = self.contacts(i)
        return FrameSample(
            strain=float(fr["strain"][i]), time=float(fr["time"][i]),
            shear_rate=float(fr["shear_rate"][i]), le_offset=float(fr["le_offset"][i]),
            positions=fr["positions"][i], particle_stress=ps,
            pairs=pairs, state=state, normal_force=fn)

    def __len__(self) -> int:
        return self.n_frames

    # checkpoint
    def checkpoint(self) -> Checkpoint | None:
        g = _checkpoint_group(self._f)
        return None if g is None else _load_checkpoint(g)

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> "RunReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_run(path: str | os.PathLike, *, live: bool = False) -> RunReader:
    """Open a run file for reading (see :class:`RunReader`)."""
    return RunReader(path, live=live)
