"""Sweeps: a φ × γ̇ × seed grid of runs (simulation + network analysis) on Dask.

    shearnet sweep SWEEP.toml [--out DIR] [--workers N] [--scheduler ADDRESS]

See :mod:`shearnet.sweep.spec` for the sweep file and ``docs/study.md`` for the study.
"""
from __future__ import annotations

from .averages import PointData, averages_of, load_point, point_averages
from .driver import Index, read_index, run_sweep
from .spec import Point, SweepSpec, expand, load_sweep, point_id

__all__ = ["Point", "SweepSpec", "expand", "load_sweep", "point_id", "run_sweep", "read_index", "Index",
           "PointData", "load_point", "point_averages", "averages_of"]
