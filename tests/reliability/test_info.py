"""``shearnet info RUN.h5`` (issue 16, item 3): what a run file holds, read independently with
plain h5py, and for a live run its progress and time to finish; ``--json`` for scripts."""
from __future__ import annotations

import json
import signal

import h5py
import pytest

from shearnet.cli import main

from .helpers import STRAIN, Child, write_scene



def _info(path, capsys) -> dict:
    capsys.readouterr()
    assert main(["info", str(path), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_info_of_a_finished_run_matches_the_file(scene, capsys):
    toml, out = scene
    info = _info(out, capsys)
    with h5py.File(out, "r") as f:  # the same facts, read with plain h5py
        cfg = json.loads(f.attrs["config"])
        n = int(f["rheology"].attrs["n_committed"])
        slots = [f[f"checkpoint/{s}"] for s in "ab"]
        newest = max((s for s in slots if s.attrs["complete"]), key=lambda s: s.attrs["seq"])
        assert (info["N"], info["phi"], info["seed"]) == (int(f.attrs["N"]), float(f.attrs["phi"]), 3)
        assert info["samples"] == n == 13 and info["frames"] == int(f["frames"].attrs["n_committed"]) == 13
        assert info["strain_reached"] == float(f["rheology/strain"][n - 1]) == STRAIN
        assert info["checkpoint_strain"] == float(newest.attrs["strain"]) == STRAIN
        assert info["analysis"]["frames"] == f["analysis/strain"].shape[0] == 13
        assert set(info["analysis"]["datasets"]) == {k for k in f["analysis"] if k != "stats"}
    assert info["contact"] == cfg["contact"] and info["contact"]["kn"] == "50000h"
    assert (info["protocol"], info["control"], info["imposed"], info["force_unit"]) == ("steady", "rate", 0.1, "cl")
    assert info["target_strain"] == STRAIN and info["state"] == "finished" and info["closed_cleanly"]
    assert info["progress"] is None and info["writer"] is None
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "N = 60, phi = 0.56" in text and "strain     0.12 of 0.12; 13 samples, 13 frames" in text
    assert "state      finished, closed cleanly" in text and "analysis   13 frames" in text


def test_info_of_a_live_run_shows_progress_then_of_the_stopped_file(scene, tmp_path, capsys):
    toml, _ = scene
    long = write_scene(tmp_path / "long.toml", strain=1.0, flush=0.1, network=False)
    out = tmp_path / "live.h5"
    child = Child(["run", str(long), "--out", str(out), "--quiet"], tmp_path / "child.log")
    try:
        child.wait_for("flushed", 3)
        info = _info(out, capsys)
        assert info["state"] == "running" and info["writer"]["pid"] == child.proc.pid
        pr = info["progress"]
        assert 0 < info["strain_reached"] < 1.0 and info["target_strain"] == 1.0
        assert pr["fraction"] == pytest.approx(info["strain_reached"] / 1.0)
        assert pr["strain_per_hour"] > 0 and pr["seconds_left"] > 0
        assert main(["info", str(out)]) == 0
        assert "% done" in capsys.readouterr().out
    finally:
        child.proc.send_signal(signal.SIGTERM)
        assert child.finish() == 130
    info = _info(out, capsys)
    assert info["state"] == "stopped" and info["progress"] is None
    assert info["checkpoint_strain"] == info["strain_reached"] < 1.0


def test_info_of_a_killed_run_and_of_bad_input(scene, tmp_path, capsys):
    toml, out = scene
    killed = tmp_path / "killed.h5"
    child = Child(["run", str(toml), "--out", str(killed), "--quiet"], tmp_path / "child.log",
                  env={"SHEARNET_TEST_EXIT_AFTER_OPEN": "1"})
    assert child.finish() == 137
    info = _info(killed, capsys)
    assert info["state"] == "not closed" and info["checkpoint_strain"] == 0.0 and info["samples"] == 0
    assert info["writer"] == {"pid": child.proc.pid, "host": info["writer"]["host"], "alive": False}
    assert main(["info", str(tmp_path / "nope.h5")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"shearnet: error: run file {tmp_path / 'nope.h5'} does not exist"
    toml_as_run = tmp_path / "scene.toml"
    toml_as_run.write_text("x = 1\n")
    assert main(["info", str(toml_as_run)]) == 2
    assert "is not an HDF5 file" in capsys.readouterr().err


def test_run_file_describes_itself(scene):
    """Every dataset of /particles, /rheology and /frames carries ``units`` and ``description``
    (docs/format.md), and the stated geometry holds: column 2 (xz) of the stress is the shear
    stress, eta_r = sigma_xz / gamma-dot, N1 = (sigma_xx - sigma_zz) / gamma-dot,
    N2 = (sigma_zz - sigma_yy) / gamma-dot."""
    _, out = scene
    seen = []
    with h5py.File(out, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name.split("/")[0] in ("particles", "rheology", "frames"):
                seen.append(name)
                assert obj.attrs["units"] and obj.attrs["description"], name
        f.visititems(visit)
        r = {k: f["rheology"][k][:] for k in ("stress", "shear_rate", "viscosity", "N1", "N2")}
        assert "xz" in f["rheology/stress"].attrs["description"]
        assert f["rheology/stress"].attrs["units"] == "F_cl / (6 pi a^2)"
    # radius; rheology scalars (kn, kt, shear_strain, step_error included), stress and 4 groups; frame scalars, positions,
    # 5 stresslets, 4 contact arrays
    assert len(seen) == 1 + (18 + 1 + 4) + (4 + 1 + 5 + 4)
    s, rate = r["stress"], r["shear_rate"]
    assert r["viscosity"] == pytest.approx(s[:, 2] / rate, rel=1e-12)
    assert r["N1"] == pytest.approx((s[:, 0] - s[:, 5]) / rate, rel=1e-9, abs=1e-9)
    assert r["N2"] == pytest.approx((s[:, 5] - s[:, 4]) / rate, rel=1e-9, abs=1e-9)


def test_durations_and_the_sweep_log_say_what_a_reader_needs(monkeypatch, capsys):
    """Durations in the unit a reader wants (the sweep log said "ETA 0.0 h" after 0.02 h), and
    no estimate while less than 1 % of the strain is done (start-up is not progress)."""
    from shearnet.io.hdf5.info import duration
    from shearnet.sweep import driver

    assert [duration(x) for x in (45, 89, 600, 5399, 3 * 3600, 3 * 86400)] == [
        "45 s", "89 s", "10 min", "90 min", "3.0 h", "3.0 d"]
    clock = {"t": 1000.0}
    monkeypatch.setattr(driver.time, "time", lambda: clock["t"])
    rep = driver.Reporter(10.0, 4, enabled=True, log_every=0.0)
    rep.progress = None  # the log lines of a non-terminal run
    clock["t"] += 72.0  # 0.02 h
    rep.set_strain(0.05)  # 0.5 %: no estimate yet
    clock["t"] += 72.0
    rep.set_strain(2.0)  # 20 % after 144 s: 576 s = 10 min left
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "progress: 0/4 done, strain 0.05/10.00 (0.5 %), elapsed 72 s"
    assert lines[1] == "progress: 0/4 done, strain 2.00/10.00 (20.0 %), elapsed 2 min, about 10 min left"
