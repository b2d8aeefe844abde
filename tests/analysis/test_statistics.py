"""Statistics of correlated series (shearnet.analysis.statistics) and the sweep-level error
propagation (χ_σ errors, the 3-core onset with its interval), against analytic values and
Monte Carlo on synthetic processes with known answers."""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.analysis.statistics import (Interval, autocorrelation_time, bimodality, block_bootstrap, dip_test,
                                          correlation_strain)
from shearnet.analysis.sweep_measures import core_onset, stress_susceptibility, stress_susceptibility_err
from shearnet.errors import ConfigError


def ar1(n, r, rng, mean=0.0):
    """x_t = r x_{t-1} + e_t, stationary start: τ_int = (1 + r) / (2 (1 − r))."""
    e = rng.standard_normal(n) * np.sqrt(1 - r * r)
    x = np.empty(n)
    x[0] = rng.standard_normal()
    for t in range(1, n):
        x[t] = r * x[t - 1] + e[t]
    return x + mean


@pytest.mark.parametrize("r", [0.0, 0.5, 0.9])
def test_autocorrelation_time_of_ar1(r):
    rng = np.random.default_rng(1)
    exact = (1 + r) / (2 * (1 - r))
    tau = np.mean([autocorrelation_time(ar1(20000, r, rng)) for _ in range(4)])
    assert tau == pytest.approx(exact, rel=0.08)
    assert correlation_strain(ar1(20000, r, rng), 0.01) == pytest.approx(0.01 * exact, rel=0.15)


def test_block_bootstrap_covers_the_mean_where_the_plain_bootstrap_does_not():
    """95 % intervals of the mean of AR(1) series (r = 0.8, τ = 4.5, n = 2000): the block
    bootstrap (blocks of 5τ; their variance bias makes the interval ≈ 10 % narrow, expected
    coverage ≈ 92 %) covers the true mean in ≥ 88 % of series; blocks of one sample (the plain
    bootstrap) in far fewer, since they ignore the correlation (expected ≈ 56 %: the interval
    is √(2τ) = 3× too narrow)."""
    rng = np.random.default_rng(7)
    hit_block = hit_plain = 0
    trials = 150
    for k in range(trials):
        x = ar1(2000, 0.8, rng, mean=3.0)
        iv = block_bootstrap(x, n_boot=400, seed=k)
        hit_block += 3.0 in iv
        hit_plain += 3.0 in block_bootstrap(x, block=1, n_boot=400, seed=k)
        assert iv.block >= 16  # ≈ 5 τ from the estimated τ
    assert 0.88 <= hit_block / trials <= 0.995
    assert hit_plain / trials < 0.75


def test_block_bootstrap_of_a_statistic_of_aligned_series():
    rng = np.random.default_rng(3)
    a = ar1(4000, 0.5, rng, 2.0)
    xy = np.column_stack([a, 2 * a])
    iv = block_bootstrap(xy, lambda m: m[:, 1].mean() / m[:, 0].mean(), block=10, n_boot=200)
    assert isinstance(iv, Interval)
    assert iv.value == pytest.approx(2.0) and iv.lo == pytest.approx(2.0) and iv.hi == pytest.approx(2.0)


def test_bimodality_separates_two_modes_from_one_and_from_skew():
    rng = np.random.default_rng(5)
    two = np.where(rng.random(4000) < 0.4, rng.normal(0, 1, 4000), rng.normal(5, 1, 4000))
    res = bimodality(two, stride=1)
    assert res.bimodal and res.ashman_d == pytest.approx(5, rel=0.1)
    assert res.means[0] == pytest.approx(0, abs=0.15) and res.means[1] == pytest.approx(5, abs=0.15)
    assert res.weights[0] == pytest.approx(0.4, abs=0.04)
    assert not bimodality(rng.normal(0, 1, 4000), stride=1).bimodal
    skew = bimodality(rng.gamma(2.0, 1.0, 4000), stride=1)  # BIC prefers 2 Gaussians, D says one mode
    assert skew.delta_bic > 10 and not skew.bimodal
    close = np.where(rng.random(4000) < 0.5, rng.normal(0, 1, 4000), rng.normal(1.5, 1, 4000))
    assert not bimodality(close, stride=1).bimodal  # D ≈ 1.5: unimodal by Ashman's criterion


@pytest.mark.parametrize("seed", [0, 3])
def test_bimodality_is_not_fooled_by_a_count_with_an_atom_at_zero(seed):
    """n of a nearly empty network (N = 500): 65 % of the frames at 0, the rest 2 + a geometric
    number of particles, over N. Its only mode is 0, but a Gaussian component collapses onto the
    atom: ΔBIC ≈ 90–110 and D ≈ 2.4–2.6 pass the mixture's test (the production's φ = 0.56,
    γ̇ = 0.005 was called "two states" this way). The dip test on the dequantised samples is not
    fooled (p ≈ 0.5–0.8)."""
    rng = np.random.default_rng(seed)
    k = np.where(rng.random(60) < 0.65, 0, 2 + rng.geometric(0.25, 60))
    res = bimodality(k / 500, stride=1)
    assert res.delta_bic > 10 and res.ashman_d > 2  # the mixture alone would say bimodal
    assert res.dip_p > 0.3 and not res.bimodal


def test_dip_test_reads_two_separated_states_and_not_one_on_a_lattice():
    rng = np.random.default_rng(4)
    two = np.round(np.r_[rng.normal(0.2, 0.03, 30), rng.normal(0.7, 0.03, 30)] * 250) / 250  # steps of 2/N
    one = np.round(rng.normal(0.4, 0.05, 60) * 250) / 250
    assert dip_test(two)[1] < 0.01
    assert dip_test(one)[1] > 0.2
    assert dip_test(two, seed=1)[1] < 0.01  # not a property of one jitter
    with pytest.raises(ConfigError, match="dip_test: need at least 4 finite samples, got 3"):
        dip_test([0.1, np.nan, 0.2, 0.3])


def test_bimodality_thins_a_correlated_telegraph_signal():
    """A two-state signal switching every ≈ 200 samples (like P(n) in DST, paper Fig. 3): the
    default stride follows the correlation, and the two levels are found."""
    rng = np.random.default_rng(11)
    state = np.cumsum(rng.random(40000) < 1 / 200) % 2
    x = np.where(state == 1, 0.6, 0.1) + 0.03 * rng.standard_normal(len(state))
    res = bimodality(x)
    assert res.stride > 50 and res.bimodal
    assert res.means == pytest.approx((0.1, 0.6), abs=0.02)
    with pytest.raises(ConfigError, match="decorrelated samples"):
        bimodality(x[:1000])


def test_stress_susceptibility_error_matches_monte_carlo():
    rng = np.random.default_rng(2)
    rate = np.array([0.01, 0.014, 0.02, 0.023, 0.03, 0.05])
    sigma = np.array([0.3, 0.5, 1.5, 4.0, 6.0, 9.0])
    err = np.array([0.02, 0.05, 0.3, 0.4, 0.3, 0.5])
    for smoothing in (1, 3):
        draws = np.array([stress_susceptibility(rate, sigma + err * rng.standard_normal(6), smoothing)
                          for _ in range(6000)])
        np.testing.assert_allclose(stress_susceptibility_err(rate, err, smoothing), draws.std(axis=0), rtol=0.05)


def test_core_onset_does_not_move_with_run_length():
    """Presence fractions 0, 2 %, 20 %, 90 % at four rates: the onset (≥ 5 % of frames) is the
    third rate for short and long runs alike; the "any frame with a 3-core" rule moves to the
    second rate once a run is long enough to catch a 2 % event."""
    from shearnet.analysis.sweep_measures import RunSummary, core_onset_rate

    rate = [0.01, 0.02, 0.03, 0.04]
    frac = [0.0, 0.02, 0.2, 0.9]
    rng = np.random.default_rng(4)
    for n in (400, 4000):
        pres = [(rng.random(n) < f).astype(float) for f in frac]
        onset, lo, hi = core_onset(rate, pres, n_boot=300)
        assert onset == 0.03 and hi == 0.03 and lo in (0.02, 0.03)
        runs = [RunSummary(phi=0.55, rate=r, stress=1.0, f_k=np.column_stack([1 - p, 0 * p, 0 * p, p]))
                for r, p in zip(rate, pres)]
        assert core_onset_rate(runs, k=3, n_boot=300)[0] == 0.03  # the same rule from run summaries
        any_frame = next(r for r, p in zip(rate, pres) if p.any())
    assert any_frame == 0.02  # the long runs saw the rare 3-core at 0.02


def test_bad_input_is_named():
    with pytest.raises(ConfigError, match="at least 4"):
        autocorrelation_time([1.0, 2.0])
    with pytest.raises(ConfigError, match="sampling strain"):
        correlation_strain(np.arange(10.0), 0.0)
    with pytest.raises(ConfigError, match="level"):
        block_bootstrap(np.arange(10.0), level=1.5)
    with pytest.raises(ConfigError, match="block"):
        block_bootstrap(np.arange(10.0), block=20)


def test_joint_block_bootstrap_of_a_pooled_statistic():
    """The pooled mean of three independent AR(1) runs of equal length: the joint interval
    agrees with the single-series interval of their concatenation to within bootstrap noise,
    and covers the true mean."""
    from shearnet.analysis.statistics import joint_block_bootstrap

    rng = np.random.default_rng(9)
    runs = [ar1(1500, 0.7, rng, 1.0) for _ in range(3)]
    joint = joint_block_bootstrap(runs, lambda rs: np.concatenate(rs).mean(), n_boot=400)
    single = block_bootstrap(np.concatenate(runs), n_boot=400)
    assert joint.value == pytest.approx(single.value)
    assert joint.half_width == pytest.approx(single.half_width, rel=0.25)
    assert 1.0 in joint
