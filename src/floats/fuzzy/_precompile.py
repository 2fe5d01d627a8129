"""Compile helpers of the fuzzy kernels: the engine's first compilation on two cores.

Contract: :func:`compile_type_reduction` and :func:`compile_pieces` compile (or load from
numba's on-disk cache) the exact centroid's type-reduction and pieces kernels with the argument
types :func:`floats.fuzzy._kernels.infer` calls them with; run in a helper process
(``floats.control._firstrun``, which a first ``floats sail`` / ``floats run`` calls), they are
in the cache when the main process compiles ``infer``, which then only loads them.
"""

from __future__ import annotations

import numpy as np

from floats.fuzzy._codes import ALG_EXACT
from floats.fuzzy._membership import mf_value, trap_moved
from floats.fuzzy._piecewise import piece_sums, seg_end, set_pieces
from floats.fuzzy._reduction import centroid, max_centroid, reduce_interval

__all__ = ["compile_membership", "compile_pieces", "compile_t1_centroid",
           "compile_type_reduction"]


def compile_pieces(sets: bool = True, ends: bool = True):
    """Compile (or load from numba's cache) the exact centroid's pieces kernels with the
    argument types :func:`infer` calls them with, on one triangle over 8 points packed as infer
    packs a system (a compiled driver would optimise them all again, ~1 s).
    ``sets``: :func:`set_pieces` and :func:`piece_sums`; ``ends``: :func:`seg_end` (compiled
    from its argument types without running it, so that another process can compile it while
    this one compiles the others: a first ``floats sail``, :mod:`floats.control._firstrun`)."""
    x = np.empty(8)
    tri = np.empty(8)
    cg = np.zeros((6, 2, 9))
    ci = np.zeros((7, 1), dtype=np.int64)
    ci[0, 0] = 1
    ci[1, 0] = 8
    ci[4, 0] = 4
    slope = np.empty((2, 1))
    slope[0, 0] = 4.0
    slope[1, 0] = 4.0
    for i in range(8):
        x[i] = i / 7.0
        tri[i] = 1.0 - abs(i - 4) / 4.0
        cg[0, 0, i] = tri[i]
        cg[2, 0, i + 1] = cg[2, 0, i] + tri[i]
        cg[4, 0, i + 1] = cg[4, 0, i] + x[i] * tri[i]
        cg[2, 1, i + 1] = i + 1.0
        cg[4, 1, i + 1] = cg[4, 1, i] + x[i]
    work = np.empty(2)
    work[0] = 0.6
    work[1] = 0.3
    pw = np.empty((10, 7))
    iw = np.empty((4, 7), dtype=np.int64)
    lo = np.int64(1)
    hi = np.int64(8)
    if not sets:  # seg_end only: its signature (the types of the arguments below)
        from numba import typeof

        args = (x, cg, iw, pw, np.int64(2), np.int64(2), lo, hi, 0.0, 7.0, np.bool_(False))
        if ends:
            seg_end.compile(tuple(typeof(a) for a in args))
        return None
    nu = set_pieces(work[0:1], cg, ci, slope, np.bool_(False), lo, hi, iw, pw, np.int64(0))
    nl = set_pieces(work[1:2], cg, ci, slope, np.bool_(False), lo, hi, iw, pw, np.int64(1))
    piece_sums(cg, iw, pw, np.int64(0), nu)
    piece_sums(cg, iw, pw, np.int64(1), nl)
    if not ends:
        return None
    return seg_end(x, cg, iw, pw, nu, nl, lo, hi, 0.0, 7.0, np.bool_(False))


def compile_membership(general: bool = False) -> None:
    """Compile (or load from numba's cache) the membership kernels with the argument types
    :func:`infer` calls them with (from the types, without running them: the compiled system
    makes its output grid of triangles and trapezoids with numpy, so nothing else compiles
    them first): the trapezoids' (all the study variant calls) and, with ``general``, every
    other shape's (the general variant's)."""
    from numba import types

    f64 = types.float64
    vec = types.Array(f64, 1, "C")
    if general:
        mf_value.compile((types.int64, types.int64, types.Array(f64, 2, "C"), types.int64,
                          vec, vec, f64))
    trap_moved.compile((types.int64,) + (f64,) * 7)


# ---------------------------------------------------------------------------------------------
# compiling in parallel
def compile_type_reduction() -> None:
    """Compile (or load from numba's cache) the type-reduction kernels of the exact centroid's
    variant (``general`` None) with the argument types :func:`infer` calls them with. Compiled
    in another process (with :func:`compile_pieces`), they are in the on-disk cache when this
    process's :func:`infer` compiles, which then only loads them: the engine's first
    compilation splits over two cores (``floats.control._firstrun``)."""
    x = np.linspace(0.0, 1.0, 8)
    lower = np.zeros(8)
    upper = np.ones(8)
    work = np.empty(3)
    reduce_interval(x, lower, upper, np.int64(0), np.int64(8), np.int64(ALG_EXACT), work[0:3],
                    None)
    centroid(x, upper, np.int64(0), np.int64(8))


def compile_t1_centroid() -> None:
    """Compile (or load from numba's cache) the type-1 centroid of the aggregated set
    (:func:`floats.fuzzy._reduction.max_centroid`) with the argument types :func:`infer`
    calls it with."""
    x = np.linspace(0.0, 1.0, 8)
    cg = np.zeros((2, 9))
    cg[0, :8] = 1.0
    work = np.empty(3)
    max_centroid(x, work[2:3], cg, work[0:1], work[1:2], np.bool_(False), np.int64(0),
                 np.int64(8))

