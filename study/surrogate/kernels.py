"""The surrogate's kernels and their JSON spec (a whitelist of classes, no pickle).

Units contract: kernels act on inputs in the unit cube of the training box (dimensionless, see
:mod:`study.surrogate.inputs`); length scales are in those units, so the bounds (1e-2, 1e2) mean
the same thing in every dimension, and a constant or noise level is in units of the normalised
target (``normalize_y``, or the RMS for the regime GP).

* :func:`default_kernel`: ``ConstantKernel * Matern(nu=2.5, ARD) + WhiteKernel`` for ``ln F_c``
  and ``asinh(W_d / scale)``.
* :func:`dissipation_kernel`: the same with ``nu = 1.5``, for the physics-informed
  surrogate's W_d GP; with ``amplitude_zero`` its white noise is :class:`AmplitudeWhite`'s, a
  level that grows exponentially with the ripple's amplitude (format version 8).
* :func:`regime_kernel`: the regime GP ``s``'s, with the smooth-sphere limit ``s(xi1, 0, mu) = 0``
  carried by the fixed factor :class:`LinearFactor` and length scales bounded below by
  :data:`S_LENGTH_SCALE_MIN`.
* ``xi1_amplitude=True`` (:func:`default_kernel`, :func:`regime_kernel`; the physics-informed
  surrogate's ``s`` GP, whose kernel its ``ln F_c`` GP shares): the Matern term times the fixed
  ``LinearFactor(0, -XI1_AMPLITUDE_OFFSET)``, a standard deviation growing with xi1.
* :func:`kernel_to_spec` / :func:`kernel_from_spec`: the JSON tree of a (fitted) kernel, the
  format of ``docs/surrogate-format.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from sklearn.gaussian_process.kernels import (
    RBF,
    ConstantKernel,
    Hyperparameter,
    Kernel,
    Matern,
    Product,
    Sum,
    WhiteKernel,
)

from study.surrogate.inputs import INPUTS

__all__ = [
    "S_LENGTH_SCALE_MIN",
    "S_PRIOR_NOISE_MIN",
    "XI1_AMPLITUDE_OFFSET",
    "AmplitudeWhite",
    "LinearFactor",
    "default_kernel",
    "dissipation_kernel",
    "kernel_from_spec",
    "kernel_to_spec",
    "matern_length_scales",
    "regime_kernel",
]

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
#: The physics-informed surrogate's ``ln F_c`` and ``s`` GPs: their Matern term is multiplied by
#: the fixed ``(u_xi1 + a)(u_xi1' + a)``, ``a`` this offset, so the prior's residual may be 5x
#: rougher (in standard deviation) at the box's largest xi1 than at its smallest.  Why: the
#: residual of Guduru's prior is not stationary; the pull-off changes lobe more often at large
#: xi1 (Guduru's s has more kinks there), and a stationary GP's standard deviation, fitted to the
#: whole box, was 5-10x too small there (5-fold CV of the issue-17 designs, grid / Sobol /
#: refine: worst |z| of ln F_c 8.1 / 5.9 / 9.5, of s 5.6 / 4.4 / 8.9).  With ``a = 0.25`` (and
#: the ln F_c length scales bounded below by S_LENGTH_SCALE_MIN): 5.2 / 6.9 / 5.6 and 3.4 / 5.3
#: / 6.5, coverage 0.92 / 0.95 / 0.84 and 0.92 / 0.93 / 0.89 (from 0.92 / 0.89 / 0.81 and 0.95 /
#: 0.92 / 0.91), F_c median error 0.41 / 0.23 / 0.48% (0.39 / 0.23 / 0.61%); ``a = 0.5`` and
#: ``0.1`` did less well in sum.  The W_d GP keeps a stationary kernel (with the factor: CV
#: worst W_d error 0.11 -> 0.22 on the grid).
XI1_AMPLITUDE_OFFSET = 0.25
#: Lower bound of the physics-informed ``s`` GP's noise level (units of its RMS-scaled targets,
#: the prior's residual: a standard deviation of about 0.17 of that RMS, ~0.003 in s on the
#: issue-17 designs, the size of the solver's own F_c accuracy, 0.3%).  Without it the s GP
#: interpolates and its standard deviation, proportional to xi2, vanishes at small amplitudes
#: where the prior still misses by 0.01-0.02.  5-fold CV of the designs (grid / Sobol / refine),
#: with the xi1 amplitude: worst |z| 3.35 / 5.28 / 6.46 -> 3.63 / 3.75 / 5.10, RMSE 0.0169 /
#: 0.0090 / 0.0165 -> 0.0160 / 0.0083 / 0.0160, regime unchanged (1.000 / 1.000 / 0.894 ->
#: 0.909); 1e-2 did less, 0.1 lost a regime point on the grid.
S_PRIOR_NOISE_MIN = 0.03


def _core(n_dim: int, ls_min: float, nu: float, xi1_amplitude: bool) -> Kernel:
    """``ConstantKernel * Matern`` (ARD), times ``LinearFactor(0, -XI1_AMPLITUDE_OFFSET)`` when
    ``xi1_amplitude``."""
    k = ConstantKernel(1.0, (1e-3, 1e3)) * Matern(
        length_scale=np.ones(n_dim), length_scale_bounds=(ls_min, 1e2), nu=nu
    )
    return Product(LinearFactor(0, -XI1_AMPLITUDE_OFFSET), k) if xi1_amplitude else k


def default_kernel(n_dim: int = 3, xi1_amplitude: bool = False) -> Kernel:
    """``ConstantKernel * Matern(nu=2.5, ARD) + WhiteKernel`` with finite bounds.

    Finite bounds are needed by the optimizer restarts (they draw log-uniformly inside them).  The
    length-scale bounds (1e-2, 1e2) mean the same thing in every dimension because inputs live in
    the unit cube; the noise bound is relative to the standardised target (``normalize_y``), and
    the BEM output is deterministic up to solver tolerance, so the noise floor may go down to 1e-10.
    ``xi1_amplitude``: the Matern term's standard deviation grows with xi1
    (:data:`XI1_AMPLITUDE_OFFSET`), and the length scales are bounded below by
    :data:`S_LENGTH_SCALE_MIN`.

    Examples
    --------
    >>> default_kernel(2)
    1**2 * Matern(length_scale=[1, 1], nu=2.5) + WhiteKernel(noise_level=1e-06)
    """
    # with the xi1 amplitude, the length scales are bounded below as the regime GP's: on the 5 x 5
    # x 3 grid the factor's ln F_c fit otherwise took a higher-likelihood optimum with a length
    # scale 0.012 in xi1 (below the grid's spacing, 0.25: each run on its own, the GP back to the
    # prior between them), and the held-out F_c median error rose from 0.29% to 0.78%
    ls_min = S_LENGTH_SCALE_MIN if xi1_amplitude else 1e-2
    return _core(n_dim, ls_min, 2.5, xi1_amplitude) + WhiteKernel(1e-6, (1e-10, 1e-1))


def dissipation_kernel(n_dim: int = 3, amplitude_zero: float | None = None) -> Kernel:
    """:func:`default_kernel` with ``nu = 1.5``: the W_d GP of the physics-informed surrogate.

    ``amplitude_zero`` (the unit-cube xi2 of the smooth sphere): the white noise is
    :class:`AmplitudeWhite`'s, a level growing (or falling) exponentially with the ripple's
    amplitude ``|xi2|``, instead of one level for the whole box; which of the two a model keeps
    its k-fold error decides (:func:`study.surrogate.wd_noise.choose_wd_noise`).

    W_d changes fast (in a sweep, almost by jumps) where the number of instabilities on the
    cycle changes, which a twice-differentiable Matern 5/2 smooths into overconfident
    wiggles.  On the issue-17 training designs (75 runs, xi1 in [2, 12], xi2 in [-0.3, 0.3], mu
    in [0.8, 2]), 5-fold CV of asinh(W_d / median W_d): median error relative to max(W_d,
    0.005) 22.8% -> 22.2% (grid) and 13.7% -> 10.4% (Sobol), worst |z| 4.7 -> 2.8 and 9.0 ->
    7.2 against nu = 2.5; nu = 0.5 was worse (24%, 18%).

    Examples
    --------
    >>> dissipation_kernel().k1.k2.nu
    1.5
    >>> dissipation_kernel(3, amplitude_zero=0.5).k2
    AmplitudeWhite(noise_level=1e-06, gain=1, dim=1, zero=0.5)
    """
    core = _core(n_dim, 1e-2, 1.5, False)
    if amplitude_zero is not None:
        return core + AmplitudeWhite(1e-6, 1.0, 1, float(amplitude_zero))
    return core + WhiteKernel(1e-6, (1e-10, 1e-1))


#: Bounds of :class:`AmplitudeWhite`'s gain, the factor by which the noise variance changes from
#: the smooth sphere to a unit-cube distance 1 in xi2.  The W_d fits of the jkr box's designs
#: (xi2 in [0, 0.4]) chose 1825 and 2650 on its Sobol designs (100, 150 runs), 930 on its grid,
#: 420 and the upper bound on its refine designs (these three kept one level: wd_noise.py), and
#: the upper bound on three of the five where it was 1e3: the loop area jumps with
#: the rings that snap in and out, which the smooth sphere does not have.  Below 1 the noise
#: would fall with the amplitude (benchmarks/bench_prior.py).
GAIN_BOUNDS = (1e-2, 1e5)


class AmplitudeWhite(Kernel):
    """White noise whose level grows exponentially with the distance from a plane: the ripple's
    amplitude from the smooth sphere (a heteroscedastic nugget).

    ``k(u, u) = noise_level * gain ** |u[dim] - zero|`` on the diagonal of a training covariance
    (and a query's prior variance), 0 between distinct points, as :class:`WhiteKernel` (which it
    is at ``gain = 1``).  The W_d GP uses it with ``dim = 1`` (xi2) and ``zero`` the unit-cube
    coordinate of ``xi2 = 0``: the loop area jumps with every ring that snaps in or out, jumps
    that grow with the ripple and that the smooth sphere does not have
    (:mod:`study.surrogate.wd_noise`).  Two hyperparameters, fitted by the marginal likelihood
    like the others; ``dim`` and ``zero`` are fixed, as :class:`LinearFactor`'s.

    Examples
    --------
    The level on the smooth sphere's plane and a unit distance from it, either side:

    >>> k = AmplitudeWhite(0.01, 100.0, dim=1, zero=0.5)
    >>> k.diag(np.array([[0.3, 0.5], [0.3, 1.5], [0.3, -0.5]])).round(12).tolist()
    [0.01, 1.0, 1.0]
    >>> k(np.array([[0.0, 0.0]]), np.array([[0.0, 0.0]])).tolist()  # between two calls: no noise
    [[0.0]]
    """

    def __init__(
        self, noise_level: float = 1e-6, gain: float = 1.0, dim: int = 1, zero: float = 0.0,
        noise_level_bounds=(1e-10, 1e-1), gain_bounds=GAIN_BOUNDS,
    ):  # fmt: skip
        self.noise_level = noise_level
        self.gain = gain
        self.dim = dim
        self.zero = zero
        self.noise_level_bounds = noise_level_bounds
        self.gain_bounds = gain_bounds

    @property
    def hyperparameter_noise_level(self) -> Hyperparameter:
        return Hyperparameter("noise_level", "numeric", self.noise_level_bounds)

    @property
    def hyperparameter_gain(self) -> Hyperparameter:
        return Hyperparameter("gain", "numeric", self.gain_bounds)

    def _distance(self, X) -> np.ndarray:
        return np.abs(np.atleast_2d(X)[:, self.dim] - self.zero)

    def _level(self, X) -> np.ndarray:
        return self.noise_level * np.exp(self._distance(X) * math.log(self.gain))

    def __call__(self, X, Y=None, eval_gradient=False):
        X = np.atleast_2d(X)
        if Y is not None:
            if eval_gradient:
                raise ValueError("Gradient can only be evaluated when Y is None.")
            return np.zeros((len(X), len(np.atleast_2d(Y))))
        level = self._level(X)
        K = np.diag(level)
        if not eval_gradient:
            return K
        # d/d ln(gain) = diag(|u_dim - zero| level), d/d ln(noise_level) = K: scikit-learn's
        # gradients are with respect to the log of each free hyperparameter, in the order of
        # theta (the hyperparameters by name: gain, then noise_level)
        grads = []
        if not self.hyperparameter_gain.fixed:
            grads.append(np.diag(self._distance(X) * level))
        if not self.hyperparameter_noise_level.fixed:
            grads.append(K)
        G = np.stack(grads, axis=-1) if grads else np.empty((len(X), len(X), 0))
        return K, G

    def diag(self, X) -> np.ndarray:
        return self._level(X)

    def is_stationary(self) -> bool:
        return False

    def __repr__(self) -> str:
        return (f"AmplitudeWhite(noise_level={self.noise_level:.4g}, gain={self.gain:.4g}, "
                f"dim={self.dim}, zero={self.zero:.4g})")  # fmt: skip


class LinearFactor(Kernel):
    """``k(a, b) = (a[dim] - zero) (b[dim] - zero)``: a fixed rank-one kernel (no hyperparameters).

    As a factor of a product kernel it makes every sample path of the GP vanish on the plane
    ``x[dim] = zero``: the regime GP uses it with ``dim = 1`` (xi2) and ``zero`` the unit-cube
    coordinate of ``xi2 = 0``, because a ripple of zero amplitude is the smooth sphere, so
    ``s(xi1, 0, mu) = 0`` exactly (the solver returns the smooth run's F_c bit for bit there).  The
    GP is then ``s = xi2 h(x)`` with ``h`` a stationary GP: the sign change of ``s`` across
    ``xi2 = 0`` costs no runs, and the sign elsewhere is the sign of ``xi2 h``.

    Examples
    --------
    Zero on the plane ``u_1 = zero``, so every sample path of a GP times it vanishes there:

    >>> LinearFactor(dim=1, zero=0.5)(np.array([[0.0, 1.5], [0.0, 0.5]])).tolist()
    [[1.0, 0.0], [0.0, 0.0]]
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


def regime_kernel(zero_u: float | None, n_dim: int = 3, xi1_amplitude: bool = False) -> Kernel:
    """Kernel of the regime GP ``s``.

    ``LinearFactor(1, zero_u) * ConstantKernel * Matern(nu=2.5, ARD) + WhiteKernel`` when
    ``zero_u`` (the unit-cube xi2 of the smooth sphere) is given, else the default kernel's form
    without the factor; length scales bounded below by :data:`S_LENGTH_SCALE_MIN`.
    ``xi1_amplitude`` (the physics-informed surrogate): the Matern term also times
    ``LinearFactor(0, -XI1_AMPLITUDE_OFFSET)``, and the noise level is bounded below by
    :data:`S_PRIOR_NOISE_MIN`.

    Examples
    --------
    >>> regime_kernel(0.5, n_dim=2).k1.k1
    LinearFactor(dim=1, zero=0.5)
    """
    k = _core(n_dim, S_LENGTH_SCALE_MIN, 2.5, xi1_amplitude)
    if zero_u is not None:
        k = Product(LinearFactor(1, float(zero_u)), k)
    if xi1_amplitude:
        return k + WhiteKernel(S_PRIOR_NOISE_MIN, (S_PRIOR_NOISE_MIN, 1e-1))
    return k + WhiteKernel(1e-6, (1e-10, 1e-1))


def matern_length_scales(k: Kernel, n_dim: int) -> list[float] | None:
    """The ARD length scales of the (first) Matern or RBF term of a kernel tree, one per input
    (unit-cube units), or None where the tree has none.

    Examples
    --------
    >>> matern_length_scales(default_kernel(3), 3)
    [1.0, 1.0, 1.0]
    """
    t = type(k)
    if t is Sum or t is Product:
        return matern_length_scales(k.k1, n_dim) or matern_length_scales(k.k2, n_dim)
    if t is Matern or t is RBF:
        return np.broadcast_to(np.asarray(k.length_scale, dtype=float), (n_dim,)).tolist()
    return None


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
    RBF, LinearFactor, AmplitudeWhite.  ``type(...) is`` rather than ``isinstance`` because Matern subclasses RBF.

    Examples
    --------
    >>> spec = kernel_to_spec(default_kernel(3))
    >>> spec["class"], spec["k2"]["class"]
    ('Sum', 'WhiteKernel')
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
    if t is AmplitudeWhite:
        return {
            "class": "AmplitudeWhite",
            "noise_level": float(k.noise_level),
            "noise_level_bounds": _bounds_to_json(k.noise_level_bounds),
            "gain": float(k.gain),
            "gain_bounds": _bounds_to_json(k.gain_bounds),
            "dim": int(k.dim),
            "zero": float(k.zero),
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
    """Rebuild a kernel from :func:`kernel_to_spec`'s tree; only whitelisted classes are built.

    Examples
    --------
    >>> kernel_from_spec(kernel_to_spec(default_kernel(3))) == default_kernel(3)
    True
    """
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
    if cls == "AmplitudeWhite":
        gain, dim = _num(node, "gain"), node["dim"]
        if gain <= 0:
            raise ValueError(f"AmplitudeWhite.gain = {gain!r} must be > 0")
        if isinstance(dim, bool) or not isinstance(dim, int) or not 0 <= dim < len(INPUTS):
            raise ValueError(f"AmplitudeWhite.dim = {dim!r} must be an input index 0..2")
        return AmplitudeWhite(
            _num(node, "noise_level"), gain, dim, _num(node, "zero"),
            _bounds_from_json(node["noise_level_bounds"]), _bounds_from_json(node["gain_bounds"]),
        )  # fmt: skip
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
