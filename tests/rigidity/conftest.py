from __future__ import annotations

import glob
from pathlib import Path

import numpy as np
import pytest

from shearnet.analysis import Frame, Frames

DATA = Path(__file__).resolve().parents[1] / "data" / "lfdem" / "lfdem-clm-N500"


@pytest.fixture(scope="session")
def lfdem_frames() -> Frames:
    par = glob.glob(str(DATA / "par_*.dat"))[0]
    int_ = glob.glob(str(DATA / "int_*.dat"))[0]
    return Frames.from_lfdem(par, int_)


def random_frame(seed, n=40, box=(7.0, 6.0, 7.0), offset=2.3, reach=1.15, p_state=(0.2, 0.5, 0.3),
                 dim=3):
    """Random bidisperse spheres in a sheared periodic box; pairs closer than ``reach``·(a_i + a_j)
    become contacts of random states 1, 2, 3 (every kind of rank deficiency shows up)."""
    rng = np.random.default_rng(seed)
    box = np.array(box, float)
    pos = rng.uniform(0, 1, (n, 3)) * box
    if dim == 2:
        pos[:, 1] = 0.0
    radii = np.where(rng.uniform(size=n) < 0.5, 0.5, 0.7)
    pairs = []
    from tests.rigidity.oracle import min_image
    for i in range(n):
        for j in range(i + 1, n):
            d = min_image(pos[j] - pos[i], box, offset)
            if dim == 2:
                d[1] = 0
            if np.linalg.norm(d) < reach * (radii[i] + radii[j]):
                pairs.append((i, j))
    pairs = np.array(pairs, np.int64).reshape(-1, 2)
    state = rng.choice([1, 2, 3], size=len(pairs), p=p_state).astype(np.int8)
    return Frame(positions=pos, radii=radii, box=box, pairs=pairs, state=state, le_offset=offset)
