"""Synthetic records in SI made by the solver: the tests', the benchmark's and the example's data.

Units contract: SI out (:mod:`study.fit_curve.data`); depths in Guduru's ``c_r^2 / R``.

Two makers: :func:`closed_form_record` samples Guduru's displacement-controlled cycle
(:func:`solver.reference.analytic_cycle`, zero range) and :func:`bem_record` a BEM run's cycle
(:func:`solver.run.run_point`, finite range), each at evenly spaced stage positions, down and back
up, with Gaussian load noise of ``noise`` times the largest load magnitude (1% noise: ``0.01``).
"""

from __future__ import annotations

import numpy as np

from solver.result import Result
from study.fit_curve.data import Measurement, from_arrays
from study.fit_curve.model import Geometry

__all__ = ["bem_record", "closed_form_record", "sample_cycle"]


def sample_cycle(app, ret, start: float, top: float, n: int):
    """``(level, F, C)`` at ``n`` even stage positions from ``start`` to ``top`` (approach) and
    back (retraction), interpolated on the two paths (``delta``, ``force``, ``c``; a path's
    positions beyond its ends hold it separated: F = C = 0).

    Examples
    --------
    >>> from solver.reference import analytic_cycle
    >>> cy = analytic_cycle(0.0, 0.0)
    >>> lv, F, C = sample_cycle(cy.approach, cy.retraction, -0.6, 1.0, 50)
    >>> lv.size, float(F[0]), float(F[-1])
    (99, 0.0, 0.0)
    """
    up = np.linspace(start, top, n)
    down = up[::-1][1:]

    def on(path, lv, ascending):
        d, f, c = (np.asarray(x, dtype=float) for x in (path.delta, path.force, path.c))
        if not ascending:
            d, f, c = d[::-1], f[::-1], c[::-1]
        return (np.interp(lv, d, f, left=0.0, right=f[-1]), np.interp(lv, d, c, left=0.0))

    fa, ca = on(app, up, True)
    fr, cr = on(ret, down, False)
    return np.concatenate([up, down]), np.concatenate([fa, fr]), np.concatenate([ca, cr])


def _record(geom, w, e, z0, f0, lv, F, C, noise, seed, contact_radius, source, c_noise=0.0):
    p = geom.physical(w, e)
    f = F * p.force_unit_n
    rng = np.random.default_rng(seed)
    f = f + noise * float(np.max(np.abs(f))) * rng.standard_normal(f.size) + f0
    z = z0 + lv * p.delta_unit_m
    c = None
    if contact_radius:
        # a microscope's radius: its noise on the rows in contact, none off the surface
        c = C * p.c_r_m + np.where(C > 0, c_noise * rng.standard_normal(C.size), 0.0)
    return from_arrays(z, f, c, source=source)


def closed_form_record(
    geom: Geometry,
    w: float,
    e: float,
    z0: float = 0.0,
    f0: float = 0.0,
    n: int = 200,
    depth: float = 1.0,
    noise: float = 0.0,
    seed: int = 0,
    compliance: float = 0.0,
    contact_radius: bool = False,
    c_noise_m: float = 0.0,
) -> Measurement:
    """A record of Guduru's zero-range cycle (JKR for a smooth ``geom``) to ``depth``
    (``c_r^2 / R``), ``n`` rows each way, starting 0.2 below the detachment; with
    ``contact_radius`` a contact-radius column (Gaussian noise ``c_noise_m``, metres).

    Examples
    --------
    >>> m = closed_form_record(Geometry(1e-3), w=0.05, e=1e6)
    >>> round(float(-m.f.min() / (3 * np.pi * 1e-3 * 0.05)), 3)  # JKR: the dip is (1/2) 3 pi R w
    0.5
    """
    from solver.reference import analytic_cycle

    p = geom.physical(w, e)
    kappa = compliance * p.force_unit_n / p.delta_unit_m
    cy = analytic_cycle(p.xi1, p.xi2, depth, compliance=kappa)
    lv, F, C = sample_cycle(cy.approach, cy.retraction, cy.detach_delta - 0.2, depth, n)
    # the stage position of the spring's stretch is in the cycle's levels already
    return _record(
        geom, w, e, z0, f0, lv, F, C, noise, seed, contact_radius, "closed form", c_noise_m
    )


def bem_record(
    geom: Geometry,
    w: float,
    e: float,
    result: Result,
    z0: float = 0.0,
    f0: float = 0.0,
    n: int = 200,
    noise: float = 0.0,
    seed: int = 0,
    contact_radius: bool = False,
    c_noise_m: float = 0.0,
) -> Measurement:
    """A record of a BEM run's cycle (``result`` of the scene of ``geom`` at ``(w, E*)``), ``n``
    rows each way from 0.2 below its detachment to its deepest approach (the stage's positions
    where the run had a stage spring); with ``contact_radius`` a contact-radius column (Gaussian
    noise ``c_noise_m``, metres).

    Examples
    --------
    >>> from solver.run import run_point
    >>> g = Geometry(1e-6, spacing_m=(1e-6 * 0.1**2 / 1e9**2) ** (1 / 3))  # mu = 1
    >>> r = run_point(g.physical(0.1, 1e9).scene())
    >>> m = bem_record(g, 0.1, 1e9, r, n=50)
    >>> m.z.size, bool(np.isclose(-m.f.min(), r.pull_off_force * 3 * np.pi * 1e-6 * 0.1, rtol=0.05))
    (99, True)
    """
    app, ret = result.approach, result.retraction

    class _P:  # the BEM's branches as the sampler reads them (C: contact radius in c_r), at
        # the stage's positions where the run had a stage spring
        def __init__(self, b):
            self.delta = b.delta if b.stage is None else b.stage
            self.force, self.c = b.force, b.contact_radius

    a, r = _P(app), _P(ret)
    detach = float(np.min(r.delta[r.c > 0])) if np.any(r.c > 0) else 0.0
    lv, F, C = sample_cycle(a, r, detach - 0.2, float(np.max(a.delta)), n)
    return _record(geom, w, e, z0, f0, lv, F, C, noise, seed, contact_radius, "BEM", c_noise_m)


def ripple_geometry(
    xi1: float, xi2: float, radius_m: float, w: float, e: float, spacing_m: float | None = None
) -> Geometry:
    """The sample (SI) on which a sphere of ``radius_m`` with ``(w, E*)`` sees the ripple
    ``(xi1, xi2)``; ``spacing_m`` (the LJ spacing) as given, else the default.

    Examples
    --------
    >>> g = ripple_geometry(3.267, -0.2178, 1e-3, 0.05, 1e6)
    >>> p = g.physical(0.05, 1e6)
    >>> round(p.xi1, 6), round(p.xi2, 6)
    (3.267, -0.2178)
    """
    c_r = Geometry(radius_m).physical(w, e).c_r_m
    kw = {} if spacing_m is None else {"spacing_m": spacing_m}
    return Geometry(
        radius_m=radius_m,
        amplitude_m=xi2 * 4.0 * c_r**2 / (3.0 * np.pi * radius_m),
        wavelength_m=2.0 * np.pi * c_r / xi1,
        **kw,
    )
