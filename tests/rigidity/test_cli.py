"""``shearnet analyze --lfdem PAR INT --out OUT.h5 --rigidity``."""
from __future__ import annotations

import glob

import h5py
import numpy as np

from shearnet.cli import main
from tests.rigidity.conftest import DATA


def test_analyze_lfdem_rigidity(tmp_path, capsys):
    par, int_ = glob.glob(str(DATA / "par_*.dat"))[0], glob.glob(str(DATA / "int_*.dat"))[0]
    out = tmp_path / "a.h5"
    assert main(["analyze", "--lfdem", par, int_, "--out", str(out), "--rigidity",
                 "--rigidity-states", "frictional"]) == 0
    assert "rigidity (3D, contacts (2, 3))" in capsys.readouterr().out
    with h5py.File(out, "r") as h:
        g = h["analysis"]
        assert "Z" in g and "coreness" in g  # the network analysis is written as before
        np.testing.assert_array_equal(g["floppy_modes"][()], [2997, 1040, 256, 313, 256])
        assert list(g.attrs["rigidity_states"]) == [2, 3]
        assert g["rigid_cluster"].shape == (5, 500) and "mean_largest_rigid_fraction" in g["stats"].attrs
        assert g["constraint_coreness"].shape == (5, 500)
        assert set(g["lifetimes"]) == {"rigid", "lcc", "core3"}
    # without --overwrite an existing /analysis is kept (the network analysis' own rule)
    assert main(["analyze", "--lfdem", par, int_, "--out", str(out), "--rigidity"]) == 2
