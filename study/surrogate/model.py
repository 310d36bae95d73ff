"""The fitted surrogate: three GPs, their transforms, the smooth-sphere table, and its predictions.

Units contract
--------------
Inputs ``xi1`` (ripple wavenumber k c_r), ``xi2`` (ripple amplitude 3 pi A R / (4 c_r^2)) and ``mu``
(Tabor parameter) are dimensionless; ``delta_max`` (deepest approach, c_r^2 / R) is the fourth
input of a model whose study varied it.  The pull-off force ``F_c`` is in units of 3 pi R w (positive,
the JKR smooth-sphere value is 1/2), the dissipated energy ``W_d`` in units of 3 pi w c_r^2, and the
regime variable ``s = ln(F_c / F_c,smooth(mu))`` is dimensionless (``s > 0``: the ripple
strengthens the contact).

:class:`Surrogate` holds one GP per target of :data:`~study.surrogate.transforms.TARGETS` (fit by
:mod:`study.surrogate.fit`, read and written by :mod:`study.surrogate.io`) and predicts a
:class:`Prediction`; :class:`SmoothTable` is the smooth-sphere reference by the rule of
:mod:`study.smooth_reference`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.special import ndtr
from sklearn.gaussian_process import GaussianProcessRegressor

from study import smooth_reference
from study.surrogate import transforms as tt
from study.surrogate.eval import SCHEMA_NAME, SCHEMA_VERSION, Z95
from study.surrogate.gpr import ScaleOnlyGPR, blas_threads, gp_normalisation
from study.surrogate.inputs import BOX_TOL, InputSpec, query_inputs
from study.surrogate.kernels import kernel_to_spec
from study.surrogate.surface import read_surface
from study.surrogate.transforms import TARGETS

__all__ = ["Z95", "Prediction", "SmoothTable", "Surrogate", "save", "to_json"]


@dataclass(frozen=True)
class SmoothTable:
    """The solver's smooth-sphere pull-off ``F_c,smooth(mu)`` by the one rule of
    :mod:`study.smooth_reference`: linear in ``(ln mu, ln F)``, exact at the nodes, clamped at the
    table's ends (F_c,smooth tends to constants in the DMT and JKR limits, so clamping is the safe
    extrapolation).

    Examples
    --------
    >>> table = SmoothTable.from_any({"mu": [4.0, 1.0], "pull_off_force": [0.8, 0.5]})
    >>> table.mu.tolist(), float(table(16.0))  # sorted by mu; clamped past the last node
    ([1.0, 4.0], 0.8)
    """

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


@dataclass
class Prediction:
    """Predictions at broadcast inputs; every array has the broadcast shape of ``(xi1, xi2, mu)``.

    ``pull_off_force`` and ``dissipated_energy`` are the medians (back-transformed latent means);
    ``*_lo95``/``*_hi95`` the back-transformed 95% predictive interval; ``*_std`` the delta-method
    standard deviation in original units.  ``s``/``s_std`` are in the regime variable itself,
    ``p_strengthening = Phi(s / s_std)``.  ``outside[name]`` is True where that input lies outside
    the training bounds (transformed space), ``extrapolated`` is their union.  ``dissipated_energy``
    and its interval are clipped at 0 (W_d >= 0), and NaN for a model without a W_d GP (a study
    under load control, where W_d is null).  Standard deviations
    include the fitted white-noise level (the spread of a new solver run, not only of the latent
    mean).

    Examples
    --------
    :meth:`Surrogate.predict` returns one; ``records()`` gives a dict per point, as
    ``ripple query`` prints them:

    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.5] for x1 in (3.0, 9.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> pred = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0).predict([4.0, 5.0], 0.1, 1.5)
    >>> len(pred.records()), pred.records()[0]["outside"]
    (2, [])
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
    #: the query's deepest approach (c_r^2 / R) where it was given (or is an input), else None
    delta_max: np.ndarray | None = None

    def __getitem__(self, key: str):
        return getattr(self, key)

    def keys(self) -> list[str]:
        skip = {"outside"} | ({"delta_max"} if self.delta_max is None else set())
        return [k for k in self.__dataclass_fields__ if k not in skip]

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
            if "delta_max" in r:  # after mu, as study.surrogate.eval.records puts it
                dm = r.pop("delta_max")
                items = list(r.items())
                r = dict([*items[:3], ("delta_max", dm), *items[3:]])
            recs.append(r)
        return recs


class Surrogate:
    """Three fitted GPs plus the transforms, smooth-sphere table, validation and provenance.

    Build it with :func:`fit_store`, :func:`fit_dataset`, :func:`fit_arrays` or :func:`load`.

    Examples
    --------
    Fitted by :func:`study.surrogate.fit_arrays` (here on 8 points, F_c = 0.6 + xi2), it
    answers near its training data to the GP's noise:

    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.5] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> sg = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> bool(abs(sg.predict(8.0, 0.2, 1.5).pull_off_force - 0.8) < 0.01), sg.input_names
    (True, ('xi1', 'xi2', 'mu'))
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
        quality: dict | None = None,
        training: dict | None = None,
        provenance: dict | None = None,
        fit_options: dict | None = None,
        prior: dict | None = None,
        target_priors: dict[str, dict] | None = None,
        surface: dict | None = None,
    ):
        self.inputs = inputs
        self.transforms = transforms
        self.gps = gps
        self.X_train = X_train
        self.y_train = y_train
        self.smooth = smooth
        self.validation = validation or {}
        #: the fit's verdict from its own cross-validation (:mod:`study.surrogate.quality`);
        #: None for a fit without one (an intermediate refit, a file written before it existed)
        self.quality = quality
        self.training = training or {}
        self.provenance = provenance or {}
        self.fit_options = fit_options or {}
        #: the file's ``prior`` block (Guduru's cycle tabulated, :mod:`study.surrogate.prior`),
        #: None for a plain GP; ``target_priors[name]``: that GP's offset, feature, coefficients
        self.prior = prior
        self.target_priors = dict(target_priors or {})
        #: the surface the model describes, ``{"kind", "offset"}`` (:mod:`study.surrogate.surface`;
        #: format 5): its study's, concentric and centred by default
        self.surface = read_surface({"surface": surface})

    # --- transforms ---------------------------------------------------------------------------
    @property
    def log_inputs(self) -> dict[str, bool]:
        return {s.name: s.transform == "log10" for s in self.inputs}

    @property
    def bounds(self) -> dict[str, tuple[float, float]]:
        """Training bounds in original units."""
        return {s.name: (float(s.inverse(s.lo)), float(s.inverse(s.hi))) for s in self.inputs}

    @property
    def input_names(self) -> tuple[str, ...]:
        """``xi1, xi2, mu`` and ``delta_max`` where it is an input (format version 4)."""
        return tuple(s.name for s in self.inputs)

    @property
    def study_delta_max(self) -> float | None:
        """The single ``delta_max`` the model was fitted at (None where it is an input, or for
        a file written before it was recorded)."""
        v = self.fit_options.get("delta_max")
        if v is None and self.prior is not None:
            v = self.prior.get("delta_max")
        return None if v is None or "delta_max" in self.input_names else float(v)

    @property
    def X_raw(self) -> np.ndarray:
        """Training inputs in original units, ``(n, n_inputs)``."""
        return self.from_unit(self.X_train)

    def to_unit(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        return np.column_stack([s.to_unit(X[:, j]) for j, s in enumerate(self.inputs)])

    def from_unit(self, U: np.ndarray) -> np.ndarray:
        U = np.asarray(U, dtype=float)
        return np.column_stack([s.from_unit(U[:, j]) for j, s in enumerate(self.inputs)])

    # --- prediction ---------------------------------------------------------------------------
    def _prior_view(self) -> dict:
        """The parts of the model file :func:`study.surrogate.prior.prior_mean` reads."""
        return {
            "inputs": [s.to_json() for s in self.inputs],
            "smooth_table": self.smooth.to_json(),
            "prior": self.prior,
            "targets": {
                name: {"transform": self.transforms[name], "prior": self.target_priors.get(name)}
                for name in TARGETS
                if name in self.gps
            },
        }

    def prior_mean(self, U: np.ndarray, target: str) -> np.ndarray:
        """The physics prior's mean of one GP at unit-cube inputs ``U`` (0 without a prior)."""
        U = np.asarray(U, dtype=float).reshape(-1, len(self.inputs))
        if not self.target_priors.get(target):
            return np.zeros(len(U))
        from study.surrogate.prior import prior_mean

        return prior_mean(self._prior_view(), target, U)

    def predict_latent(self, U: np.ndarray, target: str) -> tuple[np.ndarray, np.ndarray]:
        """Mean and std of one target in its transformed space at unit-cube inputs ``U`` (n, 3):
        the GP's (on the residual of the prior, when the model has one) plus the prior mean."""
        m, sd = self.gps[target].predict(U, return_std=True)
        return m + self.prior_mean(U, target), sd

    def predict(self, xi1, xi2, mu, delta_max=None) -> Prediction:
        """Predict at broadcastable arrays of inputs.

        ``delta_max`` (c_r^2 / R): required by a model with a delta_max input; a model without one
        answers at its study's single delta_max, which ``delta_max`` may repeat
        (:func:`study.surrogate.inputs.query_inputs`).

        Raises
        ------
        ValueError
            If an input is not finite or is <= 0 for a log-transformed input, or ``delta_max``
            is missing, not > 0 or unlike the study's.
        """
        b, dm = query_inputs(self.input_names, self.study_delta_max, xi1, xi2, mu, delta_max)
        shape = b[0].shape
        X = np.column_stack([a.ravel() for a in b])
        U = self.to_unit(X)
        outside = {
            s.name: ((U[:, j] < -BOX_TOL) | (U[:, j] > s.u_max + BOX_TOL)).reshape(shape)
            for j, s in enumerate(self.inputs)
        }
        extrap = np.zeros(shape, dtype=bool)
        for v in outside.values():
            extrap |= v
        res = {}
        for name, out in TARGETS.items():
            if name not in self.gps:  # no W_d GP (a study without W_d, load control): NaN
                nan = np.full(shape, np.nan)
                res.update({out + k: nan.copy() for k in ("", "_std", "_lo95", "_hi95")})
                continue
            with blas_threads(len(self.X_train)):
                m, sd = self.predict_latent(U, name)
            tr = self.transforms[name]
            res[out] = tt.inverse(tr, m).reshape(shape)
            res[out + "_std"] = (np.abs(tt.inverse_derivative(tr, m)) * sd).reshape(shape)
            res[out + "_lo95"] = tt.inverse(tr, m - Z95 * sd).reshape(shape)
            res[out + "_hi95"] = tt.inverse(tr, m + Z95 * sd).reshape(shape)
            res[out + "_latent"] = (m.reshape(shape), sd.reshape(shape))
        # W_d >= 0 physically; asinh admits negatives, so the tails are clipped at zero.
        for k in ("dissipated_energy", "dissipated_energy_lo95", "dissipated_energy_hi95"):
            res[k] = np.maximum(res[k], 0.0)  # (NaN stays NaN: no W_d GP)
        s_m, s_sd = res["s_latent"]
        return Prediction(
            xi1=b[0].copy(),
            xi2=b[1].copy(),
            mu=b[2].copy(),
            **{
                out + k: res[out + k]
                for out in ("pull_off_force", "dissipated_energy")
                for k in ("", "_std", "_lo95", "_hi95")
            },
            s=s_m,
            s_std=s_sd,
            p_strengthening=ndtr(s_m / np.maximum(s_sd, 1e-300)),
            pull_off_smooth=self.smooth(b[2]),
            strengthening_ratio=np.exp(s_m),
            extrapolated=extrap,
            outside=outside,
            delta_max=None if dm is None else np.broadcast_to(dm, shape).copy(),
        )

    # --- export -------------------------------------------------------------------------------
    def to_json(self) -> dict:
        """The model as a JSON-ready dict (the format of ``docs/surrogate-format.md``)."""
        return to_json(self)

    def save(self, path: str | Path) -> Path:
        """Write the model as JSON (atomically: a temporary file renamed into place)."""
        return save(self, path)

    def __repr__(self) -> str:
        b = ", ".join(f"{k}=[{lo:g}, {hi:g}]" for k, (lo, hi) in self.bounds.items())
        return f"Surrogate(n={len(self.X_train)}, {b})"


def to_json(model: Surrogate) -> dict:
    """The model as a JSON-ready dict (the format of ``docs/surrogate-format.md``).

    Examples
    --------
    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.2] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> doc = to_json(fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0))
    >>> doc["schema"] == {"name": SCHEMA_NAME, "version": SCHEMA_VERSION}, len(doc["X_train"])
    (True, 8)
    """
    targets = {}
    for name, out in TARGETS.items():
        if name not in model.gps:  # no W_d GP: a study without W_d (version 4)
            continue
        gp = model.gps[name]
        y = model.y_train[name]
        y_mean, y_std = gp_normalisation(gp, y)
        targets[name] = {
            "output": out,
            "transform": model.transforms[name],
            "kernel": kernel_to_spec(gp.kernel_),
            "nugget": float(gp.alpha),
            "normalize_y": "scale" if isinstance(gp, ScaleOnlyGPR) else True,
            "y_mean": y_mean,
            "y_std": y_std,
            "y_train": y.tolist(),
            "alpha_": np.asarray(gp.alpha_, dtype=float).ravel().tolist(),
            "log_marginal_likelihood": float(gp.log_marginal_likelihood_value_),
        }
        if model.target_priors.get(name):
            targets[name]["prior"] = model.target_priors[name]
    out = {
        "schema": {"name": SCHEMA_NAME, "version": SCHEMA_VERSION},
        "units": {
            "inputs": "xi1, xi2, mu dimensionless (Guduru/JKR units); delta_max c_r^2 / R",
            "pull_off_force": "3 pi R w",
            "dissipated_energy": "3 pi w c_r^2",
            "s": "ln(F_c / F_c,smooth(mu)), dimensionless",
        },
        "inputs": [s.to_json() for s in model.inputs],
        "X_train": model.X_train.tolist(),
        "X_train_raw": model.X_raw.tolist(),
        "targets": targets,
        "smooth_table": model.smooth.to_json(),
        "validation": model.validation,
        "quality": model.quality,
        "training": model.training,
        "fit_options": model.fit_options,
        "provenance": model.provenance,
        "surface": model.surface,
    }
    if model.prior is not None:
        out["prior"] = model.prior
    return out


def save(model: Surrogate, path: str | Path) -> Path:
    """Write ``model`` as JSON (atomically: a temporary file renamed into place).

    Examples
    --------
    >>> import tempfile
    >>> from study.surrogate import fit_arrays, load
    >>> X = np.array([[x1, x2, 1.7] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> sg = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> with tempfile.TemporaryDirectory() as tmp:  # rebuilt from the file: the same answers
    ...     back = load(save(sg, Path(tmp) / "model.json"))
    >>> bool(np.allclose(back.predict(5.0, 0.0, 1.7).s, sg.predict(5.0, 0.0, 1.7).s, atol=1e-10))
    True
    """
    path = Path(path)
    text = json.dumps(to_json(model), indent=1, allow_nan=False)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path
