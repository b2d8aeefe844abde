"""Benchmarks of the rigidity analysis of a frame (issue 15, docs/rigidity.md).

* N = 500 thickened: the LF_DEM reference frames at γ = 0.5, 1 (every contact counted; matrix
  about 2900 × 3000), rank + null samples + rigid clusters + percolation, after JIT; the dense
  SVD of the same matrix once for comparison;
* N = 10^4: the γ = 1 frame tiled 4 × 5 in x and y (exact: the Lees–Edwards offset acts along
  z only), one frame.

Run: ``python -m pytest benchmarks/test_bench_rigidity.py --benchmark-enable -m ""`` (set
``OPENBLAS_NUM_THREADS=1`` on a loaded machine: the dense tail is LAPACK's).
"""
from __future__ import annotations

import glob

import numpy as np
import pytest

from shearnet.analysis.frames import Frame, Frames
from shearnet.analysis.kernels import edge_separations
from shearnet.analysis.rigidity import frame_rigidity

from _scenes import LFDEM_REFERENCE

REF = str(LFDEM_REFERENCE / "lfdem-clm-N500")


@pytest.fixture(scope="module")
def frames() -> Frames:
    return Frames.from_lfdem(glob.glob(f"{REF}/par_*")[0], glob.glob(f"{REF}/int_*")[0])


def tiled(f: Frame, nx: int, ny: int) -> Frame:
    """``f`` repeated nx × ny times along x and y, contacts rewired to the right copies."""
    L = f.box
    m = len(f.pairs)
    sep = np.empty((m, 3))
    ei, ej = np.ascontiguousarray(f.pairs[:, 0]), np.ascontiguousarray(f.pairs[:, 1])
    edge_separations(m, ei, ej, f.positions, f.box, f.le_offset, sep)
    tiles = [(a, b) for a in range(nx) for b in range(ny)]
    pos = np.concatenate([f.positions + [a * L[0], b * L[1], 0] for a, b in tiles])
    pairs = []
    for c, (a, b) in enumerate(tiles):
        y = f.positions[ei] + [a * L[0], b * L[1], 0] + sep
        # undo the z crossing with the offset, then read the tile of j's copy
        nz = np.round((y[:, 2] - f.positions[ej, 2]) / L[2])
        dx = y[:, 0] - nz * f.le_offset - f.positions[ej, 0]
        ta = np.mod(np.round(dx / L[0]), nx).astype(int)
        tb = np.mod(np.round((y[:, 1] - f.positions[ej, 1]) / L[1]), ny).astype(int)
        pairs.append(np.stack([c * f.n + ei, (ta * ny + tb) * f.n + ej], 1))
    return Frame(positions=pos, radii=np.tile(f.radii, len(tiles)), box=[nx * L[0], ny * L[1], L[2]],
                 pairs=np.concatenate(pairs), state=np.tile(f.state, len(tiles)), le_offset=f.le_offset)


@pytest.mark.parametrize("t", [2, 4])
def test_bench_frame_n500(benchmark, frames, t):
    benchmark.group = "rigidity frame N=500 thickened"
    f = frames[t]
    frame_rigidity(f)  # JIT
    r = benchmark.pedantic(frame_rigidity, args=(f,), rounds=5, warmup_rounds=1)
    benchmark.extra_info.update(rows=r.n_rows, rank=r.rank, floppy=r.floppy_modes, redundant=r.redundant,
                                largest_rigid_fraction=r.largest_rigid_fraction)
    assert r.rigid_percolating.all()


def test_bench_dense_svd_n500(benchmark, frames):
    from tests.rigidity.oracle import dense_matrix  # the test oracle, for the comparison only

    benchmark.group = "rigidity frame N=500 thickened"
    A, _ = dense_matrix(frames[4])
    s = benchmark.pedantic(np.linalg.svd, args=(A,), kwargs={"compute_uv": False}, rounds=1)
    assert (s > 1e-9 * s[0]).sum() == frame_rigidity(frames[4]).rank


def test_bench_frame_n10000(benchmark, frames):
    benchmark.group = "rigidity frame N=10^4"
    big = tiled(frames[4], 4, 5)
    r = benchmark.pedantic(frame_rigidity, args=(big,), rounds=1, warmup_rounds=0)
    small = frame_rigidity(frames[4])
    benchmark.extra_info.update(rows=r.n_rows, rank=r.rank, floppy=r.floppy_modes,
                                largest_rigid_fraction=r.largest_rigid_fraction)
    assert r.n_rows == 20 * small.n_rows
    assert r.rigid_percolating.all()
