"""Every figure of the package, in one place; the analysis modules return numbers, these draw them.

* :mod:`study.plots.run`: one run's F-Delta curve and pressures (``ripple run --plot``).
* :mod:`study.plots.phase`: the surrogate's phase diagram (``ripple phase-diagram``), with
  Guduru's boundary (numbers: :mod:`study.phase`).
* :mod:`study.plots.failure_maps`: where methods fail, maps (a)-(c) (numbers:
  :mod:`study.failure_maps`).
* :mod:`study.plots.work_precision`: the speed-accuracy chart (``ripple bench accuracy``; numbers:
  :mod:`study.accuracy`).
* :mod:`study.plots._axes`: the Agg backend, plain-number log ticks, cell edges.

Units contract: each module draws in the units of the numbers it is given (see the module).

Figures are written to files with matplotlib's Agg backend.  The names below are exported lazily:
``import study.plots`` alone does not import matplotlib.
"""

from __future__ import annotations

from study._lazy import lazy_exports

#: public name -> the module that defines it
_EXPORTS = {
    **dict.fromkeys(("plot_force_curve", "plot_pressures", "run_figure", "save_run_figure"), "run"),
    **dict.fromkeys(
        (
            "GUDURU_COLOR",
            "GUDURU_INVALID_HATCH",
            "draw_guduru_boundary",
            "phase_figure",
            "plot_phase_diagram",
        ),
        "phase",
    ),
    **dict.fromkeys(
        ("plot_analytic_map", "plot_refinement_map", "plot_surrogate_holdout"), "failure_maps"
    ),
    **dict.fromkeys(("plot_work_precision", "work_precision_figure"), "work_precision"),
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
