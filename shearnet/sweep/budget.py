"""Whether a point may still start: ``shearnet sweep --end-by WHEN`` (docs/study.md §2).

A session of fixed length on a machine that does not outlive it loses every point that is still
running at its end (the checkpoint goes with the machine). With ``--end-by`` a point is started
only if it is expected to finish in time, so the end of a session is filled with the cheap
points instead. The expectation is measured, not modelled: the strain still to run times the
wall time per unit strain of the finished points nearest to it — the rates just below and above,
the slower of the two (the cost jumps by 5× across a DST transition), in its own part and in
every part at that φ, the slower again — from the
sweep's own index and its committed one (``--done``), times :data:`MARGIN`.
"""
from __future__ import annotations

import math
import re
import time
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..io.hdf5.info import duration
from .point import finished_results, paths, read_json, wall_per_strain

MARGIN = 1.25  # the load of the machine changes between sessions
#: how a point left for later begins its (pending) index row's error: see :func:`is_deferred`
NOT_STARTED = "not started: "


def parse_when(text: str, now: float | None = None) -> float:
    """``--end-by``: "HH:MM" (local time; the next such moment) or "+DURATION" ("+90m", "+2h",
    "+1h30m") → epoch seconds."""
    now = time.time() if now is None else now
    t = text.strip()
    m = re.fullmatch(r"\+(?:(\d+(?:\.\d+)?)h)?(?:(\d+(?:\.\d+)?)m)?", t)
    if m and any(m.groups()):
        return now + 3600 * float(m.group(1) or 0) + 60 * float(m.group(2) or 0)
    m = re.fullmatch(r"(\d{1,2}):(\d{2})", t)
    if m and int(m.group(1)) < 24 and int(m.group(2)) < 60:
        at = datetime.fromtimestamp(now).replace(hour=int(m.group(1)), minute=int(m.group(2)), second=0,
                                                 microsecond=0)
        if at.timestamp() <= now:
            at += timedelta(days=1)
        return at.timestamp()
    raise ConfigError(f"--end-by {text!r}: give HH:MM (e.g. 14:30) or +DURATION (e.g. +90m, +2h, +1h30m)")


def cost_per_strain(rows: list[dict[str, Any]], label: str, phi: float, rate: float) -> float | None:
    """Wall seconds per unit strain expected at (``label``, φ, γ̇) from finished index rows: the
    nearest finished rates below and above, the larger, among the part's points at that φ and
    among every part's at that φ, the larger again; with no finished point at that φ the largest
    known; None if none is known."""
    known = [r for r in rows if r.get("status") == "done" and _positive(r.get("wall_per_strain"))]
    if not known:
        return None
    same_phi = [r for r in known if math.isclose(float(r["phi"]), phi, abs_tol=1e-9)]
    if not same_phi:
        return max(float(r["wall_per_strain"]) for r in known)
    # the part's own neighbours, and every part's at that φ: a part run only below a DST jump
    # would otherwise predict its thickened rates at the unthickened cost
    return max(_neighbours(group, rate) for group in ([r for r in same_phi if r.get("label", "") == label],
                                                      same_phi) if group)


def _neighbours(group: list[dict[str, Any]], rate: float) -> float:
    """The larger cost of the nearest rates at or below and at or above ``rate``."""
    below = [r for r in group if float(r["rate"]) <= rate * (1 + 1e-9)]
    above = [r for r in group if float(r["rate"]) >= rate * (1 - 1e-9)]
    near = ([max(below, key=lambda r: float(r["rate"]))] if below else []) + \
           ([min(above, key=lambda r: float(r["rate"]))] if above else [])
    return max(float(r["wall_per_strain"]) for r in near)


def estimate_seconds(task: dict[str, Any]) -> tuple[float | None, str]:
    """(expected wall seconds, how it was estimated) of a sweep task's point, from the indexes
    of its sweep folder and of ``task["done"]`` as they are now (points finished earlier in this
    session count); the strain still to run starts at the point's last reported strain."""
    rows = known_costs(Path(task["paths"]["h5"]).parent.parent, task.get("done"))
    prm = task["params"]
    wps = cost_per_strain(rows, prm.get("label", ""), float(prm["phi"]), float(prm["rate"]))
    if wps is None:
        return None, "no finished point to measure the cost by"
    start = 0.0
    prog = read_json(Path(task["paths"]["progress"]))
    if prog and prog.get("target") == task["strain"]:
        start = float(prog.get("strain", 0.0))
    left = max(float(task["strain"]) - start, 0.0)
    return MARGIN * left * wps, f"strain {left:.3g} × {wps:.0f} s per unit strain (nearest finished points) × {MARGIN:g}"


def may_start(task: dict[str, Any], now: float | None = None) -> tuple[bool, str]:
    """(start?, why not) under the task's ``end_by`` (epoch seconds; None: always)."""
    end_by = task.get("end_by")
    if end_by is None:
        return True, ""
    now = time.time() if now is None else now
    when = time.strftime("%H:%M", time.localtime(float(end_by)))
    if now >= float(end_by):
        return False, f"{NOT_STARTED}past --end-by {when}"
    est, how = estimate_seconds(task)
    if est is not None and now + est > float(end_by):
        return False, (f"{NOT_STARTED}expected ≈ {duration(est)} ({how}), {duration(float(end_by) - now)} "
                       f"left before --end-by {when}")
    return True, ""


def is_deferred(row: dict[str, Any]) -> bool:
    """An index row of a point that ``--end-by`` left for a later session."""
    return row.get("status") == "pending" and str(row.get("error", "")).startswith(NOT_STARTED)


def _positive(x) -> bool:
    try:
        return math.isfinite(float(x)) and float(x) > 0
    except (TypeError, ValueError):
        return False


def known_costs(out: str | Path, done: str | Path | None = None) -> list[dict[str, Any]]:
    """The index rows of the sweep folder ``out`` and of the committed folder ``done`` (either may
    not exist yet), and a row for every point of ``out`` whose result file says done but whose
    index row does not yet: what :func:`cost_per_strain` measures by. The result files matter
    because a worker starts its next point as soon as the last one has written its result, before
    the driver has put it in the index (seen: 0.6 s earlier; the next point then started with no
    cost known and ran past --end-by)."""
    rows: list[dict[str, Any]] = []
    for folder in (out, done):
        if folder:
            rows += list((read_json(Path(folder) / "index.json") or {}).get("points", []))
    indexed = {r.get("id") for r in rows if r.get("status") == "done"}
    for pid, res in finished_results(out).items():
        if pid in indexed:
            continue
        prm = (read_json(paths(out, pid)["task"]) or {}).get("params", {})  # written before the point ran
        wps = wall_per_strain(res)
        if "phi" in prm and "rate" in prm and _positive(wps):
            rows.append({"id": pid, "label": prm.get("label", ""), "phi": prm["phi"], "rate": prm["rate"],
                         "status": "done", "wall_per_strain": wps})
    return rows
