"""The paper's figures from a sweep folder: ``shearnet figures SWEEP_DIR --out FIGDIR``.

:mod:`shearnet.plots.data` computes the plotted numbers, :mod:`shearnet.plots.figures` draws
them (matplotlib, Agg backend).
"""
