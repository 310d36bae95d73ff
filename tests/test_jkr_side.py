"""The JKR side (large Tabor parameter): the moving mesh, the transport predictor and the physics
they must reproduce.

The references are independent of the setting under test: the uniform mesh (the validated
discretization of mu <= 2.2, another mesh entirely), a run refined 2x, the zero-range limits (JKR's
1/2 and the JKR loop 0.2043 at delta_max = 1, Guduru's 0.6618 for A2's ripple), closed-form
profiles for the predictor and synthetic power laws for the extrapolation.
"""

from __future__ import annotations

import math
from dataclasses import replace
from itertools import pairwise

import numpy as np
import pytest

from solver import status
from solver.params import Scene, seed_case
from solver.path.adaptive_mesh import (
    FITS,
    H_HI,
    H_LO,
    OUTSIDE,
    REMESH,
    SET_ELEMENTS,
    SETTLE_SET_ELEMENTS,
    MeshPlan,
    refinement_set,
)
from solver.path.transport import TRANSPORT_ZONES, edge_positions, predict_gap
from solver.reference import analytic_cycle, guduru_pull_off_load_control
from solver.run import run_point
from solver.settings import Settings, elements_per_zone
from solver.substrate.axisym import radial_mesh
from solver.system.axisym import AxisymSystem
from solver.units import cohesive_zone
from study.jkr_limit import extrapolate_mu

A2 = seed_case("A2")
#: The zero-range JKR cycle at delta_max = 1 (analytic_cycle of the smooth sphere).
JKR_LOOP = analytic_cycle(0.0, 0.0, 1.0).dissipated_energy


def smooth(mu: float, **kw):
    return run_point(Scene(0.0, 0.0, mu), Settings(**kw))


def ripple(mu: float, **kw):
    return run_point(Scene(A2.xi1, A2.xi2, mu), Settings(**kw))


# --- the mesh ---------------------------------------------------------------------------------
PLAN = MeshPlan(
    h_fine=0.005, h_cap=0.2, grading=0.1, margin=0.1, trigger=0.03, rho_fine=8.0, rho_max=20.0,
    tail_growth=1.05,
)  # fmt: skip


def test_refinement_set_is_the_cohesive_band_and_edges_narrower_than_an_element():
    rho = np.linspace(0.0, 4.0, 401)
    h = 1.0 + np.clip(rho - 2.0, 0.0, None) ** 1.5 * 20.0  # contact to rho = 2, then opening
    (lo, hi), *rest = refinement_set(rho, h)
    band = rho[(h > H_LO) & (h < H_HI)]
    assert not rest
    # the interval holds every node of the band, extended by one node on each side
    assert lo <= band.min() and hi >= band.max()
    assert hi - lo <= band.max() - band.min() + 2 * 0.01 + 1e-12
    # a jump of the gap across the band between two neighbours is an edge too
    coarse = np.array([0.0, 1.0, 2.0, 3.0])
    assert refinement_set(coarse, np.array([1.0, 1.0, 5.0, 9.0])) == [(0.0, 3.0)]


def test_mesh_is_fine_on_a_lattice_in_the_zone_and_graded_outside():
    edges, zones = PLAN.edges([(5.0, 5.06)])
    h = np.diff(edges)
    ((zlo, zhi, zh),) = zones
    assert zh == PLAN.h_fine and zlo <= 5.0 - PLAN.margin and zhi >= 5.06 + PLAN.margin
    inside = (edges[:-1] >= zlo - 1e-12) & (edges[1:] <= zhi + 1e-12)
    # exactly the fine spacing, on the lattice k h_fine (shared by every mesh of the run)
    assert np.allclose(h[inside], PLAN.h_fine, rtol=1e-9)
    k = edges[(edges >= zlo - 1e-12) & (edges <= zhi + 1e-12)] / PLAN.h_fine
    assert np.allclose(k, np.round(k), atol=1e-6)
    # neighbours differ by at most the grading's 10% (plus the equidistribution's rounding)
    assert np.max(h[1:] / h[:-1]) < 1.0 + 2.5 * PLAN.grading
    assert np.max(h[:-1] / h[1:]) < 1.0 + 2.5 * PLAN.grading
    assert edges[0] == 0.0 and edges[-1] >= PLAN.rho_max
    # far fewer annuli than a uniform mesh at the fine spacing (4000 to rho = 20)
    assert h.size < 300


def test_two_meshes_of_overlapping_zones_share_their_fine_nodes():
    a, _ = PLAN.edges([(5.0, 5.06)])
    b, _ = PLAN.edges([(5.05, 5.11)])
    shared = np.intersect1d(np.round(a / PLAN.h_fine, 6), np.round(b / PLAN.h_fine, 6))
    # the overlap of the two zones, 5.01 .. 5.16 widened: ~30 fine elements in both meshes
    assert shared.size >= 25


def test_a_state_carried_to_shifted_coarse_nodes_has_not_moved_on_a_curved_ripple():
    """The remesh's "moved" must not read a linear interpolant's error as a move: the ripple's
    profile is in the gap where the surface is open and in the displacement where it is in
    contact, and on coarse nodes either interpolated alone exceeds ``REMESH_CLOSE`` in one of the
    two (what made every step near a crest at (50, 0.4, mu = 20) a jump, and interpolating the
    displacement alone tripled the jumps at (20, 0.4, mu = 20))."""
    from types import SimpleNamespace

    from solver.path.remesh import REMESH_CLOSE, _moved
    from solver.surface import initial_gap

    scene = Scene(50.0, 0.4, 20.0)
    # the graded parts' spacing there (0.09), the second mesh's nodes half a spacing off
    rho_a, rho_b = np.arange(0.0, 10.0, 0.09), np.arange(0.045, 10.0, 0.09)

    def states(field, d):
        """The same physical state on both meshes: ``field(rho, g0) -> (u, h)``."""
        out = []
        for rho in (rho_a, rho_b):
            g = initial_gap(scene, rho) - d
            u, h = field(rho, g)
            out.append(SimpleNamespace(rho=rho, u=u, h=h))
        return out

    def smooth_u(rho, g):  # open: a smooth elastic field, the gap carries the ripple
        u = 20.0 / (1.0 + 0.05 * rho**2)
        return u, g - u

    def flat_gap(rho, g):  # in contact: the gap flat, the displacement carries the ripple
        h = 1.0 + 0.01 * rho
        return g - h, h

    for field, d in ((smooth_u, -20.0), (flat_gap, -20.0)):
        old, new = states(field, d)
        assert np.any((old.h > 1.0) & (old.h < 10.0))  # within the comparison's force range
        # the same state: only the smooth field's interpolation error (f'' dr^2 / 8 < 1e-2 eps)
        assert _moved(old, rho_b, new) < 0.1 * REMESH_CLOSE
    # either interpolant alone: the profile's curvature reads as a jump in one regime
    old, new = states(smooth_u, -20.0)
    assert (
        np.max(np.abs(np.interp(rho_a, rho_b, new.h) - old.h) / np.maximum(old.h, 1.0))
        > REMESH_CLOSE
    )
    old, new = states(flat_gap, -20.0)
    by_u = old.h + old.u - np.interp(rho_a, rho_b, new.u)
    assert np.max(np.abs(by_u - old.h) / np.maximum(old.h, 1.0)) > REMESH_CLOSE


def test_the_margin_goes_ahead_of_an_edge_whose_direction_is_known():
    # The edge travels away from its trailing side, so the zone there needs only the trailing
    # margin; the full margin goes ahead.  Exact up to the lattice's rounding (one element).
    plan = replace(PLAN, trailing=0.04)
    band = (5.0, 5.06)
    for lead, ahead_hi in ((1, True), (-1, False)):
        _, ((zlo, zhi, zh),) = plan.edges([band], [lead])
        lo_m, hi_m = band[0] - zlo, zhi - band[1]
        ahead, behind = (hi_m, lo_m) if ahead_hi else (lo_m, hi_m)
        assert ahead == pytest.approx(plan.margin, abs=zh) and behind == pytest.approx(0.04, abs=zh)
        # the new mesh holds its band more than the trigger inside: no remesh right away
        assert plan.fit([(zlo, zhi, zh)], [band]) == FITS
    # the direction comes from the zone the band drifted in: towards the nearer boundary
    _, zones = plan.edges([band])
    assert plan.lead(zones, [(5.08, 5.14)]) == [1] and plan.lead(zones, [(4.92, 4.98)]) == [-1]
    assert plan.lead(zones, [(7.0, 7.06)]) == [0]  # in no zone: symmetric
    # unknown direction (after a jump): the full margin on both sides, as without a trailing one
    (e0, z0), (e1, z1) = plan.edges([band], [0]), PLAN.edges([band])
    assert np.array_equal(e0, e1) and z0 == z1


def test_a_coarsened_zone_is_a_power_of_two_coarser_and_never_beyond_the_cap():
    # (a jump's descent across several meshes runs on these: solver.path.follower.SETTLE_COARSEN)
    _, ((_, _, h4),) = PLAN.edges([(5.0, 5.06)], coarsen=4.0)
    assert h4 == 4.0 * PLAN.h_fine
    _, ((_, _, h_big),) = PLAN.edges([(5.0, 5.06)], coarsen=1e6)
    assert h_big == PLAN.h_cap
    # and the fit asks for the fine spacing again
    _, zones = PLAN.edges([(5.0, 5.06)], coarsen=4.0)
    assert PLAN.fit(zones, [(5.0, 5.06)]) == REMESH


def test_fit_says_when_the_edge_nears_or_leaves_the_fine_zone():
    _, zones = PLAN.edges([(5.0, 5.06)])
    assert PLAN.fit(zones, [(5.0, 5.06)]) == FITS
    assert PLAN.fit(zones, [(5.0, 5.06 + PLAN.margin - 0.5 * PLAN.trigger)]) == REMESH
    assert PLAN.fit(zones, [(5.5, 5.56)]) == OUTSIDE


def test_wide_refinement_intervals_get_a_coarser_zone_first():
    # an edge a jump left on coarse elements: its zone is refined in halvings, not at once
    h_wide = PLAN.zone_spacing(3.0, 4.0)
    assert PLAN.h_fine < h_wide <= 1.0 / 16
    assert math.log2(h_wide / PLAN.h_fine) == round(math.log2(h_wide / PLAN.h_fine))
    _, zones = PLAN.edges([(3.0, 4.0)])
    assert PLAN.fit(zones, [(3.5, 3.53)]) == REMESH  # narrower now: asks for the fine spacing


def test_a_jumps_meshes_lay_wide_bands_on_more_elements_and_still_fit_the_path():
    """The meshes that settle a jump give a wide interval SETTLE_SET_ELEMENTS elements (a power of
    two finer than the path's SET_ELEMENTS: the lattices still nest), and a mesh laid so holds
    the interval as the path's own fit asks (its spacing is no coarser)."""
    h_path = PLAN.zone_spacing(3.0, 4.0)
    h_settle = PLAN.zone_spacing(3.0, 4.0, SETTLE_SET_ELEMENTS)
    assert SETTLE_SET_ELEMENTS > SET_ELEMENTS
    assert h_settle == h_path * SET_ELEMENTS / SETTLE_SET_ELEMENTS  # (both powers of two here)
    assert h_settle <= 1.0 / SETTLE_SET_ELEMENTS
    _, zones = PLAN.edges([(3.0, 4.0)], elements=SETTLE_SET_ELEMENTS)
    assert zones[0][2] == h_settle
    assert PLAN.fit(zones, [(3.0, 4.0)]) == FITS
    # a narrow edge gets the fine spacing either way
    assert PLAN.zone_spacing(5.0, 5.06, SETTLE_SET_ELEMENTS) == PLAN.h_fine


# --- the transport predictor -------------------------------------------------------------------
def test_transport_predictor_carries_a_translating_edge_along():
    # H = Phi(rho - rho_e(D)) with a steep cohesive profile and rho_e = 3 + 0.1 D: the tangent
    # predictor misplaces the profile by its whole rise (~4 eps) over a step of 2 cohesive zones;
    # carrying the profile along leaves the taper's and the finite difference's errors, which the
    # module docstring puts at a few hundredths of that.
    rho = np.linspace(0.0, 6.0, 3001)  # 0.002 spacing, the cohesive zone 0.02 = 10 elements

    def phi(x):
        return 1.0 + 2.0 * (1.0 + np.tanh(x / 0.01))

    def gap(d):
        return phi(rho - (3.0 + 0.1 * d))

    d0, step = 0.0, 0.4  # the edge moves 0.04, two cohesive zones
    hdot = (gap(d0 + 1e-6) - gap(d0 - 1e-6)) / 2e-6
    exact = gap(d0 + step)
    linear = np.max(np.abs(gap(d0) + step * hdot - exact))
    carried = np.max(np.abs(predict_gap(rho, gap(d0), hdot, step, width=2.0) - exact))
    assert linear > 4.0
    assert carried < 0.05 * linear
    # with two earlier positions the shift is the parabola through them (the edge's path)
    hist = [(-0.4, edge_positions(rho, gap(-0.4))), (-0.8, edge_positions(rho, gap(-0.8)))]
    assert np.allclose(hist[0][1], edge_positions(rho, gap(d0)) - 0.04)
    carried2 = np.max(np.abs(predict_gap(rho, gap(d0), hdot, step, 2.0, hist) - exact))
    assert carried2 < 0.05 * linear


@pytest.mark.parametrize("sense", [1.0, -1.0], ids=["advancing", "receding"])
def test_transport_predictor_follows_an_accelerating_edge_with_its_history(sense):
    # rho_e = 3 +- (0.1 D + 0.1 D^2): the edge's velocity grows by 80% over the step, as near a
    # fold.  From the tangent alone the shift is v dD, short by the acceleration's 0.016 (1.6
    # profile widths); the parabola through the two earlier positions is exact for this path.
    # Receding (towards smaller gaps) the taper is centred on the edge's new place and the edge
    # moves whole: its position is then off by the interpolation of the profile between nodes
    # only (~1e-5 here).  Advancing, the taper is centred on the old place and the front lags by
    # the taper's slope, s^2 / w ~ 1.5e-3; both far below the tangent's miss.
    rho = np.linspace(0.0, 6.0, 3001)

    def gap(d):
        return 1.0 + 2.0 * (1.0 + np.tanh((rho - 3.0 - sense * (0.1 * d + 0.1 * d * d)) / 0.01))

    d0, step = 0.0, 0.4
    hdot = (gap(d0 + 1e-6) - gap(d0 - 1e-6)) / 2e-6
    exact = edge_positions(rho, gap(d0 + step))[0]
    hist = [(-0.4, edge_positions(rho, gap(-0.4))), (-0.8, edge_positions(rho, gap(-0.8)))]
    tangent_only = edge_positions(rho, predict_gap(rho, gap(d0), hdot, step, 2.0))[0]
    carried = edge_positions(rho, predict_gap(rho, gap(d0), hdot, step, 2.0, hist))[0]
    assert abs(tangent_only - exact) > 0.012
    assert abs(carried - exact) < (1e-4 if sense < 0 else 3e-3)


# --- the descent's edge moves -------------------------------------------------------------------
def test_the_descents_edge_moves_end_on_the_same_minimum():
    # The smooth sphere at mu = 5 and D = -4, past the jump into contact: the descent from the
    # separated state carries the growing edge along by whole cohesive zones where that lowers
    # the energy (solver.system.axisym.AxisymSystem._translate).  Only energy-lowering moves are
    # kept and the end is Newton's converged, certified minimum, so it is the same minimum the
    # plain descent finds (on this uniform fine mesh the contact state at this D is unique):
    # displacements within ten times the descents' tolerance 1e-9 (both end in Newton's quadratic
    # convergence to the same point: 4e-14 apart when written).  The moves are taken:
    # the descent needs fewer iterations with them (118 without, 40 with, when written).
    mu, d = 5.0, -4.0
    cz = cohesive_zone(mu)
    edges = radial_mesh(cz / 5.0, 4.0, 20.0)
    with_moves = AxisymSystem.build(Scene(0.0, 0.0, mu), edges, TRANSPORT_ZONES * cz)
    plain = AxisymSystem.build(Scene(0.0, 0.0, mu), edges)  # no transport width: no moves
    a = with_moves.minimize(np.zeros(with_moves.n), d, 1e-9, 2000)
    b = plain.minimize(np.zeros(plain.n), d, 1e-9, 2000)
    assert b.force < -0.3  # in contact: the separated state has jumped
    assert np.max(np.abs(a.u - b.u)) < 1e-8
    assert a.energy == pytest.approx(b.energy, rel=1e-12)
    assert a.iterations < b.iterations


# --- the extrapolation ---------------------------------------------------------------------------
def test_extrapolation_recovers_a_power_law_and_refuses_what_it_cannot_fit():
    mus = np.array([3.0, 5.0, 10.0, 20.0])
    e = extrapolate_mu(mus, 0.5 + 0.3 * mus**-1.5)
    assert e.limit == pytest.approx(0.5, abs=1e-12) and e.exponent == pytest.approx(1.5, 1e-9)
    assert e.error < 1e-12  # both triples lie on the same law
    # a law the model does not hold (two powers): the error bar covers the miss
    v = 0.5 + 0.3 * mus**-1.5 + 0.1 * mus**-0.8
    e2 = extrapolate_mu(mus, v)
    assert abs(e2.limit - 0.5) <= 3.0 * e2.error
    with pytest.raises(ValueError, match="at least three"):
        extrapolate_mu([1.0, 2.0], [0.6, 0.55])
    with pytest.raises(ValueError, match="monotonically"):
        extrapolate_mu([1.0, 2.0, 3.0], [0.6, 0.55, 0.58])


# --- the solver on the JKR side ----------------------------------------------------------------
def test_elements_per_cohesive_zone_grow_only_beyond_mu_5():
    assert elements_per_zone(1.0) == elements_per_zone(5.0) == 5.0
    assert 6.0 < elements_per_zone(10.0) < elements_per_zone(20.0) < 9.0


def test_auto_mesh_moves_from_mu_3_and_agrees_with_the_uniform_mesh():
    # Two discretizations of mu = 3: the uniform mesh (fine everywhere the edge goes) and the
    # moving one.  Their F_c agree to the convergence table's 0.1%, W_d to 0.3% (both are within
    # 0.03% and 0.1% of refine = 2 at mu = 4 and 5: docs/solver.md).
    adaptive, uniform = smooth(3.0), smooth(3.0, mesh="uniform")
    assert adaptive.resolution["mesh"] == "adaptive" and uniform.resolution["mesh"] == "uniform"
    assert adaptive.resolution["n_remesh"] > 0
    assert smooth(2.0).resolution["mesh"] == "uniform"
    assert adaptive.converged and uniform.converged
    assert adaptive.pull_off_force == pytest.approx(uniform.pull_off_force, rel=1e-3)
    assert adaptive.dissipated_energy == pytest.approx(uniform.dissipated_energy, rel=3e-3)
    assert len(adaptive.jumps) == len(uniform.jumps) == 2


def test_every_recorded_state_on_the_moving_mesh_is_a_stable_minimum(recorded_min_eigenvalues):
    # Independent of the solver's certificates: the smallest eigenvalue of the dense Hessian of
    # every recorded state, on whichever mesh it was recorded, is positive.
    seen = recorded_min_eigenvalues
    r = smooth(5.0)
    assert r.converged and r.resolution["n_remesh"] > 5 and len(seen) == r.n_steps
    assert min(seen) > 0.0


# slow (issue 31, the default suite's time on 2 cores: 2.5 s); the default suite keeps the JKR
# side's monotone trend and mesh checks
@pytest.mark.slow
def test_jumps_release_the_energy_the_loop_dissipates():
    # Under displacement control the loop area is the energy the jumps released (each jump's drop
    # below its branch's continuation).  Two independent numbers: the trapezoid loop integral of
    # F dDelta and the energies of the states before and after each jump.  They differ by the
    # trapezoid rules' errors (the loop's and the continuation over the smallest step): 0.2%.
    for r in (smooth(2.0), smooth(5.0), ripple(5.0), smooth(10.0)):
        released = sum(j.dissipated_energy for j in r.jumps)
        assert all(j.dissipated_energy > 0.0 for j in r.jumps)
        assert released == pytest.approx(r.dissipated_energy, rel=2e-3)


def test_pull_off_falls_and_loop_grows_monotonically_towards_jkr_fast():
    # F_c(mu) falls towards JKR's 1/2 and W_d(mu) rises towards the zero-range loop, neither
    # reaching it (the finite range always adds to F_c and takes from the loop); the steps between
    # neighbouring mu (>= 1e-3 in F_c, >= 4e-3 in W_d) are ten times the discretization error.
    runs = [smooth(mu) for mu in (2.0, 3.0, 5.0, 7.0)]
    fc = [r.pull_off_force for r in runs]
    wd = [r.dissipated_energy for r in runs]
    assert all(r.converged for r in runs)
    assert all(a > b for a, b in pairwise(fc)) and fc[-1] > 0.5
    assert all(a < b for a, b in pairwise(wd)) and wd[-1] < JKR_LOOP


def test_coarse_mesh_on_the_jkr_side_says_its_dissipation_is_mesh_made():
    # Three elements per cohesive zone at mu = 5: the edge snaps over elements at a third of the
    # schedule's steps (lattice trapping; W_d 0.1-0.3% off refine 2), above the warning's share
    # of a tenth; the result says so.  The automatic mesh (2 snaps in 142 steps) does not.
    coarse = smooth(5.0, d_rho=cohesive_zone(5.0) / 3.0)
    assert coarse.resolution["n_snaps"] > 0.2 * coarse.resolution["n_schedule"]
    assert status.MESH_ARTEFACTS in coarse.warning_codes, coarse.warnings
    auto = smooth(5.0)
    assert auto.resolution["n_snaps"] < 10
    assert status.MESH_ARTEFACTS not in auto.warning_codes, auto.warnings


def test_mu_beyond_the_supported_range_is_refused_by_name():
    with pytest.raises(ValueError, match=r"mu = 25 is outside the allowed range \(0, 20\]"):
        Scene(0.0, 0.0, 25.0)


# --- slow: the whole range --------------------------------------------------------------------
MUS = (1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 20.0)


@pytest.fixture(scope="module")
def smooth_runs():
    return {mu: smooth(mu) for mu in MUS}


@pytest.fixture(scope="module")
def ripple_runs():
    return {mu: ripple(mu) for mu in (3.0, 5.0, 10.0, 20.0)}


@pytest.mark.slow
def test_smooth_sphere_approaches_jkr_monotonically_up_to_mu_20(smooth_runs):
    fc = [smooth_runs[m].pull_off_force for m in MUS]
    wd = [smooth_runs[m].dissipated_energy for m in MUS]
    assert all(smooth_runs[m].converged for m in MUS)
    assert all(a > b for a, b in pairwise(fc)) and fc[-1] > 0.5
    assert all(a < b for a, b in pairwise(wd)) and wd[-1] < JKR_LOOP
    # and it gets close: at mu = 20 within 0.3% of JKR's 1/2 and 30% of the zero-range loop
    assert fc[-1] == pytest.approx(0.5, rel=3e-3)
    assert wd[-1] > 0.7 * JKR_LOOP
    # the extrapolation in mu lands on JKR (the check of the method the ripple relies on)
    e = extrapolate_mu(MUS[-4:], fc[-4:])
    assert e.limit == pytest.approx(0.5, rel=1e-2) and abs(e.limit - 0.5) <= max(3 * e.error, 1e-3)


@pytest.mark.slow
def test_a2_ripple_approaches_guduru_as_mu_grows(ripple_runs):
    # Guduru's solution holds for A2's ripple at every mu (condition (12) depends on xi1, xi2
    # only); the BEM's F_c approaches its load-controlled pull-off 0.6618 from above, and the
    # extrapolation in mu lands within 1% of it (the issue's criterion).
    mus = sorted(ripple_runs)
    fc = [ripple_runs[m].pull_off_force for m in mus]
    guduru = guduru_pull_off_load_control(A2.xi1, A2.xi2)
    assert all(a > b for a, b in pairwise(fc)) and fc[-1] > guduru
    e = extrapolate_mu(mus, fc)
    assert e.limit == pytest.approx(guduru, rel=1e-2)


@pytest.mark.slow
@pytest.mark.parametrize("mu", [10.0, 20.0])
@pytest.mark.parametrize("scene", ["smooth", "A2 ripple"])
def test_jkr_side_within_the_issue_precision_of_refine_2(mu, scene):
    # F_c within 0.3% and W_d within 3% of a run refined 2x (half the spacing and the step, a
    # larger domain), the issue's criteria; measured up to 0.06% and 0.12% (convergence.py).
    run = smooth if scene == "smooth" else ripple
    a, b = run(mu), run(mu, refine=2.0)
    assert a.converged and b.converged
    assert a.pull_off_force == pytest.approx(b.pull_off_force, rel=3e-3)
    assert a.dissipated_energy == pytest.approx(b.dissipated_energy, rel=3e-2)
    # Every recorded jump released energy (a change of mesh that released none is counted as a
    # mesh artefact instead), and together they released the loop's area: within the two
    # trapezoid rules' errors, 0.5% (measured 0.16% smooth, 0.10% A2 at mu = 20).
    assert all(j.dissipated_energy > 0.0 for j in a.jumps)
    released = sum(j.dissipated_energy for j in a.jumps)
    assert released == pytest.approx(a.dissipated_energy, rel=5e-3)


def test_a_state_carried_onto_a_refused_steps_mesh_is_the_same_state():
    """A step refused after a rebuild leaves the bisection on the rebuilt mesh
    (:meth:`solver.path.remesh.Remesher.carry`): the step's start, solved there, must be the same
    physical state (within ``REMESH_CLOSE``, on that very mesh, its energy offset the two
    discretizations' difference, 2e-4 here against the loop's 0.13), and one whose edge the
    mesh's fine zones miss is refused."""
    from solver.path.remesh import REMESH_CLOSE, Remesher
    from solver.settings import Settings

    scene, s = Scene(0.0, 0.0, 10.0), Settings()
    res = s.resolve(scene)
    transport = TRANSPORT_ZONES * res.cohesive_zone
    make = lambda e: AxisymSystem.build(scene, e, transport)  # noqa: E731
    edges, zone = res.start_edges()
    system = make(edges)
    remesher = Remesher(res.mesh_plan(), make, zone, s.tol, s.max_iter, s.max_descent_iter)
    st = system.minimize(np.zeros(system.n), 0.0, s.tol, s.max_descent_iter)  # in contact
    for _ in range(16):  # as the follower settles a state: meshes until one resolves it
        if remesher.fit(system, st) == FITS:
            break
        out = remesher.rebuild(system, st, after_jump=True)
        remesher.accept(out)
        system, st = out.system, out.state
    assert remesher.fit(system, st) == FITS
    ahead = system.newton(st.u, st.d + 0.05, s.tol, s.max_iter)  # a later state of the branch
    out = remesher.rebuild(system, ahead, after_jump=False)
    back = remesher.carry(out, st)
    assert back is not None and back.system is out.system and back.state.d == st.d
    assert back.moved <= REMESH_CLOSE
    assert abs(back.energy_offset) < 1e-3
    # the same solve judged against fine zones that miss its edge: not resolved there, refused
    elsewhere = replace(out, zone=[(lo + 1.0, hi + 1.0, h) for lo, hi, h in out.zone])
    assert remesher.carry(elsewhere, st) is None
