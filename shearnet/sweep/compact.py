"""Compact copies of a sweep's finished points, small enough to commit (e.g. study/data/NAME/).

    python -m shearnet.sweep.compact SWEEP_OUT study/data/NAME [--commit] [--watch MINUTES]

Each point keeps what the figures and intervals need — the run attributes and configuration,
``/rheology`` (every sample), ``/analysis`` (every per-frame network measure, per-particle
degree and coreness), the per-frame scalars of ``/frames`` — and drops positions, per-particle
stresslets, the contact lists and the checkpoint; ``/snapshot/k2``, ``/snapshot/k3`` keep the positions
of the frames the coreness snapshots (Figs. 10 and 11) draw. The copies open with ``shearnet.io.hdf5.open_run``
(root attribute ``compact``: asking for a dropped frame array is a clear error), and
``shearnet figures study/data/NAME`` works on the folder. Re-running updates changed points only,
and a later session's sweep merges into the folder (its earlier points stay): a study continues
across sessions with ``shearnet sweep SPEC --out runs/NAME --done study/data/NAME`` (docs/study.md).
"""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import h5py
import numpy as np

from ..io.hdf5.layout import COMMITTED
from ..analysis.run import averaging_start
from .budget import is_deferred
from .driver import read_index
from .point import paths, read_json, write_json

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


#: the cores of the snapshots (Figs. 10 and 11) whose frames a compact copy keeps
SNAPSHOT_CORES = (2, 3)


def snapshot_frame(f_k: np.ndarray, max_coreness: np.ndarray, strain: np.ndarray, discard: float, k: int) -> int | None:
    """The frame after the transient whose largest coreness is exactly ``k`` with the largest
    k-core (then f_k[:, k] is the k-core fraction): the frame of the k-core snapshot
    (shearnet.plots.data.snapshot). None if no frame has maximum coreness k."""
    if f_k.shape[1] <= k:
        return None
    ok = (np.asarray(strain) >= discard - 1e-12) & (np.asarray(max_coreness) == k)
    if not ok.any():
        return None
    score = np.where(ok, f_k[:, k], -np.inf)
    return int(np.argmax(score))


def compact_point(src: Path, dst: Path, discard: float = 1.0) -> None:
    tmp = dst.with_suffix(".h5.tmp")
    with h5py.File(src, "r") as f, h5py.File(tmp, "w") as g:
        for k, v in f.attrs.items():
            g.attrs[k] = v
        g.attrs["compact"] = "shearnet.sweep.compact: no positions, stresslets or contact lists; /snapshot keeps the snapshot frames"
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
            a = f["analysis"]
            s = g.create_group("snapshot")
            for k in SNAPSHOT_CORES:
                t = snapshot_frame(a["f_k"][()], a["max_coreness"][()], a["strain"][()],
                                   averaging_start(float(np.max(f["rheology/strain"][()])), discard), k)
                if t is not None:
                    sk = s.create_group(f"k{k}")
                    sk.attrs["frame"] = t
                    sk.create_dataset("positions", data=f["frames/positions"][t].astype(np.float32), **GZ)
    tmp.replace(dst)


def compact_sweep(src: str | Path, dest: str | Path, log=print) -> list[dict]:
    """Compact every finished point of the sweep folder ``src`` into ``dest``; return their index rows.

    The index of ``dest`` lists every planned point of ``src`` (unfinished ones without a file),
    so a partial study says how far it got, and is merged with the one already there: a point
    compacted by an earlier session keeps its row and file unless ``src`` finished it anew
    (then its row and file are replaced); finished points only the old index lists stay. Rows are sorted by (label, φ, γ̇, seed)."""
    src, dest = Path(src), Path(dest)
    idx = read_index(src)
    before = read_json(dest / "index.json") or {}
    old = {r["id"]: r for r in before.get("points", [])}
    (dest / "points").mkdir(parents=True, exist_ok=True)
    kept, rows = [], []
    for row in idx["points"]:
        h5 = src / row["file"]
        prev = old.pop(row["id"], None)
        if row.get("status") != "done" or not h5.exists():
            if prev is not None and prev.get("status") == "done" and (dest / prev["file"]).exists():
                rows.append(prev)  # finished in an earlier session (not run again now)
            elif row.get("status") == "done":  # committed elsewhere (--done): not in this folder
                rows.append({**row, "status": "pending", "error": f"finished in {row.get('committed', src)}, "
                                                                  "not compacted here"})
            else:
                rows.append(row)
            continue
        out = dest / row["file"]
        res, res_dest = paths(src, row["id"])["result"], paths(dest, row["id"])["result"]
        # a point re-run from the start (e.g. to a longer strain) replaces its copy even if older on disk
        new_run = (read_json(res) or {}).get("finished_at") != (read_json(res_dest) or {}).get("finished_at")
        if not out.exists() or out.stat().st_mtime < h5.stat().st_mtime or new_run:
            compact_point(h5, out, float(idx["sweep"].get("discard_strain", 1.0)))
            log(f"{row['id']}: {h5.stat().st_size / 1e6:.1f} MB -> {out.stat().st_size / 1e6:.2f} MB")
        if res.exists():
            shutil.copyfile(res, res_dest)
        kept.append(row)
        rows.append(row)
    rows += [r for r in old.values() if r.get("status") == "done" and (dest / r["file"]).exists()]
    # one fixed order (not the session's run order, which --first changes) and no rewrite when only
    # the sweep's timestamp moved: a watcher's commits are then the points that changed
    rows.sort(key=lambda r: (str(r.get("label", "")), float(r.get("phi", 0)), float(r.get("rate", 0)),
                             int(r.get("seed", 0)), r["id"]))
    n_done = sum(r.get("status") == "done" and (dest / r["file"]).exists() for r in rows)
    new = {**idx, "points": rows, "compact": f"{n_done} finished points compacted by shearnet.sweep.compact"}
    same = (json.dumps({**before, "updated": None}, sort_keys=True, default=str)  # as text: NaN == NaN
            == json.dumps({**new, "updated": None}, sort_keys=True, default=str))
    if not same:
        write_json(dest / "index.json", new)
    log(f"{dest}: {n_done} of {len(rows)} points ({len(kept)} from {src})")
    return kept


def commit_folder(dest: str | Path) -> list[str] | None:
    """``git add`` and ``git commit`` the folder ``dest`` alone (other staged or changed files of
    the repository are left as they are) when anything in it changed; returns the ids of the
    points whose copies the commit holds ([] for the index alone), None when nothing changed."""
    import subprocess

    dest = Path(dest).resolve()

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=dest, check=True, capture_output=True, text=True).stdout

    git("add", "--", ".")
    changed = [ln[3:] for ln in git("status", "--porcelain", "--", ".").splitlines()]
    if not changed:
        return None
    ids = sorted({Path(f).name[:-3] for f in changed if f.endswith(".h5")})
    what = f"{len(ids)} point{'s' if len(ids) != 1 else ''} ({', '.join(ids)})" if ids else "index"
    git("commit", "-q", "-m", f"{dest.name}: {what}, compacted by shearnet.sweep.compact", "--", ".")
    return ids


def sweep_settled(src: str | Path) -> bool:
    """No point of the sweep folder is still to run in this session: every row done or failed,
    or left for later by ``--end-by``."""
    return all(r.get("status") in ("done", "failed") or is_deferred(r) for r in read_index(src)["points"])


def main(argv: list[str]) -> int:
    import argparse
    import time

    ap = argparse.ArgumentParser(prog="python -m shearnet.sweep.compact",
                                 description="Compact the finished points of a sweep folder into DEST "
                                             "(study/data/NAME), merging with what DEST holds.")
    ap.add_argument("src", metavar="SWEEP_OUT")
    ap.add_argument("dest", metavar="DEST")
    ap.add_argument("--commit", action="store_true", help="git-commit DEST (DEST alone) when it changed")
    ap.add_argument("--watch", type=float, metavar="MINUTES",
                    help="repeat every MINUTES until no point is left to run in this session, seen twice one "
                         "interval apart (a study beside a running sweep: each finished point is kept as "
                         "soon as it is compacted)")
    a = ap.parse_args(argv)
    if a.watch is not None and not a.watch > 0:
        ap.error(f"--watch must be > 0 minutes, got {a.watch}")
    settled_rounds = 0
    while True:
        compact_sweep(a.src, a.dest)
        if a.commit:
            try:
                ids = commit_folder(a.dest)
                print("nothing new to commit" if ids is None else f"committed {', '.join(ids) or 'the index'}")
            except Exception as exc:  # noqa: BLE001 - a busy index.lock, say: try again next round
                print(f"commit failed ({exc}); the next round tries again")
        # settled twice, one interval apart: a watcher started beside a sweep that is just
        # starting reads the previous session's index (all done or deferred) until the sweep
        # rewrites it, and would otherwise stop before the session's first point
        settled_rounds = settled_rounds + 1 if sweep_settled(a.src) else 0
        if a.watch is None or settled_rounds >= 2:
            return 0
        time.sleep(60 * a.watch)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
