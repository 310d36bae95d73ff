"""The human-readable validation report of a fitted surrogate (what ``ripple fit`` prints).

Units contract: RMSEs in each GP's transformed space (dimensionless), the pull-off force's
median relative error and the regime accuracy as fractions; input bounds in original
(dimensionless) units.
"""

from __future__ import annotations

from collections.abc import Mapping

from study.surrogate.model import Surrogate

__all__ = ["format_report"]


def _spread_of_errors(*reports: Mapping) -> str:
    """``"; 95% of held-out runs within A | B, worst C | D"`` from validation reports (one per
    column), or "" where a report predates ``pull_off_force_q95_rel_error``.

    Examples
    --------
    >>> v = {"pull_off_force_q95_rel_error": 0.012, "pull_off_force_max_rel_error": 0.2}
    >>> _spread_of_errors(v)
    '; 95% of held-out runs within 1.200%, worst 20.000%'
    """
    if any("pull_off_force_q95_rel_error" not in r for r in reports):
        return ""
    q95 = " | ".join(f"{r['pull_off_force_q95_rel_error']:.3%}" for r in reports)
    worst = " | ".join(f"{r['pull_off_force_max_rel_error']:.3%}" for r in reports)
    return f"; 95% of held-out runs within {q95}, worst {worst}"


def _side_by_side(v: dict, plain: dict, model: Surrogate) -> list[str]:
    """The physics-informed model's k-fold report beside the plain GPs' on the same folds."""
    pr = model.prior or {}
    lines = [
        f"{v['folds']}-fold cross-validation (seed {v['seed']}), the same folds for both: "
        f"physics-informed (Guduru's cycle at delta_max = {pr.get('delta_max', float('nan')):g} "
        "as the prior of ln F_c and s) | plain GP",
        f"  {'target':<26}{'RMSE':>10}{'cover95':>9}{'max|z|':>8}  |{'RMSE':>10}{'cover95':>9}"
        f"{'max|z|':>8}",
    ]
    for name, r in v["targets"].items():
        q = plain["targets"].get(name, {})
        row = f"  {name:<26}"
        for d in (r, q):
            row += (
                f"{d.get('rmse', float('nan')):>10.4g}{d.get('coverage95', float('nan')):>9.3f}"
                f"{d.get('max_abs_z', float('nan')):>8.2f}"
            )
            row += "  |" if d is r else ""
        lines.append(row)
    lines.append(
        f"  pull-off force: median relative error {v['pull_off_force_median_rel_error']:.3%} | "
        f"{plain['pull_off_force_median_rel_error']:.3%}" + _spread_of_errors(v, plain)
    )
    if v.get("regime_accuracy") is not None:
        lines.append(
            f"  regime: {v['regime_accuracy']:.3f} | {plain['regime_accuracy']:.3f} of "
            f"{v['n_regime_scored']} held-out points classified right ({v['n_regime_ties']} "
            "smooth-sphere points not scored)"
        )
    for name, tp in model.target_priors.items():
        c = tp.get("coefficients", [])
        lines.append(
            f"  prior of {name}: {tp['offset']} + ({c[0]:.4g} + {c[1]:.4g} u_mu) {tp['feature']}"
        )
    kappa = (pr.get("depth") or {}).get("kappa", 0.0)
    if kappa:  # the depth shift (format 7): which branch the s table reads
        lines.append(
            f"  s_guduru at delta_max + {kappa:g} / mu (the depth shift: the branch a "
            "finite-range contact holds at delta_max)"
        )
    return lines


def format_report(model: Surrogate) -> str:
    """Human-readable validation report (what ``ripple fit`` prints).

    Examples
    --------
    >>> import numpy as np
    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.3] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> sg = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> format_report(sg).splitlines()[0]
    'surrogate: 8 training points, 0 excluded'
    """
    v, t = model.validation, model.training
    choice = model.fit_options.get("prior_choice")
    q = model.quality
    lines = [
        *([f"model: {choice}"] if choice else []),
        *(
            [
                f"quality: {q['verdict']} ({q.get('method', 'cross-validation')}; goals of "
                "study.surrogate.quality)"
            ]
            + [f"  poor: {p}" for p in q.get("problems", [])]
            + [f"  misses: {m}" for m in q.get("misses", [])]
            if q
            else []
        ),
        f"surrogate: {t.get('n_points', len(model.X_train))} training points, "
        f"{t.get('n_excluded', 0)} excluded"
        + (
            f" ({t.get('n_failed', 0)} failed, {t.get('n_unconverged', 0)} unconverged, "
            f"{t.get('n_nonfinite', 0)} non-finite), {t.get('n_pending', 0)} pending"
            if "n_failed" in t
            else ""
        ),
        "inputs: "
        + ", ".join(
            f"{s.name} {s.transform} [{lo:g}, {hi:g}]"
            for s, (lo, hi) in zip(model.inputs, model.bounds.values(), strict=True)
        ),
    ]
    noise = model.fit_options.get("wd_noise")
    if noise:  # the physics-informed W_d GP's noise (study.surrogate.wd_noise)
        lines.append(
            "W_d noise: "
            + ("growing with the ripple's amplitude" if noise["growing"] else "one level")
            + f" (k-fold RMSE {noise['rmse_growing']:.3g} growing, {noise['rmse_single']:.3g} "
            "one level)"
        )
    if "asinh_dissipated_energy" not in model.gps:
        lines.append(
            "W_d: no GP (null at every point: a study under load control); W_d answers null"
        )
    if "targets" in v and "plain" in v:
        lines += _side_by_side(v, v["plain"], model)
    elif "targets" in v:
        lines.append(f"{v['folds']}-fold cross-validation (seed {v['seed']}):")
        lines.append(f"  {'target':<26}{'RMSE':>10}{'RMSE/std':>10}{'cover95':>9}")
        for name, r in v["targets"].items():
            lines.append(
                f"  {name:<26}{r['rmse']:>10.4g}{r['rmse_over_std']:>10.3f}{r['coverage95']:>9.3f}"
            )
        lines.append(
            f"  pull-off force: median relative error {v['pull_off_force_median_rel_error']:.3%}"
            + _spread_of_errors(v)
        )
        if v.get("regime_accuracy") is not None:
            lines.append(
                f"  regime: {v['regime_accuracy']:.3f} of {v['n_regime_scored']} held-out points "
                f"classified right (via ln F_c GP: {v['regime_accuracy_via_pull_off']:.3f}; "
                f"{v['n_regime_ties']} smooth-sphere points not scored)"
            )
    else:
        lines.append("cross-validation: skipped")
    for name, h in v.get("hyperparameters", {}).items():
        extra = f"  [at bound: {', '.join(h['at_bound'])}]" if h["at_bound"] else ""
        lines.append(f"  {name}: {h['kernel']}{extra}")
    return "\n".join(lines)
