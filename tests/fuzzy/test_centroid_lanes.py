"""The one type-1 centroid (``_reduction.centroid``) adds point i into partial i % 4 and
divides the sums of the partials; its blocks of four points are added as 4-wide vectors on
C-contiguous arrays (the scalar loop on any other layout). Either way each partial is the
sequence of IEEE additions of the documented order: checked against that order in Python."""

from __future__ import annotations

import numpy as np

from floats.fuzzy._reduction import centroid


def _reference(x, w, lo, hi):
    n = [0.0] * 4
    d = [0.0] * 4
    for i in range(lo, hi):
        n[i % 4] += float(x[i]) * float(w[i])
        d[i % 4] += float(w[i])
    den = (d[0] + d[1]) + (d[2] + d[3])
    return ((n[0] + n[1]) + (n[2] + n[3])) / den if den != 0.0 else np.nan


def test_centroid_adds_in_the_documented_order_bit_for_bit():
    rng = np.random.default_rng(7)
    for t in range(300):
        m = int(rng.integers(1, 80))
        x = np.sort(rng.normal(size=m)) * 10.0 ** rng.integers(-3, 4)
        w = rng.uniform(0.0, 1.0, m) * (rng.uniform(size=m) < 0.8)
        if t % 4 == 1:
            w = w * 1e-305  # subnormal products
        if t % 4 == 2:
            w = np.where(rng.uniform(size=m) < 0.4, -0.0, w + 1e-3)
        lo = int(rng.integers(0, m))
        hi = int(rng.integers(lo + 1, m + 1))
        want = _reference(x, w, lo, hi)
        if np.isnan(want):
            continue
        got = centroid(x, w, np.int64(lo), np.int64(hi))
        assert np.float64(got).tobytes() == np.float64(want).tobytes(), (t, lo, hi)
        strided = np.repeat(w, 2)[::2]  # not C-contiguous: the scalar loop
        got = centroid(x, strided, np.int64(lo), np.int64(hi))
        assert np.float64(got).tobytes() == np.float64(want).tobytes(), (t, "strided")


def _aggregated(f, cg, imp_prod, lo, hi):
    """aggregate_max's set over [lo, hi), in Python."""
    agg = np.zeros(cg.shape[1])
    for k in range(len(f)):
        if f[k] > 0.0:
            v = f[k] * cg[k, lo:hi] if imp_prod else np.minimum(cg[k, lo:hi], f[k])
            agg[lo:hi] = np.maximum(agg[lo:hi], v)
    return agg


def test_max_centroid_is_aggregate_then_centroid_bit_for_bit():
    """The type-1 path's fused aggregation and centroid (``max_centroid``, 4-wide vectors on
    C-contiguous arrays) gives every bit of the set made first
    (aggregate_max) and its centroid after; NaN when every weight is zero."""
    from floats.fuzzy._kernels import aggregate_max
    from floats.fuzzy._reduction import max_centroid

    rng = np.random.default_rng(11)
    checked = 0
    for t in range(300):
        n = int(rng.integers(1, 90))
        k = int(rng.integers(1, 7))
        x = np.sort(rng.normal(size=n)) * 10.0 ** rng.integers(-2, 3)
        cg = np.zeros((k + 1, n + 1))
        ci = np.zeros((2, k), dtype=np.int64)
        for j in range(k):  # a triangle-ish MF on its support, 0 outside (as on the grid)
            a = int(rng.integers(0, n))
            b = int(rng.integers(a, n + 1))
            cg[j, a:b] = rng.uniform(0.0, 1.0, b - a)
            ci[:, j] = (a, b)
        f = rng.uniform(-0.2, 1.0, k) * (rng.uniform(size=k) < 0.8)
        if t % 5 == 1:
            f = f * 1e-300  # products underflow
        imp = bool(t % 2)
        fired = [j for j in range(k) if f[j] > 0.0 and ci[1, j] > ci[0, j]]
        if fired and t % 3:  # the range infer passes: the fired supports' union
            lo = min(ci[0, j] for j in fired)
            hi = max(ci[1, j] for j in fired)
            agg = np.zeros(n)
            aggregate_max(f, cg[:, :n].copy(), ci, imp, np.int64(lo), np.int64(hi), agg)
            np.testing.assert_array_equal(agg, _aggregated(f, cg[:, :n], imp, lo, hi)[:n])
        else:  # any range
            lo = int(rng.integers(0, n))
            hi = int(rng.integers(lo + 1, n + 1))
        want = _reference(x, _aggregated(f, cg, imp, lo, hi), lo, hi)
        ks = np.empty(k)
        fs = np.empty(k)
        got = max_centroid(x, f, cg, ks, fs, imp, np.int64(lo), np.int64(hi))
        assert np.float64(got).tobytes() == np.float64(want).tobytes(), (t, lo, hi)
        checked += not np.isnan(want)
    assert checked > 150
