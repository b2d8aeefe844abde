"""Command line: ``shearnet run | lfdem | config | info | analyze | plugins`` (and the
subsystems' commands).

Every error a user can cause is printed as one message with exit status 2, no traceback.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import __version__
from .analysis import cli as analysis_cli
from .errors import ShearnetError
from .export import cli as export_cli
from .plots import cli as figures_cli
from .plots import cli_plot
from .sweep import cli as sweep_cli

#: subcommands implemented by their subsystem: module with add_parser(subparsers) and main(args)
SUBCOMMANDS = (("analyze", analysis_cli), ("sweep", sweep_cli), ("figures", figures_cli), ("plot", cli_plot),
               ("export", export_cli))


def _add_run(sub) -> None:
    p = sub.add_parser("run", help="run a simulation from a TOML configuration")
    p.add_argument("config", nargs="?", help="TOML configuration (omit with --resume)")
    p.add_argument("--out", help="output HDF5 file (default: runs/<config name>.h5 in the working directory)")
    p.add_argument("--phi", type=float)
    p.add_argument("--rate", help="shear rate: a number in the run's force unit, or with a suffix (0.1cl)")
    p.add_argument("--strain", type=float, help="end strain (on the run clock: cycles under oscillatory shear)")
    p.add_argument("--n", type=int, help="number of particles")
    p.add_argument("--seed", type=int)
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    p.add_argument("--resume", metavar="RUN.h5", help="continue the run stored in RUN.h5")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--threads", type=int, help="threads of the numba kernels (default: [run] threads, else every core "
                   "the process may use from N = 2000 on and one below); results do not depend on it")


def _add_lfdem(sub) -> None:
    p = sub.add_parser("lfdem", help="run an LF_DEM case from LF_DEM's own parameter and configuration files")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("-r", dest="rate", metavar="RATE", help="imposed shear rate with unit, e.g. 0.1cl")
    g.add_argument("-s", dest="stress", metavar="STRESS", help="imposed shear stress with unit, e.g. 5r")
    p.add_argument("configuration", help="LF_DEM configuration file (.dat or .bin)")
    p.add_argument("parameters", help="LF_DEM parameter file")
    p.add_argument("--out", required=True, help="output HDF5 file")
    p.add_argument("--overwrite", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--threads", type=int, help="threads of the numba kernels (default: every core the process may use "
                   "from N = 2000 on, one below)")


def _add_config(sub) -> None:
    p = sub.add_parser("config", help="the configuration reference (docs/config.md)")
    p.add_argument("--defaults", action="store_true", required=True,
                   help="print every key with its default, type, unit and accepted suffixes")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="shearnet", description="LF-DEM shear-thickening suspensions and their contact networks")
    parser.add_argument("--version", action="version", version=f"shearnet {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_run(sub)
    _add_lfdem(sub)
    _add_config(sub)
    sub.add_parser("plugins", help="list registered models and backends")
    p = sub.add_parser("info", help="what a run file holds; for a live run its progress and time to finish")
    p.add_argument("run", metavar="RUN.h5")
    p.add_argument("--json", action="store_true", help="print the summary as JSON (for scripts)")
    extra = {}
    for name, mod in SUBCOMMANDS:
        mod.add_parser(sub)
        extra[name] = mod
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            return cmd_run(args)
        if args.command == "lfdem":
            return cmd_lfdem(args)
        if args.command == "plugins":
            return cmd_plugins(args)
        if args.command == "info":
            return cmd_info(args)
        if args.command == "config":
            return cmd_config(args)
        if args.command in extra:
            return extra[args.command].main(args)
    except ShearnetError as exc:
        print(f"shearnet: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("shearnet: interrupted", file=sys.stderr)
        return 130
    parser.error(f"unknown command {args.command}")
    return 2


def _progress(target: float, quiet: bool):
    """A rich progress bar over strain (strain, steps/s, ETA); no-op when quiet. It appears
    at the first step, so nothing is drawn for a run that stops before (already complete, a
    configuration mismatch, bad input)."""
    if quiet:
        return None, None
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    prog = Progress(TextColumn("strain {task.completed:.3f}/{task.total:.3f}"), BarColumn(),
                    TextColumn("{task.fields[rate]:.0f} steps/s"), TimeRemainingColumn(), transient=False)
    task = prog.add_task("run", total=target, rate=0.0)
    state = {"t": time.perf_counter(), "steps": None}

    def update(sim) -> None:
        now = time.perf_counter()
        state["sim"] = sim
        if state["steps"] is None:  # the first step: from here on there is progress to show
            state.update(t=now, steps=sim.steps)
            prog.start()
            prog.update(task, completed=sim.state.strain)
        elif now - state["t"] > 0.5:
            rate = (sim.steps - state["steps"]) / (now - state["t"])
            state.update(t=now, steps=sim.steps)
            prog.update(task, completed=sim.state.strain, rate=rate)

    def stop() -> None:
        if state["steps"] is not None:  # a bar never started is not drawn (not even its newline)
            prog.update(task, completed=state["sim"].state.strain)  # where the run ended
            prog.stop()

    return stop, update


def _execute(cfg, out: Path, args, resume: bool = False, end_strain=None) -> int:
    from .analysis.run import UNCONVERGED_WARN_SHARE, run_summary, window_text
    from .runner import run_config, target_strain

    if args.threads is not None:
        cfg["run"]["threads"] = args.threads

    missing = next((p for p in reversed(Path(out).parents) if not p.exists()), None)
    target = target_strain(cfg, end_strain)  # on the run clock (cycles under oscillatory shear)
    stop, update = _progress(target, args.quiet)
    try:
        res = run_config(cfg, out, overwrite=getattr(args, "overwrite", False), resume=resume,
                         progress=update, end_strain=end_strain, make_dirs=True)
    finally:
        if stop is not None:
            stop()
    if res["complete"]:
        print(f"run already complete at strain {res['strain']:.4g}: nothing to do "
              f"(give --strain S beyond it to continue)\n  output: {Path(out).resolve()}")
        return 0
    summ = run_summary(out)
    status = "interrupted (checkpoint written; continue with --resume)" if res["interrupted"] else "finished"
    print(f"run {status}: strain {res['strain']:.4f}, {res['steps']} steps in {res['wall']:.1f} s "
          f"({res['steps'] / max(res['wall'], 1e-9):.0f} steps/s)")
    print(f"  relative viscosity <eta_r> = {summ['viscosity']:.4g} ± {summ['viscosity_err']:.2g}  "
          f"frictional contacts per particle <Z> = {summ['frictional_Z']:.3g} ± {summ['frictional_Z_err']:.2g}  "
          f"({window_text(summ['averaged_from'], summ['samples'])})")
    if "network" in summ:
        nw = summ["network"]
        print(f"  frictional network: <n> = {nw['n']:.3g}, <Z> = {nw['Z']:.3g}, largest cluster "
              f"{nw['lcc_fraction']:.3g} of N, max coreness {nw['max_coreness']}, <f_3> = {nw['f3']:.3g}  "
              f"({window_text(nw['averaged_from'], nw['frames'], 'frames')})")
        if "largest_rigid_fraction" in nw:
            print(f"  rigidity: largest rigid cluster {nw['largest_rigid_fraction']:.3g} of N, "
                  f"floppy modes {nw['floppy_per_particle']:.3g} per particle (same window)")
    if summ["unconverged_share"] > UNCONVERGED_WARN_SHARE:
        print(f"  warning: in {100 * summ['unconverged_share']:.0f} % of the averaged samples a step was not converged "
              "(sliding contacts chatter: /rheology/step_error > 1); the averages above depend on the step — "
              "rerun with [integrator] error_tol = 0.1 (docs/physics.md, \"Time-step convergence\")")
    created = f" (created the folder {missing})" if missing is not None and missing.exists() else ""
    print(f"  output: {Path(out).resolve()}{created}")
    return 130 if res["interrupted"] else 0


def cmd_run(args) -> int:
    from .config import apply_overrides, default_config, load_toml, merge
    from .errors import ConfigError

    overrides = dict(phi=args.phi, rate=args.rate, n=args.n, seed=args.seed)
    if args.resume:
        # continue in RUN.h5; a config file or options other than --strain must agree with
        # the stored configuration (checked by the runner before anything is written)
        from .io.hdf5 import open_run

        if args.out:
            raise ConfigError("--out cannot be used with --resume: the run continues in the file it resumes")
        if args.overwrite:
            raise ConfigError("--overwrite and --resume exclude each other")
        out = Path(args.resume)
        if args.config:
            cfg = load_toml(args.config)
        else:
            from .runner import check_output_path

            check_output_path(out, overwrite=False, resume=True)
            with open_run(out) as rd:
                stored = rd.config
            cfg = merge(default_config(), stored, source=str(out))
        cfg = apply_overrides(cfg, **overrides)
        return _execute(cfg, out, args, resume=True, end_strain=args.strain)
    if not args.config:
        raise ConfigError("give a configuration file (shearnet run CONFIG.toml) or --resume RUN.h5")
    cfg = apply_overrides(load_toml(args.config), strain=args.strain, **overrides)
    out = Path(args.out) if args.out else Path("runs") / (Path(args.config).stem + ".h5")
    return _execute(cfg, out, args)


def cmd_lfdem(args) -> int:
    from .io.lfdem.compat import lfdem_to_config
    from .runner import check_output_path

    out = Path(args.out)
    # the cheap output check first: a typo in the output name costs no file parsing
    check_output_path(out, overwrite=args.overwrite, resume=False, make_dirs=True)
    cfg = lfdem_to_config(args.parameters, args.configuration, rate=args.rate, stress=args.stress)
    return _execute(cfg, out, args)


def cmd_info(args) -> int:
    import json

    from .io.hdf5.info import duration, run_info

    info = run_info(args.run)
    if args.json:
        print(json.dumps(info, indent=1))
        return 0
    g = lambda v, fmt=".4g": "-" if v is None else format(v, fmt)  # noqa: E731
    c = info["contact"]
    params = ", ".join(f"{k} = {v}" for k, v in c.items() if k != "model")
    imposed = "rate" if info["control"] == "rate" else "stress"
    print(f"{info['path']}  (run-file format {info['format_version']}, shearnet {info['shearnet_version']})")
    print(f"  system     N = {info['N']}, phi = {info['phi']:.4g}, seed {info['seed']}")
    print(f"  flow       {info['protocol']}, {imposed} control, {imposed} {info['imposed']} "
          f"(force unit {info['force_unit']})")
    print(f"  contact    {c.get('model')}" + (f" ({params})" if params else "")
          + (f"; forces {', '.join(info['forces'])}" if info["forces"] else ""))
    print(f"  numerics   {info['integrator']}, solver {info['solver']}")
    print(f"  strain     {g(info['strain_reached'])} of {g(info['target_strain'])}; {info['samples']} samples, "
          f"{info['frames']} frames ({info['contacts']} contacts)")
    print(f"  checkpoint " + ("none" if info["checkpoint_strain"] is None else f"at strain {g(info['checkpoint_strain'])}"))
    w = info["writer"]
    state = {"finished": "finished, closed cleanly", "stopped": "stopped and closed cleanly (continue with --resume)",
             "not closed": "not closed cleanly (killed, or a failed write; continue with --resume)"}.get(
        info["state"], info["state"])
    if w is not None and info["state"].startswith("running"):
        state += f" (process {w['pid']} on {w['host']})"
    print(f"  state      {state}" + (f"; resumed {info['resume_count']} times" if info["resume_count"] else ""))
    for ch in info["resume_changes"]:
        changed = ", ".join(f"{k} {old!r} -> {new!r}" for k, (old, new) in ch["changed"].items())
        print(f"             resume {ch['resume']} at strain {g(ch['strain'])} changed {changed}")
    a = info["analysis"]
    print("  analysis   " + ("none" if a is None else
                             f"{a['frames']} frames, {len(a['datasets'])} measures"
                             + (", averages (stats)" if a["stats"] else "")))
    pr = info["progress"]
    if pr is not None:
        line = f"{100 * pr['fraction']:.1f} % done" if pr["fraction"] is not None else "no sample yet"
        if pr["strain_per_hour"]:
            line += f", {pr['strain_per_hour']:.3g} strain per hour, about {duration(pr['seconds_left'])} to finish"
        print(f"  progress   {line}")
    return 0


def cmd_config(args) -> int:
    from .config import reference

    sys.stdout.write(reference())
    return 0


def cmd_plugins(args) -> int:
    from rich.console import Console
    from rich.table import Table

    from .plugins import get_registry

    reg = get_registry()
    t = Table(title="shearnet plugins")
    for col in ("kind", "name", "class", "package", "version"):
        t.add_column(col)
    for e in reg.entries():
        t.add_row(e.kind, e.name, f"{getattr(e.obj, '__module__', '')}.{getattr(e.obj, '__qualname__', '')}",
                  e.source, e.version)
    Console(width=None if sys.stdout.isatty() else 200).print(t)  # no truncated names in pipes
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
