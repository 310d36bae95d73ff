"""The smooth-sphere reference between the nodes of its table: one rule, numpy only.

Units contract
--------------
``mu`` (Tabor parameter) is dimensionless; the pull-off force ``F_c,smooth`` is in units of
3 pi R w (positive: DMT 2/3 as mu -> 0, JKR 1/2 as mu -> infinity); the dissipated energy
``W_d,smooth`` is in units of 3 pi w c_r^2 (>= 0, exactly 0 where the smooth cycle has no jumps,
i.e. at small mu).

The rule
--------
The store's derived columns (``pull_off_smooth``, ``dissipated_energy_smooth``, the strengthening
ratio), the surrogate's fit (the regime variable ``s = ln(F_c / F_c,smooth)``) and the surrogate's
pure-numpy evaluator all take ``F_c,smooth(mu)`` and ``W_d,smooth(mu)`` from the table of
smooth-sphere runs by this rule, so that training and prediction use the same reference between
the nodes (before, the store used a cubic spline in ln mu and the surrogate linear interpolation).
Written so that another language can follow it step by step:

1. The table: the entries with a finite ``mu > 0`` and a finite value (``F > 0`` for the pull-off
   force), sorted by ``mu``.  A ``mu`` given more than once keeps the mean of its values (of
   ``ln F`` for the force); a ``mu`` given once, or always with the same value, keeps that value.
2. At a node (``|mu - mu_i| <= 1e-12 mu_i``) the node's value itself.
3. Between two nodes ``mu_i < mu < mu_{i+1}``, with ``t = (ln mu - ln mu_i) / (ln mu_{i+1} -
   ln mu_i)``:
   ``ln F = (1 - t) ln F_i + t ln F_{i+1}`` for the pull-off force, and
   ``W = (1 - t) W_i + t W_{i+1}`` for the dissipated energy.
4. Outside ``[mu_0, mu_n]``: the end node's value (``outside="clamp"``), or NaN
   (``outside="nan"``).  An empty table gives NaN everywhere.

Why this rule
-------------
* Piecewise linear: a few lines in any language with the same answer to rounding, where a cubic
  spline depends on its end conditions (scipy's default "not-a-knot" is not what other libraries
  default to) and on a tridiagonal solve.  It never overshoots: between two nodes the value stays
  between theirs, so a monotone table gives a monotone reference and W_d stays >= 0, where a
  spline through the onset of hysteresis (W_d leaving 0 with a kink) can dip below 0.  The price
  is accuracy between coarse nodes: the error is second order in the node spacing (about
  ``h^2 / 8`` times the curvature of ``ln F`` in ``ln mu``); tables of exact references (one per
  grid mu) have no points between the nodes at all.
* In ``ln mu``: the tables are log spaced, and F_c,smooth varies by similar amounts per decade.
* ``ln F`` for the force: F_c,smooth is positive and the regime variable is a difference of logs;
  interpolating ``ln F`` keeps it positive.  This is also the rule the surrogate's model files
  have always named (``smooth_table.interpolation``), so old model files keep their meaning.
* ``W_d`` itself, not its log: W_d,smooth is exactly 0 at small mu (no hysteresis), where a log is
  minus infinity; linear values keep the zeros, stay >= 0 and are continuous.
* Outside the table: the store writes NaN (a derived column must not claim a reference that was
  never run), the surrogate clamps (a query out there is already flagged ``extrapolated``, and
  F_c,smooth tends to constants at both ends, so the end value is a bounded guess where a
  continued slope is not).  The choice is the caller's; between and at the nodes there is one
  rule.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

__all__ = [
    "NODE_RTOL",
    "PULL_OFF_RULE",
    "WD_RULE",
    "clean_table",
    "dissipated_energy",
    "interpolate",
    "pull_off_force",
]

#: A query this close to a node (relative) gets the node's value itself: a grid's own mu values
#: come back bit for bit rather than through ln/exp (and a mu written and read back as text still
#: hits its node).
NODE_RTOL = 1e-12
#: The rule as model files name it (``smooth_table.interpolation``; unchanged since version 1).
PULL_OFF_RULE = "linear in (ln mu, ln F), clamped at the ends"
WD_RULE = "linear in (ln mu, W_d), clamped at the ends"

Outside = Literal["clamp", "nan"]


def clean_table(mu, values, *, log: bool) -> tuple[np.ndarray, np.ndarray]:
    """Step 1 of the rule: the usable entries, sorted by ``mu``, one per ``mu``.

    Parameters
    ----------
    mu, values : array_like
        The table's ``mu`` (dimensionless) and values (F_c in 3 pi R w, or W_d in 3 pi w c_r^2);
        NaN marks an entry that is not usable (e.g. a failed run).
    log : bool
        True for the pull-off force (entries need ``F > 0``; duplicates averaged in ``ln F``).

    Returns
    -------
    (mu, values) : tuple of 1-d float arrays, ``mu`` strictly increasing.

    Examples
    --------
    A repeated mu is averaged in ln F (the geometric mean), a NaN entry dropped:

    >>> clean_table([2.0, 1.0, 2.0, 3.0], [0.4, 0.5, 0.9, np.nan], log=True)
    (array([1., 2.]), array([0.5, 0.6]))
    """
    mu = np.asarray(mu, dtype=float).ravel()
    v = np.asarray(values, dtype=float).ravel()
    if mu.shape != v.shape:
        raise ValueError(f"table mu ({mu.size}) and values ({v.size}) differ in length")
    ok = np.isfinite(mu) & np.isfinite(v) & (mu > 0)
    if log:
        ok &= v > 0
    mu, v = mu[ok], v[ok]
    umu, inv, cnt = np.unique(mu, return_inverse=True, return_counts=True)
    g = np.log(v) if log else v
    mean = np.bincount(inv, g, minlength=umu.size) / np.maximum(cnt, 1)
    out = np.exp(mean) if log else mean
    # A mu given once (or always with the same value) keeps its value bit for bit.
    lo = np.full(umu.size, np.inf)
    hi = np.full(umu.size, -np.inf)
    np.minimum.at(lo, inv, v)
    np.maximum.at(hi, inv, v)
    same = lo == hi
    out[same] = lo[same]
    return umu, out


def interpolate(table_mu, values, mu, *, log: bool, outside: Outside = "clamp") -> np.ndarray:
    """The rule (module docstring) at ``mu``.

    Parameters
    ----------
    table_mu, values : array_like
        The table (any order; NaN entries are skipped, see :func:`clean_table`).
    mu : float or array_like
        Where to evaluate (dimensionless, > 0).
    log : bool
        True: linear in ``(ln mu, ln value)`` (the pull-off force); False: linear in
        ``(ln mu, value)`` (the dissipated energy).
    outside : {"clamp", "nan"}
        Beyond the table's first and last node: the end value, or NaN.

    Returns
    -------
    ndarray of float with the shape of ``mu``.

    Examples
    --------
    Halfway in ln mu between two nodes, linear in ln F gives their geometric mean, sqrt(0.5 0.8):

    >>> round(float(interpolate([1.0, 4.0], [0.5, 0.8], 2.0, log=True)), 6)
    0.632456
    >>> interpolate([1.0, 4.0], [0.5, 0.8], [0.5, 8.0], log=True, outside="nan")
    array([nan, nan])
    """
    if outside not in ("clamp", "nan"):
        raise ValueError(f"outside = {outside!r}; allowed: 'clamp', 'nan'")
    tm, tv = clean_table(table_mu, values, log=log)
    mu = np.asarray(mu, dtype=float)
    out = np.full(mu.shape, np.nan)
    if tm.size == 0:
        return out
    x = mu.ravel()
    flat = out.reshape(-1)  # a view: out is contiguous
    with np.errstate(divide="ignore", invalid="ignore"):
        lx = np.log(x)  # mu <= 0 or NaN: -inf / NaN, handled below
    y = np.interp(lx, np.log(tm), np.log(tv) if log else tv)  # np.interp clamps at the ends
    flat[:] = np.exp(y) if log else y
    # Nodes: the entry itself (candidates: the node at or above x and the one below).
    j = np.searchsorted(tm, x).clip(0, tm.size - 1)
    node = np.zeros(x.shape, bool)
    for cand in (j, (j - 1).clip(0)):
        hit = np.abs(x - tm[cand]) <= NODE_RTOL * tm[cand]
        flat[hit] = tv[cand[hit]]
        node |= hit
    if outside == "nan":
        flat[~node & ~((x >= tm[0]) & (x <= tm[-1]))] = np.nan
    return out


def pull_off_force(table_mu, table_force, mu, *, outside: Outside = "clamp") -> np.ndarray:
    """``F_c,smooth(mu)`` in 3 pi R w: linear in ``(ln mu, ln F)`` (see the module docstring).

    Examples
    --------
    >>> pull_off_force([1.0, 4.0], [0.5, 0.8], [1.0, 9.0])  # a node, and clamped past the end
    array([0.5, 0.8])
    """
    return interpolate(table_mu, table_force, mu, log=True, outside=outside)


def dissipated_energy(table_mu, table_wd, mu, *, outside: Outside = "clamp") -> np.ndarray:
    """``W_d,smooth(mu)`` in 3 pi w c_r^2: linear in ``(ln mu, W_d)`` (see the module docstring).

    Examples
    --------
    Linear in W_d: halfway in ln mu is the mean of the two nodes.

    >>> round(float(dissipated_energy([1.0, 4.0], [0.02, 0.04], 2.0)), 12)
    0.03
    """
    return interpolate(table_mu, table_wd, mu, log=False, outside=outside)
