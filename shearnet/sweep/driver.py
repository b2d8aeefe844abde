"""Running a sweep on Dask: plan (skip / resume / run), submit, follow, index.

The client process is the only writer of the index (``OUT/index.json`` and
``OUT/index.csv``); it rewrites both after every point that finishes, so an index is
always current even if the sweep is killed. Points run in child processes of the Dask
workers (``shearnet.sweep.point``), so any Dask cluster whose workers see ``OUT`` on a
shared file system can run them.
"""
from __future__ import annotations

import csv
import math
import os
import threading
import time
from pathlib import Path
from typing import Any, Callable

from rich.markup import escape

from ..errors import ConfigError
from ..io.hdf5.info import duration
from .point import execute_point, inspect_committed, inspect_point, paths, read_json, write_json
from .spec import SweepSpec

#: index columns before the per-point averages
INDEX_COLUMNS = ["id", "label", "phi", "rate", "seed", "N", "strain_target", "model", "status", "file", "error",
                 "strain_reached", "strain_run", "wall", "wall_per_strain", "steps", "runs"]
#: averages copied into the CSV (a fixed set, so the header is stable)
AVERAGE_COLUMNS = ["averaged_from", "samples", "frames", "viscosity", "viscosity_err", "stress", "stress_err", "n", "n_err",
                   "Z", "Z_err", "Z_net", "lcc_fraction", "lcc_fraction_net", "molloy_reed", "f0", "f1", "f2", "f3",
                   "core2", "core3", "presence3", "lcc_extent_x", "lcc_extent_y", "lcc_extent_z",
                   "max_degree", "max_coreness_seen"]


class Index:
    """The sweep's table of points (held by the client, written atomically)."""

    def __init__(self, out: Path, spec: SweepSpec):
        self.out = out
        self.spec = spec
        self.rows: dict[str, dict[str, Any]] = {}
        for pt in spec.points:
            self.rows[pt.id] = {"id": pt.id, "label": pt.label, "phi": pt.phi, "rate": pt.rate, "seed": pt.seed, "N": pt.N,
                                "strain_target": pt.strain, "model": pt.model, "status": "pending",
                                "file": f"points/{pt.id}.h5", "error": pt.error}

    def update(self, pid: str, rec: dict[str, Any]) -> dict[str, Any]:
        row = self.rows[pid]
        for k in ("status", "error", "strain_reached", "strain_run", "wall", "wall_per_strain", "steps", "runs", "action"):
            if k in rec:
                row[k] = rec[k]
        if rec.get("averages"):
            row["averages"] = rec["averages"]
        return row

    def write(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        write_json(self.out / "index.json", {"sweep": self.spec.to_json(), "updated": time.time(),
                                             "points": list(self.rows.values())})
        tmp = self.out / f"index.csv.tmp{os.getpid()}"
        with tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(INDEX_COLUMNS + AVERAGE_COLUMNS)
            for row in self.rows.values():
                av = row.get("averages") or {}
                w.writerow([_fmt(row.get(c, "")) for c in INDEX_COLUMNS] + [_fmt(av.get(c, "")) for c in AVERAGE_COLUMNS])
        os.replace(tmp, self.out / "index.csv")


def _fmt(v) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v).replace("\n", " ")


def read_index(out: str | Path) -> dict[str, Any]:
    """The ``index.json`` of a sweep folder."""
    data = read_json(Path(out) / "index.json")
    if data is None:
        raise ConfigError(f"{out}: no readable index.json (is this a sweep output folder?)")
    return data


def done_folder(done: str | Path, what: str = "--done", missing_ok: bool = False) -> Path | None:
    """The folder of committed compact copies (``--done``, ``[sweep] done``), checked: it must
    exist and hold the ``index.json`` of ``python -m shearnet.sweep.compact``. With
    ``missing_ok`` (the sweep file's key: a study's first session has committed nothing yet) a
    missing or empty folder is ``None``."""
    d = Path(done)
    if missing_ok and (not d.exists() or (d.is_dir() and not any(d.iterdir()))):
        return None
    if not d.is_dir():
        raise ConfigError(f"{what} {done}: no such folder (the committed compact copies, e.g. study/data/NAME)")
    if not (d / "index.json").is_file():
        raise ConfigError(f"{what} {done}: no index.json there (not a folder written by python -m shearnet.sweep.compact)")
    return d.resolve()


def sweep_done(spec: SweepSpec, done: str | Path | None = None) -> Path | None:
    """The checked folder of committed copies: ``done`` (``--done``) if given, else the sweep
    file's ``[sweep] done`` (which may not exist yet: a study's first session)."""
    if done is not None:
        return done_folder(done)
    if spec.done is not None:
        return done_folder(spec.done, f"{spec.source}: [sweep] done =", missing_ok=True)
    return None


def plan(spec: SweepSpec, out: Path, index: Index, done: Path | None = None,
         reanalyse: bool = False) -> list[tuple[Any, str, float, str]]:
    """``(point, action, strain, note)`` for every point; failed-at-expansion points are marked.

    With ``reanalyse``, a point finished in ``out`` is analysed again (``analyse``: this
    version's analysis and averages, the simulation untouched).

    With ``done`` (a checked :func:`done_folder`), a point not finished in ``out`` whose
    committed compact copy finished it (:func:`~shearnet.sweep.point.inspect_committed`) is
    ``committed`` (not run); a copy that does not count is named in ``note``."""
    out_plan = []
    for pt in spec.points:
        if pt.error:
            index.update(pt.id, {"status": "failed", "error": pt.error})
            out_plan.append((pt, "invalid", 0.0, ""))
            continue
        p = paths(out, pt.id)
        prev = read_json(p["result"])
        action, strain = inspect_point(p["h5"], prev, pt.strain)
        note = ""
        if action != "done" and done is not None:
            res, note = inspect_committed(done, pt)
            if res is not None:
                index.update(pt.id, {**res, "status": "done"})
                index.rows[pt.id]["committed"] = str(done)
                out_plan.append((pt, "committed", float(res.get("strain_reached", pt.strain)), ""))
                continue
        if action == "done" and reanalyse:
            action, note = "analyse", "analysed again (--reanalyse)"
        if action == "done":
            index.update(pt.id, {**prev, "status": "done"})
        elif prev:
            index.update(pt.id, {k: v for k, v in prev.items() if k in ("wall", "steps", "runs", "error")})
        out_plan.append((pt, action, strain, note))
    return out_plan


#: Dask settings of the local cluster. Its workers only wait for their point processes, but by
#: default they sample their own threads every 10 ms (the profiler) and poll the system, memory
#: and event loop several times a second: measured here, an idle cluster of two workers took
#: 9.8 % of a core, 1.2 % with these (5.1 % with the profiler alone left on) — the CPU a study
#: of many core-hours would otherwise take from its points.
QUIET_CLUSTER = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.system-monitor.interval": "5s",
                 "distributed.admin.tick.interval": "1s",
                 "distributed.worker.memory.monitor-interval": "5s"}


def in_order(client, items, submit):
    """Yield ``(item, future)`` as each finishes, submitting ``submit(item)`` in the order of
    ``items`` whenever fewer are in flight than the cluster has threads (looked up again at
    every completion, so workers that join are used). Dask assigns a submitted task to a worker
    at once (tasks submitted one by one are not queued on the scheduler), so submitting every
    point up front let a freed worker take a later point while the next one in order waited
    behind a long point on the other worker: --first and the stage order held only to one
    place per worker."""
    from distributed import as_completed

    queue, live, done = list(items), {}, as_completed()

    def fill() -> None:
        while queue and len(live) < max(1, sum(client.nthreads().values())):
            item = queue.pop(0)
            fut = submit(item)
            live[fut] = item
            done.add(fut)

    fill()
    for fut in done:
        item = live.pop(fut)
        fill()
        yield item, fut


def make_client(scheduler: str | None = None, workers: int | None = None, processes: bool = True):
    """A Dask client: an existing scheduler, or a local cluster of single-threaded workers (each
    point runs in its own process with one thread: :func:`~shearnet.sweep.point.pinned_env`)
    with :data:`QUIET_CLUSTER`'s settings (an existing scheduler keeps its own)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    dask.config.set(QUIET_CLUSTER)  # before the workers start: their nannies pass the config on
    n = int(workers or os.cpu_count() or 1)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=processes, dashboard_address=":0",
                           silence_logs=40)
    return Client(cluster), cluster


class Reporter:
    """One line per point plus an overall bar (rich on a terminal, periodic lines in a log)."""

    def __init__(self, total_strain: float, n_points: int, enabled: bool = True, log_every: float = 60.0):
        from rich.console import Console

        self.console = Console(highlight=False)
        self.enabled = enabled
        self.total = max(total_strain, 1e-12)
        self.n = n_points
        self.done = 0
        self.failed = 0
        self.strain = 0.0
        self.t0 = time.time()
        self.tty = self.console.is_terminal
        self.log_every = log_every
        self._last_log = time.time()
        self.progress = None
        if enabled and self.tty:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            self.progress = Progress(TextColumn("sweep"), BarColumn(),
                                     TextColumn("{task.fields[points]} points, strain {task.completed:.2f}/{task.total:.2f}"),
                                     TimeElapsedColumn(), TimeRemainingColumn(), console=self.console)
            self.task = self.progress.add_task("sweep", total=self.total, points=self._points())
            self.progress.start()

    def _points(self) -> str:
        s = f"{self.done}/{self.n} done"
        return s + (f", {self.failed} failed" if self.failed else "")

    def line(self, text: str) -> None:
        if self.enabled:
            self.console.print(text, soft_wrap=True)

    def set_strain(self, strain: float) -> None:
        self.strain = strain
        if self.progress is not None:
            self.progress.update(self.task, completed=min(strain, self.total), points=self._points())
        elif self.enabled and time.time() - self._last_log >= self.log_every:
            self._last_log = time.time()
            el = time.time() - self.t0
            frac = strain / self.total
            # the start (packing, compilation) is not progress: no estimate from the first percent
            eta = el * (1 - frac) / frac if frac >= 0.01 else math.nan
            self.line(f"progress: {self._points()}, strain {strain:.2f}/{self.total:.2f} ({100 * frac:.1f} %), "
                      f"elapsed {duration(el)}" + (f", about {duration(eta)} left" if math.isfinite(eta) else ""))

    def stop(self) -> None:
        if self.progress is not None:
            self.progress.update(self.task, completed=min(self.strain, self.total), points=self._points())
            self.progress.stop()


def _head(pt) -> str:
    """How the log names a point: its part's label too, or the parts' points look alike."""
    head = f"phi={pt.phi:g} rate={pt.rate:g} seed={pt.seed}"
    return f"{escape(pt.label)} {head}" if pt.label else head


def _describe(pt, rec: dict[str, Any]) -> str:
    head = _head(pt)
    st = rec.get("status")
    rec = {**rec, "error": escape(str(rec.get("error", "")))}
    if st == "done":
        av = rec.get("averages") or {}
        wps = rec.get("wall_per_strain")
        cost = f" ({wps:.0f} s/strain)" if wps else ""
        return (f"[green]done[/]    {head}: strain {rec.get('strain_reached', math.nan):.3g}, "
                f"wall {rec.get('wall', 0.0):.0f} s{cost}; eta_r={av.get('viscosity', math.nan):.4g} "
                f"Z={av.get('Z', math.nan):.3g} n={av.get('n', math.nan):.3g} f3={av.get('f3', math.nan):.3g}")
    if st == "interrupted":
        return f"[yellow]stopped[/] {head}: {rec.get('error', '')}"
    return f"[red]FAILED[/]  {head}: {rec.get('error', 'unknown error')}"


def run_sweep(spec: SweepSpec, out: str | Path, *, scheduler: str | None = None, workers: int | None = None,
              processes: bool = True, progress: bool = True, client=None,
              on_result: Callable[[dict], None] | None = None, poll: float = 2.0,
              done: str | Path | None = None, reanalyse: bool | str = False,
              end_by: float | None = None) -> dict[str, Any]:
    """Run every point of ``spec`` that is not finished (in ``out``, or committed in ``done``,
    default ``spec.done``: see :func:`plan`; with ``reanalyse`` only the finished ones are
    analysed again, nothing is simulated — ``True`` or ``"all"``: the whole analysis,
    ``"missing"``: only the measures their ``/analysis`` lacks; with ``end_by``, epoch seconds, a point starts only if
    expected to finish by then, :mod:`shearnet.sweep.budget`: the rest stay pending for the next
    session); return a summary (and write the index)."""
    if reanalyse not in (False, True, "all", "missing"):
        raise ConfigError(f"reanalyse must be 'all' or 'missing' (or a bool), got {reanalyse!r}")
    reanalyse = "all" if reanalyse is True else reanalyse
    done = sweep_done(spec, done)
    out = Path(out).resolve()
    (out / "points").mkdir(parents=True, exist_ok=True)
    index = Index(out, spec)
    todo = []
    steps = plan(spec, out, index, done, reanalyse)
    index.write()
    total = sum(pt.strain for pt, a, _, _ in steps if a not in ("invalid", "done", "committed")
                and (a == "analyse" or not reanalyse))
    rep = Reporter(total, len(spec.points), enabled=progress)
    rep.line(f"sweep {spec.name}: {len(spec.points)} points -> {out}")
    for pt, action, strain, note in steps:
        if action == "invalid":
            rep.failed += 1
            rep.line(_describe(pt, {"status": "failed", "error": pt.error}))
        elif action == "done":
            rep.done += 1
            rep.line(f"[dim]skip[/]    {_head(pt)}: finished earlier")
        elif action == "committed":
            rep.done += 1
            rep.line(f"[dim]skip[/]    {_head(pt)}: committed in {escape(str(done))}")
        elif reanalyse and action != "analyse":
            rep.line(f"[dim]leave[/]   {_head(pt)}: not finished "
                     "(--reanalyse only analyses finished points)")
        else:
            how = {"new": "new run", "resume": f"to resume from strain {strain:.3g}", "analyse": "analyse only"}[action]
            rep.line(f"[cyan]queue[/]   {_head(pt)}: {how}"
                     + (f" ({escape(note)})" if note else ""))
            todo.append((pt, action, strain))
    summary = {"out": str(out), "points": len(spec.points), "skipped": rep.done, "done": 0, "failed": rep.failed,
               "interrupted": 0, "deferred": 0}
    if not todo:
        rep.stop()
        rep.line("nothing to run")
        return summary
    own = client is None
    cluster = None
    if own:
        client, cluster = make_client(scheduler, workers, processes)
    base_strain = {pt.id: s for pt, _, s in todo}
    live_strain = dict(base_strain)
    finished_strain = 0.0
    stop = threading.Event()

    started: set[str] = set()

    def poll_progress() -> None:
        while not stop.wait(poll):
            for pt, _, _ in todo:
                pr = read_json(paths(out, pt.id)["progress"])
                if pr and pr.get("time", 0) > rep.t0:
                    if pt.id not in started:  # announced when its first step is reported, not at submission
                        started.add(pt.id)
                        rep.line(f"[cyan]running[/] {_head(pt)}")
                    live_strain[pt.id] = max(live_strain[pt.id], float(pr["strain"]))
            rep.set_strain(finished_strain + sum(live_strain[p.id] - base_strain[p.id] for p, _, _ in todo
                                                 if index.rows[p.id]["status"] in ("pending", "running")))

    def submit(item):
        pt, action, _ = item
        p = paths(out, pt.id)
        task = {"id": pt.id, "config": pt.config, "strain": pt.strain, "discard_strain": spec.discard_strain,
                "paths": {k: str(v) for k, v in p.items()}, "params": pt.params, "analysis": pt.analysis,
                "reanalyse": reanalyse if action == "analyse" else False, "end_by": end_by,
                "done": str(done) if done else None}
        return client.submit(execute_point, task, key=f"shearnet-point-{spec.name}-{pt.id}-{time.time_ns()}",
                             pure=False)

    try:
        thr = threading.Thread(target=poll_progress, daemon=True)
        thr.start()
        for (pt, _, _), fut in in_order(client, todo, submit):
            try:
                rec = fut.result()
            except Exception as exc:  # worker died, cancelled, ...
                rec = {"id": pt.id, "status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            index.update(pt.id, rec)
            index.write()
            st = rec.get("status")
            if rec.get("deferred"):
                summary["deferred"] += 1
                rep.line(f"[dim]later[/]   {_head(pt)}: {escape(rec.get('error', ''))}")
                continue
            if st == "done":
                rep.done += 1
                summary["done"] += 1
                finished_strain += pt.strain - base_strain[pt.id]
            elif st == "interrupted":
                summary["interrupted"] += 1
            else:
                rep.failed += 1
                summary["failed"] += 1
            rep.line(_describe(pt, rec))
            if on_result is not None:
                on_result(rec)
    finally:
        stop.set()
        rep.stop()
        index.write()
        if own:
            try:
                client.close()
            finally:
                if cluster is not None:
                    cluster.close()
    rep.line(f"sweep {spec.name}: {summary['done']} finished, {summary['skipped']} skipped, "
             f"{summary['failed']} failed, {summary['interrupted']} interrupted"
             + (f", {summary['deferred']} left for later (--end-by)" if summary["deferred"] else "")
             + f"; index {out / 'index.csv'}")
    return summary
