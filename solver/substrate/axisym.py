"""Axisymmetric Boussinesq influence operator on a radial mesh of annuli (the substrate).

Units contract: radii ``rho = r / sqrt(R eps)``; displacement ``u`` in ``eps`` (toward the sphere);
pressure ``P = p / (8 w / 3 eps)``.  Then ``u = C P`` with

    C_ij = (8 mu^(3/2) / (3 pi)) [Gdisc(rho_i, b_(j+1)) - Gdisc(rho_i, b_j)]

where ``Gdisc(r, a)`` is the exact integral of ``1/|x - x'|`` over a disc of radius ``a`` seen from
radius ``r`` (docs/physics.md §1.4), piecewise-constant pressure on annuli ``[b_j, b_(j+1)]`` and
collocation at the annulus midpoints.

Why a dense matrix and not a fast transform: a concentric scene needs at most a few hundred to a
couple of thousand annuli; at that size the dense compliance (and its Cholesky factor ``L``, which
:mod:`solver.system.reduced_hessian` turns into Newton's coordinates) is built once per run in
milliseconds, a mat-vec with it costs microseconds, and what a step costs is the factorization of
the contact zone's block of the Hessian (the stability certificate), which a fast transform would
not lower.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sl
from scipy.special import ellipe, ellipk

from solver.units import FORCE_PER_P


def disc_integral(r: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Integral of dA'/|x - x'| over a uniform disc of radius ``a`` at radius ``r`` (broadcasts).

    Examples
    --------
    >>> round(float(disc_integral(np.array([0.0]), 1.0)[0]), 12) == round(2 * math.pi, 12)  # at the centre: 2 pi a
    True
    """
    r, a = np.broadcast_arrays(np.asarray(r, float), np.asarray(a, float))
    out = np.zeros(r.shape)
    inside = r < a
    outside = r > a
    on = (r == a) & (a > 0)
    m_in = (r[inside] / a[inside]) ** 2
    out[inside] = 4.0 * a[inside] * ellipe(m_in)
    ro, ao = r[outside], a[outside]
    m_out = (ao / ro) ** 2
    out[outside] = 4.0 * ro * (ellipe(m_out) - (1.0 - m_out) * ellipk(m_out))
    out[on] = 4.0 * a[on]
    return out


def radial_mesh(d_rho: float, rho_fine: float, rho_max: float, growth: float = 1.08) -> np.ndarray:
    """Annulus edges: uniform spacing ``d_rho`` to ``rho_fine``, then a geometric tail to ``rho_max``.

    Examples
    --------
    >>> e = radial_mesh(0.1, 1.0, 2.0, 1.05)
    >>> float(e[0]), round(float(e[10]), 12), round(float(e[-1]), 4)  # the tail reaches rho_max
    (0.0, 1.0, 2.0027)
    """
    n_fine = max(1, math.ceil(rho_fine / d_rho))
    edges = list(np.arange(n_fine + 1) * d_rho)
    step = d_rho
    while edges[-1] < rho_max:
        step *= growth
        edges.append(edges[-1] + step)
    return np.asarray(edges)


@dataclass
class AxisymOperator:
    """The discretized half-space: mesh, compliance and stiffness.

    Attributes
    ----------
    edges, rho, area : ndarray
        Annulus edges, collocation radii (midpoints) and areas (``pi (b_(j+1)^2 - b_j^2)``).
    compliance : ndarray
        Symmetrized force compliance ``Cf`` with ``u = Cf (area * P)`` (reciprocity makes the exact
        operator symmetric; symmetrizing the collocation matrix keeps the energy exact).
    chol_upper : ndarray
        Its Cholesky factor ``U`` (``Cf = U^T U``): the solver's coordinates ``z = U^-T u``
        (:mod:`solver.system.reduced_hessian`) come from it.
    stiffness : ndarray
        ``S = Cf^-1``, the elastic energy being ``u^T S u / 2``; formed on first use (the moving
        mesh's systems mostly never need it: the energy and its gradient come from ``U``).
    """

    edges: np.ndarray
    rho: np.ndarray
    area: np.ndarray
    compliance: np.ndarray
    chol_upper: np.ndarray = field(repr=False)
    mu: float

    @classmethod
    def build(cls, edges: np.ndarray, mu: float) -> AxisymOperator:
        edges = np.asarray(edges, float)
        rho = 0.5 * (edges[1:] + edges[:-1])
        area = math.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
        g = disc_integral(rho[:, None], edges[None, :])
        coef = 8.0 * mu**1.5 / (3.0 * math.pi)
        c = coef * (g[:, 1:] - g[:, :-1])
        cf = c / area[None, :]
        cf = 0.5 * (cf + cf.T)
        chol, info = sl.lapack.dpotrf(cf, lower=0, clean=1, overwrite_a=0)
        if info != 0:
            raise RuntimeError(f"compliance matrix not positive definite (dpotrf info={info})")
        return cls(edges=edges, rho=rho, area=area, compliance=cf, chol_upper=chol, mu=mu)

    @cached_property
    def stiffness(self) -> np.ndarray:
        inv, _info = sl.lapack.dpotri(self.chol_upper, lower=0)
        return np.triu(inv) + np.triu(inv, 1).T

    @property
    def n(self) -> int:
        return self.rho.size

    def displacement(self, pressure: np.ndarray) -> np.ndarray:
        """u = C P for a pressure on the annuli."""
        return self.compliance @ (self.area * pressure)

    def force(self, pressure: np.ndarray) -> float:
        """Normalized load F = f / (3 pi R w) = -(8 / 9 pi) sum_j A_j P_j (compressive positive)."""
        return FORCE_PER_P * float(self.area @ pressure)
