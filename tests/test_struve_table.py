"""The tabulated Struve functions (solver.reference.struve_table) that the physics prior's table
of Guduru cycles uses: their error against scipy and what they change in a cycle."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest

from solver.reference import analytic_cycle, guduru
from solver.reference.struve import struve_safe
from solver.reference.struve_table import StruveTable, tabulated_struve


def test_table_matches_the_exact_functions():
    """Cubic Hermite with the exact derivatives on steps of 1/128: the error bound is
    h^4/384 max|H^(4)| ~ 1e-11, asserted at 1e-10 (arrays and scalars, both signs of z, z = 0,
    the table's end and a point where scipy's H_0 is NaN, z = 25.76537)."""
    T = StruveTable(150.0)
    z = np.concatenate([np.random.default_rng(0).uniform(-150, 150, 4000),
                        [0.0, 1e-9, 25.76537, -25.76537, T.z_max]])  # fmt: skip
    h0, h1 = T(z)
    np.testing.assert_allclose(h0, struve_safe(0, z), rtol=0, atol=1e-10)
    np.testing.assert_allclose(h1, struve_safe(1, z), rtol=0, atol=1e-10)
    for x in z[:200]:
        a, b = T(np.array([x]))
        assert a[0] == pytest.approx(struve_safe(0, x), abs=1e-10)
        assert b[0] == pytest.approx(struve_safe(1, x), abs=1e-10)


def test_beyond_the_table_the_exact_functions_are_used():
    """Arguments past z_max are evaluated by struve_safe itself (bit for bit)."""
    T = StruveTable(10.0)
    z = np.array([5.0, 10.5, -30.0, 200.0])
    h0, h1 = T(z)
    np.testing.assert_array_equal(h0[1:], struve_safe(0, z[1:]))
    np.testing.assert_array_equal(h1[1:], struve_safe(1, z[1:]))


def test_cycles_with_the_table_agree_with_the_exact_ones():
    """Pull-off and loop area of Guduru's cycle inside ``tabulated_struve`` against the exact
    Struve functions: 1e-9 (the table's 1e-11 moves roots and integrals by about as much; seen
    1e-11), over ripples with one and several jumps; the switch is off after the block, also
    when the block raises."""
    ripples = [(2.0, 0.3), (4.9, -0.3), (7.7, 0.15), (12.0, -0.3), (12.0, 0.05)]
    exact = [analytic_cycle(a, b, 1.0) for a, b in ripples]
    with tabulated_struve(150.0):
        assert guduru.STRUVE01 is not None
        fast = [analytic_cycle(a, b, 1.0) for a, b in ripples]
    assert guduru.STRUVE01 is None
    for e, f in zip(exact, fast, strict=True):
        assert f.pull_off_force == pytest.approx(e.pull_off_force, rel=0, abs=1e-9)
        assert f.dissipated_energy == pytest.approx(e.dissipated_energy, rel=0, abs=1e-9)
        assert f.n_jumps == e.n_jumps
    with pytest.raises(RuntimeError), tabulated_struve(10.0):
        raise RuntimeError
    assert guduru.STRUVE01 is None


def test_bad_table_arguments_are_refused():
    for z_max, step in ((0.0, 0.01), (float("inf"), 0.01), (10.0, 0.0), (10.0, 1.0)):
        with pytest.raises(ValueError, match=r"z_max|step"):
            StruveTable(z_max, step)


@pytest.mark.parametrize("table", [False, True])
def test_scalar_twins_give_the_vectorized_numbers(table):
    """brentq's scalar calls run Guduru's functions on floats (solver.reference.guduru.scalar_fn,
    cycle.stage_*_fn, StruveTable.scalar): the same operations in the same order as the
    vectorized functions, so the same numbers bit for bit (a fine ripple's fit path hangs on
    its folds' last bits: docs/fit-curve.md). The loads take ``C**3`` through libm's pow on a
    float and numpy's power on an array: equal to 1 ulp of ``C**3``, which the load's sum keeps
    as an absolute error (asserted at 2 ulp of its largest term, ``C**3``, ``sqrt(2 C**3)`` or
    the load: a load of 0.031 from terms near 2.5 differed by 4.4e-16 on one host, 1 ulp of
    2.5; 4e-16 relative to the load, as first asserted, held on another host only by chance)."""
    from solver.reference import cycle

    rng = np.random.default_rng(3)
    cases = [(0.0, 0.0, 0.0), (5.0, 0.02, 0.0), (100.0, 0.02, 0.3), (27.558, 0.0245, 1.5)]
    exact = (guduru.guduru_delta, guduru.guduru_ddelta_dc, guduru.guduru_dforce_dc)
    loads = (guduru.guduru_force, guduru.guduru_hertz_force)
    with tabulated_struve(2000.0) if table else contextlib.nullcontext():
        for xi1, xi2, k in cases:
            cs = rng.uniform(1e-3, 4.0, 50)
            for f in exact:
                one = guduru.scalar_fn(f, xi1, xi2)
                assert [one(c) for c in cs] == f(cs, xi1, xi2).tolist(), f.__name__
            for f in loads:
                one = guduru.scalar_fn(f, xi1, xi2)
                got, want = np.array([one(c) for c in cs]), f(cs, xi1, xi2)
                term = np.maximum.reduce([cs**3, np.sqrt(2.0 * cs**3), np.abs(want)])
                assert np.all(np.abs(got - want) <= 2.0 * np.spacing(term)), f.__name__
            pos, slope = cycle.stage_position_fn(xi1, xi2, k), cycle.stage_slope_fn(xi1, xi2, k)
            want = cycle.stage_position(cs, xi1, xi2, k)
            if k == 0.0:
                assert [pos(c) for c in cs] == want.tolist()
            else:  # the spring's term takes the load's C**3 (1 ulp of it): a few ulp of the sum
                np.testing.assert_allclose([pos(c) for c in cs], want, rtol=1e-15, atol=1e-15)
            assert [slope(c) for c in cs] == cycle.stage_slope(cs, xi1, xi2, k).tolist()
