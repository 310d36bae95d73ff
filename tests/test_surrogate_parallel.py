"""The fit's independent pieces on a process pool (study.surrogate.parallel): the same numbers as
in one process, bit for bit, and the pool really is other processes."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from study.surrogate import parallel, prior_fit, validation
from study.surrogate.inputs import InputSpec
from study.surrogate.parallel import JOBS_ENV, fit_jobs, run_pieces


def test_pooled_pieces_run_in_other_processes():
    # the guard of the speed-up: with the pool switched off every piece would report this pid
    pids = run_pieces(os.getpid, [(), (), ()], pooled=True, jobs=2)
    assert os.getpid() not in pids
    assert run_pieces(os.getpid, [(), ()], pooled=False, jobs=2) == [os.getpid()] * 2


def _toy(n=16):
    rng = np.random.default_rng(3)
    U = rng.uniform(size=(n, 3))
    fc = 0.6 * np.exp(0.3 * np.sin(3 * U[:, 0]) * U[:, 1])
    Y = {
        "log_pull_off_force": np.log(fc),
        "asinh_dissipated_energy": np.asinh(U[:, 1] ** 2 + 0.1 * U[:, 2]),
        "s": np.log(fc / 0.6),
    }
    # a prior for two targets: offset and a one-column basis that explains part of the data
    basis = 0.3 * np.sin(3 * U[:, 0]) * U[:, 1]
    priors = {
        "log_pull_off_force": (np.full(n, math.log(0.6)), basis[:, None]),
        "s": (np.zeros(n), basis[:, None]),
    }
    return U, Y, fc, priors


# slow: the pool's workers import scikit-learn and the solver first (~5 s on 2 cores); the
# default suite keeps the pool's guard above
@pytest.mark.slow
def test_pooled_cross_validation_is_the_serial_one(monkeypatch):
    # fixed seeds in every piece: the pool changes where a fit runs, never what it computes, so
    # the reports are equal exactly (no tolerance)
    U, Y, fc, priors = _toy()
    args = (U, Y, fc, np.full(len(U), math.log(0.6)), np.zeros(len(U), bool))
    kw = {"folds": 2, "n_restarts": 0, "seed": 0, "priors": priors}
    monkeypatch.setenv(JOBS_ENV, "1")
    serial = validation.cross_validate(*args, **kw)
    monkeypatch.setenv(JOBS_ENV, "2")
    monkeypatch.setattr(validation, "PARALLEL_MIN_POINTS", 0)
    pooled = validation.cross_validate(*args, **kw)
    assert pooled == serial


# slow: the pool's workers import scikit-learn and the solver first (~5 s on 2 cores); the
# default suite keeps the pool's guard above
@pytest.mark.slow
def test_pooled_prior_table_is_the_serial_one(monkeypatch):
    specs = [
        InputSpec("xi1", "log10", math.log10(2), math.log10(8)),
        InputSpec("xi2", "linear", -0.2, 0.2),
        InputSpec("mu", "linear", 1.0, 2.0),
    ]
    monkeypatch.setenv(JOBS_ENV, "1")
    serial = prior_fit.build_prior(specs, 1.0, nodes=(6, 3))
    monkeypatch.setenv(JOBS_ENV, "2")
    monkeypatch.setattr(prior_fit, "PARALLEL_MIN_NODES", 0)
    pooled = prior_fit.build_prior(specs, 1.0, nodes=(6, 3))
    assert pooled == serial
    assert any(any(row) for row in pooled["valid"])  # the table holds Guduru values, not only 0


@pytest.mark.parametrize("raw", ["0", "-2", "two"])
def test_a_bad_job_count_is_refused_naming_the_variable(monkeypatch, raw):
    monkeypatch.setenv(JOBS_ENV, raw)
    with pytest.raises(ValueError, match=f"{JOBS_ENV}.*whole number of processes >= 1"):
        fit_jobs()


def test_the_job_count_defaults_to_this_process_cpus(monkeypatch):
    monkeypatch.delenv(JOBS_ENV, raising=False)
    assert parallel.fit_jobs() == len(os.sched_getaffinity(0))


# slow: as above (the pool's start-up), and two prior fits
@pytest.mark.slow
def test_a_pooled_fit_writes_the_serial_model(monkeypatch, tmp_path):
    # the whole fit_arrays path (the kept GPs in a thread beside the pooled folds, the prior's
    # coefficients joined afterwards): the model files are equal but for their creation time
    import json

    from study.surrogate import fit as fit_mod
    from study.surrogate import fit_arrays

    rng = np.random.default_rng(5)
    X = np.column_stack(
        [10 ** rng.uniform(0.3, 0.9, 20), rng.uniform(-0.2, 0.2, 20), rng.uniform(1.0, 2.0, 20)]
    )
    fc = 0.55 * np.exp(0.5 * X[:, 1] * np.sin(X[:, 0]))
    wd = 0.02 + X[:, 1] ** 2
    table = {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.6]}
    kw = {"n_restarts": 0, "cv_folds": 3, "prior": "guduru", "prior_nodes": (9, 5)}
    texts = []
    for jobs, floor in (("1", 10**9), ("2", 0)):
        monkeypatch.setenv(JOBS_ENV, jobs)
        monkeypatch.setattr(fit_mod, "PARALLEL_MIN_POINTS", floor)
        monkeypatch.setattr(validation, "PARALLEL_MIN_POINTS", floor)
        path = fit_arrays(X, fc, wd, table, **kw).save(tmp_path / f"m{jobs}.json")
        text = json.loads(path.read_text())
        text["provenance"].pop("created", None)
        texts.append(text)
    assert texts[0] == texts[1]
