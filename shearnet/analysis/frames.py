"""Frames of a run as the network analysis sees them.

A :class:`Frame` is one sample: positions (N×3), radii (N), box (3), Lees–Edwards offset,
strain, contact pairs (M×2) with their states (M) and optionally the per-particle
stresslets (N×6, LF_DEM order ``xx, xy, xz, yz, yy, zz``; total plus hydro / contact
parts). :class:`Frames` holds a whole run in the concatenated layout of the shearnet HDF5
file (``pairs``/``state`` for all frames, ``offsets`` of length T+1), which is what the
batch kernels consume. Readers: shearnet HDF5 runs (``docs/format.md``) and LF_DEM
``par_``/``int_`` (+ optional ``pst_``) outputs.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ..boundary.lees_edwards import wrap_positions
from ..errors import InputFileError
from ..io.hdf5 import open_run
from ..io.lfdem.output import column_index, pst_groups, read_int, read_lfdem, read_par
from ..plugins import get_registry

#: contact states forming the frictional network (2 sticking, 3 sliding)
FRICTIONAL_STATES = (2, 3)
#: index of the xz component in LF_DEM's stress order
XZ = 2
STRESS_PARTS = ("total", "hydro", "contact")


@dataclass
class Frame:
    """One sample of a run (see module docstring)."""

    positions: np.ndarray | None
    radii: np.ndarray | None
    box: np.ndarray
    pairs: np.ndarray
    state: np.ndarray
    le_offset: float = 0.0
    strain: float = 0.0
    n: int | None = None
    stress: np.ndarray | None = None
    stress_hydro: np.ndarray | None = None
    stress_contact: np.ndarray | None = None
    shear_rate: float = float("nan")
    time: float = float("nan")

    def __post_init__(self) -> None:
        self.box = np.asarray(self.box, dtype=float).reshape(3)
        self.pairs = np.asarray(self.pairs, dtype=np.int64).reshape(-1, 2)
        self.state = np.asarray(self.state, dtype=np.int8).reshape(-1)
        if self.positions is not None:
            self.positions = np.ascontiguousarray(self.positions, dtype=float)
        if self.n is None:
            if self.positions is not None:
                self.n = self.positions.shape[0]
            elif self.radii is not None:
                self.n = len(self.radii)
            else:
                raise InputFileError("a Frame needs positions, radii or n to know the particle number")
        _check_shapes(self.n, self.positions, self.radii, self.pairs, self.state,
                      {"stress": self.stress, "stress_hydro": self.stress_hydro,
                       "stress_contact": self.stress_contact})

    @property
    def frictional(self) -> np.ndarray:
        """Bool mask of the frictional contacts (states 2 and 3)."""
        return np.isin(self.state, FRICTIONAL_STATES)

    @property
    def edges(self) -> np.ndarray:
        """Frictional contact pairs (E×2)."""
        return self.pairs[self.frictional]

    def to_networkx(self):
        """The frictional contact network as a ``networkx.Graph`` (all N particles as nodes).

        Node attributes: ``pos`` (if known), ``radius``; edge attribute ``state``.
        """
        import networkx as nx

        g = nx.Graph()
        for i in range(self.n):
            attrs: dict[str, Any] = {}
            if self.positions is not None:
                attrs["pos"] = tuple(self.positions[i])
            if self.radii is not None:
                attrs["radius"] = float(self.radii[i])
            g.add_node(i, **attrs)
        fr = self.frictional
        for (a, b), s in zip(self.pairs[fr], self.state[fr]):
            g.add_edge(int(a), int(b), state=int(s))
        g.graph.update(box=tuple(self.box), le_offset=self.le_offset, strain=self.strain)
        return g

    def to_igraph(self):
        """The frictional contact network as an ``igraph.Graph`` (needs the shearnet-igraph plugin)."""
        backend = get_registry().get("graph_backend", "igraph")
        return backend().to_graph(self)


def _check_shapes(n, positions, radii, pairs, state, stresses) -> None:
    if positions is not None and positions.shape != (n, 3):
        raise InputFileError(f"positions have shape {positions.shape}, expected ({n}, 3)")
    if radii is not None and np.shape(radii) != (n,):
        raise InputFileError(f"radii have shape {np.shape(radii)}, expected ({n},)")
    if pairs.shape[0] != state.shape[0]:
        raise InputFileError(f"{pairs.shape[0]} contact pairs but {state.shape[0]} states")
    if pairs.size and (pairs.min() < 0 or pairs.max() >= n):
        raise InputFileError(f"contact pair index out of range 0..{n - 1} "
                             f"(min {pairs.min()}, max {pairs.max()})")
    for name, s in stresses.items():
        if s is not None and np.shape(s) != (n, 6):
            raise InputFileError(f"{name} has shape {np.shape(s)}, expected ({n}, 6)")


@dataclass
class Frames:
    """A run's frames in the concatenated layout (T frames, N particles, M contacts in all)."""

    n: int
    box: np.ndarray
    pairs: np.ndarray  # (M, 2)
    state: np.ndarray  # (M,)
    offsets: np.ndarray  # (T+1,)
    strain: np.ndarray  # (T,)
    le_offset: np.ndarray  # (T,)
    positions: np.ndarray | None = None  # (T, N, 3)
    radii: np.ndarray | None = None  # (N,)
    stress: dict[str, np.ndarray] = field(default_factory=dict)  # part -> (T, N, 6)
    shear_rate: np.ndarray | None = None
    time: np.ndarray | None = None
    source: str = ""
    attrs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.box = np.asarray(self.box, dtype=float).reshape(3)
        self.pairs = np.ascontiguousarray(np.asarray(self.pairs).reshape(-1, 2), dtype=np.int64)
        self.state = np.ascontiguousarray(np.asarray(self.state).reshape(-1), dtype=np.int8)
        self.offsets = np.ascontiguousarray(self.offsets, dtype=np.int64)
        self.strain = np.asarray(self.strain, dtype=float).reshape(-1)
        self.le_offset = np.ascontiguousarray(self.le_offset, dtype=float).reshape(-1)
        T = len(self.offsets) - 1
        if T < 0 or self.offsets[0] != 0 or self.offsets[-1] != len(self.pairs) or np.any(np.diff(self.offsets) < 0):
            raise InputFileError(f"contact offsets must rise from 0 to the number of contacts "
                                 f"({len(self.pairs)}); got {self.offsets[:3]}...{self.offsets[-3:]}")
        if len(self.state) != len(self.pairs):
            raise InputFileError(f"{len(self.pairs)} contact pairs but {len(self.state)} states")
        for name, arr in (("strain", self.strain), ("le_offset", self.le_offset)):
            if len(arr) != T:
                raise InputFileError(f"{name} has {len(arr)} entries for {T} frames")
        if self.positions is not None:
            self.positions = np.ascontiguousarray(self.positions, dtype=float)
            if self.positions.shape != (T, self.n, 3):
                raise InputFileError(f"positions have shape {self.positions.shape}, expected ({T}, {self.n}, 3)")
        for part, s in self.stress.items():
            if s.shape != (T, self.n, 6):
                raise InputFileError(f"particle stress {part!r} has shape {s.shape}, expected ({T}, {self.n}, 6)")
        if self.pairs.size and (self.pairs.min() < 0 or self.pairs.max() >= self.n):
            raise InputFileError(f"contact pair index out of range 0..{self.n - 1}")

    # -- container protocol ---------------------------------------------------------
    def __len__(self) -> int:
        return len(self.offsets) - 1

    def __getitem__(self, t: int) -> Frame:
        T = len(self)
        if t < 0:
            t += T
        if not 0 <= t < T:
            raise IndexError(f"frame {t} out of range (run has {T} frames)")
        a, b = self.offsets[t], self.offsets[t + 1]
        st = {p: self.stress[p][t] for p in self.stress}
        return Frame(
            positions=None if self.positions is None else self.positions[t],
            radii=self.radii, box=self.box, pairs=self.pairs[a:b], state=self.state[a:b],
            le_offset=float(self.le_offset[t]), strain=float(self.strain[t]), n=self.n,
            stress=st.get("total"), stress_hydro=st.get("hydro"), stress_contact=st.get("contact"),
            shear_rate=float(self.shear_rate[t]) if self.shear_rate is not None else float("nan"),
            time=float(self.time[t]) if self.time is not None else float("nan"),
        )

    def __iter__(self):
        for t in range(len(self)):
            yield self[t]

    def stress_xz(self) -> tuple[np.ndarray, bool]:
        """(3, T, N) xz stresslets (total, hydro, contact) and whether any are present."""
        T = len(self)
        out = np.full((3, T, self.n), np.nan)
        have = False
        for g, part in enumerate(STRESS_PARTS):
            if part in self.stress:
                out[g] = self.stress[part][:, :, XZ]
                have = True
        if have and "total" not in self.stress and "hydro" in self.stress and "contact" in self.stress:
            out[0] = out[1] + out[2]
        return out, have

    # -- constructors ---------------------------------------------------------------
    @classmethod
    def from_frames(cls, frames: Sequence[Frame] | Iterable[Frame]) -> "Frames":
        frames = list(frames)
        if not frames:
            raise InputFileError("no frames given")
        f0 = frames[0]
        for f in frames:
            if f.n != f0.n or not np.array_equal(f.box, f0.box):
                raise InputFileError("frames of one run must share N and the box")
        offsets = np.zeros(len(frames) + 1, dtype=np.int64)
        offsets[1:] = np.cumsum([len(f.pairs) for f in frames])
        stress: dict[str, np.ndarray] = {}
        for part, attr in zip(STRESS_PARTS, ("stress", "stress_hydro", "stress_contact")):
            if all(getattr(f, attr) is not None for f in frames):
                stress[part] = np.stack([getattr(f, attr) for f in frames])
        have_pos = all(f.positions is not None for f in frames)
        return cls(
            n=f0.n, box=f0.box,
            pairs=np.concatenate([f.pairs for f in frames]) if offsets[-1] else np.zeros((0, 2), np.int64),
            state=np.concatenate([f.state for f in frames]) if offsets[-1] else np.zeros(0, np.int8),
            offsets=offsets, strain=[f.strain for f in frames], le_offset=[f.le_offset for f in frames],
            positions=np.stack([f.positions for f in frames]) if have_pos else None,
            radii=f0.radii, stress=stress,
            shear_rate=np.array([f.shear_rate for f in frames]),
            time=np.array([f.time for f in frames]),
        )

    @classmethod
    def from_h5(cls, path: str | Path, *, load_stress: bool = True, live: bool = False) -> "Frames":
        """The committed frames of a shearnet run file (``docs/format.md``).

        ``live=True`` reads a file that a running writer holds (its last flush). A run
        without frames (``[output] frames = false``, or none written yet) is an
        :class:`InputFileError`.
        """
        try:
            rd = open_run(path, live=live)
        except KeyError as exc:  # a group or attribute of the layout is missing
            raise InputFileError(f"{path}: not a complete shearnet run file ({exc.args[0]}; "
                                 "layout in docs/format.md)") from None
        with rd:
            T, M = rd.n_frames, rd.n_contacts
            if T == 0:
                cfg = rd.config if "config" in rd.file.attrs else {}
                why = ("it was run with [output] frames = false" if not cfg.get("output", {}).get("frames", True)
                       else "none was written yet")
                raise InputFileError(f"{path} holds no frames ({why}): nothing to analyse")
            fr = rd.file["frames"]
            stress = {}
            if load_stress:
                for part, key in (("total", "particle_stress"), ("hydro", "particle_stress_hydro"),
                                  ("contact", "particle_stress_contact")):
                    if key in fr:
                        stress[part] = np.asarray(fr[key][:T], dtype=float)
            attrs = rd.attrs
            return cls(
                n=rd.N, box=rd.box, pairs=fr["contacts/pairs"][:M], state=fr["contacts/state"][:M],
                offsets=np.asarray(rd.offsets[: T + 1]), strain=fr["strain"][:T],
                le_offset=fr["le_offset"][:T] if "le_offset" in fr else np.zeros(T),
                positions=fr["positions"][:T] if "positions" in fr else None, radii=rd.radius, stress=stress,
                shear_rate=fr["shear_rate"][:T] if "shear_rate" in fr else None,
                time=fr["time"][:T] if "time" in fr else None, source=str(path),
                attrs={k: attrs[k] for k in ("phi", "rate_in_force_units", "force_unit") if k in attrs})

    @classmethod
    def from_lfdem(cls, par: str | Path, int_: str | Path, pst: str | Path | None = None) -> "Frames":
        """Frames from LF_DEM ``par_`` + ``int_`` (+ optional ``pst_``) outputs.

        Positions are folded back into the primary cell ``[0, L)³`` (LF_DEM re-centres them
        with z ∈ (−L_z/2, L_z/2], showing the upper half as its images below); the frame's
        ``shear disp`` is the Lees–Edwards offset. The contact state (int_ column 3) gives
        the network: states 2 and 3 are frictional. A 2D monolayer (``Ly 0``; LF_DEM writes
        ``position x`` and ``position z`` columns, older versions ``(x, y, z)`` with y = 0)
        becomes disks in the y = 0 plane of a box of unit thickness (so that the volume is the
        area), with ``attrs["dimension"] = 2``.
        """
        fp = read_par(par)
        fi = read_int(int_)
        n = fp.np
        box = fp.box
        if not np.allclose(fi.box, box):
            raise InputFileError(f"{fi.path} and {fp.path} have different boxes ({fi.box} vs {box})")
        two_d = box[1] == 0
        cx, cz = column_index(fp, "position x", -1), column_index(fp, "position z", -1)
        cols = [cx, cz] if (cx >= 0 and cz >= 0) else [2, 4]
        if two_d:
            box = np.array([box[0], 1.0, box[2]])
        if fi.np != n:
            raise InputFileError(f"{fi.path} has np {fi.np} but {fp.path} has np {n}")
        if len(fi) != len(fp):
            raise InputFileError(f"{fp.path} has {len(fp)} frames but {fi.path} has {len(fi)}")
        T = len(fp)
        if T == 0:
            raise InputFileError(f"{fp.path} holds no frames: nothing to analyse")
        positions = np.empty((T, n, 3))
        radii = None
        pairs, states, offsets = [], [], [0]
        for t, (bp, bi) in enumerate(zip(fp.blocks, fi.blocks)):
            if abs(bp.strain - bi.strain) > 1e-9 * max(1.0, abs(bp.strain)):
                raise InputFileError(f"frame {t}: strain {bp.strain} in {fp.path.name} but {bi.strain} "
                                     f"in {fi.path.name}")
            if bp.data.shape[0] != n:
                raise InputFileError(f"{fp.path}: frame at line {bp.line} has {bp.data.shape[0]} "
                                     f"particles, header says {n}")
            idx = bp.data[:, 0].astype(np.int64)
            if not np.array_equal(idx, np.arange(n)):
                order = np.argsort(idx)
                if not np.array_equal(idx[order], np.arange(n)):
                    raise InputFileError(f"{fp.path}: frame at line {bp.line}: particle indices are not 0..{n - 1}")
                data = bp.data[order]
            else:
                data = bp.data
            if radii is None:
                radii = data[:, 1].copy()
            if two_d:
                pos = np.zeros((n, 3))
                pos[:, 0], pos[:, 2] = data[:, cols[0]], data[:, cols[1]]
            else:
                pos = np.ascontiguousarray(data[:, 2:5])
            wrap_positions(pos, box, bp.shear_disp, np.empty((0, 3)), 0.0)
            positions[t] = pos
            d = bi.data
            if d.shape[0]:
                ij = d[:, :2].astype(np.int64)
                st = d[:, 2].astype(np.int64)
                if np.any(ij < 0) or np.any(ij >= n):
                    raise InputFileError(f"{fi.path}: frame at line {bi.line}: particle index out of range")
                if np.any((st < 0) | (st > 3)):
                    raise InputFileError(f"{fi.path}: frame at line {bi.line}: contact state outside 0..3")
                keep = st > 0  # interaction objects that are not in contact are not edges
                ij = np.sort(ij[keep], axis=1)
                pairs.append(ij)
                states.append(st[keep].astype(np.int8))
                offsets.append(offsets[-1] + len(ij))
            else:
                offsets.append(offsets[-1])
        stress: dict[str, np.ndarray] = {}
        if pst is not None:
            fs = read_lfdem(pst)
            if len(fs) != T:
                raise InputFileError(f"{fs.path} has {len(fs)} frames, {fp.path} has {T}")
            groups = pst_groups(fs)
            for part in STRESS_PARTS:
                if part in groups:
                    stress[part] = np.stack([b.data[:, groups[part]] for b in fs.blocks])
        return cls(
            n=n, box=box,
            pairs=np.concatenate(pairs) if pairs else np.zeros((0, 2), np.int64),
            state=np.concatenate(states) if states else np.zeros(0, np.int8),
            offsets=np.array(offsets), strain=[b.strain for b in fp.blocks],
            le_offset=[b.shear_disp for b in fp.blocks], positions=positions, radii=radii,
            stress=stress, shear_rate=np.array([b.shear_rate for b in fp.blocks]),
            source=f"{fp.path} + {fi.path}",
            attrs={"units": fp.units, "phi": float(fp.meta.get("VF", "nan")), "dimension": 2 if two_d else 3},
        )
