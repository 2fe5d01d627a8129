"""Imported by the figure pool's forkserver (preload): matplotlib and floats' figure code are
loaded, and one small figure with text is drawn to PNG (font files, glyph caches, mathtext's
parser; not to SVG, which only ``--svg`` reports write: its first use is each worker's), once,
then one figure of every kind of a variant's cells and courses, of
the study's shape (:func:`floats.analysis.figures.warm_figures`: the kept figures with their
ticks, the legends' pixels, the glyphs); every figure worker forked from the forkserver then
starts warm instead of paying that in each worker. Then the garbage collector freezes what
is there (``gc.freeze``): the workers' collections never walk the forkserver's objects, nor
copy the pages they share with it; the workers also collect less often
(``figures._worker_init``). Until then the collector is off (the imports make few cycles; its
passes over them and the SVG together were 0.045 of the preload's ~1.0 CPU-s). No numba: the figure
tasks need none (the report computes the membership curves in its main process, which has the
fuzzy engine loaded). Best effort: any failure is ignored (workers then warm up on their first
figure)."""

from __future__ import annotations


def _warm() -> None:
    import gc
    import signal

    gc.disable()  # one collection at the end instead of passes over every import

    try:  # a Ctrl-C while warming must not kill the forkserver
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        old = None
    try:
        import io

        import numpy as np

        import floats.analysis.figures  # noqa: F401 - what the tasks run
        from floats.analysis.figures import _import_for_drawing

        _import_for_drawing()  # matplotlib without its docstrings' property tables
        import floats.analysis.report  # noqa: F401
        import floats.analysis.variants  # noqa: F401
        from floats.analysis.figures import _new_figure

        fig = _new_figure(2.0, 1.5, left=0.5, bottom=0.4)
        ax = fig.add_subplot()
        ax.plot([0.0, 1.0], [0.0, 1.0], "o-", label="warm")
        ax.plot([0.5], [0.5], marker="$\\#$", ls="none")  # mathtext's parser
        ax.fill_between(np.array([0.0, 1.0]), 0.0, 0.5, alpha=0.25)
        ax.set_title("warm")
        ax.legend()
        ax.grid(alpha=0.3)
        fig.savefig(io.BytesIO(), format="png", dpi=110)
        import tempfile

        from floats.analysis.figures import warm_figures

        with tempfile.TemporaryDirectory(prefix="floats-warm-") as tmp:
            warm_figures(tmp)  # a figure of each kind kept, legends and glyphs cached
    except Exception:  # noqa: BLE001 - warming is an optimisation only
        pass
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
    gc.collect()
    gc.enable()
    gc.freeze()  # what the workers inherit is never traversed (nor its pages copied) by gc


_warm()
