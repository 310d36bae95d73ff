"""Build the physics prior's tables from Guduru's cycle and fit a GP on the residual of a prior.

Units contract: unit-cube inputs (dimensionless); ``delta_max`` in Guduru units; the tables as
:mod:`study.surrogate.prior` states them (``s_guduru`` dimensionless, ``wd_guduru`` in
3 pi w c_r^2); targets and residuals in each GP's transformed space.

:func:`build_prior` evaluates :func:`solver.reference.analytic_cycle` (about 6 ms a node with the
Struve functions tabulated once, :mod:`solver.reference.struve_table`; 30-40 ms without)
at the nodes of the model's (xi1, xi2) box; :func:`fit_residual_gp` fits one GP to
``y - o - H c`` with the coefficients ``c`` by generalised least squares under the fitted GP's
covariance (ordinary least squares for the first fit, then GLS and a refit at the same
hyperparameters).  With ``H = 0`` (no prior) it is :func:`~study.surrogate.gpr.fit_gpr` itself.
"""

from __future__ import annotations

import math

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import Kernel

from solver.interaction import COHESIVE_ZONE
from study.surrogate.gpr import fit_gpr, refit_fixed
from study.surrogate.inputs import InputSpec
from study.surrogate.parallel import PARALLEL_MIN_NODES, fit_jobs, run_pieces
from study.surrogate.prior import (
    ATTENUATION_FLAT_KIND,
    ATTENUATION_KIND,
    ATTENUATION_SIZES,
    DEPTH_KIND,
    PRIOR_KIND,
    feature,
)

__all__ = [
    "ATTENUATION_START",
    "DEFAULT_NODES",
    "DEPTH_KAPPAS",
    "build_prior",
    "choose_wd_prior",
    "file_block",
    "fit_attenuation",
    "fit_residual_gp",
    "prior_shape",
    "target_prior_specs",
]

#: Table nodes in (xi1, xi2).  Guduru's s has kinks where the pull-off moves to another lobe;
#: on the 5 x 5 x 3 benchmark grid (xi1 in [2, 12]) 33 x 17 nodes left the interpolated s up to
#: 0.06 off the direct one (rms 0.009) and the fitted F_c median error at 2.5%, 65 x 33 at 0.3%.
#: About 2100 analytic cycles: 12.7 s on the shared 2-core machine with the tabulated Struve
#: functions (the exact ones took 12.7x as long on 17 x 33 nodes in the same process).
DEFAULT_NODES = (65, 33)
#: The attenuation's start: ``-ln g = 0.1 k l(mu)`` with ``k l = 0.7455 xi1 mu^-3/2`` (the ripple
#: wavenumber times the interaction range, docs/physics.md), the size the BEM's s shows at
#: k l ~ 0.5-12 (g ~ 0.93 at 0.5 down to ~0.2 at 12 on the benchmark's designs).
ATTENUATION_START = (math.log(0.1 * COHESIVE_ZONE), 1.0, -1.5, 0.0)
#: A column of H counts as absent (coefficient 0) below this RMS.
_H_TINY = 1e-12


def _nodes(spec: InputSpec, n: int, zero: float | None) -> np.ndarray:
    """``n`` nodes over ``[0, u_max]``, with ``zero`` (a unit-cube coordinate) a node if inside."""
    u_max = float(spec.u_max)
    if u_max <= 0 or n < 2:
        return np.zeros(1)
    if zero is None or not (0.0 < zero < u_max):
        return np.linspace(0.0, u_max, n)
    # split the intervals between the two sides in proportion to their lengths
    k = min(max(1, round((n - 1) * zero / u_max)), n - 2)
    return np.concatenate([np.linspace(0.0, zero, k + 1), np.linspace(zero, u_max, n - k)[1:]])


def _node(i, j, a, b, zero2, u2, valid, s_tab, wd_tab, delta_max, ref, depths, d_tab) -> None:
    """One node of the tables: Guduru's s and loop area wherever his cycle computes (``s_tab``,
    ``wd_tab``; 0 where it does not), whether his full-contact solution is valid there, and his
    s at the deeper approaches ``depths`` (``d_tab[i, j]``, the depth shift's layers; one walk of
    the approach, :func:`solver.reference.cycle.pull_off_at_depths`)."""
    from solver.reference import analytic_cycle, guduru_validity
    from solver.reference.cycle import pull_off_at_depths

    fs_ref, wd_ref = ref
    if zero2 is not None and u2[j] == zero2:
        valid[i, j] = True  # the smooth sphere: exactly no ripple effect, JKR's loop
        wd_tab[i, j] = wd_ref
        return
    try:
        ok = a > 0
        if ok:
            cyc = analytic_cycle(a, b, delta_max)
            fs, wd = cyc.pull_off_force, cyc.dissipated_energy
            ok = fs > 0 and math.isfinite(fs) and math.isfinite(wd)
    except (ValueError, ArithmeticError):
        ok = False
    if ok:
        valid[i, j] = guduru_validity(a, b).valid
        s_tab[i, j] = math.log(fs / fs_ref)
        wd_tab[i, j] = max(wd, 0.0)
        if depths.size:
            try:
                f = pull_off_at_depths(a, b, depths)
                good = (f > 0) & np.isfinite(f)
                d_tab[i, j] = np.where(good, np.log(np.where(good, f, 1.0) / fs_ref), s_tab[i, j])
            except (ValueError, ArithmeticError):
                d_tab[i, j] = s_tab[i, j]


def _rows(xi1, xi2, zero2, u2, delta_max, ref, z_max, depths) -> tuple[np.ndarray, ...]:
    """The tables' rows at ``xi1`` (a piece of :func:`build_prior`'s work): ``(s, wd, valid,
    s at depths)``."""
    from solver.reference.struve_table import tabulated_struve

    s_tab = np.zeros((len(xi1), len(xi2)))
    wd_tab = np.zeros((len(xi1), len(xi2)))
    d_tab = np.zeros((len(xi1), len(xi2), *depths.shape))
    valid = np.zeros((len(xi1), len(xi2)), dtype=bool)
    # the Struve functions from one table (~1e-11, a ninth of the cost), one per process
    with tabulated_struve(z_max):
        for i, a in enumerate(xi1):
            for j, b in enumerate(xi2):
                _node(i, j, float(a), float(b), zero2, u2, valid, s_tab, wd_tab, delta_max, ref,
                      depths, d_tab)  # fmt: skip
    return s_tab, wd_tab, valid, d_tab


def build_prior(
    specs: list[InputSpec],
    delta_max: float,
    nodes: tuple[int, int] = DEFAULT_NODES,
    depth: bool = True,
) -> dict:
    """The ``prior`` block of a model file: Guduru's cycle at the table's nodes.

    Parameters
    ----------
    specs : list of InputSpec
        The model's input maps (xi1, xi2, mu).
    delta_max : float
        Deepest approach of the cycle (Guduru units), the study's.
    nodes : (int, int)
        Nodes in xi1 and xi2.
    depth : bool
        Also tabulate Guduru's s at the deeper approaches of the depth shift (``delta_max +
        kappa / mu`` for each ``kappa > 0`` of :data:`DEPTH_KAPPAS` and :data:`DEPTH_NODES` mu
        nodes, from the same walk of each node's approach), for :func:`prior_shape` to choose
        from.

    Returns
    -------
    dict
        ``kind, delta_max, u1, u2, tables {s_guduru, wd_guduru}, valid, interpolation`` (and
        the all-node and depth tables under :data:`ALL_NODES_KEY`, :data:`DEPTH_KEY`, for
        :func:`prior_shape`).

    Examples
    --------
    Guduru's table on 3 x 3 nodes of a box (the smooth sphere's row is exactly 0):

    >>> from study.surrogate.inputs import InputSpec
    >>> specs = [InputSpec("xi1", "log10", math.log10(2), math.log10(8)), InputSpec("xi2", "linear", -0.2, 0.2), InputSpec("mu", "linear", 1.0, 2.0)]
    >>> prior = build_prior(specs, 1.0, nodes=(3, 3), depth=False)
    >>> np.shape(prior["tables"]["s_guduru"]), [row[1] for row in prior["tables"]["s_guduru"]]
    ((3, 3), [0.0, 0.0, 0.0])
    """
    from solver.reference import analytic_cycle

    s1, s2 = specs[0], specs[1]
    zero2 = float(s2.to_unit(np.array(0.0))) if s2.transform == "linear" else None
    u1 = _nodes(s1, int(nodes[0]), None)
    u2 = _nodes(s2, int(nodes[1]), zero2)
    xi1 = s1.from_unit(u1)
    xi2 = s2.from_unit(u2)
    kappas = np.array([k for k in DEPTH_KAPPAS if k > 0.0]) if depth and len(specs) > 2 else []
    u3 = _nodes(specs[2], DEPTH_NODES, None) if len(kappas) else np.zeros(0)
    mu3 = specs[2].from_unit(u3) if len(kappas) else np.zeros(0)
    # (kappa, mu node) -> depth; capped at the cycle's range (delta_max <= 5)
    depths = np.minimum(delta_max + np.outer(kappas, 1.0 / mu3), DELTA_CAP)  # (0, 0) if none
    smooth = analytic_cycle(1.0, 0.0, delta_max)  # smooth sphere (JKR): F_c 1/2, its loop
    ref = (smooth.pull_off_force, smooth.dissipated_energy)
    # the Struve table's reach: z = xi1 C up to xi1_max times a generous bound of the cycle's
    # largest contact (c_max may grow 1.5x twice)
    d_top = max(delta_max, float(np.max(depths)) if depths.size else 0.0)
    z_max = max(float(np.max(np.abs(xi1))) * 2.25 * (1.5 * math.sqrt(d_top + 1.0) + 4.0), 1.0)
    # rows in pieces, on the machine's cores when the table is large (study.surrogate.parallel):
    # two per process (each piece builds its Struve table, ~0.16 s), one piece in this process
    pooled = u1.size * u2.size >= PARALLEL_MIN_NODES
    n_pieces = min(u1.size, 2 * fit_jobs()) if pooled else 1
    chunks = np.array_split(np.arange(u1.size), n_pieces)
    pieces = [(xi1[c], xi2, zero2, u2, delta_max, ref, z_max, depths) for c in chunks if c.size]
    done = run_pieces(_rows, pieces, pooled=pooled)
    s_tab, wd_tab, valid, d_tab = (np.concatenate([d[k] for d in done], axis=0) for k in range(4))
    out = {
        "kind": PRIOR_KIND,
        "delta_max": float(delta_max),
        "u1": u1.tolist(),
        "u2": u2.tolist(),
        "tables": {
            "s_guduru": np.where(valid, s_tab, 0.0).tolist(),
            "wd_guduru": np.where(valid, wd_tab, 0.0).tolist(),
        },
        "valid": valid.tolist(),
        "interpolation": INTERPOLATION["zero"],
        # Guduru's s and loop area also at the nodes where his solution is not valid: prior_shape
        # may keep them (never written to a file: prior_shape removes them)
        ALL_NODES_KEY: {"s_guduru": s_tab.tolist(), "wd_guduru": wd_tab.tolist()},
    }
    if len(kappas):
        # s at (node i, node j, kappa c, mu node l), every node (prior_shape zeroes the invalid)
        out[DEPTH_KEY] = {"kappas": kappas.tolist(), "u3": u3.tolist(), "s": d_tab.tolist()}
    return out


#: ``prior.interpolation`` by what the table holds at the nodes where Guduru's full-contact
#: solution is not valid (``prior.invalid_nodes``): 0 there, or his cycle's s kept.
INTERPOLATION = {
    "zero": "bilinear in (u1, u2), clamped to the end nodes; 0 at invalid nodes",
    "kept": "bilinear in (u1, u2), clamped to the end nodes; Guduru's s at every node",
}
#: ... for an s table with a mu axis (the depth shift, version 7)
INTERPOLATION_DEPTH = {
    "zero": "trilinear in (u1, u2, u3), clamped to the end nodes; 0 at invalid nodes",
    "kept": "trilinear in (u1, u2, u3), clamped to the end nodes; Guduru's s at every node",
}
#: :func:`build_prior`'s table of Guduru's s at every node (before :func:`prior_shape` chooses)
ALL_NODES_KEY = "_s_guduru_all_nodes"
#: ... and its tables of the depth shift's s, per kappa (:data:`DEPTH_KAPPAS`) and mu node
DEPTH_KEY = "_s_guduru_depths"
#: The depth shifts :func:`prior_shape` tries, by least AIC (a shift above 0 counts as one more
#: coefficient): the s table's layer at mu holds Guduru's s at ``delta_max + kappa / mu``
#: (:mod:`study.surrogate.prior`, "The depth shift").  Guduru's approach jumps to the next ring
#: at each fold, the latest a zero-range contact may; a finite-range contact snaps it in while
#: the sphere is still about a range away, and so holds a branch his cycle reaches deeper.  On
#: the jkr box's 258 grid, Sobol (150) and held-out runs at mu >= 4 away from the flattening edge
#: (2026-12-24, ``python benchmarks/bench_prior.py --box jkr --n-runs 150 --depths --kappas 0
#: 0.5 1 1.5 2 3``): the three runs whose s sat 0.07-0.26 below Guduru's at delta_max, (22.78,
#: 0.386, 11.16), (20.31, 0.340, 8.92) and (13.61, 0.352, 5.84), come to 0.02-0.04 of his s at
#: kappa = 1 (a gap of kappa / DELTA_PER_D = 3.7 eps), and no run moves away; kappa = 0 keeps the
#: cycle's own depth; 0.5 to 2 score alike, 3 worse (rms 0.025, 0.025, 0.024, 0.024, 0.027
#: against 0.031 at 0).  This replaces the branch mix (a fixed fraction of the way to the
#: outermost branch), which one number for the whole box could not fit.  The layers cost the
#: table little: a branch's pull-off is traced once for all its depths
#: (:func:`solver.reference.cycle.pull_off_at_depths`); the jkr box's 65 x 33 table took 4.5 s
#: with them and 4.6 s without (same minute, 2 cores).
DEPTH_KAPPAS: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0)
#: mu nodes of the depth shift's layers (linear in the model's unit mu; a branch's step in s is
#: then spread over one node spacing: 1/8 of the box in u3)
DEPTH_NODES = 9
#: Deepest approach tabulated (the analytic cycle's range)
DELTA_CAP = 5.0


def fit_attenuation(
    prior: dict,
    inputs: list[dict],
    U: np.ndarray,
    s: np.ndarray,
    kinds: tuple[str, ...] = (ATTENUATION_KIND,),
    start: list[float] | None = None,
) -> dict:
    """``prior.attenuation``: the amplitude factor ``g(xi1, mu)`` that best maps Guduru's table
    onto the solver's ``s`` (least squares of ``s - s_G(xi1, g xi2)``).

    The finite interaction range smooths the ripple: the BEM's ``s`` at ``(xi1, xi2, mu)`` is
    close to Guduru's zero-range ``s`` at a smaller amplitude ``g xi2`` with ``g`` nearly
    independent of ``xi2`` (on the benchmark's grid, within about 0.02-0.08 over xi2 in [-0.3,
    0.3] at each (xi1, mu), including where Guduru's s is not monotonic in xi2) and falling with
    ``xi1`` and ``1 / mu``.  ``g = exp(-exp(a . [1, ln xi1, ln mu, ln xi1 ln mu]))`` keeps it in
    (0, 1).  Points with ``xi2 = 0`` carry no information and are skipped.

    Parameters
    ----------
    prior : dict
        The prior block of :func:`build_prior` (its table), without ``attenuation``.
    inputs : list of dict
        The model's input maps (``InputSpec.to_json``).
    U, s : arrays
        Training inputs in the unit cube and their ``s = ln(F_c / F_c,smooth)``.
    kinds : tuple of str
        The forms to try (:data:`~study.surrogate.prior.ATTENUATION_SIZES`); with more than one,
        the one of least AIC, ``n ln(RSS / n) + 2 k`` (``k`` coefficients), is kept: the
        flattening factor only where the data ask for it.  The result's ``aic`` and ``rss``
        say what it cost.
    start : list of float, optional
        Coefficients to start the (single) kind from, one least squares: a k-fold CV's refit of
        the full fit's attenuation.
    """
    U = np.asarray(U, dtype=float)
    s = np.asarray(s, dtype=float)
    use = np.abs(U[:, 1] - float(-inputs[1]["lo"]) / float(inputs[1]["scale"])) > 1e-12
    Uu, su = U[use], s[use]
    if len(su) < 4:
        return {"kind": ATTENUATION_KIND, "coefficients": [-50.0, 0.0, 0.0, 0.0]}  # g = 1
    fits: list[dict] = []
    for kind in kinds:  # (the four-coefficient fit first: the flattening starts from it)
        four = next((f["coefficients"] for f in fits if f["kind"] == ATTENUATION_KIND), None)
        fits.append(_fit_kind(prior, inputs, Uu, su, kind, start=start, four=four))
    return min(fits, key=lambda f: f["aic"])


#: The flattening factor's starts: its edge ``q_c`` (in ``mu / (xi1 |xi2|)``) and steepness ``p``
#: (``a4 = p ln q_c``, ``a5 = p``); the jkr box's designs put the edge at q ~ 0.4 (sigma_0 / p* ~ 1).
#: The flattening factor's least steepness ``a5``: a factor that falls as q does, at least like
#: ``exp(-q_c / q)`` (a contact that forms more easily at lower mu is not what the factor is for:
#: unbounded, the seed corner's Sobol design took a5 = -0.31, a fudge of the amplitude).
FLATTENING_MIN_STEEPNESS = 1.0
FLATTENING_STARTS = tuple((4.0 * math.log(q), 4.0) for q in (0.25, 0.4, 0.7))


def _fit_kind(
    prior: dict,
    inputs: list[dict],
    Uu: np.ndarray,
    su: np.ndarray,
    kind: str,
    start: list[float] | None = None,
    four: list[float] | None = None,
) -> dict:
    """One attenuation form fitted by least squares (from each of its starts, the best kept):
    ``start`` alone where given; else the flattening form from each of
    :data:`FLATTENING_STARTS` after ``four`` (the four-coefficient fit's coefficients, so that the
    two extra coefficients are the only new ones), the four-coefficient form from
    :data:`ATTENUATION_START`."""
    from scipy.optimize import least_squares

    def resid(a):
        p = {**prior, "attenuation": {"kind": kind, "coefficients": a}}
        return feature(p, "s_guduru", Uu, inputs) - su

    starts = [np.array(ATTENUATION_START)]
    lo = np.full(4, -np.inf)
    if kind == ATTENUATION_FLAT_KIND:
        head = list(four) if four is not None else list(ATTENUATION_START)
        starts = [np.array([*head, a4, a5]) for a4, a5 in FLATTENING_STARTS]
        lo = np.array([*lo, -np.inf, FLATTENING_MIN_STEEPNESS])
    if start is not None:
        starts = [np.clip(np.array(start, dtype=float), lo, np.inf)]
    best = min(
        (least_squares(resid, a0, method="trf", diff_step=1e-4, bounds=(lo, np.inf))
         for a0 in starts),
        key=lambda r: r.cost,
    )  # fmt: skip
    n, rss = len(su), max(2.0 * float(best.cost), 1e-300)
    return {
        "kind": kind,
        "coefficients": [float(v) for v in best.x],
        "rss": rss,
        "aic": n * math.log(rss / n) + 2 * len(best.x),
    }


def file_block(table: dict) -> dict:
    """The prior block without :func:`build_prior`'s private all-node and depth tables (what a
    file may hold).

    Examples
    --------
    >>> file_block({"kind": "guduru-cycle", ALL_NODES_KEY: {}, DEPTH_KEY: {}})
    {'kind': 'guduru-cycle'}
    """
    return {k: v for k, v in table.items() if k not in (ALL_NODES_KEY, DEPTH_KEY)}


def prior_shape(
    table: dict,
    inputs: list[dict],
    U: np.ndarray,
    s: np.ndarray,
    like: dict | None = None,
    kappas: tuple[float, ...] | None = None,
) -> dict:
    """The prior block a model keeps: Guduru's s at every node, at the depth shift (``kappas``,
    default :data:`DEPTH_KAPPAS`, where the table has them), and the attenuation
    (:func:`fit_attenuation`), all chosen by least AIC on the solver's ``s`` at ``U`` (a shift
    above 0 counts as one more coefficient; every form and start at every shift).

    Guduru's s is kept also at the nodes where his full-contact solution is not valid
    (``invalid_nodes: "kept"``; a box without such nodes, the seed's corner, writes ``"zero"``,
    the two tables being one there).  Conditions (12)/(13) are zero-range criteria of the
    (xi1, xi2) plane, while whether the troughs close depends on mu: at finite mu the BEM closes
    contacts they call partial (s = 1.28 at (28.5, 0.4, mu = 10), Guduru 1.30, (13) failed), and
    the flattening factor says, with mu, where it does not.  The table zeroed there, which the
    AIC chose while it was offered (margin 2), put a mu-independent 0 where the BEM's s is 1.35
    at mu = 11 and -0.11 at mu = 2.2 in the same cell: held-out F_c errors of 75% at (22.8,
    0.386, 11.2) on the jkr box's Sobol design, 69% with 150 Sobol runs, so it is no longer
    offered.  The four-coefficient attenuation stays unless the flattening form lowers the AIC.
    The chosen block carries ``invalid_nodes``, ``depth`` (its ``kappa``; with ``kappa > 0`` the
    s table has a mu axis on ``u3``), the attenuation's ``aic``/``rss`` beside its coefficients,
    and never the private tables.

    ``like``: a block this function returned (the full fit's): its depth shift and attenuation
    kind are kept and only its coefficients refitted, from its own (one least squares): how each
    fold of the k-fold CV refits the prior to its training part (the choices made once, on all
    runs, as the GPs' kernels are).
    """
    valid = np.asarray(table["valid"], dtype=bool)
    name = "kept" if ALL_NODES_KEY in table and np.any(~valid) else "zero"
    block = file_block(table)
    if name == "kept":
        block["tables"] = dict(table[ALL_NODES_KEY])
    deep = table.get(DEPTH_KEY)
    offered = [0.0, *(deep["kappas"] if deep else [])]
    kappas = tuple(offered if kappas is None else kappas)
    if not all(k in offered for k in kappas):
        raise ValueError(f"kappas = {kappas} not all in the table's {offered}")

    def shifted(kappa: float) -> dict:
        if not kappa:
            return {**block, "depth": {"kind": DEPTH_KIND, "kappa": 0.0}}
        layers = np.asarray(deep["s"])[:, :, deep["kappas"].index(kappa), :]
        if name == "zero":
            layers = np.where(valid[:, :, None], layers, 0.0)
        return {
            **block,
            "u3": list(deep["u3"]),
            "tables": {**block["tables"], "s_guduru": layers.tolist()},
            "depth": {"kind": DEPTH_KIND, "kappa": float(kappa)},
        }

    if like is not None:
        kappa, att0 = float(like.get("depth", {}).get("kappa", 0.0)), like["attenuation"]
        att = fit_attenuation(shifted(kappa), inputs, U, s, kinds=(att0["kind"],),
                              start=att0["coefficients"])  # fmt: skip
    else:
        # every form and start at every shift (~1 s each on 150 runs).  A cheaper search, the
        # first shift's form refitted from its coefficients at the others, found lower AICs in
        # other local optima of the flattening edge and did worse on held-out scenes (jkr box,
        # refine 150: F_c worst 17% against 10%)
        fits = [(fit_attenuation(shifted(k), inputs, U, s, kinds=tuple(ATTENUATION_SIZES)), k)
                for k in kappas]  # fmt: skip
        # (a fit of fewer than 4 runs has no AIC: g = 1, the same for every shift)
        att, kappa = min(fits, key=lambda f: f[0].get("aic", math.inf) + (2.0 if f[1] else 0.0))
    interp = (INTERPOLATION_DEPTH if kappa else INTERPOLATION)[name]
    return {**shifted(kappa), "invalid_nodes": name, "interpolation": interp, "attenuation": att}


def target_prior_specs(wd: bool = False) -> dict[str, dict]:
    """Per target with a prior: its offset and feature (the fit adds the coefficients).

    ``wd``: the W_d GP's prior too, Guduru's loop area at the attenuated amplitude
    (``asinh_wd_guduru``, version 6).  The fit asks for it and keeps it only where its own
    k-fold W_d error says it helps (:func:`choose_wd_prior`): on the jkr box's designs the held-out
    W_d median error fell from 9.3-10.3% to about 4% with it, in the seed's corner (mu 0.8-2,
    where the BEM's W_d is 0.001-0.04 against Guduru's 0.2 for the smooth sphere) it rose from
    4.2-7.6% to 6.0-9.7% (benchmarks/bench_prior.py).

    Examples
    --------
    >>> sorted(target_prior_specs()), sorted(target_prior_specs(wd=True))
    (['log_pull_off_force', 's'], ['asinh_dissipated_energy', 'log_pull_off_force', 's'])
    """
    out = {
        "log_pull_off_force": {"offset": "log_pull_off_smooth", "feature": "s_guduru"},
        "s": {"offset": "none", "feature": "s_guduru"},
    }
    if wd:
        out["asinh_dissipated_energy"] = {"offset": "none", "feature": "asinh_wd_guduru"}
    return out


#: The W_d prior is kept where it lowers the k-fold median W_d error by at least this fraction
#: (a tenth: the CV's own scatter between designs of equal size is a few per cent of the
#: median; a prior that does not clearly help is not worth its table in the file) ...
WD_PRIOR_GAIN = 0.1
#: ... and where Guduru's loop area alone (its two coefficients by least squares) explains at
#: least this share of the W_d target's variance: a prior that tracks the BEM's loop.  Measured
#: (benchmarks/bench_prior.py's designs): the jkr box 0.84 (grid) and 0.90 (Sobol), the seed's
#: corner 0.66 and 0.47, where the grid's folds still read a 36% gain (12.6% against 19.5%)
#: that its held-out scenes did not show (W_d median 9.6% with the prior, 7.6% without).
WD_PRIOR_R2 = 0.75


def choose_wd_prior(
    U: np.ndarray,
    wd: np.ndarray,
    y: np.ndarray,
    basis_wd: tuple[np.ndarray, np.ndarray],
    transform: dict,
    *,
    folds: int,
    kernel: Kernel | None,
    n_restarts: int,
    seed: int,
    means_out: dict | None = None,
) -> dict:
    """Does Guduru's loop area help the W_d GP?  It must track the data (``R^2`` of the prior
    alone at least :data:`WD_PRIOR_R2`) and lower the error on the same k folds fitted with and
    without it (by :data:`WD_PRIOR_GAIN`).

    ``y`` is the W_d GP's target (``asinh(W_d / scale)``), ``basis_wd`` its prior's ``(o, H)`` at
    every run (the attenuation fitted to all runs: a choice, not a score; the model's reported
    CV refits it per fold).  Scored by the W_d median error relative to ``max(W_d, WD_FLOOR)``,
    the goal's measure.  Returns ``{"use": bool, "median_error_with": .., "median_error_without":
    .., "r2_prior_alone": .., "rule": str}`` (the errors None where the share alone refuses: the
    folds are then not run).  ``means_out``: filled with the folds' held-out means, ``{True:
    with the prior, False: without}``, where they ran (the noise's choice reuses them,
    :func:`study.surrogate.wd_noise.choose_wd_noise`).
    """
    from study.surrogate import transforms as tt
    from study.surrogate.validation import WD_FLOOR, kfold_means

    o, H = basis_wd
    c = np.linalg.lstsq(H, y - o, rcond=None)[0]
    r2 = 1.0 - float(np.mean((y - o - H @ c) ** 2) / max(np.var(y), 1e-300))
    rule = (
        f"kept where Guduru's loop area alone explains at least {WD_PRIOR_R2:g} of the W_d "
        f"target's variance and its {folds}-fold W_d median error is at least "
        f"{WD_PRIOR_GAIN:.0%} below the GP's without it"
    )
    if r2 < WD_PRIOR_R2:  # the folds could not change the answer: not run (the demo: 39 s)
        return {"use": False, "median_error_with": None, "median_error_without": None,
                "r2_prior_alone": r2, "rule": rule}  # fmt: skip
    with_prior, without = kfold_means(
        U, y, [(kernel, basis_wd), (kernel, None)], folds=folds, n_restarts=n_restarts, seed=seed
    )
    pred = {True: with_prior, False: without}
    if means_out is not None:
        means_out.update(pred)
    err = {
        use: float(np.median(np.abs(np.maximum(tt.inverse(transform, p), 0.0) - wd)
                             / np.maximum(wd, WD_FLOOR)))
        for use, p in pred.items()
    }  # fmt: skip
    return {
        "use": r2 >= WD_PRIOR_R2 and err[True] <= (1.0 - WD_PRIOR_GAIN) * err[False],
        "median_error_with": err[True],
        "median_error_without": err[False],
        "r2_prior_alone": r2,
        "rule": rule,
    }


def _lstsq_cols(A: np.ndarray, r: np.ndarray, W: np.ndarray | None) -> np.ndarray:
    """Least squares ``A c ~ r`` (weighted by the inverse covariance ``W`` when given)."""
    if W is None:
        return np.linalg.lstsq(A, r, rcond=None)[0]
    AtW = A.T @ W
    return np.linalg.lstsq(AtW @ A, AtW @ r, rcond=None)[0]


def fit_residual_gp(
    U: np.ndarray,
    y: np.ndarray,
    o: np.ndarray,
    H: np.ndarray,
    *,
    n_restarts: int,
    seed: int,
    kernel: Kernel | None,
    normalize: bool | str,
) -> tuple[GaussianProcessRegressor, list[str], np.ndarray]:
    """One GP on ``y - o - H c``; returns the GP, its warning signs and ``c`` (``H.shape[1]``).

    The coefficients are an ordinary least-squares fit first (with an intercept when the GP
    centres its targets, ``normalize=True``, since the centring then takes the constant), then
    generalised least squares under the fitted GP's covariance ``K + nugget I`` and a refit at
    the same hyperparameters.  Columns of ``H`` that vanish get coefficient 0.

    Examples
    --------
    Data that are exactly ``2 H``: the coefficient is 2 and the residual GP has nothing left:

    >>> U = np.linspace(0.0, 1.0, 6)[:, None]
    >>> gp, signs, c = fit_residual_gp(U, 2 * U[:, 0], np.zeros(6), U, n_restarts=0, seed=0, kernel=None, normalize="scale")
    >>> np.round(c, 6).tolist()
    [2.0]
    """
    r = np.asarray(y, dtype=float) - np.asarray(o, dtype=float)
    H = np.asarray(H, dtype=float).reshape(len(r), -1)
    c = np.zeros(H.shape[1])
    act = np.sqrt(np.mean(H**2, axis=0)) > _H_TINY
    if not act.any():
        gp, signs = fit_gpr(
            U, r, n_restarts=n_restarts, seed=seed, kernel=kernel, normalize=normalize
        )
        return gp, signs, c
    A = H[:, act]
    if normalize is True:
        A = np.column_stack([np.ones(len(r)), A])
    c_act = _lstsq_cols(A, r, None)
    c[act] = c_act[-act.sum() :]
    gp, signs = fit_gpr(
        U, r - H @ c, n_restarts=n_restarts, seed=seed, kernel=kernel, normalize=normalize
    )
    K = gp.kernel_(U) + gp.alpha * np.eye(len(U))
    W = np.linalg.inv(K)
    c_act = _lstsq_cols(A, r, W)
    c[:] = 0.0
    c[act] = c_act[-act.sum() :]
    return refit_fixed(gp, U, r - H @ c), signs, c
