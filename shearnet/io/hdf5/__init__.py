"""The HDF5 run file: :class:`RunWriter`, :class:`RunReader` / :func:`open_run`.

Modules: :mod:`.layout` (format, datasets, version), :mod:`.commit` (the write ordering that
makes the file crash-safe), :mod:`.writer`, :mod:`.reader`, :mod:`.lock` (one writer per file),
:mod:`.stored_config` (the configuration stored in the file, the resume comparison), :mod:`.info`
(what a file holds, for ``shearnet info``), :mod:`.faults` (surviving a failed write).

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
from .info import run_info
from .layout import FORMAT, FORMAT_VERSION, RHEOLOGY_SCALARS
from .lock import RunLock
from .reader import RunReader, open_run
from .stored_config import config_difference
from .writer import RunWriter

__all__ = ["FORMAT", "FORMAT_VERSION", "RHEOLOGY_SCALARS", "RunLock", "RunReader", "RunWriter",
           "config_difference", "open_run", "run_info"]
