"""Numerical-stability stress tests (issue 6). Cases and checks: ``stability_cases.py``.

The quick cases run in the default suite; the long ones carry the ``stress`` marker
(``pytest -m stress tests/stability``). A test fails if a NaN/inf appears, an overlap exceeds the
engine's bound without the clear stop, the solver residual is out of tolerance, or the engine
stops without a ShearnetError naming the cause and a finite ``sim.last_good``.
"""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.errors import ShearnetError

from .stability_cases import BY_ID, CASES, Case, build, run_case

KNOWN_ENGINE_GAPS: dict[str, str] = {
    # engine gaps found by these cases go here (strict xfail: the test reports when the fix lands);
    # fixed: coincident particles (clear InstabilityError), last_good without writers
}


def _param(c: Case):
    marks = [] if c.quick else [pytest.mark.stress]
    if c.id in KNOWN_ENGINE_GAPS:
        marks.append(pytest.mark.xfail(strict=True, reason=KNOWN_ENGINE_GAPS[c.id]))
    return pytest.param(c, id=c.id, marks=marks)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("case", [_param(c) for c in CASES])
def test_stability_case(case):
    o = run_case(case)
    assert not o.outcome.startswith("FAIL"), o.outcome
    if o.outcome == "stop":
        assert o.message, "a stop must carry a message"


def test_checker_catches_a_silent_overlap():
    """The checks themselves: an overlap beyond the bound without the engine's stop is a failure."""
    from .stability_cases import _Checker

    sim = build(Case("probe", "probe", n=20, strain=0.01))
    sim.initialize()
    chk = _Checker(sim)
    chk(sim)
    assert not chk.problems
    sim.max_overlap = 1e-12  # pretend the bound is tiny; a real overlap would now exceed it
    sim.state.radius[:] *= 1.2
    sim.pairs.update_geometry(sim.state)
    chk(sim)
    assert any("without a stop" in p for p in chk.problems)
    sim.state.pos[0, 0] = np.nan
    chk(sim)
    assert any("non-finite positions" in p for p in chk.problems)


def test_stop_without_writers_keeps_last_good():
    sim = build(BY_ID["disp_max_0.5"])
    with pytest.raises(ShearnetError, match="overlap"):
        sim.run(0.5)
    assert sim.last_good is not None


def test_failed_checks_before_a_stop_fail_the_case(monkeypatch):
    """A check that failed on a step before the engine's stop makes the case fail (a stop
    does not hide what went wrong on the way to it)."""
    from . import stability_cases

    monkeypatch.setattr(stability_cases, "residual_bound", lambda solver: -1.0)  # every solve "out of tolerance"
    o = run_case(BY_ID["fixed_dt_0.05"])  # stops with an overlap on its second step
    assert o.message and "overlap" in o.message  # the stop itself is still recorded
    assert o.outcome.startswith("FAIL") and "solver residual" in o.outcome, o.outcome
