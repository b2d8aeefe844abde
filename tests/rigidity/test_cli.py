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


def test_scene_rigidity_needs_the_network_analysis(tmp_path):
    import pytest

    from shearnet.config import default_config, merge
    from shearnet.errors import ConfigError
    from shearnet.runner import run_config

    cfg = merge(default_config(), {"system": {"N": 20, "phi": 0.3, "seed": 1}, "run": {"strain": 0.01},
                                   "analysis": {"network": False, "rigidity": True}})
    with pytest.raises(ConfigError, match="rigidity = true needs network = true"):
        run_config(cfg, tmp_path / "r.h5")
    assert not (tmp_path / "r.h5").exists()
    with pytest.raises(ConfigError, match=r"\[analysis\] rigidity_contacts must be one of 'all', 'frictional'"):
        merge(default_config(), {"analysis": {"network": True, "rigidity": True, "rigidity_contacts": "some"}})
