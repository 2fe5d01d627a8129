"""The codes and constants the fuzzy engine's kernels share (plain Python, no numba).

Contract: type-reduction algorithm codes ``ALG_*`` (0 exact, 1 KM, 2 EKM, 3 EIASC, 4 Nie-Tan,
5 Wu-Mendel, 6 Begian-Melek-Mendel), form codes ``FORM_*`` (0 centroid, 1 centre of sets),
:data:`GENERAL` (the ``general`` argument that compiles every form and type-reduction; None
compiles only the centroid's exact one) and :data:`TINY` (the smallest normal float64: lower
memberships and firings are flushed to 0).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ALG_EXACT", "ALG_KM", "ALG_EKM", "ALG_EIASC", "ALG_NT", "ALG_WM", "ALG_BMM",
           "FORM_CENTROID", "FORM_COS", "GENERAL", "TINY", "is_trapezoid"]


ALG_EXACT, ALG_KM, ALG_EKM, ALG_EIASC, ALG_NT, ALG_WM, ALG_BMM = range(7)
FORM_CENTROID, FORM_COS = 0, 1
# the ``general`` argument of :func:`infer` and :func:`reduce_interval`: GENERAL compiles every
# form and type-reduction; None compiles only the centroid form's exact type-reduction (numba
# drops the branches under ``general is not None`` before typing them), which is all the study
# and every type-1 system need, so that a first run compiles about half of the engine
GENERAL = np.int64(1)
TINY = 2.2250738585072014e-308  # smallest normal float64


def is_trapezoid(code, mod):
    """Whether a set's shape code and modifier (``floats.fuzzy.sets.encode_term``; ints or
    arrays of them) are a triangle, trapezoid or shoulder, plain or moved: the sets the study
    variant (``general`` None) evaluates (``_kernels.infer`` tests the same codes)."""
    return (code == 0) & (mod <= 2)
