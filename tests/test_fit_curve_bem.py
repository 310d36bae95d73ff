"""The BEM path of ``fit_curve`` beyond w and E*: the compliant stage's walk on a rigid run
(checked against ``run_point`` with a stage spring), the stage compliance and the contact radius
fitted through the BEM (round trips on records made by the solver, in SI, with 1% load noise)."""

from __future__ import annotations

import numpy as np
import pytest

from solver.params import seed_case
from solver.run import run_point
from study.fit_curve.bem import compliant_path
from study.fit_curve.fit import fit_curve
from study.fit_curve.model import Geometry
from study.fit_curve.synthetic import bem_record

#: An AFM-like sphere and sample (R = 1 um, w = 0.1 J/m^2, E* = 1 GPa), at mu = 2: the range
#: matters, the closed form cannot explain it and the BEM is the model.
R, W, E, MU = 1e-6, 0.1, 1e9, 2.0
NOISE = 0.01
EPS = (R * W**2 / (E**2 * MU**3)) ** (1.0 / 3.0)


@pytest.mark.parametrize("ripple", [(0.0, 0.0), "A2"])
def test_compliant_walk_is_run_point_with_a_stage_spring(ripple):
    """The rigid run's states mapped to the stage position ``Delta + F / K`` and walked as a
    compliant stage walks them are the states ``run_point`` visits with the spring K = 1 (a
    soft stage: its stretch at the pull-off ~0.6 c_r^2 / R): every state farther than 2e-3
    from a jump to rounding (measured <= 3e-14: both are the same displacement-controlled
    states), the jumps where the spring's run has them to 2e-3 (measured <= 7e-4: the fold lies
    between the rigid run's samples, which the spring's run bisects)."""
    xi1, xi2 = (seed_case("A2").xi1, seed_case("A2").xi2) if ripple == "A2" else ripple
    scene = {"xi1": xi1, "xi2": xi2, "mu": MU, "delta_max": 1.0}
    rigid, soft = run_point(scene), run_point(scene, {"stiffness": 1.0})
    assert rigid.converged and soft.converged
    for d, up in (("approach", True), ("retraction", False)):
        rb, sb = getattr(rigid, d), getattr(soft, d)
        s, F, _ = compliant_path(rb.delta, rb.force, rb.contact_radius, 1.0, up)
        xs, fs = (s, F) if up else (s[::-1], F[::-1])
        stage, force = np.asarray(sb.stage), np.asarray(sb.force)
        jumps = np.array([j.stage for j in soft.jumps if j.direction == d])
        walked = s[np.nonzero(np.diff(s) == 0.0)[0]]
        assert walked.size == jumps.size and np.all(np.abs(walked - jumps) < 2e-3)
        far = np.min(np.abs(stage[:, None] - jumps[None, :]), axis=1) > 2e-3
        assert np.max(np.abs(np.interp(stage[far], xs, fs) - force[far])) < 1e-10


def _record(stiffness=None, **kw):
    g = Geometry(R, spacing_m=EPS)
    p = g.physical(W, E)
    res = run_point(p.scene(delta_max=1.0), None if stiffness is None else {"stiffness": stiffness})
    m = bem_record(g, W, E, res, z0=5e-9, f0=2e-9, n=150, noise=NOISE, seed=0, **kw)
    return g, p, m


def _close(fit, name, truth, tol):
    p = fit.parameters[name]
    return abs(p["value"] / truth - 1.0) < tol and p["low"] <= truth <= p["high"]


@pytest.mark.slow
def test_bem_free_compliance_round_trip():
    """A record made by ``run_point`` with a soft stage (K = 2 in 3 pi R w / (c_r^2 / R):
    1/K = 4.2e-3 m/N), fitted through the BEM with the compliance free from 0: w and E* to 1%
    (measured -0.07%, -0.03%), 1/K to 3% (measured +0.4%, interval +-2.1%), each inside its
    interval (21 BEM runs, ~13 s); the rigid stage's fit of the same record misses E* by more."""
    _, p, m = _record(stiffness=2.0)
    s_true = 0.5 * p.delta_unit_m / p.force_unit_n
    fit = fit_curve(m, radius_m=R, spacing_m=EPS, free_compliance=True, model="bem")
    assert fit.model == "bem" and fit.converged
    assert _close(fit, "w", W, 0.01) and _close(fit, "E", E, 0.01)
    assert _close(fit, "compliance", s_true, 0.03)
    assert fit.misfit["misfit_over_noise"] < 1.5
    rigid = fit_curve(m, radius_m=R, spacing_m=EPS, model="bem")
    assert rigid.misfit["misfit_over_noise"] > 2.0


@pytest.mark.slow
def test_bem_contact_radius_column():
    """A BEM record with a microscope's contact radius (1 nm noise against c_r = 89 nm): the
    BEM path reads the column, weighted by the two columns' scatters (measured weight 0.073),
    w and E* to 1% and inside their intervals (measured -0.18%, -0.14%; 31 runs, ~9 s)."""
    _, _, m = _record(contact_radius=True, c_noise_m=1e-9)
    fit = fit_curve(m, radius_m=R, spacing_m=EPS, model="bem")
    assert fit.model == "bem" and fit.converged
    assert fit.stages[-1]["contact_radius_weight"] > 0
    assert _close(fit, "w", W, 0.01) and _close(fit, "E", E, 0.01)
