"""Readers and writers of LF_DEM configuration files (spec §9.2, reference/README.md).

Text ``.dat``
    Two header lines, ``# <names>`` and ``# <values>``, read as a keyed header exactly as
    LF_DEM does (names and values paired up). Both styles in use are accepted:

    * old: ``# np1 np2 vf lx ly lz vf1 vf2 disp`` (the reference files);
    * new (LF_DEM's generator since ~2017): ``# np1 np2 vf lx ly lz vf1 vf2 dispx dispy``,
      possibly with ``np`` instead of ``np1 np2`` and a ``format`` field (4 or 5).

    ``lx ly lz`` are required; ``disp``/``dispx`` is the Lees–Edwards offset (default 0);
    ``np1 + np2`` (or ``np``), when present, must equal the number of particle lines. Then one
    line ``x y z a`` per particle (blank lines are skipped).

Binary ``.bin`` (little-endian)
    * version 2 (``int32 -1, int32 2``) and the unlabelled version 1 (no marker): ``int32 N``,
      ``float64 φ, Lx, Ly, Lz, δx, δy``, ``N × (x, y, z, a)`` float64, then ``uint32 K`` contacts
      of ``uint32 i, uint32 j, 3 × float64`` tangential stretch, ``3 × float64`` rolling stretch
      (version-1 files may carry ``uint16`` indices; detected as LF_DEM does);
    * version 8 (LF_DEM HEAD's ``bin_format_base_shear``): ``uint32 N``, ``φ, Lx, Ly, Lz``,
      ``N × (x, y, z, a)``, the contacts, then ``δx, δy`` at the end.

Positions
    Returned in the primary cell ``[0, L)³``. A file may hold coordinates in the primary cell
    or re-centred about the box middle (LF_DEM's ``origin_zero_flow`` output convention:
    ``x, y`` shifted by ``-L/2`` and particles of the upper half shown as their LE images
    below, ``z - Lz`` with ``x - δ``). Every coordinate is folded exactly as LF_DEM does when
    it reads a configuration: with the Lees–Edwards offset
    (:func:`shearnet.boundary.lees_edwards.wrap_positions`: crossing ``z`` shifts ``x`` by
    ``±δ``). A re-centred file therefore comes back as a rigid translation of the original
    configuration (physically identical; same gaps and contacts). Coordinates outside
    ``[-L/2, L]`` by more than ``outside_tol`` are an error.

Validation (all :class:`~shearnet.errors.InputFileError`, naming the file and line or
particle): missing or malformed header, wrong column counts, non-numbers, NaN/inf, particles
outside the box, non-positive radii, N mismatch with the header, overlaps beyond
``max_overlap`` (the worst pair and its overlap as a fraction of the smaller radius),
truncated or over-long binary files, unknown format versions, bad contact indices.
"""
from __future__ import annotations

import math
import os
import struct
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ...boundary.lees_edwards import minimum_image, wrap_positions
from ...errors import InputFileError
from .._files import read_bytes

__all__ = [
    "Configuration",
    "read_configuration",
    "read_dat",
    "read_bin",
    "write_dat",
    "write_bin",
    "min_reduced_gap",
    "pair_gap_extremes",
    "DEFAULT_MAX_OVERLAP",
    "DEFAULT_OUTSIDE_TOL",
]

#: default overlap tolerance, as a fraction of the smaller radius of the pair
DEFAULT_MAX_OVERLAP = 0.1
#: default tolerance (units of a) for coordinates just outside the accepted window
DEFAULT_OUTSIDE_TOL = 1e-2

BIN_VERSIONS = (1, 2, 8)


@dataclass
class Configuration:
    """A particle configuration in a sheared periodic cube (units of the small radius a).

    ``positions`` (N, 3) in ``[0, L)³``; ``radii`` (N,); ``box`` (3,); ``le_offset`` the
    Lees–Edwards offset δ_LE in ``[0, Lx)``; ``phi`` the volume fraction computed from the
    radii and the box; ``pairs`` (K, 2) int with ``i < j``, ``stretch_t`` / ``stretch_r``
    (K, 3) the tangential and rolling spring stretches of the stored contacts.
    ``header`` keeps the file's own header values (e.g. the stated ``vf``).
    """

    positions: np.ndarray
    radii: np.ndarray
    box: np.ndarray
    le_offset: float = 0.0
    phi: float = float("nan")
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    stretch_t: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    stretch_r: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    le_offset_y: float = 0.0
    header: dict = field(default_factory=dict)

    def __post_init__(self):
        self.positions = np.ascontiguousarray(self.positions, dtype=np.float64).reshape(-1, 3)
        self.radii = np.ascontiguousarray(self.radii, dtype=np.float64).reshape(-1)
        self.box = np.ascontiguousarray(self.box, dtype=np.float64).reshape(3)
        self.pairs = np.ascontiguousarray(self.pairs, dtype=np.int64).reshape(-1, 2)
        self.stretch_t = np.ascontiguousarray(self.stretch_t, dtype=np.float64).reshape(-1, 3)
        self.stretch_r = np.ascontiguousarray(self.stretch_r, dtype=np.float64).reshape(-1, 3)
        self.le_offset = float(self.le_offset)
        if math.isnan(self.phi) and self.radii.size and np.all(self.box > 0):
            self.phi = volume_fraction(self.radii, self.box)

    @property
    def n(self) -> int:
        return int(self.radii.shape[0])

    #: alias (``contacts`` = the pair list of stored contacts)
    @property
    def contacts(self) -> np.ndarray:
        return self.pairs

    def min_reduced_gap(self) -> tuple[float, int, int]:
        """Minimum reduced gap ξ = 2r/(a_i+a_j) − 2 over all pairs (LE minimum image)."""
        return min_reduced_gap(self.positions, self.radii, self.box, self.le_offset)


def volume_fraction(radii: np.ndarray, box: np.ndarray) -> float:
    return float((4.0 / 3.0) * math.pi * np.sum(np.asarray(radii, dtype=float) ** 3) / np.prod(box))


# ---------------------------------------------------------------------------------------
# Geometry kernels
# ---------------------------------------------------------------------------------------


@njit(cache=True)
def pair_gap_extremes(pos, rad, box, offset):
    """Brute-force scan of all pairs with the Lees–Edwards minimum image.

    Returns ``(min_gap, gi, gj, max_overlap_frac, oi, oj)``: the smallest reduced gap
    ``2r/(a_i+a_j) − 2`` and its pair, and the largest overlap ``(a_i+a_j−r)/min(a_i,a_j)``
    and its pair (0 and -1, -1 if nothing overlaps).
    """
    n = pos.shape[0]
    best = np.inf
    gi = -1
    gj = -1
    worst = 0.0
    oi = -1
    oj = -1
    d = np.empty(3)
    for i in range(n):
        for j in range(i + 1, n):
            for c in range(3):
                d[c] = pos[j, c] - pos[i, c]
            minimum_image(d, box, offset)
            r = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            s = rad[i] + rad[j]
            gap = 2.0 * r / s - 2.0
            if gap < best:
                best = gap
                gi = i
                gj = j
            ov = (s - r) / min(rad[i], rad[j])
            if ov > worst:
                worst = ov
                oi = i
                oj = j
    return best, gi, gj, worst, oi, oj


def min_reduced_gap(positions, radii, box, le_offset: float = 0.0) -> tuple[float, int, int]:
    """``(ξ_min, i, j)``: minimum reduced gap over all pairs, with the LE minimum image."""
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    if pos.shape[0] < 2:
        return math.inf, -1, -1
    g, i, j, _, _, _ = pair_gap_extremes(
        pos, np.ascontiguousarray(radii, dtype=np.float64), np.asarray(box, dtype=np.float64),
        float(le_offset),
    )
    return float(g), int(i), int(j)


# ---------------------------------------------------------------------------------------
# Validation shared by the readers
# ---------------------------------------------------------------------------------------


def _check_box(box, name):
    for c, L in zip("xyz", box):
        if not math.isfinite(L):
            raise InputFileError(f"{name}: box length l{c} = {L} is not a finite number")
        if c == "y" and L == 0:
            raise InputFileError(f"{name}: ly = 0 is a two-dimensional configuration; shearnet is 3D only")
        if L <= 0:
            raise InputFileError(f"{name}: box length l{c} = {L:g} must be > 0")


def _fold_positions(pos, box, offset, name, where, outside_tol):
    """Bring positions into [0, L)³ (see module docstring); ``where(i)`` names particle i."""
    half = 0.5 * box
    ok = np.all(pos >= -half - outside_tol, axis=1) & np.all(pos <= box + outside_tol, axis=1)
    if not ok.all():
        bad = int(np.flatnonzero(~ok)[0])
        c = int(np.flatnonzero((pos[bad] < -half - outside_tol) | (pos[bad] > box + outside_tol))[0])
        raise InputFileError(
            f"{name}: {where(bad)} lies outside the box: {'xyz'[c]} = {pos[bad, c]:.6g} not in "
            f"[0, {box[c]:.6g}] (nor in the re-centred range from -{half[c]:.6g}), "
            f"tolerance {outside_tol:g}"
        )
    pos = np.ascontiguousarray(pos, dtype=np.float64).copy()
    box = np.ascontiguousarray(box, dtype=np.float64)
    wrap_positions(pos, box, float(offset), np.empty((0, 3)), 0.0)
    if np.any(pos >= box):
        # z = -1e-300 + Lz rounds to Lz exactly: a second fold maps it to z = 0 (x - δ)
        wrap_positions(pos, box, float(offset), np.empty((0, 3)), 0.0)
    return pos


def _validate(pos, rad, box, offset, name, where, max_overlap):
    bad = np.flatnonzero(~np.isfinite(pos).all(axis=1) | ~np.isfinite(rad))
    if bad.size:
        i = int(bad[0])
        raise InputFileError(
            f"{name}: {where(i)} has a non-finite value (x y z a = {' '.join(f'{v:g}' for v in pos[i])} {rad[i]:g})"
        )
    bad = np.flatnonzero(rad <= 0)
    if bad.size:
        i = int(bad[0])
        raise InputFileError(f"{name}: {where(i)} has radius {rad[i]:g}; radii must be > 0")
    if max_overlap is not None and pos.shape[0] >= 2:
        _, _, _, worst, oi, oj = pair_gap_extremes(pos, rad, box, float(offset))
        if worst > max_overlap:
            raise InputFileError(
                f"{name}: {where(oi)} and {where(oj)} overlap by {100 * worst:.3g}% of the smaller radius "
                f"(radii {rad[oi]:g}, {rad[oj]:g}); tolerance {100 * max_overlap:.3g}% "
                "(worst pair; pass max_overlap=None to skip this check)"
            )


# ---------------------------------------------------------------------------------------
# Text .dat
# ---------------------------------------------------------------------------------------


def _header_float(meta, key, name, required=True, default=0.0):
    if key not in meta:
        if required:
            raise InputFileError(
                f"{name}:1-2: header has no '{key}' (found: {' '.join(meta) or 'nothing'}); expected e.g. "
                "'# np1 np2 vf lx ly lz vf1 vf2 disp' and a line of values"
            )
        return default
    try:
        v = float(meta[key])
    except ValueError:
        raise InputFileError(f"{name}:2: header value {key} = {meta[key]!r} is not a number") from None
    return v


def _header_int(meta, key, name):
    v = _header_float(meta, key, name)
    if not (math.isfinite(v) and v == int(v) and v >= 0):
        raise InputFileError(f"{name}:2: header value {key} = {meta[key]!r} is not a particle count")
    return int(v)


def read_dat(
    path: str | os.PathLike,
    *,
    max_overlap: float | None = DEFAULT_MAX_OVERLAP,
    outside_tol: float = DEFAULT_OUTSIDE_TOL,
) -> Configuration:
    """Read an LF_DEM text configuration (see module docstring)."""
    name = os.fspath(path)
    data = read_bytes(name, "configuration file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputFileError(
            f"{name}: not a text configuration (undecodable bytes); binary files are read with read_bin"
        ) from None
    return parse_dat(text, name, max_overlap=max_overlap, outside_tol=outside_tol)


def parse_dat(text: str, name: str = "<string>", *, max_overlap=DEFAULT_MAX_OVERLAP,
              outside_tol=DEFAULT_OUTSIDE_TOL) -> Configuration:
    """Parse the text of a ``.dat`` configuration (see :func:`read_dat`)."""
    lines = text.splitlines()
    if len(lines) < 2 or not lines[0].lstrip().startswith("#") or not lines[1].lstrip().startswith("#"):
        raise InputFileError(
            f"{name}:1: missing header: expected two lines '# np1 np2 vf lx ly lz vf1 vf2 disp' and "
            "'# <values>' before the particles"
        )
    names = lines[0].lstrip()[1:].split()
    values = lines[1].lstrip()[1:].split()
    if len(names) != len(values):
        raise InputFileError(
            f"{name}:2: ill-formed header: line 1 has {len(names)} names ({' '.join(names)}) but line 2 "
            f"has {len(values)} values"
        )
    meta = dict(zip(names, values))
    if "format" in meta and meta["format"] not in ("4", "5"):
        raise InputFileError(
            f"{name}:2: text configuration format {meta['format']} is not supported (only the "
            "plain x y z a formats 4 and 5: no walls, fixed velocities or circular Couette)"
        )
    if "radius_in" in meta or "np_wall1" in meta:
        raise InputFileError(f"{name}:1: configurations with walls are not supported by shearnet")
    box = np.array([_header_float(meta, k, name) for k in ("lx", "ly", "lz")])
    _check_box(box, f"{name}:2")
    if "dispx" in meta:
        offset = _header_float(meta, "dispx", name)
    else:
        offset = _header_float(meta, "disp", name, required=False)
    offset_y = _header_float(meta, "dispy", name, required=False)
    if not math.isfinite(offset) or not math.isfinite(offset_y):
        raise InputFileError(f"{name}:2: the Lees–Edwards displacement is not a finite number")
    if offset_y != 0:
        raise InputFileError(f"{name}:2: dispy = {offset_y:g}: shear in y is not supported (theta_shear = 0)")
    expected_n = None
    if "np1" in meta or "np2" in meta:
        expected_n = _header_int(meta, "np1", name) + _header_int(meta, "np2", name)
    elif "np" in meta:
        expected_n = _header_int(meta, "np", name)

    rows = []
    linenos = []
    for k, raw in enumerate(lines[2:], start=3):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        cols = s.split()
        if len(cols) != 4:
            raise InputFileError(
                f"{name}:{k}: expected 4 columns 'x y z radius', found {len(cols)}: {s[:80]!r}"
            )
        try:
            row = [float(c) for c in cols]
        except ValueError:
            raise InputFileError(f"{name}:{k}: not a number in {s[:80]!r}") from None
        rows.append(row)
        linenos.append(k)
    if not rows:
        raise InputFileError(f"{name}: no particles after the header")
    arr = np.array(rows, dtype=np.float64)
    n = arr.shape[0]
    if expected_n is not None and expected_n != n:
        raise InputFileError(
            f"{name}: the header announces {expected_n} particles but the file has {n} particle lines"
        )

    def where(i):
        return f"line {linenos[i]} (particle {i})"

    where_file = name
    pos, rad = arr[:, :3], arr[:, 3].copy()
    bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
    if bad.size:
        i = int(bad[0])
        raise InputFileError(f"{name}:{linenos[i]}: NaN or infinite value in particle {i}: {lines[linenos[i] - 1].strip()!r}")
    _validate(pos, rad, box, offset, where_file, where, None)
    offset = offset % box[0]
    pos = _fold_positions(pos, box, offset, where_file, where, outside_tol)
    _validate(pos, rad, box, offset, where_file, lambda i: f"particle {i} (line {linenos[i]})", max_overlap)
    cfg = Configuration(pos, rad, box, offset, le_offset_y=offset_y, header=meta)
    _check_phi(cfg, meta, name)
    return cfg


def _check_phi(cfg, meta, name):
    if "vf" not in meta:
        return
    try:
        vf = float(meta["vf"])
    except ValueError:
        raise InputFileError(f"{name}:2: header value vf = {meta['vf']!r} is not a number") from None
    if not (abs(vf - cfg.phi) <= 5e-3):
        raise InputFileError(
            f"{name}: the header says vf = {vf:g} but the particles fill φ = {cfg.phi:.6g} of the box"
        )


def _stated_phi(cfg: Configuration) -> float:
    """The φ to write: the file's own stated value if it came from one, else the computed."""
    try:
        return float(cfg.header["vf"])
    except (KeyError, TypeError, ValueError):
        return cfg.phi


def write_dat(cfg: Configuration, path: str | os.PathLike, *, style: str = "old") -> None:
    """Write ``cfg`` as an LF_DEM text configuration (full precision).

    ``style="old"``: header ``np1 np2 vf lx ly lz vf1 vf2 disp``; ``"new"``: ``... dispx dispy``.
    ``np1`` counts the particles with the smallest radius (LF_DEM lists them first).
    """
    r = cfg.radii
    small = r == r.min()
    np1 = int(small.sum())
    np2 = cfg.n - np1
    vol = np.prod(cfg.box)
    vf1 = (4.0 / 3.0) * math.pi * float(np.sum(r[small] ** 3)) / vol
    vf2 = (4.0 / 3.0) * math.pi * float(np.sum(r[~small] ** 3)) / vol
    f = repr
    phi = _stated_phi(cfg)
    L = [f(float(v)) for v in cfg.box]
    if style == "old":
        head = "# np1 np2 vf lx ly lz vf1 vf2 disp\n"
        vals = f"# {np1} {np2} {f(phi)} {' '.join(L)} {f(vf1)} {f(vf2)} {f(cfg.le_offset)}\n"
    elif style == "new":
        head = "# np1 np2 vf lx ly lz vf1 vf2 dispx dispy\n"
        vals = f"# {np1} {np2} {f(phi)} {' '.join(L)} {f(vf1)} {f(vf2)} {f(cfg.le_offset)} {f(cfg.le_offset_y)}\n"
    else:
        raise ValueError(f"style must be 'old' or 'new', not {style!r}")
    with open(path, "w", encoding="ascii") as fh:
        fh.write(head)
        fh.write(vals)
        for p, a in zip(cfg.positions, r):
            fh.write(f"{f(float(p[0]))} {f(float(p[1]))} {f(float(p[2]))} {f(float(a))}\n")


# ---------------------------------------------------------------------------------------
# Binary .bin
# ---------------------------------------------------------------------------------------


class _Reader:
    def __init__(self, data: bytes, name: str):
        self.data = data
        self.pos = 0
        self.name = name

    def take(self, fmt: str, what: str):
        size = struct.calcsize(fmt)
        if self.pos + size > len(self.data):
            raise InputFileError(
                f"{self.name}: truncated binary configuration: {what} needs {size} bytes at offset "
                f"{self.pos}, but the file has only {len(self.data)} bytes"
            )
        out = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return out

    def array(self, count: int, cols: int, what: str) -> np.ndarray:
        size = 8 * count * cols
        if self.pos + size > len(self.data):
            raise InputFileError(
                f"{self.name}: truncated binary configuration: {what} ({count} × {cols} float64) needs "
                f"{size} bytes at offset {self.pos}, but only {len(self.data) - self.pos} remain"
            )
        a = np.frombuffer(self.data, dtype="<f8", count=count * cols, offset=self.pos).reshape(count, cols)
        self.pos += size
        return a.astype(np.float64)


def _read_contacts(rd: _Reader, n: int, allow_ushort: bool):
    (k,) = rd.take("<I", "the number of contacts")
    ushort = False
    if allow_ushort and k > 0 and rd.pos + 4 <= len(rd.data):
        (p0,) = struct.unpack_from("<I", rd.data, rd.pos)
        ushort = p0 > n
    rec = np.dtype([("i", "<u2" if ushort else "<u4"), ("j", "<u2" if ushort else "<u4"),
                    ("t", "<f8", 3), ("r", "<f8", 3)])
    size = rec.itemsize * k
    if rd.pos + size > len(rd.data):
        raise InputFileError(
            f"{rd.name}: truncated binary configuration: {k} contacts need {size} bytes at offset "
            f"{rd.pos}, but only {len(rd.data) - rd.pos} remain"
        )
    recs = np.frombuffer(rd.data, dtype=rec, count=k, offset=rd.pos)
    rd.pos += size
    pairs = np.stack([recs["i"].astype(np.int64), recs["j"].astype(np.int64)], axis=1).reshape(-1, 2)
    st = recs["t"].astype(np.float64).reshape(-1, 3)
    sr = recs["r"].astype(np.float64).reshape(-1, 3)
    bad = np.flatnonzero((pairs >= n).any(axis=1) | (pairs[:, 0] == pairs[:, 1]))
    if bad.size:
        c = int(bad[0])
        raise InputFileError(
            f"{rd.name}: stored contact {c} joins particles {pairs[c, 0]} and {pairs[c, 1]}, not a valid "
            f"pair of {n} particles"
        )
    if not (np.isfinite(st).all() and np.isfinite(sr).all()):
        raise InputFileError(f"{rd.name}: a stored contact stretch is NaN or infinite")
    # store i < j; the tangential stretch is odd under i <-> j, the rolling one even
    swap = pairs[:, 0] > pairs[:, 1]
    pairs[swap] = pairs[swap][:, ::-1]
    st[swap] *= -1.0
    return pairs, st, sr


def read_bin(
    path: str | os.PathLike,
    *,
    max_overlap: float | None = DEFAULT_MAX_OVERLAP,
    outside_tol: float = DEFAULT_OUTSIDE_TOL,
) -> Configuration:
    """Read an LF_DEM binary configuration (see module docstring)."""
    name = os.fspath(path)
    data = read_bytes(name, "configuration file")
    return parse_bin(data, name, max_overlap=max_overlap, outside_tol=outside_tol)


def parse_bin(data: bytes, name: str = "<bytes>", *, max_overlap=DEFAULT_MAX_OVERLAP,
              outside_tol=DEFAULT_OUTSIDE_TOL) -> Configuration:
    rd = _Reader(bytes(data), name)
    (first,) = rd.take("<i", "the format marker")
    if first == -1:
        (version,) = rd.take("<i", "the format version")
    elif first > 0:
        version = 1
        rd.pos = 0
    else:
        raise InputFileError(
            f"{name}: not an LF_DEM binary configuration (first int32 is {first}, expected -1 or N > 0)"
        )
    if version not in BIN_VERSIONS:
        raise InputFileError(
            f"{name}: binary configuration format version {version} is not supported "
            f"(supported: {', '.join(map(str, BIN_VERSIONS))})"
        )
    if version in (1, 2):
        (n,) = rd.take("<i", "the particle number")
        phi, lx, ly, lz, dx, dy = rd.take("<6d", "φ, box and LE displacement")
    else:
        (n,) = rd.take("<I", "the particle number")
        phi, lx, ly, lz = rd.take("<4d", "φ and box")
        dx = dy = 0.0
    if n <= 0:
        raise InputFileError(f"{name}: the file announces {n} particles")
    box = np.array([lx, ly, lz])
    _check_box(box, name)
    if n > (len(rd.data) - rd.pos) // 32 + 1:
        raise InputFileError(
            f"{name}: truncated binary configuration: {n} particles need {32 * n} bytes at offset "
            f"{rd.pos}, but only {len(rd.data) - rd.pos} remain"
        )
    arr = rd.array(n, 4, f"the {n} particles")
    pairs, st, sr = _read_contacts(rd, n, allow_ushort=(version == 1))
    if version == 8:
        dx, dy = rd.take("<2d", "the LE displacement")
    if rd.pos != len(rd.data):
        raise InputFileError(
            f"{name}: {len(rd.data) - rd.pos} unexpected bytes after the end of a version-{version} "
            f"binary configuration of {n} particles (wrong format?)"
        )
    if not (math.isfinite(dx) and math.isfinite(dy)):
        raise InputFileError(f"{name}: the Lees–Edwards displacement is not a finite number")
    if dy != 0:
        raise InputFileError(f"{name}: LE displacement y = {dy:g}: shear in y is not supported")

    def where(i):
        return f"particle {i}"

    pos, rad = arr[:, :3].copy(), arr[:, 3].copy()
    _validate(pos, rad, box, dx, name, where, None)
    offset = dx % lx
    pos = _fold_positions(pos, box, offset, name, where, outside_tol)
    _validate(pos, rad, box, offset, name, where, max_overlap)
    cfg = Configuration(pos, rad, box, offset, pairs=pairs, stretch_t=st, stretch_r=sr,
                        le_offset_y=dy, header={"vf": repr(phi), "version": version})
    _check_phi(cfg, {"vf": repr(phi)}, name)
    return cfg


def write_bin(cfg: Configuration, path: str | os.PathLike, *, version: int = 2) -> None:
    """Write ``cfg`` in LF_DEM's binary layout (version 2, or 8 = LF_DEM HEAD)."""
    n = cfg.n
    parts = []
    if version == 2:
        parts.append(struct.pack("<iii", -1, 2, n))
        parts.append(struct.pack("<6d", _stated_phi(cfg), *cfg.box, cfg.le_offset, cfg.le_offset_y))
    elif version == 8:
        parts.append(struct.pack("<iiI", -1, 8, n))
        parts.append(struct.pack("<4d", _stated_phi(cfg), *cfg.box))
    else:
        raise ValueError(f"version must be 2 or 8, not {version}")
    arr = np.empty((n, 4), dtype="<f8")
    arr[:, :3] = cfg.positions
    arr[:, 3] = cfg.radii
    parts.append(arr.tobytes())
    k = cfg.pairs.shape[0]
    rec = np.zeros(k, dtype=[("i", "<u4"), ("j", "<u4"), ("t", "<f8", 3), ("r", "<f8", 3)])
    rec["i"] = cfg.pairs[:, 0]
    rec["j"] = cfg.pairs[:, 1]
    rec["t"] = cfg.stretch_t
    rec["r"] = cfg.stretch_r
    parts.append(struct.pack("<I", k))
    parts.append(rec.tobytes())
    if version == 8:
        parts.append(struct.pack("<2d", cfg.le_offset, cfg.le_offset_y))
    with open(path, "wb") as fh:
        fh.write(b"".join(parts))


def read_configuration(path: str | os.PathLike, **kw) -> Configuration:
    """Read a text or binary LF_DEM configuration, chosen by content (text starts with '#')."""
    name = os.fspath(path)
    head = read_bytes(name, "configuration file", 1)
    if head == b"":
        raise InputFileError(f"{name}: empty configuration file")
    if head in (b"#", b" ", b"\t"):
        return read_dat(name, **kw)
    return read_bin(name, **kw)
