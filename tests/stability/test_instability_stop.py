"""An unstable run stops with one clear message and keeps its last good state."""
import h5py
import pytest

from shearnet.cli import main
from shearnet.io.hdf5 import open_run

SCENE = """
[system]
N = 60
phi = 0.58
seed = 2
[flow]
rate = 0.5
unit = "cl"
[contact]
model = "critical_load"
kn = "20cl"
kt = "10cl"
[run]
strain = 0.5
sample_interval = 0.01
frame_interval = 0.01
max_overlap = 0.05
"""


def test_soft_contacts_stop_with_overlap_message_and_last_good_checkpoint(tmp_path, capsys):
    cfg = tmp_path / "soft.toml"
    cfg.write_text(SCENE)
    out = tmp_path / "soft.h5"
    rc = main(["run", str(cfg), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "exceeds the 5 % limit at strain" in err and "increase kn or decrease disp_max" in err
    # the message names the three keys, a stiffer kn (an estimate, in the user's units) and the
    # max_overlap that would have passed: with it the same run gets past the strain where it stopped
    import re

    assert "[integrator] disp_max" in err, err
    kn = re.search(r'\[contact\] kn ≈ "([0-9.e+]+)cl" \(now \'20cl\'', err)
    assert kn and float(kn.group(1)) > 20, err
    limit = re.search(r"\[run\] max_overlap = ([0-9.]+)", err)
    assert limit and float(limit.group(1)) > 0.05, err
    assert "Traceback" not in err
    stop = float(re.search(r"limit at strain ([0-9.]+)", err).group(1))
    ok = tmp_path / "ok.toml"
    ok.write_text(SCENE.replace("max_overlap = 0.05", f"max_overlap = {limit.group(1)}")
                  .replace("strain = 0.5", f"strain = {stop + 0.005:.4g}"))
    assert main(["run", str(ok), "--out", str(tmp_path / "ok.h5"), "--quiet"]) == 0
    with open_run(out) as rd:
        cp = rd.checkpoint()
        strain = rd.rheology("strain")
    assert cp is not None
    # the checkpoint is the last sample instant before the failure, and that sample is stored
    assert cp.strain == pytest.approx(strain[-1], abs=1e-9)
    assert 0 < cp.strain < 0.5
    with h5py.File(out, "r") as f:  # the file opens with plain h5py
        assert f["rheology/viscosity"].shape[0] >= 1
