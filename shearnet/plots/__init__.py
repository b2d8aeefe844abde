"""Figures: the paper's figures from a sweep folder (``shearnet figures SWEEP_DIR --out FIGDIR``)
and one sheet for one run (``shearnet plot RUN.h5``, :func:`plot_run`).

:mod:`shearnet.plots.data` computes the plotted numbers, :mod:`shearnet.plots.figures` draws
them (matplotlib, Agg backend); :mod:`shearnet.plots.run` is the single-run sheet.
"""
from __future__ import annotations

__all__ = ["plot_run"]


def __getattr__(name: str):
    # matplotlib is imported only when a figure is asked for: the CLI imports this package
    # to register its subcommands at every start (PEP 562 module attribute)
    if name == "plot_run":
        from .run import plot_run

        return plot_run
    raise AttributeError(f"module 'shearnet.plots' has no attribute {name!r}")
