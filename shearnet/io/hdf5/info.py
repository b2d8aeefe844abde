"""What a run file holds, and how far a live run has got: :func:`run_info` (``shearnet info``)."""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

from .commit import checkpoint_group
from .lock import RunLock
from .reader import open_run


def duration(seconds: float) -> str:
    """A wall-clock duration in the unit a reader wants (45 s, 12 min, 3.4 h, 2.1 d)."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    if seconds < 48 * 3600:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} d"


def _state(info: dict[str, Any], lock: tuple[int, str, bool] | None) -> str:
    """``running`` | ``running on HOST`` (another host holds the lock) | ``finished`` (closed at
    its end strain) | ``stopped`` (closed before it: SIGINT/SIGTERM) | ``not closed`` (killed, or
    a failed write)."""
    if lock is not None and lock[2]:
        return "running" if lock[1] == os.uname().nodename else f"running on {lock[1]}"
    if not info["closed_cleanly"]:
        return "not closed"
    cp, target = info["checkpoint_strain"], info["target_strain"]
    return "finished" if cp is not None and cp >= target - 1e-10 else "stopped"


def run_info(path: str | os.PathLike) -> dict[str, Any]:
    """A summary of the run file ``path`` as plain JSON-able values (see ``docs/format.md``):
    configuration summary, N, φ, protocol, the strain reached, samples and frames, the
    checkpoint, whether it was closed cleanly, the analysis present, and for a live run its
    progress and estimated time to finish (from the wall time and strain of the current
    segment and the time of its last flush)."""
    path = Path(path)
    lock = RunLock(path).holder()
    with open_run(path, live=True) as rd:
        f, cfg, attrs = rd.file, rd.config, rd.attrs
        strain = rd.rheology("strain")
        g = checkpoint_group(f)
        # the last sample, or the checkpoint if a stop wrote one after it
        reached = [float(strain[-1])] if len(strain) else []
        reached += [] if g is None else [float(g.attrs["strain"])]
        fl, run = cfg.get("flow", {}), cfg.get("run", {})
        info: dict[str, Any] = {
            "path": str(path),
            "format_version": rd.format_version,
            "shearnet_version": attrs.get("shearnet_version"),
            "N": rd.N,
            "phi": float(attrs["phi"]),
            "box": [float(x) for x in rd.box],
            "protocol": fl.get("protocol", "steady"),
            "control": fl.get("control", "rate"),
            "imposed": fl.get("stress") if fl.get("control") == "stress" else fl.get("rate"),
            "force_unit": attrs.get("force_unit"),
            "contact": dict(cfg.get("contact", {})),
            "forces": [x.get("model") for x in cfg.get("forces", [])],
            "integrator": cfg.get("integrator", {}).get("method"),
            "solver": cfg.get("solver", {}).get("name"),
            "seed": cfg.get("system", {}).get("seed"),
            "target_strain": float(attrs.get("target_strain") or run.get("strain", math.nan)),
            "strain_reached": max(reached, default=None),
            "samples": rd.n_rheology,
            "frames": rd.n_frames,
            "contacts": rd.n_contacts,
            "checkpoint_strain": None if g is None else float(g.attrs["strain"]),
            "closed_cleanly": not rd.interrupted,
            "resume_count": int(attrs.get("resume_count", 0)),
            "resume_changes": json.loads(attrs.get("resume_changes", "[]")),
            "analysis": _analysis(f),
            "writer": None if lock is None else {"pid": lock[0], "host": lock[1], "alive": lock[2]},
        }
        info["state"] = _state(info, lock)
        seg_t, seg_s = float(attrs.get("segment_started", 0.0)), float(attrs.get("segment_start_strain", 0.0))
    info["progress"] = _progress(info, path, seg_t, seg_s)
    return info


def _analysis(f) -> dict[str, Any] | None:
    """The ``/analysis`` group: frames analysed, its datasets, whether the averages are there."""
    if "analysis" not in f:
        return None
    g = f["analysis"]
    names = sorted(k for k in g if k != "stats")
    return {"frames": int(g["strain"].shape[0]) if "strain" in g else None, "datasets": names,
            "stats": "stats" in g}


def _progress(info: dict[str, Any], path: Path, started: float, start_strain: float) -> dict[str, Any] | None:
    """Fraction done, strain rate in wall time and the time to finish of a live run."""
    if not info["state"].startswith("running"):
        return None
    target, reached = info["target_strain"], info["strain_reached"]
    out: dict[str, Any] = {"fraction": None, "strain_per_hour": None, "seconds_left": None,
                           "seconds_running": time.time() - started if started else None}
    if reached is None or not math.isfinite(target) or target <= 0:
        return out
    out["fraction"] = min(reached / target, 1.0)
    last_flush = path.stat().st_mtime
    if started and reached > start_strain and last_flush > started:
        rate = (reached - start_strain) / (last_flush - started)
        out["strain_per_hour"] = rate * 3600.0
        out["seconds_left"] = max((target - reached) / rate - (time.time() - last_flush), 0.0)
    return out
