"""Membership lifetimes and correlations on hand-made and random (Markov) memberships."""
from __future__ import annotations

import numpy as np
import pytest

from shearnet.analysis.rigidity.lifetimes import (autocorrelation, e_folding_interval, e_folding_strain,
                                                   membership_lifetimes, pair_sums, persistence)
from shearnet.errors import ConfigError
from shearnet.errors import InputFileError


def test_hand_runs():
    m = np.array([[1, 0], [1, 1], [0, 1], [1, 1], [0, 0]], bool)
    gam = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    lt = membership_lifetimes(m, gam)
    # particle 0: frames 0-1 (censored, 0.2), frame 3 (0.1); particle 1: frames 1-3 (0.3)
    np.testing.assert_allclose(lt.durations, [0.2, 0.1, 0.3])
    np.testing.assert_array_equal(lt.censored, [True, False, False])
    assert lt.mean_lifetime == pytest.approx(0.2)
    assert lt.persistence[0] == 1.0 and lt.autocorrelation[0] == pytest.approx(1.0)
    # lag 1: pairs (t, t+1) with member at t: 0:(1,1) (0,0)... counted by hand: 6 members at
    # t = 0..3, of which 3 are still members one frame later
    assert lt.persistence[1] == pytest.approx(3 / 6)


def markov(T, N, p_in, p_out, seed=0):
    rng = np.random.default_rng(seed)
    m = np.zeros((T, N), bool)
    m[0] = rng.uniform(size=N) < p_in / (p_in + p_out)
    for t in range(1, T):
        u = rng.uniform(size=N)
        m[t] = np.where(m[t - 1], u >= p_out, u < p_in)
    return m


def test_e_folding_interval_on_markov_chains():
    """C(Δ) = λ^Δ: the 1/e crossing (linear between lags 2 and 3 at λ = 0.65) inside the
    block-bootstrap interval, from two runs pooled; a slow chain (λ = 0.98: 1/e at ≈ 50 frames)
    stays above 1/e within half a block of 60 frames → open (inf); never a member → NaN."""
    dg, lam = 0.01, 0.65
    want = dg * (2 + (lam ** 2 - np.exp(-1)) / (lam ** 2 - lam ** 3))
    runs = [(markov(450, 500, 0.1, 0.25, seed), dg * np.arange(450)) for seed in (1, 2)]
    iv = e_folding_interval(runs)
    assert iv.lo <= want <= iv.hi and iv.value == pytest.approx(want, abs=5e-4) and iv.hi - iv.lo < 2e-3
    assert iv.block == 60
    slow = e_folding_interval([(markov(450, 200, 0.01, 0.01), dg * np.arange(450))])
    assert slow.value == np.inf and slow.hi == np.inf
    assert np.isnan(e_folding_interval([(np.zeros((450, 10), bool), dg * np.arange(450))]).value)
    assert np.isnan(e_folding_interval([(np.ones((30, 10), bool), dg * np.arange(30))]).value)  # < 2 blocks
    with pytest.raises(ConfigError, match="level"):
        e_folding_interval(runs, level=1.5)


def test_markov_membership():
    # two-state Markov chain per particle, leave rate p_out, enter rate p_in: lifetimes are
    # geometric with mean 1/p_out frames and C(Δ) = (1 − p_in − p_out)^Δ
    rng = np.random.default_rng(0)
    T, N, p_in, p_out = 4000, 60, 0.1, 0.25
    m = np.zeros((T, N), bool)
    m[0] = rng.uniform(size=N) < p_in / (p_in + p_out)
    for t in range(1, T):
        u = rng.uniform(size=N)
        m[t] = np.where(m[t - 1], u >= p_out, u < p_in)
    dg = 0.01
    lt = membership_lifetimes(m, dg * np.arange(T), max_lag=5)
    assert lt.mean_lifetime == pytest.approx(dg / p_out, rel=0.02)
    lam = 1 - p_in - p_out
    np.testing.assert_allclose(lt.autocorrelation, lam ** np.arange(6), atol=0.01)
    np.testing.assert_allclose(lt.lag_strain, dg * np.arange(6))
    # C falls to 1/e between lags 2 (λ² = 0.4225) and 3 (λ³ = 0.2746): 2 + (λ² − 1/e)/(λ² − λ³) frames
    want = dg * (2 + (lam ** 2 - np.exp(-1)) / (lam ** 2 - lam ** 3))
    assert e_folding_strain(lt.lag_strain, lt.autocorrelation) == pytest.approx(want, abs=1e-3)


def test_pair_sums_by_hand():
    """One particle alternating in and out (0 1 0 1): at lag 1 the pairs (0,1), (1,2), (2,3) have
    ⟨m⟩ = 1/3, ⟨m_Δ⟩ = 2/3, ⟨m m_Δ⟩ = 0: C = −(2/9)/(2/9) = −1, P = 0; at lag 2: C = 1, P = 1."""
    s = pair_sums(np.array([[0], [1], [0], [1]], bool), np.array([0.0, 0.1, 0.2, 0.3]), max_lag=2)
    np.testing.assert_allclose(s, [[4, 2, 2, 2, 0.0], [3, 1, 2, 0, 0.3], [2, 1, 1, 1, 0.4]])
    np.testing.assert_allclose(autocorrelation(s), [1.0, -1.0, 1.0])
    np.testing.assert_allclose(persistence(s), [1.0, 0.0, 1.0])
    # never a member: both undefined
    z = pair_sums(np.zeros((4, 2), bool), np.arange(4.0), max_lag=1)
    assert np.isnan(persistence(z)).all() and np.isnan(autocorrelation(z)).all()


def test_correlation_strain_rules():
    g = np.array([0.0, 0.1, 0.2])
    assert e_folding_strain(g, [1.0, 0.5, 0.2]) == pytest.approx(0.1 + (0.5 - np.exp(-1)) * 0.1 / 0.3)
    assert np.isnan(e_folding_strain(g, [1.0, 0.8, 0.5]))  # stays above 1/e over the lags given
    assert np.isnan(e_folding_strain(g, [np.nan, np.nan, np.nan]))  # membership never varies
    assert e_folding_strain(g, [1.0, np.exp(-1), 0.0]) == pytest.approx(0.1)


def test_bad_input():
    with pytest.raises(InputFileError, match="increase"):
        membership_lifetimes(np.ones((3, 2), bool), [0, 0.1, 0.1])
    with pytest.raises(InputFileError, match="shape"):
        membership_lifetimes(np.ones((3, 2), bool), [0, 0.1])
