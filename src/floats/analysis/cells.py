"""From an experiment's runs to the study's numbers: cells, T1-vs-IT2 comparisons, the sanity
check, the best FOU per cell and the count of significant cells.

Input is the columnar dict :func:`floats.experiment.store.read_runs` returns (one array per
column, one element per run); :func:`analyse` turns it into an :class:`Analysis`, whose parts
are columnar dicts of the same kind (one element per cell / comparison), ready for tables and
figures.

Words used here:

- an *arm* is one controller setting: ``(controller, fou, type_reduction)``; T1 is the arm with
  ``controller == "t1"``, each IT2 FOU size (and type-reduction) is its own arm;
- a *cell* is ``course x wind x arm``; a *comparison* is ``T1 vs one IT2 arm`` in one
  ``(course, wind)``.

How runs enter (documented in ``docs/report.md``):

- ``status == "failed"`` runs (the simulation itself raised) have no metrics: they are counted
  (``n_failed``) and left out of every statistic. So are runs whose RMSE is not a number.
- DNF runs (``finished == False``: the boat did not reach the last waypoint by the time limit)
  are counted (``dnf``) and shown beside every median. Their RMSE over the sailed part is a
  number and enters the descriptive statistics (median, mean, IQR). In the rank tests, by
  default (``dnf="worst"``), a DNF ranks worse than every finished run: its score is its RMSE
  plus :data:`DNF_PENALTY_DEG` (RMSE of a wrapped heading error is at most 180 degrees, so every
  DNF lies above every finished run and DNFs stay ordered among themselves by RMSE). With
  ``dnf="rmse"`` the tests use the plain RMSE of the sailed part.
- The paired (signed-rank) test pairs the T1 and IT2 runs with the same replicate number (the
  same wind series); replicates missing or failed on either side are left out of that test.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from floats.analysis import stats
from floats.errors import FloatsError

__all__ = [
    "Analysis",
    "AnalysisConfig",
    "DNF_PENALTY_DEG",
    "REQUIRED_COLUMNS",
    "TESTS",
    "analyse",
    "arm_label",
    "check_runs",
    "course_has_turns",
    "order_courses",
    "order_winds",
]

DNF_PENALTY_DEG = 1000.0
TESTS = ("ranksum", "signedrank")
TEST_NAMES = {
    "ranksum": "one-sided Mann-Whitney U (Wilcoxon rank-sum), independent samples",
    "signedrank": "one-sided Wilcoxon signed-rank, paired by replicate",
}
DNF_POLICIES = ("worst", "rmse")
REQUIRED_COLUMNS = (
    "key",
    "controller",
    "fou",
    "type_reduction",
    "course",
    "wind",
    "replicate",
    "status",
    "rmse_deg",
    "finished",
    "finish_time_s",
    "distance_m",
    "mean_cross_track_m",
    "rudder_effort_deg",
    "n_steps",
)


@dataclass(frozen=True)
class AnalysisConfig:
    """Choices of the analysis.

    alpha: significance threshold on p (the study's 0.0005).
    test: the test whose verdicts the tables, figures and summary use ("ranksum" or
        "signedrank"); both are always computed and kept in the comparisons table.
    fou: the FOU size of the fixed-FOU table and figure; None = the FOU size that is best in
        the most cells with turns (ties: the smaller size).
    dnf: how DNF runs enter the rank tests: "worst" (rank below every finished run) or "rmse"
        (their RMSE over the sailed part).
    """

    alpha: float = 0.0005
    test: str = "ranksum"
    fou: float | None = None
    dnf: str = "worst"

    def __post_init__(self):
        if not (isinstance(self.alpha, int | float) and 0.0 < float(self.alpha) < 1.0):
            raise FloatsError(f"alpha: must be a number in (0, 1), got {self.alpha!r}")
        if self.test not in TESTS:
            raise FloatsError(f"test: must be one of {', '.join(TESTS)}, got {self.test!r}")
        if self.fou is not None and not (
            isinstance(self.fou, int | float) and math.isfinite(self.fou) and self.fou >= 0
        ):
            raise FloatsError(f"fou: must be a non-negative number, got {self.fou!r}")
        if self.dnf not in DNF_POLICIES:
            raise FloatsError(f"dnf: must be one of {', '.join(DNF_POLICIES)}, got {self.dnf!r}")


@dataclass(frozen=True)
class Analysis:
    """The study's numbers. Every table-like part is a dict of equal-length 1-D arrays."""

    config: AnalysisConfig
    courses: tuple[str, ...]
    winds: tuple[str, ...]
    fous: tuple[float, ...]  # IT2 FOU sizes present, ascending
    chosen_fou: float | None  # the FOU of the fixed-FOU table / figure
    turn_courses: tuple[str, ...]  # the courses with turns (the ones that are counted)
    cells: dict[str, np.ndarray]
    comparisons: dict[str, np.ndarray]
    sanity: dict[str, np.ndarray]
    best: dict[str, np.ndarray]
    counts: dict[str, np.ndarray]
    notes: tuple[str, ...] = field(default=())

    @property
    def test_name(self) -> str:
        return TEST_NAMES[self.config.test]


# ------------------------------------------------------------------------------------------
# input checks and orderings


def check_runs(runs) -> dict[str, np.ndarray]:
    """Validate a columnar runs dict (as ``read_runs`` returns) and return it with numpy
    arrays of the expected kinds."""
    if not isinstance(runs, dict):
        raise FloatsError("runs: expected a dict of columns (as read_runs returns)")
    missing = [c for c in REQUIRED_COLUMNS if c not in runs]
    if missing:
        raise FloatsError(f"runs: missing column(s) {', '.join(missing)}")
    out = {name: np.asarray(col) for name, col in runs.items()}
    lengths = {name: out[name].shape for name in REQUIRED_COLUMNS}
    n = out["key"].shape[0] if out["key"].ndim == 1 else -1
    bad = [name for name, shape in lengths.items() if shape != (n,)]
    if bad:
        raise FloatsError(f"runs: column(s) {', '.join(bad)} are not 1-D of length {n}")
    for name in ("controller", "type_reduction", "course", "wind", "status", "key"):
        out[name] = out[name].astype(str)
    for name in ("fou", "rmse_deg", "finish_time_s", "distance_m", "mean_cross_track_m",
                 "rudder_effort_deg"):
        out[name] = out[name].astype(np.float64)
    out["replicate"] = out["replicate"].astype(np.int64)
    out["finished"] = out["finished"].astype(bool)
    out["n_steps"] = out["n_steps"].astype(np.int64)
    return out


def _natural_key(name: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def _distinct_str(names) -> list[str]:
    """The distinct ``str(name)`` of ``names``, in first-seen order (a str array's values
    without a numpy scalar per run)."""
    if isinstance(names, np.ndarray) and names.dtype.kind == "U":
        return list(dict.fromkeys(names.ravel().tolist()))
    return list(dict.fromkeys(str(n) for n in names))


def order_courses(names) -> tuple[str, ...]:
    """Courses in the study's order (``floats.sim.STUDY_COURSES``) then the others by name."""
    names = _distinct_str(names)
    try:
        from floats.sim import STUDY_COURSES as study
    except Exception:  # the simulator is optional for the analysis
        study = ("single-0", "single-25", "single-50", "single-100",
                 "double-25", "double-50", "double-100")
    study = list(study)
    known = [c for c in study if c in names]
    rest = sorted((c for c in names if c not in study), key=_natural_key)
    return tuple(known + rest)


def order_winds(names) -> tuple[str, ...]:
    """Wind configurations in the study's order (A..I) then the others by name."""
    names = _distinct_str(names)
    try:
        from floats.sim import WIND_CONFIGS as study
    except Exception:
        study = tuple("ABCDEFGHI")
    study = list(study)
    known = [w for w in study if w in names]
    rest = sorted((w for w in names if w not in study), key=_natural_key)
    return tuple(known + rest)


def course_has_turns(name: str, course_def=None) -> bool:
    """Whether a course's path turns anywhere (``single-0`` does not). Uses ``course_def`` (a
    mapping with ``waypoints`` and optional ``start_xy``, as in the spec's ``course_defs``),
    else the simulator's course table, else the study's naming (``*-0`` is straight)."""
    try:
        if course_def is not None:
            start = course_def.get("start_xy", (0.0, 0.0))
            pts = np.array([start, *course_def["waypoints"]], dtype=np.float64)
        else:
            from floats.sim import get_course

            course = get_course(name)
            pts = np.array([course.start_xy, *course.waypoints], dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError("not a path")
    except Exception:
        return not re.search(r"-0+$", name)
    legs = np.diff(pts, axis=0)
    bearings = np.degrees(np.arctan2(legs[:, 0], legs[:, 1]))
    turns = (np.diff(bearings) + 180.0) % 360.0 - 180.0
    return bool(np.any(np.abs(turns) > 1e-9))


def arm_label(controller: str, fou: float, type_reduction: str = "",
              show_type_reduction: bool = False) -> str:
    """Human label of an arm: ``T1``, ``IT2 FOU 10``, ``PID``."""
    c = str(controller)
    if c == "t1":
        return "T1"
    if c == "it2":
        label = f"IT2 FOU {_fmt_fou(fou)}"
        if show_type_reduction and type_reduction:
            label += f" ({type_reduction})"
        return label
    return c.upper() if c == "pid" else c


def _fmt_fou(fou: float) -> str:
    f = float(fou)
    return str(int(f)) if f == int(f) else f"{f:g}"


def check_fou_planned(spec: Mapping, fou: float) -> None:
    """Before any run is read: the error :func:`analyse` gives for a chosen ``fou`` that no
    controller of the experiment's canonical ``spec`` has (so that a report fails at once,
    with nothing but that line). Only where every controller's FOU is one number; a FOU that
    is planned but has no stored run yet is still :func:`analyse`'s to find."""
    planned, it2 = set(), set()
    for c in spec.get("controllers") or ():
        f = c.get("fou", 0.0)
        if isinstance(f, bool) or not isinstance(f, (int, float)):  # (per-input FOUs)
            return
        planned.add(float(f))
        if c.get("kind") == "it2":
            it2.add(float(f))
    if planned and float(fou) not in planned:
        raise _no_fou(fou, sorted(it2))


def _no_fou(fou: float, fous) -> FloatsError:
    """The error of a chosen ``fou`` that is not among the IT2 ``fous`` (sorted)."""
    return FloatsError(f"fou: no IT2 runs with FOU {_fmt_fou(fou)} "
                       f"(run: {', '.join(_fmt_fou(f) for f in fous) or 'none'})")


# ------------------------------------------------------------------------------------------
# the analysis


def analyse(runs, config: AnalysisConfig | None = None, *, course_defs=None,
            early: Callable[[Analysis], None] | None = None) -> Analysis:
    """Compute every number of the study from a columnar runs dict. ``course_defs`` (name ->
    mapping with ``waypoints``, as the spec's ``course_defs``) tells which courses turn.

    ``early(partial)``, if given, is called once the cells are known and before the tests run
    (scipy's import and the tests are most of the time): ``partial`` has the courses, winds,
    FOUs, turn courses, cells and the chosen FOU (from the cell medians, as the full analysis
    picks it), and empty comparisons, sanity, best and counts. The report draws the figures
    that need no test while the tests run."""
    config = config or AnalysisConfig()
    r = check_runs(runs)
    n = r["key"].shape[0]
    if n == 0:
        raise FloatsError("runs: the experiment has no runs")
    notes: list[str] = []

    usable = (r["status"] == "done") & np.isfinite(r["rmse_deg"])
    failed = ~usable
    if failed.any():
        notes.append(f"{int(failed.sum())} run(s) failed or have no RMSE; they are counted "
                     "as failed and left out of every statistic.")
    score = r["rmse_deg"].copy()
    if config.dnf == "worst":
        score = np.where(r["finished"], score, score + DNF_PENALTY_DEG)

    courses = order_courses(r["course"])
    winds = order_winds(r["wind"])
    is_it2 = r["controller"] == "it2"
    fous = tuple(sorted(set(r["fou"][is_it2].tolist())))  # (check_runs: float64 and str)
    trs = sorted(set(r["type_reduction"][is_it2].tolist()))
    show_tr = len(trs) > 1
    if len(set(r["type_reduction"][r["controller"] == "t1"].tolist())) > 1:
        notes.append("T1 runs carry more than one type_reduction; T1 ignores it, so all T1 "
                     "runs of a (course, wind) are pooled as one arm.")
    # Group indices once: (course, wind, controller, fou, type_reduction) -> indices.
    t1_tr = np.where(r["controller"] == "t1", "", r["type_reduction"])
    groups = _group(r["course"], r["wind"], r["controller"], r["fou"], t1_tr)

    cells = _cells(r, groups, usable, courses, winds, show_tr)
    course_defs = course_defs or {}
    turn_courses = tuple(c for c in courses if course_has_turns(c, course_defs.get(c)))
    if early is not None and (config.fou is None or float(config.fou) in fous):
        pre = _choose_fou(config, fous, _best_from_cells(cells, courses, winds, trs),
                          turn_courses)
        early(Analysis(config=config, courses=courses, winds=winds, fous=fous, chosen_fou=pre,
                       turn_courses=turn_courses, cells=cells, comparisons={}, sanity={},
                       best={}, counts={}))
    comparisons = _comparisons(r, groups, usable, score, courses, winds, fous, trs, config)
    sanity = _sanity(r, groups, usable, courses, winds, trs)
    best = _best(comparisons, courses, winds, trs)
    chosen = _choose_fou(config, fous, best, turn_courses)
    if config.fou is not None and float(config.fou) not in fous:
        raise _no_fou(config.fou, fous)
    counts = _counts(comparisons, turn_courses, config.alpha)
    const = comparisons["samples_constant"]
    if const.any():
        cw = sorted({(str(c), str(w)) for c, w in zip(comparisons["course"][const],
                                                      comparisons["wind"][const])})
        winds_c = sorted({w for _, w in cw}, key=winds.index)
        notes.append(
            f"In {len(cw)} (course, wind) cells (wind {', '.join(winds_c)}) every T1 run and "
            "every IT2 run had the same RMSE: a wind without noise makes each replicate the same "
            "run. Their p-values treat one outcome as many independent ones, so read them as "
            "'IT2 differs from T1 here', not as evidence from a sample (column samples_constant "
            "in the comparisons table).")
    if not (r["controller"] == "t1").any():
        notes.append("No T1 runs: there is nothing to compare the IT2 runs with.")
    other = sorted(set(r["controller"]) - {"t1", "it2"})
    if other:
        notes.append(f"Controllers {', '.join(other)} appear in the per-cell statistics only; "
                     "the tests compare T1 with IT2.")
    return Analysis(
        config=config,
        courses=courses,
        winds=winds,
        fous=fous,
        chosen_fou=chosen,
        turn_courses=turn_courses,
        cells=cells,
        comparisons=comparisons,
        sanity=sanity,
        best=best,
        counts=counts,
        notes=tuple(notes),
    )


def _group(*columns) -> dict[tuple, np.ndarray]:
    """Map each distinct tuple of column values to the sorted indices of its rows."""
    codes = []
    uniques = []
    for col in columns:
        u, inv = np.unique(np.asarray(col), return_inverse=True)
        uniques.append(u)
        codes.append(inv.ravel())
    combined = np.zeros(len(codes[0]), dtype=np.int64)
    for inv, u in zip(codes, uniques):
        combined = combined * len(u) + inv
    order = np.argsort(combined, kind="stable")
    sorted_codes = combined[order]
    starts = np.flatnonzero(np.r_[True, sorted_codes[1:] != sorted_codes[:-1]])
    bounds = np.r_[starts, sorted_codes.size]
    out = {}
    for a, b in zip(bounds[:-1], bounds[1:]):
        idx = order[a:b]
        i = idx[0]
        key = tuple(_py(codes_u[codes_i[i]]) for codes_u, codes_i in zip(uniques, codes))
        out[key] = idx
    return out


def _py(v):
    return v.item() if hasattr(v, "item") else v


def _cells(r, groups, usable, courses, winds, show_tr) -> dict[str, np.ndarray]:
    oks = [idx[usable[idx]] for idx in groups.values()]
    fins = [ok[r["finished"][ok]] for ok in oks]
    q1, med, q3, mean = _describe_many([r["rmse_deg"][ok] for ok in oks])
    medians = {name: _median_many([r[col][ix] for ix in (fins if col == "finish_time_s"
                                                         else oks)])
               for name, col in (("median_finish_time_s", "finish_time_s"),
                                 ("median_distance_m", "distance_m"),
                                 ("median_cross_track_m", "mean_cross_track_m"),
                                 ("median_rudder_effort_deg", "rudder_effort_deg"))}
    rows = []
    for g, ((course, wind, controller, fou, tr), idx) in enumerate(groups.items()):
        ok, fin = oks[g], fins[g]
        rows.append({
            "course": course,
            "wind": wind,
            "controller": controller,
            "fou": float(fou),
            "type_reduction": tr,
            "arm": arm_label(controller, fou, tr, show_tr),
            "n_runs": int(idx.size),
            "n_failed": int(idx.size - ok.size),
            "n_done": int(ok.size),
            "dnf": int(ok.size - fin.size),
            "median_rmse_deg": float(med[g]),
            "mean_rmse_deg": float(mean[g]),
            "q1_rmse_deg": float(q1[g]),
            "q3_rmse_deg": float(q3[g]),
            "iqr_rmse_deg": float(q3[g] - q1[g]),
            **{name: float(m[g]) for name, m in medians.items()},
        })
    ci = {c: i for i, c in enumerate(courses)}
    wi = {w: i for i, w in enumerate(winds)}
    ctl_order = {"t1": 0, "it2": 1}
    rows.sort(key=lambda x: (ci[x["course"]], wi[x["wind"]], ctl_order.get(x["controller"], 2),
                             x["controller"], x["fou"], x["type_reduction"]))
    return _columns(rows, CELL_COLUMNS)


CELL_COLUMNS = (
    "course", "wind", "controller", "fou", "type_reduction", "arm", "n_runs", "n_failed",
    "n_done", "dnf", "median_rmse_deg", "mean_rmse_deg", "q1_rmse_deg", "q3_rmse_deg",
    "iqr_rmse_deg", "median_finish_time_s", "median_distance_m", "median_cross_track_m",
    "median_rudder_effort_deg",
)

P_COLUMNS = tuple(
    f"p_{test}_{direction}" for test in TESTS for direction in ("better", "worse")
)
COMPARISON_COLUMNS = (
    "course", "wind", "fou", "type_reduction", "n_t1", "n_it2", "n_pairs", "dnf_t1", "dnf_it2",
    "median_rmse_t1_deg", "median_rmse_it2_deg", "diff_median_rmse_deg", "a12", "a12_magnitude",
    *P_COLUMNS,
    *(f"{p}_{adj}" for p in P_COLUMNS for adj in ("holm", "bh")),
    "significant_better", "significant_worse", "verdict", "samples_constant",
)


def _median(values) -> float:
    """``np.median`` (nan for an empty or nan-holding sample; the mean of the two middle
    values, (a + b) / 2, for an even size: the same float), without its per-call overhead
    (the report takes some 7,000 medians)."""
    s = np.sort(np.asarray(values, dtype=np.float64).ravel())
    n = s.size
    if n == 0 or np.isnan(s[-1]):
        return float("nan")
    m = n // 2
    return float(s[m]) if n % 2 else float((s[m - 1] + s[m]) / 2.0)


def _by_size(samples: list[np.ndarray]):
    """``(positions, k x n array)`` for each size n > 0 of ``samples``: the samples of one
    size stacked, so that a statistic is one numpy call per size, not one per cell (the
    report takes some 7,000 medians)."""
    sizes = np.array([s.size for s in samples], dtype=np.int64)
    for n in np.unique(sizes):
        if n > 0:
            where = np.flatnonzero(sizes == n)
            yield where, np.stack([np.asarray(samples[i], dtype=np.float64) for i in where])


def _describe_many(samples: list[np.ndarray]):
    """``stats.describe`` of each sample (q1, median, q3, mean; nan for an empty one), batched
    by size: ``np.percentile`` and the mean along rows are the same operations on the same
    numbers as on each sample alone (tests/analysis/test_cells.py checks the bits)."""
    out = np.full((4, len(samples)), np.nan)
    for where, a in _by_size(samples):
        out[:3, where] = np.percentile(a, [25.0, 50.0, 75.0], axis=1)
        out[3, where] = a.mean(axis=1)
    return out


def _median_many(samples: list[np.ndarray]) -> np.ndarray:
    """:func:`_median` of each sample, batched by size (the same floats)."""
    out = np.full(len(samples), np.nan)
    for where, a in _by_size(samples):
        s = np.sort(a, axis=1)
        n = s.shape[1]
        m = n // 2
        med = s[:, m] if n % 2 else (s[:, m - 1] + s[:, m]) / 2.0
        out[where] = np.where(np.isnan(s[:, -1]), np.nan, med)
    return out


def _columns(rows: list[dict], names) -> dict[str, np.ndarray]:
    out = {}
    for name in names:
        vals = [row[name] for row in rows]
        if vals and isinstance(vals[0], str):
            out[name] = np.array(vals, dtype=str) if vals else np.array([], dtype=str)
        elif vals and isinstance(vals[0], bool | np.bool_):
            out[name] = np.array(vals, dtype=bool)
        elif vals and isinstance(vals[0], int | np.integer):
            out[name] = np.array(vals, dtype=np.int64)
        else:
            out[name] = np.array(vals, dtype=np.float64)
    return out


def _paired(r, t1_idx, it2_idx):
    """Indices into the runs of the T1 and IT2 runs that share a replicate number (sorted by
    replicate; a replicate present twice on one side keeps its first run)."""
    rep_t = r["replicate"][t1_idx]
    rep_i = r["replicate"][it2_idx]
    if rep_t.size == rep_i.size and np.array_equal(rep_t, rep_i) and (
            rep_t.size < 2 or bool((rep_t[1:] > rep_t[:-1]).all())):
        return t1_idx, it2_idx  # the same increasing replicates: intersect1d's answer
    common, ia, ib = np.intersect1d(rep_t, rep_i, return_indices=True)
    return t1_idx[ia], it2_idx[ib]


def _comparisons(r, groups, usable, score, courses, winds, fous, trs, config):
    rows = []
    for course in courses:
        for wind in winds:
            t1 = groups.get((course, wind, "t1", 0.0, ""))
            if t1 is None:
                t1_candidates = [v for k, v in groups.items()
                                 if k[0] == course and k[1] == wind and k[2] == "t1"]
                if not t1_candidates:
                    continue
                t1 = np.sort(np.concatenate(t1_candidates))
            t1 = t1[usable[t1]]
            for tr in trs:
                for fou in fous:
                    if fou <= 0.0:
                        continue  # FOU 0 is the sanity check, not a candidate
                    it2 = groups.get((course, wind, "it2", fou, tr))
                    if it2 is None:
                        continue
                    it2 = it2[usable[it2]]
                    rows.append(_compare_one(r, score, course, wind, fou, tr, t1, it2))
    _batched(rows)
    _run_tests(rows)
    out = _columns(rows, [c for c in COMPARISON_COLUMNS
                          if not c.endswith(("_holm", "_bh"))
                          and c not in ("significant_better", "significant_worse", "verdict")])
    if not rows:
        out = {c: np.array([], dtype=np.float64) for c in COMPARISON_COLUMNS}
        for c in ("course", "wind", "type_reduction", "a12_magnitude", "verdict"):
            out[c] = np.array([], dtype=str)
        for c in ("significant_better", "significant_worse", "samples_constant"):
            out[c] = np.array([], dtype=bool)
        return out
    # Adjust within each (test, direction) family: every T1-vs-IT2 comparison of the experiment.
    for p in P_COLUMNS:
        out[f"{p}_holm"] = stats.holm(out[p])
        out[f"{p}_bh"] = stats.benjamini_hochberg(out[p])
    sel_b = out[f"p_{config.test}_better"]
    sel_w = out[f"p_{config.test}_worse"]
    out["significant_better"] = sel_b < config.alpha
    out["significant_worse"] = sel_w < config.alpha
    out["verdict"] = np.where(out["significant_better"], "better",
                              np.where(out["significant_worse"], "worse", "no change"))
    return {c: out[c] for c in COMPARISON_COLUMNS}


def _compare_one(r, score, course, wind, fou, tr, t1, it2) -> dict:
    nan = float("nan")
    row = {
        "course": course, "wind": wind, "fou": float(fou), "type_reduction": tr,
        "n_t1": int(t1.size), "n_it2": int(it2.size),
        "dnf_t1": int((~r["finished"][t1]).sum()), "dnf_it2": int((~r["finished"][it2]).sum()),
        # the medians and A12 of every comparison at once (_batched)
        "_medians": (r["rmse_deg"][t1], r["rmse_deg"][it2]),
    }
    # the tests themselves run for every comparison at once (_run_tests): far fewer scipy calls
    row["_ranksum"] = (score[it2], score[t1]) if t1.size and it2.size else None
    if not (t1.size and it2.size):
        row["a12"] = nan
    # Both samples constant (e.g. wind A has no noise: every replicate is the same run).
    row["samples_constant"] = bool(
        t1.size > 1 and it2.size > 1 and np.ptp(score[t1]) == 0 and np.ptp(score[it2]) == 0)
    pt, pi = _paired(r, t1, it2)
    row["n_pairs"] = int(pt.size)
    row["_signedrank"] = (score[pi], score[pt]) if pt.size else None
    return row


def _batched(rows: list[dict]) -> None:
    """Fill in the medians (from ``_medians``, removed), their difference and A12 (from
    ``_ranksum``'s samples) of every comparison row, one numpy call per sample size
    (:func:`_median_many`, :func:`stats.a12_many`: the floats of :func:`_median` and
    :func:`stats.a12` on each)."""
    t1 = _median_many([row["_medians"][0] for row in rows])
    it2 = _median_many([row["_medians"][1] for row in rows])
    todo = [row for row in rows if row["_ranksum"] is not None]
    a12 = stats.a12_many([row["_ranksum"][0] for row in todo],
                         [row["_ranksum"][1] for row in todo]).tolist()
    for row, a in zip(todo, a12):
        row["a12"] = a
    for row, m_t1, m_it2 in zip(rows, t1.tolist(), it2.tolist()):
        del row["_medians"]
        row["median_rmse_t1_deg"], row["median_rmse_it2_deg"] = m_t1, m_it2
        row["diff_median_rmse_deg"] = m_it2 - m_t1
        row["a12_magnitude"] = stats.a12_magnitude(row["a12"])


def _run_tests(rows: list[dict], missing: float = 1.0) -> None:
    """Fill in both tests' p-values of every comparison (or sanity) row (from its
    ``_ranksum`` / ``_signedrank`` samples, which are removed); ``missing`` where a test has
    no samples."""
    for key, test, many in (("_ranksum", "ranksum", stats.rank_sum_many),
                            ("_signedrank", "signedrank", stats.signed_rank_many)):
        todo = [row for row in rows if row[key] is not None]
        results = many([row[key][0] for row in todo], [row[key][1] for row in todo])
        for row in rows:
            row[f"p_{test}_better"] = row[f"p_{test}_worse"] = missing
        for row, res in zip(todo, results):
            row[f"p_{test}_better"], row[f"p_{test}_worse"] = res.p_better, res.p_worse
        for row in rows:
            del row[key]


SANITY_COLUMNS = (
    "course", "wind", "type_reduction", "n_t1", "n_fou0", "n_pairs", "n_identical_pairs",
    "max_abs_diff_rmse_deg", "p_ranksum_better", "p_ranksum_worse", "p_signedrank_better",
    "p_signedrank_worse", "verdict",
)


def _sanity(r, groups, usable, courses, winds, trs) -> dict[str, np.ndarray]:
    """T1 against IT2 FOU 0 in every (course, wind): identical, as the design promises?"""
    rows = []
    t1_of: dict[tuple, list] = {}  # (course, wind) -> its T1 groups, in the groups' order
    for k, v in groups.items():
        if k[2] == "t1":
            t1_of.setdefault((k[0], k[1]), []).append(v)
    for course in courses:
        for wind in winds:
            t1_all = t1_of.get((course, wind))
            if not t1_all:
                continue
            t1 = np.sort(np.concatenate(t1_all))
            for tr in trs or [""]:
                f0 = groups.get((course, wind, "it2", 0.0, tr))
                row = {"course": course, "wind": wind, "type_reduction": tr,
                       "n_t1": int(t1.size), "n_fou0": 0 if f0 is None else int(f0.size)}
                if f0 is None:
                    row.update(n_pairs=0, n_identical_pairs=0,
                               max_abs_diff_rmse_deg=float("nan"),
                               p_ranksum_better=float("nan"), p_ranksum_worse=float("nan"),
                               p_signedrank_better=float("nan"),
                               p_signedrank_worse=float("nan"), verdict="not run")
                    rows.append(row)
                    continue
                pt, pf = _paired(r, t1, f0)
                same = _same_run(r, pt, pf)
                ok_t, ok_f = t1[usable[t1]], f0[usable[f0]]
                both = usable[pt] & usable[pf]
                diffs = np.abs(r["rmse_deg"][pf][both] - r["rmse_deg"][pt][both])
                row["n_pairs"] = int(pt.size)
                row["n_identical_pairs"] = int(same.sum())
                row["max_abs_diff_rmse_deg"] = float(diffs.max()) if diffs.size else float("nan")
                # the tests of every row at once, below (as in the comparisons)
                row["_ranksum"] = ((r["rmse_deg"][ok_f], r["rmse_deg"][ok_t])
                                   if ok_t.size and ok_f.size else None)
                row["_signedrank"] = ((r["rmse_deg"][pf][both], r["rmse_deg"][pt][both])
                                      if both.any() else None)
                unpaired = (t1.size - pt.size) + (f0.size - pf.size)
                if same.all() and unpaired == 0:
                    row["verdict"] = "identical"
                else:
                    parts = [f"{int((~same).sum())} of {pt.size} pairs differ"]
                    if unpaired:
                        parts.append(f"{unpaired} run(s) unpaired")
                    row["verdict"] = "differs: " + ", ".join(parts)
                rows.append(row)
    _run_tests([row for row in rows if "_ranksum" in row], missing=float("nan"))
    return _columns(rows, SANITY_COLUMNS) if rows else _empty(SANITY_COLUMNS, ("course", "wind",
                                                                     "type_reduction", "verdict"))


def _same_run(r, a, b) -> np.ndarray:
    """Pairwise: are two runs' outcomes bit-identical (status, RMSE, finish, time, steps)?"""
    ft_a, ft_b = r["finish_time_s"][a], r["finish_time_s"][b]
    rm_a, rm_b = r["rmse_deg"][a], r["rmse_deg"][b]
    return (
        (r["status"][a] == r["status"][b])
        & ((rm_a == rm_b) | (np.isnan(rm_a) & np.isnan(rm_b)))
        & (r["finished"][a] == r["finished"][b])
        & ((ft_a == ft_b) | (np.isnan(ft_a) & np.isnan(ft_b)))
        & (r["n_steps"][a] == r["n_steps"][b])
    )


def _empty(names, str_names) -> dict[str, np.ndarray]:
    return {c: np.array([], dtype=str if c in str_names else np.float64) for c in names}


BEST_COLUMNS = (
    "course", "wind", "type_reduction", "best_fou", "median_rmse_best_deg", "median_rmse_t1_deg",
    "diff_median_rmse_deg", "dnf_best", "dnf_t1", "a12", *P_COLUMNS,
    *(f"{p}_{adj}" for p in P_COLUMNS for adj in ("holm", "bh")), "verdict",
)


def _best(comparisons, courses, winds, trs) -> dict[str, np.ndarray]:
    """Per (course, wind): the IT2 FOU (> 0) with the lowest median RMSE (ties: fewer DNFs,
    then the smaller FOU) and its comparison with T1."""
    c = comparisons
    rows = []
    n = c["course"].shape[0]
    for course in courses:
        for wind in winds:
            for tr in trs:
                idx = np.flatnonzero((c["course"] == course) & (c["wind"] == wind)
                                     & (c["type_reduction"] == tr)) if n else np.array([], int)
                idx = idx[np.isfinite(c["median_rmse_it2_deg"][idx])]
                if idx.size == 0:
                    continue
                key = np.lexsort((c["fou"][idx], c["dnf_it2"][idx], c["median_rmse_it2_deg"][idx]))
                i = idx[key[0]]
                row = {
                    "course": course, "wind": wind, "type_reduction": tr,
                    "best_fou": float(c["fou"][i]),
                    "median_rmse_best_deg": float(c["median_rmse_it2_deg"][i]),
                    "median_rmse_t1_deg": float(c["median_rmse_t1_deg"][i]),
                    "diff_median_rmse_deg": float(c["diff_median_rmse_deg"][i]),
                    "dnf_best": int(c["dnf_it2"][i]), "dnf_t1": int(c["dnf_t1"][i]),
                    "a12": float(c["a12"][i]), "verdict": str(c["verdict"][i]),
                }
                for p in P_COLUMNS:
                    row[p] = float(c[p][i])
                    for adj in ("holm", "bh"):
                        row[f"{p}_{adj}"] = float(c[f"{p}_{adj}"][i])
                rows.append(row)
    if not rows:
        return _empty(BEST_COLUMNS, ("course", "wind", "type_reduction", "verdict"))
    return _columns(rows, BEST_COLUMNS)


def _best_from_cells(cells, courses, winds, trs) -> dict[str, np.ndarray]:
    """The ``course`` and ``best_fou`` columns of :func:`_best`, from the cells alone (the same
    medians and DNF counts the comparisons hold, the same ties), before any test has run."""
    c = cells
    t1 = {(str(a), str(b)) for a, b, k in zip(c["course"], c["wind"], c["controller"])
          if k == "t1"}
    rows_c, rows_f = [], []
    it2 = (c["controller"] == "it2") & (c["fou"] > 0.0) & np.isfinite(c["median_rmse_deg"])
    for course in courses:
        for wind in winds:
            if (course, wind) not in t1:
                continue
            for tr in trs:
                idx = np.flatnonzero(it2 & (c["course"] == course) & (c["wind"] == wind)
                                     & (c["type_reduction"] == tr))
                if idx.size == 0:
                    continue
                key = np.lexsort((c["fou"][idx], c["dnf"][idx], c["median_rmse_deg"][idx]))
                rows_c.append(course)
                rows_f.append(float(c["fou"][idx[key[0]]]))
    return {"course": np.array(rows_c, dtype=str), "best_fou": np.array(rows_f, dtype=float)}


def _choose_fou(config, fous, best, turn_courses) -> float | None:
    if config.fou is not None:
        return float(config.fou)
    positive = [f for f in fous if f > 0]
    if not positive:
        return fous[0] if fous else None
    if best["course"].size == 0:
        return positive[0]
    mask = np.isin(best["course"], list(turn_courses)) if turn_courses else np.ones(
        best["course"].size, bool)
    if not mask.any():
        mask = np.ones(best["course"].size, bool)
    chosen = best["best_fou"][mask]
    counts = [(int((chosen == f).sum()), -f) for f in positive]
    return -max(counts)[1]


COUNT_COLUMNS = (
    "test", "course", "n_comparisons", "better", "worse", "better_holm", "worse_holm",
    "better_bh", "worse_bh",
)


def _counts(comparisons, turn_courses, alpha) -> dict[str, np.ndarray]:
    """Significant T1-vs-IT2 comparisons (wind x FOU) per course with turns and over all of
    them, for both tests, on raw and adjusted p-values."""
    c = comparisons
    rows = []
    for test in TESTS:
        groups = [(course, c["course"] == course) for course in turn_courses]
        groups.append(("all courses with turns", np.isin(c["course"], list(turn_courses))))
        for name, mask in groups:
            row = {"test": test, "course": name, "n_comparisons": int(mask.sum())}
            for suffix, col in (("", ""), ("_holm", "_holm"), ("_bh", "_bh")):
                row[f"better{suffix}"] = int((c[f"p_{test}_better{col}"][mask] < alpha).sum())
                row[f"worse{suffix}"] = int((c[f"p_{test}_worse{col}"][mask] < alpha).sum())
            rows.append(row)
    return _columns(rows, COUNT_COLUMNS)
