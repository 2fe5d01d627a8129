"""The study's numbers from read_runs-shaped columns: cells, comparisons, sanity, best, counts."""

import numpy as np
import pytest
from scipy import stats as sst

from floats.analysis.cells import (
    DNF_PENALTY_DEG,
    AnalysisConfig,
    analyse,
    check_fou_planned,
    course_has_turns,
)
from floats.errors import FloatsError

from .synthetic import make_runs


def _subset(runs, mask):
    return {k: v[mask] for k, v in runs.items()}


@pytest.fixture(scope="module")
def runs():
    return make_runs()


@pytest.fixture(scope="module")
def result(runs):
    return analyse(runs)


def test_sanity_check_says_identical(result):
    s = result.sanity
    assert s["course"].size == 9
    assert set(s["verdict"]) == {"identical"}
    assert np.all(s["n_identical_pairs"] == 30)
    assert np.all(s["max_abs_diff_rmse_deg"] == 0.0)
    assert np.all(s["p_signedrank_better"] == 1.0)


def test_sanity_check_catches_one_differing_run(runs):
    r = {k: v.copy() for k, v in runs.items()}
    i = np.flatnonzero((r["controller"] == "it2") & (r["fou"] == 0) & (r["course"] == "double-50")
                       & (r["wind"] == "D") & (r["replicate"] == 4))[0]
    r["rmse_deg"][i] += 1e-9
    s = analyse(r).sanity
    row = (s["course"] == "double-50") & (s["wind"] == "D")
    assert s["verdict"][row][0] == "differs: 1 of 30 pairs differ"
    assert s["max_abs_diff_rmse_deg"][row][0] == pytest.approx(1e-9, rel=1e-3)
    assert np.sum(s["verdict"] == "identical") == 8


def test_sanity_check_without_fou0_says_not_run(runs):
    s = analyse(_subset(runs, ~((runs["controller"] == "it2") & (runs["fou"] == 0)))).sanity
    assert set(s["verdict"]) == {"not run"}


def test_comparison_p_values_are_scipy_on_the_cell_samples(runs, result):
    c = result.comparisons
    i = np.flatnonzero((c["course"] == "single-50") & (c["wind"] == "I") & (c["fou"] == 10))[0]
    cell = (runs["course"] == "single-50") & (runs["wind"] == "I")
    t1 = runs["rmse_deg"][cell & (runs["controller"] == "t1")]
    it2 = runs["rmse_deg"][cell & (runs["controller"] == "it2") & (runs["fou"] == 10)]
    assert c["p_ranksum_better"][i] == pytest.approx(
        sst.mannwhitneyu(it2, t1, alternative="less").pvalue)
    assert c["p_ranksum_worse"][i] == pytest.approx(
        sst.mannwhitneyu(it2, t1, alternative="greater").pvalue)
    assert c["p_signedrank_better"][i] == pytest.approx(
        sst.wilcoxon(it2, t1, alternative="less").pvalue)
    assert c["median_rmse_t1_deg"][i] == pytest.approx(np.median(t1))
    assert c["diff_median_rmse_deg"][i] == pytest.approx(np.median(it2) - np.median(t1))
    assert c["verdict"][i] == "better"  # noisy wind: IT2 better by construction


def test_pairs_by_replicate_not_by_row_order(runs, result):
    rng = np.random.default_rng(5)
    perm = rng.permutation(runs["key"].size)
    shuffled = analyse(_subset(runs, perm))
    for k in ("p_signedrank_better", "p_signedrank_worse", "p_ranksum_better", "a12"):
        np.testing.assert_array_equal(shuffled.comparisons[k], result.comparisons[k])
    assert set(shuffled.sanity["verdict"]) == {"identical"}


def test_noise_makes_it2_better_and_calm_makes_it_worse(result):
    c = result.comparisons
    noisy = (c["wind"] == "I") & (c["fou"] == 20)
    calm = (c["wind"] == "A") & (c["fou"] == 20)
    assert np.all(c["verdict"][noisy] == "better")
    assert np.all(c["verdict"][calm] == "worse")
    assert np.all(c["a12"][noisy] > 0.9) and np.all(c["a12"][calm] < 0.1)


def test_counts_cover_courses_with_turns_only(result):
    c, k = result.comparisons, result.counts
    assert result.turn_courses == ("single-50", "double-50")
    turn = np.isin(c["course"], result.turn_courses)
    for test in ("ranksum", "signedrank"):
        row = (k["test"] == test) & (k["course"] == "all courses with turns")
        assert k["n_comparisons"][row][0] == turn.sum() == 18
        assert k["better"][row][0] == np.sum(c[f"p_{test}_better"][turn] < 0.0005)
        assert k["worse"][row][0] == np.sum(c[f"p_{test}_worse"][turn] < 0.0005)
        assert k["better_holm"][row][0] <= k["better_bh"][row][0] <= k["better"][row][0]


def test_adjusted_p_values_sit_beside_raw(result):
    c = result.comparisons
    for p in ("p_ranksum_better", "p_signedrank_worse"):
        assert np.all(c[f"{p}_holm"] >= c[p]) and np.all(c[f"{p}_bh"] >= c[p])
        assert np.all(c[f"{p}_holm"] >= c[f"{p}_bh"])


def test_best_fou_is_lowest_median(result):
    b, c = result.best, result.comparisons
    for i in range(b["course"].size):
        m = (c["course"] == b["course"][i]) & (c["wind"] == b["wind"][i])
        j = np.flatnonzero(m)[np.argmin(c["median_rmse_it2_deg"][m])]
        assert b["best_fou"][i] == c["fou"][j]
        assert b["median_rmse_best_deg"][i] == c["median_rmse_it2_deg"][j]
    assert 0.0 not in set(b["best_fou"])  # FOU 0 is the sanity check, not a candidate


def test_cells_count_dnf_and_failed_runs():
    runs = make_runs(dnf_fraction=0.3, failed=4)
    a = analyse(runs)
    c = a.cells
    assert c["n_failed"].sum() == 4
    assert c["dnf"].sum() == np.sum(~runs["finished"] & (runs["status"] == "done"))
    assert np.all(c["n_done"] + c["n_failed"] == c["n_runs"])
    assert any("failed" in n for n in a.notes)
    i = np.flatnonzero(c["dnf"] > 0)[0]
    m = ((runs["course"] == c["course"][i]) & (runs["wind"] == c["wind"][i])
         & (runs["controller"] == c["controller"][i]) & (runs["fou"] == c["fou"][i]))
    ok = m & (runs["status"] == "done")
    assert c["median_rmse_deg"][i] == pytest.approx(np.median(runs["rmse_deg"][ok]))
    fin = ok & runs["finished"]
    assert c["median_finish_time_s"][i] == pytest.approx(np.median(runs["finish_time_s"][fin]))
    q1, q3 = np.percentile(runs["rmse_deg"][ok], [25, 75])
    assert c["iqr_rmse_deg"][i] == pytest.approx(q3 - q1)


def _dnf_runs():
    """One cell: T1 finishes every run with RMSE 5..6; IT2 has a lower RMSE but never
    finishes."""
    n = 12
    runs = make_runs(courses=("double-25",), winds=("I",), fous=(10.0,), n_rep=n)
    it2 = runs["controller"] == "it2"
    runs["rmse_deg"][~it2] = 5.0 + np.arange(n) / n
    runs["rmse_deg"][it2] = 1.0 + np.arange(n) / n
    runs["finished"][it2] = False
    runs["finish_time_s"][it2] = np.nan
    return runs


def test_dnf_ranks_worst_by_default():
    c = analyse(_dnf_runs(), AnalysisConfig(alpha=0.01)).comparisons
    assert c["dnf_it2"][0] == 12 and c["dnf_t1"][0] == 0
    assert c["verdict"][0] == "worse"
    assert c["a12"][0] == 0.0
    assert c["median_rmse_it2_deg"][0] < c["median_rmse_t1_deg"][0]  # medians stay real RMSE
    assert DNF_PENALTY_DEG > 180


def test_dnf_by_rmse_when_asked():
    c = analyse(_dnf_runs(), AnalysisConfig(alpha=0.01, dnf="rmse")).comparisons
    assert c["verdict"][0] == "better"
    assert c["a12"][0] == 1.0


def test_chosen_fou_default_and_override(runs, result):
    b = result.best
    turn = np.isin(b["course"], result.turn_courses)
    vals, cnt = np.unique(b["best_fou"][turn], return_counts=True)
    assert result.chosen_fou == vals[np.argmax(cnt)]
    assert analyse(runs, AnalysisConfig(fou=5)).chosen_fou == 5.0
    with pytest.raises(FloatsError, match="fou: no IT2 runs with FOU 7"):
        analyse(runs, AnalysisConfig(fou=7))


def test_the_verdict_follows_the_chosen_test_and_alpha(runs):
    a = analyse(runs, AnalysisConfig(test="signedrank", alpha=0.05))
    c = a.comparisons
    np.testing.assert_array_equal(c["significant_better"], c["p_signedrank_better"] < 0.05)
    assert "signed-rank" in a.test_name


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"alpha": 0}, "alpha"), ({"alpha": 1.5}, "alpha"), ({"test": "ttest"}, "test"),
     ({"fou": -1}, "fou"), ({"dnf": "drop"}, "dnf")],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(FloatsError, match=match):
        AnalysisConfig(**kwargs)


def test_bad_runs_raise(runs):
    bad = dict(runs)
    del bad["rmse_deg"]
    with pytest.raises(FloatsError, match="rmse_deg"):
        analyse(bad)
    with pytest.raises(FloatsError, match="no runs"):
        analyse(_subset(runs, np.zeros(runs["key"].size, bool)))
    short = dict(runs)
    short["fou"] = runs["fou"][:-1]
    with pytest.raises(FloatsError, match="fou"):
        analyse(short)


def test_deterministic(runs, result):
    again = analyse(runs)
    for part in ("cells", "comparisons", "sanity", "best", "counts"):
        for k, v in getattr(result, part).items():
            np.testing.assert_array_equal(getattr(again, part)[k], v)


def test_course_has_turns():
    assert not course_has_turns("single-0", {"waypoints": [[0, 250], [0, 500]]})
    assert course_has_turns("x", {"waypoints": [[0, 250], [25, 500]]})
    assert course_has_turns("double-25")
    assert not course_has_turns("single-0")


def test_constant_samples_are_flagged():
    runs = make_runs(courses=("double-50",), winds=("A", "I"), fous=(0.0, 10.0), n_rep=8)
    calm = runs["wind"] == "A"
    for ctl, fou, value in (("t1", 0.0, 4.0), ("it2", 0.0, 4.0), ("it2", 10.0, 6.0)):
        runs["rmse_deg"][calm & (runs["controller"] == ctl) & (runs["fou"] == fou)] = value
    a = analyse(runs)
    c = a.comparisons
    np.testing.assert_array_equal(c["samples_constant"], c["wind"] == "A")
    assert any("every T1 run and every IT2 run had the same RMSE" in n for n in a.notes)
    assert set(a.sanity["verdict"]) == {"identical"}


def test_the_batched_cell_statistics_are_those_of_each_sample_alone():
    """_cells takes every cell's quartiles, mean and medians one numpy call per sample size:
    the same floats, bit for bit, as stats.describe and _median on each sample (sizes 0 to
    31, odd and even, ties, NaN in a metric)."""
    from floats.analysis import cells as C
    from floats.analysis import stats

    rng = np.random.default_rng(7)
    samples = [rng.gamma(2.0, 3.0, size=n) for n in (*range(32), 30, 30, 29)]
    samples[5][2] = samples[5][3]  # a tie
    samples[6][1] = np.nan  # a metric missing for one run: its median is nan
    q1, med, q3, mean = C._describe_many(samples[:5] + samples[7:])
    for j, s in enumerate(samples[:5] + samples[7:]):
        d = stats.describe(s)
        got = (q1[j], med[j], q3[j], mean[j])
        want = (d["q1"], d["median"], d["q3"], d["mean"])
        assert np.array(got).tobytes() == np.array(want).tobytes(), s.size
    meds = C._median_many(samples)
    assert np.array([C._median(s) for s in samples]).tobytes() == meds.tobytes()
    assert np.isnan(meds[0]) and np.isnan(meds[6])


def test_pairing_by_replicate_is_intersect1ds():
    """_paired's shortcut (both arms hold the same increasing replicates) and its general path
    give what np.intersect1d gives: the common replicates, sorted, first run of each."""
    from floats.analysis import cells as C

    cases = [([0, 1, 2, 3], [0, 1, 2, 3]), ([0, 1, 2], [0, 2]), ([3, 1, 2], [3, 1, 2]),
             ([0, 0, 1], [0, 0, 1]), ([], []), ([5], [5]), ([2, 4], [1, 3])]
    for rep_t, rep_i in cases:
        reps = np.array(rep_t + rep_i, dtype=np.int64)
        t1 = np.arange(len(rep_t))
        it2 = np.arange(len(rep_t), len(reps))
        pt, pi = C._paired({"replicate": reps}, t1, it2)
        _, ia, ib = np.intersect1d(reps[t1], reps[it2], return_indices=True)
        assert np.array_equal(pt, t1[ia]) and np.array_equal(pi, it2[ib]), (rep_t, rep_i)


def test_a_fou_the_spec_does_not_plan_fails_before_any_run_is_read():
    spec = {"controllers": [{"kind": "t1", "fou": 0.0}, {"kind": "it2", "fou": 5.0},
                            {"kind": "it2", "fou": 10.0}]}
    with pytest.raises(FloatsError, match=r"^fou: no IT2 runs with FOU 7 \(run: 5, 10\)$"):
        check_fou_planned(spec, 7.0)
    check_fou_planned(spec, 10)  # planned: analyse checks the stored runs
    check_fou_planned(spec, 0.0)  # (a FOU the spec has, on T1 only: analyse's to say)
    per_input = {"controllers": [{"kind": "it2", "fou": {"e": 5.0, "de": 2.0}}]}
    check_fou_planned(per_input, 7.0)  # per-input FOUs: left to analyse
    check_fou_planned({}, 7.0)
