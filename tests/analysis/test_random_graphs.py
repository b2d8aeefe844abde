"""Erdős–Rényi anchors at N = 10^5 (fixed seeds), away from the thresholds."""
from __future__ import annotations


import numpy as np
import pytest

from analysis_helpers import er_edges, graph_frame
from shearnet.analysis import analyze
from shearnet.analysis.backends import get_backend

N = 100_000


def er(c, seed, backend="numba"):
    ei, ej = er_edges(N, c, seed)
    return analyze(graph_frame(N, np.column_stack([ei, ej])), get_backend(backend))


@pytest.mark.parametrize("seed", [11, 12])
@pytest.mark.parametrize("c, expect", [(1.5, 0.583), (2.0, 0.797)])
def test_giant_component(c, expect, seed):
    # S = 1 - exp(-c S)
    r = er(c, seed)
    assert r.lcc_fraction[0] == pytest.approx(expect, abs=0.006)
    assert r.Z[0] == pytest.approx(c, abs=1e-9)  # G(n, m) with m = c n / 2


@pytest.mark.parametrize("seed", [11, 12])
def test_no_giant_component_below_one(seed):
    r = er(0.5, seed)
    assert r.lcc_fraction[0] < 0.001


@pytest.mark.parametrize("seed", [11, 12])
def test_no_three_core_at_3_30(seed):
    r = er(3.30, seed)
    assert r.core_fraction[0, 2] > 0.8  # a big 2-core ...
    assert r.max_coreness[0] <= 2  # ... but no 3-core at all (threshold 3.351)


@pytest.mark.parametrize("seed", [11, 12])
def test_three_core_at_3_40(seed):
    # Pittel–Spencer–Wormald: 3-core ≈ 0.368 N at c = 3.40 (born at 3.351 with 0.268)
    r = er(3.40, seed)
    assert r.core_fraction[0, 3] == pytest.approx(0.368, abs=0.012)
    assert r.max_coreness[0] == 3
    assert r.n_core_clusters[0, 3] == 1  # one giant 3-core, no small ones


@pytest.mark.parametrize("seed", [11, 12])
def test_four_core_at_5_2(seed):
    r = er(5.2, seed)
    assert r.core_fraction[0, 4] == pytest.approx(0.529, abs=0.012)


@pytest.mark.parametrize("c", [0.5, 1.5, 3.4])
def test_printed_molloy_reed_is_twice_the_standard_on_er(c):
    # Poisson degrees: <Z^2> = c^2 + c, so 1 + <Z^2>/(2c - <Z^2>) = 2/(1-c) = 2 (1 + c^2/(c - c^2))
    r = er(c, 5)
    assert r.molloy_reed[0] / r.molloy_reed_standard[0] == pytest.approx(2.0, rel=0.02)
    assert r.molloy_reed_standard[0] == pytest.approx(1 / (1 - c), rel=0.05)


@pytest.mark.entry_points
def test_igraph_and_networkx_agree_at_1e5():
    import shearnet_igraph  # noqa: F401  (installed by `make`; a missing plugin is a failure)

    ref = er(3.40, 11)
    er(3.40, 11, "igraph").assert_equal(ref)
    er(3.40, 11, "networkx").assert_equal(ref)


def test_molloy_reed_crossing_finds_the_er_threshold():
    """Z_c estimator of the study (divergence of s, plots/data.py) on ER frames of mean degree
    0.5 … 1.5: 2Z − ⟨Z_i²⟩ = c(1 − c) changes sign at c = 1 (Molloy–Reed)."""
    from shearnet.plots.data import molloy_reed_crossing

    n = 20_000
    cs = np.repeat(np.linspace(0.5, 1.5, 21), 3)
    Z, den = [], []
    for k, c in enumerate(cs):
        ei, ej = er_edges(n, c, 100 + k)
        r = analyze(graph_frame(n, np.column_stack([ei, ej])), get_backend("numba"))
        Z.append(r.Z[0])
        den.append(2 * r.Z[0] - r.Z2[0])
    zc = molloy_reed_crossing(np.array(Z), np.array(den), dz=0.05)
    assert zc == pytest.approx(1.0, abs=0.03)
    # no crossing in a subcritical set
    sub = np.array(Z) < 0.9
    assert np.isnan(molloy_reed_crossing(np.array(Z)[sub], np.array(den)[sub], dz=0.05))
