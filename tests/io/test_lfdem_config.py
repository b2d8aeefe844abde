"""LF_DEM configuration files: reference configurations, round trips, every error class."""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from data import reference_dir
from shearnet.errors import InputFileError
from shearnet.io.lfdem.config import (
    Configuration,
    min_reduced_gap,
    parse_bin,
    parse_dat,
    read_bin,
    read_configuration,
    read_dat,
    write_bin,
    write_dat,
)

REF = reference_dir()
DAT200 = REF / "lfdem-check" / "D3N200VF0.45Bidi1.4_0.5Cubic_1.dat"
BIN200 = REF / "lfdem-check" / "D3N200VF0.45Bidi1.4_0.5Cubic_1.bin"
DAT500 = REF / "lfdem-clm-N500" / "D3N500VF0.56Bidi1.4_0.5Cubic_1_.dat"


def np_min_gap(pos, rad, box, off):
    """Independent numpy all-pairs minimum reduced gap with the LE minimum image (§2.4)."""
    d = pos[None, :, :] - pos[:, None, :]  # x_j - x_i
    up = d[..., 2] > box[2] / 2
    dn = d[..., 2] < -box[2] / 2
    d[..., 2] -= box[2] * up
    d[..., 0] -= off * up
    d[..., 2] += box[2] * dn
    d[..., 0] += off * dn
    for c in (0, 1):
        d[..., c] -= box[c] * np.floor(d[..., c] / box[c] + 0.5)
    r = np.linalg.norm(d, axis=-1)
    s = rad[:, None] + rad[None, :]
    g = 2 * r / s - 2
    np.fill_diagonal(g, np.inf)
    return g.min()


# ---------------------------------------------------------------- reference files


def test_reference_dat_n200():
    c = read_dat(DAT200)
    assert c.n == 200
    assert (c.radii == 1).sum() == 147 and (c.radii == 1.4).sum() == 53
    assert np.all(c.radii[:147] == 1)  # small ones first
    np.testing.assert_allclose(c.box, 13.9626)
    assert c.le_offset == 0 and c.pairs.shape == (0, 2)
    assert c.phi == pytest.approx(0.45, abs=1e-5)
    assert c.header["vf"] == "0.45" and c.header["np1"] == "147"
    assert np.all(c.positions >= 0) and np.all(c.positions < c.box)
    np.testing.assert_array_equal(c.positions[0], [6.58689, 10.1323, 13.892])
    gap, i, j = c.min_reduced_gap()
    assert gap == pytest.approx(0.05760, abs=5e-6)  # spec §11.4
    assert gap == pytest.approx(np_min_gap(c.positions, c.radii, c.box, 0.0), rel=1e-12)


def test_reference_bin_n200():
    c = read_bin(BIN200)
    assert c.n == 200 and (c.radii == 1).sum() == 147
    assert c.le_offset == pytest.approx(0.18221, abs=1e-5)
    assert c.pairs.shape == (0, 2) and c.stretch_t.shape == (0, 3) and c.stretch_r.shape == (0, 3)
    assert c.header["version"] == 2
    np.testing.assert_allclose(c.box, 13.9626)
    gap = c.min_reduced_gap()[0]
    assert gap == pytest.approx(np_min_gap(c.positions, c.radii, c.box, c.le_offset), rel=1e-12)
    # the offset matters: ignoring it would find a spurious overlap across the z boundary
    assert gap == pytest.approx(0.05332, abs=5e-5) and gap > 0
    assert min_reduced_gap(c.positions, c.radii, c.box, 0.0)[0] < 0
    # LF_DEM's first data line of the run started from this file (γ = 5e-5) says min gap 0.0532927
    assert abs(gap - 0.0532927) < 1e-3
    assert read_configuration(BIN200).le_offset == c.le_offset


def test_reference_dat_n500():
    c = read_configuration(DAT500)
    assert c.n == 500 and (c.radii == 1).sum() == 366 and (c.radii == 1.4).sum() == 134
    np.testing.assert_allclose(c.box, 17.6389303175718)
    assert c.phi == pytest.approx(0.56, rel=1e-12)
    gap = c.min_reduced_gap()[0]
    # spec §9.1 says "≈ 0.0102"; LF_DEM's own data_ file at γ = 0 prints 0.0104305
    assert gap == pytest.approx(0.0104305, abs=1e-6)
    assert gap == pytest.approx(np_min_gap(c.positions, c.radii, c.box, 0.0), rel=1e-12)


# ---------------------------------------------------------------- round trips


def _random_config(seed=0, n=30, offset=3.3, contacts=4):
    rng = np.random.default_rng(seed)
    L = 12.0
    g = np.arange(4) * 3.0 + 1.5
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)[:n]
    pos = grid + rng.uniform(-0.2, 0.2, grid.shape)
    rad = np.where(np.arange(n) < n // 2, 1.0, 1.2)
    pairs = np.array([[k, k + 1] for k in range(contacts)])
    return Configuration(pos, rad, np.full(3, L), offset, pairs=pairs,
                         stretch_t=rng.normal(size=(contacts, 3)), stretch_r=rng.normal(size=(contacts, 3)))


@pytest.mark.parametrize("style", ["old", "new"])
def test_dat_roundtrip(tmp_path, style):
    c = _random_config()
    f = tmp_path / "c.dat"
    write_dat(c, f, style=style)
    head = f.read_text().splitlines()[0]
    assert head.endswith("disp" if style == "old" else "dispx dispy")
    d = read_dat(f)
    np.testing.assert_array_equal(d.positions, c.positions)
    np.testing.assert_array_equal(d.radii, c.radii)
    np.testing.assert_array_equal(d.box, c.box)
    assert d.le_offset == c.le_offset and d.phi == pytest.approx(c.phi, rel=1e-15)


@pytest.mark.parametrize("version", [2, 8])
def test_bin_roundtrip_with_contacts(tmp_path, version):
    c = _random_config()
    f = tmp_path / "c.bin"
    write_bin(c, f, version=version)
    d = read_configuration(f)
    assert d.header["version"] == version
    np.testing.assert_array_equal(d.positions, c.positions)
    np.testing.assert_array_equal(d.radii, c.radii)
    assert d.le_offset == c.le_offset
    np.testing.assert_array_equal(d.pairs, c.pairs)
    np.testing.assert_array_equal(d.stretch_t, c.stretch_t)
    np.testing.assert_array_equal(d.stretch_r, c.stretch_r)


def test_reference_bin_rewrite_identical(tmp_path):
    f = tmp_path / "x.bin"
    write_bin(read_bin(BIN200), f)
    assert f.read_bytes() == BIN200.read_bytes()


def test_bin_swapped_pair_flips_tangential_stretch():
    c = _random_config(contacts=1)
    import io

    buf = io.BytesIO()
    c.pairs = np.array([[1, 0]])
    tmp = Path(__file__).parent  # noqa: F841 (no file needed)
    n = c.n
    data = struct.pack("<iii", -1, 2, n) + struct.pack("<6d", c.phi, *c.box, c.le_offset, 0.0)
    arr = np.column_stack([c.positions, c.radii]).astype("<f8").tobytes()
    rec = struct.pack("<II6d", 1, 0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    buf.write(data + arr + struct.pack("<I", 1) + rec)
    d = parse_bin(buf.getvalue(), "s.bin")
    np.testing.assert_array_equal(d.pairs, [[0, 1]])
    np.testing.assert_array_equal(d.stretch_t, [[-1.0, -2.0, -3.0]])
    np.testing.assert_array_equal(d.stretch_r, [[4.0, 5.0, 6.0]])


def test_unlabelled_v1_with_ushort_indices():
    c = _random_config(contacts=0)
    n = c.n
    data = struct.pack("<i", n) + struct.pack("<6d", c.phi, *c.box, c.le_offset, 0.0)
    data += np.column_stack([c.positions, c.radii]).astype("<f8").tobytes()
    data += struct.pack("<I", 1) + struct.pack("<HH6d", 2, 5, *([0.5] * 6))
    d = parse_bin(data, "v1.bin")
    assert d.header["version"] == 1
    np.testing.assert_array_equal(d.pairs, [[2, 5]])


# ---------------------------------------------------------------- positions


def _wrap(pos, box, off):
    from shearnet.boundary.lees_edwards import wrap_positions

    p = np.ascontiguousarray(pos, dtype=float).copy()
    wrap_positions(p, box, off, np.empty((0, 3)), 0.0)
    return p


def test_recentred_coordinates_fold_back(tmp_path):
    c = read_dat(DAT200)
    shifted = c.positions - c.box / 2  # every coordinate re-centred
    f = tmp_path / "centred.dat"
    lines = DAT200.read_text().splitlines()[:2]
    f.write_text("\n".join(lines + [" ".join(map(repr, [*map(float, p), float(a)])) for p, a in zip(shifted, c.radii)]) + "\n")
    d = read_dat(f)
    assert np.all(d.positions >= 0) and np.all(d.positions < d.box)
    np.testing.assert_allclose(d.positions, _wrap(shifted, c.box, 0.0), atol=1e-12)
    assert d.min_reduced_gap()[0] == pytest.approx(c.min_reduced_gap()[0], rel=1e-9)


def test_le_images_fold_with_offset(tmp_path):
    """LF_DEM's par_ convention: x, y re-centred, upper half shown as images below (x - δ)."""
    c = _random_config(contacts=0, offset=3.3)
    L, off = c.box, c.le_offset
    out = c.positions - np.array([L[0] / 2, L[1] / 2, 0.0])
    upper = c.positions[:, 2] > L[2] / 2
    out[upper, 2] -= L[2]
    out[upper, 0] -= off
    out[:, 0] -= L[0] * np.floor(out[:, 0] / L[0] + 0.5)  # x shown in [-Lx/2, Lx/2)
    assert upper.sum() > 5 and out[:, 2].min() < 0
    f = tmp_path / "img.dat"
    write_dat(Configuration(c.positions, c.radii, c.box, off), f)
    text = f.read_text().splitlines()[:2] + [" ".join(map(repr, [*map(float, p), float(a)])) for p, a in zip(out, c.radii)]
    f.write_text("\n".join(text) + "\n")
    d = read_dat(f)
    # a rigid translation of the original by (-Lx/2, -Ly/2, 0), folded with the LE offset
    np.testing.assert_allclose(d.positions, _wrap(c.positions - [L[0] / 2, L[1] / 2, 0], L, off), atol=1e-12)
    assert d.min_reduced_gap()[0] == pytest.approx(c.min_reduced_gap()[0], rel=1e-9)
    # folding without the offset would put the images in the wrong place
    assert not np.allclose(d.positions, _wrap(out, L, 0.0))


def test_positions_slightly_outside_are_folded():
    text = "# np1 np2 vf lx ly lz vf1 vf2 disp\n# 1 1 0.008 10 10 10 0.004 0.004 0\n10.004 5 5 1\n5 5 -0.003 1\n"
    d = parse_dat(text, "s.dat")
    assert np.all(d.positions >= 0) and np.all(d.positions < d.box)
    assert d.positions[0, 0] == pytest.approx(0.004)
    assert d.positions[1, 2] == pytest.approx(10 - 0.003)
    with pytest.raises(InputFileError, match="particle 0\\) lies outside the box: x = 10.05"):
        parse_dat(text.replace("10.004", "10.05"), "s.dat")


# ---------------------------------------------------------------- error classes

HEAD = "# np1 np2 vf lx ly lz vf1 vf2 disp\n# 1 1 0.01 10 10 10 0.005 0.005 0\n"


def dat_err(text, **kw):
    with pytest.raises(InputFileError) as ei:
        parse_dat(text, "e.dat", **kw)
    return str(ei.value)


@pytest.mark.parametrize(
    "text, message",
    [
        ("1 2 3 1\n", "e.dat:1: missing header"),
        ("# np1 np2 vf lx ly lz\n# 1 1 0.01 10 10\n1 1 1 1\n", "e.dat:2: ill-formed header: line 1 has 6 names"),
        ("# np1 np2 vf lx ly\n# 1 1 0.01 10 10\n1 1 1 1\n", "e.dat:1-2: header has no 'lz'"),
        ("# np1 np2 vf lx ly lz\n# 1 1 0.01 10 ten 10\n", "e.dat:2: header value ly = 'ten' is not a number"),
        ("# np1 np2 vf lx ly lz\n# 1 1 0.01 10 0 10\n", "two-dimensional configuration"),
        ("# np1 np2 vf lx ly lz\n# 1 1 0.01 10 -10 10\n", "box length ly = -10 must be > 0"),
        (HEAD, "e.dat: no particles after the header"),
        (HEAD + "1 1 1 1\n5 5 5\n", "e.dat:4: expected 4 columns 'x y z radius', found 3: '5 5 5'"),
        (HEAD + "1 1 1 1\n5 5 5 1 0\n", "e.dat:4: expected 4 columns 'x y z radius', found 5"),
        (HEAD + "1 1 1 1\n5 5 x 1\n", "e.dat:4: not a number in '5 5 x 1'"),
        (HEAD + "1 1 1 1\n5 nan 5 1\n", "e.dat:4: NaN or infinite value in particle 1"),
        (HEAD + "1 1 1 1\n5 inf 5 1\n", "e.dat:4: NaN or infinite value"),
        (HEAD + "1 1 1 1\n5 5 5 0\n", "e.dat: line 4 (particle 1) has radius 0; radii must be > 0"),
        (HEAD + "1 1 1 1\n5 5 5 -1\n", "has radius -1"),
        (HEAD + "1 1 1 1\n5 5 12 1\n", "e.dat: line 4 (particle 1) lies outside the box: z = 12 not in [0, 10]"),
        (HEAD + "1 1 1 1\n5 5 -7 1\n", "lies outside the box: z = -7"),
        (HEAD + "1 1 1 1\n", "header announces 2 particles but the file has 1 particle lines"),
        (HEAD + "1 1 1 1\n2 2 2 1\n3 3 3 1\n", "header announces 2 particles but the file has 3"),
        (HEAD + "1 1 1 1\n2.5 1 1 1\n",
         "particle 0 (line 3) and particle 1 (line 4) overlap by 50% of the smaller radius"),
        ("# np1 np2 vf lx ly lz vf1 vf2 disp\n# 1 1 0.3 10 10 10 0.005 0.005 0\n1 1 1 1\n5 5 5 1\n",
         "the header says vf = 0.3 but the particles fill"),
        ("# np vf lx ly lz format\n# 2 0.01 10 10 10 7\n1 1 1 1\n5 5 5 1\n", "text configuration format 7 is not supported"),
        ("# np1 np2 vf lx ly lz vf1 vf2 dispx dispy\n# 1 1 0.01 10 10 10 0 0 0 1\n1 1 1 1\n5 5 5 1\n",
         "dispy = 1: shear in y is not supported"),
        ("# np1 np2 vf lx ly lz vf1 vf2 disp\n# 1 x 0.01 10 10 10 0 0 0\n1 1 1 1\n5 5 5 1\n", "np2 = 'x' is not a number"),
    ],
)
def test_dat_errors(text, message):
    assert message in dat_err(text)


def test_overlap_tolerance_is_adjustable():
    text = HEAD + "1 1 1 1\n2.95 1 1 1\n"  # 5 % overlap
    assert parse_dat(text, "e.dat").n == 2  # default tolerance 10 %
    assert "overlap by 5%" in dat_err(text, max_overlap=0.01)
    assert parse_dat(HEAD + "1 1 1 1\n1.5 1 1 1\n", "e.dat", max_overlap=None).n == 2


def test_overlap_across_le_boundary_is_found():
    # particle 1 sits just above the top face seen through the LE image shifted by the offset
    text = "# np1 np2 vf lx ly lz vf1 vf2 disp\n# 1 1 0.01 10 10 10 0 0 3\n5 5 0.5 1\n8 5 9.6 1\n"
    assert "overlap by 110%" in dat_err(text)  # image of 1 below the cell: (8-3, 5, -0.4), distance 0.9
    text_no = text.replace("0 0 3\n", "0 0 0\n")
    assert parse_dat(text_no, "e.dat").n == 2


def test_dat_read_errors(tmp_path):
    with pytest.raises(InputFileError, match="configuration file not found"):
        read_dat(tmp_path / "no.dat")
    with pytest.raises(InputFileError, match="configuration file not found"):
        read_configuration(tmp_path / "no.dat")
    with pytest.raises(InputFileError, match="is a directory"):
        read_configuration(tmp_path)
    (tmp_path / "e.dat").write_bytes(b"")
    with pytest.raises(InputFileError, match="empty configuration file"):
        read_configuration(tmp_path / "e.dat")
    (tmp_path / "b.dat").write_bytes(b"# \xff\xfe\n")
    with pytest.raises(InputFileError, match="not a text configuration"):
        read_dat(tmp_path / "b.dat")


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda b: b[:2], "truncated binary configuration: the format marker needs 4 bytes"),
        (lambda b: b[:6], "the format version needs 4 bytes"),
        (lambda b: b[:40], "truncated binary configuration: φ, box and LE displacement needs 48 bytes"),
        (lambda b: b[:100], "truncated binary configuration: 200 particles need 6400 bytes at offset 60, but only 40 remain"),
        (lambda b: b[:-2], "the number of contacts needs 4 bytes"),
        (lambda b: b[:-4] + struct.pack("<I", 3), "3 contacts need 168 bytes"),
        (lambda b: b + b"\0\0", "2 unexpected bytes after the end of a version-2 binary configuration"),
        (lambda b: b[:4] + struct.pack("<i", 5) + b[8:], "binary configuration format version 5 is not supported (supported: 1, 2, 8)"),
        (lambda b: struct.pack("<i", -7) + b[4:], "not an LF_DEM binary configuration (first int32 is -7"),
        (lambda b: b[:60] + struct.pack("<d", float("nan")) + b[68:], "particle 0 has a non-finite value"),
        (lambda b: b[:84] + struct.pack("<d", -1.0) + b[92:], "particle 0 has radius -1"),
        (lambda b: b[:76] + struct.pack("<d", 40.0) + b[84:], "particle 0 lies outside the box: z = 40"),
        (lambda b: b[:12] + struct.pack("<d", 0.3) + b[20:], "the header says vf = 0.3 but the particles fill"),
        (lambda b: b[:44] + struct.pack("<d", float("inf")) + b[52:], "Lees–Edwards displacement is not a finite number"),
        (lambda b: b[:20] + struct.pack("<d", -1.0) + b[28:], "box length lx = -1 must be > 0"),
    ],
)
def test_bin_errors(mutate, message):
    with pytest.raises(InputFileError) as ei:
        parse_bin(mutate(BIN200.read_bytes()), "e.bin")
    assert message in str(ei.value)
    assert str(ei.value).startswith("e.bin")


def test_bin_bad_contact_indices():
    c = _random_config(contacts=0)
    data = struct.pack("<iii", -1, 2, c.n) + struct.pack("<6d", c.phi, *c.box, 0.0, 0.0)
    data += np.column_stack([c.positions, c.radii]).astype("<f8").tobytes()
    bad = data + struct.pack("<I", 1) + struct.pack("<II6d", 3, 3, *([0.0] * 6))
    with pytest.raises(InputFileError, match="stored contact 0 joins particles 3 and 3"):
        parse_bin(bad, "c.bin")
    bad = data + struct.pack("<I", 1) + struct.pack("<II6d", 3, 99, *([0.0] * 6))
    with pytest.raises(InputFileError, match="joins particles 3 and 99, not a valid pair of 30"):
        parse_bin(bad, "c.bin")


# ---------------------------------------------------------------- properties


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=400))
def test_property_random_bytes_only_input_file_error(data):
    try:
        parse_bin(data, "r.bin")
    except InputFileError:
        pass


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 6463), st.integers(0, 255))
def test_property_corrupted_reference_bin(pos, byte):
    data = bytearray(BIN200.read_bytes())
    data[pos] = byte
    try:
        c = parse_bin(bytes(data), "r.bin")
    except InputFileError:
        return
    assert np.all(c.positions >= 0) and np.all(c.positions < c.box)


_lines = st.lists(
    st.one_of(
        st.text(alphabet="0123456789.e- naif#\t", max_size=30),
        st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=6)
        .map(lambda v: " ".join(map(str, v))),
    ),
    max_size=8,
)


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from([HEAD, "# np lx ly lz\n# 2 10 10 10\n", "", "#\n#\n"]), _lines)
def test_property_random_text_only_input_file_error(head, lines):
    text = head + "\n".join(lines)
    try:
        c = parse_dat(text, "r.dat")
    except InputFileError:
        return
    assert np.all(c.positions >= 0) and np.all(c.positions < c.box) and np.all(c.radii > 0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.floats(0, 11.99), st.integers(0, 5), st.sampled_from([2, 8]))
def test_property_bin_roundtrip(tmp_path_factory, seed, offset, k, version):
    c = _random_config(seed, offset=offset, contacts=k)
    f = tmp_path_factory.mktemp("rt") / "c.bin"
    write_bin(c, f, version=version)
    d = read_bin(f)
    np.testing.assert_array_equal(d.positions, c.positions)
    np.testing.assert_array_equal(d.stretch_t, c.stretch_t)
    assert d.le_offset == c.le_offset
