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
    AIC_MARGIN,
    ALL_NODES_KEY,
    build_prior,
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


def test_table_keeps_guduru_at_invalid_nodes_unless_zero_is_clearly_better(table):
    """build_prior's all-node table differs from the zeroed one only at invalid nodes; data that
    follow Guduru there keep it ("kept"), data that are 0 there zero it, and the chosen block
    never carries the all-node table (it is not part of the format)."""
    valid = np.asarray(table["valid"])
    kept, zero = np.asarray(table[ALL_NODES_KEY]), np.asarray(table["tables"]["s_guduru"])
    assert (~valid).any()
    np.testing.assert_array_equal(kept[valid], zero[valid])
    assert np.all(zero[~valid] == 0.0) and np.any(kept[~valid] != 0.0)
    rng = np.random.default_rng(8)
    u = rng.uniform(0, 1, (60, 3))
    u[:30, 0], u[:30, 1] = rng.uniform(0.8, 1.0, 30), rng.uniform(0.75, 1.0, 30)  # the corner
    for name, tab in (("kept", kept), ("zero", zero)):
        blk = {**table, "tables": {"s_guduru": tab.tolist()}}
        blk.pop(ALL_NODES_KEY)
        s = feature(blk, "s_guduru", u, INPUTS)  # g = 1: the table itself
        got = prior_shape(table, INPUTS, u, s)
        assert got["invalid_nodes"] == name, name
        assert ALL_NODES_KEY not in got
    assert AIC_MARGIN > 0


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
        "prior": {k: v for k, v in table.items() if k != ALL_NODES_KEY}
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
