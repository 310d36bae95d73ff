"""Where methods fail: maps of the analytic model's error, of the BEM's resolution needs, and of the
surrogate's held-out error against its own uncertainty.

Units contract
--------------
Pull-off forces ``F_c`` in units of ``3 pi R w`` (positive; JKR smooth sphere 1/2), dissipated
energies ``W_d`` in units of ``3 pi w c_r^2``; scenes ``(xi1, xi2, mu)`` dimensionless
(:mod:`solver.params`), ``delta_max`` in ``c_r^2 / R``.  Errors and changes are relative,
``|a - b| / |b|``.  Contact fractions are the share of the disc inside the contact radius where
the surfaces are within the repulsive range (:func:`solver.system.axisym.contact_measures`); 1 is full contact.
Predicted costs are seconds on one thread.

Three maps
----------
(a) :func:`analytic_error_map`: ``|F_c,Guduru - F_c,BEM| / F_c,BEM`` over ``(xi1, xi2)`` at one
    ``mu``, with the flags of the monotonicity (12) and jump-to-contact (13) conditions, and the
    BEM's contact fraction at ``delta_max`` marking where the contact is partial.
    :func:`analytic_verdict` checks one scene: Guduru's validity flag against the BEM's contact.
(b) :func:`refinement_map`: the relative change of ``F_c`` and ``W_d`` between ``refine = 1`` (the
    automatic settings) or ``refine = 0.5`` (the sweep presets' cheap setting) and ``refine = 2``
    over ``(mu, xi1)``, and the predicted cost of the automatic settings (:func:`predicted_cost`,
    a power law fitted to the map's own runs; over a wider range :func:`cost_map`).
(c) :func:`surrogate_holdout`: the surrogate at held-out scenes against fresh BEM runs, as
    z-scores in the GP's own (log) space, with its extrapolation flag.

The numbers only: :mod:`study.plots.failure_maps` draws the three maps.

One module a map (:mod:`~study.failure_maps.analytic`, :mod:`~study.failure_maps.resolution`,
:mod:`~study.failure_maps.surrogate`) and what they share (:mod:`~study.failure_maps.common`);
every public name is importable from here, as before the split.
"""

from study.failure_maps.analytic import (
    AnalyticMap,
    Verdict,
    analytic_error_map,
    analytic_verdict,
    contact_fraction_at_max,
)
from study.failure_maps.common import (
    DEFAULT_MU,
    DEFAULT_XI1,
    DEFAULT_XI2,
    FULL_CONTACT,
    REFINE_TOL,
    UNDER_RESOLVED,
)
from study.failure_maps.resolution import (
    CostMap,
    CostModel,
    RefinementMap,
    cost_map,
    fit_cost_model,
    predicted_cost,
    predicted_size,
    refinement_map,
)
from study.failure_maps.surrogate import Holdout, surrogate_holdout

__all__ = [
    "DEFAULT_MU",
    "DEFAULT_XI1",
    "DEFAULT_XI2",
    "FULL_CONTACT",
    "REFINE_TOL",
    "UNDER_RESOLVED",
    "AnalyticMap",
    "CostMap",
    "CostModel",
    "Holdout",
    "RefinementMap",
    "Verdict",
    "analytic_error_map",
    "analytic_verdict",
    "contact_fraction_at_max",
    "cost_map",
    "fit_cost_model",
    "predicted_cost",
    "predicted_size",
    "refinement_map",
    "surrogate_holdout",
]
