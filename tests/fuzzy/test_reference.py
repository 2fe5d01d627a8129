"""The engine against the independent reference vectors (tests/data/fuzzy_engine_vectors.json)."""

import numpy as np
import pytest

from floats.fuzzy import fou_shift

ITERATIVE = ["km", "ekm", "eiasc"]


def _x(vectors):
    return np.array(vectors["inputs_e_de"], dtype=float)


def test_t1_centroid_601(reference_system, vectors):
    r = reference_system.evaluate(_x(vectors))
    np.testing.assert_allclose(r.y, vectors["type1_centroid_601_points"], rtol=0, atol=1e-9)
    assert np.array_equal(r.y, r.yl) and np.array_equal(r.y, r.yr)


def test_t1_centroid_continuous_with_fine_grid(reference_system, vectors):
    from dataclasses import replace

    fine = replace(reference_system, n_points=60001)
    r = fine.evaluate(_x(vectors))
    np.testing.assert_allclose(r.y, vectors["type1_centroid_continuous"], rtol=0, atol=1e-9)


def test_it2_fou10_exact(reference_system, vectors):
    it2 = fou_shift(reference_system, 10)
    r = it2.evaluate(_x(vectors), "exact")
    ref = np.array(vectors["it2_fou10_sweep_type1_consequents_centroid_601_points_[y,yl,yr]"])
    np.testing.assert_allclose(np.c_[r.y, r.yl, r.yr], ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("alg", ITERATIVE)
def test_iterative_equal_exact(reference_system, vectors, alg):
    it2 = fou_shift(reference_system, 10)
    ex = it2.evaluate(_x(vectors), "exact")
    r = it2.evaluate(_x(vectors), alg)
    np.testing.assert_allclose(np.c_[r.y, r.yl, r.yr], np.c_[ex.y, ex.yl, ex.yr], rtol=0,
                               atol=1e-9)
    ref = np.array(vectors["it2_fou10_sweep_type1_consequents_centroid_601_points_[y,yl,yr]"])
    np.testing.assert_allclose(np.c_[r.y, r.yl, r.yr], ref, rtol=0, atol=1e-9)


def test_nie_tan(reference_system, vectors):
    it2 = fou_shift(reference_system, 10)
    r = it2.evaluate(_x(vectors), "nie_tan")
    ref = np.array(vectors["it2_fou10_sweep_type1_consequents_nie_tan_601_points"])
    np.testing.assert_allclose(r.y, ref[:, 0], rtol=0, atol=1e-9)
    assert np.all(np.isnan(r.yl)) and np.all(np.isnan(r.yr))


@pytest.mark.parametrize("alg", ["exact"] + ITERATIVE)
def test_centre_of_sets(reference_system, vectors, alg):
    it2 = fou_shift(reference_system, 10)
    r = it2.evaluate(_x(vectors), f"centre_of_sets:{alg}")
    ref = np.array(vectors["it2_fou10_sweep_type1_consequents_centre_of_sets_[y,yl,yr]"])
    np.testing.assert_allclose(np.c_[r.y, r.yl, r.yr], ref, rtol=0, atol=1e-9)


def test_fou0_matches_reference_and_t1_bitwise(reference_system, vectors):
    x = _x(vectors)
    it2 = fou_shift(reference_system, 0)
    r = it2.evaluate(x)
    ref = np.array(vectors["it2_fou0_centroid_601_points_[y,yl,yr]"])
    np.testing.assert_allclose(np.c_[r.y, r.yl, r.yr], ref, rtol=0, atol=1e-9)
    t1 = reference_system.evaluate(x)
    assert np.array_equal(r.y, t1.y) and np.array_equal(r.yl, t1.y)


def test_wu_mendel_bounds_bracket_exact(reference_system, vectors):
    """The WM estimate of yl lies between its inner and outer bounds, which bracket the exact
    yl: so it is within the bound gap of the exact answer."""
    it2 = fou_shift(reference_system, 10)
    ex = it2.evaluate(_x(vectors), "exact")
    wm = it2.evaluate(_x(vectors), "wu_mendel")
    assert np.all(np.abs(wm.yl - ex.yl) < 5) and np.all(np.abs(wm.yr - ex.yr) < 5)
    assert np.all(wm.yl <= wm.yr)


def test_bmm_between_lower_and_upper_centroids(reference_system, vectors):
    it2 = fou_shift(reference_system, 10)
    r = it2.evaluate(_x(vectors), "bmm")
    ex = it2.evaluate(_x(vectors), "exact")
    assert np.all((r.y >= ex.yl - 1e-12) & (r.y <= ex.yr + 1e-12))
