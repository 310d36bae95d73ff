"""A surrogate model file, read and checked: what a reader of format versions 1 to 6 must refuse.

Part of the reference evaluator (:mod:`study.surrogate.eval`, which re-exports these names; the
executable half of ``docs/surrogate-format.md``): the schema's name and versions, the one-line
refusals of a file that is not a model of ours, and the check that the stored weights are those
the stored kernel and training data give.  Numpy only (no scikit-learn, no scipy).

Units contract: none of its own; the file's numbers are those of :mod:`study.surrogate.eval`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from study.surrogate import prior, transforms
from study.surrogate.eval_kernels import factor, kernel_auto
from study.surrogate.inputs import input_names
from study.surrogate.surface import read_surface

__all__ = [
    "READABLE_VERSIONS",
    "SCHEMA_NAME",
    "SCHEMA_VERSION",
    "check",
    "check_kernel_version",
    "load",
    "read_checked",
    "read_model_file",
]

#: The model file's schema name and the format versions this reader (and study.surrogate.io)
#: reads; the writer's version is SCHEMA_VERSION below (re-exported by study.surrogate.io).
SCHEMA_NAME = "ripple-adhesion-surrogate"
#: Version 3 adds the physics prior: ``latent mean = GP mean + prior.prior_mean`` (docs, "Prior").
#: Version 4 allows a fourth input, ``delta_max`` (docs, "Inputs"), and a file without the W_d GP
#: (a study under load control, W_d null).  Version 5 names the surface (docs, "Surface").
#: Version 6 adds the prior's flattening attenuation (docs, "Prior", step 0).  Version 7 lets the
#: prior's s table have a third axis, mu (docs, "Prior", step 1: the depth shift).  Version 8
#: adds the kernel class ``AmplitudeWhite`` (docs, "Kernel tree": a noise level growing with the
#: ripple's amplitude, the W_d GP's where its k-fold error asks for it).
READABLE_VERSIONS = (1, 2, 3, 4, 5, 6, 7, 8)
#: Version 2 added the ``LinearFactor`` kernel class and ``normalize_y = "scale"`` (the regime GP's
#: smooth-sphere limit); version 1 files are a subset of version 2 and are still read.  Version 3
#: added the physics prior (``prior`` and ``targets.<name>.prior``, :mod:`study.surrogate.prior`);
#: a version-3 file without them means what a version-2 file meant.  Version 4 allows a fourth
#: input, ``delta_max`` (a study whose preload varies); a version-4 file with three inputs means
#: what a version-3 file meant; a version-4 file may also have no W_d GP (``OPTIONAL_TARGET``).
#: Version 5 adds ``surface`` (concentric or straight ripples and the sphere's offset): a
#: version-4 reader would answer a query about concentric ripples with a model of straight ones;
#: a file without it (versions 1 to 4) describes concentric ripples under a centred sphere.
#: Version 6 adds the attenuation kind ``amplitude-loglog-flattening`` (six coefficients: the
#: contact that does not form on a strong ripple at low mu, :mod:`study.surrogate.prior`) and
#: a table that may keep Guduru's s at the nodes where his solution is not valid
#: (``prior.invalid_nodes``, which changes no formula); a version-5 reader refuses the kind.
#: Version 7 allows ``prior.u3`` and an s table ``T[i][j][l]`` with a layer per mu node (the
#: branch a finite-range contact holds at delta_max, read trilinearly); a version-6 reader
#: refuses a three-dimensional table (its shape check).  Version 8 allows the kernel class
#: ``AmplitudeWhite`` (:class:`study.surrogate.kernels.AmplitudeWhite`); a version-7 reader
#: refuses the class (its whitelist), and this reader refuses it in a file of an older version.
SCHEMA_VERSION = 8


def _where(cond: bool, msg: str) -> None:
    if not cond:
        raise ValueError(msg)


def _classes(node) -> set[str]:
    """The kernel classes of a stored kernel tree (a malformed node: none; factoring refuses it)."""
    if not isinstance(node, dict):
        return set()
    return {str(node.get("class"))} | _classes(node.get("k1")) | _classes(node.get("k2"))


def check_kernel_version(node, version: int, where: str) -> None:
    """Refuse a kernel class newer than the file's version (one rule, both loaders): version 8's
    ``AmplitudeWhite``.

    >>> check_kernel_version({"class": "AmplitudeWhite"}, 7, "targets.x")
    Traceback (most recent call last):
    ValueError: targets.x: the kernel class AmplitudeWhite needs version 8 or later
    """
    _where(
        version >= 8 or "AmplitudeWhite" not in _classes(node),
        f"{where}: the kernel class AmplitudeWhite needs version 8 or later",
    )


def check(model: dict) -> dict:
    """Refuse a model dict a reader of versions 1 to 8 must not evaluate; return it factored.

    Checks the schema name and version, the three inputs (four from version 4), the shapes, the transform kinds, the
    kernel classes, and (as :func:`study.surrogate.load` does) that the stored ``alpha_``,
    ``y_mean`` and ``y_std`` are those the stored kernel and training data give.

    Raises
    ------
    ValueError
        One line naming what is wrong.

    Examples
    --------
    >>> check({"schema": {"name": "ripple-adhesion-surrogate", "version": 9}})
    Traceback (most recent call last):
    ValueError: schema version 9 is not supported (this code reads versions 1, 2, 3, 4, 5, 6, 7, 8); refit the model or use a matching ripple-adhesion
    """
    _where(isinstance(model, dict), "not a surrogate model (top level is not an object)")
    schema = model.get("schema")
    _where(isinstance(schema, dict), "missing 'schema' in the top level")
    name, version = schema.get("name"), schema.get("version")
    _where(name == SCHEMA_NAME, f"schema name is {name!r}, expected {SCHEMA_NAME!r}")
    _where(
        not isinstance(version, bool) and version in READABLE_VERSIONS,
        f"schema version {version!r} is not supported (this code reads versions "
        f"{', '.join(map(str, READABLE_VERSIONS))}); refit the model or use a matching "
        "ripple-adhesion",
    )
    for key in ("inputs", "X_train", "targets", "smooth_table"):
        _where(key in model, f"missing '{key}' in the top level")
    inputs = model["inputs"]
    n_in = len(inputs) if isinstance(inputs, list) else 0
    _where(
        n_in == 3 or (n_in == 4 and version >= 4),
        "expected 3 inputs (4, with delta_max, from version 4)",
    )
    for i, (spec, want) in enumerate(zip(inputs, input_names(n_in), strict=True)):
        _where(isinstance(spec, dict), f"inputs[{i}] is not an object")
        for key in ("name", "transform", "lo", "hi", "scale"):
            _where(key in spec, f"missing '{key}' in inputs[{i}]")
        _where(
            spec["name"] == want and spec["transform"] in ("log10", "linear"),
            f"inputs[{i}] = {spec['name']!r}/{spec['transform']!r}; expected {want!r} log10|linear",
        )
        lo, hi, sc = (float(spec[k]) for k in ("lo", "hi", "scale"))
        _where(
            math.isfinite(lo) and math.isfinite(hi) and hi >= lo and sc > 0,
            f"inputs[{i}] bounds lo={lo}, hi={hi}, scale={sc} are not a finite interval",
        )
    try:
        U = np.asarray(model["X_train"], dtype=float)
    except (TypeError, ValueError):
        raise ValueError("X_train is not a numeric array") from None
    _where(
        U.ndim == 2 and U.shape[1] == n_in and np.all(np.isfinite(U)),
        f"X_train must be (n, {n_in})",
    )
    for tname in ("log_pull_off_force", "asinh_dissipated_energy", "s"):
        if tname == "asinh_dissipated_energy" and version >= 4 and tname not in model["targets"]:
            continue  # version 4: a study without W_d (load control) has no W_d GP
        _where(tname in model["targets"], f"missing '{tname}' in targets")
        gp = model["targets"][tname]
        for key in ("output", "transform", "kernel", "y_mean", "y_std", "y_train", "alpha_"):
            _where(key in gp, f"missing '{key}' in targets.{tname}")
        check_kernel_version(gp["kernel"], version, f"targets.{tname}")
        y = np.asarray(gp["y_train"], dtype=float)
        a = np.asarray(gp["alpha_"], dtype=float)
        _where(
            y.shape == a.shape == (len(U),) and np.all(np.isfinite(y)) and np.all(np.isfinite(a)),
            f"targets.{tname}: y_train ({y.size}) / alpha_ ({a.size}) do not match "
            f"X_train ({len(U)} rows)",
        )
        transforms.inverse(gp["transform"], np.zeros(1))  # unknown kind: ValueError
        norm = gp.get("normalize_y", True)
        _where(
            norm is True or norm == "scale",
            f"targets.{tname}.normalize_y = {norm!r} must be true or 'scale'",
        )
        # The normalisation and the weights the data give (scikit-learn's normalize_y: the mean
        # and the population std, a std of exactly 0 taken as 1, as scikit-learn does for one
        # target; "scale": no mean, the RMS, one below 10 eps taken as 1).
        eps10 = 10.0 * np.finfo(float).eps
        if norm is True:
            ref_mean, ref_std = float(np.mean(y)), float(np.std(y))
            ref_std = ref_std if ref_std > 0.0 else 1.0
        else:
            ref_mean, ref_std = 0.0, float(np.sqrt(np.mean(y**2)))
            ref_std = ref_std if ref_std > eps10 else 1.0
        y_mean, y_std = float(gp["y_mean"]), float(gp["y_std"])
        L_inv = factor(model, tname)[3]
        refit = L_inv.T @ (L_inv @ ((y - ref_mean) / ref_std))
        K = kernel_auto(gp["kernel"], U)
        m_stored, m_refit = K @ a, K @ refit
        _where(
            np.max(np.abs(m_stored - m_refit)) <= 1e-6 * max(1.0, np.max(np.abs(m_refit)))
            and abs(y_mean - ref_mean) <= 1e-9 * max(1.0, abs(y_mean))
            and abs(y_std - ref_std) <= 1e-9 * max(1.0, y_std),
            f"targets.{tname}: stored alpha_/y normalisation are inconsistent with X_train, "
            "y_train and the kernel (file edited or corrupted)",
        )
    prior.check(model)  # version 3: the prior's tables and coefficients
    _where("surface" not in model or version >= 5, "a 'surface' block needs version 5 or later")
    read_surface(model)  # version 5: a surface kind and an offset [x, y]
    st = model["smooth_table"]
    _where(
        isinstance(st, dict) and "mu" in st and "pull_off_force" in st,
        "missing 'mu' or 'pull_off_force' in smooth_table",
    )
    return model


def read_model_file(path: str | Path) -> dict:
    """The JSON object of a model file, unchecked; errors name the file (one line).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is not JSON or its top level is not an object.

    Examples
    --------
    >>> read_model_file("no-such-model.json")
    Traceback (most recent call last):
    FileNotFoundError: model file no-such-model.json does not exist
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"model file {path} does not exist")
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a valid JSON model file ({exc})") from None
    if not isinstance(obj, dict):
        raise ValueError(f"{path}: not a surrogate model (top level is not an object)")
    return obj


def load(path: str | Path) -> dict:
    """Read (:func:`read_model_file`, whose errors it raises), :func:`check` and factor a model
    file; a refusal of :func:`check` is a ValueError naming the file (one line).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = (Path(tmp) / "m.json").write_text('{"schema": {"name": "x"}}')
    ...     load(Path(tmp) / "m.json")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ValueError: .../m.json: schema name is 'x', expected 'ripple-adhesion-surrogate'
    """
    return read_checked(path, check)


def read_checked(path: str | Path, build):
    """``build`` of the JSON object in the model file ``path`` (:func:`read_model_file`), its
    refusal (ValueError, or a TypeError, KeyError, ... of a malformed object) a ValueError that
    names the file: the one rule of both loaders, this one's and :func:`study.surrogate.load`.

    Examples
    --------
    >>> read_checked("no-such-model.json", dict)
    Traceback (most recent call last):
    FileNotFoundError: model file no-such-model.json does not exist
    """
    obj = read_model_file(path)
    try:
        return build(obj)
    except (ValueError, TypeError, KeyError, AttributeError, IndexError) as exc:
        raise ValueError(f"{path}: {exc}") from None
