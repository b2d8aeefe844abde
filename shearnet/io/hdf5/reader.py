"""Reading a run file: :class:`RunReader` / :func:`open_run` (layout: docs/format.md).
Every array is cut to the committed lengths of the writer's last completed flush."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ...errors import InputFileError
from ..sample import Checkpoint, FrameSample
from .commit import checkpoint_group, committed_lengths, load_checkpoint
from .layout import file_version
from .lock import RunLock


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
            self.format_version = file_version(self._f, self.path)
        except BaseException:
            self._f.close()
            raise
        f = self._f
        self.n_rheology, self.n_frames, self.n_contacts = committed_lengths(f)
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

    @property
    def compact(self) -> bool:
        """A compact study copy (shearnet.sweep.compact): per-frame arrays other than the scalar
        series were dropped."""
        return "compact" in self._f.attrs

    def _require_full(self, what: str) -> None:
        if self.compact:
            raise InputFileError(f"{self.path} is a compact study copy ({self._f.attrs['compact']}): "
                                 f"it holds no {what}; use the full run file")

    def contacts(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(pairs, state, normal_force)`` of frame ``index``."""
        self._require_full("contact lists")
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
        self._require_full("frame positions")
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
        g = checkpoint_group(self._f)
        return None if g is None else load_checkpoint(g)

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> "RunReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_run(path: str | os.PathLike, *, live: bool = False) -> RunReader:
    """Open a run file for reading (see :class:`RunReader`)."""
    return RunReader(path, live=live)
