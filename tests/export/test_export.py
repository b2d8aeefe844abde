"""``shearnet export``: GSD and extended XYZ read back, and the sheared box checked against
shearnet's own Lees–Edwards minimum image.

A synthetic run file (N = 30 in a 10 × 8 × 12 box, three frames with δ = 3.7, 8.2 and
−13.1, i.e. folded tilts of both signs) and one short simulated run (N = 40).
"""
from __future__ import annotations

import re

import networkx as nx
import numpy as np
import pytest

gsd_hoomd = pytest.importorskip("gsd.hoomd")

from shearnet.boundary.lees_edwards import pair_separations  # noqa: E402
from shearnet.cli import main as cli  # noqa: E402
from shearnet.config import default_config, load_toml, merge  # noqa: E402
from shearnet.export import export_run, frame_indices  # noqa: E402
from shearnet.io.hdf5 import RunWriter, open_run  # noqa: E402
from shearnet.io.sample import FrameSample  # noqa: E402
from shearnet.errors import ConfigError  # noqa: E402

BOX = np.array([10.0, 8.0, 12.0])
OFFSETS = (3.7, 8.2, -13.1)
N = 30


def hoomd_min_image(d: np.ndarray, box: np.ndarray) -> np.ndarray:
    """HOOMD-blue's BoxDim::minImage for a [Lx, Ly, Lz, xy, xz, yz] box (z, then y, then x)."""
    lx, ly, lz, xy, xz, yz = box
    d = np.array(d, float)
    img = np.rint(d[:, 2] / lz)
    d[:, 0] -= img * xz * lz
    d[:, 1] -= img * yz * lz
    d[:, 2] -= img * lz
    img = np.rint(d[:, 1] / ly)
    d[:, 0] -= img * xy * ly
    d[:, 1] -= img * ly
    d[:, 0] -= np.rint(d[:, 0] / lx) * lx
    return d


def lattice_fractions(pos: np.ndarray, box: np.ndarray) -> np.ndarray:
    lx, ly, lz, xy, xz, yz = box
    A = np.array([[lx, 0, 0], [xy * ly, ly, 0], [xz * lz, yz * lz, lz]])  # rows a1 a2 a3
    return (pos + 0.5 * A.sum(axis=0)) @ np.linalg.inv(A)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    rng = np.random.default_rng(7)
    path = tmp_path_factory.mktemp("export") / "run.h5"
    radius = np.where(np.arange(N) % 2, 1.4, 1.0)
    frames = []
    with RunWriter(path, config=merge(default_config(), {}), radius=radius, box=BOX, phi=0.5, force_unit="cl",
                   rate_in_force_units=0.1, flush_interval=None) as w:
        for t, off in enumerate(OFFSETS):
            pos = rng.random((N, 3)) * BOX
            edges = {tuple(sorted(rng.choice(N, 2, replace=False))) for _ in range(45)}
            pairs = np.array(sorted(edges), np.int32)
            state = rng.integers(1, 4, len(pairs)).astype(np.int8)
            fr = FrameSample(strain=0.1 * t, time=0.1 * t, shear_rate=0.1, le_offset=off, positions=pos,
                             particle_stress={"total": rng.normal(size=(N, 6))}, pairs=pairs, state=state,
                             normal_force=rng.random(len(pairs)))
            w.append_frame(fr)
            frames.append(fr)
    return path, frames


def lcc_coreness(pairs, state, n):
    """Coreness within the largest component of the frictional (state 2, 3) graph (networkx)."""
    g = nx.Graph()
    g.add_edges_from(map(tuple, pairs[state >= 2]))
    out = np.zeros(n, int)
    if g.number_of_edges():
        lcc = g.subgraph(max(nx.connected_components(g), key=len))
        for i, k in nx.core_number(lcc).items():
            out[i] = k
    return out


def test_gsd_box_reproduces_the_lees_edwards_minimum_image(synthetic, tmp_path):
    path, frames = synthetic
    out, n = export_run(path, tmp_path / "run.gsd")
    assert n == 3
    i, j = np.triu_indices(N, 1)
    with gsd_hoomd.open(str(out)) as traj:
        assert len(traj) == 3
        for g, fr in zip(traj, frames):
            box = np.asarray(g.configuration.box, float)
            lx, lz = BOX[0], BOX[2]
            folded = fr.le_offset - lx * np.round(fr.le_offset / lx)
            assert box == pytest.approx([*BOX, 0.0, folded / lz, 0.0], abs=1e-6)
            assert abs(box[4] * lz) <= lx / 2
            pos = np.asarray(g.particles.position, float)
            f = lattice_fractions(pos, box)
            assert np.all(f >= -1e-6) and np.all(f < 1 + 1e-6)  # inside HOOMD's box
            ref, _ = pair_separations(np.asarray(fr.positions), i.astype(np.int64), j.astype(np.int64), BOX,
                                      float(fr.le_offset))
            got = hoomd_min_image(pos[j] - pos[i], box)
            assert np.max(np.abs(got - ref)) < 2e-5  # float32 positions of |r| < 10


def test_gsd_contents(synthetic, tmp_path):
    path, frames = synthetic
    out, n = export_run(path, tmp_path / "part.gsd", "gsd", frames="1:3")
    assert n == 2
    with open_run(path) as rd:
        radius = rd.radius
    with gsd_hoomd.open(str(out)) as traj:
        assert [int(g.configuration.step) for g in traj] == [1, 2]
        for g, fr in zip(traj, frames[1:]):
            assert g.particles.N == N
            assert list(g.particles.types) == ["a1", "a1.4"]
            assert np.array_equal(np.asarray(g.particles.types)[g.particles.typeid], np.where(radius > 1.2, "a1.4", "a1"))
            assert np.allclose(g.particles.diameter, 2 * radius)
            assert list(g.bonds.types) == ["frictionless", "sticking", "sliding"]
            assert np.array_equal(g.bonds.group, fr.pairs)
            assert np.array_equal(g.bonds.typeid + 1, fr.state)
            assert np.allclose(g.log["bonds/normal_force"], fr.normal_force, rtol=1e-6)
            assert g.log["strain"][0] == pytest.approx(fr.strain)
            assert g.log["le_offset"][0] == pytest.approx(fr.le_offset)
            assert np.array_equal(g.log["particles/coreness"], lcc_coreness(fr.pairs, fr.state, N))
            s = fr.particle_stress["total"]  # LF_DEM order xx xy xz yz yy zz -> xx yy zz xy xz yz
            assert np.allclose(g.log["particles/stress"], s[:, [0, 4, 5, 1, 2, 3]], rtol=1e-6, atol=1e-6)
            assert np.allclose(g.log["particles/stress_xz"], s[:, 2], rtol=1e-6, atol=1e-6)
            for st, name in ((1, "frictionless"), (2, "sticking"), (3, "sliding")):
                cnt = np.zeros(N, int)
                for a, b in fr.pairs[fr.state == st]:
                    cnt[a] += 1
                    cnt[b] += 1
                assert np.array_equal(g.log[f"particles/contacts_{name}"], cnt)
            frict = fr.pairs[fr.state >= 2]
            assert np.array_equal(g.log["particles/degree"], np.bincount(frict.ravel(), minlength=N))


def parse_xyz(text: str):
    lines = text.splitlines()
    out = []
    k = 0
    while k < len(lines):
        n = int(lines[k])
        head = lines[k + 1]
        kv = dict(re.findall(r'(\w+)=("[^"]*"|\S+)', head))
        kv = {a: b.strip('"') for a, b in kv.items()}
        spec = kv["Properties"].split(":")
        cols, c = {}, 0
        for name, kind, width in zip(spec[::3], spec[1::3], spec[2::3]):
            cols[name] = (kind, c, int(width))
            c += int(width)
        rows = [ln.split() for ln in lines[k + 2:k + 2 + n]]
        assert all(len(r) == c for r in rows)
        data = {name: np.array([r[c0:c0 + w] for r in rows], dtype=object if kind == "S" else float).squeeze()
                for name, (kind, c0, w) in cols.items()}
        out.append((kv, data))
        k += 2 + n
    return out


def test_xyz_matches_the_gsd_export(synthetic, tmp_path):
    path, frames = synthetic
    export_run(path, tmp_path / "run.gsd")
    xyz, n = export_run(path, tmp_path / "run.xyz")
    assert n == 3
    blocks = parse_xyz(xyz.read_text())
    with gsd_hoomd.open(str(tmp_path / "run.gsd")) as traj:
        for (kv, d), g, fr in zip(blocks, traj, frames):
            lx, ly, lz, xy, xz, yz = g.configuration.box
            cell = np.array(kv["Lattice"].split(), float).reshape(3, 3)
            assert cell == pytest.approx(np.array([[lx, 0, 0], [0, ly, 0], [xz * lz, 0, lz]]), abs=1e-5)
            assert np.array(kv["Origin"].split(), float) == pytest.approx(-0.5 * cell.sum(axis=0))
            assert kv["pbc"] == "T T T" and float(kv["le_offset"]) == pytest.approx(fr.le_offset)
            assert np.allclose(d["pos"], g.particles.position, atol=1e-5)
            assert np.allclose(2 * d["radius"], g.particles.diameter)
            assert list(d["species"]) == list(np.asarray(g.particles.types)[g.particles.typeid])
            assert np.array_equal(d["coreness"], g.log["particles/coreness"])
            assert np.allclose(d["stress"], g.log["particles/stress"], rtol=1e-5, atol=1e-6)


def test_simulated_run_contacts_touch_in_the_exported_box(tmp_path):
    """A real run: every contact bond, measured in the exported box, is a touching pair
    (|d| ≤ a_i + a_j), and the exported coreness is the run's /analysis coreness."""
    from shearnet.runner import run_config

    cfg = merge(default_config(), {"system": {"N": 40, "phi": 0.6, "seed": 3},
                                   "flow": {"rate": 1.0, "unit": "cl"},
                                   "contact": {"model": "critical_load", "mu": 1.0, "kn": "50000h", "kt": "25000h"},
                                   "run": {"strain": 0.05, "sample_interval": 0.01, "frame_interval": 0.01},
                                   "analysis": {"network": True}})
    h5 = tmp_path / "sim.h5"
    run_config(cfg, h5)
    out, n = export_run(h5, tmp_path / "sim.gsd")
    with open_run(h5) as rd:
        radius, T = rd.radius, rd.n_frames
        coreness = rd.file["analysis/coreness"][()]
        le = rd.frames("le_offset")
    assert n == T >= 4 and le[-1] > 0.1
    touching = 0
    with gsd_hoomd.open(str(out)) as traj:
        for t, g in enumerate(traj):
            b = np.asarray(g.bonds.group, int)
            d = hoomd_min_image(g.particles.position[b[:, 1]] - g.particles.position[b[:, 0]],
                                np.asarray(g.configuration.box, float))
            gap = np.linalg.norm(d, axis=1) - radius[b[:, 0]] - radius[b[:, 1]]
            assert np.all(gap < 1e-4), gap.max()
            touching += len(b)
            assert np.array_equal(g.log["particles/coreness"], coreness[t])
    assert touching >= 20  # contacts form from strain 0.03 on (36 in the last three frames)


def test_frame_selection():
    assert list(frame_indices(None, 5)) == [0, 1, 2, 3, 4]
    assert list(frame_indices("1:3", 5)) == [1, 2]
    assert list(frame_indices("-2:", 5)) == [3, 4]
    assert list(frame_indices("::2", 5)) == [0, 2, 4]
    assert list(frame_indices("4", 5)) == [4]
    assert list(frame_indices("-1", 5)) == [4]
    for bad, msg in (("x", "slice"), ("1-3", "slice"), ("7", "out of range"), ("3:3", "no frame"), ("::0", "step")):
        with pytest.raises(ConfigError, match=msg):
            frame_indices(bad, 5)


def test_cli(synthetic, tmp_path, capsys):
    path, _ = synthetic
    assert cli(["export", str(path), "--format", "gsd", "--out", str(tmp_path / "a.gsd"), "--frames", "0:2"]) == 0
    assert "2 frames" in capsys.readouterr().out
    with gsd_hoomd.open(str(tmp_path / "a.gsd")) as traj:
        assert len(traj) == 2
    assert cli(["export", str(path), "--out", str(tmp_path / "a.xyz"), "--frames", "-1"]) == 0
    assert "1 frame " in capsys.readouterr().out
    for args, msg in (([str(path), "--out", str(tmp_path / "a.pdb")], "format 'pdb' is not known"),
                      ([str(path), "--out", str(tmp_path / "a.gsd"), "--frames", "9:"], "selects no frame"),
                      ([str(tmp_path / "missing.h5"), "--out", str(tmp_path / "a.gsd")], "does not exist"),
                      ([str(path), "--out", str(tmp_path / "no" / "a.gsd")], "does not exist")):
        assert cli(["export", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("shearnet export: error:") and msg in err and "\n" not in err


def test_run_without_frames_is_refused(tmp_path):
    p = tmp_path / "empty.h5"
    RunWriter(p, config=merge(default_config(), {}), radius=np.ones(5), box=BOX, phi=0.5, force_unit="cl",
              rate_in_force_units=0.1).close()
    with pytest.raises(Exception, match="no frames to export"):
        export_run(p, tmp_path / "e.gsd")


def test_rigid_cluster_labels_are_exported(synthetic, tmp_path):
    """Per-particle (frames × N) datasets of /analysis subgroups, e.g. the rigidity analysis's
    /analysis/rigidity/rigid_cluster, become particle properties of the same name."""
    import shutil

    import h5py

    path, frames = synthetic
    p = tmp_path / "rigid.h5"
    shutil.copyfile(path, p)
    labels = np.random.default_rng(3).integers(-1, 4, (len(frames), N)).astype(np.int32)
    with h5py.File(p, "a") as f:
        f.create_group("analysis/rigidity")["rigid_cluster"] = labels
    out, _ = export_run(p, tmp_path / "rigid.gsd")
    with gsd_hoomd.open(str(out)) as traj:
        for t, g in enumerate(traj):
            assert np.array_equal(g.log["particles/rigid_cluster"], labels[t])
            assert np.array_equal(g.log["particles/coreness"],
                                  lcc_coreness(frames[t].pairs, frames[t].state, N))  # computed on the spot
