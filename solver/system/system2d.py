"""Equilibrium of the 2D (non-axisymmetric) BEM at fixed approach D, in compliance form.

Units contract
--------------
Gap-equation units (docs/physics.md §1.2): lateral ``X, Y`` in sqrt(R eps), ``H``, ``D`` and ``u`` in eps,
``P`` in 8w/(3 eps); nodal force ``q = h^2 P``-like (cell area in X units); energy in
(8w/3) R eps; ``F`` in 3 pi R w (compressive positive).

Formulation
-----------
The energy of docs/physics.md §1.5 on the grid, with stiffness ``S = C_f^-1`` that is never formed:

    Pi(u) = u^T S u / 2 + A sum_i Psi(H_i) + Pi_far(D),   H = g0 - D - u,
    grad  = S u - A P(H),        Hess = S + W,   W = diag(A P'(H)).

The unknown is ``q = S u`` (the elastic nodal forces), so that ``u = C_f q`` costs one FFT and the
gradient ``q - A P`` and the energy ``q.u / 2 + ...`` need no inverse.  Newton's system
``(S + W) du = -grad`` is solved by conjugate gradients **preconditioned with C_f**: every search
direction ``p`` is built from preconditioned residuals ``z = C_f r`` whose S-image is ``r`` itself,
so ``S p`` (and ``dq = S du``) follow from the same recurrences, and each CG iteration costs one
application of ``C_f``.  The preconditioned operator ``C_f^(1/2) (S + W) C_f^(1/2) = I +
C_f^(1/2) W C_f^(1/2)`` is well conditioned (the cell-scale stiffness dominates ``W`` at short
wavelengths, the contact's ``W`` at long ones), so CG takes tens of iterations, not ``O(n)``.

In contact, the repulsive springs ``W_c`` of the contact cells are stiff against the half-space
(``w C_ii`` up to ~10) and spread the spectrum: ~20 iterations per solve.  There the preconditioner
is ``M = S + P^T W_c P`` (the stiffness plus the contact cells' springs), applied by Woodbury,
``M^-1 = C_f - C_f P^T (W_c^-1 + C_cc)^-1 P C_f``, with a dense Cholesky factor on the contact
cells (a few hundred) kept along the path while the contact set barely moves: 3x fewer
iterations at two FFTs each.  The S-images stay exact (``S M^-1 r = r - P^T v``).  The Newton
iteration stops on its update, or on the update's rate once within ``RATE_STOP_SPAN tol``
(:func:`_remaining`); its later solves are only as exact as the next update needs (a forcing
term, FORCING: 7% fewer FFTs on the straight-ripple cycle, F_c moved by 3e-10).  A scene
symmetric in X and Y runs on a quarter of the grid (``op`` a
:class:`~solver.substrate.mirror2d.MirrorFFTOperator`): the unknowns are its cells, each standing
for four (``op.multiplicity``), and what is measured (contact, fields) is unfolded first.

Stability
---------
CG on ``S + W`` is valid exactly when ``S + W`` is positive definite, i.e. when the state is stable
under displacement control.  Two checks, both on the exact operator:

* CG stops as soon as a direction has ``p^T (S + W) p <= 0``: a proof of instability (a Rayleigh
  quotient), so Newton fails and the path follower bisects towards the fold.
* Every accepted state is proved stable by an M-matrix test (:meth:`System2D.certified`): ``S``
  is a Z-matrix (negative off-diagonal entries, ``tests/test_certificates.py``), so
  ``S + W`` is one too, and it is positive definite iff some ``v >= 0`` has ``(S + W) v > 0``
  entrywise.  The path's tangent gives that ``v`` at no extra solve: ``v = 1 + du/dD`` solves
  ``(S + W) v = S 1``, the flat punch's positive nodal forces; the test costs one FFT.  It holds
  at every state the straight-ripple cycle (3.27, 0.2, mu = 1) accepts, up to the smallest step
  before each fold.  Where it does not hold, a Lanczos run (``lanczos_steps`` steps, full
  reorthogonalization, in the S-inner product in which ``J = I + C_f W`` is self-adjoint) on
  ``J``, whose eigenvalues are those of ``(S + W) v = lambda S v`` (positive iff the Hessian is
  positive definite), decides from the tangent's right-hand side ``A P'`` (the contact's
  breathing mode) mixed with a fixed random vector and the last state's soft mode; its lowest
  Ritz value, an upper bound of the lowest eigenvalue, is kept (``State2D.min_eig``).  The lowest
  mode of an irreducible Z-matrix is its positive Perron vector: on a mirror-symmetric scene it
  is symmetric, so the quarter grid's test (:mod:`solver.substrate.mirror2d`) proves the whole
  grid's states stable against every mode.

Far field
---------
Outside the grid square the half-space is treated as rigid (its deflection there is ~1e-2 of the
gap): the far-field interaction energy and force of the sphere over the rest of the plane are added
exactly by a radial quadrature (:class:`~solver.system.far_field.FarField`); they depend on D only, so they leave the
equilibrium unchanged but keep ``dPi/dD = (9 pi / 8) F`` and the force comparable with the radial
solver, whose mesh reaches rho = 20.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh_tridiagonal
from scipy.linalg.blas import dsymv
from scipy.linalg.lapack import dpotrf, dpotri, dpotrs
from scipy.sparse.linalg import LinearOperator, cg

from solver.contact2d import contact_mask
from solver.interaction.kernel import lj_all
from solver.settings import Grid2D
from solver.status import GAP_CLOSED, INDEFINITE, MAX_ITER, OFF_BRANCH, UNSTABLE, NotConverged
from solver.substrate.blocks2d import block_ids, block_sums, spread
from solver.substrate.fft2d import FreeFFTOperator
from solver.substrate.mirror2d import MirrorFFTOperator, is_mirror_symmetric
from solver.surface import GAP_OFFSET, Scene2D, grid_gap
from solver.system.descent import backtrack, step_limit
from solver.system.far_field import FarField
from solver.units import FORCE_PER_P

#: The contact preconditioner (:meth:`System2D._contact_preconditioner`): cells whose spring
#: ``w`` exceeds PRECOND_STIFF of their own stiffness ``1 / C_ii`` get it; at most
#: PRECOND_MAX_CELLS of them (a dense factor of that size; beyond it C_f alone); rebuilt when the
#: set has moved by more than PRECOND_REUSE of its cells.  Measured on straight ripples (3.27,
#: 0.2, mu = 1, a 47^2 grid of 1.6 contact diameters): CG iterations per cycle 17384 -> 5618 at 0.1 (6631 at 1.0), each
#: costing two FFTs instead of one; reuse at 0.05 halves the factorizations (130 -> 94).  At
#: mu = 2 (131^2 cells, delta_max 0.3) the contact holds more cells than that: the stiffest 1500
#: alone halved CG (22606 -> 11151) but the FFTs stayed (27766 -> 27982) and the 120 factors cost
#: more than they saved (272 -> 382 s, loaded): C_f alone there.
PRECOND_STIFF = 0.1
PRECOND_MAX_CELLS = 1500
PRECOND_REUSE = 0.05
#: Beyond PRECOND_MAX_CELLS stiff cells, springs on blocks of cells instead (at most
#: PRECOND_MAX_CELLS blocks: :meth:`System2D._block_preconditioner`); False: C_f alone there.
#: Measured on short straight ripples at mu = 2 (50, 0.05; 330 x 130 cells, ~6000 stiff ones on
#: the quarter): see docs/2d.md.
PRECOND_BLOCKS = True
#: A factor used this many times is inverted (:class:`_CellSprings`): a Cholesky solve (two
#: triangular ones, 2.0 ms on 1450 cells, one core of the AMD EPYC) against a symmetric product
#: with the inverse (0.18 ms), which costs ~1.3 factorizations (39 ms) and pays back after 21-33
#: further uses (500-1450 cells, ``benchmarks/bench_2d.py --solves``); on straight ripples at
#: mu = 2 a factor serves ~72 CG iterations (9777 over 136 factors). A factor that has lasted
#: this long is taken to last (a choice, not tuned).
INVERT_AFTER = 24
#: The acceptance check's Lanczos: at least LANCZOS_MIN_STEPS steps, then a convergence check
#: every LANCZOS_CHECK_EVERY steps, stopping when the lowest Ritz pair's residual bound is below
#: LANCZOS_SETTLED of its value.
LANCZOS_MIN_STEPS = 8
LANCZOS_CHECK_EVERY = 4
LANCZOS_SETTLED = 0.1
#: Relative CG tolerance of the path's tangent (the predictor, and the certificate's vector).
TANGENT_RTOL = 1e-3
#: The M-matrix certificate (:meth:`System2D.certified`): computed entries count as positive
#: beyond CERT_MARGIN of their scale (one FFT application's round-off is ~1e-15 of it).
CERT_MARGIN = 1e-10
#: ... and where the tangent at TANGENT_RTOL fails it, it is solved on to this tolerance (relative
#: to its residual there) before Lanczos decides.
CERT_RTOL = 1e-3
#: The flat punch ``S 1`` (:meth:`System2D.flat_punch`): CG on ``C_f`` (condition number ~ grid_n)
#: to this relative residual; any accuracy serves the certificate, which checks its own products.
PUNCH_RTOL = 1e-10
PUNCH_MAXITER = 2000
#: Newton may stop on the rate estimate (:func:`_remaining`) once its update is below this many tol.
RATE_STOP_SPAN = 100.0
#: Newton's later CG tolerances (a forcing term): the next update is expected at ``rtol res``
#: (the last update ``res`` solved to ``rtol``), and solving it to FORCING tol over that leaves
#: an error below FORCING tol; never looser than FORCING_MAX nor tighter than ``cg_rtol``.
FORCING = 0.1
FORCING_MAX = 0.1


def _widening(f: np.ndarray, g: np.ndarray) -> float | None:
    """The ``b >= 0`` that makes ``f + b g > 0`` on every cell (the middle of the feasible
    interval; twice its lower end where it is unbounded), or None where none does: a cell with
    ``f <= 0`` asks ``b > -f / g`` of a ``g > 0``, one with ``g < 0`` asks ``b < f / -g``.

    Examples
    --------
    >>> _widening(np.array([-1.0, 2.0]), np.array([1.0, -1.0]))  # 1 < b < 2
    1.5
    >>> _widening(np.array([-1.0, 0.5]), np.array([1.0, -1.0])) is None  # b > 1 and b < 0.5
    True
    """
    if np.any((f <= 0.0) & (g <= 0.0)):
        return None
    up = g > 0.0
    need = up & (f <= 0.0)
    lo = float(np.max(-f[need] / g[need])) if np.any(need) else 0.0
    down = g < 0.0
    hi = float(np.min(f[down] / -g[down])) if np.any(down) else math.inf
    if not lo < hi:
        return None
    if math.isfinite(hi):
        return 0.5 * (lo + hi)
    return 2.0 * lo if lo > 0.0 else float(np.max(np.abs(f)) / max(float(np.max(g)), 1e-300))


class _CellSprings:
    """The contact preconditioner's ``(W_c^-1 + C_cc)^-1`` on its ``cells``: by the Cholesky
    ``factor``, and from INVERT_AFTER uses on by the explicit inverse (``dpotri``: its lower
    triangle, read by ``dsymv``); the two agree to round-off.

    Examples
    --------
    >>> a = np.array([[4.0, 1.0], [1.0, 3.0]])
    >>> springs = _CellSprings(np.arange(2), dpotrf(a, lower=1)[0])
    >>> bool(np.allclose([springs.solve(np.array([1.0, 2.0])) for _ in range(INVERT_AFTER + 1)][-1],
    ...                  np.linalg.solve(a, [1.0, 2.0])))
    True
    """

    def __init__(self, cells: np.ndarray, factor: np.ndarray):
        self.cells, self.factor = cells, factor
        self.uses = 0
        self.inverse: np.ndarray | None = None

    def gather(self, y: np.ndarray) -> np.ndarray:
        """``P y``: the field on the springs' cells."""
        return y[self.cells]

    def spread(self, v: np.ndarray, size: int) -> np.ndarray:
        """``P^T v``: the springs' values on the whole field (``size`` unknowns)."""
        out = np.zeros(size)
        out[self.cells] = v
        return out

    def solve(self, y: np.ndarray) -> np.ndarray:
        self.uses += 1
        if self.inverse is None and self.uses > INVERT_AFTER:
            inv, info = dpotri(self.factor, lower=1)
            if info == 0:
                self.inverse = inv
        if self.inverse is not None:
            return dsymv(1.0, self.inverse, y, lower=1)
        return dpotrs(self.factor, y, lower=1)[0]


class _BlockSprings(_CellSprings):
    """:class:`_CellSprings` on blocks of ``bx x by`` cells (:mod:`solver.substrate.blocks2d`):
    the factor of ``D^-1 + Z^T C_f Z``, ``Z`` the blocks' indicator, ``D`` one spring per block
    acting on its cells' sum.  ``cells`` holds the block indices."""

    def __init__(self, blocks: np.ndarray, factor: np.ndarray, lattice, bx: int, by: int):
        super().__init__(blocks, factor)
        self.lattice, self.bx, self.by = lattice, bx, by

    def gather(self, y: np.ndarray) -> np.ndarray:
        return block_sums(y, self.lattice, self.bx, self.by)[self.cells]

    def spread(self, v: np.ndarray, size: int) -> np.ndarray:
        return spread(v, self.cells, self.lattice, self.bx, self.by)


def _remaining(res: float, prev: float) -> float:
    """Error left after an update of size ``res`` that followed one of size ``prev``, when the
    iteration converges linearly at the rate ``r = res / prev`` (inexact Newton: the CG's relative
    tolerance sets ``r``): ``res r / (1 - r)``, the tail of the geometric series.  inf when the
    updates do not shrink by at least 2x (no rate to trust yet)."""
    if not res < 0.5 * prev:
        return math.inf
    return res * res / (prev - res)


@dataclass
class State2D:
    """A converged, stable equilibrium at approach ``d`` on the 2D grid (flat arrays, ``n^2``)."""

    d: float
    x: np.ndarray  # the unknown: elastic nodal forces q = S u
    u: np.ndarray
    h: np.ndarray
    p: np.ndarray
    force: float
    energy: float
    dp: np.ndarray
    iterations: int = 0
    residual: float = 0.0
    #: smallest Ritz value of J = I + C_f W (> 0: stable; NaN where the cheap bound certified it)
    min_eig: float = math.nan
    cg_iterations: int = 0  # the system's cumulative CG iteration count when this state was made
    _tangent: np.ndarray | None = None
    #: no factorization on the grid (the radial system's states carry their Hessian factor here)
    chol: None = None


class System2D:
    """Grid half-space + LJ interaction + undeformed gap: the energy and its derivatives at fixed D.

    Implements :class:`solver.system.protocol.System`.  The unknown passed around (``x``, ``u0`` of ``newton``) is the
    nodal-force vector ``q = S u``; ``displacement(q) = C_f q``.

    Parameters
    ----------
    op : FreeFFTOperator
        The half-space.
    g0 : ndarray
        Undeformed gap at D = 0 on the cells (``n x n`` or flat).
    far : FarField, optional
        Rigid far field outside the square (omitted: the grid alone).
    cg_rtol : float
        Relative reduction of the preconditioned residual norm per Newton solve.  Inexact Newton:
        each iteration then shrinks the error by ~1e-4, so the predictor's ~1e-3 error reaches
        ``tol`` in 2-3 iterations, with a third of the CG work of 1e-6 (same F_c to 1e-10).
    cg_maxiter : int
        CG iterations per solve.
    lanczos_steps : int
        Lanczos steps of the stability check at each accepted state.

    Examples
    --------
    >>> from solver.params import Scene
    >>> from solver.settings import Grid2D, Settings
    >>> scene = Scene(0.0, 0.0, 1.0)
    >>> system = System2D.build(Scene2D(scene), Grid2D.choose(scene, Settings(grid_n=15, grid_h=0.3)))
    >>> st = system.minimize(np.zeros(system.n), -3.0, 1e-9, 200)
    >>> system.n, st.force < 0.0  # separated: attracted (tension)
    (225, True)
    """

    @classmethod
    def build(
        cls, scene2d: Scene2D, grid: Grid2D, workers: int = 1, mirror: bool = False
    ) -> System2D:
        """The 2D system of a scene on a grid: FFT operator, gap and rigid far field.

        ``mirror``: the unknowns are the quarter ``X, Y > 0`` of the grid
        (:class:`~solver.substrate.mirror2d.MirrorFFTOperator`); the grid must be even and the
        scene's gap symmetric under ``X -> -X`` and ``Y -> -Y`` (a centred sphere on concentric or
        straight ripples), else ValueError."""
        mu = scene2d.scene.mu
        if mirror:
            op = MirrorFFTOperator(grid.shape, grid.spacing, mu, workers=workers)
        else:
            op = FreeFFTOperator(grid.shape, grid.spacing, mu, workers=workers)
        xx, yy = op.coordinates()
        g0 = grid_gap(scene2d, xx, yy)
        if mirror and not is_mirror_symmetric(g0):
            raise ValueError(
                f"the mirror-symmetric quarter grid needs a scene symmetric in X and Y; "
                f"{scene2d.surface} ripples with the sphere at offset {tuple(scene2d.offset)} are "
                f"not: run it on the whole grid (symmetry = 'none')"
            )
        # Far field: the sphere over the plane at the mean surface height of the grid's border
        # cells (the ripple's mean for ripples, the map's rim for a map); P there is ~1e-3 of the
        # contact's.
        rim = np.concatenate([g0[0], g0[-1], g0[1:-1, 0], g0[1:-1, -1]])
        rim_rho2 = (
            np.concatenate([xx[0], xx[-1], xx[1:-1, 0], xx[1:-1, -1]]) ** 2
            + np.concatenate([yy[0], yy[-1], yy[1:-1, 0], yy[1:-1, -1]]) ** 2
        )
        level = float(np.mean(rim - GAP_OFFSET - 0.5 * rim_rho2))
        far = FarField(0.5 * grid.side, lambda rho: GAP_OFFSET + 0.5 * rho**2 + level)
        return cls(op, op.reduce(g0), far)

    def __init__(
        self,
        op: FreeFFTOperator | MirrorFFTOperator,
        g0: np.ndarray,
        far: FarField | None = None,
        cg_rtol: float = 1e-3,
        cg_maxiter: int = 400,
        lanczos_steps: int = 24,
    ):
        self.op = op
        self.n = op.size
        self.g0 = np.ascontiguousarray(np.asarray(g0, float).ravel())
        if self.g0.size != self.n:
            raise ValueError(f"g0 has {self.g0.size} values for a grid of {self.n} cells")
        self.area = op.area
        self.far = far
        self.cg_rtol = float(cg_rtol)
        self.cg_maxiter = int(cg_maxiter)
        self.lanczos_steps = int(lanczos_steps)
        #: cells each unknown stands for: grid sums (energy, force) are this many times theirs
        self.mult = op.multiplicity
        xx, yy = op.coordinates()  # the whole grid's: what is measured is measured on it
        self.xc = xx.ravel()
        self.yc = yy.ravel()
        self.rc = np.hypot(self.xc, self.yc)
        rng = np.random.default_rng(12345)
        self._noise = rng.standard_normal(self.n)
        self.n_apply = 0
        self.n_cg = 0
        self.n_precond = 0
        self._pre = None
        self._punch = None  # S 1, once (flat_punch)
        self._soft_mode = None  # the last certified state's lowest mode (its S-image, unit norm)
        self._c_self = op.self_compliance

    # --- pieces -------------------------------------------------------------------------------
    def displacement(self, x: np.ndarray) -> np.ndarray:
        """``u = C_f x`` (one FFT application)."""
        self.n_apply += 1
        return self.op.apply(x)

    def gap(self, u: np.ndarray, d: float) -> np.ndarray:
        return self.g0 - d - u

    def law(self, h: np.ndarray):
        p, dp, psi = np.empty(self.n), np.empty(self.n), np.empty(self.n)
        lj_all(h, p, dp, psi)
        return p, dp, psi

    def _far(self, d: float) -> tuple[float, float]:
        if self.far is None:
            return 0.0, 0.0
        return self.far.energy(d), self.far.force(d)

    def energy(self, x: np.ndarray, d: float, u: np.ndarray | None = None) -> float:
        """Pi at unknown ``x`` (``u = C_f x`` may be passed to save the FFT); inf if a gap closes."""
        if u is None:
            u = self.displacement(x)
        h = self.gap(u, d)
        if np.any(h <= 0.0):
            return math.inf
        _p, _dp, psi = self.law(h)
        return self._grid_energy(x, u, psi) + self._far(d)[0]

    def _grid_energy(self, x, u, psi) -> float:
        return self.mult * (0.5 * float(x @ u) + self.area * float(np.sum(psi)))

    def force(self, p: np.ndarray, d: float) -> float:
        return self.mult * FORCE_PER_P * self.area * float(np.sum(p)) + self._far(d)[1]

    def state(self, x, u, d, iterations=0, residual=0.0, min_eig=math.nan) -> State2D:
        h = self.gap(u, d)
        p, dp, psi = self.law(h)
        e = self._grid_energy(x, u, psi) + self._far(d)[0]
        return State2D(
            d, x, u, h, p, self.force(p, d), e, dp, iterations, residual, min_eig, self.n_cg
        )

    # --- linear algebra -----------------------------------------------------------------------
    def solve(
        self,
        w: np.ndarray,
        b: np.ndarray,
        shift: float = 0.0,
        rtol: float | None = None,
        start: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """Solve ``((1 + shift) S + diag(w)) du = b`` by CG preconditioned with ``C_f`` (plus the
        contact cells' springs, :meth:`_contact_preconditioner`, where ``shift`` is 0), from
        ``start = (du0, S du0)`` if given (``rtol`` then relative to that start's residual).

        Returns
        -------
        du, dq : ndarray
            The solution and its S-image ``S du`` (carried by the recurrences).
        negative : bool
            True if a direction of non-positive curvature was met (the operator is not positive
            definite); ``du`` is then the last iterate before it (a descent direction, Steihaug).
        """
        rtol = self.cg_rtol if rtol is None else rtol
        pre = self._contact_preconditioner(w) if shift == 0.0 else None
        c = 1.0 + shift
        if start is None:
            x = np.zeros(self.n)
            sx = np.zeros(self.n)
            r = b.copy()
        else:
            x, sx = start[0].copy(), start[1].copy()
            r = b - (c * sx + w * x)
        z, sz = self._precondition(r, pre)
        rz = float(r @ z)
        if rz <= 0.0:
            return x, sx, rz < 0.0
        stop = rtol**2 * rz
        p = z
        sp = sz
        for _ in range(self.cg_maxiter):
            self.n_cg += 1
            ap = c * sp + w * p
            pap = float(p @ ap)
            if pap <= 0.0:
                return x, sx, True
            a = rz / pap
            x += a * p
            sx += a * sp
            r -= a * ap
            z, sz = self._precondition(r, pre)
            rz_new = float(r @ z)
            if rz_new <= stop:
                break
            beta = rz_new / rz
            rz = rz_new
            p = z + beta * p
            sp = sz + beta * sp
        return x, sx, False

    def _precondition(self, r: np.ndarray, pre) -> tuple[np.ndarray, np.ndarray]:
        """``z = M^-1 r`` and its S-image ``S z``.  Without ``pre``: ``M = S`` (``z = C_f r``,
        ``S z = r``).  With ``pre`` (:class:`_CellSprings`): ``M = S + P^T W_c P``, the stiffness plus
        the contact cells' own springs, by Woodbury,
        ``M^-1 = C_f - C_f P^T (W_c^-1 + C_cc)^-1 P C_f``, so ``S z = r - P^T v``."""
        y = self.displacement(r)
        if pre is None:
            return y, r.copy()  # a copy: the caller updates r in place
        v = pre.spread(pre.solve(pre.gather(y)), self.n)
        return y - self.displacement(v), r - v

    def _contact_preconditioner(self, w: np.ndarray):
        """The factor of ``W_c^-1 + C_cc`` on the cells whose spring ``w`` is stiff against the
        cell's own compliance (``w C_ii > PRECOND_STIFF``), kept while that set moves by at most
        PRECOND_REUSE of its cells (stale springs only slow CG a little; the preconditioner stays
        positive definite); where more than PRECOND_MAX_CELLS are, springs on blocks of cells
        (:meth:`_block_preconditioner`); None where no cell is stiff."""
        cells = np.flatnonzero(w * self._c_self > PRECOND_STIFF)
        if cells.size == 0:
            return None
        if cells.size > PRECOND_MAX_CELLS:
            return self._block_preconditioner(w, cells) if PRECOND_BLOCKS else None
        old = self._pre
        if isinstance(old, _BlockSprings):
            old = None
        if old is not None:
            # Reuse while the stiff set moved by at most PRECOND_REUSE of its cells: cells that
            # joined it are then preconditioned by C_f alone (a few CG iterations more), cells
            # that left keep their old spring (M stays positive definite).
            changed = np.setxor1d(old.cells, cells, assume_unique=True).size
            if changed <= PRECOND_REUSE * old.cells.size:
                return old
        ccc = self.op.block(cells)
        ccc[np.diag_indices_from(ccc)] += 1.0 / w[cells]
        factor, info = dpotrf(ccc, lower=1, clean=0, overwrite_a=1)
        if info != 0:  # W_c^-1 + C_cc is positive definite: only round-off can fail it
            return None
        self._pre = _CellSprings(cells, factor)
        self.n_precond += 1
        return self._pre

    def _block_preconditioner(self, w: np.ndarray, cells: np.ndarray):
        """Where more than PRECOND_MAX_CELLS cells are stiff: springs on blocks of cells
        (:class:`_BlockSprings`), ``M = S + Z D Z^T``, the blocks the fewest of about square
        shape that number at most PRECOND_MAX_CELLS, one spring per block, ``d = 1 / sum 1/w``
        over its cells (below).  M is positive definite for any ``d >= 0``; kept while the blocks
        move by at most PRECOND_REUSE of them.  None where no whole block is stiff."""
        lattice = self.op.lattice
        hx, hy = self.op.spacing
        aspect = max(hx, hy) / min(hx, hy)
        for k in range(1, 64):
            # block sides k cells along the coarser axis, k * aspect along the finer one
            kf = max(1, round(k * aspect))
            bx, by = (kf, k) if hx < hy else (k, kf)
            if bx * by < 2:
                continue
            blocks = np.unique(block_ids(cells, lattice, bx, by))
            blocks = blocks[blocks >= 0]
            if blocks.size <= PRECOND_MAX_CELLS:
                break
        else:
            return None
        # One spring per block, its cells' springs in series, d = 1 / sum_a 1/w: by
        # Cauchy-Schwarz d (sum_a u)^2 <= sum_a w u^2 for every u, so the block springs never
        # exceed the cells' own (Z D Z^T <= diag(w) on these cells), and a displacement uniform
        # over a block of equal springs feels them exactly (d |a|^2 = w |a|).  Blocks with a
        # cell whose spring is not positive get none.
        pos = w > 0.0
        soft = block_sums((~pos).astype(float), lattice, bx, by)[blocks]
        inv = block_sums(np.where(pos, 1.0 / np.where(pos, w, 1.0), 0.0), lattice, bx, by)
        keep = soft == 0.0
        blocks = blocks[keep]
        d = 1.0 / inv[blocks]
        if blocks.size == 0:
            return None
        old = self._pre
        if isinstance(old, _BlockSprings) and (old.bx, old.by) == (bx, by):
            changed = np.setxor1d(old.cells, blocks, assume_unique=True).size
            if changed <= PRECOND_REUSE * old.cells.size:
                return old
        czz = self.op.coarse_block(blocks, bx, by)
        czz[np.diag_indices_from(czz)] += 1.0 / d
        factor, info = dpotrf(czz, lower=1, clean=0, overwrite_a=1)
        if info != 0:  # D^-1 + Z^T C_f Z is positive definite: only round-off can fail it
            return None
        self._pre = _BlockSprings(blocks, factor, lattice, bx, by)
        self.n_precond += 1
        return self._pre

    def lowest_eigenvalue(self, dp: np.ndarray, steps: int | None = None) -> tuple[float, float]:
        """Smallest Ritz value of ``J = I + C_f W`` (and its residual bound) by Lanczos."""
        lam, resid, _v, _sv = self._lanczos(dp, steps)
        return lam, resid

    def _lanczos(self, dp: np.ndarray, steps: int | None = None, early: bool = False):
        """Lanczos on ``J``: lowest Ritz value, its residual bound, Ritz vector and its S-image.

        ``J`` is self-adjoint in the S-inner product ``<a, b> = a^T S b``; Lanczos vectors are
        generated as ``v = C_f r`` so that their S-images are known (``S J v = S v + W v``).
        Eigenvalues of ``J`` are those of ``(S + W) v = lambda S v``: all > 0 iff stable.
        """
        k = min(self.lanczos_steps if steps is None else steps, self.n)
        w = self.area * dp
        r0 = w / max(float(np.linalg.norm(w)), 1e-300) + self._noise / math.sqrt(self.n)
        if early and self._soft_mode is not None:
            # The previous state's lowest mode: along a branch the soft mode changes slowly, so
            # the Ritz value settles in a few steps.
            r0 = r0 + self._soft_mode
        v = self.displacement(r0)
        sv = r0
        nrm = math.sqrt(float(v @ sv))
        v, sv = v / nrm, sv / nrm
        vs = np.empty((k + 1, self.n))
        svs = np.empty((k + 1, self.n))
        vs[0], svs[0] = v, sv
        alphas, betas = [], []
        beta_last = 0.0
        for j in range(k):
            jv = v + self.displacement(w * v)
            sjv = sv + w * v
            a = float(jv @ sv)
            alphas.append(a)
            wv, swv = jv, sjv
            # Full reorthogonalization (twice is enough): keeps ghost copies out of the Ritz set.
            for _ in range(2):
                cc = svs[: j + 1] @ wv
                wv = wv - cc @ vs[: j + 1]
                swv = swv - cc @ svs[: j + 1]
            b = math.sqrt(max(float(wv @ swv), 0.0))
            beta_last = b
            if b <= 1e-12 * max(1.0, abs(a)):
                break
            if early and j + 1 >= LANCZOS_MIN_STEPS and (j + 1) % LANCZOS_CHECK_EVERY == 0:
                # Its sign settled: the lowest Ritz pair's residual bound is below
                # LANCZOS_SETTLED of the value (more steps only refine it).
                th, yy = eigh_tridiagonal(np.array(alphas), np.array(betas[:j]))
                if b * abs(yy[-1, 0]) < LANCZOS_SETTLED * abs(th[0]):
                    break
            if j + 1 < k:
                betas.append(b)
                v, sv = wv / b, swv / b
                vs[j + 1], svs[j + 1] = v, sv
        m = len(alphas)
        theta, y = eigh_tridiagonal(np.array(alphas), np.array(betas[: m - 1]))
        y0 = y[:, 0]
        return float(theta[0]), float(beta_last * abs(y0[-1])), y0 @ vs[:m], y0 @ svs[:m]

    # --- Newton (continuation corrector) ------------------------------------------------------
    def flat_punch(self) -> np.ndarray:
        """``S 1``: the nodal forces that press the whole grid down by a unit displacement (a flat
        punch), by CG on ``C_f`` once per system.  Positive on every cell (the punch's pressure,
        singular at its rim); the certificate's base vector (:meth:`certified`)."""
        if self._punch is None:
            cf = LinearOperator((self.n, self.n), matvec=self.displacement, dtype=float)
            self._punch, _info = cg(cf, np.ones(self.n), rtol=PUNCH_RTOL, maxiter=PUNCH_MAXITER)
        return self._punch

    def certified(self, w: np.ndarray, dq: np.ndarray) -> bool:
        """Whether ``S + diag(w)`` is proved positive definite by the M-matrix test on the
        candidates ``v = C_f (S 1 + dq)`` and ``v + b v_z`` (one FFT, two where the first fails).

        ``S = C_f^-1`` is a Z-matrix (every off-diagonal entry negative: the discrete fractional
        Laplacian of the half-space; measured on dense inverses of 5^2 to 64^2 grids by
        ``tests/test_certificates.py``, the sign independent of h and mu, the entry nearest 0
        falling like the continuum's -1/r^3; a measured property, not proved for every grid),
        so ``A = S + diag(w)`` is one whatever ``w`` is.  A
        Z-matrix with a vector ``v >= 0`` such that ``A v > 0`` (entrywise) is a nonsingular
        M-matrix (Berman and Plemmons, Nonnegative Matrices, ch. 6, condition I27), and a
        symmetric one is positive definite.  With ``v = C_f y`` both sides are computed exactly
        (``A v = y + w v``), so any ``y`` may be tried.  The tangent's ``dq = S du/dD`` makes
        ``v(0) = 1 + du/dD = A^-1 S 1`` (to the tangent's CG tolerance), which is positive at
        every stable state (the inverse of an irreducible M-matrix is positive and ``S 1 > 0``):
        the test then holds with ``A v = S 1`` less the CG's residual.  Where that residual
        exceeds the flat punch's nodal forces (smallest mid-grid), ``b v_z`` is added, ``v_z =
        C_f y_z`` for a unit force on each cell that failed (positive; ``A v_z = y_z + w v_z``,
        one FFT more): ``A (v + b v_z)`` is affine in ``b`` on every cell, so the ``b`` that
        makes all of them positive, if one exists, is found in closed form (:func:`_widening`;
        each state it certifies saves the further CG solve of :meth:`_accept`: 7% fewer FFTs on
        the straight-ripple cycle at mu = 2, ``benchmarks/bench_2d.py``).  It proves stability against
        every mode, symmetric or not (the lowest mode of an irreducible Z-matrix is its Perron
        vector, positive).  A product counts as positive beyond CERT_MARGIN of its scale (the
        FFT's round-off)."""
        y = self.flat_punch() + dq
        v = self.displacement(y)
        av = y + w * v
        if self._passes(v, y, av, w):
            return True
        # The cells that failed, loaded by a unit force each: ``v_z = C_f y_z`` is positive,
        # ``A v_z = y_z + w v_z`` lifts them (one FFT more, against a further CG solve)
        yz = (av <= CERT_MARGIN * float(np.max(np.abs(av)))).astype(float)
        if not np.any(yz):
            return False
        vz = self.displacement(yz)
        avz = yz + w * vz
        b = _widening(av, avz)
        if b is None:
            return False
        return self._passes(v + b * vz, y + b * yz, av + b * avz, w)

    @staticmethod
    def _passes(v, y, av, w) -> bool:
        vmax = float(np.max(np.abs(v)))
        scale = float(np.max(np.abs(y))) + float(np.max(np.abs(w))) * vmax
        return bool(np.min(v) > CERT_MARGIN * vmax and np.min(av) > CERT_MARGIN * scale)

    def _accept(self, x, u, d, it, res) -> State2D:
        """The state at ``x`` once its Hessian is proved positive definite: the tangent's CG
        (which the path's predictor needs anyway) meets no negative curvature and the M-matrix
        test passes on it (:meth:`certified`); where that test fails, Lanczos decides (its
        lowest Ritz value kept as ``min_eig``)."""
        h = self.gap(u, d)
        _p, dp, _ = self.law(h)
        w = self.area * dp
        du, dq, negative = self.solve(w, -w, rtol=TANGENT_RTOL)
        ok = not negative and self.certified(w, dq)
        if not ok and not negative:
            # The CG's residual exceeds the flat punch's smallest nodal forces (the middle of
            # the grid): solved further, the tangent certifies such states for a fraction of a
            # Lanczos run (straight ripples at mu = 1.5: all 97 such states of 543).
            du, dq, negative = self.solve(w, -w, rtol=CERT_RTOL, start=(du, dq))
            ok = not negative and self.certified(w, dq)
        if negative:
            raise NotConverged(UNSTABLE, "converged to an unstable state (negative curvature)")
        if ok:
            st = self.state(x, u, d, it, res, math.nan)
        else:
            lam, _resid, v, sv = self._lanczos(dp, early=True)
            self._soft_mode = sv / max(float(np.linalg.norm(sv)), 1e-300)
            if not lam > 0.0:
                self._unstable_mode = (v, sv)
                raise NotConverged(
                    UNSTABLE, f"converged to an unstable state (lowest eigenvalue {lam:.3g})"
                )
            st = self.state(x, u, d, it, res, lam)
        st._tangent = dq
        return st

    def newton(
        self,
        x0: np.ndarray,
        d: float,
        tol: float,
        max_iter: int,
        chol: None = None,
        bounds: list[tuple[np.ndarray, float]] | None = None,
    ) -> State2D:
        """Newton from the unknown ``x0`` (nodal forces); succeeds only on a stable state.

        ``chol`` is accepted for the path follower's interface (the radial system reuses its
        Hessian factor); there is no factorization in 2D and it is ignored.  ``bounds``, pairs
        ``(u_ref, limit)``: the iteration gives up as soon as it is bound to end farther than
        ``limit`` from some ``u_ref`` (max norm): once two full updates converge at a rate
        (:func:`_remaining`), what is left to travel is below the rate's tail (or the CG's
        inexactness), so an iterate farther than ``limit`` plus that cannot come back within
        ``limit``.  The path follower refuses such converged states anyway (its branch and step
        tests); deciding it early saves the iterations, and the stability check, of states it
        would throw away.

        Raises
        ------
        NotConverged
            When CG meets negative curvature, a gap closes, the Lanczos check finds the converged
            state unstable, ``max_iter`` is reached, or (``bounds``) the iteration is bound to
            end out of bounds.
        """
        x = np.array(x0, float)
        u = self.displacement(x)
        res = prev = math.inf
        rtol = self.cg_rtol
        for it in range(1, max_iter + 1):
            h = self.gap(u, d)
            if h.min() <= 0.0:
                raise NotConverged(GAP_CLOSED, "gap closed")
            p, dp, _ = self.law(h)
            grad = x - self.area * p
            du, dq, negative = self.solve(self.area * dp, -grad, rtol=rtol)
            if negative:
                raise NotConverged(INDEFINITE, "Hessian indefinite")
            alpha = step_limit(h, du)
            x = x + alpha * dq
            u = self.displacement(x)  # re-synchronize u = C_f q (no drift from the recurrences)
            res = float(np.max(np.abs(alpha * du)))
            if bounds and alpha == 1.0:
                # (no rate before the second full update: nothing bounds what is left)
                tail = max(_remaining(res, prev), rtol * res) if prev < math.inf else math.inf
                for u_ref, limit in bounds:
                    dev = float(np.max(np.abs(u - u_ref)))
                    if dev - tail > limit:
                        raise NotConverged(
                            OFF_BRANCH,
                            f"bound to end {dev:.3g} from a reference ({limit:.3g} allowed)",
                        )
            # Converged: the update is below tol, or (within RATE_STOP_SPAN tol) the rate of the
            # last two updates says that what is left is (one iteration fewer in most steps).
            # Only that close: near a fold two updates can shrink by chance (measured: accepting
            # from 1e-5 moved the force before a jump by 5e-4 and W_d by 1%).  What is left is the
            # rate's estimate, or the CG's own inexactness where that is larger.
            if alpha == 1.0 and (
                res < tol
                or (res < RATE_STOP_SPAN * tol and max(_remaining(res, prev), rtol * res) < tol)
            ):
                return self._accept(x, u, d, it, res)
            prev = res if alpha == 1.0 else math.inf
            if alpha == 1.0:
                rtol = min(FORCING_MAX, max(self.cg_rtol, FORCING * tol / (rtol * res)))
            else:  # a damped step: no rate to go on
                rtol = self.cg_rtol
        raise NotConverged(
            MAX_ITER, f"no convergence in {max_iter} Newton iterations (last update {res:.2e})"
        )

    def predict(self, s: State2D, t: np.ndarray, step: float, history: list) -> None:
        """No transport predictor on the grid: the path follower uses the tangent."""
        return None

    def tangent(self, s: State2D) -> np.ndarray:
        """dq/dD along the branch through ``s``: (S + W) du/dD = -A P'(H), dq/dD = S du/dD."""
        if s._tangent is None:
            w = self.area * s.dp
            # The predictor's error is Newton's to correct: at TANGENT_RTOL 1e-3 instead of
            # 1e-6 a straight-ripple cycle (3.27, 0.2, mu = 1) takes 8% fewer FFTs and its F_c
            # moves by 1e-11.
            _du, dq, _neg = self.solve(w, -w, rtol=TANGENT_RTOL)
            s._tangent = dq
        return s._tangent

    # --- energy descent (what the system does after an instability) ---------------------------
    def minimize(self, x0: np.ndarray, d: float, tol: float, max_iter: int) -> State2D:
        """Descend the energy from ``x0`` at fixed ``d`` to a stable state.

        Newton-CG on the Hessian shifted by ``tau S`` (Levenberg-Marquardt in the energy metric)
        until CG meets no negative curvature, with a backtracking (Armijo) line search on the
        energy; ``tau`` relaxes to zero near a minimum, where the Lanczos check certifies it.
        """
        x = np.array(x0, float)
        u = self.displacement(x)
        e = self.energy(x, d, u)
        if not math.isfinite(e):
            raise NotConverged(GAP_CLOSED, "start of energy descent has a closed gap")
        tau = 0.0
        for it in range(1, max_iter + 1):
            h = self.gap(u, d)
            p, dp, _ = self.law(h)
            grad = x - self.area * p
            w = self.area * dp
            while True:
                du, dq, negative = self.solve(w, -grad, shift=tau)
                if not negative:
                    break
                tau = max(4.0 * tau, 1e-2)
                if tau > 1e8:
                    raise NotConverged(
                        INDEFINITE, "energy descent: no positive-definite shift found"
                    )
            if not np.any(du):
                du, dq = self.displacement(-grad), -grad  # preconditioned steepest descent
            alpha = step_limit(h, du)
            slope = float(grad @ du)
            local = tau == 0.0 and alpha == 1.0 and float(np.max(np.abs(du))) < 1e-3
            alpha, e_new = backtrack(self.energy, x, dq, d, e, slope, alpha, local)
            x = x + alpha * dq
            u = self.displacement(x)
            e = e_new
            res = float(np.max(np.abs(alpha * du)))
            if tau == 0.0 and alpha == 1.0 and res < tol:
                try:
                    return self._accept(x, u, d, it, res)
                except NotConverged:
                    # A saddle reached by Newton steps: leave it along the unstable mode (the
                    # side of lower energy), then descend on the shifted model.
                    v, sv = self._unstable_mode
                    sc = 0.05 / max(float(np.max(np.abs(v))), 1e-300)
                    cands = [(self.energy(x + sg * sc * sv, d), sg) for sg in (1.0, -1.0)]
                    e, sg = min(cands)
                    x = x + sg * sc * sv
                    u = self.displacement(x)
                    tau = 1e-2
            elif tau > 0.0:
                tau = tau / 2.0 if tau > 1e-3 else 0.0
        raise NotConverged(MAX_ITER, f"energy descent did not converge in {max_iter} iterations")

    # --- what the path follower records -------------------------------------------------------
    def contact_mask(self, h: np.ndarray) -> np.ndarray:
        """Cells of the whole grid within the repulsive range (:func:`solver.contact2d.contact_mask`,
        H <= 1), ``h`` the unknowns'."""
        return contact_mask(self.op.unfold(h))

    def contact_measures(self, h: np.ndarray) -> tuple[float, float]:
        """Equivalent contact radius ``sqrt(A_c / pi)`` (``A_c``: area of cells with H <= 1) and
        contact fraction ``A_c / (pi r_out^2)``, ``r_out`` the outermost contact cell's distance
        from the axis plus half a cell (partial contact in troughs lowers it)."""
        m = self.contact_mask(h)
        if not np.any(m):
            return 0.0, 0.0
        a_c = self.area * float(np.count_nonzero(m))
        r_out = float(np.max(self.rc[m])) + 0.5 * max(self.op.hx, self.op.hy)
        return math.sqrt(a_c / math.pi), min(1.0, a_c / (math.pi * r_out**2))

    def contact_extents(self, h: np.ndarray) -> tuple[float, float]:
        """Extent of the contact (H <= 1) along X and along Y (units sqrt(R eps))."""
        m = self.contact_mask(h)
        if not np.any(m):
            return 0.0, 0.0
        xs, ys = self.xc[m], self.yc[m]
        return float(np.ptp(xs)) + self.op.hx, float(np.ptp(ys)) + self.op.hy

    def pressure_snapshot(self, p: np.ndarray) -> dict:
        """Pressure profiles through the sphere axis along X (``rho``, ``pressure``) and along Y
        (``pressure_y``); with an even grid the two central rows are averaged."""
        nx, ny = self.op.shape
        g = self.op.unfold(p).reshape(nx, ny)
        mx, my = ((nx - 1) // 2, nx // 2), ((ny - 1) // 2, ny // 2)
        along_x = 0.5 * (g[:, my[0]] + g[:, my[1]])
        along_y = 0.5 * (g[mx[0], :] + g[mx[1], :])
        return {
            "rho": self.op.x.copy(), "pressure": along_x, "rho_y": self.op.y.copy(),
            "pressure_y": along_y,
        }  # fmt: skip
