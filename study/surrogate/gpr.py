"""One Gaussian process: build, fit (and say which hyperparameters ended on a bound), refit.

Units contract: inputs in the unit cube of the training box (dimensionless); targets in the
transformed space of :mod:`study.surrogate.transforms` (dimensionless).  A GP predicts
``y_std * k(x, X) alpha + y_mean`` with ``(y_mean, y_std)`` from :func:`gp_normalisation`.

Two normalisations: scikit-learn's ``normalize_y=True`` (centre and scale) and
:class:`ScaleOnlyGPR` (``normalize_y = "scale"``: scale only, for the regime GP whose kernel
vanishes on a plane).  :func:`fit_gpr` reports the fit's warning signs from the fitted objects
themselves, not from the text of scikit-learn's warnings: the free hyperparameters that sit on a
bound (the test scikit-learn applies before its ``ConvergenceWarning``) and optimizer runs that
stopped short of convergence (the L-BFGS-B status, recorded by :class:`LBFGS`).
"""

from __future__ import annotations

import warnings
from contextlib import AbstractContextManager, nullcontext

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import Kernel

from study.surrogate.kernels import default_kernel

__all__ = [
    "LBFGS",
    "NOT_CONVERGED",
    "SMALL_N",
    "ScaleOnlyGPR",
    "blas_threads",
    "fit_gpr",
    "gp_normalisation",
    "hyperparameters_at_bound",
    "make_gpr",
    "refit_fixed",
    "scale_std",
]

#: Below this many training points BLAS threads cost more than they give (measured: a 67-point
#: fit with 3 starts took 2.0 s on 2 OpenBLAS threads of a loaded 2-core machine, 0.29 s on one).
SMALL_N = 1000
#: The warning sign :func:`fit_gpr` lists when an optimizer run did not converge.
NOT_CONVERGED = "optimizer did not converge"


class ScaleOnlyGPR(GaussianProcessRegressor):
    """A GPR whose targets are divided by their RMS but not centred (``normalize_y = "scale"``).

    ``normalize_y=True`` would add the training mean back to every prediction, which breaks a
    kernel whose sample paths vanish on a plane (:class:`~study.surrogate.kernels.LinearFactor`):
    the GP's prior mean must stay 0 there.  Predictions are scaled back by ``y_scale_`` (set by
    :meth:`fit`).

    Examples
    --------
    The targets are divided by their RMS (here 2), not centred:

    >>> gp = ScaleOnlyGPR(optimizer=None).fit(np.array([[0.0], [1.0]]), np.array([2.0, -2.0]))
    >>> gp.y_scale_
    2.0
    """

    def fit(self, X, y):
        y = np.asarray(y, dtype=float)
        r = float(np.sqrt(np.mean(y**2))) if y.size else 1.0
        self.y_scale_ = r if r > 10.0 * np.finfo(float).eps else 1.0
        return super().fit(X, y / self.y_scale_)

    def predict(self, X, return_std=False, return_cov=False):
        out = super().predict(X, return_std=return_std, return_cov=return_cov)
        r = self.y_scale_
        if not (return_std or return_cov):
            return out * r
        m, second = out
        return m * r, second * (r if return_std else r * r)


class LBFGS:
    """scikit-learn's ``"fmin_l_bfgs_b"`` optimizer (the same ``scipy.optimize.minimize`` call),
    as a callable that records each run's L-BFGS-B status (0: converged) in ``status``.

    scikit-learn only says a run failed through the text of a ``ConvergenceWarning``; the status
    is the fact itself.

    Examples
    --------
    >>> opt, x = LBFGS(), np.linspace(0.0, 1.0, 5)
    >>> gp = make_gpr(default_kernel(1), optimize=True, n_restarts=0, seed=0, nugget=1e-10)
    >>> _ = gp.set_params(optimizer=opt).fit(x[:, None], np.sin(3 * x))
    >>> opt.status  # one run, and L-BFGS-B's status 0: converged
    [0]
    """

    def __init__(self):
        self.status: list[int] = []

    def __call__(self, obj_func, initial_theta, bounds):
        from scipy.optimize import minimize

        res = minimize(obj_func, initial_theta, method="L-BFGS-B", jac=True, bounds=bounds)
        self.status.append(int(res.status))
        return res.x, res.fun

    def __repr__(self) -> str:
        return "LBFGS()"


def make_gpr(
    kernel: Kernel,
    *,
    optimize: bool,
    n_restarts: int,
    seed: int,
    nugget: float,
    normalize: bool | str = True,
) -> GaussianProcessRegressor:
    """A GPR; ``normalize=True``: scikit-learn's ``normalize_y``; ``"scale"``:
    :class:`ScaleOnlyGPR`.

    Examples
    --------
    >>> type(make_gpr(default_kernel(3), optimize=False, n_restarts=0, seed=0, nugget=1e-10, normalize="scale")).__name__
    'ScaleOnlyGPR'
    """
    if normalize not in (True, "scale"):
        raise ValueError(f"normalize_y = {normalize!r} must be true or 'scale'")
    cls = ScaleOnlyGPR if normalize == "scale" else GaussianProcessRegressor
    return cls(
        kernel=kernel,
        alpha=nugget,
        optimizer=LBFGS() if optimize else None,
        n_restarts_optimizer=n_restarts if optimize else 0,
        normalize_y=normalize is True,
        random_state=seed,
    )


def refit_fixed(gp: GaussianProcessRegressor, X, y) -> GaussianProcessRegressor:
    """A copy of ``gp`` (same class, nugget, normalisation) refit to ``(X, y)`` at its fitted
    hyperparameters (``optimizer=None``), e.g. for a kriging-believer update.

    Examples
    --------
    At the same hyperparameters on the same data: the same weights.

    >>> X, y = np.array([[0.0], [0.5], [1.0]]), np.array([0.0, 1.0, 0.0])
    >>> gp, _ = fit_gpr(X, y, n_restarts=0, seed=0)
    >>> bool(np.allclose(refit_fixed(gp, X, y).alpha_, gp.alpha_))
    True
    """
    from sklearn.base import clone

    return clone(gp).set_params(kernel=gp.kernel_, optimizer=None, n_restarts_optimizer=0).fit(X, y)


def scale_std(gp: GaussianProcessRegressor, X, y, factor: float) -> GaussianProcessRegressor:
    """A copy of the fitted ``gp`` whose predictive standard deviation is ``factor`` times its
    own and whose mean is the same: the kernel ``ConstantKernel(factor**2, "fixed") * kernel_``
    and the nugget times ``factor**2``, refit to ``(X, y)`` at those hyperparameters.

    Scaling the whole covariance (noise and nugget included) leaves ``K^-1 y`` times
    ``factor**-2`` and so the mean ``k K^-1 y`` unchanged, and multiplies every variance by
    ``factor**2``: a calibration of the spread only (:mod:`study.surrogate.validation`).

    Examples
    --------
    The mean stays, the std doubles (rounding aside):

    >>> X, y = np.array([[0.0], [0.5], [1.0]]), np.array([0.0, 1.0, 0.0])
    >>> gp, _ = fit_gpr(X, y, n_restarts=0, seed=0)
    >>> m, sd = gp.predict(np.array([[0.25]]), return_std=True)
    >>> m2, sd2 = scale_std(gp, X, y, 2.0).predict(np.array([[0.25]]), return_std=True)
    >>> bool(np.isclose(m2, m)[0]), bool(np.isclose(sd2, 2 * sd)[0])
    (True, True)
    """
    from sklearn.base import clone
    from sklearn.gaussian_process.kernels import ConstantKernel

    f2 = float(factor) ** 2
    kernel = ConstantKernel(f2, "fixed") * gp.kernel_
    new = clone(gp).set_params(
        kernel=kernel, alpha=gp.alpha * f2, optimizer=None, n_restarts_optimizer=0
    )
    with blas_threads(len(X)):
        return new.fit(X, y)


def blas_threads(n: int) -> AbstractContextManager:
    """One BLAS thread for small problems (their matrices are too small to split), else no limit.

    Examples
    --------
    >>> with blas_threads(10):  # a small problem: one BLAS thread inside
    ...     pass
    """
    if n >= SMALL_N:
        return nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1, user_api="blas")


def hyperparameters_at_bound(kernel: Kernel) -> list[str]:
    """The free hyperparameters of a fitted kernel that sit on a bound, as
    ``"<name>[<dim>] (lower|upper)"``.

    The test is scikit-learn's own (``np.isclose`` of ``theta`` and the bounds, both in log
    space), applied to the kernel rather than read back from its warning's text.

    Examples
    --------
    >>> from sklearn.gaussian_process.kernels import RBF
    >>> hyperparameters_at_bound(RBF(length_scale=1e-5, length_scale_bounds=(1e-5, 1.0)))
    ['length_scale[0] (lower)']
    """
    close = np.isclose(kernel.bounds, np.atleast_2d(kernel.theta).T)
    out, i = [], 0
    for hyp in kernel.hyperparameters:
        if hyp.fixed:
            continue
        for d in range(hyp.n_elements):
            if close[i, 0]:
                out.append(f"{hyp.name}[{d}] (lower)")
            elif close[i, 1]:
                out.append(f"{hyp.name}[{d}] (upper)")
            i += 1
    return out


def fit_gpr(
    X, y, *, n_restarts, seed, nugget=1e-10, kernel=None, normalize=True
) -> tuple[GaussianProcessRegressor, list[str]]:
    """Fit one GP (optimised hyperparameters, ``n_restarts`` restarts from ``seed``).

    Returns the GP and its warning signs, sorted: :func:`hyperparameters_at_bound` of the fitted
    kernel, and :data:`NOT_CONVERGED` when an optimizer run stopped short.

    Examples
    --------
    >>> gp, signs = fit_gpr(np.array([[0.0], [0.5], [1.0]]), np.array([0.0, 1.0, 0.0]), n_restarts=0, seed=0)
    >>> bool(np.allclose(gp.predict(np.array([[0.5]])), 1.0, atol=1e-3))  # it interpolates
    True
    """
    gp = make_gpr(
        kernel if kernel is not None else default_kernel(X.shape[1]),
        optimize=True,
        n_restarts=n_restarts,
        seed=seed,
        nugget=nugget,
        normalize=normalize,
    )
    with warnings.catch_warnings(), blas_threads(len(X)):
        # scikit-learn's ConvergenceWarnings say in words what the signs below state as facts;
        # other warnings pass through.
        warnings.simplefilter("ignore", ConvergenceWarning)
        gp.fit(X, y)
    signs = set(hyperparameters_at_bound(gp.kernel_))
    if any(s != 0 for s in gp.optimizer.status):
        signs.add(NOT_CONVERGED)
    return gp, sorted(signs)


def _y_norm(y: np.ndarray) -> tuple[float, float]:
    """The (mean, std) normalize_y uses: for one target scikit-learn replaces only a std of
    exactly 0 by 1 (``_handle_zeros_in_scale`` of a scalar), so a target constant to round-off
    (std 4e-17: a prior that fits 4 runs exactly) keeps its tiny std here too."""
    m, s = float(np.mean(y)), float(np.std(y))
    return m, (s if s > 0.0 else 1.0)


def gp_normalisation(gp: GaussianProcessRegressor, y: np.ndarray) -> tuple[float, float]:
    """``(y_mean, y_std)`` of a fitted GP: prediction ``= y_std * k alpha + y_mean``.

    Examples
    --------
    >>> gp = make_gpr(default_kernel(1), optimize=False, n_restarts=0, seed=0, nugget=1e-10)
    >>> y = np.array([1.0, 3.0])
    >>> gp_normalisation(gp.fit(np.array([[0.0], [1.0]]), y), y)  # scikit-learn's: mean, std
    (2.0, 1.0)
    """
    if isinstance(gp, ScaleOnlyGPR):
        return 0.0, float(gp.y_scale_)
    return _y_norm(y)
