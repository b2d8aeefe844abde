"""Compact copies of a sweep's finished points, small enough to commit (e.g. study/data/NAME/).

    python -m shearnet.sweep.compact SWEEP_OUT study/data/NAME

Each point keeps what the figures and intervals need — the run attributes and configuration,
``/rheology`` (every sample), ``/analysis`` (every per-frame network measure, per-particle
degree and coreness), the per-frame scalars of ``/frames`` — and drops positions, per-particle
stresslets, the contact lists and the checkpoint; ``/snapshot`` keeps the positions of the one
frame the coreness snapshot (Figs. 10–11) draws. The copies open with ``shearnet.io.hdf5.open_run``
(root attribute ``compact``: asking for a dropped frame array is a clear error), and
``shearnet figures study/data/NAME`` works on the folder. Re-running updates changed points only.
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import h5py
import numpy as np

from ..io.hdf5.layout import COMMITTED
from .driver import read_index
from .point import paths, write_json

#: per-frame scalar series of /frames that are kept
FRAME_SCALARS = ("strain", "time", "shear_rate", "le_offset")
GZ = {"compression": "gzip", "compression_opts": 6, "shuffle": True}


def _copy(src: h5py.Group, dst: h5py.Group) -> None:
    for k, v in src.attrs.items():
        dst.attrs[k] = v
    for name, obj in src.items():
        if isinstance(obj, h5py.Group):
            _copy(obj, dst.create_group(name))
            continue
        data = obj[()]
        if data.dtype.kind in "iu" and data.size and data.min() >= -128 and data.max() < 128:
            data = data.astype(np.int8)  # degrees, coreness, labels
        d = dst.create_dataset(name, data=data, **(GZ if data.size > 16 else {}))
        for k, v in obj.attrs.items():
            d.attrs[k] = v


def snapshot_frame(f: h5py.File, discard: float) -> int:
    """The frame after the transient with the largest top core and coreness (the choice of
    shearnet.plots.data.snapshot)."""
    a = f["analysis"]
    score = a["f_k"][()][:, -1] + a["max_coreness"][()]
    score[a["strain"][()] < discard] = -np.inf
    return int(np.argmax(score)) if np.isfinite(score).any() else len(score) - 1


def compact_point(src: Path, dst: Path, discard: float = 1.0) -> None:
    tmp = dst.with_suffix(".h5.tmp")
    with h5py.File(src, "r") as f, h5py.File(tmp, "w") as g:
        for k, v in f.attrs.items():
            g.attrs[k] = v
        g.attrs["compact"] = "shearnet.sweep.compact: no positions, stresslets or contact lists; /snapshot keeps one frame"
        for grp in ("particles", "rheology", "analysis"):
            if grp in f:
                _copy(f[grp], g.create_group(grp))
        fr = g.create_group("frames")
        for k, v in f["frames"].attrs.items():
            fr.attrs[k] = v
        for k in FRAME_SCALARS:
            if k in f["frames"]:
                fr.create_dataset(k, data=f["frames"][k][()])
        n = int(f["frames"].attrs[COMMITTED])
        c = fr.create_group("contacts")
        c.attrs[COMMITTED] = 0
        c.create_dataset("offsets", data=np.zeros(n + 1, np.int64))
        if "analysis" in f and n:
            t = snapshot_frame(f, discard)
            s = g.create_group("snapshot")
            s.attrs["frame"] = t
            s.create_dataset("positions", data=f["frames/positions"][t].astype(np.float32), **GZ)
    tmp.replace(dst)


def compact_sweep(src: str | Path, dest: str | Path, log=print) -> list[dict]:
    """Compact every finished point of the sweep folder ``src`` into ``dest``; return their index rows.

    The index of ``dest`` lists every planned point (unfinished ones without a file), so a
    partial study says how far it got."""
    src, dest = Path(src), Path(dest)
    idx = read_index(src)
    (dest / "points").mkdir(parents=True, exist_ok=True)
    kept = []
    for row in idx["points"]:
        h5 = src / row["file"]
        if row.get("status") != "done" or not h5.exists():
            continue
        out = dest / row["file"]
        if not out.exists() or out.stat().st_mtime < h5.stat().st_mtime:
            compact_point(h5, out, float(idx["sweep"].get("discard_strain", 1.0)))
            log(f"{row['id']}: {h5.stat().st_size / 1e6:.1f} MB -> {out.stat().st_size / 1e6:.2f} MB")
        res = paths(src, row["id"])["result"]
        if res.exists():
            shutil.copyfile(res, paths(dest, row["id"])["result"])
        kept.append(row)
    write_json(dest / "index.json", {**idx, "compact": f"{len(kept)} finished points compacted by shearnet.sweep.compact"})
    log(f"{dest}: {len(kept)} of {len(idx['points'])} points")
    return kept


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python -m shearnet.sweep.compact SWEEP_OUT DEST")
        return 2
    compact_sweep(argv[0], argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
