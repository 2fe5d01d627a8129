"""The study's tables, written as CSV, Markdown and LaTeX (and rendered as HTML for the report).

A :class:`Table` keeps the raw values (CSV gets them at full precision, one header line of
column keys, nothing else) and how to format each column for people (Markdown, LaTeX, HTML,
which also carry the title and a note saying which test the table uses).

:func:`study_tables` builds every table of an :class:`~floats.analysis.cells.Analysis`:

- ``sanity_check``: T1 against IT2 FOU 0 in every (course, wind);
- ``rmse_fou<F>_<course>``: per course, T1 RMSE, IT2 RMSE at the chosen FOU and their
  difference per wind config;
- ``best_fou_<course>``: per course, the best FOU per wind config with its RMSE and p-values;
- ``significance_counts``: the count of significant cells (courses with turns), both tests;
- ``cells``: every cell's median, mean, quartiles, IQR, DNFs and finish time;
- ``comparisons``: every T1-vs-IT2 comparison with all p-values (raw, Holm, BH) and A12.
"""

from __future__ import annotations

import csv
import functools
import html
import io
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from floats.analysis.cells import TEST_NAMES, Analysis

__all__ = ["Column", "Table", "study_tables", "write_tables"]


def fmt_rmse(v) -> str:
    return "–" if _nan(v) else f"{float(v):.2f}"


def fmt_diff(v) -> str:
    return "–" if _nan(v) else f"{float(v):+.2f}"


def fmt_p(v) -> str:
    if _nan(v):
        return "–"
    v = float(v)
    if v == 0.0:
        return "0"
    if v >= 0.001:
        return f"{v:.3f}"
    return f"{v:.1e}"


def fmt_a12(v) -> str:
    return "–" if _nan(v) else f"{float(v):.2f}"


def fmt_int(v) -> str:
    return str(int(v))


def fmt_fou(v) -> str:
    if _nan(v):
        return "–"
    f = float(v)
    return str(int(f)) if f == int(f) else f"{f:g}"


def _fmt_bool(v) -> str:
    return "yes" if bool(v) else ""


def fmt_time(v) -> str:
    return "–" if _nan(v) else f"{float(v):.1f}"


def fmt_str(v) -> str:
    return str(v)


def _nan(v) -> bool:
    try:
        return math.isnan(float(v))
    except (TypeError, ValueError):
        return False


@dataclass(frozen=True)
class Column:
    key: str  # the data key (and CSV header)
    header: str  # the human header
    fmt: Callable = fmt_str


@dataclass(frozen=True)
class Table:
    """A table: ``data`` maps column keys to equal-length arrays; ``columns`` say which to show
    and how."""

    name: str  # file stem
    title: str
    columns: tuple[Column, ...]
    data: dict
    note: str = ""

    @property
    def n_rows(self) -> int:
        return len(next(iter(self.data.values()))) if self.data else 0

    def formatted_rows(self) -> list[list[str]]:
        return [list(row) for row in self._rows]

    @functools.cached_property
    def _rows(self) -> tuple[tuple[str, ...], ...]:
        """The formatted cells, made once for the table files and the page (a table's data
        is not changed after it is made)."""
        n = self.n_rows
        cols = [tuple(map(c.fmt, _values(self.data[c.key], n))) for c in self.columns]
        return tuple(zip(*cols)) if cols else tuple(() for _ in range(n))

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([c.key for c in self.columns])
        w.writerows(zip(*(_csv_column(self.data[c.key]) for c in self.columns)))
        return buf.getvalue()

    def to_markdown(self, rows: list[list[str]] | None = None) -> str:
        """``rows``: :meth:`formatted_rows`, when the caller has them."""
        lines = [f"**{self.title}**", ""]
        if self.note:
            lines += [self.note, ""]
        headers = [c.header.replace("|", "\\|") for c in self.columns]
        lines.append("| " + " | ".join(headers) + " |")
        lines.append("|" + "|".join("---" for _ in headers) + "|")
        for row in self.formatted_rows() if rows is None else rows:
            lines.append("| " + " | ".join(x.replace("|", "\\|") for x in row) + " |")
        return "\n".join(lines) + "\n"

    def to_latex(self, rows: list[list[str]] | None = None) -> str:
        """``rows``: :meth:`formatted_rows`, when the caller has them."""
        spec = "".join("l" if _is_text(self, c) else "r" for c in self.columns)
        lines = [
            "% requires \\usepackage{booktabs}",
            "\\begin{table}[htbp]",
            "\\centering",
            f"\\caption{{{latex_escape(self.title)}"
            + (f" {latex_escape(self.note)}" if self.note else "") + "}",
            f"\\label{{tab:{re.sub(r'[^A-Za-z0-9:-]', '-', self.name)}}}",
            f"\\begin{{tabular}}{{{spec}}}",
            "\\toprule",
            " & ".join(latex_escape(c.header) for c in self.columns) + " \\\\",
            "\\midrule",
        ]
        rows = self._rows if rows is None else rows
        cells = _escape_each([x for row in rows for x in row], latex_escape)
        k = len(self.columns)
        for i in range(len(rows)):
            lines.append(" & ".join(cells[i * k:(i + 1) * k]) + " \\\\")
        lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}"]
        return "\n".join(lines) + "\n"

    def to_html(self) -> str:
        text_cols = [_is_text(self, c) for c in self.columns]
        head = "".join(
            ('<th class="t">' if text else "<th>") + html.escape(c.header) + "</th>"
            for c, text in zip(self.columns, text_cols))
        rows = self._rows
        escaped = _escape_each([x for row in rows for x in row], html.escape)
        opens = ['<td class="t">' if text else "<td>" for text in text_cols]
        verdict = [c.key == "verdict" for c in self.columns]
        body = []
        k = 0
        for row in rows:
            cells = []
            for j, x in enumerate(row):
                if verdict[j]:
                    cls = " ".join(filter(None, (_html_class("verdict", x),
                                                 "t" if text_cols[j] else "")))
                    cells.append(f'<td class="{cls}">' if cls else "<td>")
                else:
                    cells.append(opens[j])
                cells.append(escaped[k])
                cells.append("</td>")
                k += 1
            body.append("<tr>" + "".join(cells) + "</tr>")
        note = f'<p class="note">{html.escape(self.note)}</p>' if self.note else ""
        return (
            f'<figure class="table" id="table-{html.escape(self.name)}">'
            f"<figcaption>{html.escape(self.title)}</figcaption>{note}"
            f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
            f"</figure>"
        )


def _values(vals, n: int) -> list:
    """The first ``n`` values of a column for its formatter: a numpy column of float64,
    whole numbers, bools or text as Python values (``tolist``: the same numbers and text;
    ``str`` of each is the numpy scalar's, and no scalar is made per cell), else as given.
    Fewer than ``n`` values is an IndexError, as indexing them would be."""
    if isinstance(vals, np.ndarray) and vals.ndim == 1 and (
            vals.dtype == np.float64 or vals.dtype.kind in "iubU"):
        vals = vals.tolist()
    if len(vals) < n:
        raise IndexError("a table column is shorter than the table")
    return vals[:n] if len(vals) > n else vals


def _escape_each(texts: list[str], escape) -> list[str]:
    """``[escape(t) for t in texts]`` in one call of ``escape`` on the texts joined by NUL
    (which HTML and LaTeX escaping leave alone): a page's tables have some 60,000 cells."""
    joined = "\0".join(map(str, texts))
    if joined.count("\0") != max(len(texts) - 1, 0):  # a cell holds a NUL itself
        return [escape(t) for t in texts]
    return escape(joined).split("\0") if texts else []


def _html_class(key: str, text: str) -> str:
    if key == "verdict":
        if text == "better":
            return "better"
        if text == "worse":
            return "worse"
        if text == "identical":
            return "ok"
        if text.startswith("differs"):
            return "worse"
    return ""


def _is_text(table: Table, column: Column) -> bool:
    vals = table.data[column.key]
    return len(vals) > 0 and isinstance(vals[0], str | np.str_)


def _csv_column(vals) -> list:
    """``[_csv_value(v) for v in vals]``, a numpy column of bools, whole numbers, floats or
    text converted at once (``tolist`` gives the Python values ``_csv_value`` makes)."""
    if isinstance(vals, np.ndarray) and vals.ndim == 1:
        kind = vals.dtype.kind
        if kind == "b":
            return ["true" if v else "false" for v in vals.tolist()]
        if kind in "iu":
            return vals.tolist()
        if kind == "f":
            return ["" if v != v else repr(v) for v in vals.astype(np.float64).tolist()]
        if kind == "U":
            return vals.tolist()
    return [_csv_value(v) for v in vals]


def _csv_value(v):
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, float | np.floating):
        return "" if math.isnan(v) else repr(float(v))
    if isinstance(v, np.integer):
        return int(v)
    return v


_LATEX = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
    "–": "--", "−": "-", "×": r"$\times$", "<": r"$<$", ">": r"$>$",
}


_LATEX_TABLE = str.maketrans(_LATEX)


def latex_escape(text: str) -> str:
    return str(text).translate(_LATEX_TABLE)


def write_tables(tables: Sequence[Table], out_dir) -> list[Path]:
    """Write each table as ``<name>.csv``, ``<name>.md`` and ``<name>.tex`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for t in tables:
        rows = t._rows  # once for both formatted files (and the page)
        for ext, text in (("csv", t.to_csv()), ("md", t.to_markdown(rows)),
                          ("tex", t.to_latex(rows))):
            p = out / f"{t.name}.{ext}"
            p.write_text(text, encoding="utf-8")
            paths.append(p)
    return paths


# ------------------------------------------------------------------------------------------
# the study's tables


def _select(data: dict, mask) -> dict:
    return {k: np.asarray(v)[mask] for k, v in data.items()}


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", name).strip("-")


def _test_note(a: Analysis, *, adjusted: bool = True) -> str:
    cfg = a.config
    n = a.comparisons["course"].shape[0]
    text = (f"Test: {TEST_NAMES[cfg.test]}; IT2 better / worse = one-sided p < {cfg.alpha:g} "
            "(raw p, as in the study).")
    if adjusted:
        text += (f" Holm and Benjamini-Hochberg adjust over all {n} T1-vs-IT2 comparisons "
                 "of the experiment, separately per test and direction.")
    text += " RMSE = median over runs of the heading-error RMSE (degrees)."
    if cfg.dnf == "worst":
        text += " DNF runs rank below every finished run in the tests."
    else:
        text += " DNF runs enter the tests with the RMSE of their sailed part."
    return text


def _multi_tr(a: Analysis) -> bool:
    return len(set(a.comparisons["type_reduction"].tolist())) > 1


def sanity_table(a: Analysis) -> Table:
    s = a.sanity
    cols = [Column("course", "Course"), Column("wind", "Wind")]
    if len(set(s["type_reduction"].tolist())) > 1:
        cols.append(Column("type_reduction", "Type reduction"))
    cols += [
        Column("n_pairs", "Pairs", fmt_int),
        Column("n_identical_pairs", "Identical pairs", fmt_int),
        Column("max_abs_diff_rmse_deg", "max |ΔRMSE| (deg)", fmt_p),
        Column("p_ranksum_better", "p rank-sum (IT2 better)", fmt_p),
        Column("p_signedrank_better", "p signed-rank (IT2 better)", fmt_p),
        Column("verdict", "Verdict"),
    ]
    note = ("T1 against IT2 FOU 0 in every cell; the design makes FOU 0 reproduce T1 exactly, so "
            "every pair (same replicate, same wind series) should be bit-identical. 'identical' = "
            "every run's RMSE, finish and step count equal. Both tests shown: rank-sum "
            "(Mann-Whitney U, independent) and signed-rank (paired by replicate; for identical "
            "samples it is undefined and reported as p = 1).")
    return Table("sanity_check", "Sanity check: T1 vs IT2 FOU 0", tuple(cols), s, note)


def rmse_at_fou_tables(a: Analysis) -> list[Table]:
    if a.chosen_fou is None:
        return []
    f = a.chosen_fou
    c = a.comparisons
    test = a.config.test
    out = []
    for course in a.courses:
        mask = (c["course"] == course) & (c["fou"] == f)
        if not mask.any():
            continue
        cols = [Column("wind", "Wind")]
        if _multi_tr(a):
            cols.append(Column("type_reduction", "Type reduction"))
        cols += [
            Column("median_rmse_t1_deg", "T1 RMSE", fmt_rmse),
            Column("median_rmse_it2_deg", f"IT2 FOU {fmt_fou(f)} RMSE", fmt_rmse),
            Column("diff_median_rmse_deg", "IT2 − T1", fmt_diff),
            Column("dnf_t1", "DNF T1", fmt_int),
            Column("dnf_it2", "DNF IT2", fmt_int),
            Column("a12", "A12", fmt_a12),
            Column(f"p_{test}_better", "p (IT2 better)", fmt_p),
            Column(f"p_{test}_worse", "p (IT2 worse)", fmt_p),
            Column("verdict", "Verdict"),
        ]
        out.append(Table(
            f"rmse_fou{fmt_fou(f)}_{_slug(course)}",
            f"{course}: RMSE of T1 and IT2 FOU {fmt_fou(f)} per wind config",
            tuple(cols), _select(c, mask),
            _test_note(a) + " A12 = P(IT2 RMSE < T1 RMSE), 0.5 = no effect.",
        ))
    return out


def best_fou_tables(a: Analysis) -> list[Table]:
    b = a.best
    test = a.config.test
    out = []
    for course in a.courses:
        mask = b["course"] == course
        if not mask.any():
            continue
        cols = [Column("wind", "Wind")]
        if len(set(b["type_reduction"].tolist())) > 1:
            cols.append(Column("type_reduction", "Type reduction"))
        cols += [
            Column("best_fou", "Best FOU", fmt_fou),
            Column("median_rmse_best_deg", "IT2 RMSE", fmt_rmse),
            Column("median_rmse_t1_deg", "T1 RMSE", fmt_rmse),
            Column("diff_median_rmse_deg", "IT2 − T1", fmt_diff),
            Column("a12", "A12", fmt_a12),
            Column(f"p_{test}_better", "p (IT2 better)", fmt_p),
            Column(f"p_{test}_better_holm", "Holm", fmt_p),
            Column(f"p_{test}_better_bh", "BH", fmt_p),
            Column(f"p_{test}_worse", "p (IT2 worse)", fmt_p),
            Column("verdict", "Verdict"),
        ]
        out.append(Table(
            f"best_fou_{_slug(course)}",
            f"{course}: best FOU per wind config (lowest median RMSE among FOU > 0)",
            tuple(cols), _select(b, mask), _test_note(a),
        ))
    return out


def _fmt_test(v) -> str:
    return {"ranksum": "rank-sum", "signedrank": "signed-rank"}.get(str(v), str(v))


def counts_table(a: Analysis) -> Table:
    cols = (
        Column("test", "Test", _fmt_test), Column("course", "Course"),
        Column("n_comparisons", "Cells (wind × FOU)", fmt_int),
        Column("better", "IT2 better", fmt_int), Column("worse", "IT2 worse", fmt_int),
        Column("better_holm", "better (Holm)", fmt_int),
        Column("worse_holm", "worse (Holm)", fmt_int),
        Column("better_bh", "better (BH)", fmt_int), Column("worse_bh", "worse (BH)", fmt_int),
    )
    data = dict(a.counts)
    note = (f"Cells = wind × FOU (> 0) per course with turns "
            f"({', '.join(a.turn_courses) or 'none'}); significant = one-sided p < "
            f"{a.config.alpha:g}, on raw p and on Holm / Benjamini-Hochberg adjusted p. Rank-sum "
            "= Mann-Whitney U (independent); signed-rank = Wilcoxon, paired by replicate. The "
            f"report's figures and verdicts use the {TEST_NAMES[a.config.test]}.")
    return Table("significance_counts", "Count of significant cells", cols, data, note)


def cells_table(a: Analysis) -> Table:
    cols = (
        Column("course", "Course"), Column("wind", "Wind"), Column("arm", "Controller"),
        Column("n_done", "Runs", fmt_int), Column("n_failed", "Failed", fmt_int),
        Column("dnf", "DNF", fmt_int),
        Column("median_rmse_deg", "Median RMSE", fmt_rmse),
        Column("mean_rmse_deg", "Mean RMSE", fmt_rmse),
        Column("iqr_rmse_deg", "IQR", fmt_rmse),
        Column("median_finish_time_s", "Median finish (s)", fmt_time),
        Column("controller", "kind"), Column("fou", "FOU", fmt_fou),
        Column("type_reduction", "type reduction"),
        Column("q1_rmse_deg", "Q1", fmt_rmse), Column("q3_rmse_deg", "Q3", fmt_rmse),
        Column("median_distance_m", "Median distance (m)", fmt_time),
        Column("median_cross_track_m", "Median cross-track (m)", fmt_rmse),
        Column("median_rudder_effort_deg", "Median rudder effort (deg)", fmt_time),
    )
    note = ("Per cell (course × wind × controller): RMSE statistics over the runs that ran "
            "(DNF runs included, with the RMSE of the part they sailed); DNF = did not finish by "
            "the time limit; Failed = the simulation raised (no metrics). Finish time: median "
            "over finished runs.")
    return Table("cells", "Per-cell statistics", cols, a.cells, note)


def comparisons_table(a: Analysis) -> Table:
    cols = [
        Column("course", "Course"), Column("wind", "Wind"), Column("fou", "FOU", fmt_fou),
        Column("type_reduction", "Type reduction"),
        Column("n_t1", "n T1", fmt_int), Column("n_it2", "n IT2", fmt_int),
        Column("n_pairs", "pairs", fmt_int),
        Column("dnf_t1", "DNF T1", fmt_int), Column("dnf_it2", "DNF IT2", fmt_int),
        Column("median_rmse_t1_deg", "T1 RMSE", fmt_rmse),
        Column("median_rmse_it2_deg", "IT2 RMSE", fmt_rmse),
        Column("diff_median_rmse_deg", "IT2 − T1", fmt_diff),
        Column("a12", "A12", fmt_a12), Column("a12_magnitude", "effect"),
    ]
    for test, label in (("ranksum", "rank-sum"), ("signedrank", "signed-rank")):
        for direction in ("better", "worse"):
            k = f"p_{test}_{direction}"
            cols += [Column(k, f"p {label} {direction}", fmt_p),
                     Column(f"{k}_holm", f"Holm {label} {direction}", fmt_p),
                     Column(f"{k}_bh", f"BH {label} {direction}", fmt_p)]
    cols.append(Column("verdict", f"Verdict ({a.config.test})"))
    cols.append(Column("samples_constant", "constant samples", _fmt_bool))
    return Table("comparisons", "Every T1-vs-IT2 comparison", tuple(cols), a.comparisons,
                 _test_note(a) + " Both tests and all adjustments are listed; 'better' = IT2 "
                 "lower RMSE. A12 = P(IT2 RMSE < T1 RMSE).")


def study_tables(a: Analysis) -> list[Table]:
    """Every table of the report, in the order the report shows them."""
    return [
        sanity_table(a),
        *rmse_at_fou_tables(a),
        *best_fou_tables(a),
        counts_table(a),
        cells_table(a),
        comparisons_table(a),
    ]
