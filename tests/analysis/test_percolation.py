"""Percolation and extent of the largest cluster through the (Lees–Edwards) periodic images."""
from __future__ import annotations

import numpy as np
import pytest

from analysis_helpers import contact_pairs
from shearnet.analysis import analyze
from shearnet.analysis.frames import Frame
from shearnet.boundary.lees_edwards import wrap_positions

L = 10.0
BOX = np.array([L, L, L])


def chain_frame(points, offset=0.0, cut=1.2, shuffle_seed=None):
    """Particles at ``points`` (unwrapped), folded into the cell; contacts by distance."""
    pos = np.array(points, dtype=float)
    if shuffle_seed is not None:
        pos = pos[np.random.default_rng(shuffle_seed).permutation(len(pos))]
    pos = np.ascontiguousarray(pos)
    wrap_positions(pos, BOX, offset, np.empty((0, 3)), 0.0)
    pairs = contact_pairs(pos, BOX, offset, cut)
    return Frame(positions=pos, radii=np.full(len(pos), 0.5), box=BOX, pairs=pairs,
                 state=np.full(len(pairs), 2), le_offset=offset)


def line(n, start, step):
    return [np.asarray(start, float) + i * np.asarray(step, float) for i in range(n)]


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_closed_chain_percolates_along_its_axis(backend, axis):
    step = np.zeros(3)
    step[axis] = 1.0
    r = analyze(chain_frame(line(10, [5.2, 5.3, 5.4], step)), backend)
    expect = [False, False, False]
    expect[axis] = True
    assert r.percolating[0].tolist() == expect
    ext = np.zeros(3)
    ext[axis] = 1.0
    np.testing.assert_allclose(r.lcc_extent[0], ext, atol=1e-12)
    assert r.lcc_size[0] == 10


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_open_chain_crossing_the_boundary_does_not_percolate(backend, axis):
    step = np.zeros(3)
    step[axis] = 1.0
    start = np.array([5.2, 5.3, 5.4])
    start[axis] = 6.0  # runs from 6 through the face at 10 to 14 ≡ 4: crosses the boundary
    r = analyze(chain_frame(line(9, start, step)), backend)
    assert not r.percolating[0].any()
    ext = np.zeros(3)
    ext[axis] = 0.8
    np.testing.assert_allclose(r.lcc_extent[0], ext, atol=1e-12)


@pytest.mark.parametrize("offset", [0.0, 3.7, 6.1, 9.9])
def test_chain_closing_through_the_sheared_face_percolates_in_z(backend, offset):
    # a chain along z tilted by the shear: it meets its own image shifted by +offset in x
    pts = line(10, [2.0, 5.0, 0.5], [offset / L, 0.0, 1.0])
    f = chain_frame(pts, offset=offset, cut=1.45)
    assert len(f.pairs) == 10  # the closing contact exists only through the LE image
    r = analyze(f, backend)
    assert r.percolating[0].tolist() == [False, False, True]
    # in the frame sheared along the chain's own winding vector its x extent is zero
    np.testing.assert_allclose(r.lcc_extent[0], [0.0, 0.0, 1.0], atol=1e-9)


def test_tilted_chain_does_not_close_without_the_offset(backend):
    # the same tilted chain in an unsheared cell: the last bond is missing, no percolation
    offset = 3.7
    pts = line(10, [2.0, 5.0, 0.5], [offset / L, 0.0, 1.0])
    f = chain_frame(pts, offset=0.0)
    assert len(f.pairs) == 9
    r = analyze(f, backend)
    assert not r.percolating[0].any()
    np.testing.assert_allclose(r.lcc_extent[0], [offset * 0.9 / L, 0.0, 0.9], atol=1e-9)


def test_open_chain_across_sheared_face_has_physical_extent(backend):
    # an open chain along x that crosses the top face; its x extent is physical (0.5)
    offset = 4.2
    pts = line(6, [1.0, 5.0, 9.0], [1.0, 0.0, 0.4])
    r = analyze(chain_frame(pts, offset=offset), backend)
    assert r.lcc_size[0] == 6 and not r.percolating[0].any()
    np.testing.assert_allclose(r.lcc_extent[0], [0.5, 0.0, 0.2], atol=1e-9)


def test_diagonal_winding_is_z_only_and_x_needs_an_in_layer_image(backend):
    # a diagonal loop (1, 0, 1): connects to its image one cell up and one across — z only
    diag = line(10, [0.5, 2.0, 0.5], [1.0, 0.0, 1.0])
    r = analyze(chain_frame(diag, cut=1.5), backend)
    assert r.percolating[0].tolist() == [False, False, True]
    # add an x loop through the same cluster: now it also reaches its image in the same layer
    xline = line(10, [0.5, 2.0, 0.5], [1.0, 0.0, 0.0])[1:]
    r = analyze(chain_frame(diag + xline, cut=1.5), backend)
    assert r.lcc_size[0] == 19
    assert r.percolating[0].tolist() == [True, False, True]
    np.testing.assert_allclose(r.lcc_extent[0], [1.0, 0.0, 1.0])


def test_two_diagonal_loops_combine_into_x_percolation(backend):
    # windings (1,0,1) and (2,0,1) differ by (1,0,0): an image in the same layer
    a = line(10, [0.5, 2.0, 0.5], [1.0, 0.0, 1.0])
    b = line(10, [0.5, 2.0, 0.5], [2.0, 0.0, 1.0])[1:]
    r = analyze(chain_frame(a + b, cut=2.3), backend)
    assert r.percolating[0].tolist() == [True, False, True]


def test_results_do_not_depend_on_labels_or_offset_representation(backend):
    offset = 3.7
    pts = line(10, [2.0, 5.0, 0.5], [offset / L, 0.0, 1.0]) + line(4, [2.2, 6.0, 0.5], [0.0, 1.0, 0.0])
    base = analyze(chain_frame(pts, offset=offset), backend)
    for seed in (1, 2, 3):
        r = analyze(chain_frame(pts, offset=offset, shuffle_seed=seed), backend)
        assert r.percolating[0].tolist() == base.percolating[0].tolist()
        np.testing.assert_allclose(r.lcc_extent[0], base.lcc_extent[0], atol=1e-9)
    for shifted in (offset - L, offset + L):
        r = analyze(chain_frame(pts, offset=shifted), backend)
        assert r.percolating[0].tolist() == base.percolating[0].tolist() == [False, False, True]
        np.testing.assert_allclose(r.lcc_extent[0], base.lcc_extent[0], atol=1e-9)
    assert base.lcc_size[0] == 14
    assert base.lcc_extent[0, 1] == pytest.approx(0.4)


def test_sheet_percolates_in_two_directions(backend):
    pts = [[x + 0.5, y + 0.5, 5.0] for x in range(10) for y in range(10)]
    r = analyze(chain_frame(pts, cut=1.05), backend)
    assert r.percolating[0].tolist() == [True, True, False]
    np.testing.assert_allclose(r.lcc_extent[0], [1.0, 1.0, 0.0])


def test_only_the_largest_cluster_counts(backend):
    # a percolating chain of 10 along x and a larger compact non-percolating blob
    chain = line(10, [0.5, 1.0, 1.0], [1.0, 0.0, 0.0])
    blob = [[3 + 0.9 * i, 6 + 0.9 * j, 6 + 0.9 * k] for i in range(3) for j in range(2) for k in range(2)]
    r = analyze(chain_frame(chain + blob, cut=1.05), backend)
    assert r.lcc_size[0] == 12
    assert not r.percolating[0].any()
    np.testing.assert_allclose(r.lcc_extent[0], [0.18, 0.09, 0.09], atol=1e-9)
