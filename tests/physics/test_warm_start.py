"""The CG's warm start (HydroSystem.warm_start): where sliding contacts chatter between the
predictor and the corrector, the start is the same phase of the previous step; in smooth flow
the extrapolated last solution. State: the production's lubricated point (φ = 0.55,
γ̇ = 0.025, kn = 2·10⁵ h; tests/data/states/README.md)."""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.engine.hydrosystem import HydroSystem
from tests.data import load_state as lubricated


def record_solves(sim, sliding=None):
    """(iterations, solution) of every solve from now on; with a list ``sliding``, also the
    tangential stretch of every sliding contact at each solve, by pair."""
    solves = []
    solve = sim.solver.solve_blocks

    def recording(*args, **kw):
        x = solve(*args, **kw)
        solves.append((sim.solver.last_iterations, x.copy()))
        if sliding is not None:
            pl = sim.pairs
            sliding.append({(int(pl.i[q]), int(pl.j[q])): pl.xt[q].copy() for q in np.flatnonzero(pl.state == 3)})
        return x

    sim.solver.solve_blocks = recording
    return solves


def steps(sim, n):
    for _ in range(n):
        sim.integrator.step(sim, 1.0)
        sim.steps += 1


def test_sliding_contacts_make_the_velocities_a_period_two_cycle():
    """The premise: consecutive solves (predictor, corrector) differ by O(1), solves two apart
    (the same phase of consecutive steps) by 5–20 %: three in four sliding contacts flip the
    sign of their tangential stretch from the predictor to the corrector, none from one step's
    predictor to the next's."""
    sim = lubricated()
    sliding = []
    solves = record_solves(sim, sliding)
    steps(sim, 5)
    v = [x for _, x in solves]
    for k in range(4, len(v)):
        norm = np.linalg.norm(v[k])
        # measured: 1.55–1.76 against 0.05–0.19
        assert np.linalg.norm(v[k] - v[k - 1]) > 1.0 * norm
        assert np.linalg.norm(v[k] - v[k - 2]) < 0.3 * norm

    def flipped(a, b):
        common = sorted(set(a) & set(b))
        return len(common), np.mean([float(a[p] @ b[p]) < 0 for p in common])

    for k in range(4, len(sliding)):
        n1, next_solve = flipped(sliding[k], sliding[k - 1])
        n2, same_phase = flipped(sliding[k], sliding[k - 2])
        assert n1 > 20 and n2 > 20
        assert next_solve > 0.5 and same_phase < 0.05  # measured: 75 % and none of ≈ 105


def test_the_same_phase_start_cuts_the_iterations_where_contacts_chatter(monkeypatch):
    sim = lubricated()
    solves = record_solves(sim)
    steps(sim, 15)
    chooser = [it for it, _ in solves[6:]]
    assert sim.hydrosystem.same_phase

    monkeypatch.setattr(HydroSystem, "warm_start", lambda self, shape: (
        self.velocity_guess if self.velocity_guess is not None and self.velocity_guess.shape == shape else None, None))
    sim = lubricated()
    solves = record_solves(sim)
    steps(sim, 15)
    extrapolated = [it for it, _ in solves[6:]]
    # measured: 75 against 99 iterations per solve (CG rtol 1e-5)
    assert np.mean(chooser) < 0.85 * np.mean(extrapolated), (np.mean(chooser), np.mean(extrapolated))


def test_smooth_flow_keeps_the_extrapolated_start():
    """The choice on given sequences: a steady drift keeps the extrapolation, a period-2 cycle
    switches to the same phase after one solve, and back when the cycle stops; near ties do
    not flip the choice."""
    sim = lubricated()
    hs = sim.hydrosystem
    hs.history, hs.same_phase, hs.velocity_guess = [], False, None
    rng = np.random.default_rng(1)
    base, drift = rng.standard_normal((500, 6)), rng.standard_normal((500, 6))

    def solve(vel, extrapolated):
        hs.velocity_guess = extrapolated
        guess, other = hs.warm_start(vel.shape)
        hs.record_solution(vel, guess, other)
        return guess

    for k in range(6):  # smooth: the extrapolation is exact, the same phase two drifts off
        solve(base + k * drift, base + k * drift + 1e-6)
    assert not hs.same_phase
    for k in range(6, 12):  # chatter: ± alternating, the extrapolation crosses phases
        vel = base * (-1) ** k
        taken = solve(vel, -vel * 3)
    assert hs.same_phase and np.array_equal(taken, base * (-1) ** 11)
    for k in range(12, 18):  # the cycle stops: the extrapolation is exact again
        solve(base + 1e-3 * k * drift, base + 1e-3 * k * drift)
    assert not hs.same_phase
    hs.same_phase = False
    for k in range(18, 30):  # near tie (within a factor 2 in distance): no switch
        vel = base + 0.01 * rng.standard_normal((500, 6))
        solve(vel, vel + 0.016 * rng.standard_normal((500, 6)))  # the other start ≈ 1.13× closer
    assert not hs.same_phase


def test_resume_keeps_the_warm_start_and_stays_bit_identical():
    sim = lubricated()
    steps(sim, 8)
    assert sim.hydrosystem.same_phase
    arrays, scalars = sim.checkpoint_state()
    assert {"velocity_history0", "velocity_history1"} <= set(arrays) and scalars["guess_same_phase"] is True
    other = lubricated()
    other.restore_state(arrays, scalars)
    steps(sim, 4)
    steps(other, 4)
    assert sim.state.pos.tobytes() == other.state.pos.tobytes()
    assert sim.pairs.xt.tobytes() == other.pairs.xt.tobytes()


@pytest.mark.parametrize("keep", [0, 1])
def test_a_checkpoint_without_the_history_still_restores(keep):
    """Checkpoints written before the history existed: the start falls back to the extrapolation."""
    sim = lubricated()
    steps(sim, 3)
    arrays, scalars = sim.checkpoint_state()
    arrays = {k: v for k, v in arrays.items() if not k.startswith("velocity_history") or k.endswith(str(keep))}
    scalars.pop("guess_same_phase")
    other = lubricated()
    other.restore_state(arrays, scalars)
    assert other.hydrosystem.same_phase is False and len(other.hydrosystem.history) == 1
    steps(other, 2)
    assert np.isfinite(other.state.pos).all()
