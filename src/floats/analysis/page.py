"""The building blocks of the report's HTML pages, shared by the classic report
(:mod:`floats.analysis.report`) and the variants' overview (:mod:`floats.analysis.variants`).

Contract: plain functions and constants, no analysis, no store. :data:`CSS` is the one inline
style sheet of every page; :class:`Report` is what writing a page returns; :func:`table_block`
/ :func:`figure_block` render a written table / figure as HTML with paths relative to the page;
:func:`progress_bar` is the report's progress bar (stderr, shown on a terminal);
:func:`membership_task` computes the membership figure's curves here and returns the task that
draws them; :func:`wind_table` is the table of the wind configurations; :func:`page_footer`
the footer that cites the study. Nothing here imports numba or the simulator.
"""

from __future__ import annotations

import html
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from floats.analysis.cells import TEST_NAMES, Analysis, AnalysisConfig, analyse, arm_label  # noqa: F401,E501
from floats.analysis.figures import FigureFile, FigureTask, draw_membership, membership_curves
from floats.analysis.tables import Column, Table, fmt_int, fmt_str
from floats.errors import FloatsError

__all__ = ["Report", "progress_bar", "membership_task", "CSS", "table_block", "figure_block",
           "page_footer", "wind_table"]


@dataclass(frozen=True)
class Report:
    """What :func:`write_report` wrote."""

    index: Path
    analysis: Analysis
    tables: tuple[Table, ...]
    table_files: tuple[Path, ...]
    figures: tuple[FigureFile, ...]
    summary: str
    notes: tuple[str, ...]


def progress_bar(total: int, progress: bool | None):
    """A tqdm bar of ``total`` steps on stderr (``progress`` None: when stderr is a terminal),
    shown once the report takes over a second; a bar that is not shown is a stand-in with
    tqdm's ``update`` and ``close`` (tqdm is not imported: some 0.05 CPU-s)."""
    import sys

    show = sys.stderr.isatty() if progress is None else bool(progress)
    if not show:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc="floats report", unit="file", delay=1.0, file=sys.stderr,
                leave=False)


class _NoBar:
    """The progress bar when none is shown."""

    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def membership_task(system, fig_dir) -> FigureTask:
    """The membership figure as a task whose curves are computed here, in the calling process
    (by the fuzzy engine's kernel, already loaded there), so that the figure process only
    draws. A system that cannot be evaluated gives a task that raises its error (the report
    then notes the figure as skipped)."""
    try:
        if system is None:
            from floats.control.designs import default_rudder_system

            system = default_rudder_system()
        curves = membership_curves(system)
    except (ImportError, FloatsError) as exc:
        return FigureTask("membership_functions", _raise, (exc,))
    return FigureTask("membership_functions", draw_membership, (curves, fig_dir))


def _raise(exc: BaseException):
    raise exc


CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#1b1b1b;
background:#fafafa;line-height:1.45}
main{max-width:1150px;margin:0 auto;padding:1.2em 2em 4em;background:#fff}
h1{font-size:1.7em;margin-bottom:.2em}h2{border-bottom:2px solid #ddd;padding-bottom:.2em;
margin-top:2em}h3{margin-top:1.5em}
nav ul{columns:2;font-size:.95em}
.summary{background:#eef5ee;border-left:4px solid #4a8a4a;padding:.1em 1.1em}
.note{font-size:.85em;color:#555;margin:.2em 0 .5em}
figure{margin:1.2em 0}figcaption{font-weight:600}
figure.plot img{max-width:100%;height:auto;border:1px solid #e4e4e4}
figure.plot figcaption{font-weight:400;font-size:.9em;color:#333}
.tablewrap{overflow-x:auto}
table{border-collapse:collapse;font-size:.82em;margin:.3em 0}
th,td{border:1px solid #d8d8d8;padding:.2em .5em;text-align:right;white-space:nowrap}
th{background:#f0f0f0}td.t,th.t{text-align:left}
td.better{background:#dff0d8}td.worse{background:#f6d6d6}td.ok{background:#dff0d8}
.files{font-size:.8em}.files a{margin-right:.6em}
pre{background:#f4f4f4;padding:.8em;overflow-x:auto;font-size:.8em}
dl.setup{display:grid;grid-template-columns:max-content auto;gap:.2em 1.2em}
dl.setup dt{font-weight:600}dl.setup dd{margin:0}
.warn{background:#fff4e0;border-left:4px solid #d08a00;padding:.5em 1em}
th{white-space:normal;vertical-align:bottom;max-width:9em}td.t{white-space:normal}
.back{margin:.2em 0 0;font-size:.9em}footer{margin-top:3em;border-top:1px solid #ddd}
.headline{font-size:1.08em;font-weight:600;margin:.9em 0 .1em}
.headline+p{margin-top:.2em}
"""


def _rel(path: Path, root: Path) -> str:
    return Path(path).resolve().relative_to(root.resolve()).as_posix()


def table_block(t: Table, root: Path) -> str:
    links = " ".join(
        f'<a href="tables/{html.escape(t.name)}.{ext}">{ext.upper()}</a>'
        for ext in ("csv", "md", "tex") if (root / "tables" / f"{t.name}.{ext}").is_file()
    )
    return (f'<div class="tablewrap">{t.to_html()}</div>'
            f'<p class="files">{t.n_rows} rows · {links}</p>')


def figure_block(f: FigureFile, root: Path) -> str:
    png = _rel(f.png, root)
    svg = f' <a href="{html.escape(_rel(f.svg, root))}">SVG</a>' if f.svg is not None else ""
    return (f'<figure class="plot" id="fig-{html.escape(f.name)}">'
            f'<img src="{html.escape(png)}" alt="{html.escape(f.title)}">'
            f"<figcaption><b>{html.escape(f.title)}.</b> {html.escape(f.caption)}"
            f"{svg}</figcaption></figure>")


def page_footer() -> str:
    """The footer of every report page: what floats reproduces, and how to cite floats."""
    from floats import __version__
    from floats.citation import study_reference

    return ("<footer><p class=\"note\">Made by floats "
            f"{html.escape(__version__)}, which reproduces the study: "
            f"{html.escape(study_reference())}. To cite floats itself: its CITATION.cff."
            "</p></footer>")


def wind_table(spec: Mapping, winds) -> Table:
    """The wind configurations the figures name by letter: limits and uncertainty score."""
    defs = dict(spec.get("wind_defs") or {})
    rows = {k: [] for k in ("wind", "direction", "speed", "sd", "score")}
    for name in winds:
        d = defs.get(name)
        if d is None:
            try:
                import dataclasses

                from floats.sim import get_wind

                d = dataclasses.asdict(get_wind(name))
            except Exception:  # noqa: BLE001
                d = {}
        dl = d.get("dir_limits_deg") or d.get("direction_limits_deg")
        sl = d.get("speed_limits_ms")
        rows["wind"].append(str(name))
        rows["direction"].append(_limits(dl, "°"))
        rows["speed"].append(_limits(sl, " m/s"))
        rows["sd"].append(f"{d.get('sd_fraction', float('nan')):g} of range"
                          if "sd_fraction" in d else "–")
        score = 0
        # the study's levels: none (equal limits) 0, low (40 degrees, 6 m/s wide) 1, high 2
        for lim, low_width in ((dl, 40.0), (sl, 6.0)):
            if lim is not None and len(lim) == 2:
                width = float(lim[1]) - float(lim[0])
                score += 0 if width == 0 else (1 if width <= low_width else 2)
        rows["score"].append(score)
    data = {k: np.array(v, dtype=np.int64 if k == "score" else str) for k, v in rows.items()}
    cols = (Column("wind", "Wind", fmt_str), Column("direction", "Direction from (limits)",
                                                    fmt_str),
            Column("speed", "Speed (limits)", fmt_str), Column("sd", "Draw s.d.", fmt_str),
            Column("score", "Uncertainty score", fmt_int))
    note = ("Every 4 s of simulated time a new direction and speed are drawn from Gaussians "
            "centred between the limits and kept inside them (redrawn); a level with equal "
            "limits is constant. Uncertainty score = 0 (none), 1 (low) or 2 (high) for each of "
            "direction and speed, added.")
    return Table("wind_configs", "Wind configurations", cols, data, note)


def _limits(lim, unit: str) -> str:
    if lim is None or len(lim) != 2:
        return "–"
    a, b = float(lim[0]), float(lim[1])
    return f"{a:g}{unit}" if a == b else f"{a:g}–{b:g}{unit}"
