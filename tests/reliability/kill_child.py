"""``python kill_child.py ARGS...`` = ``shearnet ARGS...``, with every completed flush and
checkpoint of the run file reported on stdout (``opened``, ``flushed N_RHEO N_FRAMES N_CONTACTS``,
``checkpoint SEQ STRAIN``) so the parent knows what the file must hold when it kills us.

Environment switches for the tests that need a death at an exact place or a real write error:
``SHEARNET_TEST_EXIT_AFTER_OPEN=1`` dies (``os._exit(137)``, like SIGKILL: nothing more is
written) as soon as the run file exists; ``SHEARNET_TEST_EXIT_AT_OFFGRID_CHECKPOINT=D`` dies
right after the first checkpoint whose strain is not a multiple of ``D`` (a wall-clock
checkpoint between two output instants); ``SHEARNET_TEST_FSIZE=BYTES`` caps the size of every
file this process writes (``RLIMIT_FSIZE``: writes beyond fail with ``EFBIG``, a real kernel
write error where no small file system can be mounted).
"""
from __future__ import annotations

import math
import os
import resource
import signal
import sys

from shearnet.io import hdf5

_init = hdf5.RunWriter.__init__
_flush = hdf5.RunWriter.flush
_checkpoint = hdf5.RunWriter.write_checkpoint


def init(self, *args, **kwargs) -> None:
    _init(self, *args, **kwargs)
    print("opened", flush=True)
    if os.environ.get("SHEARNET_TEST_EXIT_AFTER_OPEN"):
        os._exit(137)


def flush(self) -> None:
    _flush(self)
    print(f"flushed {self._n_rheo} {self._n_frames} {self._n_contacts}", flush=True)


def write_checkpoint(self, strain, arrays, scalars) -> None:
    _checkpoint(self, strain, arrays, scalars)
    print(f"checkpoint {self._seq} {strain!r}", flush=True)
    grid = float(os.environ.get("SHEARNET_TEST_EXIT_AT_OFFGRID_CHECKPOINT", 0))
    if grid and abs(strain / grid - round(strain / grid)) > 1e-6 and not math.isclose(strain, 0.0):
        os._exit(137)


hdf5.RunWriter.__init__ = init
hdf5.RunWriter.flush = flush
hdf5.RunWriter.write_checkpoint = write_checkpoint

if __name__ == "__main__":
    if os.environ.get("SHEARNET_TEST_FSIZE"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of death by signal
        limit = int(os.environ["SHEARNET_TEST_FSIZE"])
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    from shearnet.cli import main

    sys.exit(main(sys.argv[1:]))
