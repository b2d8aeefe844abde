"""Run orchestration shared by the CLI and the sweep: config → simulation → HDF5, with
checkpoints, clean stop on SIGINT/SIGTERM and resume (see ``docs/reliability.md``).

Order of :func:`run_config` — nothing is written until everything has been checked:

1. the output path (exists without ``overwrite``, missing directory, resume file absent);
2. for a resume: the run file (format version, a complete checkpoint, the configuration
   against the stored one, the end strain);
3. the simulation is built (every model is created and its parameters checked, the packing
   generated or the configuration file read) and, for a resume, the checkpoint restored;
4. the analysis backend is looked up;
5. only then the :class:`~shearnet.io.hdf5.RunWriter` opens (or creates) the file.

SIGINT and SIGTERM only set a flag while the simulation runs; the loop stops *between*
steps (never inside one), a checkpoint of that state is written and the file closed
cleanly; :func:`run_config` then reports ``interrupted`` (the CLI exits with 130).
"""
from __future__ import annotations

import math
import signal
import time
from pathlib import Path
from typing import Any, Callable

from .analysis.backends import get_backend
from .analysis.online import OnlineNetworkAnalysis
from .analysis.rigidity.frame import rigidity_options
from .config import build_simulation, with_model_defaults
from .errors import ConfigError, InstabilityError, OutputError
from .io.hdf5 import RunLock, open_run
from .io.hdf5.stored_config import resume_difference
from .analysis.cycles import cycle_moduli
from .engine.protocols import run_length, sample_interval
from .schema import FlowParams, RunParams, duration_seconds

#: config keys a resumed run must share with the stored one (the end strain may change).
RESUME_MUST_MATCH = ["system", "flow", "hydro", "contact", "forces", "integrator", "solver", "boundary",
                     "run.sample_interval", "run.frame_interval", "run.sample_phase", "run.frame_phase",
                     "run.checkpoint_interval", "run.samples_per_cycle", "run.max_overlap", "output.frames",
                     "output.particle_stress"]
#: keys of RESUME_MUST_MATCH that a resume may change: the stiffnesses and step controls that
#: cure an instability, and the output clocks. The change is recorded in the file
#: (``resume_changes``); the run stays valid but is no longer bit-identical to one run
#: without the change (the output instants cap the time steps).
RESUME_MAY_CHANGE = ["contact.kn", "contact.kt", "run.max_overlap", "integrator.disp_max", "integrator.error_tol",
                     "run.sample_interval", "run.frame_interval", "run.sample_phase", "run.frame_phase",
                     "run.checkpoint_interval"]

#: the signals that stop a run cleanly (checkpoint, close, exit status 130)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _Stop(Exception):
    pass


def check_resume_config(stored: dict[str, Any], cfg: dict[str, Any], path: Path) -> None:
    """Raise :class:`OutputError` naming the first key of ``RESUME_MUST_MATCH`` that differs
    (other than the ``RESUME_MAY_CHANGE`` keys)."""
    # both in the stored (JSON) form, a model parameter one side leaves at its default equal to
    # the other side's default spelled out
    diff, _ = resume_difference(with_model_defaults(stored), with_model_defaults(cfg), RESUME_MUST_MATCH,
                                RESUME_MAY_CHANGE, "<absent>")
    if diff is not None:
        where, old_v, new_v = diff
        raise OutputError(
            f"cannot resume {path}: its configuration differs in {where!r} (file: {old_v!r}, now: "
            f"{new_v!r}); resume with the same configuration (omit the config file and options other "
            "than --strain) or start a new run"
        )


def check_output_path(out: Path, *, overwrite: bool, resume: bool, make_dirs: bool = False) -> None:
    """The checks on the output path that need no simulation (done first).

    A file that another process is writing is refused here already (lock file, see
    :class:`~shearnet.io.hdf5.RunLock`), before anything is built."""
    if overwrite and resume:
        raise OutputError("--overwrite and --resume exclude each other")
    if resume:
        if not out.exists():
            raise OutputError(f"cannot resume: {out} does not exist")
        if out.is_dir():
            raise OutputError(f"cannot resume: {out} is a directory, not a run file")
        _check_not_locked(out)
        return
    if out.exists() and out.is_dir():
        raise OutputError(f"output path {out} is a directory; give a file name (e.g. {out / 'run.h5'})")
    if out.exists() and not overwrite:
        raise OutputError(f"output file {out} already exists; pass --overwrite to replace it "
                          "(or --resume to continue the run in it)")
    if out.exists():
        _check_not_locked(out)
    parent = out.parent
    while not parent.exists() and make_dirs and parent != parent.parent:
        parent = parent.parent
    if not parent.exists():
        raise OutputError(f"output directory {out.parent} does not exist")
    if not parent.is_dir():
        raise OutputError(f"cannot create the output directory {out.parent}: {parent} is not a directory")


def _check_not_locked(out: Path) -> None:
    """Refuse a run file held by a live writer (the lock is taken and released at once;
    a stale lock of a dead process is removed, as the writer would)."""
    lock = RunLock(out)
    lock.acquire(out)
    lock.release()


def target_strain(cfg: dict[str, Any], end_strain: float | None = None) -> float:
    """The end of the run on the protocol's clock (cycles under oscillatory shear)."""
    t = run_length(FlowParams(**cfg["flow"]), RunParams(**cfg["run"])) if end_strain is None else end_strain
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t <= 0:
        raise ConfigError(f"the end strain must be a positive finite number, got {t!r}")
    return float(t)


class PreparedRun:
    """A checked, built simulation with its writer open (see :func:`prepare_run`)."""

    def __init__(self, cfg, out, sim, output, target, resume, analysis_frames):
        self.cfg, self.out, self.sim, self.output = cfg, out, sim, output
        self.target, self.resume, self.analysis_frames = target, resume, analysis_frames


def prepare_run(cfg: dict[str, Any], out: str | Path, *, overwrite: bool = False, resume: bool = False,
                end_strain: float | None = None, registry=None, before_writer: Callable | None = None,
                make_dirs: bool = False):
    """Steps 1–5 of the module docstring; returns a :class:`PreparedRun` or, for a resume of
    a run that is already complete at the requested strain, ``None`` (nothing to do)."""
    from .io.output import HDF5Output

    out = Path(out)
    check_output_path(out, overwrite=overwrite, resume=resume, make_dirs=make_dirs)
    target = target_strain(cfg, end_strain)
    checkpoint = None
    initial = None
    if resume:
        with open_run(out) as rd:
            check_resume_config(rd.config, cfg, out)
            checkpoint = rd.checkpoint()
            closed = not rd.interrupted
        if checkpoint is None:
            raise OutputError(f"cannot resume {out}: it holds no complete checkpoint (the run was stopped "
                              "before its first checkpoint); start it again with --overwrite")
        a = checkpoint.arrays
        for name in ("positions", "radius", "box"):
            if name not in a:
                raise OutputError(f"cannot resume {out}: its checkpoint has no {name!r} array "
                                  "(not written by this version of shearnet)")
        if target <= checkpoint.strain + 1e-10 and closed:
            return None
        initial = (a["positions"], a["radius"], a["box"], float(checkpoint.scalars.get("offset", 0.0)))
    sim = build_simulation(cfg, registry=registry, initial=initial)
    if checkpoint is not None:
        sim.restore_state(checkpoint.arrays, checkpoint.scalars)
    if cfg["analysis"]["network"]:
        get_backend(cfg["analysis"]["backend"])
    elif cfg["analysis"]["rigidity"]:
        raise ConfigError("[analysis] rigidity = true needs network = true (the rigidity measures are part of "
                          "the on-the-fly network analysis)")
    analysis_frames = checkpoint.n_frames if checkpoint is not None else 0
    if before_writer is not None:
        before_writer()
    if make_dirs and not out.parent.exists():
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the output directory {out.parent}: {exc.strerror}") from None
    output = HDF5Output(str(out), sim, cfg, overwrite=overwrite, resume=resume,
                        frames=cfg["output"]["frames"], particle_stress=cfg["output"]["particle_stress"],
                        compression=cfg["output"]["compression"] or None,
                        flush_interval=cfg["output"]["flush_interval"],
                        must_match=RESUME_MUST_MATCH if resume else None,
                        may_change=RESUME_MAY_CHANGE if resume else ())
    output.writer.begin_segment(target)
    return PreparedRun(cfg, out, sim, output, target, resume, analysis_frames)


def run_config(cfg: dict[str, Any], out: str | Path, *, overwrite: bool = False, resume: bool = False,
               progress: Callable | None = None, end_strain: float | None = None,
               registry=None, make_dirs: bool = False) -> dict[str, Any]:
    """Run (or continue) the simulation described by ``cfg`` into ``out``; return a summary.

    The summary has ``interrupted`` (stopped by SIGINT/SIGTERM after a checkpoint) and
    ``complete`` (a resume found the run already at the requested strain: nothing done).
    """
    stop: dict[str, Any] = {"sig": None}
    building = {"on": True}

    def handler(signum, frame):
        stop["sig"] = signum
        if building["on"]:  # nothing written yet: leave at once
            raise KeyboardInterrupt

    old = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        prep = prepare_run(cfg, out, overwrite=overwrite, resume=resume, end_strain=end_strain,
                           registry=registry, before_writer=lambda: building.update(on=False),
                           make_dirs=make_dirs)
        if prep is None:
            return {"path": str(out), "strain": target_strain(cfg, end_strain), "steps": 0, "wall": 0.0,
                    "interrupted": False, "complete": True, "timers": {}}
        return _execute(prep, stop, progress)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _execute(prep: PreparedRun, stop: dict[str, Any], progress: Callable | None) -> dict[str, Any]:
    sim, output, cfg = prep.sim, prep.output, prep.cfg
    runc = cfg["run"]
    wall_period = duration_seconds(runc.get("checkpoint_wall", 0), "[run] checkpoint_wall")
    last_cp = {"steps": sim.steps, "wall": time.monotonic()}  # the file opened with a checkpoint

    def checkpoint(s) -> None:
        output.checkpoint(s)
        last_cp.update(steps=s.steps, wall=time.monotonic())

    def step_done(s) -> None:
        if progress is not None:
            progress(s)
        if stop["sig"] is not None:
            raise _Stop
        # the wall-clock cadence: between steps, like the checkpoint of a stop signal
        if wall_period and time.monotonic() - last_cp["wall"] >= wall_period:
            checkpoint(s)

    steps0 = sim.steps
    t0 = time.perf_counter()
    try:
        sampling = sample_interval(FlowParams(**cfg["flow"]), RunParams(**runc))
        output.attach(sampling, runc["frame_interval"], runc["sample_phase"], runc["frame_phase"])
        sim.add_checkpoint(checkpoint, runc["checkpoint_interval"])
        analysis = _attach_analysis(sim, cfg, output.writer._h5 if prep.resume else None, prep.analysis_frames)
        try:
            sim.run(until=prep.target, progress=step_done)
        except _Stop:
            pass
        except InstabilityError as exc:
            # keep the last good state (the latest sample instant) as the checkpoint
            if sim.last_good is not None:
                arrays, scalars = sim.last_good
                output.writer.write_checkpoint(scalars["strain"], arrays, scalars)
                raise InstabilityError(f"{exc}; the state at strain {scalars['strain']:.4g} was saved as the "
                                       f"checkpoint of {prep.out}") from None
            raise
        wall = time.perf_counter() - t0
        if last_cp["steps"] != sim.steps:
            checkpoint(sim)
        # a signal that arrives after the last step does not interrupt a finished run
        reached = sim.state.strain >= prep.target - 1e-10
        if reached and analysis is not None:
            analysis.finalize(output.writer)
        if reached and sim.protocol.cyclic:
            _write_oscillatory(output.writer, cfg)
    finally:
        output.close()
    return {"path": str(prep.out), "strain": sim.state.strain, "steps": sim.steps - steps0, "wall": wall,
            "interrupted": not reached, "complete": False, "timers": dict(sim.timers)}


def _write_oscillatory(writer, cfg) -> None:
    """``/oscillatory`` (G′, G″ and harmonics per cycle) from every ``/rheology`` sample of the
    run, a resumed one's included (docs/protocols.md)."""
    writer.flush()
    rh = {k: writer.file["rheology"][k][: writer.n_rheology] for k in ("strain", "stress", "shear_strain")}
    writer.write_results("oscillatory", cycle_moduli(rh, cfg["flow"], cfg["run"]["samples_per_cycle"]))


def _attach_analysis(sim, cfg, h5=None, n_frames: int = 0):
    """On-the-fly network analysis. A resumed run first re-reads the ``n_frames`` frames
    stored before its checkpoint from ``h5`` (the writer's open file), so ``/analysis``,
    written once at the end, covers every frame of the run."""
    if not cfg["analysis"]["network"]:
        return None
    a = OnlineNetworkAnalysis(backend=cfg["analysis"]["backend"], rigidity=rigidity_options(cfg["analysis"]))
    if h5 is not None and n_frames:
        a.replay(h5, n_frames, sim.state.radius, sim.state.box)
    sim.add_analyzer(a, cfg["run"]["frame_interval"], cfg["run"]["frame_phase"])
    return a
