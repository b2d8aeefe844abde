"""The ``--rigidity`` part of ``shearnet analyze`` (docs/rigidity.md).

    shearnet analyze RUN.h5 --rigidity [--rigidity-states all|frictional] [--rolling]
    shearnet analyze --lfdem PAR INT --out OUT.h5 --rigidity

The rigidity measures (:data:`shearnet.analysis.measures.RIGIDITY_MEASURES`) join the network
analysis' measures, so their series go into ``/analysis`` with the others (and into
``/analysis/stats``); the membership lifetimes of the largest rigid cluster, the LCC and the
3-core go to ``/analysis/lifetimes``; a summary table is printed.
"""
from __future__ import annotations

import argparse

import numpy as np

from ..results import NetworkResult
from .frame import CONTACT_SETS, RigidityOptions
from .lifetimes import Lifetimes
from .run import run_lifetimes, write_lifetimes



def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rigidity", action="store_true",
                   help="also the rigidity analysis: floppy modes, rigid clusters, constraint cores, lifetimes")
    p.add_argument("--rigidity-states", default="all", choices=tuple(CONTACT_SETS),
                   help="contacts that constrain: every contact (default) or the frictional ones (states 2, 3)")
    p.add_argument("--rolling", action="store_true", help="rolling constraints on sticking contacts (3D)")


def options(args) -> RigidityOptions | None:
    """The rigidity options of the command line, ``None`` without ``--rigidity``."""
    if not args.rigidity:
        return None
    return RigidityOptions(states=CONTACT_SETS[args.rigidity_states], rolling=args.rolling)


def finish(res: NetworkResult, stats, h5) -> dict[str, Lifetimes]:
    """After ``res`` (with the rigidity measures) and its ``stats`` are written to the open file
    ``h5``: the lifetimes into ``/analysis/lifetimes`` and the summary table."""
    lt = run_lifetimes(res)
    if lt:
        write_lifetimes(h5, lt, overwrite=True)  # /analysis was just rewritten
    print_summary(res, stats, lt)
    return lt


def print_summary(res: NetworkResult, stats, lt) -> None:
    """Time averages (the averaging rule of ``stats``, :class:`~shearnet.analysis.RunStatistics`)
    ± block standard errors and the last frame of the rigidity series."""
    from rich.console import Console
    from rich.table import Table

    N, m = res.N, res.meta
    tab = Table(title=f"rigidity ({int(m['rigidity_dim'])}D, contacts {tuple(int(s) for s in m['rigidity_states'])}): "
                      f"{res.T} frames, N = {N}", caption=f"time averages: {stats.window}")
    tab.add_column("measure")
    tab.add_column("time average", justify="right")
    tab.add_column("± s.e.", justify="right")
    tab.add_column("last frame", justify="right")
    mean, sem = stats.mean, stats.sem
    for label, key, scale in (("floppy modes / N", "floppy_modes", 1 / N), ("redundant / N", "redundant", 1 / N),
                              ("largest rigid cluster / N", "largest_rigid_fraction", 1.0),
                              ("rigid clusters", "n_rigid_clusters", 1.0),
                              ("max constraint coreness", "max_constraint_coreness", 1.0)):
        if key in mean:
            tab.add_row(label, f"{mean[key] * scale:.4g}", f"{sem[key] * scale:.2g}",
                        f"{float(res.series(key)[-1]) * scale:.4g}")
    if "rigid_percolating" in res.data:
        tab.add_row("rigid percolating x / y / z", " / ".join(f"{p:.2f}" for p in mean["rigid_percolating"]), "",
                    " / ".join(str(bool(p)) for p in res.rigid_percolating[-1]))
    if "rank_margin" in res.data:
        tab.add_row("rank margin (min over frames)", f"{np.min(res.rank_margin):.2g}", "", f"{res.rank_margin[-1]:.2g}")
    for key, l in (lt or {}).items():
        tab.add_row(f"mean lifetime ({key}, strain)", f"{l.mean_lifetime:.4g}", "", "")
    con = Console()
    con.print(tab)
    con.print("rigidity series in /analysis" + (", lifetimes in /analysis/lifetimes" if lt else ""))
