"""The study's statistics: one-sided rank tests, Vargha–Delaney A12, multiple-test adjustment.

Everything here works on plain 1-D float arrays of RMSE (degrees; lower is better). The
convention throughout: the *candidate* sample (IT2) is compared with the *baseline* (T1), and
"better" means the candidate's RMSE tends to be lower.

- :func:`rank_sum` -- Mann–Whitney U (Wilcoxon rank-sum), independent samples, one-sided in
  both directions.
- :func:`signed_rank` -- Wilcoxon signed-rank on paired differences ``candidate - baseline``
  (paired by replicate), one-sided in both directions. Zero differences are dropped (Wilcoxon's
  own treatment, scipy's ``zero_method="wilcox"``). When *every* difference is zero the samples
  are identical: the test is not defined, and the result says ``identical=True`` with p = 1 in
  both directions instead of failing (old scipy raises there, new scipy warns and returns
  nan-derived values).
- :func:`a12` -- Vargha–Delaney A: the probability that a candidate run has a *lower* RMSE than
  a baseline run, ties counting one half. 0.5 = no effect, above 0.5 = candidate better.
- :func:`holm`, :func:`benjamini_hochberg` -- adjusted p-values (monotone, capped at 1).

p-values come from scipy with ``method="auto"``: ``mannwhitneyu`` uses the exact null
distribution when either sample has <= 8 runs and there are no ties, else the normal
approximation with tie and continuity correction; ``wilcoxon``, called on the nonzero
differences, uses the exact distribution for n <= 50 without ties, an exact permutation test
for small samples with ties, else the normal approximation. :func:`rank_sum_many` and
:func:`signed_rank_many` (what the report uses) compute the asymptotic rank-sum and the exact
and asymptotic signed-rank p-values with scipy's formulas in numpy (the same floats, tested),
so that the report does not import ``scipy.stats``; the other cases call scipy.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from floats.errors import FloatsError


class _LazyScipyStats:
    """``scipy.stats`` imported on first use: importing it takes about half a second, which
    the report spends starting its figure processes instead (they do not need scipy)."""

    def __getattr__(self, name):
        from scipy import stats

        return getattr(stats, name)


_st = _LazyScipyStats()

__all__ = [
    "RankSumResult",
    "SignedRankResult",
    "a12",
    "a12_magnitude",
    "a12_many",
    "average_ranks",
    "benjamini_hochberg",
    "describe",
    "holm",
    "rank_sum",
    "signed_rank",
]


def _as_sample(values, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64).ravel()
    if arr.size == 0:
        raise FloatsError(f"{name}: empty sample")
    if not np.all(np.isfinite(arr)):
        raise FloatsError(f"{name}: sample contains nan or inf")
    return arr


@dataclass(frozen=True)
class RankSumResult:
    """One-sided Mann–Whitney U of candidate vs baseline. ``u`` is the candidate's U statistic
    (pairs with candidate > baseline, ties one half); ``p_better`` tests "candidate lower",
    ``p_worse`` tests "candidate higher"."""

    u: float
    p_better: float
    p_worse: float
    n_candidate: int
    n_baseline: int
    identical: bool  # the two samples are equal as multisets


@dataclass(frozen=True)
class SignedRankResult:
    """One-sided Wilcoxon signed-rank on ``d = candidate - baseline``. ``w_plus`` is the sum of
    the ranks of the positive differences (zeros dropped); ``n_nonzero`` the differences left.
    ``identical`` is True when every difference is zero (then p = 1 both ways)."""

    w_plus: float
    p_better: float
    p_worse: float
    n_pairs: int
    n_nonzero: int
    identical: bool


def rank_sum(candidate, baseline) -> RankSumResult:
    """One-sided Mann–Whitney U tests (both directions) of ``candidate`` against ``baseline``."""
    x = _as_sample(candidate, "candidate")
    y = _as_sample(baseline, "baseline")
    identical = x.size == y.size and bool(np.array_equal(np.sort(x), np.sort(y)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        less = _st.mannwhitneyu(x, y, alternative="less", method="auto")
        greater = _st.mannwhitneyu(x, y, alternative="greater", method="auto")
    return RankSumResult(
        u=float(less.statistic),
        p_better=_clean_p(less.pvalue),
        p_worse=_clean_p(greater.pvalue),
        n_candidate=int(x.size),
        n_baseline=int(y.size),
        identical=identical,
    )


def signed_rank(candidate, baseline) -> SignedRankResult:
    """One-sided Wilcoxon signed-rank tests (both directions) on paired samples.

    ``candidate[i]`` and ``baseline[i]`` are the same replicate (same wind series)."""
    x = _as_sample(candidate, "candidate")
    y = _as_sample(baseline, "baseline")
    if x.size != y.size:
        raise FloatsError(
            f"paired samples: candidate has {x.size} values, baseline {y.size}; "
            "pair them by replicate first"
        )
    d = x - y
    nonzero = d[d != 0.0]
    if nonzero.size == 0:
        return SignedRankResult(0.0, 1.0, 1.0, int(d.size), 0, True)
    ranks = average_ranks(np.abs(nonzero))
    w_plus = float(ranks[nonzero > 0].sum())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("ignore", UserWarning)
        less = _st.wilcoxon(nonzero, alternative="less", zero_method="wilcox", method="auto")
        greater = _st.wilcoxon(nonzero, alternative="greater", zero_method="wilcox", method="auto")
    return SignedRankResult(
        w_plus=w_plus,
        p_better=_clean_p(less.pvalue),
        p_worse=_clean_p(greater.pvalue),
        n_pairs=int(d.size),
        n_nonzero=int(nonzero.size),
        identical=False,
    )


def _clean_p(p) -> float:
    p = float(p)
    if not np.isfinite(p):  # degenerate input (e.g. every value tied): no evidence either way
        return 1.0
    return min(max(p, 0.0), 1.0)


def a12(candidate, baseline) -> float:
    """Vargha–Delaney A12 for "candidate lower than baseline": P(c < b) + 0.5 P(c = b).

    0.5 means no effect; 1.0 means every candidate run beat every baseline run."""
    x = _as_sample(candidate, "candidate")
    y = _as_sample(baseline, "baseline")
    # Count pairs through ranks of the pooled sample: O((n + m) log(n + m)).
    ranks = average_ranks(np.concatenate([y, x]))
    r_baseline = ranks[: y.size].sum()
    greater_pairs = r_baseline - y.size * (y.size + 1) / 2.0  # baseline > candidate, ties 1/2
    return float(greater_pairs / (x.size * y.size))


def average_ranks(values) -> np.ndarray:
    """Ranks 1..n of a 1-D sample, tied values sharing the mean of their ranks
    (``scipy.stats.rankdata(values)``, the same values: every rank is a whole or half number,
    so any sum of them is exact), in numpy: a report ranks about a thousand samples, and
    scipy's per-call checks cost several times the ranking itself."""
    v = np.asarray(values, dtype=np.float64).ravel()
    order = np.argsort(v, kind="stable")
    s = v[order]
    first = np.flatnonzero(np.r_[True, s[1:] != s[:-1]])  # where each run of ties starts
    counts = np.diff(np.r_[first, s.size])
    out = np.empty(s.size)
    out[order] = np.repeat(first + 1 + (counts - 1) / 2.0, counts)
    return out


def a12_magnitude(a: float) -> str:
    """Vargha & Delaney's (2000) labels on |A - 0.5|: negligible < 0.06 <= small < 0.14 <=
    medium < 0.21 <= large."""
    if not np.isfinite(a):
        return "n/a"
    d = abs(float(a) - 0.5)
    if d < 0.06:
        return "negligible"
    if d < 0.14:
        return "small"
    if d < 0.21:
        return "medium"
    return "large"


def _as_pvalues(p) -> np.ndarray:
    arr = np.asarray(p, dtype=np.float64).ravel()
    if arr.size and (np.any(~np.isfinite(arr)) or np.any(arr < 0) or np.any(arr > 1)):
        raise FloatsError("p-values: every value must be a number in [0, 1]")
    return arr


def holm(p) -> np.ndarray:
    """Holm's step-down adjusted p-values (family-wise error), in the input's order."""
    arr = _as_pvalues(p)
    m = arr.size
    if m == 0:
        return arr.copy()
    order = np.argsort(arr, kind="stable")
    scaled = (m - np.arange(m)) * arr[order]
    adjusted = np.maximum(np.minimum(np.maximum.accumulate(scaled), 1.0), arr[order])
    out = np.empty(m)
    out[order] = adjusted
    return out


def benjamini_hochberg(p) -> np.ndarray:
    """Benjamini–Hochberg step-up adjusted p-values (false discovery rate), in input order."""
    arr = _as_pvalues(p)
    m = arr.size
    if m == 0:
        return arr.copy()
    order = np.argsort(arr, kind="stable")
    scaled = arr[order] * m / np.arange(1, m + 1)
    adjusted = np.minimum(np.minimum.accumulate(scaled[::-1])[::-1], 1.0)
    adjusted = np.maximum(adjusted, arr[order])  # never below raw (p * m / m can round down)
    out = np.empty(m)
    out[order] = adjusted
    return out


def describe(values) -> dict[str, float]:
    """Median, mean, quartiles and IQR of a sample (nan for an empty one)."""
    arr = np.asarray(values, dtype=np.float64).ravel()
    if arr.size == 0:
        nan = float("nan")
        return {"median": nan, "mean": nan, "q1": nan, "q3": nan, "iqr": nan}
    q1, med, q3 = np.percentile(arr, [25.0, 50.0, 75.0])
    return {
        "median": float(med),
        "mean": float(arr.mean()),
        "q1": float(q1),
        "q3": float(q3),
        "iqr": float(q3 - q1),
    }


# ---- many tests at once ------------------------------------------------------------------------
# scipy's per-call overhead (argument checks, nan policy) is about 1 ms, several times the test
# itself on 30-run samples; the report makes hundreds of tests. Tests whose samples have the
# same sizes (and, for the signed-rank test, the same "has ties" flag, which is what scipy's
# automatic method choice looks at) go to scipy as one 2-D call, row by row the same
# computation, so the p-values are those of one call per test.


def _rows(arrays, name):
    return [_as_sample(a, name) for a in arrays]


def rank_sum_many(candidates, baselines) -> list[RankSumResult]:
    """``[rank_sum(c, b) for c, b in zip(candidates, baselines)]``, in fewer scipy calls."""
    xs = _rows(candidates, "candidate")
    ys = _rows(baselines, "baseline")
    if len(xs) != len(ys):
        raise FloatsError("rank_sum_many: as many candidate as baseline samples")
    out: list[RankSumResult | None] = [None] * len(xs)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, (x, y) in enumerate(zip(xs, ys)):
        if x.size > 8 and y.size > 8:  # scipy's "auto": asymptotic whatever the ties
            groups.setdefault((x.size, y.size), []).append(i)
        else:
            out[i] = rank_sum(x, y)
    for idx in groups.values():
        X = np.stack([xs[i] for i in idx])
        Y = np.stack([ys[i] for i in idx])
        u1, p_less, p_greater = _mwu_asymptotic(X, Y)
        same = np.all(np.sort(X, axis=1) == np.sort(Y, axis=1), axis=1) if X.shape == Y.shape \
            else np.zeros(len(idx), bool)
        for j, i in enumerate(idx):
            out[i] = RankSumResult(
                u=float(u1[j]), p_better=_clean_p(p_less[j]),
                p_worse=_clean_p(p_greater[j]), n_candidate=int(xs[i].size),
                n_baseline=int(ys[i].size), identical=bool(same[j]))
    return out  # type: ignore[return-value]


def a12_many(candidates, baselines) -> np.ndarray:
    """``[a12(c, b) for c, b in zip(candidates, baselines)]`` as an array, the samples of one
    pair of sizes ranked in one call (:func:`_ranks_and_ties`: the same ranks, whole or half
    numbers, so the same sums and the same floats as :func:`a12`)."""
    xs = _rows(candidates, "candidate")
    ys = _rows(baselines, "baseline")
    if len(xs) != len(ys):
        raise FloatsError("a12_many: as many candidate as baseline samples")
    out = np.empty(len(xs))
    groups: dict[tuple[int, int], list[int]] = {}
    for i, (x, y) in enumerate(zip(xs, ys)):
        groups.setdefault((x.size, y.size), []).append(i)
    for (n, m), idx in groups.items():
        ranks = _ranks_and_ties(np.stack([np.concatenate([ys[i], xs[i]]) for i in idx]))[0]
        r_baseline = ranks[:, :m].sum(axis=1)
        out[idx] = (r_baseline - m * (m + 1) / 2.0) / (n * m)
    return out


# scipy.stats' own formulas for the cases the report meets (both samples larger than 8 for
# the rank-sum test; the signed-rank test's exact null distribution and its normal
# approximation), written out in numpy: the same operations on the same numbers, so the same
# p-values bit for bit (tests/analysis/test_stats.py compares them with scipy's), without
# importing scipy.stats (about a second of CPU, most of it scipy processing its docstrings).
# Only scipy.special's normal CDF is used. The other cases (small samples: scipy's exact
# rank-sum distribution and its permutation test) still call scipy.stats.


_NDTR = []


def _ndtr(x):
    if not _NDTR:
        _NDTR.append(_load_ndtr())
    return _NDTR[0](x)


def _load_ndtr():
    """scipy's normal CDF ufunc, ``scipy.special.ndtr`` itself (the same object, so the same
    floats). ``import scipy.special`` costs about 0.25 CPU-s, nearly all of it the package's
    ``__init__`` setting up its array-API layer (it imports numpy.testing, numpy.f2py, ...),
    which a ufunc called on numpy arrays never uses; the ufunc lives in the compiled module
    ``scipy.special._ufuncs``, which imports in a few hundredths of a second. So, unless
    ``scipy.special`` is already imported, that module is imported under a bare stand-in for
    its package (removed at once: a later ``import scipy.special`` runs the real ``__init__``,
    which picks the loaded module up); on any surprise (another scipy layout) the ordinary
    import. Another thread importing ``scipy.special`` meanwhile must not get the stand-in:
    it is marked as a package being imported (``__spec__._initializing``), which sends such
    an import to the package's module lock, and that lock is held here until the stand-in is
    gone, so that import waits and then imports the real package (importlib's deadlock
    detection covers module locks)."""
    import sys

    if "scipy.special" not in sys.modules:
        try:
            import importlib._bootstrap
            import importlib.machinery
            import importlib.util
            import types

            import scipy

            real = importlib.util.find_spec("scipy.special")
            spec = importlib.machinery.ModuleSpec("scipy.special", None, is_package=True)
            spec.submodule_search_locations = list(real.submodule_search_locations)
            spec._initializing = True
            stand_in = types.ModuleType("scipy.special")
            stand_in.__path__ = list(real.submodule_search_locations)
            stand_in.__spec__ = spec
            with importlib._bootstrap._ModuleLockManager("scipy.special"):
                if "scipy.special" in sys.modules:  # another thread imported it just now
                    raise ImportError("scipy.special is imported")
                sys.modules["scipy.special"] = stand_in
                try:
                    from scipy.special._ufuncs import ndtr
                finally:
                    if sys.modules.get("scipy.special") is stand_in:
                        del sys.modules["scipy.special"]
                    if vars(scipy).get("special") is stand_in:  # (getattr would import it)
                        del scipy.special
            if isinstance(ndtr, np.ufunc) and ndtr.__name__ == "ndtr":
                return ndtr
        except Exception:  # noqa: BLE001 - not the layout expected: the ordinary import
            pass
    from scipy.special import ndtr

    return ndtr


def _ranks_and_ties(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of ``A``: the average ranks (as :func:`average_ranks`) and the tie term
    sum(t^3 - t) over its groups of tied values (scipy's ``_rankdata(..., return_ties=True)``
    then ``sum(t**3 - t)``: whole numbers, exact in any order), every row at once."""
    rows, n = A.shape
    order = np.argsort(A, axis=1, kind="stable")
    s = np.take_along_axis(A, order, axis=1)
    new = np.ones(A.shape, bool)
    new[:, 1:] = s[:, 1:] != s[:, :-1]
    first = np.flatnonzero(new.ravel())  # where each run of ties starts (each row starts one)
    counts = np.diff(np.r_[first, A.size])
    ranks = np.empty(A.shape)
    np.put_along_axis(ranks, order, np.repeat(first % n + 1 + (counts - 1) / 2.0,
                                              counts).reshape(A.shape), axis=1)
    t = counts.astype(np.float64)
    return ranks, np.bincount(first // n, weights=t ** 3 - t, minlength=rows)


def _mwu_asymptotic(X: np.ndarray, Y: np.ndarray):
    """Rows of ``X`` against rows of ``Y``: the candidate's U, and the one-sided p-values
    "less" and "greater" of scipy's ``mannwhitneyu(method="asymptotic")`` (normal
    approximation, tie and continuity correction)."""
    n1, n2 = X.shape[-1], Y.shape[-1]
    ranks, tie_term = _ranks_and_ties(np.concatenate([X, Y], axis=-1))
    R1 = np.sum(ranks[..., :n1], axis=-1)
    U1 = R1 - n1 * (n1 + 1) / 2
    U2 = n1 * n2 - U1
    mu = n1 * n2 / 2
    n = n1 + n2
    s = np.sqrt(n1 * n2 / 12 * ((n + 1) - tie_term / (n * (n - 1))))
    with np.errstate(divide="ignore", invalid="ignore"):
        z_less = (U2 - mu - 0.5) / s  # "less" uses U2's survival function (symmetry)
        z_greater = (U1 - mu - 0.5) / s
    p_less = np.clip(_ndtr(-z_less), 0.0, 1.0)
    p_greater = np.clip(_ndtr(-z_greater), 0.0, 1.0)
    return U1, p_less, p_greater


_WILCOXON_PMF: dict[int, np.ndarray] = {}


def _wilcoxon_pmf(n: int) -> np.ndarray:
    """P(W+ = k), k = 0 .. n(n+1)/2, without ties (scipy's recursion, the same floats)."""
    c = _WILCOXON_PMF.get(n)
    if c is None:
        c = np.ones(1, dtype=np.float64)
        for k in range(1, n + 1):
            prev = c
            c = np.zeros(k * (k + 1) // 2 + 1, dtype=np.float64)
            m = len(prev)
            c[:m] = prev * 0.5
            c[-m:] += prev * 0.5
        _WILCOXON_PMF[n] = c
    return c


def _wilcoxon_p(D: np.ndarray, ties: bool):
    """Rows of nonzero paired differences (all of one size; ``ties``: some row has tied
    absolute values): W+ and the one-sided p-values "less" and "greater" of scipy's
    ``wilcoxon(method="auto")`` where that is exact (n <= 50, no ties) or the normal
    approximation (n > 50, or ties with n > 13). None for what scipy does otherwise (its
    permutation test)."""
    n = D.shape[-1]
    exact = n <= 50 and not ties
    if not exact and n <= 13:
        return None
    r, tie_correct = _ranks_and_ties(np.abs(D))
    r_plus = np.sum((D > 0).astype(np.float64) * r, axis=-1)
    if exact:
        pmf = _wilcoxon_pmf(n)
        mn = n * (n + 1) / 4
        less, greater = [], []
        for k in r_plus:
            lo, hi = int(np.ceil(k)), int(np.floor(k))
            less.append(pmf[:lo + 1].sum() if lo <= mn else 1 - pmf[lo + 1:].sum())
            greater.append(pmf[hi:].sum() if hi <= mn else 1 - pmf[:hi].sum())
        return r_plus, np.array(less, np.float64), np.array(greater, np.float64)
    count = float(n)
    mn = count * (count + 1.) * 0.25
    se = count * (count + 1.) * (2. * count + 1.)
    se = np.sqrt((se - tie_correct / 2) / 24)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (r_plus - mn) / se
    return r_plus, _ndtr(z), _ndtr(-z)


def _has_ties(v: np.ndarray) -> bool:
    s = np.sort(np.abs(v))
    return bool(s.size > 1 and np.any(s[1:] == s[:-1]))


def signed_rank_many(candidates, baselines) -> list[SignedRankResult]:
    """``[signed_rank(c, b) for c, b in zip(candidates, baselines)]``, in fewer scipy calls."""
    xs = _rows(candidates, "candidate")
    ys = _rows(baselines, "baseline")
    if len(xs) != len(ys):
        raise FloatsError("signed_rank_many: as many candidate as baseline samples")
    out: list[SignedRankResult | None] = [None] * len(xs)
    groups: dict[tuple[int, bool], list[int]] = {}
    nonzeros: list[np.ndarray | None] = [None] * len(xs)
    n_pairs = [0] * len(xs)
    for i, (x, y) in enumerate(zip(xs, ys)):
        if x.size != y.size:
            out[i] = signed_rank(x, y)  # raises the usual error
            continue
        d = x - y
        nz = d[d != 0.0]
        n_pairs[i] = int(d.size)
        if nz.size == 0:
            out[i] = SignedRankResult(0.0, 1.0, 1.0, int(d.size), 0, True)
            continue
        ties = _has_ties(nz)
        if ties and nz.size <= 13:  # scipy runs a permutation test there: one by one
            out[i] = signed_rank(x, y)
            continue
        nonzeros[i] = nz
        groups.setdefault((int(nz.size), ties), []).append(i)
    for (_, ties), idx in groups.items():
        D = np.stack([nonzeros[i] for i in idx])
        res = _wilcoxon_p(D, ties)
        if res is None:  # pragma: no cover - such groups go one by one above
            for i in idx:
                out[i] = signed_rank(xs[i], ys[i])
            continue
        w_plus, less, greater = res
        for j, i in enumerate(idx):
            out[i] = SignedRankResult(
                w_plus=float(w_plus[j]), p_better=_clean_p(less[j]),
                p_worse=_clean_p(greater[j]), n_pairs=n_pairs[i],
                n_nonzero=int(nonzeros[i].size), identical=False)
    return out  # type: ignore[return-value]
