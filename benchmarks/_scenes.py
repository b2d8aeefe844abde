"""Scenes and measurement helpers shared by the benchmark files (not an engine API).

Everything here drives the public engine (``lfdem_to_config``, ``build_simulation``,
``Simulation.run``, ``sim.timers``, ``checkpoint_state``/``restore_state``); nothing is patched.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import time
from pathlib import Path

import numpy as np

from shearnet.boundary.neighbours import find_pairs
from shearnet.config import build_simulation, merge
from shearnet.engine.state import PAIR_ARRAYS, PairList
from shearnet.errors import ShearnetError  # noqa: F401 - re-exported for the benchmarks
from shearnet.hydro.solver import CGSolver
from shearnet.io.lfdem.compat import lfdem_to_config
from shearnet.threads import available_threads, set_threads  # noqa: F401 - re-exported for the benchmarks

HERE = Path(__file__).resolve().parent
#: LF_DEM reference outputs shipped with the repository (tests/data/lfdem/README.md)
LFDEM_REFERENCE = HERE.parent / "tests" / "data" / "lfdem"
DATA = HERE / "data"
CLM = LFDEM_REFERENCE / "lfdem-clm-N500"
CONF500 = CLM / "D3N500VF0.56Bidi1.4_0.5Cubic_1_.dat"
PARAMS500 = CLM / "clm_mu1.txt"
#: quick subset: fewer sizes / settings, shorter windows (SHEARNET_BENCH_QUICK=1)
QUICK = os.environ.get("SHEARNET_BENCH_QUICK", "") not in ("", "0")
#: C++ LF_DEM on this machine kind (issue 2): seconds of wall time per unit strain
LFDEM_S_PER_STRAIN = {0.01: 340.0, 0.1: 900.0}


def paper_config(rate: str = "0.1cl", **sections) -> dict:
    """The paper's scene from LF_DEM's own files (N = 500, φ = 0.56, CLM μ = 1, δ = 1e-3).

    One thread unless ``run={"threads": n}`` says otherwise: the per-step figures are one core's.
    """
    cfg = lfdem_to_config(PARAMS500, CONF500, rate=rate)
    cfg["run"]["threads"] = 1
    return merge(cfg, sections, source="benchmark") if sections else cfg


def packing_config(n: int, phi: float = 0.56, rate: float = 0.1, seed: int = 1, **sections) -> dict:
    """Same model as the paper's scene on a seeded random packing of ``n`` particles."""
    cfg = paper_config(f"{rate}cl")
    raw = {"system": {"configuration": "", "N": n, "phi": phi, "seed": seed}}
    for k, v in sections.items():
        raw.setdefault(k, {}).update(v)
    return merge(cfg, raw, source="benchmark")


# ----------------------------------------------------------------------------- checkpoints
def save_checkpoint(sim, path: Path, **meta) -> None:
    arrays, scalars = sim.checkpoint_state()
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays, __scalars__=json.dumps(scalars), __meta__=json.dumps(meta))


def load_checkpoint(sim, path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if not k.startswith("__")}
        scalars = json.loads(str(z["__scalars__"]))
        meta = json.loads(str(z["__meta__"]))
    # pair arrays added to the engine after the checkpoint was written (e.g. rolling stretch):
    # zero history, the shape and dtype of the engine's empty PairList
    empty, m = PairList(), len(arrays["pairs_i"])
    for name in PAIR_ARRAYS:
        if f"pairs_{name}" not in arrays:
            e = getattr(empty, name)
            arrays[f"pairs_{name}"] = np.zeros((m,) + e.shape[1:], e.dtype)
    sim.restore_state(arrays, scalars)
    return meta


class ViscosityRecorder:
    """A writer keeping ``(strain, η_r)`` of every sample in ``rows``."""

    def __init__(self):
        self.rows: list[tuple[float, float]] = []

    def write(self, sim, smp):
        self.rows.append((smp.strain, smp.derived["viscosity"]))


THICK_STRAIN = 0.6


def thickened_path() -> Path:
    return DATA / "thickened_N500_rate0.1cl.npz"


def make_thickened(path: Path | None = None, strain: float = THICK_STRAIN) -> Path:
    """Shear the LF_DEM N = 500 configuration at 0.1 cl to ``strain`` (LF_DEM: η_r ≈ 950 at 0.53)."""
    path = path or thickened_path()
    sim = build_simulation(paper_config("0.1cl"))
    rec = ViscosityRecorder()
    sim.add_writer(rec, 0.05)
    t0 = time.perf_counter()
    sim.run(strain)
    save_checkpoint(sim, path, strain=strain, rate="0.1cl", wall=time.perf_counter() - t0, steps=sim.steps,
                    viscosity=rec.rows, source=str(CONF500.name))
    return path


def thickened_sim(rate: str = "0.1cl", **sections):
    """The paper's scene restored from the thickened checkpoint (created once if missing)."""
    path = thickened_path()
    if not path.exists():
        make_thickened(path)
    sim = build_simulation(paper_config(rate, **sections))
    meta = load_checkpoint(sim, path)
    return sim, meta


#: the production study's point whose lubricated, unthickened state the CG benchmark uses
PRODUCTION_POINT = "paper_phi0.5500_rate0.025_s1"
LUBRICATED_STRAIN = 0.5


def production_config(point: str = PRODUCTION_POINT) -> dict:
    """One point of the production study (``study/paper.toml``: kn = 2·10⁵ h, CG rtol 1e-5),
    its configuration as the sweep builds it, on one thread."""
    from shearnet.sweep.spec import load_sweep

    spec = load_sweep(HERE.parent / "study" / "paper.toml")
    pt = next(p for p in spec.points if p.id == point)
    return merge(pt.config, {"run": {"threads": 1}}, source="benchmark")


def lubricated_path() -> Path:
    """The state, shared with the tests (tests/data/states/README.md: how it was made)."""
    return LFDEM_REFERENCE.parent / "states" / f"lubricated_phi0.55_rate0.025_g{LUBRICATED_STRAIN}.npz"


def lubricated_sim():
    """The production's unthickened state (docs/benchmarks.md §7 note 10): the point
    ``PRODUCTION_POINT`` sheared from its packing to γ = ``LUBRICATED_STRAIN``, restored into
    that point's configuration as ``study/paper.toml`` gives it now; near-contact lubrication
    and chattering sliding contacts make the block-Jacobi CG take ≈ 75–100 iterations there."""
    sim = build_simulation(production_config())
    return sim, load_checkpoint(sim, lubricated_path())


def tiled_sim(reps: tuple[int, int, int], rate: str = "0.1cl", **sections):
    """The thickened N = 500 state tiled ``nx × ny × nz`` times: a thickened state of
    N = 500·nx·ny·nz particles (every particle has its environment and contact history).

    Replica (a, b, c) sits at x + a Lx + c δ, y + b Ly, z + c Lz (δ the Lees–Edwards offset:
    the layer above is the image one period up), so the tiling is an exact state of the large
    Lees–Edwards cell with offset nz δ. Pairs are searched anew and take the history of their
    small-cell pair (vector history with the sign of the pair's orientation). The replicas
    stay in step only until round-off tells them apart; as a cost benchmark that is the point:
    the per-step cost of the same thickened state at every N.
    """
    small, meta = thickened_sim(rate, **sections)
    arrays, scalars = small.checkpoint_state()
    n0, box0, off0 = small.state.n, small.state.box, small.state.offset
    nx, ny, nz = reps
    shift = np.array([[a * box0[0] + c * off0, b * box0[1], c * box0[2]]
                      for c in range(nz) for b in range(ny) for a in range(nx)])
    box = box0 * np.array([nx, ny, nz], float)
    offset = (nz * off0) % box[0]
    pos = (small.state.pos[None, :, :] + shift[:, None, :]).reshape(-1, 3)
    pos[:, 0] %= box[0]
    rad = np.tile(small.state.radius, len(shift))
    cfg = paper_config(rate, **sections)
    cfg["system"]["N"] = len(rad)
    sim = build_simulation(cfg, initial=(pos, rad, box, offset))
    hyd = sim.hydro
    bi, bj = find_pairs(pos, rad, box, offset, hyd.lub_max_gap, hyd.interaction_range)
    si, sj = bi % n0, bj % n0
    lo, hi = np.minimum(si, sj), np.maximum(si, sj)
    key0 = arrays["pairs_i"].astype(np.int64) * n0 + arrays["pairs_j"]
    src = np.searchsorted(key0, lo.astype(np.int64) * n0 + hi)
    if not np.array_equal(key0[np.minimum(src, len(key0) - 1)], lo.astype(np.int64) * n0 + hi):
        raise RuntimeError("tiling: a pair of the large cell has no small-cell counterpart")
    sign = np.where(si < sj, 1.0, -1.0)[:, None]
    big = {"pairs_i": bi.astype(np.int32), "pairs_j": bj.astype(np.int32)}
    for name in PAIR_ARRAYS[2:]:
        v = arrays[f"pairs_{name}"][src]
        big[f"pairs_{name}"] = v * sign if name in ("xt", "xt_old", "xr", "xr_old") else v
    big.update(positions=pos, radius=rad, box=box)
    for k, v in arrays.items():
        if k.startswith("components_") or k in ("velocity", "velocity_guess"):
            big[k] = np.tile(v, (len(shift), 1))
    sim.restore_state(big, {**scalars, "offset": offset})
    sim.pairs.update_geometry(sim.state)
    return sim, {**meta, "reps": list(reps), "n_small": n0}


# ----------------------------------------------------------------------------- measurement
class CountingCG(CGSolver):
    """The default CG solver, counting iterations and the worst residual per call."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.calls = 0
        self.iterations = 0
        self.max_residual = 0.0
        self.max_iterations = 0

    def solve_blocks(self, diag, offd, pi, pj, kind, rhs, x0=None):
        x = super().solve_blocks(diag, offd, pi, pj, kind, rhs, x0)
        self.calls += 1
        self.iterations += self.last_iterations
        self.max_iterations = max(self.max_iterations, self.last_iterations)
        self.max_residual = max(self.max_residual, self.last_residual)
        return x


def use_counting_solver(sim) -> CountingCG:
    s = sim.solver
    c = CountingCG(rtol=s.rtol, maxiter=s.maxiter, fallback=s.fallback)
    sim.solver = c
    return c


def reset_timers(sim) -> None:
    for k in sim.timers:
        sim.timers[k] = 0.0


def measure_window(sim, strain: float, *, steps: int | None = None) -> dict:
    """Run ``strain`` more strain (or exactly ``steps`` steps) and return wall time, steps and timers."""
    reset_timers(sim)
    s0, g0 = sim.steps, sim.state.strain
    t0, c0 = time.perf_counter(), time.process_time()
    if steps is None:
        sim.run(strain)
    else:
        sim.initialize()
        for _ in range(steps):
            sim.integrator.step(sim, math.inf)
            sim.steps += 1
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    n = sim.steps - s0
    dg = sim.state.strain - g0
    timers = {k: float(sim.timers.get(k, 0.0)) for k in sim.timers}
    other = wall - sum(timers.values())
    return {"wall": wall, "cpu": cpu, "steps": n, "per_step_cpu_ms": 1e3 * cpu / max(n, 1),
            "cpu_per_strain": cpu / dg if dg > 0 else math.nan, "strain_window": [g0, sim.state.strain], "strain": dg,
            "per_step_ms": 1e3 * wall / max(n, 1), "steps_per_strain": n / dg if dg > 0 else math.nan,
            "s_per_strain": wall / dg if dg > 0 else math.nan, "timers": timers, "other": other,
            "pairs": len(sim.pairs), **{f"diag_{k}": v for k, v in sim.diagnostics().items()}}


def provenance() -> dict:
    """Commit and whether the engine files differ from it (numbers are for this tree)."""
    root = HERE.parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "shearnet"], cwd=root, capture_output=True,
                               text=True).stdout.split("\n")
        dirty = [d.strip() for d in dirty if d.strip() and not d.startswith("??")]
    except OSError:  # pragma: no cover
        head, dirty = "", []
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    return {"commit": head, "engine_modified": dirty, "loadavg_1min": load, "cpus": os.cpu_count()}
