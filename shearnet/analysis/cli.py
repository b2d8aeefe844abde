"""``shearnet analyze``: the network analysis of a run file or of LF_DEM outputs.

    shearnet analyze RUN.h5 [--backend numba|igraph|networkx] [--overwrite | --add]
    shearnet analyze --lfdem PAR INT [--pst PST] --out OUT.h5 [--overwrite]
    ... [--rigidity [--rigidity-states all|frictional] [--rolling]]   (docs/rigidity.md)

Results go to the ``/analysis`` group (docs/analysis.md); a summary table is printed.
The lead wires :func:`add_parser` / :func:`main` into ``shearnet/cli.py``.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import h5py
import numpy as np

from ..errors import ConfigError, OutputError, run_subcommand
from .backends import get_backend
from .frames import Frames
from .measures import RIGIDITY_MEASURES, analyze, default_measures, missing_measures
from .rigidity import cli as rigidity_cli
from .run import DISCARD_STRAIN, RunStatistics


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "analyze", help="frictional contact network analysis (k-cores, percolation, ...)",
        description="Analyse the frictional contact network of a shearnet run (RUN.h5) or of "
                    "LF_DEM outputs (--lfdem PAR INT --out OUT.h5); results go to /analysis.")
    p.add_argument("run", nargs="?", help="shearnet run file (HDF5)")
    p.add_argument("--lfdem", nargs=2, metavar=("PAR", "INT"), help="LF_DEM par_ and int_ files")
    p.add_argument("--pst", help="LF_DEM pst_ file (per-particle stresslets, for stress by core)")
    p.add_argument("--out", help="output HDF5 file for --lfdem")
    p.add_argument("--backend", default="numba", help="graph backend: numba (default), igraph, networkx")
    p.add_argument("--scope", default=None, choices=("lcc", "network"),
                   help="coreness within the largest component (paper, default) or the whole network")
    p.add_argument("--discard-strain", type=float, default=None,
                   help=f"transient left out of the averages: strain < min(D, end/2), D = {DISCARD_STRAIN:g} "
                        "unless given (the rule of every table, docs/analysis.md)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing /analysis group")
    p.add_argument("--add", action="store_true",
                   help="keep the existing /analysis group and add only the measures it lacks (e.g. the ones a "
                        "newer shearnet computes; with --rigidity the rigidity ones), at its own scope")
    rigidity_cli.add_arguments(p)
    p.set_defaults(func=main)
    return p


def main(args) -> int:
    """Run the command; returns the exit status (ShearnetError messages -> status 2)."""
    return run_subcommand("analyze", _main, args)


def _main(args) -> int:
    if (args.run is None) == (args.lfdem is None):
        raise ConfigError("give either a run file (shearnet analyze RUN.h5) or --lfdem PAR INT --out OUT.h5")
    backend = get_backend(args.backend)
    if args.lfdem and not args.out:
        raise ConfigError("--lfdem needs --out OUT.h5 (where /analysis is written)")
    if args.run and args.out:
        raise ConfigError("--out is only for --lfdem; a run file gets its /analysis group in place")
    target = Path(args.out if args.lfdem else args.run)
    rig = rigidity_cli.options(args)  # None: the default measures only
    names = default_measures() + ([] if rig is None else list(RIGIDITY_MEASURES))
    scope = args.scope or "lcc"
    if args.add:  # before the frames are read: nothing to add reads nothing more
        if args.overwrite:
            raise ConfigError("--add keeps the existing /analysis group, --overwrite replaces it: give one")
        names, scope = _missing(target, names, args.scope)
        if not names:
            print(f"{target}:/analysis already holds every measure asked for: nothing to add")
            return 0
    t0 = time.perf_counter()
    frames = (Frames.from_lfdem(args.lfdem[0], args.lfdem[1], args.pst) if args.lfdem
              else Frames.from_h5(args.run))
    t_read = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = analyze(frames, backend, names, coreness_scope=scope, rigidity=rig)
    t_an = time.perf_counter() - t0
    stats = RunStatistics(discard_strain=args.discard_strain).compute(res)
    try:
        h5 = h5py.File(target, "a")
    except OSError as exc:
        raise OutputError(f"{target}: cannot open for writing ({exc})") from None
    with h5:
        if args.add:
            res.write(h5, add=True)
            print(f"{target}:/analysis: added {', '.join(m for m in names)} ({len(res.data) - 2} series; "
                  f"analysis {t_an:.2f} s); the time averages in /analysis/stats are unchanged")
            return 0
        if "analysis" in h5 and not args.overwrite:
            raise OutputError(f"{target}: /analysis already exists; pass --overwrite to replace it, "
                              "or --add to add only the measures it lacks")
        if args.lfdem:
            for k, v in (("format", "shearnet-analysis"), ("N", frames.n), ("box", frames.box),
                         ("source", frames.source)):
                if k not in h5.attrs:
                    h5.attrs[k] = v
        res.write(h5, overwrite=args.overwrite)
        stats.write(h5["analysis"])
        print_summary(res, stats, target, backend.name, t_read, t_an)
        if args.rigidity:
            rigidity_cli.finish(res, stats, h5)
    return 0


def _missing(target: Path, names: list[str], scope: str | None) -> tuple[list[str], str]:
    """The measures of ``names`` with a series ``target``'s /analysis lacks, and the group's scope
    (a different ``scope`` asked for is an error: one group holds one scope)."""
    if not target.exists():
        raise ConfigError(f"{target} does not exist: --add needs an /analysis group to add to")
    try:
        found = missing_measures(target, names)
    except OSError as exc:
        raise OutputError(f"{target}: cannot open ({exc})") from None
    if found is None:
        raise ConfigError(f"{target} has no /analysis group to add to: run shearnet analyze without --add")
    missing, theirs = found
    if scope is not None and scope != theirs:
        raise ConfigError(f"{target}:/analysis was computed with --scope {theirs}; --add keeps it "
                          f"(asked: --scope {scope}; use --overwrite to recompute at another scope)")
    return missing, theirs


def print_summary(res, stats, target, backend: str, t_read: float, t_an: float) -> None:
    from rich.console import Console
    from rich.table import Table

    mean, sem = stats.mean, stats.sem
    tab = Table(title=f"frictional contact network: {res.T} frames, N = {res.N} ({backend})",
                caption=f"time averages: {stats.window}")
    tab.add_column("measure")
    tab.add_column("time average", justify="right")
    tab.add_column("± s.e.", justify="right")
    tab.add_column("last frame", justify="right")
    rows = [("n (fraction with Z_i>0)", "n"), ("Z (mean degree)", "Z"), ("Z_net = Z/n", "Z_net"),
            ("f (LCC fraction)", "lcc_fraction"), ("f_net", "lcc_fraction_net"),
            ("Molloy–Reed s (paper)", "molloy_reed"), ("Molloy–Reed (standard)", "molloy_reed_standard"),
            ("max coreness", "max_coreness")]
    for label, key in rows:
        tab.add_row(label, f"{mean[key]:.4g}", f"{sem[key]:.2g}", f"{float(res.series(key)[-1]):.4g}")
    for k in range(res.kmax + 1):
        tab.add_row(f"f_{k} (coreness = {k})", f"{mean['f_k'][k]:.4g}", "", f"{res.f_k[-1, k]:.4g}")
    for k in range(1, res.kmax + 1):
        tab.add_row(f"{k}-core fraction", f"{mean['core_fraction'][k]:.4g}", "", f"{res.core_fraction[-1, k]:.4g}")
    perc = mean["percolating"]
    tab.add_row("percolating x / y / z", " / ".join(f"{p:.2f}" for p in perc), "",
                " / ".join(str(bool(p)) for p in res.percolating[-1]))
    if np.isfinite(res.core_stress).any():
        for k in range(res.kmax + 1):
            tab.add_row(f"σ̄^{k} (total, xz)", f"{mean['core_stress'][k]:.4g}", "", f"{res.core_stress[-1, k]:.4g}")
    con = Console()
    con.print(tab)
    con.print(f"read {t_read:.2f} s, analysis {t_an:.3f} s; results in {target}:/analysis")
