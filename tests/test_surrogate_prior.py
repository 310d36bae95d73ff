"""The physics-informed surrogate (format versions 3, 4): Guduru's cycle as the prior of ln F_c
and s, read at an attenuated amplitude (version 4).

Small tables (a few dozen analytic cycles at ~6 ms each) keep these tests to seconds; the
accuracy of the default 65 x 33 table on the real solver is benchmarks/bench_prior.py's job.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import TOY_BOUNDS, query_points, toy, toy_points, toy_smooth

from study.surrogate import eval as ev
from study.surrogate import fit_arrays, format_report, load
from study.surrogate.inputs import InputSpec
from study.surrogate.prior import (
    ATTENUATION_KIND,
    ATTENUATION_SIZES,
    attenuation,
    bilinear,
    feature,
    prior_mean,
)
from study.surrogate.prior_fit import (
    ALL_NODES_KEY,
    DEPTH_KEY,
    build_prior,
    fit_attenuation,
    fit_residual_gp,
)

DATA = Path(__file__).parent / "data"
NODES = (7, 5)


def _specs(box=(2.0, 12.0, -0.3, 0.3)):
    a, b, c, d = box
    return [
        InputSpec("xi1", "linear", a, b),
        InputSpec("xi2", "linear", c, d),
        InputSpec("mu", "linear", 0.8, 2.0),
    ]


@pytest.fixture(scope="module")
def prior_block():
    return build_prior(_specs(), 1.0, NODES)


@pytest.fixture(scope="module")
def prior_model():
    """The toy surrogate with the prior (its box holds scenes where Guduru is invalid)."""
    X = toy_points(48)
    fc, wd = toy(*X.T)
    smooth = {
        "mu": np.geomspace(0.3, 10.0, 12),
        "pull_off_force": toy_smooth(np.geomspace(0.3, 10.0, 12)),
    }
    return fit_arrays(
        X, fc, wd, smooth, prior="guduru", prior_nodes=(9, 7), n_restarts=1, cv_folds=3
    )


def test_table_reproduces_guduru_at_its_nodes(prior_block):
    """At a node the bilinear rule returns the node's value (weights exactly 0 and 1), and the
    node holds ln(F_G / F_G,smooth) of analytic_cycle itself with the exact Struve functions:
    1e-9, because the table is built with the tabulated ones (solver.reference.struve_table,
    about 1e-11; tests/test_struve_table.py) and from_unit round-trips the node's coordinates."""
    from solver.reference import analytic_cycle

    s1, s2 = _specs()[:2]
    u1, u2 = np.array(prior_block["u1"]), np.array(prior_block["u2"])
    T = np.array(prior_block["tables"]["s_guduru"])
    ref = analytic_cycle(1.0, 0.0, 1.0).pull_off_force
    for i in (0, 3, len(u1) - 1):
        for j in range(len(u2)):
            got = bilinear(u1, u2, T, np.array([u1[i]]), np.array([u2[j]]))[0]
            assert got == T[i, j]
            xi1, xi2 = float(s1.from_unit(u1[i])), float(s2.from_unit(u2[j]))
            want = math.log(analytic_cycle(xi1, xi2, 1.0).pull_off_force / ref)
            assert got == pytest.approx(want, abs=1e-9)


def test_table_has_the_smooth_sphere_plane_as_nodes(prior_block):
    """xi2 = 0 is a node row (the rule's exact zero there keeps s(xi1, 0, mu) = 0)."""
    u2 = np.array(prior_block["u2"])
    u0 = float(_specs()[1].to_unit(np.array(0.0)))
    assert u0 in u2.tolist()
    row = np.array(prior_block["tables"]["s_guduru"])[:, u2.tolist().index(u0)]
    assert np.all(row == 0.0)


def test_bilinear_is_exact_for_bilinear_functions_and_clamps():
    """The rule reproduces a + b u1 + c u2 + d u1 u2 on any (non-uniform) nodes to rounding, and
    outside the nodes takes the end values (clamped, not extrapolated)."""
    n1, n2 = np.array([0.0, 0.2, 0.7, 1.0]), np.array([0.0, 0.45, 1.0])
    f = lambda a, b: 0.3 + 1.5 * a - 0.7 * b + 2.0 * a * b  # noqa: E731
    T = f(n1[:, None], n2[None, :])
    rng = np.random.default_rng(0)
    a, b = rng.uniform(0, 1, 100), rng.uniform(0, 1, 100)
    np.testing.assert_allclose(bilinear(n1, n2, T, a, b), f(a, b), rtol=0, atol=1e-13)
    out = bilinear(n1, n2, T, np.array([-0.5, 1.5]), np.array([0.3, 2.0]))
    np.testing.assert_allclose(out, [f(0.0, 0.3), f(1.0, 1.0)], atol=1e-13)


def test_invalid_scenes_get_no_prior():
    """Where neither (12) nor (13) holds (partial contact) the node's weight is 0: the prior
    vanishes there and the GP alone models those scenes."""
    from solver.reference import guduru_validity

    p = build_prior(_specs((2.0, 20.0, -1.0, 1.0)), 1.0, (5, 5))
    s1, s2 = _specs((2.0, 20.0, -1.0, 1.0))[:2]
    valid = np.array(p["valid"])
    T = np.array(p["tables"]["s_guduru"])
    assert not valid.all() and valid.any()
    for i, a in enumerate(s1.from_unit(np.array(p["u1"]))):
        for j, b in enumerate(s2.from_unit(np.array(p["u2"]))):
            assert valid[i, j] == (b == 0.0 or guduru_validity(float(a), float(b)).valid)
            if not valid[i, j]:
                assert T[i, j] == 0.0


def _inputs_json():
    return [sp.to_json() for sp in _specs()]


def test_attenuation_reads_the_table_at_the_attenuated_amplitude(prior_block):
    """With ``prior.attenuation`` the feature is the table at (u1, unit(g xi2)), ``g =
    exp(-exp(a . [1, ln xi1, ln mu, ln xi1 ln mu]))`` written out here by hand; without it (or
    with g = 1 to rounding) the plain table; 0 on the smooth-sphere plane either way."""
    inputs = _inputs_json()
    a = [-2.7, 1.1, -0.6, -0.5]
    att = {**prior_block, "attenuation": {"kind": ATTENUATION_KIND, "coefficients": a}}
    rng = np.random.default_rng(4)
    u = rng.uniform(0, 1, (40, 3))
    xi1, xi2, mu = 2.0 + 10.0 * u[:, 0], -0.3 + 0.6 * u[:, 1], 0.8 + 1.2 * u[:, 2]
    g = np.exp(
        -np.exp(a[0] + a[1] * np.log(xi1) + a[2] * np.log(mu) + a[3] * np.log(xi1) * np.log(mu))
    )
    np.testing.assert_allclose(attenuation(att, inputs, u), g, rtol=1e-13)
    assert np.all((g > 0) & (g < 1))
    u2 = (g * xi2 + 0.3) / 0.6
    T = prior_block["tables"]["s_guduru"]
    want = bilinear(prior_block["u1"], prior_block["u2"], T, u[:, 0], u2)
    np.testing.assert_allclose(feature(att, "s_guduru", u, inputs), want, rtol=0, atol=1e-14)
    plain = bilinear(prior_block["u1"], prior_block["u2"], T, u[:, 0], u[:, 1])
    np.testing.assert_array_equal(feature(prior_block, "s_guduru", u), plain)
    one = {**prior_block, "attenuation": {"kind": ATTENUATION_KIND, "coefficients": [-50, 0, 0, 0]}}
    np.testing.assert_allclose(feature(one, "s_guduru", u, inputs), plain, atol=1e-14)
    u[:, 1] = 0.5  # xi2 = 0
    assert np.all(feature(att, "s_guduru", u, inputs) == 0.0)


def test_attenuation_fit_recovers_an_attenuated_table(prior_block):
    """Data made from the table at a known attenuation: least squares finds an attenuation that
    reproduces them (the table is piecewise bilinear, so g is pinned where s_G varies in xi2:
    residual below 1e-6, the factor within 1e-3 at the points)."""
    inputs = _inputs_json()
    a_true = [-2.2, 0.9, -1.0, -0.2]
    att = {**prior_block, "attenuation": {"kind": ATTENUATION_KIND, "coefficients": a_true}}
    rng = np.random.default_rng(5)
    u = rng.uniform(0, 1, (60, 3))
    s = feature(att, "s_guduru", u, inputs)
    fit = fit_attenuation(prior_block, inputs, u, s)
    assert fit["kind"] == ATTENUATION_KIND and len(fit["coefficients"]) == 4
    got = {**prior_block, "attenuation": fit}
    assert np.sqrt(np.mean((feature(got, "s_guduru", u, inputs) - s) ** 2)) < 1e-6
    np.testing.assert_allclose(attenuation(got, inputs, u), attenuation(att, inputs, u), atol=1e-3)


def test_residual_gp_is_the_plain_gp_when_the_prior_is_zero():
    """H = 0 (and o = 0): no coefficient to fit, the same GP fit from the same seed, so the
    predictions are identical (bit for bit) to fit_gpr's."""
    from study.surrogate.gpr import fit_gpr

    rng = np.random.default_rng(1)
    U = rng.uniform(size=(20, 3))
    y = np.sin(3 * U[:, 0]) + U[:, 1] ** 2
    gp0, _ = fit_gpr(U, y, n_restarts=1, seed=0)
    gp1, _, c = fit_residual_gp(
        U, y, np.zeros(20), np.zeros((20, 2)), n_restarts=1, seed=0, kernel=None, normalize=True
    )
    assert np.all(c == 0.0)
    Q = rng.uniform(size=(50, 3))
    np.testing.assert_array_equal(gp0.predict(Q), gp1.predict(Q))


def test_coefficients_are_recovered_when_the_data_lie_in_the_prior():
    """y = o + (c0 + c1 u3) f exactly: least squares returns c to rounding (1e-8: the normal
    equations of a well-conditioned 3-column fit) and the GP has nothing left to model."""
    rng = np.random.default_rng(2)
    U = rng.uniform(size=(30, 3))
    f = np.sin(4 * U[:, 0]) * (U[:, 1] - 0.5)
    o = 0.2 * U[:, 2]
    H = np.column_stack([f, U[:, 2] * f])
    y = o + H @ np.array([0.7, -0.3])
    _, _, c = fit_residual_gp(U, y, o, H, n_restarts=0, seed=0, kernel=None, normalize=True)
    np.testing.assert_allclose(c, [0.7, -0.3], atol=1e-8)


def test_model_file_is_version_4_and_round_trips(prior_model, tmp_path):
    """Written as version 4 with the prior and its attenuation; read back, predictions are the
    fitted model's (the refit at stored hyperparameters is deterministic: 1e-10)."""
    path = prior_model.save(tmp_path / "m.json")
    obj = json.loads(path.read_text())
    assert obj["schema"]["version"] >= 4  # (version 4: the optional delta_max input)
    assert set(obj["prior"]["tables"]) == {"s_guduru"}
    # either form: the AIC chooses (prior_fit.prior_shape); the toy's box has invalid nodes
    assert obj["prior"]["attenuation"]["kind"] in ATTENUATION_SIZES
    assert obj["prior"]["invalid_nodes"] in ("zero", "kept")
    assert ALL_NODES_KEY not in obj["prior"]  # the all-node tables are never written
    assert DEPTH_KEY not in obj["prior"]
    assert (
        "prior" in obj["targets"]["s"] and "prior" not in obj["targets"]["asinh_dissipated_energy"]
    )
    back = load(path)
    q = query_points(100, pad=0.2)
    a, b = prior_model.predict(*q), back.predict(*q)
    for k in ("pull_off_force", "pull_off_force_std", "s", "s_std", "dissipated_energy"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-10, atol=1e-12)


def test_evaluator_agrees_with_the_python_model(prior_model, tmp_path):
    """The numpy evaluator (no scikit-learn) against Surrogate.predict, inside and outside the
    box: 1e-10 relative + 1e-10 absolute (standard deviations are differences of order-1 numbers
    cancelling to the noise floor at training points, hence the absolute part)."""
    path = prior_model.save(tmp_path / "m.json")
    model = ev.load(path)
    q = query_points(300, pad=0.3)
    got, want = ev.predict(model, *q), prior_model.predict(*q)
    for k in ev.OUTPUT_KEYS[3:-2]:
        np.testing.assert_allclose(got[k], np.ravel(want[k]), rtol=1e-10, atol=1e-10, err_msg=k)
    # the mean alone, too
    m = ev.mean(ev.load_json(path), *q)
    np.testing.assert_allclose(m["s"], np.ravel(want["s"]), rtol=1e-10, atol=1e-12)


def test_prior_model_keeps_the_smooth_sphere_limit(prior_model):
    """s_guduru is 0 on the xi2 = 0 node row and the regime GP's factor vanishes there: the mean of
    s is exactly 0 and P(strengthening) = 1/2 on the plane."""
    xi1 = np.geomspace(0.6, 25.0, 7)
    p = prior_model.predict(xi1, 0.0, 2.0)
    assert np.all(p.s == 0.0)
    assert np.all(p.p_strengthening == 0.5)


def test_prior_model_pull_off_is_the_smooth_sphere_times_exp_s(prior_model):
    """The physics-informed ln F_c GP is the s GP's (the same kernel, normalisation and
    residual: ln F_c - ln F_c,smooth(mu) - prior = s - prior), so F_c = F_c,smooth(mu) exp(s)
    at every query, mean and spread alike (rtol 1e-9: the same GP fitted twice from the same
    numbers by the same deterministic optimizer), and the regime read from F_c is the s GP's.
    On the jkr box's grid / Sobol designs the tie took the held-out F_c median error from 0.22 /
    0.22% to 0.15 / 0.14% (benchmarks/bench_prior.py, docs/benchmarks.md)."""
    q = query_points(200, pad=0.0)
    p = prior_model.predict(*q)
    fs = prior_model.smooth(q[2])
    np.testing.assert_allclose(p.pull_off_force, fs * np.exp(p.s), rtol=1e-9)
    U = prior_model.to_unit(np.column_stack(q))
    _, sd_f = prior_model.predict_latent(U, "log_pull_off_force")
    _, sd_s = prior_model.predict_latent(U, "s")
    np.testing.assert_allclose(sd_f, sd_s, rtol=1e-9)
    assert str(prior_model.gps["log_pull_off_force"].kernel_) == str(prior_model.gps["s"].kernel_)


def test_prior_mean_is_zero_without_a_prior():
    """Version 1 and 2 files have no prior: the evaluator adds exactly 0 and still reads them."""
    for name in ("surrogate_v1.json", "surrogate_v2.json"):
        m = ev.load(DATA / name)
        u = ev.to_unit_cube(m, 3.0, 0.1, 1.5)
        for t in m["targets"]:
            assert np.all(prior_mean(m, t, u) == 0.0)
        load(DATA / name)  # and the scikit-learn loader


def test_loaders_refuse_a_broken_prior(prior_model, tmp_path):
    """A table of the wrong shape, a prior in a version-2 file, an attenuation in a version-3
    file and one with three coefficients: refused with one line."""
    obj = prior_model.to_json()
    bad = json.loads(json.dumps(obj))
    bad["prior"]["tables"]["s_guduru"] = bad["prior"]["tables"]["s_guduru"][:-1]
    old = json.loads(json.dumps(obj))
    old["schema"]["version"] = 2
    v3 = json.loads(json.dumps(obj))
    v3["schema"]["version"] = 3
    short = json.loads(json.dumps(obj))
    short["prior"]["attenuation"]["coefficients"] = [0.0, 1.0, 2.0]
    for i, o in enumerate((bad, old, v3, short)):
        p = tmp_path / f"bad{i}.json"
        p.write_text(json.dumps(o))
        with pytest.raises(ValueError, match="prior"):
            load(p)
        with pytest.raises(ValueError, match="prior"):
            ev.load(p)


def test_report_shows_both_surrogates(prior_model):
    """The k-fold report puts the physics-informed model beside the plain GPs (same folds)."""
    assert "plain" in prior_model.validation
    text = format_report(prior_model)
    assert "physics-informed" in text and "plain GP" in text
    assert "prior of s:" in text
    assert TOY_BOUNDS  # the toy box spans invalid Guduru scenes (test_invalid_scenes_get_no_prior)


def test_report_plain_column_is_the_plain_surrogate(prior_model):
    """The report's plain column is today's surrogate on the same folds: the k-fold scores of a
    plain fit to the same data with the same options, equal bit for bit (the same GP fits from
    the same seeds), W_d GP included (the prior's rougher W_d kernel stays out of it)."""
    X = toy_points(48)
    fc, wd = toy(*X.T)
    smooth = {
        "mu": np.geomspace(0.3, 10.0, 12),
        "pull_off_force": toy_smooth(np.geomspace(0.3, 10.0, 12)),
    }
    plain = fit_arrays(X, fc, wd, smooth, n_restarts=1, cv_folds=3)
    assert prior_model.validation["plain"]["targets"] == plain.validation["targets"]
    assert (
        "nu=1.5" in prior_model.validation["hyperparameters"]["asinh_dissipated_energy"]["kernel"]
    )


def test_ripple_fit_passes_the_prior_on(monkeypatch, tmp_path):
    """``ripple fit --prior guduru`` asks fit_store for the prior (none: the plain GP)."""
    import study.surrogate
    from study.cli import main

    seen = []

    class Stop(Exception):
        pass

    def fake_fit_store(store, **kw):
        seen.append(kw.get("prior"))
        raise Stop

    monkeypatch.setattr(study.surrogate, "fit_store", fake_fit_store)
    import study.store.schema

    # (the fit's first look at the store refuses a path that is none: tmp_path is an empty folder)
    monkeypatch.setattr(study.store.schema, "open_group", lambda path, mode="r": None)
    for flag in (["--prior", "guduru"], ["--prior", "none"], []):
        with pytest.raises(Stop):
            main(["fit", "--store", str(tmp_path), "--out", str(tmp_path / "m.json"), *flag])
    # the default is "auto": the physics-informed fit wherever Guduru's cycle applies
    assert seen == ["guduru", None, "auto"]


def test_refinement_straddles_the_whole_mean_of_a_prior_model(prior_model, monkeypatch):
    """With a prior the s GP models the residual: the batch selector must straddle the zero of
    the whole mean (residual + prior), the quantity whose sign is the regime.  Checked by
    recording what the straddle sees against the model's own latent mean at the candidates
    (equal to rounding: both add the same prior to the same GP mean)."""
    from study.surrogate import active

    seen = []
    real = active.straddle

    def spy(mean, std, *a, **k):
        seen.append(np.array(mean))
        return real(mean, std, *a, **k)

    monkeypatch.setattr(active, "straddle", spy)
    cands = []
    real_cands = active.sobol_candidates
    monkeypatch.setattr(
        active, "sobol_candidates", lambda *a, **k: cands.append(real_cands(*a, **k)) or cands[-1]
    )
    active.select_batch(prior_model, 1, variance_fraction=0.0, n_candidates=256, seed=3)
    lo, hi = active.candidate_box(prior_model, None)
    C = lo + cands[0] * (hi - lo)
    d_min = np.min(np.linalg.norm(C[:, None, :] - prior_model.X_train[None, :, :], axis=-1), axis=1)
    C = C[d_min > 1e-6]
    whole, _sd = prior_model.predict_latent(C, "s")
    assert np.any(prior_model.prior_mean(C, "s") != 0.0)  # the prior matters here
    np.testing.assert_allclose(seen[0], whole, rtol=1e-12, atol=1e-12)


def test_each_fold_fits_the_attenuation_to_the_data_s(monkeypatch):
    """The k-fold CV refits the attenuation (and the table's choice) per fold on that fold's own s = ln(F_c / F_c,smooth)
    (not on the GP's residual, which the fit's targets become): every call gets exactly the s
    of its rows (bit for bit: the same arithmetic)."""
    import study.surrogate.prior_fit as pf

    X = toy_points(30)
    fc, wd = toy(*X.T)
    mus = np.geomspace(0.3, 10.0, 12)
    smooth = {"mu": mus, "pull_off_force": toy_smooth(mus)}
    seen = []
    real = pf.prior_shape  # (table and attenuation: fit_attenuation inside)

    def spy(prior, inputs, U, s, like=None):
        seen.append((np.array(U), np.array(s)))
        return real(prior, inputs, U, s, like=like)

    monkeypatch.setattr(pf, "prior_shape", spy)
    m = fit_arrays(X, fc, wd, smooth, prior="guduru", prior_nodes=(5, 5), n_restarts=0,
                   cv_folds=3, compare_plain=False)  # fmt: skip
    assert len(seen) == 1 + 3  # the model's own fit, then one per fold
    s_all = np.log(fc) - np.log(m.smooth(X[:, 2]))
    for U, s in seen:
        rows = [int(np.argmin(np.abs(m.X_train - u).sum(axis=1))) for u in U]
        np.testing.assert_array_equal(s, s_all[rows])


def test_a_log_mapped_xi2_gets_the_prior_without_attenuation():
    """The attenuation scales xi2 itself, so it needs xi2's linear map: with a log-mapped xi2
    (only without the smooth-sphere limit, xi2 > 0 over more than a decade) the prior is the
    version-3 one, unattenuated, and the fit still succeeds."""
    rng = np.random.default_rng(6)
    X = np.column_stack([rng.uniform(2, 12, 20), 10 ** rng.uniform(-2, -0.6, 20),
                         rng.uniform(0.8, 2, 20)])  # fmt: skip
    fc = 0.55 * np.exp(0.3 * X[:, 1] * np.sin(X[:, 0]))
    wd = 0.01 + 0.02 * X[:, 1]
    m = fit_arrays(X, fc, wd, {"mu": [0.8, 2.0], "pull_off_force": [0.55, 0.56]}, prior="guduru",
                   prior_nodes=(5, 5), n_restarts=0, cv_folds=0, smooth_limit=False,
                   log_inputs={"xi2": True})  # fmt: skip
    assert m.inputs[1].transform == "log10"
    assert "attenuation" not in m.prior and m.target_priors["s"]["coefficients"]


def test_scale_std_scales_the_spread_and_keeps_the_mean():
    """gpr.scale_std multiplies the whole covariance (noise and nugget too) by f^2: the mean is
    the same function (K^-1 y scales by f^-2; 1e-9 relative, the Cholesky's rounding) and every
    predictive std is f times the original's (1e-9 absolute as well: a std is the root of a
    difference of order-1 numbers that cancel near the training points)."""
    from study.surrogate.gpr import fit_gpr, scale_std

    rng = np.random.default_rng(3)
    U = rng.uniform(0, 1, (25, 3))
    y = np.sin(3 * U[:, 0]) + U[:, 1] * U[:, 2]
    gp, _ = fit_gpr(U, y, n_restarts=0, seed=0)
    g2 = scale_std(gp, U, y, 2.5)
    Q = rng.uniform(-0.2, 1.2, (40, 3))
    m1, s1 = gp.predict(Q, return_std=True)
    m2, s2 = g2.predict(Q, return_std=True)
    np.testing.assert_allclose(m2, m1, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(s2, 2.5 * s1, rtol=1e-9, atol=1e-9)


def test_prior_model_spread_is_calibrated_on_its_k_fold_cv(prior_model):
    """Each GP's std factor is max(1, q95 of its k-fold |z| / Z95), from the model's own CV
    (the rule of validation.std_scales), the ln F_c and s kernels carry the xi1 amplitude
    (LinearFactor on input 0) and the s kernel its noise floor: the file's kernel trees hold
    them, no new class."""
    from study.surrogate.kernels import S_PRIOR_NOISE_MIN, XI1_AMPLITUDE_OFFSET
    from study.surrogate.model import Z95

    v = prior_model.validation
    assert v["std_scale"]["folds"] == v["folds"] == 3
    for name, t in v["targets"].items():
        assert v["std_scale"][name] == pytest.approx(max(1.0, t["q95_abs_z"] / Z95), rel=1e-12)
        assert t["q95_abs_z"] <= t["max_abs_z"]
    for name in ("log_pull_off_force", "s"):
        k = v["hyperparameters"][name]["kernel"]
        assert f"LinearFactor(dim=0, zero={-XI1_AMPLITUDE_OFFSET:.4g})" in k, k
    # the s GP's noise floor (not proportional to xi2): its WhiteKernel at or above the bound
    noise = [p.value for p in _params(prior_model.gps["s"].kernel_) if p.name == "noise_level"]
    assert noise and min(noise) >= S_PRIOR_NOISE_MIN * (1 - 1e-12)


def _params(kernel):
    """The leaf kernels' hyperparameters with their values (name, value), depth first."""
    from collections import namedtuple

    P = namedtuple("P", "name value")
    if hasattr(kernel, "k1"):
        return _params(kernel.k1) + _params(kernel.k2)
    return [P(h.name, getattr(kernel, h.name)) for h in kernel.hyperparameters]


# slow (issue 31, the default suite's time on 2 cores: 3.3 s); the default suite keeps the
# prior fits with their report
@pytest.mark.slow
def test_a_prior_fit_without_the_report_still_calibrates():
    """cv_folds = 0 (refine's intermediate refits) skips the report, not the calibration: the
    spread is scaled by the factors of a DEFAULT_FOLDS-fold CV, the mean is what it would be."""
    from study.surrogate.fit import DEFAULT_FOLDS

    X = toy_points(30)
    fc, wd = toy(*X.T)
    mus = np.geomspace(0.3, 10.0, 12)
    smooth = {"mu": mus, "pull_off_force": toy_smooth(mus)}
    kw = {"prior": "guduru", "prior_nodes": (5, 5), "n_restarts": 0}
    m0 = fit_arrays(X, fc, wd, smooth, cv_folds=0, **kw)
    m5 = fit_arrays(X, fc, wd, smooth, cv_folds=DEFAULT_FOLDS, compare_plain=False, **kw)
    assert "targets" not in m0.validation and m0.validation["std_scale"]["folds"] == DEFAULT_FOLDS
    assert m0.validation["std_scale"] == m5.validation["std_scale"]
    q = query_points(50)
    a, b = m0.predict(*q), m5.predict(*q)
    for k in ("pull_off_force", "pull_off_force_std", "s_std", "dissipated_energy_std"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-15, err_msg=k)
