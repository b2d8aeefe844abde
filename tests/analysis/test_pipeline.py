"""The one analysis pipeline: backends supply primitives, the measure layer assembles, the
analysers compute only what they report, a new measure is one definition, plot(ax)."""
from __future__ import annotations

import h5py
import matplotlib
import numpy as np
import pytest

from analysis_helpers import graph_frame, random_frames
from shearnet.analysis import (MEASURES, CoreStress, Degrees, KCore, LargestCluster, MolloyReed,
                               NetworkAnalysis, NetworkResult, Series, analyze, measure)
from shearnet.analysis.backends import NumbaBackend
from shearnet.analysis.results import SERIES
from shearnet.errors import ConfigError, NotComputedError

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


class RecordingBackend(NumbaBackend):
    """numba, recording which primitives each call asked for."""

    name = "recording"

    def __init__(self):
        super().__init__(threads=1)
        self.asked = []

    def primitives(self, frames, needs, **kw):
        p = super().primitives(frames, needs, **kw)
        self.asked.append(set(needs))
        return p


@pytest.mark.parametrize("cls, needs", [
    (Degrees, set()), (MolloyReed, set()), (LargestCluster, {"components", "geometry"}),
    (KCore, {"components", "coreness", "core_clusters"}), (CoreStress, {"components", "coreness"}),
    (NetworkAnalysis, {"components", "coreness", "network_coreness", "core_clusters", "geometry"})])
def test_analysers_compute_only_what_they_report(cls, needs):
    be = RecordingBackend()
    a = cls(backend=be).compute(random_frames(n=60, T=2, seed=1))
    assert be.asked == [needs]
    computed = set(a.result.data)
    if cls is Degrees:
        assert "coreness" not in computed and "lcc_size" not in computed
        with pytest.raises(NotComputedError, match="coreness was not computed"):
            a.result.coreness
    for m in cls.measures or [m for m in MEASURES if MEASURES[m].default]:
        assert set(MEASURES[m].series) <= computed


def test_partial_measures_equal_the_full_analysis():
    fr = random_frames(n=150, T=5, seed=2)
    full = analyze(fr)
    for names in (["degree"], ["kcore"], ["core_clusters"], ["lcc_geometry"], ["core_stress", "molloy_reed"]):
        part = analyze(fr, measures=names)
        for name in part.data:
            np.testing.assert_array_equal(part.data[name], full.data[name], err_msg=name)


@pytest.fixture
def mean_coreness_measure():
    """A new measure, defined in one place (as docs/analysis.md shows); removed afterwards."""

    @measure("mean_coreness", needs=("coreness",), default=False,
             series={"mean_coreness": Series("mean coreness (1/N) sum_i k_i")})
    def _mean_coreness(p):
        return {"mean_coreness": p.coreness.mean(axis=1)}

    yield
    del MEASURES["mean_coreness"], SERIES["mean_coreness"]


def test_a_new_measure_is_one_definition(mean_coreness_measure, tmp_path):
    # a 4-clique (coreness 3) and a triangle (coreness 2, outside the LCC: 0)
    f = graph_frame(7, [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3), (4, 5), (5, 6), (4, 6)])
    assert "mean_coreness" not in analyze(f).data  # opt-in
    r = analyze([f, f], measures=["kcore", "mean_coreness"])
    np.testing.assert_allclose(r.mean_coreness, [12 / 7, 12 / 7], rtol=1e-15)
    with h5py.File(tmp_path / "a.h5", "w") as h5:
        r.write(h5)
        assert h5["analysis/mean_coreness"].attrs["description"] == "mean coreness (1/N) sum_i k_i"
        NetworkResult.read(h5).assert_equal(r)
    np.testing.assert_allclose(NetworkResult.concatenate([r, r]).mean_coreness, 12 / 7, rtol=1e-15)


def test_measure_registry_errors():
    with pytest.raises(ConfigError, match="registered twice"):
        measure("degree", series={"x_new": Series("")})(lambda p: {})
    with pytest.raises(ConfigError, match="already belong"):
        measure("another_z", series={"Z": Series("")})(lambda p: {})
    with pytest.raises(ConfigError, match="unknown primitive"):
        measure("rigid", needs=("pebbles",), series={"rigid": Series("")})(lambda p: {})
    assert "another_z" not in MEASURES and "rigid" not in MEASURES
    with pytest.raises(ConfigError, match="unknown measure.*available: frame, degree"):
        analyze(graph_frame(3, [(0, 1)]), measures=["degre"])


@pytest.mark.parametrize("cls, what", [(Degrees, "patches"), (MolloyReed, "lines"), (LargestCluster, "lines"),
                                       (KCore, "lines"), (CoreStress, "lines"), (NetworkAnalysis, "lines")])
def test_plot_draws_on_the_given_axis(cls, what):
    fr = random_frames(n=150, T=4, seed=3)
    a = cls().compute(fr)
    fig, ax = plt.subplots()
    try:
        assert a.plot(ax) is ax
        drawn = getattr(ax, what)
        if cls is Degrees:  # one bar per degree value
            assert len(drawn) == len(a.degree_distribution)
            np.testing.assert_allclose([b.get_height() for b in drawn], a.degree_distribution)
        elif cls in (KCore, NetworkAnalysis):  # one line of f_k per k, over the strain
            assert len(drawn) == a.f_k.shape[1]
            np.testing.assert_allclose(drawn[-1].get_ydata(), a.f_k[:, -1])
            np.testing.assert_allclose(drawn[-1].get_xdata(), fr.strain)
        elif cls is CoreStress:  # σ̄^k of the three stress parts against k
            assert len(drawn) == 3
        else:
            assert len(drawn) == 2
        assert ax.get_xlabel()
    finally:
        plt.close(fig)
