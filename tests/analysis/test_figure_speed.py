"""The figures' speed-ups (kept figures, legends pasted from kept pixels, PNGs written from the
Agg buffer, each axis' ticks computed once per draw and drawn by part, kept text layouts and
glyphs, the warm-up of a figure process) change no pixel of what matplotlib draws without them
(PNG: the same pixels and resolution; SVG: the same bytes), whatever was drawn before in the
process."""

import io

import numpy as np
import PIL.Image

from floats.analysis import figures

from .synthetic import make_runs
from .test_report_speed import _draw_all

FLAGS = ("REUSE_FIGURES", "CACHE_LEGENDS", "FAST_PNG", "TICKS_ONCE", "CACHE_TEXT",
         "CACHE_LAYOUTS", "BATCH_TICKS")


def _picture(data: bytes, name: str):
    """An SVG's bytes; a PNG's mode, resolution and pixels."""
    if not name.endswith(".png"):
        return data
    im = PIL.Image.open(io.BytesIO(data))
    return im.mode, im.size, im.info.get("dpi"), np.asarray(im).tobytes()


def _pictures(files: dict) -> dict:
    return {name: _picture(data, name) for name, data in files.items()}


def _fresh(monkeypatch, on: bool) -> None:
    figures._kept().clear()
    for name in ("legends", "text", "layouts"):
        if hasattr(figures._LOCAL, name):
            delattr(figures._LOCAL, name)
    for flag in FLAGS:
        monkeypatch.setattr(figures, flag, on)


def test_the_speed_ups_draw_matplotlibs_bytes_in_any_order(tmp_path, monkeypatch):
    runs = {
        "one": make_runs(seed=0, courses=("single-0", "double-50"), dnf_fraction=0.1, n_rep=6),
        "other": make_runs(seed=3, courses=("single-50",), winds=("A", "I", "D", "E"),
                           fous=(0.0, 10.0, 20.0), n_rep=6),
        # the study's nine winds: the legends the warm-up keeps are pasted
        "nine": make_runs(seed=5, courses=("single-0", "single-50"),
                          winds=tuple("ABCDEFGHI"), fous=(0.0, 5.0, 25.0), n_rep=6),
    }
    _fresh(monkeypatch, False)  # matplotlib alone: new figures, savefig, every legend drawn
    def only(k):  # the membership figure (the same design in every set): once
        return None if k == "one" else (lambda name: name != "membership_functions")

    ref = {k: _pictures(_draw_all(r, tmp_path / f"ref-{k}", svg=k == "one", only=only(k)))
           for k, r in runs.items()}
    assert not figures._kept() and all(len(v) >= 4 for v in ref.values())
    _fresh(monkeypatch, True)
    figures.warm_figures(tmp_path / "warm")
    assert len(figures._kept()) == 4 and len(figures._LOCAL.legends) == 4  # not membership
    for i, order in enumerate((("nine", "one", "other"), ("nine",))):
        for k in order:
            got = _pictures(_draw_all(runs[k], tmp_path / f"{i}-{k}", svg=k == "one",
                                      only=only(k)))
            assert got.keys() == ref[k].keys()
            assert [n for n in got if got[n] != ref[k][n]] == [], (i, k)
    assert len(figures._LOCAL.legends) > 4 and figures._LOCAL.text[2]  # kept and reused


def test_the_png_writer_writes_the_buffer_and_its_resolution(tmp_path):
    rng = np.random.default_rng(1)
    rgba = rng.integers(0, 256, (37, 53, 4), dtype=np.uint8)
    data = figures._png_bytes(rgba, figures.DPI)
    im = PIL.Image.open(io.BytesIO(data))
    im.load()  # checks every chunk's CRC and the zlib stream
    assert im.mode == "RGBA" and im.size == (53, 37)
    assert np.array_equal(np.asarray(im), rgba)
    assert im.info["dpi"] == PIL.Image.open(_savefig_png(tmp_path)).info["dpi"]
    assert figures._png_bytes(rgba, figures.DPI) == data  # deterministic


def _savefig_png(tmp_path):
    from matplotlib.figure import Figure

    path = tmp_path / "ref.png"
    Figure(figsize=(1, 1)).savefig(path, dpi=figures.DPI)
    return path


def test_a_legend_whose_place_is_taken_is_drawn_as_an_artist(tmp_path, monkeypatch):
    def draw(out, intrude):
        fig, ax = figures._figure(5.0, 3.0, {"right": 1.2})
        ax.plot([0, 1], [0, 1], color="C0", label="a")
        ax.plot([0, 1], [1, 0], "o--", color="C1", label="b")
        if intrude:  # where the legend goes
            fig.text(0.985, 0.8, "XXXXXXXXXX", ha="right", fontsize=14)
        figures._figure_legend(fig, *ax.get_legend_handles_labels(), title="t",
                               loc="upper right", bbox_to_anchor=(0.99, 0.9))
        return _picture(figures._save(fig, out, "f", "", "").png.read_bytes(), "f.png")

    _fresh(monkeypatch, False)
    ref = {k: draw(tmp_path / f"ref-{k}", k) for k in (False, True)}
    assert ref[False] != ref[True]
    _fresh(monkeypatch, True)
    added = []
    add = figures._add_legend
    monkeypatch.setattr(figures, "_add_legend",
                        lambda fig, legend: (added.append(legend is not None), add(fig, legend)))
    assert draw(tmp_path / "a", False) == ref[False]  # the pixels kept, pasted
    assert draw(tmp_path / "b", False) == ref[False]
    assert not any(added[1:]) and len(figures._LOCAL.legends) == 1
    assert draw(tmp_path / "c", True) == ref[True]  # the text is there: drawn after all
    assert added[-1]
    assert draw(tmp_path / "d", False) == ref[False]  # and nothing kept from it


def test_a_forked_figure_process_keeps_none_of_its_parents_fonts(tmp_path, monkeypatch):
    """A FreeType font reads its file through a descriptor a fork shares: figure workers
    forked from the warmed forkserver must make their own (mathtext's parses of the ``$\\#$``
    markers and the kept text layouts hold fonts; matplotlib's own font cache is emptied by
    matplotlib)."""
    import os

    from matplotlib.mathtext import MathTextParser

    _fresh(monkeypatch, True)
    figures.warm_figures(tmp_path)
    assert MathTextParser._parse_cached.cache_info().currsize > 0
    assert figures._text_caches()[0]
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        ok = (MathTextParser._parse_cached.cache_info().currsize == 0
              and not figures._text_caches()[0] and figures._text_caches()[1])
        os.write(w, b"1" if ok else b"0")
        os._exit(0)
    os.waitpid(pid, 0)
    assert os.read(r, 1) == b"1"
    assert figures._text_caches()[0]  # the parent keeps its own


def _axis_states(out, name):
    """Figures of axis states beyond the report's (each drawn by ``figures._save``)."""
    import datetime

    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    axes = fig.subplots(2, 3)
    x = np.linspace(0.5, 9.5, 40)
    axes[0, 0].imshow(np.arange(12.0).reshape(3, 4), aspect="auto", origin="lower")
    axes[0, 0].set_xticks(range(4), ["a", "bb", "ccc", "d"])
    fig.colorbar(axes[0, 0].images[0], ax=axes[0, 0], extend="both")
    axes[0, 1].semilogy(x, np.exp(x))  # not affine: matplotlib draws it
    axes[0, 1].grid(True, which="both", ls="--")
    axes[0, 2].plot(x, np.sin(x))
    axes[0, 2].minorticks_on()
    axes[0, 2].tick_params(top=True, right=True, labeltop=True, labelright=True,
                           which="both", direction="inout")
    axes[0, 2].grid(True, which="both", alpha=0.4, lw=1.7)
    axes[1, 0].plot(x, -x)
    axes[1, 0].invert_xaxis()
    axes[1, 0].tick_params(axis="x", labelrotation=35, colors="C3")
    axes[1, 0].twinx().plot(x, x ** 2, color="C1")
    days = [datetime.date(2026, 1, 1) + datetime.timedelta(days=int(d)) for d in range(10)]
    axes[1, 1].plot(days, range(10))  # units: matplotlib draws it
    axes[1, 2].plot(x, x)
    axes[1, 2].set_xticks(np.linspace(0.5, 9.5, 60))  # too many to batch
    axes[1, 2].xaxis.get_major_ticks()[3].gridline.set_color("red")
    axes[1, 2].grid(True)
    axes[1, 2].yaxis.get_major_ticks()[1].label1.set_bbox({"fc": "y"})
    axes[1, 2].yaxis.get_major_ticks()[2].set_visible(False)
    return _picture(figures._save(fig, out, name, "", "").png.read_bytes(), "f.png")


def _trajectory(out):
    from floats.analysis.variants import _weaving_draw

    t = np.linspace(0.0, 120.0, 300)
    traces = {(arm, w): ({"x_m": 30.0 * np.sin(t / 20.0) + i, "y_m": 4.0 * t, "time_s": t,
                          "e_deg": 10.0 * np.sin(t / 7.0) * (i + 1)}, 2.0 + i)
              for arm in ("T1", "IT2 FOU 20") for i, w in enumerate("ADI")}
    f = _weaving_draw(("T1", "IT2 FOU 20"), list("ADI"), traces, "tracksail", "single-25",
                      20.0, "weaving", out, np.array([[0.0, 250.0], [25.0, 500.0]]))
    return _picture(f.png.read_bytes(), "f.png")


def test_ticks_drawn_by_part_are_matplotlibs_pixels_on_any_axis(tmp_path, monkeypatch):
    """The batched ticks (:data:`figures.BATCH_TICKS`) on axes the report does not draw
    (colour bars, image ticks, log scales, minor ticks, ticks and labels on every side,
    rotated and coloured labels, inverted and twin axes, dates, many ticks, ticks styled one
    by one) and on the weaving trajectory figure: the pixels of matplotlib's Tick.draw."""
    _fresh(monkeypatch, True)
    monkeypatch.setattr(figures, "BATCH_TICKS", False)
    ref = [_axis_states(tmp_path / "ref", "a"), _trajectory(tmp_path / "ref")]
    monkeypatch.setattr(figures, "BATCH_TICKS", True)
    assert [_axis_states(tmp_path / "new", "a"), _trajectory(tmp_path / "new")] == ref


def test_the_report_figures_draw_no_tick_one_by_one(tmp_path, monkeypatch):
    """Every axis of the report's figure kinds takes the batched path (a silent fall-back to
    matplotlib's Tick.draw would lose the speed, not the pixels)."""
    from matplotlib.axis import Tick

    _fresh(monkeypatch, True)
    calls = []
    draw = Tick.draw
    monkeypatch.setattr(Tick, "draw", lambda self, r: (calls.append(self), draw(self, r)))
    runs = make_runs(seed=5, courses=("single-0", "single-50"), winds=tuple("ABCDEFGHI"),
                     fous=(0.0, 5.0, 25.0), n_rep=6)
    files = _draw_all(runs, tmp_path / "fig", svg=False)
    _trajectory(tmp_path / "fig")
    assert len(files) >= 5 and calls == []


def test_a_matplotlib_without_the_internals_draws_every_tick_itself(tmp_path, monkeypatch):
    """The batched ticks read matplotlib internals: the installed matplotlib has them all (so
    the tests above draw by part); one that lacks any (another version's) draws every axis
    itself, the same pixels, no error."""
    from matplotlib.axis import Tick

    _fresh(monkeypatch, True)
    monkeypatch.setattr(figures, "_BATCHABLE", [])
    assert figures._batchable()
    ref = _trajectory(tmp_path / "ref")
    monkeypatch.setattr(figures, "_BATCHABLE", [])
    monkeypatch.setattr(figures, "_LINE_ATTRS", figures._LINE_ATTRS + ("_not_in_any",))
    calls = []
    draw = Tick.draw
    monkeypatch.setattr(Tick, "draw", lambda self, r: (calls.append(self), draw(self, r)))
    assert _trajectory(tmp_path / "new") == ref
    assert not figures._batchable() and calls


def test_a_waypoint_circles_limits_set_directly_are_add_patchs():
    """The course plot adds its waypoint circles as artists and their bounding boxes to the
    data limits itself (add_patch computes the same box from the circle's Bézier curves, at
    an eighth of a course plot's time): the same data limits, so the same autoscaled axes."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse

    rng = np.random.default_rng(3)
    for radius in (15.0, 2.5, 0.1, 7.3):
        wps = rng.uniform(-900.0, 900.0, (5, 2))
        fig = Figure()
        ref, new = fig.add_subplot(121), fig.add_subplot(122)
        for wx, wy in wps:
            ref.add_patch(Ellipse((wx, wy), 2 * radius, 2 * radius, fill=False))
            new.add_artist(Ellipse((wx, wy), 2 * radius, 2 * radius, fill=False))
            new.update_datalim([(wx - radius, wy - radius), (wx + radius, wy + radius)])
        assert ref.dataLim.bounds == new.dataLim.bounds, radius
        ref.autoscale_view()
        new.autoscale_view()
        assert ref.get_xlim() == new.get_xlim() and ref.get_ylim() == new.get_ylim()
