"""The automatic resolution a scene gets on the radial mesh: spacing, domain, step, start and mesh plan.

Units contract: lengths in ``sqrt(R eps)`` (``rho``), approaches in ``eps`` (``D``), as in the gap
equation (see :mod:`solver.params`).

"Model no more than a scene needs": the radial mesh spacing must resolve both the ripple wavelength
and the Lennard-Jones cohesive zone at the contact edge, the fine mesh must hold the whole interaction
zone at the deepest approach, and the displacement step must resolve each fold.  Every automatic
choice can be overridden (:class:`solver.settings.Settings`), and ``refine`` scales all of them at
once (``refine = 2`` halves the spacing and the step and enlarges the domain; ``refine = 0.5`` is a
cheap 2x coarser run).  :class:`Resolution` holds the numbers a run uses and builds from them the
mesh a run starts on, the moving mesh's plan and the start rule.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

from solver.interaction import COHESIVE_ZONE, LJ
from solver.params import Scene
from solver.status import (
    COARSE_STEP,
    SMALL_DOMAIN,
    UNDER_RESOLVED_RIPPLE,
    UNDER_RESOLVED_ZONE,
    Flag,
)
from solver.units import CR_FACTOR, DELTA_PER_D

if TYPE_CHECKING:
    from solver.settings import Settings

__all__ = [
    "Resolution", "coarse_step_flags", "elements_per_zone", "jkr_contact_radius",
    "resolution_flags",
]  # fmt: skip

#: ``mesh = "auto"`` moves an adaptive mesh with the edge from this mu on.  Below it the fine zone
#: (the cohesive zone and its margins, 19 cohesive zones wide) covers most of the contact the edge
#: sweeps (at mu = 2: 5.0 against 4.0 in sqrt(R eps)), so a uniform mesh costs no more and keeps
#: the validated numbers of the seed's cases (mu = 1 to 2.2) as they were.
MU_ADAPTIVE = 3.0
#: Adaptive mesh (solver.path.adaptive_mesh): spacing growth per unit distance from the fine zone, the
#: fine zone's margin around the refinement set and the remesh trigger, in cohesive zones.
GRADING = 0.1
#: The smooth sphere's mesh grades faster: beyond its one edge nothing varies on a scale the
#: 25% growth does not follow (at mu = 10: 196 annuli instead of 236, 0.70x the time, F_c 0.04%
#: from refine 2, 3 element snaps instead of 12).  On a ripple the faster grading made the path
#: record up to 11x the jumps at mu = 20 ((3, 0.4): 101 against 2; (16, 0.05): 25 against 11;
#: F_c and W_d unchanged within 3e-4), descents over the coarser elements next to the fine zone
#: where the next crest or trough comes into the force range: a ripple keeps 10%.
GRADING_SMOOTH = 0.25
FINE_MARGIN = 6.0
REMESH_TRIGGER = 2.0
#: Behind an edge whose direction of travel is known the fine zone needs only to hold the band
#: more than the trigger inside it (docs/jkr-side.md).
TRAILING_MARGIN = 3.0
#: Coarse spacing of the adaptive mesh: at least the JKR radius over this (0.24 at mu = 10).
CONTACT_PER_CAP = 25.0

#: Displacement step on the JKR side, in Guduru's Delta (c_r^2 / R).
JKR_FOLD_STEP = 0.015

#: Elements per cohesive zone at and below mu = 5.
ELEMENTS_PER_ZONE = 5.0


def elements_per_zone(mu: float) -> float:
    """Elements per cohesive zone that keep the edge from advancing element by element.

    Five suffice up to mu = 5; beyond, the rule grows with the logarithm of the edge radius over
    the cohesive zone (``c_r / d_coh = 2.57 mu^2``), as an annulus' self-compliance grows with
    its radius over its width (the reason is a hypothesis; the rule is fitted to these
    measurements).  On the smooth sphere, before the moving mesh's energy-guarded branch test:
    at a fifth of the cohesive zone the edge snapped (a descent at the smallest step that is no
    jump) 0 times per cycle at mu <= 5, 23 times at mu = 10 and 183 times at mu = 20; at this
    rule's 6.7 and 8.3 elements, 3 and 4 times.

    Examples
    --------
    >>> elements_per_zone(1.0), round(elements_per_zone(10.0), 2)
    (5.0, 6.66)
    """
    ratio = CR_FACTOR / COHESIVE_ZONE * mu**2
    ratio_5 = CR_FACTOR / COHESIVE_ZONE * 25.0
    return ELEMENTS_PER_ZONE * max(1.0, math.log(ratio) / math.log(ratio_5))


def jkr_contact_radius(delta: float) -> float:
    """JKR contact radius C (units c_r) on the stable branch at approach Delta (Guduru units).

    Examples
    --------
    >>> round(jkr_contact_radius(1.0 - 2.0 * math.sqrt(2.0) / 3.0), 9)  # C = 1 on JKR's curve
    1.0
    """
    # Delta(C) = C^2 - (2/3) sqrt(2C) increases for C > 18^(-1/3); bisect there.
    lo, hi = 18.0 ** (-1.0 / 3.0), 10.0
    if delta <= lo**2 - (2.0 / 3.0) * math.sqrt(2.0 * lo):
        return lo
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if mid**2 - (2.0 / 3.0) * math.sqrt(2.0 * mid) < delta:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class Resolution:
    """The numbers a run actually uses, and why (recorded in the result).

    Examples
    --------
    >>> from solver.params import Scene
    >>> from solver.settings import Settings
    >>> res = Settings().resolve(Scene(0.0, 0.0, 10.0))
    >>> res.mesh, res.reasons["mesh"], res.mesh_plan() is not None
    ('adaptive', 'mu >= 3', True)
    """

    d_rho: float
    rho_fine: float
    rho_max: float
    d_d: float
    d_start: float
    d_max: float
    d_min_step: float
    cohesive_zone: float
    ripple_wavelength: float
    reasons: dict
    mesh: str = "uniform"
    #: adaptive mesh only: coarse spacing, grading, fine-zone margin and remesh trigger
    d_rho_cap: float | None = None
    grading: float | None = None
    fine_margin: float | None = None
    remesh_trigger: float | None = None
    trailing_margin: float | None = None
    #: the graded tail's spacing growth per element (LJ.tail_growth of the settings'); a mesh
    #: rule, not recorded (the record's settings hold ``tail_growth``)
    tail_growth: float = math.nan  # (choose sets it; the settings' default is Settings')

    @classmethod
    def choose(cls, scene: Scene, s: Settings) -> Resolution:
        mu, ref = scene.mu, s.refine
        d_coh = LJ.cohesive_zone(mu)
        wl = scene.wavelength if not scene.is_smooth else math.inf
        reasons = {}
        # Spacing: 5 elements per cohesive zone keep the edge from advancing element by element
        # (lattice trapping, docs/physics.md §5.4); 12 per ripple wavelength resolve the troughs.  The
        # convergence study (benchmarks/convergence.py) shows F_c within 0.2% and W_d within 1%
        # of a run refined 2x at these numbers.
        cand = {"cohesive_zone/n": d_coh / elements_per_zone(mu), "cap": 0.12}
        if math.isfinite(wl):
            cand["ripple_wavelength/12"] = wl / 12.0
        key = min(cand, key=cand.get)
        d_rho = s.d_rho if s.d_rho is not None else cand[key] / ref
        reasons["d_rho"] = "override" if s.d_rho is not None else f"{key}, refine {ref:g}"
        mesh = s.mesh
        if mesh == "auto":
            mesh = "adaptive" if mu >= MU_ADAPTIVE else "uniform"
        reasons["mesh"] = (
            f"mu >= {MU_ADAPTIVE:g}" if s.mesh == "auto" and mesh == "adaptive"
            else f"mu < {MU_ADAPTIVE:g}" if s.mesh == "auto" else "override"
        )  # fmt: skip
        adaptive = {}
        if mesh == "adaptive":
            # Away from the edges the spacing only has to resolve the ripple and the pressure of
            # the contact, smooth on the scale of the JKR radius (CONTACT_PER_CAP elements).
            cap_c = {k: v for k, v in cand.items() if k != "cohesive_zone/n"}
            cap_c["cap"] = max(cap_c["cap"], scene.c_r / CONTACT_PER_CAP)
            cap = min(cap_c.values()) / ref
            adaptive = {
                "d_rho_cap": max(cap, d_rho),
                "grading": (GRADING_SMOOTH if scene.is_smooth else GRADING) / ref,
                "fine_margin": FINE_MARGIN * d_coh * ref**0.25,
                "remesh_trigger": REMESH_TRIGGER * d_coh,
                "trailing_margin": TRAILING_MARGIN * d_coh * ref**0.25,
            }

        # Fine mesh: the contact at delta_max (JKR estimate, widened by the ripple amplitude) plus
        # a few cohesive zones; beyond it the gap opens and a graded tail carries the force range.
        c_r = scene.c_r
        amp = abs(scene.a_hat)
        # (The LJ contact radius, H <= 1, stays below the JKR one: C ~ 1.2-1.4 at delta_max = 1.)
        c_max = c_r * jkr_contact_radius(scene.delta_max)
        d_max = scene.d_max
        margin = ref**0.25
        rho_fine_auto = max(1.1 * c_max + 2.0 * min(d_coh, 0.5 * c_r) + 2.0 * amp / c_r, 2.5)
        rho_fine_auto *= margin
        rho_fine = s.rho_fine if s.rho_fine is not None else rho_fine_auto
        reasons["rho_fine"] = (
            "override" if s.rho_fine is not None else "JKR contact at delta_max + 2 cohesive zones"
        )
        # Tail: the neglected load beyond rho_max is ~ (16/9) 2 / rho_max^4 (docs/physics.md §5.3).
        rho_max = (
            s.rho_max if s.rho_max is not None else max(rho_fine + 12.0, 20.0) * math.sqrt(ref)
        )
        rho_max = max(rho_max, rho_fine * 1.01)
        # Displacement step: 0.06 eps resolves the LJ force range at mu >= 1; in Guduru units a step of
        # 0.015 c_r^2/R resolves the JKR-like fold for large mu; 12 steps per ripple period of the
        # force-displacement curve (Delta period ~ 2 C * 2 pi / xi1 at C ~ 1) resolve its folds.
        # Folds themselves are then located by bisection to d_d / 2**bisect_levels.
        # For small mu the load is rigid-like, F(D) ~ Bradley with F'' ~ 10 at its minimum, so the
        # step shrinks like sqrt(mu) to keep the sampled pull-off within ~0.1%.
        cand = {
            "lj_range": 0.06 * min(1.0, math.sqrt(mu)),
            "jkr_fold": JKR_FOLD_STEP * mu / DELTA_PER_D,
        }
        if not scene.is_smooth:
            period_delta = 2.0 * 1.0 * 2.0 * math.pi / scene.xi1
            cand["ripple_period/12"] = period_delta * mu / DELTA_PER_D / 12.0
        key = max(("lj_range", "jkr_fold"), key=cand.get)  # the coarser of the two smooth limits
        base = cand[key]
        if "ripple_period/12" in cand and cand["ripple_period/12"] < base:
            key, base = "ripple_period/12", cand["ripple_period/12"]
        d_d = s.d_d if s.d_d is not None else base / ref
        reasons["d_d"] = "override" if s.d_d is not None else f"{key}, refine {ref:g}"

        # Start outside the jump-in distance; the trough of a central-trough ripple lowers the gap
        # by up to 2|A_hat|.  (D = 0 puts the rigid gap on the axis at H = 1.)
        g0_min = 1.0 + (2.0 * scene.a_hat if scene.a_hat < 0 else 0.0)
        d_start = s.d_start if s.d_start is not None else cls.start_below(g0_min, mu)
        return cls(
            d_rho=float(d_rho),
            rho_fine=float(rho_fine),
            rho_max=float(rho_max),
            d_d=float(d_d),
            d_start=float(d_start),
            d_max=float(d_max),
            d_min_step=float(d_d / 2**s.bisect_levels),
            cohesive_zone=float(d_coh),
            ripple_wavelength=float(wl),
            reasons=reasons,
            mesh=mesh,
            tail_growth=LJ.tail_growth(s.tail_growth, ref),
            **adaptive,
        )

    @staticmethod
    def start_below(g0_min: float, mu: float) -> float:
        """The start rule: the approach D at which the lowest undeformed gap ``g0_min`` (eps) lies
        at the law's jump-in gap (:meth:`solver.interaction.LennardJones.jump_in_gap`), so the
        cycle starts on the separated branch.

        Examples
        --------
        >>> Resolution.start_below(1.0, 1.0)
        -5.7
        """
        return g0_min - LJ.jump_in_gap(mu)

    def mesh_plan(self):
        """The moving mesh's plan (:class:`solver.path.adaptive_mesh.MeshPlan`) on an adaptive
        mesh, else None."""
        if self.mesh != "adaptive":
            return None
        from solver.path.adaptive_mesh import MeshPlan

        return MeshPlan(
            h_fine=self.d_rho, h_cap=self.d_rho_cap, grading=self.grading,
            margin=self.fine_margin, trigger=self.remesh_trigger, rho_fine=self.rho_fine,
            rho_max=self.rho_max, tail_growth=self.tail_growth, trailing=self.trailing_margin,
        )  # fmt: skip

    def uniform_edges(self):
        """Annulus edges of the uniform mesh: spacing ``d_rho`` to ``rho_fine``, then the graded
        tail to ``rho_max`` (:func:`solver.substrate.axisym.radial_mesh`)."""
        from solver.substrate.axisym import radial_mesh

        return radial_mesh(self.d_rho, self.rho_fine, self.rho_max, self.tail_growth)

    def start_edges(self):
        """``(edges, zone)``: the mesh a run starts on.  Adaptive: the plan's coarse mesh (the
        start is outside the force range, no refinement set yet) and its fine zone; uniform: the
        uniform mesh and None.

        Examples
        --------
        >>> from solver.params import seed_case
        >>> from solver.settings import Settings
        >>> edges, zone = Settings().resolve(seed_case("A2")).start_edges()
        >>> edges.size - 1, zone
        (82, None)
        """
        plan = self.mesh_plan()
        if plan is None:
            return self.uniform_edges(), None
        return plan.edges([])

    def to_dict(self) -> dict:
        d = asdict(self)
        del d["tail_growth"]
        if not math.isfinite(d["ripple_wavelength"]):
            d["ripple_wavelength"] = None
        return d


def coarse_step_flags(res: Resolution, auto: Resolution) -> list[Flag]:
    """A flag where the smallest displacement step is much coarser than the automatic one.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> from solver.settings import Settings
    >>> scene = seed_case("A2")
    >>> auto = Settings().resolve(scene)
    >>> [f.code for f in coarse_step_flags(Settings(d_d=1.0).resolve(scene), auto)]
    ['coarse_step']
    """
    if res.d_min_step > 4.0 * auto.d_min_step:
        return [
            Flag(
                COARSE_STEP,
                f"coarse displacement control: folds are located only to dD = "
                f"{res.d_min_step:.3g} (automatic: {auto.d_min_step:.3g}); stable segments "
                "shorter than a step are skipped",
            )
        ]
    return []


def resolution_flags(res: Resolution, auto: Resolution) -> list[Flag]:
    """Flags for radial-mesh settings that cannot resolve the scene (never a silent number).

    Examples
    --------
    >>> from solver.params import seed_case
    >>> from solver.settings import Settings
    >>> coarse, auto = (Settings(d_rho=d).resolve(seed_case("A2")) for d in (0.5, None))
    >>> [f.code for f in resolution_flags(coarse, auto)]
    ['under_resolved_zone', 'under_resolved_ripple']
    """
    out = []
    if res.d_rho > res.cohesive_zone / 3.0:
        out.append(
            Flag(
                UNDER_RESOLVED_ZONE,
                f"under-resolved: d_rho = {res.d_rho:.3g} exceeds a third of the cohesive zone "
                f"{res.cohesive_zone:.3g}; the contact edge advances element by element (lattice "
                "trapping): pull-off and dissipation are mesh-dependent",
            )
        )
    if math.isfinite(res.ripple_wavelength) and res.d_rho > res.ripple_wavelength / 8.0:
        out.append(
            Flag(
                UNDER_RESOLVED_RIPPLE,
                f"under-resolved: d_rho = {res.d_rho:.3g} gives fewer than 8 elements per ripple "
                f"wavelength {res.ripple_wavelength:.3g}",
            )
        )
    out += coarse_step_flags(res, auto)
    if res.rho_fine < 0.8 * auto.rho_fine:
        out.append(
            Flag(
                SMALL_DOMAIN,
                f"small domain: rho_fine = {res.rho_fine:.3g} < automatic {auto.rho_fine:.3g}; "
                "the interaction zone at delta_max may be cut off",
            )
        )
    return out
