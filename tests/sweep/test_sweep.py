"""Sweep machinery and figures on tiny runs (N = 40, strain 0.03) on a local Dask cluster.

One module-scoped sweep: φ ∈ {0.55, 0.70} × γ̇ ∈ {0.05, 0.2, -1}: two points run, two fail
in the packer (φ = 0.70 cannot be packed), two are invalid (γ̇ < 0).
"""
from __future__ import annotations

import csv
import math
import json
import textwrap
import time
import shutil
from pathlib import Path

import h5py
import networkx as nx
import numpy as np
import pytest

pytest.importorskip("distributed")

from shearnet.sweep import load_sweep, point_averages, run_sweep  # noqa: E402
from shearnet.sweep.driver import make_client, read_index  # noqa: E402
from shearnet.sweep.spec import expand, point_id, spread_order  # noqa: E402

BASE = """
[system]
N = 40
phi = 0.55
seed = 3
[flow]
rate = 0.1
unit = "cl"
[contact]
model = "critical_load"
mu = 1.0
kn = "50000h"
kt = "25000h"
contact_relaxation_time = -1
contact_relaxation_time_tan = -1
[run]
strain = 1.0
sample_interval = 0.005
frame_interval = 0.005
checkpoint_interval = 0.005
"""


def write_sweep(d: Path, phis, rates, strain=0.03, name="tiny") -> Path:
    (d / "base.toml").write_text(BASE)
    f = d / "sweep.toml"
    f.write_text(textwrap.dedent(f"""
        [sweep]
        name = "{name}"
        base = "base.toml"
        phi = {phis}
        rate = {rates}
        seed = [3]
        strain = {strain}
        N = 40
        discard_strain = 0.01
        """))
    return f


@pytest.fixture(scope="module")
def client():
    c, cluster = make_client(workers=2, processes=False)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def sweep(tmp_path_factory, client):
    d = tmp_path_factory.mktemp("sweep")
    f = write_sweep(d, [0.55, 0.70], [0.05, 0.2, -1])
    spec = load_sweep(f)
    out = d / "out"
    summary = run_sweep(spec, out, client=client, progress=False, poll=0.5)
    return {"spec": spec, "out": out, "summary": summary, "file": f}


def test_local_cluster_workers_do_not_profile_themselves():
    """The local cluster's worker processes get QUIET_CLUSTER (no 10 ms self-profiling): an idle
    two-worker cluster costs 1.2 % of a core instead of 9.8 % (driver.QUIET_CLUSTER)."""
    import dask

    from shearnet.sweep.driver import QUIET_CLUSTER

    c, cluster = make_client(workers=1, processes=True)
    try:
        got = c.run(lambda: {k: dask.config.get(k) for k in QUIET_CLUSTER})
        assert list(got.values()) == [QUIET_CLUSTER]
        assert QUIET_CLUSTER["distributed.worker.profile.enabled"] is False
    finally:
        c.close()
        cluster.close()


def rows_by_id(out):
    with (out / "index.csv").open() as fh:
        return {r["id"]: r for r in csv.DictReader(fh)}


def test_all_points_finish_and_failures_are_reported(sweep):
    s = sweep["summary"]
    assert s["points"] == 6 and s["done"] == 2 and s["failed"] == 4 and s["interrupted"] == 0
    rows = rows_by_id(sweep["out"])
    assert len(rows) == 6
    for pid, r in rows.items():
        if r["phi"] == "0.55" and r["rate"] in ("0.05", "0.2"):
            assert r["status"] == "done", r
            assert r["error"] == ""
            assert float(r["strain_reached"]) == pytest.approx(0.03)
        elif r["rate"] == "-1":
            assert r["status"] == "failed" and "rate must be > 0" in r["error"]
        else:
            assert r["status"] == "failed" and "random packer" in r["error"]


def _raw_network_averages(f, start):
    """Z, LCC fraction and f_3 averaged over the frames at strain >= start, from the raw
    /frames contacts through networkx (not shearnet's analysis)."""
    N = int(f.attrs["N"])
    off, pairs, state = f["frames/contacts/offsets"][()], f["frames/contacts/pairs"][()], f["frames/contacts/state"][()]
    strain = f["frames/strain"][()]
    Z, lcc, f3 = [], [], []
    for t in np.flatnonzero(strain >= start - 1e-12):
        sel = np.isin(state[off[t]:off[t + 1]], (2, 3))
        g = nx.empty_graph(N)
        g.add_edges_from(map(tuple, pairs[off[t]:off[t + 1]][sel]))
        Z.append(2 * sel.sum() / N)
        comps = sorted((c for c in nx.connected_components(g) if len(c) > 1), key=len, reverse=True)
        lcc.append(len(comps[0]) / N if comps else 0.0)
        core = nx.core_number(g.subgraph(comps[0])) if comps else {}
        f3.append(sum(k == 3 for k in core.values()) / N)
    return {"Z": np.mean(Z), "lcc_fraction": np.mean(lcc), "f3": np.mean(f3), "frames": len(Z)}


def test_index_is_correct(sweep):
    out = sweep["out"]
    idx = read_index(out)
    assert idx["sweep"]["name"] == "tiny" and len(idx["points"]) == 6
    rows = rows_by_id(out)
    done = 0
    for p in idx["points"]:
        r = rows[p["id"]]
        assert float(r["phi"]) == p["phi"] and float(r["rate"]) == p["rate"] and int(r["seed"]) == 3
        assert r["file"] == f"points/{p['id']}.h5"
        if p["status"] != "done":
            continue
        done += 1
        h5 = out / p["file"]
        av = p["averages"]
        # the averaging rule with the sweep's discard_strain = 0.01: strain >= min(0.01, 0.03/2)
        assert av["averaged_from"] == 0.01
        with h5py.File(h5, "r") as f:
            assert "analysis" in f and "stats" in f["analysis"]
            assert f.attrs["phi"] == pytest.approx(p["phi"]) and int(f.attrs["N"]) == 40
            assert json.loads(f.attrs["config"])["system"]["seed"] == 3
            rs = f["rheology/strain"][()]
            keep = rs >= 0.01 - 1e-12
            eta = f["rheology/viscosity"][()][keep]
            sig = f["rheology/stress"][()][keep, 2]
            raw = _raw_network_averages(f, 0.01)
            assert f["analysis/stats"].attrs["averaged_from"] == 0.01
            assert f["analysis/stats"].attrs["n_frames"] == raw["frames"]
        assert av["samples"] == keep.sum() == 5 and av["frames"] == raw["frames"] == 5  # 0.01 ... 0.03
        assert av["viscosity"] == pytest.approx(eta.mean(), rel=1e-14)
        assert av["stress"] == pytest.approx(sig.mean(), rel=1e-14)
        for name in ("Z", "lcc_fraction", "f3"):
            assert av[name] == pytest.approx(raw[name], rel=1e-14, abs=1e-15), name
        assert float(r["Z"]) == pytest.approx(av["Z"], rel=1e-5, abs=1e-9)  # the csv, 6 digits
        assert float(r["viscosity"]) == pytest.approx(av["viscosity"], rel=1e-5)
    assert done == 2


def test_deterministic_per_point(sweep):
    # the same point (same seed) gives the same packing and the same first stress
    out = sweep["out"]
    a = out / "points/phi0.5500_rate0.05_s3.h5"
    b = out / "points/phi0.5500_rate0.2_s3.h5"
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert np.array_equal(fa["frames/positions"][0], fb["frames/positions"][0])  # same seed, same packing


def test_rerun_skips_finished_points(sweep, client):
    out = sweep["out"]
    h5 = out / "points/phi0.5500_rate0.05_s3.h5"
    mtime = h5.stat().st_mtime_ns
    s = run_sweep(load_sweep(sweep["file"]), out, client=client, progress=False)
    assert s["skipped"] == 2 and s["done"] == 0 and s["failed"] == 4
    assert h5.stat().st_mtime_ns == mtime
    rows = rows_by_id(out)
    assert sum(r["status"] == "done" for r in rows.values()) == 2  # the index keeps the finished points


def test_longer_strain_resumes_from_checkpoint(tmp_path, client):
    f = write_sweep(tmp_path, [0.55], [0.1], strain=0.015, name="res")
    out = tmp_path / "out"
    assert run_sweep(load_sweep(f), out, client=client, progress=False)["done"] == 1
    f = write_sweep(tmp_path, [0.55], [0.1], strain=0.03, name="res")
    s = run_sweep(load_sweep(f), out, client=client, progress=False)
    assert s["done"] == 1
    res = json.loads((out / "points/phi0.5500_rate0.1_s3.result.json").read_text())
    assert res["action"] == "resume" and res["strain_start"] == pytest.approx(0.015) and res["runs"] == 2
    assert res["strain_run"] == pytest.approx(0.03) and res["wall_per_strain"] == pytest.approx(res["wall"] / 0.03)
    with h5py.File(out / "points/phi0.5500_rate0.1_s3.h5", "r") as h:
        st = h["rheology/strain"][()]
        assert st[-1] == pytest.approx(0.03)
        assert np.all(np.diff(st) > 0)  # no duplicated samples across the resume
        assert h.attrs["resume_count"] == 1
        assert h["analysis/strain"][()][0] == pytest.approx(0.0)  # analysis covers the whole run


def test_cost_counts_only_the_strain_the_recorded_runs_simulated(tmp_path, client):
    """A run file continued from a checkpoint whose earlier run is not in the point's record (a
    pilot's run carried into the study under the study's id, or a lost result file): the wall
    time recorded paid for the last 0.015 of strain only, so that is what the cost per unit
    strain — what --end-by predicts the neighbours from — divides by."""
    f = write_sweep(tmp_path, [0.55], [0.1], strain=0.015, name="res")
    out = tmp_path / "out"
    assert run_sweep(load_sweep(f), out, client=client, progress=False)["done"] == 1
    (out / "points/phi0.5500_rate0.1_s3.result.json").unlink()
    f = write_sweep(tmp_path, [0.55], [0.1], strain=0.03, name="res")
    assert run_sweep(load_sweep(f), out, client=client, progress=False)["done"] == 1
    res = json.loads((out / "points/phi0.5500_rate0.1_s3.result.json").read_text())
    assert res["runs"] == 1 and res["strain_reached"] == pytest.approx(0.03)
    assert res["strain_run"] == pytest.approx(0.015)
    assert res["wall_per_strain"] == pytest.approx(res["wall"] / 0.015)
    assert float(rows_by_id(out)["phi0.5500_rate0.1_s3"]["wall_per_strain"]) == pytest.approx(res["wall"] / 0.015, rel=1e-4)


def test_spec_expansion(tmp_path):
    assert spread_order(8) == [3, 1, 5, 0, 2, 4, 6, 7]
    assert sorted(spread_order(9)) == list(range(9))
    spec = expand({"sweep": {"phi": [0.5, 0.52], "rate": [0.1, 0.2], "seed": [1, 2], "strain": 0.5, "N": 30,
                             "order": "spread"}, "config": {"run": {"sample_interval": 0.02}}})
    assert len(spec.points) == 8 and len({p.id for p in spec.points}) == 8
    p = spec.points[0]
    assert p.config["system"]["N"] == 30 and p.config["run"]["sample_interval"] == 0.02
    assert p.config["analysis"]["network"] is False and p.config["run"]["strain"] == 0.5
    from shearnet.errors import ConfigError

    with pytest.raises(ConfigError, match="did you mean 'rate'"):
        expand({"sweep": {"phi": [0.5], "rates": [0.1]}})
    with pytest.raises(ConfigError, match="needs 'rate'"):
        expand({"sweep": {"phi": [0.5]}})
    bad = expand({"sweep": {"phi": [0.5], "rate": [0.1], "N": 2.5}})
    assert "N must be int" in bad.points[0].error


def test_cli_dry_run(sweep, capsys):
    from shearnet.cli import main

    assert main(["sweep", str(sweep["file"]), "--out", str(sweep["out"]), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert "phi0.5500_rate0.05_s3: done" in text and "phi0.7000_rate0.05_s3: new" in text
    assert "rate must be > 0" in text
    # the failed φ = 0.70 points are new again, expected at the largest measured cost (no φ = 0.70
    # point ever finished): strain 0.03 × the slower finished point's wall per unit strain, each
    from shearnet.io.hdf5.info import duration

    wps = max(r["wall_per_strain"] for r in read_index(sweep["out"])["points"] if r["status"] == "done")
    assert f"phi0.7000_rate0.05_s3: new (≈ {duration(0.03 * wps)})" in text
    assert f"expected: ≈ {duration(2 * 0.03 * wps)} of one worker" in text


# ----------------------------------------------------------------------------- figures
@pytest.fixture(scope="module")
def sd(sweep):
    from shearnet.plots.data import load_sweep_dir

    return load_sweep_dir(sweep["out"], min_frames=2)


def test_figures_are_written(sweep, sd, tmp_path):
    from shearnet.plots.figures import FIGURES, make_figures

    done = make_figures(sd, tmp_path / "figs", formats=("png",), dpi=40)
    assert set(done) == set(FIGURES)
    written = [n for n, v in done.items() if isinstance(v, list)]
    skipped = {n: v for n, v in done.items() if not isinstance(v, list)}
    # a tiny sweep may lack a frame with a 2- or 3-core (snapshots) or a point for 17-19: said, not silent;
    # it is not analysed with rigidity (fig20), and may have no frictional cluster to follow (fig21)
    assert set(skipped) <= {"fig10_snapshot_2core", "fig11_snapshot_3core", "fig17_core_stress_onset",
                            "fig18_core_stress_below_3core", "fig19_core_stress_max_chi", "fig20_rigidity",
                            "fig21_lifetimes"}, skipped
    assert "no point has rigidity data" in skipped["fig20_rigidity"]
    assert "fig21_lifetimes" not in skipped or "no frame of any point has a frictional cluster" in skipped["fig21_lifetimes"]
    assert all(v.startswith("skipped: ") for v in skipped.values())
    assert len(written) >= 14, done
    for n in written:
        f = tmp_path / "figs" / f"{n}.png"
        assert f.exists() and f.stat().st_size > 1000
    pdf = make_figures(sd, tmp_path / "pdf", formats=("png", "pdf"), only=["fig02", "fig16"], dpi=40)
    assert sorted(pdf) == ["fig02_n_Z_viscosity", "fig16_f3_chi"]
    for files in pdf.values():
        assert [f.suffix for f in files] == [".png", ".pdf"] and all(f.stat().st_size > 1000 for f in files)


def test_figures_of_a_sweep_of_parts_are_drawn_per_part(sweep, tmp_path, capsys):
    """Parts are different scenes (the pilot's stiffnesses at one φ): one curve through them made
    χ_σ fail with "shear rates must be distinct". Without --part each part is drawn into OUT/LABEL/,
    its own two rates on one curve; --part draws one; a part without data is named, not fatal."""
    import shutil

    from shearnet.cli import main

    src = tmp_path / "parts"
    shutil.copytree(sweep["out"], src)
    idx = json.loads((src / "index.json").read_text())
    for r in idx["points"]:  # φ = 0.55's two rates in part "soft", the rest (failed, invalid) in "none"
        r["label"] = "soft" if r["status"] == "done" else "none"
    (src / "index.json").write_text(json.dumps(idx))
    assert main(["figures", str(src), "--out", str(tmp_path / "f"), "--only", "fig16", "--formats", "png",
                 "--dpi", "30", "--min-frames", "2", "--csv", str(tmp_path / "p.csv")]) == 0
    text = capsys.readouterr().out
    assert "2 parts (none, soft)" in text and "none: skipped:" in text and "no point has data yet" in text
    assert (tmp_path / "f" / "soft" / "fig16_f3_chi.png").stat().st_size > 1000
    with (tmp_path / "p_soft.csv").open() as fh:
        assert sorted(float(r["rate"]) for r in csv.DictReader(fh)) == [0.05, 0.2]
    assert main(["figures", str(src), "--out", str(tmp_path / "g"), "--only", "fig16", "--formats", "png",
                 "--dpi", "30", "--min-frames", "2", "--part", "soft"]) == 0
    assert (tmp_path / "g" / "fig16_f3_chi.png").exists() and not (tmp_path / "g" / "soft").exists()


def test_figure_data_equal_the_averages(sweep, sd):
    from shearnet.plots import data as D

    idx = {p["id"]: p for p in read_index(sweep["out"])["points"]}
    assert len(sd.points) == 2 and sd.phis == [0.55] and not sd.partial
    av = D.averages_by_phi(sd)[0.55]
    assert list(av["rate"]) == [0.05, 0.2]
    for i, rate in enumerate(av["rate"]):
        ref = idx[f"phi0.5500_rate{rate:g}_s3"]["averages"]
        for k in ("n", "Z", "Z_net", "viscosity", "lcc_fraction", "f1", "f2", "f3"):
            assert av[k][i] == pytest.approx(ref[k], nan_ok=True), k
    # Fig. 1: P(Z_i) normalised by N T, its mean is <Z>
    dd = D.degree_distributions(sd)[0.55]
    for i in range(2):
        P = dd["P"][i]
        assert P.sum() == pytest.approx(1.0)
        assert (np.arange(len(P)) * P).sum() == pytest.approx(av["Z"][i])
    # Figs. 3-4: densities integrate to one
    td = D.temporal_distributions(sd, "Z")[0.55]
    w = np.diff(td["edges"])
    assert np.allclose((td["P"] * w).sum(axis=1), 1.0)
    # Fig. 5: one (σ, Z) pair per frame after the transient
    zs = D.z_vs_stress(sd)[0.55]
    assert len(zs["Z"]) == sum(int(p.fsel.sum()) for p in sd.points)
    assert zs["Z"].mean() == pytest.approx(np.mean(np.concatenate([p.net.Z[p.fsel] for p in sd.points])))
    # Fig. 16: χ_σ is the finite-difference slope of the flow curve (two rates: the secant)
    cd = D.chi_and_f3(sd)[0.55]
    slope = (cd["stress"][1] - cd["stress"][0]) / (cd["rate"][1] - cd["rate"][0])
    assert np.allclose(cd["chi"], slope)
    assert np.allclose(cd["stress"], av["stress"])
    # Figs. 17-19: σ̄^k series are the /analysis core stresses
    p = sd.points[0]
    cs = D.core_stress_series(p)
    assert np.array_equal(cs["series"][0], p.net.core_stress[p.fsel][:, 0], equal_nan=True)


def test_partial_file_is_read_and_labelled(tmp_path):
    """A run without /analysis (e.g. still running) is analysed on the fly and marked partial."""
    from shearnet.config import load_toml
    from shearnet.runner import run_config
    from shearnet.sweep.averages import load_point

    (tmp_path / "base.toml").write_text(BASE)
    cfg = load_toml(tmp_path / "base.toml")
    h5 = tmp_path / "p.h5"
    run_config(cfg, h5, end_strain=0.02)
    with h5py.File(h5, "a") as f:  # pretend the writer is still at work
        f.attrs.modify("closed_cleanly", 0)
    pd = load_point(h5, discard=1.0)
    assert not pd.complete
    assert pd.discard == pytest.approx(0.01)  # a short run averages its second half
    assert len(pd.net) == len(pd.strain)
    assert pd.net.Z.shape == (len(pd.strain),)


def test_count_modes():
    from shearnet.plots.data import count_modes

    x = np.linspace(0, 1, 40)
    one = np.exp(-((x - 0.5) / 0.1) ** 2)
    two = np.exp(-((x - 0.2) / 0.05) ** 2) + np.exp(-((x - 0.8) / 0.05) ** 2)
    assert count_modes(one) == 1 and count_modes(two) == 2 and count_modes(np.zeros(10)) == 0


def test_parts_are_labelled_subgrids_interleaved_by_rank():
    """[[sweep.part]]: each part its own grid and config overrides; spread order interleaves parts."""
    from shearnet.errors import ConfigError

    raw = {"sweep": {"N": 30, "strain": 0.5, "order": "spread", "rate": [0.1], "part": [
        {"label": "soft", "phi": [0.5], "rate": [0.1, 0.2, 0.3], "config": {"contact": {"kn": "1000h"}}},
        {"label": "stiff", "phi": [0.52], "config": {"contact": {"kn": "9000h"}}},
    ]}, "config": {"run": {"sample_interval": 0.02}}}
    spec = expand(raw)
    ids = [p.id for p in spec.points]
    # bisection rank 0 of both parts first, then the rest of the longer part
    assert ids == ["soft_phi0.5000_rate0.2_s1", "stiff_phi0.5200_rate0.1_s1",
                   "soft_phi0.5000_rate0.1_s1", "soft_phi0.5000_rate0.3_s1"]
    by = {p.id: p for p in spec.points}
    soft, stiff = by["soft_phi0.5000_rate0.1_s1"], by["stiff_phi0.5200_rate0.1_s1"]
    assert soft.config["contact"]["kn"] == "1000h" and stiff.config["contact"]["kn"] == "9000h"
    assert soft.config["run"]["sample_interval"] == 0.02 == stiff.config["run"]["sample_interval"]
    assert stiff.config["system"]["phi"] == 0.52 and stiff.label == "stiff" and soft.params["label"] == "soft"
    grid = expand({**raw, "sweep": {**raw["sweep"], "order": "grid"}})
    assert [p.label for p in grid.points] == ["soft", "soft", "soft", "stiff"]
    with pytest.raises(ConfigError, match="did you mean 'rate'"):
        expand({"sweep": {"part": [{"label": "a", "phi": [0.5], "rates": [0.1]}]}})
    # one label may span parts (other φ), but only with the same overrides
    two = expand({"sweep": {"rate": [0.1], "part": [{"label": "a", "phi": [0.5]}, {"label": "a", "phi": [0.52]}]}})
    assert [p.id for p in two.points] == ["a_phi0.5000_rate0.1_s1", "a_phi0.5200_rate0.1_s1"]
    with pytest.raises(ConfigError, match="label 'a' is used by another part with other config"):
        expand({"sweep": {"phi": [0.5], "rate": [0.1], "part": [
            {"label": "a"}, {"label": "a", "phi": [0.52], "config": {"contact": {"kn": "1h"}}}]}})
    with pytest.raises(ConfigError, match="appears twice"):
        expand({"sweep": {"phi": [0.5], "rate": [0.1], "part": [{"label": "a"}, {"label": "a"}]}})
    with pytest.raises(ConfigError, match="needs a label"):
        expand({"sweep": {"phi": [0.5], "rate": [0.1], "part": [{"label": "a b"}]}})


def test_compact_copy_regenerates_the_same_figure_data(sweep, sd, tmp_path):
    """shearnet.sweep.compact keeps what the figures need: the same per-point averages, core stress
    series and snapshot from a folder a fraction of the size; dropped arrays are a clear error."""
    from shearnet.errors import ConfigError, InputFileError
    from shearnet.io.hdf5 import open_run
    from shearnet.plots import data as D
    from shearnet.sweep.compact import compact_sweep

    kept = compact_sweep(sweep["out"], tmp_path / "c", log=lambda s: None)
    assert sorted(r["id"] for r in kept) == sorted(r["id"] for r in sd.rows)
    small = D.load_sweep_dir(tmp_path / "c", min_frames=2)
    assert [p.path.name for p in small.points] == [p.path.name for p in sd.points]
    for a, b in zip(small.averages, sd.averages):
        for k, v in b.items():
            if isinstance(v, float):
                assert a[k] == pytest.approx(v, nan_ok=True, rel=1e-12), k
    for p, q in zip(small.points, sd.points):
        a, b = D.core_stress_series(p)["series"], D.core_stress_series(q)["series"]
        assert sorted(a) == sorted(b) and all(np.array_equal(a[k], b[k], equal_nan=True) for k in b)
        assert np.array_equal(p.net.coreness, q.net.coreness) and np.array_equal(p.net.degree, q.net.degree)
        assert p.path.stat().st_size < q.path.stat().st_size / 2
    for k in (2, 3):  # the snapshots of Figs. 10-11 (tests/plots checks one with a 2-core)
        try:
            s_full = D.snapshot(sd, k)
        except ConfigError:
            with pytest.raises(ConfigError, match=f"maximum coreness {k}"):
                D.snapshot(small, k)
            continue
        s_small = D.snapshot(small, k)
        assert s_small["frame"] == s_full["frame"]
        np.testing.assert_allclose(s_small["positions"], s_full["positions"], rtol=1e-6, atol=1e-5)
        assert np.array_equal(s_small["coreness"], s_full["coreness"])
    with open_run(small.points[0].path) as rd:
        assert rd.compact
        with pytest.raises(InputFileError, match="compact study copy"):
            rd.frame(0)


def test_task_written_by_an_older_version_still_runs(tmp_path):
    """A point's TASK.json holds the configuration its sweep driver resolved. A driver started
    before an upgrade (or an old sweep folder resumed) writes configurations without the keys
    added since — the calibration pilot lost 27 points to KeyError: 'rigidity' that way. The
    point completes them with the current defaults; an unknown (removed) key is a clear error."""
    from shearnet.sweep.point import paths, run_task, write_json

    spec = expand({"sweep": {"phi": [0.55], "rate": [0.1], "N": 40, "strain": 0.02, "seed": [3]},
                   "config": {"run": {"sample_interval": 0.01, "frame_interval": 0.01}}}, base_dir=tmp_path)
    pt = spec.points[0]
    cfg = json.loads(json.dumps(pt.config))
    del cfg["analysis"]["rigidity"]  # as written before the key existed
    p = paths(tmp_path, "old")
    p["task"].parent.mkdir(parents=True)
    task = {"id": "old", "config": cfg, "strain": 0.02, "discard_strain": 0.0,
            "paths": {k: str(v) for k, v in p.items()}, "params": {}}
    write_json(p["task"], task)
    rec = run_task(p["task"])
    assert rec["status"] == "done", rec.get("error")
    assert rec["strain_reached"] == pytest.approx(0.02, abs=1e-9)
    cfg["analysis"]["not_a_key"] = 1
    write_json(p["task"], {**task, "config": cfg})
    bad = run_task(p["task"])
    assert bad["status"] == "failed" and "unknown key 'not_a_key' in [analysis]" in bad["error"]


def test_rigidity_asked_by_the_sweep_is_computed_after_the_run(tmp_path):
    """``[config] analysis = {rigidity = true}`` in a sweep: the run itself has no on-the-fly
    analysis (a resumed point would lose its earlier frames), so the rigidity request travels
    with the task and the post-run analysis computes it — the calibration pilot's 30 points failed
    with "rigidity = true needs network = true" before. Its floppy-mode series must equal a
    direct rigidity analysis of the same file."""
    from shearnet.analysis import Frames, NetworkAnalysis
    from shearnet.analysis.rigidity.frame import RigidityOptions
    from shearnet.sweep.point import paths, run_task, write_json

    spec = expand({"sweep": {"phi": [0.58], "rate": [0.05], "N": 40, "strain": 0.03, "seed": [3]},
                   "config": {"run": {"sample_interval": 0.01, "frame_interval": 0.01},
                              "analysis": {"network": True, "rigidity": True}}}, base_dir=tmp_path)
    pt = spec.points[0]
    assert not pt.error, pt.error
    assert pt.config["analysis"]["rigidity"] is False and pt.analysis["rigidity"] is True
    p = paths(tmp_path, pt.id)
    p["task"].parent.mkdir(parents=True)
    write_json(p["task"], {"id": pt.id, "config": pt.config, "strain": pt.strain, "discard_strain": 0.0,
                           "paths": {k: str(v) for k, v in p.items()}, "params": pt.params,
                           "analysis": pt.analysis})
    rec = run_task(p["task"])
    assert rec["status"] == "done", rec.get("error")
    with h5py.File(p["h5"], "r") as f:
        got = f["analysis/floppy_modes"][()]
        assert "largest_rigid_fraction" in f["analysis"]
    ref = NetworkAnalysis("numba", rigidity=RigidityOptions()).compute(Frames.from_h5(p["h5"])).result
    assert len(got) == 4 and np.array_equal(got, ref.floppy_modes)
    # 40 particles, 6 velocity components each, minus 3 translations: with contacts fewer
    assert np.all(got <= 6 * 40 - 3) and got.min() >= 0


def _sleep_then_report(i, seconds, t0):
    start = time.time() - t0
    time.sleep(seconds)
    return i, start


def test_points_start_in_their_order_whatever_worker_frees_first(client):
    """Two workers, a long point first and five short ones: each short one starts when the one
    before it in the order is running, never before it (dask had assigned point 2 to the worker
    busy with point 0 at submission, so it started after points 3-5)."""
    from shearnet.sweep.driver import in_order

    t0 = time.time()
    items = list(enumerate([2.0, 0.15, 0.15, 0.15, 0.15, 0.15]))
    got = [fut.result() for _, fut in in_order(client, items, lambda it: client.submit(
        _sleep_then_report, it[0], it[1], t0, pure=False))]
    start = dict(got)
    assert sorted(start, key=start.get) == [0, 1, 2, 3, 4, 5]
    assert start[5] < 1.9  # the short points ran beside the long one, on the other worker
    assert [i for i, _ in got][-1] == 0  # and the long one finished last


def test_first_moves_matching_points_to_the_front(tmp_path):
    """``shearnet sweep --first GLOB``: the matching points run first, glob by glob, the rest
    keeps its order; a glob matching nothing is a clear error, not a silent no-op."""
    from shearnet.errors import ConfigError
    from shearnet.sweep.cli import first

    spec = expand({"sweep": {"phi": [0.54, 0.56], "rate": [0.01, 0.02, 0.03], "N": 40, "strain": 0.02}},
                  base_dir=tmp_path)
    ids = [p.id for p in first(spec.points, ["*rate0.03_*", "phi0.5400_rate0.01_*"])]
    assert ids[:3] == ["phi0.5400_rate0.03_s1", "phi0.5600_rate0.03_s1", "phi0.5400_rate0.01_s1"]
    assert ids[3:] == [p.id for p in spec.points if p.id not in ids[:3]] and len(ids) == 6
    with pytest.raises(ConfigError, match="--first 'rate0.05' matches no point"):
        first(spec.points, ["rate0.05"])


# ----------------------------------------------------------------------------- across sessions
@pytest.fixture(scope="module")
def sessions(tmp_path_factory, client):
    """A study over two sessions, each on a "fresh machine" (its own sweep folder; only the compact
    copies in ``dest`` carry over): session 1 runs P1, P2 (φ 0.55, γ̇ 0.05 and 0.2), session 2 the
    whole grid (γ̇ 0.05, 0.1, 0.2) with ``done = dest``; beside it the same grid in one session."""
    from shearnet.sweep.compact import compact_sweep

    d = tmp_path_factory.mktemp("sessions")
    for sub in ("a", "full", "ref"):
        (d / sub).mkdir()
    spec_a = load_sweep(write_sweep(d / "a", [0.55], [0.05, 0.2], name="two"))
    full = write_sweep(d / "full", [0.55], [0.05, 0.1, 0.2], name="two")
    dest, quiet = d / "dest", (lambda s: None)
    s1 = run_sweep(spec_a, d / "out1", client=client, progress=False, poll=0.5)
    compact_sweep(d / "out1", dest, log=quiet)
    files = {n: (dest / "points" / n).read_bytes() for n in ("phi0.5500_rate0.05_s3.h5", "phi0.5500_rate0.05_s3.result.json")}
    s2 = run_sweep(load_sweep(full), d / "out2", client=client, progress=False, poll=0.5, done=dest)
    compact_sweep(d / "out2", dest, log=quiet)
    ref_spec = load_sweep(write_sweep(d / "ref", [0.55], [0.05, 0.1, 0.2], name="two"))
    s_ref = run_sweep(ref_spec, d / "out_ref", client=client, progress=False, poll=0.5)
    compact_sweep(d / "out_ref", d / "ref_dest", log=quiet)
    return {"d": d, "dest": dest, "full": full, "s1": s1, "s2": s2, "s_ref": s_ref, "files": files,
            "ref": d / "ref_dest"}


def test_a_study_continues_across_sessions_from_its_compact_copies(sessions):
    """Session 2 runs only the point session 1 did not finish; the merged folder holds every
    point, P1's committed file untouched, and the same figure data as a one-session run."""
    from shearnet.plots import data as D
    from shearnet.sweep.compact import compact_sweep

    s, d, dest = sessions, sessions["d"], sessions["dest"]
    assert s["s1"]["done"] == 2 and s["s_ref"]["done"] == 3
    assert s["s2"]["skipped"] == 2 and s["s2"]["done"] == 1 and s["s2"]["failed"] == 0
    assert sorted(p.name for p in (d / "out2/points").glob("*.h5")) == ["phi0.5500_rate0.1_s3.h5"]
    out2 = {r["id"]: r for r in read_index(d / "out2")["points"]}
    assert out2["phi0.5500_rate0.05_s3"]["status"] == "done" and out2["phi0.5500_rate0.05_s3"]["committed"] == str(dest)
    ids = ["phi0.5500_rate0.05_s3", "phi0.5500_rate0.1_s3", "phi0.5500_rate0.2_s3"]
    rows = {r["id"]: r for r in read_index(dest)["points"]}
    assert sorted(rows) == ids and all(r["status"] == "done" and (dest / r["file"]).exists() for r in rows.values())
    for name, data in s["files"].items():
        assert (dest / "points" / name).read_bytes() == data, name
    merged, one = D.load_sweep_dir(dest, min_frames=2), D.load_sweep_dir(s["ref"], min_frames=2)
    assert not merged.partial and merged.n_done == one.n_done == 3
    assert [p.path.name for p in merged.points] == [p.path.name for p in one.points]
    for a, b in zip(merged.averages, one.averages):
        assert a.keys() == b.keys()
        for k, v in b.items():
            if isinstance(v, float):
                assert a[k] == pytest.approx(v, nan_ok=True, rel=1e-12), k
    am, ao = D.averages_by_phi(merged)[0.55], D.averages_by_phi(one)[0.55]
    assert list(am["rate"]) == [0.05, 0.1, 0.2]
    for k in ("viscosity", "stress", "Z", "n", "f3"):
        np.testing.assert_allclose(am[k], ao[k], rtol=1e-12, equal_nan=True, err_msg=k)
    ref_rows = {r["id"]: r for r in read_index(s["ref"])["points"]}
    for pid in ids:  # the index averages too
        assert rows[pid]["averages"]["viscosity"] == pytest.approx(ref_rows[pid]["averages"]["viscosity"], rel=1e-12)
    # a later compact of session 1's folder (whose spec lacks γ̇ = 0.1) keeps the point of session 2
    compact_sweep(d / "out1", dest, log=lambda s: None)
    rows = {r["id"]: r for r in read_index(dest)["points"]}
    assert sorted(rows) == ids and rows["phi0.5500_rate0.1_s3"]["status"] == "done"
    assert (dest / "points/phi0.5500_rate0.1_s3.h5").exists()
    assert (dest / "points/phi0.5500_rate0.05_s3.h5").read_bytes() == s["files"]["phi0.5500_rate0.05_s3.h5"]
    # a session stopped before it finished a point (every row pending) changes nothing
    from shearnet.sweep.driver import Index

    Index(d / "out3", load_sweep(s["full"])).write()
    assert compact_sweep(d / "out3", dest, log=lambda s: None) == []
    assert [(r["id"], r["status"]) for r in read_index(dest)["points"]] == [(i, "done") for i in ids]


def test_compact_index_order_is_fixed_and_a_timestamp_alone_changes_nothing(sessions, tmp_path):
    """The compact index lists rows by (label, φ, γ̇, seed) whatever order the session ran them in,
    and compacting again after the sweep only rewrote its index (new timestamp, rows reversed
    as --first would) leaves index.json byte for byte as it was: a watcher commits nothing."""
    from shearnet.sweep.compact import compact_sweep
    from shearnet.sweep.point import write_json

    src, dest = tmp_path / "out", tmp_path / "dest"
    shutil.copytree(sessions["d"] / "out_ref", src)
    compact_sweep(src, dest, log=lambda s: None)
    rates = [r["rate"] for r in read_index(dest)["points"]]
    assert rates == [0.05, 0.1, 0.2]
    before = (dest / "index.json").read_bytes()
    idx = read_index(src)
    write_json(src / "index.json", {**idx, "updated": idx["updated"] + 100.0, "points": idx["points"][::-1]})
    assert compact_sweep(src, dest, log=lambda s: None) != []  # the points are still there ...
    assert (dest / "index.json").read_bytes() == before  # ... and the index is not rewritten


def test_dry_run_with_done_says_what_is_committed(sessions, capsys, tmp_path):
    """--dry-run lists committed points as done; [sweep] done (relative to the spec) works, may
    name a folder not written yet (a study's first session), and the flag wins over it."""
    from shearnet.cli import main

    s, dest = sessions, sessions["dest"]
    assert main(["sweep", str(s["full"]), "--out", str(tmp_path / "fresh"), "--done", str(dest), "--dry-run"]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text == [f"phi0.5500_rate{r}_s3: done (committed in {dest})" for r in ("0.05", "0.1", "0.2")]
    spec = s["full"].read_text().replace('discard_strain', f'done = "../dest"\ndiscard_strain')
    (s["full"].parent / "with_done.toml").write_text(spec)
    assert main(["sweep", str(s["full"].parent / "with_done.toml"), "--out", str(tmp_path / "fresh"), "--dry-run"]) == 0
    assert capsys.readouterr().out.count("done (committed in") == 3
    # the key's folder not there yet (a study's first session): nothing committed, every point new
    (s["full"].parent / "first_done.toml").write_text(spec.replace("../dest", "nowhere"))
    assert main(["sweep", str(s["full"].parent / "first_done.toml"), "--out", str(tmp_path / "fresh"), "--dry-run"]) == 0
    assert capsys.readouterr().out.count(": new") == 3
    # a folder with files but no index.json is not a compact folder: an error
    (s["full"].parent / "notcompact").mkdir()
    (s["full"].parent / "notcompact" / "x.h5").write_text("")
    (s["full"].parent / "bad_done.toml").write_text(spec.replace("../dest", "notcompact"))
    assert main(["sweep", str(s["full"].parent / "bad_done.toml"), "--out", str(tmp_path / "fresh"), "--dry-run"]) == 2
    assert "[sweep] done =" in capsys.readouterr().err
    assert main(["sweep", str(s["full"].parent / "bad_done.toml"), "--out", str(tmp_path / "fresh"),
                 "--done", str(dest), "--dry-run"]) == 0
    assert capsys.readouterr().out.count("done (committed in") == 3


def test_a_compact_copy_below_the_target_strain_is_run_again(sessions, client, tmp_path, capsys):
    """A point committed at strain 0.015 of a target 0.03 is run again from the start ("new":
    the compact copy has no checkpoint) and its new copy and row replace the old ones; the result
    equals the one-session run of the same point."""
    from shearnet.cli import main
    from shearnet.sweep.compact import compact_sweep

    dest = tmp_path / "dest"
    short = load_sweep(write_sweep(tmp_path, [0.55], [0.1], strain=0.015, name="two"))
    assert run_sweep(short, tmp_path / "out1", client=client, progress=False, poll=0.5)["done"] == 1
    compact_sweep(tmp_path / "out1", dest, log=lambda s: None)
    f = write_sweep(tmp_path, [0.55], [0.1], strain=0.03, name="two")
    assert main(["sweep", str(f), "--out", str(tmp_path / "out2"), "--done", str(dest), "--dry-run"]) == 0
    point, total = capsys.readouterr().out.strip().splitlines()
    # expected at the committed copy's own measured cost (0.03 strain from the start)
    assert point.startswith("phi0.5500_rate0.1_s3: new (≈ ") and point.endswith(
        " s) - the committed copy reached strain 0.015 of 0.03: run again from the start")
    assert total.startswith("expected: ≈ ") and total.endswith("(shearnet.sweep.budget, without its margin)")
    s = run_sweep(load_sweep(f), tmp_path / "out2", client=client, progress=False, poll=0.5, done=dest)
    assert s["done"] == 1 and s["skipped"] == 0
    res = json.loads((tmp_path / "out2/points/phi0.5500_rate0.1_s3.result.json").read_text())
    assert res["action"] == "new" and res["strain_start"] == 0.0 and res["runs"] == 1
    compact_sweep(tmp_path / "out2", dest, log=lambda s: None)
    (row,) = read_index(dest)["points"]
    assert row["status"] == "done" and row["strain_reached"] == pytest.approx(0.03, abs=1e-12)
    with h5py.File(dest / row["file"], "r") as h:
        assert h["rheology/strain"][-1] == pytest.approx(0.03, abs=1e-12)
    ref = {r["id"]: r for r in read_index(sessions["ref"])["points"]}["phi0.5500_rate0.1_s3"]["averages"]
    assert row["averages"]["viscosity"] == pytest.approx(ref["viscosity"], rel=1e-12)
    assert row["averages"]["Z"] == pytest.approx(ref["Z"], rel=1e-12, abs=1e-15)


def test_a_compact_copy_of_another_configuration_is_not_done(sessions, capsys, tmp_path):
    """A point whose committed copy was run with another configuration (here μ = 1 in the file,
    0.5 now), or lacks the rigidity measures the sweep asks for, is planned as new, saying why."""
    from shearnet.cli import main

    s = sessions
    for extra, why in (('[config]\ncontact = { mu = 0.5 }\n',
                        "the committed copy's configuration differs in 'contact.mu' (file: 1.0, now: 0.5)"),
                       ('[config]\nanalysis = { network = true, rigidity = true }\n',
                        "the committed copy has no rigidity measures ([analysis] rigidity = true)")):
        f = s["full"].parent / "changed.toml"
        f.write_text(s["full"].read_text() + extra)
        assert main(["sweep", str(f), "--out", str(tmp_path / "fresh"), "--done", str(s["dest"]), "--dry-run"]) == 0
        lines = [ln for ln in capsys.readouterr().out.splitlines() if not ln.startswith("expected: ")]
        assert len(lines) == 3 and all(": new (≈ " in ln and ln.endswith(f" - {why}") for ln in lines), lines


def test_done_folder_must_be_a_compact_folder(sessions, capsys, tmp_path):
    """--done naming a missing folder, or one without index.json: one line, no traceback."""
    from shearnet.cli import main
    from shearnet.errors import ConfigError

    (tmp_path / "empty").mkdir()
    for folder, msg in ((tmp_path / "missing", "no such folder"), (tmp_path / "empty", "no index.json there")):
        assert main(["sweep", str(sessions["full"]), "--out", str(tmp_path / "o"), "--done", str(folder)]) == 2
        err = capsys.readouterr().err
        assert err == f"shearnet sweep: error: --done {folder}: {msg}" + err.split(msg, 1)[1] and err.count("\n") == 1
        assert "Traceback" not in err
        with pytest.raises(ConfigError, match=msg):
            run_sweep(load_sweep(sessions["full"]), tmp_path / "o", done=folder, progress=False)
    assert not (tmp_path / "o").exists()


def test_reanalyse_recomputes_the_analysis_and_keeps_the_simulation(tmp_path, client):
    """``--reanalyse``: a finished point whose /analysis was written by an older version (here:
    ⟨n⟩ overwritten) is analysed again — the series equal a fresh run's — while its simulation
    (the /rheology samples, the step count) is untouched; without the flag it is skipped. An
    unfinished point is left alone: --reanalyse simulates nothing."""
    f = write_sweep(tmp_path, [0.55], [0.1], name="rea")
    out = tmp_path / "out"
    run_sweep(load_sweep(f), out, client=client, progress=False)
    h5 = out / "points/phi0.5500_rate0.1_s3.h5"
    with h5py.File(h5, "a") as g:
        n_ref, rheo = g["analysis/n"][()], g["rheology/viscosity"][()]
        g["analysis/n"][...] = -1.0  # "an older analysis"
    steps = rows_by_id(out)["phi0.5500_rate0.1_s3"]["steps"]
    s = run_sweep(load_sweep(f), out, client=client, progress=False)
    assert s["skipped"] == 1 and s["done"] == 0
    with h5py.File(h5, "r") as g:
        assert np.all(g["analysis/n"][()] == -1.0)
    s = run_sweep(load_sweep(f), out, client=client, progress=False, reanalyse=True)
    assert s["done"] == 1 and s["skipped"] == 0 and s["failed"] == 0
    with h5py.File(h5, "r") as g:
        assert np.array_equal(g["analysis/n"][()], n_ref) and n_ref.max() >= 0
        assert np.array_equal(g["rheology/viscosity"][()], rheo)
    assert rows_by_id(out)["phi0.5500_rate0.1_s3"]["steps"] == steps
    # "missing": only the measures /analysis lacks — f_k_network comes back, the stale ⟨n⟩ stays
    with h5py.File(h5, "a") as g:
        fkn = g["analysis/f_k_network"][()]
        del g["analysis/f_k_network"], g["analysis/shell_size_network"]
        g["analysis/n"][...] = -1.0
    s = run_sweep(load_sweep(f), out, client=client, progress=False, reanalyse="missing")
    assert s["done"] == 1 and s["failed"] == 0
    with h5py.File(h5, "r") as g:
        assert np.array_equal(g["analysis/f_k_network"][()], fkn) and "shell_size_network" in g["analysis"]
        assert np.all(g["analysis/n"][()] == -1.0)
    from shearnet.errors import ConfigError

    with pytest.raises(ConfigError, match="reanalyse must be"):
        run_sweep(load_sweep(f), out, client=client, progress=False, reanalyse="some")
    longer = load_sweep(f)
    longer.points[0].strain = 0.06  # now unfinished: not resumed by --reanalyse
    s = run_sweep(longer, out, client=client, progress=False, reanalyse=True)
    assert s["done"] == 0 and s["failed"] == 0
    assert rows_by_id(out)["phi0.5500_rate0.1_s3"]["steps"] == steps


def test_log_names_the_part_of_each_point():
    """Two parts at the same φ, rate and seed (the pilot's variants) must not log the same line:
    the calibration sweep's queue showed three identical "phi=0.56 rate=0.024 seed=1" lines."""
    from shearnet.sweep.driver import _describe, _head

    spec = expand({"sweep": {"phi": [0.5], "rate": [0.1], "N": 20, "strain": 0.1, "part": [
        {"label": "soft", "config": {"contact": {"kn": "1000h"}}},
        {"label": "stiff", "config": {"contact": {"kn": "9000h"}}}]}})
    soft, stiff = spec.points
    assert _head(soft) == "soft phi=0.5 rate=0.1 seed=1" and _head(stiff) == "stiff phi=0.5 rate=0.1 seed=1"
    assert _describe(stiff, {"status": "failed", "error": "x"}).endswith("stiff phi=0.5 rate=0.1 seed=1: x")
    plain = expand({"sweep": {"phi": [0.5], "rate": [0.1], "N": 20, "strain": 0.1}}).points[0]
    assert _head(plain) == "phi=0.5 rate=0.1 seed=1"


def test_end_by_leaves_the_rest_for_the_next_session(tmp_path, client):
    """A session of fixed length: past --end-by no point starts (a point that cannot finish before
    the machine goes is lost work); those points stay pending with the reason, nothing is written
    for them, and the next run starts them as new."""
    import time as _time

    f = write_sweep(tmp_path, [0.55], [0.05, 0.2])
    spec = load_sweep(f)
    out = tmp_path / "out"
    summ = run_sweep(spec, out, client=client, progress=False, poll=0.2, end_by=_time.time() - 1)
    assert summ["deferred"] == 2 and summ["done"] == 0 and summ["failed"] == 0
    rows = rows_by_id(out)
    assert {r["status"] for r in rows.values()} == {"pending"}
    assert all(r["error"].startswith("not started: past --end-by ") for r in rows.values())
    assert not list((out / "points").glob("*.h5")) and not list((out / "points").glob("*.task.json"))
    from shearnet.sweep.driver import Index, plan

    assert [a for _, a, _, _ in plan(spec, out, Index(out, spec), None, False)] == ["new", "new"]


def _row(label, phi, rate, wps, status="done"):
    return {"label": label, "phi": phi, "rate": rate, "wall_per_strain": wps, "status": status}


def test_end_by_cost_comes_from_the_nearest_finished_points():
    """The cost per unit strain at (part, φ, γ̇): the finished neighbours in rate, the slower of the
    two (across a DST jump the cost rises 5×: 0.03 between 200 s at 0.02 and 1000 s at 0.04 is
    expected at 1000), in the part and in every part at that φ, the slower again (part b, run only
    at 0.01, is expected at 0.03 as part a's neighbours say); the largest known at a φ never run;
    unfinished rows and rows without a cost do not count."""
    from shearnet.sweep.budget import cost_per_strain

    rows = [_row("a", 0.56, 0.02, 200.0), _row("a", 0.56, 0.04, 1000.0), _row("a", 0.56, 0.05, 5000.0, "failed"),
            _row("b", 0.56, 0.01, 150.0), _row("a", 0.54, 0.03, 300.0), _row("a", 0.56, 0.06, "")]
    assert cost_per_strain(rows, "a", 0.56, 0.03) == 1000.0
    assert cost_per_strain(rows, "a", 0.56, 0.02) == 200.0  # the point itself (finished elsewhere)
    assert cost_per_strain(rows, "a", 0.56, 0.015) == 200.0 and cost_per_strain(rows, "a", 0.56, 0.08) == 1000.0
    assert cost_per_strain(rows, "b", 0.56, 0.03) == 1000.0 and cost_per_strain(rows, "b", 0.56, 0.01) == 150.0
    assert cost_per_strain(rows, "c", 0.56, 0.005) == 150.0  # part c unknown: the nearest at φ 0.56 (b's 0.01)
    assert cost_per_strain(rows, "a", 0.58, 0.03) == 1000.0  # φ 0.58 never run: the largest known
    assert cost_per_strain([_row("a", 0.56, 0.02, 200.0, "pending")], "a", 0.56, 0.02) is None


def test_end_by_defers_a_point_that_would_not_finish(tmp_path):
    """execute_point under --end-by: with the sweep's index saying 0.05 costs 600 s per unit strain,
    a point of strain 1 at 0.06 is expected to take 1.25 × 600 s = 12.5 min: deferred with 10 min
    left, started with 20 min left; a resumed point counts only the strain still to run; past
    --end-by execute_point returns the point pending without writing its task."""
    import time as _time

    from shearnet.sweep.budget import may_start
    from shearnet.sweep.point import execute_point, paths, write_json

    out = tmp_path / "out"
    (out / "points").mkdir(parents=True)
    write_json(out / "index.json", {"points": [_row("", 0.55, 0.05, 600.0)]})
    p = paths(out, "phi0.5500_rate0.06_s1")
    task = {"id": "phi0.5500_rate0.06_s1", "strain": 1.0, "paths": {k: str(v) for k, v in p.items()},
            "params": {"label": "", "phi": 0.55, "rate": 0.06}, "done": None}
    now = _time.time()
    ok, why = may_start({**task, "end_by": now + 600}, now)
    assert not ok and why.startswith("not started: expected ≈ 12 min (strain 1 × 600 s per unit strain") \
        and "10 min left before --end-by" in why
    assert may_start({**task, "end_by": now + 1200}, now) == (True, "")
    assert may_start(task, now) == (True, "")  # no --end-by
    write_json(p["progress"], {"strain": 0.5, "target": 1.0})  # an interrupted run at strain 0.5: 6.25 min
    assert may_start({**task, "end_by": now + 600}, now) == (True, "")
    rec = execute_point({**task, "end_by": now - 1})
    assert rec["status"] == "pending" and rec["deferred"] and not p["task"].exists()
    # a committed copy's index (--done) counts as well
    write_json(out / "index.json", {"points": []})
    done = tmp_path / "done"
    done.mkdir()
    write_json(done / "index.json", {"points": [_row("", 0.55, 0.07, 6000.0)]})
    assert not may_start({**task, "end_by": now + 3600, "done": str(done)}, now)[0]


def test_end_by_counts_a_point_that_finished_before_the_index_knew(tmp_path):
    """The race seen in the production (2026-12-23): a worker starts its next point as soon as
    the last one has written its result file, 0.6 s before the driver puts it in the index. The
    cost then comes from the result file (and the point's task for its φ and rate): with 600 s
    per unit strain known only there, a point of strain 1 is deferred with 10 min left."""
    import time as _time

    from shearnet.sweep.budget import known_costs, may_start
    from shearnet.sweep.point import paths, write_json

    out = tmp_path / "out"
    (out / "points").mkdir(parents=True)
    write_json(out / "index.json", {"points": [{**_row("", 0.55, 0.05, 600.0), "id": "phi0.5500_rate0.05_s1",
                                                "status": "running", "wall_per_strain": None}]})
    fin = paths(out, "phi0.5500_rate0.05_s1")
    write_json(fin["task"], {"params": {"label": "", "phi": 0.55, "rate": 0.05}})
    write_json(fin["result"], {"id": "phi0.5500_rate0.05_s1", "status": "done", "strain_reached": 2.0, "wall": 1200.0})
    rows = known_costs(out)
    assert [r["wall_per_strain"] for r in rows if r.get("status") == "done"] == [600.0]
    p = paths(out, "phi0.5500_rate0.06_s1")
    task = {"id": "phi0.5500_rate0.06_s1", "strain": 1.0, "paths": {k: str(v) for k, v in p.items()},
            "params": {"label": "", "phi": 0.55, "rate": 0.06}, "done": None}
    now = _time.time()
    ok, why = may_start({**task, "end_by": now + 600}, now)
    assert not ok and "600 s per unit strain" in why
    # once the index has it, it is counted once
    write_json(out / "index.json", {"points": [{**_row("", 0.55, 0.05, 600.0), "id": "phi0.5500_rate0.05_s1"}]})
    assert len([r for r in known_costs(out) if r.get("status") == "done"]) == 1


def test_end_by_times():
    from datetime import datetime

    from shearnet.errors import ConfigError
    from shearnet.sweep.budget import parse_when

    now = datetime(2026, 12, 22, 13, 0).timestamp()
    assert parse_when("+90m", now) == now + 5400 and parse_when("+1h30m", now) == now + 5400
    assert parse_when("+2h", now) == now + 7200
    assert parse_when("14:30", now) == datetime(2026, 12, 22, 14, 30).timestamp()
    assert parse_when("9:05", now) == datetime(2026, 12, 23, 9, 5).timestamp()  # the next 9:05: tomorrow
    for bad in ("14h", "+", "25:00", "soon", "+1d"):
        with pytest.raises(ConfigError, match="give HH:MM"):
            parse_when(bad, now)


def test_part_stages_run_the_main_grid_before_the_extra_seeds():
    """The production study's extra seeds (2 rates × 2 seeds per φ) were interleaved by bisection
    rank with the 11-rate main grid (the second point run was an extra seed); with
    ``stage = 1`` they come after every stage-0 point, interleaved among themselves."""
    from shearnet.errors import ConfigError

    main = {"label": "p", "phi": [0.55, 0.56], "rate": [0.01, 0.02, 0.03, 0.04, 0.05]}
    seeds = {"label": "p", "phi": [0.55], "rate": [0.02, 0.04], "seed": [2, 3], "stage": 1}
    spec = expand({"sweep": {"N": 20, "strain": 0.1, "order": "spread", "part": [main, seeds]}})
    ids = [p.id for p in spec.points]
    assert len(ids) == 14 and all(i.endswith("_s1") for i in ids[:10]) and not any(i.endswith("_s1") for i in ids[10:])
    # stage 0 alone is the bisection order of the main grid: the middle rate first, both φ
    assert ids[:2] == ["p_phi0.5500_rate0.03_s1", "p_phi0.5600_rate0.03_s1"]
    # without stages the first extra seed came second
    flat = expand({"sweep": {"N": 20, "strain": 0.1, "order": "spread",
                             "part": [main, {k: v for k, v in seeds.items() if k != "stage"}]}})
    assert flat.points[1].id == "p_phi0.5500_rate0.02_s2"
    for bad in (-1, 1.5, True, "1"):
        with pytest.raises(ConfigError, match="stage must be an integer >= 0"):
            expand({"sweep": {"N": 20, "strain": 0.1, "part": [{**seeds, "stage": bad}]}})


def test_compact_commit_keeps_each_finished_point_in_git(sweep, tmp_path, capsys, monkeypatch):
    """``python -m shearnet.sweep.compact OUT DEST --commit``: DEST alone is committed when it changed
    (another file staged in the repository stays out of the commit), nothing when it did not;
    ``--watch`` returns once no point is left to run (this sweep: every row done or failed) on
    two rounds one interval apart, so that a sweep started just after the watcher, whose folder
    still holds the previous session's settled index, is not missed."""
    import subprocess

    from shearnet.sweep.compact import main as compact_main, sweep_settled

    repo = tmp_path / "repo"
    dest = repo / "study" / "data" / "tiny"
    dest.mkdir(parents=True)

    def git(*a):
        return subprocess.run(["git", *a], cwd=repo, check=True, capture_output=True, text=True).stdout

    git("init", "-q")
    git("config", "user.email", "t@example.org")
    git("config", "user.name", "t")
    (repo / "other.txt").write_text("staged, not part of the study\n")
    git("add", "other.txt")
    assert sweep_settled(sweep["out"])
    sleeps = []
    monkeypatch.setattr("time.sleep", sleeps.append)
    assert compact_main([str(sweep["out"]), str(dest), "--commit", "--watch", "0.01"]) == 0
    assert sleeps == [0.6]  # settled on the first round, and again one interval later
    assert "committed phi0.5500_rate0.05_s3, phi0.5500_rate0.2_s3" in capsys.readouterr().out
    log = git("log", "--format=%s", "--name-only")
    assert log.startswith("tiny: 2 points (phi0.5500_rate0.05_s3, phi0.5500_rate0.2_s3), compacted by")
    assert "other.txt" not in log and "study/data/tiny/points/phi0.5500_rate0.2_s3.h5" in log
    assert git("diff", "--cached", "--name-only").strip() == "other.txt"
    assert compact_main([str(sweep["out"]), str(dest), "--commit"]) == 0
    assert "nothing new to commit" in capsys.readouterr().out
    assert len(git("log", "--format=%h").split()) == 1


def test_calibration_variants_table(sweep, tmp_path, capsys):
    """study/calibration.py's variants table: at a (φ, γ̇) where a variant ran, each run beside the
    base part's seed-1 run, with z = Δ / √(δ² + δ_base²) from the runs' own averages. The variant
    here is a copy of the base run with its viscosity series 10 % higher: z = 0.1 η / (δ √(1.1² + 1))."""
    import importlib.util
    import shutil
    import sys as _sys

    from shearnet.plots import data as D
    from shearnet.sweep.averages import averages_of

    root = Path(__file__).resolve().parents[2]
    for name in ("findings16", "calibration"):
        spec = importlib.util.spec_from_file_location(name, root / "study" / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        _sys.modules[name] = mod
        spec.loader.exec_module(mod)
    cal = _sys.modules["calibration"]
    src = tmp_path / "cal"
    shutil.copytree(sweep["out"], src)
    idx = json.loads((src / "index.json").read_text())
    done = [r for r in idx["points"] if r["status"] == "done"]
    base = next(r for r in done if r["rate"] == 0.05)
    var_file = "points/plainbound_phi0.5500_rate0.05_s3.h5"
    shutil.copyfile(src / base["file"], src / var_file)
    with h5py.File(src / var_file, "a") as f:
        f["rheology/viscosity"][...] = 1.1 * f["rheology/viscosity"][()]
    idx["points"] = [{**base, "label": cal.BASE_PART, "seed": 1},  # the base is the seed-1 run
                     {**base, "label": "plainbound", "id": "plainbound_phi0.5500_rate0.05_s3", "file": var_file}]
    (src / "index.json").write_text(json.dumps(idx))
    cal.variants(src, min_frames=2)
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| 0.55 |")]
    assert len(lines) == 2 and f"| {cal.BASE_PART} seed 1 |" in lines[0] and "| plainbound seed 3 |" in lines[1]
    a = averages_of(D.load_sweep_dir(src, min_frames=2, part="plainbound").points[0])
    b = averages_of(D.load_sweep_dir(src, min_frames=2, part=cal.BASE_PART).points[0])
    cells = [c.strip() for c in lines[1].split("|")]
    want = 0.1 * b["viscosity"] / (b["viscosity_err"] * math.hypot(1.1, 1.0))
    assert a["viscosity"] == pytest.approx(1.1 * b["viscosity"]) and float(cells[5]) == pytest.approx(want, abs=0.051)
    assert cells[4].startswith(f"{a['viscosity']:.3g} ± ")


def test_study_cost_sums_the_finished_points(tmp_path):
    """study/cost.py: per point steps and wall per unit strain, totals split at ⟨Z⟩ = 2 (two
    unthickened points and one thickened here, a failed one left out), and a clear error on a
    folder without points."""
    import importlib.util

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("study_cost", root / "study" / "cost.py")
    cost = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cost)
    pts = tmp_path / "points"
    pts.mkdir()
    recs = [("a", "done", 5.0, 25000, 1500.0, 30.0, 0.3), ("b", "done", 5.5, 33000, 2200.0, 40.0, 1.0),
            ("c", "done", 5.0, 175000, 7000.0, 600.0, 3.2), ("d", "failed", 1.0, 100, 10.0, 1.0, 0.1)]
    for pid, status, strain, steps, wall, eta, z in recs:
        (pts / f"{pid}.result.json").write_text(json.dumps(
            {"id": pid, "status": status, "strain_reached": strain, "steps": steps, "wall": wall,
             "averages": {"viscosity": eta, "Z": z}}))
    rows = cost.point_costs(tmp_path)
    assert [r["id"] for r in rows] == ["a", "b", "c"]
    t = cost.totals(rows)
    assert t["unthickened"] == {"points": 2, "strain": 10.5, "steps": 58000, "wall": 3700.0}
    assert t["thickened"] == {"points": 1, "strain": 5.0, "steps": 175000, "wall": 7000.0}
    assert t["all"]["steps"] == 233000
    md = cost.markdown(rows)
    assert "| c | 5 | 175000 | 35000 | 1400 | 600 | 3.2 |" in md
    # a run file continued from a checkpoint the record does not hold (the kt pilot's runs carried
    # into the production): its cost is its recorded runs' 0.5 strain, not the 5.5 it reached
    (pts / "e.result.json").write_text(json.dumps(
        {"id": "e", "status": "done", "strain_reached": 5.5, "strain_run": 0.5, "steps": 10000, "wall": 260.0,
         "averages": {"viscosity": 900.0, "Z": 3.4}}))
    e = cost.point_costs(tmp_path)[-1]
    assert e["strain"] == 0.5 and "| e | 0.5 | 10000 | 20000 | 520 | 900 | 3.4 |" in cost.markdown([e])
    assert cost.main([str(tmp_path / "nothing")]) == 2


def test_study_compare_matches_state_points_across_labels(tmp_path):
    """study/compare.py: the state points both folders finished, matched by (φ, γ̇, seed) whatever
    their part labels, side by side with the difference in combined block errors; a point in one
    folder only, another seed, or an unfinished one is left out."""
    import importlib.util

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("study_compare", root / "study" / "compare.py")
    sc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sc)

    def folder(name, label, recs):
        (tmp_path / name).mkdir()
        rows = [{"id": point_id(phi, rate, seed, label), "label": label, "phi": phi, "rate": rate, "seed": seed,
                 "status": status, "strain_reached": 5.0, "steps": steps, "wall": 2500.0,
                 "averages": {"viscosity": eta, "viscosity_err": eta_err, "Z": z, "Z_err": z_err, "n": 0.2, "f3": 0.0}}
                for phi, rate, seed, status, eta, eta_err, z, z_err, steps in recs]
        (tmp_path / name / "index.json").write_text(json.dumps({"points": rows}))
        return tmp_path / name

    a = folder("a", "paper", [(0.56, 0.025, 1, "done", 40.0, 3.0, 0.3, 0.03, 30000),
                              (0.56, 0.025, 2, "done", 1.0, 1.0, 1.0, 1.0, 1),
                              (0.55, 0.05, 1, "done", 50.0, 1.0, 1.0, 0.1, 30000),
                              (0.54, 0.01, 1, "done", 1.0, 1.0, 1.0, 1.0, 1)])
    b = folder("b", "ktauto", [(0.56, 0.025, 1, "done", 66.0, 4.0, 0.7, 0.04, 150000),
                               (0.55, 0.05, 1, "failed", 0, 0, 0, 0, 0)])
    rows = sc.compare(sc.finished_by_state_point(a), sc.finished_by_state_point(b))
    assert [r["id"] for r in rows] == ["phi0.5600_rate0.025_s1"]
    assert rows[0]["viscosity_z"] == pytest.approx(26.0 / 5.0) and rows[0]["Z_z"] == pytest.approx(0.4 / 0.05)
    assert rows[0]["steps"] == (6000.0, 30000.0) and rows[0]["wall"] == (500.0, 500.0)
    assert ("| phi0.5600_rate0.025_s1 | 40 → 66 (+5.2) | 0.3 → 0.7 (+8.0) | 0.2 → 0.2 | 0 → 0 | 6000 → 30000 | 500 → 500 |"
            in sc.markdown(rows))
    # a continued run in b: steps and wall per unit of the strain its recorded runs simulated
    c = folder("c", "cont", [(0.56, 0.025, 1, "done", 66.0, 4.0, 0.7, 0.04, 10000)])
    (tmp_path / "c" / "index.json").write_text((tmp_path / "c" / "index.json").read_text().replace(
        '"strain_reached": 5.0', '"strain_reached": 5.0, "strain_run": 0.5'))
    (r,) = sc.compare(sc.finished_by_state_point(a), sc.finished_by_state_point(c))
    assert r["steps"] == (6000.0, 20000.0) and r["wall"] == (500.0, 5000.0)
    with pytest.raises(SystemExit) as exc:
        sc.main([str(a), str(tmp_path / "none")])
    assert exc.value.code == 2
