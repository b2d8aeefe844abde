"""Helper for tests/io/test_hdf5.py: deterministic samples, and a writer process to kill.

Run as ``python crash_child.py MODE PATH [options]``; it prints ``ready`` once the file is
created, then one line per completed flush (``flushed N_RHEO N_FRAMES N_CONTACTS``) or
checkpoint (``checkpoint SEQ``), and loops until killed (or until ``--until``).
The expected content of every row is a pure function of its index, so the parent can
check every committed row of a killed run.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from shearnet.io.hdf5 import RunWriter
from shearnet.io.sample import FrameSample, RheologySample

N = 16
GROUPS = ("hydro", "contact", "dashpot", "repulsion")
CONFIG = {"system": {"N": N, "phi": 0.5, "seed": 7}, "run": {"strain": 1e9}}


def writer_kwargs() -> dict:
    return dict(config=CONFIG, radius=1.0 + 0.4 * (np.arange(N) % 2), box=(9.0, 9.0, 9.0),
                phi=0.5, force_unit="cl", rate_in_force_units=0.1)


def rheology_row(i: int) -> RheologySample:
    return RheologySample(
        strain=0.01 * i, time=0.1 * i, shear_rate=0.1, viscosity=1.0 + i,
        stress=i + np.arange(6.0),
        group_stress={g: 100.0 * k + i + np.arange(6.0) for k, g in enumerate(GROUPS)},
        N1=-float(i), N2=0.5 * i, pressure=2.0 * i, pressure_contact=3.0 * i,
        min_gap=1e-3 * i, max_tangential_stretch=0.25 * i, contacts_per_particle=0.1 * i,
        frictional_contacts_per_particle=0.05 * i, n_interactions=3 * i, dt_mean=1e-4 * (i + 1),
    )


def n_contacts(j: int) -> int:
    return (j * 37) % 61  # 0 for frame 0, and now and then


def frame_row(j: int) -> FrameSample:
    m = n_contacts(j)
    k = np.arange(m)
    return FrameSample(
        strain=0.01 * j, time=0.1 * j, shear_rate=0.1, le_offset=0.09 * j,
        positions=j + np.arange(N * 3.0).reshape(N, 3) / 1000.0,
        particle_stress={g: j + 10.0 * s + np.arange(N * 6.0).reshape(N, 6)
                         for s, g in enumerate(("total",) + GROUPS)},
        pairs=np.stack([k % N, (k + j) % N + N], axis=1).astype(np.int32),
        state=(1 + (k + j) % 3).astype(np.int8),
        normal_force=j + 1e-3 * k,
    )


def checkpoint_payload(seq: int, size: int) -> tuple[float, dict, dict]:
    arrays = {"positions": np.full((size, 3), float(seq)),
              "history": np.full(size // 2, seq, dtype=np.int64),
              "state": np.full(size // 4, seq % 3, dtype=np.int8)}
    scalars = {"seq": seq, "rng": {"state": 2**100 + seq, "inc": 12345}, "dt": 1e-4 / 3}
    return 0.1 * seq, arrays, scalars


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["samples", "checkpoint"])
    ap.add_argument("path")
    ap.add_argument("--flush-every", type=int, default=5)
    ap.add_argument("--checkpoint-every", type=int, default=0)
    ap.add_argument("--size", type=int, default=20000)
    ap.add_argument("--until", type=int, default=-1)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--compression", default=None)
    args = ap.parse_args(argv)
    out = sys.stdout
    w = RunWriter(args.path, **writer_kwargs(), overwrite=not args.resume, resume=args.resume,
                  flush_interval=None, compression=args.compression)
    i = j = 0
    seq = 0
    if w.checkpoint is not None:
        i, j, seq = (w.checkpoint.scalars[k] for k in ("i", "j", "seq"))
    print("ready", flush=True)
    if args.mode == "checkpoint":
        while args.until < 0 or seq < args.until:
            seq += 1
            w.write_checkpoint(*checkpoint_payload(seq, args.size))
            print(f"checkpoint {seq}", file=out, flush=True)
        w.close()
        return
    while args.until < 0 or i < args.until:
        w.append_rheology(rheology_row(i))
        i += 1
        if i % 2 == 0:  # one frame every second rheology row
            w.append_frame(frame_row(j))
            j += 1
        if i % args.flush_every == 0:
            w.flush()
            print(f"flushed {w._n_rheo} {w._n_frames} {w._n_contacts}", file=out, flush=True)
        if args.checkpoint_every and i % args.checkpoint_every == 0:
            seq += 1
            w.write_checkpoint(0.01 * i, {"x": np.full(10, i)}, {"i": i, "j": j, "seq": seq})
            print(f"checkpoint {seq} {i} {j}", file=out, flush=True)
    w.close()


if __name__ == "__main__":
    main()


# --------------------------------------------------------------------------- checks
def check_samples_file(path) -> dict:
    """Open a (possibly killed) run file with plain h5py and check every committed row.

    Returns the committed lengths and whether the raw dataset lengths of each group agree.
    Raises AssertionError on any inconsistency.
    """
    import h5py

    with h5py.File(path, "r") as f:
        rh, fr, ct = f["rheology"], f["frames"], f["frames/contacts"]
        T = int(rh.attrs["n_committed"])
        F = int(fr.attrs["n_committed"])
        M = int(ct.attrs["n_committed"])
        raw_rh = {k: ds.shape[0] for k, ds in rh.items()}
        raw_fr = {k: ds.shape[0] for k, ds in fr.items() if isinstance(ds, h5py.Dataset)}
        raw_ct = {k: ds.shape[0] for k, ds in ct.items() if k != "offsets"}
        assert min(raw_rh.values()) >= T and min(raw_fr.values()) >= F
        assert min(raw_ct.values()) >= M and ct["offsets"].shape[0] >= F + 1
        for t in [0, T // 2, T - 1] if T else []:
            exp = rheology_row(t)
            for name in ("strain", "time", "viscosity", "N1", "n_interactions", "dt_mean"):
                assert rh[name][t] == getattr(exp, name), (name, t)
            assert np.array_equal(rh["stress"][t], exp.stress)
            assert np.array_equal(rh["stress_repulsion"][t], exp.group_stress["repulsion"])
        assert np.array_equal(rh["strain"][:T], 0.01 * np.arange(T))
        assert np.array_equal(rh["viscosity"][:T], 1.0 + np.arange(T))
        off = ct["offsets"][: F + 1]
        assert off[0] == 0 and off[-1] == M
        assert np.array_equal(np.diff(off), [n_contacts(j) for j in range(F)])
        assert np.array_equal(fr["strain"][:F], 0.01 * np.arange(F))
        pairs, state, fn = ct["pairs"][:M], ct["state"][:M], ct["normal_force"][:M]
        for j in range(F):
            exp = frame_row(j)
            lo, hi = off[j], off[j + 1]
            assert np.array_equal(pairs[lo:hi], exp.pairs)
            assert np.array_equal(state[lo:hi], exp.state)
            assert np.array_equal(fn[lo:hi], exp.normal_force)
        for j in [0, F - 1] if F else []:
            exp = frame_row(j)
            assert np.array_equal(fr["positions"][j], exp.positions)
            assert np.array_equal(fr["particle_stress"][j], exp.particle_stress["total"])
            assert np.array_equal(fr["particle_stress_dashpot"][j], exp.particle_stress["dashpot"])
    agree = (len(set(raw_rh.values())) == 1 and len(set(raw_fr.values())) == 1
             and len(set(raw_ct.values())) == 1)
    return {"T": T, "F": F, "M": M, "raw_agree": agree, "raw_T": raw_rh["strain"]}


def check_checkpoint_file(path, size: int):
    """Return the seq of the checkpoint a reader picks (asserting it is complete and exact)."""
    from shearnet.io.hdf5 import open_run

    with open_run(path) as r:
        cp = r.checkpoint()
    if cp is None:
        return 0
    seq = cp.scalars["seq"]
    strain, arrays, scalars = checkpoint_payload(seq, size)
    assert cp.strain == strain
    assert cp.scalars == scalars
    assert set(cp.arrays) == set(arrays)
    for k, a in arrays.items():
        assert cp.arrays[k].dtype == a.dtype and np.array_equal(cp.arrays[k], a), k
    return seq
