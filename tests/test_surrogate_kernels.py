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
}
#: the kernels with a WhiteKernel term: k(X) and k(X, X) differ by its noise on the diagonal
WITH_WHITE = {
    "regime",
    "regime_without_factor",
    "default",
    "regime_fitted_like",
    "default_fitted_like",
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
        noise = next(v for p, v in k.get_params().items() if p.endswith("noise_level"))
        np.testing.assert_allclose(white, noise * np.eye(len(X)), rtol=1e-10, atol=1e-14)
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
