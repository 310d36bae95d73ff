"""The refusals and warnings of a measured curve before any fit: one line each, naming the row or
the column.

Units contract: SI, as :mod:`study.fit_curve.data`; ``radius_m`` in metres.

Refused (``ValueError`` with a :class:`~solver.status.Flag`): a stage that moves back within the
approach or the retraction, too few points on either, a retraction that ends still in contact.
Warned (returned flags): loads whose adhesive dip implies a work of adhesion no surface has for
the stated sphere, the mark of a load column in the wrong unit. NaN rows are refused where the
rows are read (:mod:`study.fit_curve.data`).
"""

from __future__ import annotations

import math

import numpy as np

from solver.status import FIT_LOAD_SCALE, FIT_NO_DETACHMENT, FIT_NON_MONOTONE, FIT_TOO_FEW, Flag
from study.fit_curve.data import Measurement

__all__ = [
    "MIN_APPROACH",
    "MIN_RETRACTION",
    "MISFIT_LIMIT",
    "NOISE_FLOOR",
    "W_PLAUSIBLE",
    "baseline",
    "check",
    "contact_rows",
    "noise_level",
]

#: Fewest retraction points a fit takes: the retraction carries the pull-off and the detachment,
#: which fix w; with fewer than this the branches it crosses are sampled by a point or two.
MIN_RETRACTION = 10
#: Fewest approach points (the separated stretch fixes the load offset, the jump-in the zero).
MIN_APPROACH = 5
#: Works of adhesion (J/m^2) of real surfaces: van der Waals solids ~0.01-0.1, clean metals up to
#: a few; a dip that implies w outside this range is taken as a load in the wrong unit.
W_PLAUSIBLE = (1e-4, 10.0)
#: The retraction has detached when its last loads lie within this fraction of the load range
#: from the approach's separated baseline (1% load noise is ~0.01 of the range).
DETACH_TOL = 0.05
#: The closed form cannot explain a record whose rms misfit exceeds the noise by this factor
#: (where it holds, the rms misfit of a fit is the noise: 0.95-1.04 of it measured on synthetic
#: records, docs/fit-curve.md).
MISFIT_LIMIT = 2.0
#: The noise taken is at least this share of the load range (a noise-free record would
#: otherwise send every fit with a rounding-level misfit to the BEM).
NOISE_FLOOR = 1e-3
#: A row is in contact once the approach's load has left the separated baseline by this share of
#: the load range, and until the retraction's load last leaves it (between, the load may cross
#: the baseline without the contact ending). A zero-range jump-in lands at 4/9 of JKR's
#: 3 pi R w, about a third of a cycle to Delta = 1's range; 1% noise is 0.01.
CONTACT_SHARE = 0.05


def baseline(m: Measurement) -> tuple[float, float]:
    """``(load, spread)`` of the separated start of the approach: the median and the standard
    deviation of its first tenth (at least 3 rows), in newtons.

    Examples
    --------
    >>> from study.fit_curve.data import from_arrays
    >>> baseline(from_arrays([0, 1, 2, 3, 2, 1], [1.0, 1.0, 1.0, 5.0, 2.0, 1.0]))
    (1.0, 0.0)
    """
    n = max(3, m.n_approach // 10)
    head = m.f[: min(n, m.n_approach)]
    return float(np.median(head)), float(np.std(head))


def noise_level(m: Measurement) -> float:
    """The record's load noise (N), read without a model: the rms of the successive differences
    of the separated rows (before the jump-in, after the detachment) over sqrt 2, at least
    :data:`NOISE_FLOOR` of the load range.

    Examples
    --------
    >>> from study.fit_curve.data import from_arrays
    >>> rng = np.random.default_rng(0)
    >>> z = np.r_[np.linspace(0, 1, 200), np.linspace(1, 0, 200)[1:]]
    >>> f = np.where(np.abs(z - 0.7) < 0.2, 10.0, 0.0) + 0.1 * rng.standard_normal(z.size)
    >>> bool(0.08 < noise_level(from_arrays(z, f)) < 0.12)  # the 0.1 put in
    True
    """
    # the approach's rows before the record's contact: their successive differences, which a
    # slow trend (the finite-range attraction before the jump-in) leaves alone
    # and the retraction's after the detachment
    on = np.nonzero(contact_rows(m))[0]
    steps = []
    if on.size:
        steps = [np.diff(m.f[: on[0]]), np.diff(m.f[on[-1] + 1 :])]
    d = np.concatenate([x for x in steps if x.size] or [np.zeros(0)])
    spread = float(np.sqrt(np.mean(d**2) / 2.0)) if d.size >= 3 else 0.0
    return max(spread, NOISE_FLOOR * float(np.ptp(m.f)))


def contact_rows(m: Measurement) -> np.ndarray:
    """Which rows the record itself shows in contact (:data:`CONTACT_SHARE`).

    Examples
    --------
    >>> from study.fit_curve.data import from_arrays
    >>> contact_rows(from_arrays([0, 1, 2, 3, 2, 1, 0], [0.0, 0.0, -1.0, 5.0, 0.0, -2.0, 0.0])).tolist()
    [False, False, True, True, True, True, False]
    """
    f0, _ = baseline(m)
    off = np.abs(m.f - f0) > CONTACT_SHARE * float(np.ptp(m.f))
    out = np.zeros(m.z.size, dtype=bool)
    a = np.nonzero(off[m.approach_slice])[0]
    if a.size:
        out[a[0] : m.n_approach] = True
    r = np.nonzero(off[m.retraction_slice])[0]
    if r.size:
        out[m.n_approach : m.n_approach + r[-1] + 1] = True
    return out


def _monotone(m: Measurement) -> None:
    for sl, sign, what in (
        (m.approach_slice, 1, "approach"),
        (m.retraction_slice, -1, "retraction"),
    ):
        z = m.z[sl]
        back = np.nonzero(sign * np.diff(z) < 0)[0]
        if back.size:
            i = sl.start + int(back[0]) + 1
            raise ValueError(
                Flag(
                    FIT_NON_MONOTONE,
                    f"{m.where(i)}: the stage moves back during the {what} "
                    f"({m.z[i - 1]:.6g} m to {m.z[i]:.6g} m); one approach then one retraction, "
                    "each in one direction, is what a fit reads",
                )
            )


def check(m: Measurement, radius_m: float) -> list[Flag]:
    """Refuse a record no fit can read honestly; the warnings of one it can.

    Raises
    ------
    ValueError
        The first refusal met (module docstring); its message names the line or the column.

    Examples
    --------
    >>> from study.fit_curve.data import from_arrays
    >>> z = np.r_[np.linspace(0, 1e-6, 20), np.linspace(1e-6, 0, 20)[1:]]
    >>> f = np.r_[np.zeros(10), np.linspace(0, 1e-3, 10), np.linspace(1e-3, -1e-4, 9), np.zeros(10)]
    >>> check(from_arrays(z, f), radius_m=1e-3)
    []
    >>> check(from_arrays(z[:25], f[:25]), radius_m=1e-3)
    Traceback (most recent call last):
        ...
    ValueError: the retraction has 5 points (row 21 to row 25 of arrays); a fit needs at least 10
    """
    if m.n_approach < MIN_APPROACH:
        raise ValueError(
            Flag(
                FIT_TOO_FEW,
                f"the approach has {m.n_approach} points (to {m.where(m.n_approach - 1)}); "
                f"a fit needs at least {MIN_APPROACH}",
            )
        )
    n_ret = m.z.size - m.n_approach
    if n_ret < MIN_RETRACTION:
        span = (
            f"{m.row_word} {m.line[m.n_approach]} to {m.where(m.z.size - 1)}" if n_ret else "none"
        )
        raise ValueError(
            Flag(
                FIT_TOO_FEW,
                f"the retraction has {n_ret} points ({span}); a fit needs at least "
                f"{MIN_RETRACTION}",
            )
        )
    _monotone(m)
    f0, _ = baseline(m)
    span = float(np.ptp(m.f))
    tail = m.f[-3:]
    end = float(np.median(tail))
    if span > 0 and abs(end - f0) > DETACH_TOL * span:
        raise ValueError(
            Flag(
                FIT_NO_DETACHMENT,
                f"no detachment: the retraction ends ({m.where(m.z.size - 1)}) "
                f"at a load of {end:.4g} N, {abs(end - f0) / span:.0%} of the load range from the "
                f"separated baseline {f0:.4g} N; the record stops before the sphere came off",
            )
        )
    flags: list[Flag] = []
    dip = f0 - float(np.min(m.f[m.retraction_slice]))
    w_est = 2.0 * dip / (3.0 * math.pi * radius_m)  # JKR: the dip is (3/2) pi R w
    lo, hi = W_PLAUSIBLE
    col = m.columns.get("load", "load")
    if dip > 0 and not lo <= w_est <= hi:
        hint = (
            "too large (is it in mN, not N?)" if w_est > hi else "too small (is it in N, not mN?)"
        )
        flags.append(
            Flag(
                FIT_LOAD_SCALE,
                f"column '{col}': the adhesive dip of {dip:.4g} N implies "
                f"w ~ {w_est:.3g} J/m^2 for R = {radius_m:g} m, outside the {lo:g}-{hi:g} J/m^2 "
                f"of real surfaces: the load looks {hint}",
            )
        )
    return flags
