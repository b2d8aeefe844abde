"""The ``--rigidity`` part of ``shearnet analyze`` (docs/rigidity.md).

    shearnet analyze RUN.h5 --rigidity [--rigidity-states all|frictional] [--rolling]
    shearnet analyze --lfdem PAR INT --out OUT.h5 --rigidity

Writes ``/analysis/rigidity``, ``/analysis/constraint_coreness`` and ``/analysis/lifetimes``
after the network analysis (whose LCC-scope coreness gives the LCC and 3-core lifetimes) and
prints a summary table.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from .frame import ALL_CONTACTS, FRICTIONAL_ONLY
from .run import RigidityAnalysis

STATES = {"all": ALL_CONTACTS, "frictional": FRICTIONAL_ONLY}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rigidity", action="store_true",
                   help="also the rigidity analysis: floppy modes, rigid clusters, constraint cores, lifetimes")
    p.add_argument("--rigidity-states", default="all", choices=tuple(STATES),
                   help="contacts that constrain: every contact (default) or the frictional ones (states 2, 3)")
    p.add_argument("--rolling", action="store_true", help="rolling constraints on sticking contacts (3D)")


def run(args, frames, h5, coreness: np.ndarray | None) -> RigidityAnalysis:
    """Analyse ``frames``, write into the open file ``h5`` and print the summary."""
    t0 = time.perf_counter()
    ra = RigidityAnalysis(states=STATES[args.rigidity_states], rolling=args.rolling).compute(frames)
    lt = ra.lifetimes(coreness) if len(frames) >= 2 else None
    ra.write(h5, overwrite=True, lifetimes=lt)  # the caller has already checked --overwrite
    print_summary(ra, lt, time.perf_counter() - t0)
    return ra


def print_summary(ra: RigidityAnalysis, lt, seconds: float) -> None:
    from rich.console import Console
    from rich.table import Table

    res, N = ra.result, ra.N
    tab = Table(title=f"rigidity ({'2D' if ra.dimension == 2 else '3D'}, contacts {tuple(ra.states)}): "
                      f"{len(res['strain'])} frames, N = {N}")
    tab.add_column("measure")
    tab.add_column("mean", justify="right")
    tab.add_column("last frame", justify="right")
    for label, key, scale in (("floppy modes / N", "floppy_modes", 1 / N), ("redundant / N", "redundant", 1 / N),
                              ("largest rigid cluster / N", "largest_rigid_fraction", 1.0),
                              ("rigid clusters", "n_rigid_clusters", 1.0)):
        v = res[key] * scale
        tab.add_row(label, f"{np.mean(v):.4g}", f"{v[-1]:.4g}")
    perc = res["rigid_percolating"]
    tab.add_row("rigid percolating x / y / z", " / ".join(f"{p:.2f}" for p in perc.mean(0)),
                " / ".join(str(bool(p)) for p in perc[-1]))
    tab.add_row("max constraint coreness", f"{res['constraint_coreness'].max(axis=1).mean():.4g}",
                f"{res['constraint_coreness'][-1].max()}")
    tab.add_row("rank margin (min)", f"{np.min(res['rank_margin']):.2g}", f"{res['rank_margin'][-1]:.2g}")
    for key, l in (lt or {}).items():
        tab.add_row(f"mean lifetime ({key}, strain)", f"{l.mean_lifetime:.4g}", "")
    con = Console()
    con.print(tab)
    con.print(f"rigidity analysis {seconds:.2f} s; results in /analysis/rigidity, /analysis/constraint_coreness"
              + (", /analysis/lifetimes" if lt else ""))
