"""The surrogate for a caller with physical inputs: SI scene in, newtons and joules out, and which
model applies where the surrogate's box ends (numpy only, for ``ripple query --si``).

Units contract
--------------
In: sphere radius ``R`` (m), combined modulus ``E*`` (Pa), work of adhesion ``w`` (J/m^2), the
Lennard-Jones equilibrium spacing ``eps`` (m), ripple amplitude ``A`` (m, signed: negative is a
central trough), ripple wavelength ``lambda`` (m, ``inf`` for a smooth sphere) and optionally the
deepest approach ``delta_max`` (m).  The conversions are :class:`solver.params.PhysicalScene`'s:
``mu = (R w^2 / (E*^2 eps^3))^(1/3)``, ``c_r = (9 pi R^2 w / (4 E*))^(1/3)``, ``xi1 = 2 pi c_r /
lambda``, ``xi2 = 3 pi A R / (4 c_r^2)``, ``Delta_max = delta_max R / c_r^2``.  Out: the
dimensionless scene, the model's answer in its units (``F_c`` in 3 pi R w, ``W_d`` in
3 pi w c_r^2) and ``pull_off_force_newton = F_c 3 pi R w`` (N), ``dissipated_energy_joule =
W_d 3 pi w c_r^2`` (J), with their 95% intervals.
"""

from __future__ import annotations

import dataclasses
import math

from solver.params import RANGES, PhysicalScene, jump_to_contact, monotonicity
from study.surrogate import eval as ev

__all__ = ["JKR_MU", "SI_KEYS", "applicable_model", "si_record"]

#: The SI inputs: JSON-lines key / CSV column -> PhysicalScene field.  ``delta_max_m`` is optional.
SI_KEYS = {
    "radius": "radius_m",
    "modulus": "modulus_pa",
    "work_of_adhesion": "work_of_adhesion_j_m2",
    "eps": "spacing_m",
    "amplitude": "amplitude_m",
    "wavelength": "wavelength_m",
}
#: From this mu on, Guduru's zero-range (JKR-limit) solution stands in for the BEM where it is
#: valid: at mu = 10 the BEM's F_c is within 3% of his wherever (12) or (13) holds (the jkr
#: preset's 24 rippled points, README "Phase diagram at mu = 10"), at mu = 20 the smooth sphere
#: is 0.19% above JKR's 1/2 (docs/jkr-side.md).
JKR_MU = 10.0


def applicable_model(xi1: float, xi2: float, mu: float, mu_box: tuple[float, float]) -> dict:
    """Which model answers the scene when its ``mu`` lies outside the surrogate's box.

    Returns ``{"model": "surrogate" | "guduru" | "bem" | "none", "command": str | None,
    "note": str}``: ``guduru`` (the analytic JKR limit, ``ripple analytic``) above the box where
    ``mu >= JKR_MU`` and Guduru's solution is valid (the failure maps' a-priori test, conditions
    (12) or (13) of :mod:`solver.params`; :func:`study.failure_maps.analytic_verdict` adds the
    BEM's contact check), ``bem`` (``ripple run``) inside the solver's range otherwise, ``none``
    beyond it where Guduru's solution is not valid either.

    Examples
    --------
    Inside the model's mu box the surrogate answers:

    >>> applicable_model(5.0, 0.1, 1.5, (1.0, 2.0))["model"]
    'surrogate'
    """
    lo, hi = mu_box
    if lo <= mu <= hi:
        return {"model": "surrogate", "command": None, "note": ""}
    ripple = f"--xi1 {xi1:.6g} --xi2 {xi2:.6g}"
    m, j = monotonicity(xi1, xi2), jump_to_contact(xi1, xi2)
    valid = m.holds or j.holds
    mu_max = RANGES["mu"][1]
    where = f"mu = {mu:.4g} is {'above' if mu > hi else 'below'} the model's box [{lo:g}, {hi:g}]"
    if mu > hi and mu >= JKR_MU and valid:
        why = "(12) monotonic gap" if m.holds else "(13) the troughs jump into contact"
        return {
            "model": "guduru",
            "command": f"ripple analytic {ripple}",
            "note": f"{where}; the analytic JKR limit applies (Guduru's solution is valid here: "
            f"{why}; within 3% of the BEM's F_c at mu >= {JKR_MU:g}; the failure maps also ask "
            "the BEM for full contact)",
        }
    if mu <= mu_max:
        return {
            "model": "bem",
            "command": f"ripple run {ripple} --mu {mu:.6g}",
            "note": f"{where}; the BEM applies (solve the scene)",
        }
    return {
        "model": "none",
        "command": None,
        "note": f"{where} and the solver's range (mu <= {mu_max:g}), and Guduru's solution is "
        "not valid for this ripple (neither (12) nor (13) holds): extrapolate BEM runs in mu "
        "(study.jkr_limit.extrapolate_mu)",
    }


def _scene(phys: PhysicalScene, delta_max: float):
    """The dimensionless scene; above the solver's mu range (which Scene refuses) the ripple's
    xi1, xi2, which do not depend on eps, from the same scene at a spacing that gives mu = 10."""
    if phys.mu <= RANGES["mu"][1]:
        return phys.scene(delta_max=delta_max), phys.mu
    at10 = dataclasses.replace(phys, spacing_m=phys.spacing_m * phys.mu / JKR_MU)
    return at10.scene(delta_max=delta_max), phys.mu


def si_record(model: dict, values: dict) -> dict:
    """One SI scene through the surrogate: the JSON-ready answer ``ripple query --si`` prints.

    Parameters
    ----------
    model : dict
        A model from :func:`study.surrogate.eval.load`.
    values : dict
        The keys of :data:`SI_KEYS` in SI units, optionally ``delta_max_m``.

    Raises
    ------
    ValueError
        A missing or non-physical input (the message names it), or a scene outside the solver's
        ranges of xi1, xi2, delta_max.

    Examples
    --------
    >>> si_record({"inputs": []}, {"radius": 1e-6})
    Traceback (most recent call last):
    ValueError: --si needs --modulus, --work-of-adhesion, --eps, --amplitude, --wavelength
    """
    missing = [k for k in SI_KEYS if values.get(k) is None]
    if missing:
        raise ValueError(f"--si needs {', '.join('--' + k.replace('_', '-') for k in missing)}")
    try:
        phys = PhysicalScene(**{SI_KEYS[k]: float(values[k]) for k in SI_KEYS})
    except ValueError as exc:  # name the input as the caller gave it (radius, not radius_m)
        msg = str(exc)
        for key, name in SI_KEYS.items():
            msg = msg.replace(name, key)
        raise ValueError(msg) from None
    dm = values.get("delta_max_m")
    has_dm = any(sp["name"] == "delta_max" for sp in model["inputs"])
    if has_dm and dm is None:
        lo, hi = ev.bounds(model)["delta_max"]
        raise ValueError(f"--delta-max-m is needed: this model's delta_max is an input (trained "
                         f"on [{lo:g}, {hi:g}] c_r^2/R)")  # fmt: skip
    delta_max = 1.0 if dm is None else float(dm) / phys.delta_unit_m
    scene, mu = _scene(phys, delta_max)
    xi1, notes = scene.xi1, []
    if xi1 == 0.0 and model["inputs"][0]["transform"] == "log10":
        # A smooth sphere has no wavenumber and the model maps xi1 by log10 (xi1 = 0 refused), so
        # it is asked at xi2 = 0 and the box's smallest xi1, where the regime GP with the
        # smooth-sphere limit is exactly 0.
        xi1 = ev.bounds(model)["xi1"][0]
        notes.append(f"smooth sphere: the model is asked at xi2 = 0, xi1 = {xi1:.4g}")
    rec = ev.records(
        ev.predict(model, xi1, scene.xi2, mu, delta_max=scene.delta_max if has_dm else None)
    )[0]
    f, e = phys.force_unit_n, phys.energy_unit_j
    out = {
        "xi1": scene.xi1,
        "xi2": scene.xi2,
        "mu": mu,
        "delta_max": scene.delta_max,
        **{k: v for k, v in rec.items() if k not in ("xi1", "xi2", "mu", "delta_max")},
        "pull_off_force_newton": rec["pull_off_force"] * f,
        "pull_off_force_newton_lo95": rec["pull_off_force_lo95"] * f,
        "pull_off_force_newton_hi95": rec["pull_off_force_hi95"] * f,
        "dissipated_energy_joule": rec["dissipated_energy"] * e,
        "dissipated_energy_joule_lo95": rec["dissipated_energy_lo95"] * e,
        "dissipated_energy_joule_hi95": rec["dissipated_energy_hi95"] * e,
        "force_unit_newton": f,
        "energy_unit_joule": e,
    }
    fitted = ev.study_delta_max(model)
    if not has_dm and dm is not None and abs(delta_max - (fitted or 1.0)) > 1e-9:
        at = (
            f"{fitted:g}"
            if fitted is not None
            else "1 in every preset; the file does not record it"
        )
        notes.append(
            f"delta_max = {delta_max:.4g} c_r^2/R; the model was fitted to cycles to the store's "
            f"delta_max ({at}), so W_d is for that depth"
        )
    where = applicable_model(scene.xi1, scene.xi2, mu, ev.bounds(model)["mu"])
    if "mu" not in rec["outside"]:
        where = {"model": "surrogate", "command": None, "note": ""}
    if where["note"]:
        notes.append(where["note"])
    out["applicable_model"] = where["model"]
    out["applicable_command"] = where["command"]
    out["notes"] = notes
    if not math.isfinite(out["pull_off_force_newton"]):
        raise ValueError("the model's answer is not finite for this scene")
    return out
