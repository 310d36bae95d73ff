"""The surrogate's model file: one versioned JSON document (no pickle), written and read back.

Units contract: as :mod:`study.surrogate.model` (inputs dimensionless, ``F_c`` in 3 pi R w, ``W_d``
in 3 pi w c_r^2, ``s`` dimensionless); the file states them under ``"units"``.  The format is
``docs/surrogate-format.md``; :mod:`study.surrogate.eval` evaluates its mean in pure numpy.

Format versions: version 2 added the ``LinearFactor`` kernel class and ``normalize_y = "scale"``
(the regime GP's smooth-sphere limit); version 1 files are a subset of version 2 and are still
read (``tests/data/surrogate_v1.json`` was written by the version-1 code).  Version 3 added the
physics prior (:mod:`study.surrogate.prior`: Guduru's cycle tabulated, the prior's coefficients);
version 4 allowed a fourth input, ``delta_max``; version 5 names the surface the model describes
(:mod:`study.surrogate.surface`); version 6 the prior's flattening factor; version 7 the s
table's mu axis (the depth shift); version 8 the kernel class ``AmplitudeWhite`` (the W_d
GP's noise growing with the ripple's amplitude); this code writes version 8 and reads 1 to 8.
Loading rebuilds each GP at its stored hyperparameters (``optimizer=None``) from the stored training data and checks
that the stored weights reproduce the refit's mean.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from study.surrogate.eval import READABLE_VERSIONS, SCHEMA_NAME, SCHEMA_VERSION, read_checked
from study.surrogate.eval_check import check_kernel_version
from study.surrogate.gpr import gp_normalisation, make_gpr
from study.surrogate.inputs import InputSpec, input_names
from study.surrogate.kernels import kernel_from_spec

# the writer lives with the model (Surrogate.to_json, save): this module, the reader, imports
# the model, and the model never imports it back
from study.surrogate.model import SmoothTable, Surrogate, save, to_json
from study.surrogate.prior import finite_array as _finite_array
from study.surrogate.surface import read_surface
from study.surrogate.transforms import KINDS, TARGETS

__all__ = [
    "READABLE_VERSIONS",
    "SCHEMA_NAME",
    "SCHEMA_VERSION",
    "from_json",
    "load",
    "save",
    "to_json",
]

#: The target a version-4 file may leave out: the W_d GP of a study without W_d (load control).
OPTIONAL_TARGET = "asinh_dissipated_energy"


def _req(d: Mapping, key: str, where: str):
    if not isinstance(d, Mapping) or key not in d:
        raise ValueError(f"missing '{key}' in {where}")
    return d[key]


def from_json(obj: Mapping) -> Surrogate:
    """Rebuild a :class:`Surrogate` from the JSON object (see :func:`load`).

    Examples
    --------
    >>> from_json({"schema": {"name": "another-format", "version": 1}})
    Traceback (most recent call last):
    ValueError: schema name is 'another-format', expected 'ripple-adhesion-surrogate'
    """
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
    raw_inputs = _req(obj, "inputs", "the top level")
    n_in = len(raw_inputs) if isinstance(raw_inputs, list) else 0
    if not (n_in == 3 or (n_in == 4 and version >= 4)):
        raise ValueError(f"expected 3 inputs (4, with delta_max, from version 4), found {n_in}")
    names = input_names(n_in)
    for i, s in enumerate(raw_inputs):
        nm = _req(s, "name", f"inputs[{i}]")
        tr = _req(s, "transform", f"inputs[{i}]")
        if nm != names[i] or tr not in ("log10", "linear"):
            raise ValueError(f"inputs[{i}] = {nm!r}/{tr!r}; expected {names[i]!r} log10|linear")
        lo, hi = float(_req(s, "lo", nm)), float(_req(s, "hi", nm))
        if not (math.isfinite(lo) and math.isfinite(hi) and hi >= lo):
            raise ValueError(f"inputs[{i}] bounds lo={lo}, hi={hi} are not a finite interval")
        specs.append(InputSpec(nm, tr, lo, hi))
    U = _finite_array(_req(obj, "X_train", "the top level"), "X_train", 2)
    if U.shape[1] != n_in:
        raise ValueError(f"X_train has {U.shape[1]} columns, expected {n_in}")
    tg = _req(obj, "targets", "the top level")
    gps, Y, transforms, target_priors = {}, {}, {}, {}
    for name in TARGETS:
        if name == OPTIONAL_TARGET and version >= 4 and isinstance(tg, Mapping) and name not in tg:
            continue  # a study without W_d (load control): no W_d GP, W_d answers NaN
        t = _req(tg, name, "targets")
        y = _finite_array(_req(t, "y_train", f"targets.{name}"), f"targets.{name}.y_train", 1)
        a = _finite_array(_req(t, "alpha_", f"targets.{name}"), f"targets.{name}.alpha_", 1)
        if len(y) != len(U) or len(a) != len(U):
            raise ValueError(
                f"targets.{name}: y_train ({len(y)}) / alpha_ ({len(a)}) do not match "
                f"X_train ({len(U)} rows)"
            )
        tr = _req(t, "transform", f"targets.{name}")
        if tr.get("kind") not in KINDS:
            raise ValueError(f"targets.{name}.transform kind {tr.get('kind')!r} unknown")
        check_kernel_version(_req(t, "kernel", f"targets.{name}"), version, f"targets.{name}")
        kernel = kernel_from_spec(t["kernel"])
        nugget = float(t.get("nugget", 1e-10))
        norm = t.get("normalize_y", True)
        if norm is not True and norm != "scale":
            raise ValueError(f"targets.{name}.normalize_y = {norm!r} must be true or 'scale'")
        gp = make_gpr(kernel, optimize=False, n_restarts=0, seed=0, nugget=nugget, normalize=norm)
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
        if t.get("prior"):
            target_priors[name] = dict(t["prior"])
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
        quality=obj.get("quality"),
        training=obj.get("training", {}),
        provenance=obj.get("provenance", {}),
        fit_options=obj.get("fit_options", {}),
        prior=_checked_prior(obj) if target_priors else None,
        target_priors=target_priors,
        surface=read_surface(obj),
    )


def _checked_prior(obj: Mapping) -> dict:
    """The top-level ``prior`` after :func:`study.surrogate.prior.check` (version 3)."""
    from study.surrogate.prior import check

    check(obj)
    return dict(obj["prior"])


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

    Examples
    --------
    A round trip is :func:`study.surrogate.save`'s example; a file that is not an object:

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = (Path(tmp) / "list.json").write_text("[]")
    ...     load(Path(tmp) / "list.json")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ValueError: .../list.json: not a surrogate model (top level is not an object)
    """
    return read_checked(path, from_json)
