"""Hierarchically off-diagonal low-rank (HODLR) form of the radial stiffness, and the factorization
of ``S + diag(d)`` that Newton, the descents and the stability certificate of large meshes use.

Units contract: none of its own; a matrix in the stiffness' units (gap-equation units: ``S`` maps
``u`` in eps to nodal forces in the units of ``A P``) and a diagonal in the same units.

Why: on the JKR side a scene with many ring contacts has a few thousand annuli, nearly all of them
in a contact or a cohesive zone, so the dense active-set factorization of the Hessian costs
``k^3 / 3`` with ``k`` close to the mesh (issue 29: 729 factorizations of ~1900 unknowns, 32 s of
an 81 s cycle at (50, 0.4, mu = 10)).  The annuli are in radial order, a one-dimensional geometry,
and ``S = Cf^-1``'s block between two halves of an index range is numerically of low rank
(measured on that scene's 2041-annulus mesh: rank 8-16 at an error of 1e-4 of ``lambda_min(S)``'s
lower bound, for blocks of 64 to 1020 annuli); the interaction's Hessian ``diag(A P'(H))`` only
touches the leaves.  So the stiffness is compressed once per mesh (:meth:`Hodlr.compress`) and
every Hessian ``S + diag(d)`` is factorized in ``O(n r^2 log^2 n)`` (:meth:`Hodlr.factor`),
whatever the weights.

The factorization is the recursive Woodbury form: a node's matrix is ``D + U C U^T`` with ``D``
its two children's block diagonal, ``U = diag(X, Y)`` the off-diagonal block's bases
(``A_12 = X Y^T``) and ``C = [[0, I], [I, 0]]``; with ``K = C^-1 + U^T D^-1 U`` (``2r x 2r``),

    (D + U C U^T)^-1 = D^-1 - D^-1 U K^-1 U^T D^-1,
    neg(D + U C U^T) = neg(D) + pos(K) - r                      (Haynsworth's inertia additivity)

so with both children positive definite the node's matrix is positive definite iff ``K`` has just
``r`` positive eigenvalues, i.e. iff ``I - c^T P_2 c`` is positive definite (``P_1 = X^T D_1^-1 X
= c c^T``, ``P_2 = Y^T D_2^-1 Y``): two Cholesky factorizations of ``r x r`` matrices per node,
and one of each leaf's block.

The compression's error is measured, not estimated: each off-diagonal block's residual is formed
and its Frobenius norm taken, and the error of the whole matrix is at most the sum over the levels
of the largest block residual of each level (a level's error is block diagonal), :attr:`Hodlr.err`.
A factorization of ``S~ + diag(d) - (err + margin) I`` that succeeds therefore proves
``S + diag(d)`` positive definite up to the rounding of the recursion, which ``margin`` (of
Demmel's form for a Cholesky factorization, ``2 (n + 1)^2 eps ||A||``) covers as a safeguard;
callers that need the exact decision where this fails use the dense factorization.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["Hodlr", "HodlrFactor"]

#: Leaf blocks hold at most this many annuli: at 64 the factorization of the 2041-annulus mesh of
#: (50, 0.4, mu = 10) took 5.2 ms against 6.2 ms at 32 and 5.2 ms at 96 (best of 30 on the 2-core
#: AMD EPYC; its solve 0.2 ms), and a leaf's Cholesky factorization is a compiled loop whose
#: cost grows like the leaf's cube (7.7 ms at 128).
LEAF = 64
#: The randomized range finder's first rank (it doubles until the measured residual meets the
#: tolerance, so this only sets how often it repeats).
FIRST_RANK = 16


def _compress_block(b: np.ndarray, tol: float, rng: np.random.Generator):
    """``b ~ X Y^T`` with the residual's Frobenius norm at most ``tol`` (formed and measured).

    A randomized range finder with one power iteration (Halko, Martinsson and Tropp 2011, alg.
    4.3) at a rank doubled until the residual meets ``tol``, then the rank truncated by the small
    SVD of ``Q^T b`` within what is left of the budget.  Returns ``(X, Y, err)``, the bases
    balanced (``X = Q V s^(1/2)``, ``Y = U s^(1/2)``) and ``err`` the residual's norm bound.
    """
    m, n = b.shape
    k = min(FIRST_RANK, m, n)
    while True:
        q, _ = np.linalg.qr(b @ rng.standard_normal((n, k)))
        q, _ = np.linalg.qr(b @ (b.T @ q))
        y = b.T @ q
        err = float(np.linalg.norm(b - q @ y.T))
        if err <= tol or k >= min(m, n):
            break
        k = min(2 * k, m, n)
    uy, s, vt = np.linalg.svd(y, full_matrices=False)  # y = uy s vt, so b ~ (q vt^T) s uy^T
    tail = np.sqrt(np.cumsum((s**2)[::-1]))[::-1]  # tail[i] = ||s[i:]||
    budget = max(tol - err, 0.0)
    r = int(np.count_nonzero(tail > budget))
    trunc = float(tail[r]) if r < s.size else 0.0
    root = np.sqrt(s[:r])
    return (q @ vt[:r].T) * root, uy[:, :r] * root, err + trunc


@numba.njit(cache=True, nogil=True)
def _row_sum_norm(a) -> float:
    """``max_i sum_j |a_ij|`` without numpy's temporaries (0.1 s at 3566 annuli)."""
    best = 0.0
    for i in range(a.shape[0]):
        acc = 0.0
        for j in range(a.shape[1]):
            acc += abs(a[i, j])
        best = max(best, acc)
    return best


@numba.njit(cache=True, nogil=True)
def _chol(a) -> bool:
    """In-place lower Cholesky factor of the symmetric ``a`` (its lower triangle read); False
    where a pivot is not positive (not positive definite, up to rounding)."""
    n = a.shape[0]
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if not s > 0.0:
            return False
        s = np.sqrt(s)
        a[j, j] = s
        for i in range(j + 1, n):
            t = a[i, j]
            for k in range(j):
                t -= a[i, k] * a[j, k]
            a[i, j] = t / s
    return True


@numba.njit(cache=True, nogil=True)
def _chol_lower(a) -> bool:
    """:func:`_chol`, and the upper triangle zeroed (the node factors enter products whole)."""
    if not _chol(a):
        return False
    n = a.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            a[i, j] = 0.0
    return True


@numba.njit(cache=True, nogil=True)
def _lower_inverse(c, out):
    """``out = C^-1`` for the lower triangular ``C`` (row by row: contiguous inner loops)."""
    m = c.shape[0]
    for i in range(m):
        for j in range(m):
            out[i, j] = 0.0
        for k in range(i):
            ck = c[i, k]
            for j in range(k + 1):
                out[i, j] -= ck * out[k, j]
        out[i, i] += 1.0
        inv = 1.0 / c[i, i]
        for j in range(i + 1):
            out[i, j] *= inv


@numba.njit(cache=True, nogil=True)
def _chol_solve(c, b):
    """``b = (c c^T)^-1 b`` in place (``c`` lower triangular, ``b``'s rows the unknowns)."""
    n, m = b.shape
    for col in range(m):
        for j in range(n):
            t = b[j, col]
            for k in range(j):
                t -= c[j, k] * b[k, col]
            b[j, col] = t / c[j, j]
        for j in range(n - 1, -1, -1):
            t = b[j, col]
            for k in range(j + 1, n):
                t -= c[k, j] * b[k, col]
            b[j, col] = t / c[j, j]


@numba.njit(cache=True, nogil=True)
def _node_views(tree, bufs, fac, j):
    """Node ``j``'s arrays: its block's bases transposed (``X^T``, ``Y^T``), their solves
    ``Y_1 = A_11^-1 X``, ``Y_2 = A_22^-1 Y`` and the Cholesky factors of ``P_1`` and ``G``."""
    lo, mid, hi, _kid0, _start, rank, xoff, yoff, _boff, coff = tree
    xtbuf, ytbuf = bufs[2], bufs[3]
    _lbuf, y1buf, y2buf, c1buf, cgbuf = fac
    r, m0, m1 = rank[j], mid[j] - lo[j], hi[j] - mid[j]
    return (
        xtbuf[xoff[j] : xoff[j] + m0 * r].reshape(r, m0),
        ytbuf[yoff[j] : yoff[j] + m1 * r].reshape(r, m1),
        y1buf[xoff[j] : xoff[j] + m0 * r].reshape(m0, r),
        y2buf[yoff[j] : yoff[j] + m1 * r].reshape(m1, r),
        c1buf[coff[j] : coff[j] + r * r].reshape(r, r),
        cgbuf[coff[j] : coff[j] + r * r].reshape(r, r),
    )


@numba.njit(cache=True, nogil=True)
def _sub_solve(tree, bufs, fac, i, b, base):
    """``b = A_i^-1 b`` in place for node ``i``'s matrix (its subtree, post-order: contiguous,
    ending at ``i``); ``b``'s rows are the node's, ``base`` its first index."""
    lo, mid, hi, kid0, start, rank, _xoff, _yoff, boff, _coff = tree
    lbuf = fac[0]
    for j in range(start[i], i + 1):
        a0, a1, a2 = lo[j] - base, mid[j] - base, hi[j] - base
        if kid0[j] < 0:
            s = hi[j] - lo[j]
            inv = lbuf[boff[j] : boff[j] + s * s].reshape(s, s)  # the leaf factor's inverse
            b[a0:a2] = np.dot(inv.T, np.dot(inv, b[a0:a2]))
            continue
        r = rank[j]
        if r == 0:
            continue
        xt, yt, y1, y2, c1, cg = _node_views(tree, bufs, fac, j)
        # K [a; bb] = [f; g] with K = [[P1, I], [I, P2]] (module docstring): q = P1^-1 f,
        # bb = -c1 G^-1 c1^T (g - q), a = q - P1^-1 bb.
        q = np.dot(xt, b[a0:a1])
        g = np.dot(yt, b[a1:a2])
        _chol_solve(c1, q)
        t = np.ascontiguousarray(c1.T) @ (g - q)
        _chol_solve(cg, t)
        bb = -(c1 @ t)
        pb = bb.copy()
        _chol_solve(c1, pb)
        a = q - pb
        b[a0:a1] -= y1 @ a
        b[a1:a2] -= y2 @ bb


@numba.njit(cache=True, nogil=True)
def _factor(tree, bufs, bbuf, d, fac) -> bool:
    """The recursive Woodbury factorization of ``A~ + diag(d)`` into ``fac`` (post-order: a node's
    children are factorized before it, so its blocks' solves ``Y_1 = A_11^-1 X``, ``Y_2 = A_22^-1
    Y`` run through finished subtrees).  (A single pass carrying all ancestors' bases at once,
    as in Ambikasaran and Darve's factorization, took 6.8 ms against this one's 4.8 ms at 2041
    annuli: its skinny products ran slower than the few more calls here.)"""
    lo, mid, hi, kid0, _start, rank, _xoff, _yoff, boff, _coff = tree
    lbuf = fac[0]
    for j in range(lo.shape[0]):
        if kid0[j] < 0:
            s = hi[j] - lo[j]
            blk = bbuf[boff[j] : boff[j] + s * s].reshape(s, s).copy()
            for k in range(s):
                blk[k, k] += d[lo[j] + k]
            if not _chol(blk):
                return False
            # the factor's inverse: the leaves' many solves are then matrix products (the
            # block's own inverse, one product a solve, cost more to form than it saved)
            _lower_inverse(blk, lbuf[boff[j] : boff[j] + s * s].reshape(s, s))
            continue
        r = rank[j]
        if r == 0:
            continue
        xt, yt, y1, y2, c1, cg = _node_views(tree, bufs, fac, j)
        y1[:, :] = xt.T
        y2[:, :] = yt.T
        _sub_solve(tree, bufs, fac, kid0[j], y1, lo[j])  # the left child
        _sub_solve(tree, bufs, fac, j - 1, y2, mid[j])  # the right child: just before j
        p1 = np.dot(xt, y1)
        p2 = np.dot(yt, y2)
        c1[:, :] = 0.5 * (p1 + p1.T)
        if not _chol_lower(c1):
            return False
        gm = np.dot(np.ascontiguousarray(c1.T), np.dot(p2, c1))
        for a in range(r):
            for b_ in range(r):
                cg[a, b_] = -0.5 * (gm[a, b_] + gm[b_, a])
            cg[a, a] += 1.0
        if not _chol_lower(cg):
            return False
    return True


class Hodlr:
    """A symmetric matrix in HODLR form (the off-diagonal blocks of each bisection low rank).

    Examples
    --------
    >>> x = np.linspace(0.0, 1.0, 300)
    >>> a = 1.0 / (1.0 + 10.0 * np.abs(x[:, None] - x[None, :])) + 300.0 * np.eye(300)
    >>> h = Hodlr.compress(a, 1e-8)
    >>> v = np.ones(300)
    >>> bool(np.max(np.abs(h.matvec(v) - a @ v)) < 1e-6), h.err < 1e-7
    (True, True)
    """

    def __init__(self, tree: tuple, bufs: tuple, bbuf: np.ndarray, n: int, err: float, norm: float):
        self.tree = tree
        self.bufs = bufs
        self.bbuf = bbuf
        self.n = n
        #: bound of ``||A - A~||_2`` (the compression's error, measured)
        self.err = err
        #: the row-sum norm of ``A`` (the rounding margin's scale)
        self.norm = norm

    @classmethod
    def compress(cls, a: np.ndarray, tol: float, leaf: int = LEAF, seed: int = 0) -> Hodlr:
        """Compress the symmetric ``a`` with each off-diagonal block's residual at most ``tol``
        (Frobenius norm); ``seed`` makes the range finder, hence the bases, reproducible."""
        a = np.asarray(a, float)
        n = a.shape[0]
        rng = np.random.default_rng(seed)
        level_err: dict[int, float] = {}
        rows: list[tuple] = []  # post-order: (lo, mid, hi, kid0, start, x, y)

        def build(lo: int, hi: int, level: int) -> int:
            first = len(rows)
            if hi - lo <= leaf:
                rows.append((lo, hi, hi, -1, first, None, None))
                return len(rows) - 1
            mid = (lo + hi) // 2
            left = build(lo, mid, level + 1)
            build(mid, hi, level + 1)
            x, y, err = _compress_block(a[lo:mid, mid:hi], tol, rng)
            level_err[level] = max(level_err.get(level, 0.0), err)
            rows.append((lo, mid, hi, left, first, x, y))
            return len(rows) - 1

        build(0, n, 0)
        k = len(rows)
        ints = {name: np.zeros(k, np.int64) for name in
                ("lo", "mid", "hi", "kid0", "start", "rank", "xoff", "yoff", "boff", "coff")}  # fmt: skip
        xs, ys, xts, yts, blocks = [], [], [], [], []
        xo = yo = bo = co = 0
        for j, (lo, mid, hi, kid0, start, x, y) in enumerate(rows):
            r = 0 if x is None else x.shape[1]
            vals = {"lo": lo, "mid": mid, "hi": hi, "kid0": kid0, "start": start, "rank": r,
                    "xoff": xo, "yoff": yo, "boff": bo, "coff": co}  # fmt: skip
            for name, v in vals.items():
                ints[name][j] = v
            if kid0 < 0:
                blocks.append(np.ravel(a[lo:hi, lo:hi]))
                bo += (hi - lo) ** 2
            else:
                xs.append(np.ravel(x))
                ys.append(np.ravel(y))
                xts.append(np.ravel(x.T))
                yts.append(np.ravel(y.T))
                xo += x.size
                yo += y.size
                co += r * r
        cat = lambda parts: np.ascontiguousarray(np.concatenate(parts)) if parts else np.zeros(0)  # noqa: E731
        tree = tuple(ints[name] for name in
                     ("lo", "mid", "hi", "kid0", "start", "rank", "xoff", "yoff", "boff", "coff"))  # fmt: skip
        return cls(
            tree,
            (cat(xs), cat(ys), cat(xts), cat(yts)),
            cat(blocks),
            n,
            float(sum(level_err.values())),
            _row_sum_norm(a) if n else 0.0,
        )

    def ranks(self) -> list[tuple[int, int]]:
        """``(size, rank)`` of every off-diagonal block."""
        lo, _mid, hi, kid0, _s, rank = self.tree[:6]
        return [(int(hi[j] - lo[j]), int(rank[j])) for j in range(lo.size) if kid0[j] >= 0]

    def matvec(self, v: np.ndarray) -> np.ndarray:
        """``A~ v``."""
        lo, mid, hi, kid0, _start, rank, xoff, yoff, boff, _coff = self.tree
        xbuf, ybuf = self.bufs[:2]
        out = np.zeros(self.n)
        for j in range(lo.size):
            if kid0[j] < 0:
                s = hi[j] - lo[j]
                out[lo[j] : hi[j]] += (
                    self.bbuf[boff[j] : boff[j] + s * s].reshape(s, s) @ v[lo[j] : hi[j]]
                )
                continue
            r, m0, m1 = rank[j], mid[j] - lo[j], hi[j] - mid[j]
            x = xbuf[xoff[j] : xoff[j] + m0 * r].reshape(m0, r)
            y = ybuf[yoff[j] : yoff[j] + m1 * r].reshape(m1, r)
            out[lo[j] : mid[j]] += x @ (y.T @ v[mid[j] : hi[j]])
            out[mid[j] : hi[j]] += y @ (x.T @ v[lo[j] : mid[j]])
        return out

    def margin(self, diag: np.ndarray) -> float:
        """The rounding safeguard of a certificate: ``2 (n + 1)^2 eps ||A~ + diag||`` (row sums)."""
        scale = self.norm + (float(np.max(np.abs(diag))) if self.n else 0.0)
        return 2.0 * (self.n + 1) ** 2 * np.finfo(float).eps * scale

    def factor(self, diag: np.ndarray, certify: bool = False) -> HodlrFactor | None:
        """Factor ``A~ + diag(diag)``; None where it is not positive definite.

        With ``certify`` the factor is of ``A~ + diag - (err + margin) I``, so that its existence
        proves ``A + diag(diag)`` positive definite (module docstring).

        Examples
        --------
        >>> a = np.array([[2.0, 1.0], [1.0, 2.0]])
        >>> h = Hodlr.compress(a, 1e-12, leaf=1)
        >>> h.factor(np.zeros(2)) is not None, h.factor(np.array([-1.5, -1.5])) is None
        (True, True)
        """
        d = np.ascontiguousarray(diag, dtype=float)
        if certify:
            d = d - (self.err + self.margin(d))
        r2 = int(np.sum(self.tree[5] ** 2))
        fac = (np.empty_like(self.bbuf), np.empty_like(self.bufs[0]), np.empty_like(self.bufs[1]),
               np.zeros(r2), np.zeros(r2))  # fmt: skip
        if not _factor(self.tree, self.bufs, self.bbuf, d, fac):
            return None
        return HodlrFactor(self, fac, certify)


class HodlrFactor:
    """A positive definite factorization of ``A~ + diag(d)`` (:meth:`Hodlr.factor`)."""

    def __init__(self, h: Hodlr, fac: tuple, certified: bool):
        self.h = h
        self.fac = fac
        #: whether it was made with the certificate's shift (its existence proves definiteness)
        self.certified = certified

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``(A~ + diag(d))^-1 b`` (``b``: a vector or the columns of a matrix).

        Examples
        --------
        >>> a = np.array([[2.0, 1.0], [1.0, 2.0]])
        >>> Hodlr.compress(a, 1e-12, leaf=1).factor(np.zeros(2)).solve(np.array([3.0, 3.0])).round(12).tolist()
        [1.0, 1.0]
        """
        b = np.asarray(b, float)
        x = np.array(b.reshape(b.shape[0], -1), order="C")
        root = self.h.tree[0].size - 1
        _sub_solve(self.h.tree, self.h.bufs, self.fac, root, x, 0)
        return x.reshape(b.shape)
