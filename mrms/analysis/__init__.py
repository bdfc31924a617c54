"""Analysis of results: the standard figures of a run.

:func:`plot_result` writes them (``mrms plot DIR`` from the shell); the
``figure_*`` functions of :mod:`mrms.analysis.plots` return single figures.
matplotlib is imported only when a figure is made.
"""

from mrms.analysis.plots import FIGURES, FORMATS, plot_result

__all__ = ["FIGURES", "FORMATS", "plot_result"]
