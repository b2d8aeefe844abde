"""The (3,3) pebble game against the 2D rigidity-matrix rank (itself checked against the SVD in
test_matrix.py): exact where the game's genericity holds, and the documented failures."""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.analysis import Frame
from shearnet.analysis.rigidity import frame_rigidity
from shearnet.analysis.rigidity.pebble2d import pebble_rigidity
from shearnet.errors import ConfigError

BOX = np.array([60.0, 1.0, 60.0])


def patch(seed, p, rows=7, cols=8, jitter=0.08, reach=1.0, drop=0.15):
    """Jittered triangular patch of unit disks (finite: no periodic winding); neighbours closer
    than ``reach`` diameters become contacts of states 1, 2, 3 with probabilities ``p``."""
    rng = np.random.default_rng(seed)
    pts = np.array([[c + 0.5 * (r % 2), 0, r * np.sqrt(3) / 2] for r in range(rows) for c in range(cols)])
    pos = pts + rng.normal(0, jitter, pts.shape)
    pos[:, 1] = 0
    pos += [20, 0, 20]
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    i, j = np.nonzero(np.triu(d < reach, 1))
    keep = rng.uniform(size=len(i)) > drop
    pairs = np.stack([i[keep], j[keep]], 1)
    st = rng.choice([1, 2, 3], size=len(pairs), p=p)
    return Frame(positions=pos, radii=np.full(len(pos), 0.5), box=BOX, pairs=pairs, state=st)


def _same(f, variant):
    r = frame_rigidity(f, dim=2)
    pr = pebble_rigidity(f.n, f.pairs, f.state, variant=variant)
    return r, pr


def test_triangle_hand_count():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0.5, 0, np.sqrt(3) / 2]]) + 10
    f = Frame(positions=pos, radii=np.full(3, 0.5), box=BOX, pairs=[(0, 1), (1, 2), (0, 2)], state=[2, 2, 2])
    pr = pebble_rigidity(3, f.pairs, f.state)
    # 6 edges on 3 bodies: 9 − 6 = 3 = rigid motions of a finite body; rigid cluster of three
    assert (pr.rank, pr.redundant, pr.floppy_modes) == (6, 0, 1)
    assert list(pr.rigid_cluster) == [0, 0, 0] and not pr.overconstrained.any()
    # one pin alone: 2 bodies are not mutually rigid
    pr = pebble_rigidity(2, [(0, 1)], [2])
    assert (pr.rank, list(pr.rigid_cluster)) == (2, [-1, -1])


@pytest.mark.parametrize("seed", range(10))
def test_all_sticking_patches_exact(seed):
    # pins at the contact points only: the game's generic count is the matrix rank
    f = patch(seed, (0, 1, 0), reach=1.0 + 0.1 * (seed % 3))
    for variant in ("bodies", "joints"):
        r, pr = _same(f, variant)
        assert pr.rank == r.rank and pr.floppy_modes == r.floppy_modes
        assert pr.redundant == r.redundant
        np.testing.assert_array_equal(pr.rigid_cluster, r.rigid_cluster)


@pytest.mark.parametrize("seed", range(10))
def test_frictionless_patches_joints_exact(seed):
    # bars only: disks are joints (Laman's 2D count) plus free spins; the plain (3,3) game, which
    # lets bars through the centres stop spins, overcounts whenever a disk has ≥ 3 bars
    f = patch(seed, (0.5, 0, 0.5), reach=1.0 + 0.1 * (seed % 3))
    r, pr = _same(f, "joints")
    assert pr.rank == r.rank
    np.testing.assert_array_equal(pr.rigid_cluster, r.rigid_cluster)
    assert pebble_rigidity(f.n, f.pairs, f.state, variant="bodies").rank >= r.rank


def test_collinear_pins_defeat_the_game():
    # two disks pinned to each other, each held at its centre by two bars to a rigid base: the
    # three pins (centre, contact point, centre) are collinear by construction, so the pair
    # keeps one infinitesimal mode that the generic count misses (found in random patches)
    f = patch(28, (0.2, 0.5, 0.3), reach=1.0 + 0.1 * (28 % 3))
    sub = [(33, 34, 2), (33, 40, 2), (33, 41, 2), (34, 41, 3), (34, 42, 1), (40, 41, 2), (40, 49, 3),
           (41, 42, 2), (41, 49, 3), (41, 50, 3), (42, 50, 1), (49, 50, 2)]
    g = Frame(positions=f.positions, radii=f.radii, box=BOX, pairs=[s[:2] for s in sub],
              state=[s[2] for s in sub])
    r, pr = _same(g, "joints")
    assert (pr.rank, r.rank) == (18, 17)


def test_bad_variant():
    with pytest.raises(ConfigError, match="variant"):
        pebble_rigidity(2, [(0, 1)], [2], variant="x")
