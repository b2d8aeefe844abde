"""``shearnet sweep SWEEP.toml [--out DIR] [--done study/data/NAME] [--workers N | --scheduler ADDRESS]``."""
from __future__ import annotations

import argparse
import signal
from pathlib import Path

from ..errors import ConfigError, run_subcommand


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "sweep", help="run a grid of points (phi x rate x seed) on Dask, resumable",
        description="Expand SWEEP.toml into points, run each (simulation + network analysis) on a Dask "
                    "cluster, one HDF5 per point in OUT/points/, index in OUT/index.csv and OUT/index.json. "
                    "A rerun skips finished points and resumes interrupted ones from their checkpoint. "
                    "A study that spans sessions (OUT is lost with the machine) continues from its committed "
                    "compact copies: shearnet sweep study/X.toml --out runs/X --done study/data/X, then "
                    "python -m shearnet.sweep.compact runs/X study/data/X and commit study/data/X.")
    p.add_argument("sweep", help="sweep file (TOML, see docs/study.md)")
    p.add_argument("--out", help="output folder (default: [sweep] out, else runs/<sweep name>)")
    p.add_argument("--done", metavar="DIR", help="folder of committed compact copies (study/data/NAME, written by "
                                                 "python -m shearnet.sweep.compact; default: [sweep] done): points "
                                                 "they finished at the same configuration and strain are not run")
    p.add_argument("--workers", type=int, help="local cluster: number of single-threaded worker processes "
                                               "(default: the number of cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use an existing Dask scheduler (tcp://host:8786)")
    p.add_argument("--threads", action="store_true", help="local cluster of threads instead of processes "
                                                          "(points still run in their own processes)")
    p.add_argument("--first", metavar="GLOB", action="append", default=[],
                   help="run the points whose id matches GLOB (fnmatch, e.g. '*rate0.024*') before the others, "
                        "in the order the options are given; repeatable. Only the order changes")
    p.add_argument("--reanalyse", nargs="?", const="all", default=False, choices=("all", "missing"),
                   help="only analyse the finished points again, with this version's analysis (simulations kept, "
                        "unfinished points left): after an analysis change, before compacting; 'missing': only "
                        "the measures a point's /analysis lacks (e.g. ones a newer shearnet added)")
    p.add_argument("--end-by", metavar="WHEN",
                   help="start a point only if it is expected to finish by WHEN (HH:MM, the next such time of day, "
                        "or +DURATION from now: +90m, +2h, +1h30m; expected: its strain x the wall time per unit "
                        "strain of the nearest finished points x 1.25); the rest stay for the next session")
    p.add_argument("--dry-run", action="store_true", help="print the plan (skip / resume / run) and exit")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    return p


def main(args) -> int:
    return run_subcommand("sweep", _main, args)


def first(points: list, globs: list[str]) -> list:
    """``points`` with those whose id matches a glob moved to the front, glob by glob (stable);
    a glob matching no point is an error (a typo would silently change nothing)."""
    from fnmatch import fnmatchcase

    head, rest = [], list(points)
    for g in globs:
        hit = [p for p in rest if fnmatchcase(p.id, g)]
        if not hit:
            raise ConfigError(f"--first {g!r} matches no point of the sweep (ids look like {points[0].id!r})")
        head += hit
        ids = {p.id for p in hit}
        rest = [p for p in rest if p.id not in ids]
    return head + rest


def _main(args) -> int:
    from .driver import Index, plan, run_sweep, sweep_done
    from .spec import load_sweep

    spec = load_sweep(args.sweep)
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    if args.scheduler and args.workers:
        raise ConfigError("--workers is for the local cluster; with --scheduler the cluster decides")
    if args.first:
        spec.points = first(spec.points, args.first)
    out = Path(args.out) if args.out else (spec.out or Path("runs") / spec.name)
    if args.dry_run:
        from ..io.hdf5.info import duration
        from .budget import cost_per_strain, known_costs

        done = sweep_done(spec, args.done)  # the flag wins over [sweep] done
        idx = Index(out.resolve(), spec)
        costs = known_costs(out.resolve(), done)
        total, unknown = 0.0, 0
        for pt, action, strain, note in plan(spec, out.resolve(), idx, done, args.reanalyse):
            expect = ""
            if action in ("new", "resume") and not pt.error:
                wps = cost_per_strain(costs, pt.label, pt.phi, pt.rate)
                if wps is None:
                    unknown += 1
                else:
                    secs = wps * (pt.strain - (strain if action == "resume" else 0.0))
                    total += secs
                    expect = f" (≈ {duration(secs)})"
            print(f"{pt.id}: " + (f"done (committed in {done})" if action == "committed" else action)
                  + (f" (strain {strain:.3g})" if action == "resume" else "") + expect
                  + (f" - {pt.error}" if pt.error else "") + (f" - {note}" if note else ""))
        if total or unknown:
            print(f"expected: ≈ {duration(total)} of one worker at the measured cost of the nearest finished "
                  "points (shearnet.sweep.budget, without its margin)"
                  + (f"; {unknown} point(s) without a measured cost yet" if unknown else ""))
        return 0

    def _term(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _term)
    from .budget import parse_when

    end_by = parse_when(args.end_by) if args.end_by else None
    summ = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers, processes=not args.threads,
                     progress=not args.quiet, done=args.done, reanalyse=args.reanalyse, end_by=end_by)
    return 0 if summ["failed"] == 0 and summ["interrupted"] == 0 else 1
