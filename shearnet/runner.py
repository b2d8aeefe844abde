"""Run orchestration shared by the CLI and the sweep: config → simulation → HDF5, with
checkpoints, clean stop on SIGINT/SIGTERM and resume."""
from __future__ import annotations

import json
import math
import signal
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .config import build_simulation
from .errors import OutputError

#: config keys a resumed run must share with the stored one (the end strain may change)
RESUME_MUST_MATCH = ["system", "flow", "hydro", "contact", "forces", "integrator", "solver", "boundary",
                     "run.sample_interval", "run.frame_interval", "run.sample_phase", "run.frame_phase"]


class _Stop(Exception):
    pass


def run_config(cfg: dict[str, Any], out: str | Path, *, overwrite: bool = False, resume: bool = False,
               progress: Callable | None = None, end_strain: float | None = None) -> dict[str, Any]:
    """Run (or continue) the simulation described by ``cfg`` into ``out``; return a summary."""
    from .io.hdf5 import open_run
    from .io.output import HDF5Output

    out = Path(out)
    sim = build_simulation(cfg)
    checkpoint = None
    if resume:
        with open_run(out) as rd:
            checkpoint = rd.checkpoint
        if checkpoint is None:
            raise OutputError(f"{out} has no checkpoint to resume from")
    runc = cfg["run"]
    output = HDF5Output(str(out), sim, cfg, overwrite=overwrite, resume=resume,
                        frames=cfg["output"]["frames"], particle_stress=cfg["output"]["particle_stress"],
                        compression=cfg["output"]["compression"] or None,
                        flush_interval=cfg["output"]["flush_interval"],
                        must_match=RESUME_MUST_MATCH if resume else None)
    try:
        if checkpoint is not None:
            sim.restore_state(checkpoint.arrays, checkpoint.scalars)
        output.attach(runc["sample_interval"], runc["frame_interval"], runc["sample_phase"], runc["frame_phase"])
        sim.add_checkpoint(output.checkpoint, runc["checkpoint_interval"])
        analysis = _attach_analysis(sim, cfg)
        target = float(end_strain if end_strain is not None else runc["strain"])
        stop = {"sig": None}

        def handler(signum, frame):
            stop["sig"] = signum
            raise _Stop

        old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
        t0 = time.perf_counter()
        steps0 = sim.steps
        try:
            sim.run(target, progress=progress)
        except _Stop:
            pass
        finally:
            for s, h in old.items():
                signal.signal(s, h)
        wall = time.perf_counter() - t0
        if stop["sig"] is None and analysis is not None:
            analysis.finalize(output.writer)
        output.checkpoint(sim)
    finally:
        output.close()
    return {"path": str(out), "strain": sim.state.strain, "steps": sim.steps - steps0, "wall": wall,
            "interrupted": stop["sig"] is not None, "timers": dict(sim.timers)}


def _attach_analysis(sim, cfg):
    if not cfg["analysis"]["network"]:
        return None
    from .io.output import OnlineNetworkAnalysis

    a = OnlineNetworkAnalysis(backend=cfg["analysis"]["backend"])
    sim.add_analyzer(a, cfg["run"]["frame_interval"], cfg["run"]["frame_phase"])
    return a


def summarize(path: str | Path, transient: float = 1.0) -> dict[str, float]:
    """Mean relative viscosity and frictional contacts after the transient (block error)."""
    from .io.hdf5 import open_run

    with open_run(path) as rd:
        strain = np.asarray(rd.rheology("strain"))
        eta = np.asarray(rd.rheology("viscosity"))
        zf = np.asarray(rd.rheology("frictional_contacts_per_particle"))
    keep = strain >= min(transient, strain.max() / 2 if len(strain) else 0.0)
    out = {"samples": int(len(strain)), "strain_end": float(strain.max()) if len(strain) else 0.0,
           "averaged_from": float(strain[keep].min()) if keep.any() else math.nan}
    for name, x in (("viscosity", eta[keep]), ("frictional_Z", zf[keep])):
        out[name] = float(np.mean(x)) if len(x) else math.nan
        out[name + "_err"] = block_error(x)
    return out


def block_error(x: np.ndarray, blocks: int = 10) -> float:
    """Standard error of the mean from ``blocks`` contiguous block averages."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2 * blocks:
        return float(np.std(x, ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan
    b = np.array_split(x, blocks)
    m = np.array([v.mean() for v in b])
    return float(m.std(ddof=1) / math.sqrt(blocks))


def config_json(cfg: dict[str, Any]) -> str:
    return json.dumps(cfg, indent=1, default=str)
