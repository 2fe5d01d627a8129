"""The statistics against exact known answers and against scipy, incl. ties and identical data."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as sst

from floats.analysis import stats
from floats.errors import FloatsError


def test_rank_sum_complete_separation_exact_p():
    # Every candidate below every baseline: exact one-sided p = 1 / C(10, 5).
    cand = np.array([1.0, 2, 3, 4, 5])
    base = np.array([6.0, 7, 8, 9, 10])
    r = stats.rank_sum(cand, base)
    assert r.p_better == pytest.approx(1 / math.comb(10, 5))
    assert r.p_worse == pytest.approx(1.0)
    assert r.u == 0.0
    assert not r.identical
    flipped = stats.rank_sum(base, cand)
    assert flipped.p_worse == pytest.approx(1 / math.comb(10, 5))


def test_signed_rank_all_positive_exact_p():
    # Six pairs, candidate worse in all: exact one-sided p = 2**-6 for "worse".
    base = np.zeros(6)
    cand = np.array([1.0, 2, 3, 4, 5, 6])
    r = stats.signed_rank(cand, base)
    assert r.p_worse == pytest.approx(2.0**-6)
    assert r.p_better == pytest.approx(1.0)
    assert r.w_plus == 21.0
    assert r.n_nonzero == 6


def test_identical_samples_say_identical_and_do_not_fail():
    x = np.array([3.5, 2.0, 7.25, 2.0, 9.0])
    sr = stats.signed_rank(x, x.copy())
    assert sr.identical
    assert (sr.p_better, sr.p_worse) == (1.0, 1.0)
    rs = stats.rank_sum(x, x.copy())
    assert rs.identical
    assert rs.p_better > 0.4 and rs.p_worse > 0.4
    assert stats.a12(x, x) == 0.5


def test_all_values_tied_rank_sum_gives_p_one():
    rs = stats.rank_sum(np.ones(8), np.ones(8))
    assert rs.p_better == 1.0 and rs.p_worse == 1.0


def test_signed_rank_drops_zero_differences_like_wilcox():
    base = np.array([1.0, 2, 3, 4, 5, 6, 7, 8])
    cand = base + np.array([0, 0, -1, -2, -3, 0.5, -4, -5])
    r = stats.signed_rank(cand, base)
    ref = sst.wilcoxon(cand, base, zero_method="wilcox", alternative="less")
    assert r.p_better == pytest.approx(ref.pvalue)
    assert r.n_nonzero == 6


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    st.lists(st.integers(0, 6), min_size=3, max_size=25),
    st.lists(st.integers(0, 6), min_size=3, max_size=25),
)
def test_rank_sum_matches_scipy_with_ties(a, b):
    a = np.array(a, float)
    b = np.array(b, float)
    r = stats.rank_sum(a, b)
    ref_less = sst.mannwhitneyu(a, b, alternative="less").pvalue
    ref_greater = sst.mannwhitneyu(a, b, alternative="greater").pvalue
    assert r.p_better == pytest.approx(ref_less if np.isfinite(ref_less) else 1.0)
    assert r.p_worse == pytest.approx(ref_greater if np.isfinite(ref_greater) else 1.0)
    # A12 is U / (n m) with U counting baseline > candidate.
    u = sst.mannwhitneyu(b, a).statistic
    assert stats.a12(a, b) == pytest.approx(u / (a.size * b.size))


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5)), min_size=20, max_size=40))
def test_signed_rank_matches_scipy_with_ties(pairs):
    a = np.array([p[0] for p in pairs], float)
    b = np.array([p[1] for p in pairs], float)
    r = stats.signed_rank(a, b)
    d = a - b
    if np.all(d == 0):
        assert r.identical and r.p_better == 1.0 and r.p_worse == 1.0
        return
    # Wilcoxon's treatment: drop the zero differences, then test the rest (scipy's automatic
    # method: exact / permutation for small samples, normal approximation otherwise).
    nz = d[d != 0]
    for alt, got in (("less", r.p_better), ("greater", r.p_worse)):
        assert got == pytest.approx(sst.wilcoxon(nz, alternative=alt).pvalue)
    assert r.n_nonzero == nz.size


def test_signed_rank_small_sample_with_ties_and_zeros_matches_scipy():
    # Few nonzero differences with ties: scipy's exact permutation path.
    base = np.array([3.0, 3, 4, 5, 5, 6, 7, 8, 9, 9])
    cand = base + np.array([0, -1, -1, 0, 2, -2, -1, 0, -3, -1])
    r = stats.signed_rank(cand, base)
    d = (cand - base)[cand != base]
    assert r.n_nonzero == 7
    assert r.p_better == pytest.approx(sst.wilcoxon(d, alternative="less").pvalue)
    assert r.p_worse == pytest.approx(sst.wilcoxon(d, alternative="greater").pvalue)


def test_signed_rank_without_zeros_equals_scipy_on_the_raw_pairs():
    rng = np.random.default_rng(11)
    a, b = rng.normal(5, 1, 30), rng.normal(5.5, 1, 30)
    r = stats.signed_rank(a, b)
    assert r.p_better == pytest.approx(sst.wilcoxon(a, b, alternative="less").pvalue)
    assert r.p_worse == pytest.approx(sst.wilcoxon(a, b, alternative="greater").pvalue)


def test_signed_rank_one_nonzero_difference_is_exact():
    # 9 zero differences are dropped; one difference in IT2's favour: exact p = 1/2.
    base = np.arange(10, dtype=float)
    cand = base.copy()
    cand[3] -= 1.0
    r = stats.signed_rank(cand, base)
    assert (r.n_nonzero, r.p_better, r.p_worse) == (1, 0.5, 1.0)


def test_a12_brute_force():
    rng = np.random.default_rng(1)
    a = rng.integers(0, 5, 17).astype(float)
    b = rng.integers(0, 5, 11).astype(float)
    brute = np.mean([(x < y) + 0.5 * (x == y) for x in a for y in b])
    assert stats.a12(a, b) == pytest.approx(brute)
    assert stats.a12(np.zeros(3), np.ones(4)) == 1.0  # candidate always lower = better
    assert stats.a12(np.ones(3), np.zeros(4)) == 0.0



@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.lists(st.floats(-3, 3, allow_nan=False).map(lambda v: round(v, 1)), min_size=1,
                max_size=60))
def test_average_ranks_are_scipys_rankdata_bit_for_bit(values):
    v = np.array(values, float)
    mine, ref = stats.average_ranks(v), sst.rankdata(v)
    assert mine.dtype == np.float64 and np.array_equal(mine, ref)
    assert stats.a12(v[::2], v[1::2] if v.size > 1 else v) == pytest.approx(
        np.mean([(x < y) + 0.5 * (x == y) for x in v[::2]
                 for y in (v[1::2] if v.size > 1 else v)]))

def test_a12_many_is_a12_of_each_pair_bit_for_bit():
    # samples of several sizes (grouped by pair of sizes), with ties within and across them
    rng = np.random.default_rng(11)
    cands, bases = [], []
    for n, m in [(30, 30), (30, 30), (1, 1), (5, 9), (9, 5), (30, 29), (2, 40)]:
        for ties in (False, True):
            x, y = rng.gamma(2.0, 3.0, n), rng.gamma(2.0, 3.0, m)
            if ties:
                x, y = np.round(x), np.round(y)
            cands.append(x)
            bases.append(y)
    cands.append(np.full(30, 2.0))  # both constant, equal: 0.5
    bases.append(np.full(30, 2.0))
    got = stats.a12_many(cands, bases)
    want = np.array([stats.a12(x, y) for x, y in zip(cands, bases)])
    assert got.dtype == np.float64 and got.tobytes() == want.tobytes()
    assert stats.a12_many([], []).size == 0
    with pytest.raises(FloatsError, match="a12_many"):
        stats.a12_many([np.ones(3)], [])


@pytest.mark.parametrize(
    ("a", "label"),
    [(0.5, "negligible"), (0.55, "negligible"), (0.6, "small"), (0.3, "medium"),
     (0.9, "large"), (float("nan"), "n/a")],
)
def test_a12_magnitude(a, label):
    assert stats.a12_magnitude(a) == label


def test_holm_known_answer():
    p = np.array([0.01, 0.04, 0.03, 0.005])
    # sorted: 0.005*4=0.02, 0.01*3=0.03, 0.03*2=0.06, 0.04*1=0.04 -> monotone 0.06
    np.testing.assert_allclose(stats.holm(p), [0.03, 0.06, 0.06, 0.02])
    assert stats.holm([]).size == 0
    np.testing.assert_allclose(stats.holm([0.6, 0.7]), [1.0, 1.0])


def test_bh_known_answer_and_scipy():
    p = np.array([0.01, 0.04, 0.03, 0.005])
    # sorted 0.005*4/1=.02, .01*4/2=.02, .03*4/3=.04, .04*4/4=.04
    np.testing.assert_allclose(stats.benjamini_hochberg(p), [0.02, 0.04, 0.04, 0.02])
    rng = np.random.default_rng(3)
    q = rng.random(50) ** 3
    np.testing.assert_allclose(stats.benjamini_hochberg(q), sst.false_discovery_control(q))


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.lists(st.floats(0, 1), min_size=1, max_size=40))
def test_adjustments_are_at_least_raw_and_at_most_one(p):
    p = np.array(p)
    for adj in (stats.holm(p), stats.benjamini_hochberg(p)):
        assert np.all(adj >= p) and np.all(adj <= 1.0)
    assert np.all(stats.holm(p) >= stats.benjamini_hochberg(p) - 1e-12)


def test_bad_input_raises_floats_error():
    with pytest.raises(FloatsError, match="candidate"):
        stats.rank_sum([], [1.0])
    with pytest.raises(FloatsError, match="nan"):
        stats.rank_sum([np.nan, 1.0], [1.0])
    with pytest.raises(FloatsError, match="paired"):
        stats.signed_rank([1.0, 2.0], [1.0])
    with pytest.raises(FloatsError, match="p-values"):
        stats.holm([0.5, 1.5])


def test_describe():
    d = stats.describe([1.0, 2, 3, 4, 100])
    assert d["median"] == 3.0 and d["mean"] == 22.0
    assert d["iqr"] == pytest.approx(2.0)
    assert math.isnan(stats.describe([])["median"])


def test_normal_cdf_is_scipys_ndtr_loaded_without_the_special_package():
    # The analysis' normal CDF is scipy.special.ndtr itself (the same ufunc: the same floats),
    # loaded without scipy.special's __init__ (a quarter second of array-API setup); a later
    # ordinary import of scipy.special still works and hands out that same ufunc.
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from floats.analysis import stats\n"
        "f = stats._load_ndtr()\n"
        "assert 'scipy.special' not in sys.modules, 'scipy.special imported'\n"
        "x = np.linspace(-40, 40, 100001)\n"
        "y = f(x)\n"
        "import scipy.special\n"
        "assert f is scipy.special.ndtr\n"
        "assert np.array_equal(y, scipy.special.ndtr(x))\n"
        "from scipy import stats as sst\n"
        "assert sst.norm.cdf(0.5) == scipy.special.ndtr(0.5)\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


RACE = """
import sys, threading, time
import scipy
from floats.analysis import stats
go, bad = threading.Event(), []
def other():  # imports scipy.special over and over while the CDF is loaded
    go.wait()
    t = time.perf_counter()
    while time.perf_counter() - t < 0.2:
        import scipy.special as s
        if not hasattr(s, "ndtr"):
            bad.append("the stand-in")
            break
th = threading.Thread(target=other)
th.start()
sys.setswitchinterval(1e-5)  # switch threads often: inside the loading, too
go.set()
f = stats._load_ndtr()
th.join()
import scipy.special
assert f is scipy.special.ndtr and not bad, bad
print("ok")
"""


def test_a_thread_importing_scipy_special_meanwhile_gets_the_real_package():
    # While the CDF is loaded under a stand-in for scipy.special, another thread's import of
    # scipy.special waits and gets the real package, never the stand-in (without the lock
    # the stand-in holds, this failed in 5 runs of 5).
    import subprocess
    import sys

    for _ in range(3):
        out = subprocess.run([sys.executable, "-c", RACE], capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
