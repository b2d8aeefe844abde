"""Rigidity against the 3-core and the LCC on the frames of study run files (issue 15 item 6,
docs/rigidity.md "On the study's frames").

    nice -n 10 .venv/bin/python study/rigidity_frames.py RUN.h5 [RUN.h5 ...] --out study/data/rigidity

For each run file (read only): the network analysis with the rigidity measures, once with every
contact constraining and once with the frictional contacts only, and writes
``<run>.csv`` — one row per frame: strain, Z (frictional) and Z_all (every contact), LCC,
2-core and 3-core fractions, max coreness, floppy modes / N, redundant / N, rigid clusters,
largest rigid fraction, its percolation, overlaps with the 3-core and the LCC, max constraint
coreness; ``_fric`` columns for the frictional-only rigidity — and ``<run>_lifetimes.csv`` (mean
membership lifetime, runs, persistence at lags of 0.1, 0.5 and 1 strain of the largest rigid
cluster, the LCC, the 2- and 3-cores). The CSVs are the committed
result; the run files are not needed to read them.
"""
from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from shearnet.analysis import Frames, NetworkAnalysis, NetworkResult
from shearnet.analysis.rigidity.frame import ALL_CONTACTS, FRICTIONAL_ONLY, RigidityOptions
from shearnet.analysis.rigidity.lifetimes import membership_lifetimes
from shearnet.analysis.rigidity.run import core_overlap, largest_rigid_member, run_lifetimes


def frame_table(frames: Frames, res: NetworkResult, res_f: NetworkResult) -> dict[str, np.ndarray]:
    """Per-frame columns from the analysis with every contact (``res``) and frictional only (``res_f``)."""
    N = res.N
    cf = res.core_fraction
    col = {"strain": res.strain, "Z": res.Z, "lcc_fraction": res.lcc_fraction,
           "core2_fraction": cf[:, 2] if cf.shape[1] > 2 else np.zeros(res.T),
           "core3_fraction": cf[:, 3] if cf.shape[1] > 3 else np.zeros(res.T),
           "max_coreness": res.max_coreness}
    lcc = res.coreness >= 1
    for sfx, r, states in (("", res, ALL_CONTACTS), ("_fric", res_f, FRICTIONAL_ONLY)):
        big = largest_rigid_member(r.rigid_cluster)
        ov = core_overlap(NetworkResult(N, r.volume, {**r.data, "coreness": res.coreness}, r.meta), 3)
        nb = big.sum(1)
        counted = np.array([np.isin(frames[t].state, states).sum() for t in range(len(frames))])
        col.update({
            f"Z_counted{sfx}": 2 * counted / N,
            f"floppy_per_particle{sfx}": r.floppy_modes / N, f"redundant_per_particle{sfx}": r.redundant / N,
            f"n_rigid_clusters{sfx}": r.n_rigid_clusters, f"largest_rigid_fraction{sfx}": r.largest_rigid_fraction,
            f"rigid_percolating_x{sfx}": r.rigid_percolating[:, 0].astype(int),
            f"rigid_percolating_y{sfx}": r.rigid_percolating[:, 1].astype(int),
            f"rigid_percolating_z{sfx}": r.rigid_percolating[:, 2].astype(int),
            f"core3_in_rigid{sfx}": ov["core_in_rigid"], f"rigid_in_core3{sfx}": ov["rigid_in_core"],
            f"rigid_in_lcc{sfx}": np.divide((big & lcc).sum(1), nb, out=np.full(r.T, np.nan), where=nb > 0),
            f"max_constraint_coreness{sfx}": r.max_constraint_coreness})
    return col


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default="study/data/rigidity")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for run in args.runs:
        t0 = time.perf_counter()
        frames = Frames.from_h5(run)
        res = NetworkAnalysis(rigidity=RigidityOptions(states=ALL_CONTACTS)).compute(frames).result
        res_f = NetworkAnalysis(rigidity=RigidityOptions(states=FRICTIONAL_ONLY)).compute(frames).result
        col = frame_table(frames, res, res_f)
        name = Path(run).stem
        with open(out / f"{name}.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(list(col))
            for t in range(res.T):
                w.writerow([_fmt(col[k][t]) for k in col])
        lt = run_lifetimes(res)  # largest rigid cluster (every contact), LCC, 3-core
        lt["core2"] = membership_lifetimes(res.coreness >= 2, res.strain)
        lt["rigid_fric"] = membership_lifetimes(largest_rigid_member(res_f.rigid_cluster), res.strain)
        with open(out / f"{name}_lifetimes.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["structure", "mean_lifetime", "runs", "uncensored", "P_0.1", "P_0.5", "P_1"])
            for key, l in lt.items():
                row = [key, _fmt(l.mean_lifetime), len(l.durations), int((~l.censored).sum())]
                for lag in (0.1, 0.5, 1.0):
                    i = int(np.argmin(np.abs(l.lag_strain - lag)))
                    row.append(_fmt(l.persistence[i]) if len(l.lag_strain) else "")
                w.writerow(row)
        print(f"{name}: {res.T} frames in {time.perf_counter() - t0:.0f} s -> {out / (name + '.csv')}")
    return 0


def _fmt(v) -> str:
    v = float(v)
    return "nan" if not np.isfinite(v) else f"{v:.6g}"


if __name__ == "__main__":
    raise SystemExit(main())
