"""Equilibrium at fixed approach D: Newton on the total energy, stability, and energy descent.

Units contract: gap-equation units (``rho``, ``H``, ``D`` and ``u`` in eps, ``P`` in 8w/(3 eps)).

The unknown is the surface displacement ``u`` on the annuli; the gap is ``H = g0 - D - u``.  The
total energy (in units of (8w/3) R eps) is

    Pi(u) = u^T S u / 2 + sum_i A_i Psi(H_i),    grad = S u - A P(H),    Hess = S + diag(A P'(H))

(docs/physics.md §1.5).  A state is a stable equilibrium under displacement control iff ``grad = 0`` and
``Hess`` is positive definite; the factorization that Newton needs anyway certifies the latter, so
stability is checked at every accepted state, never assumed.  Newton runs in the coordinates
``z = L^-1 u`` of the compliance's Cholesky factor, where only the contact and cohesive zone's block
of the Hessian needs factorizing (:mod:`solver.system.reduced_hessian`, with the rigorous tail bound).
From :data:`solver.system.compressed.N_HODLR` annuli on (many ring contacts, nearly every annulus
in a zone) Newton, the tangent, the descents' steps and the certificate work in ``u`` with the
compressed stiffness' factorization instead (:mod:`solver.system.compressed`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sl

from solver.contact2d import CONTACT_GAP, contact_mask
from solver.interaction.kernel import lj_all
from solver.params import Scene
from solver.path.transport import TRANSPORT_ZONES, edge_positions, edge_velocities, predict_gap
from solver.status import (
    FROM_KERNEL,
    GAP_CLOSED,
    INDEFINITE,
    MAX_ITER,
    OK,
    REFACTOR,
    SLOW,
    STALLED,
    TANGENT_FAILED,
    UNSTABLE,
    NotConverged,
)
from solver.substrate.axisym import AxisymOperator
from solver.surface import initial_gap
from solver.system import compressed
from solver.system import reduced_kernels as kern
from solver.system.compressed import CompressedSteps
from solver.system.descent import (
    backtrack,
    first_possible_shift,
    provably_indefinite,
    step_limit,
)
from solver.system.reduced_hessian import ActiveFactor, CompliancePrefix

_potrf = sl.lapack.dpotrf
_potrs = sl.lapack.dpotrs

#: Newton's inner solves: relative residual of the conjugate gradients (small enough that the outer
#: iteration keeps Newton's quadratic convergence down to ``tol``) and the number of inner
#: iterations after which an old preconditioning factor is rebuilt at the iterate.
INNER_RTOL = 1e-6
INNER_RTOL_MAX = 1e-2
INNER_MAX = 6
#: The tangent only predicts (Newton corrects), so it needs fewer digits.
TANGENT_RTOL = 1e-4

#: Newton's start never has gaps below this (eps): at H = 0.5 the wall's repulsion is 1300 times
#: the peak attraction, far beyond any contact pressure of a scene (~ 2 / mu times the peak).
H_START_MIN = 0.5
#: The descent's edge moves on the moving mesh (:meth:`AxisymSystem._translate`): the shifts
#: tried, in cohesive zones (at most the fine zone's margin ahead of an edge less the remesh
#: trigger, 6 - 2, so a move keeps the edge on fine elements; a ripple's trough on the JKR side
#: is tens of cohesive zones wide), and how many iterations a failed move waits before the next
#: try.
TRANSLATE_ZONES = (1.0, 2.0, 4.0)
TRANSLATE_RETRY = 4

#: The messages of Newton's failures, by their code.
_NEWTON_FAILURES = {
    INDEFINITE: "Hessian indefinite",
    GAP_CLOSED: "gap closed",
    STALLED: "inner solve stalled",
}


@dataclass
class State:
    """A converged, stable equilibrium at approach ``d``."""

    d: float
    u: np.ndarray
    h: np.ndarray
    p: np.ndarray
    force: float
    energy: float
    chol: ActiveFactor | None  # active-set factor of the Hessian at (or within tol of) this state
    dp: np.ndarray
    iterations: int = 0
    residual: float = 0.0
    #: the mesh's collocation radii (a reference, not a copy): where the state's edges lie, for
    #: the predictor of a later state on another mesh (solver.path.transport)
    rho: np.ndarray | None = None

    @property
    def x(self) -> np.ndarray:
        """The unknown the path follower combines: here the displacement itself."""
        return self.u

    @cached_property
    def edges(self) -> np.ndarray:
        """Where the gap crosses :data:`solver.path.transport.H_MID` on the state's own mesh (the
        predictor's history; formed once, a state serves several predictions)."""
        return edge_positions(self.rho, self.h)


def contact_measures(rho: np.ndarray, area: np.ndarray, h: np.ndarray) -> tuple[float, float]:
    """Contact radius: the outermost radius where the surfaces are within the repulsive range
    (H <= CONTACT_GAP = 1, :mod:`solver.contact2d`), interpolated linearly between collocation
    points; contact fraction: the share of the disc inside that radius where H <= 1 (partial
    contact in the ripple troughs lowers it).

    Examples
    --------
    >>> rho = np.array([0.5, 1.5, 2.5])
    >>> rc, frac = contact_measures(rho, np.ones(3), np.array([0.9, 1.0, 2.0]))
    >>> rc, round(float(frac), 4)
    (1.5, 0.2829)
    """
    inside = np.flatnonzero(contact_mask(h))
    if inside.size == 0:
        return 0.0, 0.0
    i = inside[-1]
    if i + 1 < rho.size:
        h0, h1 = h[i], h[i + 1]
        rc = rho[i] + (rho[i + 1] - rho[i]) * (CONTACT_GAP - h0) / (h1 - h0)
    else:
        rc = rho[i]
    disc = np.pi * rc**2
    frac = float(np.sum(area[inside])) / disc if disc > 0 else 0.0
    return float(rc), min(1.0, frac)


class AxisymSystem(CompressedSteps):
    """Substrate + interaction + undeformed gap: the energy and its derivatives at fixed D.

    Implements :class:`solver.system.protocol.System` on the radial mesh.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> system = AxisymSystem.of(seed_case("A2"))
    >>> st = system.minimize(np.zeros(system.n), -3.0, 1e-10, 200)  # separated: a unique stable state
    >>> system.n, round(st.force, 4)
    (82, -0.0754)
    """

    @classmethod
    def of(cls, scene: Scene, settings=None) -> AxisymSystem:
        """The system a run of ``scene`` starts on: the mesh of the automatic (or ``settings``')
        resolution (:meth:`solver.resolution.Resolution.start_edges`), no predictor.

        Examples
        --------
        >>> from solver.params import seed_case
        >>> AxisymSystem.of(seed_case("A2")).n
        82
        """
        from solver.settings import Settings

        return cls.build(scene, (settings or Settings()).resolve(scene).start_edges()[0])

    @classmethod
    def build(cls, scene: Scene, edges: np.ndarray, transport: float | None = None) -> AxisymSystem:
        """The system of ``scene`` on the annuli with radii ``edges`` (sqrt(R eps))."""
        op = AxisymOperator.build(edges, scene.mu)
        return cls(op, initial_gap(scene, op.rho), transport)

    def __init__(self, op: AxisymOperator, g0: np.ndarray, transport: float | None = None):
        self.op = op
        #: the largest distance over which the predictor carries an edge's profile along
        #: (solver.path.transport); None: the tangent predicts
        self.transport = transport
        self.g0 = np.asarray(g0, float)
        self.n = op.n
        self.area = op.area
        self.diag_idx = np.diag_indices(self.n)
        self.compliance = op.compliance
        self.prefix = CompliancePrefix(self.compliance, op.chol_upper.T)
        self.prefix.remember = transport is not None  # the moving mesh (solver.path.remesh)
        #: large meshes work in u with the compressed stiffness (solver.system.compressed)
        self.compressed = self.n >= compressed.N_HODLR

    @property
    def stiff(self) -> np.ndarray:
        """``S = Cf^-1`` (formed on first use: :attr:`AxisymOperator.stiffness`)."""
        return self.op.stiffness

    @cached_property
    def scale(self) -> float:
        """The elastic stiffness' scale (mean of ``S``'s diagonal): the descent's shifts (read
        at every shifted descent iteration, so formed once)."""
        return float(np.mean(np.diag(self.stiff)))

    # --- pieces -------------------------------------------------------------------------------
    def gap(self, u: np.ndarray, d: float) -> np.ndarray:
        return self.g0 - d - u

    def displacement(self, x: np.ndarray) -> np.ndarray:
        """The unknown is the displacement: identity (the 2D system maps forces to u here)."""
        return x

    def contact_measures(self, h: np.ndarray) -> tuple[float, float]:
        """Contact radius and fraction (:func:`contact_measures` on this mesh)."""
        return contact_measures(self.op.rho, self.area, h)

    def pressure_snapshot(self, p: np.ndarray) -> dict:
        """What a pressure record holds: radii and the pressure on the annuli."""
        return {"rho": self.op.rho.copy(), "pressure": p.copy()}

    def law(self, h: np.ndarray):
        p, dp, psi = np.empty(self.n), np.empty(self.n), np.empty(self.n)
        lj_all(h, p, dp, psi)
        return p, dp, psi

    def energy(self, u: np.ndarray, d: float) -> float:
        h = self.gap(u, d)
        if np.any(h <= 0.0):
            return math.inf
        _p, _dp, psi = self.law(h)
        return self._elastic(u) + float(self.area @ psi)

    def _elastic(self, u: np.ndarray, z: np.ndarray | None = None) -> float:
        """``u^T S u / 2``: ``z^T z / 2`` with ``z = L^-1 u`` (``z`` if given); on a large mesh
        from the symmetric product with ``S`` (its path never forms ``L`` column-major)."""
        if z is None and self.compressed:
            return 0.5 * float(u @ self.stiff_mv(u))
        z = self.prefix.to_z(u) if z is None else z
        return 0.5 * float(z @ z)

    def force(self, p: np.ndarray) -> float:
        return self.op.force(p)

    def hessian(self, dp: np.ndarray) -> np.ndarray:
        hess = self.stiff.copy()
        hess[self.diag_idx] += self.area * dp
        return hess

    def state(self, u, d, iterations=0, residual=0.0) -> State:
        """The state at ``u``, its stability proved (:meth:`_certified`)."""
        return self._certified(u, None, d, None, iterations, residual)

    # --- Newton (continuation corrector) ------------------------------------------------------
    def newton(
        self,
        u0: np.ndarray,
        d: float,
        tol: float,
        max_iter: int,
        chol: ActiveFactor | None = None,
        bounds: list[tuple[np.ndarray, float]] | None = None,
    ) -> State:
        """Newton from ``u0`` to a stable equilibrium at ``d`` (``bounds``, the protocol's early
        refusal, are not used: the radial Newton converges in a few iterations from any start).

        The iteration runs in ``z = L^-1 u`` (:mod:`solver.system.reduced_hessian`), where the Hessian is
        ``M = I + L^T W L`` and only the contact and cohesive zone's block needs a factorization.
        Each Newton step solves with the current ``M`` by conjugate gradients, preconditioned with
        an active factor: ``chol`` (that of the previous state on the branch) while it keeps the
        inner iterations few, a fresh one at the iterate once it does not.  The steps are exact
        Newton steps up to the inner tolerance, so the outer iteration converges quadratically
        whatever the factor's age.  The state is accepted only after stability *at the converged
        state* has been proved (Perron-Frobenius bound, else the active factor with its tail
        bound, else the whole mesh); that factor serves the next tangent and Newton steps.

        Raises
        ------
        NotConverged
            When an iterate has an indefinite Hessian (no stable state near ``u0``), a gap closes,
            the converged state is unstable, or ``max_iter`` is reached.
        """
        if self.compressed:
            return self._newton_u(u0, d, tol, max_iter, chol)
        pre = self.prefix
        u = np.array(u0, dtype=float)
        # A predicted start may close gaps ahead of a fast-moving edge (the tangent is linear in
        # D, the gap there is not): start those nodes at the wall's reach instead; Newton then
        # finds the equilibrium as from any start, and nothing else is changed.
        h = self.gap(u, d)
        low = h < H_START_MIN
        if np.any(low):
            u[low] -= H_START_MIN - h[low]
        z = pre.to_z(u)
        fac = chol
        fresh = chol is None
        res = np.full(1, np.inf)
        done = 0
        while done < max_iter:
            if fac is None:
                h = self.gap(u, d)
                if h.min() <= 0.0:
                    raise NotConverged(GAP_CLOSED, "gap closed")
                fac = pre.factor(self.area * self.law(h)[1], certify=False)
                if fac is None:
                    raise NotConverged(INDEFINITE, "Hessian indefinite")
                fresh = True
            status, it = kern.newton_core(
                pre.lower, pre.lower32, fac.kernel_args(), self.g0, d, self.area, z, u, tol, max_iter - done,
                INNER_RTOL, INNER_RTOL_MAX, 200 if fresh else INNER_MAX, res,
            )  # fmt: skip
            done += it
            code = FROM_KERNEL.get(status, STALLED)
            if code == OK:
                return self._certified(u, z, d, fac, done + 1, float(res[0]))
            if code == REFACTOR and not fresh:
                fac = None  # the old factor no longer preconditions well: rebuild it here
                continue
            if code == MAX_ITER:
                break
            raise NotConverged(code, _NEWTON_FAILURES.get(code, "inner solve stalled"))
        raise NotConverged(
            MAX_ITER, f"no convergence in {max_iter} Newton iterations (last update {res[0]:.2e})"
        )

    def _certified(self, u, z, d, fac, iterations, residual) -> State:
        """The state at ``u`` once its stability is proved (else :class:`NotConverged`)."""
        h = self.gap(u, d)
        if h.min() <= 0.0:
            raise NotConverged(GAP_CLOSED, "gap closed")
        p, dp, psi = self.law(h)
        if fac is None or not self.stable_by_bound(dp):
            if self.compressed:
                fac = self._certify_u(self.area * dp)
            else:
                fac = self.prefix.factor(self.area * dp, certify=True)
                if fac is None:
                    raise NotConverged(UNSTABLE, "converged to an unstable state")
        # (stable by the bound: the last factor is kept to precondition the next steps)
        e = self._elastic(u, z) + float(self.area @ psi)
        return State(d, u, h, p, self.force(p), e, fac, dp, iterations, residual, self.op.rho)

    def stable_by_bound(self, dp: np.ndarray, margin: float = 0.05) -> bool:
        """A sufficient condition for a positive definite Hessian, at the cost of one mat-vec.

        With ``W = diag(A P')`` split into ``W+ - W-``, ``S + W`` is congruent (by ``Cf^(1/2)``) to
        ``I + Cf^(1/2) W Cf^(1/2)``, which dominates ``I - Cf^(1/2) W- Cf^(1/2)``; that is positive
        definite if the spectral radius of the non-negative matrix ``W-^(1/2) Cf W-^(1/2)`` is
        below 1, and its largest row sum bounds that radius (Perron-Frobenius).  The bound holds
        whenever the attraction is weak against the elastic stiffness (out of contact); near a fold
        it fails and the active-set factorization decides.
        """
        neg = np.maximum(-self.area * dp, 0.0)
        if not neg.any():
            return True
        # Cf's entries are positive, so a row sum is at least its diagonal term: where that alone
        # reaches the bound (every state in contact on the JKR side), the mat-vec is not needed.
        if float(np.max(neg * self.prefix.cf_diag)) >= 1.0 - margin:
            return False
        wn = np.sqrt(neg)
        return float(np.max(wn * (self.compliance @ wn))) < 1.0 - margin

    def predict(
        self, s: State, t: np.ndarray, step: float, history: list[State]
    ) -> np.ndarray | None:
        """The unknown predicted ``step`` in D ahead by carrying the edges along
        (:func:`solver.path.transport.predict_gap`; ``history``, earlier states of the branch on this
        mesh or an earlier one, gives the edge's path), or None where the tangent predicts."""
        if self.transport is None:
            return None
        past = [(b.d - s.d, b.edges) for b in history[-2:]]
        h = predict_gap(self.op.rho, s.h, -1.0 - t, step, self.transport, past)
        return self.g0 - (s.d + step) - h

    def tangent(self, s: State) -> np.ndarray:
        """du/dD along the branch through ``s``: Hess du/dD = -A P'(H) (from d grad / dD).

        In ``z`` the Hessian is ``M = I + L^T W L``, positive definite at a stable state: conjugate
        gradients preconditioned with the state's active factor solve it to round-off in a few
        iterations; a factor too old for that is rebuilt at the state first.
        """
        if self.compressed:
            return self._tangent_u(s)
        pre = self.prefix
        w = self.area * s.dp
        b = -pre.lt(w)
        t, status = pre.solve_hess(w, b, s.chol, TANGENT_RTOL, INNER_MAX)
        if status != OK:
            s.chol = pre.factor(w, certify=False)
            t, status = pre.solve_hess(w, b, s.chol, TANGENT_RTOL, 200)
            if status != OK:
                raise NotConverged(TANGENT_FAILED, f"tangent solve failed ({status})")
        return pre.to_u(t)

    # --- energy descent (what the system does after an instability) ---------------------------
    def minimize(self, u0: np.ndarray, d: float, tol: float, max_iter: int) -> State:
        """Descend the energy from ``u0`` at fixed ``d`` to a stable state.

        Newton steps on a Hessian shifted by ``tau I`` until it is positive definite (Levenberg-
        Marquardt), with a backtracking line search on the energy; the shift goes to zero as the
        iterate reaches a minimum.  Unshifted steps come from the active factor and conjugate
        gradients where they can (a descent direction is required), shifted ones from the dense
        Cholesky (on large meshes both from the compressed factorization,
        :mod:`solver.system.compressed`); the converged state is certified like Newton's
        (:meth:`state`).
        """
        u = u0.copy()
        e = self.energy(u, d)
        if not math.isfinite(e):
            raise NotConverged(GAP_CLOSED, "start of energy descent has a closed gap")
        tau = None  # the shift, once one is needed (its scale forms S)
        pre = self.prefix
        fac = None  # the last active factor: preconditions the next convex steps while it can
        soft = None  # the last shifted step (first_possible_shift)
        next_try = 1
        for it in range(1, max_iter + 1):
            h = self.gap(u, d)
            p, dp, _ = self.law(h)
            # S u - A P (a large mesh: one symmetric product instead of two triangular solves)
            su = self.stiff_mv(u) if self.compressed else pre.lt_solve(pre.to_z(u))
            grad = su - self.area * p
            # Where the Hessian is positive definite, the Newton step in z = L^-1 u from the active
            # factor and conjugate gradients (cheap); where not, the shifted dense factorization.
            step, fac = self._convex_step(pre, dp, grad, fac)
            shifted = False
            if step is None:
                tau = 1e-6 * self.scale if tau is None else tau
                step, tau, shifted = self._shifted_step(dp, grad, tau, soft, fac)
                if shifted:
                    soft = step  # (along the lowest mode, which the shifted step magnifies)
            alpha = step_limit(h, step)
            local = not shifted and alpha == 1.0 and float(np.max(np.abs(step))) < 1e-3
            slope = float(grad @ step)
            alpha, e_new = backtrack(self.energy, u, step, d, e, slope, alpha, local)
            u = u + alpha * step
            e = e_new
            res = float(np.max(np.abs(alpha * step)))
            if self.transport is not None and not local and it >= next_try:
                # A jump's edge crawls under Newton's steps (a fraction of a cohesive zone each:
                # a step is linear in u, the edge's profile moves nonlinearly); a move that
                # carries it along as a whole, taken where it lowers the energy, saves most of
                # them (measured at mu = 10: the smooth sphere's jump-in 70 + 35 + 48 + 46 + 40
                # iterations over five meshes -> 52 + 18 + 11 + 23 + 19).
                u_t, e_t = self._translate(u, d, e, step)
                if u_t is None:
                    next_try = it + TRANSLATE_RETRY
                else:
                    u, e, res = u_t, e_t, math.inf
            if not shifted and alpha == 1.0 and res < tol:
                return self.state(u, d, it, res)
            if shifted:
                # Levenberg-Marquardt: a step the gaps or the line search had to cut means the
                # shifted model was trusted too far (along the soft mode it is enormous): damp
                # more; a full step, less.
                tau = tau * 4.0 if alpha < 0.25 else max(tau / 2.0, 1e-6 * self.scale)
        raise NotConverged(MAX_ITER, f"energy descent did not converge in {max_iter} iterations")

    def _shifted_step(
        self, dp: np.ndarray, grad: np.ndarray, tau: float, soft: np.ndarray | None,
        fac: ActiveFactor | None,
    ) -> tuple[np.ndarray, float, bool]:  # fmt: skip
        """The descent's step where the convex one is not taken: ``-(S + W)^-1 grad`` if the
        dense Hessian factorizes, else ``-(S + W + tau I)^-1 grad`` with the first shift (of
        ``tau, 4 tau, ...``) that does; returns ``(step, tau, shifted)``."""
        if self.compressed:
            return self._shifted_step_u(dp, grad, tau)
        hess = self.hessian(dp)
        # Factorizations that provably fail are not tried: without a factor the active
        # set's factorization proved the Hessian indefinite (it fails only where the
        # exact test does), and a shift below first_possible_shift's leaves a negative
        # eigenvalue (provably_indefinite; at (30, 0.4, mu = 10) 414 of the descents'
        # 606 dense factorizations failed).  The shifts and steps stay as they were.
        chol, info = (None, 1)
        if fac is not None and not provably_indefinite(hess, soft):
            chol, info = _potrf(hess, lower=0, clean=0, overwrite_a=0)
        shifted = info != 0
        while info != 0:
            # Not convex here: shift until positive definite (a trust-region-like step).
            tau = first_possible_shift(hess, soft, tau)
            a = hess.copy()
            a[self.diag_idx] += tau
            chol, info = _potrf(a, lower=0, clean=0, overwrite_a=1)
            if info != 0:
                tau *= 4.0
        step, _ = _potrs(chol, -grad, lower=0)
        return step, tau, shifted

    def _translate(
        self, u: np.ndarray, d: float, e: float, step: np.ndarray
    ) -> tuple[np.ndarray | None, float]:
        """Carry each edge (where the gap crosses :data:`solver.path.transport.H_MID`) the way the
        descent's last step moves it, by :data:`TRANSLATE_ZONES` cohesive zones in turn while
        the energy falls: the profile within the transport width shifted whole, the shift
        tapered off beyond (as the predictor's for a receding edge, :mod:`solver.path.transport`).

        Returns ``(u, e)`` of the lowest energy found, or ``(None, e)`` where no move lowers it.
        Only a move that lowers the energy is kept, so the descent stays a descent and ends at a
        certified minimum as before.
        """
        rho = self.op.rho
        h = self.gap(u, d)
        zone = self.transport / TRANSPORT_ZONES
        best_u, best_e = None, e
        for rho_e, v in edge_velocities(rho, h, -step):
            if v == 0.0:
                continue
            w = min(self.transport, 0.5 * rho_e)
            u_b = u if best_u is None else best_u
            base = h if best_u is None else self.gap(best_u, d)
            near = _WindowEnergy(self, u_b, d) if self.compressed else None
            for k in TRANSLATE_ZONES:
                s = math.copysign(k * zone, v)
                taper = np.clip(1.0 - np.abs(rho - rho_e - s) / w, 0.0, 1.0)
                src = np.clip(rho - s * taper, rho[0], rho[-1])  # where each node's gap comes from
                if near is None:
                    u_t = self.g0 - d - np.interp(src, rho, base)
                    e_t = self.energy(u_t, d)
                else:
                    # A large mesh: only the window moves (u elsewhere kept to the bit), and
                    # its energy is the base's plus the window's terms (~12 energies a call,
                    # each a product with S: 3.5 s of a 72 s cycle at (50, 0.4, mu = 20)).
                    win = np.flatnonzero(taper)
                    if win.size == 0:
                        break
                    i0, i1 = int(win[0]), int(win[-1]) + 1
                    u_t = u_b.copy()
                    u_t[i0:i1] = self.g0[i0:i1] - d - np.interp(src[i0:i1], rho, base)
                    e_t = near.energy(u_t, i0, i1)
                if not e_t < best_e:
                    break
                best_u, best_e = u_t, e_t
        return best_u, best_e

    def _convex_step(
        self, pre: CompliancePrefix, dp: np.ndarray, grad: np.ndarray, fac: ActiveFactor | None
    ) -> tuple[np.ndarray | None, ActiveFactor | None]:
        """The Newton step ``-Hess^-1 grad`` if the Hessian is positive definite (by conjugate
        gradients in ``z``, preconditioned with ``fac`` while a few iterations do, else with a
        fresh active factor), else None; and the factor to keep."""
        if self.compressed:
            return self._convex_step_u(dp, grad, fac)
        w = self.area * dp
        b = -pre.lt(grad)
        dz, status = (None, SLOW) if fac is None else pre.solve_hess(w, b, fac, 1e-10, INNER_MAX)
        if status == SLOW:
            fac = pre.factor(w, certify=False)
            if fac is None:
                return None, None
            dz, status = pre.solve_hess(w, b, fac, 1e-10, 200)
        if status != OK:
            return None, fac
        step = pre.to_u(dz)
        # CG need not meet a direction of negative curvature: take only a descent direction
        return (step if float(grad @ step) < 0.0 else None), fac


class _WindowEnergy:
    """The energy of states that differ from a base state ``u_b`` only on a window of annuli
    ``i0:i1`` (:meth:`AxisymSystem._translate` on a large mesh): with ``u = u_b + t``,

        u^T S u / 2 = u_b^T S u_b / 2 + t^T (S u_b) + t^T S_ww t / 2,

    one product with ``S`` for the base (kept by :meth:`CompressedSteps.stiff_mv` where the
    descent has just formed it) and the window's block for each state; the interaction's part
    is summed over every annulus as always."""

    def __init__(self, system: AxisymSystem, u_b: np.ndarray, d: float):
        self.system, self.u_b, self.d = system, u_b, d
        self.su_b = system.stiff_mv(u_b)
        self.elastic_b = 0.5 * float(u_b @ self.su_b)

    def energy(self, u: np.ndarray, i0: int, i1: int) -> float:
        """:meth:`AxisymSystem.energy` of ``u`` (equal to ``u_b`` outside ``i0:i1``)."""
        sys_ = self.system
        h = sys_.gap(u, self.d)
        if np.any(h <= 0.0):
            return math.inf
        _p, _dp, psi = sys_.law(h)
        t = u[i0:i1] - self.u_b[i0:i1]
        elastic = (
            self.elastic_b + float(t @ self.su_b[i0:i1])
            + 0.5 * float(t @ (sys_.stiff[i0:i1, i0:i1] @ t))
        )  # fmt: skip
        return elastic + float(sys_.area @ psi)
