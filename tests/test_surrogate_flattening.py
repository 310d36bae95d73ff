"""The prior's flattening factor and table choice (format version 6): where a strong ripple's
contact does not form at low mu, Guduru's s is read at a vanishing amplitude.

Small tables (a few dozen analytic cycles) keep these tests to seconds; what the factor does on
the real solver (the jkr box's designs) is benchmarks/bench_prior.py's job (docs/surrogate.md).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from study.surrogate import eval as ev
from study.surrogate.inputs import InputSpec
from study.surrogate.prior import (
    ATTENUATION_FLAT_KIND,
    ATTENUATION_KIND,
    attenuation,
    check,
    feature,
    flattening,
)
from study.surrogate.prior_fit import (
    ALL_NODES_KEY,
    DEPTH_KAPPAS,
    DEPTH_KEY,
    build_prior,
    file_block,
    fit_attenuation,
    prior_shape,
)

#: A JKR-side box with nodes where (12) and (13) both fail (xi1 xi2^2 > 3.08 at its corner).
SPECS = [
    InputSpec("xi1", "log10", np.log10(3.0), np.log10(28.5)),
    InputSpec("xi2", "linear", 0.0, 0.4),
    InputSpec("mu", "log10", np.log10(2.0), np.log10(20.0)),
]
INPUTS = [s.to_json() for s in SPECS]


@pytest.fixture(scope="module")
def table():
    return build_prior(SPECS, 1.0, (9, 5))


def _raw(u):
    return [np.array([s.from_unit(u[:, j])]).ravel() for j, s in enumerate(SPECS)]


def test_flattening_factor_is_the_formula_of_the_format_page(table):
    """``g = exp(-exp(a . [1, ln xi1, ln mu, ln xi1 ln mu])) exp(-exp(a4 + a5 ln(xi1 |xi2| /
    mu)))`` written out by hand (rtol 1e-13: the same arithmetic in another order); the factor
    is 1 on the smooth-sphere plane, and it falls from ~1 to ~0 across its edge q_c."""
    rng = np.random.default_rng(3)
    u = rng.uniform(0, 1, (50, 3))
    xi1, xi2, mu = _raw(u)
    a = [-2.0, 0.5, -1.0, 0.1, 8.0 * np.log(0.4), 8.0]
    blk = {**table, "attenuation": {"kind": ATTENUATION_FLAT_KIND, "coefficients": a}}
    g4 = np.exp(-np.exp(a[0] + a[1] * np.log(xi1) + a[2] * np.log(mu)
                        + a[3] * np.log(xi1) * np.log(mu)))  # fmt: skip
    gf = np.exp(-np.exp(a[4] + a[5] * np.log(xi1 * np.abs(xi2) / mu)))
    np.testing.assert_allclose(attenuation(blk, INPUTS, u), g4 * gf, rtol=1e-13)
    u0 = u.copy()
    u0[:, 1] = 0.0  # xi2 = 0
    assert np.all(flattening(a[4], a[5], INPUTS, u0) == 1.0)
    # q = mu / (xi1 xi2) at twice and half the edge: exp(-2^-8) and exp(-2^8)
    q_c = 0.4
    for q, want in ((2 * q_c, np.exp(-(2.0**-8))), (q_c / 2, np.exp(-(2.0**8)))):
        x1, x2 = 10.0, 0.2
        uq = np.array([[SPECS[0].to_unit(np.array(x1)), SPECS[1].to_unit(np.array(x2)),
                        SPECS[2].to_unit(np.array(q * x1 * x2))]])  # fmt: skip
        np.testing.assert_allclose(flattening(a[4], a[5], INPUTS, uq), [want], rtol=1e-12)


def test_aic_keeps_the_four_coefficients_where_nothing_is_flattened(table):
    """Data made from the version-4 attenuation alone (no contact lost): the six-coefficient
    form cannot lower the AIC by its two extra coefficients' penalty, so the fit keeps four
    (model no more than the data need); the guard: asked for the flattening form alone, the
    fit returns it, so it is the AIC that chose."""
    rng = np.random.default_rng(6)
    u = rng.uniform(0, 1, (60, 3))
    a4 = [-2.2, 0.9, -1.0, -0.2]
    s = feature({**table, "attenuation": {"kind": ATTENUATION_KIND, "coefficients": a4}},
                "s_guduru", u, INPUTS) + rng.normal(0.0, 0.01, 60)  # fmt: skip
    both = fit_attenuation(table, INPUTS, u, s, kinds=(ATTENUATION_KIND, ATTENUATION_FLAT_KIND))
    assert both["kind"] == ATTENUATION_KIND
    only = fit_attenuation(table, INPUTS, u, s, kinds=(ATTENUATION_FLAT_KIND,))
    assert only["kind"] == ATTENUATION_FLAT_KIND and only["aic"] > both["aic"]


def test_aic_takes_the_flattening_where_contact_is_lost_and_finds_its_edge(table):
    """Data made with a sharp flattening edge at q_c = 0.4 (1% noise): the AIC takes the six-
    coefficient form, its residual is the noise (rms within 1.5x of 0.01), and the fitted edge
    exp(a4 / a5) lies within 15% of 0.4 (the data scatter about it on 80 random scenes)."""
    rng = np.random.default_rng(7)
    u = rng.uniform(0, 1, (80, 3))
    a = [-2.2, 0.9, -1.0, -0.2, 8.0 * np.log(0.4), 8.0]
    s = feature({**table, "attenuation": {"kind": ATTENUATION_FLAT_KIND, "coefficients": a}},
                "s_guduru", u, INPUTS) + rng.normal(0.0, 0.01, 80)  # fmt: skip
    fit = fit_attenuation(table, INPUTS, u, s, kinds=(ATTENUATION_KIND, ATTENUATION_FLAT_KIND))
    assert fit["kind"] == ATTENUATION_FLAT_KIND
    assert np.sqrt(fit["rss"] / 80) < 0.015
    c = fit["coefficients"]
    assert abs(np.exp(c[4] / c[5]) / 0.4 - 1.0) < 0.15


def test_table_keeps_guduru_at_invalid_nodes(table):
    """build_prior's all-node table differs from the zeroed one only at invalid nodes; the chosen
    block keeps Guduru's s there even where the data are 0 there (a table zeroed by the
    zero-range criteria is mu-independent, the flattening factor is not: prior_shape's
    docstring has the held-out 69-75% errors the zeroed table made), and it never carries the
    all-node tables (not part of the format)."""
    valid = np.asarray(table["valid"])
    kept = np.asarray(table[ALL_NODES_KEY]["s_guduru"])
    zero = np.asarray(table["tables"]["s_guduru"])
    assert (~valid).any()
    np.testing.assert_array_equal(kept[valid], zero[valid])
    assert np.all(zero[~valid] == 0.0) and np.any(kept[~valid] != 0.0)
    rng = np.random.default_rng(8)
    u = rng.uniform(0, 1, (60, 3))
    u[:30, 0], u[:30, 1] = rng.uniform(0.8, 1.0, 30), rng.uniform(0.75, 1.0, 30)  # the corner
    blk = {**file_block(table), "tables": {"s_guduru": zero.tolist()}}
    s = feature(blk, "s_guduru", u, INPUTS)  # g = 1: the zeroed table itself
    got = prior_shape(table, INPUTS, u, s)
    assert got["invalid_nodes"] == "kept"
    assert np.any(np.asarray(got["tables"]["s_guduru"])[~valid] != 0.0)
    assert ALL_NODES_KEY not in got and DEPTH_KEY not in got


def test_depth_shift_layers_are_guduru_at_the_deeper_approach(table):
    """The depth shift's layer at mu node l is Guduru's cycle at delta_max + kappa / mu_l (the
    pull-off from one approach walk against analytic_cycle at that depth: 1e-10, the table's
    Struve functions being tabulated, ~1e-11, and the check's exact); the table steps where the
    held branch changes."""
    from solver.reference import analytic_cycle

    deep = table[DEPTH_KEY]
    assert deep["kappas"] == [k for k in DEPTH_KAPPAS if k > 0]
    S = np.asarray(deep["s"])
    u1, u2, u3 = np.asarray(table["u1"]), np.asarray(table["u2"]), np.asarray(deep["u3"])
    mu = SPECS[2].from_unit(u3)
    ref = analytic_cycle(1.0, 0.0, 1.0).pull_off_force
    nk, nl = S.shape[2:]
    for i, j, c, l in ((8, 4, 1 % nk, 0), (6, 3, 0, nl - 1), (7, 4, nk - 1, nl // 2)):
        xi1, xi2 = float(SPECS[0].from_unit(u1[i])), float(SPECS[1].from_unit(u2[j]))
        kappa = deep["kappas"][c]
        want = np.log(analytic_cycle(xi1, xi2, 1.0 + kappa / mu[l]).pull_off_force / ref)
        assert abs(S[i, j, c, l] - want) < 1e-10, (i, j, c, l)
    # on this box's strong ripples the deeper approach reaches other branches
    assert np.max(np.abs(S[:, :, -1, 0] - np.asarray(table[ALL_NODES_KEY]["s_guduru"]))) > 0.05


def test_depth_shift_is_the_one_the_data_follow(table):
    """Data made from the table at kappa = 1 (1% noise, g = 1): prior_shape's AIC picks kappa
    = 1 of DEPTH_KAPPAS and writes its layers on u3; data from Guduru's table at delta_max pick
    0 (its extra coefficient costs AIC 2) and a two-dimensional table.  A file with the layers
    reads them trilinearly (feature: the layer's own value at a node)."""
    rng = np.random.default_rng(11)
    u = rng.uniform(0, 1, (80, 3))
    u[:40, 0], u[:40, 1] = rng.uniform(0.6, 1.0, 40), rng.uniform(0.6, 1.0, 40)  # many rings
    for kappa in (1.0, 0.0):
        blk = prior_shape(table, INPUTS, u[:1], np.zeros(1), kappas=(kappa,))
        s = feature(blk, "s_guduru", u, INPUTS) + rng.normal(0.0, 0.01, len(u))
        got = prior_shape(table, INPUTS, u, s)
        assert got["depth"]["kappa"] == kappa, kappa
        assert np.ndim(got["tables"]["s_guduru"]) == (3 if kappa else 2)
        assert ("u3" in got) == bool(kappa) and DEPTH_KEY not in got
    blk = prior_shape(table, INPUTS, u[:1], np.zeros(1), kappas=(1.0,))
    T = np.asarray(blk["tables"]["s_guduru"])
    at = np.array([[blk["u1"][8], blk["u2"][4], blk["u3"][5]]])
    no_att = {**blk, "attenuation": None}
    assert feature(no_att, "s_guduru", at, INPUTS)[0] == T[8, 4, 5]


def test_a_version_5_reader_refuses_the_flattening_kind(table):
    """The six-coefficient kind in a version-5 file, a wrong coefficient count and an unknown
    kind: refused with one line naming prior.attenuation (a version-5 reader cannot evaluate it)."""
    a = [-2.0, 0.5, -1.0, 0.1, -7.0, 8.0]
    model = {
        "schema": {"name": ev.SCHEMA_NAME, "version": 6},
        "inputs": INPUTS,
        "targets": {
            "s": {"prior": {"offset": "none", "feature": "s_guduru", "coefficients": [1.0, 0.0]}}
        },
        "prior": file_block(table)
        | {"attenuation": {"kind": ATTENUATION_FLAT_KIND, "coefficients": a}},
    }
    check(model)  # version 6: read
    v5 = json.loads(json.dumps(model))
    v5["schema"]["version"] = 5
    short = json.loads(json.dumps(model))
    short["prior"]["attenuation"]["coefficients"] = a[:4]
    other = json.loads(json.dumps(model))
    other["prior"]["attenuation"]["kind"] = "amplitude-cubic"
    for bad, msg in ((v5, "version 6"), (short, "6 (amplitude"), (other, "expected")):
        with pytest.raises(ValueError, match=r"prior\.attenuation") as e:
            check(bad)
        assert msg in str(e.value)


def test_a_version_6_reader_refuses_the_depth_layers(table):
    """An s table with a mu axis (format 7) is read in a version-7 file and refused, in one line
    naming what is wrong, in a version-6 one, without ``prior.u3``, with a layer count that is
    not u3's, and with a depth block of another kind or a kappa that is not a number >= 0."""
    blk = prior_shape(table, INPUTS, np.zeros((1, 3)), np.zeros(1), kappas=(1.0,))
    model = {
        "schema": {"name": ev.SCHEMA_NAME, "version": 7},
        "inputs": INPUTS,
        "targets": {
            "s": {"prior": {"offset": "none", "feature": "s_guduru", "coefficients": [1.0, 0.0]}}
        },
        "prior": blk,
    }
    check(model)  # version 7: read

    def bad(change):
        m = json.loads(json.dumps(model))
        change(m)
        return m

    cases = (
        (bad(lambda m: m["schema"].update(version=6)), r"version 7"),
        (bad(lambda m: m["prior"].pop("u3")), r"prior\.u3"),
        (bad(lambda m: m["prior"].update(u3=m["prior"]["u3"][:-1])), r"shape"),
        (bad(lambda m: m["prior"]["depth"].update(kind="linear-mu")), r"prior\.depth\.kind"),
        (bad(lambda m: m["prior"]["depth"].update(kappa=-1.0)), r"prior\.depth\.kappa"),
    )
    for m, msg in cases:
        with pytest.raises(ValueError, match=msg):
            check(m)


def test_wd_feature_is_asinh_of_the_loop_area_over_the_scale(table):
    """``asinh_wd_guduru``: the loop-area table read bilinearly at the attenuated amplitude, then
    ``asinh(v / scale)`` with the W_d transform's scale, written out here by hand (rtol 1e-13);
    on the smooth-sphere row the table holds JKR's loop (0.2043 in 3 pi w c_r^2, docs/physics.md)."""
    from solver.reference import analytic_cycle
    from study.surrogate.prior import basis, bilinear

    wd_tab = np.asarray(table["tables"]["wd_guduru"])
    j0 = int(np.argmin(np.abs(np.asarray(table["u2"]))))  # xi2 = 0 is the first node here
    jkr_loop = analytic_cycle(1.0, 0.0, 1.0).dissipated_energy
    np.testing.assert_allclose(wd_tab[:, j0], jkr_loop, rtol=1e-12)
    assert abs(jkr_loop - 0.2043) < 1e-4
    scale = 0.05
    a = [-2.0, 0.5, -1.0, 0.1, 4.0 * np.log(0.4), 4.0]
    blk = file_block(table)
    blk["attenuation"] = {"kind": ATTENUATION_FLAT_KIND, "coefficients": a}
    model = {
        "inputs": INPUTS,
        "prior": blk,
        "targets": {
            "asinh_dissipated_energy": {
                "transform": {"kind": "asinh", "scale": scale},
                "prior": {"offset": "none", "feature": "asinh_wd_guduru"},
            }
        },
    }
    u = np.random.default_rng(9).uniform(0, 1, (30, 3))
    g = attenuation(blk, INPUTS, u)
    xi2 = SPECS[1].from_unit(u[:, 1]) * g
    v = bilinear(blk["u1"], blk["u2"], wd_tab, u[:, 0], SPECS[1].to_unit(xi2))
    o, H = basis(model, "asinh_dissipated_energy", u)
    np.testing.assert_allclose(H[:, 0], np.arcsinh(v / scale), rtol=1e-13)
    np.testing.assert_allclose(H[:, 1], u[:, 2] * np.arcsinh(v / scale), rtol=1e-13)
    assert np.all(o == 0.0)


def test_wd_prior_is_kept_only_where_it_tracks_the_data_and_helps(table, monkeypatch):
    """choose_wd_prior on data that follow Guduru's loop area (plus 1% noise): kept, with a
    k-fold error far below the GP's without it; on data unrelated to it (a smooth function of
    mu alone): refused; on data that hold it but are dominated by another part (the seed
    corner's case: folds that favour the prior, a prior that explains little of the variance):
    refused by the R^2 rule (its folds not run), and kept once that rule is switched off (the
    guard: the folds then favour it)."""
    import study.surrogate.prior_fit as pf
    from study.surrogate import transforms as tt
    from study.surrogate.kernels import dissipation_kernel
    from study.surrogate.prior import basis

    rng = np.random.default_rng(10)
    u = rng.uniform(0, 1, (60, 3))
    blk = file_block(table)
    tr = {"kind": "asinh", "scale": 0.2}
    model = {"inputs": INPUTS, "prior": blk, "targets": {"asinh_dissipated_energy": {
        "transform": tr, "prior": {"offset": "none", "feature": "asinh_wd_guduru"}}}}  # fmt: skip
    o, H = basis(model, "asinh_dissipated_energy", u)
    kw = {"folds": 5, "kernel": dissipation_kernel(3), "n_restarts": 0, "seed": 0}
    wd_follow = 0.2 * np.sinh(H[:, 0]) * (1.0 + 0.01 * rng.normal(size=60))
    wd_other = 0.01 + 0.02 * SPECS[2].from_unit(u[:, 2])
    for wd, want in ((wd_follow, True), (wd_other, False)):
        y = tt.forward(tr, wd)
        got = pf.choose_wd_prior(u, wd, y, (o, H), tr, **kw)
        assert got["use"] is want, got
    assert got["r2_prior_alone"] < pf.WD_PRIOR_R2
    follow = pf.choose_wd_prior(u, wd_follow, tt.forward(tr, wd_follow), (o, H), tr, **kw)
    assert follow["median_error_with"] < 0.5 * follow["median_error_without"]
    y_mixed = H[:, 0] + 3.0 * np.sin(3.0 * u[:, 2])
    mixed = pf.choose_wd_prior(u, 0.2 * np.sinh(y_mixed), y_mixed, (o, H), tr, **kw)
    assert not mixed["use"] and mixed["r2_prior_alone"] < pf.WD_PRIOR_R2
    assert mixed["median_error_with"] is None  # the share decided: the folds were not run
    monkeypatch.setattr(pf, "WD_PRIOR_R2", -np.inf)
    off = pf.choose_wd_prior(u, 0.2 * np.sinh(y_mixed), y_mixed, (o, H), tr, **kw)
    assert off["use"] and off["median_error_with"] < 0.5 * off["median_error_without"]


def test_a_version_5_reader_refuses_the_wd_feature(table):
    """The W_d prior's feature in a version-5 file: refused with one line naming the target."""
    model = {
        "schema": {"name": ev.SCHEMA_NAME, "version": 5},
        "inputs": INPUTS,
        "targets": {"asinh_dissipated_energy": {"prior": {
            "offset": "none", "feature": "asinh_wd_guduru", "coefficients": [1.0, 0.0]}}},
        "prior": file_block(table),
    }  # fmt: skip
    with pytest.raises(ValueError, match="asinh_wd_guduru' needs schema version 6"):
        check(model)
    model["schema"]["version"] = 6
    check(model)
