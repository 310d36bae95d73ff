"""The surrogate's kernels: generic kernel properties (in the style of scikit-learn's
``sklearn/gaussian_process/tests/test_kernels.py``) for every custom kernel, and the JSON spec."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.gaussian_process.kernels import Matern

from study.surrogate import (
    LinearFactor,
    default_kernel,
    kernel_from_spec,
    kernel_to_spec,
    regime_kernel,
)
from study.surrogate.eval_kernels import kernel_auto, kernel_cross, kernel_diag
from study.surrogate.kernels import AmplitudeWhite, dissipation_kernel


def test_linear_factor_spec_round_trip():
    from sklearn.gaussian_process.kernels import Matern

    k = LinearFactor(1, 0.37) * (2.0 * Matern([0.3, 0.5, 2.0], nu=2.5))
    k2 = kernel_from_spec(json.loads(json.dumps(kernel_to_spec(k))))
    X = np.random.default_rng(1).random((7, 3))
    np.testing.assert_array_equal(k(X), k2(X))
    # the factor vanishes on its plane: rows and columns of points with x_1 = zero are 0
    X[2, 1] = 0.37
    assert np.all(k(X)[2] == 0.0) and np.all(k(X)[:, 2] == 0.0)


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


# --- generic kernel properties --------------------------------------------------------------------
# Every kernel the surrogate builds, at hyperparameters like fitted ones (the demo's regime GP:
# length scales 0.1-2.2, amplitude 2.2^2, noise at its 1e-10 floor) and at the defaults.

ZERO_U = 0.37  # a unit-cube xi2 of the smooth sphere, as regime_kernel is given it


KERNELS = {
    "linear_factor": LinearFactor(1, ZERO_U),
    "linear_factor_x_matern": LinearFactor(1, ZERO_U) * Matern([0.3, 0.5, 2.0], nu=2.5),
    "regime": regime_kernel(ZERO_U),
    "regime_without_factor": regime_kernel(None),
    "default": default_kernel(),
    "regime_fitted_like": regime_kernel(ZERO_U).set_params(
        k1__k2__k1__constant_value=2.2**2,
        k1__k2__k2__length_scale=np.array([0.1, 0.509, 2.21]),
        k2__noise_level=1e-10,
    ),
    "default_fitted_like": default_kernel().set_params(
        k1__k1__constant_value=1.22**2,
        k1__k2__length_scale=np.array([0.204, 0.45, 1.48]),
        k2__noise_level=1e-10,
    ),
    # the W_d GP's growing noise, at its defaults and as the jkr box's Sobol design fitted it
    "dissipation_growing": dissipation_kernel(amplitude_zero=ZERO_U),
    "dissipation_growing_fitted_like": dissipation_kernel(amplitude_zero=ZERO_U).set_params(
        k1__k1__constant_value=1.84**2,
        k1__k2__length_scale=np.array([0.417, 0.837, 1.65]),
        k2__noise_level=1.2e-3,
        k2__gain=2649.0,
    ),
}
#: the kernels with a WhiteKernel term: k(X) and k(X, X) differ by its noise on the diagonal
WITH_WHITE = {
    "regime",
    "regime_without_factor",
    "default",
    "regime_fitted_like",
    "default_fitted_like",
    "dissipation_growing",
    "dissipation_growing_fitted_like",
}


@pytest.fixture(scope="module")
def X():
    X = np.random.default_rng(3).random((9, 3))
    X[4, 1] = ZERO_U  # one point on the factor's plane
    return X


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_gradient_matches_finite_differences(name, X):
    """d K / d theta (theta: log hyperparameters) against central differences.

    Step 1e-6 in log space: truncation h^2/6 |d^3 K / d theta^3| (entries O(1): ~1e-13) and
    round-off eps |K| / h (~1e-10); 1e-7 absolute leaves room for both.
    """
    k = KERNELS[name]
    K, dK = k(X, eval_gradient=True)
    assert dK.shape == (len(X), len(X), k.n_dims)
    np.testing.assert_array_equal(K, k(X))
    h = 1e-6
    for i in range(k.n_dims):
        e = np.zeros(k.n_dims)
        e[i] = h
        fd = (k.clone_with_theta(k.theta + e)(X) - k.clone_with_theta(k.theta - e)(X)) / (2 * h)
        np.testing.assert_allclose(dK[:, :, i], fd, rtol=1e-6, atol=1e-7, err_msg=f"theta[{i}]")


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_diag_is_the_full_matrix_diagonal(name, X):
    k = KERNELS[name]
    # the same products of the same floats: round-off only
    np.testing.assert_allclose(k.diag(X), np.diag(k(X)), rtol=1e-12, atol=0)


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_is_symmetric_and_positive_semidefinite(name, X):
    k = KERNELS[name]
    K = k(X)
    np.testing.assert_array_equal(K, K.T)
    # rank-deficient kernels (LinearFactor is rank one, and zero on the plane's point) have
    # eigenvalues at 0 up to round-off: eps times the largest, with a factor 100 of margin
    ev = np.linalg.eigvalsh(K)
    assert ev.min() >= -100 * np.finfo(float).eps * max(ev.max(), 1.0)


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_auto_and_cross_covariance_agree(name, X):
    k = KERNELS[name]
    Y = np.random.default_rng(4).random((5, 3))
    np.testing.assert_allclose(k(X, Y), k(Y, X).T, rtol=1e-14, atol=0)
    white = k(X) - k(X, X)
    if name in WITH_WHITE:
        # scikit-learn's convention: the white noise belongs to k(X) only, not to k(X, Y)
        # (a growing noise's level at each point: its own diag, which the next test pins)
        noise = k.k2.diag(X)
        np.testing.assert_allclose(white, np.diag(noise), rtol=1e-10, atol=1e-14)
    else:
        np.testing.assert_allclose(white, 0.0, atol=1e-14)
    # the factor (x_1 - zero)(y_1 - zero) depends on where x and y are, not only on x - y
    assert k.is_stationary() is (name.startswith("default") or name.endswith("without_factor"))


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_clone_and_get_params_round_trip(name):
    k = KERNELS[name]
    c = clone(k)
    assert c == k and c is not k
    assert type(k)(**k.get_params(deep=False)) == k
    # hyperparameters survive a clone after a change (sklearn's test_kernel_clone_after_set_params)
    if k.n_dims:
        theta = k.theta + 0.25
        k2 = k.clone_with_theta(theta)
        np.testing.assert_allclose(clone(k2).theta, theta, rtol=1e-14)
    for p, v in k.get_params().items():
        w = c.get_params()[p]
        assert np.all(np.asarray(v == w)), p


@pytest.mark.parametrize("name", list(KERNELS))
def test_kernel_json_spec_round_trip(name, X):
    k = KERNELS[name]
    k2 = kernel_from_spec(json.loads(json.dumps(kernel_to_spec(k))))
    assert k2 == k
    # JSON floats round-trip exactly, so the matrices are equal bit for bit
    np.testing.assert_array_equal(k2(X), k(X))
    np.testing.assert_array_equal(k2.bounds, k.bounds)


def test_linear_factor_has_no_hyperparameters():
    k = LinearFactor(1, ZERO_U)
    assert k.hyperparameters == [] and k.n_dims == 0 and k.theta.size == 0
    assert repr(k) == "LinearFactor(dim=1, zero=0.37)"
    with pytest.raises(ValueError, match="Gradient"):
        k(np.ones((2, 3)), np.ones((2, 3)), eval_gradient=True)


def test_amplitude_white_is_white_kernel_at_unit_gain_and_grows_by_its_gain():
    """Gain 1: the WhiteKernel's matrix exactly; gain g: the level times g at a unit-cube distance
    1 from the plane, either side, and the same at the plane whatever the other inputs (exp and
    log: round-off only, 1e-12)."""
    from sklearn.gaussian_process.kernels import WhiteKernel

    X = np.random.default_rng(5).random((6, 3))
    np.testing.assert_array_equal(AmplitudeWhite(0.3, 1.0, 1, ZERO_U)(X), WhiteKernel(0.3)(X))
    k = AmplitudeWhite(1e-4, 500.0, dim=1, zero=0.5)
    at, above, below, elsewhere = k.diag(
        np.array([[0.2, 0.5, 0.7], [0.2, 1.5, 0.7], [0.9, -0.5, 0.1], [0.9, 0.5, 0.1]])
    )
    assert at == elsewhere == pytest.approx(1e-4, rel=1e-12)
    assert above / at == pytest.approx(500.0, rel=1e-12) and below == pytest.approx(
        above, rel=1e-12
    )
    assert k.n_dims == 2 and k.is_stationary() is False


@pytest.mark.parametrize("name", ["dissipation_growing", "dissipation_growing_fitted_like"])
def test_the_numpy_evaluator_reads_the_growing_noise_as_scikit_learn(name, X):
    """The model file's kernel tree evaluated without scikit-learn (study.surrogate.eval_kernels,
    the format page's rule) gives scikit-learn's matrices: the same formula in another order of
    operations, so equal to round-off (1e-12 relative)."""
    k = KERNELS[name]
    spec = json.loads(json.dumps(kernel_to_spec(k)))
    Y = np.random.default_rng(6).random((4, 3))
    np.testing.assert_allclose(kernel_auto(spec, X), k(X), rtol=1e-12, atol=0)
    np.testing.assert_allclose(kernel_cross(spec, Y, X), k(Y, X), rtol=1e-12, atol=0)
    np.testing.assert_allclose(kernel_diag(spec, Y), k.diag(Y), rtol=1e-12, atol=0)


@pytest.mark.parametrize(
    "change",
    [
        {"gain": -3.0},
        {"gain": 0.0},
        {"gain": "2"},
        {"gain": float("inf")},
        {"dim": 3},
        {"dim": True},
    ],
)
def test_a_growing_noise_with_a_bad_gain_or_input_is_refused(change):
    spec = {**kernel_to_spec(AmplitudeWhite(1e-3, 30.0, 1, 0.5)), **change}
    with pytest.raises(ValueError, match=r"gain|dim"):
        kernel_from_spec(spec)
