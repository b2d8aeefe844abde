"""``shearnet plot RUN.h5 [--out DIR]``: one figure sheet for one run (PNG and PDF)."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import run_subcommand
from .cli import parse_formats


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "plot", help="one figure sheet of a run: viscosity, Z, n, f_k, P(Z_i), flow history",
        description="eta_r, Z, n and f_k against strain, P(Z_i) over the averaging window, the flow history "
                    "(imposed and response), and Lissajous curves with G', G'' for oscillatory runs. Reads "
                    "finished, interrupted and running files.")
    p.add_argument("run", help="run file (HDF5)")
    p.add_argument("--out", help="folder for RUN.png / RUN.pdf (default: the run file's folder)")
    p.add_argument("--formats", default="png,pdf", help="comma-separated formats (default png,pdf)")
    p.add_argument("--dpi", type=int, default=100)
    p.add_argument("--discard-strain", type=float, help="transient left out of the averages and P(Z_i)")
    return p


def main(args) -> int:
    return run_subcommand("plot", _main, args)


def _main(args) -> int:
    from .run import plot_run

    fmts = parse_formats(args.formats)
    out = Path(args.out) if args.out else Path(args.run).resolve().parent
    _, files = plot_run(args.run, out, formats=fmts, dpi=args.dpi, discard=args.discard_strain)
    print("written: " + ", ".join(str(f) for f in files))
    return 0
