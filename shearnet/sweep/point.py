"""One sweep point: simulation (fresh, resumed from its checkpoint, or skipped when done),
then the network analysis of its run file, then its per-point averages.

The Dask task (:func:`execute_point`) runs the point in a child Python process
(``python -m shearnet.sweep._child TASK.json``): the run's SIGINT/SIGTERM handlers need a
main thread (a Dask worker runs tasks in threads), a crash of the point cannot take the
worker down, and the child gets SIGTERM when its worker dies (Linux ``PR_SET_PDEATHSIG``),
so it writes a checkpoint and releases its file before exiting.

Files of a point ``ID`` in ``OUT/points/``: ``ID.h5`` (run file with ``/analysis``),
``ID.task.json`` (configuration and target), ``ID.result.json`` (status, error, wall
time, averages), ``ID.progress.json`` (strain reached, updated every few seconds while it
runs) and ``ID.log`` (the child's output).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

#: thread-count variables pinned to 1 in every worker and point process
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS",
               "VECLIB_MAXIMUM_THREADS", "NUMBA_NUM_THREADS")
STRAIN_TOL = 1e-6


def pinned_env() -> dict[str, str]:
    """This process's environment with every ``THREAD_VARS`` set to 1: the point process's.
    Given to the child rather than set here: numba re-reads NUMBA_NUM_THREADS when it compiles,
    and a process whose thread pool already runs with more threads then fails."""
    return {**os.environ, **dict.fromkeys(THREAD_VARS, "1")}


def paths(out_dir: str | Path, pid: str) -> dict[str, Path]:
    d = Path(out_dir) / "points"
    return {k: d / f"{pid}{ext}" for k, ext in (("h5", ".h5"), ("task", ".task.json"), ("result", ".result.json"),
                                                ("progress", ".progress.json"), ("log", ".log"))}


def write_json(path: Path, obj: Any) -> None:
    """Atomic JSON write (temporary file + rename)."""
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(obj, indent=1, default=_jsonable))
    os.replace(tmp, path)


def read_json(path: Path) -> Any | None:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def finished_results(out_dir: str | Path) -> dict[str, dict]:
    """``{point id: result record}`` of every point of a sweep folder (or of its compact copy)
    whose result says done and names the strain it reached, in id order."""
    out = {}
    for f in sorted((Path(out_dir) / "points").glob("*.result.json")):
        r = read_json(f)
        if isinstance(r, dict) and r.get("status") == "done" and r.get("strain_reached"):
            out[r["id"]] = r
    return out


def simulated_strain(rec: dict) -> float:
    """The strain a point's recorded runs simulated (``strain_run``; a record written before it
    was kept: ``strain_reached``). Not ``strain_reached``: a run file continued from a checkpoint
    whose runs are not in the record (a pilot's run carried into a study, a result file lost)
    reaches more strain than its recorded wall time paid for (seen 2026-12-24: 61 s per unit
    strain recorded for a thickened point that costs ≈ 520)."""
    return float(rec["strain_run"] if "strain_run" in rec else rec.get("strain_reached") or 0.0)


def per_simulated_strain(rec: dict, key: str) -> float | None:
    """A record's ``key`` (``wall``, ``steps``) per unit of the strain its runs simulated
    (:func:`simulated_strain`); None without the key or without simulated strain."""
    s, v = simulated_strain(rec), rec.get(key)
    return float(v) / s if v is not None and s > 1e-12 else None


def wall_per_strain(rec: dict) -> float | None:
    """Wall seconds per unit of simulated strain of a point's record (None if it ran none):
    what ``--end-by`` predicts the cost of the neighbouring points from."""
    return per_simulated_strain(rec, "wall") if rec.get("wall") else None


def _jsonable(x):
    import numpy as np

    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)


# --------------------------------------------------------------------------- state of a point
def inspect_point(h5: Path, result: dict | None, target: float) -> tuple[str, float]:
    """What a (re)run must do with a point: ``("done" | "analyse" | "resume" | "new", strain)``.

    ``done``: its result says done, the run file reached the target and has ``/analysis``;
    ``analyse``: the simulation reached the target but the analysis is missing;
    ``resume``: a checkpoint below the target exists; ``new``: no usable file.
    """
    if not h5.exists():
        return "new", 0.0
    from ..errors import ShearnetError
    from ..io.hdf5 import open_run

    try:
        with open_run(h5, live=True) as rd:
            ck = rd.checkpoint()
            has_analysis = "analysis" in rd.file and "stats" in rd.file["analysis"]
            strain = ck.strain if ck is not None else 0.0
    except (ShearnetError, OSError, KeyError, ValueError):
        return "new", 0.0
    if ck is None:
        return "new", 0.0
    if strain >= target - STRAIN_TOL:
        if has_analysis and result is not None and result.get("status") == "done":
            return "done", strain
        return "analyse", strain
    return "resume", strain


#: how close a committed copy's last strain must come to a point's target
COMMITTED_STRAIN_TOL = 1e-9


def inspect_committed(done_dir: Path, pt) -> tuple[dict | None, str]:
    """``(result, "")`` if the compact copy of ``pt`` in ``done_dir/points/`` (a folder of
    ``shearnet.sweep.compact``) finished it: its result says done, its ``/rheology`` reached the
    target strain (to ``COMMITTED_STRAIN_TOL``), the configuration stored in the file agrees
    with the point's in every key a resume must keep (``runner.RESUME_MUST_MATCH``; both
    completed with this version's defaults) and, if the sweep asks for them, it holds the
    rigidity measures. Otherwise ``(None, why)`` (``""``: no copy)."""
    import h5py

    from ..config import default_config, merge, with_model_defaults
    from ..errors import ShearnetError
    from ..io.hdf5.stored_config import config_difference
    from ..runner import RESUME_MUST_MATCH

    p = paths(done_dir, pt.id)
    if not p["h5"].exists():
        return None, ""
    res = read_json(p["result"])
    if not res or res.get("status") != "done":
        return None, f"the committed copy has no finished result ({p['result'].name})"
    try:
        with h5py.File(p["h5"], "r") as f:
            reached = float(f["rheology/strain"][-1])
            stored = json.loads(f.attrs["config"])
            rigid = "analysis" in f and "floppy_modes" in f["analysis"]
    except (OSError, KeyError, ValueError, IndexError) as exc:
        return None, f"the committed copy cannot be read ({type(exc).__name__}: {exc})"
    if reached < pt.strain - COMMITTED_STRAIN_TOL:
        return None, f"the committed copy reached strain {reached:.6g} of {pt.strain:.6g}: run again from the start"
    try:
        stored = merge(default_config(), stored, source=f"{p['h5']} (stored config)")
    except ShearnetError as exc:
        return None, f"the committed copy's configuration is not one of this version: {exc}"
    new = with_model_defaults(merge(default_config(), pt.config, source=pt.id))
    diff = config_difference(with_model_defaults(stored), new, RESUME_MUST_MATCH, "<absent>")
    if diff is not None:
        key, old_v, new_v = diff
        return None, f"the committed copy's configuration differs in {key!r} (file: {old_v!r}, now: {new_v!r})"
    if pt.analysis.get("rigidity") and not rigid:
        return None, "the committed copy has no rigidity measures ([analysis] rigidity = true)"
    return res, ""


# --------------------------------------------------------------------------- in the child process
def run_task(task_path: str | Path) -> dict[str, Any]:
    """Run the point described by ``TASK.json`` (in this process); return its result record."""
    from ..config import default_config, merge  # the engine's imports: in the point process only

    task = json.loads(Path(task_path).read_text())
    p = {k: Path(v) for k, v in task["paths"].items()}
    target, discard = float(task["strain"]), float(task["discard_strain"])
    t0 = time.time()
    prev = read_json(p["result"]) or {}
    rec: dict[str, Any] = {"id": task["id"], "status": "failed", "error": "", "file": p["h5"].name,
                           "wall": float(prev.get("wall", 0.0)), "steps": int(prev.get("steps", 0)),
                           "runs": int(prev.get("runs", 0)), "strain_run": simulated_strain(prev)}
    try:
        # completed with this version's defaults: a task written by an older shearnet (a sweep
        # driver started before an upgrade, or an older sweep resumed) lacks the keys added since
        cfg = merge(default_config(), task["config"], source=str(task_path))
        action, strain0 = inspect_point(p["h5"], prev, target)
        if action == "done" and task.get("reanalyse"):
            action = "analyse"  # the sweep's --reanalyse: this version's analysis of a finished run
        rec["action"] = action
        rec["strain_start"] = strain0
        if action in ("new", "resume"):
            from ..runner import run_config

            last = {"t": 0.0}

            def progress(sim) -> None:
                now = time.time()
                if now - last["t"] > 2.0:
                    last["t"] = now
                    write_json(p["progress"], {"strain": sim.state.strain, "target": target, "steps": sim.steps,
                                               "wall": now - t0, "time": now})

            res = run_config(cfg, p["h5"], overwrite=action == "new", resume=action == "resume",
                             progress=progress, end_strain=target)
            rec["wall"] += res["wall"]
            rec["steps"] += res["steps"]
            rec["runs"] += 1
            rec["sim_wall_last"] = res["wall"]
            rec["sim_strain_last"] = res["strain"] - strain0
            rec["strain_run"] += res["strain"] - strain0
            rec["strain_reached"] = res["strain"]
            if res["interrupted"]:
                rec["status"] = "interrupted"
                rec["error"] = f"interrupted at strain {res['strain']:.4f} (checkpoint written; rerun to resume)"
                return rec
        if action != "done":
            from ..analysis.rigidity.frame import rigidity_options

            # the [analysis] table the sweep asked for (a task of an older driver: the run's)
            ana = task.get("analysis") or cfg.get("analysis", {})
            analyse_file(p["h5"], discard, backend=ana.get("backend", "numba"), rigidity=rigidity_options(ana),
                         add=task.get("reanalyse") == "missing")
        from .averages import point_averages

        rec["averages"] = point_averages(p["h5"], discard)
        rec["strain_reached"] = rec["averages"]["strain_end"]
        rec["status"] = "done"
    except BaseException as exc:  # noqa: BLE001 - every failure becomes the point's error
        if isinstance(exc, KeyboardInterrupt):
            rec["status"] = "interrupted"
        rec["error"] = f"{type(exc).__name__}: {exc}"
        rec["traceback"] = traceback.format_exc(limit=8)
    finally:
        rec["elapsed_last"] = time.time() - t0
        rec["finished_at"] = time.time()
        if (wps := wall_per_strain(rec)) is not None:
            rec["wall_per_strain"] = wps
        write_json(p["result"], rec)
    return rec


def analyse_file(h5: Path, discard: float, backend: str = "numba", rigidity=None, add: bool = False) -> None:
    """Network analysis of a finished run file into its ``/analysis`` group (replacing any);
    with ``rigidity`` (:class:`~shearnet.analysis.rigidity.frame.RigidityOptions`) the
    rigidity measures too, and their lifetimes. ``add``: keep the group and compute only the
    measures it lacks (``--reanalyse missing``; the time averages are left as they are)."""
    import h5py

    from ..analysis import Frames, NetworkAnalysis, NetworkResult, RunStatistics, analyze
    from ..analysis.measures import RIGIDITY_MEASURES, default_measures, missing_measures
    from ..analysis.rigidity.run import run_lifetimes, write_lifetimes

    found = add and missing_measures(h5, default_measures() + ([] if rigidity is None else list(RIGIDITY_MEASURES)))
    if found:  # else nothing to add to: the whole analysis
        names, scope = found
        if not names and rigidity is None:  # every measure there, no lifetimes asked: nothing to write
            return None
        part = analyze(Frames.from_h5(h5), backend, names, coreness_scope=scope, rigidity=rigidity) if names else None
        with h5py.File(h5, "a") as f:
            if part is not None:
                part.write(f, add=True)
            if rigidity is not None and "lifetimes" not in f["analysis"] and (lt := run_lifetimes(NetworkResult.read(f))):
                write_lifetimes(f, lt)
        return None
    res = NetworkAnalysis(backend, rigidity=rigidity).compute(Frames.from_h5(h5)).result
    stats = RunStatistics(discard_strain=discard).compute(res)
    with h5py.File(h5, "a") as f:
        res.write(f, overwrite=True)
        stats.write(f["analysis"])
        if rigidity is not None and (lt := run_lifetimes(res)):
            write_lifetimes(f, lt)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m shearnet.sweep._child TASK.json", file=sys.stderr)
        return 2
    rec = run_task(argv[0])
    return {"done": 0, "interrupted": 3}.get(rec["status"], 1)


# --------------------------------------------------------------------------- in the Dask worker
def _pdeathsig() -> None:  # pragma: no cover - runs in the child between fork and exec
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:
        pass


def execute_point(task: dict[str, Any]) -> dict[str, Any]:
    """The Dask task: write ``TASK.json``, run the point in a child process, return its result.
    A point not expected to finish by the task's ``end_by`` is not started: it stays pending."""
    p = {k: Path(v) for k, v in task["paths"].items()}
    from .budget import may_start  # (it reads this module's JSON helpers)

    ok, why = may_start(task)  # the sweep's --end-by: a point that cannot finish in time waits
    if not ok:
        return {"id": task["id"], "status": "pending", "deferred": True, "file": p["h5"].name, "error": why}
    p["task"].parent.mkdir(parents=True, exist_ok=True)
    write_json(p["task"], task)
    t0 = time.time()
    with open(p["log"], "ab") as log:
        log.write(f"\n=== {time.strftime('%Y-%m-%d %H:%M:%S')} pid {os.getpid()} point {task['id']}\n".encode())
        log.flush()
        proc = subprocess.Popen([sys.executable, "-m", "shearnet.sweep._child", str(p["task"])],
                                stdout=log, stderr=subprocess.STDOUT, env=pinned_env(),
                                preexec_fn=_pdeathsig if sys.platform.startswith("linux") else None)
        try:
            rc = proc.wait()
        except BaseException:
            proc.terminate()
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
            raise
    rec = read_json(p["result"])
    if rec is None or rec.get("finished_at", 0) < t0 - 1:
        tail = _tail(p["log"])
        rec = {"id": task["id"], "status": "failed", "file": p["h5"].name,
               "error": f"point process exited with status {rc} without a result; log tail: {tail}"}
    return rec


def _tail(path: Path, n: int = 600) -> str:
    try:
        b = path.read_bytes()[-n:]
    except OSError:
        return ""
    return b.decode(errors="replace").strip().replace("\n", " | ")

