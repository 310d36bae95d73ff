"""Does a fitted surrogate answer well?  Its own k-fold cross-validation against stated goals,
in one verdict that the model file carries and every command that answers from it repeats.

Units contract: every figure is dimensionless: errors of ``F_c`` and ``W_d`` are fractions
(``W_d`` relative to ``max(W_d, WD_FLOOR)``, :data:`study.surrogate.validation.WD_FLOOR`, so a
near-zero loop area does not blow up the ratio), RMSEs are in each GP's transformed space
(``ln F_c``, ``asinh(W_d / scale)``, ``s``) and ``rmse_over_std`` is the RMSE over the spread of
the target (0 perfect, 1 no better than a constant).

Two levels (:func:`assess`):

* ``poor``: the fit failed, and its numbers are not to be used: a GP whose k-fold RMSE, or the
  kept model's own leave-one-out RMSE, is no better than a constant (:data:`FAILED`'s
  ``rmse_over_std``; the leave-one-out catches what the folds do not: the plain fit on the ``jkr``
  preset put its xi1 length scale at 0.012, each run on its own and the GP back to its mean
  between them, while each fold's refit found another optimum), one whose k-fold median error is
  no better than the physics prior alone, a length scale on its lower bound where that bound is
  below a fifth of the design's spacing (a bound the design resolves, the physics-informed GPs'
  0.1, is said under ``misses goals``: the residual is rougher there than the runs resolve, and
  the held-out figures of such fits are good: the jkr grid's 0.22% F_c median), a 95% coverage far
  from 0.95, a spread that could not be calibrated, or too few points to cross-validate.  ``ripple query`` and ``ripple phase-diagram`` warn on every answer.
* ``misses goals``: the fit worked, but its k-fold figures miss one of :data:`GOALS` (the
  issue-25 goals, applied to the model's own cross-validation, which holds out a fifth of the
  runs and so reads somewhat worse than the final model does on new scenes).  Said at ``fit``
  and carried in every answer (``model_quality``), without the word "warning".
* ``good``: neither.

The verdict is computed once, at the fit, from ``validation`` (:mod:`study.surrogate.validation`)
and stored under ``quality`` in the model file; a reader repeats it without re-deriving it.

Example
-------
>>> cv = {"folds": 5, "n_points": 40, "targets": {"log_pull_off_force": {
...     "rmse": 0.4, "rmse_over_std": 0.98, "coverage95": 1.0, "max_abs_z": 1.2}},
...     "hyperparameters": {"log_pull_off_force": {"at_bound": ["k1__k2__length_scale[0] (lower)"]}}}
>>> q = assess(cv)
>>> q["verdict"]
'poor'
>>> print(q["problems"][-1])
ln F_c: k-fold RMSE 0.98 of the target's spread (no better than a constant; limit 0.5)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["FAILED", "GOALS", "LABELS", "assess", "summary_line"]

#: A GP's name as the messages say it.
LABELS = {"log_pull_off_force": "ln F_c", "asinh_dissipated_energy": "W_d", "s": "regime s"}
#: Input index -> name, for a length scale's ``[d]``.
_INPUT_NAMES = ("xi1", "xi2", "mu", "delta_max")

#: Signs of a failed fit (any one makes the verdict ``poor``):
#: ``rmse_over_std``: k-fold RMSE over the target's spread at or above this (0.5: the GP explains
#: under three quarters of the target's variance on held-out runs; the collapsed plain fit on
#: the ``jkr`` preset read 0.9-1.0, healthy fits of the benchmark designs 0.02-0.2);
#: ``coverage``: the k-fold 95% coverage outside this band (a spread half or twice what it should
#: be, roughly: healthy fits read 0.88-1.0 on 75-100 runs, whose binomial spread is +-0.025);
#: ``std_scale``: the calibration factor of the spread above this (the spread would have to grow
#: by more than 10x to cover the held-out runs: the GP's own spread means nothing, e.g. 4 runs);
#: ``min_points``: fewer runs than this cannot be cross-validated in a meaningful way.
#: ``below_spacing``: a length scale under this fraction of the design's spacing in that input
#: (:func:`~study.surrogate.validation.design_spacing`): between the training values the GP falls
#: back to its mean (the collapsed ``jkr`` fit: 0.012 against 0.25, i.e. 0.05).
FAILED = {
    "rmse_over_std": 0.5,
    "coverage": (0.80, 1.0),
    "std_scale": 10.0,
    "min_points": 10,
    "below_spacing": 0.2,
}

#: The goals a model's own k-fold cross-validation is held to (issue 25's, for scenes the fit
#: never saw): F_c median and worst relative error, the regime's share right, the 95% coverage
#: band of ln F_c, W_d and s, their worst |z|, W_d's median relative error.
GOALS = {
    "fc_median": 0.005,
    "fc_worst": 0.03,
    "regime": 0.98,
    "coverage": (0.90, 0.98),
    "z_worst": 4.0,
    "wd_median": 0.08,
}


def _lower_bound_length_scales(at_bound: list[str]) -> list[str]:
    """The inputs whose Matern length scale sits on its lower bound, from
    :func:`~study.surrogate.gpr.hyperparameters_at_bound`'s list."""
    out = []
    for sign in at_bound:
        if "length_scale" in sign and sign.endswith("(lower)"):
            d = int(sign.split("length_scale[", 1)[1].split("]", 1)[0])
            out.append(_INPUT_NAMES[d] if d < len(_INPUT_NAMES) else f"input {d}")
    return out


def _input_index(name: str) -> int:
    return _INPUT_NAMES.index(name) if name in _INPUT_NAMES else len(_INPUT_NAMES)


def assess(validation: Mapping[str, Any], training: Mapping[str, Any] | None = None) -> dict:
    """The verdict of one fit from its ``validation`` block.

    Parameters
    ----------
    validation : mapping
        A model's ``validation`` (:func:`~study.surrogate.validation.cross_validate`'s figures,
        ``hyperparameters`` with each GP's ``at_bound`` signs, ``std_scale`` where the spread was
        calibrated).
    training : mapping, optional
        The model's ``training`` counts (``n_points``).

    Returns
    -------
    dict
        ``verdict`` (``"good"``, ``"misses goals"`` or ``"poor"``), ``problems`` (one line each,
        the failures first), ``misses`` (the goals missed, one line each), ``goals`` and
        ``failed_if`` (the thresholds used).

    Examples
    --------
    Three runs and no cross-validation: a poor fit, and it says why.

    >>> q = assess({}, {"n_points": 3})
    >>> q["verdict"], q["problems"][0]
    ('poor', 'only 3 training runs: too few to cross-validate (at least 10)')
    """
    problems: list[str] = []
    misses: list[str] = []
    n = int((training or {}).get("n_points", validation.get("n_points", 0)) or 0)
    targets = validation.get("targets") or {}
    if n and n < FAILED["min_points"]:
        problems.append(
            f"only {n} training runs: too few to cross-validate (at least {FAILED['min_points']})"
        )
    if not targets:
        problems.append("no cross-validation: the fit's quality is unknown (refit with --folds 5)")
    for name, h in (validation.get("hyperparameters") or {}).items():
        loo = h.get("leave_one_out") or {}
        if loo.get("rmse_over_std", 0.0) >= FAILED["rmse_over_std"]:
            problems.append(
                f"{LABELS.get(name, name)}: the fitted model's leave-one-out RMSE is "
                f"{loo['rmse_over_std']:.2f} of the target's spread (no better than a constant "
                f"between its runs; limit {FAILED['rmse_over_std']:g})"
            )
        spacing = validation.get("design_spacing") or {}
        for nm, ls in zip(spacing, h.get("length_scales") or [], strict=False):
            gap = spacing[nm]
            if gap > 0 and ls < FAILED["below_spacing"] * gap:
                problems.append(
                    f"{LABELS.get(name, name)}: length scale of {nm} {ls:.3g} is below "
                    f"{FAILED['below_spacing']:g}x the spacing of its training values ({gap:.3g}): "
                    "between them the GP falls back to its mean"
                )
        low = _lower_bound_length_scales(list(h.get("at_bound", [])))
        # a bound the design resolves (the physics-informed GPs' 0.1, kernels.S_LENGTH_SCALE_MIN,
        # against spacings of 0.1-0.25) is no collapse: between runs the GP still correlates
        # them; the residual is rougher there than the runs resolve, which the CV's spread says
        rough = [
            nm
            for nm in low
            if nm in spacing
            and _input_index(nm) < len(h.get("length_scales") or [])
            and h["length_scales"][_input_index(nm)] >= FAILED["below_spacing"] * spacing[nm]
        ]
        collapsed = [nm for nm in low if nm not in rough]
        if collapsed:
            problems.append(
                f"{LABELS.get(name, name)}: length scale of {', '.join(collapsed)} at its lower "
                "bound (each run fitted on its own; between runs the GP falls back to its mean)"
            )
        if rough:
            misses.append(
                f"{LABELS.get(name, name)}: length scale of {', '.join(rough)} at its lower "
                "bound (rougher there than the runs resolve; the k-fold CV calibrates the spread)"
            )
    lo_c, hi_c = FAILED["coverage"]
    g_lo, g_hi = GOALS["coverage"]
    for name, t in targets.items():
        lab = LABELS.get(name, name)
        r = t.get("rmse_over_std")
        if r is not None and r >= FAILED["rmse_over_std"]:
            problems.append(
                f"{lab}: k-fold RMSE {r:.2f} of the target's spread (no better than a constant; "
                f"limit {FAILED['rmse_over_std']:g})"
            )
        # the median, not the RMSE: a few runs across a sharp transition dominate the RMSE of
        # both, and a GP that still improves the bulk is no failure
        mp, me = t.get("median_abs_error_prior_alone"), t.get("median_abs_error")
        if mp is not None and me is not None and me >= mp:
            problems.append(
                f"{lab}: k-fold median error {me:.3g} no better than the physics prior alone "
                f"({mp:.3g})"
            )
        c = t.get("coverage95")
        if c is not None and not (lo_c <= c <= hi_c) and n >= FAILED["min_points"]:
            problems.append(
                f"{lab}: k-fold 95% coverage {c:.2f} (far from 0.95; limit {lo_c:g}-{hi_c:g})"
            )
        elif c is not None and not (g_lo <= c <= g_hi):
            misses.append(f"{lab}: 95% coverage {c:.3f} (goal {g_lo:g}-{g_hi:g})")
        z = t.get("max_abs_z")
        if z is not None and z > GOALS["z_worst"]:
            misses.append(f"{lab}: worst |z| {z:.2f} (goal <= {GOALS['z_worst']:g})")
    scale = validation.get("std_scale") or {}
    for name, f in (scale.get("uncapped") or scale).items():
        if name in LABELS and isinstance(f, int | float) and f > FAILED["std_scale"]:
            problems.append(
                f"{LABELS[name]}: its spread would need {f:.3g}x to cover the held-out runs "
                f"(limit {FAILED['std_scale']:g}x; capped there)"
            )
    for key, label, goal, fmt, better in (
        ("pull_off_force_median_rel_error", "F_c median error", "fc_median", "{:.2%}", "<="),
        ("pull_off_force_max_rel_error", "F_c worst error", "fc_worst", "{:.2%}", "<="),
        ("dissipated_energy_median_rel_error", "W_d median error", "wd_median", "{:.1%}", "<="),
        ("regime_accuracy", "regime right", "regime", "{:.3f}", ">="),
    ):
        v = validation.get(key)
        if v is None:
            continue
        ok = v <= GOALS[goal] if better == "<=" else v >= GOALS[goal]
        if not ok:
            misses.append(f"{label} {fmt.format(v)} (goal {better} {fmt.format(GOALS[goal])})")
    problems, misses = _one_gp(problems), _one_gp(misses)
    verdict = "poor" if problems else ("misses goals" if misses else "good")
    return {
        "verdict": verdict,
        "problems": problems,
        "misses": misses,
        "method": f"{validation.get('folds', 0)}-fold cross-validation of the training runs",
        "goals": {k: list(v) if isinstance(v, tuple) else v for k, v in GOALS.items()},
        "failed_if": {k: list(v) if isinstance(v, tuple) else v for k, v in FAILED.items()},
    }


def _one_gp(lines: list[str]) -> list[str]:
    """``lines`` with each ln F_c line whose twin for s says the same merged into one: the
    physics-informed model's ln F_c GP is its s GP (``study.surrogate.fit``), so their k-fold
    figures agree and the report would print them twice.

    Examples
    --------
    >>> _one_gp(["ln F_c: worst |z| 7.20 (goal <= 4)", "regime s: worst |z| 7.20 (goal <= 4)"])
    ['ln F_c and regime s (one GP): worst |z| 7.20 (goal <= 4)']
    >>> _one_gp(["ln F_c: worst |z| 5.00 (goal <= 4)", "regime s: worst |z| 7.20 (goal <= 4)"])
    ['ln F_c: worst |z| 5.00 (goal <= 4)', 'regime s: worst |z| 7.20 (goal <= 4)']
    """
    a, b = LABELS["log_pull_off_force"] + ": ", LABELS["s"] + ": "
    twins = {line[len(b) :] for line in lines if line.startswith(b)}
    merged = {line[len(a) :] for line in lines if line.startswith(a) and line[len(a) :] in twins}
    out = []
    for line in lines:
        if line.startswith(b) and line[len(b) :] in merged:
            continue
        if line.startswith(a) and line[len(a) :] in merged:
            line = f"{a[:-2]} and {b[:-2]} (one GP): {line[len(a) :]}"
        out.append(line)
    return out


def summary_line(quality: Mapping[str, Any] | None) -> str | None:
    """One line for a model's verdict, or None for a good model (or a file without ``quality``,
    written before it existed: nothing to say).

    Examples
    --------
    >>> summary_line({"verdict": "good"}) is None
    True
    >>> print(summary_line({"verdict": "poor", "problems": ["ln F_c k-fold RMSE 0.54 of its spread"]}))
    warning: this model's fit is poor, do not trust its answers: ln F_c k-fold RMSE 0.54 of its spread
    """
    if not quality or quality.get("verdict") == "good":
        return None
    if quality.get("verdict") == "poor":
        return "warning: this model's fit is poor, do not trust its answers: " + _first(
            quality.get("problems", [])
        )
    return "note: this model misses its own cross-validation goals: " + _first(
        quality.get("misses", [])
    )


def _first(items: list[str], n: int = 2) -> str:
    """The first ``n`` items, and how many more (``ripple fit`` prints them all)."""
    more = f" (+{len(items) - n} more: ripple fit prints them all)" if len(items) > n else ""
    return "; ".join(items[:n]) + more
