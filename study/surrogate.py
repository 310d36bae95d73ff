"""Gaussian-process surrogate of a sweep store: fit, validate, export to JSON, load and query.

Units contract
--------------
Inputs ``xi1`` (ripple wavenumber k c_r), ``xi2`` (ripple amplitude 3 pi A R / (4 c_r^2)) and ``mu``
(Tabor parameter) are dimensionless.  The pull-off force ``F_c`` is in units of 3 pi R w (positive,
the JKR smooth-sphere value is 1/2), the dissipated energy ``W_d`` in units of 3 pi w c_r^2, and the
regime variable ``s = ln(F_c / F_c,smooth(mu))`` is dimensionless (``s > 0``: the ripple
strengthens the contact).

Model
-----
Three independent :class:`~sklearn.gaussian_process.GaussianProcessRegressor` (one per target,
because a multi-output GPR shares one kernel and the targets have different length scales), each
with kernel ``ConstantKernel * Matern(nu=2.5, one length scale per input) + WhiteKernel``,
``normalize_y=True`` and ``n_restarts_optimizer`` restarts from a fixed ``random_state``:

* ``log_pull_off_force``: ``ln F_c``; ``F_c`` is positive and varies by factors, so the log is
  smoother.
* ``asinh_dissipated_energy``: ``asinh(W_d / scale)``, ``scale`` the median of the positive
  ``W_d``; behaves like a log for large ``W_d`` but is finite at the exact zeros of hysteresis-free
  points.
* ``s``: ``ln(F_c / F_c,smooth(mu))`` with ``F_c,smooth`` the solver's smooth-sphere pull-off at the
  same ``mu``.  We fit ``s`` directly rather than deriving it from the ``ln F_c`` GP: it is the
  natural continuous regime variable (the boundary is its zero level set), its mean and std give
  ``P(strengthening) = Phi(mean_s / std_s)`` without propagating the reference's interpolation
  error, and the GP can pick length scales that suit the boundary rather than the overall force
  level (which is dominated by the ``mu`` dependence shared with the smooth sphere).  Its kernel
  carries the smooth-sphere limit ``s(xi1, 0, mu) = 0`` (zero amplitude is the smooth sphere): a
  fixed factor ``(u_xi2 - u_0)(u_xi2' - u_0)`` times the Matern (:class:`LinearFactor`), so the GP
  is ``s = xi2 h(x)`` and the strengthening/weakening switch across ``xi2 = 0`` costs no solver
  runs; its targets are scaled but not centred (:class:`ScaleOnlyGPR`), and its length scales are
  bounded below by :data:`S_LENGTH_SCALE_MIN` = 0.1 (``smooth_limit=False`` drops the factor, not
  the bound).

Inputs are mapped to the unit cube of the training bounding box, after ``log10`` for inputs that
span more than a decade with a positive minimum (usually ``mu`` and ``xi1``; ``xi2`` can be zero or
negative and stays linear).  The target transforms are done by hand because
``TransformedTargetRegressor`` drops ``return_std`` (scikit-learn#24638).

The fitted model is exported as one versioned JSON file (no pickle): see
``docs/surrogate-format.md`` and :mod:`study.surrogate_eval` for a pure-numpy evaluator of the mean.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import ndtr
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import (
    RBF,
    ConstantKernel,
    Kernel,
    Matern,
    Product,
    Sum,
    WhiteKernel,
)

from study import smooth_reference

__all__ = [
    "READABLE_VERSIONS",
    "SCHEMA_NAME",
    "SCHEMA_VERSION",
    "LinearFactor",
    "Prediction",
    "ScaleOnlyGPR",
    "Surrogate",
    "default_kernel",
    "fit_arrays",
    "fit_dataset",
    "fit_store",
    "format_report",
    "gp_normalisation",
    "kernel_from_spec",
    "kernel_to_spec",
    "load",
    "refit_fixed",
    "regime_kernel",
    "training_arrays",
]

SCHEMA_NAME = "ripple-adhesion-surrogate"
#: Version 2 added the ``LinearFactor`` kernel class and ``normalize_y = "scale"`` (the regime GP's
#: smooth-sphere limit); version 1 files are a subset of version 2 and are still read.
SCHEMA_VERSION = 2
READABLE_VERSIONS = (1, 2)

INPUTS = ("xi1", "xi2", "mu")
#: GP name -> name of the quantity in original units.
TARGETS = {
    "log_pull_off_force": "pull_off_force",
    "asinh_dissipated_energy": "dissipated_energy",
    "s": "s",
}
#: Two-sided 95% normal quantile.
Z95 = 1.959963984540054
#: |s| below this counts as "on the boundary" in the regime score (smooth-sphere points have s = 0).
S_TIE = 1e-9

DEFAULT_RESTARTS = 5
DEFAULT_SEED = 0
DEFAULT_FOLDS = 5
#: Lower bound of the regime GP's length scales (unit cube; the other GPs keep 1e-2).  A length
#: scale below a tenth of the box is not resolved by designs of a few dozen points (spacing 0.15-0.3
#: in 2-3 inputs), yet fits to such real designs sometimes preferred it: a second likelihood mode in
#: xi2 (0.05 against 0.37, under 1 nat apart, driven by the kink where the detachment changes near
#: xi1 = 6.6, xi2 < -0.15), with which the GP reverts to its prior mean between the points and
#: misclassifies a third of the box.  Measured at mu = 1 with 25 runs refined from a 3 x 3 grid,
#: five seeds, 2048 held-out points: with the bound at 1e-2 one seed ended at 0.57, at 0.05 one at
#: 0.70, at 0.1 all five at 0.96-0.98 (benchmarks/bench_surrogate.py --real --ablation).  Regime
#: boundaries finer than ~0.1 of the box are smoothed; lower it for a store dense enough to
#: resolve them.
S_LENGTH_SCALE_MIN = 0.1


# --------------------------------------------------------------------------------------------
# kernels
# --------------------------------------------------------------------------------------------


def default_kernel(n_dim: int = 3) -> Kernel:
    """``ConstantKernel * Matern(nu=2.5, ARD) + WhiteKernel`` with finite bounds.

    Finite bounds are needed by the optimizer restarts (they draw log-uniformly inside them).  The
    length-scale bounds (1e-2, 1e2) mean the same thing in every dimension because inputs live in
    the unit cube; the noise bound is relative to the standardised target (``normalize_y``), and
    the BEM output is deterministic up to solver tolerance, so the noise floor may go down to 1e-10.
    """
    return ConstantKernel(1.0, (1e-3, 1e3)) * Matern(
        length_scale=np.ones(n_dim), length_scale_bounds=(1e-2, 1e2), nu=2.5
    ) + WhiteKernel(1e-6, (1e-10, 1e-1))


class LinearFactor(Kernel):
    """``k(a, b) = (a[dim] - zero) (b[dim] - zero)``: a fixed rank-one kernel (no hyperparameters).

    As a factor of a product kernel it makes every sample path of the GP vanish on the plane
    ``x[dim] = zero``: the regime GP uses it with ``dim = 1`` (xi2) and ``zero`` the unit-cube
    coordinate of ``xi2 = 0``, because a ripple of zero amplitude is the smooth sphere, so
    ``s(xi1, 0, mu) = 0`` exactly (the solver returns the smooth run's F_c bit for bit there).  The
    GP is then ``s = xi2 h(x)`` with ``h`` a stationary GP: the sign change of ``s`` across
    ``xi2 = 0`` costs no runs, and the sign elsewhere is the sign of ``xi2 h``.
    """

    def __init__(self, dim: int = 1, zero: float = 0.0):
        self.dim = dim
        self.zero = zero

    def _f(self, X) -> np.ndarray:
        return np.atleast_2d(X)[:, self.dim] - self.zero

    def __call__(self, X, Y=None, eval_gradient=False):
        a = self._f(X)
        if Y is not None and eval_gradient:
            raise ValueError("Gradient can only be evaluated when Y is None.")
        K = np.outer(a, a if Y is None else self._f(Y))
        if eval_gradient:
            return K, np.empty((len(a), len(a), 0))
        return K

    def diag(self, X) -> np.ndarray:
        return self._f(X) ** 2

    def is_stationary(self) -> bool:
        return False

    def __repr__(self) -> str:
        return f"LinearFactor(dim={self.dim}, zero={self.zero:.4g})"


def regime_kernel(zero_u: float | None, n_dim: int = 3) -> Kernel:
    """Kernel of the regime GP ``s``.

    ``LinearFactor(1, zero_u) * ConstantKernel * Matern(nu=2.5, ARD) + WhiteKernel`` when
    ``zero_u`` (the unit-cube xi2 of the smooth sphere) is given, else the default kernel's form
    without the factor; length scales bounded below by :data:`S_LENGTH_SCALE_MIN`.
    """
    k = ConstantKernel(1.0, (1e-3, 1e3)) * Matern(
        length_scale=np.ones(n_dim), length_scale_bounds=(S_LENGTH_SCALE_MIN, 1e2), nu=2.5
    )
    if zero_u is not None:
        k = Product(LinearFactor(1, float(zero_u)), k)
    return k + WhiteKernel(1e-6, (1e-10, 1e-1))


def _bounds_to_json(b) -> Any:
    if isinstance(b, str):
        if b != "fixed":
            raise ValueError(f"unknown bounds {b!r}")
        return b
    return np.asarray(b, dtype=float).tolist()


def _ls_to_json(v) -> Any:
    a = np.asarray(v, dtype=float)
    return float(a) if a.ndim == 0 else a.tolist()


def kernel_to_spec(k: Kernel) -> dict:
    """A JSON-ready tree of the whitelisted kernel classes with their (fitted) parameters.

    Raises ``ValueError`` for any class outside Sum, Product, ConstantKernel, Matern, WhiteKernel,
    RBF, LinearFactor.  ``type(...) is`` rather than ``isinstance`` because Matern subclasses RBF.
    """
    t = type(k)
    if t is Sum or t is Product:
        return {"class": t.__name__, "k1": kernel_to_spec(k.k1), "k2": kernel_to_spec(k.k2)}
    if t is LinearFactor:
        return {"class": "LinearFactor", "dim": int(k.dim), "zero": float(k.zero)}
    if t is ConstantKernel:
        return {
            "class": "ConstantKernel",
            "constant_value": float(k.constant_value),
            "constant_value_bounds": _bounds_to_json(k.constant_value_bounds),
        }
    if t is WhiteKernel:
        return {
            "class": "WhiteKernel",
            "noise_level": float(k.noise_level),
            "noise_level_bounds": _bounds_to_json(k.noise_level_bounds),
        }
    if t is Matern:
        nu = float(k.nu)
        return {
            "class": "Matern",
            "length_scale": _ls_to_json(k.length_scale),
            "length_scale_bounds": _bounds_to_json(k.length_scale_bounds),
            # JSON has no Infinity; nu = inf (the RBF limit) is written as a string.
            "nu": "inf" if math.isinf(nu) else nu,
        }
    if t is RBF:
        return {
            "class": "RBF",
            "length_scale": _ls_to_json(k.length_scale),
            "length_scale_bounds": _bounds_to_json(k.length_scale_bounds),
        }
    raise ValueError(f"kernel class {t.__name__} is not in the export whitelist")


def _num(node: dict, key: str) -> float:
    v = node[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"{node['class']}.{key} = {v!r} is not a finite number")
    return float(v)


def _bounds_from_json(v):
    if v == "fixed":
        return v
    a = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(a)) or a.shape[-1] != 2:
        raise ValueError(f"bad bounds {v!r}")
    return tuple(a) if a.ndim == 1 else a


def kernel_from_spec(node: Any) -> Kernel:
    """Rebuild a kernel from :func:`kernel_to_spec`'s tree; only whitelisted classes are built."""
    if not isinstance(node, Mapping) or "class" not in node:
        raise ValueError(f"kernel node must be an object with a 'class', got {type(node).__name__}")
    cls = node["class"]
    if cls in ("Sum", "Product"):
        k1, k2 = kernel_from_spec(node["k1"]), kernel_from_spec(node["k2"])
        return Sum(k1, k2) if cls == "Sum" else Product(k1, k2)
    if cls == "ConstantKernel":
        return ConstantKernel(
            _num(node, "constant_value"), _bounds_from_json(node["constant_value_bounds"])
        )
    if cls == "WhiteKernel":
        return WhiteKernel(_num(node, "noise_level"), _bounds_from_json(node["noise_level_bounds"]))
    if cls == "LinearFactor":
        dim = node["dim"]
        if isinstance(dim, bool) or not isinstance(dim, int) or not 0 <= dim < len(INPUTS):
            raise ValueError(f"LinearFactor.dim = {dim!r} must be an input index 0..2")
        return LinearFactor(dim, _num(node, "zero"))
    if cls in ("Matern", "RBF"):
        ls = np.asarray(node["length_scale"], dtype=float)
        if not np.all(np.isfinite(ls)) or np.any(ls <= 0):
            raise ValueError(f"{cls}.length_scale = {node['length_scale']!r} must be finite > 0")
        ls_arg = float(ls) if ls.ndim == 0 else ls
        bounds = _bounds_from_json(node["length_scale_bounds"])
        if cls == "RBF":
            return RBF(ls_arg, bounds)
        nu = math.inf if node["nu"] == "inf" else _num(node, "nu")
        return Matern(ls_arg, bounds, nu=nu)
    raise ValueError(f"kernel class {cls!r} is not in the whitelist")


class ScaleOnlyGPR(GaussianProcessRegressor):
    """A GPR whose targets are divided by their RMS but not centred (``normalize_y = "scale"``).

    ``normalize_y=True`` would add the training mean back to every prediction, which breaks a
    kernel whose sample paths vanish on a plane (:class:`LinearFactor`): the GP's prior mean must
    stay 0 there.  Predictions are scaled back by ``y_scale_`` (set by :meth:`fit`).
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


def _make_gpr(
    kernel: Kernel,
    *,
    optimize: bool,
    n_restarts: int,
    seed: int,
    nugget: float,
    normalize: bool | str = True,
):
    """A GPR; ``normalize=True``: scikit-learn's ``normalize_y``; ``"scale"``: :class:`ScaleOnlyGPR`."""
    if normalize not in (True, "scale"):
        raise ValueError(f"normalize_y = {normalize!r} must be true or 'scale'")
    cls = ScaleOnlyGPR if normalize == "scale" else GaussianProcessRegressor
    return cls(
        kernel=kernel,
        alpha=nugget,
        optimizer="fmin_l_bfgs_b" if optimize else None,
        n_restarts_optimizer=n_restarts if optimize else 0,
        normalize_y=normalize is True,
        random_state=seed,
    )


def refit_fixed(gp: GaussianProcessRegressor, X, y) -> GaussianProcessRegressor:
    """A copy of ``gp`` (same class, nugget, normalisation) refit to ``(X, y)`` at its fitted
    hyperparameters (``optimizer=None``), e.g. for a kriging-believer update."""
    from sklearn.base import clone

    return clone(gp).set_params(kernel=gp.kernel_, optimizer=None, n_restarts_optimizer=0).fit(X, y)


_BOUND_RE = re.compile(
    r"(?:dimension (\d+) of )?parameter (\S+) is close to the specified (\w+) bound"
)


#: Below this many training points BLAS threads cost more than they give (measured: a 67-point
#: fit with 3 starts took 2.0 s on 2 OpenBLAS threads of a loaded 2-core machine, 0.29 s on one).
SMALL_N = 1000


def _blas_threads(n: int):
    """One BLAS thread for small problems (their matrices are too small to split), else no limit."""
    from contextlib import nullcontext

    if n >= SMALL_N:
        return nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1, user_api="blas")


def _fit_gpr(X, y, *, n_restarts, seed, nugget=1e-10, kernel=None, normalize=True):
    """Fit one GP; returns it and the hyperparameters that ended on a bound (a warning sign)."""
    gp = _make_gpr(
        kernel if kernel is not None else default_kernel(X.shape[1]),
        optimize=True,
        n_restarts=n_restarts,
        seed=seed,
        nugget=nugget,
        normalize=normalize,
    )
    with warnings.catch_warnings(record=True) as caught, _blas_threads(len(X)):
        warnings.simplefilter("always", ConvergenceWarning)
        gp.fit(X, y)
    at_bound = set()
    for w in caught:
        if not issubclass(w.category, ConvergenceWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            continue
        hit = _BOUND_RE.search(str(w.message))
        if hit is None:
            at_bound.add("optimizer did not converge")
        else:
            dim = f"[{hit.group(1)}]" if hit.group(1) else ""
            at_bound.add(f"{hit.group(2)}{dim} ({hit.group(3)})")
    return gp, sorted(at_bound)


def _y_norm(y: np.ndarray) -> tuple[float, float]:
    """The (mean, std) normalize_y uses; a zero std is replaced by 1 as scikit-learn does."""
    m, s = float(np.mean(y)), float(np.std(y))
    return m, (s if s > 10.0 * np.finfo(float).eps else 1.0)


def gp_normalisation(gp: GaussianProcessRegressor, y: np.ndarray) -> tuple[float, float]:
    """``(y_mean, y_std)`` of a fitted GP: prediction ``= y_std * k alpha + y_mean``."""
    if isinstance(gp, ScaleOnlyGPR):
        return 0.0, float(gp.y_scale_)
    return _y_norm(y)


# --------------------------------------------------------------------------------------------
# transforms
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class InputSpec:
    """One input's transform: ``u = (t(x) - lo) / scale`` with ``t = log10`` or identity.

    ``lo``/``hi`` are the training bounds in the transformed space; ``[lo, hi]`` is the box outside
    of which a prediction is flagged as extrapolated.
    """

    name: str
    transform: str  # "log10" | "linear"
    lo: float
    hi: float

    @property
    def scale(self) -> float:
        # A constant input (e.g. a single mu) still needs a finite map; its length scale will just
        # run to the upper bound.
        return self.hi - self.lo if self.hi > self.lo else 1.0

    def forward(self, x: np.ndarray) -> np.ndarray:
        if self.transform == "log10":
            if np.any(x <= 0):
                raise ValueError(f"{self.name} must be > 0 (the model uses log10 {self.name})")
            return np.log10(x)
        return x

    @property
    def u_max(self) -> float:
        """Upper end of the training box in ``u``: 1, or 0 for a constant input."""
        return (self.hi - self.lo) / self.scale

    def inverse(self, t: np.ndarray) -> np.ndarray:
        return 10.0**t if self.transform == "log10" else t

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        return (self.forward(x) - self.lo) / self.scale

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        return self.inverse(self.lo + u * self.scale)

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "transform": self.transform,
            "lo": self.lo,
            "hi": self.hi,
            "scale": self.scale,
        }


def _choose_input_specs(X: np.ndarray, log_inputs: Mapping[str, bool] | None) -> list[InputSpec]:
    specs = []
    for j, name in enumerate(INPUTS):
        col = X[:, j]
        lo, hi = float(col.min()), float(col.max())
        if log_inputs is not None and name in log_inputs:
            use_log = bool(log_inputs[name])
            if use_log and lo <= 0:
                raise ValueError(f"log transform of {name} requested but its minimum is {lo:g}")
        else:
            # Log only when the range spans more than a decade and is strictly positive.
            use_log = lo > 0 and hi / lo > 10.0
        if use_log:
            specs.append(InputSpec(name, "log10", math.log10(lo), math.log10(hi)))
        else:
            specs.append(InputSpec(name, "linear", lo, hi))
    return specs


def _target_transforms(wd: np.ndarray, wd_scale: float | None) -> dict[str, dict]:
    if wd_scale is None:
        pos = wd[wd > 0]
        wd_scale = float(np.median(pos)) if pos.size else 1.0
    if not (wd_scale > 0 and math.isfinite(wd_scale)):
        raise ValueError(f"wd_scale = {wd_scale!r} must be finite and > 0")
    return {
        "log_pull_off_force": {"kind": "log"},
        "asinh_dissipated_energy": {"kind": "asinh", "scale": wd_scale},
        "s": {"kind": "identity"},
    }


def _forward_target(tr: dict, v: np.ndarray) -> np.ndarray:
    if tr["kind"] == "log":
        return np.log(v)
    if tr["kind"] == "asinh":
        return np.arcsinh(v / tr["scale"])
    return np.asarray(v, dtype=float)


def _inverse_target(tr: dict, y: np.ndarray) -> np.ndarray:
    if tr["kind"] == "log":
        return np.exp(y)
    if tr["kind"] == "asinh":
        return tr["scale"] * np.sinh(y)
    return y


def _inverse_derivative(tr: dict, y: np.ndarray) -> np.ndarray:
    """d(original)/d(transformed), for the delta-method std in original units."""
    if tr["kind"] == "log":
        return np.exp(y)
    if tr["kind"] == "asinh":
        return tr["scale"] * np.cosh(y)
    return np.ones_like(y)


@dataclass(frozen=True)
class SmoothTable:
    """The solver's smooth-sphere pull-off ``F_c,smooth(mu)`` by the one rule of
    :mod:`study.smooth_reference`: linear in ``(ln mu, ln F)``, exact at the nodes, clamped at the
    table's ends (F_c,smooth tends to constants in the DMT and JKR limits, so clamping is the safe
    extrapolation)."""

    mu: np.ndarray
    pull_off_force: np.ndarray

    @classmethod
    def from_any(cls, table) -> SmoothTable:
        if isinstance(table, SmoothTable):
            return table
        if isinstance(table, Mapping):
            mu, f = table["mu"], table["pull_off_force"]
        else:
            arr = np.asarray(table, dtype=float)
            if arr.ndim != 2 or 2 not in arr.shape:
                raise ValueError("smooth_table must be (mu, F) arrays, an (m, 2) array or a dict")
            mu, f = (arr[:, 0], arr[:, 1]) if arr.shape[1] == 2 else (arr[0], arr[1])
        # One value per mu (duplicates from re-runs are averaged in log).
        mu, f = smooth_reference.clean_table(mu, f, log=True)
        if mu.size == 0:
            raise ValueError("smooth-sphere table has no finite positive (mu, F_c) entries")
        return cls(mu, f)

    def __call__(self, mu) -> np.ndarray:
        return smooth_reference.pull_off_force(self.mu, self.pull_off_force, mu, outside="clamp")

    def to_json(self) -> dict:
        return {
            "mu": self.mu.tolist(),
            "pull_off_force": self.pull_off_force.tolist(),
            "interpolation": smooth_reference.PULL_OFF_RULE,
        }


# --------------------------------------------------------------------------------------------
# prediction result
# --------------------------------------------------------------------------------------------


@dataclass
class Prediction:
    """Predictions at broadcast inputs; every array has the broadcast shape of ``(xi1, xi2, mu)``.

    ``pull_off_force`` and ``dissipated_energy`` are the medians (back-transformed latent means);
    ``*_lo95``/``*_hi95`` the back-transformed 95% predictive interval; ``*_std`` the delta-method
    standard deviation in original units.  ``s``/``s_std`` are in the regime variable itself,
    ``p_strengthening = Phi(s / s_std)``.  ``outside[name]`` is True where that input lies outside
    the training bounds (transformed space), ``extrapolated`` is their union.  ``dissipated_energy``
    and its interval are clipped at 0 (W_d >= 0).  Standard deviations
    include the fitted white-noise level (the spread of a new solver run, not only of the latent
    mean).
    """

    xi1: np.ndarray
    xi2: np.ndarray
    mu: np.ndarray
    pull_off_force: np.ndarray
    pull_off_force_std: np.ndarray
    pull_off_force_lo95: np.ndarray
    pull_off_force_hi95: np.ndarray
    dissipated_energy: np.ndarray
    dissipated_energy_std: np.ndarray
    dissipated_energy_lo95: np.ndarray
    dissipated_energy_hi95: np.ndarray
    s: np.ndarray
    s_std: np.ndarray
    p_strengthening: np.ndarray
    pull_off_smooth: np.ndarray
    strengthening_ratio: np.ndarray
    extrapolated: np.ndarray
    outside: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, key: str):
        return getattr(self, key)

    def keys(self) -> list[str]:
        return [k for k in self.__dataclass_fields__ if k != "outside"]

    def to_dict(self) -> dict[str, np.ndarray]:
        d = {k: getattr(self, k) for k in self.keys()}
        d.update({f"outside_{k}": v for k, v in self.outside.items()})
        return d

    def records(self) -> list[dict]:
        """One JSON-ready dict per point (flattened in C order)."""
        flat = {k: np.ravel(getattr(self, k)) for k in self.keys()}
        out_flat = {k: np.ravel(v) for k, v in self.outside.items()}
        recs = []
        for i in range(flat["xi1"].size):
            r = {
                k: (bool(v[i]) if v.dtype == bool else float(v[i]))
                for k, v in flat.items()
                if k != "extrapolated"
            }
            r["extrapolated"] = bool(flat["extrapolated"][i])
            r["outside"] = [k for k, v in out_flat.items() if v[i]]
            recs.append(r)
        return recs


# --------------------------------------------------------------------------------------------
# the surrogate
# --------------------------------------------------------------------------------------------


class Surrogate:
    """Three fitted GPs plus the transforms, smooth-sphere table, validation and provenance.

    Build it with :func:`fit_store`, :func:`fit_dataset`, :func:`fit_arrays` or :func:`load`.
    """

    def __init__(
        self,
        inputs: list[InputSpec],
        transforms: dict[str, dict],
        gps: dict[str, GaussianProcessRegressor],
        X_train: np.ndarray,
        y_train: dict[str, np.ndarray],
        smooth: SmoothTable,
        *,
        validation: dict | None = None,
        training: dict | None = None,
        provenance: dict | None = None,
        fit_options: dict | None = None,
    ):
        self.inputs = inputs
        self.transforms = transforms
        self.gps = gps
        self.X_train = X_train
        self.y_train = y_train
        self.smooth = smooth
        self.validation = validation or {}
        self.training = training or {}
        self.provenance = provenance or {}
        self.fit_options = fit_options or {}

    # --- transforms ---------------------------------------------------------------------------
    @property
    def log_inputs(self) -> dict[str, bool]:
        return {s.name: s.transform == "log10" for s in self.inputs}

    @property
    def bounds(self) -> dict[str, tuple[float, float]]:
        """Training bounds in original units."""
        return {s.name: (float(s.inverse(s.lo)), float(s.inverse(s.hi))) for s in self.inputs}

    @property
    def X_raw(self) -> np.ndarray:
        """Training inputs in original units, ``(n, 3)``."""
        return self.from_unit(self.X_train)

    def to_unit(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        return np.column_stack([s.to_unit(X[:, j]) for j, s in enumerate(self.inputs)])

    def from_unit(self, U: np.ndarray) -> np.ndarray:
        U = np.asarray(U, dtype=float)
        return np.column_stack([s.from_unit(U[:, j]) for j, s in enumerate(self.inputs)])

    # --- prediction ---------------------------------------------------------------------------
    def predict_latent(self, U: np.ndarray, target: str) -> tuple[np.ndarray, np.ndarray]:
        """Mean and std of one GP in its transformed space at unit-cube inputs ``U`` (n, 3)."""
        return self.gps[target].predict(U, return_std=True)

    def predict(self, xi1, xi2, mu) -> Prediction:
        """Predict at broadcastable arrays of inputs.

        Raises
        ------
        ValueError
            If an input is not finite or is <= 0 for a log-transformed input.
        """
        arrs = []
        for name, v in zip(INPUTS, (xi1, xi2, mu), strict=True):
            try:
                a = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be numeric, got {v!r}") from None
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be finite, got {v!r}")
            arrs.append(a)
        try:
            b = np.broadcast_arrays(*arrs)
        except ValueError:
            shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(INPUTS, arrs, strict=True))
            raise ValueError(f"inputs do not broadcast: {shapes}") from None
        shape = b[0].shape
        X = np.column_stack([a.ravel() for a in b])
        U = self.to_unit(X)
        # Tolerance so that training points on the box faces are not flagged after log/exp.
        tol = 1e-9
        outside = {
            s.name: ((U[:, j] < -tol) | (U[:, j] > s.u_max + tol)).reshape(shape)
            for j, s in enumerate(self.inputs)
        }
        extrap = np.zeros(shape, dtype=bool)
        for v in outside.values():
            extrap |= v
        res = {}
        for name, out in TARGETS.items():
            with _blas_threads(len(self.X_train)):
                m, sd = self.predict_latent(U, name)
            tr = self.transforms[name]
            res[out] = _inverse_target(tr, m).reshape(shape)
            res[out + "_std"] = (np.abs(_inverse_derivative(tr, m)) * sd).reshape(shape)
            res[out + "_lo95"] = _inverse_target(tr, m - Z95 * sd).reshape(shape)
            res[out + "_hi95"] = _inverse_target(tr, m + Z95 * sd).reshape(shape)
            res[out + "_latent"] = (m.reshape(shape), sd.reshape(shape))
        # W_d >= 0 physically; asinh admits negatives, so the tails are clipped at zero.
        for k in ("dissipated_energy", "dissipated_energy_lo95", "dissipated_energy_hi95"):
            res[k] = np.maximum(res[k], 0.0)
        s_m, s_sd = res["s_latent"]
        return Prediction(
            xi1=b[0].copy(),
            xi2=b[1].copy(),
            mu=b[2].copy(),
            pull_off_force=res["pull_off_force"],
            pull_off_force_std=res["pull_off_force_std"],
            pull_off_force_lo95=res["pull_off_force_lo95"],
            pull_off_force_hi95=res["pull_off_force_hi95"],
            dissipated_energy=res["dissipated_energy"],
            dissipated_energy_std=res["dissipated_energy_std"],
            dissipated_energy_lo95=res["dissipated_energy_lo95"],
            dissipated_energy_hi95=res["dissipated_energy_hi95"],
            s=s_m,
            s_std=s_sd,
            p_strengthening=ndtr(s_m / np.maximum(s_sd, 1e-300)),
            pull_off_smooth=self.smooth(b[2]),
            strengthening_ratio=np.exp(s_m),
            extrapolated=extrap,
            outside=outside,
        )

    # --- export -------------------------------------------------------------------------------
    def to_json(self) -> dict:
        targets = {}
        for name, out in TARGETS.items():
            gp = self.gps[name]
            y = self.y_train[name]
            y_mean, y_std = gp_normalisation(gp, y)
            targets[name] = {
                "output": out,
                "transform": self.transforms[name],
                "kernel": kernel_to_spec(gp.kernel_),
                "nugget": float(gp.alpha),
                "normalize_y": "scale" if isinstance(gp, ScaleOnlyGPR) else True,
                "y_mean": y_mean,
                "y_std": y_std,
                "y_train": y.tolist(),
                "alpha_": np.asarray(gp.alpha_, dtype=float).ravel().tolist(),
                "log_marginal_likelihood": float(gp.log_marginal_likelihood_value_),
            }
        return {
            "schema": {"name": SCHEMA_NAME, "version": SCHEMA_VERSION},
            "units": {
                "inputs": "xi1, xi2, mu dimensionless (Guduru/JKR units)",
                "pull_off_force": "3 pi R w",
                "dissipated_energy": "3 pi w c_r^2",
                "s": "ln(F_c / F_c,smooth(mu)), dimensionless",
            },
            "inputs": [s.to_json() for s in self.inputs],
            "X_train": self.X_train.tolist(),
            "X_train_raw": self.X_raw.tolist(),
            "targets": targets,
            "smooth_table": self.smooth.to_json(),
            "validation": self.validation,
            "training": self.training,
            "fit_options": self.fit_options,
            "provenance": self.provenance,
        }

    def save(self, path: str | Path) -> Path:
        """Write the model as JSON (atomically: a temporary file renamed into place)."""
        path = Path(path)
        text = json.dumps(self.to_json(), indent=1, allow_nan=False)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(text + "\n", encoding="utf-8")
        os.replace(tmp, path)
        return path

    def __repr__(self) -> str:
        b = ", ".join(f"{k}=[{lo:g}, {hi:g}]" for k, (lo, hi) in self.bounds.items())
        return f"Surrogate(n={len(self.X_train)}, {b})"


# --------------------------------------------------------------------------------------------
# fitting
# --------------------------------------------------------------------------------------------


def _provenance(store_path: str | None) -> dict:
    import scipy
    import sklearn

    try:
        from importlib.metadata import version

        pkg = version("ripple-adhesion")
    except Exception:  # not installed: fall back to the source tree's version
        import solver

        pkg = solver.__version__
    return {
        "package": "ripple-adhesion",
        "package_version": pkg,
        "sklearn_version": sklearn.__version__,
        "numpy_version": np.__version__,
        "scipy_version": scipy.__version__,
        "python_version": platform.python_version(),
        "store": None if store_path is None else str(store_path),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def _cross_validate(
    U: np.ndarray,
    Y: dict[str, np.ndarray],
    fc: np.ndarray,
    log_fs: np.ndarray,
    smooth_input: np.ndarray,
    *,
    folds: int,
    n_restarts: int,
    seed: int,
    gp_setup: Mapping[str, tuple[Kernel | None, bool | str]] | None = None,
) -> dict:
    """k-fold CV of each GP: RMSE in transformed space, 95% coverage, F_c and regime errors."""
    from sklearn.model_selection import KFold

    n = len(U)
    folds = min(folds, n)
    pred = {k: np.empty(n) for k in TARGETS}
    psd = {k: np.empty(n) for k in TARGETS}
    kf = KFold(n_splits=folds, shuffle=True, random_state=seed)
    for train, test in kf.split(U):
        for name in TARGETS:
            kernel, norm = (gp_setup or {}).get(name, (None, True))
            gp, _ = _fit_gpr(
                U[train],
                Y[name][train],
                n_restarts=n_restarts,
                seed=seed,
                kernel=kernel,
                normalize=norm,
            )
            pred[name][test], psd[name][test] = gp.predict(U[test], return_std=True)
    out: dict[str, Any] = {"method": "k-fold", "folds": folds, "n_points": n, "seed": seed}
    tgt = {}
    for name in TARGETS:
        r = pred[name] - Y[name]
        tgt[name] = {
            "rmse": float(np.sqrt(np.mean(r**2))),
            # RMSE relative to the spread of the target: 0 is perfect, 1 is no better than a
            # constant, so it compares across targets with different units.
            "rmse_over_std": float(np.sqrt(np.mean(r**2)) / max(np.std(Y[name]), 1e-300)),
            "coverage95": float(np.mean(np.abs(r) <= Z95 * psd[name])),
        }
    out["targets"] = tgt
    fc_pred = np.exp(pred["log_pull_off_force"])
    out["pull_off_force_median_rel_error"] = float(np.median(np.abs(fc_pred - fc) / fc))
    s_true = Y["s"]
    # xi2 = 0 is the smooth sphere itself (s = 0 up to solver noise): no regime to classify.
    scored = (np.abs(s_true) > S_TIE) & ~smooth_input
    out["n_regime_scored"] = int(scored.sum())
    out["n_regime_ties"] = int((~scored).sum())
    if scored.any():
        st = s_true[scored] > 0
        out["regime_accuracy"] = float(np.mean((pred["s"][scored] > 0) == st))
        # The same classification from the ln F_c GP minus the reference, to back the choice of
        # a dedicated s GP with a number.
        s_alt = pred["log_pull_off_force"][scored] - log_fs[scored]
        out["regime_accuracy_via_pull_off"] = float(np.mean((s_alt > 0) == st))
        out["fraction_strengthening"] = float(np.mean(st))
    else:
        out["regime_accuracy"] = None
        out["regime_accuracy_via_pull_off"] = None
        out["fraction_strengthening"] = None
    return out


def fit_arrays(
    X,
    y_fc,
    y_wd,
    smooth_table,
    *,
    y_smooth=None,
    n_restarts: int = DEFAULT_RESTARTS,
    random_state: int = DEFAULT_SEED,
    cv_folds: int = DEFAULT_FOLDS,
    log_inputs: Mapping[str, bool] | None = None,
    wd_scale: float | None = None,
    smooth_limit: bool = True,
    training: dict | None = None,
    store_path: str | None = None,
) -> Surrogate:
    """Fit the three GPs to clean arrays and cross-validate them.

    Parameters
    ----------
    X : array (n, 3)
        Columns ``xi1, xi2, mu`` (dimensionless).
    y_fc, y_wd : array (n,)
        Pull-off force (> 0, units 3 pi R w) and dissipated energy (units 3 pi w c_r^2).
    smooth_table : SmoothTable, dict ``{"mu", "pull_off_force"}``, or (m, 2) array
        The solver's smooth-sphere pull-off per ``mu``.
    y_smooth : array (n,), optional
        Smooth-sphere pull-off at each point's ``mu`` (as the store records it); interpolated from
        ``smooth_table`` when omitted.
    n_restarts, random_state
        Optimizer restarts and their seed (fixed, for reproducible fits).
    cv_folds : int
        Folds of the validation; 0 or 1 skips it (for intermediate refits).
    log_inputs : dict, optional
        Force ``log10`` on/off per input; default: log where the range spans > 1 decade, min > 0.
    wd_scale : float, optional
        Scale of the ``asinh`` transform of ``W_d``; default the median positive ``W_d``.
    smooth_limit : bool
        Build ``s(xi1, 0, mu) = 0`` (zero amplitude is the smooth sphere) into the regime GP with a
        :class:`LinearFactor` in xi2 (which then stays linear).  True for solver data; switch it off
        only for data that do not have this limit (e.g. an analytic toy).

    Returns
    -------
    Surrogate
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"X must have shape (n, 3) with columns xi1, xi2, mu; got {X.shape}")
    fc = np.asarray(y_fc, dtype=float).ravel()
    wd = np.asarray(y_wd, dtype=float).ravel()
    if not (len(fc) == len(wd) == len(X)):
        raise ValueError(f"lengths differ: X {len(X)}, y_fc {len(fc)}, y_wd {len(wd)}")
    if len(X) < 4:
        raise ValueError(f"need at least 4 usable points to fit a surrogate, got {len(X)}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(fc)) and np.all(np.isfinite(wd))):
        raise ValueError("X, y_fc and y_wd must be finite (drop failed points first)")
    if np.any(fc <= 0):
        raise ValueError("pull-off forces must be > 0 (units 3 pi R w, tensile positive)")
    smooth = SmoothTable.from_any(smooth_table)
    fs = smooth(X[:, 2]) if y_smooth is None else np.asarray(y_smooth, dtype=float).ravel()
    if y_smooth is not None:
        bad = ~(np.isfinite(fs) & (fs > 0))
        fs[bad] = smooth(X[bad, 2])

    smooth_limit = bool(smooth_limit)
    if smooth_limit:
        if log_inputs is not None and log_inputs.get("xi2"):
            raise ValueError("smooth_limit needs a linear xi2 (xi2 = 0 must be inside its map)")
        log_inputs = {**(log_inputs or {}), "xi2": False}
    specs = _choose_input_specs(X, log_inputs)
    transforms = _target_transforms(wd, wd_scale)
    U = np.column_stack([s.to_unit(X[:, j]) for j, s in enumerate(specs)])
    Y = {
        "log_pull_off_force": _forward_target(transforms["log_pull_off_force"], fc),
        "asinh_dissipated_energy": _forward_target(transforms["asinh_dissipated_energy"], wd),
        "s": np.log(fc) - np.log(fs),
    }
    # kernel and normalisation per GP (None: default_kernel, normalize_y)
    zero_u = float(specs[1].to_unit(np.array(0.0))) if smooth_limit else None
    gp_setup: dict[str, tuple[Kernel | None, bool | str]] = {
        "log_pull_off_force": (None, True),
        "asinh_dissipated_energy": (None, True),
        "s": (regime_kernel(zero_u, X.shape[1]), "scale" if smooth_limit else True),
    }
    gps, at_bound = {}, {}
    for name in TARGETS:
        kernel, norm = gp_setup[name]
        gps[name], at_bound[name] = _fit_gpr(
            U, Y[name], n_restarts=n_restarts, seed=random_state, kernel=kernel, normalize=norm
        )
    validation: dict[str, Any] = {}
    if cv_folds and cv_folds > 1:
        validation = _cross_validate(
            U,
            Y,
            fc,
            np.log(fs),
            X[:, 1] == 0.0,
            folds=cv_folds,
            n_restarts=n_restarts,
            seed=random_state,
            gp_setup=gp_setup,
        )
    validation["hyperparameters"] = {
        name: {
            "kernel": str(gps[name].kernel_),
            "at_bound": at_bound[name],
            "log_marginal_likelihood": float(gps[name].log_marginal_likelihood_value_),
        }
        for name in TARGETS
    }
    training = dict(training or {})
    training.setdefault("n_points", len(X))
    training.setdefault("n_excluded", 0)
    fit_options = {
        "n_restarts": n_restarts,
        "random_state": random_state,
        "cv_folds": cv_folds,
        "log_inputs": {s.name: s.transform == "log10" for s in specs},
        "wd_scale": transforms["asinh_dissipated_energy"]["scale"],
        "smooth_limit": smooth_limit,
    }
    return Surrogate(
        specs,
        transforms,
        gps,
        U,
        Y,
        smooth,
        validation=validation,
        training=training,
        provenance=_provenance(store_path),
        fit_options=fit_options,
    )


def _var(ds, *names):
    for n in names:
        if n in ds.variables:
            return ds[n]
    return None


def training_arrays(ds) -> dict[str, Any]:
    """Pull the usable points and the smooth-sphere table out of a store Dataset.

    A point is used when its status is ``'done'``, it converged, and its pull-off force is finite
    and positive and its dissipated energy finite.  Points with ``xi1 == 0`` (smooth-sphere rows, if
    the store keeps them among the points) feed the smooth table, not the GP: their ``xi1`` is
    meaningless and would forbid the log transform.

    Returns a dict with ``X, y_fc, y_wd, y_smooth, smooth_table, training`` (the counts).
    """
    X = np.column_stack([np.asarray(ds[n].values, dtype=float).ravel() for n in INPUTS])
    n = len(X)
    fc = np.asarray(ds["pull_off_force"].values, dtype=float).ravel()
    wd = np.asarray(ds["dissipated_energy"].values, dtype=float).ravel()
    status = (
        np.asarray(ds["status"].values).astype(str).ravel()
        if "status" in ds.variables
        else np.full(n, "done")
    )
    conv = (
        np.asarray(ds["converged"].values).astype(bool).ravel()
        if "converged" in ds.variables
        else np.ones(n, bool)
    )
    fsv = _var(ds, "pull_off_smooth")
    fs = np.asarray(fsv.values, dtype=float).ravel() if fsv is not None else np.full(n, np.nan)

    done = status == "done"
    smooth_rows = done & (X[:, 0] == 0.0)
    finite = np.isfinite(fc) & (fc > 0) & np.isfinite(wd) & np.all(np.isfinite(X), axis=1)
    use = done & conv & finite & ~smooth_rows
    counts = {
        "n_total": int(n),
        "n_points": int(use.sum()),
        "n_excluded": int((~use & ~smooth_rows).sum()),
        "n_pending": int((status == "pending").sum()),
        "n_failed": int((status == "failed").sum()),
        "n_unconverged": int((done & ~conv).sum()),
        "n_nonfinite": int((done & conv & ~finite & ~smooth_rows).sum()),
        "n_smooth_rows": int(smooth_rows.sum()),
    }

    # Smooth-sphere table: the store's own table when present, else the per-point references.
    tmu = _var(ds, "smooth_mu")
    tfc = _var(ds, "smooth_pull_off_force")
    tst = _var(ds, "smooth_status")
    mus, fss = [], []
    if tmu is not None and tfc is not None:
        t_ok = np.ones(tmu.size, bool)
        if tst is not None:  # only finished reference runs
            t_ok = np.asarray(tst.values).astype(str).ravel() == "done"
        mus.append(np.asarray(tmu.values, dtype=float).ravel()[t_ok])
        fss.append(np.asarray(tfc.values, dtype=float).ravel()[t_ok])
        counts["smooth_table_source"] = "store table (smooth_mu, smooth_pull_off_force)"
    else:
        sel = done & np.isfinite(fs) & (fs > 0)
        mus.append(X[sel, 2])
        fss.append(fs[sel])
        if smooth_rows.any():
            mus.append(X[smooth_rows & conv & finite, 2])
            fss.append(fc[smooth_rows & conv & finite])
        counts["smooth_table_source"] = "per-point pull_off_smooth"
    mu_t, fs_t = np.concatenate(mus), np.concatenate(fss)
    if not np.any(np.isfinite(fs_t) & (fs_t > 0)):
        raise ValueError("the store has no smooth-sphere pull-off force (smooth table is empty)")
    return {
        "X": X[use],
        "y_fc": fc[use],
        "y_wd": wd[use],
        "y_smooth": fs[use],
        "smooth_table": SmoothTable.from_any({"mu": mu_t, "pull_off_force": fs_t}),
        "training": counts,
    }


def fit_dataset(ds, *, store_path: str | None = None, **kwargs) -> Surrogate:
    """Fit a surrogate to a store-like Dataset (see :func:`training_arrays`); kwargs as
    :func:`fit_arrays`."""
    arr = training_arrays(ds)
    if arr["training"]["n_points"] < 4:
        c = arr["training"]
        raise ValueError(
            f"{store_path or 'dataset'}: only {c['n_points']} usable points "
            f"({c['n_excluded']} excluded, {c['n_pending']} pending); need at least 4"
        )
    return fit_arrays(
        arr["X"],
        arr["y_fc"],
        arr["y_wd"],
        arr["smooth_table"],
        y_smooth=arr["y_smooth"],
        training=arr["training"],
        store_path=store_path,
        **kwargs,
    )


def fit_store(store_path: str | Path, **kwargs) -> Surrogate:
    """Open a sweep store with :func:`study.store.open_store` and fit the surrogate to it.

    Keyword arguments are passed to :func:`fit_arrays` (``n_restarts``, ``random_state``,
    ``cv_folds``, ``log_inputs``, ``wd_scale``).
    """
    from study.store import open_store

    p = Path(store_path)
    if not p.exists():
        raise FileNotFoundError(f"store {p} does not exist")
    ds = open_store(str(p), grid=False)
    return fit_dataset(ds, store_path=str(p.resolve()), **kwargs)


# --------------------------------------------------------------------------------------------
# loading
# --------------------------------------------------------------------------------------------


def _req(d: Mapping, key: str, where: str):
    if not isinstance(d, Mapping) or key not in d:
        raise ValueError(f"missing '{key}' in {where}")
    return d[key]


def _finite_array(v, what: str, ndim: int) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} is not a numeric array") from None
    if a.ndim != ndim or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be a finite {ndim}-d array")
    return a


def from_json(obj: Mapping) -> Surrogate:
    """Rebuild a :class:`Surrogate` from the JSON object (see :func:`load`)."""
    schema = _req(obj, "schema", "the top level")
    name, version = schema.get("name"), schema.get("version")
    if name != SCHEMA_NAME:
        raise ValueError(f"schema name is {name!r}, expected {SCHEMA_NAME!r}")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:
        raise ValueError(
            f"schema version {version!r} is not supported (this code reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}); refit the model or use a matching "
            "ripple-adhesion"
        )
    specs = []
    for i, s in enumerate(_req(obj, "inputs", "the top level")):
        nm = _req(s, "name", f"inputs[{i}]")
        tr = _req(s, "transform", f"inputs[{i}]")
        if nm != INPUTS[i] or tr not in ("log10", "linear"):
            raise ValueError(f"inputs[{i}] = {nm!r}/{tr!r}; expected {INPUTS[i]!r} log10|linear")
        lo, hi = float(_req(s, "lo", nm)), float(_req(s, "hi", nm))
        if not (math.isfinite(lo) and math.isfinite(hi) and hi >= lo):
            raise ValueError(f"inputs[{i}] bounds lo={lo}, hi={hi} are not a finite interval")
        specs.append(InputSpec(nm, tr, lo, hi))
    if len(specs) != 3:
        raise ValueError(f"expected 3 inputs, found {len(specs)}")
    U = _finite_array(_req(obj, "X_train", "the top level"), "X_train", 2)
    if U.shape[1] != 3:
        raise ValueError(f"X_train has {U.shape[1]} columns, expected 3")
    tg = _req(obj, "targets", "the top level")
    gps, Y, transforms = {}, {}, {}
    for name in TARGETS:
        t = _req(tg, name, "targets")
        y = _finite_array(_req(t, "y_train", f"targets.{name}"), f"targets.{name}.y_train", 1)
        a = _finite_array(_req(t, "alpha_", f"targets.{name}"), f"targets.{name}.alpha_", 1)
        if len(y) != len(U) or len(a) != len(U):
            raise ValueError(
                f"targets.{name}: y_train ({len(y)}) / alpha_ ({len(a)}) do not match "
                f"X_train ({len(U)} rows)"
            )
        tr = _req(t, "transform", f"targets.{name}")
        if tr.get("kind") not in ("log", "asinh", "identity"):
            raise ValueError(f"targets.{name}.transform kind {tr.get('kind')!r} unknown")
        kernel = kernel_from_spec(_req(t, "kernel", f"targets.{name}"))
        nugget = float(t.get("nugget", 1e-10))
        norm = t.get("normalize_y", True)
        if norm is not True and norm != "scale":
            raise ValueError(f"targets.{name}.normalize_y = {norm!r} must be true or 'scale'")
        gp = _make_gpr(kernel, optimize=False, n_restarts=0, seed=0, nugget=nugget, normalize=norm)
        gp.fit(U, y)  # optimizer=None: recomputes L_ and alpha_ at the stored hyperparameters
        # Integrity: the stored weights must reproduce the refit's mean at the training inputs
        # (the mean there is well conditioned even when alpha_ itself is not).
        y_mean, y_std = float(_req(t, "y_mean", name)), float(_req(t, "y_std", name))
        ref_mean, ref_std = gp_normalisation(gp, y)
        K = gp.kernel_(U)
        m_stored = K @ a
        m_refit = K @ gp.alpha_
        if np.max(np.abs(m_stored - m_refit)) > 1e-6 * max(1.0, np.max(np.abs(m_refit))) or (
            abs(y_mean - ref_mean) > 1e-9 * max(1.0, abs(y_mean))
            or abs(y_std - ref_std) > 1e-9 * max(1.0, y_std)
        ):
            raise ValueError(
                f"targets.{name}: stored alpha_/y normalisation are inconsistent with "
                "X_train, y_train and the kernel (file edited or corrupted)"
            )
        gps[name], Y[name], transforms[name] = gp, y, tr
    st = _req(obj, "smooth_table", "the top level")
    smooth = SmoothTable.from_any(
        {"mu": _req(st, "mu", "smooth_table"), "pull_off_force": st["pull_off_force"]}
    )
    return Surrogate(
        specs,
        transforms,
        gps,
        U,
        Y,
        smooth,
        validation=obj.get("validation", {}),
        training=obj.get("training", {}),
        provenance=obj.get("provenance", {}),
        fit_options=obj.get("fit_options", {}),
    )


def load(path: str | Path) -> Surrogate:
    """Load a JSON model file written by :meth:`Surrogate.save`.

    The GPs are rebuilt with ``optimizer=None`` and the stored fitted kernels and refit to the
    stored training data, which is deterministic; predictions equal the saved model's.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If the file is not valid JSON, has another schema name or version, or is inconsistent;
        the message names the file and what is wrong.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"model file {path} does not exist")
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a valid JSON model file ({exc})") from None
    if not isinstance(obj, Mapping):
        raise ValueError(f"{path}: not a surrogate model (top level is not an object)")
    try:
        return from_json(obj)
    except (ValueError, TypeError, KeyError, AttributeError, IndexError) as exc:
        raise ValueError(f"{path}: {exc}") from None


# --------------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------------


def format_report(model: Surrogate) -> str:
    """Human-readable validation report (what ``ripple fit`` prints)."""
    v, t = model.validation, model.training
    lines = [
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
    if "targets" in v:
        lines.append(f"{v['folds']}-fold cross-validation (seed {v['seed']}):")
        lines.append(f"  {'target':<26}{'RMSE':>10}{'RMSE/std':>10}{'cover95':>9}")
        for name, r in v["targets"].items():
            lines.append(
                f"  {name:<26}{r['rmse']:>10.4g}{r['rmse_over_std']:>10.3f}{r['coverage95']:>9.3f}"
            )
        lines.append(
            f"  pull-off force: median relative error {v['pull_off_force_median_rel_error']:.3%}"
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
