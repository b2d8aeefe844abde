"""Sweep files: a grid of volume fractions × shear rates × seeds expanded into points.

A sweep file is TOML::

    [sweep]
    name = "reduced"                  # label (default: the file name)
    base = "../examples/paper.toml"   # base run configuration (relative to this file); optional
    phi = [0.54, 0.56]                # volume fractions
    rate = [0.005, 0.01, 0.02]        # shear rates in the base's force unit ([flow] unit; or "0.01cl")
    seed = [1]                        # packing seeds (default [base seed])
    strain = 3                        # end strain of every point (default: the base's)
    N = 500                           # particles (default: the base's)
    model = "critical_load"           # contact model (default: the base's)
    discard_strain = 1.0              # transient left out of the per-point averages (the
                                      # averaging rule of docs/analysis.md: strain < min(D, end/2))
    out = "../runs/reduced"           # default output folder (relative to this file)
    done = "data/reduced"             # committed compact copies of earlier sessions (relative to
                                      # this file; ``--done`` wins): their finished points are
                                      # not run again (shearnet.sweep.driver.plan)
    order = "spread"                  # run order: "grid" (phi, then rate, then seed) or
                                      # "spread" (rates by bisection: the middle one first, then
                                      # the midpoints of the gaps) - a partial sweep then covers
                                      # the whole rate range coarsely

    [config]                          # any run-config overrides applied to every point
    run = { sample_interval = 0.01, checkpoint_interval = 0.1 }

Every point is the base configuration with the overrides, then its ``phi``, ``rate``,
``seed``, ``strain``, ``N`` and ``model``. A point whose configuration is invalid does not
stop the expansion: it carries its error and is reported as failed.

Variants of a scene (a calibration, say) are *parts*: labelled sub-grids with their own
``phi``/``rate``/``seed`` (and any other [sweep] key but ``name``, ``base``, ``out`` and
``order``, ``done``) and their own config overrides on top of [config]::

    [[sweep.part]]
    label = "kn2e5"
    phi = [0.56]
    rate = [0.012, 0.018, 0.024, 0.032]
    config = { contact = { kn = "200000h", kt = "100000h" } }

A part's points carry its label (ids ``kn2e5_phi0.5600_rate0.018_s1``). With ``order =
"spread"`` the parts are interleaved by bisection rank, so a partial sweep covers every part.
A part's ``stage`` (integer, default 0) orders parts: every point of stage 0 comes before those
of stage 1 (e.g. the extra seeds of a study after its main grid), interleaved within a stage.
"""
from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..analysis.run import DISCARD_STRAIN
from ..config import default_config, load_toml, merge, read_toml
from ..errors import ConfigError, ShearnetError, suggest
from ..units import UNIT_SUFFIXES, parse_quantity

SWEEP_KEYS = {"name", "base", "phi", "rate", "seed", "strain", "N", "model", "discard_strain", "out", "done", "order",
              "part"}
#: keys a part may set (the rest belong to the whole sweep)
PART_KEYS = {"label", "phi", "rate", "seed", "strain", "N", "model", "config", "stage"}


@dataclass
class Point:
    """One point of a sweep: its parameters, its full run configuration (or its error)."""

    phi: float
    rate: float
    seed: int
    N: int
    strain: float
    model: str
    config: dict[str, Any] | None = None
    error: str = ""
    label: str = ""  # the part of the sweep ("" without parts)
    #: the ``[analysis]`` table asked for: the sweep runs it on the finished file, not on the fly
    analysis: dict[str, Any] = field(default_factory=dict)

    @property
    def id(self) -> str:
        return point_id(self.phi, self.rate, self.seed, self.label)

    @property
    def params(self) -> dict[str, Any]:
        return {"id": self.id, "label": self.label, "phi": self.phi, "rate": self.rate, "seed": self.seed,
                "N": self.N, "strain": self.strain, "model": self.model}


def point_id(phi: float, rate: float, seed: int, label: str = "") -> str:
    """A file-name-safe identifier: ``phi0.5400_rate0.005_s1`` (``LABEL_phi…`` in a part)."""
    pid = f"phi{phi:.4f}_rate{rate:.6g}_s{int(seed)}"
    return f"{label}_{pid}" if label else pid


@dataclass
class SweepSpec:
    name: str
    points: list[Point]
    discard_strain: float = DISCARD_STRAIN
    out: Path | None = None
    done: Path | None = None  # folder of committed compact copies ([sweep] done)
    source: str = ""
    raw: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "source": self.source, "discard_strain": self.discard_strain,
                "sweep": self.raw}


def _list(v, key: str, source: str, kind=float, unit: str | None = None) -> list:
    """Numbers (``kind``); with ``unit``, strings with that suffix too (``"0.02cl"``, spec §1)."""
    vals = v if isinstance(v, list) else [v]
    out = []
    for x in vals:
        if unit is not None and isinstance(x, str):
            x, _ = parse_quantity(x, f"{source}: [sweep] {key} = {x!r}", {unit: UNIT_SUFFIXES[unit]},
                                  "the base configuration's force unit is")
        if isinstance(x, bool) or not isinstance(x, (int, float)) or (kind is int and not isinstance(x, int)):
            raise ConfigError(f"{source}: [sweep] {key} must be {'integers' if kind is int else 'numbers'}, got {x!r}")
        out.append(kind(x))
    if not out:
        raise ConfigError(f"{source}: [sweep] {key} is empty")
    return out


def load_sweep(path: str | Path) -> SweepSpec:
    """Read a sweep file and expand it (see the module docstring)."""
    p = Path(path)
    return expand(read_toml(p, "sweep file"), base_dir=p.parent, source=str(p), default_name=p.stem)


def expand(raw: dict[str, Any], base_dir: str | Path = ".", source: str = "sweep",
           default_name: str = "sweep") -> SweepSpec:
    """Expand a parsed sweep table into points (errors per point, not per sweep)."""
    base_dir = Path(base_dir)
    extra = set(raw) - {"sweep", "config"}
    if extra:
        raise ConfigError(f"{source}: unknown top-level table(s) {sorted(extra)} (expected [sweep] and [config])")
    sw = raw.get("sweep")
    if not isinstance(sw, dict):
        raise ConfigError(f"{source}: a sweep file needs a [sweep] table")
    unknown = set(sw) - SWEEP_KEYS
    if unknown:
        k = sorted(unknown)[0]
        raise ConfigError(f"{source}: unknown key '{k}' in [sweep]{suggest(k, sorted(SWEEP_KEYS))}")
    if "base" in sw:
        base_path = Path(sw["base"])
        if not base_path.is_absolute():
            base_path = (base_dir / base_path).resolve()
        base = load_toml(base_path)
    else:
        base = default_config()
    overrides = raw.get("config", {})
    if not isinstance(overrides, dict):
        raise ConfigError(f"{source}: [config] must be a table of run-config sections")
    base = merge(base, overrides, source=f"{source} [config]")
    discard = float(sw.get("discard_strain", DISCARD_STRAIN))
    if not (math.isfinite(discard) and discard >= 0):
        raise ConfigError(f"{source}: [sweep] discard_strain must be >= 0, got {discard!r}")
    order = str(sw.get("order", "grid"))
    if order not in ("grid", "spread"):
        raise ConfigError(f"{source}: [sweep] order must be 'grid' or 'spread', got {order!r}")
    parts = sw.get("part")
    if parts is None:
        groups, stages = [_part_points(sw, base, "", source, order)], [0]
    else:
        if not isinstance(parts, list) or not parts or not all(isinstance(t, dict) for t in parts):
            raise ConfigError(f"{source}: [[sweep.part]] must be a list of tables")
        groups, labels, stages = [], {}, []
        for k, part in enumerate(parts):
            where = f"{source} [[sweep.part]] #{k + 1}"
            unknown = set(part) - PART_KEYS
            if unknown:
                key = sorted(unknown)[0]
                raise ConfigError(f"{where}: unknown key '{key}'{suggest(key, sorted(PART_KEYS))}")
            label = part.get("label")
            if not isinstance(label, str) or not label or not all(c.isalnum() or c in "-." for c in label):
                raise ConfigError(f"{where}: needs a label of letters, digits, '-' or '.', got {label!r}")
            over = part.get("config", {})
            if not isinstance(over, dict):
                raise ConfigError(f"{where}: config must be a table of run-config sections")
            # a label names one scene: parts may share it (other φ or rates), not with other overrides
            if labels.setdefault(label, over) != over:
                raise ConfigError(f"{where}: label {label!r} is used by another part with other config overrides")
            stage = part.get("stage", 0)
            if not isinstance(stage, int) or isinstance(stage, bool) or stage < 0:
                raise ConfigError(f"{where}: stage must be an integer >= 0 (parts of stage 1 run after those "
                                  f"of stage 0), got {stage!r}")
            stages.append(stage)
            merged = {**{k: v for k, v in sw.items() if k != "part"},
                      **{k: v for k, v in part.items() if k not in ("config", "stage")}}
            groups.append(_part_points(merged, merge(base, over, source=f"{where} config"), label, where, order))
    points = []
    for st in sorted(set(stages)):  # stage by stage (e.g. extra seeds after the main grid)
        grp = [g for g, s_ in zip(groups, stages) if s_ == st]
        if order == "spread":  # parts interleaved by bisection rank: a partial sweep covers them all
            points += [pt for rank in itertools.zip_longest(*grp) for pt in rank if pt is not None]
        else:
            points += list(itertools.chain(*grp))
    seen = set()
    for pt in points:
        if pt.id in seen:
            raise ConfigError(f"{source}: point {pt.id} appears twice in the grid")
        seen.add(pt.id)
    out, done = (_folder(sw, key, base_dir, source) for key in ("out", "done"))
    return SweepSpec(name=str(sw.get("name", default_name)), points=points, discard_strain=discard,
                     out=out, done=done, source=source, raw=copy.deepcopy(raw))


def _folder(sw: dict[str, Any], key: str, base_dir: Path, source: str) -> Path | None:
    """The folder ``[sweep] key`` (relative to the sweep file), or None."""
    if key not in sw:
        return None
    if not isinstance(sw[key], str) or not sw[key]:
        raise ConfigError(f"{source}: [sweep] {key} must be a folder path (a string), got {sw[key]!r}")
    p = Path(sw[key])
    return p if p.is_absolute() else (base_dir / p).resolve()


def _part_points(sw: dict[str, Any], base: dict[str, Any], label: str, source: str, order: str) -> list[Point]:
    """The points of one grid (the whole sweep, or one part of it), in run order."""
    for key in ("phi", "rate"):
        if key not in sw:
            raise ConfigError(f"{source}: [sweep] needs '{key}' (a list of values)")
    phis = _list(sw["phi"], "phi", source)
    rates = _list(sw["rate"], "rate", source, unit=base["flow"]["unit"])
    seeds = _list(sw.get("seed", base["system"]["seed"]), "seed", source, int)
    strain = float(sw.get("strain", base["run"]["strain"]))
    N = sw.get("N", base["system"]["N"])
    model = str(sw.get("model", base["contact"]["model"]))
    if order == "spread":
        grid = [(phi, rates[i], seed) for i in spread_order(len(rates)) for phi in phis for seed in seeds]
    else:
        grid = list(itertools.product(phis, rates, seeds))
    points = []
    for phi, rate, seed in grid:
        pt = Point(phi=phi, rate=rate, seed=seed, N=N, strain=strain, model=model, label=label)
        try:
            pt.config = point_config(base, pt)
            pt.analysis = dict(base.get("analysis", {}))
        except ShearnetError as exc:
            pt.error = f"{type(exc).__name__}: {exc}"
        points.append(pt)
    return points


def spread_order(n: int) -> list[int]:
    """Indices 0..n-1 by bisection: middle first, then the midpoints of the remaining gaps."""
    from collections import deque

    out, q = [], deque([(0, n - 1)])
    while q:
        lo, hi = q.popleft()
        if lo > hi:
            continue
        mid = (lo + hi) // 2
        out.append(mid)
        q.append((lo, mid - 1))
        q.append((mid + 1, hi))
    return out


def point_config(base: dict[str, Any], pt: Point) -> dict[str, Any]:
    """The run configuration of one point: the network analysis, and the rigidity measures
    when ``[analysis] rigidity`` asks for them, are done after the run (:attr:`Point.analysis`)."""
    over: dict[str, dict[str, Any]] = {
        "system": {"phi": pt.phi, "N": pt.N, "seed": pt.seed},
        "flow": {"rate": pt.rate},
        "run": {"strain": pt.strain},
        # the on-the-fly analyser only sees the frames since the last (re)start: a resumed
        # point would lose the earlier ones, so the sweep analyses the file afterwards
        "analysis": {"network": False, "rigidity": False},
    }
    if pt.model != base["contact"]["model"]:
        over["contact"] = {"model": pt.model}
    return merge(base, over, source=f"point {pt.id}")
