"""Constraint-counting cores: hand cases, numba against the literal pruning (networkx) and
igraph's multigraph coreness on random and LF_DEM networks."""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.analysis.rigidity.cores import (constraint_core_numbers, constraint_cores_igraph,
                                              constraint_cores_pruning, constraint_weights)
from shearnet.errors import InputFileError


def test_weights():
    np.testing.assert_array_equal(constraint_weights([1, 2, 3]), [1, 3, 1])
    np.testing.assert_array_equal(constraint_weights([1, 2, 3], dim=2), [1, 2, 1])


def test_hand_cases():
    # a sticking triangle: every particle has 3 + 3 = 6 constraints
    ei, ej = np.array([0, 1, 0]), np.array([1, 2, 2])
    np.testing.assert_array_equal(constraint_core_numbers(3, ei, ej, [3, 3, 3]), [6, 6, 6])
    # with one sliding side: 0 and 2 have 4, 1 has 6 -> 4-core holds all three
    np.testing.assert_array_equal(constraint_core_numbers(3, ei, ej, [3, 3, 1]), [4, 4, 4])
    # a pendant sliding contact to particle 3 and an isolated particle 4
    ei2, ej2 = np.array([0, 1, 0, 2]), np.array([1, 2, 2, 3])
    np.testing.assert_array_equal(constraint_core_numbers(5, ei2, ej2, [3, 3, 3, 1]), [6, 6, 6, 1, 0])
    with pytest.raises(InputFileError, match="self-contact"):
        constraint_core_numbers(3, np.array([0, 1]), np.array([1, 1]), [1, 1])


@pytest.mark.parametrize("seed", range(6))
def test_backends_agree_random(seed):
    rng = np.random.default_rng(seed)
    n = 300
    m = int(n * (1.5 + seed))
    e = set()
    while len(e) < m:
        a, b = rng.integers(0, n, 2)
        if a != b:
            e.add((min(a, b), max(a, b)))
    e = np.array(sorted(e))
    w = constraint_weights(rng.choice([1, 2, 3], size=len(e)), dim=3 if seed % 2 else 2)
    ref = constraint_cores_pruning(n, e[:, 0], e[:, 1], w)
    got = constraint_core_numbers(n, e[:, 0], e[:, 1], w)
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(constraint_cores_igraph(n, e[:, 0], e[:, 1], w), ref)
    assert ref.max() > 3


def test_backends_agree_lfdem(lfdem_frames):
    for t in range(len(lfdem_frames)):
        f = lfdem_frames[t]
        w = constraint_weights(f.state)
        ref = constraint_cores_pruning(f.n, f.pairs[:, 0], f.pairs[:, 1], w)
        np.testing.assert_array_equal(constraint_core_numbers(f.n, f.pairs[:, 0], f.pairs[:, 1], w), ref)
        np.testing.assert_array_equal(constraint_cores_igraph(f.n, f.pairs[:, 0], f.pairs[:, 1], w), ref)
    # γ = 1 (checked by both references above): no 12-core (isostatic count 2 × 6 dof would
    # need it for every particle); the 9-core (three sticking contacts each) holds 360 of 500
    f = lfdem_frames[4]
    c = constraint_core_numbers(f.n, f.pairs[:, 0], f.pairs[:, 1], constraint_weights(f.state))
    assert c.max() == 9 and (c == 9).sum() == 360
