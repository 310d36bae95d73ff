"""Axisymmetric Boussinesq influence operator on a radial mesh of annuli (the substrate).

Units contract: radii ``rho = r / sqrt(R eps)``; displacement ``u`` in ``eps`` (toward the sphere);
pressure ``P = p / (8 w / 3 eps)``.  Then ``u = C P`` with

    C_ij = (8 mu^(3/2) / (3 pi)) [Gdisc(rho_i, b_(j+1)) - Gdisc(rho_i, b_j)]

where ``Gdisc(r, a)`` is the exact integral of ``1/|x - x'|`` over a disc of radius ``a`` seen from
radius ``r`` (docs/physics.md §1.4), piecewise-constant pressure on annuli ``[b_j, b_(j+1)]`` and
collocation at the annulus midpoints.

Why a dense matrix and not a fast transform: a concentric scene needs at most a few hundred to a
few thousand annuli; at that size the dense compliance (and its Cholesky factor ``L``, which
:mod:`solver.system.reduced_hessian` turns into Newton's coordinates) is built once per mesh, a
mat-vec with it costs micro- to milliseconds, and what a step costs is the factorization of the
Hessian (the stability certificate), which a fast transform would not lower.  On large meshes
(many ring contacts on the JKR side) that factorization is the compressed stiffness' instead
(:mod:`solver.system.compressed`), and a new mesh copies the compliance's entries between the
annuli it shares with a recent one (:data:`REUSE_MIN`).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np
import scipy.linalg as sl
from scipy.special import ellipe, ellipk

from solver.units import FORCE_PER_P


def disc_integral(r: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Integral of dA'/|x - x'| over a uniform disc of radius ``a`` at radius ``r`` (broadcasts):
    ``4 a E((r/a)^2)`` inside, ``4 r [E(m) - (1 - m) K(m)]`` with ``m = (a/r)^2`` outside, ``4 a`` on
    the rim (docs/physics.md §1.4).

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


# The compliance is assembled by compiled loops that evaluate E(m) and K(m) themselves, with the
# polynomial approximations of Cephes (S. L. Moshier) that scipy.special's ellipe and ellipk use:
# the same coefficients, the same Horner order and the same libm log, so the same numbers to the
# bit (tested against the ufuncs).  The ufuncs' masks, gathers and temporaries made the n^2
# integrals cost 1.3 s at 3000 annuli against 0.2 s compiled; compiled here (no call into scipy),
# a disc seen from outside takes one logarithm for both integrals.
#: E(m) = P(x) - x log(x) Q(x), x = 1 - m (Cephes ellpe; relative error 2e-16 on [0, 1])
_E_P = np.array([
    1.53552577301013293365e-4, 2.50888492163602060990e-3, 8.68786816565889628429e-3,
    1.07350949056076193403e-2, 7.77395492516787092951e-3, 7.58395289413514708519e-3,
    1.15688436810574127319e-2, 2.18317996015557253103e-2, 5.68051945617860553470e-2,
    4.43147180560990850618e-1, 1.00000000000000000299e0,
])  # fmt: skip
_E_Q = np.array([
    3.27954898576485872656e-5, 1.00962792679356715133e-3, 6.50609489976927491433e-3,
    1.68862163993311317300e-2, 2.61769742454493659583e-2, 3.34833904888224918614e-2,
    4.27180926518931511717e-2, 5.85936634471101055642e-2, 9.37499997197644278445e-2,
    2.49999999999888314361e-1,
])  # fmt: skip
#: K(m) = P(x) - log(x) Q(x), x = 1 - m > machine epsilon (Cephes ellpk), else log(4) - log(x) / 2
_K_P = np.array([
    1.37982864606273237150e-4, 2.28025724005875567385e-3, 7.97404013220415179367e-3,
    9.85821379021226008714e-3, 6.87489687449949877925e-3, 6.18901033637687613229e-3,
    8.79078273952743772254e-3, 1.49380448916805252718e-2, 3.08851465246711995998e-2,
    9.65735902811690126535e-2, 1.38629436111989062502e0,
])  # fmt: skip
_K_Q = np.array([
    2.94078955048598507511e-5, 9.14184723865917226571e-4, 5.94058303753167793257e-3,
    1.54850516649762399335e-2, 2.39089602715924892727e-2, 3.01204715227604046988e-2,
    3.73774314173823228969e-2, 4.88280347570998239232e-2, 7.03124996963957469739e-2,
    1.24999999999870820058e-1, 4.99999999999999999821e-1,
])  # fmt: skip
_K_SMALL = 1.1102230246251565e-16  # Cephes' MACHEP
_LOG4 = 1.3862943611198906188


@numba.njit(cache=True, nogil=True, inline="always")
def _horner(c: np.ndarray, x: float) -> float:
    a = c[0]
    for i in range(1, c.size):
        a = a * x + c[i]
    return a


@numba.njit(cache=True, nogil=True, inline="always")
def _ellipe_log(x: float, log_x: float) -> float:
    """E(1 - x), given ``log(x)``."""
    return _horner(_E_P, x) - log_x * (x * _horner(_E_Q, x))


@numba.njit(cache=True, nogil=True, inline="always")
def _ellipk_log(x: float, log_x: float) -> float:
    """K(1 - x), given ``log(x)``."""
    if x > _K_SMALL:
        return _horner(_K_P, x) - log_x * _horner(_K_Q, x)
    return _LOG4 - 0.5 * log_x


@numba.njit(cache=True, nogil=True)
def _disc(r: float, a: float) -> float:
    """:func:`disc_integral` of one radius and one disc, compiled."""
    if r < a:
        x = 1.0 - (r / a) ** 2
        return 4.0 * a * _ellipe_log(x, math.log(x))
    if r > a:
        m = (a / r) ** 2
        x = 1.0 - m
        log_x = math.log(x)
        return 4.0 * r * (_ellipe_log(x, log_x) - (1.0 - m) * _ellipk_log(x, log_x))
    return 4.0 * a if a > 0.0 else 0.0


@numba.njit(cache=True, nogil=True)
def _disc_flat(r: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:
    """``out[k] = _disc(r[k], a[k])`` (the test of the compiled form against :func:`disc_integral`)."""
    for k in range(r.size):
        out[k] = _disc(r[k], a[k])


@numba.njit(cache=True, nogil=True)
def _compliance_full(
    rho: np.ndarray, edges: np.ndarray, area: np.ndarray, coef: float
) -> np.ndarray:
    """``Cf_ij = (c_ij / A_j + c_ji / A_i) / 2`` of every pair (:func:`_compliance`)."""
    n = rho.size
    cf = np.empty((n, n))
    g = np.empty(n + 1)
    for i in range(n):
        for j in range(n + 1):
            g[j] = _disc(rho[i], edges[j])
        for j in range(n):
            cf[i, j] = coef * (g[j + 1] - g[j]) / area[j]
    tile = 64  # (the transpose's reads within cache-sized tiles)
    for i0 in range(0, n, tile):
        for j0 in range(i0, n, tile):
            for i in range(i0, min(i0 + tile, n)):
                for j in range(max(j0, i + 1), min(j0 + tile, n)):
                    v = 0.5 * (cf[i, j] + cf[j, i])
                    cf[i, j] = v
                    cf[j, i] = v
    return cf


@numba.njit(cache=True, nogil=True)
def _compliance_rows(
    rho: np.ndarray, edges: np.ndarray, area: np.ndarray, coef: float, fresh: np.ndarray,
    cf: np.ndarray,
) -> None:  # fmt: skip
    """The rows and columns ``fresh`` of ``Cf`` (:func:`_compliance_full`'s entries), in place:
    ``Gdisc(rho_f, b_j)`` along each fresh row, and ``Gdisc(rho_j, b_e)`` once for each edge
    ``e`` of a fresh annulus (two fresh neighbours share one), about ``2 n`` integrals a row."""
    n = rho.size
    col = np.full(n + 1, -1)  # an edge's row in the table
    m = 0
    for f in fresh:
        for e in (f, f + 1):
            if col[e] < 0:
                col[e] = m
                m += 1
    tab = np.empty((m, n))
    for e in range(n + 1):
        if col[e] >= 0:
            for j in range(n):
                tab[col[e], j] = _disc(rho[j], edges[e])
    g = np.empty(n + 1)
    for f in fresh:
        for j in range(n + 1):
            g[j] = _disc(rho[f], edges[j])
        lo, hi, a_f = tab[col[f]], tab[col[f + 1]], area[f]
        for j in range(n):
            c_fj = coef * (g[j + 1] - g[j])
            c_jf = coef * (hi[j] - lo[j])
            v = 0.5 * (c_fj / area[j] + c_jf / a_f)
            cf[f, j] = v
            cf[j, f] = v


@numba.njit(cache=True, nogil=True)
def _gather(old: np.ndarray, k: np.ndarray, keep: np.ndarray, cf: np.ndarray) -> None:
    """``cf[keep, keep] = old[k[keep], k[keep]]``."""
    for a in keep:
        ka = k[a]
        for b in keep:
            cf[a, b] = old[ka, k[b]]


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


#: From this many annuli on, a new mesh's compliance takes
#: the entries between the annuli it shares with one of the last large meshes built in this
#: thread (the moving mesh changes a few fine zones per remesh; a jump's finer mesh alternates
#: with the path's), where fewer than half are new: the same arithmetic on the same numbers, so
#: the matrix is the one computed anew, to the bit.  The elliptic integrals of all pairs took
#: 16-18 s of a 126 s cycle at (50, 0.4, mu = 20) in the vectorized form.
REUSE_MIN = 400
#: How many of the last large meshes' ``(mu, edges, compliance)`` a thread keeps for that (two:
#: the path's and a jump's; at 3566 annuli each holds 100 MB).
REUSE_KEEP = 2
_LAST = threading.local()


def _shared_annuli(old: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each annulus of ``edges``: its index in the mesh ``old`` and whether ``old`` has it."""
    k = np.minimum(np.searchsorted(old, edges[:-1]), old.size - 2)
    return k, (old[k] == edges[:-1]) & (old[k + 1] == edges[1:])


def _compliance(edges: np.ndarray, rho: np.ndarray, area: np.ndarray, mu: float) -> np.ndarray:
    """``Cf_ij = (c_ij / A_j + c_ji / A_i) / 2`` with ``c_ij = coef (Gdisc(rho_i, b_(j+1)) -
    Gdisc(rho_i, b_j))`` (the class docstring), compiled; from :data:`REUSE_MIN` annuli on, the
    entries between annuli that a kept mesh of the same mu also has copied from it where fewer
    than half are new, the rest computed."""
    coef = 8.0 * mu**1.5 / (3.0 * math.pi)
    n = rho.size
    if n < REUSE_MIN:
        return _compliance_full(rho, edges, area, coef)
    kept = getattr(_LAST, "meshes", [])
    best = None
    for m_mu, old, old_cf in kept:
        if m_mu == mu:
            k, same = _shared_annuli(old, edges)
            if best is None or same.sum() > best[1].sum():
                best = (k, same, old_cf)
    # (a fresh row costs about twice a row of the whole matrix: copying pays below half fresh)
    if best is None or 2 * int((~best[1]).sum()) >= n:
        cf = _compliance_full(rho, edges, area, coef)
    else:
        k, same, old_cf = best
        cf = np.empty((n, n))
        _gather(old_cf, k, np.flatnonzero(same), cf)
        _compliance_rows(rho, edges, area, coef, np.flatnonzero(~same), cf)
    _LAST.meshes = [(mu, edges.copy(), cf), *kept][:REUSE_KEEP]
    return cf


@numba.njit(cache=True, nogil=True)
def _mirror_upper(a: np.ndarray) -> np.ndarray:
    """``a`` made symmetric in place from its upper triangle (blocked: both triangles' reads and
    writes stay within cache-sized tiles)."""
    n = a.shape[0]
    tile = 64
    for i0 in range(0, n, tile):
        for j0 in range(0, i0 + 1, tile):
            for i in range(i0, min(i0 + tile, n)):
                for j in range(j0, min(j0 + tile, i)):
                    a[i, j] = a[j, i]
    return a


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
        cf = _compliance(edges, rho, area, mu)
        chol, info = sl.lapack.dpotrf(cf, lower=0, clean=1, overwrite_a=0)
        if info != 0:
            raise RuntimeError(f"compliance matrix not positive definite (dpotrf info={info})")
        return cls(edges=edges, rho=rho, area=area, compliance=cf, chol_upper=chol, mu=mu)

    @cached_property
    def stiffness(self) -> np.ndarray:
        inv, _info = sl.lapack.dpotri(self.chol_upper, lower=0)
        # dpotri's array is column-major: the mirrored matrix, symmetric, is read through its
        # transpose, row-major as np.triu's sum was (the products' rounding stays as it was).
        # (np.triu's temporaries took 0.2 s at 3566 annuli.)
        return _mirror_upper(inv).T

    @property
    def n(self) -> int:
        return self.rho.size

    def displacement(self, pressure: np.ndarray) -> np.ndarray:
        """u = C P for a pressure on the annuli."""
        return self.compliance @ (self.area * pressure)

    def force(self, pressure: np.ndarray) -> float:
        """Normalized load F = f / (3 pi R w) = -(8 / 9 pi) sum_j A_j P_j (compressive positive)."""
        return FORCE_PER_P * float(self.area @ pressure)
