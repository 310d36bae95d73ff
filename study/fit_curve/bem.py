"""The BEM's side of a curve fit: its cycles per ratio ``r = w / E*`` (and mu), cached; a cycle
at a record's rows, under a rigid or a compliant stage; and the capped mu of a sample whose
stated spacing puts mu beyond the BEM's range. The fit itself: :mod:`study.fit_curve.bem_fit`.

Units contract: SI at the record (:mod:`study.fit_curve.model`); inside, Guduru units (stage
positions in ``c_r^2 / R``, loads in ``3 pi R w``, contact radii in ``c_r``).

The Tabor parameter. A real sample's mu (hundreds to thousands) lies beyond the BEM's 20; there
the run is made at a capped mu, the smallest of :data:`MU_LADDER` whose pull-off lies within
:data:`MU_TOL` of the JKR-limit extrapolation (:func:`study.jkr_limit.extrapolate_mu`) over the
ladder, and the output says so. A record whose stated spacing puts mu inside the BEM's range is
fitted at that mu.
"""

from __future__ import annotations

import math
import time

import numpy as np

from solver.params import RANGES, Scene
from solver.run import run_point
from solver.status import FIT_MU_MOVING, Flag
from study.fit_curve.data import Measurement
from study.fit_curve.model import Geometry
from study.jkr_limit import extrapolate_mu

__all__ = ["MU_LADDER", "MU_TOL", "Runs", "at_rows", "cap_mu", "compliant_path", "depth_of"]

#: The Tabor parameters tried, in order, when the stated spacing puts mu beyond the BEM's range.
MU_LADDER = (4.0, 6.0, 8.0, 12.0, 16.0, 20.0)
#: A mu "no longer moves" the answer when its pull-off lies within this share of the limit.
MU_TOL = 0.01


def cap_mu(xi1: float, xi2: float, surface: str = "concentric") -> tuple[float, str, list[Flag]]:
    """``(mu, statement, flags)``: the capped mu of a ripple (module docstring), runs included.

    Examples
    --------
    The smooth sphere (four runs, ~5 s): every pull-off from the cap on lies within 1% of the
    extrapolated limit, which is JKR's 1/2 to its error bar (docs/jkr-side.md):

    >>> mu, said, flags = cap_mu(0.0, 0.0)
    >>> mu in MU_LADDER[:4], flags, said.split(":")[0] == f"mu capped at {mu:g}"
    (True, [], True)
    """
    mus, fcs = [], []
    for mu in MU_LADDER:
        r = run_point({"xi1": xi1, "xi2": xi2, "mu": mu, "surface": surface})
        if not r.converged:
            continue
        mus.append(mu)
        fcs.append(r.pull_off_force)
        if len(mus) >= 4:
            ex = extrapolate_mu(mus, fcs)
            ok = [abs(fc - ex.limit) <= MU_TOL * abs(ex.limit) for fc in fcs]
            if ok[-1]:
                # the smallest mu from which on every pull-off lies within the tolerance
                k = len(ok) - 1
                while k > 0 and ok[k - 1]:
                    k -= 1
                said = (
                    f"mu capped at {mus[k]:g}: its pull-off {fcs[k]:.4f} and those above lie "
                    f"within {MU_TOL:.0%} of the JKR-limit extrapolation {ex.limit:.4f} +- "
                    f"{ex.error:.4f} over mu = {', '.join(f'{x:g}' for x in mus)}"
                )
                return mus[k], said, []
    top = mus[-1] if mus else MU_LADDER[-1]
    said = f"mu capped at {top:g}, the BEM's largest; the pull-off still moves with mu there"
    return top, said, [Flag(FIT_MU_MOVING, said)]


class Runs:
    """The BEM cycles of one record's fit, one per ratio r (and mu, where it is free), cached
    (module docstring)."""

    def __init__(self, m: Measurement, geom: Geometry, e_ref: float, depth: float, mu_cap):
        self.m, self.geom, self.e_ref, self.depth, self.mu_cap = m, geom, e_ref, depth, mu_cap
        self.cache: dict[tuple, tuple] = {}
        self.time_s = 0.0

    def scales(self, lnr: float, mu: float | None = None):
        """``(physical scene at w = r E_ref, its mu)``: the ratio's scales; ``mu`` None: the
        stated spacing's (or the cap)."""
        p = self.geom.physical(math.exp(lnr) * self.e_ref, self.e_ref)
        if mu is None:
            mu = p.mu if self.mu_cap is None else self.mu_cap
        return p, mu

    def run(self, lnr: float, mu: float | None = None):
        p, mu = self.scales(lnr, mu)
        key = (round(lnr, 12), round(mu, 12))
        if key not in self.cache:
            t0 = time.perf_counter()
            try:
                scene = Scene(p.xi1, p.xi2, mu, self.depth)
                res = run_point(dict(scene.to_dict(), surface=self.geom.surface))
            except ValueError:
                res = None  # a ratio whose scene lies outside the solver's ranges
            self.time_s += time.perf_counter() - t0
            self.cache[key] = (p, res)
        return self.cache[key]

    def rows(self, lnr: float, mu, z0: float, s_scale: float = 0.0):
        """``(F, C in m)`` of the run at every row (None: no run); ``s_scale`` the stage
        compliance times the load scale (m): the stage walks ``Delta + kappa F``."""
        p, res = self.run(lnr, mu)
        if res is None or not res.converged:
            return None
        F, C = at_rows(self.m, res, (self.m.z - z0) / p.delta_unit_m, s_scale / p.delta_unit_m)
        return F, C * p.c_r_m


def at_rows(
    m: Measurement, res, level: np.ndarray, kappa: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """``(F, C)`` of a BEM cycle ``res`` at the rows' stage positions ``level`` (c_r^2 / R),
    each row on its direction's path (approach or retraction), 0 before the path's start; with
    a stage compliance ``kappa`` (Guduru units) the path the compliant stage walks
    (:func:`compliant_path`).

    Examples
    --------
    >>> from study.fit_curve.data import from_arrays
    >>> r = run_point({"xi1": 0.0, "xi2": 0.0, "mu": 1.0})
    >>> lv = np.array([-5.0, 1.0, -5.0])
    >>> F, C = at_rows(from_arrays(lv, [0.0, 1.0, 0.0]), r, lv)
    >>> float(F[0]), bool(C[1] > 0)  # far off the surface: no load; at the turn: in contact
    (0.0, True)
    """
    F, C = np.empty(level.size), np.empty(level.size)
    for sl, b, up in (
        (m.approach_slice, res.approach, True),
        (m.retraction_slice, res.retraction, False),
    ):
        d, f, c = (np.asarray(x, dtype=float) for x in (b.delta, b.force, b.contact_radius))
        if kappa:
            d, f, c = compliant_path(d, f, c, kappa, up)
        if not up:
            d, f, c = d[::-1], f[::-1], c[::-1]
        F[sl] = np.interp(level[sl], d, f, left=0.0)
        C[sl] = np.interp(level[sl], d, c, left=0.0)
    return F, C


def compliant_path(d, f, c, kappa: float, up: bool):
    """``(stage, F, C)``: the states a stage of compliance ``kappa`` walks along one direction
    of a displacement-controlled path ``(d, f, c)`` (stage position ``d + kappa f``).

    A state stable with the spring is stable under displacement control
    (:mod:`solver.path.loading`), and the stage walks the displacement-controlled branches while
    its position keeps growing (approach) or falling (retraction); where it turns, the state
    jumps at fixed stage position to the path's next state there. So the walk keeps the path's
    states at a new extreme of the stage position and inserts each landing, interpolated on the
    path's segment that crosses the fold's position. Exact where each landing lies on the
    displacement-controlled path (the jump's next branch as that path walks it: the landings of
    a compliant stage lie beyond the rigid one's, checked in ``tests/test_fit_curve_bem.py``
    against ``run_point`` with the stiffness ``1 / kappa``).

    Examples
    --------
    A fold in the stage position: the walk jumps from 2 to the segment (1, 3) at 2:

    >>> s, F, C = compliant_path(np.array([0.0, 2.0, 1.0, 3.0]), np.zeros(4), np.arange(4.0), 0.0, True)
    >>> s.tolist(), C.tolist()
    ([0.0, 2.0, 2.0, 3.0], [0.0, 1.0, 2.5, 3.0])
    """
    s = d + kappa * f
    sign = 1.0 if up else -1.0
    out = [0]
    ext = s[0]
    for i in range(1, s.size):
        if sign * (s[i] - ext) <= 0.0:
            continue
        if i - 1 != out[-1]:
            # the states from out[-1] on were passed by a jump at the fold's stage position:
            # land on the segment (i - 1, i), which crosses it
            t = (ext - s[i - 1]) / (s[i] - s[i - 1])
            out.append((i - 1, t, ext))
        out.append(i)
        ext = s[i]
    ss, ff, cc = [], [], []
    for k in out:
        if isinstance(k, tuple):
            i, t, at = k
            ss.append(at)  # the fold's stage position itself: the jump is at fixed stage
            ff.append(f[i] + t * (f[i + 1] - f[i]))
            cc.append(c[i] + t * (c[i + 1] - c[i]))
        else:
            ss.append(s[k])
            ff.append(f[k])
            cc.append(c[k])
    return np.array(ss), np.array(ff), np.array(cc)


def depth_of(m: Measurement, geom: Geometry, v: dict) -> float:
    """The BEM cycle's depth (c_r^2 / R) that covers the record's deepest row for the values
    ``v``, with room for the fit to move the zero (at least 0.2, at most the solver's largest)."""
    p = geom.physical(v["w"], v["E"])
    hi = RANGES["delta_max"][1]
    return max(min(hi, 1.2 * float(np.max(m.z) - v["z0"]) / p.delta_unit_m + 0.2), 0.2)
