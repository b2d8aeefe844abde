"""The run-level rigidity analyser, its HDF5 layout and the on-the-fly writer."""
from __future__ import annotations

import h5py
import numpy as np
import pytest

from shearnet.analysis import analyze
from shearnet.analysis.rigidity import frame_rigidity
from shearnet.analysis.rigidity.run import RigidityAnalysis, RigidityWriter, read_rigidity
from shearnet.errors import NotComputedError, OutputError


@pytest.fixture(scope="module")
def analysed(lfdem_frames):
    return RigidityAnalysis().compute(lfdem_frames)


def test_batch_equals_frames(lfdem_frames, analysed):
    for t in (1, 4):
        r = frame_rigidity(lfdem_frames[t])
        assert analysed.floppy_modes[t] == r.floppy_modes and analysed.redundant[t] == r.redundant
        np.testing.assert_array_equal(analysed.rigid_cluster[t], r.rigid_cluster)
    one = RigidityAnalysis().compute(lfdem_frames[4])
    assert one.floppy_modes == analysed.floppy_modes[4]
    assert one.constraint_coreness.shape == (500,)
    with pytest.raises(NotComputedError):
        RigidityAnalysis().floppy_modes


def test_rigid_cluster_and_three_core(lfdem_frames, analysed):
    # γ = 0.5, 0.75, 1: one percolating rigid cluster holding 377/381, 363/363, 391/393 of the 3-core
    core3 = analyze(lfdem_frames).coreness >= 3
    big = analysed.largest_member()
    for t in (2, 3, 4):
        assert analysed.rigid_percolating[t].all()
        assert (core3[t] & big[t]).sum() >= 0.985 * core3[t].sum()
    assert not big[1].any()  # γ = 0.25: no 3-core and no rigid cluster


def test_write_read_and_writer(lfdem_frames, analysed, tmp_path):
    nw = analyze(lfdem_frames)
    lt = analysed.lifetimes(nw.coreness)
    p = tmp_path / "r.h5"
    with h5py.File(p, "w") as h:
        h.create_group("analysis").create_dataset("Z", data=nw.Z)
        analysed.write(h, lifetimes=lt)
        with pytest.raises(OutputError, match="already exists"):
            analysed.write(h)
    with h5py.File(p, "r") as h:
        back = read_rigidity(h)
        assert "Z" in h["analysis"]  # the network analysis is left alone
        assert set(h["analysis/lifetimes"]) == {"rigid", "lcc", "core3"}
        assert h["analysis/lifetimes/core3"].attrs["mean_lifetime"] == pytest.approx(lt["core3"].mean_lifetime)
    for k in ("floppy_modes", "redundant", "rigid_cluster", "constraint_coreness", "rigid_percolating"):
        np.testing.assert_array_equal(back[k], analysed.result[k])
    w = RigidityWriter()
    for f in lfdem_frames:
        w(f)
    with h5py.File(tmp_path / "w.h5", "w") as h:
        a = w.finalize(h, coreness=nw.coreness)
    np.testing.assert_array_equal(a.result["rigid_cluster"], analysed.result["rigid_cluster"])


def test_run_figure(lfdem_frames, analysed, tmp_path):
    from shearnet.analysis.rigidity.figures import run_figure

    nw = analyze(lfdem_frames)
    fig = run_figure(analysed, nw.coreness, nw.Z, tmp_path / "rig.png")
    assert (tmp_path / "rig.png").stat().st_size > 10_000
    assert len(fig.axes) == 4
