"""The surrogate's model file: JSON round trip, format versions, corrupted files, and the
pure-numpy evaluator (``study.surrogate.io``, ``study.surrogate.eval``).

``tests/data/surrogate_v1.json`` and ``surrogate_v2.json`` were written by the code of format
versions 1 (commit 061558d) and 2 (before ``study/surrogate/`` became a package), each with its
writer's own predictions beside it (``*_expected.json``): old files must load and predict as
their writer did.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import query_points, toy, toy_points, toy_smooth

from study.surrogate import SCHEMA_NAME, SCHEMA_VERSION, fit_arrays, load
from study.surrogate import eval as surrogate_eval

DATA = Path(__file__).parent / "data"


def test_json_round_trip_gives_identical_predictions(toy_model, toy_model_file):
    loaded = load(toy_model_file)
    pts = query_points(pad=0.3)  # include extrapolated points: far from data the same holds
    a, b = toy_model.predict(*pts), loaded.predict(*pts)
    for key in a.keys():
        if key in ("extrapolated",):
            np.testing.assert_array_equal(a[key], b[key])
            continue
        # Refit with optimizer=None at the stored hyperparameters (JSON floats round-trip
        # exactly) recomputes the same Cholesky factor: agreement to round-off, 1e-10 asked.
        np.testing.assert_allclose(a[key], b[key], rtol=1e-10, atol=1e-12, err_msg=key)


def test_file_is_plain_json_with_whitelisted_kernels(toy_model_file):
    obj = json.loads(toy_model_file.read_text())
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


def test_numpy_evaluator_equals_sklearn(toy_model, toy_model_file):
    from study.surrogate import eval_check, eval_kernels

    for module in (
        surrogate_eval,
        eval_check,
        eval_kernels,
    ):  # the evaluator, its check, its kernels
        assert "sklearn" not in open(module.__file__).read().replace("scikit-learn", "")
    mdl = surrogate_eval.load_json(toy_model_file)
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
def test_corrupted_or_wrong_version_file_is_a_clear_error(toy_model_file, tmp_path, how, what):
    bad = tmp_path / f"bad_{how}.json"
    bad.write_text(_corrupt(json.loads(toy_model_file.read_text()), how))
    with pytest.raises(ValueError) as exc:
        load(bad)
    msg = str(exc.value)
    assert str(bad) in msg and what in msg


def test_missing_model_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        load(tmp_path / "nope.json")


@pytest.mark.parametrize("version", [1, 2])
def test_files_written_by_older_code_load_and_predict_as_written(version):
    path = DATA / f"surrogate_v{version}.json"
    exp = json.loads((DATA / f"surrogate_v{version}_expected.json").read_text())
    p = load(path).predict(*exp["query"])
    assert p.extrapolated.tolist() == exp["extrapolated"]
    for key, ref in exp["prediction"].items():
        # The writer's own predictions; the reader refits at the stored hyperparameters, so the
        # Cholesky factor is recomputed: round-off only (1e-10, as for the round trip).
        np.testing.assert_allclose(p[key], ref, rtol=1e-10, atol=1e-12, err_msg=key)
    got = surrogate_eval.mean(surrogate_eval.load_json(path), *exp["query"])
    for key in ("pull_off_force", "s", "pull_off_smooth"):
        np.testing.assert_allclose(got[key], exp["prediction"][key], rtol=1e-10, atol=1e-10)


def test_evaluator_imports_neither_sklearn_nor_scipy():
    code = (
        "import sys, study.surrogate.eval; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('sklearn', 'scipy')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
