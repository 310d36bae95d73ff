"""Property tests of the GP surrogate (scikit-learn test_gpr style: properties, not numbers).

Most tests use a synthetic Dataset built from an analytic toy function with the store's variables
(legitimate for properties of the GP: interpolation, round trip, coverage); the cross-validation
threshold is checked on a small real sweep (``slow``, ``cluster``).
"""

from __future__ import annotations

import io
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.stats import qmc

from study import surrogate_eval
from study.cli import main
from study.surrogate import (
    SCHEMA_NAME,
    SCHEMA_VERSION,
    TARGETS,
    LinearFactor,
    ScaleOnlyGPR,
    Surrogate,
    fit_arrays,
    fit_dataset,
    format_report,
    gp_normalisation,
    kernel_from_spec,
    kernel_to_spec,
    load,
    refit_fixed,
)

# --- toy data -----------------------------------------------------------------------------------

TOY_BOUNDS = {"xi1": (0.5, 30.0), "xi2": (-1.0, 1.0), "mu": (0.5, 6.0)}


def toy_smooth(mu):
    """A smooth-sphere pull-off with the right limits (DMT 2/3 at small mu, JKR 1/2 at large)."""
    return 0.5 + np.exp(-np.asarray(mu, dtype=float)) / 6.0


def toy_s(xi1, xi2, mu):
    """Regime variable with the solver's smooth-sphere limit ``s(xi1, 0, mu) = 0`` (zero amplitude
    is the smooth sphere) and a second boundary branch, curved in (xi1, xi2) and moving with mu."""
    xi2 = np.asarray(xi2, dtype=float)
    return 0.8 * np.tanh(xi2 * (1.2 - np.log10(xi1) + 0.2 * np.log(mu) + 0.5 * xi2))


def toy(xi1, xi2, mu):
    fc = toy_smooth(mu) * np.exp(toy_s(xi1, xi2, mu))
    # exact zeros below mu = 1, as hysteresis-free points of the solver have
    wd = 0.3 * np.maximum(0.0, np.asarray(mu) - 1.0) ** 2 * (1.0 + np.asarray(xi2) ** 2)
    return fc, wd


def toy_points(n: int, seed: int = 0) -> np.ndarray:
    u = qmc.Sobol(3, seed=seed).random_base2(math.ceil(math.log2(n)))[:n]
    (a1, b1), (a2, b2), (a3, b3) = TOY_BOUNDS.values()
    return np.column_stack(
        [
            10 ** (np.log10(a1) + u[:, 0] * np.log10(b1 / a1)),
            a2 + u[:, 1] * (b2 - a2),
            10 ** (np.log10(a3) + u[:, 2] * np.log10(b3 / a3)),
        ]
    )


def toy_dataset(X: np.ndarray, n_failed: int = 0, n_unconverged: int = 0) -> xr.Dataset:
    """A Dataset shaped like ``study.store.open_store(path, grid=False)``."""
    n = len(X)
    fc, wd = toy(X[:, 0], X[:, 1], X[:, 2])
    status = np.array(["done"] * n, dtype="<U7")
    conv = np.ones(n, bool)
    status[:n_failed] = "failed"
    fc[:n_failed] = np.nan
    wd[:n_failed] = np.nan
    conv[n_failed : n_failed + n_unconverged] = False
    smu = np.geomspace(0.3, 10.0, 12)
    return xr.Dataset(
        {
            "pull_off_force": ("point", fc),
            "dissipated_energy": ("point", wd),
            "pull_off_smooth": ("point", toy_smooth(X[:, 2])),
            "strengthening_ratio": ("point", fc / toy_smooth(X[:, 2])),
            "status": ("point", status),
            "converged": ("point", conv),
            "smooth_pull_off_force": ("smooth", toy_smooth(smu)),
            "smooth_status": ("smooth", np.array(["done"] * len(smu))),
        },
        coords={
            "xi1": ("point", X[:, 0]),
            "xi2": ("point", X[:, 1]),
            "mu": ("point", X[:, 2]),
            "smooth_mu": ("smooth", smu),
        },
    )


@pytest.fixture(scope="module")
def toy_model() -> Surrogate:
    X = toy_points(72)
    # 3 failed + 2 unconverged points must be excluded and counted.  Two restarts instead of the
    # default five keep the suite fast; the properties below hold at any optimum.
    return fit_dataset(toy_dataset(X, n_failed=3, n_unconverged=2), cv_folds=4, n_restarts=2)


@pytest.fixture(scope="module")
def model_file(toy_model, tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "toy.json"
    toy_model.save(path)
    return path


def query_points(n=200, seed=5, pad=0.0):
    """Random points in (and with ``pad`` > 0 partly outside) the toy box."""
    rng = np.random.default_rng(seed)
    (a1, b1), (a2, b2), (a3, b3) = TOY_BOUNDS.values()
    return (
        10 ** rng.uniform(np.log10(a1) - pad, np.log10(b1) + pad, n),
        rng.uniform(a2 - pad, b2 + pad, n),
        10 ** rng.uniform(np.log10(a3) - pad, np.log10(b3) + pad, n),
    )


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
    assert v["regime_accuracy"] >= 0.9
    text = format_report(toy_model)
    assert "5 excluded" in text and "cover95" in text and "regime" in text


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
    with pytest.raises(ValueError, match="> 0"):
        toy_model.predict(-1.0, 0.1, 1.0)  # xi1 is log-transformed
    with pytest.raises(ValueError, match="broadcast"):
        toy_model.predict([1.0, 2.0], [0.1, 0.2, 0.3], 1.0)


def test_smooth_reference_is_the_table(toy_model):
    mu = np.array([0.7, 1.0, 4.0])
    # linear in (ln mu, ln F) between 12 log-spaced nodes of a smooth curve: 1e-3 relative
    np.testing.assert_allclose(
        toy_model.predict(2.0, 0.1, mu).pull_off_smooth, toy_smooth(mu), 1e-3
    )


# --- export -------------------------------------------------------------------------------------


def test_json_round_trip_gives_identical_predictions(toy_model, model_file):
    loaded = load(model_file)
    pts = query_points(pad=0.3)  # include extrapolated points: far from data the same holds
    a, b = toy_model.predict(*pts), loaded.predict(*pts)
    for key in a.keys():
        if key in ("extrapolated",):
            np.testing.assert_array_equal(a[key], b[key])
            continue
        # Refit with optimizer=None at the stored hyperparameters (JSON floats round-trip
        # exactly) recomputes the same Cholesky factor: agreement to round-off, 1e-10 asked.
        np.testing.assert_allclose(a[key], b[key], rtol=1e-10, atol=1e-12, err_msg=key)


def test_file_is_plain_json_with_whitelisted_kernels(model_file):
    obj = json.loads(model_file.read_text())
    assert obj["schema"] == {"name": SCHEMA_NAME, "version": SCHEMA_VERSION}
    allowed = {"Sum", "Product", "ConstantKernel", "Matern", "WhiteKernel", "RBF", "LinearFactor"}

    def classes(node):
        yield node["class"]
        for k in ("k1", "k2"):
            if k in node:
                yield from classes(node[k])

    for t in obj["targets"].values():
        assert set(classes(t["kernel"])) <= allowed
        assert len(t["alpha_"]) == len(obj["X_train"]) == len(t["y_train"])
    prov = obj["provenance"]
    assert {"package_version", "sklearn_version", "numpy_version", "created"} <= set(prov)
    assert "targets" in obj["validation"] and "n_excluded" in obj["training"]


def test_numpy_evaluator_equals_sklearn(toy_model, model_file):
    assert "sklearn" not in open(surrogate_eval.__file__).read().replace("scikit-learn", "")
    mdl = surrogate_eval.load_json(model_file)
    pts = query_points(seed=11, pad=0.2)
    ref = toy_model.predict(*pts)
    got = surrogate_eval.mean(mdl, *pts)
    for key in ("pull_off_force", "s", "pull_off_smooth"):
        # Same formula k(x, X) alpha * y_std + y_mean, different summation order: round-off
        # only (|alpha| up to ~1e4 with a 1e-10 noise floor leaves ~1e-12 absolute).
        np.testing.assert_allclose(got[key], ref[key], rtol=1e-10, atol=1e-10, err_msg=key)
    # W_d: the evaluator does not clip at 0 (documented); compare where the median is positive
    pos = ref.dissipated_energy > 0
    np.testing.assert_allclose(
        got["dissipated_energy"][pos], ref.dissipated_energy[pos], rtol=1e-10, atol=1e-10
    )


def test_linear_factor_spec_round_trip():
    from sklearn.gaussian_process.kernels import Matern

    k = LinearFactor(1, 0.37) * (2.0 * Matern([0.3, 0.5, 2.0], nu=2.5))
    k2 = kernel_from_spec(json.loads(json.dumps(kernel_to_spec(k))))
    X = np.random.default_rng(1).random((7, 3))
    np.testing.assert_array_equal(k(X), k2(X))
    # the factor vanishes on its plane: rows and columns of points with x_1 = zero are 0
    X[2, 1] = 0.37
    assert np.all(k(X)[2] == 0.0) and np.all(k(X)[:, 2] == 0.0)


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


def test_version_1_file_still_loads(tmp_path):
    """A version-1 file (no LinearFactor, normalize_y true) is a version-2 file without the new
    features: it loads and predicts as the model that wrote it."""
    X = toy_points(24, seed=7)
    fc, wd = toy(*X.T)
    smu = np.geomspace(0.3, 10.0, 12)
    m = fit_arrays(X, fc, wd, (smu, toy_smooth(smu)), n_restarts=0, cv_folds=0, smooth_limit=False)
    obj = m.to_json()
    obj["schema"]["version"] = 1
    del obj["fit_options"]["smooth_limit"]
    path = tmp_path / "v1.json"
    path.write_text(json.dumps(obj))
    pts = query_points(seed=8)
    a, b = m.predict(*pts), load(path).predict(*pts)
    # same refit at the same hyperparameters: round-off only, as for the round-trip test
    np.testing.assert_allclose(a.s, b.s, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(a.s_std, b.s_std, rtol=1e-10, atol=1e-12)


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


def test_kernel_spec_round_trip_and_whitelist():
    from sklearn.gaussian_process.kernels import RBF, DotProduct, Matern, WhiteKernel

    k = 2.0 * RBF([0.3, 2.0]) + WhiteKernel(1e-3) + Matern(0.5, nu=1.5)
    k2 = kernel_from_spec(json.loads(json.dumps(kernel_to_spec(k))))
    X = np.random.default_rng(0).random((6, 2))
    np.testing.assert_array_equal(k(X), k2(X))
    with pytest.raises(ValueError, match="whitelist"):
        kernel_to_spec(DotProduct())
    with pytest.raises(ValueError, match="whitelist"):
        kernel_from_spec({"class": "os.system", "k1": {}})


def _corrupt(obj: dict, how: str) -> str:
    if how == "truncated":
        return json.dumps(obj)[:500]
    obj = json.loads(json.dumps(obj))
    if how == "version":
        obj["schema"]["version"] = SCHEMA_VERSION + 1
    elif how == "name":
        obj["schema"]["name"] = "something-else"
    elif how == "kernel":
        obj["targets"]["s"]["kernel"]["k2"]["class"] = "ExpSineSquared"
    elif how == "alpha_length":
        obj["targets"]["s"]["alpha_"] = obj["targets"]["s"]["alpha_"][:-1]
    elif how == "alpha_tampered":
        obj["targets"]["s"]["alpha_"][0] += 1.0
    elif how == "missing":
        del obj["X_train"]
    elif how == "nonfinite":
        obj["targets"]["log_pull_off_force"]["y_train"][3] = None
    elif how == "normalize":
        obj["targets"]["s"]["normalize_y"] = "centre"
    elif how == "factor_dim":
        obj["targets"]["s"]["kernel"]["k1"]["k1"]["dim"] = 7
    return json.dumps(obj)


@pytest.mark.parametrize(
    ("how", "what"),
    [
        ("truncated", "not a valid JSON"),
        ("version", "schema version"),
        ("name", "schema name"),
        ("kernel", "whitelist"),
        ("alpha_length", "do not match"),
        ("alpha_tampered", "inconsistent"),
        ("missing", "missing 'X_train'"),
        ("nonfinite", "y_train"),
        ("normalize", "normalize_y"),
        ("factor_dim", "LinearFactor.dim"),
    ],
)
def test_corrupted_or_wrong_version_file_is_a_clear_error(model_file, tmp_path, how, what):
    bad = tmp_path / f"bad_{how}.json"
    bad.write_text(_corrupt(json.loads(model_file.read_text()), how))
    with pytest.raises(ValueError) as exc:
        load(bad)
    msg = str(exc.value)
    assert str(bad) in msg and what in msg


def test_missing_model_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        load(tmp_path / "nope.json")


# --- CLI --------------------------------------------------------------------------------------


def _run_cli(argv, capsys, stdin: str | None = None, monkeypatch=None):
    if stdin is not None:
        monkeypatch.setattr(sys, "stdin", io.StringIO(stdin))
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_query_cli_args_json(model_file, toy_model, capsys):
    rc, out, err = _run_cli(
        [
            "query",
            "--model",
            str(model_file),
            "--xi1",
            "1",
            "4",
            "--xi2",
            "0.3",
            "--mu",
            "2",
            "--json",
        ],
        capsys,
    )
    assert rc == 0 and err == ""
    recs = [json.loads(line) for line in out.splitlines()]
    assert len(recs) == 2
    ref = toy_model.predict([1.0, 4.0], 0.3, 2.0)
    np.testing.assert_allclose([r["pull_off_force"] for r in recs], ref.pull_off_force, 1e-12)
    assert all(r["extrapolated"] is False and r["outside"] == [] for r in recs)


def test_query_cli_human_warns_on_extrapolation(model_file, capsys):
    rc, out, err = _run_cli(
        ["query", "--model", str(model_file), "--xi1", "500", "--xi2", "0.1", "--mu", "1"], capsys
    )
    assert rc == 0
    assert "warning: extrapolating" in err and "xi1 = 500" in err
    assert out.splitlines()[-1].rstrip().endswith("xi1")


@pytest.mark.parametrize("fmt", ["csv", "jsonl"])
def test_query_cli_stdin(model_file, toy_model, capsys, monkeypatch, fmt):
    pts = [(1.0, 0.2, 1.0), (10.0, -0.4, 3.0), (2.0, 0.0, 100.0)]
    if fmt == "csv":
        text = "xi1,xi2,mu\n" + "\n".join(",".join(map(str, p)) for p in pts) + "\n"
    else:
        text = "\n".join(json.dumps(dict(zip(("xi1", "xi2", "mu"), p, strict=True))) for p in pts)
    rc, out, err = _run_cli(
        ["query", "--model", str(model_file), "--stdin", fmt], capsys, text, monkeypatch
    )
    assert rc == 0 and err == ""  # machine mode: the flag is in the record, stderr stays quiet
    recs = [json.loads(line) for line in out.splitlines()]
    ref = toy_model.predict(*np.array(pts).T)
    np.testing.assert_allclose([r["s"] for r in recs], ref.s, rtol=1e-12, atol=1e-14)
    assert [r["extrapolated"] for r in recs] == [False, False, True]
    assert recs[2]["outside"] == ["mu"]


@pytest.mark.parametrize(
    ("argv_extra", "stdin", "what"),
    [
        (["--stdin", "jsonl"], '{"xi1": 1, "xi2": 0.1}\n', "missing mu"),
        (["--stdin", "jsonl"], "not json\n", "line 1: not JSON"),
        (["--stdin", "csv"], "a,b,c\n1,2,3\n", "header"),
        (["--stdin", "csv"], "xi1,xi2,mu\n1,x,2\n", "line 2 xi2"),
        (["--xi1", "1", "--xi2", "0.1"], None, "required"),
        (["--xi1", "1", "2", "--xi2", "0.1", "0.2", "0.3", "--mu", "1"], None, "equal counts"),
        (["--xi1", "-1", "--xi2", "0.1", "--mu", "1"], None, "> 0"),
    ],
)
def test_query_cli_bad_input_exits_2(model_file, capsys, monkeypatch, argv_extra, stdin, what):
    rc, out, err = _run_cli(
        ["query", "--model", str(model_file), *argv_extra], capsys, stdin, monkeypatch
    )
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and what in err


def test_query_cli_corrupt_model_exits_2(tmp_path, capsys):
    bad = tmp_path / "m.json"
    bad.write_text('{"schema": {"name": "ripple-adhesion-surrogate", "version": 99}}')
    rc, _, err = _run_cli(
        ["query", "--model", str(bad), "--xi1", "1", "--xi2", "0", "--mu", "1"], capsys
    )
    assert rc == 2 and "schema version 99" in err and str(bad) in err


def test_fit_cli_on_a_store_like_dataset(tmp_path, capsys, monkeypatch):
    """``ripple fit`` end to end, with ``open_store`` swapped for the toy Dataset."""
    import study.store

    ds = toy_dataset(toy_points(40), n_failed=2)
    monkeypatch.setattr(study.store, "open_store", lambda path, grid=None: ds)
    store = tmp_path / "toy.zarr"
    store.mkdir()
    out = tmp_path / "m.json"
    argv = ["fit", "--store", str(store), "--out", str(out), "--folds", "2", "--restarts", "1"]
    rc, text, err = _run_cli(argv, capsys)
    assert rc == 0, err
    assert "2-fold cross-validation" in text and "2 excluded" in text and out.exists()
    assert Path(load(out).provenance["store"]) == store.resolve()
    rc, _, err = _run_cli(argv, capsys)  # refuses to overwrite without --force
    assert rc == 2 and "--force" in err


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
