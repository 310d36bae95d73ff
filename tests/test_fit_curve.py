"""Round trips of ``fit_curve`` on synthetic records made by the solver, in SI, with load noise:
the issue's goals (w, E* within 1% on the JKR side, 3% and the jumps on A2's ripple, the BEM for
an A4-like scene), the intervals' coverage, the stage compliance, and the command line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from solver.params import seed_case
from solver.reference import analytic_cycle
from solver.run import run_point
from solver.status import FIT_MISFIT, FIT_NAN, FIT_NOT_IDENTIFIABLE
from study.cli import main
from study.fit_curve.fit import MISFIT_LIMIT, fit_curve
from study.fit_curve.model import Geometry
from study.fit_curve.synthetic import bem_record, closed_form_record, ripple_geometry

#: An AFM-like sphere and sample: R = 1 um, w = 0.1 J/m^2, E* = 1 GPa (c_r = 89 nm).
R, W, E = 1e-6, 0.1, 1e9
#: The issue's noise: 1% of the largest load (study.fit_curve.synthetic).
NOISE = 0.01


def spacing_for(mu: float) -> float:
    """The LJ spacing that puts (R, W, E) at Tabor parameter mu."""
    return (R * W**2 / (E**2 * mu**3)) ** (1.0 / 3.0)


def _rel(fit, name, truth):
    return fit.value(name) / truth - 1.0


def _covers(fit, name, truth):
    p = fit.parameters[name]
    return p["low"] <= truth <= p["high"]


def _jkr_side(mu):
    """The BEM cycle of the smooth sphere at ``mu`` (the JKR side), and its sample in SI."""
    geom = Geometry(R, spacing_m=spacing_for(mu))
    return geom, run_point(geom.physical(W, E).scene(delta_max=1.0))


@pytest.mark.parametrize(
    "mu, seed",
    [(10.0, 0), pytest.param(10.0, 1, marks=pytest.mark.slow),
     pytest.param(20.0, 0, marks=pytest.mark.slow)],
)  # fmt: skip
def test_jkr_side_bem_record_within_one_percent(mu, seed):
    geom, res = _jkr_side(mu)
    m = bem_record(geom, W, E, res, z0=5e-9, f0=2e-9, n=150, noise=NOISE, seed=seed)
    fit = fit_curve(m, radius_m=R, spacing_m=geom.spacing_m)
    assert fit.model == "jkr" and fit.converged
    # the goal: 1% (measured after the finite-range correction: |dw| <= 0.30%, |dE*| <= 0.28%
    # over 10 seeds at mu = 10 and 20). The record decides which rows touch
    # (branches._as_recorded); from the zero-range cycle alone the finite range's earlier jump-in
    # and detachment cost w 20% here.
    assert abs(_rel(fit, "w", W)) < 0.01
    assert abs(_rel(fit, "E", E)) < 0.01
    # the closed form explains the record to its noise (measured 0.95-1.04 of the true noise;
    # the fit's own estimate of it, from ~60 separated rows, scatters by ~15%)
    sigma = NOISE * float(np.max(np.abs(m.f - 2e-9)))
    assert fit.misfit["rms_n"] < 1.1 * sigma
    assert fit.misfit["misfit_over_noise"] < MISFIT_LIMIT
    # the intervals cover once the closed form's finite-range bias is removed through the BEM at
    # the fit's mu (study.fit_curve.finite_range: one run)
    assert _covers(fit, "w", W) and _covers(fit, "E", E)
    bem = fit.stages[-1]
    assert bem["n_bem_runs"] == 1 and math.isclose(bem["mu"], mu, rel_tol=0.05)
    if (mu, seed) == (10.0, 0):
        # the guard switched off: the zero-range value (the corrected one plus the bias) lies
        # outside its own interval moved back by the bias (measured: w -0.63% against a
        # half-width of 0.44%)
        lo, hi = fit.parameters["w"]["low"], fit.parameters["w"]["high"]
        back = math.exp(bem["bias"]["w"])
        assert not lo * back <= W <= hi * back


@pytest.mark.slow
@pytest.mark.parametrize("mu", [10.0, 20.0])
def test_jkr_side_intervals_cover(mu):
    """The issue's goal on the JKR side: over 10 noisy BEM records at mu = 10 and at mu = 20,
    w and E* within 1% and each 95% interval covering the truth in at least 9 (measured: 10 of
    10 for each at both; without the finite-range correction w's covered 4 and 7 of 10, so this
    fails with it switched off). ~30 s at mu = 10, ~100 s at mu = 20."""
    geom, res = _jkr_side(mu)
    hits = {"w": 0, "E": 0}
    for seed in range(10):
        m = bem_record(geom, W, E, res, z0=5e-9, f0=2e-9, n=150, noise=NOISE, seed=seed)
        fit = fit_curve(m, radius_m=R, spacing_m=geom.spacing_m)
        assert abs(_rel(fit, "w", W)) < 0.01 and abs(_rel(fit, "E", E)) < 0.01
        hits["w"] += _covers(fit, "w", W)
        hits["E"] += _covers(fit, "E", E)
    assert hits["w"] >= 9 and hits["E"] >= 9, hits


def _a2_record(seed, n=150):
    s = seed_case("A2")
    geom = ripple_geometry(s.xi1, s.xi2, 1e-3, 0.05, 1e6)
    m = closed_form_record(geom, w=0.05, e=1e6, z0=1e-6, f0=1e-5, n=n, noise=NOISE, seed=seed)
    return geom, m


# slow (issue 31, the default suite's time: 3.2 s a seed); the default suite fits the A2 example
# file with its jumps in tests/test_figures.py::test_fit_curve_figure_legend_and_panels
@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_a2_ripple_whole_cycle(seed):
    geom, m = _a2_record(seed)
    fit = fit_curve(m, radius_m=1e-3, amplitude_m=geom.amplitude_m, wavelength_m=geom.wavelength_m)
    assert fit.model == "guduru" and fit.converged
    # the goal: 3% (measured: |dw| <= 0.2%, |dE*| <= 0.15%)
    assert abs(_rel(fit, "w", 0.05)) < 0.03
    assert abs(_rel(fit, "E", 1e6)) < 0.03
    # the jumps where Guduru's cycle of the truth has them, to one sampling step
    s = seed_case("A2")
    truth = analytic_cycle(s.xi1, s.xi2, 1.0).jumps
    du = geom.physical(0.05, 1e6).delta_unit_m
    step = float(np.max(np.abs(np.diff(m.z))))
    assert [j["direction"] for j in fit.jumps] == [j.direction for j in truth]
    for got, want in zip(fit.jumps, truth, strict=True):
        assert abs(got["z_m"] - (1e-6 + want.delta * du)) < step


@pytest.mark.slow
def test_many_jumps_a3_ripple():
    """A3's ripple (valid through (13)) has six jumps in Guduru's cycle: each fitted to within a
    sampling step, w and E* to 1% (measured 0.13%, 0.07%)."""
    s = seed_case("A3")
    geom = ripple_geometry(s.xi1, s.xi2, 1e-3, 0.05, 1e6)
    m = closed_form_record(geom, w=0.05, e=1e6, z0=1e-6, n=150, noise=NOISE, seed=0)
    fit = fit_curve(m, radius_m=1e-3, amplitude_m=geom.amplitude_m, wavelength_m=geom.wavelength_m)
    truth = analytic_cycle(s.xi1, s.xi2, 1.0).jumps
    assert len(truth) == 6 and len(fit.jumps) == 6
    du = geom.physical(0.05, 1e6).delta_unit_m
    step = float(np.max(np.abs(np.diff(m.z))))
    for got, want in zip(fit.jumps, truth, strict=True):
        assert abs(got["z_m"] - (1e-6 + want.delta * du)) < step
    assert abs(_rel(fit, "w", 0.05)) < 0.01 and abs(_rel(fit, "E", 1e6)) < 0.01


# slow (issue 31, the default suite's time: 3 s); the default suite keeps the rigid stage's fits
@pytest.mark.slow
def test_stage_compliance_free():
    """A soft stage (its stretch at the pull-off a fifth of the record's travel) fitted free:
    w, E* back to 2% (measured 0.3%, 0.5%), 1/K inside its 95% interval (+-4.8%; measured
    +1.9%) and to 5%; held at 0 instead, the fit misses E* by far more."""
    geom = Geometry(1e-3)
    s = 2e-3  # m/N: 0.1 um at the 50 uN pull-off against ~0.5 um of travel
    m = closed_form_record(geom, w=0.05, e=1e6, n=150, noise=NOISE, seed=2, compliance=s)
    free = fit_curve(m, radius_m=1e-3, free_compliance=True)
    assert abs(_rel(free, "w", 0.05)) < 0.02 and abs(_rel(free, "E", 1e6)) < 0.02
    assert _covers(free, "compliance", s) and abs(_rel(free, "compliance", s)) < 0.05
    rigid = fit_curve(m, radius_m=1e-3, model="closed")
    assert abs(_rel(rigid, "E", 1e6)) > 0.1


def test_cli_json_and_figure(tmp_path):
    m = closed_form_record(Geometry(1e-3), w=0.05, e=1e6, noise=NOISE, seed=4)
    csv = tmp_path / "c.csv"
    csv.write_text(
        "displacement_um,load_uN\n"
        + "".join(
            f"{z * 1e6!r},{f * 1e6!r}\n" for z, f in zip(m.z.tolist(), m.f.tolist(), strict=True)
        )
    )
    png = tmp_path / "fit.png"
    out = tmp_path / "out.txt"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["fit-curve", str(csv), "--radius", "1e-3", "--json", "--plot", str(png)])
    out.write_text(buf.getvalue())
    d = json.loads(buf.getvalue())
    assert rc == 0 and d["model"] == "jkr" and d["converged"]
    w = d["parameters"]["w"]
    assert w["low"] < 0.05 < w["high"] and abs(w["value"] / 0.05 - 1) < 0.01
    assert "Jacobian" in d["interval_method"]
    assert png.stat().st_size > 10_000  # a drawn PNG, not an empty canvas


def test_cli_refusal_is_one_line(tmp_path, capsys):
    csv = tmp_path / "bad.csv"
    csv.write_text("displacement_m,load_N\n0,0\n1e-6,nan\n")
    assert main(["fit-curve", str(csv), "--radius", "1e-3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "line 3" in err[0] and "load_N" in err[0]
    with pytest.raises(ValueError) as e:
        fit_curve(csv, radius_m=1e-3)
    assert e.value.args[0].code == FIT_NAN


@pytest.mark.slow
def test_intervals_cover_in_most_replicates():
    """The 95% intervals' honesty: over 20 noisy replicates of a JKR record (the closed form's
    own data: the model holds) each interval covers the truth at least 16 times (P(fewer) =
    1.6% for an exact 95% interval, binomial)."""
    geom = Geometry(1e-3)
    hits = {"w": 0, "E": 0}
    for seed in range(20):
        m = closed_form_record(geom, w=0.05, e=1e6, z0=1e-6, n=120, noise=NOISE, seed=100 + seed)
        fit = fit_curve(m, radius_m=1e-3)
        hits["w"] += _covers(fit, "w", 0.05)
        hits["E"] += _covers(fit, "E", 1e6)
    assert hits["w"] >= 16 and hits["E"] >= 16, hits


@pytest.mark.slow
def test_a4_like_scene_goes_to_the_bem():
    """A4's scene (partial contact: (12) and (13) fail) made by the BEM at mu = 1.6: the closed
    form's misfit is far above the noise, the fit says so and fits through the BEM (measured:
    w -1.0%, E* -0.2%, 16 BEM runs; ~80 s, most of it the closed form's three starts, each
    stopped once its misfit settled far above the noise: 235 s before they stopped early)."""
    s = seed_case("A4")
    eps = spacing_for(s.mu)
    geom = ripple_geometry(s.xi1, s.xi2, R, W, E, spacing_m=eps)
    res = run_point(geom.physical(W, E).scene(delta_max=1.0))
    m = bem_record(geom, W, E, res, z0=5e-9, n=150, noise=NOISE, seed=0)
    fit = fit_curve(
        m, radius_m=R, amplitude_m=geom.amplitude_m, wavelength_m=geom.wavelength_m, spacing_m=eps
    )
    assert fit.model == "bem" and fit.converged
    assert fit.stages[0]["model"] == "guduru"
    assert {w.code for w in fit.warnings} & {FIT_MISFIT, "guduru_invalid"}
    assert fit.stages[0]["misfit_over_noise"] > 2.0
    assert fit.misfit["misfit_over_noise"] < 1.5
    # w and E* to 3% (the BEM's own model: the ratio search's tolerance and the noise)
    assert abs(_rel(fit, "w", W)) < 0.03 and abs(_rel(fit, "E", E)) < 0.03
    assert math.isclose(fit.stages[1]["mu"], s.mu, rel_tol=0.05)
    assert fit.stages[1]["cost_s"] < 600.0


def test_unconverged_fit_reports_no_numbers(monkeypatch):
    """A least squares that stops unconverged: the fit says so, its numbers are NaN, never
    valid, and a warning carries the code."""
    import study.fit_curve.closed_form as cf
    from solver.status import FIT_NOT_CONVERGED
    from study.fit_curve.lsq import solve

    def stopped(fun, x0, far_rms=None):
        s = solve(fun, x0, far_rms)
        s.converged, s.message = False, "stopped by the test"
        return s

    monkeypatch.setattr(cf, "solve", stopped)
    m = closed_form_record(Geometry(1e-3), w=0.05, e=1e6, noise=NOISE, seed=6)
    fit = fit_curve(m, radius_m=1e-3, model="closed")
    assert not fit.converged and fit.jumps == []
    assert all(math.isnan(p["value"]) for p in fit.parameters.values() if p["free"])
    assert FIT_NOT_CONVERGED in [w.code for w in fit.warnings]


def test_waviness_has_no_closed_form():
    m = closed_form_record(Geometry(1e-3), w=0.05, e=1e6, n=30)
    with pytest.raises(ValueError, match="surface = 'waviness'"):
        fit_curve(m, radius_m=1e-3, amplitude_m=1e-6, wavelength_m=1e-4, surface="waviness",
                  model="closed")  # fmt: skip


@pytest.mark.slow
def test_waviness_record_fits_through_the_2d_bem():
    """Straight ripples under a centred sphere (xi1 3.27, xi2 0.2, mu = 1), the record made by
    the 2D BEM (the mirror-symmetric quarter of its grid): `--surface waviness` has no closed
    form, so the fit goes straight to the 2D BEM and finds w and E* within 3% (the BEM's own
    model: the ratio search's tolerance and the noise, as for A4), in under 10 minutes.
    Measured: w -0.09%, E* -0.20% (each inside its interval), misfit 0.72 times the noise, the
    fit 132 s on the 2-core AMD EPYC (one record run: 1.8 s)."""
    import dataclasses

    eps = spacing_for(1.0)
    geom = dataclasses.replace(
        ripple_geometry(3.27, 0.2, R, W, E, spacing_m=eps), surface="waviness"
    )
    scene = geom.physical(W, E).scene(delta_max=1.0)
    res = run_point(dict(scene.to_dict(), surface="waviness"))
    assert res.model == "2d" and res.resolution["symmetry"] == "mirror"
    m = bem_record(geom, W, E, res, z0=5e-9, n=150, noise=NOISE, seed=0)
    fit = fit_curve(
        m, radius_m=R, amplitude_m=geom.amplitude_m, wavelength_m=geom.wavelength_m,
        spacing_m=eps, surface="waviness",
    )  # fmt: skip
    assert fit.model == "bem" and fit.converged
    assert fit.misfit["misfit_over_noise"] < 1.5
    assert abs(_rel(fit, "w", W)) < 0.03 and abs(_rel(fit, "E", E)) < 0.03
    assert fit.stages[-1]["cost_s"] < 600.0


def test_free_spacing_on_the_closed_form_is_not_identifiable():
    """A zero-range record explained by the closed form: a free LJ spacing gets no interval, the
    output says why, and a warning carries the code."""
    m = closed_form_record(Geometry(1e-3), w=0.05, e=1e6, noise=NOISE, seed=7)
    fit = fit_curve(m, radius_m=1e-3, free_spacing=True)
    sp = fit.parameters["spacing"]
    assert fit.model == "jkr" and sp["free"] and not sp["identifiable"]
    assert sp["low"] is None and sp["high"] is None and sp["note"].startswith("not identifiable")
    assert FIT_NOT_IDENTIFIABLE in [w.code for w in fit.warnings]
    assert "spacing" not in fit_curve(m, radius_m=1e-3).parameters  # held: not listed


@pytest.mark.slow
def test_free_spacing_round_trip_where_the_range_matters():
    """A smooth sphere's BEM record at mu = 2 (eps = 1.08 nm), the spacing started 30% too large
    (mu = 1.4): the fit through the BEM with eps free finds it inside its 95% interval and to
    5% (measured -1.4%, interval +-4.2%), w and E* to 1% and covered (measured -0.33%, -0.27%),
    in ~170 BEM runs (46 s)."""
    true_eps = spacing_for(2.0)
    geom, res = _jkr_side(2.0)
    m = bem_record(geom, W, E, res, z0=5e-9, f0=2e-9, n=150, noise=NOISE, seed=0)
    fit = fit_curve(m, radius_m=R, spacing_m=spacing_for(1.4), free_spacing=True, model="bem")
    sp = fit.parameters["spacing"]
    assert fit.model == "bem" and fit.converged and sp["identifiable"]
    assert sp["low"] <= true_eps <= sp["high"] and abs(sp["value"] / true_eps - 1) < 0.05
    for name, truth in (("w", W), ("E", E)):
        assert _covers(fit, name, truth) and abs(_rel(fit, name, truth)) < 0.01
