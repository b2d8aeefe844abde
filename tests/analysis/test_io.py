"""Readers (shearnet HDF5, LF_DEM par_/int_/pst_), the /analysis group and the CLI."""
from __future__ import annotations

import argparse
import glob
import re
from pathlib import Path

import h5py
import numpy as np
import pytest

from analysis_helpers import CHECK, REF, random_frames, write_run_h5
from shearnet.analysis import NetworkResult, analyze
from shearnet.analysis.cli import add_parser, main
from shearnet.analysis.frames import Frames
from shearnet.boundary.lees_edwards import pair_separations
from shearnet.errors import InputFileError, OutputError
from shearnet.io.lfdem.output import read_int, read_lfdem, read_par


def _cli(argv):
    p = argparse.ArgumentParser()
    add_parser(p.add_subparsers())
    args = p.parse_args(argv)
    return args.func(args)


# -- LF_DEM files --------------------------------------------------------------------------
def test_head_style_header(lfdem_frames):
    f = read_par(glob.glob(str(REF / "par_*"))[0])
    assert f.style == "head" and len(f) == 5 and f.np == 500 and f.units == "critical_load"
    assert [b.strain for b in f.blocks] == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert [b.shear_disp for b in f.blocks][:3] == [0.0, 4.40973, 8.81947]
    np.testing.assert_allclose(f.box, [17.6389] * 3)
    assert lfdem_frames.strain.tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert (lfdem_frames.positions >= 0).all() and (lfdem_frames.positions < 17.6389).all()
    assert sorted(np.unique(lfdem_frames.radii).tolist()) == [1.0, 1.4]


def test_v2_style_header():
    par = glob.glob(str(CHECK / "par_*rate0.2r.dat"))[0]
    int_ = glob.glob(str(CHECK / "int_*rate0.2r.dat"))[0]
    f = read_int(int_)
    assert f.style == "v2" and len(f) == 2
    assert (f.blocks[1].strain, f.blocks[1].shear_disp, f.blocks[1].shear_rate) == (0.003, 0.0837756, 0.2)
    fr = Frames.from_lfdem(par, int_)
    assert len(fr) == 2 and fr.n == 200
    assert fr.le_offset.tolist() == [0.0418878, 0.0837756]
    # interaction objects not in contact (state 0) are not stored as contacts
    assert (fr.state > 0).all()
    assert len(fr.pairs) == int((f.blocks[0].data[:, 2] > 0).sum() + (f.blocks[1].data[:, 2] > 0).sum())


def test_positions_and_offset_reproduce_lfdem_pair_geometry(lfdem_frames):
    # LF_DEM's own normal vectors and gaps, from our folded positions + Lees–Edwards offset
    f = read_int(glob.glob(str(REF / "int_*"))[0])
    a = lfdem_frames.radii
    for t, b in enumerate(f.blocks):
        ij = b.data[:, :2].astype(np.int64)
        d, _ = pair_separations(lfdem_frames.positions[t], ij[:, 0].copy(), ij[:, 1].copy(),
                                lfdem_frames.box, lfdem_frames.le_offset[t])
        r = np.linalg.norm(d, axis=1)
        np.testing.assert_allclose(d / r[:, None], b.data[:, 3:6], atol=1e-4)
        np.testing.assert_allclose(2 * r / (a[ij[:, 0]] + a[ij[:, 1]]) - 2, b.data[:, 6], atol=1e-4)


def test_pst_stress_groups(tmp_path):
    d = CHECK / "gamma0-hydro"
    fr = Frames.from_lfdem(glob.glob(str(d / "par_*"))[0], glob.glob(str(d / "int_*"))[0],
                           glob.glob(str(d / "pst_*"))[0])
    assert set(fr.stress) == {"total", "hydro", "contact"}
    assert fr.stress["total"][0, 0, 2] == pytest.approx(42.0597)
    r = analyze(fr)
    # no frictional contacts: everything is shell 0, σ̄^0 = N·mean = Σ σ_i
    assert r.core_stress[0, 0] == pytest.approx(fr.stress["total"][0, :, 2].sum())


def test_lfdem_reader_errors(tmp_path):
    with pytest.raises(InputFileError, match="does not exist"):
        read_lfdem(tmp_path / "nope.dat")
    bad = tmp_path / "bad.dat"
    bad.write_text("# np 3\n1 2 3\n")
    with pytest.raises(InputFileError, match="before the first frame header"):
        read_lfdem(bad)
    bad.write_text("# np 3\n# cumulated strain : 0\n# shear disp : 0\n# shear rate : 1\n0 1 x\n")
    with pytest.raises(InputFileError, match="expected numbers"):
        read_lfdem(bad)
    bad.write_text("# np 3\n# Lx 1\n")
    with pytest.raises(InputFileError, match="no frames"):
        read_lfdem(bad)
    ragged = tmp_path / "ragged.dat"
    ragged.write_text("# 0 0 1 0 0\n0 1 1 1 1\n1 1 1 1\n")
    with pytest.raises(InputFileError, match="row 2 has 4 columns"):
        read_lfdem(ragged)


def test_mismatched_par_and_int(tmp_path):
    par = glob.glob(str(REF / "par_*"))[0]
    int_ = glob.glob(str(CHECK / "int_*rate0.2r.dat"))[0]
    with pytest.raises(InputFileError, match="different boxes|np"):
        Frames.from_lfdem(par, int_)


# -- shearnet HDF5 ---------------------------------------------------------------------------
def test_h5_round_trip_and_analysis_group(tmp_path):
    fr = random_frames(n=120, T=5, seed=3)
    fr.shear_rate = np.full(5, 0.1)  # what write_run_h5 stores
    path = tmp_path / "run.h5"
    write_run_h5(path, fr)
    back = Frames.from_h5(path)
    np.testing.assert_array_equal(back.pairs, fr.pairs)
    np.testing.assert_array_equal(back.offsets, fr.offsets)
    ref = analyze(fr)
    res = analyze(back)
    res.assert_equal(ref)
    with h5py.File(path, "a") as h5:
        res.write(h5)
        with pytest.raises(OutputError, match="already exists"):
            res.write(h5)
        res.write(h5, overwrite=True)
        g = h5["analysis"]
        for name in ("strain", "n", "Z", "Z_net", "lcc_fraction", "molloy_reed"):
            assert g[name].shape == (5,)
        assert g["lcc_extent"].shape == (5, 3) and g["percolating"].shape == (5, 3)
        assert g["coreness"].shape == (5, 120)
        K = res.kmax + 1
        assert g["f_k"].shape == (5, K) and g["core_stress"].shape == (5, K)
        np.testing.assert_allclose(g["f_k"][()].sum(axis=1), 1.0)
        assert "frames" in h5 and "rheology" in h5  # other groups untouched
        NetworkResult.read(h5).assert_equal(res)


def _cli_error(argv, capsys) -> str:
    """Run the CLI, require exit status 2 and return the error: one line, no traceback."""
    assert _cli(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


def test_empty_and_truncated_run_files(tmp_path, capsys):
    """Every empty or truncated input: a clear one-line error naming the problem."""
    fr = random_frames(n=40, T=3, seed=6)
    fr.shear_rate = np.full(3, 0.1)
    cases = {}
    cases["missing"] = (tmp_path / "none.h5", "does not exist")
    (tmp_path / "text.h5").write_text("not hdf5")
    cases["not hdf5"] = (tmp_path / "text.h5", "not an HDF5 file")
    (tmp_path / "empty.h5").write_bytes(b"")
    cases["empty file"] = (tmp_path / "empty.h5", "not an HDF5 file")
    good = tmp_path / "good.h5"
    write_run_h5(good, fr)
    (tmp_path / "cut.h5").write_bytes(good.read_bytes()[:5000])
    cases["cut short"] = (tmp_path / "cut.h5", "cannot open .*truncated file")
    with h5py.File(tmp_path / "other.h5", "w") as h5:
        h5.create_group("rheology")
    cases["foreign hdf5"] = (tmp_path / "other.h5", "not a shearnet run file")
    with h5py.File(tmp_path / "bare.h5", "w") as h5:
        h5.attrs.update(format="shearnet-run", format_version=1)
    cases["no groups"] = (tmp_path / "bare.h5", "not a complete shearnet run file")
    # [output] frames = false: the /frames group exists with nothing committed
    nof = tmp_path / "noframes.h5"
    write_run_h5(nof, fr)
    with h5py.File(nof, "a") as h5:
        h5["frames"].attrs["n_committed"] = 0
        h5["frames/contacts"].attrs["n_committed"] = 0
        h5.attrs["config"] = '{"output": {"frames": false}}'
    cases["frames = false"] = (nof, r"holds no frames \(it was run with \[output\] frames = false\)")
    # a writer killed before its first frame
    young = tmp_path / "young.h5"
    write_run_h5(young, fr)
    with h5py.File(young, "a") as h5:
        h5["frames"].attrs["n_committed"] = 0
    cases["no frame yet"] = (young, "holds no frames \\(none was written yet\\)")
    # committed lengths beyond the stored datasets (a damaged file)
    short = tmp_path / "short.h5"
    write_run_h5(short, fr)
    with h5py.File(short, "a") as h5:
        del h5["frames/strain"]
        h5["frames/strain"] = fr.strain[:2]
    cases["datasets shorter than committed"] = (short, "strain has 2 entries for 3 frames")
    for what, (path, msg) in cases.items():
        with pytest.raises(InputFileError, match=msg):
            Frames.from_h5(path)
        assert re.search(msg, _cli_error(["analyze", str(path)], capsys)), what


def test_truncated_analysis_group(tmp_path):
    fr = random_frames(n=40, T=3, seed=6)
    path = tmp_path / "a.h5"
    with h5py.File(path, "w") as h5:
        analyze(fr).write(h5)
        del h5["analysis/Z"]
        h5["analysis/Z"] = np.zeros(2)
    with h5py.File(path) as h5, pytest.raises(InputFileError, match="Z has 2 rows for T = 3 frames"):
        NetworkResult.read(h5)
    with h5py.File(path, "a") as h5:
        del h5["analysis"].attrs["T"]
    with h5py.File(path) as h5, pytest.raises(InputFileError, match="attribute 'T' is missing"):
        NetworkResult.read(h5)
    with h5py.File(path, "a") as h5:
        del h5["analysis"]
    with h5py.File(path) as h5, pytest.raises(InputFileError, match="no /analysis group"):
        NetworkResult.read(h5)


def test_empty_and_truncated_lfdem_files(tmp_path, capsys):
    par = Path(glob.glob(str(REF / "par_*"))[0])
    int_ = Path(glob.glob(str(REF / "int_*"))[0])
    text = par.read_text()
    header = text[: text.index("# cumulated strain")]
    cases = {}
    (tmp_path / "par_empty.dat").write_text("")
    cases["empty par_"] = ((tmp_path / "par_empty.dat", int_), "no frames|empty")
    (tmp_path / "par_head.dat").write_text(header)
    cases["header only"] = ((tmp_path / "par_head.dat", int_), "no frames")
    # the last frame cut in the middle of its particle rows
    lines = text.splitlines(keepends=True)
    (tmp_path / "par_cut.dat").write_text("".join(lines[: len(lines) - 200]))
    cases["last frame cut"] = ((tmp_path / "par_cut.dat", int_), "300 particles, header says 500")
    # int_ with a frame fewer than par_
    itext = int_.read_text()
    (tmp_path / "int_cut.dat").write_text(itext[: itext.rindex("# cumulated strain")])
    cases["int_ a frame short"] = ((par, tmp_path / "int_cut.dat"), "5 frames but .* has 4")
    for what, ((p, i), msg) in cases.items():
        with pytest.raises(InputFileError, match=msg):
            Frames.from_lfdem(p, i)
        err = _cli_error(["analyze", "--lfdem", str(p), str(i), "--out", str(tmp_path / "o.h5")], capsys)
        assert re.search(msg, err), what


# -- CLI ------------------------------------------------------------------------------------
def test_cli_run_file(tmp_path, capsys):
    fr = random_frames(n=100, T=4, seed=4)
    fr.shear_rate = np.full(4, 0.1)
    path = tmp_path / "run.h5"
    write_run_h5(path, fr)
    assert _cli(["analyze", str(path), "--backend", "networkx"]) == 0
    out = capsys.readouterr().out
    assert "frictional contact network" in out and "Molloy" in out
    # 4 frames at strain 0 ... 0.03: the rule averages strain >= 0.015, the last 2 frames
    assert "averaged over strain ≥ 0.015, 2 frames" in out
    with h5py.File(path) as h5:
        NetworkResult.read(h5).assert_equal(analyze(fr))
        assert h5["analysis"].attrs["backend"] == "networkx"
        assert "stats" in h5["analysis"]
    assert _cli(["analyze", str(path)]) == 2  # exists, no --overwrite
    assert "already exists" in capsys.readouterr().err
    assert _cli(["analyze", str(path), "--overwrite"]) == 0


def test_cli_add_computes_only_the_missing_measures(tmp_path, capsys):
    """--add on a group written before a measure existed (kcore_network deleted here) adds that
    measure's series, equal to a full analysis, and leaves every other dataset byte for byte;
    a second --add has nothing to do; a scope other than the group's, or --overwrite with it, is
    an error naming the conflict."""
    fr = random_frames(n=100, T=4, seed=5)
    path = tmp_path / "run.h5"
    write_run_h5(path, fr)
    assert _cli(["analyze", str(path)]) == 0
    with h5py.File(path, "a") as h5:
        g = h5["analysis"]
        del g["f_k_network"], g["shell_size_network"]
        g.attrs["measures"] = g.attrs["measures"].replace(",kcore_network", "")
        kept = {k: g[k][()].copy() for k in g if hasattr(g[k], "shape")}
    capsys.readouterr()
    assert _cli(["analyze", str(path), "--add"]) == 0
    assert "added kcore_network (2 series" in capsys.readouterr().out
    full = analyze(fr)
    with h5py.File(path) as h5:
        g = h5["analysis"]
        np.testing.assert_array_equal(g["f_k_network"][()], full.f_k_network)
        np.testing.assert_array_equal(g["shell_size_network"][()], full.shell_size_network)
        for k, v in kept.items():
            np.testing.assert_array_equal(g[k][()], v, err_msg=k)
        assert "kcore_network" in g.attrs["measures"].split(",")
    assert _cli(["analyze", str(path), "--add"]) == 0
    assert "nothing to add" in capsys.readouterr().out
    assert _cli(["analyze", str(path), "--add", "--scope", "network"]) == 2
    assert "computed with --scope lcc" in capsys.readouterr().err
    assert _cli(["analyze", str(path), "--add", "--overwrite"]) == 2
    assert "give one" in capsys.readouterr().err
    bare = tmp_path / "bare.h5"
    write_run_h5(bare, fr)
    assert _cli(["analyze", str(bare), "--add"]) == 2
    assert "no /analysis group to add to" in capsys.readouterr().err
    par, int_ = glob.glob(str(REF / "par_*"))[0], glob.glob(str(REF / "int_*"))[0]
    assert _cli(["analyze", "--lfdem", par, int_, "--out", str(tmp_path / "none.h5"), "--add"]) == 2
    assert "does not exist: --add needs an /analysis group" in capsys.readouterr().err


def test_analyse_file_add_without_an_analysis_group_runs_the_whole_analysis(tmp_path):
    """``--reanalyse missing`` on a run file whose /analysis is absent: the full analysis and its
    time averages, equal to a plain analyse_file (the read-only probe is closed before the write)."""
    from shearnet.sweep.point import analyse_file

    fr = random_frames(n=60, T=4, seed=7)
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    write_run_h5(a, fr)
    write_run_h5(b, fr)
    analyse_file(a, 0.0, add=True)
    analyse_file(b, 0.0)
    with h5py.File(a, "r") as ga, h5py.File(b, "r") as gb:
        assert "stats" in ga["analysis"] and set(ga["analysis"]) == set(gb["analysis"])
        np.testing.assert_array_equal(ga["analysis/f_k_network"][()], gb["analysis/f_k_network"][()])


def test_cli_lfdem(tmp_path, capsys, lfdem_frames):
    out = tmp_path / "lf.h5"
    par, int_ = glob.glob(str(REF / "par_*"))[0], glob.glob(str(REF / "int_*"))[0]
    assert _cli(["analyze", "--lfdem", par, int_, "--out", str(out)]) == 0
    assert "0.786" in capsys.readouterr().out
    with h5py.File(out) as h5:
        assert h5["analysis/Z"][()].tolist() == [0.0, 2.716, 3.888, 3.824, 4.016]
    assert _cli(["analyze", "--lfdem", par, int_]) == 2
    assert "--out" in capsys.readouterr().err
    assert _cli(["analyze", "--lfdem", par, int_, "--out", str(out), "--overwrite", "--backend", "nope"]) == 2
    assert "available" in capsys.readouterr().err


def test_cli_main_is_callable_with_namespace(tmp_path):
    ns = argparse.Namespace(run=None, lfdem=None, pst=None, out=None, backend="numba", scope="lcc",
                            discard_strain=0.0, overwrite=False, add=False)
    assert main(ns) == 2


def test_shearnet_cli_entry_point(tmp_path, capsys):
    from shearnet.cli import main as shearnet_main

    out = tmp_path / "lf.h5"
    par, int_ = glob.glob(str(REF / "par_*"))[0], glob.glob(str(REF / "int_*"))[0]
    assert shearnet_main(["analyze", "--lfdem", par, int_, "--out", str(out), "--backend", "networkx"]) == 0
    assert "f_3" in capsys.readouterr().out
    assert shearnet_main(["analyze", str(tmp_path / "missing.h5")]) == 2
