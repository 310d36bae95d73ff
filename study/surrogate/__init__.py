"""Gaussian-process surrogate of a sweep store: fit, validate, export to JSON, load, query, refine.

Units contract: inputs ``xi1``, ``xi2``, ``mu`` dimensionless; ``F_c`` in 3 pi R w, ``W_d`` in
3 pi w c_r^2, ``s = ln(F_c / F_c,smooth(mu))`` dimensionless (see :mod:`study.surrogate.model`).

One job a module:

* :mod:`~study.surrogate.inputs`: the inputs' map to the unit cube (:class:`InputSpec`);
* :mod:`~study.surrogate.transforms`: the target transforms, one table (numpy only);
* :mod:`~study.surrogate.kernels`: the kernels (:class:`LinearFactor`, the default and regime
  kernels) and their JSON spec;
* :mod:`~study.surrogate.gpr`: one GP: build, fit with its warning signs, refit
  (:class:`ScaleOnlyGPR`);
* :mod:`~study.surrogate.model`: :class:`Surrogate`, :class:`Prediction`, :class:`SmoothTable`;
* :mod:`~study.surrogate.fit`: fitting to a store, a Dataset or arrays;
* :mod:`~study.surrogate.training`: what a store gives the fit (usable points, smooth table,
  the prior that applies);
* :mod:`~study.surrogate.validation`: k-fold cross-validation;
* :mod:`~study.surrogate.io`: the versioned JSON model file;
* :mod:`~study.surrogate.report`: the validation report;
* :mod:`~study.surrogate.prior`: the physics prior, Guduru's cycle tabulated (numpy only), and
  :mod:`~study.surrogate.prior_fit`: the residual GPs' fit with the prior's coefficients;
* :mod:`~study.surrogate.physical`: SI scenes in, newtons and joules out;
* :mod:`~study.surrogate.eval`: the pure-numpy evaluator of a model file, its kernel tree in
  :mod:`~study.surrogate.eval_kernels`, its checks of a file in :mod:`~study.surrogate.eval_check`;
* :mod:`~study.surrogate.active`: adaptive sampling of the regime boundary.

The public names below are exported lazily (PEP 562), so that ``import study.surrogate.eval``
imports neither scikit-learn nor scipy: ``from study.surrogate import load`` imports only what
``load`` needs.
"""

from __future__ import annotations

from study._lazy import lazy_exports

#: public name -> submodule that defines it
_EXPORTS = {
    "INPUTS": "inputs",
    "InputSpec": "inputs",
    "TARGETS": "transforms",
    "LinearFactor": "kernels",
    "S_LENGTH_SCALE_MIN": "kernels",
    "default_kernel": "kernels",
    "kernel_from_spec": "kernels",
    "kernel_to_spec": "kernels",
    "regime_kernel": "kernels",
    "ScaleOnlyGPR": "gpr",
    "gp_normalisation": "gpr",
    "refit_fixed": "gpr",
    "Z95": "model",
    "Prediction": "model",
    "SmoothTable": "model",
    "Surrogate": "model",
    "DEFAULT_FOLDS": "fit",
    "DEFAULT_RESTARTS": "fit",
    "DEFAULT_SEED": "fit",
    "fit_arrays": "fit",
    "fit_dataset": "fit",
    "fit_store": "fit",
    "training_arrays": "training",
    "choose_prior": "training",
    "S_TIE": "validation",
    "READABLE_VERSIONS": "io",
    "SCHEMA_NAME": "io",
    "SCHEMA_VERSION": "io",
    "from_json": "io",
    "load": "io",
    "format_report": "report",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
