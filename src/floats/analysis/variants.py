"""Design sensitivity: the study's verdict per T1 design variant, side by side.

A *variant* is what a T1 arm and its IT2 arms share, so that they can be compared:
``(design, gain, de, readings)`` (the columns of :func:`floats.experiment.store.read_runs`). An
experiment with one variant (the study as it was) gets the classic report. With several, the
report has an overview page (``report/index.html``) with

- the verdict per variant: counts of significantly better / worse cells, the best FOU per
  course, the FOU at which IT2's advantage peaks, the T1's gain near e = 0 and its rudder effort;
- one paragraph that says why the verdicts differ (gain near zero, weaving, the de kick);
- heatmaps per course of (median RMSE IT2 − T1) over T1 gain × FOU, significant cells marked,
  for every (design, de, readings) swept over more than one gain;
- a trajectory figure, T1 vs IT2 FOU 20 of the ``weaving`` design on ``single-25``;
- the wind configurations as a table;

and one full classic report per variant under ``report/variants/<slug>/`` (for a gain sweep,
only the variants at gain 1 get a full page; the others are in the heatmaps and the table).
"""

from __future__ import annotations

import functools
import html
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from floats.analysis.cells import TEST_NAMES, Analysis, AnalysisConfig, analyse
from floats.analysis.page import wind_table
from floats.analysis.tables import Column, Table, fmt_diff, fmt_fou, fmt_int, fmt_str

__all__ = ["Variant", "variants_of", "runs_of_variant", "wind_table",
           "heatmap_figure", "weaving_trajectory_figure", "variant_table", "why_paragraph",
           "variant_headline", "variant_paragraph", "t1_gain_near_zero",
           "write_variant_report"]

VARIANT_KEYS = ("design", "gain", "de", "readings")
_DEFAULTS = {"design": "tuned", "gain": 1.0, "de": "error", "readings": "exact",
             "fou_spec": ""}


@dataclass(frozen=True)
class Variant:
    """(design, gain, de, readings) of a family of T1 and IT2 arms."""

    design: str
    gain: float
    de: str
    readings: str

    @property
    def design_name(self) -> str:
        if "/" not in self.design:
            return self.design
        from floats.labels import design_label  # a file's stem; a member string kept whole

        return design_label(self.design)

    @property
    def label(self) -> str:
        """``weaving`` or ``weaving, gain 2, de = heading, tracksail readings``."""
        parts = [f"design {self.design_name}"]
        if self.gain != 1.0:
            parts.append(f"gain {self.gain:g}")
        if self.de != "error":
            parts.append(f"de = {self.de}")
        parts.append(f"{self.readings} readings")
        return ", ".join(parts)

    @property
    def slug(self) -> str:
        text = f"{self.design_name}-g{self.gain:g}-de-{self.de}-{self.readings}"
        return re.sub(r"[^A-Za-z0-9.]+", "-", text).strip("-")


def _with_defaults(runs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = dict(runs)
    n = len(out["key"])
    for k, v in _DEFAULTS.items():
        if k not in out:
            out[k] = np.full(n, v, dtype=np.float64 if k == "gain" else object).astype(
                np.float64 if k == "gain" else str)
    return out


def variants_of(runs: Mapping[str, np.ndarray]) -> list[Variant]:
    """The variants of the fuzzy (T1 / IT2) runs, in the order they first appear."""
    r = _with_defaults(runs)
    fuzzy = np.isin(r["controller"], ("t1", "it2"))
    idx = np.flatnonzero(fuzzy)
    raw = dict.fromkeys(zip(*(r[k][idx].tolist() for k in ("design", "gain", "de",
                                                             "readings"))))  # in run order
    seen: dict[Variant, None] = {}
    for design, gain, de, readings in raw:  # a few distinct tuples
        seen.setdefault(Variant(str(design) or "tuned", float(gain), str(de), str(readings)),
                        None)
    return list(seen)


def runs_of_variant(runs: Mapping[str, np.ndarray], v: Variant) -> dict[str, np.ndarray]:
    """The runs of one variant (its T1 and IT2 arms, and PID runs that read and differentiate
    the same way). A per-input FOU (``fou_spec`` like ``de=10,e=20``) enters as its own
    type-reduction family, ``exact (FOU de=0.5·s, e=1·s)``, with the largest size as its FOU s."""
    r = _with_defaults(runs)
    design = np.where(r["design"] == "", "tuned", r["design"])
    mine = ((np.isin(r["controller"], ("t1", "it2")) & (design == v.design)
             & (r["gain"] == v.gain))
            | ~np.isin(r["controller"], ("t1", "it2"))) & (r["de"] == v.de) \
        & (r["readings"] == v.readings)
    out = {k: np.asarray(col)[mine] for k, col in r.items()}
    spec = out["fou_spec"]
    per_input = np.char.find(spec.astype(str), "=") >= 0 if spec.size else np.zeros(0, bool)
    if per_input.any():
        tr = out["type_reduction"].astype(object)
        for i in np.flatnonzero(per_input):
            pairs = [p.split("=", 1) for p in str(spec[i]).split(",")]
            sizes = {k: float(x) for k, x in pairs}
            m = max(sizes.values())
            if m > 0:
                shape = ", ".join(f"{k}={s / m:g}·s" for k, s in sizes.items())
                tr[i] = f"{tr[i]} (FOU {shape})"
        out["type_reduction"] = tr.astype(str)
    return out


# ------------------------------------------------------------------------------------------
# numbers per variant


@lru_cache(maxsize=256)
def t1_gain_near_zero(v: Variant) -> float:
    """Degrees of rudder change per degree of heading error per control step at e = de = 0 (the
    slope of the T1 surface, central difference over ±1°), gain included; NaN if the design
    cannot be loaded (``floats.control.designs.slope_at_zero``: the shipped designs' slopes
    are known, so that the report needs no compiled code)."""
    try:
        from floats.control.designs import slope_at_zero

        return slope_at_zero(v.design, v.gain)
    except Exception:  # noqa: BLE001 - informative only
        return float("nan")


def _counts_row(a: Analysis) -> dict:
    k = a.counts
    m = (k["test"] == a.config.test) & (k["course"] == "all courses with turns")
    i = int(np.flatnonzero(m)[0]) if m.any() else None
    keys = ("n_comparisons", "better", "worse", "better_holm", "worse_holm", "better_bh",
            "worse_bh")
    return {key: (int(k[key][i]) if i is not None else 0) for key in keys}


def _peak(a: Analysis) -> tuple[float | None, float]:
    """The FOU with the lowest mean (median RMSE IT2 − T1) over the courses with turns."""
    c = a.comparisons
    if c["course"].size == 0:
        return None, float("nan")
    m = np.isin(c["course"], list(a.turn_courses)) & np.isfinite(c["diff_median_rmse_deg"])
    best, best_v = None, math.inf
    for f in sorted(set(c["fou"][m].tolist())):
        val = float(np.mean(c["diff_median_rmse_deg"][m & (c["fou"] == f)]))
        if val < best_v:
            best, best_v = f, val
    return best, (best_v if best is not None else float("nan"))


def _best_per_course(a: Analysis) -> list[tuple[str, float, int, int, int]]:
    """(course, the FOU best in most winds, winds where it is best, winds where the best IT2
    arm is significantly better than T1, winds) for each course with turns."""
    b = a.best
    out = []
    for course in a.turn_courses:
        m = b["course"] == course
        if not m.any():
            continue
        fous = b["best_fou"][m]
        vals, cnt = np.unique(fous, return_counts=True)
        f = float(vals[np.argmax(cnt)])
        better = int((b["verdict"][m] == "better").sum())
        out.append((course, f, int(cnt.max()), better, int(m.sum())))
    return out


def _t1_effort(a: Analysis) -> float:
    c = a.cells
    m = (c["controller"] == "t1") & np.isin(c["course"], list(a.turn_courses))
    return float(np.median(c["median_rudder_effort_deg"][m])) if m.any() else float("nan")


def variant_paragraph(v: Variant, a: Analysis) -> str:
    """The verdict of one variant in one paragraph."""
    k = _counts_row(a)
    peak, peak_v = _peak(a)
    parts = [f"{v.label.capitalize()}: IT2 was significantly better than T1 in {k['better']} "
             f"and significantly worse in {k['worse']} of {k['n_comparisons']} cells (wind × "
             f"FOU on the courses with turns; {TEST_NAMES[a.config.test]}, p < "
             f"{a.config.alpha:g}; after Holm {k['better_holm']} / {k['worse_holm']})."]
    best = _best_per_course(a)
    if best:
        parts.append("Best FOU per course: " + "; ".join(
            f"{c} FOU {fmt_fou(f)} (the best in {n} of {w} winds; the best IT2 significantly "
            f"better than T1 in {b} of {w})" for c, f, n, b, w in best) + ".")
    if peak is not None:
        what = ("IT2's advantage peaks at" if peak_v < 0 else "IT2's loss is smallest at")
        parts.append(f"{what} FOU {fmt_fou(peak)} (mean difference of the median RMSE, "
                     f"IT2 − T1, {peak_v:+.2f}° over the courses with turns).")
    g = t1_gain_near_zero(v)
    e = _t1_effort(a)
    if math.isfinite(g):
        parts.append(f"T1 gain near e = 0: {g:.2f}° of rudder change per degree of heading "
                     f"error per control step; median T1 rudder effort {e:.2f}° per step.")
    return " ".join(parts)


def variant_headline(v: Variant, a: Analysis) -> str:
    """The verdict of one variant in one line: ``design weaving, tracksail readings: IT2
    better in 270 of 270 cells, worse in 0; best FOU 20``. The best FOU is the one where
    IT2's mean advantage over the courses with turns peaks (where its loss is smallest when
    it never gains)."""
    k = _counts_row(a)
    peak, peak_v = _peak(a)
    text = (f"{v.label}: IT2 better in {k['better']} of {k['n_comparisons']} cells, worse in "
            f"{k['worse']}")
    if peak is not None:
        text += (f"; best FOU {fmt_fou(peak)}" if peak_v < 0 else
                 f"; never better on average (least worse at FOU {fmt_fou(peak)})")
    return text


def why_paragraph(items: list[tuple[Variant, Analysis]]) -> str:
    """Why the verdicts differ, written from the numbers: gain near zero, weaving, kick."""
    rows = []
    for v, a in items:
        k = _counts_row(a)
        rows.append((t1_gain_near_zero(v), _t1_effort(a), k["better"] - k["worse"], v, k))
    rows = [r for r in rows if math.isfinite(r[0])]
    if len(rows) < 2:
        return ""
    rows.sort(key=lambda r: r[0])
    lo, hi = rows[0], rows[-1]
    if lo[0] == hi[0]:
        return ("The variants share the T1's gain near e = 0, so their differences come from "
                "how the controller reads its sensors (readings) or how de is defined.")
    text = (f"The T1 designs differ above all in their gain near e = 0: "
            f"{lo[0]:.2f}°/° per step ({lo[3].label}) against {hi[0]:.2f}°/° "
            f"({hi[3].label}); their T1s work the rudder {lo[1]:.2f}° and {hi[1]:.2f}° per step. ")
    if hi[2] > lo[2]:
        text += ("A high-gain T1 overshoots at the 1 Hz control rate: at every waypoint the "
                 "bearing jump enters de as a kick (with de = error), the rudder swings towards "
                 "its stops and the boat weaves; whole-degree readings add steps of their own. "
                 "An IT2 footprint lowers the controller's gain near zero (as the lower "
                 "membership functions shrink, the centroid interval widens towards the middle "
                 "of the output), which damps the weaving, so IT2 wins there "
                 f"({hi[4]['better']} better / {hi[4]['worse']} worse). On a well-damped T1 the "
                 "same loss of gain only slows the response to a turn, so IT2 does not help "
                 f"({lo[4]['better']} better / {lo[4]['worse']} worse).")
    else:
        text += (f"Here the verdict does not follow the gain: the lower-gain variant fares "
                 f"better with IT2 ({lo[4]['better']} better / {lo[4]['worse']} worse) than the "
                 f"higher-gain one ({hi[4]['better']} / {hi[4]['worse']}).")
    return text


def variant_table(items: list[tuple[Variant, Analysis]]) -> Table:
    """The verdict per variant, one row each."""
    rows = {k: [] for k in ("variant", "gain_near_zero", "t1_effort", "n_comparisons", "better",
                            "worse", "better_holm", "worse_holm", "better_bh", "worse_bh",
                            "peak_fou", "peak_diff")}
    for v, a in items:
        k = _counts_row(a)
        peak, peak_v = _peak(a)
        rows["variant"].append(v.label)
        rows["gain_near_zero"].append(t1_gain_near_zero(v))
        rows["t1_effort"].append(_t1_effort(a))
        for key in ("n_comparisons", "better", "worse", "better_holm", "worse_holm",
                    "better_bh", "worse_bh"):
            rows[key].append(k[key])
        rows["peak_fou"].append(float("nan") if peak is None else peak)
        rows["peak_diff"].append(peak_v)
    data = {}
    for key, vals in rows.items():
        data[key] = np.array(vals, dtype=str if key == "variant" else
                             (np.int64 if isinstance(vals[0] if vals else 0.0, int)
                              else np.float64))
    cols = (
        Column("variant", "Variant", fmt_str),
        Column("gain_near_zero", "T1 gain near 0 (°/° per step)", lambda x: f"{x:.2f}"),
        Column("t1_effort", "T1 rudder effort (°/step)", lambda x: f"{x:.2f}"),
        Column("n_comparisons", "Cells (wind × FOU)", fmt_int),
        Column("better", "IT2 better", fmt_int), Column("worse", "IT2 worse", fmt_int),
        Column("better_holm", "better (Holm)", fmt_int),
        Column("worse_holm", "worse (Holm)", fmt_int),
        Column("better_bh", "better (BH)", fmt_int), Column("worse_bh", "worse (BH)", fmt_int),
        Column("peak_fou", "Peak FOU", fmt_fou),
        Column("peak_diff", "Mean Δ median RMSE at peak (°)", fmt_diff),
    )
    a0 = items[0][1]
    note = (f"Cells = wind × FOU (> 0) on the courses with turns; significant = one-sided "
            f"p < {a0.config.alpha:g} ({TEST_NAMES[a0.config.test]}). Peak FOU = the FOU with "
            "the lowest mean difference of the median RMSE (IT2 − T1) over those courses.")
    return Table("verdict_per_variant", "The verdict per T1 design variant", cols, data, note)


# ------------------------------------------------------------------------------------------
# figures


def heatmap_figure(group: list[tuple[Variant, Analysis]], course: str, out_dir, name: str):
    """(median RMSE IT2 − T1) over T1 gain (rows) × FOU (columns), one panel per wind config;
    a diverging colour map centred at 0 (blue = IT2 better); circle = significantly better,
    cross = significantly worse."""
    from matplotlib.colors import TwoSlopeNorm

    from floats.analysis.figures import TITLE_Y, _new_figure, _save

    group = sorted(group, key=lambda x: x[0].gain)
    gains = [v.gain for v, _ in group]
    winds = list(dict.fromkeys(w for _, a in group for w in a.winds))
    fous = sorted({float(f) for _, a in group for f in a.comparisons["fou"]
                   if a.comparisons["course"].size})
    if not fous or not winds:
        return None
    vals = np.full((len(winds), len(gains), len(fous)), np.nan)
    sig = np.zeros_like(vals, dtype=np.int8)
    for gi, (_, a) in enumerate(group):
        c = a.comparisons
        for j in np.flatnonzero(c["course"] == course):
            wi = winds.index(str(c["wind"][j]))
            fi = fous.index(float(c["fou"][j]))
            vals[wi, gi, fi] = c["diff_median_rmse_deg"][j]
            sig[wi, gi, fi] = 1 if c["significant_better"][j] else (
                -1 if c["significant_worse"][j] else 0)
    if not np.isfinite(vals).any():
        return None
    # a robust colour range: one extreme cell (a near-DNF arm) must not wash out the others
    mags = np.abs(vals[np.isfinite(vals)])
    lim = float(np.percentile(mags, 95)) if mags.size else 1.0
    lim = lim if lim > 0 else (float(mags.max()) if mags.size and mags.max() > 0 else 1.0)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-lim, vmax=lim)
    fig = _new_figure(2.2 + 3.0 * len(winds), 1.0 + 0.45 * len(gains))
    axes = fig.subplots(1, len(winds), squeeze=False, sharey=True)[0]
    im = None
    for wi, (ax, wind) in enumerate(zip(axes, winds)):
        im = ax.imshow(vals[wi], cmap="RdBu_r", norm=norm, aspect="auto", origin="lower")
        for gi in range(len(gains)):
            for fi in range(len(fous)):
                v = vals[wi, gi, fi]
                if np.isfinite(v):
                    ax.text(fi + 0.3, gi - 0.28, f"{v:+.1f}", ha="right", va="bottom",
                            fontsize=6, color="k" if abs(v) < 0.6 * lim else "w")
                if sig[wi, gi, fi] == 1:
                    ax.plot(fi - 0.2, gi + 0.1, "o", mfc="none", mec="k", ms=6, mew=1.1)
                elif sig[wi, gi, fi] == -1:
                    ax.plot(fi - 0.2, gi + 0.1, "x", color="k", ms=5, mew=1.1)
        ax.set_xticks(range(len(fous)), [fmt_fou(f) for f in fous])
        ax.set_yticks(range(len(gains)), [f"{g:g}" for g in gains])
        ax.set_xlabel("FOU size")
        ax.set_title(f"wind {wind}", fontsize=10, y=TITLE_Y)
    axes[0].set_ylabel("T1 gain")
    fig.colorbar(im, ax=list(axes), label="IT2 − T1 (°)", shrink=0.9, extend="both")
    v0 = group[0][0]
    title = f"Design sensitivity on {course}: {v0.design_name}, de = {v0.de}, {v0.readings}"
    fig.suptitle(title, fontsize=10)
    caption = ("Median RMSE of IT2 minus T1 (degrees) for each T1 gain (rows) and FOU size "
               "(columns), one panel per wind configuration, the value in each cell; blue = IT2 "
               "lower (better), red = IT2 higher (the colour range is the 95th percentile of "
               "|difference|: larger values saturate); circle = IT2 significantly better, cross "
               "= significantly worse "
               f"({TEST_NAMES[group[0][1].config.test]}, p < {group[0][1].config.alpha:g}).")
    return _save(fig, out_dir, name, title, caption)


def _heatmap_view(group: list[tuple[Variant, Analysis]]) -> list[tuple[Variant, Analysis]]:
    """What :func:`heatmap_figure` reads of each analysis (winds, config, comparisons): a
    smaller pickle for the figure process."""
    import dataclasses

    return [(v, dataclasses.replace(a, cells={}, sanity={}, best={}, counts={}, notes=()))
            for v, a in group]


def weaving_trajectory_figure(runs, trace_reader, out_dir, *, course="single-25",
                              fou=20.0, design="weaving"):
    """T1 vs IT2 FOU ``fou`` of a design on one course: replicate 0 of each wind with kept
    traces (track over the waypoints, and heading error against time)."""
    task = weaving_trajectory_task(runs, trace_reader, out_dir, course=course, fou=fou,
                                   design=design)
    return task.run() if task is not None else None


def weaving_trajectory_task(runs, trace_reader, out_dir, *, course="single-25", fou=20.0,
                            design="weaving"):
    """:func:`weaving_trajectory_figure` as a :class:`floats.analysis.figures.FigureTask`
    (the traces read here, the drawing in a figure process), or None without such runs."""
    from floats.analysis.figures import FigureTask

    r = _with_defaults(runs)
    base = ((r["course"] == course) & (r["replicate"] == 0) & (r["design"] == design)
            & (r["gain"] == 1.0) & (r["de"] == "error") & (r["status"] == "done"))
    readings = [x for x in ("tracksail", "exact") if (base & (r["readings"] == x)).any()]
    if not readings or trace_reader is None:
        return None
    base &= r["readings"] == readings[0]
    winds = list(dict.fromkeys(r["wind"][base].tolist()))
    arms = (("T1", base & (r["controller"] == "t1")),
            (f"IT2 FOU {fmt_fou(fou)}", base & (r["controller"] == "it2") & (r["fou"] == fou)
             & (r["fou_spec"] == fmt_fou(fou))))
    traces = {}
    for label, m in arms:
        for i in np.flatnonzero(m):
            t = trace_reader(str(r["key"][i]))
            if t is not None:
                traces[(label, str(r["wind"][i]))] = (
                    {k: np.asarray(t[k]) for k in ("x_m", "y_m", "time_s", "e_deg")},
                    float(r["rmse_deg"][i]))
    if not traces:
        return None
    try:
        from floats.sim import get_course

        wps = np.array(get_course(course).waypoints)
    except Exception:  # noqa: BLE001
        wps = None
    name = f"trajectory_{design}_{re.sub(r'[^A-Za-z0-9]+', '-', course)}"
    return FigureTask(name, _weaving_draw, (tuple(label for label, _ in arms), winds, traces,
                                            readings[0], course, fou, design, out_dir, wps))


def _weaving_draw(arm_labels, winds, traces, reading, course, fou, design, out_dir, wps):
    from floats.analysis.figures import TITLE_Y, _new_figure, _save, _wind_colours

    arms = [(label, None) for label in arm_labels]
    readings = [reading]
    colours = _wind_colours(winds)
    # fixed margins (constrained layout drew this figure twice as slowly)
    fig = _new_figure(11.0, 6.2, left=0.75, right=0.2, bottom=0.55, top=0.3, wspace=0.16,
                      hspace=0.22)
    # both tracks on one scale, both e(t) panels on one scale: the two arms read side by side
    axes = fig.subplots(2, 2, gridspec_kw={"height_ratios": [1.4, 1.0]}, sharey="row")
    axes[0, 0].sharex(axes[0, 1])
    for col, (label, _) in enumerate(arms):
        ax, ax_e = axes[0, col], axes[1, col]
        for w in winds:
            if (label, w) not in traces:
                continue
            t, rmse = traces[(label, w)]
            ax.plot(t["x_m"], t["y_m"], color=colours[w], lw=1.1, label=f"{w} ({rmse:.2f}°)")
            ax_e.plot(t["time_s"], t["e_deg"], color=colours[w], lw=0.9)
        if wps is not None:  # round markers: the x axis is stretched, so no circle to scale
            ax.plot([0, *wps[:, 0]], [0, *wps[:, 1]], "k:", lw=0.7)
            ax.plot(wps[:, 0], wps[:, 1], "o", mfc="none", mec="k", ms=9, mew=1.2)
            ax.plot([0], [0], "k^", ms=6)
        ax.set_title(f"{label}, design {design}, {readings[0]} readings", fontsize=10,
                     y=TITLE_Y)
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        if ax.get_legend_handles_labels()[0]:  # where the tracks are not (not on the weaving)
            ax.legend(fontsize=7, title="wind (RMSE)", title_fontsize=7, loc="best",
                      framealpha=0.9)
        ax_e.set_xlabel("time (s)")
        ax_e.set_ylabel("heading error e (°)")
        ax_e.axhline(0, color="k", lw=0.5)
    title = f"Weaving T1 vs IT2 FOU {fmt_fou(fou)} on {course}"
    caption = (f"Replicate 0 of every wind configuration (the same wind series for both): track "
               f"from the start (triangle) over the waypoints (circles; the x axis is "
               f"stretched) and heading error against time, T1 (left) and IT2 FOU "
               f"{fmt_fou(fou)} (right), design {design}; each row shares its scales. The T1 "
               "overshoots after the waypoint switch and weaves; the footprint damps it.")
    return _save(fig, out_dir, f"trajectory_{design}_{re.sub(r'[^A-Za-z0-9]+', '-', course)}",
                 title, caption)


def variant_runs_pairs(runs, config: AnalysisConfig, course_defs) -> list[tuple[Variant,
                                                                                 Analysis]]:
    """Every variant with its analysis."""
    return [(v, analyse(runs_of_variant(runs, v), config, course_defs=course_defs))
            for v in variants_of(runs)]


# ------------------------------------------------------------------------------------------
# the overview page


def _system_of(v: Variant):
    try:
        from floats.control.designs import design_system  # (no simulator, no kernels)

        return design_system(v.design, v.gain)
    except Exception:  # noqa: BLE001 - the membership figure is then skipped
        return None


def _finish_as_drawn(pages: list) -> list:
    """``[finish() for futures, finish in pages]``, each page written as soon as its own
    figures (``futures``) are drawn rather than in page order, returning what each wrote: a
    worker with nothing of its own left takes the last waiting figure of the other, so the
    first page's figures may be among the last drawn, and the pages written after the last
    figure were most of the report's tail."""
    from concurrent.futures import FIRST_COMPLETED, wait

    done: dict[int, object] = {}
    while len(done) < len(pages):
        waiting = []
        for i, (futures, finish) in enumerate(pages):
            if i not in done:
                undone = [f for f in futures if not f.done()]
                if undone:
                    waiting += undone
                else:
                    done[i] = finish()
        if waiting and len(done) < len(pages):
            wait(waiting, return_when=FIRST_COMPLETED)
    return [done[i] for i in range(len(pages))]


def write_variant_report(runs, spec: Mapping, out_dir, *, config: AnalysisConfig,
                         trace_reader=None, extra_notes: tuple[str, ...] = (),
                         figures: bool = True, pool=None, progress: bool | None = False,
                         workers: int | None = None, svg: bool = False):
    """The report of an experiment with several variants: ``out_dir/index.html`` (overview) and
    one classic report per variant (gain 1 only when gains are swept) under
    ``out_dir/variants/<slug>/``. Returns the overview's :class:`floats.analysis.page.Report`
    (its ``analysis`` is the first variant's).

    Every figure, of every page, is drawn in one :class:`floats.analysis.figures.FigurePool`
    (``pool``, closed on return, or one of ``workers`` processes): each variant's figures are
    submitted as soon as its numbers are known, so they are drawn while the next variant is
    analysed, and the overview's heatmaps and trajectory figure join the same queue. The
    pool's ``svg`` (or ``svg``, without ``pool``) decides whether SVGs are written too."""
    from floats.analysis.figures import FigureTask
    from floats.analysis.page import CSS, Report
    from floats.analysis.page import membership_task as _membership_task
    from floats.analysis.report import figure_block, progress_bar, start_report, table_block
    from floats.analysis.tables import write_tables

    if pool is None and figures:
        from floats.analysis.cache import CachedFigurePool

        pool = CachedFigurePool(out_dir, workers, svg=svg).start()
    try:
        return _write_variant_report(runs, spec, out_dir, config, trace_reader, extra_notes,
                                     pool if figures else None, progress, FigureTask, CSS,
                                     Report, figure_block, _membership_task, progress_bar,
                                     table_block, start_report, write_tables)
    finally:
        if pool is not None:
            pool.close(cancel=True)


def _write_variant_report(runs, spec, out_dir, config, trace_reader, extra_notes, pool,
                          progress, FigureTask, CSS, Report, figure_block, _membership_task,
                          progress_bar, table_block, start_report, write_tables):
    out = Path(out_dir)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    course_defs = dict(spec.get("course_defs") or {})
    found = variants_of(runs)
    swept = len({v.gain for v in found}) > 1
    full = {v for v in found if v.gain == 1.0} if swept else set(found)
    early = {}
    if pool is not None:  # the membership figures need no statistics: drawn first
        for v in found:
            if v in full:
                fig_dir = out / "variants" / v.slug / "figures"
                fig_dir.mkdir(parents=True, exist_ok=True)
                early[v] = {"membership_functions": pool.submit(
                    _membership_task(_system_of(v), fig_dir))}
    traj = weaving_trajectory_task(runs, trace_reader, out / "figures") if pool else None
    traj_future = pool.submit(traj) if traj is not None else None  # needs no statistics either
    items, jobs = [], []
    for v in found:
        rv = runs_of_variant(runs, v)
        if v in full:
            job = start_report(rv, spec, out / "variants" / v.slug, config=config,
                               trace_reader=trace_reader, rudder_system=_system_of(v),
                               extra_notes=extra_notes, pool=pool, early=early.get(v))
            job.variant_label, job.overview_href = v.label, "../../index.html"
            jobs.append((v, job))
            items.append((v, job.analysis))
        else:
            from floats.analysis import cache

            items.append((v, cache.analyse(rv, config, course_defs=course_defs)))

    a0 = items[0][1]
    tables = [variant_table(items), wind_table(spec, a0.winds)]
    write_tables(tables, out / "tables")
    tasks = []
    notes = list(extra_notes)
    if pool is not None:
        groups: dict[tuple, list] = {}
        for v, a in items:
            groups.setdefault((v.design, v.de, v.readings), []).append((v, a))
        for (_design, de, readings), group in groups.items():
            if len(group) < 2:
                continue
            for course in a0.turn_courses:
                name = "heatmap_" + re.sub(r"[^A-Za-z0-9.]+", "-",
                                           f"{group[0][0].design_name}-{de}-{readings}-"
                                           f"{course}")
                tasks.append(FigureTask(name, heatmap_figure,
                                        (_heatmap_view(group), course, out / "figures", name)))
    futures = {t.name: pool.submit(t) for t in tasks}
    if traj is not None:
        tasks.append(traj)
        futures[traj.name] = traj_future
    bar = progress_bar(sum(j.n_steps for _, j in jobs) + len(tasks) + 1, progress)

    def write_overview() -> tuple[list, str]:  # (once its own figures are drawn)
        figs = []
        for t in tasks:
            f = futures[t.name].result()
            bar.update(1)
            if f is not None:
                figs.append(f)
        bar.update(1)
        paragraphs = [variant_paragraph(v, a) for v, a in items]
        why = why_paragraph(items)
        summary = "\n\n".join(paragraphs + ([why] if why else []))

        def section(i, title, body):
            return f'<section id="{i}"><h2>{html.escape(title)}</h2>{body}</section>'

        body = ['<div class="summary">' + "".join(
            f'<p class="headline">{html.escape(variant_headline(v, a))}</p>'
            f"<p>{html.escape(p)}</p>" for (v, a), p in zip(items, paragraphs)) + "</div>"]
        if why:
            body.append(f"<h3>Why the verdicts differ</h3><p>{html.escape(why)}</p>")
        if notes:
            body.append("<ul>" + "".join(f'<li class="note">{html.escape(n)}</li>' for n in notes)
                        + "</ul>")
        sections = [section("summary", "The verdict per design", "".join(body)),
                    section("verdicts", "Counts per variant", table_block(tables[0], out))]
        from floats.analysis.fitpage import target_closeness_block

        closeness = target_closeness_block(items)  # where the grid holds the study's table
        if closeness:
            sections.append(section("targets", "Against the study's published table", closeness))
        links = "".join(
            f'<li><a href="variants/{html.escape(v.slug)}/index.html">{html.escape(v.label)}</a>'
            f" — sanity check: {_sanity_word(job.analysis)}</li>" for v, job in jobs)
        sections.append(section("variants", "Full report per variant", f"<ul>{links}</ul>"))
        # the wind letters are explained just before the first figure that uses them
        sections.append(section("winds", "Wind configurations (the letters of the figures)",
                                table_block(tables[1], out)))
        heat = [f for f in figs if f.name.startswith("heatmap_")]
        if heat:
            sections.append(section("sensitivity", "Design sensitivity: T1 gain × FOU",
                                    "".join(figure_block(f, out) for f in heat)))
        traj = [f for f in figs if f.name.startswith("trajectory_")]
        if traj:
            sections.append(section("trajectory", "The weaving design, T1 vs IT2",
                                    "".join(figure_block(f, out) for f in traj)))
        readings_note = ("Readings: exact = the controller sees the simulator's values; "
                         "tracksail = what Tracksail's protocol gives (compass, waypoint bearing "
                         "and wind angle in whole degrees; rudder and sheet sent as integers), as "
                         "the original rig read its sensors. The metric is always the true "
                         "heading error.")
        sections.append(section("method", "Method", f"<p>{html.escape(readings_note)}</p><p>"
                                f"{html.escape(TEST_NAMES[config.test])}, p &lt; "
                                f"{config.alpha:g}.</p>"))
        title = f"floats report: {spec.get('name', 'experiment')}"
        page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
                f"<title>{html.escape(title)}</title><link rel=\"icon\" href=\"data:,\">"
                f"<style>{CSS}</style></head><body><main><h1>{html.escape(title)}</h1>"
                "<p class=\"note\">When does an interval type-2 fuzzy controller beat a type-1 "
                "controller, and for which T1 designs, sensors and noise does a given FOU help?</p>"
                + "".join(sections) + _page_footer() + "</main></body></html>\n")
        index = out / "index.html"
        index.write_text(page, encoding="utf-8")
        return figs, summary

    try:  # each page once its own figures are drawn, in whatever order they are
        pages = _finish_as_drawn(
            [([job.futures[t.name] for t in job.tasks], functools.partial(job.finish, bar))
             for _, job in jobs] + [([futures[t.name] for t in tasks], write_overview)])
    finally:
        bar.close()
    figs, summary = pages[-1]
    first = pages[0] if jobs else None
    return Report(out / "index.html", first.analysis if first else a0, tuple(tables), (),
                  tuple(figs), summary, tuple(notes))


def _page_footer() -> str:
    from floats.analysis.page import page_footer

    return page_footer()


def _sanity_word(a: Analysis) -> str:
    ran = a.sanity["verdict"] != "not run"
    n_ok = int((a.sanity["verdict"][ran] == "identical").sum())
    return f"identical in {n_ok} of {int(ran.sum())} (course, wind) cells"
