"""``python kill_child.py ARGS...`` = ``shearnet ARGS...``, with every completed flush and
checkpoint of the run file reported on stdout (``flushed N_RHEO N_FRAMES N_CONTACTS``,
``checkpoint SEQ STRAIN``) so the parent knows what the file must hold when it kills us."""
from __future__ import annotations

import sys

from shearnet.io import hdf5

_flush = hdf5.RunWriter.flush
_checkpoint = hdf5.RunWriter.write_checkpoint


def flush(self) -> None:
    _flush(self)
    print(f"flushed {self._n_rheo} {self._n_frames} {self._n_contacts}", flush=True)


def write_checkpoint(self, strain, arrays, scalars) -> None:
    _checkpoint(self, strain, arrays, scalars)
    print(f"checkpoint {self._seq} {strain!r}", flush=True)


hdf5.RunWriter.flush = flush
hdf5.RunWriter.write_checkpoint = write_checkpoint

if __name__ == "__main__":
    from shearnet.cli import main

    sys.exit(main(sys.argv[1:]))
