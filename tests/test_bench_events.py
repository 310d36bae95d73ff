"""The ring-event bench's arithmetic (``benchmarks/bench_events.py``) on functions whose answer is
known: the lines go through their scenes, the steepest slope of a power law is its exponent, and a
cusp is found where it was put."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_events import LINES, TOL, line_points, local_min, steepest


@pytest.mark.parametrize("line", LINES, ids=[ln["name"] for ln in LINES])
def test_each_line_varies_one_input_and_passes_through_its_scene(line):
    rows = line_points(line)
    xi1, xi2, mu = line["scene"]
    assert rows.shape == (len(line["values"]), 3)
    if line["vary"] == "q":  # xi2 varies, q = mu / (xi1 xi2) takes the values (to round-off)
        assert np.all(rows[:, 0] == xi1) and np.all(rows[:, 2] == mu)
        np.testing.assert_allclose(mu / (xi1 * rows[:, 1]), line["values"], rtol=1e-14)
        # the scene itself is on the line: its q lies within the values' range
        assert min(line["values"]) <= mu / (xi1 * xi2) <= max(line["values"])
    else:
        col = {"xi1": 0, "xi2": 1, "mu": 2}[line["vary"]]
        np.testing.assert_array_equal(rows[:, col], line["values"])
        fixed = [c for c in range(3) if c != col]
        np.testing.assert_array_equal(
            rows[:, fixed], np.tile(np.take(line["scene"], fixed), (len(rows), 1))
        )
        assert min(line["values"]) <= line["scene"][col] <= max(line["values"])
    # every scene is a valid one: positive wavenumber and Tabor parameter, |xi2| within the boxes
    assert np.all(rows[:, 0] > 0) and np.all(rows[:, 2] > 0) and np.all(np.abs(rows[:, 1]) <= 0.4)


def test_the_steepest_slope_of_a_piecewise_power_law_is_its_largest_exponent():
    x = np.geomspace(1.0, 4.0, 9)
    # f = x^0.5 up to 2, then x^0.5 * (x / 2)^7: log-slopes 0.5 then 7.5, exact between the steps
    f = np.where(x <= 2.0, x**0.5, x**0.5 * (x / 2.0) ** 7)
    k, i = steepest(x, f)
    # round-off only: the power law is exact on each interval
    assert k == pytest.approx(7.5, rel=1e-12)
    assert x[i] >= 2.0
    # the precision the bench quotes for it: 3% of ln F over the slope
    assert TOL / k == pytest.approx(0.004, rel=1e-12)


def test_local_min_finds_a_cusp_where_it_was_put():
    x = np.linspace(9.0, 12.5, 15)
    s = -0.05 + 0.08 * np.abs(x - 11.0)  # a cusp at 11.0, one of the steps
    assert local_min(x, s) == 11.0
