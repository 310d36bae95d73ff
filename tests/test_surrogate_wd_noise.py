"""The physics-informed W_d GP's noise (study.surrogate.wd_noise): one level, or one growing with
the ripple's amplitude, chosen by the design's k-fold RMSE, and carried by the model file
(format version 8, kernel class ``AmplitudeWhite``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import toy, toy_points, toy_smooth

from study.surrogate import eval as ev
from study.surrogate import fit_arrays, load
from study.surrogate.report import format_report
from study.surrogate.wd_noise import choose_wd_noise

SMOOTH = {
    "mu": np.geomspace(0.3, 10.0, 12),
    "pull_off_force": toy_smooth(np.geomspace(0.3, 10.0, 12)),
}


def _wd_with_jumps(X: np.ndarray) -> np.ndarray:
    """The toy's W_d plus a scatter that grows with the amplitude (std 0.05 |xi2| / 0.3, none on
    the smooth sphere): the loop's jumps, as a seeded pseudo-noise."""
    _fc, wd = toy(*X.T)
    return wd + 0.05 * np.abs(X[:, 1]) / 0.3 * np.random.default_rng(1).standard_normal(len(X))


@pytest.fixture(scope="module")
def jumpy_model():
    X = toy_points(96)
    fc, _ = toy(*X.T)
    return fit_arrays(X, fc, np.maximum(_wd_with_jumps(X), 0.0), SMOOTH, prior="guduru",
                      prior_nodes=(9, 7), n_restarts=1, cv_folds=0)  # fmt: skip


def test_a_scatter_that_grows_with_the_amplitude_gets_the_growing_noise(jumpy_model):
    """The choice is recorded with both RMSEs, kept where the growing noise's is 5% lower, and
    the W_d GP then has a gain > 1 (the noise grows away from the smooth sphere's plane)."""
    c = jumpy_model.fit_options["wd_noise"]
    assert c["growing"] and c["rmse_growing"] <= 0.95 * c["rmse_single"]
    tree = jumpy_model.to_json()["targets"]["asinh_dissipated_energy"]["kernel"]
    assert "AmplitudeWhite" in json.dumps(tree)
    assert "AmplitudeWhite" not in json.dumps(jumpy_model.to_json()["targets"]["s"]["kernel"])
    noise = jumpy_model.gps["asinh_dissipated_energy"].kernel_.k2.k2  # (under the calibration)
    assert noise.gain > 1.0 and noise.dim == 1
    # ripple fit's report says which noise it kept, with both errors
    assert "W_d noise: growing with the ripple's amplitude (k-fold RMSE" in format_report(
        jumpy_model
    )


def test_the_fitted_noise_grows_with_the_amplitude_as_the_scatter_does(jumpy_model):
    """The toy's scatter has 18 times the std at |xi2| = 0.9 that it has at 0.05 (324 in
    variance; the toy's box is xi2 in [-1, 1]); the fitted noise level must grow by at least 10
    between them (in variance: a loose bound, the likelihood's estimate of a variance ratio from
    96 points is rough), on either side of the smooth sphere alike, and the W_d interval must be
    wider there."""
    q = np.array([[6.0, 0.05, 1.5], [6.0, 0.9, 1.5], [6.0, -0.9, 1.5]])
    U = jumpy_model.to_unit(q)
    noise = jumpy_model.gps["asinh_dissipated_energy"].kernel_.k2.k2.diag(U)
    assert noise[1] > 10.0 * noise[0] and noise[2] > 10.0 * noise[0]
    _, sd = jumpy_model.predict_latent(U, "asinh_dissipated_energy")
    assert sd[1] > sd[0] and sd[2] > sd[0]


def test_a_one_level_scatter_keeps_one_level():
    """A smooth target with the same scatter everywhere (100 points): the growing noise does not
    win by the margin."""
    rng = np.random.default_rng(0)
    U = rng.random((100, 3))
    y = np.sin(3 * U[:, 0]) + 0.1 * rng.standard_normal(100)
    assert not choose_wd_noise(U, y, None, 0.0, folds=5, n_restarts=1, seed=0)["growing"]


def test_the_model_file_is_version_8_and_both_readers_agree(jumpy_model, tmp_path):
    """Saved, loaded (scikit-learn) and read by the numpy evaluator: the same W_d mean and std
    (the file's tolerance, 1e-9); the same file marked version 7 is refused by both readers."""
    path = jumpy_model.save(tmp_path / "m.json")
    obj = json.loads(path.read_text())
    assert obj["schema"]["version"] == 8
    X = toy_points(16, seed=3)
    a = jumpy_model.predict(*X.T)
    b = load(path).predict(*X.T)
    c = ev.predict(ev.load(path), *X.T)
    for key in ("dissipated_energy", "dissipated_energy_std"):
        for got in (b[key], c[key]):
            np.testing.assert_allclose(np.ravel(got), np.ravel(a[key]), rtol=1e-9, atol=1e-9)
    obj["schema"]["version"] = 7
    path.write_text(json.dumps(obj))
    with pytest.raises(ValueError, match="AmplitudeWhite needs version 8"):
        ev.load(path)
    with pytest.raises(ValueError, match="AmplitudeWhite needs version 8"):
        load(path)
