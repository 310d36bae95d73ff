"""The one smooth-sphere interpolation rule (``study.smooth_reference``), step by step."""

from __future__ import annotations

import numpy as np
import pytest

from study import smooth_reference as sr

MU = np.array([1.0, 1.5, 2.0, 4.0])
F = np.array([0.5566, 0.5382, 0.5278, 0.51])
W = np.array([0.0, 0.0, 0.0416, 0.09])  # W_d is exactly 0 where the smooth cycle has no jumps


def test_nodes_give_their_entries_bit_for_bit():
    np.testing.assert_array_equal(sr.pull_off_force(MU, F, MU), F)
    np.testing.assert_array_equal(sr.dissipated_energy(MU, W, MU), W)
    # a node read back from text (relative 1e-12 or closer) still hits it
    np.testing.assert_array_equal(sr.pull_off_force(MU, F, MU * (1 + 1e-13)), F)


def test_between_nodes_linear_in_log_mu_of_log_f_and_of_wd():
    mu = np.array([1.2, 1.7, 3.0])
    i = np.searchsorted(MU, mu) - 1
    t = (np.log(mu) - np.log(MU[i])) / (np.log(MU[i + 1]) - np.log(MU[i]))
    # step 3 of the rule, written out
    f = np.exp((1 - t) * np.log(F[i]) + t * np.log(F[i + 1]))
    w = (1 - t) * W[i] + t * W[i + 1]
    np.testing.assert_allclose(sr.pull_off_force(MU, F, mu), f, rtol=1e-14)
    np.testing.assert_allclose(sr.dissipated_energy(MU, W, mu), w, rtol=1e-14, atol=0)
    # zeros stay zeros, and nothing dips below them
    x = np.geomspace(1.0, 4.0, 301)
    wd = sr.dissipated_energy(MU, W, x)
    assert np.all(wd[x <= 1.5] == 0.0) and np.all(wd >= 0.0)
    # a monotone table gives a monotone reference
    assert np.all(np.diff(sr.pull_off_force(MU, F, x)) <= 0.0)


def test_outside_the_table_clamp_or_nan():
    x = np.array([0.5, 8.0])
    np.testing.assert_array_equal(sr.pull_off_force(MU, F, x), F[[0, -1]])
    assert np.all(np.isnan(sr.pull_off_force(MU, F, x, outside="nan")))
    # a node on the edge is inside, within the node tolerance
    assert sr.pull_off_force(MU, F, 4.0 * (1 + 1e-13), outside="nan") == F[-1]
    with pytest.raises(ValueError, match="outside"):
        sr.pull_off_force(MU, F, 1.0, outside="extrapolate")


def test_table_cleaning_skips_bad_entries_and_merges_duplicates():
    mu = [2.0, np.nan, 1.0, 1.0, 3.0, 4.0]
    f = [0.53, 0.6, 0.55, 0.56, np.nan, -1.0]  # NaN: a failed run; F <= 0 is not a pull-off
    tm, tf = sr.clean_table(mu, f, log=True)
    np.testing.assert_array_equal(tm, [1.0, 2.0])
    np.testing.assert_allclose(tf, [np.sqrt(0.55 * 0.56), 0.53], rtol=1e-15)  # mean of ln F
    tm, tw = sr.clean_table([1.0, 1.0, 2.0], [0.0, 0.0, 0.1], log=False)
    np.testing.assert_array_equal(tw, [0.0, 0.1])  # W_d = 0 is a valid entry
    # a failed entry is bridged by its neighbours
    np.testing.assert_allclose(
        sr.pull_off_force([1.0, 2.0, 4.0], [0.55, np.nan, 0.51], 2.0), np.sqrt(0.55 * 0.51)
    )


def test_empty_or_single_node_table():
    assert np.isnan(sr.pull_off_force([], [], 1.0))
    assert np.isnan(sr.pull_off_force([1.0], [np.nan], 1.0))
    assert sr.pull_off_force([1.0], [0.5], 1.5) == 0.5
    assert np.isnan(sr.pull_off_force([1.0], [0.5], 1.5, outside="nan"))
    assert sr.pull_off_force([1.0], [0.5], np.array([[1.0]])).shape == (1, 1)
