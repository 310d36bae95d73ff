"""The headline numbers of docs/solver.md ("Validation and convergence") pinned at the precision it claims.

The claim: at the automatic settings F_c is within 0.1% of a run refined 2x in every setting
(``Settings(refine=2)``: half the mesh spacing, half the D step, a larger domain and a finer tail),
and W_d within 3%, or within 0.001 absolute (0.5% of the zero-range JKR loop 0.2043) where the cycle
is nearly reversible and W_d itself is of that size.  Two references, neither of them the setting
under test:

* default suite: :data:`REFERENCE`, the ``refine = 2`` values of the smooth sphere (mu = 0.5, 1, 2)
  and the seed's cases (A2 mu = 1, A3 mu = 2.2, A4 mu = 1.6), each entry saying where it came from
  and which independent computations agreed with it, to what.  Only scenes with mu <= 2.2: the
  radial mesh at mu >= 3 is being reworked, and its pins compare with a refined run live.
* slow suite: a ``refine = 2`` run in the same test, for the smooth sphere from mu = 0.3 to 5 and
  the seed's cases; and the table's own entries recomputed at refine 2 and 3.

A 1% change of the force law moves F_c by about 1%: ten times the tolerance of the first group.
"""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from solver.params import Scene, seed_case
from solver.reference import guduru_pull_off_load_control

#: The convergence study's criteria (docs/solver.md, benchmarks/convergence.py states the same numbers).
FC_REL = 1e-3  # "F_c within 0.1%"
WD_REL = 0.03  # "W_d within 3%"
WD_ABS = 1e-3  # "... or within 0.001 where W_d is ~0.001" (0.5% of the JKR loop 0.2043)


@dataclass(frozen=True)
class Ref:
    """A stored reference: ``Settings(refine=2)`` on the radial solver, and its provenance."""

    fc: float
    wd: float
    #: where the number came from and which independent computations agreed with it, to what
    source: str


# Computed on commit 14f6bad (2 cores, one thread) with ``run_point(scene, Settings(refine=2))``;
# "refine 3" is ``Settings(refine=3)`` (a third of the spacing and step), the 2D figures are the
# free-space FFT solver on square cells (an independent discretization: other elements, other
# operator, other unknowns) from tests/test_bem_2d.py and docs/2d.md, relative to the
# same refine-2 number.  The slow test below recomputes refine 2 and 3 and checks every entry.
REFERENCE: dict[str, Ref] = {
    "smooth mu=0.5": Ref(
        0.595735, 0.0,
        "refine 2: F_c 0.595735, W_d 0 (no jumps: reversible); refine 3: F_c 0.595788 (+9e-5); "
        "between DMT 2/3 and JKR 1/2; 5.7% above Maugis-Dugdale at matched peak stress",
    ),
    "smooth mu=1": Ref(
        0.556816, 0.007207,
        "refine 2: F_c 0.556816, W_d 0.007207; refine 3: 0.556851 (+6e-5), 0.007205 (-3e-4); "
        "2D grid at h = 0.12: F_c -0.05%, W_d -0.4%",
    ),
    "smooth mu=2": Ref(
        0.527841, 0.041717,
        "refine 2: F_c 0.527841, W_d 0.041717; refine 3: 0.527853 (+2e-5), 0.041742 (+6e-4); "
        "3.7% above Maugis-Dugdale at matched peak stress",
    ),
    "A2": Ref(
        0.685037, 0.040680,
        "refine 2: F_c 0.685037, W_d 0.040680; refine 3: 0.685064 (+4e-5), 0.040736 (+1.4e-3); "
        "2D grid at h = 0.12: F_c -0.02%, W_d -0.2%; Guduru's zero-range 0.6618 (-3.4%)",
    ),
    "A3": Ref(
        0.554193, 0.053641,
        "refine 2: F_c 0.554193, W_d 0.053641; refine 3: 0.554436 (+4.4e-4), 0.053658 (+3e-4); "
        "2D grid 255^2: F_c -0.015%; the seed's 0.55 (+0.8%)",
    ),
    "A4": Ref(
        0.316684, 0.001074,
        "refine 2: F_c 0.316684, W_d 0.001074; refine 3: 0.316775 (+2.9e-4), 0.001082 "
        "(+8e-6 absolute); the seed's 0.31 (+2.2%)",
    ),
}  # fmt: skip


def scene(name: str) -> Scene:
    if name.startswith("smooth"):
        return Scene(0.0, 0.0, float(name.split("=")[1]))
    return seed_case(name)


def assert_within_claim(r, fc_ref, wd_ref):
    """The convergence study's criteria: F_c within 0.1%, W_d within 3% or 0.001 absolute."""
    assert r.converged, r.message
    assert r.pull_off_force == pytest.approx(fc_ref, rel=FC_REL)
    dwd = abs(r.dissipated_energy - wd_ref)
    assert dwd <= WD_REL * abs(wd_ref) or dwd <= WD_ABS, (r.dissipated_energy, wd_ref)


# --- default suite: automatic settings against the stored refine-2 table (mu <= 2.2) -------------


@pytest.mark.parametrize("name", list(REFERENCE))
def test_automatic_settings_reproduce_the_reference_table(name, bem_run):
    # docs/solver.md's convergence claim, against the stored refine-2 value (its source above).  The
    # automatic runs of these scenes take 0.02-0.4 s; measured differences 0.1e-4 to 8.3e-4 in F_c
    # (A4 the largest: its ring contact advances element by element), 0 to 3.6% in W_d (A4's
    # 3.6% is 4e-5 absolute, under the absolute criterion).
    r = bem_run(scene(name))
    assert not r.warnings, r.warnings  # the automatic resolution flags nothing for these scenes
    ref = REFERENCE[name]
    assert_within_claim(r, ref.fc, ref.wd)


def test_seed_values_quoted_in_the_readme(bem_run):
    # docs/solver.md: "A2 F_c = 0.685 against Guduru's 0.662, A3 0.554 against the seed's 0.55, A4 0.316
    # against 0.31".  Three printed digits: half a unit of the last one, 5e-4.
    fc = {name: bem_run(seed_case(name)).pull_off_force for name in ("A2", "A3", "A4")}
    for name, quoted in (("A2", 0.685), ("A3", 0.554), ("A4", 0.316)):
        assert fc[name] == pytest.approx(quoted, abs=5e-4), name
    # Guduru's zero-range (JKR-limit) solution for A2, a closed form evaluated to 1e-12: 0.6618.
    # The LJ law at mu = 1 has a finite range, which raises F_c above the zero-range limit (the
    # smooth sphere: 0.557 against JKR's 0.5); for A2 the excess is 3.4%, within the 5% docs/solver.md
    # states for a full-contact case.
    a2 = seed_case("A2")
    g = guduru_pull_off_load_control(a2.xi1, a2.xi2)
    assert g == pytest.approx(0.6618, abs=5e-5)
    assert 1.0 < fc["A2"] / g < 1.05
    # The seed's own values, printed to two digits by another code (its resolution unstated):
    # A3 0.55 agrees to those two digits (half a unit, 0.005); A4 0.31 (partial contact, weakening)
    # within 2.5%, docs/solver.md's statement of the agreement (measured +2.1%).
    assert fc["A3"] == pytest.approx(0.55, abs=5e-3)
    assert fc["A4"] == pytest.approx(0.31, rel=0.025)


# --- slow suite: automatic settings against refine 2 computed here, mu = 0.3 ... 5 ----------------

SLOW_SCENES = ["smooth mu=0.3", "smooth mu=0.5", "smooth mu=1", "smooth mu=2", "smooth mu=3",
               "smooth mu=4", "smooth mu=5", "A2", "A3", "A4"]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("name", SLOW_SCENES)
def test_automatic_settings_within_the_claimed_precision_of_refine_2(name, bem_run):
    # The convergence table, recomputed: both runs here, no stored number (mu = 4 and 5 at refine 2
    # take 1-3 minutes on 2 cores).  Measured: F_c 5e-5 to 8.3e-4, W_d 0.08% to 1.3% (or < 1e-4
    # absolute where W_d ~ 0).
    a, b = bem_run(scene(name)), bem_run(scene(name), refine=2.0)
    assert b.converged, b.message
    assert_within_claim(a, b.pull_off_force, b.dissipated_energy)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(REFERENCE))
def test_reference_table_entries_are_what_their_source_says(name, bem_run):
    # Each stored entry is still what a refine-2 run gives, to a tenth of the precision the table
    # is used at (F_c 1e-4, W_d 0.3% or 1e-4 absolute): a rework of the path or the mesh that
    # moves the refine-2 numbers by less leaves every check against the table meaning what it
    # says; one that moves them by more needs the table regenerated (and its sources re-measured).
    # (Measured on commit 14f6bad: equal to the 6 printed decimals; a path rework in progress moved
    # W_d by 1.7e-4 and 2.1e-4 relative (smooth mu = 2, A3) and 3.5e-6 absolute (A4), F_c by
    # < 2e-6.)
    # And refine 3 agrees with the entry at the claimed precision: the reference is itself
    # converged to better than the tolerance it is used with.
    ref = REFERENCE[name]
    b = bem_run(scene(name), refine=2.0)
    assert b.converged, b.message
    assert b.pull_off_force == pytest.approx(ref.fc, rel=FC_REL / 10)
    dwd = abs(b.dissipated_energy - ref.wd)
    assert dwd <= WD_REL / 10 * abs(ref.wd) or dwd <= WD_ABS / 10, (b.dissipated_energy, ref.wd)
    c = bem_run(scene(name), refine=3.0)
    assert_within_claim(c, ref.fc, ref.wd)
