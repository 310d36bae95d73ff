"""Where a fit starts: first guesses of w, E*, the displacement zero and the load offset, read off
the record with the smooth sphere's (JKR's) closed form.

Units contract: SI in and out (:mod:`study.fit_curve.model`).

* load offset ``f0``: the separated start of the approach (:func:`study.fit_curve.checks.baseline`);
* displacement zero ``z0``: where the approach's load first leaves the baseline (a zero-range
  contact jumps in at ``delta = 0``);
* ``w``: the deepest adhesive dip on the retraction, JKR's ``(3/2) pi R w`` under displacement
  control;
* ``E*``: the JKR modulus that puts the deepest row's load at its indentation.

Ripples move the dip (Guduru's A2 pulls off 1.3 times harder): the closed-form fit widens these
guesses by a grid search before the least squares (:mod:`study.fit_curve.closed_form`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from solver.reference import jkr_delta, jkr_force
from study.fit_curve.checks import baseline, contact_rows
from study.fit_curve.data import Measurement
from study.fit_curve.model import Geometry

__all__ = ["first_guess"]

#: Moduli (Pa) the JKR estimate of E* is looked for between: gels to metals.
E_BRACKET = (1e2, 1e13)


def first_guess(m: Measurement, geom: Geometry) -> dict:
    """First guesses of ``w, E, z0, f0`` (SI) with ``compliance = 0``.

    Examples
    --------
    A JKR record made from the closed form (w = 0.05 J/m^2, E* = 1 MPa, R = 1 mm):

    >>> from study.fit_curve.synthetic import closed_form_record
    >>> m = closed_form_record(Geometry(1e-3), w=0.05, e=1e6, z0=0.0, n=400)
    >>> g = first_guess(m, Geometry(1e-3))
    >>> round(g["w"], 3), round(g["E"] / 1e6, 1)
    (0.05, 1.0)
    """
    f0, _ = baseline(m)
    on = np.nonzero(contact_rows(m)[m.approach_slice])[0]
    i = int(on[0]) if on.size else m.n_approach - 1
    z0 = float(m.z[i - 1] + m.z[i]) / 2.0 if i > 0 else float(m.z[0])
    dip = max(f0 - float(np.min(m.f[m.retraction_slice])), 1e-300)
    w = 2.0 * dip / (3.0 * math.pi * geom.radius_m)
    k = int(np.argmax(m.z))
    z_top, f_top = float(m.z[k]) - z0, float(m.f[k]) - f0

    def excess(log_e: float) -> float:
        p = geom.physical(w, math.exp(log_e))
        level = z_top / p.delta_unit_m
        # the contact radius of JKR's stable branch at that approach (Delta grows with C there)
        c = optimize.brentq(lambda x: float(jkr_delta(x)) - level, 18 ** (-1 / 3), 1e4)
        return float(jkr_force(c)) * p.force_unit_n - f_top

    lo, hi = (math.log(x) for x in E_BRACKET)
    try:
        e = math.exp(optimize.brentq(excess, lo, hi, xtol=1e-6))
    except ValueError:
        e = math.sqrt(E_BRACKET[0] * E_BRACKET[1])
    return {"w": w, "E": e, "z0": z0, "f0": f0, "compliance": 0.0}
