"""The surrogate's kernels and their JSON spec."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.gaussian_process.kernels import Matern

from study.surrogate import (
    LinearFactor,
    kernel_from_spec,
    kernel_to_spec,
)


def test_linear_factor_spec_round_trip():

    k = LinearFactor(1, 0.37) * (2.0 * Matern([0.3, 0.5, 2.0], nu=2.5))
    k2 = kernel_from_spec(json.loads(json.dumps(kernel_to_spec(k))))
    X = np.random.default_rng(1).random((7, 3))
    np.testing.assert_array_equal(k(X), k2(X))
    # the factor vanishes on its plane: rows and columns of points with x_1 = zero are 0
    X[2, 1] = 0.37
    assert np.all(k(X)[2] == 0.0) and np.all(k(X)[:, 2] == 0.0)


def test_kernel_spec_round_trip_and_whitelist():
    from sklearn.gaussian_process.kernels import RBF, DotProduct, WhiteKernel

    k = 2.0 * RBF([0.3, 2.0]) + WhiteKernel(1e-3) + Matern(0.5, nu=1.5)
    k2 = kernel_from_spec(json.loads(json.dumps(kernel_to_spec(k))))
    X = np.random.default_rng(0).random((6, 2))
    np.testing.assert_array_equal(k(X), k2(X))
    with pytest.raises(ValueError, match="whitelist"):
        kernel_to_spec(DotProduct())
    with pytest.raises(ValueError, match="whitelist"):
        kernel_from_spec({"class": "os.system", "k1": {}})
