"""Imported by the figure pool's forkserver (preload, when its workers are not forked from the
report's own process, ``floats.analysis._forked``): matplotlib and floats' figure code are
loaded and warmed once (:func:`floats.analysis.figures.warm_process`), so that every figure
worker forked from the forkserver starts warm instead of paying that in each worker. No
numba: the figure tasks need none (the report computes the membership curves in its main
process, which has the fuzzy engine loaded)."""

from __future__ import annotations


def _warm() -> None:
    import gc

    gc.disable()  # (the imports make few cycles: no passes over them)
    from floats.analysis.figures import warm_process

    warm_process()


_warm()
