"""Run statistics (time averages, temporal distributions) and sweep measures."""
from __future__ import annotations

import numpy as np
import pytest

from analysis_helpers import graph_frame, random_frames, write_run_h5
from shearnet.analysis import Frames, RunStatistics, analyze
from shearnet.analysis.run import averaging_start, block_sem
from shearnet.analysis.sweep_measures import (RunSummary, core_onset_rate, flow_curve, rate_of_max, smooth,
                                              stress_susceptibility, sweep_table, z_conditioned)
from shearnet.errors import ConfigError, NotComputedError


@pytest.fixture(scope="module")
def result():
    return analyze(random_frames(n=200, T=12, seed=21))


N_RING = 12
STRAINS = 0.25 * np.arange(8)  # end 1.75: the rule averages strain >= min(1, 1.75/2) = 0.875


def ring_frames() -> Frames:
    """Frame t: a ring of L = 3 + t particles (coreness 2, the LCC) and a separate dimer
    (10, 11); σ_i^xz = 1 on the ring, 0.5 elsewhere. Per frame, by hand: Z = (2L + 2)/N,
    ⟨Z_i²⟩ = (4L + 2)/N, so s = 1 + ⟨Z_i²⟩/(2Z − ⟨Z_i²⟩) = 2L + 2; f = f_2 = L/N,
    n = (L + 2)/N; σ̄^2 = (N/L)·L·1 = N, σ̄^0 = (N/(N − L))·(N − L)·0.5 = N/2."""
    frames = []
    for t, g in enumerate(STRAINS):
        L = 3 + t
        edges = [(i, (i + 1) % L) for i in range(L)] + [(10, 11)]
        s = np.zeros((N_RING, 6))
        s[:, 2] = np.where(np.arange(N_RING) < L, 1.0, 0.5)
        frames.append(graph_frame(N_RING, np.sort(edges, axis=1), strain=float(g), stress=s))
    return Frames.from_frames(frames)


def test_time_averages_of_known_series():
    res = analyze(ring_frames())
    st = RunStatistics().compute(res)
    L = 3 + np.arange(4, 8)  # the frames at strain 1, 1.25, 1.5, 1.75
    assert st.start == 0.875 and st.n_frames == 4
    assert st.window == "averaged over strain ≥ 0.875, 4 frames"
    m = st.mean
    assert m["Z"] == pytest.approx((2 * L + 2).mean() / N_RING, rel=1e-15)
    assert m["n"] == pytest.approx((L + 2).mean() / N_RING, rel=1e-15)
    assert m["molloy_reed"] == pytest.approx((2 * L + 2).mean(), rel=1e-14)
    assert m["lcc_fraction"] == pytest.approx(L.mean() / N_RING, rel=1e-15)
    np.testing.assert_allclose(m["f_k"], [1 - L.mean() / N_RING, 0, L.mean() / N_RING], rtol=1e-15)
    np.testing.assert_allclose(m["core_stress"], [N_RING / 2, np.nan, N_RING], rtol=1e-14)
    np.testing.assert_array_equal(m["presence"], [1, 0, 1])
    # 4 frames < 10 blocks: each block is one frame, s.e. = s.d. / √4
    assert st.sem["Z"] == pytest.approx(np.std((2 * L + 2) / N_RING, ddof=1) / 2, rel=1e-12)
    assert m["max_coreness"] == 2 and m["sigma_xz"] == pytest.approx(
        np.mean(L + 0.5 * (N_RING - L)) / 1000.0, rel=1e-14)  # box 10³


def test_discard_strain_and_the_rule():
    res = analyze(ring_frames())
    st = RunStatistics(discard_strain=0.3).compute(res)
    assert st.start == 0.3 and st.n_frames == 6  # strain 0.5 ... 1.75
    assert st.mean["Z"] == pytest.approx((2 * (3 + np.arange(2, 8)) + 2).mean() / N_RING, rel=1e-15)
    # a transient longer than half the run keeps the second half
    assert RunStatistics(discard_strain=5.0).compute(res).start == 0.875
    assert averaging_start(10.0) == 1.0 and averaging_start(1.2) == 0.6 and averaging_start(3.0, 0) == 0
    with pytest.raises(ConfigError, match="discard_strain"):
        RunStatistics(discard_strain=-1.0)
    with pytest.raises(NotComputedError):
        RunStatistics().mean


def test_distributions(result):
    st = RunStatistics(discard_strain=0).compute(result)
    dens, edges = st.distribution("Z", bins=10)
    assert (dens * np.diff(edges)).sum() == pytest.approx(1.0)
    # per-shell distributions integrate to the fraction of time the shell exists
    k = result.kmax
    dens, edges = st.distribution("f_k", k=k, bins=5)
    assert (dens * np.diff(edges)).sum() == pytest.approx(np.mean(result.shell_size[:, k] > 0))
    dens, edges = st.distribution("core_stress", k=k, bins=5)
    assert (dens * np.diff(edges)).sum() == pytest.approx(np.mean(result.shell_size[:, k] > 0))
    p = st.degree_distribution
    assert p.sum() == pytest.approx(1.0) and len(p) == result.degree.max() + 1


def test_block_sem_of_an_ar1_series():
    """AR(1) x_t = φ x_{t−1} + ε_t (unit noise): the exact variance of the mean of n samples is
    σ_x²/n [(1+φ)/(1−φ) − 2φ(1−φⁿ)/(n(1−φ)²)], σ_x² = 1/(1−φ²) — 4.4× the naive s.e. at φ = 0.9.
    The r.m.s. of the block estimate over 400 independent series matches it."""
    from scipy.signal import lfilter

    phi, n, reps = 0.9, 20_000, 400
    rng = np.random.default_rng(0)
    eps = rng.normal(size=(reps, n))
    eps[:, 0] /= np.sqrt(1 - phi**2)  # stationary start
    x = lfilter([1.0], [1.0, -phi], eps, axis=1)
    var_x = 1 / (1 - phi**2)
    exact = np.sqrt(var_x / n * ((1 + phi) / (1 - phi) - 2 * phi * (1 - phi**n) / (n * (1 - phi) ** 2)))
    est = np.array([block_sem(xi, 20) for xi in x])
    assert np.sqrt(np.mean(est**2)) == pytest.approx(exact, rel=0.015)  # measured 0.995
    assert np.sqrt(np.mean(x.std(axis=1, ddof=1) ** 2 / n)) < exact / 4  # what no blocking would give
    assert np.isnan(block_sem([1.0]))


def test_susceptibility_exact_on_a_quadratic_and_smoothing():
    rate = np.array([0.01, 0.013, 0.02, 0.026, 0.04, 0.05, 0.08])
    sig = 3 * rate**2 + 2 * rate + 1
    # second-order differences are exact for a quadratic in the interior
    np.testing.assert_allclose(stress_susceptibility(rate, sig)[1:-1], (6 * rate + 2)[1:-1], rtol=1e-10)
    np.testing.assert_allclose(smooth(np.arange(7.0), 3), np.arange(7.0))  # linear kept exactly
    assert smooth(np.array([0, 0, 3.0, 0, 0]), 3).tolist() == [0, 1, 1, 1, 0]
    with pytest.raises(ConfigError, match="odd"):
        smooth(np.arange(5.0), 4)
    # unsorted input: result comes back in input order
    perm = np.array([3, 0, 6, 1, 5, 2, 4])
    np.testing.assert_allclose(stress_susceptibility(rate[perm], sig[perm]), stress_susceptibility(rate, sig)[perm])


def test_rate_of_max_susceptibility_on_a_sigmoid_flow_curve():
    rate = np.geomspace(0.005, 0.2, 60)
    sig = 10 * rate + 5 * np.tanh((rate - 0.03) / 0.004)
    chi = stress_susceptibility(rate, sig, smoothing=3)
    assert rate_of_max(rate, chi) == pytest.approx(0.03, rel=0.08)
    chi_log = stress_susceptibility(rate, sig, log=True)
    assert rate_of_max(rate, chi_log) == pytest.approx(0.03, rel=0.08)


def _runs():
    runs = []
    for i, rate in enumerate([0.01, 0.02, 0.03, 0.04]):
        T = 50
        Z = np.linspace(0, 1, T) + 2 * i
        f = np.zeros((T, 4))
        f[:, 3] = 0.5 if i >= 2 else 0.0
        f[:, 0] = 1 - f[:, 3]
        if i == 1:
            f[7, 3], f[7, 0] = 0.01, 0.99  # one frame with a tiny 3-core
        runs.append(RunSummary(phi=0.55, rate=rate, stress=rate * (1 + i), Z=Z, f_k=f,
                               frame_rate=np.full(T, rate)))
    return runs


def test_flow_curve_core_onset_and_z_conditioning():
    runs = _runs()
    fc = flow_curve(runs[::-1])[0.55]
    assert fc["rate"].tolist() == [0.01, 0.02, 0.03, 0.04]
    np.testing.assert_allclose(fc["viscosity"], np.nan, equal_nan=True)
    # one 3-core frame in 50 (2 %) at 0.02 is not the onset (≥ 5 %); every frame at 0.03 is
    assert core_onset_rate(runs[::-1])[0] == 0.03
    assert core_onset_rate(runs, min_presence=0.01)[0] == 0.02
    assert core_onset_rate(runs, k=2)[0] == 0.03  # a shell of coreness 3 is in the 2-core too
    with pytest.raises(ConfigError, match="one volume fraction"):
        core_onset_rate(runs + [RunSummary(phi=0.56, rate=0.01, stress=1.0)])
    zc = z_conditioned(runs, bins=np.arange(0, 10.5, 1.0))
    assert zc["count"].sum() == 200
    np.testing.assert_allclose(zc["rate"][[0, 2, 4, 6]], [0.01, 0.02, 0.03, 0.04])
    np.testing.assert_allclose(zc["f_k"][[0, 4], 3], [0.0, 0.5])
    assert np.isnan(zc["rate"][9]) and zc["count"][9] == 0
    assert zc["f_k_network"] is None  # these runs carry no whole-network shells
    # with them: binned the same way (here f_1 of the whole network = Z / 10 per frame)
    for r in runs:
        r.f_k_network = np.column_stack([1 - r.Z / 10, r.Z / 10])
    zn = z_conditioned(runs, bins=np.arange(0, 10.5, 1.0))
    Z, ok = np.concatenate([r.Z for r in runs]), zn["count"] > 0
    want = [Z[(Z >= lo) & (Z < lo + 1)].mean() / 10 for lo in zn["edges"][:-1][ok]]
    np.testing.assert_allclose(zn["f_k_network"][ok, 1], want)
    np.testing.assert_array_equal(zn["f_k"], zc["f_k"])
    tab = sweep_table(runs)[0.55]
    assert tab["rate_core_onset"] == 0.03 and np.isfinite(tab["chi"]).all()


def test_run_summary_from_h5(tmp_path):
    import h5py

    fr = random_frames(n=100, T=6, seed=5)
    path = tmp_path / "run.h5"
    write_run_h5(path, fr, phi=0.56, rate=0.05)
    res = analyze(fr)
    with h5py.File(path, "a") as h5:
        res.write(h5)
    s = RunSummary.from_h5(path, discard_strain=0.02)
    assert s.phi == 0.56 and s.rate == 0.05
    assert s.stress == pytest.approx(0.05 * np.mean([3, 4, 5, 6]))
    np.testing.assert_allclose(s.Z, res.Z[2:])
    assert s.f_k.shape == (4, res.kmax + 1)


def test_run_summary_counts_the_samples_it_averages(tmp_path):
    """shearnet run's summary under the rule: 7 samples at strain 0 ... 0.06, averaged over
    strain >= min(1, 0.06/2) = 0.03, so K = 4 (not 7); η_r = 1 + i at sample i."""
    import h5py

    from shearnet.analysis.run import run_summary

    fr = random_frames(n=60, T=7, seed=9)
    path = tmp_path / "run.h5"
    write_run_h5(path, fr, rate=0.1)
    s = run_summary(path)
    assert (s["averaged_from"], s["samples"]) == (pytest.approx(0.03), 4)
    assert s["viscosity"] == pytest.approx(np.mean([4, 5, 6, 7]), rel=1e-15)
    assert s["frictional_Z"] == pytest.approx(np.mean([3, 4, 5, 6]), rel=1e-15)
    assert s["viscosity_err"] == pytest.approx(np.std([4, 5, 6, 7], ddof=1) / 2, rel=1e-12)
    assert "network" not in s
    res = analyze(fr)
    with h5py.File(path, "a") as h5:
        res.write(h5)
    nw = run_summary(path)["network"]
    assert nw["frames"] == 4 and nw["Z"] == pytest.approx(res.Z[3:].mean(), rel=1e-15)


def test_run_summary_counts_the_samples_after_unconverged_steps(tmp_path):
    """``unconverged_share``: the share of the averaged samples whose interval had a step with
    /rheology/step_error > 1 (docs/physics.md "Time-step convergence"); NaN where not
    recorded (Euler, or a file written before the column existed)."""
    import h5py

    from shearnet.analysis.run import run_summary

    path = tmp_path / "run.h5"
    write_run_h5(path, random_frames(n=60, T=7, seed=9), rate=0.1)
    assert np.isnan(run_summary(path)["unconverged_share"])  # no column: an older file
    with h5py.File(path, "a") as h5:
        h5["rheology/step_error"] = [9.0, 9.0, 0.0, 3.2, 0.01, 1.0, 5.5]  # averaged: the last 4
    assert run_summary(path)["unconverged_share"] == pytest.approx(2 / 4)  # 1.0 is not above 1
    with h5py.File(path, "a") as h5:
        h5["rheology/step_error"][:] = np.nan  # an integrator without an estimate
    assert np.isnan(run_summary(path)["unconverged_share"])
