"""Identical results across numba / networkx / igraph, on random frames and LF_DEM's networks."""
from __future__ import annotations

import numpy as np
import pytest

from analysis_helpers import random_frames
from shearnet.analysis.backends import GraphBackend, NumbaBackend


@pytest.fixture(scope="module")
def rand():
    return [random_frames(n=300, T=6, seed=s) for s in (0, 1)]


@pytest.mark.parametrize("scope", [True, False])
def test_backends_identical_on_random_frames(all_backends, rand, scope):
    for fr in rand:
        ref = all_backends["numba"].analyze(fr, lcc_only=scope)
        assert ref.max_coreness.max() >= 2 and ref.percolating.any() and not ref.percolating.all()
        # the compiled batch against the frame-by-frame path on numba's own primitives
        GraphBackend.analyze(NumbaBackend(), fr, lcc_only=scope).assert_equal(ref)
        for name, be in all_backends.items():
            be.analyze(fr, lcc_only=scope).assert_equal(ref)


def test_assert_equal_detects_a_difference(all_backends, rand):
    a = all_backends["numba"].analyze(rand[0])
    b = all_backends["numba"].analyze(rand[0])
    b.coreness[3, 7] += 1
    with pytest.raises(AssertionError, match="coreness"):
        a.assert_equal(b)


def test_backends_identical_on_lfdem_frames(all_backends, lfdem_frames):
    ref = all_backends["numba"].analyze(lfdem_frames)
    for be in all_backends.values():
        be.analyze(lfdem_frames).assert_equal(ref)
        be.analyze(lfdem_frames, lcc_only=False).assert_equal(all_backends["numba"].analyze(lfdem_frames, lcc_only=False))


def test_lfdem_frames_reproduce_data_contact_numbers(lfdem_frames, lfdem_data):
    r = NumbaBackend().analyze(lfdem_frames)
    rows = [int(np.argmin(np.abs(lfdem_data[:, 1] - g))) for g in r.strain]
    assert np.allclose(lfdem_data[rows, 1], r.strain)
    # column 19: frictional contact number = 2 N_fric / N = Z, exactly (3 printed digits)
    np.testing.assert_allclose(r.Z, lfdem_data[rows, 18], atol=5e-4)
    assert r.Z.tolist() == [0.0, 2.716, 3.888, 3.824, 4.016]
    # column 18: every contact (states 1-3)
    for t, row in enumerate(rows):
        a, b = lfdem_frames.offsets[t], lfdem_frames.offsets[t + 1]
        assert 2 * np.count_nonzero(lfdem_frames.state[a:b] > 0) / 500 == pytest.approx(lfdem_data[row, 17], abs=5e-4)


def test_lfdem_reference_values(lfdem_frames):
    r = NumbaBackend().analyze(lfdem_frames)
    assert r.n.tolist() == [0.0, 0.816, 0.95, 0.936, 0.95]
    assert r.lcc_size.tolist() == [0, 403, 475, 466, 475]
    assert r.n_clusters.tolist() == [0, 3, 1, 2, 1]
    assert r.max_coreness.tolist() == [0, 2, 3, 3, 3]
    assert r.shell_size.tolist() == [[500, 0, 0, 0], [97, 39, 364, 0], [25, 13, 81, 381],
                                     [34, 10, 93, 363], [25, 14, 68, 393]]
    # README: at γ = 1 frictional Z ≈ 3.9 and a 3-core of ≈ 0.76 of the particles
    assert r.core_fraction[-1, 3] == pytest.approx(0.786)
    assert r.n_core_clusters[2:, 3].tolist() == [1, 1, 1]
    assert r.percolating[1:].all() and not r.percolating[0].any()
    assert r.molloy_reed[0] == 2.0
    # <Z_i^2> = 9558/500 from the degree histogram below
    assert r.molloy_reed[-1] == pytest.approx(1 + 19.116 / (2 * 4.016 - 19.116), rel=1e-12)
    assert r.molloy_reed_standard[-1] == pytest.approx(1 + 4.016**2 / (2 * 4.016 - 19.116), rel=1e-12)
    assert np.bincount(r.degree[-1]).tolist() == [25, 13, 40, 104, 127, 90, 72, 21, 6, 2]


def test_threaded_numba_equals_serial(rand):
    fr = rand[0]
    serial = NumbaBackend(threads=1).analyze(fr)
    be = NumbaBackend(threads=3)
    be.min_frames_per_thread = 2  # split 6 frames into 3 ranges
    assert be._n_threads(len(fr)) == 3
    be.analyze(fr).assert_equal(serial)
    np.testing.assert_array_equal(be.analyze(fr).core_cluster_frame, serial.core_cluster_frame)


def test_invalid_frame_reported_from_any_thread(rand):
    from shearnet.errors import InputFileError

    fr = rand[1]
    t = 4
    a = fr.offsets[t]
    fr2 = type(fr)(n=fr.n, box=fr.box, pairs=np.insert(fr.pairs, a, fr.pairs[a], axis=0),
                   state=np.insert(fr.state, a, 2), offsets=fr.offsets + (np.arange(len(fr.offsets)) > t),
                   strain=fr.strain, le_offset=fr.le_offset, positions=fr.positions)
    fr2.state[a + 1] = 2
    be = NumbaBackend(threads=2)
    be.min_frames_per_thread = 2
    for b in (be, NumbaBackend(threads=1)):
        with pytest.raises(InputFileError, match=f"frame {t} .*listed twice"):
            b.analyze(fr2)
