"""Run time against error (issue 6): Euler and predictor–corrector, adaptive (``disp_max``)
and fixed steps, and the error-controlled ``adaptive_heun`` plugin (``tol``, if installed),
against a converged reference (predictor–corrector, disp_max = 3e-5).

Scene: N = 100, φ = 0.56, critical load μ = 1, δ = 1e-3, kn = 5·10⁴ h, γ̇ = 0.1 cl, all runs
from one start: a seeded packing sheared to γ = 0.5 with the defaults (checkpoint in
benchmarks/data, created once if missing), i.e. a state with a frictional contact network.

(a) short trajectory: positions (RMS minimum-image distance to the reference, in units of a)
    and the bulk stress (relative error of η_r and of the stress tensor) after strain 0.05;
(b) time-averaged η_r over strain 0.5 → 0.5 + LONG with its block-average standard error
    (10 blocks), for a subset of settings; the reference is the smallest step of the subset;
(c) in both, the predictor–corrector with its stability control (``error_tol = 0.1``).
The cost axis is CPU seconds of the run (robust to other jobs on the machine), wall also kept.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

import _scenes as S
from shearnet.analysis.run import block_sem

N, START = 100, 0.5
SHORT = 0.05
LONG = 0.2 if S.QUICK else 0.5
REF_DISP = 3e-5


def start_path():
    return S.DATA / f"accuracy_N{N}_start.npz"


#: the predictor–corrector with its stability control (docs/physics.md "Time-step convergence")
CONTROL = "pc_control"
CONTROL_TOL = 0.1


def _cfg(method: str, disp_max: float = 1e-3, dt: float | None = None):
    if method == "adaptive_heun":
        integ = {"method": method, "tol": disp_max}
    elif method == CONTROL:
        integ = {"method": "predictor_corrector", "disp_max": disp_max, "error_tol": CONTROL_TOL}
    else:
        integ = {"method": method, "disp_max": disp_max}
    if dt is not None:
        integ.update(fixed_dt=True, dt=dt)
    return S.packing_config(N, 0.56, rate=0.1, seed=1, integrator=integ)


def _sim(method: str, disp_max: float = 1e-3, dt: float | None = None):
    p = start_path()
    if not p.exists():
        sim0 = S.build_simulation(_cfg("predictor_corrector"))
        sim0.run(START)
        S.save_checkpoint(sim0, p, strain=START, rate="0.1cl", n=N)
    sim = S.build_simulation(_cfg(method, disp_max, dt))
    S.load_checkpoint(sim, p)
    return sim


def _run_short(method, disp_max=1e-3, dt=None):
    sim = _sim(method, disp_max, dt)
    s0 = sim.steps
    t0, c0 = time.perf_counter(), time.process_time()
    sim.run(until=START + SHORT)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    smp = sim.sample(per_particle=False)
    return {"pos": sim.state.pos.copy(), "box": sim.state.box.copy(), "offset": sim.state.offset,
            "stress": smp.stress["total"].copy(), "viscosity": smp.derived["viscosity"], "wall": wall,
            "cpu": cpu, "steps": sim.steps, "start_steps": s0, "max_overlap": sim.max_overlap_fraction()}


def _pos_error(a, b):
    d = a["pos"] - b["pos"]
    box = a["box"]
    nz = np.round(d[:, 2] / box[2])
    d[:, 0] -= nz * a["offset"]
    d[:, 2] -= nz * box[2]
    for k in (0, 1):
        d[:, k] -= box[k] * np.round(d[:, k] / box[k])
    return float(np.sqrt((d**2).sum(1).mean()))


@pytest.fixture(scope="module")
def reference():
    # its own accuracy: the PC disp_max = 1e-4 row (3.3× the reference step; error ∝ dt²)
    return _run_short("predictor_corrector", REF_DISP)


SETTINGS = ([("euler", 1e-3, None), ("euler", 1e-4, None), ("predictor_corrector", 1e-3, None),
             ("predictor_corrector", 1e-4, None)] if S.QUICK else
            [("euler", d, None) for d in (3e-3, 1e-3, 3e-4, 1e-4)]
            + [("predictor_corrector", d, None) for d in (1e-2, 3e-3, 1.5e-3, 1e-3, 3e-4, 1e-4)]
            + [(m, 1e-3, dt) for m in ("euler", "predictor_corrector") for dt in (1e-4, 3e-5)]
            + [("adaptive_heun", tol, None) for tol in (1e-3, 1e-4, 1e-5)]
            + [(CONTROL, d, None) for d in (3e-3, 1e-3)])


def _id(s):
    m, d, dt = s
    if m == "adaptive_heun":
        return f"adaptive-tol{d:g}"
    if m == CONTROL:
        return f"pc-control-disp{d:g}"
    return f"{'pc' if m.startswith('pred') else 'euler'}-" + (f"dt{dt:g}" if dt else f"disp{d:g}")


def _have(method):
    from shearnet.plugins import get_registry

    try:
        get_registry().create("integrator", method, {})
        return True
    except Exception:  # noqa: BLE001 - plugin not installed
        return False


@pytest.mark.parametrize("setting", SETTINGS, ids=[_id(s) for s in SETTINGS])
def test_short_trajectory_error(benchmark, reference, setting):
    method, disp, dt = setting
    if method != CONTROL and not _have(method):
        pytest.skip(f"integrator {method!r} not installed (plugins/shearnet-adaptive)")
    res: dict = {}

    def run():
        try:
            res.update(_run_short(method, disp, dt))
        except S.ShearnetError as exc:  # a step too large for the contacts: recorded, not hidden
            res.update(error=str(exc))

    benchmark.pedantic(run, rounds=1, iterations=1)
    info = {"method": method, "disp_max": disp, "fixed_dt": dt, "default": method == "predictor_corrector"
            and disp == 1e-3 and dt is None, "reference_disp_max": REF_DISP, "reference_cpu": reference["cpu"],
            "reference_steps": reference["steps"], "start_steps": reference["start_steps"], "n": N,
            "window": [START, START + SHORT]}
    if "error" in res:
        info["unstable"] = res["error"]
    else:
        info.update(cpu=res["cpu"], wall=res["wall"], steps=res["steps"], max_overlap=res["max_overlap"],
                    pos_error=_pos_error(res, reference),
                    viscosity_error=abs(res["viscosity"] / reference["viscosity"] - 1),
                    stress_error=float(np.linalg.norm(res["stress"] - reference["stress"])
                                       / np.linalg.norm(reference["stress"])))
    benchmark.extra_info.update(info)


LONG_SETTINGS = ([("euler", 1e-3), ("predictor_corrector", 1e-3)] if S.QUICK else
                 [("euler", 3e-3), ("euler", 1e-3),
                  ("predictor_corrector", 1e-2), ("predictor_corrector", 3e-3), ("predictor_corrector", 1e-3),
                  ("predictor_corrector", 3e-4), (CONTROL, 1e-3)])


@pytest.mark.parametrize("setting", LONG_SETTINGS, ids=[_id((m, d, None)) for m, d in LONG_SETTINGS])
def test_mean_viscosity(benchmark, setting):
    method, disp = setting
    res: dict = {}

    def run():
        sim = _sim(method, disp)
        res["start_steps"] = sim.steps
        rec = S.ViscosityRecorder()
        sim.add_writer(rec, 0.01)
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            sim.run(until=START + LONG)
        except S.ShearnetError as exc:
            res["unstable"] = str(exc)
        res.update(wall=time.perf_counter() - t0, cpu=time.process_time() - c0, steps=sim.steps)
        eta = np.array([v for _, v in rec.rows[1:]])  # drop the sample at the start instant
        res.update(samples=len(eta), mean_viscosity=float(eta.mean()) if len(eta) else math.nan,
                   viscosity_block_error=block_sem(eta), window=[START, START + LONG])

    benchmark.pedantic(run, rounds=1, iterations=1)
    benchmark.extra_info.update(method=method, disp_max=disp, n=N, **res,
                                default=method == "predictor_corrector" and disp == 1e-3)
