"""LF_DEM 2D monolayer outputs (Ly 0): par_ with 'position x' / 'position z' columns (LF_DEM's
outputParFileTxt for twodimension) or with (x, y, z) and y = 0 (older versions)."""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.analysis import Frames, analyze
from shearnet.analysis.rigidity import frame_rigidity
from shearnet.analysis.rigidity.run import RigidityAnalysis
from tests.rigidity.test_pebble2d import patch


def write_lfdem_2d(tmp_path, frames, box, new_style=True):
    """par_/int_ files in LF_DEM's text layout for a 2D run (z re-centred as LF_DEM does)."""
    lx, lz = box
    head = ["# LF_DEM version test", f"# np {frames[0].n}", "# VF 0.7", f"# Lx {lx}", "# Ly 0",
            f"# Lz {lz}", "# flow_type shear", "# data in hydro units."]
    if new_style:
        cols = ["#1: particle index", "#2: radius", "#3: position x", "#4: position z",
                "#5-7: velocity (x, y, z)", "#8-10: angular velocity (x, y, z)", "#11: angle"]
    else:
        cols = ["#1: particle index", "#2: radius", "#3-5: position (x, y, z)",
                "#6-8: velocity (x, y, z)", "#9-11: angular velocity (x, y, z)", "#12: angle"]
    par = head + cols + [""]
    icols = ["#1: particle 1 label", "#2: particle 2 label", "#3: contact state (0 = no contact, ...)",
             "#4-6: normal vector, oriented from particle 1 to particle 2", "#7: dimensionless gap"]
    it = head + icols + [""]
    for f in frames:
        hdr = [f"# cumulated strain : {f.strain}", f"# shear disp : {f.le_offset}", "# shear rate : 0.1"]
        par += hdr
        it += hdr
        for i, (x, _, z) in enumerate(f.positions):
            zc = z - lz if z > lz / 2 else z  # LF_DEM's z ∈ (−L_z/2, L_z/2]
            xc = x - f.le_offset if z > lz / 2 else x
            p = [xc, zc] if new_style else [xc, 0.0, zc]
            par.append(" ".join(str(v) for v in [i, f.radii[i], *p, 0, 0, 0, 0, 0, 0, 0]))
        for (i, j), s in zip(f.pairs, f.state):
            d = f.positions[j] - f.positions[i]
            n = d / np.linalg.norm(d)
            it.append(f"{i} {j} {s} {n[0]} 0 {n[2]} -0.001")
    (tmp_path / "par_2d.dat").write_text("\n".join(par) + "\n")
    (tmp_path / "int_2d.dat").write_text("\n".join(it) + "\n")
    return tmp_path / "par_2d.dat", tmp_path / "int_2d.dat"


@pytest.mark.parametrize("new_style", [True, False])
def test_read_2d_and_rigidity(tmp_path, new_style):
    fr = [patch(s, (0.1, 0.6, 0.3)) for s in (1, 2)]
    for k, f in enumerate(fr):
        f.strain = 0.1 * (k + 1)
        f.le_offset = 0.0
    par, int_ = write_lfdem_2d(tmp_path, fr, (60.0, 60.0), new_style)
    frames = Frames.from_lfdem(par, int_)
    assert frames.attrs["dimension"] == 2 and frames.box[1] == 1.0
    np.testing.assert_allclose(frames.positions[0], fr[0].positions, atol=1e-9)
    ra = RigidityAnalysis().compute(frames)
    for k, f in enumerate(fr):
        r = frame_rigidity(f, dim=2)
        assert (ra.floppy_modes[k], ra.redundant[k]) == (r.floppy_modes, r.redundant)
        np.testing.assert_array_equal(ra.rigid_cluster[k], r.rigid_cluster)
    # constraint cores count 2 per sticking contact in 2D
    assert ra.constraint_coreness.max() <= 2 * 6
    nw = analyze(frames)  # the network analysis reads the same frames
    assert nw.T == 2 and not nw.percolating[:, 1].any()
