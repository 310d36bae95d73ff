"""``fit_curve``: from a measured indentation record to w and E*, with the model the data need.

Units contract: SI in and out (:mod:`study.fit_curve.model`).

Model no more than the data need: the zero-range closed form first (JKR for a smooth sphere,
Guduru's where his solution holds, :func:`solver.reference.guduru_validity`); the BEM only where
conditions (12) and (13) both fail for the fitted ripple, where the closed form's misfit lies more
than :data:`MISFIT_LIMIT` times above the record's noise, or for a one-directional waviness (no
closed form). Each model tried is reported with its cost and misfit. The noise is the scatter of
the separated rows before the jump-in and after the detachment (no model needed there: the rms
of their successive differences over sqrt 2), floored at :data:`NOISE_FLOOR` of
the load range. A closed-form fit that is kept has its finite-range bias at the stated spacing
measured through the BEM and removed, or bounded (:mod:`study.fit_curve.finite_range`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver.params import RANGES, check_value
from solver.reference import guduru_validity
from solver.status import (
    FIT_GUDURU_INVALID,
    FIT_MISFIT,
    FIT_NOT_CONVERGED,
    FIT_NOT_IDENTIFIABLE,
    Flag,
)
from study.fit_curve.checks import MISFIT_LIMIT, NOISE_FLOOR, check, noise_level
from study.fit_curve.closed_form import StageFit, fit_closed_form
from study.fit_curve.data import Measurement, read_csv
from study.fit_curve.lsq import INTERVAL_METHOD, STOPPED
from study.fit_curve.model import DEFAULT_SPACING_M, NAMES, UNITS, Geometry, Unknowns
from study.fit_curve.start import first_guess

__all__ = ["MISFIT_LIMIT", "NOISE_FLOOR", "CurveFit", "fit_curve"]

#: The models a fit may be asked for.
MODELS = ("auto", "closed", "bem")


@dataclass
class CurveFit:
    """What ``fit_curve`` found: each unknown with its 95% interval, the misfit, the model used
    and why, every model tried with its cost, the fitted jumps, and the warnings.

    ``converged`` False: the numbers are NaN (never reported as valid) and ``message`` says why.
    """

    model: str
    reason: str
    parameters: dict
    misfit: dict
    converged: bool
    message: str
    stages: list
    jumps: list
    warnings: list
    geometry: dict
    interval_method: str = INTERVAL_METHOD
    data: Measurement | None = field(default=None, repr=False)
    fit: StageFit | None = field(default=None, repr=False)

    def value(self, name: str) -> float:
        return self.parameters[name]["value"]

    def to_dict(self) -> dict:
        """JSON-ready (no curves)."""
        return {
            "model": self.model,
            "reason": self.reason,
            "converged": self.converged,
            "message": self.message,
            "parameters": self.parameters,
            "interval_method": self.interval_method,
            "misfit": self.misfit,
            "stages": self.stages,
            "jumps": self.jumps,
            "warnings": [Flag.from_any(w).to_dict() for w in self.warnings],
            "geometry": self.geometry,
        }


def _stage_record(s: StageFit, noise: float) -> dict:
    return {
        "model": s.model,
        "converged": s.converged,
        "cost_s": s.cost_s,
        "rms_n": s.rms_n,
        "misfit_over_noise": s.rms_n / noise,
        "message": s.message,
        **{
            k: s.extra[k]
            for k in ("xi1", "xi2", "mu", "n_bem_runs", "bem_time_s", "contact_radius_weight")
            if k in s.extra
        },
    }


def _parameters(s: StageFit, unk: Unknowns) -> dict:
    out = {}
    for n in NAMES:
        if n not in s.values:
            continue
        lo, hi = s.intervals.get(n, (None, None))
        free = n in s.free
        out[n] = {
            "value": s.values[n] if s.converged else math.nan,
            "low": lo if free and s.converged else None,
            "high": hi if free and s.converged else None,
            "unit": UNITS[n],
            "free": free,
        }
    return out


def fit_curve(
    data: Measurement | str | Path,
    radius_m: float,
    amplitude_m: float = 0.0,
    wavelength_m: float = math.inf,
    surface: str = "concentric",
    spacing_m: float = DEFAULT_SPACING_M,
    compliance_m_per_n: float = 0.0,
    free_compliance: bool = False,
    free_spacing: bool = False,
    model: str = "auto",
    mu_cap: bool = True,
    **units,
) -> CurveFit:
    """Fit w, E*, the displacement zero and the load offset (and, if asked, the stage
    compliance) to a measured record (module docstring).

    Parameters
    ----------
    data : Measurement, or the path of a CSV (:func:`study.fit_curve.data.read_csv`; ``units``
        passes its ``displacement_unit``, ``load_unit``, ``radius_unit``)
    radius_m, amplitude_m, wavelength_m : float
        Sphere radius; ripple amplitude (signed, negative a central trough) and wavelength
        (``amplitude_m = 0`` or ``wavelength_m = inf``: a smooth sphere).
    surface : "concentric" or "waviness"
    spacing_m : float
        The LJ spacing (enters only the BEM, through mu).
    compliance_m_per_n, free_compliance :
        The stage compliance 1/K (fixed at this value, or its start when free).
    free_spacing : bool
        Fit the LJ spacing too (``spacing_m`` its start). It enters only mu, so only the BEM can
        tell it: on the closed form's path, and where the best mu runs to the cap, the output's
        ``spacing`` says "not identifiable" and gives no interval.
    model : "auto", "closed" or "bem"
        ``auto`` chooses (module docstring); the others force one.
    mu_cap : bool
        On the BEM path, a mu beyond the BEM's range is capped by the JKR-limit extrapolation
        (:func:`study.fit_curve.bem.cap_mu`); False refuses such a record instead.

    Examples
    --------
    A JKR record made from the closed form, 1% load noise (~2 s):

    >>> from study.fit_curve.synthetic import closed_form_record
    >>> m = closed_form_record(Geometry(1e-3), w=0.05, e=1e6, noise=0.01, seed=3)
    >>> fit = fit_curve(m, radius_m=1e-3)
    >>> fit.model, abs(fit.value("w") / 0.05 - 1) < 0.01, abs(fit.value("E") / 1e6 - 1) < 0.01
    ('jkr', True, True)
    """
    if model not in MODELS:
        raise ValueError(f"model = {model!r}: allowed {', '.join(MODELS)}")
    geom = Geometry(radius_m, amplitude_m, wavelength_m, surface, spacing_m)
    if surface == "waviness" and model == "closed":
        raise ValueError(
            "model = 'closed' with surface = 'waviness': Guduru's closed form is for concentric "
            "ripples; use model = 'auto' or 'bem' (the 2D BEM)"
        )
    m = data if isinstance(data, Measurement) else read_csv(data, **units)
    warnings: list = list(check(m, radius_m))
    compliance = check_compliance(compliance_m_per_n)
    guess = dict(first_guess(m, geom), compliance=compliance)
    free = {"w", "E", "z0", "f0"} | ({"compliance"} if free_compliance else set())
    unk = Unknowns(guess, free=free, z_scale=float(np.ptp(m.z)), f_scale=float(np.ptp(m.f)))
    noise = noise_level(m)
    stages, chosen, reason = [], None, ""
    closed = None
    if surface == "waviness":
        reason = "one-directional waviness: no closed form (Guduru's is for concentric ripples)"
    elif model in ("auto", "closed"):
        closed = fit_closed_form(m, geom, unk)
        stages.append(_stage_record(closed, noise))
        v = guduru_validity(*_ripple(closed))
        ratio = closed.rms_n / noise
        if model == "closed":
            chosen, reason = closed, "closed form requested (model = closed)"
        elif not closed.converged and closed.message.startswith(STOPPED):
            reason = (
                f"the closed form cannot explain it: every start's misfit settled far above "
                f"the noise (best {ratio:.1f} times it; {closed.message})"
            )
            warnings.append(Flag(FIT_MISFIT, reason))
        elif not closed.converged:
            reason = f"the closed form's fit did not converge ({closed.message})"
        elif not v.valid:
            reason = f"the closed form cannot explain it: {v.reason}"
            warnings.append(Flag(FIT_GUDURU_INVALID, reason))
        elif ratio > MISFIT_LIMIT:
            reason = (
                f"the closed form cannot explain it: its rms misfit is {ratio:.1f} times the "
                f"noise (limit {MISFIT_LIMIT:g})"
            )
            warnings.append(Flag(FIT_MISFIT, reason))
        else:
            chosen = closed
            reason = (
                f"closed form ({'JKR' if geom.smooth else 'Guduru'}): "
                f"{'smooth sphere' if geom.smooth else v.reason}; rms misfit {ratio:.2f} of the noise"
            )
    if chosen is not None and chosen.converged:
        from study.fit_curve.finite_range import correct_finite_range

        chosen, said, flags = correct_finite_range(m, geom, chosen, unk)
        stages.append(said | {"misfit_over_noise": chosen.rms_n / noise})
        warnings.extend(flags)
        reason = f"{reason}; {said['message']}"
    if chosen is None:
        chosen, why_mu = _bem(m, geom, unk, closed, mu_cap, warnings, compliance, free_spacing)
        stages.append(_stage_record(chosen, noise) | {"mu_statement": why_mu})
        reason = f"{reason}; BEM at {why_mu}" if reason else f"BEM requested; {why_mu}"
    if not chosen.converged:
        warnings.append(Flag(FIT_NOT_CONVERGED, f"{chosen.model} fit: {chosen.message}"))
    parameters = _parameters(chosen, unk) | _spacing(chosen, geom, free_spacing)
    if free_spacing and not parameters["spacing"].get("identifiable", False):
        warnings.append(Flag(FIT_NOT_IDENTIFIABLE, f"spacing: {parameters['spacing'].get('note')}"))
    return CurveFit(
        model=chosen.model,
        reason=reason,
        parameters=parameters,
        misfit={
            "rms_n": chosen.rms_n,
            "noise_n": noise,
            "misfit_over_noise": chosen.rms_n / noise,
            "noise_from": "the separated rows (rms successive difference / sqrt 2)",
        },
        converged=chosen.converged,
        message=chosen.message,
        stages=stages,
        jumps=chosen.extra.get("jumps", []) if chosen.converged else [],
        warnings=warnings,
        geometry=geom.to_dict(),
        data=m,
        fit=chosen,
    )


def check_compliance(value: float) -> float:
    """The stage compliance 1/K in m/N, checked (>= 0, finite).

    Examples
    --------
    >>> check_compliance(-1.0)
    Traceback (most recent call last):
        ...
    ValueError: compliance = -1 is outside the allowed range [0, inf)
    """
    return check_value("compliance", value, 0.0, math.inf, hi_in=False)


def _ripple(s: StageFit) -> tuple[float, float]:
    xi1, xi2 = s.extra.get("xi1", 0.0), s.extra.get("xi2", 0.0)
    return min(xi1, RANGES["xi1"][1]), float(np.clip(xi2, *RANGES["xi2"][:2]))


def _spacing(s: StageFit, geom: Geometry, free: bool) -> dict:
    """The free LJ spacing's entry of the parameters (none where it is held)."""
    if not free:
        return {}
    out = {"value": geom.spacing_m, "low": None, "high": None, "unit": "m", "free": True}
    if s.model != "bem":
        out.update(identifiable=False, note="not identifiable: the zero-range closed form "
                   "explains the record and no range enters it (the value is the stated start)")  # fmt: skip
    else:
        out.update(s.extra.get("spacing", {}))
    if not s.converged:
        out.update(value=math.nan, low=None, high=None)
    return {"spacing": out}


def _bem(m, geom, unk, closed, mu_cap, warnings, compliance, free_spacing):
    from study.fit_curve.bem import cap_mu
    from study.fit_curve.bem_fit import fit_bem

    # the first guesses start the BEM's search (the zero where the record jumps in), which
    # also covers the closed form's ratio w / E*; the compliance starts at its stated value
    other = closed.values if closed is not None and closed.converged else None
    unk.values = dict(first_guess(m, geom), compliance=compliance)
    v = unk.values
    p = geom.physical(v["w"], v["E"])
    mu_hi = RANGES["mu"][1]
    if p.mu <= mu_hi:
        fit = fit_bem(m, geom, unk, None, other, free_spacing)
        mu = fit.extra.get("mu", math.nan)
        if free_spacing:
            return fit, f"mu = {mu:.3g} fitted with the spacing (started from {geom.spacing_m:g} m)"
        return fit, (
            f"mu = {mu:.3g} from the stated spacing {geom.spacing_m:g} m and the fitted w / E* "
            f"(inside the BEM's range, no cap)"
        )
    if not mu_cap:
        raise ValueError(
            f"spacing: mu = {p.mu:.3g} from the stated spacing lies beyond the BEM's (0, "
            f"{mu_hi:g}]; allow the cap (mu_cap = True) or state a larger spacing"
        )
    mu, said, flags = cap_mu(p.xi1, p.xi2, geom.surface)
    warnings.extend(flags)
    if free_spacing:
        said = f"{said}; the free spacing's mu searched up to it"
    return fit_bem(m, geom, unk, mu, other, free_spacing), said
