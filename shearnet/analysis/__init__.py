"""Frictional contact network analysis (paper §III–IV).

Backends (``numba`` default, ``networkx``, plugin ``igraph``) supply graph primitives —
degrees, components, coreness, k-core clusters, Lees–Edwards geometry — and one measure layer
(:mod:`.measures`) assembles every result from them: degrees, Molloy–Reed susceptibility,
the largest cluster and its percolation, k-cores, stress by core; then run statistics under
one averaging rule (:mod:`.run`) and sweep measures. freud-style analysers (:mod:`.analyzers`)
compute only what they report. See ``docs/analysis.md``.
"""
from __future__ import annotations

from .analyzers import (CoreStress, Degrees, KCore, LargestCluster, MolloyReed, NetworkAnalysis,
                        degree_distribution)
from .backends import GraphBackend, NetworkxBackend, NumbaBackend, Primitives, get_backend
from .frames import FRICTIONAL_STATES, Frame, Frames
from .measures import MEASURES, Measure, analyze, measure
from .online import NetworkAnalysisWriter, OnlineNetworkAnalysis
from .results import NetworkResult, Series
from .run import DISCARD_STRAIN, RunStatistics, averaging_start, run_summary

__all__ = [
    "Frame", "Frames", "FRICTIONAL_STATES", "GraphBackend", "NumbaBackend", "NetworkxBackend", "Primitives",
    "get_backend", "Degrees", "MolloyReed", "LargestCluster", "KCore", "CoreStress", "NetworkAnalysis",
    "NetworkAnalysisWriter", "OnlineNetworkAnalysis", "NetworkResult", "Series", "Measure", "MEASURES",
    "measure", "RunStatistics", "DISCARD_STRAIN", "averaging_start", "run_summary", "degree_distribution",
    "analyze", "register",
]


def register(registry) -> None:
    """Add the built-in graph backends to a plugin registry (a new measure is registered with
    :func:`measure`, not by name in the registry)."""
    for cls in (NumbaBackend, NetworkxBackend):
        registry.add("graph_backend", cls)
