"""A surrogate that knows when it failed (issue 25): the fit's verdict from its own k-fold
cross-validation (:mod:`study.surrogate.quality`), carried by the model file and repeated by every
command that answers from it; the default prior; refused queries; the batched stream."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from conftest import toy_dataset, toy_points

from study.surrogate import fit_arrays, load
from study.surrogate.quality import FAILED, assess, summary_line


def _run(argv, capsys, stdin=None, monkeypatch=None):
    from study.cli import main

    if stdin is not None:
        import io

        monkeypatch.setattr(sys, "stdin", io.StringIO(stdin))
    rc = main(argv)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _noise_model(seed: int = 0):
    """A GP fitted to pull-off forces that are pure noise over the inputs: nothing to learn, so
    its k-fold RMSE is that of a constant."""
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.uniform(2, 12, 40), rng.uniform(-0.3, 0.3, 40), rng.uniform(1, 2, 40)])
    fc = np.exp(rng.normal(np.log(0.5), 0.3, 40))
    wd = rng.uniform(0.01, 0.1, 40)
    smooth = {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.53]}
    return fit_arrays(X, fc, wd, smooth, cv_folds=5, n_restarts=1)


@pytest.fixture(scope="module")
def poor_model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("poor") / "noise.json"
    _noise_model().save(path)
    return path


def test_a_constant_fit_is_called_poor():
    """The collapse of issue 25 (a length scale on its lower bound, a CV no better than a
    constant) is a failed fit, whatever else its figures say."""
    cv = {
        "folds": 5,
        "n_points": 100,
        "targets": {"log_pull_off_force": {"rmse": 0.4, "rmse_over_std": 0.97,
                                           "coverage95": 1.0, "max_abs_z": 1.1}},
        "hyperparameters": {
            "log_pull_off_force": {"at_bound": ["k1__k2__length_scale[0] (lower)"]}
        },
    }  # fmt: skip
    q = assess(cv)
    assert q["verdict"] == "poor"
    assert any("xi1 at its lower bound" in p for p in q["problems"])
    assert any("no better than a constant" in p for p in q["problems"])


def test_a_fit_no_better_than_its_prior_is_poor_and_a_clean_one_is_not():
    base = {
        "rmse": 0.01,
        "rmse_over_std": 0.05,
        "coverage95": 0.95,
        "max_abs_z": 2.5,
        "median_abs_error": 0.004,
    }
    ok = {"folds": 5, "n_points": 80,
          "targets": {"s": {**base, "median_abs_error_prior_alone": 0.01}},
          "hyperparameters": {"s": {"at_bound": ["k2__noise_level[0] (lower)"]}}}  # fmt: skip
    assert assess(ok)["verdict"] == "good"  # a noise level on its bound is no failure
    worse = {**ok, "targets": {"s": {**base, "median_abs_error_prior_alone": 0.003}}}
    assert assess(worse)["verdict"] == "poor"


def test_goals_missed_are_said_without_calling_the_fit_poor():
    cv = {"folds": 5, "n_points": 80,
          "targets": {"log_pull_off_force": {"rmse": 0.01, "rmse_over_std": 0.05,
                                             "coverage95": 0.99, "max_abs_z": 5.0}},
          "pull_off_force_median_rel_error": 0.012, "regime_accuracy": 0.99}  # fmt: skip
    q = assess(cv)
    assert q["verdict"] == "misses goals" and not q["problems"]
    assert {m.split(" ")[0] for m in q["misses"]} >= {"ln", "F_c"}
    assert summary_line(q).startswith("note:") and summary_line(assess({**cv, "targets": {}}))


def test_noise_is_a_poor_fit_and_every_answer_says_so(poor_model_file, capsys, monkeypatch):
    """The guard of issue 25: a model that cannot answer says so at fit (its file), at query
    (stderr and a JSON field on every answer) and on the phase diagram (stderr)."""
    m = load(poor_model_file)
    assert m.quality["verdict"] == "poor", m.quality
    r = m.validation["targets"]["log_pull_off_force"]["rmse_over_std"]
    assert r >= FAILED["rmse_over_std"]  # pure noise: a GP does no better than a constant
    argv = ["query", "--surrogate", str(poor_model_file), "--xi1", "5", "--xi2", "0.1", "--mu",
            "1.5"]  # fmt: skip
    rc, out, err = _run([*argv, "--json"], capsys)
    rec = json.loads(out)
    assert rc == 0 and rec["model_quality"] == "poor"
    assert rec["model_warning"].startswith("warning: this model's fit is poor")
    assert err.startswith("ripple query: warning: this model's fit is poor")
    rc, out, err = _run(argv, capsys)
    assert rc == 0 and "warning: this model's fit is poor" in err
    text = '{"xi1": 5, "xi2": 0.1, "mu": 1.5}\n{"xi1": 6, "xi2": 0.1, "mu": 1.5}\n'
    rc, out, err = _run([*argv[:3], "--stdin", "jsonl"], capsys, text, monkeypatch)
    assert rc == 0 and all(json.loads(ln)["model_quality"] == "poor" for ln in out.splitlines())
    assert "warning" in err


def test_phase_diagram_of_a_poor_model_warns(poor_model_file, tmp_path, capsys):
    png = tmp_path / "p.png"
    rc, _, err = _run(["phase-diagram", "--surrogate", str(poor_model_file), "--out", str(png),
                       "--grid", "12", "--mu", "1.5"], capsys)  # fmt: skip
    assert rc == 0 and png.exists()
    assert err.startswith("ripple phase-diagram: warning: this model's fit is poor")


def test_four_runs_with_the_prior_write_a_file_that_loads(tmp_path):
    """``ripple fit --prior guduru`` on the tiny preset's 4 runs wrote a spread factor of 3.3e17
    that its own loader refused; the factor is capped and the fit called poor."""
    X = np.array([[4.0, 0.0, 1.0], [4.0, 0.05, 1.0], [4.0, 0.0, 1.5], [4.0, 0.05, 1.5]])
    fc = np.array([0.5524, 0.5447, 0.5413, 0.5340])
    wd = np.array([0.011, 0.012, 0.015, 0.016])
    smooth = {"mu": [1.0, 1.5], "pull_off_force": [0.5524, 0.5413]}
    m = fit_arrays(X, fc, wd, smooth, prior="guduru", prior_nodes=(9, 5), n_restarts=1)
    path = m.save(tmp_path / "tiny.json")
    back = load(path)  # the integrity check passes
    p, q = m.predict(4.0, 0.02, 1.2), back.predict(4.0, 0.02, 1.2)
    # load refits each GP at its stored hyperparameters: the same numbers up to the factor's
    # round-off (the format's stated 1e-10, docs/surrogate.md)
    np.testing.assert_allclose(q.pull_off_force, p.pull_off_force, rtol=1e-10)
    assert back.quality["verdict"] == "poor"
    assert max(v for k, v in m.validation["std_scale"].items() if k in m.gps) <= FAILED["std_scale"]

    from study.surrogate import eval as ev

    ev.load(path)  # the numpy evaluator (ripple query) loads it too


def test_auto_prior_is_guduru_where_his_cycle_applies():
    from study.surrogate.fit import choose_prior, training_arrays

    ds = toy_dataset(toy_points(12))
    ds.attrs["delta_max"] = 1.0
    prior, why = choose_prior(ds, training_arrays(ds))
    assert prior == "guduru" and "physics-informed" in why
    spring = ds.assign(stiffness=("point", np.full(12, 0.5)))
    prior, why = choose_prior(spring, training_arrays(spring))
    assert prior is None and "K = 0.5" in why
    varied = ds.assign(delta_max=("point", np.linspace(0.5, 2.0, 12)))
    prior, why = choose_prior(varied, training_arrays(varied))
    assert prior is None and "delta_max varies" in why


def test_the_batched_stream_gives_each_lines_own_answer(toy_model_file, capsys, monkeypatch):
    """Lines waiting on stdin are answered as one batch; the numbers are those of one line at a
    time (means to 1e-12: the same arithmetic, vectorised), in order, a bad line answered in its
    place."""
    from study.commands import query

    lines = [{"xi1": 2 + 0.5 * i, "xi2": 0.05 * (i % 5) - 0.1, "mu": 1.2 + 0.01 * i}
             for i in range(12)]  # fmt: skip
    text = "".join(json.dumps(v) + "\n" for v in lines[:5]) + "{bad\n"
    text += "".join(json.dumps(v) + "\n" for v in lines[5:])
    import study.surrogate.eval as ev

    model = ev.load(toy_model_file)
    batch = query._batch_answers(model, list(enumerate(lines)), si=False)
    single = [json.loads(json.dumps(query._answer(model, v, False))) for v in lines]
    for i, s in enumerate(single):
        b = json.loads(batch[i])
        assert b.keys() == s.keys()
        np.testing.assert_allclose(b["pull_off_force"], s["pull_off_force"], rtol=1e-12)
        # a std is sqrt(k(u, u) - v . v): near a training point the difference cancels, so the
        # batch's other summation order moves it by ~eps k(u, u) / std (here 2e-14 absolute)
        np.testing.assert_allclose(b["s_std"], s["s_std"], rtol=0, atol=1e-12)

    class Piped:  # a stream with a file descriptor: the chunked reader
        def __init__(self, data: bytes):
            import os

            r, w = os.pipe()
            os.write(w, data)
            os.close(w)
            self.fd = r

        def fileno(self):
            return self.fd

    monkeypatch.setattr(sys, "stdin", Piped(text.encode()))
    assert query._stream(model, "jsonl", False) == 1  # one bad line
    out = [json.loads(ln) for ln in capsys.readouterr().out.splitlines()]
    assert len(out) == 13 and out[5] == {"line": 6, "error": out[5]["error"]}
    got = [r["pull_off_force"] for r in out if "error" not in r]
    np.testing.assert_allclose(got, [s["pull_off_force"] for s in single], rtol=1e-12)


def test_negative_numbers_are_values(toy_model_file, capsys):
    """``--amplitude -4e-10`` (a central trough) is a value, not an unknown option."""
    argv = ["query", "--surrogate", str(toy_model_file), "--si", "--radius", "1e-6", "--modulus",
            "3e9", "--work-of-adhesion", "0.05", "--eps", "4e-10", "--amplitude", "-4e-11",
            "--wavelength", "3.1e-7", "--json"]  # fmt: skip
    rc, out, _ = _run(argv, capsys)
    assert rc == 0 and json.loads(out)["xi2"] < 0


def test_leave_one_out_is_the_refit_without_the_run():
    """The closed form of :func:`leave_one_out` against n refits at the same hyperparameters and
    the same normalisation of the targets, each without one run (1e-8: the same linear algebra,
    another order)."""
    from sklearn.base import clone

    from study.surrogate.gpr import fit_gpr
    from study.surrogate.validation import leave_one_out

    rng = np.random.default_rng(3)
    U = rng.uniform(0, 1, (25, 3))
    y = np.sin(3 * U[:, 0]) + U[:, 1] ** 2 + 0.01 * rng.normal(size=25)
    gp, _ = fit_gpr(U, y, n_restarts=0, seed=0)
    loo = leave_one_out(gp, y)
    m, sd = gp._y_train_mean, gp._y_train_std  # the kept model's normalisation, held fixed
    r = []
    for i in range(len(U)):
        keep = np.arange(len(U)) != i
        g = clone(gp).set_params(kernel=gp.kernel_, optimizer=None, normalize_y=False)
        g.fit(U[keep], (y[keep] - m) / sd)
        r.append(g.predict(U[i : i + 1])[0] * sd + m - y[i])
    assert abs(loo["rmse"] - np.sqrt(np.mean(np.square(r)))) <= 1e-8 * loo["rmse"]


def test_a_collapsed_length_scale_is_caught_by_leave_one_out():
    """The collapse of issue 25: a length scale far below the design's spacing makes the kept
    model a constant between its runs; its leave-one-out says so (the verdict: poor)."""
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    from study.surrogate.gpr import make_gpr
    from study.surrogate.validation import leave_one_out

    rng = np.random.default_rng(4)
    U = rng.uniform(0, 1, (40, 3))
    y = np.sin(4 * U[:, 0]) + U[:, 2]
    k = ConstantKernel(1.0, "fixed") * Matern([0.012, 1.0, 1.0], "fixed", nu=2.5) + WhiteKernel(
        1e-6, "fixed"
    )
    gp = make_gpr(k, optimize=False, n_restarts=0, seed=0, nugget=1e-10).fit(U, y)
    loo = leave_one_out(gp, y)
    assert loo["rmse_over_std"] >= FAILED["rmse_over_std"]  # measured ~1.0: the mean alone
    cv = {"folds": 5, "n_points": 40, "targets": {},
          "hyperparameters": {"log_pull_off_force": {"at_bound": [], "leave_one_out": loo}}}  # fmt: skip
    assert any("leave-one-out" in p for p in assess(cv)["problems"])


def test_a_length_scale_below_the_grid_spacing_is_a_failed_fit():
    """The jkr preset's plain fit (issue 25): xi1 length scale 0.012 on a 5-level axis (spacing
    0.25 of the unit cube), so the GP knew nothing between the grid's columns, while the k-fold
    CV, whose folds keep the columns, looked fine."""
    from study.surrogate.validation import design_spacing

    g = np.linspace(0, 1, 5)
    U = np.array([[a, b, c] for a in g for b in g for c in np.linspace(0, 1, 4)])
    sp = design_spacing(U, ["xi1", "xi2", "mu"])
    assert sp == pytest.approx({"xi1": 0.25, "xi2": 0.25, "mu": 1 / 3}, rel=1e-12)
    cv = {"folds": 5, "n_points": len(U), "targets": {}, "design_spacing": sp,
          "hyperparameters": {"log_pull_off_force": {"at_bound": [],
                                                     "length_scales": [0.012, 0.8, 0.6]}}}  # fmt: skip
    problems = assess(cv)["problems"]
    assert any("length scale of xi1 0.012 is below" in p for p in problems)
    cv["hyperparameters"]["log_pull_off_force"]["length_scales"] = [0.1, 0.8, 0.6]
    assert not any("length scale" in p for p in assess(cv)["problems"])


def test_a_lower_bound_the_design_resolves_is_no_collapse():
    """A length scale on a lower bound of 0.1 with the runs 0.25 apart (the physics-informed
    GPs' bound, above a fifth of the spacing) is said as a missed goal, not a failed fit;
    the same sign with the length scale at 0.012 (the collapsed plain fit of the jkr preset)
    stays a failed fit."""
    t = {"rmse": 0.01, "rmse_over_std": 0.05, "coverage95": 0.95, "max_abs_z": 2.5}

    def cv(ls):
        return {
            "folds": 5,
            "n_points": 100,
            "targets": {"log_pull_off_force": t},
            "design_spacing": {"xi1": 0.25, "xi2": 0.25, "mu": 0.33},
            "hyperparameters": {
                "log_pull_off_force": {
                    "at_bound": ["k1__k2__length_scale[0] (lower)"],
                    "length_scales": [ls, 0.5, 1.0],
                }
            },
        }

    q = assess(cv(0.1))
    assert q["verdict"] == "misses goals" and not q["problems"]
    assert any("xi1 at its lower bound (rougher" in m for m in q["misses"])
    q = assess(cv(0.012))
    assert q["verdict"] == "poor"
    assert any("xi1 at its lower bound (each run" in p for p in q["problems"])
