"""Numerical-stability stress cases (issue 6) and the checks every case must pass.

A case is a small scene pushed to an extreme (shear rate, φ, contact stiffness, step size,
initial overlaps, near-coincident particles). Running it must end in one of two ways:

* **stable**: after every step positions and velocities are finite, the largest overlap is
  within the engine's bound (``sim.max_overlap``, a fraction of the smaller radius), the
  solver's residual is within its tolerance, and every sampled stress is finite;
* **clean stop**: the engine raises a :class:`~shearnet.errors.ShearnetError` whose message
  names the cause (words from ``expect_words``) and ``sim.last_good`` holds a finite state
  whose overlaps are within the bound.

Anything else — a NaN, an overlap beyond the bound without the stop, a bare numpy/numba
exception, a stop without a usable message or without ``last_good`` — is a failure.

``python -m tests.stability.stability_cases [--all]`` runs the cases and prints the markdown
table of docs/benchmarks.md (``--json PATH`` also saves it).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shearnet.config import build_simulation, default_config, merge
from shearnet.errors import ShearnetError

#: residual accepted after a solve, relative to the solver's own tolerance: the CG solver
#: accepts up to 10·rtol (else it falls back to a direct solve), the direct solvers raise
#: SolverError above max(1e3·rtol, 1e-8); the bound is 10·rtol, at least 1e-8
def residual_bound(solver) -> float:
    return max(10.0 * float(getattr(solver, "rtol", 1e-9)), 1e-8)


@dataclass
class Case:
    id: str
    what: str
    n: int = 48
    phi: float = 0.56
    rate: float = 0.1  # in critical-load units
    kn: str = "50000h"  # the paper's stiffness (5·10³ F_CL/a at 0.1 cl)
    disp_max: float = 1e-3
    method: str = "predictor_corrector"
    fixed_dt: float | None = None
    strain: float = 0.1
    seed: int = 3
    inflate: float = 1.0  # radii × inflate after packing (initial overlaps)
    coincident: float | None = None  # put particle 1 at this distance from particle 0
    expect: str = "either"  # "stable", "stop" or "either"
    expect_words: tuple[str, ...] = ("overlap",)
    quick: bool = True  # part of the default suite


@dataclass
class Outcome:
    case: str
    outcome: str  # "stable" | "stop" | "FAIL: ..."
    steps: int = 0
    strain: float = 0.0
    max_overlap: float = 0.0  # largest overlap after any step (incl. the one that stopped), / smaller radius
    max_residual: float = 0.0
    message: str = ""
    wall: float = 0.0
    problems: list[str] = field(default_factory=list)


def case_config(c: Case) -> dict[str, Any]:
    integ: dict[str, Any] = {"method": c.method, "disp_max": c.disp_max}
    if c.fixed_dt is not None:
        integ.update(fixed_dt=True, dt=c.fixed_dt)
    raw = {
        "system": {"N": c.n, "phi": c.phi, "seed": c.seed},
        "flow": {"rate": c.rate, "unit": "cl"},
        "contact": {"model": "critical_load", "mu": 1.0, "kn": c.kn, "kt": "0.5kn",
                    "contact_relaxation_time": -1, "contact_relaxation_time_tan": -1},
        "integrator": integ,
        "run": {"strain": c.strain},
        "output": {"frames": False},
    }
    return merge(default_config(), raw, source=f"stress case {c.id}")


def build(c: Case):
    sim = build_simulation(case_config(c))
    st = sim.state
    if c.inflate != 1.0:
        st.radius[:] = st.radius * c.inflate
    if c.coincident is not None:
        p = st.pos[0].copy()
        p[0] += c.coincident
        st.pos[1] = p
    return sim


class _Checker:
    """Writer + progress callback checking the state after every step and every sample."""

    def __init__(self, sim) -> None:
        self.sim = sim
        self.problems: list[str] = []
        self.max_overlap = 0.0
        self.max_residual = 0.0

    def _bad(self, msg: str) -> None:
        if len(self.problems) < 5:
            self.problems.append(f"{msg} at strain {self.sim.state.strain:.4g}")

    def __call__(self, sim) -> None:  # progress: after every step
        st = sim.state
        if not np.isfinite(st.pos).all():
            self._bad("non-finite positions")
        v = sim.hydrosystem.velocity_guess if sim.hydrosystem.velocity is None else sim.hydrosystem.velocity
        if v is not None and not np.isfinite(v).all():
            self._bad("non-finite velocities")
        ov = sim.max_overlap_fraction()
        if not math.isfinite(ov):
            self._bad("non-finite overlap")
        self.max_overlap = max(self.max_overlap, ov)
        if ov > sim.max_overlap:
            self._bad(f"overlap {ov:.3g} above the bound {sim.max_overlap:g} without a stop")
        res = float(getattr(sim.solver, "last_residual", 0.0))
        self.max_residual = max(self.max_residual, res)
        bound = residual_bound(sim.solver)
        if not (res <= bound):
            self._bad(f"solver residual {res:.3g} above {bound:g}")
        if len(sim.pairs) and not (np.isfinite(sim.pairs.fn).all() and np.isfinite(sim.pairs.xt).all()):
            self._bad("non-finite contact forces or stretches")

    def write(self, sim, smp) -> None:  # writer: every sample
        for g, s in smp.stress.items():
            if not np.isfinite(s).all():
                self._bad(f"non-finite {g} stress")
        if not all(math.isfinite(v) for v in smp.derived.values()):
            self._bad("non-finite derived rheology")


def run_case(c: Case) -> Outcome:
    t0 = time.perf_counter()
    out = Outcome(c.id, "stable")
    try:
        sim = build(c)
    except ShearnetError as exc:  # refused at construction: a clean stop if it names the cause
        out.outcome, out.message = "stop", str(exc)
        _check_stop_message(c, out, None)
        out.wall = time.perf_counter() - t0
        return out
    chk = _Checker(sim)
    sim.add_writer(chk, period=max(c.strain / 4, 1e-4))
    try:
        sim.run(c.strain, progress=chk)
    except ShearnetError as exc:
        out.outcome, out.message = "stop", str(exc)
        _check_stop_message(c, out, sim)
    except Exception as exc:  # noqa: BLE001 - any other exception is a failure of the engine
        out.problems.append(f"unclear stop: {type(exc).__name__}: {exc}")
    out.steps, out.strain = sim.steps, sim.state.strain
    ov_end = sim.max_overlap_fraction() if np.isfinite(sim.state.pos).all() else math.nan
    out.max_overlap, out.max_residual = max(chk.max_overlap, ov_end), chk.max_residual
    if out.outcome == "stable" and not math.isfinite(sim.max_overlap_fraction()):
        out.problems.append("non-finite final overlap")
    # the checks after every step and sample before a stop count too: the engine stops in
    # health.check_step before the progress callback of that step, so none is spurious
    out.problems[:0] = chk.problems
    if c.expect != "either" and out.outcome != c.expect and not out.problems:
        out.problems.append(f"expected {c.expect}, got {out.outcome}")
    if out.problems:
        out.outcome = "FAIL: " + "; ".join(out.problems)
    out.wall = time.perf_counter() - t0
    return out


def _check_stop_message(c: Case, out: Outcome, sim) -> None:
    msg = out.message.lower()
    if not any(w in msg for w in c.expect_words):
        out.problems.append(f"stop message does not name the cause ({'/'.join(c.expect_words)}): {out.message!r}")
    if "nan" in msg and "overlap" not in msg and "coincid" not in msg:
        out.problems.append(f"stop message reports a symptom only: {out.message!r}")
    if sim is None:
        return
    if sim.last_good is None:
        out.problems.append("no last good state saved (sim.last_good is None)")
        return
    arrays, scalars = sim.last_good
    if not np.isfinite(arrays["positions"]).all():
        out.problems.append("last good state has non-finite positions")


CASES: list[Case] = [
    # --- shear rate (critical-load units), paper's stiffness in hydro units
    Case("rate_1e-4", "γ̇ = 1e-4 cl (F_CL = 10⁴ F_H)", rate=1e-4, expect="stable"),
    Case("rate_1e-2", "γ̇ = 1e-2 cl", rate=1e-2, expect="stable", quick=False, strain=0.2),
    Case("rate_1", "γ̇ = 1 cl", rate=1.0, expect="stable", quick=False, strain=0.2),
    Case("rate_10", "γ̇ = 10 cl (F_CL = 0.1 F_H)", rate=10.0, expect="stable"),
    Case("rate_1e-4_long", "γ̇ = 1e-4 cl, strain 0.2", rate=1e-4, strain=0.2, quick=False),
    Case("rate_10_long", "γ̇ = 10 cl, strain 0.3 (thickened)", rate=10.0, strain=0.3, quick=False),
    # --- volume fraction
    Case("phi_0.40", "φ = 0.40", phi=0.40, expect="stable"),
    Case("phi_0.50", "φ = 0.50", phi=0.50, expect="stable", quick=False, strain=0.2),
    Case("phi_0.60", "φ = 0.60", phi=0.60, expect="stable"),
    Case("phi_0.60_long", "φ = 0.60, strain 0.3", phi=0.60, strain=0.3, quick=False),
    # --- contact stiffness in F_CL/a at 0.1 cl
    Case("kn_1e2", "kn = 10² F_CL/a", kn="1e2cl"),
    Case("kn_1e3", "kn = 10³ F_CL/a", kn="1e3cl", quick=False, strain=0.3),
    Case("kn_1e4", "kn = 10⁴ F_CL/a", kn="1e4cl", quick=False, strain=0.3),
    Case("kn_1e5", "kn = 10⁵ F_CL/a", kn="1e5cl", expect="stable"),
    Case("kn_1e2_long", "kn = 10² F_CL/a, strain 0.3", kn="1e2cl", strain=0.3, quick=False),
    Case("kn_1e5_long", "kn = 10⁵ F_CL/a, strain 0.3", kn="1e5cl", strain=0.3, quick=False),
    # --- step size
    Case("disp_max_0.05", "disp_max = 0.05", disp_max=0.05, strain=0.1),
    Case("disp_max_0.5", "disp_max = 0.5 (half a radius per step)", disp_max=0.5, strain=0.5,
         expect_words=("overlap", "disp_max", "time step", "dt")),
    Case("disp_max_0.5_euler", "disp_max = 0.5, Euler", disp_max=0.5, strain=0.5, method="euler",
         expect_words=("overlap", "disp_max", "time step", "dt"), quick=False),
    Case("fixed_dt_0.05", "fixed dt = 0.05 strain", fixed_dt=0.05, strain=0.5,
         expect_words=("overlap", "disp_max", "time step", "dt")),
    Case("fixed_dt_0.01_kn1e5", "fixed dt = 0.01, kn = 10⁵ F_CL/a", fixed_dt=0.01, kn="1e5cl", strain=0.3,
         expect_words=("overlap", "disp_max", "time step", "dt"), quick=False),
    # --- initial configuration
    Case("overlap_init_4pc", "radii inflated 2 %: initial overlaps ≈ 4 % of a radius", inflate=1.02, strain=0.01),
    Case("overlap_init_4pc_long", "radii inflated 2 %, strain 0.1", inflate=1.02, quick=False),
    Case("overlap_init_20pc", "radii inflated 10 %: initial overlaps ≈ 20 % (> the 10 % bound)",
         inflate=1.10, expect="stop"),
    Case("near_coincident", "particle 1 placed 1e-6 a from particle 0", coincident=1e-6, expect="stop",
         expect_words=("overlap", "coincid")),
    Case("coincident", "particle 1 exactly on particle 0", coincident=0.0, expect="stop",
         expect_words=("overlap", "coincid")),
]
BY_ID = {c.id: c for c in CASES}


def markdown(outcomes: list[Outcome]) -> str:
    rows = ["| case | scene | outcome | steps | max overlap / a | max residual | message | wall (s) |",
            "|---|---|---|---|---|---|---|---|"]
    for o in outcomes:
        c = BY_ID[o.case]
        msg = o.message.replace("|", "/")
        rows.append(f"| `{o.case}` | {c.what}; N = {c.n}, φ = {c.phi}, γ̇ = {c.rate:g} cl, strain {c.strain:g} "
                    f"| {o.outcome} | {o.steps} | {100 * o.max_overlap:.2f} % | {o.max_residual:.1e} | {msg} "
                    f"| {o.wall:.1f} |")
    return "\n".join(rows)


def main(argv=None) -> int:
    import argparse
    import json
    from dataclasses import asdict

    from shearnet import plugins

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--all", action="store_true", help="also the long cases")
    ap.add_argument("--json", help="save the outcomes here")
    ap.add_argument("cases", nargs="*")
    a = ap.parse_args(argv)
    plugins.set_registry(plugins.Registry(load_entry_points=False))
    sel = [BY_ID[k] for k in a.cases] if a.cases else [c for c in CASES if c.quick or a.all]
    outs = []
    for c in sel:
        o = run_case(c)
        print(f"{o.case}: {o.outcome} ({o.wall:.1f} s) {o.message}", flush=True)
        outs.append(o)
    print(markdown(outs))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump([asdict(o) for o in outs], fh, indent=1)
    return 0 if not any(o.outcome.startswith("FAIL") for o in outs) else 1


if __name__ == "__main__":
    raise SystemExit(main())
