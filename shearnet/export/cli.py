"""``shearnet export RUN.h5 --format gsd|xyz --out FILE [--frames a:b]``."""
from __future__ import annotations

import argparse

from ..errors import run_subcommand


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "export", help="write frames for particle viewers (GSD for OVITO / HOOMD-blue, extended XYZ)",
        description="Positions, diameters, the sheared box (tilt xz from the Lees-Edwards offset), per-particle "
                    "coreness, degree and stresslets, and (GSD) the contacts as bonds typed by their state. "
                    "Layout: docs/format.md, 'Export for viewers'.")
    p.add_argument("run", help="run file (HDF5)")
    p.add_argument("--format", choices=("gsd", "xyz"), help="default: from the suffix of --out")
    p.add_argument("--out", required=True, help="output file (replaced if it exists)")
    p.add_argument("--frames", help="frames a:b (Python slice of the frame index: 10:20, -1:, 0::10) or one index")
    return p


def main(args) -> int:
    return run_subcommand("export", _main, args)


def _main(args) -> int:
    from . import export_run

    out, n = export_run(args.run, args.out, args.format, args.frames)
    print(f"{n} frame{'s' if n != 1 else ''} of {args.run} written to {out}")
    return 0
