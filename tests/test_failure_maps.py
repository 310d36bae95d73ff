"""Where methods fail (study.failure_maps): the analytic model's validity flag against the BEM's
contact, the BEM's under-resolution flags and refinement map, the surrogate's extrapolation flag.

Units: F_c in 3 pi R w, W_d in 3 pi w c_r^2; contact fraction 1 = full contact.  Each tolerance
says why; measured values (2 cores, one thread per run) are quoted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver import status
from solver.params import Scene, seed_case
from solver.run import run_point
from solver.settings import Settings
from study import failure_maps as fm
from study.plots.failure_maps import plot_analytic_map, plot_surrogate_holdout

COARSE = Settings(refine=0.5)


# --- (a) the analytic model ---------------------------------------------------------------------


def test_guduru_flagged_invalid_where_bem_contact_is_partial():
    # A4 fails (12) and (13); the BEM's contact at delta_max covers ~36% of the disc (ring
    # contact in the troughs); 0.9 (FULL_CONTACT) is far above that and below full discs (>= 0.97).
    v = fm.analytic_verdict(seed_case("A4"), COARSE)
    assert v.contact_fraction < 0.6
    assert v.partial and not v.valid and v.consistent
    # ... and the invalid model is badly wrong there (measured 354%; coarse BEM error ~0.5%).
    assert v.rel_error > 1.0


def test_guduru_flagged_valid_where_bem_contact_is_full():
    # A2 satisfies (12): one contact disc; the radial mesh reads >= 0.97 for a full disc.
    v = fm.analytic_verdict(seed_case("A2"), COARSE)
    assert v.contact_fraction > 0.95
    assert v.valid and not v.partial and v.consistent
    # Full contact: Guduru within 5% (measured 3.4%, the LJ range at mu = 1).
    assert v.rel_error < 0.05


@pytest.mark.xfail(
    strict=True,
    reason="known limitation: condition (13) holds (xi1 xi2^2 = 2.7 < 3.08) but the LJ contact at "
    "mu = 1.2 is partial (fraction 0.47) and Guduru is 290% off; guduru_validity is too permissive",
)
def test_guduru_flag_agrees_with_bem_near_the_jump_limit():
    v = fm.analytic_verdict(Scene(30.0, 0.3, 1.2), COARSE)
    assert v.partial  # the BEM's verdict (this part holds)
    assert v.consistent  # fails today: Guduru's flag says valid


@pytest.mark.parametrize(
    "scene, applies",
    [
        (seed_case("A2"), True),  # monotonic gap, full contact: Guduru within 5%
        (seed_case("A4"), False),  # neither condition, ring contact
        (Scene(30.0, 0.3, 1.2), False),  # (13) holds, yet the LJ contact is partial
    ],
)
def test_tool_flags_guduru_outside_validity_where_the_bem_shows_partial_contact(scene, applies):
    v = fm.analytic_verdict(scene, COARSE)
    assert v.guduru_applies is applies
    assert v.guduru_applies == (not v.partial)  # partial BEM contact always flags Guduru
    assert ("OUTSIDE" in v.message) is (not applies)


def test_analytic_map_small_grid(tmp_path):
    # 2 x 2 corners of the default map: one valid full-contact ripple, one A4-like ring contact.
    m = fm.analytic_error_map(mu=1.6, xi1=(6.0, 50.0), xi2=(0.05, 0.45), settings=COARSE)
    assert m.rel_error.shape == (2, 2)
    assert np.all(np.isfinite(m.fc_bem))
    # (xi1, xi2) = (6, 0.05): monotonic gap, full contact, small error (measured 4.7%; the
    # coarse BEM and the LJ range account for it, so 10%).
    assert m.valid[0, 0] and not m.partial[0, 0] and m.rel_error[0, 0] < 0.10
    # (50, 0.45): neither condition; partial contact; error measured ~300%.
    assert not m.valid[1, 1] and m.partial[1, 1] and m.rel_error[1, 1] > 1.0
    path = tmp_path / "a.png"
    plot_analytic_map(m, path=path)
    assert path.stat().st_size > 10_000


# --- (b) the BEM's resolution -------------------------------------------------------------------


def test_coarse_mesh_at_mu_1_is_flagged_under_resolved():
    # d_rho = 0.5 against a cohesive zone of 0.746 at mu = 1 (limit: a third, 0.249).  (Named
    # apart from test_bem_ripples' check at mu = 3, which had the same name.)
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(d_rho=0.5))
    assert status.UNDER_RESOLVED_ZONE in r.warning_codes, r.warnings


def test_under_resolved_ripple_of_a4_is_flagged():
    # A4's wavelength is 0.29 sqrt(R eps): d_rho = 0.06 gives < 8 elements per wavelength.
    r = run_point(seed_case("A4"), Settings(d_rho=0.06))
    assert status.UNDER_RESOLVED_RIPPLE in r.warning_codes, r.warnings


def test_automatic_settings_not_flagged():
    r = run_point(seed_case("A2"), Settings())
    assert not fm.UNDER_RESOLVED & set(r.warning_codes), r.warnings


def test_predicted_size_matches_run():
    # The prediction reproduces run_point's mesh and schedule exactly (same functions).
    sc = Scene(10.0, 0.1, 1.5)
    r = run_point(sc, Settings(refine=0.5))
    assert fm.predicted_size(sc, Settings(refine=0.5)) == (
        r.resolution["n_nodes"],
        r.resolution["n_schedule"],
    )


def test_refinement_map_tiny():
    # 1 mu x 2 xi1 at refine 0.5 / 1 / 2 (a few seconds).
    m = fm.refinement_map(mu=(1.0,), xi1=(5.0, 20.0), xi2=0.1)
    # The automatic settings are converged here: refine 1 vs 2 within 0.2% (the resolution's
    # design target, measured 0.03%).
    assert np.all(m.change(1.0) < 2e-3)
    assert not m.needs_refinement(1.0).any()
    # Coarser is worse (or equal within the reference's own noise, 1e-4).
    assert np.all(m.change(0.5) + 1e-4 >= m.change(1.0))
    # A cost model is fitted to all six runs and reproduces them within its rms error.  Its
    # exponent's sign is not asserted: runs of 0.05-0.3 s are dominated by fixed costs, the
    # process's first ones by its warm-up (this test alone in a fresh process read p = -0.32
    # and, beside a CI run, -0.06; it passed p > 0 inside the whole suite); the power law's fit
    # on exact times is fit_cost_model's doctest.
    assert m.cost is not None and m.cost.n_fit == 6
    assert m.cost.a > 0 and math.isfinite(m.cost.p)
    assert m.cost.rms_log_error < math.log(3.0)
    assert "cost model" in m.table()


def test_cost_model_refuses_too_few_runs():
    with pytest.raises(ValueError, match="at least 3"):
        fm.fit_cost_model([10, 20], [5, 5], [1.0, 1.0], [0.1, 0.2])


def test_predicted_cost_refused_mesh_is_inf():
    cost = fm.CostModel(a=1e-4, p=1.0, q=1.0, n_fit=3, rms_log_error=0.0)
    assert fm.predicted_cost(Scene(0.0, 0.0, 1.0), Settings(max_nodes=10), cost) == math.inf


# --- (c) the surrogate --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_surrogate():
    """A surrogate fitted to 12 coarse BEM runs (xi1 in [2, 8], xi2 in [0, 0.2], mu in [1, 1.5])."""
    from study.surrogate import fit_arrays

    X = np.array([[x1, x2, mu] for x1 in (2.0, 4.0, 8.0) for x2 in (0.0, 0.2) for mu in (1.0, 1.5)])
    runs = [run_point(Scene(*x), COARSE) for x in X]
    fc = np.array([r.pull_off_force for r in runs])
    smooth = {"mu": [1.0, 1.5], "pull_off_force": [fc[0], fc[1]]}  # xi2 = 0 rows at xi1 = 2
    return fit_arrays(X, fc, [r.dissipated_energy for r in runs], smooth, n_restarts=1, cv_folds=0)


def test_surrogate_extrapolation_flagged(small_surrogate):
    # xi1 = 40 lies far outside the training box [2, 8]: the prediction must say so.
    p = small_surrogate.predict(40.0, 0.1, 1.2)
    assert bool(np.all(p.extrapolated))
    p_in = small_surrogate.predict(3.0, 0.1, 1.2)
    assert not bool(np.any(p_in.extrapolated))


def test_surrogate_holdout_zscores(small_surrogate):
    scenes = [Scene(3.0, 0.1, 1.2), Scene(6.0, 0.15, 1.3), Scene(40.0, 0.1, 1.2)]
    h = fm.surrogate_holdout(small_surrogate, scenes, COARSE)
    assert h.z.shape == (3,) and np.all(np.isfinite(h.z))
    assert list(h.extrapolated) == [False, False, True]
    # 12 points cannot resolve F_c's folds in xi1 (errors measured 14% and 22% inside the box),
    # but a calibrated GP knows it: its std (~17%) covers the error, z measured -0.76 and +1.49.
    # |z| < 3 is the 99.7% band of a calibrated Gaussian.
    assert np.all(np.abs(h.z[:2]) < 3.0)
    assert 0.0 <= h.coverage() <= 1.0
    ax = plot_surrogate_holdout(h)
    assert ax.get_title().startswith("(c)")
