"""Active-set factorization of the radial Hessian ``S + diag(w)`` and its stability certificate.

Units contract: gap-equation units; ``w = A P'(H)`` (annulus area times the slope of the pressure
law, units of the stiffness ``S``); vectors ``u`` in eps.

With the compliance factorized once per run, ``Cf = L L^T`` (``L`` lower triangular, annuli in radial
order), the coordinates ``z = L^-1 u`` turn the elastic energy into ``z^T z / 2`` and the Hessian into

    M = L^T (S + W) L = I + L^T W L = I + sum_i w_i l_i l_i^T,        l_i = row i of L.

Row ``i`` of ``L`` is zero beyond column ``i``, so the annuli of the contact and cohesive zone, a
prefix ``i < m`` of the mesh, only touch the leading ``m x m`` block: ``M = diag(K, I) + E`` with

    K = I_m + L_m^T W_m L_m,        E = sum_(i >= m) w_i l_i l_i^T,   ||E|| <= sum_(i >= m) |w_i| Cf_ii.

Out there ``|w|`` is small (the law's tail), so ``m`` is a fraction of the mesh (a third to a half
on the seed cases) and ``K`` costs a tenth of the full factorization or less.  ``diag(K, I)^-1``
preconditions the conjugate-gradient solves of Newton's steps (:mod:`solver.system.reduced_kernels`), and
it certifies stability rigorously: with ``eps_F = sum_(i >= m) max(-w_i, 0) Cf_ii`` (the trace of
the negative part of ``E``, which bounds its norm),

    lambda_min(M) >= min(lambda_min(K), 1) - eps_F,

so a Cholesky factorization of ``K - eps_F I`` that succeeds (with ``eps_F < 1``) proves ``S + W``
positive definite.  Where the bound is too crude (a state near a fold, ``lambda_min(M)`` comparable
to the tail), ``m`` grows, up to the whole mesh (``E = 0``: exact).

With many ring contacts the outermost ring's zone makes the prefix the whole mesh, and the two Gram
products and the Cholesky factorization of ``K`` cost ``~m^3``.  From :data:`N_ACTIVE` annuli on
the factor is the active set's instead (:meth:`CompliancePrefix.factor_active`): Woodbury's
identity on the annuli whose weight is not in the tail, one Cholesky factorization of their
``k <= m`` unknowns split into the repulsive and the attractive ones (``k^3 / 3``), with the same
certificate by Sylvester's law of inertia.  Its solves cost two more products with the active
rows of ``L`` than the prefix block's, which is why small meshes keep the prefix.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sl

from solver.status import INDEFINITE, OK, SLOW
from solver.system import reduced_kernels as kern

_potrf = sl.lapack.dpotrf
_lauum = sl.lapack.dlauum
_spotrf = sl.lapack.spotrf
_slauum = sl.lapack.slauum
_trmv = sl.blas.dtrmv
_trsv = sl.blas.dtrsv
#: (potrf, trsm, syrk) by precision, for the active-set factor
_ACTIVE_LAPACK = {
    np.float64: (sl.lapack.dpotrf, sl.blas.dtrsm, sl.blas.dsyrk),
    np.float32: (sl.lapack.spotrf, sl.blas.strsm, sl.blas.ssyrk),
}

#: The tail left out of the active block may perturb ``M`` by at most this much (its trace bound):
#: the preconditioned Hessian is then within this of the identity (a fresh factor), and the
#: certificate loses at most this much of the spectrum.
TAIL = 0.05
#: The active-set certificate's tail (its first try; the exact one, no tail, decides where it
#: fails): small against the edge's soft mode (lambda_min ~ 0.01 on the JKR side), so that the
#: first try seldom fails, and still dropping the open gaps' annuli, whose weights are ~1e-6.
CERT_TAIL = TAIL / 100.0
#: From this many annuli on, the factor is the active set's (:meth:`CompliancePrefix.factor_active`):
#: its cost is ``k^3 / 3`` for ``k`` active annuli against the prefix block's ``m^3`` (two Gram
#: products and a Cholesky factorization of the prefix ``m >= k``), at the price of two more
#: matrix-vector products per preconditioned iteration, which small meshes feel more.
N_ACTIVE = 600


#: The prefix kind's (empty) rows of ``G``, as the compiled solves take them.
_NO_ROWS = np.empty((0, 0), np.float32)


@dataclass
class ActiveFactor:
    """A factor that preconditions ``M`` and, in double precision, certifies it; one of two kinds.

    The prefix kind: Cholesky factor (lower, row-major for the compiled solves) of ``K - shift I``
    on the leading ``m`` annuli.  The active-set kind (``idx`` not empty; ``m = 0``): the block
    factors of ``Q = sgn(W) + a Cf_AA a`` on the active annuli ``idx`` (repulsive first,
    ``a = sqrt(|w| / (1 - shift))``), :meth:`CompliancePrefix.factor_active`.  Either kind is in
    single precision where it only preconditions (no certificate).
    """

    m: int
    chol: np.ndarray
    shift: float
    idx: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    scale: np.ndarray = field(default_factory=lambda: np.empty(0))
    n_pos: int = 0
    #: the active set's factors: ``R = rc rc^T``, ``X^T`` and ``T = tc tc^T`` (row-major), and
    #: ``G = a E L`` (single precision, up to the last active annulus' column)
    rc: np.ndarray | None = None
    xt: np.ndarray | None = None
    tc: np.ndarray | None = None
    rows: np.ndarray | None = None

    def kernel_args(self) -> tuple:
        """The factor as the compiled solves take it (:func:`reduced_kernels.apply_precondition`)."""
        if self.rc is None:
            empty = np.empty((0, 0), self.chol.dtype)
            return (self.chol, self.m, _NO_ROWS, 0, empty, empty, empty)
        empty = np.empty((0, 0), self.rc.dtype)
        return (empty, 0, self.rows, self.n_pos, self.rc, self.xt, self.tc)


class CompliancePrefix:
    """``Cf = L L^T`` and the active-set factorizations of ``I + L^T W L`` built from it."""

    def __init__(self, compliance: np.ndarray, lower: np.ndarray | None = None):
        """``lower``: ``L`` if already known (the operator's factor, transposed)."""
        self._lower = lower
        self.cf = compliance  # (a reference: the active-set factor gathers its blocks)
        self.cf_diag = np.ascontiguousarray(np.diag(compliance))
        self.n = compliance.shape[0]
        #: the tail bound the last factorization of each kind (certificate or not) succeeded with:
        #: the next starts there.  On the JKR side the edge's soft mode (lambda_min(K) ~ 0.01)
        #: lies below TAIL's shift, so every certificate first failed at TAIL and was repeated
        #: with a tenth of it (measured at mu = 10: 343 failed of 680 attempts).
        self.tail_hint = {True: TAIL, False: TAIL}
        #: whether the hint moves (the moving mesh, whose edge's soft mode is systematic); on a
        #: uniform mesh a fold's small tail would stay for the rest of the run (A3: +12% time)
        self.remember = False

    @cached_property
    def lower(self) -> np.ndarray:
        """``L``, column-major (formed on first use: a large mesh's compressed path never needs
        it, and its copy took 1.4-4.3 s of a 90 s cycle at (50, 0.4, mu = 20))."""
        lower = np.linalg.cholesky(self.cf) if self._lower is None else self._lower
        return np.asfortranarray(lower)

    @cached_property
    def lower32(self) -> np.ndarray:
        """``L`` in single precision: the inner solves only (formed on first use: a large mesh's
        compressed path never needs it)."""
        return self.lower.astype(np.float32, order="F")

    # --- coordinates ----------------------------------------------------------------------------
    def to_u(self, z: np.ndarray) -> np.ndarray:
        """``u = L z``."""
        return _trmv(self.lower, z, lower=1)

    def to_z(self, u: np.ndarray) -> np.ndarray:
        """``z = L^-1 u``."""
        return _trsv(self.lower, u, lower=1)

    def lt(self, f: np.ndarray) -> np.ndarray:
        """``L^T f`` (a nodal force seen in ``z``)."""
        return _trmv(self.lower, f, lower=1, trans=1)

    def lt_solve(self, z: np.ndarray) -> np.ndarray:
        """``L^-T z``: with ``z = L^-1 u`` this is ``S u``, the elastic force (``S = Cf^-1``)."""
        return _trsv(self.lower, z, lower=1, trans=1)

    def hess_z(self, w: np.ndarray, t: np.ndarray) -> np.ndarray:
        """``M t = t + L^T (w * L t)``."""
        out, tmp = np.empty_like(t), np.empty_like(t)
        kern.hess_mv(self.lower32, w, t, tmp, out)
        return out

    def solve_hess(
        self, w: np.ndarray, b: np.ndarray, fac: ActiveFactor, rtol: float, max_iter: int
    ) -> tuple[np.ndarray | None, str]:
        """``M^-1 b`` by conjugate gradients preconditioned with ``diag(K, I)^-1``.

        Returns ``(x, OK)``; ``(None, SLOW)`` when ``max_iter`` iterations do not reach the
        relative residual ``rtol`` (the factor is too far from ``M``: rebuild it); ``(None,
        INDEFINITE)`` (codes of :mod:`solver.status`) when a search direction has non-positive curvature, which proves ``M``
        (hence ``S + W``) not positive definite.  With a good factor a few iterations suffice: the
        preconditioned spectrum is that of ``I`` plus the small tail and the factor's age.
        """
        b = np.ascontiguousarray(b, dtype=float)
        x = np.empty_like(b)
        status, _k = kern.pcg(self.lower32, fac.kernel_args(), w, b, rtol, max_iter, x)
        if status == kern.OK:
            return x, OK
        return None, INDEFINITE if status == kern.INDEFINITE else SLOW

    # --- the active block -----------------------------------------------------------------------
    def prefix(self, w: np.ndarray, tail: float | None = None) -> int:
        """Smallest ``m`` whose tail bound ``sum_(i >= m) |w_i| Cf_ii`` is at most ``tail``
        (default :data:`TAIL`)."""
        tail = TAIL if tail is None else tail
        cum = np.cumsum((np.abs(w) * self.cf_diag)[::-1])
        over = np.flatnonzero(cum > tail)
        return self.n - int(over[0]) if over.size else 0

    def factor(self, w: np.ndarray, certify: bool, m_min: int = 0) -> ActiveFactor | None:
        """Factor the active block (at least ``m_min`` annuli) for ``w``; ``None`` when even the
        whole mesh's Hessian is not positive definite.

        With ``certify`` the factor is of ``K - eps_F I`` and its existence proves ``S + W``
        positive definite (module docstring).  Without it the factor of ``K`` itself serves a
        Newton step.  Either way, where the truncated block fails (the tail bound is too crude near
        a fold) the whole mesh is taken, where the factorization is exact.
        """
        if self.n >= N_ACTIVE:
            return self.factor_active(w, certify)
        tail = self.tail_hint[certify]
        m = min(self.n, max(self.prefix(w, tail), m_min))
        while True:
            shift = float(np.sum(np.maximum(-w[m:], 0.0) * self.cf_diag[m:])) if certify else 0.0
            fac = self._factor_block(w, m, shift, single=not certify) if shift < 1.0 else None
            if fac is None and not certify and m == self.n:
                # the whole mesh failed in single precision: that may be rounding, so double
                # precision decides whether the Hessian is positive definite
                fac = self._factor_block(w, m, shift)
            if fac is not None:
                if self.remember:
                    self.tail_hint[certify] = max(tail, TAIL / 100.0)
                return fac
            if m == self.n:
                return None
            # The bound failed (a state near a fold, lambda_min(M) ~ the tail): a block with a
            # tenth of the tail, then the whole mesh, where the factorization is exact.
            tail /= 10.0
            m_next = self.prefix(w, tail) if tail > TAIL / 50.0 else self.n
            m = max(m_next, min(self.n, m + 8))

    def _factor_block(
        self, w: np.ndarray, m: int, shift: float, single: bool = False
    ) -> ActiveFactor | None:
        """``single``: in single precision (half the cost; a preconditioner's error of ~1e-7
        relative only slows the conjugate gradients by as little); never for a certificate."""
        if m == 0:
            return ActiveFactor(0, np.empty((0, 0)), shift)
        block = (self.lower32 if single else self.lower)[:m, :m]
        lauum, potrf = (_slauum, _spotrf) if single else (_lauum, _potrf)
        wm = w[:m].astype(block.dtype)
        # L_m^T W L_m from the two signed parts; each scaled factor stays lower triangular, so
        # dlauum forms its Gram matrix at a third of a general product's cost.  The repulsive
        # (positive) rows end at the contact edge, and row i touches columns <= i only, so their
        # part lives in the leading block up to the last of them.
        neg = np.sqrt(np.maximum(-wm, 0.0))
        k = lauum(neg[:, None] * block, lower=1)[0]
        k *= -1.0
        pos = np.flatnonzero(wm > 0.0)
        if pos.size:
            p = int(pos[-1]) + 1
            sp = np.sqrt(np.maximum(wm[:p], 0.0))
            k[:p, :p] += lauum(sp[:, None] * block[:p, :p], lower=1)[0]
        k[np.diag_indices(m)] += 1.0 - shift
        chol, info = potrf(k, lower=1, clean=0, overwrite_a=1)
        if info != 0:
            return None
        return ActiveFactor(m, np.ascontiguousarray(chol), shift)

    # --- the active set ---------------------------------------------------------------------
    def factor_active(self, w: np.ndarray, certify: bool) -> ActiveFactor | None:
        """The active-set factor for ``w``; ``None`` when the Hessian is not positive definite.

        Woodbury's identity on the annuli ``A`` with a weight, ``M_A = I + L^T E^T W_A E L``:

            M_A^-1 = I - L^T E^T a Q^-1 a E L,      Q = sgn(W_A) + a Cf_AA a,   a = |W_A|^(1/2),

        and by Sylvester's law of inertia (Haynsworth's on ``[[S, E^T], [E, -W_A^-1]]``) ``S + W_A``
        is positive definite iff ``Q`` has as many negative eigenvalues as ``W_A`` has negative
        weights.  With the repulsive annuli ``P`` first and the attractive ``N`` after, ``Q``'s
        leading block ``R = I + a_P Cf_PP a_P`` is positive definite, and with ``X = rc^-1 B``
        (``R = rc rc^T``, ``B = a_P Cf_PN a_N``) the Schur complement is ``-T``,
        ``T = I - a_N Cf_NN a_N + X^T X``: ``S + W_A`` is positive definite iff ``T`` is, so a
        Cholesky factorization of ``T`` that succeeds proves it.  The cost is that of one
        factorization of ``k = |A|`` unknowns, ``k^3 / 3``.

        The tail (the annuli of smallest ``|w_i| Cf_ii``, summing to at most :data:`TAIL` for a
        preconditioner, :data:`CERT_TAIL` for a certificate) is left out; a certificate counts it
        as the prefix factor does, ``a`` scaled by ``(1 - eps_F)^(-1/2)``: a factor then proves
        ``(1 - eps_F) I + L^T W_A L``, hence ``M``, positive definite.  Where that fails, the
        exact test (every annulus with a weight) decides.

        Examples
        --------
        >>> cf = np.array([[2.0, 1.0], [1.0, 2.0]]); pre = CompliancePrefix(cf)
        >>> pre.factor_active(np.array([1.0, -0.1]), certify=True) is not None  # S + W definite
        True
        >>> pre.factor_active(np.array([1.0, -2.0]), certify=True) is None
        True
        """
        score = np.abs(w) * self.cf_diag
        dtype = np.float64 if certify else np.float32
        for budget in (CERT_TAIL if certify else TAIL, 0.0):
            if budget > 0.0:
                order = np.argsort(score)
                n_tail = int(np.searchsorted(np.cumsum(score[order]), budget, side="right"))
                keep = np.ones(self.n, bool)
                keep[order[:n_tail]] = False
            else:
                keep = w != 0.0
            shift = (
                float(np.sum(np.maximum(-w[~keep], 0.0) * self.cf_diag[~keep])) if certify else 0.0
            )
            fac = self._factor_active(w, keep, shift, dtype)
            if fac is None and dtype is np.float32:
                # single precision failed: that may be rounding, so double precision decides
                dtype = np.float64
                fac = self._factor_active(w, keep, shift, dtype)
            if fac is not None or budget == 0.0:
                return fac
        return None

    def _factor_active(
        self, w: np.ndarray, keep: np.ndarray, shift: float, dtype
    ) -> ActiveFactor | None:
        """The block factors of :meth:`factor_active` on the annuli ``keep``, or None where ``T``
        (or, by rounding only, ``R``) is not positive definite."""
        potrf, trsm, syrk = _ACTIVE_LAPACK[dtype]
        pos = np.flatnonzero(keep & (w > 0.0))
        neg = np.flatnonzero(keep & (w < 0.0))
        scale = np.sqrt(np.abs(w) / (1.0 - shift))
        a_p, a_n = scale[pos], scale[neg]
        cf = self.cf
        # Symmetric blocks are built in C order and passed transposed (Fortran order, no copy):
        # the upper factor U (Q_block = U^T U) read in C order is the row-major lower factor.
        r = (a_p[:, None] * cf[np.ix_(pos, pos)] * a_p[None, :]).astype(dtype)
        r[np.diag_indices_from(r)] += 1.0
        u_r, info = potrf(r.T, lower=0, clean=0, overwrite_a=1)
        if info != 0:
            return None
        # X^T = B^T U^-1 (a solve from the right), B^T = a_N Cf_NP a_P
        bt = (a_n[:, None] * cf[np.ix_(neg, pos)] * a_p[None, :]).astype(dtype)
        xt = (
            trsm(1.0, u_r, np.asfortranarray(bt), side=1, lower=0, overwrite_b=1)
            if pos.size
            else bt
        )
        t = -(a_n[:, None] * cf[np.ix_(neg, neg)] * a_n[None, :]).astype(dtype)
        t[np.diag_indices_from(t)] += 1.0
        if pos.size and neg.size:
            t = syrk(1.0, xt, beta=1.0, c=t.T, trans=0, lower=0, overwrite_c=1)
        u_t, info = potrf(t.T if t.flags.c_contiguous else t, lower=0, clean=0, overwrite_a=1)
        if info != 0:
            return None
        idx = np.concatenate([pos, neg])
        a = np.concatenate([a_p, a_n])
        # G's rows end at the last active annulus' column: L is zero beyond the diagonal.
        rows = self.lower32[idx, : int(idx.max()) + 1 if idx.size else 0]
        rows *= a[:, None].astype(np.float32)
        return ActiveFactor(
            0, np.empty((0, 0), dtype), shift, idx, a, int(pos.size), u_r.T, np.asfortranarray(xt),
            u_t.T, np.ascontiguousarray(rows),
        )  # fmt: skip
