"""The physics prior of a model file (format versions 3-7): Guduru's cycle tabulated, numpy only.

Units contract
--------------
Unit-cube inputs ``u`` (dimensionless, the model's input map); the tables hold Guduru's zero-range
(JKR) displacement-controlled cycle at the model's ``delta_max``: ``s_guduru = ln(F_c,G(xi1, xi2)
/ F_c,G(smooth))`` (dimensionless; Guduru's regime variable), times the node's validity weight (1
where Guduru's full-contact solution is valid, 0 where it is not).  A target's prior mean is in
that GP's transformed space (``ln F_c`` and ``s`` have one; the W_d GP one where the fit keeps it).

The rule (``docs/surrogate-format.md``, "Prior", is the normative text)
-----------------------------------------------------------------------
0. Version 4's ``prior.attenuation``: the table is read at the amplitude ``g xi2``, ``g =
   exp(-exp(a0 + a1 ln xi1 + a2 ln mu + a3 ln xi1 ln mu))`` (xi1, mu, xi2 from ``u`` by the
   inverse input maps), i.e. at ``u2 -> (g xi2 - lo) / scale``; without it at ``u2`` itself.
   Version 6's kind ``amplitude-loglog-flattening`` has six coefficients: ``g`` as above times
   ``exp(-exp(a4 + a5 ln(xi1 |xi2| / mu)))`` (the factor 1 at ``xi2 = 0``).
1. ``v = table(u1, u2)``: bilinear interpolation on the nodes ``prior.u1`` x ``prior.u2``
   (unit-cube coordinates of xi1 and xi2, increasing), clamped to the end nodes outside them:
   the interval ``i`` with ``u1[i] <= u1 < u1[i+1]`` (the last interval at the upper end), ``t =
   (u1 - u1[i]) / (u1[i+1] - u1[i])`` clipped to [0, 1], the same in u2, and ``v = (1-t)(1-r)
   T[i][j] + t(1-r) T[i+1][j] + (1-t) r T[i][j+1] + t r T[i+1][j+1]``; an axis with one node is
   constant.  Version 7: a table with a third axis (``T[i][j][l]``, on ``prior.u3``, the unit
   coordinate of mu) is read the same way in ``(u1, u2)`` on its two layers ``l``, ``l + 1``
   around ``u3`` (located and clamped as above, fraction ``w``): ``v = (1 - w) v_l + w v_(l+1)``.
2. The feature ``f``: ``s_guduru`` is ``v`` of the table ``tables.s_guduru``;
   ``asinh_wd_guduru`` (version 6, the W_d GP's) is ``asinh(v / scale)`` of the table
   ``tables.wd_guduru`` (Guduru's loop area, 3 pi w c_r^2), ``scale`` the W_d transform's.
3. The offset ``o``: ``log_pull_off_smooth`` is ``ln F_c,smooth(mu)`` from the smooth table (mu
   from ``u3`` by the inverse input map), ``none`` is 0.
4. The prior mean ``p(u) = o + (c0 + c1 u3) f``, ``c`` the target's ``prior.coefficients``; the
   model's latent mean is the GP's mean plus ``p(u)``.

Why this form: the zero-range solution gets the lobes of F_c over (xi1, xi2) and the regime right
at no solver cost, but the finite interaction range smooths the ripple: the BEM's s is close to
Guduru's at the smaller amplitude ``g xi2`` (g from 0.93 at xi1 = 2, mu = 2 to ~0.15 at xi1 = 12,
mu = 0.8, nearly independent of xi2), which a factor on s could not express (the regime's sign
changes with the amplitude); the coefficients (fitted by generalised least squares) carry what
is left, linear in the unit-cube mu, and the GP the rest.

The second factor (version 6) is the contact that does not form.  On the DMT side of a strong
ripple the Lennard-Jones strength ``sigma_0 = 16 w / (9 sqrt 3 eps)`` cannot hold the surface in
the troughs against the pressure that flattens the ripple, ``p* = E* k A / 2``: the contact stays
on the crests and the ripple's gain in F_c is lost (the BEM's s near 0, below Guduru's 1.3 at
(28.5, 0.4, mu = 2)).  In Guduru units ``sigma_0 / p* = 2.52 mu / (xi1 |xi2|)``
(docs/surrogate.md derives the constant), so the factor is a function of ``q = mu / (xi1
|xi2|)``: ``exp(-(q_c / q)^p)`` with ``p = a5`` and ``q_c = exp(a4 / a5)``, near 1 for ``q >>
q_c`` and near 0 below.  Both are fitted; on the ``jkr`` box's designs the edge lies at
``sigma_0 / p*`` of about 1 (benchmarks/bench_prior.py).
The depth shift (version 7, the s table's third axis) is the branch the contact holds at
``delta_max``.  Guduru's approach jumps to the next ring at each fold, the latest moment a
zero-range contact may; a finite-range one snaps the ring in earlier, when the sphere is still
about a range away, and so holds at ``delta_max`` the branch his cycle reaches only at ``delta_max
+ kappa / mu`` (a fixed gap in LJ spacings, ``kappa / DELTA_PER_D`` eps: Delta = 0.2716 D / mu):
the s table's layer at mu is his cycle's s at that depth (``kappa`` fitted,
:mod:`study.surrogate.prior_fit`).
Where Guduru's solution is invalid (partial contact) the weight 0 at the nodes makes the prior
fade to nothing over one table cell, so the GP alone models those scenes rather than trusting a
wrong prior.  The xi2 nodes include xi2 = 0 where it lies in the box, so ``s_guduru`` (0 for a
smooth sphere) is exactly 0 on that plane and the regime GP keeps its smooth-sphere limit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from study import smooth_reference

__all__ = [
    "ATTENUATION_FLAT_KIND",
    "ATTENUATION_KIND",
    "ATTENUATION_SIZES",
    "DEPTH_KIND",
    "FEATURES",
    "OFFSETS",
    "PRIOR_KIND",
    "attenuation",
    "attenuation_terms",
    "basis",
    "bilinear",
    "check",
    "feature",
    "finite_array",
    "flattening",
    "offset",
    "prior_mean",
    "trilinear",
    "unit_to_raw",
]

#: ``prior.kind`` of a model file: Guduru's displacement-controlled cycle (JKR limit).
PRIOR_KIND = "guduru-cycle"
#: feature name -> table it interpolates.  ``asinh_wd_guduru`` (version 6, the W_d GP's) is
#: ``asinh(v / scale)`` of the interpolated loop area ``v``, ``scale`` that GP's transform's.
FEATURES = {"s_guduru": "s_guduru", "asinh_wd_guduru": "wd_guduru"}
OFFSETS = ("none", "log_pull_off_smooth")
#: ``prior.attenuation.kind`` (version 4): Guduru's table read at the attenuated amplitude
#: ``g xi2``, ``g = exp(-exp(a . [1, ln xi1, ln mu, ln xi1 ln mu]))`` in (0, 1).
ATTENUATION_KIND = "amplitude-loglog"
#: the same times the flattening factor ``exp(-exp(a4 + a5 ln(xi1 |xi2| / mu)))`` (version 6)
ATTENUATION_FLAT_KIND = "amplitude-loglog-flattening"
#: coefficients per attenuation kind
ATTENUATION_SIZES = {ATTENUATION_KIND: 4, ATTENUATION_FLAT_KIND: 6}
#: ``prior.depth.kind`` (version 7, informative: how the s table's mu axis was made): its layer
#: at mu holds Guduru's s at the approach ``delta_max + kappa / mu`` (``prior.depth.kappa``).
DEPTH_KIND = "tabor-inverse"


def _locate(nodes: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval index ``i`` and clipped fraction ``t`` of ``x`` on increasing ``nodes``."""
    if nodes.size == 1:
        return np.zeros(x.shape, dtype=int), np.zeros(x.shape)
    i = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    t = np.clip((x - nodes[i]) / (nodes[i + 1] - nodes[i]), 0.0, 1.0)
    return i, t


def bilinear(u1_nodes, u2_nodes, table, u1, u2) -> np.ndarray:
    """Bilinear interpolation of ``table[i][j]`` (at ``u1_nodes[i], u2_nodes[j]``), clamped.

    Examples
    --------
    At the middle of the unit square: the mean of its four corners.

    >>> float(bilinear([0, 1], [0, 1], [[0.0, 1.0], [2.0, 3.0]], 0.5, 0.5))
    1.5
    """
    n1 = np.asarray(u1_nodes, dtype=float)
    n2 = np.asarray(u2_nodes, dtype=float)
    T = np.asarray(table, dtype=float).reshape(n1.size, n2.size)
    u1, u2 = np.asarray(u1, dtype=float), np.asarray(u2, dtype=float)
    i, t = _locate(n1, u1)
    j, r = _locate(n2, u2)
    i1 = np.minimum(i + 1, n1.size - 1)
    j1 = np.minimum(j + 1, n2.size - 1)
    return (
        (1 - t) * (1 - r) * T[i, j]
        + t * (1 - r) * T[i1, j]
        + (1 - t) * r * T[i, j1]
        + t * r * T[i1, j1]
    )


def unit_to_raw(inputs: Sequence[Mapping], u: np.ndarray, j: int) -> np.ndarray:
    """Input ``j`` in original units from unit-cube ``u`` (the inverse of the input map).

    Examples
    --------
    >>> unit_to_raw([{"lo": 0.0, "scale": 2.0, "transform": "log10"}], np.array([[0.5]]), 0)
    array([10.])
    """
    spec = inputs[j]
    t = float(spec["lo"]) + u[:, j] * float(spec["scale"])
    return 10.0**t if spec["transform"] == "log10" else t


def attenuation_terms(inputs: Sequence[Mapping], u: np.ndarray) -> np.ndarray:
    """The columns ``[1, ln xi1, ln mu, ln xi1 ln mu]`` of the attenuation's exponent at ``u``.

    Examples
    --------
    At xi1 = mu = 1 every log is 0:

    >>> spec = {"lo": 0.0, "scale": 1.0, "transform": "log10"}
    >>> attenuation_terms([spec, spec, spec], np.zeros((1, 3))).tolist()
    [[1.0, 0.0, 0.0, 0.0]]
    """
    l1 = np.log(unit_to_raw(inputs, u, 0))
    lm = np.log(unit_to_raw(inputs, u, 2))
    return np.column_stack([np.ones(len(u)), l1, lm, l1 * lm])


def attenuation(prior: Mapping, inputs: Sequence[Mapping], u: np.ndarray) -> np.ndarray:
    """The amplitude factor ``g`` in (0, 1] at unit-cube inputs ``u`` (1 without
    ``prior.attenuation``: version 3).

    Examples
    --------
    >>> attenuation({}, [], np.zeros((2, 3))).tolist()  # no attenuation (version 3): 1
    [1.0, 1.0]
    """
    att = prior.get("attenuation")
    if not att:
        return np.ones(len(u))
    a = np.asarray(att["coefficients"], dtype=float)
    with np.errstate(over="ignore"):  # exp(-exp(large)) is 0, as it should be
        g = np.exp(-np.exp(attenuation_terms(inputs, u) @ a[:4]))
    if att.get("kind") == ATTENUATION_FLAT_KIND:
        g = g * flattening(a[4], a[5], inputs, u)
    return g


def flattening(a4: float, a5: float, inputs: Sequence[Mapping], u: np.ndarray) -> np.ndarray:
    """The flattening factor ``exp(-exp(a4 + a5 ln(xi1 |xi2| / mu)))`` at ``u``; 1 at xi2 = 0.

    Examples
    --------
    With ``a4 = -a5 ln 2`` the edge is ``q_c = 1 / 2``: the factor is ``exp(-1)`` where ``q = mu /
    (xi1 |xi2|) = 1 / 2``:

    >>> spec = {"lo": 0.0, "scale": 1.0, "transform": "linear"}
    >>> u = np.array([[1.0, 0.5, 0.25], [1.0, 0.0, 0.25]])  # xi1 = 1, xi2 = 0.5 and 0, mu = 0.25
    >>> np.round(flattening(-2.0 * np.log(2.0), 2.0, [spec] * 3, u), 4).tolist()
    [0.3679, 1.0]
    """
    x2 = np.abs(unit_to_raw(inputs, u, 1))
    x1, mu = unit_to_raw(inputs, u, 0), unit_to_raw(inputs, u, 2)
    out = np.ones(len(u))
    on = x2 > 0.0  # no ripple: nothing to flatten (and ln 0 avoided)
    with np.errstate(over="ignore"):  # far below the edge the factor is 0, as it should be
        out[on] = np.exp(-np.exp(a4 + a5 * np.log(x1[on] * x2[on] / mu[on])))
    return out


def feature(
    prior: Mapping, name: str, u: np.ndarray, inputs: Sequence[Mapping] | None = None
) -> np.ndarray:
    """The feature ``name`` of :data:`FEATURES` at unit-cube inputs ``u`` (n, 3 or 4).

    With ``prior.attenuation`` the table is read at the attenuated amplitude: ``u2`` is the unit
    coordinate of ``g xi2`` (``inputs``, the model's input maps, are then needed).

    Examples
    --------
    >>> prior = {"u1": [0, 1], "u2": [0, 1], "tables": {"s_guduru": [[0.0, 1.0], [2.0, 3.0]]}}
    >>> feature(prior, "s_guduru", np.array([[1.0, 0.0, 0.0]])).tolist()
    [2.0]
    """
    if name not in FEATURES:
        raise ValueError(f"prior feature {name!r} unknown (known: {', '.join(FEATURES)})")
    u2 = u[:, 1]
    if prior.get("attenuation"):
        if inputs is None:
            raise ValueError("prior.attenuation needs the model's inputs")
        s2 = inputs[1]
        xi2 = unit_to_raw(inputs, u, 1) * attenuation(prior, inputs, u)
        if s2["transform"] != "linear":
            raise ValueError("prior.attenuation needs a linear xi2 input map")
        u2 = (xi2 - float(s2["lo"])) / float(s2["scale"])
    T = prior["tables"][FEATURES[name]]
    if np.ndim(T) == 3:  # version 7: a layer per mu node (the depth shift)
        return trilinear(prior["u1"], prior["u2"], prior["u3"], T, u[:, 0], u2, u[:, 2])
    return bilinear(prior["u1"], prior["u2"], T, u[:, 0], u2)


def trilinear(u1_nodes, u2_nodes, u3_nodes, table, u1, u2, u3) -> np.ndarray:
    """:func:`bilinear` in ``(u1, u2)`` on the two layers of ``table[i][j][l]`` around ``u3``
    (on ``u3_nodes``), linear between them; clamped like it (version 7's s table).

    Examples
    --------
    Two layers, 0 and 2 everywhere: halfway between them, 1.

    >>> T = [[[0.0, 2.0], [0.0, 2.0]], [[0.0, 2.0], [0.0, 2.0]]]
    >>> float(trilinear([0, 1], [0, 1], [0, 1], T, 0.3, 0.7, 0.5))
    1.0
    """
    n1 = np.asarray(u1_nodes, dtype=float)
    n2 = np.asarray(u2_nodes, dtype=float)
    n3 = np.asarray(u3_nodes, dtype=float)
    T = np.asarray(table, dtype=float).reshape(n1.size, n2.size, n3.size)
    u1, u2 = np.asarray(u1, dtype=float), np.asarray(u2, dtype=float)
    u3 = np.broadcast_to(np.asarray(u3, dtype=float), np.broadcast(u1, u2).shape)
    i, t = _locate(n1, u1)
    j, r = _locate(n2, u2)
    k, w = _locate(n3, u3)
    i1 = np.minimum(i + 1, n1.size - 1)
    j1 = np.minimum(j + 1, n2.size - 1)
    k1 = np.minimum(k + 1, n3.size - 1)

    def layer(kk):
        return (
            (1 - t) * (1 - r) * T[i, j, kk]
            + t * (1 - r) * T[i1, j, kk]
            + (1 - t) * r * T[i, j1, kk]
            + t * r * T[i1, j1, kk]
        )

    return (1 - w) * layer(k) + w * layer(k1)


def offset(model: Mapping, name: str, u: np.ndarray) -> np.ndarray:
    """The offset ``name`` of :data:`OFFSETS` at unit-cube inputs ``u``.

    Examples
    --------
    >>> offset({}, "none", np.zeros((2, 3))).tolist()
    [0.0, 0.0]
    """
    if name == "none":
        return np.zeros(len(u))
    if name == "log_pull_off_smooth":
        mu = unit_to_raw(model["inputs"], u, 2)
        tab = model["smooth_table"]
        return np.log(
            smooth_reference.pull_off_force(tab["mu"], tab["pull_off_force"], mu, outside="clamp")
        )
    raise ValueError(f"prior offset {name!r} unknown (known: {', '.join(OFFSETS)})")


def basis(model: Mapping, target: str, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(o, H)`` of one target at ``u``: its offset and the columns ``[f, u3 f]``.

    Examples
    --------
    ``H = [f, u3 f]``: the feature and the feature times the third unit input.

    >>> model = {"inputs": [], "targets": {"s": {"prior": {"feature": "s_guduru", "offset": "none"}}},
    ...          "prior": {"u1": [0, 1], "u2": [0, 1], "tables": {"s_guduru": [[1.0, 1.0], [1.0, 1.0]]}}}
    >>> o, H = basis(model, "s", np.array([[0.5, 0.5, 0.25]]))
    >>> o.tolist(), H.tolist()
    ([0.0], [[1.0, 0.25]])
    """
    spec = model["targets"][target]["prior"]
    f = feature(model["prior"], spec["feature"], u, model["inputs"])
    if spec["feature"] == "asinh_wd_guduru":  # Guduru's loop area in the W_d GP's own space
        f = np.arcsinh(f / float(model["targets"][target]["transform"]["scale"]))
    return offset(model, spec["offset"], u), np.column_stack([f, u[:, 2] * f])


def prior_mean(model: Mapping, target: str, u: np.ndarray) -> np.ndarray:
    """The prior mean ``p(u)`` of one target (0 for a target without ``prior``: versions 1, 2).

    Examples
    --------
    >>> prior_mean({"targets": {"s": {}}}, "s", np.zeros((3, 3))).tolist()  # no prior: 0
    [0.0, 0.0, 0.0]
    """
    spec = model["targets"][target].get("prior")
    if not spec:
        return np.zeros(len(u))
    o, H = basis(model, target, u)
    return o + H @ np.asarray(spec["coefficients"], dtype=float)


def finite_array(v, what: str, ndim: int) -> np.ndarray:
    """``v`` as a finite ``ndim``-d float array, or a one-line ValueError naming ``what``.

    Examples
    --------
    >>> finite_array([1.0, float("inf")], "prior.u1", 1)
    Traceback (most recent call last):
    ValueError: prior.u1 must be a finite 1-d array
    """
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} is not a numeric array") from None
    if a.ndim != ndim or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be a finite {ndim}-d array")
    return a


def check(model: Mapping) -> None:
    """Refuse a model whose prior a reader must not evaluate (one-line ValueError).

    A target's ``prior`` needs schema version 3 and the top-level ``prior``: known offset and
    feature, two finite coefficients; the top level: its kind, increasing nodes, finite tables of
    their shape.  A model without any target prior passes (versions 1, 2, or 3 without a prior).

    Examples
    --------
    >>> check({"targets": {"s": {}}})  # no target prior: nothing to refuse
    """
    specs = {n: t["prior"] for n, t in model["targets"].items() if t.get("prior")}
    if not specs:
        return
    version = model.get("schema", {}).get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 3:
        raise ValueError("targets.<name>.prior needs schema version 3 or later")
    p = model.get("prior")
    if not isinstance(p, Mapping):
        raise ValueError("a target has a prior but the top-level 'prior' is missing")
    if p.get("kind") != PRIOR_KIND:
        raise ValueError(f"prior.kind = {p.get('kind')!r}, expected {PRIOR_KIND!r}")
    att = p.get("attenuation")
    if att is not None:
        if version < 4:
            raise ValueError("prior.attenuation needs schema version 4 or later")
        kind = att.get("kind") if isinstance(att, Mapping) else att
        if kind not in ATTENUATION_SIZES:
            known = " or ".join(repr(k) for k in ATTENUATION_SIZES)
            raise ValueError(f"prior.attenuation.kind = {kind!r}, expected {known}")
        if kind == ATTENUATION_FLAT_KIND and version < 6:
            raise ValueError(f"prior.attenuation.kind {kind!r} needs schema version 6 or later")
        a = finite_array(att.get("coefficients"), "prior.attenuation.coefficients", 1)
        if a.size != ATTENUATION_SIZES[kind]:
            raise ValueError(f"prior.attenuation.coefficients has {a.size} entries, expected "
                             f"{ATTENUATION_SIZES[kind]} ({kind})")  # fmt: skip
        if model.get("inputs", [{}, {}])[1].get("transform") != "linear":
            raise ValueError("prior.attenuation needs a linear xi2 input map")
    depth = p.get("depth")
    if depth is not None:
        if version < 7:
            raise ValueError("prior.depth needs schema version 7 or later")
        kappa = depth.get("kappa") if isinstance(depth, Mapping) else None
        if not isinstance(depth, Mapping) or depth.get("kind") != DEPTH_KIND:
            raise ValueError(f"prior.depth.kind must be {DEPTH_KIND!r}")
        if (
            isinstance(kappa, bool)
            or not isinstance(kappa, (int, float))
            or not 0 <= kappa < np.inf
        ):
            raise ValueError(f"prior.depth.kappa = {kappa!r} must be a number >= 0")
    u1 = finite_array(p.get("u1"), "prior.u1", 1)
    u2 = finite_array(p.get("u2"), "prior.u2", 1)
    for nm, u in (("u1", u1), ("u2", u2)):
        if u.size < 1 or np.any(np.diff(u) <= 0):
            raise ValueError(f"prior.{nm} must be a non-empty increasing list of nodes")
    for name, spec in specs.items():
        where = f"targets.{name}.prior"
        if spec.get("offset") not in OFFSETS or spec.get("feature") not in FEATURES:
            raise ValueError(f"{where}: offset {spec.get('offset')!r} / feature "
                             f"{spec.get('feature')!r} unknown")  # fmt: skip
        c = finite_array(spec.get("coefficients"), f"{where}.coefficients", 1)
        if c.size != 2:
            raise ValueError(f"{where}.coefficients has {c.size} entries, expected 2")
        if spec["feature"] == "asinh_wd_guduru" and version < 6:
            raise ValueError(f"{where}: feature 'asinh_wd_guduru' needs schema version 6 or later")
        tab = FEATURES[spec["feature"]]
        raw = p.get("tables", {}).get(tab)
        layered = tab == "s_guduru" and np.ndim(raw) == 3
        if layered and version < 7:
            raise ValueError(f"prior.tables.{tab} with a mu axis needs schema version 7 or later")
        T = finite_array(raw, f"prior.tables.{tab}", 3 if layered else 2)
        want = (u1.size, u2.size)
        if layered:
            u3 = finite_array(p.get("u3"), "prior.u3", 1)
            if u3.size < 1 or np.any(np.diff(u3) <= 0):
                raise ValueError("prior.u3 must be a non-empty increasing list of nodes")
            want = (*want, u3.size)
        if T.shape != want:
            raise ValueError(f"prior.tables.{tab} has shape {T.shape}, expected {want}")
