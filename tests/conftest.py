"""Shared fixtures.

Imported before any test module (and before the doctests of ``solver/``, collected after
``tests/``): the thread variables are pinned here, before anything imports numpy or numba, so
that numba reads one NUMBA_NUM_THREADS for the whole process.  Set later (by the first module that
pins the environment), a doctest compiling a kernel afterwards saw 2 at numba's import and 1 at
its threads' launch, and numba refused ("Cannot set NUMBA_NUM_THREADS to a different value once
the threads have been launched").
"""

from __future__ import annotations

import pytest

from solver.threads import pin_environment

pin_environment()


@pytest.fixture(scope="session")
def dask_client():
    """A real LocalCluster of 2 single-threaded worker processes (threads pinned as in a sweep)."""
    from study.sweep import close_client, start_client

    client, cluster = start_client(workers=2)
    yield client
    close_client(client, cluster)


_RUNS: dict = {}


@pytest.fixture(scope="session")
def bem_run():
    """``bem_run(scene, **settings)``: ``run_point`` once per (scene, settings) in the session, so
    that the slow checks of one scene (mu = 5 at refine 2 takes minutes) share their runs."""
    from solver.run import run_point
    from solver.settings import Settings

    def run(scene, **kw):
        key = (repr(scene), tuple(sorted(kw.items())))
        if key not in _RUNS:
            _RUNS[key] = run_point(scene, Settings(**kw))
        return _RUNS[key]

    return run


@pytest.fixture
def recorded_min_eigenvalues(monkeypatch):
    """The smallest eigenvalue of the dense Hessian ``S + diag(A P')`` of every state the path
    follower records from now on in this test (on whichever mesh it is recorded): a check of the
    solver's stability certificates that shares nothing with them."""
    import numpy as np

    import solver.path.follower as path

    seen: list[float] = []
    orig = path.PathFollower._record

    def record(self, track, st, direction):
        seen.append(float(np.linalg.eigvalsh(self.sys.hessian(st.dp))[0]))
        return orig(self, track, st, direction)

    monkeypatch.setattr(path.PathFollower, "_record", record)
    return seen


# --- the surrogate's toy data (tests/test_surrogate*.py, test_phase*.py) ------------------------
# An analytic toy with the store's variables: legitimate for properties of the GP (interpolation,
# round trip, coverage, where adaptive picks go), not for numbers of the physics.  Imported as
# ``from conftest import toy_dataset, ...``; imports inside the functions keep collection light.

TOY_BOUNDS = {"xi1": (0.5, 30.0), "xi2": (-1.0, 1.0), "mu": (0.5, 6.0)}


def toy_smooth(mu):
    """A smooth-sphere pull-off with the right limits (DMT 2/3 at small mu, JKR 1/2 at large)."""
    import numpy as np

    return 0.5 + np.exp(-np.asarray(mu, dtype=float)) / 6.0


def toy_s(xi1, xi2, mu):
    """Regime variable with the solver's smooth-sphere limit ``s(xi1, 0, mu) = 0`` (zero amplitude
    is the smooth sphere) and a second boundary branch, curved in (xi1, xi2) and moving with mu."""
    import numpy as np

    xi2 = np.asarray(xi2, dtype=float)
    return 0.8 * np.tanh(xi2 * (1.2 - np.log10(xi1) + 0.2 * np.log(mu) + 0.5 * xi2))


def toy(xi1, xi2, mu):
    import numpy as np

    fc = toy_smooth(mu) * np.exp(toy_s(xi1, xi2, mu))
    # exact zeros below mu = 1, as hysteresis-free points of the solver have
    wd = 0.3 * np.maximum(0.0, np.asarray(mu) - 1.0) ** 2 * (1.0 + np.asarray(xi2) ** 2)
    return fc, wd


def toy_points(n: int, seed: int = 0):
    import math

    import numpy as np
    from scipy.stats import qmc

    u = qmc.Sobol(3, seed=seed).random_base2(math.ceil(math.log2(n)))[:n]
    (a1, b1), (a2, b2), (a3, b3) = TOY_BOUNDS.values()
    return np.column_stack(
        [
            10 ** (np.log10(a1) + u[:, 0] * np.log10(b1 / a1)),
            a2 + u[:, 1] * (b2 - a2),
            10 ** (np.log10(a3) + u[:, 2] * np.log10(b3 / a3)),
        ]
    )


def toy_dataset(X, n_failed: int = 0, n_unconverged: int = 0):
    """A Dataset shaped like ``study.store.open_store(path, grid=False)``."""
    import numpy as np
    import xarray as xr

    n = len(X)
    fc, wd = toy(X[:, 0], X[:, 1], X[:, 2])
    status = np.array(["done"] * n, dtype="<U7")
    conv = np.ones(n, bool)
    status[:n_failed] = "failed"
    fc[:n_failed] = np.nan
    wd[:n_failed] = np.nan
    conv[n_failed : n_failed + n_unconverged] = False
    smu = np.geomspace(0.3, 10.0, 12)
    return xr.Dataset(
        {
            "pull_off_force": ("point", fc),
            "dissipated_energy": ("point", wd),
            "pull_off_smooth": ("point", toy_smooth(X[:, 2])),
            "strengthening_ratio": ("point", fc / toy_smooth(X[:, 2])),
            "status": ("point", status),
            "converged": ("point", conv),
            "smooth_pull_off_force": ("smooth", toy_smooth(smu)),
            "smooth_status": ("smooth", np.array(["done"] * len(smu))),
        },
        coords={
            "xi1": ("point", X[:, 0]),
            "xi2": ("point", X[:, 1]),
            "mu": ("point", X[:, 2]),
            "smooth_mu": ("smooth", smu),
        },
    )


def query_points(n=200, seed=5, pad=0.0):
    """Random points in (and with ``pad`` > 0 partly outside) the toy box."""
    import numpy as np

    rng = np.random.default_rng(seed)
    (a1, b1), (a2, b2), (a3, b3) = TOY_BOUNDS.values()
    return (
        10 ** rng.uniform(np.log10(a1) - pad, np.log10(b1) + pad, n),
        rng.uniform(a2 - pad, b2 + pad, n),
        10 ** rng.uniform(np.log10(a3) - pad, np.log10(b3) + pad, n),
    )


@pytest.fixture(scope="session")
def toy_model():
    """The surrogate of 72 toy points, 3 failed and 2 unconverged among them (excluded)."""
    from study.surrogate import fit_dataset

    X = toy_points(72)
    # Two restarts instead of the default five keep the suite fast; the properties the tests
    # check hold at any optimum.
    return fit_dataset(toy_dataset(X, n_failed=3, n_unconverged=2), cv_folds=4, n_restarts=2)


@pytest.fixture(scope="session")
def toy_model_file(toy_model, tmp_path_factory):
    """``toy_model`` saved as a model file."""
    path = tmp_path_factory.mktemp("model") / "toy.json"
    toy_model.save(path)
    return path
