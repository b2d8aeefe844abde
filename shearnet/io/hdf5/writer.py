"""Writing a run file: :class:`RunWriter` (layout: docs/format.md; the write ordering that
makes it crash-safe is in :mod:`.commit`)."""
from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ... import __version__
from ...errors import InputFileError, OutputError, ShearnetError, WriteFailedError
from ..sample import DEFAULT_STRESS_GROUPS, Checkpoint, FrameSample, RheologySample
from .commit import (checkpoint_group, commit_lengths, committed_lengths, early, flush_file, grow,
                     grow_gzip, load_checkpoint, reserve, set_attr, superblock_eoa_ok, write_checkpoint_slot)
from .layout import (CHECKPOINT_ATTRS, CHECKPOINT_SLOTS, COMMITTED, CONTACT_CHUNK, CONTACT_FIELDS, FORMAT,
                     FORMAT_VERSION, FRAME_SCALARS, MANIFEST, RHEOLOGY_CHUNK, RHEOLOGY_SCALARS, SEGMENT_ATTRS,
                     dataset_doc, file_version)
from .faults import abandon, holdings, in_place, is_disk_full, reason, rescue
from .lock import RunLock
from .stored_config import MISSING, config_json, jsonable, resume_difference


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
    ``may_change``
        with ``resume=True``: dotted keys (inside ``must_match``) that a resume may change;
        the changes are recorded in the root attribute ``resume_changes`` and the stored
        ``config`` becomes the new one.
    ``initial_checkpoint``
        ``(strain, arrays, scalars)`` of the starting state, written into a new file before
        it appears under its name: a run file is resumable from the moment it exists.

    A failed write (disk full, the file removed under the run, an I/O error) raises
    :class:`~shearnet.errors.WriteFailedError` naming the file, the strain and what the file
    still holds; the file is left as the last completed write made it and the lock released.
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
        may_change: Iterable[str] = (),
        particle_stress: bool = True,
        initial_checkpoint: tuple[float, Mapping[str, np.ndarray], Mapping[str, Any]] | None = None,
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
        self._config_json = config_json(config)  # before anything is touched
        self._strain = float(initial_checkpoint[0]) if initial_checkpoint else 0.0  # latest strain handed over
        self._cp_strain: float | None = None
        #: the changes of ``may_change`` keys this resume made (key -> [old, new])
        self.changes: dict[str, list[Any]] = {}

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
            with self._guard("resuming" if resume else "creating"):
                if resume:
                    self._open_resume(config, phi, force_unit, rate_in_force_units, must_match, may_change)
                else:
                    self._create(config, phi, force_unit, rate_in_force_units, initial_checkpoint)
        except BaseException:
            if self._h5 is not None:
                self._h5.close()
                self._h5 = None
            self._lock.release()
            raise
        self._last_flush = time.monotonic()

    # -- write failures ----------------------------------------------------------
    @contextmanager
    def _guard(self, doing: str) -> Iterator[None]:
        """Turn any failure of the file system or the HDF5 library inside the block into one
        :class:`WriteFailedError` (see :mod:`.faults`); our own errors pass unchanged."""
        try:
            yield
        except ShearnetError:
            raise
        except (OSError, RuntimeError) as exc:
            self._fail(f"{reason(exc)} while {doing} it", disk_full=is_disk_full(exc))

    def _fail(self, what: str, *, disk_full: bool = False, rescued: Path | None = None) -> None:
        h5, self._h5 = self._h5, None
        if h5 is not None:
            abandon(h5)
        self._rheo_buf.clear()
        self._frame_buf.clear()
        self._lock.release()
        where = rescued or self.path
        held = holdings(where)
        fix = "free some space" if disk_full else "fix the cause"
        again = (f"; {fix}, then continue with `shearnet run --resume {where}`"
                 if "checkpoint at" in held else "; start the run again")
        saved = f"; what it held was saved to {rescued}" if rescued else ""
        raise WriteFailedError(f"cannot write the run file {self.path} at strain {self._strain:.4g}: "
                               f"{what}{saved}; {held}{again}") from None

    def _check_in_place(self) -> None:
        """A run file removed (or replaced) under the run would take every later sample with
        it: stop, and put back what the open file holds."""
        if not in_place(self._h5, self.path):
            self._fail("the file was removed or replaced while the run was writing it",
                       rescued=rescue(self._h5, self.path))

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

    def _create(self, config, phi, force_unit, rate, initial_checkpoint=None) -> None:
        # Built under a temporary name and renamed into place once complete (os.replace is
        # atomic): a kill during creation never leaves a half-made RUN.h5 (measured: "bad
        # object header version number" on open), and --overwrite keeps the old file (whose
        # lock is ours) until the new one is ready.
        tmp = self.path.with_name(f".{self.path.name}.creating-{os.getpid()}")
        try:
            self._create_at(tmp, config, phi, force_unit, rate)
            if initial_checkpoint is not None:
                self._write_checkpoint(*initial_checkpoint)
            self._h5.close()
            self._h5 = None
            os.replace(tmp, self.path)
        except BaseException:
            if self._h5 is not None:
                abandon(self._h5)  # a failed creation may have failed writing: write nothing more
                self._h5 = None
            tmp.unlink(missing_ok=True)
            raise
        self._h5 = self._h5open("r+")
        self._cache_datasets()
        self._patch_eoa = superblock_eoa_ok(self._h5)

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
        a["resume_changes"] = "[]"
        for name in SEGMENT_ATTRS:  # set by begin_segment (progress and ETA of a live run)
            a[name] = 0.0
        f.create_group("particles").create_dataset("radius", data=self.radius)

        rh = f.create_group("rheology")
        for name, dt in RHEOLOGY_SCALARS:
            rh.create_dataset(name, (0,), dtype=dt, maxshape=(None,), chunks=(RHEOLOGY_CHUNK,),
                              dcpl=early())
        for name in ["stress"] + [f"stress_{g}" for g in self.groups]:
            rh.create_dataset(name, (0, 6), dtype="f8", maxshape=(None, 6),
                              chunks=(RHEOLOGY_CHUNK // 4, 6), dcpl=early())
        rh.attrs[COMMITTED] = 0

        fr = f.create_group("frames")
        for name in FRAME_SCALARS:
            fr.create_dataset(name, (0,), dtype="f8", maxshape=(None,), chunks=(RHEOLOGY_CHUNK,),
                              dcpl=early())
        N = self.N

        def per_frame() -> dict:  # a fresh creation list per dataset (h5py fills it in)
            return dict(compression="gzip", compression_opts=1) if self._gzip else dict(dcpl=early())

        fr.create_dataset("positions", (0, N, 3), dtype="f8", maxshape=(None, N, 3),
                          chunks=(1, N, 3), **per_frame())
        for name in self._ps_names():
            fr.create_dataset(name, (0, N, 6), dtype="f8", maxshape=(None, N, 6),
                              chunks=(1, N, 6), **per_frame())
        fr.attrs[COMMITTED] = 0
        ct = fr.create_group("contacts")
        for name, dt, tail in CONTACT_FIELDS:
            ct.create_dataset(name, (0, *tail), dtype=dt, maxshape=(None, *tail),
                              chunks=(CONTACT_CHUNK, *tail), dcpl=early())
        ct.create_dataset("offsets", (0,), dtype="i8", maxshape=(None,),
                          chunks=(RHEOLOGY_CHUNK,), dcpl=early())
        grow(ct["offsets"], 0, np.zeros(1, np.int64))
        ct.attrs[COMMITTED] = 0
        cp = f.create_group("checkpoint")
        for name in CHECKPOINT_SLOTS:
            g = cp.create_group(name)
            for attr in CHECKPOINT_ATTRS:
                g.attrs[attr] = 0.0 if attr == "strain" else 0
            g.create_dataset(MANIFEST, (0,), dtype="u1", maxshape=(None,), chunks=(4096,),
                             dcpl=early())
        for gname in ("particles", "rheology", "frames", "frames/contacts"):  # files describe themselves
            for name, ds in f[gname].items():
                doc = dataset_doc(f"{gname}/{name}", str(force_unit)) if isinstance(ds, h5py.Dataset) else None
                if doc is not None:
                    ds.attrs["units"], ds.attrs["description"] = doc
        self._n_rheo = self._n_frames = self._n_contacts = 0
        self._seq = 0
        f.flush()

    def _open_resume(self, config, phi, force_unit, rate, must_match, may_change) -> None:
        f = self._h5 = self._h5open("r+")
        self._patch_eoa = superblock_eoa_ok(self._h5)
        reserve(f.id, whole=True)  # space for holes an abandoned write may have left
        try:
            file_version(f, self.path)
        except InputFileError as exc:
            raise OutputError(f"cannot resume: {exc}") from None
        stored = json.loads(f.attrs["config"])
        new = json.loads(self._config_json)
        diff, self.changes = resume_difference(stored, new, must_match, may_change)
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
        g = checkpoint_group(f)
        if g is None:
            raise OutputError(
                f"cannot resume {self.path}: it holds no complete checkpoint "
                "(the run was killed before its first checkpoint; start it again with --overwrite)"
            )
        cp = load_checkpoint(g)
        self._seq = int(g.attrs["seq"])
        self.with_particle_stress = "particle_stress" in f["frames"]
        committed = committed_lengths(f)
        if any(c < n for c, n in zip(committed, (cp.n_rheology, cp.n_frames, cp.n_contacts))):
            raise OutputError(f"cannot resume {self.path}: samples before the checkpoint are missing")
        self._add_missing_rheology(f, cp.n_rheology, str(force_unit))
        self._cache_datasets()
        self._truncate(cp.n_rheology, cp.n_frames, cp.n_contacts)
        set_attr(f, "closed_cleanly", 0)
        set_attr(f, "resume_count", int(f.attrs["resume_count"]) + 1)
        if self.changes:
            self._record_changes(f, cp.strain, int(f.attrs["resume_count"]))
        self._h5flush(True)
        self.checkpoint = cp
        self._strain = self._cp_strain = cp.strain

    def _add_missing_rheology(self, f: h5py.File, n_rows: int, force_unit: str) -> None:
        """A file written before a ``/rheology`` column existed (``kn``, ``kt``) gains it on
        resume, NaN (not recorded) over the rows before the checkpoint, with its attributes."""
        rh = f["rheology"]
        for name, dt in RHEOLOGY_SCALARS:
            if name in rh:
                continue
            ds = rh.create_dataset(name, (0,), dtype=dt, maxshape=(None,), chunks=(RHEOLOGY_CHUNK,), dcpl=early())
            grow(ds, 0, np.full(n_rows, np.nan if np.dtype(dt).kind == "f" else 0, dtype=dt))
            ds.attrs["units"], ds.attrs["description"] = dataset_doc(f"rheology/{name}", force_unit)

    def _record_changes(self, f: h5py.File, strain: float, count: int) -> None:
        """The settings this resume changed, appended to ``resume_changes`` (JSON list of
        ``{"resume", "strain", "changed": {key: [old, new]}}``); ``config`` becomes the new one."""
        log = json.loads(f.attrs.get("resume_changes", "[]"))
        log.append({"resume": count, "strain": strain, "changed": self.changes})
        if "resume_changes" in f.attrs:
            set_attr(f, "resume_changes", json.dumps(log))
        else:  # a file written before the attribute existed
            f.attrs["resume_changes"] = json.dumps(log)
        set_attr(f, "config", self._config_json)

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
        fmt = lambda v: "<absent>" if v is MISSING else repr(v)  # noqa: E731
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
        commit_lengths({"rheology": f["rheology"], "frames": f["frames"], "frames/contacts": ct},
                       n_rheo, n_frames, n_contacts)
        self._n_rheo, self._n_frames, self._n_contacts = n_rheo, n_frames, n_contacts

    def begin_segment(self, target_strain: float) -> None:
        """Record where this run (or resume) starts and where it goes — wall time, strain,
        end strain — for the progress and time to finish that ``shearnet info`` reports."""
        self._check_open()
        values = {"segment_started": time.time(), "segment_start_strain": float(self._strain),
                  "target_strain": float(target_strain)}
        with self._guard("writing to"):
            for name, v in values.items():
                if name in self._h5.attrs:
                    set_attr(self._h5, name, v)
                else:  # a file written before these attributes existed
                    self._h5.attrs[name] = v
            self._h5flush(False)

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
        self._strain = float(sample.strain)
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
    def _h5flush(self, fsync: bool) -> None:
        flush_file(self._h5, self._patch_eoa, fsync)

    def flush(self) -> None:
        """Write the buffered samples and commit them (two-phase, see module docstring)."""
        self._check_open()
        if not self._rheo_buf and not self._frame_buf:
            self._last_flush = time.monotonic()
            return
        self._check_in_place()
        with self._guard("writing samples to"):
            self._flush()

    def _flush(self) -> None:
        n_rheo, n_frames, n_contacts = self._n_rheo, self._n_frames, self._n_contacts
        # phase 1: data
        if self._rheo_buf:
            rows, ds = self._rheo_buf, self._ds
            for name, dt in RHEOLOGY_SCALARS:
                if f"rheology/{name}" in ds:  # a file of an older version may lack a column (shear_strain)
                    grow(ds[f"rheology/{name}"], n_rheo, np.array([getattr(r, name) for r in rows], dtype=dt))
            grow(ds["rheology/stress"], n_rheo, np.stack([r.stress for r in rows]))
            zero = np.zeros(6)
            for g in self.groups:
                grow(ds[f"rheology/stress_{g}"], n_rheo,
                     np.stack([r.group_stress.get(g, zero) for r in rows]))
            n_rheo += len(rows)
        if self._frame_buf:
            rows, ds = self._frame_buf, self._ds
            for name in FRAME_SCALARS:
                grow(ds[f"frames/{name}"], n_frames, np.array([getattr(r, name) for r in rows]))
            put = grow_gzip if self._gzip else grow
            put(ds["frames/positions"], n_frames, np.stack([r.positions for r in rows]))
            zero = np.zeros((self.N, 6))
            for name in self._ps_names():
                g = name[len("particle_stress_"):] if name != "particle_stress" else "total"
                put(ds[f"frames/{name}"], n_frames,
                    np.stack([r.particle_stress.get(g, zero) for r in rows]))
            counts = np.array([r.pairs.shape[0] for r in rows], dtype=np.int64)
            grow(ds["frames/contacts/pairs"], n_contacts, np.concatenate([r.pairs for r in rows]))
            grow(ds["frames/contacts/state"], n_contacts, np.concatenate([r.state for r in rows]))
            grow(ds["frames/contacts/normal_force"], n_contacts, np.concatenate([r.normal_force for r in rows]))
            grow(ds["frames/contacts/offsets"], n_frames + 1, n_contacts + np.cumsum(counts))
            n_frames += len(rows)
            n_contacts += int(counts.sum())
        self._h5flush(self.fsync)
        # phase 2: commit
        commit_lengths(self._grp, n_rheo, n_frames, n_contacts)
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
                               "scalars": jsonable(dict(scalars))})
        self.flush()
        self._check_in_place()
        with self._guard("writing a checkpoint to"):
            self._write_checkpoint(strain, arrays, scalars, manifest)

    def _write_checkpoint(self, strain: float, arrays: Mapping[str, np.ndarray], scalars: Mapping[str, Any],
                          manifest: str | None = None) -> None:
        arrays = {k: np.asarray(v) for k, v in arrays.items()}
        if manifest is None:
            manifest = json.dumps({"arrays": {k: list(v.shape) for k, v in arrays.items()},
                                   "scalars": jsonable(dict(scalars))})
        self._strain = float(strain)
        write_checkpoint_slot(self._h5, self._patch_eoa, self._seq + 1, strain, arrays, manifest,
                              (self._n_rheo, self._n_frames, self._n_contacts))
        self._seq += 1
        self._cp_strain = float(strain)

    def write_results(self, group: str, arrays: Mapping[str, np.ndarray]) -> None:
        """Replace the group ``/group`` by ``arrays``, each dataset with the ``units`` and
        ``description`` of the layout table; results derived at the end of a run (``/oscillatory``),
        like ``/analysis``: a resumed run writes them anew."""
        self.flush()
        self._check_in_place()
        with self._guard(f"writing /{group} to"):
            f = self._h5
            if group in f:
                del f[group]
            g = f.create_group(group)
            unit = str(f.attrs["force_unit"])
            for name, v in arrays.items():
                ds = g.create_dataset(name, data=np.asarray(v))
                doc = dataset_doc(f"{group}/{name}", unit)
                if doc is not None:
                    ds.attrs["units"], ds.attrs["description"] = doc
            self._h5flush(True)

    def close(self) -> None:
        """Flush, mark the file closed cleanly, close it and release the lock. A no-op on a
        closed writer, also after a failed write (the file was then abandoned)."""
        if self._h5 is None:
            return
        try:
            self.flush()
            self._check_in_place()
            with self._guard("closing"):
                set_attr(self._h5, "closed_cleanly", 1)
                self._h5flush(True)
        finally:
            if self._h5 is not None:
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
