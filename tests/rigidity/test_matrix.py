"""Rigidity of a frame (3D and 2D matrix): hand-counted frameworks, the dense-SVD oracle on
random and LF_DEM frames, invariance under relabelling and the Lees–Edwards image."""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.analysis import Frame
from shearnet.analysis.rigidity import frame_rigidity
from shearnet.errors import ConfigError, InputFileError
from tests.rigidity.conftest import random_frame
from tests.rigidity.oracle import dense_matrix, oracle_clusters, svd_counts

BOX = np.array([40.0, 40.0, 40.0])
A = 1.0


def frame_of(pos, pairs, state, radii=None, box=BOX, offset=0.0):
    pos = np.asarray(pos, float) + 10.0  # away from the faces
    radii = np.full(len(pos), A) if radii is None else np.asarray(radii, float)
    return Frame(positions=pos, radii=radii, box=box, pairs=np.asarray(pairs).reshape(-1, 2),
                 state=np.asarray(state), le_offset=offset)


TET = np.array([[0, 0, 0], [2, 0, 0], [1, np.sqrt(3), 0], [1, 1 / np.sqrt(3), 2 * np.sqrt(2 / 3)]])
TET_PAIRS = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]


def test_free_pair():
    r = frame_rigidity(frame_of([[0, 0, 0], [3, 0, 0]], [], []))
    assert (r.rank, r.floppy_modes, r.redundant, r.n_rigid_clusters) == (0, 9, 0, 0)
    assert list(r.rigid_cluster) == [-1, -1]


def test_sliding_pair_one_constraint():
    r = frame_rigidity(frame_of([[0, 0, 0], [2, 0, 0]], [(0, 1)], [3]))
    assert (r.rank, r.floppy_modes, r.redundant, r.n_rigid_clusters) == (1, 8, 0, 0)


def test_sticking_pair_rotations_rolling_and_twist():
    # 12 − 3 constraints − 3 translations = 6: three rigid rotations of the pair, two rolling
    # modes and one twist; rolling and twisting break rigidity, so no rigid cluster
    f = frame_of([[0, 0, 0], [2, 0, 0]], [(0, 1)], [2])
    r = frame_rigidity(f)
    assert (r.rank, r.floppy_modes, r.redundant, r.n_rigid_clusters) == (3, 6, 0, 0)
    # rolling friction removes the two rolling modes, not the twist
    r = frame_rigidity(f, rolling=True)
    assert (r.rank, r.floppy_modes, r.redundant, r.n_rigid_clusters) == (5, 4, 0, 0)


def test_sticking_pair_lever_radius_same_rank():
    f = frame_of([[0, 0, 0], [1.9, 0, 0]], [(0, 1)], [2])  # overlapping
    assert frame_rigidity(f, lever="radius").floppy_modes == frame_rigidity(f).floppy_modes == 6


@pytest.mark.parametrize("k", [2, 3, 5])
def test_straight_sticking_chain(k):
    pos = [[2.0 * i, 0, 0] for i in range(k)]
    r = frame_rigidity(frame_of(pos, [(i, i + 1) for i in range(k - 1)], [2] * (k - 1)))
    # each contact pins the next sphere's translation: 3(k−1) independent rows
    assert (r.rank, r.floppy_modes, r.redundant, r.n_rigid_clusters) == (3 * (k - 1), 3 * k, 0, 0)


@pytest.mark.parametrize("k", [3, 4, 6])
def test_sticking_ring(k):
    # planar ring of touching spheres: 3k rows, independent (no self-stress: force and torque
    # balance on a sphere with two contacts forces f ∥ n_a − n_b, incompatible around the ring)
    R = A / np.sin(np.pi / k)
    pos = [[R * np.cos(2 * np.pi * i / k), R * np.sin(2 * np.pi * i / k), 0] for i in range(k)]
    pairs = [(i, (i + 1) % k) for i in range(k)]
    r = frame_rigidity(frame_of(pos, pairs, [2] * k))
    assert (r.rank, r.floppy_modes, r.redundant) == (3 * k, 3 * k - 3, 0)
    assert r.n_rigid_clusters == 0  # Z = 2 < 4: internal modes remain


def test_sticking_tetrahedron_is_rigid():
    # 4 ball-jointed bodies: 24 − 18 = 6 = 3 translations + 3 rotations of the cluster
    r = frame_rigidity(frame_of(2 * A * TET / 2, TET_PAIRS, [2] * 6))
    assert (r.rank, r.floppy_modes, r.redundant) == (18, 3, 0)
    assert list(r.rigid_cluster) == [0, 0, 0, 0]
    assert r.largest_rigid_size == 4 and not r.rigid_percolating.any()


def test_double_tetrahedron_redundant():
    # a fifth sphere sticking to one face: 9 more rows for 6 more dof, all rigid: 3 redundant
    apex = TET[:3].mean(0) - (TET[3] - TET[:3].mean(0))
    pos = np.vstack([TET, apex])
    pairs = TET_PAIRS + [(0, 4), (1, 4), (2, 4)]
    r = frame_rigidity(frame_of(pos, pairs, [2] * 9))
    assert (r.rank, r.floppy_modes, r.redundant) == (24, 3, 3)
    assert list(r.rigid_cluster) == [0] * 5


def test_sliding_tetrahedron_spins():
    # six bars on four centres: a rigid bar tetrahedron, but every sphere spins freely
    r = frame_rigidity(frame_of(TET, TET_PAIRS, [3] * 6))
    assert (r.rank, r.floppy_modes, r.redundant, r.n_rigid_clusters) == (6, 15, 0, 0)


def test_frictional_only_option():
    f = frame_of(TET, TET_PAIRS, [2, 2, 2, 2, 2, 1])
    assert frame_rigidity(f).rank == 16
    assert frame_rigidity(f, states=(2, 3)).rank == 15


def test_2d_triangle_patch():
    # 2D disks (3 dof): a sticking triangle is rigid (9 − 6 = 3 = 2 translations + rotation)
    pos = np.array([[0, 0, 0], [2, 0, 0], [1, 0, np.sqrt(3)]])
    r = frame_rigidity(frame_of(pos, [(0, 1), (1, 2), (0, 2)], [2] * 3), dim=2)
    assert (r.rank, r.floppy_modes, r.redundant) == (6, 1, 0)
    assert list(r.rigid_cluster) == [0, 0, 0]
    # a fourth disk sticking to two of them: 4 more rows for 3 dof, one redundant
    pos4 = np.vstack([pos, [[1, 0, -np.sqrt(3)]]])
    r = frame_rigidity(frame_of(pos4, [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3)], [2] * 5), dim=2)
    assert (r.rank, r.floppy_modes, r.redundant) == (9, 1, 1)
    # frictionless triangle: bars hold the centres, the three disks spin
    r = frame_rigidity(frame_of(pos, [(0, 1), (1, 2), (0, 2)], [1] * 3), dim=2)
    assert (r.rank, r.floppy_modes, r.redundant, r.n_rigid_clusters) == (3, 4, 0, 0)


def test_bad_input():
    f = frame_of(TET, TET_PAIRS, [2] * 6)
    with pytest.raises(ConfigError, match="lever"):
        frame_rigidity(f, lever="x")
    with pytest.raises(ConfigError, match="states"):
        frame_rigidity(f, states=(4,))
    g = Frame(positions=None, radii=np.ones(4), box=BOX, pairs=TET_PAIRS, state=[2] * 6)
    with pytest.raises(InputFileError, match="positions"):
        frame_rigidity(g)


def _check_against_oracle(f, dim=3, states=(1, 2, 3), rolling=False):
    r = frame_rigidity(f, dim=dim, states=states, rolling=rolling)
    A_, seps = dense_matrix(f, states=states, dim=dim, rolling=rolling)
    d = 6 if dim == 3 else 3
    rank, nullity, gap = svd_counts(A_, d * f.n)
    assert gap > 1e6  # the oracle's own decision is unambiguous
    assert r.rank == rank
    assert r.floppy_modes == nullity - (3 if dim == 3 else 2)
    assert r.redundant == A_.shape[0] - rank
    assert r.rank_margin > 1e6
    np.testing.assert_array_equal(r.rigid_cluster, oracle_clusters(f, A_, seps, dim=dim))
    return r


@pytest.mark.parametrize("seed", range(8))
def test_random_frames_match_svd(seed):
    f = random_frame(seed, n=36, reach=1.25 + 0.05 * (seed % 3))
    _check_against_oracle(f)


@pytest.mark.parametrize("seed", range(3))
def test_random_frames_match_svd_rolling_frictional(seed):
    f = random_frame(100 + seed, n=30, reach=1.3)
    _check_against_oracle(f, states=(2, 3), rolling=True)


@pytest.mark.parametrize("seed", range(6))
def test_random_2d_frames_match_svd(seed):
    f = random_frame(200 + seed, n=40, box=(9.0, 1.0, 9.0), reach=1.2, dim=2)
    _check_against_oracle(f, dim=2)


def _lfdem_slab(frames, t, xmax):
    """The particles of an LF_DEM frame with x < xmax and the contacts among them (a dense
    sub-packing small enough for the SVD oracle)."""
    f = frames[t]
    keep = f.positions[:, 0] < xmax
    idx = np.full(f.n, -1)
    idx[keep] = np.arange(keep.sum())
    sel = keep[f.pairs[:, 0]] & keep[f.pairs[:, 1]]
    return Frame(positions=f.positions[keep], radii=f.radii[keep], box=f.box, pairs=idx[f.pairs[sel]],
                 state=f.state[sel], le_offset=f.le_offset)


@pytest.mark.parametrize("t", [1, 4])
def test_lfdem_slab_matches_svd(lfdem_frames, t):
    r = _check_against_oracle(_lfdem_slab(lfdem_frames, t, 5.0))
    assert r.n_rows > 250


@pytest.mark.slow
@pytest.mark.parametrize("t", [1, 2, 3, 4])
def test_lfdem_full_frames_match_svd(lfdem_frames, t):
    _check_against_oracle(lfdem_frames[t])


def test_lfdem_counts_pinned(lfdem_frames):
    # measured with this code and checked against the SVD oracle (slow test above): γ = 0.25, 1
    r1 = frame_rigidity(lfdem_frames[1])
    r4 = frame_rigidity(lfdem_frames[4])
    assert (r1.rank, r1.redundant, r1.floppy_modes) == (2013, 0, 984)
    assert (r4.rank, r4.redundant, r4.floppy_modes) == (2749, 174, 248)


def test_relabelling_and_image_invariance(lfdem_frames):
    f = lfdem_frames[4]
    r = frame_rigidity(f)
    perm = np.random.default_rng(3).permutation(f.n)
    inv = np.argsort(perm)
    pairs = inv[f.pairs][:, ::-1]  # new labels, and every pair listed the other way round
    g = Frame(positions=f.positions[perm], radii=f.radii[perm], box=f.box, pairs=pairs,
              state=f.state, le_offset=f.le_offset)
    rg = frame_rigidity(g)
    assert (rg.rank, rg.redundant, rg.floppy_modes) == (r.rank, r.redundant, r.floppy_modes)
    assert rg.largest_rigid_size == r.largest_rigid_size
    np.testing.assert_array_equal(rg.rigid_percolating, r.rigid_percolating)
    # same partition: map new labels back to the old particles
    same = rg.rigid_cluster[inv]
    for c in range(r.n_rigid_clusters):
        assert len(set(same[r.rigid_cluster == c])) == 1
    np.testing.assert_array_equal(same < 0, r.rigid_cluster < 0)
    # Lees–Edwards offset δ → δ + L_x is the same cell
    h = Frame(positions=f.positions, radii=f.radii, box=f.box, pairs=f.pairs, state=f.state,
              le_offset=f.le_offset + f.box[0])
    rh = frame_rigidity(h)
    np.testing.assert_array_equal(rh.rigid_cluster, r.rigid_cluster)
    assert (rh.rank, rh.floppy_modes) == (r.rank, r.floppy_modes)
    np.testing.assert_array_equal(rh.rigid_percolating, r.rigid_percolating)
