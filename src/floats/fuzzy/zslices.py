"""General type-2 inference with zSlices (Wagner & Hagras, "Toward general type-2 fuzzy logic
systems based on zSlices", IEEE TFS 18(4), 2010), on top of the IT2 engine.

A system with :class:`~floats.fuzzy.sets.ZSlices` sets (K slices each) is K interval type-2
systems of the same shape: slice system k replaces every zSlices set by its slice k (sets
without zSlices are the same in every slice system: an IT2 set is a general type-2 set whose
secondary grade is 1 on its whole footprint, so every cut of it is itself). Each slice system
runs through the compiled IT2 kernel on the whole batch (K kernel calls), giving per row the
slice centroid interval [yl_k, yr_k] and its crisp value y_k.

The type-reduced set of the general type-2 system is the type-1 set over the output whose
membership at y is the largest z_k with y in [yl_k, yr_k] (the union of the slices' centroid
intervals raised to their z levels). Its crisp output, as in Wagner & Hagras and their Juzzy
toolkit, is the z-weighted mean of the slice outputs:

    y = sum_k z_k y_k / sum_k z_k,      z_k = (k + 1) / K,

and floats reports yl, yr as the same weighted means of yl_k, yr_k. Slices in which no rule
fires are left out of the means (their z weight too); if no slice fires the answer is the
system's ``no_fire``; a row with a NaN input gives NaN. With K = 1 the single slice has z = 1
and the answer is the IT2 system's, bit for bit.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from floats.errors import FloatsError
from floats.fuzzy import _codes, _kernels
from floats.fuzzy.sets import Term, ZSlices
from floats.fuzzy.system import Inference

__all__ = ["ZSliceSystem", "slice_system", "SliceResult"]


def slice_system(system, k: int):
    """The IT2 system of slice k (0-based): every zSlices set replaced by its slice k."""

    def var(v):
        if not any(isinstance(t.mf, ZSlices) for t in v.terms):
            return v
        terms = tuple(Term(t.label, t.mf.slices[k]) if isinstance(t.mf, ZSlices) else t
                      for t in v.terms)
        return replace(v, terms=terms)

    return replace(system, inputs=tuple(var(v) for v in system.inputs), output=var(system.output))


class SliceResult:
    """Per-slice results of a batch: ``z`` (K,), and ``y``, ``yl``, ``yr`` of shape (K, n)
    (NaN where the slice fired no rule)."""

    def __init__(self, z, y, yl, yr):
        self.z = z
        self.y = y
        self.yl = yl
        self.yr = yr


def _stack(arrays):
    """Per-slice arrays stacked on a leading axis (piecewise-linear points padded with zeros
    to the longest: each set knows its own count)."""
    if len({a.shape for a in arrays}) > 1:
        n = max(a.shape[-1] for a in arrays)
        arrays = [np.concatenate([a, np.zeros(a.shape[:-1] + (n - a.shape[-1],), a.dtype)],
                                 axis=-1) for a in arrays]
    return np.ascontiguousarray(np.stack(arrays))


class ZSliceSystem:
    """The compiled form of a general type-2 system: one compiled IT2 system per slice."""

    def __init__(self, system):
        from floats.fuzzy._compiled import compile_system

        self.system = system
        self.n_slices = system.zslices
        self.z = np.array([(k + 1) / self.n_slices for k in range(self.n_slices)])
        self.n_inputs = len(system.inputs)
        self.no_fire = float(system.no_fire_value)
        self.parts = [compile_system(slice_system(system, k)) for k in range(self.n_slices)]
        p0 = self.parts[0]
        self._stacked: dict = {}
        for c in self.parts[1:]:  # what the slices share must really be shared
            for n in ("ulo", "uhi", "set_var", "ante", "weight", "cons", "grid"):
                if not np.array_equal(getattr(c, n), getattr(p0, n)):
                    raise FloatsError(f"zslices: slice systems differ in {n} (internal error)")

    def _rows(self, x):
        from floats.fuzzy._compiled import input_rows

        return input_rows(x, self.system)

    def _slices(self, x, type_reduction):
        p0 = self.parts[0]
        form, alg = p0.default_tr if type_reduction is None else p0.parse(type_reduction)
        n = x.shape[0]
        ys = np.empty((self.n_slices, n))
        yls = np.empty((self.n_slices, n))
        yrs = np.empty((self.n_slices, n))
        if self.n_slices == 1:
            # the IT2 system's own kernel call: K = 1 is the IT2 answer bit for bit (the same
            # code compiled inside infer_slices may round the last bit differently, e.g.
            # where LLVM fuses a multiply-add)
            p0.run(x, form, alg, np.nan, ys[0], yls[0], yrs[0])
            return ys, yls, yrs
        st = self._stacked.get(form)
        if st is None:
            per_slice = [c._system_arrays(form) for c in self.parts]
            shared = per_slice[0]
            st = self._stacked[form] = (
                shared[0], *(_stack([a[i] for a in per_slice]) for i in (1, 2, 3)),
                *shared[4:8], *(_stack([a[i] for a in per_slice]) for i in (8, 9, 10, 11)))
        # (the exact centroid's kernel only when every slice takes it, whatever its type)
        general = (None if form == _codes.FORM_CENTROID and alg == _codes.ALG_EXACT
                   and all(c._traps for c in self.parts) else _codes.GENERAL)
        _kernels.infer_slices(x, form, alg, general, *st, ys, yls, yrs)
        return ys, yls, yrs

    def evaluate_slices(self, x, type_reduction=None) -> SliceResult:
        """Per-slice outputs of the batch (a slice in which no rule fired has NaN)."""
        x = self._rows(x)
        ys, yls, yrs = self._slices(x, type_reduction)
        return SliceResult(self.z, ys, yls, yrs)

    def evaluate(self, x, type_reduction=None) -> Inference:
        if self.n_slices == 1:
            # K = 1: the slice's own IT2 inference (its one-row path included), which the
            # recombination would return unchanged (z = 1: y * 1 / 1 is y; no rule fired or a
            # NaN input give the IT2 system's no_fire and NaN, as here)
            return self.parts[0].evaluate(x, type_reduction)
        x = self._rows(x)
        ys, yls, yrs = self._slices(x, type_reduction)
        n = x.shape[0]
        y = np.empty(n)
        yl = np.empty(n)
        yr = np.empty(n)
        _kernels.combine_slices(self.z, ys, yls, yrs, x, self.no_fire, y, yl, yr)
        return Inference(y, yl, yr)
