"""``shearnet figures SWEEP_DIR --out FIGDIR``: the paper's figures from a sweep (PNG and PDF)."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import ConfigError, run_subcommand


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "figures", help="draw the paper's figures from a sweep folder",
        description="Figures 1-19 of the k-core paper (Figs. 10-11 as 3-D snapshots coloured by coreness) "
                    "from the points of a sweep folder, and FIGDIR/captions.md (every figure, or why it was "
                    "skipped, with N, phi, seeds and the averaging window); finished points and the flushed "
                    "data of running ones (labelled as partial).")
    p.add_argument("sweep_dir", nargs="?", help="output folder of `shearnet sweep` (with index.json)")
    p.add_argument("--from-csv", metavar="POINTS.csv",
                   help="instead of a sweep folder: the per-point averages of an earlier --csv (e.g. "
                        "study/reduced_points.csv); draws the figures of averages only (fig02, 06, 07, 08, 12)")
    p.add_argument("--out", required=True, help="folder for the figures")
    p.add_argument("--formats", default="png,pdf", help="comma-separated formats (default png,pdf)")
    p.add_argument("--dpi", type=int, default=100)
    p.add_argument("--discard-strain", type=float, help="transient (default: the sweep's discard_strain)")
    p.add_argument("--only", nargs="*", help="figure names or prefixes (e.g. fig02 fig16)")
    p.add_argument("--csv", help="also write the per-point averages to this CSV file")
    p.add_argument("--min-frames", type=int, default=20, help="points with fewer frames after the transient are left out")
    p.add_argument("--part", help="only the points of this labelled part of the sweep ([[sweep.part]]); "
                                  "without it a sweep of several parts draws each into OUT/LABEL/")
    return p


def main(args) -> int:
    return run_subcommand("figures", _main, args)


def parse_formats(text: str) -> tuple[str, ...]:
    """``--formats png,pdf`` → ``("png", "pdf")``; one clear error for anything else."""
    fmts = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    bad = [f for f in fmts if f not in ("png", "pdf", "svg")]
    if bad or not fmts:
        raise ConfigError(f"--formats: unsupported {bad or text!r} (png, pdf, svg)")
    return fmts


def _main(args) -> int:
    from .data import load_points_csv, load_sweep_dir, write_points_csv
    from .figures import make_figures

    fmts = parse_formats(args.formats)
    if (args.sweep_dir is None) == (args.from_csv is None):
        raise ConfigError("give a sweep folder (shearnet figures SWEEP_DIR) or --from-csv POINTS.csv, not both")
    if args.from_csv:
        if args.csv or args.discard_strain is not None or args.part:
            raise ConfigError("--csv, --discard-strain and --part need the sweep folder; a points CSV is already averaged")
        jobs = [(load_points_csv(args.from_csv), Path(args.out), args.csv)]
    else:
        parts = [args.part] if args.part else sweep_parts(args.sweep_dir)
        if len(parts) > 1:  # parts are different scenes (stiffness, bound, ...): never one curve
            print(f"{args.sweep_dir}: {len(parts)} parts ({', '.join(parts)}): the figures of each in "
                  f"{Path(args.out) / '<part>'} (--part LABEL for one)")
        jobs = []
        for part in parts:
            try:
                sd = load_sweep_dir(args.sweep_dir, discard=args.discard_strain, min_frames=args.min_frames,
                                    part=part or None)
            except ConfigError as exc:
                if len(parts) == 1:
                    raise
                print(f"{part}: skipped: {exc}")
                continue
            out = Path(args.out) / part if len(parts) > 1 else Path(args.out)
            csv = (Path(args.csv).with_name(f"{Path(args.csv).stem}_{part}{Path(args.csv).suffix}")
                   if args.csv and len(parts) > 1 else args.csv)
            jobs.append((sd, out, csv))
    for sd, out, csv in jobs:
        print(f"{sd.name}: {len(sd.points)} points with data ({sd.n_done} of {sd.n_planned} finished)"
              + (f" - {sd.note()}" if sd.partial else ""))
        if csv:
            print(f"per-point averages: {write_points_csv(sd, csv)}")
        done = make_figures(sd, out, formats=fmts, only=args.only, dpi=args.dpi)
        for name, res in done.items():
            print(f"  {name}: " + (", ".join(str(f) for f in res) if isinstance(res, list) else res))
    if not jobs:
        raise ConfigError(f"{args.sweep_dir}: no part has data yet")
    return 0


def sweep_parts(sweep_dir) -> list[str]:
    """The part labels of a sweep folder's index, sorted (``[""]`` for a sweep without parts)."""
    from ..sweep.driver import read_index

    return sorted({r.get("label", "") for r in read_index(Path(sweep_dir))["points"]}) or [""]
