"""Frictional contact network analysis (paper §III–IV).

Degrees, connected components and percolation through the Lees–Edwards images,
Molloy–Reed susceptibility, k-core decomposition within the largest component, stress by
core, run statistics and sweep measures; backends ``numba`` (default), ``networkx`` and
(plugin shearnet-igraph) ``igraph``. See ``docs/analysis.md``.
"""
from __future__ import annotations

from .backends import GraphBackend, NetworkxBackend, NumbaBackend, get_backend
from .frames import FRICTIONAL_STATES, Frame, Frames
from .measures import (ANALYZERS, CoreStress, Degrees, KCore, LargestCluster, MolloyReed,
                       NetworkAnalysis, NetworkAnalysisWriter, degree_distribution)
from .results import NetworkResult
from .run import RunStatistics

__all__ = [
    "Frame", "Frames", "FRICTIONAL_STATES", "GraphBackend", "NumbaBackend", "NetworkxBackend",
    "get_backend", "Degrees", "MolloyReed", "LargestCluster", "KCore", "CoreStress",
    "NetworkAnalysis", "NetworkAnalysisWriter", "NetworkResult", "RunStatistics",
    "degree_distribution", "analyze", "register",
]


def analyze(frames, backend: str = "numba", coreness_scope: str = "lcc") -> NetworkResult:
    """Every measure of a run (or frame) as a :class:`NetworkResult`."""
    return get_backend(backend).analyze(frames, lcc_only=coreness_scope == "lcc")


def register(registry) -> None:
    """Add the built-in graph backends and the analysers to a plugin registry."""
    for cls in (NumbaBackend, NetworkxBackend):
        registry.add("graph_backend", cls)
    for cls in ANALYZERS:
        registry.add("analyzer", cls)
