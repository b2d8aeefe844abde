"""What a viewer gets from one frame of a run file, and the sheared box in HOOMD's convention.

Geometry (docs/format.md): shearnet's flow axis is x, vorticity y, gradient z; the primary
cell is ``[0, Lx) × [0, Ly) × [0, Lz)`` and the periodic image above it (z + Lz) is shifted
by the Lees–Edwards offset δ in x (spec §2.3). The lattice vectors of the sheared cell are
therefore

    a1 = (Lx, 0, 0),   a2 = (0, Ly, 0),   a3 = (δ, 0, Lz).

HOOMD-blue / GSD describe a triclinic box by ``[Lx, Ly, Lz, xy, xz, yz]`` with
``a1 = (Lx, 0, 0)``, ``a2 = (xy·Ly, Ly, 0)``, ``a3 = (xz·Lz, yz·Lz, Lz)``, centred on the
origin. The axes are kept as they are (x flow, y vorticity, z gradient), so the whole shear
sits in one tilt factor:

    xy = 0,   yz = 0,   xz = δ'/Lz,   δ' = δ folded into [−Lx/2, Lx/2)

(δ and δ' differ by a multiple of Lx, a lattice vector: the same periodic system with the
least skewed box). HOOMD's minimum image (z first, shifting x by ∓xz·Lz = ∓δ', then y, x) is
then the same rule as :func:`shearnet.boundary.lees_edwards.minimum_image`. Positions are
translated into the centred box, ``r = p − (Lx/2 + δ'/2, Ly/2, Lz/2)``, and folded in x so
that ``r_x − xz·r_z ∈ [−Lx/2, Lx/2)`` (HOOMD's "inside the box"); this changes each
position by lattice vectors only.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError, InputFileError
from ..io.hdf5 import open_run
from ..io.sample import CONTACT_FRICTIONLESS, CONTACT_SLIDING, CONTACT_STICKING
from ..sweep.averages import load_point

#: bond type name of each contact state of ``/frames/contacts/state``
CONTACT_TYPES = {CONTACT_FRICTIONLESS: "frictionless", CONTACT_STICKING: "sticking", CONTACT_SLIDING: "sliding"}

#: LF_DEM stress order (xx, xy, xz, yz, yy, zz) → Voigt order xx, yy, zz, xy, xz, yz (OVITO's
#: "Stress Tensor" component order)
VOIGT_FROM_LFDEM = (0, 4, 5, 1, 2, 3)
VOIGT_NAMES = ("xx", "yy", "zz", "xy", "xz", "yz")

#: the group whose (frames × N) datasets, subgroups included (e.g. ``/analysis/rigid_cluster``
#: of the rigidity measures), are exported as per-particle properties named by the dataset
PARTICLE_GROUP = "analysis"


def folded_offset(offset: float, lx: float) -> float:
    """δ folded into [−Lx/2, Lx/2)."""
    return float(offset - lx * np.floor(offset / lx + 0.5))


def hoomd_box(box, offset: float) -> np.ndarray:
    """``[Lx, Ly, Lz, xy, xz, yz]`` of the sheared cell (module docstring)."""
    lx, ly, lz = (float(v) for v in box)
    return np.array([lx, ly, lz, 0.0, folded_offset(offset, lx) / lz, 0.0])


def box_positions(positions: np.ndarray, box, offset: float) -> np.ndarray:
    """Primary-cell positions → positions inside the centred HOOMD box of :func:`hoomd_box`."""
    lx, ly, lz = (float(v) for v in box)
    d = folded_offset(offset, lx)
    r = np.asarray(positions, float) - np.array([0.5 * (lx + d), 0.5 * ly, 0.5 * lz])
    xz = d / lz
    s = r[:, 0] - xz * r[:, 2]
    r[:, 0] -= lx * np.floor(s / lx + 0.5)
    return r


@dataclass
class ViewerFrame:
    """One frame as the writers need it (positions already in the HOOMD box)."""

    index: int
    strain: float
    time: float
    shear_rate: float
    le_offset: float
    box: np.ndarray  # [Lx, Ly, Lz, xy, xz, yz]
    position: np.ndarray  # (N, 3)
    pairs: np.ndarray  # (M, 2)
    state: np.ndarray  # (M,) 1..3
    normal_force: np.ndarray  # (M,)
    #: per-particle properties: name -> (N,) or (N, k) arrays
    particle: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class ViewerRun:
    """A run file opened for export: particle radii and types, and its frames on demand."""

    path: Path
    radius: np.ndarray
    box: np.ndarray
    types: list[str]
    typeid: np.ndarray
    n_frames: int
    #: (frames × N) arrays of /analysis: coreness, degree, rigid_cluster and constraint_coreness when present
    per_frame: dict[str, np.ndarray]

    @classmethod
    def open(cls, path: str | Path) -> "ViewerRun":
        path = Path(path)
        with open_run(path, live=True) as rd:
            radius, box, T, N = rd.radius, rd.box, rd.n_frames, rd.N
            if T == 0:
                raise InputFileError(f"{path}: the run has no frames to export ([output] frames = false, "
                                     "or nothing flushed yet)")
            per_frame = {}

            def take(name, obj):
                if getattr(obj, "shape", None) == (T, N):
                    per_frame.setdefault(name.rsplit("/", 1)[-1], obj[()])

            if PARTICLE_GROUP in rd.file:
                rd.file[PARTICLE_GROUP].visititems(take)
        if "coreness" not in per_frame:  # no (complete) /analysis: the network analysis on the spot
            net = load_point(path).net
            per_frame["coreness"], per_frame["degree"] = net.coreness, net.degree
        radii = np.unique(radius)
        types = [f"a{r:g}" for r in radii]
        typeid = np.searchsorted(radii, radius).astype(np.uint32)
        return cls(path=path, radius=radius, box=box, types=types, typeid=typeid, n_frames=T, per_frame=per_frame)

    def frame(self, t: int) -> ViewerFrame:
        with open_run(self.path, live=True) as rd:
            fr = rd.frame(t)
        particle = {name: np.asarray(a[t]) for name, a in self.per_frame.items()}
        if "total" in fr.particle_stress:
            s = np.asarray(fr.particle_stress["total"], float)
            particle["stress"] = np.ascontiguousarray(s[:, VOIGT_FROM_LFDEM])
            particle["stress_xz"] = s[:, 2]
        pairs = np.asarray(fr.pairs, np.int64).reshape(-1, 2)
        state = np.asarray(fr.state, np.int64)
        for s, name in CONTACT_TYPES.items():
            particle[f"contacts_{name}"] = (np.bincount(pairs[state == s].ravel(), minlength=len(self.radius))
                                            .astype(np.int32))
        return ViewerFrame(index=t, strain=fr.strain, time=fr.time, shear_rate=fr.shear_rate,
                           le_offset=fr.le_offset, box=hoomd_box(self.box, fr.le_offset),
                           position=box_positions(fr.positions, self.box, fr.le_offset),
                           pairs=pairs, state=state, normal_force=np.asarray(fr.normal_force, float),
                           particle=particle)


_SLICE = re.compile(r"^\s*(-?\d+)?\s*(?::\s*(-?\d+)?\s*(?::\s*(\d+)?\s*)?)?$")


def frame_indices(spec: str | None, n_frames: int) -> range:
    """Frames selected by ``a:b`` (Python slice: a, a:, :b, a:b:step; negative from the end)
    or a single index ``a``; ``None`` = every frame."""
    if spec is None:
        return range(n_frames)
    m = _SLICE.match(spec)
    if not m or not spec.strip():
        raise ConfigError(f"--frames {spec!r}: give a:b (a Python slice such as 10:20, :5, -1:, 0::10) or one index")
    a, b, c = (int(g) if g not in (None, "") else None for g in m.groups())
    if ":" not in spec:
        i = a + n_frames if a < 0 else a
        if not 0 <= i < n_frames:
            raise ConfigError(f"--frames {spec}: frame {a} out of range (the run has {n_frames} frames)")
        return range(i, i + 1)
    if c == 0:
        raise ConfigError(f"--frames {spec}: step must be > 0")
    r = range(n_frames)[slice(a, b, c)]
    if len(r) == 0:
        raise ConfigError(f"--frames {spec}: selects no frame (the run has {n_frames} frames)")
    return r
