"""Cost of ``fit_curve``: the closed-form fit (goal: under 30 s on 2 cores) and the BEM fit
(goal: under 10 minutes), each against one forward evaluation of its model in the same run.

Run: ``python benchmarks/bench_fit_curve.py [--no-bem] [--coverage]`` (~2 min with the BEM case;
``--coverage`` adds ~1 min: how often the 95% intervals cover the truth over 20 noisy JKR records
and 10 of A2's ripple; ``--fine`` ~1 min: Guduru fits of ripples with 6, 13 and 27 jumps; ``--jkr-side`` ~2.5 min: the
intervals' coverage over 10 BEM records at mu = 10 and 20, with and without the closed form's
finite-range correction).

Cases (synthetic records in SI, 150 rows each way, 1% load noise, study.fit_curve.synthetic):

* ``jkr``: the smooth sphere's BEM cycle at mu = 10 (R = 1 um, w = 0.1 J/m^2, E* = 1 GPa);
  baseline: one analytic cycle (JKR) of its scene;
* ``a2``: Guduru's cycle on the seed's case A2's ripple (R = 1 mm, w = 0.05 J/m^2, E* = 1 MPa);
  baseline: one analytic cycle of the ripple;
* ``a4``: the BEM cycle of the seed's case A4 at mu = 1.6 (the closed form fails; the fit goes
  to the BEM); baseline: one ``run_point`` of the true scene.

Each line: the fit's wall time, the baseline's, their ratio, the errors of w and E*, the model
used and (BEM) the number of BEM runs.
"""

from __future__ import annotations

import argparse
import math
import time

from _common import machine

from solver.params import seed_case
from solver.reference import analytic_cycle
from solver.run import run_point
from study.fit_curve.fit import fit_curve
from study.fit_curve.model import Geometry
from study.fit_curve.synthetic import bem_record, closed_form_record, ripple_geometry

R_AFM, W_AFM, E_AFM = 1e-6, 0.1, 1e9


def _eps(mu: float) -> float:
    return (R_AFM * W_AFM**2 / (E_AFM**2 * mu**3)) ** (1.0 / 3.0)


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def case_jkr():
    geom = Geometry(R_AFM, spacing_m=_eps(10.0))
    p = geom.physical(W_AFM, E_AFM)
    res = run_point(p.scene(delta_max=1.0))
    m = bem_record(geom, W_AFM, E_AFM, res, z0=5e-9, n=150, noise=0.01, seed=0)
    _, base = _timed(lambda: analytic_cycle(0.0, 0.0, 1.0))
    fit, t = _timed(lambda: fit_curve(m, radius_m=R_AFM, spacing_m=geom.spacing_m))
    return "jkr", fit, t, base, W_AFM, E_AFM


def case_a2():
    s = seed_case("A2")
    geom = ripple_geometry(s.xi1, s.xi2, 1e-3, 0.05, 1e6)
    m = closed_form_record(geom, w=0.05, e=1e6, z0=1e-6, f0=1e-5, n=150, noise=0.01, seed=0)
    _, base = _timed(lambda: analytic_cycle(s.xi1, s.xi2, 1.0))
    kw = dict(radius_m=1e-3, amplitude_m=geom.amplitude_m, wavelength_m=geom.wavelength_m)
    fit, t = _timed(lambda: fit_curve(m, **kw))
    return "a2", fit, t, base, 0.05, 1e6


def case_a4():
    s = seed_case("A4")
    eps = _eps(s.mu)
    geom = ripple_geometry(s.xi1, s.xi2, R_AFM, W_AFM, E_AFM, spacing_m=eps)
    scene = geom.physical(W_AFM, E_AFM).scene(delta_max=1.0)
    res, base = _timed(lambda: run_point(scene))
    m = bem_record(geom, W_AFM, E_AFM, res, z0=5e-9, n=150, noise=0.01, seed=0)
    kw = dict(radius_m=R_AFM, amplitude_m=geom.amplitude_m, wavelength_m=geom.wavelength_m)
    fit, t = _timed(lambda: fit_curve(m, spacing_m=eps, **kw))
    return "a4", fit, t, base, W_AFM, E_AFM


def coverage() -> None:
    """How often the 95% intervals cover the truth, and the largest errors, over replicates."""
    s = seed_case("A2")
    a2 = ripple_geometry(s.xi1, s.xi2, 1e-3, 0.05, 1e6)
    for name, geom, n, seed0, kw in (
        ("jkr", Geometry(1e-3), 20, 100, dict(z0=1e-6, n=120)),
        ("a2", a2, 10, 200, dict(z0=1e-6, f0=1e-5, n=150)),
    ):
        hits, worst = {"w": 0, "E": 0}, {"w": 0.0, "E": 0.0}
        for seed in range(seed0, seed0 + n):
            m = closed_form_record(geom, w=0.05, e=1e6, noise=0.01, seed=seed, **kw)
            fit = fit_curve(
                m, radius_m=1e-3, amplitude_m=geom.amplitude_m, wavelength_m=geom.wavelength_m
            )
            for k, t in (("w", 0.05), ("E", 1e6)):
                p = fit.parameters[k]
                hits[k] += p["low"] <= t <= p["high"]
                worst[k] = max(worst[k], abs(p["value"] / t - 1.0))
        print(
            f"coverage {name}: w {hits['w']}/{n}, E* {hits['E']}/{n}; largest errors "
            f"w {100 * worst['w']:.2f}%, E* {100 * worst['E']:.2f}%"
        )


def jkr_side() -> None:
    """The JKR side made by the BEM (mu = 10, 20): coverage and errors over 10 seeds, with the
    closed form's finite-range bias removed (study.fit_curve.finite_range) and, from the same
    fits, without it (the value plus the bias the BEM measured, its interval moved back)."""
    for mu in (10.0, 20.0):
        geom = Geometry(R_AFM, spacing_m=_eps(mu))
        res = run_point(geom.physical(W_AFM, E_AFM).scene(delta_max=1.0))
        hits = {k: [0, 0] for k in ("w", "E")}
        worst = {k: [0.0, 0.0] for k in ("w", "E")}
        times = []
        for seed in range(10):
            m = bem_record(geom, W_AFM, E_AFM, res, z0=5e-9, f0=2e-9, n=150, noise=0.01, seed=seed)
            fit, t = _timed(lambda: fit_curve(m, radius_m=R_AFM, spacing_m=geom.spacing_m))  # noqa: B023
            times.append(t)
            bias = fit.stages[-1].get("bias", {})
            for k, truth in (("w", W_AFM), ("E", E_AFM)):
                p = fit.parameters[k]
                for j, back in enumerate((1.0, math.exp(bias.get(k, 0.0)))):
                    hits[k][j] += p["low"] * back <= truth <= p["high"] * back
                    worst[k][j] = max(worst[k][j], abs(p["value"] * back / truth - 1.0))
        print(
            f"jkr side mu = {mu:g}: corrected w {hits['w'][0]}/10, E* {hits['E'][0]}/10, largest "
            f"errors w {100 * worst['w'][0]:.2f}%, E* {100 * worst['E'][0]:.2f}%; zero-range "
            f"alone w {hits['w'][1]}/10, E* {hits['E'][1]}/10, largest errors "
            f"w {100 * worst['w'][1]:.2f}%, E* {100 * worst['E'][1]:.2f}%; fit "
            f"{min(times):.1f}-{max(times):.1f} s"
        )


def fine_ripples() -> None:
    """Guduru fits of ripples with many jumps (A3's, (50, 0.05), (100, 0.02)), model = closed."""
    for xi1, xi2 in ((27.558, 0.0245), (50.0, 0.05), (100.0, 0.02)):
        geom = ripple_geometry(xi1, xi2, 1e-3, 0.05, 1e6)
        m = closed_form_record(geom, w=0.05, e=1e6, z0=1e-6, n=150, noise=0.01, seed=0)
        kw = dict(radius_m=1e-3, amplitude_m=geom.amplitude_m, wavelength_m=geom.wavelength_m)
        fit, t = _timed(lambda: fit_curve(m, model="closed", **kw))  # noqa: B023 (called at once)
        n = analytic_cycle(xi1, xi2, 1.0).n_jumps
        print(
            f"fine ({xi1:g}, {xi2:g}): {t:.1f} s, dw {100 * (fit.value('w') / 0.05 - 1):.2f}%, "
            f"dE* {100 * (fit.value('E') / 1e6 - 1):.2f}%, jumps {len(fit.jumps)} of {n}, misfit "
            f"{fit.misfit['misfit_over_noise']:.2f} x the noise"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-bem", action="store_true", help="skip the BEM case (a4)")
    ap.add_argument("--coverage", action="store_true", help="also the intervals' coverage")
    ap.add_argument("--fine", action="store_true", help="also ripples of many jumps")
    ap.add_argument("--jkr-side", action="store_true", help="also the JKR side's coverage (BEM)")
    args = ap.parse_args()
    print(machine())
    run_point({"xi1": 0.0, "xi2": 0.0, "mu": 1.0})  # the kernels' compilation, not timed
    cases = [case_jkr, case_a2] + ([] if args.no_bem else [case_a4])
    print(
        f"{'case':<5}{'model':>7}{'fit s':>9}{'base s':>9}{'ratio':>9}{'dw %':>8}{'dE %':>8}  stages"
    )
    for case in cases:
        name, fit, t, base, w, e = case()
        stages = "; ".join(
            f"{s['model']} {s['cost_s']:.1f} s"
            + (f" ({s['n_bem_runs']} runs)" if "n_bem_runs" in s else "")
            for s in fit.stages
        )
        print(
            f"{name:<5}{fit.model:>7}{t:>9.2f}{base:>9.3f}{t / base:>9.0f}"
            f"{100 * (fit.value('w') / w - 1):>8.2f}{100 * (fit.value('E') / e - 1):>8.2f}  {stages}"
        )
    if args.coverage:
        coverage()
    if args.fine:
        fine_ripples()
    if args.jkr_side:
        jkr_side()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
