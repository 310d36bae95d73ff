"""A predictor that carries the contact edge along: the gap profile translates with the edge.

Units contract: gap-equation units (``rho`` in sqrt(R eps), ``H`` and ``D`` in eps).

On the JKR side the edge crosses a cohesive zone (``0.7455 mu^-3/2``) in ``dD ~ 2 / mu``, so a
continuation step that the fold scale allows moves it by a few cohesive zones.  The tangent
predictor ``H + dD dH/dD`` is then useless where the edge sweeps (the gap of a node the edge
passes is a step in D, not a line), Newton starts far away, and steps are refused.  Near an edge
the profile is a travelling wave, ``H(rho, D) ~ Phi(rho - rho_e(D))`` plus a slowly varying part,
so the predictor here shifts the profile by the edge's own motion ``s = v dD`` and adds the rate
that is not translation:

    H_pred(rho) = H(rho - s) + dD [dH/dD + v dH/drho](rho - s),     v = -(dH/dD) / (dH/drho)

with ``v`` measured where the gap crosses :data:`H_MID` (the middle of the cohesive zone) and
``s(rho)`` the edge's shift tapered linearly to zero over a width of many cohesive zones (at most
half the edge's radius, or half the way to the next edge).  With two earlier edge positions of
the branch the shift is the parabola through the three (the edge accelerates towards a fold:
near the smooth sphere's pull-off at mu = 10 its velocity grows by 10% per step); the rate that
is not translation stays the tangent's, so the first-order agreement with the tangent predictor
holds either way.  Where the edge recedes (moves towards smaller gaps, into the contact) the
taper is centred on the edge's new place, so the edge's own profile moves whole; where it
advances it is centred on the old place, and the profile's front lags by the taper's slope.
Measured at mu = 10 on the smooth sphere: with the history kept across remeshes and the taper
centred on the receding edge, Newton's iterations per step fell from 10 to 7; centred on an
advancing edge too, it put nodes ahead of the edge into the law's softening range without the
elastic support they have at equilibrium, and 1081 of 1855 Newton starts were indefinite (a
lagging front is not).  On a translating profile the error is
that of the taper and of the slopes at the crossing, a few hundredths of the tangent
predictor's (tests/test_jkr_side.py); Newton corrects either.  The method: docs/jkr-side.md.
"""

from __future__ import annotations

import numpy as np

#: The edge is located where the gap crosses this (eps): inside the cohesive zone, H = 1 to ~3.
H_MID = 2.0

#: The predictor carries an edge's profile along over this many cohesive zones (the taper's
#: ``width`` below; solver.run sets it): the translating region is many zones wide; at mu = 10,
#: 8 zones left the taper's slope in the cohesive zone (the profile predicted a tenth of eps
#: off) and the contact's radius over 2 (about 110 zones) took 20% more time than 20 zones.
TRANSPORT_ZONES = 20.0


def edge_velocities(rho: np.ndarray, h: np.ndarray, hdot: np.ndarray) -> list[tuple[float, float]]:
    """``(rho_e, v)`` for every crossing of :data:`H_MID` between neighbouring nodes, with the edge
    velocity ``v = -(dH/dD) / (dH/drho)`` there (linear interpolation between the two nodes).

    Examples
    --------
    >>> rho = np.array([0.0, 1.0])
    >>> edge_velocities(rho, np.array([1.0, 3.0]), np.array([-1.0, -1.0]))
    [(0.5, 0.5)]
    """
    s = np.sign(h - H_MID)
    out = []
    for i in np.flatnonzero(s[:-1] * s[1:] < 0):
        dh = h[i + 1] - h[i]
        dr = rho[i + 1] - rho[i]
        f = (H_MID - h[i]) / dh
        hd = hdot[i] + f * (hdot[i + 1] - hdot[i])
        out.append((float(rho[i] + f * dr), float(-hd * dr / dh)))
    return out


def edge_positions(rho: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Radii where the gap crosses :data:`H_MID` (linear interpolation).

    Examples
    --------
    >>> edge_positions(np.array([0.0, 1.0, 2.0]), np.array([1.0, 3.0, 5.0]))
    array([0.5])
    """
    s = np.sign(h - H_MID)
    i = np.flatnonzero(s[:-1] * s[1:] < 0)
    return rho[i] + (H_MID - h[i]) / (h[i + 1] - h[i]) * (rho[i + 1] - rho[i])


def predict_gap(
    rho: np.ndarray,
    h: np.ndarray,
    hdot: np.ndarray,
    step: float,
    width: float,
    history: list[tuple[float, np.ndarray]] = (),
) -> np.ndarray:
    """The gap predicted ``step`` in D ahead (module docstring).

    Parameters
    ----------
    rho, h : ndarray
        Nodes and the gap of the current state.
    hdot : ndarray
        ``dH/dD`` of the current state (``-1 - du/dD`` from the tangent).
    step : float
        The step in D.
    width : float
        The largest distance from an edge over which its shift tapers to zero.
    history : list of (float, ndarray)
        ``(D_k - D, edge positions of state k)`` (:func:`edge_positions` on that state's own
        mesh) for up to two earlier states on the branch.  The edge's instantaneous velocity is
        modulated by where the edge sits between nodes (a few per cent on the fine mesh, enough
        to misplace the steep profile by a tenth of eps); its positions are smooth.

    Examples
    --------
    >>> rho = np.linspace(0.0, 4.0, 9)
    >>> h = 3.0 + rho**2 / 2  # out of contact: no edge to carry
    >>> hdot = -np.ones_like(h)  # a rigid approach: the gap closes with D
    >>> np.allclose(predict_gap(rho, h, hdot, 0.1, 1.0), h - 0.1)
    True
    """
    edges = edge_velocities(rho, h, hdot)
    if not edges:
        return h + step * hdot
    past = [(db, e) for db, e in history if e.size == len(edges) and db != 0.0]
    shift = np.zeros_like(rho)
    vshift = np.zeros_like(rho)  # the tangent's edge velocity, tapered as the shift
    pos = [e for e, _ in edges]
    dh_drho = np.gradient(h, rho)
    for k, (rho_e, v) in enumerate(edges):
        # Within a distance small against the contact the field translates with the edge (its
        # shape there, the opening ~ distance^3/2, has no other length); on the contact's own
        # scale it does not, so the shift tapers off over ``width``, at most half the edge
        # radius or half the way to the next edge.
        w = min(width, 0.5 * rho_e)
        if k > 0:
            w = min(w, 0.5 * (rho_e - pos[k - 1]))
        if k + 1 < len(pos):
            w = min(w, 0.5 * (pos[k + 1] - rho_e))
        if w <= 0.0:
            continue
        if len(past) == 2 and past[0][0] != past[1][0]:
            (d1, e1), (d2, e2) = past
            s = _parabola(d1, e1[k] - rho_e, d2, e2[k] - rho_e, step)
        else:
            s = v * step
        s = float(np.clip(s, -0.25 * w, 0.25 * w))
        receding = s * float(np.interp(rho_e, rho, dh_drho)) < 0.0
        centre, v_rate = rho_e, v
        if receding:
            # The edge's own profile moves whole: the taper centred on its new place, and the
            # rate that is not translation, dH/dD + v dH/drho, made to vanish on that profile by
            # measuring its v with the same slope (the secant v above, the discrete crossing's
            # velocity, differs by a few per cent on the fine mesh, which the steep profile turns
            # into a tenth of eps).
            centre = rho_e + s
            v_rate = -float(np.interp(rho_e, rho, hdot)) / float(np.interp(rho_e, rho, dh_drho))
        shift += s * np.clip(1.0 - np.abs(rho - centre) / w, 0.0, 1.0)
        vshift += v_rate * np.clip(1.0 - np.abs(rho - rho_e) / w, 0.0, 1.0)
    moving = hdot + vshift * dh_drho  # the rate that is not the tangent's translation
    x = np.clip(rho - shift, rho[0], rho[-1])
    return np.interp(x, rho, h) + step * np.interp(x, rho, moving)


def _parabola(x1: float, y1: float, x2: float, y2: float, x: float) -> float:
    """The parabola through ``(0, 0)``, ``(x1, y1)`` and ``(x2, y2)`` at ``x`` (Lagrange form)."""
    return y1 * x * (x - x2) / (x1 * (x1 - x2)) + y2 * x * (x - x1) / (x2 * (x2 - x1))
