"""Readers of the C++ LF_DEM configuration outputs ``par_*.dat``, ``int_*.dat``, ``pst_*.dat``.

Column meanings: physics spec §10. Both frame-header styles are accepted:

* LF_DEM HEAD: three lines ``# cumulated strain : γ``, ``# shear disp : δ``,
  ``# shear rate : X`` before each frame;
* LF_DEM v2.0: one line of numbers ``# strain shear_disp rate ...`` before each frame.

The file header (``# np 500``, ``# Lx 17.6``, ``# data in critical_load units.``,
``#3-5: position (x, y, z)``) is kept in :attr:`LfdemFile.meta` / :attr:`LfdemFile.columns`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import InputFileError

_NUM = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
_COL = re.compile(r"^#\s*(\d+)(?:\s*-\s*(\d+))?\s*:\s*(.*)$")


@dataclass
class LfdemBlock:
    """One frame of an LF_DEM output file."""

    strain: float
    shear_disp: float
    shear_rate: float
    data: np.ndarray  # (rows, columns)
    line: int  # 1-based line number of the frame header (for messages)


@dataclass
class LfdemFile:
    """A parsed LF_DEM ``par_``/``int_``/``pst_`` file."""

    path: Path
    meta: dict[str, str]
    columns: list[tuple[int, int, str]]  # (first, last) 1-based, description
    blocks: list[LfdemBlock] = field(default_factory=list)
    style: str = "head"  # "head" or "v2"

    @property
    def box(self) -> np.ndarray:
        try:
            return np.array([float(self.meta[k]) for k in ("Lx", "Ly", "Lz")])
        except KeyError as exc:
            raise InputFileError(f"{self.path}: header has no {exc.args[0]} line") from None

    @property
    def np(self) -> int:
        if "np" not in self.meta:
            raise InputFileError(f"{self.path}: header has no '# np' line")
        return int(self.meta["np"])

    @property
    def units(self) -> str:
        return self.meta.get("units", "")

    def __len__(self) -> int:
        return len(self.blocks)


def _floats(text: str, path: Path, line: int) -> list[float]:
    try:
        return [float(x) for x in text.split()]
    except ValueError:
        raise InputFileError(f"{path}:{line}: expected numbers, got {text.strip()[:60]!r}") from None


def read_lfdem(path: str | Path) -> LfdemFile:
    """Parse any LF_DEM per-frame output file into header + blocks."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        raise InputFileError(f"LF_DEM file {str(path)!r} does not exist") from None
    except UnicodeDecodeError:
        raise InputFileError(f"{path}: not a text file (LF_DEM par_/int_/pst_ outputs are text)") from None
    meta: dict[str, str] = {}
    columns: list[tuple[int, int, str]] = []
    out = LfdemFile(path, meta, columns)
    pending: dict[str, float] = {}
    pending_line = 0
    rows: list[str] = []
    cur: dict | None = None

    def close() -> None:
        nonlocal rows, cur
        if cur is None:
            if rows:
                raise InputFileError(f"{path}:{cur_first}: data before the first frame header")
            return
        if rows:
            ncol = len(rows[0].split())
            flat = _floats(" ".join(rows), path, cur["line"])
            if len(flat) != ncol * len(rows):
                # find the ragged line
                for k, r in enumerate(rows):
                    if len(r.split()) != ncol:
                        raise InputFileError(
                            f"{path}: frame at line {cur['line']}: row {k + 1} has "
                            f"{len(r.split())} columns, expected {ncol}"
                        )
            data = np.array(flat, dtype=float).reshape(len(rows), ncol)
        else:
            data = np.zeros((0, max((c[1] for c in columns), default=0)))
        out.blocks.append(LfdemBlock(cur["strain"], cur["disp"], cur["rate"], data, cur["line"]))
        rows = []
        cur = None

    cur_first = 0
    for lineno, raw in enumerate(lines, 1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s[1:].strip()
            mcol = _COL.match(s)
            if mcol and not out.blocks and cur is None:
                a = int(mcol.group(1))
                b = int(mcol.group(2) or a)
                columns.append((a, b, mcol.group(3).strip()))
                continue
            low = body.lower()
            if low.startswith("cumulated strain"):
                close()
                pending = {"strain": _floats(body.split(":", 1)[1], path, lineno)[0]}
                pending_line = lineno
                out.style = "head"
                continue
            if low.startswith("shear disp"):
                pending["disp"] = _floats(body.split(":", 1)[1], path, lineno)[0]
                continue
            if low.startswith("shear rate"):
                pending["rate"] = _floats(body.split(":", 1)[1], path, lineno)[0]
                if "strain" not in pending or "disp" not in pending:
                    raise InputFileError(f"{path}:{lineno}: '# shear rate' without the preceding "
                                         "'# cumulated strain' / '# shear disp' lines")
                cur = {"strain": pending["strain"], "disp": pending["disp"], "rate": pending["rate"],
                       "line": pending_line}
                pending = {}
                continue
            toks = body.split()
            if toks and all(_NUM.match(t) for t in toks):
                if len(toks) < 3:
                    raise InputFileError(f"{path}:{lineno}: frame header {s!r} has fewer than 3 numbers "
                                         "(expected '# strain shear_disp rate ...')")
                close()
                cur = {"strain": float(toks[0]), "disp": float(toks[1]), "rate": float(toks[2]),
                       "line": lineno}
                out.style = "v2"
                continue
            if cur is None and not out.blocks:
                if low.startswith("data in"):
                    meta["units"] = body[len("data in"):].strip().rstrip(".").replace(" units", "")
                elif len(toks) >= 2:
                    meta[toks[0]] = " ".join(toks[1:])
                elif toks:
                    meta.setdefault("comment", toks[0])
            continue
        if cur is None:
            cur_first = lineno
            raise InputFileError(f"{path}:{lineno}: data line before the first frame header "
                                 "('# cumulated strain : ...' or '# strain disp rate ...')")
        rows.append(s)
    close()
    if not out.blocks:
        raise InputFileError(f"{path}: no frames found (is this an LF_DEM par_/int_/pst_ file?)")
    return out


def column_index(f: LfdemFile, keyword: str, default: int) -> int:
    """0-based first column whose description contains ``keyword`` (else ``default``)."""
    for a, _b, desc in f.columns:
        if keyword in desc.lower():
            return a - 1
    return default


def read_par(path: str | Path) -> LfdemFile:
    """Read a ``par_`` file; checks index/radius/position columns exist."""
    f = read_lfdem(path)
    for b in f.blocks:
        if b.data.shape[1] < 5:
            raise InputFileError(f"{f.path}: frame at line {b.line} has {b.data.shape[1]} columns; a par_ "
                                 "file has at least index, radius, x, y, z")
    return f


def read_int(path: str | Path) -> LfdemFile:
    """Read an ``int_`` file; checks the i, j, state columns exist."""
    f = read_lfdem(path)
    for b in f.blocks:
        if b.data.shape[0] and b.data.shape[1] < 3:
            raise InputFileError(f"{f.path}: frame at line {b.line} has {b.data.shape[1]} columns; an int_ "
                                 "file has at least i, j, contact state")
    return f


def pst_groups(f: LfdemFile) -> dict[str, slice]:
    """Map group name (``contact``, ``hydro``, ``total``, ...) to its 6 columns in a pst_ file."""
    groups: dict[str, slice] = {}
    for a, b, desc in f.columns:
        if b - a == 5:
            name = desc.split()[0].lower()
            groups[name] = slice(a - 1, b)
    if not groups:
        raise InputFileError(f"{f.path}: no '#a-b: <group> stress (...)' column descriptions; "
                             "cannot tell which columns hold which stress group")
    return groups
