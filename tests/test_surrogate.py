"""Property tests of the GP surrogate's fit and predictions (scikit-learn test_gpr style:
properties, not numbers).

Most tests use the analytic toy of ``conftest.py`` with the store's variables (legitimate for
properties of the GP: interpolation, coverage, the smooth-sphere limit); the cross-validation
threshold is checked on a small real sweep (``slow``, ``cluster``).  The model file and its
evaluator: ``test_surrogate_io.py``; kernels: ``test_surrogate_kernels.py``; the CLI:
``test_surrogate_cli.py``; adaptive sampling: ``test_surrogate_active.py``.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from conftest import query_points, toy, toy_points, toy_s, toy_smooth

from study.cli import main
from study.surrogate import (
    TARGETS,
    ScaleOnlyGPR,
    fit_arrays,
    format_report,
    gp_normalisation,
    load,
    refit_fixed,
)
from study.surrogate import transforms as tt
from study.surrogate.gpr import NOT_CONVERGED, fit_gpr, hyperparameters_at_bound

# --- fitting --------------------------------------------------------------------------------------


def test_excluded_points_are_counted(toy_model):
    t = toy_model.training
    assert t["n_points"] == 72 - 5 == len(toy_model.X_train)
    assert t["n_excluded"] == 5
    assert t["n_failed"] == 3 and t["n_unconverged"] == 2


def test_input_transforms_follow_the_decade_rule(toy_model):
    # xi1 and mu span > 1 decade with min > 0 -> log10; xi2 crosses 0 -> linear
    assert toy_model.log_inputs == {"xi1": True, "xi2": False, "mu": True}
    assert np.all((toy_model.X_train >= 0) & (toy_model.X_train <= 1))


@pytest.mark.parametrize("target", list(TARGETS))
def test_gp_interpolates_training_data_within_noise(toy_model, target):
    gp = toy_model.gps[target]
    y = toy_model.y_train[target]
    m, sd = gp.predict(toy_model.X_train, return_std=True)
    noise = gp.kernel_.k2.noise_level  # normalised units (normalize_y, or the RMS for s)
    y_std = gp_normalisation(gp, y)[1]
    # At a training point the posterior mean misses y by sigma_n^2 alpha_i and the std is about
    # sigma_n; 3 sigma_n (in target units) covers both, and 1e-8 y_std absorbs round-off of the
    # Cholesky solve when the fitted noise sits at its 1e-10 floor.
    tol = (3.0 * math.sqrt(noise) + 1e-8) * y_std
    assert np.max(np.abs(m - y)) <= tol
    assert np.max(sd) <= tol + 1e-8 * y_std


def test_fit_arrays_matches_fit_dataset(toy_model):
    X = toy_model.X_raw
    fc, wd = toy(X[:, 0], X[:, 1], X[:, 2])
    smu = np.geomspace(0.3, 10.0, 12)
    m = fit_arrays(X, fc, wd, (smu, toy_smooth(smu)), n_restarts=1, cv_folds=0)
    p = m.predict(*X[:5].T)
    # same data, fewer restarts: agree to the toy's interpolation accuracy, not bitwise
    np.testing.assert_allclose(p.pull_off_force, fc[:5], rtol=1e-4)


def test_fit_arrays_rejects_bad_input():
    X = toy_points(16)
    fc, wd = toy(*X.T)
    with pytest.raises(ValueError, match="shape"):
        fit_arrays(X[:, :2], fc, wd, {"mu": [1.0], "pull_off_force": [0.5]})
    fc[0] = -1.0
    with pytest.raises(ValueError, match="> 0"):
        fit_arrays(X, fc, wd, {"mu": [1.0], "pull_off_force": [0.5]})


def test_validation_report(toy_model):
    v = toy_model.validation
    assert v["folds"] == 4 and v["n_points"] == 67
    for name in TARGETS:
        r = v["targets"][name]
        assert 0.0 <= r["coverage95"] <= 1.0
        # The toy is smooth: a 67-point GP predicts held-out points to a few % of the spread.
        assert r["rmse_over_std"] < 0.1
    assert v["pull_off_force_median_rel_error"] < 0.02
    # quantiles of the same held-out errors: ordered exactly (np.quantile interpolates between
    # order statistics, so the 95th lies between the median and the largest)
    assert (
        v["pull_off_force_median_rel_error"]
        <= v["pull_off_force_q95_rel_error"]
        <= v["pull_off_force_max_rel_error"]
    )
    assert v["regime_accuracy"] >= 0.9
    text = format_report(toy_model)
    assert "5 excluded" in text and "cover95" in text and "regime" in text
    q95 = f"95% of held-out runs within {v['pull_off_force_q95_rel_error']:.3%}"
    assert q95 in text and f"worst {v['pull_off_force_max_rel_error']:.3%}" in text


def test_predict_broadcasts_and_flags_extrapolation(toy_model):
    xi1 = np.array([1.0, 5.0, 100.0])[:, None]
    p = toy_model.predict(xi1, np.array([0.2, -0.5]), 2.0)
    assert p.pull_off_force.shape == (3, 2) == p.extrapolated.shape
    assert p.extrapolated[2].all() and not p.extrapolated[:2].any()
    assert p.outside["xi1"][2].all() and not p.outside["mu"].any()
    q = toy_model.predict(2.0, 0.0, 50.0)
    assert q.extrapolated and q.outside["mu"] and not q.outside["xi1"]
    # the regime probability is consistent with the s mean and std
    assert np.all((p.p_strengthening > 0.5) == (p.s > 0))
    # intervals bracket the median
    assert np.all(p.pull_off_force_lo95 <= p.pull_off_force)
    assert np.all(p.pull_off_force <= p.pull_off_force_hi95)
    assert np.all(p.dissipated_energy >= 0)


def test_predict_rejects_bad_inputs(toy_model):
    with pytest.raises(ValueError, match="finite"):
        toy_model.predict(np.nan, 0.1, 1.0)
    with pytest.raises(ValueError, match=r"xi1 = -1 must be >= 0"):
        toy_model.predict(-1.0, 0.1, 1.0)  # no wavenumber is negative, whatever the model
    with pytest.raises(ValueError, match=r"mu = -1 must be > 0 \(the Tabor parameter\)"):
        toy_model.predict(2.0, 0.1, -1.0)
    with pytest.raises(ValueError, match="> 0"):
        toy_model.predict(0.0, 0.1, 1.0)  # xi1 is log-transformed
    with pytest.raises(ValueError, match="broadcast"):
        toy_model.predict([1.0, 2.0], [0.1, 0.2, 0.3], 1.0)


def test_smooth_reference_is_the_table(toy_model):
    mu = np.array([0.7, 1.0, 4.0])
    # linear in (ln mu, ln F) between 12 log-spaced nodes of a smooth curve: 1e-3 relative
    np.testing.assert_allclose(
        toy_model.predict(2.0, 0.1, mu).pull_off_smooth, toy_smooth(mu), 1e-3
    )


def test_regime_gp_is_zero_on_the_smooth_sphere_plane(toy_model):
    """xi2 = 0 is the smooth sphere: s = 0 there whatever xi1, mu, with no training point there."""
    assert isinstance(toy_model.gps["s"], ScaleOnlyGPR)
    assert toy_model.fit_options["smooth_limit"] is True
    assert not np.any(toy_model.X_raw[:, 1] == 0.0)  # the toy sample has no point on the plane
    xi1, _, mu = query_points(seed=3)
    p = toy_model.predict(xi1, 0.0, mu)
    # The factor (u - u0) is exactly 0.0 on the plane (the same float expression as u0), so the
    # mean is exactly zero, not merely small; the std is the white-noise floor alone.
    assert np.all(p.s == 0.0) and np.all(p.p_strengthening == 0.5)
    gp = toy_model.gps["s"]
    floor = math.sqrt(gp.kernel_.k2.noise_level) * gp.y_scale_
    assert np.all(p.s_std <= floor * (1 + 1e-9))
    # off the plane the sign of s follows the toy's (which has the same limit) away from its
    # boundaries: |s| > 0.1 is more than 10x the model's held-out RMSE of s (validation ~0.01)
    xi2 = np.random.default_rng(4).uniform(-1.0, 1.0, xi1.size)
    q = toy_model.predict(xi1, xi2, mu)
    s_true = toy_s(xi1, xi2, mu)
    far = np.abs(s_true) > 0.1
    assert np.all((q.s[far] > 0) == (s_true[far] > 0))


def test_smooth_limit_off_is_the_plain_kernel():
    X = toy_points(24, seed=6)
    fc, wd = toy(*X.T)
    smu = np.geomspace(0.3, 10.0, 12)
    m = fit_arrays(X, fc, wd, (smu, toy_smooth(smu)), n_restarts=0, cv_folds=0, smooth_limit=False)
    t = m.to_json()["targets"]["s"]
    assert "LinearFactor" not in json.dumps(t["kernel"]) and t["normalize_y"] is True
    assert m.fit_options["smooth_limit"] is False
    with pytest.raises(ValueError, match="linear xi2"):
        fit_arrays(X, fc, wd, (smu, toy_smooth(smu)), log_inputs={"xi2": True}, cv_folds=0)


def test_refit_fixed_keeps_class_and_hyperparameters(toy_model):
    gp = toy_model.gps["s"]
    g2 = refit_fixed(gp, toy_model.X_train, toy_model.y_train["s"])
    assert type(g2) is ScaleOnlyGPR and g2.kernel_ == gp.kernel_
    U = toy_model.to_unit(np.column_stack(query_points(seed=9)))
    m1, s1 = gp.predict(U, return_std=True)
    m2, s2 = g2.predict(U, return_std=True)
    # same data, same hyperparameters, same Cholesky: round-off only
    np.testing.assert_allclose(m2, m1, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(s2, s1, rtol=1e-10, atol=1e-12)


# --- target transforms ----------------------------------------------------------------------------

TRANSFORM_SPECS = [{"kind": "log"}, {"kind": "asinh", "scale": 0.03}, {"kind": "identity"}]


@pytest.mark.parametrize("spec", TRANSFORM_SPECS, ids=lambda s: s["kind"])
def test_transform_table_inverts_and_differentiates(spec):
    v = np.array([1e-3, 0.02, 0.5, 2.0]) if spec["kind"] == "log" else np.array([0.0, 0.01, 0.5])
    y = tt.forward(spec, v)
    np.testing.assert_allclose(tt.inverse(spec, y), v, rtol=1e-13, atol=1e-16)
    # Central differences of the inverse at h = 1e-6: truncation h^2/6 times the third
    # derivative (~1e-13 relative here) and round-off eps/h (~1e-10): 1e-7 leaves room for both.
    h = 1e-6
    fd = (tt.inverse(spec, y + h) - tt.inverse(spec, y - h)) / (2 * h)
    np.testing.assert_allclose(tt.inverse_derivative(spec, y), fd, rtol=1e-7)


def test_transform_kinds_are_the_table():
    assert set(tt.KINDS) == {"log", "asinh", "identity"}
    with pytest.raises(ValueError, match="unknown"):
        tt.inverse({"kind": "sqrt"}, np.ones(2))


# --- the fit's warning signs ----------------------------------------------------------------------


def test_warning_signs_come_from_the_fitted_kernel():
    """A target that is pure noise drives hyperparameters to their bounds: the signs name them
    from the fitted kernel, by scikit-learn's own test, and no ConvergenceWarning leaks out."""
    rng = np.random.default_rng(0)
    U = rng.random((12, 3))
    y = rng.normal(size=12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning that escapes the fit fails the test
        gp, signs = fit_gpr(U, y, n_restarts=1, seed=0)
    at_bound = hyperparameters_at_bound(gp.kernel_)
    assert at_bound, "pure noise should end some hyperparameter on a bound"
    assert signs == sorted(set(at_bound) | ({NOT_CONVERGED} & set(signs)))
    k = gp.kernel_
    close = np.isclose(k.bounds, np.atleast_2d(k.theta).T)
    assert len(at_bound) == int(close.any(axis=1).sum())


def test_at_bound_names_dimension_and_side():
    from sklearn.gaussian_process.kernels import RBF, WhiteKernel

    k = RBF(1.0, (1e-2, 1e2)) + WhiteKernel(1e-3, (1e-6, 1.0))
    assert hyperparameters_at_bound(k) == []
    k = RBF([1e-2, 3.0], (1e-2, 1e2)) + WhiteKernel(1.0, (1e-6, 1.0))
    assert hyperparameters_at_bound(k) == [
        "k1__length_scale[0] (lower)",
        "k2__noise_level[0] (upper)",
    ]


# --- real sweep -------------------------------------------------------------------------------

REAL_SPEC = {
    "description": "surrogate CV test: small Sobol sweep",
    "axes": {
        "xi1": {"min": 2.0, "max": 8.0, "scale": "log"},
        "xi2": {"min": -0.2, "max": 0.2},
        "mu": {"min": 1.0, "max": 2.0},
    },
    "sample": {"method": "sobol", "n": 48, "seed": 3},
    "run": {"delta_max": 1.0},
    "solver": {"refine": 0.5},
}


@pytest.mark.slow
@pytest.mark.cluster
def test_cross_validation_error_on_a_small_real_sweep(tmp_path, capsys, dask_client):
    """CV thresholds on 48 real solver points (~20 s on 2 workers).

    Thresholds were set from a measured run with margin (see ``REAL_THRESHOLDS``): the real
    pull-off force has kinks where the detachment ring changes, so 48 points give ~1% error,
    not the toy's 0.2%.
    """
    from study.sweep import run_sweep

    store = tmp_path / "real.zarr"
    run_sweep(REAL_SPEC, store, client=dask_client, progress=False)
    out = tmp_path / "real.json"
    rc = main(["fit", "--store", str(store), "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and "cross-validation" in text
    v = load(out).validation
    assert v["pull_off_force_median_rel_error"] < REAL_THRESHOLDS["median_rel_error"]
    assert v["targets"]["log_pull_off_force"]["rmse"] < REAL_THRESHOLDS["rmse_log_fc"]
    assert v["targets"]["s"]["coverage95"] > REAL_THRESHOLDS["coverage95"]
    assert v["regime_accuracy"] > REAL_THRESHOLDS["regime_accuracy"]


#: Measured on this spec (2026-12, refine = 0.5): median relative error 0.9%, RMSE(ln F_c) 0.027,
#: coverage of s 0.94, regime accuracy 0.92 with the smooth-sphere limit (0.92 and 0.96 without).  Thresholds leave about a factor 2-3 (and 0.1 on the
#: fractions, i.e. 5 of 48 points) for solver-setting changes, not for a broken fit.
REAL_THRESHOLDS = {
    "median_rel_error": 0.03,
    "rmse_log_fc": 0.07,
    "coverage95": 0.8,
    "regime_accuracy": 0.85,
}
