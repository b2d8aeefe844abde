"""Run statistics (time averages, temporal distributions) and sweep measures."""
from __future__ import annotations

import numpy as np
import pytest

from analysis_helpers import random_frames, write_run_h5
from shearnet.analysis import RunStatistics, analyze
from shearnet.analysis.run import block_sem
from shearnet.analysis.sweep_measures import (RunSummary, first_core_rate, flow_curve, rate_of_max, smooth,
                                              stress_susceptibility, sweep_table, z_conditioned)
from shearnet.errors import ConfigError, NotComputedError


@pytest.fixture(scope="module")
def result():
    return analyze(random_frames(n=200, T=12, seed=21))


def test_time_averages(result):
    st = RunStatistics().compute(result)
    m = st.mean
    assert m["Z"] == pytest.approx(result.Z.mean())
    assert m["n"] == pytest.approx(result.n.mean())
    np.testing.assert_allclose(m["f_k"], result.f_k.mean(axis=0))
    assert m["f_k"].sum() == pytest.approx(1.0)
    np.testing.assert_allclose(m["percolating"], result.percolating.mean(axis=0))
    k = result.kmax
    present = result.shell_size[:, k] > 0
    assert m["core_stress"][k] == pytest.approx(result.core_stress[present, k].mean())
    assert m["presence"][k] == pytest.approx(present.mean())


def test_discard_strain(result):
    st = RunStatistics(discard_strain=0.05).compute(result)
    assert st.n_frames == 7
    assert st.mean["Z"] == pytest.approx(result.Z[5:].mean())
    with pytest.raises(ConfigError, match="removes every frame"):
        RunStatistics(discard_strain=5.0).compute(result)
    with pytest.raises(NotComputedError):
        RunStatistics().mean


def test_distributions(result):
    st = RunStatistics().compute(result)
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


def test_block_sem():
    rng = np.random.default_rng(0)
    x = rng.normal(size=100_000)
    assert block_sem(x, 20) == pytest.approx(1 / np.sqrt(len(x)), rel=0.4)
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


def test_flow_curve_first_core_and_z_conditioning():
    runs = _runs()
    fc = flow_curve(runs[::-1])[0.55]
    assert fc["rate"].tolist() == [0.01, 0.02, 0.03, 0.04]
    np.testing.assert_allclose(fc["viscosity"], np.nan, equal_nan=True)
    assert first_core_rate(runs) == 0.02
    assert first_core_rate(runs, min_fraction=0.1) == 0.03
    assert first_core_rate(runs, min_time=0.5) == 0.03
    zc = z_conditioned(runs, bins=np.arange(0, 10.5, 1.0))
    assert zc["count"].sum() == 200
    np.testing.assert_allclose(zc["rate"][[0, 2, 4, 6]], [0.01, 0.02, 0.03, 0.04])
    np.testing.assert_allclose(zc["f_k"][[0, 4], 3], [0.0, 0.5])
    assert np.isnan(zc["rate"][9]) and zc["count"][9] == 0
    tab = sweep_table(runs)[0.55]
    assert tab["rate_first_core"] == 0.02 and np.isfinite(tab["chi"]).all()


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
