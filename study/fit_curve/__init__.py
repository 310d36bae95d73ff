"""Fitting a measured indentation record: from load and stage displacement to the work of
adhesion w and the modulus E* (``ripple fit-curve``, docs/fit-curve.md).

Units contract: SI in and out (metres, newtons, pascals, J/m^2); Guduru units inside the models
(:mod:`solver.reference`). One job a module: :mod:`~study.fit_curve.data` reads the record,
:mod:`~study.fit_curve.checks` refuses bad ones, :mod:`~study.fit_curve.model` holds the geometry
and the unknowns, :mod:`~study.fit_curve.start` the first guesses,
:mod:`~study.fit_curve.branches` puts rows on Guduru's branches, :mod:`~study.fit_curve.lsq` the
least squares and intervals, :mod:`~study.fit_curve.closed_form` and
:mod:`~study.fit_curve.bem_fit` the two fits (:mod:`~study.fit_curve.bem` the BEM's runs at the
record's rows and the capped mu), :mod:`~study.fit_curve.finite_range` the closed form's bias at
the stated spacing, :mod:`~study.fit_curve.fit` chooses between them,
:mod:`~study.fit_curve.synthetic` makes records from the solver.
"""
