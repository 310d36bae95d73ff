"""A peer check of the 2D half-space: ContactMechanics' free-boundary FFT half-space
(``FreeFFTElasticHalfSpace``, Johnson's pixel Green's function, Hockney's padding; MIT, the
``peer`` extra: ``pip install -e ".[peer]"``) against this package's operators, whole grid and
mirror-symmetric quarter.  Skipped, with its reason, where ContactMechanics is absent."""

import math

import numpy as np
import pytest

from solver.substrate.fft2d import FreeFFTOperator
from solver.substrate.mirror2d import MirrorFFTOperator

cm = pytest.importorskip(
    "ContactMechanics", reason="ContactMechanics (the 'peer' extra) is not installed"
)


def _peer_influence(n: int, h: float, forces: np.ndarray) -> np.ndarray:
    """The bare Boussinesq integral ``sum_j I(x_i - x_j) P_j`` (``P = q / h^2``) by
    ContactMechanics: its displacement of nodal forces ``q`` on a half-space of contact modulus
    E* is ``-(1 / (pi E*)) sum_j I(x_i - x_j) q_j / h^2`` (compressive forces push it down)."""
    e_star = 1.0
    hs = cm.FreeFFTElasticHalfSpace((n, n), e_star, (n * h, n * h))
    f = np.zeros(hs.nb_domain_grid_pts)
    f[:n, :n] = forces
    u = hs.evaluate_disp(f)[:n, :n]
    return -math.pi * e_star * u


@pytest.mark.parametrize("n, h", [(16, 0.5), (21, 0.24), (40, 0.1)])
def test_free_half_space_agrees_with_contactmechanics(n, h):
    # Two implementations of the same discretization (uniform pressure on square cells, the free
    # half-space by zero padding): only round-off separates them (the two closed forms of Love's
    # integral, and the FFTs), measured 7e-14, 1.8e-13 and 4.7e-13 of the largest value: 1e-11.
    rng = np.random.default_rng(n)
    q = rng.standard_normal((n, n))
    ours = FreeFFTOperator(n, h, 1.0).influence(q / h**2)
    peer = _peer_influence(n, h, q)
    assert np.max(np.abs(ours - peer)) < 1e-11 * np.max(np.abs(peer))


@pytest.mark.parametrize("n", [16, 40])
def test_mirror_quarter_agrees_with_contactmechanics(n):
    # The quarter's DCT operator on a symmetric field against the peer's whole grid: measured
    # 2.4e-14 and 7.1e-13 of the largest value; 1e-11 as above.
    h = 0.24
    quarter = MirrorFFTOperator(n, h, 1.0)
    a = np.random.default_rng(n + 1).standard_normal(quarter.size)
    q = quarter.unfold(a).reshape(n, n)
    ours = quarter.unfold(quarter.apply(a)).reshape(n, n) / quarter.coef
    peer = _peer_influence(n, h, q)
    assert np.max(np.abs(ours - peer)) < 1e-11 * np.max(np.abs(peer))
