"""A radial mesh that is fine only where the traction varies fast, and moves with the contact edge.

Units contract: gap-equation units (``rho`` in sqrt(R eps), ``H`` in eps); spacings in sqrt(R eps).

On the JKR side (large Tabor parameter mu) the Lennard-Jones cohesive zone at the contact edge,
``0.7455 mu^-3/2`` (:meth:`solver.interaction.LennardJones.cohesive_zone`), is a small fraction of the contact radius
``~ 2.5 mu^1/2`` at ``delta_max = 1``.  It must be resolved by about five elements, or the edge
advances element by element (lattice trapping): a uniform mesh then needs ``~ mu^2`` annuli and its
dense factorizations cost ``~ mu^6``.  But only the cohesive zone (and the tensile rim just inside
the contact, where the regularized crack-tip field varies on the same scale) needs that spacing:
inside the contact the pressure is smooth on the scale of the contact, outside it the gap opens
and the traction decays smoothly.  So the mesh here is

    h(rho) = min( h_cap(rho),  h_fine + grading * dist(rho, fine zone) ),

where the *fine zone* is the *refinement set* (where ``H_LO < H < H_HI``, and each place where
the gap crosses the repulsive range ``H = 1``) widened by ``margin`` on both sides, ``h_cap`` is the
coarse spacing (the ripple's wavelength / 12 or the cap) inside ``rho_fine`` and grows
geometrically beyond it.  Spacing that grows linearly with the distance from the fine zone is a
geometric grading: the element count of the graded parts grows only like ``log(h_cap / h_fine)``,
so a mesh holds a few hundred annuli at any mu.

As the edge moves, the refinement set drifts towards the boundary of the fine zone; once it comes
within ``trigger`` of it (:meth:`MeshPlan.needs_remesh`), the path follower builds a new mesh
around the current state (:mod:`solver.path.remesh`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.interaction import LJ

#: The law's refinement band (:class:`solver.interaction.LennardJones`, where the reasons are):
#: gaps between these bounds vary on the cohesive-zone scale.
H_LO, H_HI = LJ.band_lo, LJ.band_hi


def refinement_set(rho: np.ndarray, h: np.ndarray) -> list[tuple[float, float]]:
    """The radial intervals where the traction varies on the cohesive-zone scale.

    Parameters
    ----------
    rho : ndarray
        Collocation radii (increasing).
    h : ndarray
        Gap ``H`` at those radii.

    Returns
    -------
    list of (lo, hi)
        Disjoint, increasing intervals covering every node with ``H_LO < H < H_HI`` and every pair
        of neighbours whose gaps straddle that band (an edge narrower than one coarse element),
        each extended to the neighbouring nodes.

    Examples
    --------
    >>> rho = np.linspace(0.0, 2.0, 5)
    >>> refinement_set(rho, np.array([1.0, 1.0, 2.0, 5.0, 9.0]))
    [(0.5, 1.5)]
    """
    n = rho.size
    mark = (h > H_LO) & (h < H_HI)
    lo, hi = np.minimum(h[:-1], h[1:]), np.maximum(h[:-1], h[1:])
    straddle = np.flatnonzero((lo <= H_LO) & (hi >= H_HI))
    mark[straddle] = True
    mark[straddle + 1] = True
    idx = np.flatnonzero(mark)
    if idx.size == 0:
        return []
    out = []
    start = prev = int(idx[0])
    for i in idx[1:]:
        i = int(i)
        if i > prev + 1:
            out.append((start, prev))
            start = i
        prev = i
    out.append((start, prev))
    return [(float(rho[max(a - 1, 0)]), float(rho[min(b + 1, n - 1)])) for a, b in out]


#: A refinement interval gets at least this many elements: an edge the mesh resolves (about three
#: cohesive zones, fifteen fine elements, wide) gets the fine spacing, while a wide one (the tip's
#: smooth approach before contact, or an edge that a jump left on coarse elements) gets a coarser
#: one first, and the fine spacing once a descent on that mesh has narrowed it.
SET_ELEMENTS = 16
#: ... and on the meshes that settle a jump (:meth:`solver.path.remesh.Remesher.rebuild` after a
#: jump), this many: a ring about to snap into contact holds a wide band (0.27 sqrt(R eps) at
#: (50, 0.4, mu = 20)), whose new edges 16 elements left on elements of four cohesive zones, and
#: the chain refined them in halvings, a mesh and a descent each; at 32 the first descent carries
#: them further (55 remeshes against 60 in that cycle, F_c and W_d the same to 1e-14).
SETTLE_SET_ELEMENTS = 32

#: A fine zone: ``(lo, hi, h)``, the interval and its element size.
Zone = tuple[float, float, float]


def _merge(zones: list[Zone]) -> list[Zone]:
    """Overlapping zones merged (the finer spacing wins)."""
    out: list[list[float]] = []
    for lo, hi, h in sorted(zones):
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
            out[-1][2] = min(out[-1][2], h)
        else:
            out.append([lo, hi, h])
    return [(a, b, c) for a, b, c in out]


@dataclass(frozen=True)
class MeshPlan:
    """How an adaptive mesh is laid out (spacings in sqrt(R eps)).

    Attributes
    ----------
    h_fine : float
        Spacing in the fine zone (a fifth of the cohesive zone, or finer where the ripple asks).
    h_cap : float
        Largest spacing up to ``rho_fine`` (the ripple's wavelength / 12, or the cap).
    grading : float
        Growth of the spacing per unit distance from the fine zone (0.1: neighbours differ by 10%).
    margin : float
        The fine zone is the refinement set widened by this on each side: the distance the edge
        may travel before the mesh is rebuilt.
    trigger : float
        Rebuild once the refinement set comes within this of the fine zone's boundary.
    rho_fine, rho_max : float
        The coarse mesh's uniform part ends at ``rho_fine``; the graded tail reaches ``rho_max``.
    tail_growth : float
        Growth factor of consecutive tail elements beyond ``rho_fine``.
    trailing : float or None
        Margin behind an edge whose direction of travel is known (:meth:`edges`' ``lead``): the
        edge moves away from that side, so it needs only enough to hold the refinement set more
        than ``trigger`` inside.  None: ``margin`` on both sides.

    Examples
    --------
    >>> from solver.params import Scene
    >>> from solver.settings import Settings
    >>> plan = Settings().resolve(Scene(0.0, 0.0, 10.0)).mesh_plan()
    >>> edges, zone = plan.edges([(2.0, 2.1)])  # fine around an edge at rho = 2
    >>> bool(np.diff(edges).min() <= plan.h_fine * 1.000001), edges.size < 400
    (True, True)
    """

    h_fine: float
    h_cap: float
    grading: float
    margin: float
    trigger: float
    rho_fine: float
    rho_max: float
    tail_growth: float
    trailing: float | None = None

    def spacing(self, rho, zone: list[Zone]):
        """The wanted element size at ``rho`` (a number or an array) for the fine zones ``zone``."""
        rho = np.asarray(rho, dtype=float)
        # beyond rho_fine a geometric tail: each element tail_growth times the last
        h = self.h_cap + (self.tail_growth - 1.0) * np.maximum(rho - self.rho_fine, 0.0)
        for lo, hi, hz in zone:
            dist = np.maximum(np.maximum(lo - rho, rho - hi), 0.0)
            h = np.minimum(h, hz + self.grading * dist)
        return h

    def zone_spacing(self, lo: float, hi: float, elements: int = SET_ELEMENTS) -> float:
        """Element size for a refinement interval: ``h_fine``, or for an interval wider than
        ``elements`` fine elements its width over ``elements`` (rounded down to ``h_fine``
        times a power of two, so that the zones' lattices nest).

        Examples
        --------
        >>> from solver.params import Scene
        >>> from solver.settings import Settings
        >>> plan = Settings().resolve(Scene(0.0, 0.0, 10.0)).mesh_plan()
        >>> plan.zone_spacing(1.0, 1.5) == 2 * plan.zone_spacing(1.0, 1.5, 2 * SET_ELEMENTS)
        True
        """
        want = (hi - lo) / elements
        if want <= self.h_fine:
            return self.h_fine
        return self.h_fine * 2.0 ** math.floor(math.log2(min(want, self.h_cap) / self.h_fine))

    def edges(
        self, refine_set: list[tuple[float, float]], lead: list[int] | None = None,
        coarsen: float = 1.0, elements: int = SET_ELEMENTS,
    ) -> tuple[np.ndarray, list[Zone]]:  # fmt: skip
        """Annulus edges for a refinement set, and the fine zones they hold.

        A zone's edges lie on the lattice ``k h`` of its spacing (``h_fine`` times a power of
        two), so two meshes of one run share every element where their zones overlap (a state
        carried from one to the other is exact there); between and beyond the zones the edges
        equidistribute ``1 / h(rho)``.

        ``lead`` gives, per interval of ``refine_set``, the direction its edge travels (+1
        outwards, -1 inwards, 0 unknown): the full ``margin`` goes ahead of it, ``trailing``
        behind (where the edge has been, the band has already passed).  ``coarsen`` multiplies
        the zones' spacing (a power of two, up to the coarse spacing): a mesh for a state still
        on its way (a jump's descent), on which the edge crosses more ground per iteration.
        ``elements``: the fewest elements a refinement interval gets (:meth:`zone_spacing`).
        """
        zones = []
        for k, (lo, hi) in enumerate(refine_set):
            h = min(self.zone_spacing(lo, hi, elements) * coarsen, max(self.h_cap, self.h_fine))
            side = lead[k] if lead is not None else 0
            behind = self.margin if self.trailing is None or side == 0 else self.trailing
            m_lo, m_hi = (behind, self.margin) if side > 0 else (self.margin, behind)
            lo_w, hi_w = max(0.0, lo - m_lo), hi + m_hi
            zones.append((math.floor(lo_w / h) * h, math.ceil(hi_w / h) * h, h))
        zone = _merge(zones)
        pieces = []
        start = 0.0
        for lo, hi, h in zone:
            if lo > start:
                pieces.append(self._graded(start, lo, zone))
            pieces.append(np.arange(round(lo / h), round(hi / h) + 1) * h)
            start = hi
        if start < self.rho_max:
            pieces.append(self._graded(start, self.rho_max, zone))
        return np.unique(np.concatenate(pieces)), zone

    def _graded(self, a: float, b: float, zone: list[Zone]) -> np.ndarray:
        """Edges from ``a`` to ``b`` whose sizes follow :meth:`spacing`: equidistribution of
        ``phi(rho) = int_a^rho d rho' / h(rho')`` over ``ceil(phi(b))`` elements."""
        # Samples for the quadrature of 1 / h: uniform at a quarter of the coarse spacing, and
        # geometric (5% apart) towards the ends, where the zones' fine spacing grows linearly
        # with the distance (the trapezoid's relative error there is ~2e-4 per interval, so an
        # edge moves by ~2e-4 of its element).
        span = b - a
        x = [np.linspace(a, b, max(64, int(4 * span / self.h_cap) + 1))]
        if span > self.h_fine / 16.0:
            k = max(2, math.ceil(math.log(16.0 * span / self.h_fine) / math.log(1.05)))
            dist = np.geomspace(self.h_fine / 16.0, span, k)
            x += [a + dist, b - dist]
        x = np.unique(np.clip(np.concatenate(x), a, b))
        inv = 1.0 / self.spacing(x, zone)
        phi = np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(x))])
        n = max(1, math.ceil(phi[-1] - 1e-9))
        return np.interp(np.linspace(0.0, phi[-1], n + 1), phi, x)

    def fit(self, zone: list[Zone], refine_set: list[tuple[float, float]]) -> int:
        """How the fine zones hold a refinement set: :data:`FITS` (every interval at least
        ``trigger`` inside a zone of the spacing it asks for; at the axis a zone cannot be
        widened, so no margin is asked for there), :data:`REMESH` (inside, but closer to the
        boundary, or in a zone coarser than it now asks for: time for a new mesh) or
        :data:`OUTSIDE` (a part lies where the mesh is graded: that state is not resolved)."""
        worst = FITS
        for lo, hi in refine_set:
            best = OUTSIDE
            for zlo, zhi, h in zone:
                if lo >= zlo and hi <= zhi:
                    margin_ok = (
                        lo >= zlo + self.trigger or zlo <= 0.0
                    ) and hi <= zhi - self.trigger
                    fine_ok = h <= 1.01 * self.zone_spacing(lo, hi)
                    best = FITS if margin_ok and fine_ok else REMESH
                    break
            worst = max(worst, best)
        return worst

    def lead(self, zone: list[Zone], refine_set: list[tuple[float, float]]) -> list[int]:
        """The direction each refinement interval travels, judged by the fine zones it sits in:
        towards the boundary it has come closer to (+1 outwards, -1 inwards; the axis is no
        boundary), 0 where no zone holds any of it."""
        out = []
        for lo, hi in refine_set:
            side = 0
            for zlo, zhi, _h in zone:
                if hi >= zlo and lo <= zhi:
                    slack_lo = math.inf if zlo <= 0.0 else lo - zlo
                    side = 1 if zhi - hi <= slack_lo else -1
                    break
            out.append(side)
        return out


#: Outcomes of :meth:`MeshPlan.fit`, in increasing need of a new mesh.
FITS, REMESH, OUTSIDE = 0, 1, 2
